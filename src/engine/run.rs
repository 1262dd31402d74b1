//! Running a simulation to its end time: output records at fixed simulated times, progress and
//! cancellation between steps through an [`Observer`], and the run summary.

use std::time::Instant;

use serde::Serialize;

use super::diagnostics::{record, CaseValues, Record};
use super::{EngineError, Simulation};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Reached the end time.
    Completed,
    /// A guard tripped.
    Diverged,
    /// Stopped on request.
    Cancelled,
    /// Could not run (e.g. an output could not be written).
    Failed,
}

impl Status {
    /// The status word.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Diverged => "diverged",
            Status::Cancelled => "cancelled",
            Status::Failed => "failed",
        }
    }
}

/// What an observer tells the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop now (cancelled).
    Stop,
}

/// Receives what a run produces. `Send`, because the run moves to a worker of the rayon pool
/// when it is called from outside one ([`super::simulation::on_pool`]).
pub trait Observer: Send {
    /// An output record (at t = 0 and every output interval); the state is the one recorded.
    fn output(&mut self, sim: &Simulation, index: u64, record: &Record) -> Result<(), String>;
    /// After every step: progress and cancellation.
    fn step(&mut self, _sim: &Simulation) -> Control {
        Control::Continue
    }
}

/// The run summary (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scene name.
    pub name: String,
    /// How it ended.
    pub status: Status,
    /// Why, when not completed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub time: f64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// CPU seconds of the process (user + system) during the run, where the OS reports it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// Fluid particles at the end.
    pub particles: usize,
    /// Wall particles.
    pub wall_particles: usize,
    /// Pipeline stages that ran.
    pub stages: Vec<&'static str>,
    /// Seconds per stage.
    pub stage_seconds: serde_json::Map<String, serde_json::Value>,
    /// Pressure discretisation.
    pub pressure_scheme: &'static str,
    /// Solver totals.
    pub solver: serde_json::Value,
    /// Final diagnostics; with contact angles, also `contact_angle_deg` = {left, right, fit}.
    #[serde(rename = "final", serialize_with = "serialize_final")]
    pub final_: Record,
    /// Exact values of a validation case.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analytic: Option<Record>,
    /// Errors against them: relative, except contact angles (degrees, measured minus exact)
    /// and a container's meniscus depth (a fraction of the box width).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub errors: Option<Record>,
    /// What makes a completed run's numbers doubtful (`engine::quality`); absent when none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<super::quality::Warning>,
}

/// The final record's numbers, plus the contact angles grouped as `contact_angle_deg: {left,
/// right, fit}` when the record has them: the circle fit's (`fit` "circle"), or under gravity,
/// where a drop or meniscus is no circle, the exact profile's fitted to each half by the case
/// (drop-shape analysis, `contact_angle_profile_*`; `fit` "profile").
fn serialize_final<S: serde::Serializer>(r: &Record, s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let num = |v: f64| v.is_finite().then_some(v);
    let profile = (
        r.get("contact_angle_profile_left"),
        r.get("contact_angle_profile_right"),
    );
    let (angles, fit) = match profile {
        (Some(l), Some(rt)) if l.is_finite() && rt.is_finite() => ((Some(l), Some(rt)), "profile"),
        _ => (
            (r.get("contact_angle_left"), r.get("contact_angle_right")),
            "circle",
        ),
    };
    let mut m = s.serialize_map(None)?;
    for (k, v) in &r.values {
        m.serialize_entry(k, &num(*v))?;
    }
    if let (Some(l), Some(rt)) = angles {
        let mut o = serde_json::Map::new();
        o.insert("left".into(), serde_json::json!(num(l)));
        o.insert("right".into(), serde_json::json!(num(rt)));
        o.insert("fit".into(), serde_json::json!(fit));
        m.serialize_entry("contact_angle_deg", &o)?;
    }
    m.end()
}

/// CPU seconds of this process (Linux /proc; None elsewhere).
pub fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ut: f64 = f.get(11)?.parse().ok()?;
    let st: f64 = f.get(12)?.parse().ok()?;
    Some((ut + st) / 100.0)
}

/// Run `sim` from its current state to the end time, on a worker of the rayon pool
/// ([`super::simulation::on_pool`]).
pub fn run(sim: &mut Simulation, obs: &mut dyn Observer) -> Summary {
    super::simulation::on_pool(|| run_here(sim, obs))
}

