//! Weighted least-squares derivative stencils (METHOD.md 2) and the constrained least-squares
//! rows of second-order PDEs (METHOD.md 3).
//!
//! At particle i with neighbours j (i itself included) and scaled offsets d_j = (x_j - x_i)/h,
//! fit the second-order Taylor polynomial with basis
//!     P(d) = (1, d_x, d_y, d_x^2/2, d_x d_y, d_y^2/2)
//! by minimising sum_j w_j (P(d_j) . a - f_j)^2 with w_j = exp(-alpha |d_j|^2). With
//! M = sum_j w_j P_j P_j^T the solution is a = M^-1 sum_j w_j P_j f_j, so every derivative is a
//! stencil sum_j beta_ij f_j with beta_ij = (M^-1 P_j w_j)_m / h^k (k the derivative order).
//! Stencils are computed once per step and reused for every field.

use nalgebra::{Cholesky, Matrix6, Vector6};
use rayon::prelude::*;

use super::domain::Vec2;
use super::neighbours::Neighbours;

/// Kernel exponent alpha in w = exp(-alpha r^2 / h^2) (METHOD.md 2).
pub const KERNEL_ALPHA: f64 = 6.25;

/// Largest accepted condition estimate of a normal matrix before falling back.
const MAX_CONDITION: f64 = 1e10;

/// Fit quality of a particle's stencil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum FitQuality {
    /// Full second-order fit.
    #[default]
    Second = 0,
    /// Ill-conditioned cloud: first-order fit (Hessian zero).
    First = 1,
    /// Too few neighbours for any gradient: Shepard value only.
    Isolated = 2,
}

/// Stencil coefficients per neighbour entry: value, d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2.
pub type Coef = [f64; 6];

/// The per-step stencils of every particle, aligned with the neighbour lists.
#[derive(Debug, Default, Clone)]
pub struct Stencils {
    /// Coefficients per neighbour entry (already divided by h^k).
    pub coef: Vec<Coef>,
    /// Kernel weights per neighbour entry.
    pub weight: Vec<f64>,
    /// Fit quality per particle.
    pub quality: Vec<FitQuality>,
    /// Condition estimate of each normal matrix (ratio of extreme Cholesky pivots squared).
    pub condition: Vec<f64>,
    /// The weighted normal matrix M_i = sum_j w_ij p_ij p_ij^T of each particle (p the scaled
    /// Taylor basis), packed lower triangle row by row (21 values; the triangle the Cholesky
    /// factorisation reads, so a constrained row is bit-identical to one that re-forms M_i): formed once by
    /// [`Stencils::build`] and reused by every constrained row of the step
    /// ([`constrained_row`]: the viscous components, the classic pressure row).
    pub normal: Vec<[f64; 21]>,
    /// Neighbour radius used.
    pub h: f64,
}

/// Kernel weight for a scaled squared distance q2 = r^2 / h^2.
#[inline]
pub fn kernel(q2: f64) -> f64 {
    if q2 <= 1.0 {
        (-KERNEL_ALPHA * q2).exp()
    } else {
        0.0
    }
}

/// Taylor basis at scaled offset d.
#[inline]
pub fn basis(d: Vec2) -> Vector6<f64> {
    Vector6::new(
        1.0,
        d[0],
        d[1],
        0.5 * d[0] * d[0],
        d[0] * d[1],
        0.5 * d[1] * d[1],
    )
}

/// Normal matrix of particle i and the condition estimate from its Cholesky factor.
fn normal_matrix(nb: &Neighbours, i: usize, h: f64) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    for k in nb.range(i) {
        let d = [nb.offset[k][0] / h, nb.offset[k][1] / h];
        let w = kernel(d[0] * d[0] + d[1] * d[1]);
        let p = basis(d);
        m += w * p * p.transpose();
    }
    m
}

/// Pack the lower triangle of a symmetric 6x6 matrix row by row.
fn pack(m: &Matrix6<f64>) -> [f64; 21] {
    let mut out = [0.0; 21];
    let mut q = 0;
    for r in 0..6 {
        for c in 0..=r {
            out[q] = m[(r, c)];
            q += 1;
        }
    }
    out
}

/// The symmetric matrix of a packed lower triangle.
fn unpack(p: &[f64; 21]) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    let mut q = 0;
    for r in 0..6 {
        for c in 0..=r {
            m[(r, c)] = p[q];
            m[(c, r)] = p[q];
            q += 1;
        }
    }
    m
}

