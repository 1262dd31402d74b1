//! The simulation service: an HTTP + WebSocket job server with an embedded SQLite store.
//!
//! Modules: [`config`] (flags and environment), [`store`] (the [`store::JobStore`] trait and its
//! claim/lease protocol) with [`sqlite`], [`jobs`] (live channels of running jobs), [`worker`]
//! (OS threads that run the engine), [`frames`] (binary frames and job files), [`http`] (the
//! router and its route table), [`stream`] (the WebSocket), [`metrics`] and [`web`] (the page).
//! Nothing here does numerics: the engine is reached through its public API only.

pub mod config;
pub mod error;
pub mod frames;
pub mod http;
pub mod jobs;
pub mod metrics;
pub mod sqlite;
pub mod store;
pub mod stream;
pub mod web;
pub mod worker;

use std::net::SocketAddr;
use std::sync::Arc;

use tokio_util::sync::CancellationToken;

pub use config::Config;
pub use error::{ApiError, ServiceError, StoreError};
pub use http::ROUTES;

use frames::FileStore;
use jobs::Hub;
use metrics::Metrics;
use sqlite::SqliteStore;
use store::JobStore;
use worker::{Stop, StopMode, Wake, WorkerCtx};

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    /// Job records.
    pub store: Arc<dyn JobStore>,
    /// Frames and checkpoints.
    pub files: FileStore,
    /// Live jobs.
    pub hub: Arc<Hub>,
    /// Counters.
    pub metrics: Arc<Metrics>,
    /// Configuration.
    pub config: Arc<Config>,
    /// Wakes the workers.
    pub wake: Arc<Wake>,
    /// Cancelled at shutdown.
    pub shutdown: CancellationToken,
}

/// A running service.
pub struct Server {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// Its shared state (for tests).
    pub state: AppState,
    stop: Arc<Stop>,
    workers: Vec<std::thread::JoinHandle<()>>,
    http: tokio::task::JoinHandle<()>,
}

/// Open the data directory, start the workers and listen. Returns once the socket is bound.
pub async fn start(config: Config) -> Result<Server, ServiceError> {
    let config = config.validated()?;
    let dir = config.data_dir.clone();
    std::fs::create_dir_all(&dir).map_err(|e| ServiceError::Io(dir.display().to_string(), e))?;
    let store = SqliteStore::open(&dir.join("meniscus.sqlite"))?;
    // One process owns an SQLite data directory: whatever was running when it stopped resumes.
    let requeued = store.requeue_running()?;
    if requeued > 0 {
        eprintln!("meniscus: {requeued} interrupted job(s) back in the queue");
    }
    let store: Arc<dyn JobStore> = Arc::new(store);
    let files = FileStore::new(&dir).map_err(|e| ServiceError::Io(dir.display().to_string(), e))?;
    let hub = Arc::new(Hub::new(config.event_capacity));
    for job in store.unfinished()? {
        hub.ensure(&job.id);
    }
    let config = Arc::new(config);
    let state = AppState {
        store: store.clone(),
        files: files.clone(),
        hub: hub.clone(),
        metrics: Arc::new(Metrics::default()),
        config: config.clone(),
        wake: Arc::new(Wake::default()),
        shutdown: CancellationToken::new(),
    };
    let listener = tokio::net::TcpListener::bind(config.addr)
        .await
        .map_err(|e| ServiceError::Io(format!("binding {}", config.addr), e))?;
    let addr = listener
        .local_addr()
        .map_err(|e| ServiceError::Io("local address".into(), e))?;
    let stop = Arc::new(Stop::default());
    let ctx = WorkerCtx {
        app: state.clone(),
        stop: stop.clone(),
    };
    let mut workers = Vec::with_capacity(config.workers);
    for k in 0..config.workers {
        workers.push(
            worker::spawn(ctx.clone(), k)
                .map_err(|e| ServiceError::Io("worker thread".into(), e))?,
        );
    }
    let app = http::router(state.clone());
    let token = state.shutdown.clone();
    let http = tokio::spawn(async move {
        let served = axum::serve(listener, app)
            .with_graceful_shutdown(token.cancelled_owned())
            .await;
        if let Err(e) = served {
            eprintln!("meniscus: server error: {e}");
        }
    });
    Ok(Server {
        addr,
        state,
        stop,
        workers,
        http,
    })
}

impl Server {
    async fn stop_with(self, mode: StopMode) {
        self.stop.set(mode);
        self.state.wake.notify();
        self.state.shutdown.cancel();
        let _ = self.http.await;
        let workers = self.workers;
        let _ = tokio::task::spawn_blocking(move || {
            for w in workers {
                let _ = w.join();
            }
        })
        .await;
    }

    /// Stop: running jobs are checkpointed and go back to the queue, sockets are closed.
    pub async fn shutdown(self) {
        self.stop_with(StopMode::Release).await;
    }

    /// Stop as a crash would: running jobs stay `running` in the store with their last periodic
    /// checkpoint (for tests of the recovery).
    pub async fn crash(self) {
        self.stop_with(StopMode::Abandon).await;
    }
}

/// `meniscus serve`: run until Ctrl-C or SIGTERM.
pub async fn serve(config: Config) -> Result<(), ServiceError> {
    let server = start(config).await?;
    eprintln!(
        "meniscus: serving on http://{} (data in {}, {} worker(s))",
        server.addr,
        server.state.config.data_dir.display(),
        server.state.config.workers
    );
    shutdown_signal().await;
    eprintln!("meniscus: shutting down");
    server.shutdown().await;
    Ok(())
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
