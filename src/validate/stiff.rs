//! The stability map (`meniscus validate --suite stiff`, issue #7): existing presets run one
//! factor at a time around base cases (contact angle, Ohnesorge, Bond and Laplace numbers,
//! resolution, surface tension in SI water/air units) plus a 4 x 4 map of density ratio
//! against viscosity ratio. Every case is a preset and a parameter set, so it runs as
//! `meniscus preset NAME --set ...` too. For each run: completed or not (with the engine's
//! reason), steps, which time-step limit set the step most often, the smallest and median dt,
//! the largest kinetic energy and speed, and the errors where an exact answer exists.
//!
//! Nothing here tunes a case to make it pass: the parameters follow from the ranges of the
//! issue, and a run that diverges is reported with its reason.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::report::{Plot, Provenance};
use super::svg::{self, PlotSpec, Series};
use super::{metric_value, ValidateError};
use crate::engine::diagnostics::Record;
use crate::engine::run::{not_started, process_cpu_seconds, run, Control, Observer, Status};
use crate::engine::Simulation;
use crate::scene::{presets, validate_scene, Limits};

/// Version of the stability report format.
pub const FORMAT: u32 = 1;

/// Steps after which a run is stopped and reported as `step_cap` (the time step collapsed):
/// about 10 times the steps of the longest case when dt stays at its capillary limit.
pub const STEP_CAP: u64 = 6000;

/// One case of the stability suite.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffCase {
    /// Case id (`map-rho100-mu10`, `theta-165`, ...).
    pub id: String,
    /// The sweep it belongs to (`density-viscosity`, `theta`, `ohnesorge`, `bond`,
    /// `radius`, `sigma`, `water-air`).
    pub group: String,
    /// What the sweep varies, with its unit.
    pub factor: String,
    /// Its value (the density ratio on the map).
    pub value: f64,
    /// The viscosity ratio on the map.
    pub value2: Option<f64>,
    /// One line.
    pub title: String,
    /// Preset name.
    pub preset: String,
    /// Preset parameters (and dotted scene paths), resolution included.
    pub params: BTreeMap<String, Value>,
    /// Error keys of the summary shown in the table, the first plotted (`contact_angle` is the
    /// worse side).
    pub error_keys: Vec<String>,
}

impl StiffCase {
    /// The command that prints this case's scene.
    pub fn command(&self) -> String {
        let mut s = format!("meniscus preset {}", self.preset);
        for (k, v) in &self.params {
            let _ = write!(s, " --set {k}={v}");
        }
        s
    }
}

fn params(p: &[(&str, Value)]) -> BTreeMap<String, Value> {
    p.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
}

/// A parameter value: an integer when it is one, else rounded to 7 significant digits (the
/// printed commands stay readable; the run uses exactly what is printed).
fn num(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        json!(v as i64)
    } else {
        json!(format!("{v:.6e}").parse::<f64>().unwrap_or(v))
    }
}

fn keys(k: &[&str]) -> Vec<String> {
    k.iter().map(|s| s.to_string()).collect()
}

/// A number as a compact id part (`0.001`, `10`, `1e-4` stays `0.0001`).
fn id_num(v: f64) -> String {
    let s = format!("{v}");
    s.trim_end_matches(".0").to_string()
}

/// The density ratios and viscosity ratios of the map (drop over outer fluid).
pub const MAP_RATIOS: [f64; 4] = [1.0, 10.0, 100.0, 1000.0];
/// Contact angles of the theta sweep (deg).
pub const THETAS: [f64; 7] = [5.0, 15.0, 30.0, 90.0, 150.0, 165.0, 175.0];
/// Ohnesorge numbers of the oscillating-drop sweep.
pub const OHNESORGE: [f64; 5] = [1e-3, 1e-2, 0.1, 1.0, 10.0];
/// Bond numbers of the sessile sweep.
pub const BONDS: [f64; 4] = [0.0, 1.0, 10.0, 100.0];
/// Drop radii in particles (R / dx) of the static-drop sweep. It stops at 40: R/dx = 80 (the
/// box 4 R wide, 101761 particles) costs about 100 CPU s to set up and 2 to 11 CPU s per step
/// on the reference machine, over the suite's budget even for 1 viscous time (about 70 steps).
pub const RADII: [f64; 4] = [4.0, 10.0, 20.0, 40.0];
/// Surface tensions (N/m) of the SI water/air static drop (0.072 is water/air).
pub const SIGMAS: [f64; 6] = [1e-4, 1e-3, 1e-2, 0.072, 1.0, 10.0];

/// Water and air (SI): densities (kg/m^3), viscosities (Pa s), surface tension (N/m), drop
/// radius (m), gravity (m/s^2).
const WATER: (f64, f64, f64, f64, f64, f64, f64) = (1000.0, 1.2, 1e-3, 1.8e-5, 0.072, 1e-3, 9.81);

/// The static-drop preset's default viscosity (La = 12000 with R = 0.25, sigma = 1, rho = 1).
const STATIC_MU: f64 = 6.454972e-3;

