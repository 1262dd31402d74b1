//! The embedded job store: one SQLite file in the data directory (WAL mode).

use std::path::Path;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

use rusqlite::{params, Connection, OptionalExtension, Row, TransactionBehavior};

use super::error::StoreError;
use super::store::{now_ms, DiagRow, Finish, Heartbeat, JobRecord, JobStatus, JobStore, NewJob};

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    name TEXT NOT NULL,
    status TEXT NOT NULL,
    progress REAL NOT NULL DEFAULT 0,
    step INTEGER NOT NULL DEFAULT 0,
    created_at INTEGER NOT NULL,
    started_at INTEGER,
    finished_at INTEGER,
    scene TEXT NOT NULL,
    preset TEXT,
    summary TEXT,
    reason TEXT,
    meta TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    resumed_from_step INTEGER,
    checkpoint_step INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    worker TEXT,
    lease_until INTEGER
);
CREATE INDEX IF NOT EXISTS jobs_status ON jobs(status, seq);
CREATE TABLE IF NOT EXISTS diagnostics (
    job_id TEXT NOT NULL,
    idx INTEGER NOT NULL,
    record TEXT NOT NULL,
    columns TEXT NOT NULL,
    csv TEXT NOT NULL,
    PRIMARY KEY (job_id, idx)
) WITHOUT ROWID;
";

const COLS: &str = "id, status, progress, step, created_at, started_at, finished_at, scene, name, preset, \
                    summary, reason, meta, attempts, resumed_from_step, checkpoint_step, cancel_requested, worker";

/// A [`JobStore`] in one SQLite database.
pub struct SqliteStore {
    conn: Mutex<Connection>,
}

fn row_to_job(r: &Row<'_>) -> rusqlite::Result<JobRecord> {
    let status: String = r.get(1)?;
    Ok(JobRecord {
        id: r.get(0)?,
        status: JobStatus::parse(&status).unwrap_or(JobStatus::Failed),
        progress: r.get(2)?,
        step: r.get::<_, i64>(3)? as u64,
        created_at: r.get(4)?,
        started_at: r.get(5)?,
        finished_at: r.get(6)?,
        scene: r.get(7)?,
        name: r.get(8)?,
        preset: r.get(9)?,
        summary: r.get(10)?,
        reason: r.get(11)?,
        meta: r.get(12)?,
        attempts: r.get::<_, i64>(13)? as u32,
        resumed_from_step: r.get::<_, Option<i64>>(14)?.map(|v| v as u64),
        checkpoint_step: r.get::<_, Option<i64>>(15)?.map(|v| v as u64),
        cancel_requested: r.get::<_, i64>(16)? != 0,
        worker: r.get(17)?,
    })
}

impl SqliteStore {
    /// Open (or create) the database at `path`.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let conn = Connection::open(path)?;
        conn.busy_timeout(Duration::from_secs(5))?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.execute_batch(SCHEMA)?;
        Ok(Self {
            conn: Mutex::new(conn),
        })
    }

    fn conn(&self) -> Result<MutexGuard<'_, Connection>, StoreError> {
        self.conn.lock().map_err(|_| StoreError::Poisoned)
    }

    /// The journal mode in force (for tests: `wal`).
    pub fn journal_mode(&self) -> Result<String, StoreError> {
        let c = self.conn()?;
        Ok(c.query_row("PRAGMA journal_mode", [], |r| r.get(0))?)
    }

    fn get_with(c: &Connection, id: &str) -> Result<Option<JobRecord>, StoreError> {
        Ok(c.query_row(
            &format!("SELECT {COLS} FROM jobs WHERE id = ?1"),
            [id],
            row_to_job,
        )
        .optional()?)
    }
}

impl JobStore for SqliteStore {
    fn insert(&self, job: NewJob, max_queued: usize) -> Result<JobRecord, StoreError> {
        let mut c = self.conn()?;
        let tx = c.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let queued: i64 = tx.query_row(
            "SELECT COUNT(*) FROM jobs WHERE status = 'queued'",
            [],
            |r| r.get(0),
        )?;
        if queued as usize >= max_queued {
            return Err(StoreError::QueueFull(queued as usize));
        }
        tx.execute(
            "INSERT INTO jobs (id, name, status, created_at, scene, preset) VALUES (?1, ?2, 'queued', ?3, ?4, ?5)",
            params![job.id, job.name, now_ms(), job.scene, job.preset],
        )?;
        let rec = Self::get_with(&tx, &job.id)?
            .ok_or_else(|| StoreError::Corrupt("inserted job vanished".into()))?;
        tx.commit()?;
        Ok(rec)
    }

    fn get(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let c = self.conn()?;
        Self::get_with(&c, id)
    }

