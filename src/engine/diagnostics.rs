//! Diagnostics computed at output times: the general ones of every run and, for a validation
//! case, the measured quantity next to its exact answer (`cases`).

use serde::ser::{Serialize, SerializeMap, Serializer};

use crate::cases;
use crate::scene::Case;

use super::simulation::Simulation;

/// One diagnostics record: named numbers in a fixed order (the CSV columns).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// (name, value) pairs.
    pub values: Vec<(&'static str, f64)>,
}

impl Record {
    /// Append a value.
    pub fn push(&mut self, name: &'static str, v: f64) {
        self.values.push((name, v));
    }

    /// Look a value up.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }
}

impl Serialize for Record {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.values.len()))?;
        for (k, v) in &self.values {
            // JSON has no NaN: a value that cannot be computed is written as null.
            if v.is_finite() {
                m.serialize_entry(k, v)?;
            } else {
                m.serialize_entry(k, &Option::<f64>::None)?;
            }
        }
        m.end()
    }
}

/// Exact answers and relative errors of a validation case at one time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaseValues {
    /// Measured quantities (go into `final`).
    pub measured: Record,
    /// Exact values.
    pub analytic: Record,
    /// Relative errors.
    pub errors: Record,
}

/// Compute the record of the current state.
pub fn record(sim: &mut Simulation) -> (Record, CaseValues) {
    let mut r = Record::default();
    let nw = sim.parts.n_wall;
    let nf = sim.parts.n_fluid();
    let ext = sim.domain.extent();
    let vol = ext[0] * ext[1] / nf.max(1) as f64;
    let (mut vmax, mut ke) = (0.0f64, 0.0);
    let scene = sim.scene().clone();
    let rho_of = |ph: u8| scene.phases[ph as usize].density;
    for i in nw..sim.parts.len() {
        let v = sim.parts.v[i];
        let s2 = v[0] * v[0] + v[1] * v[1];
        vmax = vmax.max(s2.sqrt());
        ke += 0.5 * rho_of(sim.parts.phase[i]) * s2 * vol;
    }
    let last = sim.last;
    let dx = sim.dx;
    let (nb, _) = sim.neighbours();
    let mut nn_min = f64::INFINITY;
    for i in nw..nb.len() {
        for e in nb.range(i).skip(1) {
            let d = nb.offset[e];
            nn_min = nn_min.min((d[0] * d[0] + d[1] * d[1]).sqrt());
        }
    }
    r.push("time", sim.time);
    r.push("step", sim.step as f64);
    r.push("dt", last.dt);
    r.push("dt_limit", last.limiter.code());
    r.push("particles", nf as f64);
    r.push("max_speed", vmax);
    r.push("kinetic_energy", ke);
    r.push("divergence_rms", last.divergence_rms);
    r.push("divergence_max_dt", last.divergence_max_dt);
    r.push("pressure_iterations", last.pressure.iterations as f64);
    r.push("pressure_residual", last.pressure.residual);
    r.push(
        "viscous_iterations",
        (last.viscous[0].iterations + last.viscous[1].iterations) as f64,
    );
    r.push("nn_min", nn_min / dx);
    r.push("fit_fallbacks", last.fallbacks as f64);
    r.push("filled", sim.totals.filled as f64);
    r.push("merged", sim.totals.merged as f64);
    let cv = match &scene.case {
        Some(Case::Hydrostatic) => cases::hydrostatic(sim),
        Some(Case::Poiseuille) => cases::poiseuille(sim),
        Some(Case::TaylorGreen) => cases::taylor_green(sim),
        None => CaseValues::default(),
    };
    for (k, v) in &cv.measured.values {
        r.push(k, *v);
    }
    (r, cv)
}
