//! Krylov solvers (restarted GMRES, BiCGSTAB) with preconditioners behind one trait, and a
//! per-system solver that keeps its preconditioner across steps (the cloud moves little per step,
//! so an earlier step's factorisation stays a good preconditioner: METHOD.md 5c) and refreshes it
//! when the iteration count grows.

use super::domain::Vec2;
use super::sparse::{axpy, dot, norm, Csr};

/// Linear-solver failures.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum SolverError {
    /// The factorisation failed (singular matrix).
    #[error("factorisation failed: {0}")]
    Factorisation(String),
    /// No convergence.
    #[error("no convergence after {iterations} iterations (relative residual {residual:.3e})")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Final relative residual.
        residual: f64,
    },
    /// Non-finite numbers appeared.
    #[error("non-finite values in the linear solve")]
    NonFinite,
}

/// What a solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveStats {
    /// Krylov iterations.
    pub iterations: usize,
    /// Final relative residual |b - A x| / |b|.
    pub residual: f64,
    /// True when the preconditioner was rebuilt for this solve.
    pub refactored: bool,
}

/// z = M^-1 r.
pub trait Preconditioner: Send + Sync {
    /// Apply the preconditioner.
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

/// Diagonal scaling.
pub struct Jacobi {
    inv: Vec<f64>,
}

impl Jacobi {
    /// From the matrix diagonal (zero entries become 1).
    pub fn new(a: &Csr) -> Self {
        Self {
            inv: a
                .diagonal()
                .iter()
                .map(|&d| if d != 0.0 { 1.0 / d } else { 1.0 })
                .collect(),
        }
    }
}

impl Preconditioner for Jacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        for ((zi, ri), di) in z.iter_mut().zip(r).zip(&self.inv) {
            *zi = ri * di;
        }
    }
}

/// Incomplete LU with the sparsity of A (ILU(0)).
pub struct Ilu0 {
    lu: Csr,
    diag: Vec<usize>,
}

impl Ilu0 {
    /// Factor; fails on a zero pivot.
    pub fn new(a: &Csr) -> Result<Self, SolverError> {
        let mut lu = a.clone();
        let n = a.n;
        let mut diag = vec![usize::MAX; n];
        for i in 0..n {
            for k in lu.row_ptr[i]..lu.row_ptr[i + 1] {
                if lu.col[k] as usize == i {
                    diag[i] = k;
                }
            }
            if diag[i] == usize::MAX {
                return Err(SolverError::Factorisation(format!(
                    "no diagonal in row {i}"
                )));
            }
        }
        let mut pos = vec![usize::MAX; n];
        for i in 0..n {
            let (s, e) = (lu.row_ptr[i], lu.row_ptr[i + 1]);
            for k in s..e {
                pos[lu.col[k] as usize] = k;
            }
            for k in s..e {
                let j = lu.col[k] as usize;
                if j >= i {
                    break;
                }
                let piv = lu.val[diag[j]];
                if piv == 0.0 {
                    return Err(SolverError::Factorisation(format!("zero pivot in row {j}")));
                }
                let l = lu.val[k] / piv;
                lu.val[k] = l;
                for m in diag[j] + 1..lu.row_ptr[j + 1] {
                    let c = lu.col[m] as usize;
                    let p = pos[c];
                    if p != usize::MAX && p >= s && p < e {
                        lu.val[p] -= l * lu.val[m];
                    }
                }
            }
            for k in s..e {
                pos[lu.col[k] as usize] = usize::MAX;
            }
            if lu.val[diag[i]] == 0.0 || !lu.val[diag[i]].is_finite() {
                return Err(SolverError::Factorisation(format!("zero pivot in row {i}")));
            }
        }
        Ok(Self { lu, diag })
    }
}

impl Preconditioner for Ilu0 {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let a = &self.lu;
        let n = a.n;
        for i in 0..n {
            let mut s = r[i];
            for k in a.row_ptr[i]..self.diag[i] {
                s -= a.val[k] * z[a.col[k] as usize];
            }
            z[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = z[i];
            for k in self.diag[i] + 1..a.row_ptr[i + 1] {
                s -= a.val[k] * z[a.col[k] as usize];
            }
            z[i] = s / a.val[self.diag[i]];
        }
    }
}