/// The case list.
pub fn stiff_cases() -> Vec<StiffCase> {
    let mut v = Vec::new();
    // 1. Density ratio x viscosity ratio: static drops, the drop (R = 0.25, sigma = 1, rho = 1,
    // La = 12000) fixed, the outer fluid lighter and less viscous; 2 capillary times
    // sqrt(rho_in R^3 / sigma) = 0.25 s, i.e. 154.9 viscous times mu_in R / sigma.
    let (r, sigma) = (0.25f64, 1.0f64);
    let t_cap = (r.powi(3) / sigma).sqrt();
    let vt_map = 2.0 * t_cap / (STATIC_MU * r / sigma);
    for &dr in &MAP_RATIOS {
        for &mr in &MAP_RATIOS {
            v.push(StiffCase {
                id: format!("map-rho{}-mu{}", id_num(dr), id_num(mr)),
                group: "density-viscosity".into(),
                factor: "density ratio x viscosity ratio (drop / outer)".into(),
                value: dr,
                value2: Some(mr),
                title: format!("Static drop R/dx = 10, rho_in/rho_out = {dr}, mu_in/mu_out = {mr}, 2 capillary times"),
                preset: "static-drop".into(),
                params: params(&[
                    ("resolution", num(10.0)),
                    ("density_out", num(1.0 / dr)),
                    ("viscosity_out", num(STATIC_MU / mr)),
                    ("viscous_times", num((vt_map * 10.0).round() / 10.0)),
                ]),
                error_keys: keys(&["pressure_jump", "capillary_number"]),
            });
        }
    }
    // 2. Contact angle: sessile drops from a half-disc, no gravity, equal densities, R0/dx = 8,
    // 20 reference times: run to rest as the validation's sessile-settled cases are (at 3 the
    // drops at 5..30 and 150..175 deg were all still moving, so their errors were a transient's).
    for &theta in &THETAS {
        v.push(StiffCase {
            id: format!("theta-{}", id_num(theta)),
            group: "theta".into(),
            factor: "contact angle theta (deg)".into(),
            value: theta,
            value2: None,
            title: format!("Sessile drop, theta = {theta} deg, R0/dx = 8, equal densities, no gravity, 20 reference times"),
            preset: "sessile-drop".into(),
            params: params(&[
                ("theta", num(theta)),
                ("resolution", num(8.0)),
                ("end_times", num(20.0)),
            ]),
            error_keys: keys(&["contact_angle", "height", "base_width"]),
        });
    }
    // 3. Ohnesorge number Oh = mu / sqrt(rho sigma R): mode-2 oscillating drop (R = 0.2,
    // sigma = 1, rho = 1, 5 % shape start), nu = Oh sqrt(sigma R / rho), 1.1 periods.
    for &oh in &OHNESORGE {
        let nu = oh * (1.0f64 * 0.2 / 1.0).sqrt();
        v.push(StiffCase {
            id: format!("oh-{}", id_num(oh)),
            group: "ohnesorge".into(),
            factor: "Ohnesorge number mu / sqrt(rho sigma R)".into(),
            value: oh,
            value2: None,
            title: format!("Oscillating drop, Oh = {oh}, R/dx = 8, 5 % mode-2 start, 1.1 inviscid periods (errors against the inviscid period and the viscous mode in the box)"),
            preset: "oscillating-drop".into(),
            params: params(&[
                ("resolution", num(8.0)),
                ("v0", num(0.0)),
                ("amplitude", num(0.05)),
                ("periods", num(1.1)),
                ("kinematic_viscosity", num(nu)),
            ]),
            error_keys: keys(&["period", "period_viscous_box"]),
        });
    }
    // 4. Bond number: sessile drop at 90 deg, density ratio 10, gravity towards the wall.
    for &bo in &BONDS {
        v.push(StiffCase {
            id: format!("bond-{}", id_num(bo)),
            group: "bond".into(),
            factor: "Bond number (rho_in - rho_out) g R0^2 / sigma".into(),
            value: bo,
            value2: None,
            title: format!("Sessile drop, theta = 90 deg, Bond {bo}, density ratio 10, R0/dx = 8, 3 reference times"),
            preset: "sessile-drop".into(),
            params: params(&[
                ("theta", num(90.0)),
                ("bond", num(bo)),
                ("density_out", num(0.1)),
                ("resolution", num(8.0)),
                ("end_times", num(3.0)),
            ]),
            error_keys: keys(&["height", "base_width"]),
        });
    }
    // 5. Drop radius in particles: the static-drop preset at its defaults (10 viscous times,
    // as in the validation report).
    for &res in &RADII {
        let p = params(&[("resolution", num(res))]);
        let title = format!("Static drop, R/dx = {res}, preset defaults (equal densities, La = 12000), 10 viscous times");
        v.push(StiffCase {
            id: format!("radius-{}", id_num(res)),
            group: "radius".into(),
            factor: "drop radius R / dx (particles)".into(),
            value: res,
            value2: None,
            title,
            preset: "static-drop".into(),
            params: p,
            error_keys: keys(&["pressure_jump", "capillary_number"]),
        });
    }
    // 6. Surface tension in SI water/air units: a 1 mm water drop in air, R/dx = 10,
    // 2 capillary times sqrt(rho_in R^3 / sigma).
    let (rho_w, rho_a, mu_w, mu_a, sigma_w, r_w, g) = WATER;
    for &s in &SIGMAS {
        let t_cap = (rho_w * r_w.powi(3) / s).sqrt();
        let vt = 2.0 * t_cap / (mu_w * r_w / s);
        v.push(StiffCase {
            id: format!("sigma-{}", id_num(s)),
            group: "sigma".into(),
            factor: "surface tension sigma (N/m), water/air, R = 1 mm".into(),
            value: s,
            value2: None,
            title: format!(
                "Static water drop in air, R = 1 mm, sigma = {s} N/m, R/dx = 10, 2 capillary times"
            ),
            preset: "static-drop".into(),
            params: params(&[
                ("resolution", num(10.0)),
                ("radius", num(r_w)),
                ("sigma", num(s)),
                ("density_in", num(rho_w)),
                ("density_out", num(rho_a)),
                ("viscosity_in", num(mu_w)),
                ("viscosity_out", num(mu_a)),
                ("viscous_times", num((vt * 10.0).round() / 10.0)),
            ]),
            error_keys: keys(&["pressure_jump", "capillary_number"]),
        });
    }
    // 7. The water/air goal: sessile water drops in air (R0 = 1 mm, sigma = 0.072) at
    // 30, 90, 150 deg without gravity, and at 90 deg with g = 9.81 m/s^2.
    let water = |theta: f64, bond: f64| {
        params(&[
            ("theta", num(theta)),
            ("bond", num(bond)),
            ("radius", num(r_w)),
            ("sigma", num(sigma_w)),
            ("density_in", num(rho_w)),
            ("density_out", num(rho_a)),
            ("viscosity_in", num(mu_w)),
            ("viscosity_out", num(mu_a)),
            ("resolution", num(8.0)),
            ("end_times", num(3.0)),
        ])
    };
    for theta in [30.0, 90.0, 150.0] {
        v.push(StiffCase {
            id: format!("water-sessile-{}", id_num(theta)),
            group: "water-air".into(),
            factor: "contact angle theta (deg), water/air".into(),
            value: theta,
            value2: None,
            title: format!("Sessile water drop in air, R0 = 1 mm, theta = {theta} deg, no gravity, R0/dx = 8, 3 reference times"),
            preset: "sessile-drop".into(),
            params: water(theta, 0.0),
            error_keys: keys(&["contact_angle", "height", "base_width"]),
        });
    }
    let bond_w = (rho_w - rho_a) * g * r_w * r_w / sigma_w;
    v.push(StiffCase {
        id: "water-gravity".into(),
        group: "water-air".into(),
        factor: "contact angle theta (deg), water/air".into(),
        value: 90.0,
        value2: None,
        title: format!("Sessile water drop in air with gravity 9.81 m/s^2 (Bond {bond_w:.4}), R0 = 1 mm, theta = 90 deg, R0/dx = 8, 3 reference times"),
        preset: "sessile-drop".into(),
        params: water(90.0, (bond_w * 1e5).round() / 1e5),
        error_keys: keys(&["height", "base_width"]),
    });
    v
}

