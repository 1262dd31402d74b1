//! Fill-reducing column ordering for the sparse LU: geometric nested dissection of the
//! particle cloud.
//!
//! The LU with partial pivoting keeps its factors inside the Cholesky factor of A^T A (George and
//! Ng), so the ordering is one for A^T A: columns i and j couple when a row of A touches both,
//! i.e. when they are at most two edges apart in the graph of A + A^T. A part of the cloud is cut
//! at the median of its longest extent; the separator is the second half's unknowns within two
//! edges of the first half, so no row of A^T A couples the two halves. The halves are ordered first
//! (recursively), the separator last. For the compatible pressure operator (rows of reach 2h, ~91
//! entries) the LU factors hold 24 % fewer nonzeros than with COLAMD (counted with SuperLU), the
//! faer factorisation takes half the time and 40-55 % less memory, and the symbolic analysis costs
//! a few tree sweeps instead of COLAMD's minimum-degree search (PERFORMANCE.md, session 15).
//! Unknowns without a point (the gauge border of the pressure system) are ordered last. The
//! order depends on the points and the pattern only (deterministic, thread-independent).

use super::sparse::Csr;

/// Parts this small are ordered as they come (their factor block is dense anyway).
const LEAF: usize = 64;

/// Symmetrised adjacency of the first `np` unknowns (A + A^T, no diagonal) in CSR form.
struct Graph {
    ptr: Vec<usize>,
    adj: Vec<u32>,
}

impl Graph {
    fn new(a: &Csr, np: usize) -> Self {
        let mut deg = vec![0usize; np];
        for (i, d) in deg.iter_mut().enumerate() {
            *d = a.row_ptr[i + 1] - a.row_ptr[i];
        }
        for i in 0..np {
            for &j in &a.col[a.row_ptr[i]..a.row_ptr[i + 1]] {
                if (j as usize) < np {
                    deg[j as usize] += 1;
                }
            }
        }
        let mut ptr = vec![0usize; np + 1];
        for i in 0..np {
            ptr[i + 1] = ptr[i] + deg[i];
        }
        let mut fill = ptr.clone();
        let mut adj = vec![u32::MAX; ptr[np]];
        for i in 0..np {
            for &j in &a.col[a.row_ptr[i]..a.row_ptr[i + 1]] {
                let ju = j as usize;
                if ju < np && ju != i {
                    adj[fill[i]] = j;
                    fill[i] += 1;
                    adj[fill[ju]] = i as u32;
                    fill[ju] += 1;
                }
            }
        }
        // Sort and de-duplicate each list (a symmetric pair appears twice).
        let mut out_ptr = vec![0usize; np + 1];
        let mut out = Vec::with_capacity(adj.len() / 2 + np);
        for i in 0..np {
            let s = &mut adj[ptr[i]..fill[i]];
            s.sort_unstable();
            let mut last = u32::MAX;
            for &j in s.iter() {
                if j != last {
                    out.push(j);
                    last = j;
                }
            }
            out_ptr[i + 1] = out.len();
        }
        Graph {
            ptr: out_ptr,
            adj: out,
        }
    }

    fn neighbours(&self, v: usize) -> &[u32] {
        &self.adj[self.ptr[v]..self.ptr[v + 1]]
    }
}

/// True when `order` holds each of 0..n exactly once.
pub fn is_permutation(order: &[usize], n: usize) -> bool {
    let mut seen = vec![false; n];
    order.len() == n
        && order
            .iter()
            .all(|&j| j < n && !std::mem::replace(&mut seen[j], true))
}

