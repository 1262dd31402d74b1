//! Workers: each one an OS thread (never a task of the async runtime) with its own rayon pool.
//! A worker claims a job from the store, builds or restores the simulation, runs it with an
//! observer that stores diagnostics and frames, checkpoints every K steps, renews its lease,
//! publishes to the live hub, and stops within one step when the job is cancelled.

use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use axum::body::Bytes;
use serde_json::{json, Value};

use crate::engine::checkpoint;
use crate::engine::diagnostics::Record;
use crate::engine::frame::Frame;
use crate::engine::run::{run, Control, Observer, Status, Summary};
use crate::engine::{EngineError, Simulation};
use crate::output::{csv_header, csv_line};
use crate::scene::{Boundary, Scene};

use super::frames;
use super::jobs::LiveJob;
use super::store::{DiagRow, Finish, JobRecord, JobStatus};

/// Wakes idle workers when a job is queued.
#[derive(Default)]
pub struct Wake {
    generation: Mutex<u64>,
    cv: Condvar,
}

impl Wake {
    /// Wake every idle worker.
    pub fn notify(&self) {
        let mut g = self.generation.lock().unwrap_or_else(|e| e.into_inner());
        *g += 1;
        self.cv.notify_all();
    }

    /// Wait for a notification or the timeout.
    pub fn wait(&self, timeout: Duration) {
        let g = self.generation.lock().unwrap_or_else(|e| e.into_inner());
        let start = *g;
        let _ = self
            .cv
            .wait_timeout_while(g, timeout, |g| *g == start)
            .map_err(|e| e.into_inner());
    }
}

/// How workers are told to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StopMode {
    /// Keep working.
    Run = 0,
    /// Stop within a step, checkpoint the running job and give it back to the queue.
    Release = 1,
    /// Stop within a step and leave the store as it is, as a crash would (for tests).
    Abandon = 2,
}

/// The shared stop flag.
#[derive(Default)]
pub struct Stop(AtomicU8);

impl Stop {
    /// The current mode.
    pub fn mode(&self) -> StopMode {
        match self.0.load(Ordering::Acquire) {
            0 => StopMode::Run,
            1 => StopMode::Release,
            _ => StopMode::Abandon,
        }
    }

    /// Set the mode.
    pub fn set(&self, m: StopMode) {
        self.0.store(m as u8, Ordering::Release);
    }
}

/// What every worker shares: the handlers' state (store, files, live jobs, metrics,
/// configuration, wake-ups) and the stop flag.
#[derive(Clone)]
pub struct WorkerCtx {
    /// The state the HTTP handlers share.
    pub app: super::AppState,
    /// Stop flag.
    pub stop: Arc<Stop>,
}

impl std::ops::Deref for WorkerCtx {
    type Target = super::AppState;
    fn deref(&self) -> &super::AppState {
        &self.app
    }
}

/// Start worker `k` on its own OS thread.
pub fn spawn(ctx: WorkerCtx, k: usize) -> std::io::Result<std::thread::JoinHandle<()>> {
    let name = format!("worker-{k}-{}", super::jobs::new_id());
    std::thread::Builder::new()
        .name(format!("meniscus-worker-{k}"))
        .spawn(move || worker_loop(ctx, name))
}

fn worker_loop(ctx: WorkerCtx, wid: String) {
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(ctx.config.threads_per_job)
        .thread_name(|i| format!("meniscus-rayon-{i}"))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("meniscus: worker {wid}: no thread pool: {e}");
            return;
        }
    };
    while ctx.stop.mode() == StopMode::Run {
        match ctx.store.claim_next(&wid, ctx.config.lease) {
            Ok(Some(job)) => {
                let id = job.id.clone();
                pool.install(|| run_job(&ctx, &wid, job));
                ctx.metrics.set_rate(&wid, 0.0);
                if ctx.stop.mode() == StopMode::Run {
                    ctx.hub.remove(&id);
                }
            }
            Ok(None) => ctx.wake.wait(Duration::from_millis(500)),
            Err(e) => {
                eprintln!("meniscus: worker {wid}: claim failed: {e}");
                std::thread::sleep(Duration::from_millis(500));
            }
        }
    }
}