enum Factor {
    Colamd(faer::sparse::linalg::solvers::Lu<usize, f64>),
    Supernodal(Supernodal<f64>),
    Supernodal32(Supernodal<f32>),
}

/// faer's supernodal LU in precision T with its row and column permutations.
struct Supernodal<T> {
    lu: faer::sparse::linalg::lu::supernodal::SupernodalLu<usize, T>,
    row_fwd: Vec<usize>,
    row_inv: Vec<usize>,
    col_fwd: Vec<usize>,
    col_inv: Vec<usize>,
}

impl<T: faer::traits::ComplexField> Supernodal<T> {
    /// Solve in place: x <- (LU)^-1 x.
    fn solve_in_place(&self, x: &mut [T]) {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::perm::PermRef;
        use faer::sparse::linalg::lu::supernodal as slu;
        let n = x.len();
        let mat = faer::MatMut::from_column_major_slice_mut(x, n, 1);
        let mut mem = MemBuffer::new(slu::solve_in_place_scratch::<usize, T>(
            n,
            1,
            faer::Par::Seq,
        ));
        let stack = MemStack::new(&mut mem);
        self.lu.solve_in_place_with_conj(
            PermRef::new_checked(&self.row_fwd, &self.row_inv, n),
            PermRef::new_checked(&self.col_fwd, &self.col_inv, n),
            faer::Conj::No,
            mat,
            faer::Par::Seq,
            stack,
        );
    }
}

/// A complete sparse LU (faer, partial pivoting): exact for the matrix it was built from, a
/// strong preconditioner for the slightly different matrices of the following steps.
pub struct SparseLu {
    factor: Factor,
    n: usize,
}

impl SparseLu {
    /// The precision of the factors.
    pub fn precision(&self) -> Precision {
        match self.factor {
            Factor::Supernodal32(_) => Precision::Single,
            _ => Precision::Double,
        }
    }

    /// Factor A, columns ordered by faer's COLAMD.
    pub fn new(a: &Csr) -> Result<Self, SolverError> {
        let m = faer_matrix(a)?;
        // Sequential by construction (faer is built without its rayon feature): a parallel
        // factorisation is split by the pool's thread count, so its round-off (and, through a
        // near-singular solve, a chaotic run) would depend on it (issue #8 note, session 13).
        let lu = m
            .sp_lu()
            .map_err(|e| SolverError::Factorisation(format!("{e:?}")))?;
        Ok(Self {
            factor: Factor::Colamd(lu),
            n: a.n,
        })
    }

    /// Factor A with the given column order (position k holds column `order[k]`; a
    /// permutation of 0..n, e.g. from [`super::ordering::nested_dissection`]) in the given
    /// precision.
    pub fn with_order(a: &Csr, order: &[usize], precision: Precision) -> Result<Self, SolverError> {
        if !super::ordering::is_permutation(order, a.n) {
            return Err(SolverError::Factorisation(format!(
                "the column order is not a permutation of 0..{}",
                a.n
            )));
        }
        let m = faer_matrix(a)?;
        Ok(Self {
            factor: supernodal_lu(a, m, order.to_vec(), precision)?,
            n: a.n,
        })
    }
}

/// A as a faer column-major matrix.
fn faer_matrix(a: &Csr) -> Result<faer::sparse::SparseColMat<usize, f64>, SolverError> {
    use faer::sparse::{SparseColMat, Triplet};
    let mut trip = Vec::with_capacity(a.nnz());
    for i in 0..a.n {
        for k in a.row_ptr[i]..a.row_ptr[i + 1] {
            trip.push(Triplet::new(i, a.col[k] as usize, a.val[k]));
        }
    }
    SparseColMat::<usize, f64>::try_new_from_triplets(a.n, a.n, &trip)
        .map_err(|e| SolverError::Factorisation(format!("{e:?}")))
}

