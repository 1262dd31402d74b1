//! Adaptive time step (METHOD.md 7): the smallest of the active limits wins.
//!     motion:   dt <= C_cfl h / max|v|
//!     gravity:  dt <= 0.25 sqrt(h / |g|)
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
        }
    }

    /// A number for the numeric diagnostics table (0 cfl, 1 gravity, 2 dt_max, 3 output).
    pub fn code(&self) -> f64 {
        *self as u8 as f64
    }
}

/// Choose dt at time `t` with the next output at `t_out`.
pub fn choose_dt(
    scene: &Scene,
    h: f64,
    vmax: f64,
    gravity: Option<Vec2>,
    t: f64,
    t_out: f64,
) -> (f64, DtLimit) {
    let mut dt = f64::INFINITY;
    let mut lim = DtLimit::Output;
    if vmax > 0.0 {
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
