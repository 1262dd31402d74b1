//! Continuum surface force (METHOD.md 5, 5a, 5b): F_s = sigma kappa G c~ (c~ the Shepard mean of
//! the phases, or with `"colour": "phase"` each particle's own phase), with the curvature from
//! the carried signed distance phi (the default) or the textbook -div n of the smoothed colour
//! (`"scheme": {"curvature": "colour"}`, kept so the report can show why it is not the default).
//!
//! Level-set curvature, from the LS gradient and Hessian of phi, in the band |phi| < 2h + dx:
//!     kappa = -(phi_xx phi_y^2 - 2 phi_x phi_y phi_xy + phi_yy phi_x^2) / |grad phi|^3,
//! moved to the interface as kappa / (1 + kappa d), d = phi / |grad phi|, and capped at 1/h.
//! With c = 1 in the liquid, kappa = +1/R for a drop of radius R and p_in - p_out = sigma kappa.
//! For a constant kappa, sigma kappa G c~ = G(sigma kappa c~) is an exact discrete gradient, which
//! the compatible projection balances to round-off.

use rayon::prelude::*;

use super::domain::Vec2;
use super::least_squares::Stencils;
use super::neighbours::Neighbours;
use super::particles::Particles;

/// Curvature estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Curvature {
    /// From the carried level set (METHOD.md 5b).
    LevelSet,
    /// -div n of the Shepard colour (METHOD.md 5, textbook; does not converge on clouds, 5a).
    Colour,
}

/// The colour c~ of the surface force sigma kappa G c~.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colour {
    /// Shepard mean of the fluid neighbours' 0/1 phase (smoothed over h).
    Shepard,
    /// Each fluid particle's own 0/1 phase (walls keep the Shepard mean of their fluid
    /// neighbours: they carry no phase).
    Phase,
}

/// Per-step interface fields.
#[derive(Debug, Default, Clone)]
pub struct Interface {
    /// Shepard colour c~ (1 in the non-background phases).
    pub colour: Vec<f64>,
    /// Curvature at the interface (1/m); zero outside the band.
    pub kappa: Vec<f64>,
    /// LS gradient of the colour.
    pub grad_colour: Vec<Vec2>,
    /// LS gradient of phi.
    pub grad_phi: Vec<Vec2>,
    /// max | |grad phi| - 1 | over the band (away from walls).
    pub phi_gradient_deviation: f64,
    /// Fluid particles within 1.5 h of a wall (set by the caller each step): left out of the
    /// re-initialisation's trigger (the deviation of |grad phi| from 1), not of the
    /// re-initialisation itself: leaving them un-initialised was measured worse for moving
    /// contact lines (60 / 120 deg sessile drops, issue #4 note of session 8).
    pub near_wall: Vec<bool>,
    /// Scratch of the re-initialisation's check against the sampled zero level.
    pub zero_level: ZeroLevel,
}

