//! The pressure equation, in two discretisations behind one trait (METHOD.md 4 step 3, 5a):
//! [`compatible::Compatible`] (the default) and [`classic::Classic`] (the constrained-LS row).
//!
//! Both give a pure-Neumann problem whose constants form the null space. The gauge is fixed by
//! bordering with the mean of the wall pressures (or of all pressures without walls):
//!     [A e; e^T 0] [p; lambda] = [b; 0],  e = indicator(gauge set) / |gauge set|,
//! so the incompatibility of b lands as a uniform lambda in the wall rows only and the fluid rows,
//! with them D v = 0, hold exactly (METHOD.md 5c).

pub mod classic;
pub mod compatible;
pub mod projection;

use rayon::prelude::*;

use super::domain::Vec2;
use super::least_squares::Stencils;
use super::neighbours::Neighbours;
use super::particles::Particles;
use super::sparse::{assemble_rows, Csr, RowAccumulator};

/// Per-particle velocity projector S_k of the correction v_k = v*_k - dt S_k G_k p / rho_k,
/// stored row-major as [s_xx, s_xy, s_yx, s_yy]: identity for fluid, zero at no-slip walls, the
/// tangential projector t t^T at free-slip walls.
pub type Projector = [f64; 4];

/// What the pressure equation of one step sees.
pub struct PressureInput<'a> {
    /// Neighbour lists.
    pub nb: &'a Neighbours,
    /// Stencils.
    pub st: &'a Stencils,
    /// Particles.
    pub parts: &'a Particles,
    /// Density per particle (kg/m^3).
    pub rho: &'a [f64],
    /// Time step (s).
    pub dt: f64,
    /// Predicted velocity v* (with dt F_s / rho already added on fluid particles).
    pub vstar: &'a [Vec2],
    /// Momentum source at each particle, rho g + F_s (N/m^3): the wall Neumann data.
    pub source: &'a [Vec2],
    /// Velocity projector per particle.
    pub projector: &'a [Projector],
}

/// A pressure discretisation: it assembles the (unbordered) rows of A p = b.
pub trait PressureEquation: Send + Sync {
    /// Name shown in summaries.
    fn name(&self) -> &'static str;
    /// Write row i into `acc` (column, value pairs may repeat) and return its right-hand side.
    fn row(
        &self,
        input: &PressureInput<'_>,
        i: usize,
        acc: &mut RowAccumulator,
        scratch: &mut Vec<f64>,
    ) -> f64;
}

/// Assemble the bordered system of `eq` into `a` and `b` (size n + 1).
pub fn assemble_bordered(
    eq: &dyn PressureEquation,
    input: &PressureInput<'_>,
    a: &mut Csr,
    b: &mut Vec<f64>,
) {
    let n = input.parts.len();
    let n_wall = input.parts.n_wall;
    let g1 = if n_wall > 0 { n_wall } else { n };
    let e = 1.0 / g1 as f64;
    assemble_rows(n, n + 1, a, b, |i, acc, scratch| {
        let r = eq.row(input, i, acc, scratch);
        if i < g1 {
            acc.add(n, e);
        }
        r
    });
    // The gauge row: the mean over the gauge set is zero.
    a.n = n + 1;
    for j in 0..g1 {
        a.col.push(j as u32);
        a.val.push(e);
    }
    a.row_ptr.push(a.col.len());
    b.push(0.0);
}

