//! A scalar second-order boundary-value problem on a point cloud, assembled as constrained least
//! squares (METHOD.md 3) and solved with the Krylov solvers: the building block of the viscous
//! step, exposed on its own so that it can be checked against manufactured solutions.
//!
//! Solves  a u + c lap u = f  in the interior, with u = g on Dirichlet points and n . grad u = q
//! on Neumann points (where the PDE row is kept too).

use super::domain::{Box2, Vec2};
use super::least_squares::{constrained_row, PdeRow, Stencils};
use super::linear_solver::{PcKind, SolveStats, SolverError, SystemSolver};
use super::neighbours::Neighbours;
use super::sparse::{assemble_rows, Csr};

/// The condition at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Condition {
    /// The PDE holds here.
    Interior,
    /// u = value.
    Dirichlet(f64),
    /// n . grad u = value (with the outward unit normal n), and the PDE.
    Neumann(Vec2, f64),
}

/// Solve the problem on points `x` (neighbour radius `h`), with PDE coefficients `a` (of u) and
/// `c` (of lap u), right-hand side `f` per point and the conditions per point. A pure-Neumann
/// problem with a = 0 needs `pin` = Some(point) whose value is fixed to `f` there (the gauge).
#[allow(clippy::too_many_arguments)]
pub fn solve(
    domain: &Box2,
    x: &[Vec2],
    h: f64,
    a: f64,
    c: f64,
    f: &[f64],
    cond: &[Condition],
    pin: Option<(usize, f64)>,
) -> Result<(Vec<f64>, SolveStats), SolverError> {
    let n = x.len();
    let mut nb = Neighbours::default();
    nb.build(domain, x, h);
    let mut st = Stencils::default();
    st.build(&nb, h);
    let mut mat = Csr::default();
    let mut rhs = Vec::new();
    assemble_rows(n, n, &mut mat, &mut rhs, |i, acc, scratch| {
        acc.add(i, 1.0);
        if let Some((k, v)) = pin {
            if k == i {
                return v;
            }
        }
        let neumann = match cond[i] {
            Condition::Dirichlet(g) => return g,
            Condition::Neumann(nrm, q) => Some((nrm, q)),
            Condition::Interior => None,
        };
        let row = PdeRow {
            a,
            b: [0.0, 0.0],
            c,
            g: f[i],
            neumann,
        };
        match constrained_row(&nb, &st, i, &row, scratch) {
            Some(gamma) => {
                for (e, b) in nb.range(i).zip(scratch.iter()) {
                    acc.add(nb.index[e] as usize, -b);
                }
                gamma
            }
            None => 0.0,
        }
    });
    let mut solver = SystemSolver::new(PcKind::Lu, 1e-12);
    let mut u = vec![0.0; n];
    let stats = solver.solve(&mat, &rhs, &mut u, 0.0, Some(x))?;
    Ok((u, stats))
}