impl Interface {
    /// Compute colour, curvature and add the surface force density sigma kappa G c~ to `force`.
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        parts: &Particles,
        nb: &Neighbours,
        st: &Stencils,
        h: f64,
        dx: f64,
        sigma: f64,
        method: Curvature,
        colour: Colour,
        force: &mut [Vec2],
    ) {
        let n = parts.len();
        let nw = parts.n_wall;
        self.colour.resize(n, 0.0);
        self.kappa.resize(n, 0.0);
        self.grad_colour.resize(n, [0.0; 2]);
        self.grad_phi.resize(n, [0.0; 2]);
        // Shepard colour over fluid neighbours (walls carry none), or the particle's phase.
        self.colour.par_iter_mut().enumerate().for_each(|(i, c)| {
            // `colour: phase`: a fluid particle takes its own phase (measured, issue #3 note of
            // session 19: the oscillating drop's first-order period error falls by a third,
            // R/dx 12, nu 1e-3: +6.5 -> +4.4 %); walls carry no phase and keep the mean.
            if colour == Colour::Phase && i >= nw {
                *c = if parts.phase[i] != 0 { 1.0 } else { 0.0 };
                return;
            }
            let (mut s, mut w) = (0.0, 0.0);
            for e in nb.range(i) {
                let j = nb.index[e] as usize;
                if j < nw {
                    continue;
                }
                w += st.weight[e];
                if parts.phase[j] != 0 {
                    s += st.weight[e];
                }
            }
            *c = if w > 0.0 { s / w } else { 0.0 };
        });
        st.gradient(nb, &self.colour, &mut self.grad_colour);
        st.gradient(nb, &parts.phi, &mut self.grad_phi);
        let band = 2.0 * h + dx;
        let kmax = 1.0 / h;
        match method {
            Curvature::LevelSet => {
                let phi = &parts.phi;
                self.kappa.par_iter_mut().enumerate().for_each(|(i, k)| {
                    *k = 0.0;
                    if i < nw || phi[i].abs() >= band {
                        return;
                    }
                    let mut a = [0.0; 5];
                    for e in nb.range(i) {
                        let f = phi[nb.index[e] as usize];
                        let c = &st.coef[e];
                        a[0] += c[1] * f;
                        a[1] += c[2] * f;
                        a[2] += c[3] * f;
                        a[3] += c[4] * f;
                        a[4] += c[5] * f;
                    }
                    let (px, py, pxx, pxy, pyy) = (a[0], a[1], a[2], a[3], a[4]);
                    let g = (px * px + py * py).sqrt();
                    if g < 1e-12 {
                        return;
                    }
                    let kap = -(pxx * py * py - 2.0 * px * py * pxy + pyy * px * px) / (g * g * g);
                    let den = 1.0 + kap * phi[i] / g;
                    let kf = if den > 0.1 { kap / den } else { kap };
                    *k = kf.clamp(-kmax, kmax);
                });
            }
            Curvature::Colour => {
                // n = G c~ / |G c~| where |G c~| > 0.01 / h; kappa = -div n over neighbours with a
                // valid normal (the LS divergence restricted by setting n = 0 elsewhere).
                let gc = &self.grad_colour;
                let valid: Vec<bool> = gc
                    .iter()
                    .map(|g| (g[0] * g[0] + g[1] * g[1]).sqrt() > 0.01 / h)
                    .collect();
                let normal: Vec<Vec2> = gc
                    .iter()
                    .zip(&valid)
                    .map(|(g, &ok)| {
                        if ok {
                            let m = (g[0] * g[0] + g[1] * g[1]).sqrt();
                            [g[0] / m, g[1] / m]
                        } else {
                            [0.0, 0.0]
                        }
                    })
                    .collect();
                self.kappa.par_iter_mut().enumerate().for_each(|(i, k)| {
                    *k = 0.0;
                    if i < nw || !valid[i] {
                        return;
                    }
                    let mut d = 0.0;
                    for e in nb.range(i) {
                        let nj = normal[nb.index[e] as usize];
                        d += st.coef[e][1] * nj[0] + st.coef[e][2] * nj[1];
                    }
                    *k = (-d).clamp(-kmax, kmax);
                });
            }
        }
        // Wall particles near the interface: the kernel mean of the fluid neighbours' curvature
        // (METHOD.md 6a: 2-3x better than a one-sided Hessian on the wall), so the wall rows'
        // Neumann data n_w . F_s carry the same force as the fluid next to them.
        if nw > 0 {
            let phi = &parts.phi;
            let (walls, fluid) = self.kappa.split_at_mut(nw);
            walls.par_iter_mut().enumerate().for_each(|(i, k)| {
                *k = 0.0;
                if phi[i].abs() >= band {
                    return;
                }
                let (mut s, mut w) = (0.0, 0.0);
                for e in nb.range(i) {
                    let j = nb.index[e] as usize;
                    if j < nw || fluid[j - nw] == 0.0 {
                        continue;
                    }
                    s += st.weight[e] * fluid[j - nw];
                    w += st.weight[e];
                }
                if w > 0.0 {
                    *k = s / w;
                }
            });
        }
        // The deviation of |grad phi| from 1 in the band (re-initialisation trigger).
        let phi = &parts.phi;
        let near_wall = &self.near_wall;
        self.phi_gradient_deviation = (nw..n)
            .filter(|&i| phi[i].abs() < 2.0 * h && !near_wall.get(i).copied().unwrap_or(false))
            .map(|i| {
                let g = self.grad_phi[i];
                ((g[0] * g[0] + g[1] * g[1]).sqrt() - 1.0).abs()
            })
            .fold(0.0, f64::max);
        let (kap, gcol) = (&self.kappa, &self.grad_colour);
        force.par_iter_mut().enumerate().for_each(|(i, f)| {
            let s = sigma * kap[i];
            f[0] += s * gcol[i][0];
            f[1] += s * gcol[i][1];
        });
    }
}

