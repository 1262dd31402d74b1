//! Particle management (METHOD.md 4 step 6): merge fluid pairs that came too close and fill
//! holes that opened in the fluid, so that every least-squares fit keeps a well-spread cloud.
//!
//! - Merge: two fluid particles of the same phase closer than `MERGE_FACTOR h` become one at their
//!   midpoint with the mean velocity and pressure.
//! - Fill: a place at distance `HOLE_FACTOR h` from a fluid particle with no other particle within
//!   `HOLE_FACTOR h` of it is a hole; a particle is created there with velocity and pressure from
//!   the least-squares Taylor polynomial of the particle that found it, and that particle's phase
//!   (so no particle is ever created across an interface: its phase is the one it sits in).

use super::domain::{norm2, Box2, Vec2};
use super::least_squares::Stencils;
use super::neighbours::Neighbours;
use super::particles::Particles;

/// Merge distance as a fraction of h (METHOD.md 4: 0.1-0.2 h).
pub const MERGE_FACTOR: f64 = 0.1;
/// Hole radius as a fraction of h (METHOD.md 4: 0.4-0.5 h).
pub const HOLE_FACTOR: f64 = 0.45;
/// Directions probed around every fluid particle.
const PROBES: usize = 8;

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
                removed[j] = true;
                stats.merged += 1;
                break;
            }
        }
    }
    // Holes, probed around each (surviving) fluid particle on the current lists.
    let r = HOLE_FACTOR * h;
    let r2 = r * r * (1.0 - 1e-9);
    let mut added: Vec<(Vec2, Vec2, f64, u8)> = Vec::new();
    for i in nw..n {
        if removed[i] {
            continue;
        }
        for m in 0..PROBES {
            let a = std::f64::consts::TAU * (m as f64 + 0.5) / PROBES as f64;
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
            if added.iter().any(|(y, ..)| norm2(domain.offset(*y, xw)) < r2) {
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
            added.push((xw, v, p, parts.phase[i]));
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
    }
    for (x, v, p, ph) in added {
        parts.x.push(x);
        parts.v.push(v);
        parts.p.push(p);
        parts.phase.push(ph);
    }
    stats
}

/// A place where a fluid particle may be created: inside the box and at least `clearance`
/// from every wall.
fn inside_fluid(domain: &Box2, x: Vec2, clearance: f64) -> bool {
    (0..2).all(|k| {
        domain.periodic[k] || (x[k] >= domain.min[k] + clearance && x[k] <= domain.max[k] - clearance)
    })
}