/// Put the runs of `other` into `into`: a run replaces the one of the same id, and the runs
/// end up in case-list order (unknown ids last); CPU and wall totals add up. For a suite
/// interrupted part-way and finished with the remaining cases.
pub fn merge(into: &mut StabilityReport, other: StabilityReport) {
    for r in other.runs {
        if let Some(old) = into.runs.iter().position(|o| o.id == r.id) {
            let o = into.runs.remove(old);
            into.total_cpu_seconds -= o.cpu_seconds.unwrap_or(0.0);
            into.run.total_wall_seconds -= o.wall_seconds;
        }
        into.total_cpu_seconds += r.cpu_seconds.unwrap_or(0.0);
        into.run.total_wall_seconds += r.wall_seconds;
        into.runs.push(r);
    }
    into.notes.extend(other.notes);
    let order: Vec<String> = stiff_cases().into_iter().map(|c| c.id).collect();
    into.runs
        .sort_by_key(|r| order.iter().position(|i| *i == r.id).unwrap_or(order.len()));
}

/// Select cases by id or prefix (`theta` picks every `theta-*`); all when `names` is empty.
pub fn select(all: Vec<StiffCase>, names: &[String]) -> Result<Vec<StiffCase>, ValidateError> {
    if names.is_empty() {
        return Ok(all);
    }
    let mut out: Vec<StiffCase> = Vec::new();
    for n in names {
        let hits: Vec<&StiffCase> = all
            .iter()
            .filter(|c| c.id == *n || c.id.starts_with(&format!("{n}-")) || c.group == *n)
            .collect();
        if hits.is_empty() {
            let known = all.iter().map(|c| c.id.as_str()).collect::<Vec<_>>();
            return Err(ValidateError::UnknownCase(n.clone(), known.join(", ")));
        }
        for h in hits {
            if !out.iter().any(|c| c.id == h.id) {
                out.push(h.clone());
            }
        }
    }
    Ok(out)
}