/// Settings of [`reinitialise`] (METHOD.md 5b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reinitialisation {
    /// Half-width (m) of the band re-initialised: the particles with |phi| / |grad phi| < band.
    pub band: f64,
    /// Smoothing length h (m).
    pub h: f64,
    /// Relaxation beta: only that fraction of the correction is applied,
    /// phi_i <- phi_i + beta (d_i - phi_i) (`scheme.reinit_relaxation`; 1 = the full distance).
    pub relaxation: f64,
    /// Refuse a closest point q unless a fluid particle of the other sign lies within h of q or
    /// within |x_i - q| + h of x_i (`scheme.reinit_support`): a level with particles of one
    /// sign only around it is a zero of the model, not the interface.
    pub support: bool,
    /// Tolerance tol (m) of the check against the sampled zero level (`scheme.reinit_check`
    /// times dx; 0 = no check). With it, every particle of the band whose new (or refused, hence
    /// kept) value differs from its distance to the sampled zero level ([`ZeroLevel`]) by more
    /// than tol takes that distance instead, and a closest point farther than h / 2 from every
    /// fluid particle is refused.
    pub check: f64,
}

/// Re-initialise phi as a signed distance by closest-point projection (METHOD.md 5b), on the
/// particles with |phi| / |grad phi| < `band`: starting from q = x - phi grad phi / |grad phi|^2,
/// Newton steps on the quadratic Taylor model of phi at the particle nearest to q (found by a walk
/// along the neighbour lists) move q onto the zero level, alternating with moves of q along the
/// level towards the foot of x. Then phi_i = sign(phi_i) |x_i - q|: a sign never changes.
/// The options of [`Reinitialisation`] (relaxation, check, support) refine this; `zero` is the
/// check's scratch, untouched without it.
/// Returns the number of particles re-initialised.
pub fn reinitialise(
    parts: &mut Particles,
    nb: &Neighbours,
    st: &Stencils,
    settings: &Reinitialisation,
    zero: &mut ZeroLevel,
) -> usize {
    let Reinitialisation {
        band,
        h,
        relaxation,
        support,
        check,
    } = *settings;
    let n = parts.len();
    let nw = parts.n_wall;
    let phi = parts.phi.clone();
    let x = &parts.x;
    // Part of the checked scheme: alone it changed the unchecked schemes' moving-line results
    // by up to 10 deg and made an unshifted 90 -> 120 deg dewetting diverge (session 30).
    let in_cloud = check > 0.0;
    // Taylor model of every particle: value, gradient, Hessian.
    let model: Vec<[f64; 6]> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut a = [0.0; 6];
            for e in nb.range(i) {
                let f = phi[nb.index[e] as usize];
                for (k, ak) in a.iter_mut().enumerate() {
                    *ak += st.coef[e][k] * f;
                }
            }
            a[0] = phi[i];
            a
        })
        .collect();
    let eval = |j: usize, d: Vec2| -> (f64, Vec2) {
        let a = &model[j];
        let v = a[0]
            + a[1] * d[0]
            + a[2] * d[1]
            + 0.5 * a[3] * d[0] * d[0]
            + a[4] * d[0] * d[1]
            + 0.5 * a[5] * d[1] * d[1];
        let g = [
            a[1] + a[3] * d[0] + a[4] * d[1],
            a[2] + a[4] * d[0] + a[5] * d[1],
        ];
        (v, g)
    };
    // Offset from particle j to point q, as seen from particle i (whose offsets are minimum-image).
    let nearest = |start: usize, q: Vec2, xs: Vec2| -> (usize, Vec2) {
        // q is given relative to x_start as `rel`; walk to the neighbour closest to q.
        let mut cur = start;
        let mut rel = [q[0] - xs[0], q[1] - xs[1]];
        for _ in 0..64 {
            let mut best = (rel[0] * rel[0] + rel[1] * rel[1], cur, rel);
            for e in nb.range(cur) {
                let j = nb.index[e] as usize;
                if j < nw {
                    continue;
                }
                let d = [rel[0] - nb.offset[e][0], rel[1] - nb.offset[e][1]];
                let d2 = d[0] * d[0] + d[1] * d[1];
                if d2 < best.0 {
                    best = (d2, j, d);
                }
            }
            if best.1 == cur {
                break;
            }
            cur = best.1;
            rel = best.2;
        }
        (cur, rel)
    };
    let mut updated: Vec<Option<f64>> = (0..n)
        .into_par_iter()
        .map_init(CloudSearch::default, |scratch, i| {
            if i < nw {
                return None;
            }
            let a = &model[i];
            let g2 = a[1] * a[1] + a[2] * a[2];
            if g2 <= 0.0 || phi[i].abs() / g2.sqrt() >= band {
                return None;
            }
            // q in coordinates relative to x_i.
            let mut q = [-phi[i] * a[1] / g2, -phi[i] * a[2] / g2];
            let mut ok = false;
            for it in 0..4 {
                for _ in 0..2 {
                    let (j, d) = nearest(i, [x[i][0] + q[0], x[i][1] + q[1]], x[i]);
                    let (v, g) = eval(j, d);
                    let gg = g[0] * g[0] + g[1] * g[1];
                    if gg <= 0.0 {
                        return None;
                    }
                    q = [q[0] - v * g[0] / gg, q[1] - v * g[1] / gg];
                    ok = v.abs() < 1e-3 * band || ok;
                }
                if it < 3 {
                    let (j, d) = nearest(i, [x[i][0] + q[0], x[i][1] + q[1]], x[i]);
                    let (_, g) = eval(j, d);
                    let m = (g[0] * g[0] + g[1] * g[1]).sqrt();
                    if m > 0.0 {
                        let t = [-g[1] / m, g[0] / m];
                        let s = -(q[0] * t[0] + q[1] * t[1]);
                        q = [q[0] + s * t[0], q[1] + s * t[1]];
                    }
                }
            }
            let dist = (q[0] * q[0] + q[1] * q[1]).sqrt();
            // The final point must lie on the zero level, and the new distance may correct the
            // normalised old one, phi / |grad phi|, by at most a quarter (plus a tenth of h
            // near the level): re-initialisation repairs drift; a larger change is a spurious
            // zero of an extrapolated model, which would otherwise ratchet phi towards zero
            // step after step (measured next to walls under a spreading drop).
            // With the check it must also lie within h / 2 of a fluid particle: a zero that only
            // a model extrapolated past the cloud has (inside a wall, 3 spacings below the first
            // layer ahead of a spreading line, measured) is not the interface.
            let (j, d) = nearest(i, [x[i][0] + q[0], x[i][1] + q[1]], x[i]);
            let on_level = eval(j, d).0.abs() < 1e-3 * band
                && (!in_cloud || d[0] * d[0] + d[1] * d[1] <= 0.25 * h * h);
            let normalised = phi[i].abs() / g2.sqrt();
            let small = (dist - normalised).abs() <= 0.25 * normalised + 0.1 * h;
            if !dist.is_finite() || dist > 2.0 * band || !ok || !on_level || !small {
                return None;
            }
            // An interface at distance d from x_i has particles of the other sign next to it,
            // so within d + h of x_i (for a level extended through a wall, next to its contact
            // point). A zero that only the model has (a one-sided fit next to a wall, far from
            // the interface) would otherwise take up to a quarter off |phi| at every
            // re-initialisation: under gravity (re-initialised every other step) the gas along
            // the floor ratcheted to phi = 0 within 2 s, which seeded false contact points and
            // let the line go (Bond 10, issue #4 note, session 45). First the cheap test at the
            // foot, then a search of the cloud around x_i.
            let at_foot = !support
                || phi[j] * phi[i] < 0.0
                || nb.range(j).any(|e| {
                    let k = nb.index[e] as usize;
                    let o = [d[0] - nb.offset[e][0], d[1] - nb.offset[e][1]];
                    k >= nw && phi[k] * phi[i] < 0.0 && o[0] * o[0] + o[1] * o[1] <= h * h
                });
            if !at_foot && !other_sign_within(nb, &phi, nw, i, dist + h, scratch) {
                return None;
            }
            Some(if phi[i] >= 0.0 {
                dist.max(1e-12 * band)
            } else {
                -dist.max(1e-12 * band)
            })
        })
        .collect();
    if in_cloud {
        let tol = check;
        // The closest-point result, or the carried value where it was refused, must agree with
        // the distance to the sampled zero level within `tol`; where it does not (a spurious
        // zero of a one-sided model next to a wall ratchets phi towards zero, measured under a
        // receding 150 deg drop), the sampled distance replaces it. Near the level the two agree
        // and the accurate closest-point value is kept.
        zero.compute(parts, nb, band + tol);
        for i in nw..n {
            let a = &model[i];
            let g = (a[1] * a[1] + a[2] * a[2]).sqrt();
            let in_band = phi[i].abs() < band || (g > 0.0 && phi[i].abs() / g < band);
            let ds = zero.distance[i];
            if !in_band || !ds.is_finite() {
                continue;
            }
            let c = updated[i].unwrap_or(phi[i]);
            if (c.abs() - ds).abs() > tol {
                let d = ds.max(1e-12 * band);
                updated[i] = Some(if phi[i] >= 0.0 { d } else { -d });
            }
        }
    }
    let mut count = 0;
    for (i, u) in updated.into_iter().enumerate() {
        if let Some(v) = u {
            parts.phi[i] = phi[i] + relaxation * (v - phi[i]);
            count += 1;
        }
    }
    count
}

