//! Service configuration: defaults, overridden by `MENISCUS_*` environment variables, overridden
//! by command-line flags (in `main`).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use super::error::ServiceError;

/// Everything the service needs to start.
#[derive(Debug, Clone)]
pub struct Config {
    /// Listen address (`MENISCUS_ADDR`, default 127.0.0.1:8080).
    pub addr: SocketAddr,
    /// Directory of the database, frames and checkpoints (`MENISCUS_DATA_DIR`).
    pub data_dir: PathBuf,
    /// Jobs that run at once, one OS thread each (`MENISCUS_WORKERS`, default 1).
    pub workers: usize,
    /// Bearer token required on `/api/v1` when set (`MENISCUS_TOKEN`).
    pub token: Option<String>,
    /// Largest request body in bytes (`MENISCUS_MAX_BODY_BYTES`, default 1 MiB).
    pub max_body_bytes: usize,
    /// Largest particle count of a job (`MENISCUS_MAX_PARTICLES`, default 200 000).
    pub max_particles: usize,
    /// Largest number of output records of a job (`MENISCUS_MAX_OUTPUTS`, default 10 000).
    pub max_outputs: usize,
    /// Largest number of queued jobs (`MENISCUS_MAX_QUEUED`, default 64).
    pub max_queued: usize,
    /// Largest number of frames stored per job (`MENISCUS_MAX_FRAMES`, default 200); a job with
    /// more outputs stores every k-th frame.
    pub max_frames: usize,
    /// Largest rate of frames sent to one socket client per second (`MENISCUS_STREAM_FPS`,
    /// default 20).
    pub stream_fps: f64,
    /// Steps between checkpoints (`MENISCUS_CHECKPOINT_EVERY`, default 50).
    pub checkpoint_every: u64,
    /// Lease a worker holds on a claimed job, renewed by its heartbeat (default 30 s).
    pub lease: Duration,
    /// Messages a job's event channel holds for a slow socket client before it has to catch up
    /// from the history (default 256).
    pub event_capacity: usize,
    /// Rayon threads per job (`MENISCUS_THREADS_PER_JOB`, default cores / workers, at least 1).
    pub threads_per_job: usize,
    /// Directory of the validation report served at `/api/v1/report` (`MENISCUS_REPORT_DIR`,
    /// default `DATA_DIR/report`; write it with `meniscus validate --out DIR`).
    pub report_dir: Option<PathBuf>,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            data_dir: PathBuf::from("./meniscus-data"),
            workers: 1,
            token: None,
            max_body_bytes: 1 << 20,
            max_particles: 200_000,
            max_outputs: 10_000,
            max_queued: 64,
            max_frames: 200,
            stream_fps: 20.0,
            checkpoint_every: 50,
            lease: Duration::from_secs(30),
            event_capacity: super::jobs::EVENT_CAPACITY,
            threads_per_job: 0,
            report_dir: None,
        }
    }
}

fn env_parse<T: std::str::FromStr>(name: &str) -> Result<Option<T>, ServiceError> {
    match std::env::var(name) {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse::<T>()
            .map(Some)
            .map_err(|_| ServiceError::Config(format!("{name}={v} does not parse"))),
        _ => Ok(None),
    }
}

impl Config {
    /// Defaults overridden by the `MENISCUS_*` environment variables.
    pub fn from_env() -> Result<Self, ServiceError> {
        let mut c = Config::default();
        if let Some(v) = env_parse("MENISCUS_ADDR")? {
            c.addr = v;
        }
        if let Some(v) = env_parse::<String>("MENISCUS_DATA_DIR")? {
            c.data_dir = PathBuf::from(v);
        }
        if let Some(v) = env_parse("MENISCUS_WORKERS")? {
            c.workers = v;
        }
        c.token = std::env::var("MENISCUS_TOKEN")
            .ok()
            .filter(|t| !t.is_empty());
        if let Some(v) = env_parse("MENISCUS_MAX_BODY_BYTES")? {
            c.max_body_bytes = v;
        }
        if let Some(v) = env_parse("MENISCUS_MAX_PARTICLES")? {
            c.max_particles = v;
        }
        if let Some(v) = env_parse("MENISCUS_MAX_OUTPUTS")? {
            c.max_outputs = v;
        }
        if let Some(v) = env_parse("MENISCUS_MAX_QUEUED")? {
            c.max_queued = v;
        }
        if let Some(v) = env_parse("MENISCUS_MAX_FRAMES")? {
            c.max_frames = v;
        }
        if let Some(v) = env_parse("MENISCUS_STREAM_FPS")? {
            c.stream_fps = v;
        }
        if let Some(v) = env_parse("MENISCUS_CHECKPOINT_EVERY")? {
            c.checkpoint_every = v;
        }
        if let Some(v) = env_parse("MENISCUS_THREADS_PER_JOB")? {
            c.threads_per_job = v;
        }
        if let Some(v) = env_parse::<String>("MENISCUS_REPORT_DIR")? {
            c.report_dir = Some(PathBuf::from(v));
        }
        Ok(c)
    }

    /// Check the values and fill in derived ones.
    pub fn validated(mut self) -> Result<Self, ServiceError> {
        if self.workers == 0 || self.workers > 256 {
            return Err(ServiceError::Config(format!(
                "workers must be in 1..=256, got {}",
                self.workers
            )));
        }
        if !(self.stream_fps.is_finite() && self.stream_fps >= super::stream::MIN_FPS) {
            return Err(ServiceError::Config(format!(
                "stream_fps must be a number of at least {}",
                super::stream::MIN_FPS
            )));
        }
        if self.max_body_bytes == 0 || self.max_frames == 0 || self.checkpoint_every == 0 {
            return Err(ServiceError::Config(
                "max_body_bytes, max_frames and checkpoint_every must be positive".into(),
            ));
        }
        if self.threads_per_job == 0 {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            self.threads_per_job = (cores / self.workers).max(1);
        }
        Ok(self)
    }

    /// Where the validation report is read from: `report_dir`, else `DATA_DIR/report`.
    pub fn report_dir(&self) -> PathBuf {
        self.report_dir
            .clone()
            .unwrap_or_else(|| self.data_dir.join("report"))
    }

    /// The scene limits of a job.
    pub fn scene_limits(&self) -> crate::scene::Limits {
        crate::scene::Limits {
            max_particles: self.max_particles,
            max_outputs: self.max_outputs,
        }
    }
}
