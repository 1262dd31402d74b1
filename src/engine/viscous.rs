//! The implicit viscous predictor (METHOD.md 4 step 2), one Helmholtz-type system per velocity
//! component, assembled as constrained least squares (METHOD.md 3):
//!     v*_c - (dt/rho) (mu lap v*_c + grad mu . grad v*_c) = v^n_c + dt g_c + (dt/rho) grad mu . d_c v^n
//! (the last term is the lagged grad mu . grad v^T part of div(2 mu D)). Walls: v = 0 (no-slip and
//! corners); at free-slip walls the normal component is zero and the tangential one has zero normal
//! derivative (the PDE row plus a Neumann row). The surface force never enters here (METHOD.md 5c).

use rayon::prelude::*;

use super::domain::Vec2;
use super::least_squares::{constrained_row, FitQuality, PdeRow, Stencils};
use super::linear_solver::{SolveStats, SolverError, SystemSolver};
use super::neighbours::Neighbours;
use super::particles::{Particles, WallBc};
use super::sparse::{assemble_rows, Csr};

/// Inputs of the viscous predictor.
pub struct ViscousInput<'a> {
    /// Neighbour lists.
    pub nb: &'a Neighbours,
    /// Stencils.
    pub st: &'a Stencils,
    /// Particles (positions, velocities v^n, wall conditions).
    pub parts: &'a Particles,
    /// Density per particle.
    pub rho: &'a [f64],
    /// Viscosity per particle.
    pub mu: &'a [f64],
    /// Viscosity gradient per particle (None when mu is uniform).
    pub grad_mu: Option<&'a [Vec2]>,
    /// Explicit right-hand side per particle: v^n + dt g (+ lagged term), component-wise.
    pub rhs: &'a [Vec2],
    /// Time step.
    pub dt: f64,
    /// Solve for the increment v* - v^n (true) or for v* itself (the filtered classic form).
    pub incremental: bool,
    /// Fraction eps of the particle-scale part of v^n removed before an incremental predictor:
    /// v^n <- v^n - eps (v^n - Q v^n) at every fluid particle with a fit, Q v the value at x_i
    /// of the local quadratic fit of v (the value stencil); `scheme.velocity_filter`, 0 = off.
    pub filter: f64,
}

/// Reused buffers and solvers of the viscous step.
pub struct Viscous {
    mats: [Csr; 2],
    kappa: [Vec<f64>; 2],
    b: Vec<f64>,
    x: Vec<f64>,
    explicit: Vec<Vec2>,
    filtered: Vec<Vec2>,
    solvers: [SystemSolver; 2],
}

impl Viscous {
    /// New, with the solver tolerance.
    pub fn new(tol: f64) -> Self {
        use super::linear_solver::PcKind;
        Self {
            mats: [Csr::default(), Csr::default()],
            kappa: [Vec::new(), Vec::new()],
            b: Vec::new(),
            x: Vec::new(),
            explicit: Vec::new(),
            filtered: Vec::new(),
            solvers: [
                SystemSolver::new(PcKind::Ilu0, tol),
                SystemSolver::new(PcKind::Ilu0, tol),
            ],
        }
    }