/// One run of the suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StiffRun {
    /// Case id.
    pub id: String,
    /// Sweep.
    pub group: String,
    /// What the sweep varies.
    pub factor: String,
    /// Its value.
    pub value: f64,
    /// Second factor (viscosity ratio on the map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value2: Option<f64>,
    /// One line.
    pub title: String,
    /// Preset.
    pub preset: String,
    /// Preset parameters.
    pub params: BTreeMap<String, Value>,
    /// The command that prints the scene.
    pub command: String,
    /// `completed`, `diverged`, `failed`, or `step_cap` (stopped after [`STEP_CAP`] steps).
    pub status: String,
    /// Why it did not complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub time: f64,
    /// End time of the scene (s).
    pub end_time: f64,
    /// Wall seconds.
    pub wall_seconds: f64,
    /// CPU seconds (user + system).
    #[serde(default)]
    pub cpu_seconds: Option<f64>,
    /// The limit that set dt in most steps (`capillary`, `cfl`, `gravity`, `dt_max`, `output`).
    #[serde(default)]
    pub dt_limit: Option<String>,
    /// Steps per limit.
    #[serde(default)]
    pub dt_limits: BTreeMap<String, u64>,
    /// Smallest dt (s).
    #[serde(default)]
    pub dt_min: Option<f64>,
    /// Median dt (s).
    #[serde(default)]
    pub dt_median: Option<f64>,
    /// The limiting dt at the first step (s).
    #[serde(default)]
    pub dt_first: Option<f64>,
    /// Largest kinetic energy over the steps (J per unit depth).
    #[serde(default)]
    pub max_kinetic_energy: Option<f64>,
    /// Kinetic energy at the end.
    #[serde(default)]
    pub final_kinetic_energy: Option<f64>,
    /// Largest particle speed over the steps (m/s).
    #[serde(default)]
    pub max_speed: Option<f64>,
    /// The error keys shown, first plotted.
    pub error_keys: Vec<String>,
    /// Errors of the summary (completed runs only).
    #[serde(default)]
    pub errors: BTreeMap<String, Option<f64>>,
    /// Exact values.
    #[serde(default)]
    pub exact: BTreeMap<String, Option<f64>>,
    /// The summary's warnings (`engine::quality`): what makes a completed run's numbers
    /// doubtful.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<crate::engine::quality::Warning>,
}

impl StiffRun {
    /// The error of a key (`contact_angle` = the worse side); None when not measured.
    pub fn error(&self, key: &str) -> Option<f64> {
        metric_value(&self.errors, key)
    }

    /// Completed.
    pub fn completed(&self) -> bool {
        self.status == "completed"
    }
}

/// Per-step statistics of a run.
#[derive(Debug, Default)]
pub struct StepStats {
    /// dt of every step.
    pub dts: Vec<f64>,
    /// Steps per limit name.
    pub limits: BTreeMap<String, u64>,
    /// Largest kinetic energy.
    pub max_ke: f64,
    /// Last kinetic energy.
    pub last_ke: f64,
    /// Largest speed.
    pub max_speed: f64,
}

impl StepStats {
    /// Count one step.
    pub fn add_step(&mut self, dt: f64, limit: &str) {
        self.dts.push(dt);
        *self.limits.entry(limit.to_string()).or_default() += 1;
    }

    /// Count one state's kinetic energy and largest speed (non-finite values are skipped).
    pub fn add_state(&mut self, ke: f64, vmax: f64) {
        if ke.is_finite() {
            self.max_ke = self.max_ke.max(ke);
            self.last_ke = ke;
        }
        if vmax.is_finite() {
            self.max_speed = self.max_speed.max(vmax);
        }
    }

    /// The most frequent limit (ties: the first by name).
    pub fn dominant(&self) -> Option<String> {
        let mut best: Option<(&String, u64)> = None;
        for (k, &n) in &self.limits {
            if best.is_none_or(|(_, b)| n > b) {
                best = Some((k, n));
            }
        }
        best.map(|(k, _)| k.clone())
    }

    /// (min, median) of dt.
    pub fn dt_min_median(&self) -> (Option<f64>, Option<f64>) {
        let mut d: Vec<f64> = self.dts.iter().copied().filter(|v| v.is_finite()).collect();
        if d.is_empty() {
            return (None, None);
        }
        d.sort_by(f64::total_cmp);
        let n = d.len();
        let med = if n % 2 == 1 {
            d[n / 2]
        } else {
            0.5 * (d[n / 2 - 1] + d[n / 2])
        };
        (Some(d[0]), Some(med))
    }
}

/// Kinetic energy and largest speed of the fluid particles (as the diagnostics compute them:
/// each particle carries the box area over the fluid count).
fn kinetic(sim: &Simulation) -> (f64, f64) {
    let p = &sim.parts;
    let nf = p.n_fluid().max(1) as f64;
    let ext = sim.domain.extent();
    let vol = ext[0] * ext[1] / nf;
    let phases = &sim.scene().phases;
    let (mut ke, mut vmax) = (0.0f64, 0.0f64);
    for i in p.n_wall..p.len() {
        let v = p.v[i];
        let s2 = v[0] * v[0] + v[1] * v[1];
        vmax = vmax.max(s2.sqrt());
        let rho = phases.get(p.phase[i] as usize).map_or(0.0, |q| q.density);
        ke += 0.5 * rho * s2 * vol;
    }
    (ke, vmax)
}