/// Scratch of [`other_sign_within`]: the search front and the particles seen.
#[derive(Default)]
struct CloudSearch {
    front: Vec<(u32, Vec2)>,
    seen: std::collections::HashSet<u32>,
}

/// Whether a fluid particle whose phi has the other sign than phi_i lies within `radius` of
/// fluid particle i: a breadth-first search along the neighbour lists, through the fluid
/// particles within `radius` (offsets summed along the lists, so periodic sides need nothing).
fn other_sign_within(
    nb: &Neighbours,
    phi: &[f64],
    nw: usize,
    i: usize,
    radius: f64,
    s: &mut CloudSearch,
) -> bool {
    let r2 = radius * radius;
    s.front.clear();
    s.seen.clear();
    s.front.push((i as u32, [0.0; 2]));
    s.seen.insert(i as u32);
    let mut head = 0;
    while head < s.front.len() {
        let (c, oc) = s.front[head];
        head += 1;
        for e in nb.range(c as usize) {
            let k = nb.index[e] as usize;
            if k < nw {
                continue;
            }
            let o = [oc[0] + nb.offset[e][0], oc[1] + nb.offset[e][1]];
            if o[0] * o[0] + o[1] * o[1] > r2 || !s.seen.insert(k as u32) {
                continue;
            }
            if phi[k] * phi[i] < 0.0 {
                return true;
            }
            s.front.push((k as u32, o));
        }
    }
    false
}