    /// Solve for v* (written into `vstar`); returns the stats of both components.
    pub fn solve(
        &mut self,
        inp: &ViscousInput<'_>,
        vstar: &mut [Vec2],
    ) -> Result<[SolveStats; 2], SolverError> {
        let n = inp.parts.len();
        let free_slip = inp.parts.wall_bc.contains(&WallBc::FreeSlip);
        let comps = if free_slip { 2 } else { 1 };
        for c in 0..comps {
            let (mat, kappa) = (&mut self.mats[c], &mut self.kappa[c]);
            assemble_rows(n, n, mat, kappa, |i, acc, scratch| {
                acc.add(i, 1.0);
                let mut neumann = None;
                if inp.parts.is_wall(i) {
                    let nrm = inp.parts.wall_normal[i];
                    let dirichlet = match inp.parts.wall_bc[i] {
                        WallBc::NoSlip | WallBc::Corner => true,
                        // Component c is normal to this wall when the normal points along c.
                        WallBc::FreeSlip => nrm[c].abs() > 0.5,
                    };
                    if dirichlet {
                        return 0.0;
                    }
                    neumann = Some((nrm, 0.0));
                }
                let f = inp.dt / inp.rho[i];
                let gm = inp.grad_mu.map(|g| g[i]).unwrap_or([0.0, 0.0]);
                let row = PdeRow {
                    a: 1.0,
                    b: [-f * gm[0], -f * gm[1]],
                    c: -f * inp.mu[i],
                    g: 1.0,
                    neumann,
                };
                match constrained_row(inp.nb, inp.st, i, &row, scratch) {
                    Some(k) => {
                        for (e, b) in inp.nb.range(i).zip(scratch.iter()) {
                            acc.add(inp.nb.index[e] as usize, -b);
                        }
                        k
                    }
                    // Ill-posed augmented fit: keep the explicit value (v* = rhs).
                    None => 1.0,
                }
            });
        }
        // Incremental form (`scheme.viscous = "incremental"`): the rows are solved for
        // dv = v* - v^n with the explicit operator applied to v^n on the right. The augmented fit
        // is a low-pass filter of whatever it solves for; applied to v itself (the filtered
        // default) it strips a fixed fraction of the velocity every step however small dt
        // (measured: Taylor-Green at nu = 2e-3 decayed 58x too fast with 260 steps; the
        // oscillating drop runs 15-20 % slow). Applied to dv = O(dt) it costs O(dt).
        let (nb, st, parts) = (inp.nb, inp.st, inp.parts);
        // The velocity the incremental predictor starts from: v^n, or v^n with eps of its
        // particle-scale part removed (the least-squares divergence, gradient and Laplacian do
        // not see that part, so nothing else damps it).
        let vn: &[Vec2] = if inp.incremental && inp.filter > 0.0 {
            let eps = inp.filter;
            self.filtered.resize(n, [0.0; 2]);
            self.filtered.par_iter_mut().enumerate().for_each(|(i, f)| {
                let v = parts.v[i];
                *f = v;
                if parts.is_wall(i) || st.quality[i] == FitQuality::Isolated {
                    return;
                }
                let mut q = [0.0; 2];
                for e in nb.range(i) {
                    let vj = parts.v[nb.index[e] as usize];
                    q[0] += st.coef[e][0] * vj[0];
                    q[1] += st.coef[e][0] * vj[1];
                }
                *f = [v[0] - eps * (v[0] - q[0]), v[1] - eps * (v[1] - q[1])];
            });
            &self.filtered
        } else {
            &parts.v
        };
        if inp.incremental {
            self.explicit.resize(n, [0.0; 2]);
            self.explicit.par_iter_mut().enumerate().for_each(|(i, r)| {
                // Increment already in rhs (the lagged grad mu term), then (dt/rho) times
                // mu lap v^n + grad mu . grad v^n. With the filter, rhs - v is taken against the
                // filtered v, on purpose: the correction eps (v^n - Q v^n) stays in the
                // increment and the rows (an augmented fit, a low-pass) give back its resolved
                // part, so the net filter is sharper than eps (I - Q). Measured against taking
                // it from the unfiltered v^n: the oscillating drop at R/dx 16 over 2 periods
                // +4.17 % (this) against +5.05 %; a Taylor-Green field's change 6.85e-4 against
                // 1.11e-3 (noise left 0.71 against 0.56 at eps 1).
                let v = vn[i];
                *r = [inp.rhs[i][0] - v[0], inp.rhs[i][1] - v[1]];
                if parts.is_wall(i) {
                    return;
                }
                let (mut lap, mut gx, mut gy) = ([0.0; 2], [0.0; 2], [0.0; 2]);
                for e in nb.range(i) {
                    let vj = vn[nb.index[e] as usize];
                    let c = &st.coef[e];
                    let l = c[3] + c[5];
                    for k in 0..2 {
                        lap[k] += l * vj[k];
                        gx[k] += c[1] * vj[k];
                        gy[k] += c[2] * vj[k];
                    }
                }
                let gm = inp.grad_mu.map(|g| g[i]).unwrap_or([0.0, 0.0]);
                let f = inp.dt / inp.rho[i];
                for k in 0..2 {
                    r[k] += f * (inp.mu[i] * lap[k] + gm[0] * gx[k] + gm[1] * gy[k]);
                }
            });
        }
        // Filtered: solve for v* from v^n (the start). Incremental: for dv from 0, then add v^n.
        let mut stats = [SolveStats::default(); 2];
        for c in 0..2 {
            let m = if free_slip { c } else { 0 };
            let rhs = if inp.incremental {
                &self.explicit
            } else {
                inp.rhs
            };
            self.b.clear();
            self.b.extend((0..n).map(|i| self.kappa[m][i] * rhs[i][c]));
            self.x.clear();
            if inp.incremental {
                self.x.resize(n, 0.0);
            } else {
                self.x.extend(parts.v.iter().map(|v| v[c]));
            }
            stats[c] = self.solvers[c].solve(&self.mats[m], &self.b, &mut self.x, 0.0, None)?;
            for ((vs, xi), v) in vstar.iter_mut().zip(&self.x).zip(vn) {
                vs[c] = if inp.incremental { v[c] + *xi } else { *xi };
            }
        }
        Ok(stats)
    }
}