struct StiffObserver<'a> {
    label: &'a str,
    progress: bool,
    stats: StepStats,
    capped: bool,
    started: Instant,
    last_print: Option<Instant>,
}

impl Observer for StiffObserver<'_> {
    fn output(&mut self, sim: &Simulation, _index: u64, _record: &Record) -> Result<(), String> {
        if sim.step == 0 {
            let (ke, vmax) = kinetic(sim);
            self.stats.add_state(ke, vmax);
        }
        Ok(())
    }

    fn step(&mut self, sim: &Simulation) -> Control {
        self.stats.add_step(sim.last.dt, sim.last.limiter.name());
        let (ke, vmax) = kinetic(sim);
        self.stats.add_state(ke, vmax);
        if self.progress {
            let now = Instant::now();
            if self
                .last_print
                .is_none_or(|t| now.duration_since(t).as_secs_f64() >= 0.5)
            {
                self.last_print = Some(now);
                eprint!(
                    "\r{}: {:5.1} %  step {}  dt = {:.2e} ({})  {:.0} s   ",
                    self.label,
                    100.0 * sim.progress(),
                    sim.step,
                    sim.last.dt,
                    sim.last.limiter.name(),
                    self.started.elapsed().as_secs_f64()
                );
                let _ = std::io::stderr().flush();
            }
        }
        if sim.step >= STEP_CAP && !sim.finished() {
            self.capped = true;
            return Control::Stop;
        }
        Control::Continue
    }
}

/// Run one case in this process.
pub fn run_case(case: &StiffCase, label: &str, progress: bool) -> Result<StiffRun, ValidateError> {
    let scene = presets::build(&case.preset, &case.params)
        .and_then(|s| validate_scene(&s, &Limits::default()).map(|_| s))
        .map_err(|source| ValidateError::Scene {
            case: case.id.clone(),
            resolution: case
                .params
                .get("resolution")
                .and_then(Value::as_f64)
                .unwrap_or(f64::NAN),
            source,
        })?;
    let mut obs = StiffObserver {
        label,
        progress,
        stats: StepStats::default(),
        capped: false,
        started: Instant::now(),
        last_print: None,
    };
    let cpu0 = process_cpu_seconds();
    let summary = match Simulation::new(&scene) {
        Ok(mut sim) => run(&mut sim, &mut obs),
        Err(e) => not_started(&scene, &e),
    };
    let cpu = match (cpu0, process_cpu_seconds()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => summary.cpu_seconds,
    };
    let map = |r: &Record| -> BTreeMap<String, Option<f64>> {
        r.values
            .iter()
            .map(|(k, v)| (k.to_string(), v.is_finite().then_some(*v)))
            .collect()
    };
    let completed = summary.status == Status::Completed;
    let (status, reason) = if obs.capped && summary.status == Status::Cancelled {
        let lim = obs.stats.dominant().unwrap_or_default();
        (
            "step_cap".to_string(),
            Some(format!(
                "stopped after {} steps at t = {:.4e} s of {:.4e} s (last dt {:.3e} s, mostly limited by {lim})",
                summary.steps,
                summary.time,
                scene.time.end,
                obs.stats.dts.last().copied().unwrap_or(f64::NAN)
            )),
        )
    } else {
        (summary.status.as_str().to_string(), summary.reason.clone())
    };
    let (dt_min, dt_median) = obs.stats.dt_min_median();
    let st = &obs.stats;
    let any = !st.dts.is_empty() || st.max_ke > 0.0;
    Ok(StiffRun {
        id: case.id.clone(),
        group: case.group.clone(),
        factor: case.factor.clone(),
        value: case.value,
        value2: case.value2,
        title: case.title.clone(),
        preset: case.preset.clone(),
        params: case.params.clone(),
        command: case.command(),
        status,
        reason,
        particles: summary.particles,
        steps: summary.steps,
        time: summary.time,
        end_time: scene.time.end,
        wall_seconds: summary.wall_seconds,
        cpu_seconds: cpu,
        dt_limit: st.dominant(),
        dt_limits: st.limits.clone(),
        dt_min,
        dt_median,
        dt_first: st.dts.first().copied(),
        max_kinetic_energy: any.then_some(st.max_ke),
        final_kinetic_energy: any.then_some(st.last_ke),
        max_speed: any.then_some(st.max_speed),
        error_keys: case.error_keys.clone(),
        errors: if completed {
            summary.errors.as_ref().map(map).unwrap_or_default()
        } else {
            BTreeMap::new()
        },
        exact: summary.analytic.as_ref().map(map).unwrap_or_default(),
        warnings: summary.warnings.clone(),
    })
}

