//! The pressure solve of a step (METHOD.md 4 step 3) with what it keeps across steps: the
//! bordered system of the scene's [`PressureEquation`], its solver (an earlier step's LU as the
//! preconditioner), and for a two-part projection the velocity part's stabilised system
//! ([`super::stabilised`]) with a solver of its own and the projection guard.
//!
//! One solve: A [p; lambda] = b. Two parts (`scheme.pressure_stabilisation` tau > 0 with the
//! compatible operator): p = p_f + p_v, A p_f = b_f (the body force, balanced exactly) and
//! A_s p_v = b - b_f, A_s = (1 - tau) A + tau L (the velocity part).

use std::time::Instant;

use super::super::domain::Vec2;
use super::super::linear_solver::{PcKind, Precision, SolveStats, SolverError, SystemSolver};
use super::super::sparse::Csr;
use super::{assemble_bordered, force_rhs, rhs_scale, stabilised, PressureEquation, PressureInput};

/// Largest energy gain E(w) / E(v*_0) a two-part projection's velocity part may have before it
/// is solved again with more stabilisation ([`Projection::velocity_part_gain`]; continuum: 1).
pub const PROJECTION_GAIN_MAX: f64 = 10.0;

/// Largest energy gain E(w_f) / E(dt S F / rho) the body-force part of a two-part projection may
/// have before it is solved again with stabilisation ([`Projection::force_part_gain`]; continuum:
/// 1). Measured: spreading 30 deg drops (force scheme, R0/dx 10) pass through gains of 5 to 133
/// and end as before; the near-singular step of a 150 deg drop at rest showed 1.1e4 (issue #4
/// note, session 24). A bound of 10 re-solved the spreading drops' transients and moved two of
/// three seeds from 2.85 / 1.62 deg to 3.94 / 2.62.
pub const FORCE_PART_GAIN_MAX: f64 = 1000.0;

/// The next stabilisation of the projection guard's ladder: 0 -> 0.01, then x10 up to 1 (the
/// compact least-squares Laplacian alone); None past 1.
pub fn next_stabilisation(tau: f64) -> Option<f64> {
    if tau >= 1.0 {
        None
    } else if tau <= 0.0 {
        Some(0.01)
    } else {
        Some((10.0 * tau).min(1.0))
    }
}

/// What a kept solver holds (checkpoints): the matrix its LU was built from, that LU's column
/// order, and the factorisation count.
#[derive(Debug, Clone, Copy)]
pub struct SolverState<'a> {
    /// The matrix the kept LU was factored from.
    pub factored: Option<&'a Csr>,
    /// Its column order (None: COLAMD).
    pub order: Option<&'a [usize]>,
    /// The precision of the nested-dissection LUs.
    pub precision: Precision,
    /// Factorisations so far.
    pub factorisations: usize,
}

/// A [`SolverState`] read back from a checkpoint.
#[derive(Debug, Clone, Default)]
pub struct SavedSolver {
    /// The matrix the kept LU was factored from.
    pub factored: Option<Csr>,
    /// Its column order (None: COLAMD).
    pub order: Option<Vec<usize>>,
    /// The precision of the nested-dissection LUs.
    pub precision: Precision,
    /// Factorisations so far.
    pub factorisations: usize,
}

/// What a step's solve did.
#[derive(Debug, Clone, Copy, Default)]
pub struct Solved {
    /// Krylov iterations (all systems of the step), the worst residual, and whether any
    /// system was factorised again.
    pub stats: SolveStats,
    /// Parts (body-force or velocity) solved again by the projection guard.
    pub retries: usize,
}