/// The `{"type": "diagnostics", "index": K, ...record}` message, keys in the engine's order.
pub fn diagnostics_message(index: u64, record_json: &str) -> String {
    let rest = record_json.trim_start().strip_prefix('{').unwrap_or("}");
    let sep = if rest.trim_start().starts_with('}') {
        ""
    } else {
        ","
    };
    format!("{{\"type\":\"diagnostics\",\"index\":{index}{sep}{rest}")
}

/// The `{"type": "status", ...}` message of a finished job.
pub fn status_message(job: &JobRecord) -> String {
    let head = json!({
        "type": "status",
        "id": job.id,
        "status": job.status.as_str(),
        "reason": job.reason,
        "progress": job.progress,
    });
    super::store::with_raw_summary(head, job.summary.as_deref())
}

/// The stream's meta message: what every frame holds and what the scene looks like.
pub fn meta_message(id: &str, sim: &Simulation) -> String {
    let scene: &Scene = sim.scene();
    let f = Frame::of(sim, 0);
    let fields: Vec<Value> = f
        .fields
        .iter()
        .map(|x| json!({"name": x.name, "components": x.components}))
        .collect();
    let walls: Vec<Value> = scene
        .boundaries
        .sides()
        .iter()
        .filter_map(|(side, b)| match b {
            Boundary::Wall {
                slip,
                contact_angle_deg,
            } => Some(json!({"side": side, "slip": slip, "contact_angle_deg": contact_angle_deg})),
            Boundary::Periodic => None,
        })
        .collect();
    json!({
        "type": "meta",
        "job": id,
        "name": scene.name,
        "particles": sim.parts.n_fluid(),
        "wall_particles": sim.parts.n_wall,
        "fields": fields,
        "phase": f.phase.is_some(),
        "phases": scene.phases,
        "wetting_phase": scene.wetting_phase,
        "surface_tension": scene.surface_tension,
        "domain": {"min": sim.domain.min, "max": sim.domain.max, "periodic": sim.domain.periodic},
        "walls": walls,
        "spacing": scene.spacing,
        "time": {"end": scene.time.end, "output_interval": scene.output_interval()},
        "frame": {"magic": "MNFR", "version": frames::VERSION},
    })
    .to_string()
}

struct JobObserver<'a> {
    ctx: &'a WorkerCtx,
    wid: &'a str,
    id: &'a str,
    live: Arc<LiveJob>,
    store_frames: bool,
    stride: u64,
    stored: usize,
    last_heartbeat: Instant,
    last_live_frame: Instant,
    rate_mark: (Instant, u64),
    last_output: u64,
    shutdown: Option<StopMode>,
    lost: bool,
}

impl JobObserver<'_> {
    fn checkpoint(&self, sim: &Simulation) {
        let bytes = checkpoint::save(sim);
        match self.ctx.files.put_checkpoint(self.id, &bytes) {
            Ok(()) => {
                let _ = self.ctx.store.set_checkpoint(self.id, Some(sim.step));
            }
            Err(e) => eprintln!("meniscus: job {}: checkpoint not written: {e}", self.id),
        }
    }
}

