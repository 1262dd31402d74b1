//! The job store: job records, their summaries and diagnostics. Behind a trait so that a
//! PostgreSQL store (claims with `FOR UPDATE SKIP LOCKED`, leases renewed by heartbeats) can
//! share one queue between several machines; [`super::sqlite::SqliteStore`] is the embedded one.
//!
//! The claim/lease protocol: a worker calls [`JobStore::claim_next`] with its id and a lease;
//! it gets the oldest queued job (or a running one whose lease expired: its worker died) and owns
//! it until the lease runs out. It renews the lease with [`JobStore::heartbeat`] (which also
//! tells it whether a cancel was requested) and ends with [`JobStore::complete`], or gives the
//! job back with [`JobStore::release`] on shutdown. Frames and checkpoints are files, never rows.

use std::time::Duration;

use serde::Serialize;
use serde_json::Value;

use super::error::StoreError;

/// The state of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    /// Waiting for a worker.
    Queued,
    /// A worker owns it.
    Running,
    /// Reached the end time.
    Completed,
    /// A guard of the engine tripped.
    Diverged,
    /// Cancelled on request.
    Cancelled,
    /// Could not run.
    Failed,
}

impl JobStatus {
    /// Every status, in a fixed order.
    pub const ALL: [JobStatus; 6] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Completed,
        JobStatus::Diverged,
        JobStatus::Cancelled,
        JobStatus::Failed,
    ];

    /// The status word.
    pub fn as_str(&self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Completed => "completed",
            JobStatus::Diverged => "diverged",
            JobStatus::Cancelled => "cancelled",
            JobStatus::Failed => "failed",
        }
    }

    /// Parse a status word.
    pub fn parse(s: &str) -> Option<JobStatus> {
        JobStatus::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// True once the job will not change any more.
    pub fn is_finished(&self) -> bool {
        !matches!(self, JobStatus::Queued | JobStatus::Running)
    }
}

/// A stored job.
#[derive(Debug, Clone)]
pub struct JobRecord {
    /// Id (lowercase hex).
    pub id: String,
    /// State.
    pub status: JobStatus,
    /// 0..1.
    pub progress: f64,
    /// Steps taken so far.
    pub step: u64,
    /// Unix milliseconds.
    pub created_at: i64,
    /// Unix milliseconds of the first claim.
    pub started_at: Option<i64>,
    /// Unix milliseconds of the end.
    pub finished_at: Option<i64>,
    /// The validated scene as JSON text.
    pub scene: String,
    /// Scene name.
    pub name: String,
    /// The preset it was built from, if any.
    pub preset: Option<String>,
    /// The engine's run summary (JSON) once finished.
    pub summary: Option<String>,
    /// Why it did not complete.
    pub reason: Option<String>,
    /// The stream's meta message (JSON) once a worker built the simulation.
    pub meta: Option<String>,
    /// Times it was claimed.
    pub attempts: u32,
    /// Step of the checkpoint the last attempt resumed from.
    pub resumed_from_step: Option<u64>,
    /// Step of the newest checkpoint.
    pub checkpoint_step: Option<u64>,
    /// A cancel was asked for while it ran.
    pub cancel_requested: bool,
    /// The worker holding it.
    pub worker: Option<String>,
}

/// A job to insert.
#[derive(Debug, Clone)]
pub struct NewJob {
    /// Id.
    pub id: String,
    /// Scene name.
    pub name: String,
    /// Validated scene JSON.
    pub scene: String,
    /// Preset name.
    pub preset: Option<String>,
}

/// What a heartbeat learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Heartbeat {
    /// The worker still holds the lease.
    pub held: bool,
    /// A cancel was requested.
    pub cancel_requested: bool,
}

/// The end of a job.
#[derive(Debug, Clone)]
pub struct Finish {
    /// Final state (a finished one).
    pub status: JobStatus,
    /// The run summary as JSON, when the engine produced one.
    pub summary: Option<String>,
    /// Why it did not complete.
    pub reason: Option<String>,
    /// Final progress.
    pub progress: f64,
    /// Final step.
    pub step: u64,
}

/// A stored diagnostics record: its output index, the record as JSON text and as a CSV line.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagRow {
    /// Output index (0 at t = 0).
    pub index: u64,
    /// The engine record as a JSON object (keys in the engine's order).
    pub record: String,
    /// The CSV header of the record (`meniscus::output::csv_header`).
    pub columns: String,
    /// The CSV line of the record (`meniscus::output::csv_line`).
    pub csv: String,
}

