//! Neighbour search: a uniform cell list of cell size h, built by counting sort in O(N), with
//! periodic images. The lists are flat (CSR-like) and reused across steps: no allocation per
//! particle per step. Every operator of a step reads the same lists.

use rayon::prelude::*;

use super::domain::{norm2, Box2, Vec2};

/// Neighbour lists of every particle within radius h (the particle itself comes first).
#[derive(Debug, Default, Clone)]
pub struct Neighbours {
    /// Row starts: neighbours of i are `start[i]..start[i + 1]`.
    pub start: Vec<usize>,
    /// Neighbour indices.
    pub index: Vec<u32>,
    /// Offsets x_j - x_i (minimum image), aligned with `index`.
    pub offset: Vec<Vec2>,
    // Cell list scratch.
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    counts: Vec<usize>,
}

/// Geometry of the cell grid: cells no smaller than h on every axis, an integer number of them
/// on periodic axes, a margin cell beyond each wall.
#[derive(Debug, Clone, Copy)]
struct Grid {
    origin: Vec2,
    size: [f64; 2],
    n: [usize; 2],
    periodic: [bool; 2],
}

impl Grid {
    fn new(domain: &Box2, h: f64) -> Self {
        let ext = domain.extent();
        let mut g = Grid {
            origin: domain.min,
            size: [h; 2],
            n: [1; 2],
            periodic: domain.periodic,
        };
        for k in 0..2 {
            if domain.periodic[k] {
                g.n[k] = ((ext[k] / h).floor() as usize).max(1);
                g.size[k] = ext[k] / g.n[k] as f64;
            } else {
                g.origin[k] -= h;
                g.n[k] = ((ext[k] + 2.0 * h) / h).ceil() as usize + 1;
            }
        }
        g
    }

    #[inline]
    fn cell_of(&self, x: Vec2) -> [usize; 2] {
        let mut c = [0usize; 2];
        for k in 0..2 {
            let f = ((x[k] - self.origin[k]) / self.size[k]).floor() as isize;
            c[k] = if self.periodic[k] {
                f.rem_euclid(self.n[k] as isize) as usize
            } else {
                f.clamp(0, self.n[k] as isize - 1) as usize
            };
        }
        c
    }
}

impl Neighbours {
    /// Rebuild the lists for positions `x` with radius `h`. Deterministic: neighbours of a
    /// particle come in a fixed order (self first, then by cell and index) whatever the threads.
    pub fn build(&mut self, domain: &Box2, x: &[Vec2], h: f64) {
        let n = x.len();
        let grid = Grid::new(domain, h);
        let ncell = grid.n[0] * grid.n[1];
        // Counting sort of particles into cells.
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        let cells: Vec<usize> = x
            .par_iter()
            .map(|&p| {
                let c = grid.cell_of(p);
                c[1] * grid.n[0] + c[0]
            })
            .collect();
        for &c in &cells {
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        {
            let mut fill: Vec<u32> = self.cell_start[..ncell].to_vec();
            for (i, &c) in cells.iter().enumerate() {
                self.cell_items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            }
        }
        let h2 = h * h;
        let cell_start = &self.cell_start;
        let cell_items = &self.cell_items;
        // The 3x3 block of cells around a particle's cell, deduplicated for small periodic grids.
        let block = |p: Vec2, out: &mut [usize; 9]| -> usize {
            let c = grid.cell_of(p);
            let mut m = 0;
            for dy in -1isize..=1 {
                let cy = c[1] as isize + dy;
                let cy = if grid.periodic[1] {
                    cy.rem_euclid(grid.n[1] as isize)
                } else if cy < 0 || cy >= grid.n[1] as isize {
                    continue;
                } else {
                    cy
                };
                for dx in -1isize..=1 {
                    let cx = c[0] as isize + dx;
                    let cx = if grid.periodic[0] {
                        cx.rem_euclid(grid.n[0] as isize)
                    } else if cx < 0 || cx >= grid.n[0] as isize {
                        continue;
                    } else {
                        cx
                    };
                    let id = cy as usize * grid.n[0] + cx as usize;
                    if !out[..m].contains(&id) {
                        out[m] = id;
                        m += 1;
                    }
                }
            }
            m
        };
        let visit = |i: usize, f: &mut dyn FnMut(u32, Vec2)| {
            let xi = x[i];
            f(i as u32, [0.0, 0.0]);
            let mut ids = [0usize; 9];
            let m = block(xi, &mut ids);
            for &id in &ids[..m] {
                for &j in &cell_items[cell_start[id] as usize..cell_start[id + 1] as usize] {
                    if j as usize == i {
                        continue;
                    }
                    let d = domain.offset(xi, x[j as usize]);
                    if norm2(d) <= h2 {
                        f(j, d);
                    }
                }
            }
        };
        self.counts.clear();
        self.counts.resize(n, 0);
        self.counts.par_iter_mut().enumerate().for_each(|(i, c)| {
            let mut k = 0;
            visit(i, &mut |_, _| k += 1);
            *c = k;
        });
        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        let mut acc = 0;
        for &c in &self.counts {
            acc += c;
            self.start.push(acc);
        }
        self.index.resize(acc, 0);
        self.offset.resize(acc, [0.0, 0.0]);
        let start = &self.start;
        // Fill each particle's slice in parallel: split the flat arrays at the row starts.
        let mut idx_rows: Vec<&mut [u32]> = Vec::with_capacity(n);
        let mut off_rows: Vec<&mut [Vec2]> = Vec::with_capacity(n);
        {
            let mut rest_i: &mut [u32] = &mut self.index;
            let mut rest_o: &mut [Vec2] = &mut self.offset;
            for i in 0..n {
                let len = start[i + 1] - start[i];
                let (a, b) = rest_i.split_at_mut(len);
                idx_rows.push(a);
                rest_i = b;
                let (a, b) = rest_o.split_at_mut(len);
                off_rows.push(a);
                rest_o = b;
            }
        }
        idx_rows
            .par_iter_mut()
            .zip(off_rows.par_iter_mut())
            .enumerate()
            .for_each(|(i, (ri, ro))| {
                let mut k = 0;
                visit(i, &mut |j, d| {
                    ri[k] = j;
                    ro[k] = d;
                    k += 1;
                });
            });
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Range of particle i's entries.
    #[inline]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.start[i]..self.start[i + 1]
    }
}
