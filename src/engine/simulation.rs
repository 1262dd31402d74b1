//! One simulation: the state and the projection step (METHOD.md 4), as a pipeline of stages
//! that a scene switches on or off. A scene without gravity has no gravity term, one without
//! viscosity no viscous solve, one with a single phase no interface work, one without walls no
//! wall rows; `stages` lists what runs.

use std::time::Instant;

use rayon::prelude::*;

use crate::scene::{PressureScheme, Scene};

use super::domain::{Box2, Vec2};
use super::guards::{check_spacing, kinetic_energy, EnergyBudget};
use super::least_squares::{FitQuality, Stencils};
use super::linear_solver::SolveStats;
use super::management::{manage, ManagementStats};
use super::neighbours::Neighbours;
use super::particles::{domain_of, initial_particles, lattice_spacing, Particles, WallBc};
use super::pressure::{
    self, classic::Classic, compatible::Compatible, projection::Projection, PressureEquation,
    PressureInput, Projector,
};
use super::sparse::Csr;
use super::surface_tension::{Colour, Curvature, Interface};
use super::timestep::{choose_dt, DtLimit};
use super::viscous::{Viscous, ViscousInput};
use super::wetting::{LineModel, Placement, Wetting};
use super::EngineError;

/// Names of the pipeline stages.
pub mod stage {
    /// Neighbour search.
    pub const NEIGHBOURS: &str = "neighbours";
    /// Least-squares stencils.
    pub const STENCILS: &str = "stencils";
    /// Particle management (hole filling, merging).
    pub const MANAGEMENT: &str = "particle_management";
    /// Interface quantities of a multiphase scene (one-fluid density and viscosity averaging).
    pub const INTERFACE: &str = "interface";
    /// Implicit viscous predictor.
    pub const VISCOUS: &str = "viscous";
    /// Gravity term.
    pub const GRAVITY: &str = "gravity";
    /// Wall particles and their rows.
    pub const WALLS: &str = "walls";
    /// Surface tension (colour, curvature, CSF force).
    pub const SURFACE_TENSION: &str = "surface_tension";
    /// Pressure equation.
    pub const PRESSURE: &str = "pressure";
    /// Velocity correction.
    pub const CORRECTION: &str = "correction";
    /// Particle motion.
    pub const MOTION: &str = "motion";
}

/// What the last step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepInfo {
    /// Time step (s).
    pub dt: f64,
    /// The limit that set dt.
    pub limiter: DtLimit,
    /// Pressure solve.
    pub pressure: SolveStats,
    /// Viscous solves (x, y).
    pub viscous: [SolveStats; 2],
    /// RMS of the LS divergence of the corrected velocity over fluid particles (1/s).
    pub divergence_rms: f64,
    /// max |D v| dt over fluid particles.
    pub divergence_max_dt: f64,
    /// Gauge multiplier lambda of the bordered pressure system.
    pub gauge_lambda: f64,
    /// Particle management of this step.
    pub managed: ManagementStats,
    /// Fluid particles whose fit fell back to first order.
    pub fallbacks: usize,
    /// Wall treatment of the step (contact-angle constraints, slipping wall particles).
    pub walls: super::wetting::WallStats,
    /// Times the projection guard solved the velocity part of the pressure again with more
    /// stabilisation (`pressure::projection::PROJECTION_GAIN_MAX`).
    pub projection_retries: usize,
}

/// Running totals.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Totals {
    /// Pressure iterations.
    pub pressure_iterations: u64,
    /// Viscous iterations.
    pub viscous_iterations: u64,
    /// Largest pressure iteration count of a step.
    pub pressure_iterations_max: u64,
    /// Particles created in holes.
    pub filled: u64,
    /// Pairs merged.
    pub merged: u64,
    /// Level-set re-initialisations.
    pub reinitialisations: u64,
    /// Particle values re-initialised in all of them.
    pub reinitialised: u64,
    /// Velocity parts of the pressure solved again by the projection guard.
    pub projection_retries: u64,
}

/// The pressure equation's view of the state (field by field, so the caller may still borrow
/// other fields of the simulation mutably).
macro_rules! pressure_input {
    ($s:ident, $dt:expr) => {
        PressureInput {
            nb: &$s.nb,
            st: &$s.st,
            parts: &$s.parts,
            rho: &$s.rho,
            dt: $dt,
            vstar: &$s.vstar,
            source: &$s.source,
            projector: &$s.projector,
        }
    };
}

