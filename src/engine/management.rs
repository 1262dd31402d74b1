//! Particle management (METHOD.md 4 step 6): merge fluid pairs that came too close and fill
//! holes that opened in the fluid, so that every least-squares fit keeps a well-spread cloud.
//!
//! - Merge: two fluid particles of the same phase closer than `MERGE_FACTOR h` become one at their
//!   midpoint with the mean velocity and pressure.
//! - Fill: a place at distance `HOLE_FACTOR h` from a fluid particle with no other particle within
//!   `HOLE_FACTOR h` of it is a hole; a particle is created there with velocity and pressure from
//!   the least-squares Taylor polynomial of the particle that found it, and that particle's phase
//!   (so no particle is ever created across an interface: its phase is the one it sits in).

use rayon::prelude::*;

use super::domain::{norm2, Box2, Vec2};
use super::least_squares::Stencils;
use super::neighbours::Neighbours;
use super::particles::Particles;

/// Merge distance as a fraction of h (METHOD.md 4: 0.1-0.2 h).
pub const MERGE_FACTOR: f64 = 0.1;
/// Hole radius as a fraction of h (METHOD.md 4: 0.4-0.5 h).
pub const HOLE_FACTOR: f64 = 0.45;
/// Directions probed around every fluid particle.
const PROBES: usize = 16;

/// What one pass changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ManagementStats {
    /// Particles added in holes.
    pub filled: usize,
    /// Pairs merged.
    pub merged: usize,
}

/// Merge close pairs and fill holes; returns what changed (nothing changed: the lists stay valid).
pub fn manage(
    parts: &mut Particles,
    nb: &Neighbours,
    st: &Stencils,
    domain: &Box2,
    h: f64,
    wall_clearance: f64,
) -> ManagementStats {
    let n = parts.len();
    let nw = parts.n_wall;
    let mut stats = ManagementStats::default();
    let merge2 = (MERGE_FACTOR * h).powi(2);
    let mut removed = vec![false; n];
    for i in nw..n {
        if removed[i] {
            continue;
        }
        for e in nb.range(i) {
            let j = nb.index[e] as usize;
            if j <= i || j < nw || removed[j] || parts.phase[j] != parts.phase[i] {
                continue;
            }
            let d = nb.offset[e];
            if norm2(d) < merge2 {
                let xi = parts.x[i];
                parts.x[i] = domain.wrap([xi[0] + 0.5 * d[0], xi[1] + 0.5 * d[1]]);
                let (vi, vj) = (parts.v[i], parts.v[j]);
                parts.v[i] = [0.5 * (vi[0] + vj[0]), 0.5 * (vi[1] + vj[1])];
                parts.p[i] = 0.5 * (parts.p[i] + parts.p[j]);
                parts.phi[i] = 0.5 * (parts.phi[i] + parts.phi[j]);
                removed[j] = true;
                stats.merged += 1;
                break;
            }
        }
    }
    // Holes, probed around each (surviving) fluid particle on the current lists.
    let r = HOLE_FACTOR * h;
    let r2 = r * r * (1.0 - 1e-9);
    let mut added: Vec<(Vec2, Vec2, f64, f64, u8)> = Vec::new();
    for i in nw..n {
        if removed[i] {
            continue;
        }
        for m in 0..PROBES {
            let a = std::f64::consts::TAU * m as f64 / PROBES as f64;
            let off = [r * a.cos(), r * a.sin()];
            let xc = [parts.x[i][0] + off[0], parts.x[i][1] + off[1]];
            if !inside_fluid(domain, xc, wall_clearance) {
                continue;
            }
            let mut empty = true;
            for e in nb.range(i) {
                let j = nb.index[e] as usize;
                if j == i || removed[j] {
                    continue;
                }
                let d = [nb.offset[e][0] - off[0], nb.offset[e][1] - off[1]];
                if norm2(d) < r2 {
                    empty = false;
                    break;
                }
            }
            if !empty {
                continue;
            }
            let xw = domain.wrap(xc);
            if added
                .iter()
                .any(|(y, ..)| norm2(domain.offset(*y, xw)) < r2)
            {
                continue;
            }
            // Taylor polynomial of particle i evaluated at the offset.
            let eval = |f: &dyn Fn(usize) -> f64| -> f64 {
                let mut a = [0.0; 6];
                for e in nb.range(i) {
                    let fj = f(nb.index[e] as usize);
                    for (k, ak) in a.iter_mut().enumerate() {
                        *ak += st.coef[e][k] * fj;
                    }
                }
                a[0] + a[1] * off[0]
                    + a[2] * off[1]
                    + 0.5 * a[3] * off[0] * off[0]
                    + a[4] * off[0] * off[1]
                    + 0.5 * a[5] * off[1] * off[1]
            };
            let v = [eval(&|j| parts.v[j][0]), eval(&|j| parts.v[j][1])];
            let p = eval(&|j| parts.p[j]);
            // phi from the fit, but never of the other sign than the label it gets.
            let mut phi = eval(&|j| parts.phi[j]);
            if parts.phi[i] != 0.0 && phi.signum() != parts.phi[i].signum() {
                phi = parts.phi[i];
            }
            added.push((xw, v, p, phi, parts.phase[i]));
            stats.filled += 1;
        }
    }
    if stats.merged > 0 {
        let mut k = 0;
        let keep: Vec<bool> = removed.iter().map(|r| !r).collect();
        parts.x.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        k = 0;
        parts.v.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        k = 0;
        parts.p.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        k = 0;
        parts.phase.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        k = 0;
        parts.phi.retain(|_| {
            k += 1;
            keep[k - 1]
        });
    }
    for (x, v, p, phi, ph) in added {
        parts.x.push(x);
        parts.v.push(v);
        parts.p.push(p);
        parts.phi.push(phi);
        parts.phase.push(ph);
    }
    stats
}