/// Storage of job records and diagnostics, shared by the HTTP layer and the workers.
pub trait JobStore: Send + Sync {
    /// Insert a queued job unless `max_queued` jobs are already queued.
    fn insert(&self, job: NewJob, max_queued: usize) -> Result<JobRecord, StoreError>;
    /// One job.
    fn get(&self, id: &str) -> Result<Option<JobRecord>, StoreError>;
    /// Jobs newest first: a page and the total count.
    fn list(&self, limit: usize, offset: usize) -> Result<(Vec<JobRecord>, u64), StoreError>;
    /// Number of jobs per status.
    fn counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError>;
    /// Claim the oldest queued job, or a running one whose lease expired, for `worker`.
    fn claim_next(&self, worker: &str, lease: Duration) -> Result<Option<JobRecord>, StoreError>;
    /// Renew the lease and record progress.
    fn heartbeat(
        &self,
        id: &str,
        worker: &str,
        lease: Duration,
        progress: f64,
        step: u64,
    ) -> Result<Heartbeat, StoreError>;
    /// Finish a job the worker holds. False when it no longer holds it.
    fn complete(&self, id: &str, worker: &str, finish: Finish) -> Result<bool, StoreError>;
    /// Give a held job back to the queue (shutdown); its checkpoint stays.
    fn release(&self, id: &str, worker: &str) -> Result<(), StoreError>;
    /// Cancel: a queued job becomes cancelled at once, a running one is flagged for its worker.
    /// Returns the record after the change, None for an unknown id.
    fn cancel(&self, id: &str) -> Result<Option<JobRecord>, StoreError>;
    /// Store the stream meta message of a job.
    fn set_meta(&self, id: &str, meta: &str) -> Result<(), StoreError>;
    /// Note that a checkpoint at `step` exists.
    fn set_checkpoint(&self, id: &str, step: Option<u64>) -> Result<(), StoreError>;
    /// Note that the current attempt resumed from a checkpoint at `step`.
    fn set_resumed(&self, id: &str, step: u64) -> Result<(), StoreError>;
    /// Store a diagnostics record by its output index (replacing one with the same index, so a
    /// resumed run never duplicates a record).
    fn put_diagnostics(&self, id: &str, row: &DiagRow) -> Result<(), StoreError>;
    /// All diagnostics records of a job by index.
    fn diagnostics(&self, id: &str) -> Result<Vec<DiagRow>, StoreError>;
    /// Jobs that are not finished (queued or running), oldest first.
    fn unfinished(&self) -> Result<Vec<JobRecord>, StoreError>;
    /// Single-node start-up: jobs left running by a process that died go back to the queue.
    fn requeue_running(&self) -> Result<usize, StoreError>;
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

/// RFC 3339 UTC text of Unix milliseconds (`2026-12-13T22:15:22.123Z`).
pub fn rfc3339(ms: i64) -> String {
    let milli = ms.rem_euclid(1000);
    format!("{}.{milli:03}Z", crate::utc::date_time(ms.div_euclid(1000)))
}

impl JobRecord {
    /// The JSON of the record for the API; `full` adds the scene and the summary.
    pub fn to_json(&self, full: bool) -> Value {
        let mut v = serde_json::json!({
            "id": self.id,
            "name": self.name,
            "status": self.status.as_str(),
            "progress": self.progress,
            "step": self.step,
            "created_at": rfc3339(self.created_at),
            "started_at": self.started_at.map(rfc3339),
            "finished_at": self.finished_at.map(rfc3339),
            "preset": self.preset,
            "attempts": self.attempts,
            "resumed_from_step": self.resumed_from_step,
            "checkpoint_step": self.checkpoint_step,
            "cancel_requested": self.cancel_requested,
        });
        if let Some(r) = &self.reason {
            v["reason"] = Value::String(r.clone());
        }
        if full {
            v["scene"] = serde_json::from_str(&self.scene).unwrap_or(Value::Null);
        }
        v
    }

    /// The JSON text of the record for the API; `full` adds the scene and the summary (the
    /// engine's text as stored, so numbers are exactly those of `meniscus run`'s summary.json).
    pub fn to_json_text(&self, full: bool) -> String {
        let v = self.to_json(full);
        if full {
            with_raw_summary(v, self.summary.as_deref())
        } else {
            v.to_string()
        }
    }
}

/// `head` (a JSON object) as text with a `"summary"` member holding `summary`, a stored JSON
/// text, spliced in verbatim (a parse and re-print could change a float's last digit).
pub fn with_raw_summary(head: Value, summary: Option<&str>) -> String {
    let mut s = head.to_string();
    let raw = summary
        .map(str::trim)
        .filter(|t| t.starts_with('{') && serde_json::from_str::<serde::de::IgnoredAny>(t).is_ok());
    if let Some(raw) = raw {
        if s.ends_with('}') {
            s.pop();
            if !s.ends_with('{') {
                s.push(',');
            }
            s.push_str("\"summary\":");
            s.push_str(raw);
            s.push('}');
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_known_dates() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(rfc3339(951_782_400_000), "2000-02-29T00:00:00.000Z");
        assert_eq!(rfc3339(1_797_199_322_123), "2026-12-13T22:02:02.123Z");
    }
}