/// The whole simulation state.
pub struct Simulation {
    scene: Scene,
    /// The box.
    pub domain: Box2,
    /// Neighbour radius h (m).
    pub h: f64,
    /// Lattice spacing (m), the smaller of the two axes.
    pub dx: f64,
    /// Particles.
    pub parts: Particles,
    /// Simulated time (s).
    pub time: f64,
    /// Steps done.
    pub step: u64,
    /// Last step.
    pub last: StepInfo,
    /// Totals.
    pub totals: Totals,
    /// Index of the next output record (record k is at k * interval).
    pub next_output: u64,
    /// A validation case's time series (e.g. the Taylor-Green amplitude), kept for fits.
    pub history: Vec<[f64; 2]>,
    /// A validation case's exact values that depend on the scene alone (e.g. the oscillating
    /// drop's viscous normal mode, a root search of ~15 ms), computed at the first record and
    /// reused; derived, so not checkpointed.
    pub case_constants: Option<Vec<(&'static str, f64)>>,
    /// The run's warnings (resolution, lost contact lines, areas), checked at every record.
    pub quality: super::quality::Quality,
    /// Buffers of particle shifting, reused across steps.
    shift_scratch: super::management::ShiftScratch,
    phase_rho: Vec<f64>,
    phase_mu: Vec<f64>,
    gravity: Option<Vec2>,
    sigma: Option<f64>,
    /// Interface fields of the last step (multiphase scenes with surface tension).
    pub interface: Interface,
    multiphase: bool,
    viscous_on: bool,
    management_on: bool,
    stages: Vec<&'static str>,
    stage_seconds: Vec<f64>,
    /// Factorisation seconds spent before the first step (the initial pressure).
    setup_factor_seconds: f64,
    // Step work arrays, reused.
    nb: Neighbours,
    st: Stencils,
    lists_valid: bool,
    /// Density per particle (kg/m^3) of the last step.
    pub rho: Vec<f64>,
    mu: Vec<f64>,
    grad_mu: Vec<Vec2>,
    vrhs: Vec<Vec2>,
    /// Body-force density per particle (N/m^3).
    force: Vec<Vec2>,
    grad_phi: Vec<Vec2>,
    grad_rho: Vec<Vec2>,
    vstar: Vec<Vec2>,
    source: Vec<Vec2>,
    projector: Vec<Projector>,
    grad_p: Vec<Vec2>,
    div: Vec<f64>,
    /// The pressure solve and what it keeps across steps.
    projection: Projection,
    /// S F / rho per particle, the body-force part of a two-part projection.
    force_velocity: Vec<Vec2>,
    viscous: Option<Viscous>,
    wetting: Option<Wetting>,
    /// The energy guard's budget, set at the first step (of a run or a restart).
    energy: Option<EnergyBudget>,
}

impl Simulation {
    /// Build the initial state of a scene, validated against the default limits.
    pub fn new(scene: &Scene) -> Result<Self, EngineError> {
        Self::with_limits(scene, &crate::scene::Limits::default())
    }

    /// Build the initial state of a scene, validated against `limits` (the service's
    /// configured particle and output caps, which may exceed the defaults).
    pub fn with_limits(scene: &Scene, limits: &crate::scene::Limits) -> Result<Self, EngineError> {
        on_pool(|| Self::build(scene, limits))
    }

    fn build(scene: &Scene, limits: &crate::scene::Limits) -> Result<Self, EngineError> {
        crate::scene::validate_scene(scene, limits)?;
        let parts = initial_particles(scene);
        let mut sim = Self::with_particles(scene, parts);
        if sim.gravity.is_some() || sim.sigma.is_some() {
            sim.ensure_lists();
            sim.material();
            sim.initial_pressure()?;
            sim.setup_factor_seconds = sim.projection.factor_seconds();
        }
        Ok(sim)
    }