/// The supernodal LU of faer with our own column ordering (faer's `sp_lu` always orders by
/// COLAMD): the same steps as faer's symbolic LU (column elimination tree of A^T A, its
/// post-order and column counts, the supernodal structure), then the numeric factorisation.
fn supernodal_lu(
    a: &Csr,
    m: faer::sparse::SparseColMat<usize, f64>,
    col_fwd: Vec<usize>,
    precision: Precision,
) -> Result<Factor, SolverError> {
    use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
    use faer::perm::PermRef;
    use faer::sparse::linalg::lu::supernodal as slu;
    use faer::sparse::linalg::qr;
    use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat};
    let fail = |e: &dyn std::fmt::Debug| SolverError::Factorisation(format!("{e:?}"));
    let n = a.n;
    let mut col_inv = vec![0usize; n];
    for (k, &j) in col_fwd.iter().enumerate() {
        col_inv[j] = k;
    }
    // A^T in column-major form is A's rows: the CSR arrays as they are (columns sorted).
    let at_sym = SymbolicSparseColMat::<usize>::new_checked(
        n,
        n,
        a.row_ptr.clone(),
        None,
        a.col.iter().map(|&c| c as usize).collect(),
    );
    let at = SparseColMat::<usize, f64>::new(at_sym, a.val.clone());
    let perm = PermRef::new_checked(&col_fwd, &col_inv, n);
    let req = StackReq::any_of(&[
        qr::col_etree_scratch::<usize>(n, n),
        qr::postorder_scratch::<usize>(n),
        qr::column_counts_aat_scratch::<usize>(n, n),
        slu::factorize_supernodal_symbolic_lu_scratch::<usize>(n, n),
    ]);
    let mut mem = MemBuffer::try_new(req).map_err(|e| fail(&e))?;
    let stack = MemStack::new(&mut mem);
    let mut etree = vec![0usize; n];
    let mut post = vec![0usize; n];
    let mut col_counts = vec![0usize; n];
    let mut min_row = vec![0usize; n];
    let et = qr::col_etree::<usize>(m.symbolic(), Some(perm), &mut etree, stack);
    qr::postorder(&mut post, et, stack);
    qr::column_counts_ata(
        &mut col_counts,
        &mut min_row,
        at.symbolic(),
        Some(perm),
        et,
        &post,
        stack,
    );
    let symbolic = slu::factorize_supernodal_symbolic_lu::<usize>(
        m.symbolic(),
        Some(perm),
        &min_row,
        et,
        &col_counts,
        stack,
        Default::default(),
    )
    .map_err(|e| fail(&e))?;
    drop(mem);
    // The column permutation is borrowed by the factorisation and then moved into the factor.
    let factor = if precision == Precision::Single {
        let mv: Vec<f32> = m.val().iter().map(|&v| v as f32).collect();
        let av: Vec<f32> = at.val().iter().map(|&v| v as f32).collect();
        let (lu, row_fwd, row_inv) = supernodal_numeric(
            SparseColMatRef::new(m.symbolic(), &mv),
            SparseColMatRef::new(at.symbolic(), &av),
            perm,
            &symbolic,
        )?;
        Factor::Supernodal32(Supernodal {
            lu,
            row_fwd,
            row_inv,
            col_fwd,
            col_inv,
        })
    } else {
        let (lu, row_fwd, row_inv) = supernodal_numeric(m.as_ref(), at.as_ref(), perm, &symbolic)?;
        Factor::Supernodal(Supernodal {
            lu,
            row_fwd,
            row_inv,
            col_fwd,
            col_inv,
        })
    };
    Ok(factor)
}

/// The arithmetic of an LU's factors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// f64 factors: an exact solve of the factored matrix (to round-off).
    #[default]
    Double,
    /// f32 factors (the matrix rounded to f32, factored and applied in f32, residuals in f64):
    /// half the memory and about half the factorisation and application time; as a
    /// preconditioner of the f64 Krylov iteration it costs a few more iterations and leaves
    /// the converged answer as exact as the double LU's.
    Single,
}

/// The numeric supernodal factorisation of `m` (its transpose `at`) in precision T: the
/// factors and the row permutation (forward, inverse).
#[allow(clippy::type_complexity)]
fn supernodal_numeric<T: faer::traits::ComplexField>(
    m: faer::sparse::SparseColMatRef<'_, usize, T>,
    at: faer::sparse::SparseColMatRef<'_, usize, T>,
    perm: faer::perm::PermRef<'_, usize>,
    symbolic: &faer::sparse::linalg::lu::supernodal::SymbolicSupernodalLu<usize>,
) -> Result<
    (
        faer::sparse::linalg::lu::supernodal::SupernodalLu<usize, T>,
        Vec<usize>,
        Vec<usize>,
    ),
    SolverError,
> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::sparse::linalg::lu::supernodal as slu;
    let fail = |e: &dyn std::fmt::Debug| SolverError::Factorisation(format!("{e:?}"));
    let n = m.nrows();
    let mut mem = MemBuffer::try_new(slu::factorize_supernodal_numeric_lu_scratch::<usize, T>(
        symbolic,
        Default::default(),
    ))
    .map_err(|e| fail(&e))?;
    let stack = MemStack::new(&mut mem);
    let mut lu = slu::SupernodalLu::<usize, T>::new();
    let (mut row_fwd, mut row_inv) = (vec![0usize; n], vec![0usize; n]);
    slu::factorize_supernodal_numeric_lu(
        &mut row_fwd,
        &mut row_inv,
        &mut lu,
        m,
        at,
        perm,
        symbolic,
        faer::Par::Seq,
        stack,
        Default::default(),
    )
    .map_err(|e| fail(&e))?;
    Ok((lu, row_fwd, row_inv))
}

impl Preconditioner for SparseLu {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        match &self.factor {
            Factor::Colamd(lu) => {
                use faer::linalg::solvers::Solve;
                z.copy_from_slice(r);
                lu.solve_in_place(faer::MatMut::from_column_major_slice_mut(z, self.n, 1));
            }
            Factor::Supernodal(lu) => {
                z.copy_from_slice(r);
                lu.solve_in_place(z);
            }
            Factor::Supernodal32(lu) => {
                let mut y: Vec<f32> = r.iter().map(|&v| v as f32).collect();
                lu.solve_in_place(&mut y);
                for (zi, yi) in z.iter_mut().zip(&y) {
                    *zi = *yi as f64;
                }
            }
        }
    }
}

/// Right-preconditioned restarted GMRES(m) with modified Gram-Schmidt; x holds the initial
/// guess (warm start) and the answer. Converged when |b - A x| <= tol |b|.
#[allow(clippy::too_many_arguments)]
pub fn gmres(
    a: &Csr,
    b: &[f64],
    x: &mut [f64],
    pc: &dyn Preconditioner,
    restart: usize,
    tol: f64,
    atol: f64,
    max_iter: usize,
) -> Result<SolveStats, SolverError> {
    let n = a.n;
    // Converged when |r| <= tol max(|b|, atol / tol): `atol` is the size of the right-hand side
    // computed without cancellation, so a right-hand side that is itself round-off (a fluid at
    // rest, a field divergence-free by symmetry) is not chased below round-off.
    let bnorm = norm(b).max(atol / tol.max(1e-300));
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(SolveStats::default());
    }
    let m = restart.max(1);
    let mut r = vec![0.0; n];
    let mut w = vec![0.0; n];
    let mut z = vec![0.0; n];
    let mut v: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
    let mut hess = vec![vec![0.0; m]; m + 1];
    let (mut cs, mut sn, mut g) = (vec![0.0; m], vec![0.0; m], vec![0.0; m + 1]);
    let mut iters = 0;
    loop {
        a.mul(x, &mut r);
        for i in 0..n {
            r[i] = b[i] - r[i];
        }
        let beta = norm(&r);
        if !beta.is_finite() {
            return Err(SolverError::NonFinite);
        }
        let rel = beta / bnorm;
        if rel <= tol {
            return Ok(SolveStats {
                iterations: iters,
                residual: rel,
                refactored: false,
            });
        }
        if iters >= max_iter {
            return Err(SolverError::NotConverged {
                iterations: iters,
                residual: rel,
            });
        }
        v.clear();
        v.push(r.iter().map(|ri| ri / beta).collect());
        g.iter_mut().for_each(|gi| *gi = 0.0);
        g[0] = beta;
        let mut k_done = 0;
        for k in 0..m {
            pc.apply(&v[k], &mut z);
            a.mul(&z, &mut w);
            for j in 0..=k {
                let hj = dot(&w, &v[j]);
                hess[j][k] = hj;
                axpy(-hj, &v[j], &mut w);
            }
            let hn = norm(&w);
            hess[k + 1][k] = hn;
            for j in 0..k {
                let t = cs[j] * hess[j][k] + sn[j] * hess[j + 1][k];
                hess[j + 1][k] = -sn[j] * hess[j][k] + cs[j] * hess[j + 1][k];
                hess[j][k] = t;
            }
            let den = (hess[k][k] * hess[k][k] + hess[k + 1][k] * hess[k + 1][k]).sqrt();
            if den == 0.0 || !den.is_finite() {
                return Err(SolverError::NonFinite);
            }
            cs[k] = hess[k][k] / den;
            sn[k] = hess[k + 1][k] / den;
            hess[k][k] = den;
            hess[k + 1][k] = 0.0;
            g[k + 1] = -sn[k] * g[k];
            g[k] *= cs[k];
            iters += 1;
            k_done = k + 1;
            if g[k + 1].abs() / bnorm <= tol * 0.5 || iters >= max_iter || hn == 0.0 {
                break;
            }
            v.push(w.iter().map(|wi| wi / hn).collect());
        }
        // Solve the small triangular system and update x = x + M^-1 V y.
        let mut y = vec![0.0; k_done];
        for i in (0..k_done).rev() {
            let mut s = g[i];
            for j in i + 1..k_done {
                s -= hess[i][j] * y[j];
            }
            y[i] = s / hess[i][i];
        }
        w.iter_mut().for_each(|wi| *wi = 0.0);
        for (j, yj) in y.iter().enumerate() {
            axpy(*yj, &v[j], &mut w);
        }
        pc.apply(&w, &mut z);
        axpy(1.0, &z, x);
    }
}

