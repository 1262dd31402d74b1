//! The static contact angle at walls with the carried level set (METHOD.md 6, 6a).
//!
//! With n = grad phi / |grad phi| pointing into the liquid (phi > 0), n_w the unit wall normal
//! pointing into the wall and t_w the unit wall tangent pointing into the liquid, the zero level
//! meets the wall at theta (inside the liquid) when
//!     m . grad phi = 0,   m = sin(theta) n_w - cos(theta) t_w.
//! The default (`"wetting": "contact_point"`) imposes it where METHOD.md 6a found it converges:
//! at the contact point x_c. For each wall particle near the interface phi is fitted from the
//! fluid particles within 1.5 h with a cubic Taylor polynomial P (weighted least squares, the
//! kernel of METHOD.md 2), x_c is the zero of P along the wall, and the fit is repeated with
//! m . grad P(x_c) = 0 as an exact constraint (an 11 x 11 KKT system); the wall particle's phi is
//! P(0). The classical form (`"wetting": "wall_particle"`) imposes the same condition at every
//! wall particle instead (O(1) curvature errors near the line for theta != 90, kept for the
//! report). Walls without an angle are neutral (90 deg): a flat interface meets them normally.
//!
//! The contact line needs slip to move (METHOD.md 6a: a no-slip wall pins it): wall particles
//! within `contact_line_slip` h of the zero level are free-slip for the step.

use nalgebra::{SMatrix, SVector};

use super::domain::Vec2;
use super::least_squares::kernel;
use super::neighbours::Neighbours;
use super::particles::{Particles, WallBc};

/// Where the angle condition is imposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// At the contact point of each wall particle's local fit (METHOD.md 6a, converges).
    ContactPoint,
    /// At each wall particle (the classical wall-adhesion placement).
    WallParticle,
}

/// Per-step counters of the wall treatment.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallStats {
    /// Wall particles near the interface (|phi| < 2 h) on a side with an angle: where the
    /// condition is wanted.
    pub candidates: usize,
    /// Wall particles whose phi carries the angle condition.
    pub constrained: usize,
    /// Candidates whose constrained value disagreed with the plain extrapolation (left at it).
    pub rejected: usize,
    /// Wall particles made free-slip for the step (near the contact line).
    pub slipping: usize,
}

/// Contact angles of the four sides and the wall velocity conditions of the scene.
#[derive(Debug, Clone)]
pub struct Wetting {
    /// theta (radians) seen from the phi > 0 side, per side x_min, x_max, y_min, y_max.
    theta: [f64; 4],
    placement: Placement,
    /// Slip half-width around the contact line, in units of h (0: none).
    slip_width: f64,
    /// The scene's velocity condition of each wall particle.
    base_bc: Vec<WallBc>,
    /// Scratch: gathered fluid particles (index, offset from the wall particle).
    gather: Vec<(u32, Vec2)>,
    /// The extended level set next to contact lines (`scheme.contact_line = "extended"`).
    extended: bool,
    /// Scratch: phi updates of `extend_at_contact_lines`.
    updates: Vec<(u32, f64)>,
}

/// Cubic Taylor basis at scaled offset d = (x, y) / h: 1, x, y, x^2, xy, y^2, x^3, x^2 y, x y^2, y^3.
fn basis3(d: Vec2, k: usize) -> [f64; 10] {
    let (x, y) = (d[0], d[1]);
    let mut b = [
        1.0,
        x,
        y,
        x * x,
        x * y,
        y * y,
        x * x * x,
        x * x * y,
        x * y * y,
        y * y * y,
    ];
    b[k..].iter_mut().for_each(|v| *v = 0.0);
    b
}

/// Gradient of the basis at d (scaled), per component.
fn basis3_grad(d: Vec2, k: usize) -> ([f64; 10], [f64; 10]) {
    let (x, y) = (d[0], d[1]);
    let mut gx = [
        0.0,
        1.0,
        0.0,
        2.0 * x,
        y,
        0.0,
        3.0 * x * x,
        2.0 * x * y,
        y * y,
        0.0,
    ];
    let mut gy = [
        0.0,
        0.0,
        1.0,
        0.0,
        x,
        2.0 * y,
        0.0,
        x * x,
        2.0 * x * y,
        3.0 * y * y,
    ];
    gx[k..].iter_mut().for_each(|v| *v = 0.0);
    gy[k..].iter_mut().for_each(|v| *v = 0.0);
    (gx, gy)
}