/// The pressure solve and its state kept across steps.
pub struct Projection {
    eq: Box<dyn PressureEquation>,
    /// The velocity part's stabilisation tau of a two-part projection (None: one solve).
    tau: Option<f64>,
    /// Lattice spacing (m): the guard's energy floor.
    dx: f64,
    /// The solver of the whole system, or of the body-force part.
    solver: SystemSolver,
    /// The solver of the velocity part's stabilised operator (its own LU).
    velocity_solver: SystemSolver,
    a: Csr,
    b: Vec<f64>,
    /// [p; lambda] of the last solve.
    sol: Vec<f64>,
    /// The stabilised operator of the velocity part, its right-hand side and solution, and the
    /// body-force part's right-hand side.
    a_stab: Csr,
    b_velocity: Vec<f64>,
    sol_velocity: Vec<f64>,
    b_force: Vec<f64>,
    /// G p_v of the velocity part (the guard).
    grad_pv: Vec<Vec2>,
    /// The body-force part's stabilised system of a guard retry (its operator and the
    /// zero vector that `stabilised` subtracts).
    a_force_retry: Csr,
    b_force_retry: Vec<f64>,
    zeros: Vec<f64>,
    assembly_seconds: f64,
}

impl Projection {
    /// A projection for the equation `eq`, two-part with the velocity part's stabilisation
    /// `tau` when given, solved to the relative tolerance `tol`; `dx` the lattice spacing (m).
    pub fn new(eq: Box<dyn PressureEquation>, tau: Option<f64>, tol: f64, dx: f64) -> Self {
        Self {
            eq,
            tau,
            dx,
            solver: SystemSolver::new(PcKind::Lu, tol),
            velocity_solver: SystemSolver::new(PcKind::Lu, tol),
            a: Csr::default(),
            b: Vec::new(),
            sol: Vec::new(),
            a_stab: Csr::default(),
            b_velocity: Vec::new(),
            sol_velocity: Vec::new(),
            b_force: Vec::new(),
            grad_pv: Vec::new(),
            a_force_retry: Csr::default(),
            b_force_retry: Vec::new(),
            zeros: Vec::new(),
            assembly_seconds: 0.0,
        }
    }

    /// True for a two-part projection.
    pub fn two_part(&self) -> bool {
        self.tau.is_some()
    }

    /// The pressure of the last solve, per particle (Pa).
    pub fn pressure(&self) -> &[f64] {
        &self.sol[..self.sol.len().saturating_sub(1)]
    }

    /// The gauge multiplier lambda of the last solve.
    pub fn gauge(&self) -> f64 {
        self.sol.last().copied().unwrap_or(0.0)
    }

    /// The bordered system A [p; lambda] = b of the last assembly (the body-force part's
    /// operator, which is A itself, for a two-part projection).
    pub fn system(&self) -> (&Csr, &[f64]) {
        (&self.a, &self.b)
    }

    /// Factorisations so far (both systems).
    pub fn factorisations(&self) -> usize {
        self.solver.factorisations + self.velocity_solver.factorisations
    }

    /// Seconds spent factorising so far (both systems).
    pub fn factor_seconds(&self) -> f64 {
        self.solver.factor_seconds + self.velocity_solver.factor_seconds
    }

    /// Seconds spent assembling the systems of the steps so far.
    pub fn assembly_seconds(&self) -> f64 {
        self.assembly_seconds
    }

    /// Per system (the whole or body-force one, then the velocity part's): the matrix its LU
    /// was built from and its factorisation count (checkpoints).
    pub fn solver_state(&self) -> [SolverState<'_>; 2] {
        [&self.solver, &self.velocity_solver].map(|s| SolverState {
            factored: s.factored.as_ref(),
            order: s.order.as_deref(),
            precision: s.precision,
            factorisations: s.factorisations,
        })
    }

    /// Restore the solvers' state (in the order of [`Self::solver_state`]).
    pub fn restore(&mut self, state: [SavedSolver; 2]) -> Result<(), SolverError> {
        let [a, b] = state;
        self.solver
            .restore(a.factored, a.order, a.precision, a.factorisations)
            .and_then(|_| {
                self.velocity_solver
                    .restore(b.factored, b.order, b.precision, b.factorisations)
            })
    }

    /// The whole system solved once from zero (the initial pressure; no split, no guard).
    pub fn solve_whole(&mut self, inp: &PressureInput<'_>) -> Result<SolveStats, SolverError> {
        let n = inp.parts.len();
        assemble_bordered(self.eq.as_ref(), inp, &mut self.a, &mut self.b);
        let atol = self.solver.tol * rhs_scale(inp);
        self.sol.clear();
        self.sol.resize(n + 1, 0.0);
        self.solver
            .solve(&self.a, &self.b, &mut self.sol, atol, Some(&inp.parts.x))
    }