/// Distances to the sampled zero level of phi, reused across steps (scratch of
/// [`reinitialise`]).
#[derive(Debug, Default, Clone)]
pub struct ZeroLevel {
    /// Offset (m) from each fluid particle to the nearest zero crossing found (infinite beyond
    /// the reach).
    pub nearest: Vec<Vec2>,
    /// |nearest| (m), kept so the transform compares without recomputing it.
    pub distance: Vec<f64>,
    heap: std::collections::BinaryHeap<(std::cmp::Reverse<u64>, u32)>,
}

impl ZeroLevel {
    /// Offsets from every fluid particle to the nearest zero crossing of phi within `reach`.
    /// The crossings are sampled on every neighbour pair whose phi differ in sign (fluid-fluid
    /// and fluid-wall, so the level extended through a wall at the contact angle counts), at
    /// the zero of the linear interpolant, x_i + phi_i / (phi_i - phi_j) (x_j - x_i): exact for
    /// a planar level and never a zero that phi does not have. The nearest crossing is carried
    /// out by a vector distance transform over the neighbour graph (Dijkstra on |offset|, the
    /// offset to the source carried along, so the distance is Euclidean).
    pub fn compute(&mut self, parts: &Particles, nb: &Neighbours, reach: f64) {
        use std::cmp::Reverse;
        let n = parts.len();
        let nw = parts.n_wall;
        let phi = &parts.phi;
        let far = [f64::INFINITY, 0.0];
        let len = |v: Vec2| (v[0] * v[0] + v[1] * v[1]).sqrt();
        let (rel, dist) = (&mut self.nearest, &mut self.distance);
        rel.clear();
        rel.resize(n, far);
        dist.clear();
        dist.resize(n, f64::INFINITY);
        let heap = &mut self.heap;
        heap.clear();
        for i in nw..n {
            let pi = phi[i];
            let mut best = far;
            for e in nb.range(i) {
                let pj = phi[nb.index[e] as usize];
                if (pi >= 0.0) == (pj >= 0.0) || pi == pj {
                    continue;
                }
                let t = pi / (pi - pj);
                let o = nb.offset[e];
                let z = [t * o[0], t * o[1]];
                if len(z) < len(best) {
                    best = z;
                }
            }
            if best[0].is_finite() {
                rel[i] = best;
                dist[i] = len(best);
                heap.push((Reverse(dist[i].to_bits()), i as u32));
            }
        }
        // Non-negative f64 order is bit order.
        while let Some((Reverse(bits), i)) = heap.pop() {
            let (di, i) = (f64::from_bits(bits), i as usize);
            if di > dist[i] || di > reach {
                continue;
            }
            for e in nb.range(i) {
                let j = nb.index[e] as usize;
                if j < nw {
                    continue;
                }
                let o = nb.offset[e];
                let c = [rel[i][0] - o[0], rel[i][1] - o[1]];
                // A real improvement only: the same source reached along another path differs
                // by round-off, and chasing those differences grew the heap without bound.
                let dc = len(c);
                if dc < dist[j] - 1e-9 * reach {
                    rel[j] = c;
                    dist[j] = dc;
                    heap.push((Reverse(dc.to_bits()), j as u32));
                }
            }
        }
    }
}
