//! Counters and gauges of the process, rendered as Prometheus text at `/metrics`.

use std::collections::HashMap;
use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use super::store::JobStatus;

/// Process-wide counters for `/metrics`.
#[derive(Default)]
pub struct Metrics {
    /// Engine steps taken by all workers.
    pub steps_total: AtomicU64,
    /// Times a socket client fell behind the event channel and caught up from the history.
    pub stream_catchups: AtomicU64,
    /// Jobs accepted.
    pub jobs_submitted: AtomicU64,
    /// Socket clients connected now.
    pub socket_clients: AtomicU64,
    /// Binary frames sent to socket clients.
    pub frames_sent: AtomicU64,
    /// Frames a socket client never received because a newer one replaced it.
    pub frames_dropped: AtomicU64,
    /// Steps per second of each worker, 0 when idle.
    pub worker_rates: Mutex<HashMap<String, f64>>,
}

impl Metrics {
    /// Record the current step rate of a worker.
    pub fn set_rate(&self, worker: &str, rate: f64) {
        self.worker_rates
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(worker.to_string(), rate);
    }

    /// Steps per second summed over the workers.
    pub fn steps_per_second(&self) -> f64 {
        self.worker_rates
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
            .sum()
    }
}

/// Prometheus text exposition of the metrics and the job counts.
pub fn render(m: &Metrics, counts: &[(JobStatus, u64)], workers: usize) -> String {
    let mut s = String::with_capacity(1024);
    let gauge = |s: &mut String, name: &str, help: &str, kind: &str, v: f64| {
        let _ = writeln!(s, "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {v}");
    };
    s.push_str("# HELP meniscus_jobs Jobs by status.\n# TYPE meniscus_jobs gauge\n");
    for (st, n) in counts {
        let _ = writeln!(s, "meniscus_jobs{{status=\"{}\"}} {n}", st.as_str());
    }
    let queued = counts
        .iter()
        .find(|(k, _)| *k == JobStatus::Queued)
        .map_or(0, |(_, n)| *n);
    gauge(
        &mut s,
        "meniscus_queue_length",
        "Jobs waiting for a worker.",
        "gauge",
        queued as f64,
    );
    gauge(
        &mut s,
        "meniscus_workers",
        "Worker threads.",
        "gauge",
        workers as f64,
    );
    gauge(
        &mut s,
        "meniscus_steps_per_second",
        "Engine steps per second over all workers.",
        "gauge",
        m.steps_per_second(),
    );
    gauge(
        &mut s,
        "meniscus_steps_total",
        "Engine steps taken.",
        "counter",
        m.steps_total.load(Ordering::Relaxed) as f64,
    );
    gauge(
        &mut s,
        "meniscus_socket_clients",
        "WebSocket clients connected.",
        "gauge",
        m.socket_clients.load(Ordering::Relaxed) as f64,
    );
    gauge(
        &mut s,
        "meniscus_frames_sent_total",
        "Binary frames sent to socket clients.",
        "counter",
        m.frames_sent.load(Ordering::Relaxed) as f64,
    );
    gauge(
        &mut s,
        "meniscus_frames_dropped_total",
        "Frames replaced by a newer one before a slow client got them.",
        "counter",
        m.frames_dropped.load(Ordering::Relaxed) as f64,
    );
    gauge(
        &mut s,
        "meniscus_stream_catchups_total",
        "Times a slow socket client caught up on diagnostics from the history.",
        "counter",
        m.stream_catchups.load(Ordering::Relaxed) as f64,
    );
    gauge(
        &mut s,
        "meniscus_jobs_submitted_total",
        "Jobs accepted.",
        "counter",
        m.jobs_submitted.load(Ordering::Relaxed) as f64,
    );
    s
}

/// Counts a socket client while it lives.
pub struct ClientGuard<'a>(&'a Metrics);

impl<'a> ClientGuard<'a> {
    /// Count one more client.
    pub fn new(m: &'a Metrics) -> Self {
        m.socket_clients.fetch_add(1, Ordering::Relaxed);
        Self(m)
    }
}

impl Drop for ClientGuard<'_> {
    fn drop(&mut self) {
        self.0.socket_clients.fetch_sub(1, Ordering::Relaxed);
    }
}