    fn list(&self, limit: usize, offset: usize) -> Result<(Vec<JobRecord>, u64), StoreError> {
        let c = self.conn()?;
        let total: i64 = c.query_row("SELECT COUNT(*) FROM jobs", [], |r| r.get(0))?;
        let mut st = c.prepare(&format!(
            "SELECT {COLS} FROM jobs ORDER BY seq DESC LIMIT ?1 OFFSET ?2"
        ))?;
        let rows = st
            .query_map(params![limit as i64, offset as i64], row_to_job)?
            .collect::<Result<Vec<_>, _>>()?;
        Ok((rows, total as u64))
    }

    fn counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        let c = self.conn()?;
        let mut st = c.prepare("SELECT status, COUNT(*) FROM jobs GROUP BY status")?;
        let mut out: Vec<(JobStatus, u64)> = JobStatus::ALL.iter().map(|s| (*s, 0)).collect();
        let rows = st.query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?)))?;
        for row in rows {
            let (s, n) = row?;
            if let Some(k) = JobStatus::parse(&s) {
                if let Some(slot) = out.iter_mut().find(|(x, _)| *x == k) {
                    slot.1 = n as u64;
                }
            }
        }
        Ok(out)
    }

    fn claim_next(&self, worker: &str, lease: Duration) -> Result<Option<JobRecord>, StoreError> {
        let mut c = self.conn()?;
        let tx = c.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let now = now_ms();
        // The SQLite write lock plays the part of PostgreSQL's FOR UPDATE SKIP LOCKED here.
        let id: Option<String> = tx
            .query_row(
                "SELECT id FROM jobs WHERE status = 'queued' OR (status = 'running' AND lease_until < ?1) \
                 ORDER BY seq LIMIT 1",
                [now],
                |r| r.get(0),
            )
            .optional()?;
        let Some(id) = id else {
            return Ok(None);
        };
        tx.execute(
            "UPDATE jobs SET status = 'running', worker = ?2, lease_until = ?3, attempts = attempts + 1, \
             started_at = COALESCE(started_at, ?4) WHERE id = ?1",
            params![id, worker, now + lease.as_millis() as i64, now],
        )?;
        let rec = Self::get_with(&tx, &id)?;
        tx.commit()?;
        Ok(rec)
    }

    fn heartbeat(
        &self,
        id: &str,
        worker: &str,
        lease: Duration,
        progress: f64,
        step: u64,
    ) -> Result<Heartbeat, StoreError> {
        let c = self.conn()?;
        let n = c.execute(
            "UPDATE jobs SET lease_until = ?3, progress = ?4, step = ?5 \
             WHERE id = ?1 AND worker = ?2 AND status = 'running'",
            params![
                id,
                worker,
                now_ms() + lease.as_millis() as i64,
                progress,
                step as i64
            ],
        )?;
        let cancel: bool = c
            .query_row(
                "SELECT cancel_requested FROM jobs WHERE id = ?1",
                [id],
                |r| r.get::<_, i64>(0),
            )
            .optional()?
            .is_some_and(|v| v != 0);
        Ok(Heartbeat {
            held: n == 1,
            cancel_requested: cancel,
        })
    }

    fn complete(&self, id: &str, worker: &str, f: Finish) -> Result<bool, StoreError> {
        let c = self.conn()?;
        let n = c.execute(
            "UPDATE jobs SET status = ?3, summary = ?4, reason = ?5, progress = ?6, step = ?7, \
             finished_at = ?8, worker = NULL, lease_until = NULL \
             WHERE id = ?1 AND worker = ?2 AND status = 'running'",
            params![
                id,
                worker,
                f.status.as_str(),
                f.summary,
                f.reason,
                f.progress,
                f.step as i64,
                now_ms()
            ],
        )?;
        Ok(n == 1)
    }

    fn release(&self, id: &str, worker: &str) -> Result<(), StoreError> {
        let c = self.conn()?;
        c.execute(
            "UPDATE jobs SET status = 'queued', worker = NULL, lease_until = NULL \
             WHERE id = ?1 AND worker = ?2 AND status = 'running'",
            params![id, worker],
        )?;
        Ok(())
    }

    fn cancel(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let mut c = self.conn()?;
        let tx = c.transaction_with_behavior(TransactionBehavior::Immediate)?;
        tx.execute(
            "UPDATE jobs SET status = 'cancelled', finished_at = ?2, reason = 'cancelled on request' \
             WHERE id = ?1 AND status = 'queued'",
            params![id, now_ms()],
        )?;
        tx.execute(
            "UPDATE jobs SET cancel_requested = 1 WHERE id = ?1 AND status = 'running'",
            [id],
        )?;
        let rec = Self::get_with(&tx, id)?;
        tx.commit()?;
        Ok(rec)
    }

    fn set_meta(&self, id: &str, meta: &str) -> Result<(), StoreError> {
        let c = self.conn()?;
        c.execute("UPDATE jobs SET meta = ?2 WHERE id = ?1", params![id, meta])?;
        Ok(())
    }

    fn set_checkpoint(&self, id: &str, step: Option<u64>) -> Result<(), StoreError> {
        let c = self.conn()?;
        c.execute(
            "UPDATE jobs SET checkpoint_step = ?2 WHERE id = ?1",
            params![id, step.map(|s| s as i64)],
        )?;
        Ok(())
    }

    fn set_resumed(&self, id: &str, step: u64) -> Result<(), StoreError> {
        let c = self.conn()?;
        c.execute(
            "UPDATE jobs SET resumed_from_step = ?2 WHERE id = ?1",
            params![id, step as i64],
        )?;
        Ok(())
    }

    fn put_diagnostics(&self, id: &str, row: &DiagRow) -> Result<(), StoreError> {
        let c = self.conn()?;
        c.execute(
            "INSERT INTO diagnostics (job_id, idx, record, columns, csv) VALUES (?1, ?2, ?3, ?4, ?5) \
             ON CONFLICT (job_id, idx) DO UPDATE SET record = excluded.record, \
             columns = excluded.columns, csv = excluded.csv",
            params![id, row.index as i64, row.record, row.columns, row.csv],
        )?;
        Ok(())
    }

    fn diagnostics(&self, id: &str) -> Result<Vec<DiagRow>, StoreError> {
        let c = self.conn()?;
        let mut st = c.prepare(
            "SELECT idx, record, columns, csv FROM diagnostics WHERE job_id = ?1 ORDER BY idx",
        )?;
        let rows = st
            .query_map([id], |r| {
                Ok(DiagRow {
                    index: r.get::<_, i64>(0)? as u64,
                    record: r.get(1)?,
                    columns: r.get(2)?,
                    csv: r.get(3)?,
                })
            })?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(rows)
    }

    fn unfinished(&self) -> Result<Vec<JobRecord>, StoreError> {
        let c = self.conn()?;
        let mut st = c.prepare(&format!(
            "SELECT {COLS} FROM jobs WHERE status IN ('queued', 'running') ORDER BY seq"
        ))?;
        let rows = st
            .query_map([], row_to_job)?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(rows)
    }

    fn requeue_running(&self) -> Result<usize, StoreError> {
        let c = self.conn()?;
        Ok(c.execute(
            "UPDATE jobs SET status = 'queued', worker = NULL, lease_until = NULL WHERE status = 'running'",
            [],
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(id: &str) -> NewJob {
        NewJob {
            id: id.into(),
            name: "t".into(),
            scene: "{}".into(),
            preset: None,
        }
    }

    #[test]
    fn claim_lease_complete_and_queue_limit() {
        let dir = tempfile::tempdir().expect("tempdir");
        let s = SqliteStore::open(&dir.path().join("db.sqlite")).expect("open");
        assert_eq!(s.journal_mode().expect("mode"), "wal");
        s.insert(job("a"), 2).expect("a");
        s.insert(job("b"), 2).expect("b");
        assert!(matches!(
            s.insert(job("c"), 2),
            Err(StoreError::QueueFull(2))
        ));
        let a = s
            .claim_next("w1", Duration::from_secs(30))
            .expect("claim")
            .expect("a");
        assert_eq!(
            (a.id.as_str(), a.status, a.attempts),
            ("a", JobStatus::Running, 1)
        );
        // An expired lease is claimed again by another worker; the first one loses it.
        let b = s
            .claim_next("w2", Duration::from_millis(0))
            .expect("claim")
            .expect("b");
        assert_eq!(b.id, "b");
        std::thread::sleep(Duration::from_millis(5));
        let b2 = s
            .claim_next("w3", Duration::from_secs(30))
            .expect("claim")
            .expect("b again");
        assert_eq!((b2.id.as_str(), b2.attempts), ("b", 2));
        let hb = s
            .heartbeat("b", "w2", Duration::from_secs(30), 0.5, 3)
            .expect("hb");
        assert!(!hb.held);
        assert!(s
            .claim_next("w4", Duration::from_secs(30))
            .expect("claim")
            .is_none());
        let fin = Finish {
            status: JobStatus::Completed,
            summary: Some("{}".into()),
            reason: None,
            progress: 1.0,
            step: 9,
        };
        assert!(!s.complete("a", "w2", fin.clone()).expect("complete"));
        assert!(s.complete("a", "w1", fin).expect("complete"));
        let a = s.get("a").expect("get").expect("a");
        assert_eq!(a.status, JobStatus::Completed);
        assert!(a.finished_at.is_some());
        let row = |i: u64, x: u32| DiagRow {
            index: i,
            record: format!("{{\"x\":{x}}}"),
            columns: "x".into(),
            csv: x.to_string(),
        };
        s.put_diagnostics("a", &row(1, 1)).expect("put");
        s.put_diagnostics("a", &row(0, 0)).expect("put");
        s.put_diagnostics("a", &row(1, 2)).expect("upsert");
        let d = s.diagnostics("a").expect("diag");
        assert_eq!(d.iter().map(|r| r.index).collect::<Vec<_>>(), vec![0, 1]);
        assert_eq!(d[1].record, "{\"x\":2}");
        let (page, total) = s.list(10, 0).expect("list");
        assert_eq!(total, 2);
        assert_eq!(page[0].id, "b");
    }
}
