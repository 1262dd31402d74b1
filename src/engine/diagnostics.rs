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
    if sim.is_multiphase() {
        interface_diagnostics(sim, &mut r);
    }
    let cv = match &scene.case {
        Some(Case::Hydrostatic) => cases::hydrostatic(sim),
        Some(Case::Poiseuille) => cases::poiseuille(sim),
        Some(Case::TaylorGreen) => cases::taylor_green(sim),
        Some(Case::StaticDrop) => cases::static_drop(sim, &r),
        Some(Case::SquareDrop) => cases::square_drop(sim, &r),
        Some(Case::OscillatingDrop) => cases::oscillating_drop(sim, &r),
        Some(Case::RayleighTaylor) => cases::rayleigh_taylor(sim),
        None => CaseValues::default(),
    };
    for (k, v) in &cv.measured.values {
        r.push(k, *v);
    }
    (r, cv)
}

/// Points where phi changes sign along close neighbour pairs (linear interpolation).
pub fn zero_crossings(sim: &mut Simulation) -> Vec<[f64; 2]> {
    let h = sim.h;
    let nw = sim.parts.n_wall;
    let phi = sim.parts.phi.clone();
    let x = sim.parts.x.clone();
    let dom = sim.domain;
    let (nb, _) = sim.neighbours();
    let mut pts = Vec::new();
    for i in nw..nb.len() {
        if phi[i] < 0.0 {
            continue;
        }
        for e in nb.range(i).skip(1) {
            let j = nb.index[e] as usize;
            if j < nw || phi[j] >= 0.0 {
                continue;
            }
            let d = nb.offset[e];
            if d[0] * d[0] + d[1] * d[1] > 0.25 * h * h {
                continue;
            }
            let t = phi[i] / (phi[i] - phi[j]);
            pts.push(dom.wrap([x[i][0] + t * d[0], x[i][1] + t * d[1]]));
        }
    }
    pts
}

/// Area inside a closed star-shaped contour given by unordered points (sorted by angle about
/// their centroid, shoelace formula), with the centroid.
pub fn contour_area(pts: &[[f64; 2]]) -> (f64, [f64; 2]) {
    if pts.len() < 3 {
        return (0.0, [f64::NAN, f64::NAN]);
    }
    let m = pts.len() as f64;
    let c = [
        pts.iter().map(|p| p[0]).sum::<f64>() / m,
        pts.iter().map(|p| p[1]).sum::<f64>() / m,
    ];
    let mut sorted: Vec<(f64, [f64; 2])> = pts
        .iter()
        .map(|p| ((p[1] - c[1]).atan2(p[0] - c[0]), *p))
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut a = 0.0;
    for k in 0..sorted.len() {
        let p = sorted[k].1;
        let q = sorted[(k + 1) % sorted.len()].1;
        a += p[0] * q[1] - q[0] * p[1];
    }
    (0.5 * a.abs(), c)
}

/// Interface diagnostics of a multiphase state.
fn interface_diagnostics(sim: &mut Simulation, r: &mut Record) {
    let h = sim.h;
    let nw = sim.parts.n_wall;
    let n = sim.parts.len();
    let ext = sim.domain.extent();
    let vol = ext[0] * ext[1] / sim.parts.n_fluid().max(1) as f64;
    let scene = sim.scene().clone();
    let (mut nl, mut cx, mut cy) = (0usize, 0.0, 0.0);
    for i in nw..n {
        if sim.parts.phase[i] != 0 {
            nl += 1;
            cx += sim.parts.x[i][0];
            cy += sim.parts.x[i][1];
        }
    }
    let (cx, cy) = if nl > 0 {
        (cx / nl as f64, cy / nl as f64)
    } else {
        (f64::NAN, f64::NAN)
    };
    let mut moment = 0.0;
    let (mut pin, mut nin, mut pout, mut nout) = (0.0, 0usize, 0.0, 0usize);
    for i in nw..n {
        let x = sim.parts.x[i];
        if sim.parts.phase[i] != 0 {
            moment += (x[0] - cx).powi(2) - (x[1] - cy).powi(2);
        }
        let phi = sim.parts.phi[i];
        if phi > 2.0 * h {
            pin += sim.parts.p[i];
            nin += 1;
        } else if phi < -2.0 * h {
            pout += sim.parts.p[i];
            nout += 1;
        }
    }
    let jump = if nin > 0 && nout > 0 {
        pin / nin as f64 - pout / nout as f64
    } else {
        f64::NAN
    };
    let pts = zero_crossings(sim);
    let (area_c, _) = contour_area(&pts);
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &pts {
        xmin = xmin.min(p[0]);
        xmax = xmax.max(p[0]);
        ymin = ymin.min(p[1]);
        ymax = ymax.max(p[1]);
    }
    let mu_max = scene.phases.iter().map(|p| p.viscosity).fold(0.0, f64::max);
    let vmax = r.get("max_speed").unwrap_or(0.0);
    r.push("liquid_area", nl as f64 * vol);
    r.push("liquid_area_contour", area_c);
    r.push("centroid_x", cx);
    r.push("centroid_y", cy);
    r.push("x_extent", xmax - xmin);
    r.push("y_extent", ymax - ymin);
    r.push(
        "shape_moment",
        if nl > 0 { moment / nl as f64 } else { f64::NAN },
    );
    r.push("pressure_jump", jump);
    if let Some(sigma) = scene.sigma() {
        r.push("capillary_number", mu_max * vmax / sigma);
        r.push(
            "phi_gradient_deviation",
            sim.interface.phi_gradient_deviation,
        );
    }
}