/// The stabilised system of the velocity part of the pressure (METHOD.md 4 step 3):
///     A_s = (1 - tau) A + tau L_c / rho_i   on fluid rows (wall and gauge rows as in A),
///     b_s = rhs(i): b - b_f for the velocity part (the full right-hand side less the force
///                   part), b_f for a guard's retry of the body-force part,
/// with A the bordered compatible operator and L_c the compact least-squares Laplacian
/// sum_j (c_xx + c_yy)_ij p_j. On a jittered cloud A has isolated near-null modes localised where
/// the cloud is irregular (eigenvalues ~1e-4 of the operator's scale, |G z| small but not zero);
/// composed with the filtered viscous rows the projection amplified one of them by 1.14 per
/// step, whatever dt. The compact part lifts them: the same step map's spectral radius is
/// 0.9999 at tau = 1e-3..1e-2. Only the velocity part p_v is solved with A_s; the body-force
/// part keeps A, so a force that is a discrete gradient is still balanced exactly.
pub fn stabilised(
    input: &PressureInput<'_>,
    a: &Csr,
    tau: f64,
    rhs: impl Fn(usize) -> f64 + Sync,
    out: &mut Csr,
    out_b: &mut Vec<f64>,
) {
    let n = input.parts.len();
    let (nb, st, parts) = (input.nb, input.st, input.parts);
    assemble_rows(a.n, a.n, out, out_b, |i, acc, _| {
        let fluid = i < n && !parts.is_wall(i);
        let scale = if fluid { 1.0 - tau } else { 1.0 };
        for k in a.row_ptr[i]..a.row_ptr[i + 1] {
            acc.add(a.col[k] as usize, scale * a.val[k]);
        }
        if fluid {
            let f = tau / input.rho[i];
            for e in nb.range(i) {
                let c = &st.coef[e];
                acc.add(nb.index[e] as usize, f * (c[3] + c[5]));
            }
        }
        rhs(i)
    });
}

/// The body-force part of the right-hand side of the compatible rows: D(S F / rho) on fluid
/// rows (`force_velocity` holds S F / rho per particle), n_w . (rho g + F_s) on wall rows (as in
/// the full right-hand side), 0 in the gauge row.
pub fn force_rhs(input: &PressureInput<'_>, force_velocity: &[Vec2], b: &mut Vec<f64>) {
    let n = input.parts.len();
    b.resize(n, 0.0);
    input.st.divergence(input.nb, force_velocity, b);
    for (i, r) in b.iter_mut().enumerate().take(input.parts.n_wall) {
        let (nrm, s) = (input.parts.wall_normal[i], input.source[i]);
        *r = nrm[0] * s[0] + nrm[1] * s[1];
    }
    b.push(0.0);
}

/// Apply the correction v = v* - dt S (G p) / rho; returns G p per particle in `grad_p`.
pub fn correct(input: &PressureInput<'_>, p: &[f64], grad_p: &mut [Vec2], v: &mut [Vec2]) {
    input.st.gradient(input.nb, p, grad_p);
    let dt = input.dt;
    v.par_iter_mut().enumerate().for_each(|(k, vk)| {
        let s = input.projector[k];
        let g = grad_p[k];
        let f = dt / input.rho[k];
        let vs = input.vstar[k];
        vk[0] = vs[0] - f * (s[0] * g[0] + s[1] * g[1]);
        vk[1] = vs[1] - f * (s[2] * g[0] + s[3] * g[1]);
    });
}

/// Size of the right-hand side without cancellation: per row, the sum of |D_ik| |v*_k| / dt
/// (fluid rows) or |rho g + F_s| (wall rows); its norm sets the absolute floor of the solve.
pub fn rhs_scale(input: &PressureInput<'_>) -> f64 {
    let n = input.parts.len();
    let s: f64 = (0..n)
        .into_par_iter()
        .map(|i| {
            let r = if input.parts.is_wall(i) {
                let s = input.source[i];
                (s[0] * s[0] + s[1] * s[1]).sqrt()
            } else {
                let mut m = 0.0;
                for e in input.nb.range(i) {
                    let c = &input.st.coef[e];
                    let v = input.vstar[input.nb.index[e] as usize];
                    m += c[1].abs() * v[0].abs() + c[2].abs() * v[1].abs();
                }
                m / input.dt
            };
            r * r
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum();
    s.sqrt()
}