impl Observer for JobObserver<'_> {
    fn output(&mut self, sim: &Simulation, index: u64, record: &Record) -> Result<(), String> {
        let json = serde_json::to_string(record).map_err(|e| format!("diagnostics: {e}"))?;
        let row = DiagRow {
            index,
            columns: csv_header(record),
            csv: csv_line(record),
            record: json,
        };
        self.ctx
            .store
            .put_diagnostics(self.id, &row)
            .map_err(|e| format!("storing diagnostics: {e}"))?;
        self.live
            .publish_diagnostics(index, diagnostics_message(index, &row.record).into());
        let frame = Frame::of(sim, index);
        let bytes = Bytes::from(frames::encode(&frame));
        if self.store_frames && index % self.stride == 0 && self.stored < self.ctx.config.max_frames
        {
            self.ctx
                .files
                .put_frame(self.id, index, &bytes)
                .map_err(|e| format!("storing frame {index}: {e}"))?;
            self.stored += 1;
        }
        self.live.frame.send_replace(Some(bytes));
        self.last_live_frame = Instant::now();
        self.last_output = index;
        Ok(())
    }

    fn step(&mut self, sim: &Simulation) -> Control {
        let m = &self.ctx.metrics;
        m.steps_total.fetch_add(1, Ordering::Relaxed);
        if sim.step % self.ctx.config.checkpoint_every == 0 {
            self.checkpoint(sim);
        }
        let now = Instant::now();
        // Live frames between outputs, at most stream_fps per second (not stored).
        if now.duration_since(self.last_live_frame).as_secs_f64()
            >= 1.0 / self.ctx.config.stream_fps
            && self.live.frame.receiver_count() > 0
        {
            let f = Frame::of(sim, self.last_output);
            self.live
                .frame
                .send_replace(Some(Bytes::from(frames::encode(&f))));
            self.last_live_frame = now;
        }
        if now.duration_since(self.last_heartbeat) >= Duration::from_millis(500) {
            self.last_heartbeat = now;
            let (t0, s0) = self.rate_mark;
            let dt = now.duration_since(t0).as_secs_f64();
            if dt > 0.0 {
                m.set_rate(self.wid, (sim.step.saturating_sub(s0)) as f64 / dt);
            }
            self.rate_mark = (now, sim.step);
            match self.ctx.store.heartbeat(
                self.id,
                self.wid,
                self.ctx.config.lease,
                sim.progress(),
                sim.step,
            ) {
                Ok(hb) => {
                    if !hb.held {
                        self.lost = true;
                        return Control::Stop;
                    }
                    if hb.cancel_requested {
                        self.live.cancel.store(true, Ordering::Release);
                    }
                }
                Err(e) => eprintln!("meniscus: job {}: heartbeat failed: {e}", self.id),
            }
        }
        if self.live.cancel.load(Ordering::Acquire) {
            return Control::Stop;
        }
        match self.ctx.stop.mode() {
            StopMode::Run => Control::Continue,
            mode => {
                // Checkpoint here, between steps: after `run` returns, the engine has already
                // computed its final record, which a resumed run must not see.
                if mode == StopMode::Release {
                    self.checkpoint(sim);
                }
                self.shutdown = Some(mode);
                Control::Stop
            }
        }
    }
}

fn finish(ctx: &WorkerCtx, wid: &str, id: &str, f: Finish) {
    match ctx.store.complete(id, wid, f) {
        Ok(true) => {}
        Ok(false) => {
            eprintln!("meniscus: job {id}: lease lost before completion");
            return;
        }
        Err(e) => {
            eprintln!("meniscus: job {id}: not completed in the store: {e}");
            return;
        }
    }
    let _ = ctx.files.remove_checkpoint(id);
    if let (Some(live), Ok(Some(rec))) = (ctx.hub.get(id), ctx.store.get(id)) {
        live.publish_status(status_message(&rec).into());
    }
}

fn fail(ctx: &WorkerCtx, wid: &str, job: &JobRecord, status: JobStatus, reason: String) {
    finish(
        ctx,
        wid,
        &job.id,
        Finish {
            status,
            summary: None,
            reason: Some(reason),
            progress: job.progress,
            step: job.step,
        },
    );
}