fn dot(a: &[f64; 10], b: &[f64; 10]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The side (0 x_min, 1 x_max, 2 y_min, 3 y_max) a wall normal belongs to; None for corners.
pub fn side_of(n: Vec2) -> Option<usize> {
    if n[0] < -0.9 {
        Some(0)
    } else if n[0] > 0.9 {
        Some(1)
    } else if n[1] < -0.9 {
        Some(2)
    } else if n[1] > 0.9 {
        Some(3)
    } else {
        None
    }
}

impl Wetting {
    /// Angles per side in degrees inside the wetting phase (90 where absent), whether the wetting
    /// phase is the phi > 0 side, the placement, the slip width (units of h), and the scene's
    /// wall conditions.
    pub fn new(
        angles_deg: [f64; 4],
        wetting_is_positive: bool,
        placement: Placement,
        slip_width: f64,
        base_bc: Vec<WallBc>,
        extended: bool,
    ) -> Self {
        let theta = angles_deg.map(|a| {
            let t = a.to_radians();
            if wetting_is_positive {
                t
            } else {
                std::f64::consts::PI - t
            }
        });
        Self {
            theta,
            placement,
            slip_width,
            base_bc,
            gather: Vec::new(),
            extended,
            updates: Vec::new(),
        }
    }

    /// True when wall particle i's tangential velocity takes part in the pressure correction:
    /// always for a free-slip wall of the scene, and for the contact-line slip zone of a no-slip
    /// wall unless the extended scheme keeps it out.
    pub fn slip_corrected(&self, i: usize) -> bool {
        !(self.extended && self.base_bc.get(i) == Some(&WallBc::NoSlip))
    }

    /// Whether the extended level set next to contact lines is on.
    pub fn extended(&self) -> bool {
        self.extended
    }

    /// The extended level set next to contact lines (`scheme.contact_line = "extended"`).
    /// For a fluid particle x in the band |phi| < `band` with a contact point x_c among its
    /// wall neighbours (a sign change of the wall phi between adjacent wall particles j, k,
    /// x_c = x_j + (x_k - x_j) phi_j / (phi_j - phi_k), with both phases among the fluid
    /// particles within h / 2 of it), the contact-angle line through x_c has the unit normal
    /// n perpendicular to m = sin(theta) n_w - cos(theta) t_w with n . t_w > 0 (t_w along the
    /// wall towards phi > 0), and
    ///     phi_L(x) = (x - x_c) . n.
    /// Where the foot x - phi_L n lies beyond the wall, the distance to the interface extended
    /// through the wall at theta is |phi_L| (smaller than the Euclidean distance to the contact
    /// point), and phi takes phi_L if it has phi's sign and |phi_L| < 4 |phi| + h (a larger
    /// change is not a correction). Returns the number of particles set.
    pub fn extend_at_contact_lines(
        &mut self,
        parts: &mut Particles,
        nb: &Neighbours,
        h: f64,
        band: f64,
    ) -> usize {
        let nw = parts.n_wall;
        let reach2 = 0.25 * h * h;
        self.updates.clear();
        for i in nw..parts.len() {
            let phi_i = parts.phi[i];
            if phi_i.abs() >= band || phi_i == 0.0 {
                continue;
            }
            // The nearest contact point: (distance^2, x_c - x_i, x_j - x_i, wall j, its side,
            // t_w).
            let mut best: Option<(f64, Vec2, Vec2, usize, usize, Vec2)> = None;
            for e in nb.range(i) {
                let j = nb.index[e] as usize;
                if j >= nw || parts.phi[j] <= 0.0 {
                    continue;
                }
                let Some(side) = side_of(parts.wall_normal[j]) else {
                    continue;
                };
                let oj = nb.offset[e];
                let pj = parts.phi[j];
                for e2 in nb.range(j) {
                    let k = nb.index[e2] as usize;
                    let d = nb.offset[e2];
                    if k >= nw
                        || k == j
                        || parts.phi[k] > 0.0
                        || side_of(parts.wall_normal[k]) != Some(side)
                        || d[0] * d[0] + d[1] * d[1] > reach2
                    {
                        continue;
                    }
                    let s = pj / (pj - parts.phi[k]);
                    let xc = [oj[0] + s * d[0], oj[1] + s * d[1]];
                    let d2 = xc[0] * xc[0] + xc[1] * xc[1];
                    if best.is_some_and(|b| d2 >= b.0) {
                        continue;
                    }
                    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    best = Some((d2, xc, oj, j, side, [-d[0] / l, -d[1] / l]));
                }
            }
            let Some((_, xc, oj, j, side, tw)) = best else {
                continue;
            };
            // A contact point is where the phases meet next to the wall.
            let (mut wet, mut dry) = (false, false);
            for e in nb.range(i) {
                let k = nb.index[e] as usize;
                if k < nw {
                    continue;
                }
                let d = [nb.offset[e][0] - xc[0], nb.offset[e][1] - xc[1]];
                if d[0] * d[0] + d[1] * d[1] < reach2 {
                    if parts.phase[k] != 0 {
                        wet = true;
                    } else {
                        dry = true;
                    }
                }
            }
            if !(wet && dry) {
                continue;
            }
            let th = self.theta[side];
            let nwl = parts.wall_normal[j];
            let m = [
                th.sin() * nwl[0] - th.cos() * tw[0],
                th.sin() * nwl[1] - th.cos() * tw[1],
            ];
            let mut n = [-m[1], m[0]];
            if n[0] * tw[0] + n[1] * tw[1] < 0.0 {
                n = [-n[0], -n[1]];
            }
            let pl = -(xc[0] * n[0] + xc[1] * n[1]);
            // Foot relative to x_i, then relative to the wall particle j, along n_w.
            let foot = [-pl * n[0], -pl * n[1]];
            let beyond = (foot[0] - oj[0]) * nwl[0] + (foot[1] - oj[1]) * nwl[1] > 0.0;
            if beyond && pl.signum() == phi_i.signum() && pl.abs() < 4.0 * phi_i.abs() + h {
                self.updates.push((i as u32, pl));
            }
        }
        for &(i, v) in &self.updates {
            parts.phi[i as usize] = v;
        }
        self.updates.len()
    }

    /// Set phi at the wall particles (first-order extrapolation from the fluid, then the angle
    /// condition near the interface) and their velocity condition for this step.
    pub fn apply(&mut self, parts: &mut Particles, nb: &Neighbours, h: f64) -> WallStats {
        let nw = parts.n_wall;
        let mut stats = WallStats::default();
        for i in 0..nw {
            let first = extrapolate_first_order(parts, nb, i, h);
            let mut phi = first.unwrap_or(parts.phi[i]);
            let side = side_of(parts.wall_normal[i]);
            if let (Some(side), true) = (side, phi.abs() < 2.0 * h) {
                stats.candidates += 1;
                // The constrained value must agree with the plain extrapolation in sign and
                // stay within h of it: a spurious root of the one-sided cubic along the wall
                // (a contact point that is not there) would otherwise seed a false interface
                // under the drop.
                if let Some(v) = self.constrained_value(parts, nb, i, h, side) {
                    let agrees = first.is_none_or(|f| {
                        (v - f).abs() < h && (f.abs() < 0.25 * h || v.signum() == f.signum())
                    });
                    if agrees {
                        phi = v;
                        stats.constrained += 1;
                    } else {
                        stats.rejected += 1;
                    }
                }
            }
            parts.phi[i] = phi;
            let base = self.base_bc[i];
            parts.wall_bc[i] = if base == WallBc::NoSlip
                && self.slip_width > 0.0
                && phi.abs() < self.slip_width * h
            {
                stats.slipping += 1;
                WallBc::FreeSlip
            } else {
                base
            };
        }
        stats
    }

    /// phi at wall particle i from the constrained cubic fit, or None without a contact point
    /// within 1.5 h (or an unusable fit).
    fn constrained_value(
        &mut self,
        parts: &Particles,
        nb: &Neighbours,
        i: usize,
        h: f64,
        side: usize,
    ) -> Option<f64> {
        let nw = parts.n_wall;
        let reach = 1.5 * h;
        // Fluid particles within 1.5 h: neighbours and their neighbours.
        self.gather.clear();
        for e in nb.range(i) {
            let j = nb.index[e] as usize;
            if j < nw {
                continue;
            }
            let o = nb.offset[e];
            self.gather.push((j as u32, o));
            for e2 in nb.range(j) {
                let k = nb.index[e2] as usize;
                if k < nw {
                    continue;
                }
                let o2 = [o[0] + nb.offset[e2][0], o[1] + nb.offset[e2][1]];
                if o2[0] * o2[0] + o2[1] * o2[1] <= reach * reach {
                    self.gather.push((k as u32, o2));
                }
            }
        }
        self.gather.sort_by_key(|g| g.0);
        self.gather.dedup_by_key(|g| g.0);
        // Cubic with enough points; a quadratic when the cubic has too few points or finds no
        // contact point (a crowded or sparse cloud next to a moving line).
        let n = self.gather.len();
        let th = self.theta[side];
        let nrm = parts.wall_normal[i];
        let cubic = if n >= 16 {
            self.fit(parts, reach, 10, nrm, th)
        } else {
            None
        };
        cubic.or_else(|| {
            if n >= 8 {
                self.fit(parts, reach, 6, nrm, th)
            } else {
                None
            }
        })
    }

    /// The constrained fit with `k` basis terms over the gathered points: the unconstrained fit,
    /// its zero along the wall (Newton from the wall particle, then from the zero of the fit's
    /// tangent line), and the fit again with m . grad P(x_c) = 0; returns P(0).
    fn fit(&self, parts: &Particles, reach: f64, k: usize, nrm: Vec2, th: f64) -> Option<f64> {
        // Fixed 11 x 11 storage (no allocation per wall particle): basis terms 0..k, identity
        // rows and zero right-hand sides for the unused terms k..10 (they decouple and solve to
        // zero), the contact-point condition in row and column 10.
        const B: usize = 10;
        let mut m = SMatrix::<f64, 11, 11>::zeros();
        let mut r = SVector::<f64, 11>::zeros();
        for a in k..B {
            m[(a, a)] = 1.0;
        }
        for &(j, o) in &self.gather {
            let d = [o[0] / reach, o[1] / reach];
            let w = kernel(d[0] * d[0] + d[1] * d[1]);
            let b = basis3(d, k);
            let f = parts.phi[j as usize];
            for a in 0..k {
                r[a] += w * b[a] * f;
                for c in 0..k {
                    m[(a, c)] += w * b[a] * b[c];
                }
            }
        }
        let mk: SMatrix<f64, B, B> = m.fixed_view::<B, B>(0, 0).into_owned();
        let rk: SVector<f64, B> = r.fixed_rows::<B>(0).into_owned();
        let a0 = mk.cholesky()?.solve(&rk);
        let mut coef = [0.0; 10];
        coef[..k].copy_from_slice(&a0.as_slice()[..k]);
        let tan = [-nrm[1], nrm[0]];
        let c = match self.placement {
            Placement::WallParticle => [0.0, 0.0],
            Placement::ContactPoint => {
                let newton = |s0: f64| -> Option<f64> {
                    let mut s = s0;
                    for _ in 0..12 {
                        let d = [s * tan[0], s * tan[1]];
                        let v = dot(&coef, &basis3(d, k));
                        let (gx, gy) = basis3_grad(d, k);
                        let g = tan[0] * dot(&coef, &gx) + tan[1] * dot(&coef, &gy);
                        if g.abs() < 1e-12 {
                            return None;
                        }
                        let ds = -v / g;
                        s += ds.clamp(-0.5, 0.5);
                        if ds.abs() < 1e-10 {
                            return (s.abs() <= 1.0).then_some(s);
                        }
                    }
                    None
                };
                let (gx0, gy0) = basis3_grad([0.0, 0.0], k);
                let g0 = tan[0] * dot(&coef, &gx0) + tan[1] * dot(&coef, &gy0);
                let s1 = if g0.abs() > 1e-12 { -coef[0] / g0 } else { 0.0 };
                let s = newton(0.0).or_else(|| newton(s1.clamp(-1.0, 1.0)))?;
                [s * tan[0], s * tan[1]]
            }
        };
        let (gx, gy) = basis3_grad(c, k);
        let along = tan[0] * dot(&coef, &gx) + tan[1] * dot(&coef, &gy);
        let tw = if along >= 0.0 {
            tan
        } else {
            [-tan[0], -tan[1]]
        };
        let mv = [
            th.sin() * nrm[0] - th.cos() * tw[0],
            th.sin() * nrm[1] - th.cos() * tw[1],
        ];
        for a in 0..k {
            let g = mv[0] * gx[a] + mv[1] * gy[a];
            m[(a, B)] = g;
            m[(B, a)] = g;
        }
        let sol = m.lu().solve(&r)?;
        let v = sol[0];
        v.is_finite().then_some(v)
    }
}

/// phi at wall particle i by a first-order weighted fit over its fluid neighbours (exact for a
/// flat interface); None with too few neighbours.
pub fn extrapolate_first_order(
    parts: &Particles,
    nb: &Neighbours,
    i: usize,
    h: f64,
) -> Option<f64> {
    let nw = parts.n_wall;
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for e in nb.range(i) {
        let j = nb.index[e] as usize;
        if j < nw {
            continue;
        }
        let d = [nb.offset[e][0] / h, nb.offset[e][1] / h];
        let p = nalgebra::Vector3::new(1.0, d[0], d[1]);
        let w = kernel(d[0] * d[0] + d[1] * d[1]);
        m += w * p * p.transpose();
        r += w * parts.phi[j] * p;
    }
    m.cholesky().map(|ch| ch.solve(&r)[0])
}