fn cholesky_condition(ch: &Cholesky<f64, nalgebra::U6>) -> f64 {
    let l = ch.l_dirty();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for k in 0..6 {
        let d = l[(k, k)] * l[(k, k)];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    if lo > 0.0 {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Solve the 6x6 SPD system A y = e0 (first column of A^-1); None if A is not positive definite
/// or too ill-conditioned.
pub fn first_column_of_inverse(a: Matrix6<f64>) -> Option<(Vector6<f64>, f64)> {
    let ch = Cholesky::new(a)?;
    let cond = cholesky_condition(&ch);
    if cond > MAX_CONDITION || !cond.is_finite() {
        return None;
    }
    let mut e0 = Vector6::zeros();
    e0[0] = 1.0;
    Some((ch.solve(&e0), cond))
}

impl Stencils {
    /// Build the stencils of every particle on the current neighbour lists.
    pub fn build(&mut self, nb: &Neighbours, h: f64) {
        let n = nb.len();
        let ne = nb.index.len();
        self.h = h;
        self.coef.resize(ne, [0.0; 6]);
        self.weight.resize(ne, 0.0);
        self.quality.resize(n, FitQuality::Second);
        self.condition.resize(n, 1.0);
        self.normal.resize(n, [0.0; 21]);
        // Split the flat per-entry arrays at the row starts so rows fill in parallel.
        let mut rows: Vec<(&mut [Coef], &mut [f64])> = Vec::with_capacity(n);
        {
            let mut rc: &mut [Coef] = &mut self.coef;
            let mut rw: &mut [f64] = &mut self.weight;
            for i in 0..n {
                let len = nb.start[i + 1] - nb.start[i];
                let (a, b) = rc.split_at_mut(len);
                let (c, d) = rw.split_at_mut(len);
                rows.push((a, c));
                rc = b;
                rw = d;
            }
        }
        rows.par_iter_mut()
            .zip(self.quality.par_iter_mut())
            .zip(self.condition.par_iter_mut())
            .zip(self.normal.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((((coef, wt), quality), cond), normal))| {
                let range = nb.range(i);
                let (h1, h2) = (1.0 / h, 1.0 / (h * h));
                for (k, e) in range.clone().enumerate() {
                    let d = [nb.offset[e][0] * h1, nb.offset[e][1] * h1];
                    wt[k] = kernel(d[0] * d[0] + d[1] * d[1]);
                }
                let count = range.len();
                let m = normal_matrix(nb, i, h);
                *normal = pack(&m);
                let full = if count >= 6 {
                    Cholesky::new(m).and_then(|ch| {
                        let c = cholesky_condition(&ch);
                        (c <= MAX_CONDITION).then_some((ch, c))
                    })
                } else {
                    None
                };
                if let Some((ch, c)) = full {
                    *quality = FitQuality::Second;
                    *cond = c;
                    let minv = ch.inverse();
                    for (k, e) in range.enumerate() {
                        let d = [nb.offset[e][0] * h1, nb.offset[e][1] * h1];
                        let b = minv * (basis(d) * wt[k]);
                        coef[k] = [b[0], b[1] * h1, b[2] * h1, b[3] * h2, b[4] * h2, b[5] * h2];
                    }
                    return;
                }
                // Fallback: first-order fit on (1, d_x, d_y).
                let mut m3 = nalgebra::Matrix3::<f64>::zeros();
                for (k, e) in range.clone().enumerate() {
                    let d = [nb.offset[e][0] * h1, nb.offset[e][1] * h1];
                    let p = nalgebra::Vector3::new(1.0, d[0], d[1]);
                    m3 += wt[k] * p * p.transpose();
                }
                let ok3 = if count >= 3 {
                    nalgebra::Cholesky::new(m3)
                } else {
                    None
                };
                if let Some(ch3) = ok3 {
                    *quality = FitQuality::First;
                    *cond = f64::INFINITY;
                    let minv = ch3.inverse();
                    for (k, e) in range.enumerate() {
                        let d = [nb.offset[e][0] * h1, nb.offset[e][1] * h1];
                        let b = minv * (nalgebra::Vector3::new(1.0, d[0], d[1]) * wt[k]);
                        coef[k] = [b[0], b[1] * h1, b[2] * h1, 0.0, 0.0, 0.0];
                    }
                    return;
                }
                *quality = FitQuality::Isolated;
                *cond = f64::INFINITY;
                let ws: f64 = wt.iter().sum();
                for k in 0..count {
                    coef[k] = [wt[k] / ws, 0.0, 0.0, 0.0, 0.0, 0.0];
                }
            });
    }

    /// Apply stencil component `m` (0 value, 1 d/dx, 2 d/dy, 3 xx, 4 xy, 5 yy) to field f.
    pub fn apply(&self, nb: &Neighbours, m: usize, f: &[f64], out: &mut [f64]) {
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let mut s = 0.0;
            for e in nb.range(i) {
                s += self.coef[e][m] * f[nb.index[e] as usize];
            }
            *o = s;
        });
    }

    /// Gradient of f at particle i.
    #[inline]
    pub fn grad_at(&self, nb: &Neighbours, i: usize, f: &[f64]) -> Vec2 {
        let mut g = [0.0; 2];
        for e in nb.range(i) {
            let fj = f[nb.index[e] as usize];
            g[0] += self.coef[e][1] * fj;
            g[1] += self.coef[e][2] * fj;
        }
        g
    }

    /// Gradient of f at every particle.
    pub fn gradient(&self, nb: &Neighbours, f: &[f64], out: &mut [Vec2]) {
        out.par_iter_mut()
            .enumerate()
            .for_each(|(i, o)| *o = self.grad_at(nb, i, f));
    }

    /// Divergence of a vector field at every particle.
    pub fn divergence(&self, nb: &Neighbours, v: &[Vec2], out: &mut [f64]) {
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let mut s = 0.0;
            for e in nb.range(i) {
                let vj = v[nb.index[e] as usize];
                s += self.coef[e][1] * vj[0] + self.coef[e][2] * vj[1];
            }
            *o = s;
        });
    }

    /// Laplacian of f at every particle.
    pub fn laplacian(&self, nb: &Neighbours, f: &[f64], out: &mut [f64]) {
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let mut s = 0.0;
            for e in nb.range(i) {
                s += (self.coef[e][3] + self.coef[e][5]) * f[nb.index[e] as usize];
            }
            *o = s;
        });
    }

    /// Shepard (kernel-weighted) average of f.
    pub fn shepard(&self, nb: &Neighbours, f: &[f64], out: &mut [f64]) {
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let (mut s, mut ws) = (0.0, 0.0);
            for e in nb.range(i) {
                s += self.weight[e] * f[nb.index[e] as usize];
                ws += self.weight[e];
            }
            *o = s / ws;
        });
    }

    /// Number of particles whose fit fell back to first order or worse.
    pub fn fallbacks(&self) -> usize {
        self.quality
            .iter()
            .filter(|q| **q != FitQuality::Second)
            .count()
    }
}

