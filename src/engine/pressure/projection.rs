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
/// is solved again with more stabilisation (`Projection::gain`; continuum: 1).
pub const PROJECTION_GAIN_MAX: f64 = 10.0;

/// Largest energy gain E(w_f) / E(dt S F / rho) the body-force part of a two-part projection may
/// have before it is solved again with stabilisation (`Projection::gain`; continuum:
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
    /// The gradient of a part's pressure (the guard).
    grad_part: Vec<Vec2>,
    /// A guard retry's stabilised system and its solution.
    a_retry: Csr,
    b_retry: Vec<f64>,
    sol_retry: Vec<f64>,
    /// The largest sum_i rho_i |w_i|^2 over fluid particles that the step's energy guard lets
    /// through (kg/(m s^2): J/m over the area per particle; infinite: no cap),
    /// [`Self::set_energy_cap`].
    energy_cap: f64,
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
            grad_part: Vec::new(),
            a_retry: Csr::default(),
            b_retry: Vec::new(),
            sol_retry: Vec::new(),
            energy_cap: f64::INFINITY,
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
    /// The guard of a two-part projection ([`Self::guard`]): neither part may create kinetic
    /// energy ([`Self::gain`]); where one does, that part is solved again along the ladder of
    /// [`next_stabilisation`], keeping the least amplifying solution.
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
        self.guard(Part::Force, 0.0, inp, force_velocity, atol, &mut out)?;
        for (p, q) in self.sol.iter_mut().zip(&self.sol_velocity) {
            *p += q;
        }
        self.guard(Part::Velocity, tau, inp, force_velocity, atol, &mut out)?;
        Ok(out)
    }

    /// The projection guard of one part of a two-part projection, solved with the
    /// stabilisation `tau`: while its energy gain ([`Self::gain`]) is over the part's bound, the
    /// part is solved again along the ladder of [`next_stabilisation`] (for this step only, with
    /// a factorisation of its own); if every rung amplifies, the least amplifying solution is
    /// kept (the energy guard of the step judges it).
    ///
    /// The body-force part (solved with A, tau = 0) is guarded before p_v is added to `sol`,
    /// the velocity part after.
    fn guard(
        &mut self,
        part: Part,
        tau: f64,
        inp: &PressureInput<'_>,
        force_velocity: &[Vec2],
        atol: f64,
        out: &mut Solved,
    ) -> Result<(), SolverError> {
        let mut tau_used = tau;
        let mut best: Option<(f64, Vec<f64>)> = None;
        let mut gain = self.gain(part, inp, force_velocity);
        while let Some(g) = gain {
            if best.as_ref().is_none_or(|(b, _)| g < *b) {
                let kept = match part {
                    Part::Force => self.sol.clone(),
                    Part::Velocity => self.sol_velocity.clone(),
                };
                best = Some((g, kept));
            }
            let Some(next) = next_stabilisation(tau_used) else {
                break;
            };
            let s = self.retry(part, inp, next, atol)?;
            out.stats.iterations += s.iterations;
            out.stats.residual = out.stats.residual.max(s.residual);
            out.stats.refactored = true;
            tau_used = next;
            out.retries += 1;
            gain = self.gain(part, inp, force_velocity);
        }
        if let (Some(_), Some((_, kept))) = (gain, best) {
            self.set_part(part, kept);
        }
        Ok(())
    }

    /// Cap the energy of a part's correction at `cap` = sum_i rho_i |w_i|^2 over the fluid
    /// particles (2 K / particle area for the largest kinetic energy K the step's energy guard
    /// lets through, guards.rs; infinite: no cap). A part that adds more than the cap,
    /// E(w) - E(a) > cap (the exact projection adds nothing), is solved again like one over its
    /// gain bound: left alone, it would end the run at the energy guard.
    pub fn set_energy_cap(&mut self, cap: f64) {
        self.energy_cap = cap;
    }

    /// The energy gain of a part's correction when it exceeds the part's bound, else None.
    ///
    /// The exact projection onto solenoidal fields with no flow through the walls is orthogonal
    /// in the rho-weighted L2 norm, E = sum over fluid particles of rho |v|^2, so neither part
    /// can create energy:
    /// - the velocity part, w = v*_0 - dt S (G p_v) / rho with v*_0 = v* - dt S F / rho (zero
    ///   Neumann data): E(w) <= E(v*_0); the discrete one stays at or below 1.02 in regular
    ///   steps (issue #4 / #7 note, session 13). Transient gains of 3 to 6 come and go on
    ///   spreading and retracting drops, and re-solving them changed those runs more than it
    ///   helped, hence [`PROJECTION_GAIN_MAX`] = 10; a runaway near-null mode of the operator
    ///   shows 10 to 3.6e4 in one step (the latter at the 30 deg, R0/dx 12 divergence);
    /// - the body-force part, w_f = dt S (F - G p_f) / rho, the projection of the force's
    ///   impulse dt S F / rho: E(w_f) <= E(dt S F / rho), and a body force balanced by the
    ///   pressure (a drop at rest) gives E(w_f) ~ 0. A near-null mode of the compatible
    ///   operator that a particle configuration brings close to singular showed a gain of 1.1e4
    ///   in one step (150 deg drop at rest, R0/dx 10, t = 6.4: kinetic energy 2.4e-5 -> 3.9 J/m,
    ///   the contact line kicked off; issue #4 note, session 24); bound [`FORCE_PART_GAIN_MAX`].
    ///
    /// A part that alone adds more than the energy guard's limit ([`Self::set_energy_cap`]) is
    /// over the bound whatever its ratio: a balanced body force (a puddle under strong gravity,
    /// E(w_f) ~ 2e-3 E(dt S F / rho) in regular steps) leaves a large E(dt S F / rho), so a
    /// near-null mode at a gain of 285 passed the ratio bound and ended the run at the energy
    /// guard (Bond 100, R0/dx 8, step 170; issue #7 note, session 46).
    ///
    /// Energies below a floor, speeds of 1e-3 dx / dt, are round-off of a fluid at rest.
    fn gain(
        &mut self,
        part: Part,
        inp: &PressureInput<'_>,
        force_velocity: &[Vec2],
    ) -> Option<f64> {
        let (nw, n, dt) = (inp.parts.n_wall, inp.parts.len(), inp.dt);
        let (pressure, bound) = match part {
            Part::Force => (&self.sol[..n], FORCE_PART_GAIN_MAX),
            Part::Velocity => (&self.sol_velocity[..n], PROJECTION_GAIN_MAX),
        };
        self.grad_part.resize(n, [0.0; 2]);
        inp.st.gradient(inp.nb, pressure, &mut self.grad_part);
        let (mut e0, mut e1, mut m) = (0.0f64, 0.0f64, 0.0f64);
        for i in nw..n {
            let (s, g, f) = (inp.projector[i], self.grad_part[i], dt / inp.rho[i]);
            let fv = force_velocity[i];
            // The velocity the part's correction acts on.
            let a = match part {
                Part::Force => [dt * fv[0], dt * fv[1]],
                Part::Velocity => [inp.vstar[i][0] - dt * fv[0], inp.vstar[i][1] - dt * fv[1]],
            };
            let w = [
                a[0] - f * (s[0] * g[0] + s[1] * g[1]),
                a[1] - f * (s[2] * g[0] + s[3] * g[1]),
            ];
            e0 += inp.rho[i] * (a[0] * a[0] + a[1] * a[1]);
            e1 += inp.rho[i] * (w[0] * w[0] + w[1] * w[1]);
            m += inp.rho[i];
        }
        let floor = m * (1e-3 * self.dx / dt).powi(2);
        let bad = e1 > bound * e0 + floor || e1 - e0 > self.energy_cap || !e1.is_finite();
        bad.then(|| e1 / e0.max(f64::MIN_POSITIVE))
    }

    /// Solve a part again with the stabilisation `tau` after its guard tripped, from zero and
    /// with a factorisation of its own (the kept ones of the regular steps stay as they were):
    /// A_s p_f = b_f or A_s p_v = b - b_f with A_s = (1 - tau) A + tau L (pressure::stabilised).
    fn retry(
        &mut self,
        part: Part,
        inp: &PressureInput<'_>,
        tau: f64,
        atol: f64,
    ) -> Result<SolveStats, SolverError> {
        let (b, b_force) = (&self.b, &self.b_force);
        let (a, out, out_b) = (&self.a, &mut self.a_retry, &mut self.b_retry);
        match part {
            Part::Force => stabilised(inp, a, tau, |i| b_force[i], out, out_b),
            Part::Velocity => stabilised(inp, a, tau, |i| b[i] - b_force[i], out, out_b),
        }
        let mut x = std::mem::take(&mut self.sol_retry);
        x.clear();
        x.resize(inp.parts.len() + 1, 0.0);
        let mut solver = SystemSolver::new(PcKind::Lu, self.solver.tol);
        let stats = solver.solve(
            &self.a_retry,
            &self.b_retry,
            &mut x,
            atol,
            Some(&inp.parts.x),
        );
        self.sol_retry = self.set_part(part, x);
        stats
    }

    /// Replace a part's solution by `x`, returning the old one: the body-force part is `sol`
    /// itself (guarded before p_v is added); the velocity part is `sol_velocity`, and `sol`
    /// (p_f + p_v) follows it.
    fn set_part(&mut self, part: Part, x: Vec<f64>) -> Vec<f64> {
        match part {
            Part::Force => std::mem::replace(&mut self.sol, x),
            Part::Velocity => {
                for ((p, q), o) in self.sol.iter_mut().zip(&x).zip(&self.sol_velocity) {
                    *p += q - o;
                }
                std::mem::replace(&mut self.sol_velocity, x)
            }
        }
    }

    /// The velocity part's stabilised system A_s p_v = b - b_f with the stabilisation `tau`
    /// (pressure::stabilised), from the assembled A, b and b_f.
    fn assemble_velocity_part(&mut self, inp: &PressureInput<'_>, tau: f64) {
        let (b, b_force) = (&self.b, &self.b_force);
        stabilised(
            inp,
            &self.a,
            tau,
            |i| b[i] - b_force[i],
            &mut self.a_stab,
            &mut self.b_velocity,
        );
    }
}

/// The two parts of a two-part projection (the guard).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    /// p_f: A p_f = b_f, the body force balanced exactly.
    Force,
    /// p_v: A_s p_v = b - b_f.
    Velocity,
}