/// Right-preconditioned BiCGSTAB; x holds the warm start and the answer.
pub fn bicgstab(
    a: &Csr,
    b: &[f64],
    x: &mut [f64],
    pc: &dyn Preconditioner,
    tol: f64,
    atol: f64,
    max_iter: usize,
) -> Result<SolveStats, SolverError> {
    let n = a.n;
    let bnorm = norm(b).max(atol / tol.max(1e-300));
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(SolveStats::default());
    }
    let mut r = vec![0.0; n];
    a.mul(x, &mut r);
    for i in 0..n {
        r[i] = b[i] - r[i];
    }
    let r0 = r.clone();
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut s = vec![0.0; n];
    let mut zz = vec![0.0; n];
    let mut t = vec![0.0; n];
    for it in 0..=max_iter {
        let rel = norm(&r) / bnorm;
        if !rel.is_finite() {
            return Err(SolverError::NonFinite);
        }
        if rel <= tol {
            return Ok(SolveStats {
                iterations: it,
                residual: rel,
                refactored: false,
            });
        }
        if it == max_iter {
            return Err(SolverError::NotConverged {
                iterations: it,
                residual: rel,
            });
        }
        let rho1 = dot(&r0, &r);
        if rho1 == 0.0 {
            return Err(SolverError::NotConverged {
                iterations: it,
                residual: rel,
            });
        }
        let beta = (rho1 / rho) * (alpha / omega);
        for i in 0..n {
            p[i] = r[i] + beta * (p[i] - omega * v[i]);
        }
        pc.apply(&p, &mut y);
        a.mul(&y, &mut v);
        let den = dot(&r0, &v);
        if den == 0.0 {
            return Err(SolverError::NotConverged {
                iterations: it,
                residual: rel,
            });
        }
        alpha = rho1 / den;
        for i in 0..n {
            s[i] = r[i] - alpha * v[i];
        }
        pc.apply(&s, &mut zz);
        a.mul(&zz, &mut t);
        let tt = dot(&t, &t);
        omega = if tt > 0.0 { dot(&t, &s) / tt } else { 0.0 };
        for i in 0..n {
            x[i] += alpha * y[i] + omega * zz[i];
            r[i] = s[i] - omega * t[i];
        }
        rho = rho1;
        if omega == 0.0 {
            let rel = norm(&r) / bnorm;
            if rel <= tol {
                return Ok(SolveStats {
                    iterations: it + 1,
                    residual: rel,
                    refactored: false,
                });
            }
            return Err(SolverError::NotConverged {
                iterations: it + 1,
                residual: rel,
            });
        }
    }
    unreachable!("the loop returns")
}