/// A second-order PDE at one particle, A f + B . grad f + C lap f = g, with an optional Neumann
/// condition n . grad f = q (METHOD.md 3).
#[derive(Debug, Clone, Copy)]
pub struct PdeRow {
    /// Coefficient of f.
    pub a: f64,
    /// Coefficient vector of grad f.
    pub b: Vec2,
    /// Coefficient of lap f.
    pub c: f64,
    /// Right-hand side.
    pub g: f64,
    /// Neumann condition (normal, value) at a boundary particle.
    pub neumann: Option<(Vec2, f64)>,
}

/// The constrained least-squares row of particle i: appending the PDE row (scaled by h^2 and
/// normalised to unit largest coefficient, weight 1) and, at a boundary particle, the Neumann row
/// (scaled by h) to the Taylor rows, the fitted value is
///     f_i = sum_j beta_ij f_j + gamma_i,
/// returned as (beta per neighbour entry written into `beta`, gamma). Falls back to the
/// Taylor-only fit where the augmented system is ill-posed (never happens for a proper cloud).
pub fn constrained_row(
    nb: &Neighbours,
    st: &Stencils,
    i: usize,
    row: &PdeRow,
    beta: &mut Vec<f64>,
) -> Option<f64> {
    let h = st.h;
    let mut l = Vector6::new(row.a * h * h, row.b[0] * h, row.b[1] * h, row.c, 0.0, row.c);
    let mut gl = row.g * h * h;
    let scale = l.amax();
    if scale > 0.0 {
        l /= scale;
        gl /= scale;
    }
    let mut m = unpack(&st.normal[i]) + l * l.transpose();
    let mut nrow = None;
    if let Some((n, q)) = row.neumann {
        let nv = Vector6::new(0.0, n[0], n[1], 0.0, 0.0, 0.0);
        m += nv * nv.transpose();
        nrow = Some((nv, q * h));
    }
    let (y, _) = first_column_of_inverse(m)?;
    beta.clear();
    for e in nb.range(i) {
        let d = [nb.offset[e][0] / h, nb.offset[e][1] / h];
        beta.push(y.dot(&basis(d)) * st.weight[e]);
    }
    let mut gamma = y.dot(&l) * gl;
    if let Some((nv, qh)) = nrow {
        gamma += y.dot(&nv) * qh;
    }
    Some(gamma)
}