/// The stability report (`report.json` of `--suite stiff`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityReport {
    /// [`FORMAT`].
    pub format: u32,
    /// Suite name (`stiff`).
    pub suite: String,
    /// When, where, by which version (top-level keys in the JSON).
    #[serde(flatten)]
    pub run: Provenance,
    /// CPU seconds of the suite (sum over runs).
    pub total_cpu_seconds: f64,
    /// The runs, in case-list order.
    pub runs: Vec<StiffRun>,
    /// Plots (filled in when written).
    #[serde(default)]
    pub plots: Vec<Plot>,
    /// Notes for the top of the Markdown.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Run the cases one after another; `after_case` sees the report so far after each.
pub fn run_all(
    cases: &[StiffCase],
    threads: usize,
    progress: bool,
    after_case: &mut dyn FnMut(&StabilityReport) -> Result<(), ValidateError>,
) -> Result<StabilityReport, ValidateError> {
    let t0 = Instant::now();
    let mut rep = StabilityReport::new(threads);
    for (k, c) in cases.iter().enumerate() {
        let label = format!("[{}/{}] {}", k + 1, cases.len(), c.id);
        let r = run_case(c, &label, progress)?;
        if progress {
            eprintln!(
                "\r{label}: {} after {} steps, {} particles, {:.1} s CPU, dt {}{}          ",
                r.status,
                r.steps,
                r.particles,
                r.cpu_seconds.unwrap_or(r.wall_seconds),
                r.dt_limit.as_deref().unwrap_or("-"),
                r.reason
                    .as_ref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default()
            );
        }
        rep.total_cpu_seconds += r.cpu_seconds.unwrap_or(0.0);
        rep.runs.push(r);
        rep.run.total_wall_seconds = t0.elapsed().as_secs_f64();
        after_case(&rep)?;
    }
    Ok(rep)
}

fn sci(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2e}"))
}

fn signed(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:+.2e}"))
}

/// The most frequent limit and its share of the steps, e.g. `capillary (98 %)`.
fn limit_share(r: &StiffRun) -> String {
    let total: u64 = r.dt_limits.values().sum();
    match (&r.dt_limit, total) {
        (Some(l), t) if t > 0 => {
            let n = r.dt_limits.get(l).copied().unwrap_or(0);
            format!("{l} ({:.0} %)", 100.0 * n as f64 / t as f64)
        }
        _ => "-".into(),
    }
}

fn status_word(r: &StiffRun) -> String {
    if r.completed() {
        match crate::engine::quality::warned_cell(&r.warnings) {
            Some(w) => format!("completed, {w}"),
            None => "completed".into(),
        }
    } else {
        format!("**{}**", r.status)
    }
}

/// Sweeps with a one-dimensional factor, in list order, and whether their x axis is
/// logarithmic.
const SWEEPS: [(&str, bool); 6] = [
    ("theta", false),
    ("ohnesorge", true),
    ("bond", false),
    ("radius", true),
    ("sigma", true),
    ("water-air", false),
];

