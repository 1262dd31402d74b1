//! Live jobs: what the workers publish and the socket clients read. One [`LiveJob`] per job that
//! is queued or running in this process: the latest frame in a `watch` channel (latest wins), the
//! diagnostics and the final status in a `broadcast` channel, and the whole diagnostics history
//! so that a late or lagging client can catch up without a gap or a duplicate.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use axum::body::Bytes;
use tokio::sync::{broadcast, watch};

/// A message on a job's event channel.
#[derive(Debug, Clone)]
pub enum Event {
    /// A diagnostics message (`{"type": "diagnostics", "index": K, ...}`).
    Diagnostics {
        /// Output index.
        index: u64,
        /// The JSON text sent to clients.
        text: Arc<str>,
    },
    /// The final status message (`{"type": "status", ...}`).
    Status(Arc<str>),
}

/// Default capacity of a job's event channel; a client further behind catches up from the
/// history.
pub const EVENT_CAPACITY: usize = 256;

/// What a new subscriber gets: the diagnostics history (index, message), the final status if
/// the job already ended, and a receiver of the events that follow.
pub type Subscription = (
    Vec<(u64, Arc<str>)>,
    Option<Arc<str>>,
    broadcast::Receiver<Event>,
);

/// The live state of one job.
pub struct LiveJob {
    /// Cancel requested (checked by the worker after every step).
    pub cancel: AtomicBool,
    /// The meta message once the simulation exists.
    pub meta: watch::Sender<Option<Arc<str>>>,
    /// The latest encoded frame.
    pub frame: watch::Sender<Option<Bytes>>,
    /// Diagnostics and status.
    pub events: broadcast::Sender<Event>,
    history: Mutex<Vec<(u64, Arc<str>)>>,
    status: Mutex<Option<Arc<str>>>,
}

impl Default for LiveJob {
    fn default() -> Self {
        Self::with_capacity(EVENT_CAPACITY)
    }
}

impl LiveJob {
    /// A live job whose event channel holds `capacity` messages.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            cancel: AtomicBool::new(false),
            meta: watch::Sender::new(None),
            frame: watch::Sender::new(None),
            events: broadcast::Sender::new(capacity.max(1)),
            history: Mutex::new(Vec::new()),
            status: Mutex::new(None),
        }
    }
}

impl LiveJob {
    fn history(&self) -> std::sync::MutexGuard<'_, Vec<(u64, Arc<str>)>> {
        self.history.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Publish a diagnostics message (replacing an earlier one with the same index).
    pub fn publish_diagnostics(&self, index: u64, text: Arc<str>) {
        let mut h = self.history();
        match h.binary_search_by_key(&index, |(k, _)| *k) {
            Ok(pos) => h[pos].1 = text.clone(),
            Err(pos) => h.insert(pos, (index, text.clone())),
        }
        // Sent under the history lock: a subscriber sees each record either in the history it
        // copied or on the channel.
        let _ = self.events.send(Event::Diagnostics { index, text });
    }

    /// Seed the history with stored records (a job resumed after a restart).
    pub fn seed_history(&self, rows: Vec<(u64, Arc<str>)>) {
        let mut h = self.history();
        for (index, text) in rows {
            match h.binary_search_by_key(&index, |(k, _)| *k) {
                Ok(pos) => h[pos].1 = text,
                Err(pos) => h.insert(pos, (index, text)),
            }
        }
    }

    /// Publish the final status.
    pub fn publish_status(&self, text: Arc<str>) {
        let _h = self.history();
        *self.status.lock().unwrap_or_else(|e| e.into_inner()) = Some(text.clone());
        let _ = self.events.send(Event::Status(text));
    }

    /// The history so far, the final status if there is one, and a receiver of what follows.
    pub fn subscribe(&self) -> Subscription {
        let h = self.history();
        let rx = self.events.subscribe();
        let st = self
            .status
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        (h.clone(), st, rx)
    }

    /// True once the final status is published.
    pub fn is_finished(&self) -> bool {
        self.status
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_some()
    }

    /// History records with an index greater than `after`.
    pub fn history_after(&self, after: Option<u64>) -> Vec<(u64, Arc<str>)> {
        self.history()
            .iter()
            .filter(|(k, _)| after.is_none_or(|a| *k > a))
            .cloned()
            .collect()
    }
}

/// The live jobs of this process.
pub struct Hub {
    jobs: Mutex<HashMap<String, Arc<LiveJob>>>,
    capacity: usize,
}

impl Default for Hub {
    fn default() -> Self {
        Self::new(EVENT_CAPACITY)
    }
}

impl Hub {
    /// A hub whose jobs' event channels hold `capacity` messages.
    pub fn new(capacity: usize) -> Self {
        Self {
            jobs: Mutex::new(HashMap::new()),
            capacity,
        }
    }

    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<LiveJob>>> {
        self.jobs.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The live job, if there is one.
    pub fn get(&self, id: &str) -> Option<Arc<LiveJob>> {
        self.map().get(id).cloned()
    }

    /// The live job, created if missing.
    pub fn ensure(&self, id: &str) -> Arc<LiveJob> {
        let cap = self.capacity;
        self.map()
            .entry(id.to_string())
            .or_insert_with(|| Arc::new(LiveJob::with_capacity(cap)))
            .clone()
    }

    /// Forget a finished job (clients still holding it keep their copy).
    pub fn remove(&self, id: &str) {
        self.map().remove(id);
    }
}

/// A new job id: 12 hex digits of milliseconds then 8 random hex digits (sortable, unguessable
/// enough for a job server that has a token for access control).
pub fn new_id() -> String {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    let r = h.finish() as u32;
    format!(
        "{:012x}{:08x}",
        super::store::now_ms() as u64 & 0xffff_ffff_ffff,
        r
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokio::sync::broadcast::error::TryRecvError;

    #[test]
    fn a_lagging_subscriber_finds_every_record_in_the_history() {
        let live = LiveJob::default();
        live.publish_diagnostics(0, "d0".into());
        let (history, status, mut rx) = live.subscribe();
        assert_eq!(history.len(), 1);
        assert!(status.is_none());
        let n = EVENT_CAPACITY as u64 + 50;
        for k in 1..=n {
            live.publish_diagnostics(k, format!("d{k}").into());
        }
        // A re-emitted index (a resumed run) replaces, never duplicates.
        live.publish_diagnostics(3, "d3 again".into());
        assert!(matches!(rx.try_recv(), Err(TryRecvError::Lagged(_))));
        let rest = live.history_after(Some(0));
        assert_eq!(
            rest.iter().map(|r| r.0).collect::<Vec<_>>(),
            (1..=n).collect::<Vec<_>>()
        );
        assert_eq!(&*rest[2].1, "d3 again");
        live.publish_status("done".into());
        let (_, status, _) = live.subscribe();
        assert_eq!(status.as_deref(), Some("done"));
    }
}