    /// The pressure of a step, starting from `p0` and the gauge `lambda0` (the last step's).
    /// `force_velocity` is S F / rho per particle (read by a two-part projection only).
    ///
    /// The guard of a two-part projection: the velocity part must not create kinetic energy
    /// ([`Self::velocity_part_gain`]); where it does, that part is solved again along the ladder
    /// of [`next_stabilisation`], keeping the least amplifying solution.
    pub fn solve(
        &mut self,
        inp: &PressureInput<'_>,
        p0: &[f64],
        lambda0: f64,
        force_velocity: &[Vec2],
    ) -> Result<Solved, SolverError> {
        let t0 = Instant::now();
        let n = inp.parts.len();
        assemble_bordered(self.eq.as_ref(), inp, &mut self.a, &mut self.b);
        let atol = self.solver.tol * rhs_scale(inp);
        // The particles order a new LU's columns (nested dissection, large systems).
        let points = Some(inp.parts.x.as_slice());
        self.sol.clear();
        self.sol.extend_from_slice(p0);
        self.sol.push(lambda0);
        let Some(tau) = self.tau else {
            self.assembly_seconds += t0.elapsed().as_secs_f64();
            let stats = self
                .solver
                .solve(&self.a, &self.b, &mut self.sol, atol, points)?;
            return Ok(Solved { stats, retries: 0 });
        };
        force_rhs(inp, force_velocity, &mut self.b_force);
        self.assemble_velocity_part(inp, tau);
        self.assembly_seconds += t0.elapsed().as_secs_f64();
        self.sol_velocity.clear();
        self.sol_velocity.resize(n + 1, 0.0);
        let sv = self.velocity_solver.solve(
            &self.a_stab,
            &self.b_velocity,
            &mut self.sol_velocity,
            atol,
            points,
        )?;
        let sf = self
            .solver
            .solve(&self.a, &self.b_force, &mut self.sol, atol, points)?;
        let mut out = Solved {
            stats: SolveStats {
                iterations: sv.iterations + sf.iterations,
                residual: sv.residual.max(sf.residual),
                refactored: sv.refactored || sf.refactored,
            },
            retries: 0,
        };
        self.guard_force_part(inp, force_velocity, atol, &mut out)?;
        for (p, q) in self.sol.iter_mut().zip(&self.sol_velocity) {
            *p += q;
        }
        let mut tau_used = tau;
        let mut best: Option<(f64, Vec<f64>)> = None;
        let mut gain = self.velocity_part_gain(inp, force_velocity);
        while let Some(g) = gain {
            if best.as_ref().is_none_or(|(b, _)| g < *b) {
                best = Some((g, self.sol_velocity.clone()));
            }
            let Some(next) = next_stabilisation(tau_used) else {
                break;
            };
            let s = self.retry_velocity_part(inp, next, atol)?;
            out.stats.iterations += s.iterations;
            out.stats.residual = out.stats.residual.max(s.residual);
            out.stats.refactored = true;
            tau_used = next;
            out.retries += 1;
            gain = self.velocity_part_gain(inp, force_velocity);
        }
        if let (Some(_), Some((_, pv))) = (gain, best) {
            // Every rung amplified: keep the least amplifying velocity part (the energy guard
            // of the step judges it).
            for ((p, q), b) in self.sol.iter_mut().zip(&self.sol_velocity).zip(&pv) {
                *p += b - q;
            }
            self.sol_velocity = pv;
        }
        Ok(out)
    }