/// A place where a fluid particle may be created: inside the box and at least `clearance`
/// from every wall.
fn inside_fluid(domain: &Box2, x: Vec2, clearance: f64) -> bool {
    (0..2).all(|k| {
        domain.periodic[k]
            || (x[k] >= domain.min[k] + clearance && x[k] <= domain.max[k] - clearance)
    })
}

/// Per-particle buffers of [`shift`], kept across steps (no allocation per step).
#[derive(Debug, Default, Clone)]
pub struct ShiftScratch {
    /// Displacement of each particle.
    ds: Vec<Vec2>,
    /// First-order field updates (v, p, phi) of each particle.
    upd: Vec<(Vec2, f64, f64)>,
}

/// Particle shifting (METHOD.md 5c; Xu et al. 2009 form): after the move, every fluid particle is
/// displaced by
///     ds_i = C max|v| dt sum_j (rbar_i / r_ij)^2 e_ij,    e_ij = (x_i - x_j) / r_ij,
/// over its neighbours (walls included), rbar_i the mean neighbour distance; within |phi| < 2h
/// only the part tangential to the interface is kept (nothing crosses an interface). The fields
/// follow to first order, f += ds . grad f (v, p, phi), so the shift moves the sampling points,
/// not the fluid. This keeps the cloud from clumping along stretching directions, where the
/// least-squares fits degrade and the projection loses stability.
#[allow(clippy::too_many_arguments)]
pub fn shift(
    parts: &mut Particles,
    nb: &Neighbours,
    st: &Stencils,
    domain: &Box2,
    h: f64,
    coefficient: f64,
    vmax_dt: f64,
    multiphase: bool,
    scratch: &mut ShiftScratch,
) {
    let n = parts.len();
    let nw = parts.n_wall;
    let alpha = coefficient * vmax_dt;
    if alpha == 0.0 {
        return;
    }
    let ShiftScratch { ds, upd } = scratch;
    ds.clear();
    ds.resize(n, [0.0; 2]);
    upd.clear();
    upd.resize(n, ([0.0; 2], 0.0, 0.0));
    ds[nw..].par_iter_mut().enumerate().for_each(|(k, dsi)| {
        let i = nw + k;
        let range = nb.range(i);
        let cnt = range.len().saturating_sub(1);
        if cnt == 0 {
            return;
        }
        let mut rbar = 0.0;
        for e in range.clone().skip(1) {
            rbar += norm2(nb.offset[e]).sqrt();
        }
        rbar /= cnt as f64;
        let mut s = [0.0; 2];
        for e in range.skip(1) {
            let d = nb.offset[e];
            let r = norm2(d).sqrt().max(1e-12 * h);
            let f = (rbar / r).powi(2) / r;
            s[0] -= f * d[0];
            s[1] -= f * d[1];
        }
        *dsi = [alpha * s[0], alpha * s[1]];
    });
    // Gradients on the cloud the lists describe.
    let grad = |f: &(dyn Fn(usize) -> f64 + Sync), i: usize| -> Vec2 {
        let mut g = [0.0; 2];
        for e in nb.range(i) {
            let fj = f(nb.index[e] as usize);
            g[0] += st.coef[e][1] * fj;
            g[1] += st.coef[e][2] * fj;
        }
        g
    };
    let read: &Particles = parts;
    ds[nw..]
        .par_iter_mut()
        .zip(upd[nw..].par_iter_mut())
        .enumerate()
        .for_each(|(k, (dsi, updi))| {
            let (i, parts) = (nw + k, read);
            let mut d = *dsi;
            let gphi = if multiphase {
                grad(&|j| parts.phi[j], i)
            } else {
                [0.0; 2]
            };
            if multiphase && parts.phi[i].abs() < 2.0 * h {
                let g2 = norm2(gphi);
                if g2 > 0.0 {
                    let dn = (d[0] * gphi[0] + d[1] * gphi[1]) / g2;
                    d = [d[0] - dn * gphi[0], d[1] - dn * gphi[1]];
                }
            }
            // Never more than a tenth of h in one step.
            let len = norm2(d).sqrt();
            if len > 0.1 * h {
                d = [d[0] * 0.1 * h / len, d[1] * 0.1 * h / len];
            }
            *dsi = d;
            let gu = grad(&|j| parts.v[j][0], i);
            let gv = grad(&|j| parts.v[j][1], i);
            let gp = grad(&|j| parts.p[j], i);
            *updi = (
                [d[0] * gu[0] + d[1] * gu[1], d[0] * gv[0] + d[1] * gv[1]],
                d[0] * gp[0] + d[1] * gp[1],
                d[0] * gphi[0] + d[1] * gphi[1],
            );
        });
    for i in nw..n {
        let (dv, dp, dphi) = upd[i];
        let x = parts.x[i];
        parts.x[i] = domain.wrap([x[0] + ds[i][0], x[1] + ds[i][1]]);
        parts.v[i][0] += dv[0];
        parts.v[i][1] += dv[1];
        parts.p[i] += dp;
        if multiphase {
            parts.phi[i] += dphi;
        }
    }
}