    /// Build around given particles (initial or restored).
    pub(crate) fn with_particles(scene: &Scene, parts: Particles) -> Self {
        let domain = domain_of(scene);
        let sp = lattice_spacing(scene);
        let dx = sp[0].min(sp[1]);
        let h = scene.smoothing_factor * dx;
        let phase_rho: Vec<f64> = scene.phases.iter().map(|p| p.density).collect();
        let phase_mu: Vec<f64> = scene.phases.iter().map(|p| p.viscosity).collect();
        let gravity = scene.gravity_vector();
        let multiphase = scene.is_multiphase();
        let sigma = scene.sigma().filter(|_| multiphase);
        let viscous_on = phase_mu.iter().any(|&m| m > 0.0);
        let management_on = scene.scheme.particle_management;
        let walls = parts.n_wall > 0;
        let mut stages = vec![stage::NEIGHBOURS, stage::STENCILS];
        if management_on {
            stages.push(stage::MANAGEMENT);
        }
        if multiphase {
            stages.push(stage::INTERFACE);
        }
        if viscous_on {
            stages.push(stage::VISCOUS);
        }
        if gravity.is_some() {
            stages.push(stage::GRAVITY);
        }
        if sigma.is_some() {
            stages.push(stage::SURFACE_TENSION);
        }
        if walls {
            stages.push(stage::WALLS);
        }
        stages.extend([stage::PRESSURE, stage::CORRECTION, stage::MOTION]);
        let tol = scene.scheme.solver_tolerance.unwrap_or(1e-10);
        let pressure_eq: Box<dyn PressureEquation> = match scene.scheme.pressure {
            PressureScheme::Compatible => Box::new(Compatible),
            PressureScheme::Classic => Box::new(Classic),
        };
        let two_part = scene.scheme.pressure_stabilisation > 0.0
            && scene.scheme.pressure == PressureScheme::Compatible;
        let projection = Projection::new(
            pressure_eq,
            two_part.then_some(scene.scheme.pressure_stabilisation),
            tol,
            dx,
        );
        let nst = stages.len();
        let wetting = (multiphase && walls).then(|| wetting_of(scene, &parts, dx));
        Self {
            scene: scene.clone(),
            domain,
            h,
            dx,
            parts,
            time: 0.0,
            step: 0,
            last: StepInfo::default(),
            totals: Totals::default(),
            next_output: 0,
            history: Vec::new(),
            case_constants: None,
            quality: Default::default(),
            shift_scratch: Default::default(),
            phase_rho,
            phase_mu,
            gravity,
            sigma,
            interface: Interface::default(),
            multiphase,
            viscous_on,
            management_on,
            stages,
            stage_seconds: vec![0.0; nst],
            setup_factor_seconds: 0.0,
            nb: Neighbours::default(),
            st: Stencils::default(),
            lists_valid: false,
            rho: Vec::new(),
            mu: Vec::new(),
            grad_mu: Vec::new(),
            vrhs: Vec::new(),
            force: Vec::new(),
            grad_phi: Vec::new(),
            grad_rho: Vec::new(),
            vstar: Vec::new(),
            source: Vec::new(),
            projector: Vec::new(),
            grad_p: Vec::new(),
            div: Vec::new(),
            projection,
            force_velocity: Vec::new(),
            viscous: viscous_on.then(|| Viscous::new(tol)),
            wetting,
            energy: None,
        }
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The fraction eps of the particle-scale part of v^n removed before the incremental
    /// predictor this step: min(1, F dt / t_f) with `scheme.velocity_filter` F > 0, else 0.
    fn viscous_filter(&self, dt: f64) -> f64 {
        let sch = &self.scene.scheme;
        if sch.viscous != crate::scene::ViscousForm::Incremental {
            return 0.0;
        }
        match super::timestep::filter_time(&self.scene, self.dx) {
            Some(tf) if sch.velocity_filter > 0.0 => (sch.velocity_filter * dt / tf).min(1.0),
            _ => 0.0,
        }
    }

    /// True when the pressure is solved in two parts, the body-force part with the compatible
    /// operator and the velocity part with the stabilised one (`scheme.pressure_stabilisation`).
    pub fn two_part_pressure(&self) -> bool {
        self.projection.two_part()
    }

    /// True when walls carry a contact-angle condition (a multiphase scene with walls).
    pub fn has_wetting(&self) -> bool {
        self.wetting.is_some()
    }

    /// The wall treatment the scene's walls carry (contact angles, scheme, the contact points
    /// of the last step), when the scene has one: its configuration is the scene's, as
    /// `wetting_of` derives it, so a caller probing the contact-line geometry probes what the
    /// engine runs.
    pub fn wetting(&self) -> Option<&Wetting> {
        self.wetting.as_ref()
    }

    /// The contact points at the present state, located as a step of the force scheme does
    /// before its line force (METHOD.md 6a): neighbour lists for the present positions, the
    /// walls' phi condition, then `Wetting::find_contact_points`. It changes only the wall
    /// particles' phi (as every step's wall update does). Empty without wetting.
    pub fn locate_contact_points(&mut self) -> &[super::wetting::ContactPoint] {
        self.ensure_lists();
        let (dom, h, dx) = (self.domain, self.h, self.dx);
        let Some(w) = self.wetting.as_mut() else {
            return &[];
        };
        w.apply(&mut self.parts, &self.nb, h);
        w.find_contact_points(&self.parts, &self.nb, &dom, h, dx);
        w.points()
    }

    /// Stages this scene runs, in order.
    pub fn stages(&self) -> &[&'static str] {
        &self.stages
    }

    /// Seconds spent per stage so far, aligned with [`Self::stages`], followed by the split of
    /// the pressure stage (`pressure.assembly`, `pressure.factorisation`, and the Krylov
    /// iterations as `pressure.iterations`), and `setup.factorisation`, the factorisation of the
    /// initial pressure before the first step (outside every stage).
    pub fn stage_seconds(&self) -> Vec<(&'static str, f64)> {
        let mut v: Vec<(&'static str, f64)> = self
            .stages
            .iter()
            .copied()
            .zip(self.stage_seconds.iter().copied())
            .collect();
        let total = self
            .stages
            .iter()
            .position(|s| *s == stage::PRESSURE)
            .map(|k| self.stage_seconds[k])
            .unwrap_or(0.0);
        let fact = (self.projection.factor_seconds() - self.setup_factor_seconds).max(0.0);
        let assembly = self.projection.assembly_seconds();
        v.push(("pressure.assembly", assembly));
        v.push(("pressure.factorisation", fact));
        v.push(("pressure.iterations", (total - assembly - fact).max(0.0)));
        v.push(("setup.factorisation", self.setup_factor_seconds));
        v
    }

    /// True when the scene has more than one phase present.
    pub fn is_multiphase(&self) -> bool {
        self.multiphase
    }

    /// Fraction of the run done (0..1).
    pub fn progress(&self) -> f64 {
        (self.time / self.scene.time.end).clamp(0.0, 1.0)
    }

    /// True when the end time is reached.
    pub fn finished(&self) -> bool {
        self.time >= self.scene.time.end * (1.0 - 1e-12)
    }

    /// Number of output records a complete run writes (t = 0, every interval, and the end).
    pub fn output_count(&self) -> u64 {
        let iv = self.scene.output_interval();
        let k = (self.scene.time.end / iv * (1.0 - 1e-12)).ceil() as u64;
        k + 1
    }

    /// Time of output record k.
    pub fn output_time(&self, k: u64) -> f64 {
        (k as f64 * self.scene.output_interval()).min(self.scene.time.end)
    }

    /// Neighbour lists of the current cloud (rebuilt if the particles moved).
    pub fn neighbours(&mut self) -> (&Neighbours, &Stencils) {
        self.ensure_lists();
        (&self.nb, &self.st)
    }

    fn timed<T>(&mut self, name: &'static str, f: impl FnOnce(&mut Self) -> T) -> T {
        let t0 = Instant::now();
        let r = f(self);
        if let Some(k) = self.stages.iter().position(|s| *s == name) {
            self.stage_seconds[k] += t0.elapsed().as_secs_f64();
        }
        r
    }

    fn ensure_lists(&mut self) {
        if self.lists_valid {
            return;
        }
        let h = self.h;
        self.timed(stage::NEIGHBOURS, |s| s.nb.build(&s.domain, &s.parts.x, h));
        self.timed(stage::STENCILS, |s| s.st.build(&s.nb, h));
        self.lists_valid = true;
    }

    /// Densities and viscosities per particle (one-fluid Shepard average over fluid neighbours
    /// near an interface, METHOD.md 1; the phase values elsewhere).
    fn material(&mut self) {
        let n = self.parts.len();
        self.rho.resize(n, 0.0);
        self.mu.resize(n, 0.0);
        if !self.multiphase {
            let (r, m) = (self.phase_rho[0], self.phase_mu[0]);
            self.rho.iter_mut().for_each(|x| *x = r);
            self.mu.iter_mut().for_each(|x| *x = m);
            return;
        }
        let (nb, st, parts) = (&self.nb, &self.st, &self.parts);
        let (prho, pmu) = (&self.phase_rho, &self.phase_mu);
        self.rho
            .par_iter_mut()
            .zip(self.mu.par_iter_mut())
            .enumerate()
            .for_each(|(i, (r, m))| {
                let (mut sw, mut sr, mut sm) = (0.0, 0.0, 0.0);
                for e in nb.range(i) {
                    let j = nb.index[e] as usize;
                    if parts.is_wall(j) {
                        continue;
                    }
                    let w = st.weight[e];
                    let ph = parts.phase[j] as usize;
                    sw += w;
                    sr += w * prho[ph];
                    sm += w * pmu[ph];
                }
                if sw > 0.0 {
                    *r = sr / sw;
                    *m = sm / sw;
                } else {
                    *r = prho[0];
                    *m = pmu[0];
                }
            });
        self.grad_mu.resize(n, [0.0; 2]);
        self.st.gradient(&self.nb, &self.mu, &mut self.grad_mu);
    }

    /// Advance one time step (on a worker of the current rayon pool, see [`on_pool`]).
    pub fn step(&mut self) -> Result<StepInfo, EngineError> {
        on_pool(|| self.advance())
    }

    fn advance(&mut self) -> Result<StepInfo, EngineError> {
        self.ensure_lists();
        let mut info = StepInfo::default();
        if self.management_on {
            let clearance = 0.5 * self.dx;
            let h = self.h;
            let m = self.timed(stage::MANAGEMENT, |s| {
                manage(&mut s.parts, &s.nb, &s.st, &s.domain, h, clearance)
            });
            if m.filled + m.merged > 0 {
                self.lists_valid = false;
                self.ensure_lists();
                self.totals.filled += m.filled as u64;
                self.totals.merged += m.merged as u64;
            }
            info.managed = m;
        }
        let n = self.parts.len();
        let nw = self.parts.n_wall;
        // A fluid particle without a usable fit means the cloud broke up.
        for i in nw..n {
            match self.st.quality[i] {
                FitQuality::Second => {}
                FitQuality::First => info.fallbacks += 1,
                FitQuality::Isolated => {
                    return Err(self.diverged(
                        "isolated_particle",
                        format!(
                            "a fluid particle has {} neighbours: the cloud broke up",
                            self.nb.range(i).len()
                        ),
                        Some(self.parts.x[i]),
                    ))
                }
            }
        }
        if let Some(f) = check_spacing(&self.parts, &self.nb, self.dx) {
            return Err(self.diverged(f.guard, f.detail, Some(f.at)));
        }
        if self.multiphase {
            self.timed(stage::INTERFACE, |s| s.material());
        } else {
            self.material();
        }
        if self.energy.is_none() {
            let vol = self.particle_area();
            self.energy = Some(EnergyBudget::new(
                &self.scene,
                &self.domain,
                &self.parts,
                &self.nb,
                &self.rho,
                vol,
                self.dx,
            ));
        }
        // Time step.
        let vmax = self.parts.v[nw..]
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
            .fold(0.0, f64::max);
        let t_out = self.output_time(self.next_output);
        let (dt, limiter) = choose_dt(
            &self.scene,
            self.h,
            self.dx,
            vmax,
            self.gravity,
            self.time,
            t_out,
        );
        info.dt = dt;
        info.limiter = limiter;
        info.walls = self.update_walls();
        // Velocity projectors.
        self.projector.resize(n, [1.0, 0.0, 0.0, 1.0]);
        self.fill_projectors();
        // Forces (gravity, surface tension) enter the projection, not the viscous predictor
        // (METHOD.md 5c): the discrete viscous operator does not map a gradient to a gradient, and
        // with Dirichlet walls it would leave a splitting error in the boundary layer. Then a
        // force that is a discrete gradient (hydrostatics, a constant-curvature drop) is balanced
        // exactly by the projection. (An incremental form carrying G p^n through the predictor was
        // tried and measured unstable on jittered clouds with walls: near-null pressure modes
        // grew from step to step.)
        self.body_force(dt);
        self.vrhs.resize(n, [0.0; 2]);
        self.source.resize(n, [0.0; 2]);
        self.grad_p.resize(n, [0.0; 2]);
        {
            let (parts, rho) = (&self.parts, &self.rho);
            let lag = self.multiphase && self.viscous_on;
            let (nb, st, gmu) = (&self.nb, &self.st, &self.grad_mu);
            self.vrhs.par_iter_mut().enumerate().for_each(|(i, r)| {
                let v = parts.v[i];
                *r = v;
                if lag && !parts.is_wall(i) {
                    // (dt/rho) grad mu . d_c v^n, from the LS gradient of v^n.
                    let (mut gu, mut gv) = ([0.0; 2], [0.0; 2]);
                    for e in nb.range(i) {
                        let vj = parts.v[nb.index[e] as usize];
                        let c = &st.coef[e];
                        gu[0] += c[1] * vj[0];
                        gu[1] += c[2] * vj[0];
                        gv[0] += c[1] * vj[1];
                        gv[1] += c[2] * vj[1];
                    }
                    let f = dt / rho[i];
                    let gm = gmu[i];
                    r[0] += f * (gm[0] * gu[0] + gm[1] * gv[0]);
                    r[1] += f * (gm[0] * gu[1] + gm[1] * gv[1]);
                }
            });
            self.source.copy_from_slice(&self.force);
        }
        // Predictor.
        self.vstar.resize(n, [0.0; 2]);
        let filter = self.viscous_filter(dt);
        if let Some(visc) = self.viscous.as_mut() {
            let t0 = Instant::now();
            let inp = ViscousInput {
                nb: &self.nb,
                st: &self.st,
                parts: &self.parts,
                rho: &self.rho,
                mu: &self.mu,
                grad_mu: self.multiphase.then_some(&self.grad_mu[..]),
                rhs: &self.vrhs,
                dt,
                incremental: self.scene.scheme.viscous == crate::scene::ViscousForm::Incremental,
                filter,
            };
            let res = visc.solve(&inp, &mut self.vstar);
            if let Some(k) = self.stages.iter().position(|s| *s == stage::VISCOUS) {
                self.stage_seconds[k] += t0.elapsed().as_secs_f64();
            }
            match res {
                Ok(s) => info.viscous = s,
                Err(e) => return Err(self.diverged("viscous_solver", e.to_string(), None)),
            }
        } else {
            for i in 0..n {
                let s = self.projector[i];
                let r = self.vrhs[i];
                self.vstar[i] = [s[0] * r[0] + s[1] * r[1], s[2] * r[0] + s[3] * r[1]];
            }
        }
        // v** = v* + dt S F / rho (S F / rho kept for the force part of a two-part pressure).
        let two_part = self.two_part_pressure();
        self.force_velocity
            .resize(if two_part { n } else { 0 }, [0.0; 2]);
        for i in 0..n {
            let (s, fb, r) = (self.projector[i], self.force[i], 1.0 / self.rho[i]);
            let a = [
                r * (s[0] * fb[0] + s[1] * fb[1]),
                r * (s[2] * fb[0] + s[3] * fb[1]),
            ];
            if two_part {
                self.force_velocity[i] = a;
            }
            self.vstar[i][0] += dt * a[0];
            self.vstar[i][1] += dt * a[1];
        }
        // Pressure (with the projection guard of a two-part pressure, pressure::projection),
        // its parts capped at the energy guard's limit: a part beyond it would end the run.
        let t0 = Instant::now();
        let cap = match self.energy.as_ref() {
            Some(budget) => 2.0 * budget.limit() / self.particle_area(),
            None => f64::INFINITY,
        };
        self.projection.set_energy_cap(cap);
        let pres = {
            let inp = pressure_input!(self, dt);
            self.projection.solve(
                &inp,
                &self.parts.p,
                self.last.gauge_lambda,
                &self.force_velocity,
            )
        };
        if let Some(k) = self.stages.iter().position(|s| *s == stage::PRESSURE) {
            self.stage_seconds[k] += t0.elapsed().as_secs_f64();
        }
        match pres {
            Ok(s) => {
                info.pressure = s.stats;
                info.projection_retries = s.retries;
                self.totals.projection_retries += s.retries as u64;
            }
            Err(e) => return Err(self.diverged("pressure_solver", e.to_string(), None)),
        }
        // Correction.
        let t0 = Instant::now();
        self.apply_correction(dt);
        info.gauge_lambda = self.projection.gauge();
        self.parts.p.copy_from_slice(self.projection.pressure());
        {
            self.div.resize(n, 0.0);
            self.st.divergence(&self.nb, &self.parts.v, &mut self.div);
            let fl = &self.div[nw..];
            let ss: f64 = fl.iter().map(|d| d * d).sum();
            info.divergence_rms = (ss / fl.len().max(1) as f64).sqrt();
            info.divergence_max_dt = fl.iter().fold(0.0f64, |m, d| m.max(d.abs())) * dt;
        }
        if let Some(k) = self.stages.iter().position(|s| *s == stage::CORRECTION) {
            self.stage_seconds[k] += t0.elapsed().as_secs_f64();
        }
        // Guard: non-finite fields.
        if let Some(i) = (0..n).find(|&i| {
            let v = self.parts.v[i];
            !(v[0].is_finite() && v[1].is_finite() && self.parts.p[i].is_finite())
        }) {
            let x = self.parts.x[i];
            return Err(self.diverged(
                "non_finite",
                "velocity or pressure is not finite".into(),
                Some(x),
            ));
        }
        // Guard: kinetic energy beyond what the forces can supply (guards.rs).
        let vol = self.particle_area();
        if let Some(budget) = self.energy.as_mut() {
            if let Some(g) = self.gravity {
                budget.add_gravity_work(&self.parts, &self.rho, vol, g, dt);
            }
            let ke = kinetic_energy(&self.parts, &self.rho, vol);
            let limit = budget.limit();
            if ke > limit {
                let x = self.parts.x.get(self.fastest_fluid()).copied();
                return Err(self.diverged(
                    "energy",
                    format!(
                        "kinetic energy {ke:.3e} J/m exceeds twice what the forces can supply ({limit:.3e} J/m); the fastest particle is here"
                    ),
                    x,
                ));
            }
        }
        // Motion.
        let t0 = Instant::now();
        let dom = self.domain;
        {
            let (x, v) = (&mut self.parts.x, &self.parts.v);
            x[nw..].par_iter_mut().zip(&v[nw..]).for_each(|(xi, vi)| {
                *xi = dom.wrap([xi[0] + dt * vi[0], xi[1] + dt * vi[1]]);
            });
        }
        if self.management_on && self.scene.scheme.shifting > 0.0 {
            let vmax_new = self.parts.v[nw..]
                .iter()
                .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
                .fold(0.0, f64::max);
            super::management::shift(
                &mut self.parts,
                &self.nb,
                &self.st,
                &dom,
                self.h,
                self.scene.scheme.shifting,
                vmax_new * dt,
                self.multiphase,
                &mut self.shift_scratch,
            );
        }
        if nw > 0 {
            // A fluid particle never comes closer than a quarter spacing to a wall: where the
            // flow runs into a wall (a spreading drop's stagnation point, free slip at a contact
            // line) the explicit position update would otherwise step particles through it.
            let gap = 0.25 * self.dx;
            self.parts.x[nw..].par_iter_mut().for_each(|p| {
                for k in 0..2 {
                    if !dom.periodic[k] {
                        p[k] = p[k].clamp(dom.min[k] + gap, dom.max[k] - gap);
                    }
                }
            });
        }
        if let Some(k) = self.stages.iter().position(|s| *s == stage::MOTION) {
            self.stage_seconds[k] += t0.elapsed().as_secs_f64();
        }
        self.lists_valid = false;
        if let Some(i) = (nw..n).find(|&i| !dom.contains(self.parts.x[i], 0.0)) {
            let x = self.parts.x[i];
            return Err(self.diverged(
                "left_domain",
                "a fluid particle crossed a wall".into(),
                Some(x),
            ));
        }
        self.time += dt;
        if (self.time - t_out).abs() <= 1e-9 * self.scene.output_interval() {
            self.time = t_out;
        }
        self.step += 1;
        self.totals.pressure_iterations += info.pressure.iterations as u64;
        self.totals.pressure_iterations_max = self
            .totals
            .pressure_iterations_max
            .max(info.pressure.iterations as u64);
        self.totals.viscous_iterations +=
            (info.viscous[0].iterations + info.viscous[1].iterations) as u64;
        self.last = info;
        Ok(info)
    }

    /// The body-force density F per particle (N/m^3).
    ///
    /// One phase: F = rho g. Several phases (balanced-force gravity, the analogue of moving the
    /// curvature to the interface in METHOD.md 5b): with rho g = grad(rho g.x) - (g.x) grad rho and
    /// g.x taken at the foot point x_F = x - phi grad phi / |grad phi|^2 on the interface,
    ///     F_i = sum_j G_ij rho_j g.(x_j - x_i) + (g . phi_i grad phi_i / |grad phi_i|^2) (G rho)_i,
    /// which is rho g in the bulk and, for a flat interface (g.x_F constant), the exact discrete
    /// gradient G(rho (g.x - g.x_F)): the compatible projection then holds a stratified fluid at
    /// rest to round-off, where plain rho g leaves a current (the LS gradient of a pressure cannot
    /// equal a smeared rho g everywhere). Offsets only: periodic sides need no special case.
    /// `dt` (s) is the step the force acts over (the contact-line friction's implicit factor).
    fn body_force(&mut self, dt: f64) {
        self.gravity_force();
        if let Some(sigma) = self.sigma {
            let t0 = Instant::now();
            // Keep phi a signed distance where the curvature is taken (METHOD.md 5b: re-initialise
            // when | |grad phi| - 1 | exceeds 0.15 in the band).
            {
                let (dom, reach, nw) = (self.domain, 1.5 * self.h, self.parts.n_wall);
                let x = &self.parts.x;
                self.interface.near_wall.clear();
                // Without walls the mask stays empty (read as false).
                self.interface
                    .near_wall
                    .extend((0..x.len()).filter(|_| nw > 0).map(|i| {
                        i >= nw
                            && (0..2).any(|k| {
                                !dom.periodic[k]
                                    && (x[i][k] - dom.min[k] < reach
                                        || dom.max[k] - x[i][k] < reach)
                            })
                    }));
            }
            if self.interface.phi_gradient_deviation > self.scene.scheme.reinit_threshold {
                let scheme = &self.scene.scheme;
                let settings = super::surface_tension::Reinitialisation {
                    band: 3.5 * self.h,
                    h: self.h,
                    relaxation: scheme.reinit_relaxation,
                    support: scheme.reinit_support,
                    check: scheme.reinit_check * self.dx,
                };
                let k = super::surface_tension::reinitialise(
                    &mut self.parts,
                    &self.nb,
                    &self.st,
                    &settings,
                    &mut self.interface.zero_level,
                );
                self.totals.reinitialised += k as u64;
                self.totals.reinitialisations += 1;
            }
            if let Some(w) = self.wetting.as_mut().filter(|w| w.extended()) {
                let band = 2.0 * self.h + self.dx;
                w.extend_at_contact_lines(&mut self.parts, &self.nb, self.h, band);
            }
            let line_force = self
                .wetting
                .as_ref()
                .is_some_and(|w| w.model() == LineModel::Force);
            if line_force {
                let (dom, h, dx) = (self.domain, self.h, self.dx);
                if let Some(w) = self.wetting.as_mut() {
                    w.find_contact_points(&self.parts, &self.nb, &dom, h, dx);
                    w.extend_from_points(&mut self.parts, &self.nb, &dom, h, 2.0 * h + dx);
                }
            }
            let method = match self.scene.scheme.curvature {
                crate::scene::CurvatureScheme::LevelSet => Curvature::LevelSet,
                crate::scene::CurvatureScheme::Colour => Curvature::Colour,
            };
            let colour = match self.scene.scheme.colour {
                crate::scene::ColourScheme::Shepard => Colour::Shepard,
                crate::scene::ColourScheme::Phase => Colour::Phase,
            };
            self.interface.compute(
                &self.parts,
                &self.nb,
                &self.st,
                self.h,
                self.dx,
                sigma,
                method,
                colour,
                &mut self.force,
            );
            if line_force {
                let (dom, h, vol) = (self.domain, self.h, self.particle_area());
                if let Some(w) = self.wetting.as_mut() {
                    w.line_force(
                        &self.parts,
                        &self.nb,
                        &dom,
                        &self.rho,
                        h,
                        vol,
                        sigma,
                        dt,
                        &mut self.force,
                    );
                }
            }
            if let Some(k) = self
                .stages
                .iter()
                .position(|s| *s == stage::SURFACE_TENSION)
            {
                self.stage_seconds[k] += t0.elapsed().as_secs_f64();
            }
        }
    }

    fn gravity_force(&mut self) {
        let n = self.parts.len();
        self.force.resize(n, [0.0; 2]);
        let Some(g) = self.gravity else {
            self.force.iter_mut().for_each(|f| *f = [0.0; 2]);
            return;
        };
        if !self.multiphase {
            for (f, r) in self.force.iter_mut().zip(&self.rho) {
                *f = [r * g[0], r * g[1]];
            }
            return;
        }
        self.grad_phi.resize(n, [0.0; 2]);
        self.grad_rho.resize(n, [0.0; 2]);
        self.st
            .gradient(&self.nb, &self.parts.phi, &mut self.grad_phi);
        self.st.gradient(&self.nb, &self.rho, &mut self.grad_rho);
        let (nb, st, rho, phi, gphi, grho) = (
            &self.nb,
            &self.st,
            &self.rho,
            &self.parts.phi,
            &self.grad_phi,
            &self.grad_rho,
        );
        self.force.par_iter_mut().enumerate().for_each(|(i, f)| {
            let mut a = [0.0; 2];
            for e in nb.range(i) {
                let j = nb.index[e] as usize;
                let off = nb.offset[e];
                let w = rho[j] * (g[0] * off[0] + g[1] * off[1]);
                a[0] += st.coef[e][1] * w;
                a[1] += st.coef[e][2] * w;
            }
            let gp = gphi[i];
            let g2 = gp[0] * gp[0] + gp[1] * gp[1];
            if g2 > 1e-12 {
                let s = phi[i] * (g[0] * gp[0] + g[1] * gp[1]) / g2;
                a[0] += s * grho[i][0];
                a[1] += s * grho[i][1];
            }
            *f = a;
        });
    }

    /// phi at the wall particles with the contact-angle condition, and the walls' velocity
    /// conditions for the step (free slip around a contact line), METHOD.md 6a.
    fn update_walls(&mut self) -> super::wetting::WallStats {
        let Some(w) = self.wetting.as_mut() else {
            return Default::default();
        };
        let t0 = Instant::now();
        let stats = w.apply(&mut self.parts, &self.nb, self.h);
        if let Some(k) = self.stages.iter().position(|s| *s == stage::WALLS) {
            self.stage_seconds[k] += t0.elapsed().as_secs_f64();
        }
        stats
    }

    /// The pressure that balances the body force at t = 0: the projection of S g,
    /// D S (1/rho) G p = D(S g), walls n . G p = n . rho g. A fluid at rest in equilibrium then
    /// starts (and stays) at rest instead of settling through a transient.
    fn initial_pressure(&mut self) -> Result<(), EngineError> {
        let n = self.parts.len();
        self.update_walls();
        // At rest: no line friction, whatever dt.
        self.body_force(0.0);
        self.projector.resize(n, [1.0, 0.0, 0.0, 1.0]);
        self.fill_projectors();
        self.vstar.resize(n, [0.0; 2]);
        self.source.resize(n, [0.0; 2]);
        for i in 0..n {
            let s = self.projector[i];
            let a = [
                self.force[i][0] / self.rho[i],
                self.force[i][1] / self.rho[i],
            ];
            self.vstar[i] = [s[0] * a[0] + s[1] * a[1], s[2] * a[0] + s[3] * a[1]];
            self.source[i] = self.force[i];
        }
        let inp = pressure_input!(self, 1.0);
        match self.projection.solve_whole(&inp) {
            Ok(_) => {
                self.parts.p.copy_from_slice(self.projection.pressure());
                self.last.gauge_lambda = self.projection.gauge();
                Ok(())
            }
            Err(e) => Err(self.diverged("pressure_solver", format!("initial pressure: {e}"), None)),
        }
    }

    fn fill_projectors(&mut self) {
        let nw = self.parts.n_wall;
        for i in 0..self.parts.len() {
            self.projector[i] = if i < nw {
                match self.parts.wall_bc[i] {
                    WallBc::NoSlip | WallBc::Corner => [0.0; 4],
                    WallBc::FreeSlip
                        if self.wetting.as_ref().is_some_and(|w| !w.slip_corrected(i)) =>
                    {
                        [0.0; 4]
                    }
                    WallBc::FreeSlip => {
                        let nr = self.parts.wall_normal[i];
                        let t = [-nr[1], nr[0]];
                        [t[0] * t[0], t[0] * t[1], t[1] * t[0], t[1] * t[1]]
                    }
                }
            } else {
                [1.0, 0.0, 0.0, 1.0]
            };
        }
    }

    /// The fluid particle with the largest speed (the first wall index without fluid).
    fn fastest_fluid(&self) -> usize {
        let nw = self.parts.n_wall;
        (nw..self.parts.len())
            .max_by(|&a, &b| {
                let (va, vb) = (self.parts.v[a], self.parts.v[b]);
                (va[0] * va[0] + va[1] * va[1]).total_cmp(&(vb[0] * vb[0] + vb[1] * vb[1]))
            })
            .unwrap_or(nw)
    }

    /// The correction v = v* - dt S (G p) / rho from the pressure of the last solve (pressure::correct).
    fn apply_correction(&mut self, dt: f64) {
        let n = self.parts.len();
        self.grad_p.resize(n, [0.0; 2]);
        // The correction reads v* only; move v out so the input can borrow the particles.
        let mut v = std::mem::take(&mut self.parts.v);
        let inp = pressure_input!(self, dt);
        pressure::correct(&inp, self.projection.pressure(), &mut self.grad_p, &mut v);
        self.parts.v = v;
    }

    /// Area per fluid particle (m^2): the box over the fluid particle count.
    pub fn particle_area(&self) -> f64 {
        let ext = self.domain.extent();
        ext[0] * ext[1] / self.parts.n_fluid().max(1) as f64
    }

    fn diverged(&self, guard: &'static str, detail: String, at: Option<Vec2>) -> EngineError {
        EngineError::Diverged {
            guard,
            detail,
            step: self.step,
            time: self.time,
            position: at,
        }
    }

    /// The bordered pressure system A [p; lambda] = b of the last solve (benchmarks, solver
    /// studies).
    pub fn pressure_system(&self) -> (&Csr, &[f64]) {
        self.projection.system()
    }

    /// Pressure solver factorisations so far (both parts of a stabilised projection).
    pub fn factorisations(&self) -> usize {
        self.projection.factorisations()
    }

    /// The pressure solvers' state (what a checkpoint carries): per pressure system (the
    /// body-force or only one, then the velocity part's), the matrix its LU was built from, that
    /// LU's column order and precision, and the factorisation count.
    pub fn solver_state(&self) -> [crate::engine::pressure::projection::SolverState<'_>; 2] {
        self.projection.solver_state()
    }

    /// Restore solver state from a checkpoint (in the order of [`Self::solver_state`]).
    pub(crate) fn restore_solver(
        &mut self,
        state: [crate::engine::pressure::projection::SavedSolver; 2],
    ) -> Result<(), EngineError> {
        self.projection
            .restore(state)
            .map_err(|e| EngineError::Checkpoint(e.to_string()))
    }

    /// Divergence of the last corrected velocity per particle (1/s).
    pub fn divergence(&self) -> &[f64] {
        &self.div
    }
}

/// Run `f` on a worker of the current rayon pool: in place when called from one (the service's
/// jobs run inside `pool.install`), inside `rayon::scope` otherwise. Called from a thread outside
/// the pool (a test harness, the CLI's main thread, a benchmark), every parallel loop of a step
/// (each SpMV and vector update of the Krylov solves, thousands per step) would be handed to the
/// pool and waited for; that hand-off cost the integration tests 30 % of their time (1367 s
/// against 953 s on 2 cores, system time 439 s against 82 s, PERFORMANCE.md). The engine's
/// reductions work in fixed chunks, so the answer does not depend on where it runs.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

/// The wall treatment of a multiphase scene with walls: contact angles per side (90 where
/// absent), the wetting phase's side of phi, the scheme, and the scene's wall conditions.
fn wetting_of(scene: &Scene, parts: &Particles, dx: f64) -> Wetting {
    use crate::scene::{Boundary, Slip, WettingScheme};
    let sides = scene.sides();
    let slip = |bd: &Boundary| match bd {
        Boundary::Wall { slip, .. } => *slip,
        Boundary::Periodic => Slip::NoSlip,
    };
    let angles = [0, 1, 2, 3].map(|k| scene.contact_angle_deg(k));
    // phi > 0 in the non-background phases; the wetting phase defaults to phases[1].
    let positive = !scene.background_wets();
    let placement = match scene.scheme.wetting {
        WettingScheme::ContactPoint => Placement::ContactPoint,
        WettingScheme::WallParticle => Placement::WallParticle,
    };
    let base: Vec<WallBc> = (0..parts.n_wall)
        .map(|i| match super::wetting::side_of(parts.wall_normal[i]) {
            None => WallBc::Corner,
            Some(k) => match slip(sides[k]) {
                Slip::NoSlip => WallBc::NoSlip,
                Slip::FreeSlip => WallBc::FreeSlip,
            },
        })
        .collect();
    Wetting::new(
        angles,
        positive,
        placement,
        scene.scheme.contact_line_slip,
        base,
        match scene.scheme.contact_line {
            crate::scene::ContactLineScheme::Fitted => LineModel::Fitted,
            crate::scene::ContactLineScheme::Extended => LineModel::Extended,
            crate::scene::ContactLineScheme::Force => LineModel::Force,
        },
    )
    .with_friction(scene.scheme.contact_line_friction)
    .with_hydrostatics(
        hydrostatic_fit(scene, dx),
        scene.scheme.contact_fit == crate::scene::ContactFit::HydrostaticArc,
    )
}

/// The curvature gradient the force scheme's contact fit holds (`scheme.contact_fit`), or None
/// for the quadratic fit: `hydrostatic` and `hydrostatic_arc` always take
/// [`hydrostatic_curvature_gradient`] (zero without gravity); `auto` takes it only where it is
/// non-zero and the capillary length spans at least `quality::CAPILLARY_LENGTH_SPACINGS`
/// lattice spacings `dx` (m).
fn hydrostatic_fit(scene: &Scene, dx: f64) -> Option<[f64; 2]> {
    use crate::scene::ContactFit;
    let g = hydrostatic_curvature_gradient(scene);
    match scene.scheme.contact_fit {
        ContactFit::Quadratic => None,
        ContactFit::Hydrostatic | ContactFit::HydrostaticArc => Some(g),
        ContactFit::Auto => {
            let resolved = crate::engine::quality::capillary_length(scene, dx)
                .is_some_and(|(_, per)| per >= crate::engine::quality::CAPILLARY_LENGTH_SPACINGS);
            (g != [0.0, 0.0] && resolved).then_some(g)
        }
    }
}

/// G = (rho_+ - rho_-) g / sigma (1/m^2), rho_+ the density of the phi > 0 phase (the phases
/// after the background `phases[0]`): the rate at which a resting interface's curvature changes
/// along g (`Wetting::with_hydrostatics`). Zero without gravity or surface tension, and with
/// more than two phases (no single density jump).
fn hydrostatic_curvature_gradient(scene: &Scene) -> [f64; 2] {
    if scene.phases.len() != 2 {
        return [0.0, 0.0];
    }
    scene.capillary_gradient(1).unwrap_or([0.0, 0.0])
}