/// Relative diagonal shift of the kept LU (see [`SystemSolver::refactor`]).
const LU_SHIFT: f64 = 1e-8;

/// Systems with at least this many unknowns order their LU by nested dissection of the
/// particles, smaller ones by COLAMD. Measured on the static drop's compatible pressure system
/// (density ratio 1000, one thread; PERFORMANCE.md, session 15): at 1e4 unknowns the factorisation
/// takes 1.7 s with COLAMD and 0.6 s with nested dissection, but the COLAMD factors apply 5-10 %
/// faster, and most runs of that size factor once and apply a few thousand times; at 4e4 it is
/// 11.3 s and 1.7 GB of growth against 4.4 s and 0.75 GB, at 1e5 63.6 s against 34.3 s for the
/// setup factorisation and a peak of 12.2 against 7.4 GB, with the same apply time.
pub const NESTED_DISSECTION_MIN: usize = 20_000;

/// Which preconditioner a system keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcKind {
    /// Complete sparse LU of an earlier step's matrix.
    Lu,
    /// ILU(0) of the current matrix, rebuilt every solve.
    Ilu0,
}

/// A linear system that persists across steps: its preconditioner, and the matrix it was built
/// from (so a checkpoint can rebuild exactly the same preconditioner on restore).
pub struct SystemSolver {
    kind: PcKind,
    pc: Option<Box<dyn Preconditioner>>,
    /// The matrix the kept preconditioner was built from.
    pub factored: Option<Csr>,
    /// The column order of the kept LU (nested dissection of the particles at the time it was
    /// built; None: COLAMD, when no points were given).
    pub order: Option<Vec<usize>>,
    /// Relative tolerance.
    pub tol: f64,
    /// Rebuild the LU when a solve needs more than this many iterations.
    pub refactor_after: usize,
    /// The precision of the nested-dissection LUs (systems of at least
    /// [`NESTED_DISSECTION_MIN`] unknowns; smaller ones are always double): single until a
    /// fresh single-precision LU fails to bring a solve to the tolerance, then double for the
    /// rest of the run.
    pub precision: Precision,
    /// Whether the kept LU has single-precision factors.
    kept_single: bool,
    /// Number of factorisations so far.
    pub factorisations: usize,
    /// Seconds spent factorising.
    pub factor_seconds: f64,
}

impl SystemSolver {
    /// A new system with the given preconditioner kind and tolerance.
    pub fn new(kind: PcKind, tol: f64) -> Self {
        Self {
            kind,
            pc: None,
            factored: None,
            order: None,
            tol,
            refactor_after: 25,
            precision: Precision::Single,
            kept_single: false,
            factorisations: 0,
            factor_seconds: 0.0,
        }
    }

    /// Rebuild the kept preconditioner from `a`; an LU's columns are ordered by nested
    /// dissection of `points` (the particles, in the unknowns' order) when given, else by COLAMD.
    ///
    /// The LU is taken of A - eps |a_ii| I on rows with a negative diagonal (the fluid rows of a
    /// pressure operator): on a symmetric lattice the compatible operator D G has exact null
    /// modes besides the constants (checkerboards, invisible to G), so A itself is singular
    /// although the system is consistent. The shifted factorisation is regular and, used as a
    /// preconditioner, leaves the converged solution exact for A.
    pub fn refactor(&mut self, a: &Csr, points: Option<&[Vec2]>) -> Result<(), SolverError> {
        let order = points
            .filter(|_| a.n >= NESTED_DISSECTION_MIN)
            .map(|p| super::ordering::nested_dissection(a, p));
        self.refactor_with_order(a, order)
    }

    fn refactor_with_order(
        &mut self,
        a: &Csr,
        order: Option<Vec<usize>>,
    ) -> Result<(), SolverError> {
        let t0 = std::time::Instant::now();
        let r = self.refactor_inner(a, order);
        self.factor_seconds += t0.elapsed().as_secs_f64();
        r
    }