fn engine_status(e: &EngineError) -> JobStatus {
    match e {
        EngineError::Diverged { .. } => JobStatus::Diverged,
        _ => JobStatus::Failed,
    }
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

fn run_job(ctx: &WorkerCtx, wid: &str, job: JobRecord) {
    let id = job.id.as_str();
    let live = ctx.hub.ensure(id);
    if job.cancel_requested {
        live.cancel.store(true, Ordering::Release);
    }
    let scene = match Scene::from_json(&job.scene) {
        Ok(s) => s,
        Err(e) => {
            return fail(
                ctx,
                wid,
                &job,
                JobStatus::Failed,
                format!("stored scene: {e}"),
            )
        }
    };
    // Resume from the checkpoint when there is one.
    let mut resumed = None;
    // The service's own limits (they may exceed the engine's defaults): the scene was
    // accepted against them at submission.
    let limits = ctx.config.scene_limits();
    let restored = match ctx.files.checkpoint(id) {
        Ok(Some(bytes)) => match checkpoint::restore_with_limits(&bytes, &limits) {
            Ok(sim) => {
                resumed = Some(sim.step);
                Some(sim)
            }
            Err(e) => {
                eprintln!("meniscus: job {id}: checkpoint unusable ({e}); starting over");
                None
            }
        },
        Ok(None) => None,
        Err(e) => {
            eprintln!("meniscus: job {id}: checkpoint unreadable ({e}); starting over");
            None
        }
    };
    let built = match restored {
        Some(sim) => Ok(Ok(sim)),
        None => std::panic::catch_unwind(AssertUnwindSafe(|| {
            Simulation::with_limits(&scene, &limits)
        })),
    };
    let mut sim = match built {
        Ok(Ok(sim)) => sim,
        Ok(Err(e)) => return fail(ctx, wid, &job, engine_status(&e), e.to_string()),
        Err(p) => {
            return fail(
                ctx,
                wid,
                &job,
                JobStatus::Failed,
                format!(
                    "engine panicked while building the simulation: {}",
                    panic_text(&*p)
                ),
            )
        }
    };
    match resumed {
        Some(step) => {
            let _ = ctx.store.set_resumed(id, step);
            if let Ok(rows) = ctx.store.diagnostics(id) {
                live.seed_history(
                    rows.into_iter()
                        .filter(|r| r.index < sim.next_output)
                        .map(|r| (r.index, diagnostics_message(r.index, &r.record).into()))
                        .collect(),
                );
            }
        }
        None => {
            let _ = ctx.files.remove_frames_from(id, 0);
        }
    }
    let meta = meta_message(id, &sim);
    let _ = ctx.store.set_meta(id, &meta);
    live.meta.send_replace(Some(meta.into()));
    let interval = scene.output_interval();
    let outputs = if interval > 0.0 {
        (scene.time.end / interval).ceil() as u64 + 1
    } else {
        1
    };
    let max_frames = ctx.config.max_frames as u64;
    let stride = outputs.div_ceil(max_frames).max(1);
    let now = Instant::now();
    let mut obs = JobObserver {
        ctx,
        wid,
        id,
        live: live.clone(),
        store_frames: scene.output.frames,
        stride,
        stored: ctx.files.frame_indices(id).map_or(0, |v| v.len()),
        last_heartbeat: now,
        last_live_frame: now,
        rate_mark: (now, sim.step),
        last_output: sim.next_output.saturating_sub(1),
        shutdown: None,
        lost: false,
    };
    let result = std::panic::catch_unwind(AssertUnwindSafe(|| run(&mut sim, &mut obs)));
    let summary: Summary = match result {
        Ok(s) => s,
        Err(p) => {
            return fail(
                ctx,
                wid,
                &job,
                JobStatus::Failed,
                format!("engine panicked: {}", panic_text(&*p)),
            )
        }
    };
    if obs.lost {
        eprintln!("meniscus: job {id}: lease lost; another worker owns it");
        return;
    }
    if summary.status == Status::Cancelled {
        match obs.shutdown {
            Some(StopMode::Release) => {
                let _ = ctx.store.release(id, wid);
                return;
            }
            Some(_) => return,
            None => {}
        }
    }
    let status = match summary.status {
        Status::Completed => JobStatus::Completed,
        Status::Diverged => JobStatus::Diverged,
        Status::Cancelled => JobStatus::Cancelled,
        Status::Failed => JobStatus::Failed,
    };
    finish(
        ctx,
        wid,
        id,
        Finish {
            status,
            summary: serde_json::to_string(&summary).ok(),
            reason: summary.reason.clone(),
            progress: sim.progress(),
            step: sim.step,
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_message_keeps_the_record() {
        let m = diagnostics_message(3, "{\"time\":0.5,\"step\":2}");
        assert_eq!(
            m,
            "{\"type\":\"diagnostics\",\"index\":3,\"time\":0.5,\"step\":2}"
        );
        let v: Value = serde_json::from_str(&diagnostics_message(0, "{}")).expect("json");
        assert_eq!(v["index"], 0);
    }
}
