//! Adaptive time step (METHOD.md 7): the smallest of the active limits wins.
//!     motion:   dt <= C_cfl h / max|v|
//!     gravity:  dt <= 0.25 sqrt(h / |g|)
//!     capillary: dt <= 0.5 sqrt(rho_mean / rho_max) sqrt(rho_mean dx^3 / (2 pi sigma)),
//!               rho_mean the mean of the extreme phase densities (Brackbill; 0.5 as in the shared
//!               studies). The factor sqrt(rho_mean / rho_max) (1 at equal densities, 1/sqrt(2)
//!               at large ratios) is measured, not derived: a water/air sessile drop at 90 deg
//!               (ratio 830, R0/dx 10) grew a gas-side current and blew up after ~1000 steps
//!               at 0.5, and held (max|v| 0.02 m/s over 5 capillary times) at 0.36.
//!     cap:      dt <= time.dt_max, and never past the next output time.
//! The viscous limit does not apply: viscosity is implicit.

use crate::scene::Scene;

use super::domain::Vec2;

/// Which limit set the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DtLimit {
    /// Motion CFL.
    #[default]
    Cfl,
    /// Gravity.
    Gravity,
    /// The scene's dt_max.
    DtMax,
    /// Capillary waves (Brackbill).
    Capillary,
    /// Landing on an output time.
    Output,
}

impl DtLimit {
    /// Name for diagnostics.
    pub fn name(&self) -> &'static str {
        match self {
            DtLimit::Cfl => "cfl",
            DtLimit::Gravity => "gravity",
            DtLimit::DtMax => "dt_max",
            DtLimit::Output => "output",
            DtLimit::Capillary => "capillary",
        }
    }

    /// A number for the numeric diagnostics table (0 cfl, 1 gravity, 2 dt_max, 3 output,
    /// 4 capillary).
    pub fn code(&self) -> f64 {
        match self {
            DtLimit::Cfl => 0.0,
            DtLimit::Gravity => 1.0,
            DtLimit::DtMax => 2.0,
            DtLimit::Output => 3.0,
            DtLimit::Capillary => 4.0,
        }
    }
}

/// The capillary time at the spacing, t_c = sqrt(rho_mean dx^3 / (2 pi sigma)), rho_mean the
/// mean of the extreme phase densities; None without surface tension or a second phase.
pub fn capillary_time(scene: &Scene, dx: f64) -> Option<f64> {
    let sigma = scene.sigma()?;
    if !scene.is_multiphase() {
        return None;
    }
    let rmean = 0.5 * (density_max(scene) + density_min(scene));
    Some((rmean * dx.powi(3) / (2.0 * std::f64::consts::PI * sigma)).sqrt())
}

fn density_max(scene: &Scene) -> f64 {
    scene.phases.iter().map(|p| p.density).fold(0.0, f64::max)
}

fn density_min(scene: &Scene) -> f64 {
    scene
        .phases
        .iter()
        .map(|p| p.density)
        .fold(f64::INFINITY, f64::min)
}

/// The time scale t_f of the velocity filter (`scheme.velocity_filter`): the capillary time at
/// the spacing, or without surface tension the viscous time dx^2 / nu_max; None if neither
/// exists (no surface tension, no viscosity).
pub fn filter_time(scene: &Scene, dx: f64) -> Option<f64> {
    if let Some(t) = capillary_time(scene, dx) {
        return Some(t);
    }
    let nu = scene
        .phases
        .iter()
        .filter(|p| p.density > 0.0)
        .map(|p| p.viscosity / p.density)
        .fold(0.0, f64::max);
    (nu > 0.0).then(|| dx * dx / nu)
}

/// Choose dt at time `t` with the next output at `t_out`.
pub fn choose_dt(
    scene: &Scene,
    h: f64,
    dx: f64,
    vmax: f64,
    gravity: Option<Vec2>,
    t: f64,
    t_out: f64,
) -> (f64, DtLimit) {
    let mut dt = f64::INFINITY;
    let mut lim = DtLimit::Output;
    if let Some(tc) = capillary_time(scene, dx) {
        let rmax = density_max(scene);
        let rmean = 0.5 * (rmax + density_min(scene));
        dt = 0.5 * (rmean / rmax).sqrt() * tc;
        lim = DtLimit::Capillary;
    }
    if vmax > 0.0 && scene.time.cfl * h / vmax < dt {
        dt = scene.time.cfl * h / vmax;
        lim = DtLimit::Cfl;
    }
    if let Some(g) = gravity {
        let gd = 0.25 * (h / (g[0] * g[0] + g[1] * g[1]).sqrt()).sqrt();
        if gd < dt {
            dt = gd;
            lim = DtLimit::Gravity;
        }
    }
    if let Some(m) = scene.time.dt_max {
        if m < dt {
            dt = m;
            lim = DtLimit::DtMax;
        }
    }
    // Land on the next output time in equal steps (never a sliver of a step).
    let remaining = (t_out - t).max(0.0);
    if remaining > 0.0 {
        if dt >= remaining {
            return (remaining, DtLimit::Output);
        }
        let k = (remaining / dt).ceil();
        if k <= 2.0 {
            return (remaining / k, lim);
        }
    } else if !dt.is_finite() {
        dt = scene.output_interval();
    }
    (dt, lim)
}