    fn refactor_inner(&mut self, a: &Csr, order: Option<Vec<usize>>) -> Result<(), SolverError> {
        match self.kind {
            PcKind::Lu => {
                let mut shifted = a.clone();
                for i in 0..shifted.n {
                    for k in shifted.row_ptr[i]..shifted.row_ptr[i + 1] {
                        if shifted.col[k] as usize == i && shifted.val[k] < 0.0 {
                            shifted.val[k] *= 1.0 + LU_SHIFT;
                        }
                    }
                }
                let lu = match &order {
                    Some(o) => match SparseLu::with_order(&shifted, o, self.precision) {
                        // A single-precision factorisation that fails (a zero pivot in f32):
                        // double precision from now on.
                        Err(_) if self.precision == Precision::Single => {
                            self.precision = Precision::Double;
                            SparseLu::with_order(&shifted, o, Precision::Double)?
                        }
                        r => r?,
                    },
                    None => SparseLu::new(&shifted)?,
                };
                self.kept_single = lu.precision() == Precision::Single;
                self.pc = Some(Box::new(lu));
                self.factored = Some(a.clone());
                self.order = order;
            }
            PcKind::Ilu0 => {
                self.pc = Some(Box::new(Ilu0::new(a)?));
            }
        }
        self.factorisations += 1;
        Ok(())
    }

    /// Restore the preconditioner from a saved matrix, column order and precision (checkpoint
    /// restore).
    pub fn restore(
        &mut self,
        factored: Option<Csr>,
        order: Option<Vec<usize>>,
        precision: Precision,
        factorisations: usize,
    ) -> Result<(), SolverError> {
        self.precision = precision;
        if let Some(m) = factored {
            self.refactor_with_order(&m, order)?;
        }
        self.factorisations = factorisations;
        Ok(())
    }

    /// Solve A x = b from the warm start in x; `atol` is an absolute residual floor (see [`gmres`]);
    /// `points` order a new LU's columns (see [`Self::refactor`]).
    pub fn solve(
        &mut self,
        a: &Csr,
        b: &[f64],
        x: &mut [f64],
        atol: f64,
        points: Option<&[Vec2]>,
    ) -> Result<SolveStats, SolverError> {
        match self.kind {
            PcKind::Ilu0 => {
                let pc = match Ilu0::new(a) {
                    Ok(p) => Box::new(p) as Box<dyn Preconditioner>,
                    Err(_) => Box::new(Jacobi::new(a)),
                };
                let x0 = x.to_vec();
                match bicgstab(a, b, x, pc.as_ref(), self.tol, atol, 400) {
                    Ok(s) => Ok(s),
                    Err(_) => {
                        x.copy_from_slice(&x0);
                        let mut s = gmres(a, b, x, pc.as_ref(), 60, self.tol, atol, 2000)?;
                        s.refactored = true;
                        Ok(s)
                    }
                }
            }
            PcKind::Lu => {
                let x0 = x.to_vec();
                let mut refactored = false;
                if self.pc.is_none() || self.factored.as_ref().map(|m| m.n) != Some(a.n) {
                    self.refactor(a, points)?;
                    refactored = true;
                }
                let pc = self.pc.as_deref().expect("preconditioner built above");
                // A fresh factorisation gets the long budget at once (there is nothing newer to
                // rebuild); a kept one gets `refactor_after` iterations before it is rebuilt.
                let budget = if refactored { 200 } else { self.refactor_after };
                let result = match gmres(a, b, x, pc, 30, self.tol, atol, budget) {
                    Err(_) if !refactored => {
                        self.refactor(a, points)?;
                        refactored = true;
                        x.copy_from_slice(&x0);
                        let pc = self.pc.as_deref().expect("preconditioner built above");
                        gmres(a, b, x, pc, 30, self.tol, atol, 200)
                    }
                    r => r,
                };
                // A fresh single-precision LU that cannot bring the solve to the tolerance (a
                // system too ill-conditioned for f32): double precision from now on.
                let result = match result {
                    Err(_) if self.kept_single => {
                        self.precision = Precision::Double;
                        self.refactor(a, points)?;
                        x.copy_from_slice(&x0);
                        let pc = self.pc.as_deref().expect("preconditioner built above");
                        gmres(a, b, x, pc, 30, self.tol, atol, 200)
                    }
                    r => r,
                };
                result.map(|mut s| {
                    s.refactored = refactored;
                    s
                })
            }
        }
    }
}