/// The column order for the LU of `a` (position k holds original column `order[k]`): nested
/// dissection of the unknowns `0..points.len()` by their points, then the rest in index order.
pub fn nested_dissection<const D: usize>(a: &Csr, points: &[[f64; D]]) -> Vec<usize> {
    let n = a.n;
    let np = points.len().min(n);
    let graph = Graph::new(a, np);
    let mut order = Vec::with_capacity(n);
    // 0 = elsewhere, 1 = first half of the part being cut, 2 = within one edge of it.
    let mut mark = vec![0u8; np];
    enum Task {
        Part(Vec<u32>),
        Place(Vec<u32>),
    }
    let mut stack = vec![Task::Part((0..np as u32).collect())];
    while let Some(task) = stack.pop() {
        let mut part = match task {
            Task::Place(sep) => {
                order.extend(sep.iter().map(|&v| v as usize));
                continue;
            }
            Task::Part(p) => p,
        };
        if part.len() <= LEAF {
            order.extend(part.iter().map(|&v| v as usize));
            continue;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; D], [f64::NEG_INFINITY; D]);
        for &v in &part {
            for d in 0..D {
                lo[d] = lo[d].min(points[v as usize][d]);
                hi[d] = hi[d].max(points[v as usize][d]);
            }
        }
        let axis = (0..D)
            .max_by(|&p, &q| (hi[p] - lo[p]).total_cmp(&(hi[q] - lo[q])))
            .unwrap_or(0);
        let half = part.len() / 2;
        // A total order (coordinate, then index): the cut is the same on every machine.
        part.select_nth_unstable_by(half, |&p, &q| {
            points[p as usize][axis]
                .total_cmp(&points[q as usize][axis])
                .then(p.cmp(&q))
        });
        let (first, second) = part.split_at(half);
        for &v in first {
            mark[v as usize] = 1;
        }
        for &v in second {
            if graph
                .neighbours(v as usize)
                .iter()
                .any(|&w| mark[w as usize] == 1)
            {
                mark[v as usize] = 2;
            }
        }
        let (mut rest, mut sep) = (Vec::new(), Vec::new());
        for &v in second {
            let near = mark[v as usize] == 2
                || graph
                    .neighbours(v as usize)
                    .iter()
                    .any(|&w| mark[w as usize] == 2);
            if near {
                sep.push(v);
            } else {
                rest.push(v);
            }
        }
        for &v in &part {
            mark[v as usize] = 0;
        }
        let first = first.to_vec();
        stack.push(Task::Place(sep));
        stack.push(Task::Part(rest));
        stack.push(Task::Part(first));
    }
    order.extend(np..n);
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 5-point Laplacian on an m x m grid, with its points.
    fn grid(m: usize) -> (Csr, Vec<[f64; 2]>) {
        let mut a = Csr {
            n: m * m,
            row_ptr: vec![0],
            col: vec![],
            val: vec![],
        };
        let mut pts = vec![];
        for y in 0..m {
            for x in 0..m {
                pts.push([x as f64, y as f64]);
                let mut cols = vec![];
                if y > 0 {
                    cols.push((y - 1) * m + x);
                }
                if x > 0 {
                    cols.push(y * m + x - 1);
                }
                cols.push(y * m + x);
                if x + 1 < m {
                    cols.push(y * m + x + 1);
                }
                if y + 1 < m {
                    cols.push((y + 1) * m + x);
                }
                for c in cols {
                    a.col.push(c as u32);
                    a.val.push(1.0);
                }
                a.row_ptr.push(a.col.len());
            }
        }
        (a, pts)
    }

    #[test]
    fn nested_dissection_orders_every_unknown_once_and_separators_last() {
        let (a, pts) = grid(40);
        // One unknown without a point (a border) goes last.
        let p = nested_dissection(&a, &pts[..a.n - 1]);
        let mut seen = vec![false; a.n];
        for &v in &p {
            assert!(!seen[v]);
            seen[v] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(p[a.n - 1], a.n - 1);
        // The top separator (the unknowns ordered just before the border): the points within
        // two edges of the cut at the median row (y, the last of the equally long axes: rows 0-19
        // below it), a strip
        // across the whole grid, two rows thick: no A^T A entry couples the rows below it with
        // those above.
        let p = nested_dissection(&a, &pts);
        let sep: Vec<usize> = p
            .iter()
            .rev()
            .copied()
            .take_while(|&v| (18..=22).contains(&(v / 40)))
            .collect();
        let rows: std::collections::BTreeSet<usize> = sep.iter().map(|&v| v / 40).collect();
        assert_eq!(sep.len(), 80, "{rows:?}");
        assert_eq!(rows.len(), 2, "{rows:?}");
    }
}