fn run_here(sim: &mut Simulation, obs: &mut dyn Observer) -> Summary {
    let t0 = Instant::now();
    let cpu0 = process_cpu_seconds();
    let mut status = Status::Completed;
    let mut reason = None;
    let mut last: Option<(Record, CaseValues)> = None;
    fn emit(
        sim: &mut Simulation,
        obs: &mut dyn Observer,
        last: &mut Option<(Record, CaseValues)>,
    ) -> Result<(), String> {
        let (rec, cv) = record(sim);
        let mut quality = std::mem::take(&mut sim.quality);
        quality.observe(sim, &rec);
        sim.quality = quality;
        let k = sim.next_output;
        obs.output(sim, k, &rec)?;
        sim.next_output += 1;
        *last = Some((rec, cv));
        Ok(())
    }
    if sim.next_output == 0 {
        if let Err(e) = emit(sim, obs, &mut last) {
            status = Status::Failed;
            reason = Some(e);
        }
    }
    while status == Status::Completed && !sim.finished() {
        match sim.step() {
            Ok(_) => {}
            Err(e) => {
                status = match e {
                    EngineError::Diverged { .. } => Status::Diverged,
                    _ => Status::Failed,
                };
                reason = Some(e.to_string());
                break;
            }
        }
        let t_out = sim.output_time(sim.next_output);
        if sim.time >= t_out * (1.0 - 1e-12) || sim.finished() {
            if let Err(e) = emit(sim, obs, &mut last) {
                status = Status::Failed;
                reason = Some(e);
                break;
            }
        }
        if obs.step(sim) == Control::Stop {
            status = Status::Cancelled;
            reason = Some("cancelled on request".into());
            break;
        }
    }
    let (final_, cv) = match last {
        Some((r, cv)) if status == Status::Completed => (r, cv),
        _ => {
            // The final record of an interrupted run must not change the state (a checkpoint
            // taken afterwards resumes exactly): keep the case history as it was.
            let len = sim.history.len();
            let r = record(sim);
            sim.history.truncate(len);
            r
        }
    };
    let cpu = match (cpu0, process_cpu_seconds()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let mut stage_seconds = serde_json::Map::new();
    for (k, v) in sim.stage_seconds() {
        stage_seconds.insert(k.to_string(), serde_json::json!(v));
    }
    let has_case = sim.scene().case.is_some();
    Summary {
        name: sim.scene().name.clone(),
        status,
        reason,
        steps: sim.step,
        time: sim.time,
        wall_seconds: t0.elapsed().as_secs_f64(),
        cpu_seconds: cpu,
        particles: sim.parts.n_fluid(),
        wall_particles: sim.parts.n_wall,
        stages: sim.stages().to_vec(),
        stage_seconds,
        pressure_scheme: match sim.scene().scheme.pressure {
            crate::scene::PressureScheme::Compatible => "compatible",
            crate::scene::PressureScheme::Classic => "classic",
        },
        solver: serde_json::json!({
            "pressure_iterations_total": sim.totals.pressure_iterations,
            "pressure_iterations_max": sim.totals.pressure_iterations_max,
            "pressure_iterations_mean": sim.totals.pressure_iterations as f64 / sim.step.max(1) as f64,
            "pressure_factorisations": sim.factorisations(),
            "viscous_iterations_total": sim.totals.viscous_iterations,
            "particles_filled": sim.totals.filled,
            "particles_merged": sim.totals.merged,
            "phi_reinitialisations": sim.totals.reinitialisations,
            "projection_retries": sim.totals.projection_retries,
        }),
        final_,
        analytic: has_case.then_some(cv.analytic),
        errors: has_case.then_some(cv.errors),
        warnings: sim.quality.warnings(),
    }
}

/// The summary of a run that could not start (e.g. the initial pressure solve failed).
pub fn not_started(scene: &crate::scene::Scene, err: &EngineError) -> Summary {
    let status = match err {
        EngineError::Diverged { .. } => Status::Diverged,
        _ => Status::Failed,
    };
    Summary {
        name: scene.name.clone(),
        status,
        reason: Some(err.to_string()),
        steps: 0,
        time: 0.0,
        wall_seconds: 0.0,
        cpu_seconds: None,
        particles: 0,
        wall_particles: 0,
        stages: Vec::new(),
        stage_seconds: serde_json::Map::new(),
        pressure_scheme: match scene.scheme.pressure {
            crate::scene::PressureScheme::Compatible => "compatible",
            crate::scene::PressureScheme::Classic => "classic",
        },
        solver: serde_json::json!({}),
        final_: Record::default(),
        analytic: None,
        errors: None,
        warnings: Vec::new(),
    }
}