impl StabilityReport {
    /// An empty report measured now on this machine.
    pub fn new(threads: usize) -> StabilityReport {
        StabilityReport {
            format: FORMAT,
            suite: "stiff".into(),
            run: Provenance::now(threads, 0.0),
            total_cpu_seconds: 0.0,
            runs: Vec::new(),
            plots: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Read a report.json.
    pub fn read(path: &Path) -> Result<StabilityReport, ValidateError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ValidateError::Io {
            path: p.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| ValidateError::Json { path: p, source })
    }

    fn group(&self, g: &str) -> Vec<&StiffRun> {
        self.runs.iter().filter(|r| r.group == g).collect()
    }

    /// The plots: the density x viscosity map coloured by outcome, and for each sweep the
    /// largest speed and the |error| of its first error key against the factor. (file, title, SVG).
    pub fn plots(&self) -> Vec<(String, String, String)> {
        let mut out = Vec::new();
        let map = self.group("density-viscosity");
        if !map.is_empty() {
            let title =
                "Static drop: density ratio x viscosity ratio (drop / outer), outcome and steps"
                    .to_string();
            let cells: Vec<svg::Cell> = map
                .iter()
                .map(|r| svg::Cell {
                    x: r.value2.unwrap_or(f64::NAN),
                    y: r.value,
                    class: r.status.clone(),
                    lines: vec![
                        r.status.clone(),
                        format!("{} steps", r.steps),
                        format!(
                            "dp {}",
                            r.error(r.error_keys.first().map_or("", |s| s.as_str()))
                                .map_or("-".into(), |e| format!("{e:+.1e}"))
                        ),
                    ],
                })
                .collect();
            let g = svg::GridSpec {
                title: title.clone(),
                x_label: "viscosity ratio mu_in / mu_out".into(),
                y_label: "density ratio rho_in / rho_out".into(),
                cells,
            };
            out.push((
                "map_density_viscosity.svg".into(),
                title,
                svg::render_grid(&g),
            ));
        }
        for (g, log) in SWEEPS {
            let runs = self.group(g);
            if runs.is_empty() || g == "water-air" {
                continue;
            }
            let factor = runs[0].factor.clone();
            let log = log && runs.iter().all(|r| r.value > 0.0);
            let pts = |ok: bool, y: &dyn Fn(&StiffRun) -> Option<f64>| -> Vec<(f64, f64)> {
                runs.iter()
                    .filter(|r| r.completed() == ok)
                    .filter_map(|r| Some((r.value, y(r)?)))
                    .collect()
            };
            let speed = |r: &StiffRun| r.max_speed;
            let p = PlotSpec {
                title: format!("{g}: largest speed over the run (filled: completed, open: not)"),
                x_label: factor.clone(),
                y_label: "max |v| over the steps (m/s)".into(),
                x_log: log,
                y_log: true,
                series: vec![
                    Series {
                        name: "completed".into(),
                        points: pts(true, &speed),
                        dashed: false,
                        line_only: false,
                        colour: Some(2),
                    },
                    Series {
                        name: "diverged or stopped".into(),
                        points: pts(false, &speed),
                        dashed: true,
                        line_only: false,
                        colour: Some(1),
                    },
                ],
            };
            out.push((format!("speed_{g}.svg"), p.title.clone(), svg::render(&p)));
            let key = runs[0].error_keys.first().cloned().unwrap_or_default();
            let err = |r: &StiffRun| r.error(&key).map(f64::abs);
            let p = PlotSpec {
                title: format!("{g}: |{key} error| of the completed runs"),
                x_label: factor,
                y_label: format!(
                    "|{key} error| ({})",
                    if key == "contact_angle" {
                        "deg"
                    } else {
                        "relative"
                    }
                ),
                x_log: log,
                y_log: true,
                series: vec![Series {
                    name: key.clone(),
                    points: pts(true, &err),
                    dashed: false,
                    line_only: false,
                    colour: Some(0),
                }],
            };
            out.push((format!("error_{g}.svg"), p.title.clone(), svg::render(&p)));
        }
        out
    }

    /// The CSV: one line per run.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("id,group,value,value2,status,particles,steps,time_s,end_time_s,cpu_seconds,wall_seconds,dt_limit,dt_min,dt_median,max_kinetic_energy,max_speed,error_key,error,reason,warnings\n");
        let o = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
        for r in &self.runs {
            let key = r.error_keys.first().cloned().unwrap_or_default();
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\",{}",
                r.id,
                r.group,
                r.value,
                o(r.value2),
                r.status,
                r.particles,
                r.steps,
                r.time,
                r.end_time,
                o(r.cpu_seconds),
                r.wall_seconds,
                r.dt_limit.as_deref().unwrap_or(""),
                o(r.dt_min),
                o(r.dt_median),
                o(r.max_kinetic_energy),
                o(r.max_speed),
                key,
                o(r.error(&key)),
                r.reason
                    .as_deref()
                    .unwrap_or("")
                    .replace('"', "'")
                    .replace('\n', " "),
                r.warnings
                    .iter()
                    .map(|w| w.code.as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        s
    }

    /// The Markdown report (docs/STABILITY.md); images linked as `{prefix}{file}`.
    pub fn to_markdown(&self, prefix: &str) -> String {
        let mut s = String::new();
        let n = self.runs.len();
        let done = self.runs.iter().filter(|r| r.completed()).count();
        let warned = self
            .runs
            .iter()
            .filter(|r| r.completed() && !r.warnings.is_empty())
            .count();
        let _ = writeln!(s, "# Stability on stiff and extreme cases\n");
        let _ = writeln!(
            s,
            "Written by `meniscus validate --suite stiff` (scripts/stability-report.sh). Measured {}, one run at a time: **{done} of {n} runs completed** ({warned} of them with warnings), {:.0} CPU seconds ({:.0} s wall) in all.\n",
            self.run.describe(),
            self.total_cpu_seconds,
            self.run.total_wall_seconds
        );
        for note in &self.notes {
            let _ = writeln!(s, "> **Note:** {note}\n");
        }
        let _ = writeln!(s, "Each case is an existing preset with a parameter set (the commands are listed at the end). `status`: `completed` reached the end time; `diverged` tripped an engine guard (the reason names it, the step, the time); `step_cap` was stopped after {STEP_CAP} steps (the time step collapsed). `dt limit` is the limit that set the step most often (share of the steps): `capillary` (Brackbill), `cfl` (motion), `gravity`, `output` (landing on an output time). Kinetic energy is per unit depth (J/m), over the fluid particles after every step. Errors are those of the run summary where an exact answer exists, for completed runs only: relative, except the contact angle (deg, the worse of left and right); `capillary_number` is the spurious-current Ca = mu_max max|v| / sigma (exact 0).\n");
        let _ = writeln!(s, "Nothing was tuned to make a case pass: a run that did not complete is reported with its reason.\n");
        // The map.
        let map = self.group("density-viscosity");
        if !map.is_empty() {
            let _ = writeln!(s, "## Density ratio x viscosity ratio (static drop)\n");
            if let Some(r) = map.first() {
                let _ = writeln!(s, "{}; the drop is fixed (R = 0.25, sigma = 1, rho_in = 1, mu_in = 6.455e-3, La = 12000), the outer fluid lighter and less viscous. Cell: status, steps, pressure-jump error.\n", r.title.split(',').next().unwrap_or(""));
            }
            let mut xs: Vec<f64> = map.iter().filter_map(|r| r.value2).collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            let mut ys: Vec<f64> = map.iter().map(|r| r.value).collect();
            ys.sort_by(f64::total_cmp);
            ys.dedup();
            let _ = write!(s, "| rho_in/rho_out \\ mu_in/mu_out |");
            for x in &xs {
                let _ = write!(s, " {x} |");
            }
            let _ = write!(s, "\n|---|");
            for _ in &xs {
                let _ = write!(s, "---|");
            }
            s.push('\n');
            for y in &ys {
                let _ = write!(s, "| **{y}** |");
                for x in &xs {
                    let cell = map
                        .iter()
                        .find(|r| r.value == *y && r.value2 == Some(*x))
                        .map_or("".to_string(), |r| {
                            format!(
                                "{}, {} steps, {}",
                                status_word(r),
                                r.steps,
                                signed(r.error("pressure_jump"))
                            )
                        });
                    let _ = write!(s, " {cell} |");
                }
                s.push('\n');
            }
            s.push('\n');
        }
        let _ = writeln!(s, "## Every case\n");
        let _ = writeln!(s, "| case | factor = value | particles | status | steps | t reached / end (s) | dt limit | dt min | dt median | max KE | max \\|v\\| | errors | CPU s |");
        let _ = writeln!(
            s,
            "|---|---|---:|---|---:|---|---|---:|---:|---:|---:|---|---:|"
        );
        for r in &self.runs {
            let fv = match r.value2 {
                Some(v2) => format!("rho ratio {}, mu ratio {v2}", r.value),
                None => format!("{} = {}", short_factor(&r.group), r.value),
            };
            let errs: Vec<String> = r
                .error_keys
                .iter()
                .filter_map(|k| r.error(k).map(|e| format!("{k} {e:+.2e}")))
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {:.3e} / {:.3e} | {} | {} | {} | {} | {} | {} | {} |",
                r.id,
                fv,
                r.particles,
                status_word(r),
                r.steps,
                r.time,
                r.end_time,
                limit_share(r),
                sci(r.dt_min),
                sci(r.dt_median),
                sci(r.max_kinetic_energy),
                sci(r.max_speed),
                if errs.is_empty() {
                    "-".into()
                } else {
                    errs.join(", ")
                },
                r.cpu_seconds.map_or("-".into(), |c| format!("{c:.1}"))
            );
        }
        let failed: Vec<&StiffRun> = self.runs.iter().filter(|r| !r.completed()).collect();
        if !failed.is_empty() {
            let _ = writeln!(
                s,
                "\n## Runs that did not complete ({} of {n})\n",
                failed.len()
            );
            for r in failed {
                let _ = writeln!(
                    s,
                    "- `{}` ({}): {}: {}",
                    r.id,
                    r.title,
                    r.status,
                    r.reason.as_deref().unwrap_or("no reason given")
                );
            }
        }
        let warned: Vec<&StiffRun> = self
            .runs
            .iter()
            .filter(|r| r.completed() && !r.warnings.is_empty())
            .collect();
        if !warned.is_empty() {
            let _ = writeln!(
                s,
                "\n## Runs that completed with warnings ({} of {n})\n\nA warning (summary.json `warnings`) says why a completed run's numbers are not to be read as a result: the scene under-resolves the capillary length, a contact line was lost, the contour no longer encloses the liquid, or the drop had not settled by the end (t: first seen).\n",
                warned.len()
            );
            for r in warned {
                let _ = writeln!(s, "- `{}` ({}):", r.id, r.title);
                for w in &r.warnings {
                    let _ = writeln!(s, "  - {}", w.markdown());
                }
            }
        }
        if !self.plots.is_empty() {
            let _ = writeln!(s, "\n## Plots\n");
            for p in &self.plots {
                let _ = writeln!(s, "### {}\n\n![{}]({prefix}{})\n", p.title, p.title, p.file);
            }
        }
        let _ = writeln!(s, "## Cases and commands\n");
        let _ = writeln!(s, "Each case prints its scene with the command below; run it with `meniscus run scene.json --out DIR` (summary.json has `status` and `reason`, diagnostics.csv the `dt` and `dt_limit` of every output). One case of the suite: `meniscus validate --suite stiff ID`.\n");
        let _ = writeln!(s, "| case | description | command |");
        let _ = writeln!(s, "|---|---|---|");
        for r in &self.runs {
            let _ = writeln!(s, "| {} | {} | `{}` |", r.id, r.title, r.command);
        }
        s
    }
}

fn short_factor(group: &str) -> &str {
    match group {
        "theta" | "water-air" => "theta",
        "ohnesorge" => "Oh",
        "bond" => "Bo",
        "radius" => "R/dx",
        "sigma" => "sigma",
        g => g,
    }
}

pub use super::write_report;

impl super::ReportFiles for StabilityReport {
    fn svg_plots(&self) -> Vec<(String, String, String)> {
        self.plots()
    }
    fn set_plots(&mut self, p: Vec<Plot>) {
        self.plots = p;
    }
    fn csv(&self) -> String {
        self.to_csv()
    }
    fn markdown(&self, image_prefix: &str) -> String {
        self.to_markdown(image_prefix)
    }
}