    /// The energy gain E(w) / E(v*_0) of the velocity part of a two-part projection,
    /// w = v*_0 - dt S (G p_v) / rho with v*_0 = v* - dt S F / rho, when it exceeds
    /// [`PROJECTION_GAIN_MAX`], else None; E = sum over fluid particles of rho |v|^2.
    ///
    /// The exact projection onto solenoidal fields with no flow through the walls is orthogonal
    /// in the rho-weighted L2 norm, so E(w) <= E(v*_0) whatever v*_0 is (the velocity part has
    /// zero Neumann data); the discrete one stays at or below 1.02 in regular steps (issue #4 /
    /// #7 note, session 13). Transient gains of 3 to 6 come and go on spreading and retracting
    /// drops, and re-solving them changed those runs more than it helped, hence the bound of 10;
    /// a runaway near-null mode of the operator shows 10 to 3.6e4 in one step (the latter at the
    /// 30 deg, R0/dx 12 divergence). Energies below a floor, speeds of 1e-3 dx / dt, are
    /// round-off of a fluid at rest.
    fn velocity_part_gain(
        &mut self,
        inp: &PressureInput<'_>,
        force_velocity: &[Vec2],
    ) -> Option<f64> {
        let (nw, n, dt) = (inp.parts.n_wall, inp.parts.len(), inp.dt);
        self.grad_pv.resize(n, [0.0; 2]);
        inp.st
            .gradient(inp.nb, &self.sol_velocity[..n], &mut self.grad_pv);
        let (mut e0, mut e1, mut m) = (0.0f64, 0.0f64, 0.0f64);
        for i in nw..n {
            let (s, g, f) = (inp.projector[i], self.grad_pv[i], dt / inp.rho[i]);
            let fv = force_velocity[i];
            let a = [inp.vstar[i][0] - dt * fv[0], inp.vstar[i][1] - dt * fv[1]];
            let w = [
                a[0] - f * (s[0] * g[0] + s[1] * g[1]),
                a[1] - f * (s[2] * g[0] + s[3] * g[1]),
            ];
            e0 += inp.rho[i] * (a[0] * a[0] + a[1] * a[1]);
            e1 += inp.rho[i] * (w[0] * w[0] + w[1] * w[1]);
            m += inp.rho[i];
        }
        let floor = m * (1e-3 * self.dx / dt).powi(2);
        let bad = e1 > PROJECTION_GAIN_MAX * e0 + floor || !e1.is_finite();
        bad.then(|| e1 / e0.max(f64::MIN_POSITIVE))
    }

    /// The guard of the body-force part: the correction it makes alone,
    /// w_f = dt S (F - G p_f) / rho, is the projection of the force's impulse dt S F / rho and
    /// must not exceed it in energy (orthogonal in the rho-weighted L2 norm: E(w_f) <=
    /// E(dt S F / rho) exactly; a body force balanced by the pressure, a drop at rest, gives
    /// E(w_f) ~ 0). A near-null mode of the compatible operator that a particle configuration
    /// brings close to singular shows as a gain of 1e4 in one step (150 deg drop at rest,
    /// R0/dx 10, t = 6.4: kinetic energy 2.4e-5 -> 3.9 J/m, the contact line kicked off; issue #4
    /// note, session 24). Where the gain exceeds [`FORCE_PART_GAIN_MAX`], the body-force part is
    /// solved again along the ladder of [`next_stabilisation`] (its equilibrium is then exact
    /// to O(tau) for that step only), keeping the least amplifying solution.
    fn guard_force_part(
        &mut self,
        inp: &PressureInput<'_>,
        force_velocity: &[Vec2],
        atol: f64,
        out: &mut Solved,
    ) -> Result<(), SolverError> {
        let mut tau_used = 0.0;
        let mut best: Option<(f64, Vec<f64>)> = None;
        let mut gain = self.force_part_gain(inp, force_velocity);
        while let Some(g) = gain {
            if best.as_ref().is_none_or(|(b, _)| g < *b) {
                best = Some((g, self.sol.clone()));
            }
            let Some(next) = next_stabilisation(tau_used) else {
                break;
            };
            let s = self.retry_force_part(inp, next, atol)?;
            out.stats.iterations += s.iterations;
            out.stats.residual = out.stats.residual.max(s.residual);
            out.stats.refactored = true;
            tau_used = next;
            out.retries += 1;
            gain = self.force_part_gain(inp, force_velocity);
        }
        if let (Some(_), Some((_, pf))) = (gain, best) {
            self.sol = pf;
        }
        Ok(())
    }

