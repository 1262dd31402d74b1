//! A compressed-sparse-row matrix in flat vectors, reused across steps, with deterministic
//! parallel products and reductions.

use rayon::prelude::*;

/// Rows per chunk of a parallel reduction: fixed, so sums do not depend on the thread count.
const CHUNK: usize = 2048;

/// A square sparse matrix in CSR form.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Csr {
    /// Number of rows (and columns).
    pub n: usize,
    /// Row starts (length n + 1).
    pub row_ptr: Vec<usize>,
    /// Column indices, sorted within each row.
    pub col: Vec<u32>,
    /// Values.
    pub val: Vec<f64>,
}

impl Csr {
    /// Empty the matrix, keeping capacity, ready for `push_row`.
    pub fn clear(&mut self, n: usize) {
        self.n = n;
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.col.clear();
        self.val.clear();
    }

    /// Append a row from (column, value) pairs; duplicates are summed, columns sorted.
    pub fn push_row(&mut self, entries: &mut [(u32, f64)]) {
        entries.sort_unstable_by_key(|e| e.0);
        let mut last: Option<u32> = None;
        for &(c, v) in entries.iter() {
            if last == Some(c) {
                *self.val.last_mut().expect("row has an entry") += v;
            } else {
                self.col.push(c);
                self.val.push(v);
                last = Some(c);
            }
        }
        self.row_ptr.push(self.col.len());
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.col.len()
    }

    /// y = A x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.par_iter_mut().enumerate().for_each(|(i, yi)| {
            let mut s = 0.0;
            for k in self.row_ptr[i]..self.row_ptr[i + 1] {
                s += self.val[k] * x[self.col[k] as usize];
            }
            *yi = s;
        });
    }

    /// Diagonal entries (zero where absent).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| {
                (self.row_ptr[i]..self.row_ptr[i + 1])
                    .find(|&k| self.col[k] as usize == i)
                    .map(|k| self.val[k])
                    .unwrap_or(0.0)
            })
            .collect()
    }

    /// Bytes held by the matrix.
    pub fn bytes(&self) -> usize {
        self.row_ptr.len() * 8 + self.col.len() * 4 + self.val.len() * 8
    }
}

/// Deterministic dot product (fixed chunking, ordered sum).
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    if a.len() <= CHUNK {
        return a.iter().zip(b).map(|(x, y)| x * y).sum();
    }
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// Euclidean norm.
pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// y += alpha x.
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_iter_mut()
        .zip(x)
        .for_each(|(yi, xi)| *yi += alpha * xi);
}

/// Deterministic sum of a slice.
pub fn sum(a: &[f64]) -> f64 {
    if a.len() <= CHUNK {
        return a.iter().sum();
    }
    let parts: Vec<f64> = a.par_chunks(CHUNK).map(|x| x.iter().sum::<f64>()).collect();
    parts.iter().sum()
}

/// Dense accumulator for one sparse row, reused across the rows of a chunk.
pub struct RowAccumulator {
    dense: Vec<f64>,
    mark: Vec<bool>,
    touched: Vec<u32>,
}

impl RowAccumulator {
    /// For `n` columns.
    pub fn new(n: usize) -> Self {
        Self {
            dense: vec![0.0; n],
            mark: vec![false; n],
            touched: Vec::with_capacity(256),
        }
    }

    /// a_ij += v.
    #[inline]
    pub fn add(&mut self, j: usize, v: f64) {
        if !self.mark[j] {
            self.mark[j] = true;
            self.touched.push(j as u32);
        }
        self.dense[j] += v;
    }

    /// Move the row out (sorted columns) and reset.
    fn drain_into(&mut self, cols: &mut Vec<u32>, vals: &mut Vec<f64>) {
        self.touched.sort_unstable();
        for &j in &self.touched {
            cols.push(j);
            vals.push(self.dense[j as usize]);
            self.dense[j as usize] = 0.0;
            self.mark[j as usize] = false;
        }
        self.touched.clear();
    }
}

/// Rows per parallel assembly chunk (fixed, so the result does not depend on the threads).
const ROW_CHUNK: usize = 512;

thread_local! {
    /// One row accumulator per worker thread, kept across assemblies and steps: allocated (and
    /// zeroed) once per thread and size instead of once per parallel split of every assembly.
    /// It is left empty after every row, so reuse cannot change a result.
    static ACCUMULATOR: std::cell::RefCell<(RowAccumulator, Vec<f64>)> =
        std::cell::RefCell::new((RowAccumulator::new(0), Vec::new()));
}

impl RowAccumulator {
    /// Make room for `n` columns (keeps the empty state).
    fn ensure(&mut self, n: usize) {
        if self.dense.len() < n {
            self.dense.resize(n, 0.0);
            self.mark.resize(n, false);
        }
    }
}

/// Assemble `n_rows` rows with `n_cols` columns in parallel chunks: `row(i, acc, scratch)` adds
/// row i's entries to `acc` and returns its right-hand side. Deterministic whatever the threads.
pub fn assemble_rows<F>(n_rows: usize, n_cols: usize, a: &mut Csr, b: &mut Vec<f64>, row: F)
where
    F: Fn(usize, &mut RowAccumulator, &mut Vec<f64>) -> f64 + Sync,
{
    type Chunk = (Vec<usize>, Vec<u32>, Vec<f64>, Vec<f64>);
    let chunks: Vec<Chunk> = (0..n_rows.div_ceil(ROW_CHUNK))
        .into_par_iter()
        .map(|c| {
            let lo = c * ROW_CHUNK;
            let hi = (lo + ROW_CHUNK).min(n_rows);
            let chunk = |acc: &mut RowAccumulator, scratch: &mut Vec<f64>| {
                let mut lens = Vec::with_capacity(hi - lo);
                let mut cols = Vec::new();
                let mut vals = Vec::new();
                let mut rhs = Vec::with_capacity(hi - lo);
                for i in lo..hi {
                    rhs.push(row(i, acc, scratch));
                    let before = cols.len();
                    acc.drain_into(&mut cols, &mut vals);
                    lens.push(cols.len() - before);
                }
                (lens, cols, vals, rhs)
            };
            ACCUMULATOR.with(|cell| match cell.try_borrow_mut() {
                Ok(mut guard) => {
                    let (acc, scratch) = &mut *guard;
                    acc.ensure(n_cols);
                    chunk(acc, scratch)
                }
                // Re-entered on this thread (a row that itself runs parallel work): a fresh one.
                Err(_) => chunk(&mut RowAccumulator::new(n_cols), &mut Vec::new()),
            })
        })
        .collect();
    a.clear(n_rows);
    b.clear();
    for (lens, cols, vals, rhs) in chunks {
        let mut k = 0;
        for len in lens {
            a.col.extend_from_slice(&cols[k..k + len]);
            a.val.extend_from_slice(&vals[k..k + len]);
            k += len;
            a.row_ptr.push(a.col.len());
        }
        b.extend_from_slice(&rhs);
    }
}