    /// The energy gain E(w_f) / E(dt S F / rho) of the body-force part p_f (in `sol`),
    /// w_f = dt S (F - G p_f) / rho, when it exceeds [`FORCE_PART_GAIN_MAX`] (with the velocity
    /// part's floor), else None.
    fn force_part_gain(&mut self, inp: &PressureInput<'_>, force_velocity: &[Vec2]) -> Option<f64> {
        let (nw, n, dt) = (inp.parts.n_wall, inp.parts.len(), inp.dt);
        self.grad_pv.resize(n, [0.0; 2]);
        inp.st.gradient(inp.nb, &self.sol[..n], &mut self.grad_pv);
        let (mut e0, mut e1, mut m) = (0.0f64, 0.0f64, 0.0f64);
        for i in nw..n {
            let (s, g, f) = (inp.projector[i], self.grad_pv[i], dt / inp.rho[i]);
            let fv = force_velocity[i];
            let a = [dt * fv[0], dt * fv[1]];
            let w = [
                a[0] - f * (s[0] * g[0] + s[1] * g[1]),
                a[1] - f * (s[2] * g[0] + s[3] * g[1]),
            ];
            e0 += inp.rho[i] * (a[0] * a[0] + a[1] * a[1]);
            e1 += inp.rho[i] * (w[0] * w[0] + w[1] * w[1]);
            m += inp.rho[i];
        }
        let floor = m * (1e-3 * self.dx / dt).powi(2);
        let bad = e1 > FORCE_PART_GAIN_MAX * e0 + floor || !e1.is_finite();
        bad.then(|| e1 / e0.max(f64::MIN_POSITIVE))
    }

    /// Solve the body-force part again, A_s p_f = b_f with A_s = (1 - tau) A + tau L, after
    /// its guard tripped, with a factorisation of its own (the kept one stays as it was).
    fn retry_force_part(
        &mut self,
        inp: &PressureInput<'_>,
        tau: f64,
        atol: f64,
    ) -> Result<SolveStats, SolverError> {
        let n = inp.parts.len();
        self.zeros.clear();
        self.zeros.resize(self.b_force.len(), 0.0);
        stabilised(
            inp,
            &self.a,
            &self.b_force,
            &self.zeros,
            tau,
            &mut self.a_force_retry,
            &mut self.b_force_retry,
        );
        self.sol.clear();
        self.sol.resize(n + 1, 0.0);
        let mut solver = SystemSolver::new(PcKind::Lu, self.solver.tol);
        solver.solve(
            &self.a_force_retry,
            &self.b_force_retry,
            &mut self.sol,
            atol,
            Some(&inp.parts.x),
        )
    }

    /// The velocity part's stabilised system A_s p_v = b - b_f with the stabilisation `tau`
    /// (pressure::stabilised), from the assembled A, b and b_f.
    fn assemble_velocity_part(&mut self, inp: &PressureInput<'_>, tau: f64) {
        stabilised(
            inp,
            &self.a,
            &self.b,
            &self.b_force,
            tau,
            &mut self.a_stab,
            &mut self.b_velocity,
        );
    }

    /// Solve the velocity part again with the stabilisation `tau` after the guard tripped,
    /// with a factorisation of its own so the kept one of the regular steps stays as it was;
    /// the solution becomes p_f + p_v.
    fn retry_velocity_part(
        &mut self,
        inp: &PressureInput<'_>,
        tau: f64,
        atol: f64,
    ) -> Result<SolveStats, SolverError> {
        let n = inp.parts.len();
        self.assemble_velocity_part(inp, tau);
        let old = std::mem::take(&mut self.sol_velocity);
        self.sol_velocity.resize(n + 1, 0.0);
        let mut solver = SystemSolver::new(PcKind::Lu, self.solver.tol);
        let sv = solver.solve(
            &self.a_stab,
            &self.b_velocity,
            &mut self.sol_velocity,
            atol,
            Some(&inp.parts.x),
        )?;
        for ((p, q), o) in self.sol.iter_mut().zip(&self.sol_velocity).zip(&old) {
            *p += q - o;
        }
        Ok(sv)
    }
}
