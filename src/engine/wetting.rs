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

use super::domain::{Box2, Vec2};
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
    /// The treatment next to contact lines (`scheme.contact_line`).
    model: LineModel,
    /// Scratch: phi updates of `extend_at_contact_lines`.
    updates: Vec<(u32, f64)>,
    /// The contact points of the step (`LineModel::Force`).
    points: Vec<ContactPoint>,
    /// Scratch: zero crossings around a contact point (`find_contact_points`).
    crossings: Vec<Vec2>,
    /// Contact-line friction zeta (Pa s) of `LineModel::Force` (0: none).
    friction: f64,
    /// The hydrostatic curvature gradient (1/m^2, `with_hydrostatics`).
    grad_kappa: Vec2,
    /// Whether the circle's extension stops at its chord's bisector (`with_hydrostatics`).
    own_side: bool,
    /// Whether the contact fit is the hydrostatic arc (`fit_arc`, `with_hydrostatics`).
    arc: bool,
    /// Scratch of `fit_arc`.
    arc_scratch: ArcScratch,
}

/// The treatment next to a contact line (the scene's `scheme.contact_line`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineModel {
    /// phi carried and re-initialised as everywhere else; the angle enters through the wall phi.
    Fitted,
    /// The level set extended through the wall at theta next to each contact point.
    Extended,
    /// A neutral wall phi and the unbalanced Young force at each contact point (see
    /// `Wetting::line_force`).
    Force,
}

/// A contact point found by `Wetting::find_contact_points`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Position on the wall line (m).
    pub x: Vec2,
    /// Side of the box the wall is on (0 x_min, 1 x_max, 2 y_min, 3 y_max).
    pub side: usize,
    /// Unit tangent of the wall pointing into the phi > 0 phase.
    pub tw: Vec2,
    /// Unit normal of the interface at x, pointing into the phi > 0 phase.
    pub n: Vec2,
    /// The local (dynamic) angle inside the phi > 0 phase (rad).
    pub theta: f64,
    /// The static angle imposed there (rad, phi > 0 side).
    pub theta_eq: f64,
    /// Curvature of the fitted interface at x (1/m, positive when it bends towards phi > 0).
    pub kappa: f64,
    /// The candidate pair's wall particle in the phase that wets (its neighbour lists seed the
    /// gathers).
    wall: u32,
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
        model: LineModel,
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
            model,
            updates: Vec::new(),
            points: Vec::new(),
            crossings: Vec::new(),
            friction: 0.0,
            grad_kappa: [0.0, 0.0],
            own_side: false,
            arc: false,
            arc_scratch: ArcScratch::default(),
        }
    }

    /// The same with the hydrostatic contact fit (`scheme.contact_fit`: `hydrostatic`,
    /// `hydrostatic_arc`, or `auto` under gravity with the capillary length resolved) when
    /// `grad_kappa` is given: the hydrostatic curvature gradient G = (rho_+ - rho_-) g / sigma
    /// (1/m^2; rho_+ the density of the phi > 0 phase, zero without gravity) that the force
    /// scheme's contact-point fit holds the interface to (`fit_contact`; with `arc` the
    /// Young-Laplace arc of `fit_arc` from there), and the osculating circle's extension kept
    /// to the point's side of its chord (`extend_from_points`). None: the quadratic fit and
    /// the whole circle.
    pub fn with_hydrostatics(mut self, grad_kappa: Option<Vec2>, arc: bool) -> Self {
        self.grad_kappa = grad_kappa.unwrap_or([0.0, 0.0]);
        self.own_side = grad_kappa.is_some();
        self.arc = arc && grad_kappa.is_some();
        self
    }

    /// The same with the contact-line friction zeta (Pa s) of the force scheme
    /// (`scheme.contact_line_friction`, see `line_force`).
    pub fn with_friction(mut self, zeta: f64) -> Self {
        self.friction = zeta;
        self
    }

    /// True when wall particle i's tangential velocity takes part in the pressure correction:
    /// always for a free-slip wall of the scene, and for the contact-line slip zone of a no-slip
    /// wall unless the extended or the force scheme keeps it out.
    pub fn slip_corrected(&self, i: usize) -> bool {
        !(self.model != LineModel::Fitted && self.base_bc.get(i) == Some(&WallBc::NoSlip))
    }

    /// Whether the extended level set next to contact lines is on.
    pub fn extended(&self) -> bool {
        self.model == LineModel::Extended
    }

    /// The treatment next to contact lines.
    pub fn model(&self) -> LineModel {
        self.model
    }

    /// The contact points of the step (`LineModel::Force`; empty otherwise).
    pub fn points(&self) -> &[ContactPoint] {
        &self.points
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

    /// The contact points of the step for `LineModel::Force` (METHOD.md 6a; issue #4 note,
    /// session 9). A candidate is a sign change of the wall phi between adjacent wall particles
    /// j, k of one side (x_c0 = x_j + (x_k - x_j) phi_j / (phi_j - phi_k)) with a zero crossing
    /// of the fluid's phi within h of it (a spurious sign change of the extrapolated wall phi
    /// under a drop has none; the phases are no test: at a small angle the liquid wedge next to
    /// the line holds no particle); candidates within h of one already found are the same
    /// point. Pairs are taken from their end j in the phase that wets (phi > 0 when theta <= 90
    /// deg there), so a scene and its mirror with the phases exchanged find the same points.
    /// Around each, the zero crossings of phi between close fluid pairs gathered as the
    /// neighbours of j's neighbours (within 2 h of j: not the whole 2 h disc about x_c0, so the
    /// end chosen decides the set) are fitted by a quadratic b = c0 + c1 a + c2 a^2 in the frame
    /// of their principal direction (kernel weights): the point x_c is where the curve meets the
    /// wall line, and the local angle theta_d inside the phi > 0 phase is that of the curve's
    /// tangent T there (pointing into the box) against t_w, the wall tangent towards phi > 0:
    ///     theta_d = atan2(T . e_n, T . t_w),   e_n = -n_w.
    /// Returns the number of points.
    pub fn find_contact_points(
        &mut self,
        parts: &Particles,
        nb: &Neighbours,
        dom: &Box2,
        h: f64,
        dx: f64,
    ) -> usize {
        let nw = parts.n_wall;
        self.points.clear();
        let pair2 = (1.5 * dx) * (1.5 * dx);
        let reach = 2.0 * h;
        for hub in 0..nw {
            let ph = parts.phi[hub];
            let Some(side) = side_of(parts.wall_normal[hub]) else {
                continue;
            };
            // The search starts from the wall particle of each pair on the side of the phase
            // that wets (theta <= 90 deg inside phi > 0: the phi > 0 end), and so does the
            // gather below: the neighbours of the neighbours of that particle cover the disc of
            // radius 2 h - |x_c0 - x_hub| about x_c0, not all of it, and choosing the end by the
            // phases' labels would make a scene and its mirror with the labels exchanged
            // (phi -> -phi, theta -> pi - theta) gather different particles (issue #4 note,
            // session 35: 11 against 14 crossings at one wall of a 165 deg container).
            let wets_positive = self.theta[side] <= std::f64::consts::FRAC_PI_2;
            if (ph > 0.0) != wets_positive {
                continue;
            }
            for e in nb.range(hub) {
                let b = nb.index[e] as usize;
                let d = nb.offset[e];
                if b >= nw
                    || (parts.phi[b] > 0.0) == (ph > 0.0)
                    || side_of(parts.wall_normal[b]) != Some(side)
                    || d[0] * d[0] + d[1] * d[1] > pair2
                {
                    continue;
                }
                let s = ph / (ph - parts.phi[b]);
                // x_c0 relative to x_hub.
                let c0 = [s * d[0], s * d[1]];
                let xc0 = dom.wrap([parts.x[hub][0] + c0[0], parts.x[hub][1] + c0[1]]);
                let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
                // Along the wall towards phi > 0.
                let tw = if ph > 0.0 {
                    [-d[0] / l, -d[1] / l]
                } else {
                    [d[0] / l, d[1] / l]
                };
                if self.points.iter().any(|p| {
                    let r = dom.offset(p.x, xc0);
                    p.side == side && r[0] * r[0] + r[1] * r[1] < h * h
                }) {
                    continue;
                }
                gather_near(&mut self.gather, nb, nw, hub, c0, reach, false);
                // Zero crossings between close pairs with one end gathered (each pair once: from
                // its phi > 0 end, or from its other end when that one is not gathered; a thin
                // liquid wedge holds few particles), offsets from x_c0.
                self.crossings.clear();
                for &(a, oa) in &self.gather {
                    let fa = parts.phi[a as usize];
                    for e2 in nb.range(a as usize) {
                        let b = nb.index[e2] as usize;
                        let ob = nb.offset[e2];
                        let fb = parts.phi[b];
                        if b < nw || ob[0] * ob[0] + ob[1] * ob[1] > pair2 {
                            continue;
                        }
                        let from_positive = fa > 0.0 && fb <= 0.0;
                        let from_other = fa <= 0.0 && fb > 0.0 && !gathered(&self.gather, b as u32);
                        if !(from_positive || from_other) {
                            continue;
                        }
                        let t = fa / (fa - fb);
                        let z = [oa[0] + t * ob[0], oa[1] + t * ob[1]];
                        if z[0] * z[0] + z[1] * z[1] <= reach * reach {
                            self.crossings.push(z);
                        }
                    }
                }
                // A contact point is where an interface meets the wall: a crossing near it (a
                // spurious sign change of the extrapolated wall phi under a drop has none). The
                // first crossing of a wedge of angle theta lies about y_1 / sin(theta) from its
                // tip, y_1 the height of the first pair of fluid rows it crosses (up to about 1.5
                // dx where the first row has lifted off the wall): within h = 3 dx (the default
                // `smoothing_factor`) only for theta from about 30 to 150 deg. Asking for one
                // within h at every angle dropped the points of a 15 deg drop once its wedge
                // thinned towards the wall's angle, and the line, without its force, stalled 10 deg
                // short at R0/dx 16 (issue #4 note, session 40). The radius follows the wall's
                // angle, which the wedge approaches, not the fitted one: taken from the fit, it
                // also grew where a 30 deg line's angle dipped while spreading, and seed 0 of the
                // 30 deg test then read its contour area 4.8 % large instead of 0.9 %. It depends
                // on the crossings only, so it comes before the fit.
                let sin_eq = self.theta[side].sin().max(1e-3);
                let near = (1.5 * dx / sin_eq).clamp(h, reach);
                if !self
                    .crossings
                    .iter()
                    .any(|z| z[0] * z[0] + z[1] * z[1] <= near * near)
                {
                    continue;
                }
                let nwl = parts.wall_normal[hub];
                let en = [-nwl[0], -nwl[1]];
                let Some(mut fit) = fit_contact(&self.crossings, tw, en, reach, self.grad_kappa)
                else {
                    continue;
                };
                if self.arc && self.grad_kappa != [0.0, 0.0] && self.crossings.len() >= 4 {
                    let (pts, g, sc) = (&self.crossings, self.grad_kappa, &mut self.arc_scratch);
                    fit = fit_arc(pts, tw, en, reach, g, fit, sc).unwrap_or(fit);
                }
                let (t_c, theta, kappa) = fit;
                if t_c.abs() > h {
                    continue;
                }
                let x = dom.wrap([xc0[0] + t_c * tw[0], xc0[1] + t_c * tw[1]]);
                let n = [
                    theta.sin() * tw[0] - theta.cos() * en[0],
                    theta.sin() * tw[1] - theta.cos() * en[1],
                ];
                self.points.push(ContactPoint {
                    x,
                    side,
                    tw,
                    n,
                    theta,
                    theta_eq: self.theta[side],
                    kappa,
                    wall: hub as u32,
                });
            }
        }
        self.points.len()
    }

    /// The level set next to each contact point extended through the wall along the local
    /// interface (`LineModel::Force`), the circle osculating the fitted interface at x_c
    /// (curvature kappa_c, centre c = x_c + n / kappa_c, n the interface normal there):
    ///     phi_C(x) = sgn(kappa_c) (1 / |kappa_c| - |x - c|)
    /// (the line (x - x_c) . n when |kappa_c| h < 1e-3). A fluid particle x within 2 h of x_c
    /// with |phi| or |phi_C| below `band` whose foot on the tangent line, x - ((x - x_c) . n) n,
    /// lies beyond the wall takes phi_C if it has phi's sign and |phi_C| < 4 |phi| + h (as
    /// `extend_at_contact_lines`, with the measured angle and curvature in place of the imposed
    /// angle and a straight line); the wall particles within 2 h take phi_C. The curvature next
    /// to the line is then that of the interface, not of the circles a Euclidean distance to the
    /// point has (or zero, as a straight extension and the first-order wall values gave: a
    /// curvature deficit at the wall that bent the interface there). Where the band test reads
    /// |phi_C| too: ahead of an advancing line the gas next to the wall keeps its old, far
    /// distance (the re-initialisation only makes small corrections), which held the wall phi
    /// negative and pinned the line. With `scheme.contact_fit = "hydrostatic"` only particles on
    /// the contact point's side of the bisector of the circle's chord on the wall line take
    /// phi_C: kappa_c (x - x_c) . t_w <= sin theta_d. Returns the number of particles set.
    pub fn extend_from_points(
        &mut self,
        parts: &mut Particles,
        nb: &Neighbours,
        dom: &Box2,
        h: f64,
        band: f64,
    ) -> usize {
        let nw = parts.n_wall;
        self.updates.clear();
        let reach = 2.0 * h;
        for p in &self.points {
            let en = {
                let w = parts.wall_normal[p.wall as usize];
                [-w[0], -w[1]]
            };
            let j = p.wall as usize;
            let c0 = dom.offset(parts.x[j], p.x);
            gather_near(&mut self.gather, nb, nw, j, c0, reach, true);
            let circle = p.kappa.abs() * h >= 1e-3;
            let value = |o: Vec2| -> f64 {
                if circle {
                    let r = 1.0 / p.kappa;
                    let d = [o[0] - p.n[0] * r, o[1] - p.n[1] * r];
                    p.kappa.signum() * (r.abs() - (d[0] * d[0] + d[1] * d[1]).sqrt())
                } else {
                    o[0] * p.n[0] + o[1] * p.n[1]
                }
            };
            // The circle meets the wall line again at x_c + 2 (sin theta_d / kappa_c) t_w: past
            // the bisector of that chord (through c) it turns back to the wall, and there it is
            // not this line's interface (the other end of a cap has its own point; above a
            // concave meniscus there is none, and phi_C, vanishing there, collapsed the gas phi
            // along the wall once the hydrostatic fit's curvature resolved a capillary length
            // of 4 spacings: issue #4 note, session 47). So with that fit only particles with
            // kappa_c (o . t_w) <= sin theta_d.
            let half_chord = p.theta.sin();
            let own_side = |o: Vec2| -> bool {
                !(self.own_side && circle)
                    || p.kappa * (o[0] * p.tw[0] + o[1] * p.tw[1]) <= half_chord
            };
            for &(a, o) in &self.gather {
                if !own_side(o) {
                    continue;
                }
                let f = parts.phi[a as usize];
                let pc = value(o);
                if a as usize >= nw {
                    let pl = o[0] * p.n[0] + o[1] * p.n[1];
                    let foot = [o[0] - pl * p.n[0], o[1] - pl * p.n[1]];
                    let beyond = foot[0] * en[0] + foot[1] * en[1] < 0.0;
                    if f.abs().min(pc.abs()) >= band || f == 0.0 {
                        continue;
                    }
                    if beyond && pc.signum() == f.signum() && pc.abs() < 4.0 * f.abs() + h {
                        self.updates.push((a, pc));
                    }
                } else if side_of(parts.wall_normal[a as usize]) == Some(p.side) && pc.abs() < band
                {
                    self.updates.push((a, pc));
                }
            }
        }
        // A particle near two points keeps the smaller distance.
        self.updates
            .sort_by(|a, b| a.0.cmp(&b.0).then(a.1.abs().total_cmp(&b.1.abs())));
        self.updates.dedup_by_key(|u| u.0);
        for &(i, v) in &self.updates {
            parts.phi[i as usize] = v;
        }
        self.updates.len()
    }

    /// Add the unbalanced Young force at each contact point to the force density `force`
    /// (`LineModel::Force`): per unit length of the line (N/m in 2D)
    ///     F = sigma (cos theta_e - cos theta_d) (-t_w),
    /// along the wall towards the phi < 0 phase when theta_d > theta_e (the line advances) and
    /// back when theta_d < theta_e; it vanishes at theta_d = theta_e, where a circular cap is an
    /// equilibrium of the CSF force with the neutral wall phi (constant curvature). It is spread
    /// over the fluid particles within h of x_c with weights rho_i W(r / h), so the
    /// acceleration it gives is smooth across the density jump:
    ///     f_i = F rho_i W_i / sum_j rho_j W_j V_j,   sum_i f_i V_i = F.
    /// With a contact-line friction zeta (`with_friction`) the line also feels
    ///     F_f = -zeta U / (1 + dt zeta k),   U = sum_i rho_i W_i v_i . (-t_w) / sum_i rho_i W_i,
    /// k = sum_i rho_i W_i^2 / (sum_i rho_i W_i sum_j rho_j W_j V_j): the backward-Euler form of
    /// dU/dt = -zeta k U, whose explicit form would reverse U once dt zeta k > 1 (a large zeta
    /// or a light phase at the line). It only slows a moving line, whatever dt.
    /// Returns the total |F| over the points (N/m), friction excluded.
    #[allow(clippy::too_many_arguments)]
    pub fn line_force(
        &mut self,
        parts: &Particles,
        nb: &Neighbours,
        dom: &Box2,
        rho: &[f64],
        h: f64,
        volume: f64,
        sigma: f64,
        dt: f64,
        force: &mut [Vec2],
    ) -> f64 {
        let nw = parts.n_wall;
        let mut total = 0.0;
        for p in &self.points {
            let young = sigma * (p.theta_eq.cos() - p.theta.cos());
            let dir = [-p.tw[0], -p.tw[1]];
            let j = p.wall as usize;
            let c0 = dom.offset(parts.x[j], p.x);
            gather_near(&mut self.gather, nb, nw, j, c0, h, false);
            let w_of =
                |a: u32, o: Vec2| rho[a as usize] * kernel((o[0] * o[0] + o[1] * o[1]) / (h * h));
            let s1: f64 = self.gather.iter().map(|&(a, o)| w_of(a, o)).sum();
            let sum = s1 * volume;
            if sum <= 0.0 {
                continue;
            }
            let mut fmag = young;
            if self.friction > 0.0 {
                let (mut s2, mut su) = (0.0, 0.0);
                for &(a, o) in &self.gather {
                    let w = w_of(a, o);
                    let v = parts.v[a as usize];
                    s2 += w * kernel((o[0] * o[0] + o[1] * o[1]) / (h * h));
                    su += w * (v[0] * dir[0] + v[1] * dir[1]);
                }
                let u = su / s1;
                let k = s2 / (s1 * sum);
                fmag -= self.friction * u / (1.0 + dt * self.friction * k);
            }
            for &(a, o) in &self.gather {
                let w = rho[a as usize] * kernel((o[0] * o[0] + o[1] * o[1]) / (h * h)) / sum;
                let f = &mut force[a as usize];
                f[0] += fmag * w * dir[0];
                f[1] += fmag * w * dir[1];
            }
            total += young.abs();
        }
        total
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
            // The force scheme's wall phi is the neutral extrapolation: no angle condition.
            let wanted = self.model != LineModel::Force && phi.abs() < 2.0 * h;
            if let (Some(side), true) = (side, wanted) {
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

/// The particles within `reach` of the point x_j + `c0` (wall particle j's neighbours and
/// theirs: the lists have radius h, so this covers `reach` <= 2 h - |c0|), as (index, offset
/// from the point), sorted by index without repeats; wall particles only when `walls`.
/// Allocation-free: `out` is the caller's reused scratch.
#[allow(clippy::too_many_arguments)]
fn gather_near(
    out: &mut Vec<(u32, Vec2)>,
    nb: &Neighbours,
    nw: usize,
    j: usize,
    c0: Vec2,
    reach: f64,
    walls: bool,
) {
    out.clear();
    let r2 = reach * reach;
    for e1 in nb.range(j) {
        let a = nb.index[e1] as usize;
        let oa = [nb.offset[e1][0] - c0[0], nb.offset[e1][1] - c0[1]];
        if (walls || a >= nw) && oa[0] * oa[0] + oa[1] * oa[1] <= r2 {
            out.push((a as u32, oa));
        }
        // Second hops from fluid particles (and from the walls too when they are gathered).
        if a < nw && a != j && !walls {
            continue;
        }
        for e2 in nb.range(a) {
            let b = nb.index[e2] as usize;
            let ob = [oa[0] + nb.offset[e2][0], oa[1] + nb.offset[e2][1]];
            if (walls || b >= nw) && ob[0] * ob[0] + ob[1] * ob[1] <= r2 {
                out.push((b as u32, ob));
            }
        }
    }
    out.sort_by_key(|g| g.0);
    out.dedup_by_key(|g| g.0);
}

/// Whether particle `b` is in a gather (sorted by index).
fn gathered(gather: &[(u32, Vec2)], b: u32) -> bool {
    gather.binary_search_by_key(&b, |g| g.0).is_ok()
}

/// The contact point and local angle from zero crossings `pts` (offsets from a first guess on
/// the wall line): a curve b(a) = c0 + c1 a + c2 a^2 + c3 a^3 fitted with kernel weights
/// (radius `reach`) in the frame (u, u_perp) of the points' principal direction, met with the
/// wall line (e_n . p = 0, e_n into the box) by Newton's method. Returns (t_c, theta_d, kappa):
/// the point's coordinate along `tw`, the angle of the curve's tangent there against `tw` (rad,
/// in (0, pi)) and its signed curvature (1/m); with 3 points a line (c2 = c3 = 0: a thin wedge
/// next to the wall holds few crossings within `reach`), None with fewer or a degenerate fit.
///
/// c3 is not fitted but set from `grad_kappa` G = (rho_+ - rho_-) g / sigma: in a resting
/// interface the Young-Laplace jump balances the hydrostatic pressures,
///     sigma kappa(x) = const + (rho_+ - rho_-) g . x,
/// so the curvature changes along the curve as d kappa / ds = G . t, and in the principal frame
/// (slope b' small) b''' = s_n G . u, s_n = sgn(u_perp . n) = -sgn(t_w x e_n) (n the normal
/// into phi > 0). Without it a quadratic over a window of 2 h averages a curvature that decays
/// over the capillary length l_c: at l_c = 4 spacings it read a 30 deg meniscus on a vertical
/// wall at 35.0 deg and its curvature 44 % low, and the line force drove the line past
/// equilibrium (issue #4 note, session 47). Without gravity c3 = 0: the quadratic.
fn fit_contact(
    pts: &[Vec2],
    tw: Vec2,
    en: Vec2,
    reach: f64,
    grad_kappa: Vec2,
) -> Option<(f64, f64, f64)> {
    if pts.len() < 3 {
        return None;
    }
    // Kernel weights, recomputed per pass (no allocation per contact point and step).
    let weight = |p: &Vec2| kernel((p[0] * p[0] + p[1] * p[1]) / (reach * reach)).max(1e-3);
    let ws: f64 = pts.iter().map(weight).sum();
    let mean = pts
        .iter()
        .map(|p| (p, weight(p)))
        .fold([0.0; 2], |m, (p, wi)| {
            [m[0] + wi * p[0] / ws, m[1] + wi * p[1] / ws]
        });
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let wi = weight(p);
        let d = [p[0] - mean[0], p[1] - mean[1]];
        sxx += wi * d[0] * d[0];
        sxy += wi * d[0] * d[1];
        syy += wi * d[1] * d[1];
    }
    // Principal direction of the 2 x 2 covariance.
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut u = [ang.cos(), ang.sin()];
    if u[0] * en[0] + u[1] * en[1] < 0.0 {
        u = [-u[0], -u[1]];
    }
    let up = [-u[1], u[0]];
    let scale = reach;
    // b''' = 6 c3 / scale^2 in the scaled coordinates; none for a straight line.
    let c3 = if pts.len() < 4 {
        0.0
    } else {
        let s_n = -(tw[0] * en[1] - tw[1] * en[0]).signum();
        s_n * (grad_kappa[0] * u[0] + grad_kappa[1] * u[1]) * scale * scale / 6.0
    };
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for p in pts {
        let wi = weight(p);
        let a = (p[0] * u[0] + p[1] * u[1]) / scale;
        let b = (p[0] * up[0] + p[1] * up[1]) / scale - c3 * a * a * a;
        let v = nalgebra::Vector3::new(1.0, a, a * a);
        m += wi * v * v.transpose();
        r += wi * b * v;
    }
    let c = if pts.len() < 4 {
        let m2 = m.fixed_view::<2, 2>(0, 0).into_owned();
        let r2 = r.fixed_rows::<2>(0).into_owned();
        let c2 = m2.cholesky()?.solve(&r2);
        nalgebra::Vector4::new(c2[0], c2[1], 0.0, 0.0)
    } else {
        let c2 = m.cholesky()?.solve(&r);
        nalgebra::Vector4::new(c2[0], c2[1], c2[2], c3)
    };
    let (un, upn) = (u[0] * en[0] + u[1] * en[1], up[0] * en[0] + up[1] * en[1]);
    // eta(a) = a u_n + b(a) up_n = 0.
    let mut a = 0.0;
    for _ in 0..20 {
        let b = c[0] + c[1] * a + c[2] * a * a + c[3] * a * a * a;
        let g = un + (c[1] + 2.0 * c[2] * a + 3.0 * c[3] * a * a) * upn;
        if g.abs() < 1e-9 {
            return None;
        }
        let da = -(a * un + b * upn) / g;
        a += da.clamp(-0.5, 0.5);
        if da.abs() < 1e-12 {
            break;
        }
    }
    if !a.is_finite() || a.abs() > 2.0 {
        return None;
    }
    let b = c[0] + c[1] * a + c[2] * a * a + c[3] * a * a * a;
    let s = c[1] + 2.0 * c[2] * a + 3.0 * c[3] * a * a;
    let mut tg = [u[0] + s * up[0], u[1] + s * up[1]];
    if tg[0] * en[0] + tg[1] * en[1] < 0.0 {
        tg = [-tg[0], -tg[1]];
    }
    let theta = (tg[0] * en[0] + tg[1] * en[1]).atan2(tg[0] * tw[0] + tg[1] * tw[1]);
    let pc = [
        (a * u[0] + b * up[0]) * scale,
        (a * u[1] + b * up[1]) * scale,
    ];
    let t_c = pc[0] * tw[0] + pc[1] * tw[1];
    // Signed curvature (positive when the curve bends towards phi > 0, as kappa = 1 / R of a
    // drop): kappa = b'' (u_perp . n) / (1 + b'^2), n the unit normal into phi > 0.
    let n = [
        theta.sin() * tw[0] - theta.cos() * en[0],
        theta.sin() * tw[1] - theta.cos() * en[1],
    ];
    let b2 = (2.0 * c[2] + 6.0 * c[3] * a) / scale;
    let kappa = b2 * (up[0] * n[0] + up[1] * n[1]) / (1.0 + s * s);
    (theta.is_finite() && t_c.is_finite() && kappa.is_finite()).then_some((t_c, theta, kappa))
}

/// Segments of the arc [`fit_arc`] integrates (RK4), over 3 `reach` from the contact point.
const ARC_SEGMENTS: usize = 48;

/// Scratch of [`fit_arc`], reused across contact points and steps.
#[derive(Debug, Clone, Default)]
pub struct ArcScratch {
    /// Crossings in the wall frame (along t_w, along e_n).
    pf: Vec<Vec2>,
    /// Square roots of their kernel weights.
    sw: Vec<f64>,
    /// Residuals at the iterate and at a trial.
    r0: Vec<f64>,
    r1: Vec<f64>,
    /// Jacobian rows.
    jac: Vec<[f64; 3]>,
}

/// The contact point, angle and curvature of the resting interface through zero crossings
/// `pts` (offsets from a point on the wall line, as in [`fit_contact`], whose answer `start`
/// starts the iteration): the arc from the contact point x_c = t_c t_w at the angle theta
/// against t_w, whose curvature follows the hydrostatic balance along it,
///     x'(s) = t(psi),  psi'(s) = -kappa(s),  kappa = kappa_c + G . (x - x_c),
/// (psi the tangent's angle in the frame (t_w, e_n), kappa > 0 bending towards phi > 0, G the
/// hydrostatic curvature gradient), with (t_c, theta, kappa_c) fitted by damped Gauss-Newton to
/// the kernel-weighted distances of the crossings from it. It is the Young-Laplace interface
/// itself, whatever its slope: where the capillary length is a few spacings the interface
/// turns by tens of degrees within the 2 h of the crossings, past the small-slope cubic of
/// `fit_contact` (on the exact Bond 10 drop at 90 deg and R0/dx 16 that reads -3.7 deg, this
/// -0.2; issue #4 note, session 48). None where the iteration leaves (0, pi).
fn fit_arc(
    pts: &[Vec2],
    tw: Vec2,
    en: Vec2,
    reach: f64,
    grad_kappa: Vec2,
    start: (f64, f64, f64),
    sc: &mut ArcScratch,
) -> Option<(f64, f64, f64)> {
    let gf = [
        grad_kappa[0] * tw[0] + grad_kappa[1] * tw[1],
        grad_kappa[0] * en[0] + grad_kappa[1] * en[1],
    ];
    sc.pf.clear();
    sc.sw.clear();
    for p in pts {
        sc.pf
            .push([p[0] * tw[0] + p[1] * tw[1], p[0] * en[0] + p[1] * en[1]]);
        sc.sw.push(
            kernel((p[0] * p[0] + p[1] * p[1]) / (reach * reach))
                .max(1e-3)
                .sqrt(),
        );
    }
    let ds = 3.0 * reach / ARC_SEGMENTS as f64;
    // Scaled unknowns (t_c / reach, theta, kappa_c reach); residuals over reach.
    let residuals = |q: [f64; 3], pf: &[Vec2], sw: &[f64], out: &mut Vec<f64>| -> bool {
        let (tc, kc) = (q[0] * reach, q[2] / reach);
        let rate = |x: Vec2, psi: f64| -> (Vec2, f64) {
            let k = kc + gf[0] * (x[0] - tc) + gf[1] * x[1];
            ([psi.cos(), psi.sin()], -k)
        };
        let mut arc = [[0.0f64; 2]; ARC_SEGMENTS + 1];
        let (mut x, mut psi) = ([tc, 0.0], q[1]);
        arc[0] = x;
        for node in arc.iter_mut().skip(1) {
            let (d1, p1) = rate(x, psi);
            let (d2, p2) = rate(
                [x[0] + 0.5 * ds * d1[0], x[1] + 0.5 * ds * d1[1]],
                psi + 0.5 * ds * p1,
            );
            let (d3, p3) = rate(
                [x[0] + 0.5 * ds * d2[0], x[1] + 0.5 * ds * d2[1]],
                psi + 0.5 * ds * p2,
            );
            let (d4, p4) = rate([x[0] + ds * d3[0], x[1] + ds * d3[1]], psi + ds * p3);
            x = [
                x[0] + ds / 6.0 * (d1[0] + 2.0 * d2[0] + 2.0 * d3[0] + d4[0]),
                x[1] + ds / 6.0 * (d1[1] + 2.0 * d2[1] + 2.0 * d3[1] + d4[1]),
            ];
            psi += ds / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4);
            *node = x;
        }
        out.clear();
        for (p, w) in pf.iter().zip(sw) {
            // Signed distance to the nearest segment (positive to the tangent's left).
            let mut best = (f64::INFINITY, 0.0);
            for seg in arc.windows(2) {
                let (a, b) = (seg[0], seg[1]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let l2 = (d[0] * d[0] + d[1] * d[1]).max(1e-300);
                let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
                let e = [p[0] - a[0] - t * d[0], p[1] - a[1] - t * d[1]];
                let dist = (e[0] * e[0] + e[1] * e[1]).sqrt();
                if dist < best.0 {
                    best = (dist, (d[0] * e[1] - d[1] * e[0]).signum() * dist);
                }
            }
            out.push(w * best.1 / reach);
        }
        out.iter().all(|v| v.is_finite())
    };
    let ArcScratch {
        pf,
        sw,
        r0,
        r1,
        jac,
    } = sc;
    let mut q = [start.0 / reach, start.1, start.2 * reach];
    if !residuals(q, pf, sw, r0) {
        return None;
    }
    let mut cost: f64 = r0.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    const STEP: f64 = 1e-6;
    'outer: for _ in 0..30 {
        jac.clear();
        jac.resize(r0.len(), [0.0; 3]);
        for k in 0..3 {
            let mut qk = q;
            qk[k] += STEP;
            if !residuals(qk, pf, sw, r1) {
                return None;
            }
            for (row, (a, b)) in jac.iter_mut().zip(r1.iter().zip(r0.iter())) {
                row[k] = (a - b) / STEP;
            }
        }
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut grad = nalgebra::Vector3::<f64>::zeros();
        for (row, r) in jac.iter().zip(r0.iter()) {
            let j = nalgebra::Vector3::new(row[0], row[1], row[2]);
            m += j * j.transpose();
            grad += j * *r;
        }
        // Levenberg-Marquardt damping: a trial that does not lower the cost is refused.
        for _ in 0..8 {
            let damped = m + nalgebra::Matrix3::from_diagonal(&(m.diagonal() * lambda));
            let Some(ch) = damped.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = ch.solve(&(-grad));
            let trial = [q[0] + step[0], q[1] + step[1], q[2] + step[2]];
            if residuals(trial, pf, sw, r1) {
                let c: f64 = r1.iter().map(|v| v * v).sum();
                if c < cost {
                    let converged = cost - c <= 1e-14 * cost || step.norm() < 1e-10;
                    q = trial;
                    std::mem::swap(r0, r1);
                    cost = c;
                    lambda = (0.3 * lambda).max(1e-9);
                    if converged {
                        break 'outer;
                    }
                    continue 'outer;
                }
            }
            lambda *= 10.0;
        }
        break;
    }
    let (tc, theta, kc) = (q[0] * reach, q[1], q[2] / reach);
    (theta > 0.0 && theta < std::f64::consts::PI && tc.is_finite() && kc.is_finite())
        .then_some((tc, theta, kc))
}

#[cfg(test)]
mod tests {
    use super::fit_contact;

    /// Zero crossings on a circle of radius R meeting the wall y = 0 at x = 0 at theta (liquid
    /// towards +x): the fit recovers the angle, the contact point and the curvature 1 / R.
    #[test]
    fn contact_fit_recovers_a_circular_cap() {
        let r = 1.0;
        let reach = 0.6;
        let guess = [0.05, 0.0];
        for deg in [20.0_f64, 45.0, 60.0, 90.0, 120.0, 150.0, 165.0] {
            let th = deg.to_radians();
            // Centre x_c + R n, n = (sin theta, -cos theta) the normal into the liquid.
            let c = [r * th.sin(), -r * th.cos()];
            let pts: Vec<[f64; 2]> = (0..400)
                .map(|k| 2.0 * std::f64::consts::PI * k as f64 / 400.0)
                .map(|a| [c[0] + r * a.cos(), c[1] + r * a.sin()])
                .filter(|p| p[1] > 0.02 && p[0].hypot(p[1]) < reach)
                .step_by(2)
                .map(|p| [p[0] - guess[0], p[1] - guess[1]])
                .collect();
            let (t_c, theta, kappa) =
                fit_contact(&pts, [1.0, 0.0], [0.0, 1.0], reach, [0.0, 0.0]).expect("a fit");
            // Measured: |theta error| <= 0.18 deg, |x_c error| <= 2.5e-4 R, kappa 4-6.5 % low
            // (a quadratic over an arc of 0.6 R) for 20..150 deg; at 165 deg (the interface
            // folds back over the wall within the reach) +2.25 deg, x_c 0.012 R, kappa +5.6 %.
            let (tt, tx, tk) = if deg > 160.0 {
                (2.5, 0.015, 0.07)
            } else {
                (0.2, 3e-4, 0.07)
            };
            let e = (theta.to_degrees() - deg, t_c + guess[0], kappa * r - 1.0);
            assert!(
                e.0.abs() < tt && e.1.abs() < tx * r && e.2.abs() < tk,
                "{deg}: {e:?}"
            );
        }
    }

    /// Zero crossings, half a spacing apart along the curve, on the exact meniscus at a
    /// vertical wall x = 0 under gravity (CASES.md: with y the height above the far level,
    ///     x(y) = l_c [acosh(2 l_c / y) - sqrt(4 - y^2 / l_c^2)] - (the same at y_0),
    /// y_0 = l_c sqrt(2 (1 - sin theta)) the rise, mirrored to a depression above 90 deg), the
    /// liquid below, within `reach` of a guess 0.2 spacings off the contact point (spacing 1);
    /// with the exact curvature at the wall, -y_0 / l_c^2.
    fn meniscus_crossings(deg: f64, lc: f64, reach: f64) -> (Vec<[f64; 2]>, f64) {
        let wetting = deg < 90.0;
        let th = if wetting { deg } else { 180.0 - deg }.to_radians();
        let y0 = lc * (2.0 * (1.0 - th.sin())).sqrt();
        let f = |y: f64| lc * ((2.0 * lc / y).acosh() - (4.0 - (y / lc).powi(2)).sqrt());
        let sign = if wetting { 1.0 } else { -1.0 };
        let n = 4000;
        let curve: Vec<[f64; 2]> = (0..n)
            .map(|k| y0 + (1e-4 * lc - y0) * k as f64 / (n - 1) as f64)
            .map(|y| [f(y) - f(y0), sign * y])
            .collect();
        let guess = [0.0, sign * (y0 + 0.2)];
        let (mut pts, mut s, mut next) = (Vec::new(), 0.0, 0.3);
        for w in curve.windows(2) {
            let ds = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            while next <= s + ds {
                let t = (next - s) / ds;
                let p = [
                    w[0][0] + t * (w[1][0] - w[0][0]) - guess[0],
                    w[0][1] + t * (w[1][1] - w[0][1]) - guess[1],
                ];
                if p[0].hypot(p[1]) <= reach {
                    pts.push(p);
                }
                next += 0.5;
            }
            s += ds;
        }
        (pts, -sign * y0 / (lc * lc))
    }

    /// On [`meniscus_crossings`] at l_c = 4 spacings, reach 2 h = 6 spacings: the fit holding
    /// the hydrostatic curvature gradient G = -g / (g l_c^2) reads the angle within 1.9 deg at
    /// 15 and 1.1 deg at 30 .. 150 (the quadratic alone: 30 at 35.0), and the curvature at the
    /// wall within 25 %.
    #[test]
    fn contact_fit_of_a_meniscus_under_gravity_holds_the_hydrostatic_curvature_gradient() {
        let lc = 4.0_f64;
        let reach = 6.0;
        let (tw, en) = ([0.0, -1.0], [1.0, 0.0]);
        let g = [0.0, -1.0 / (lc * lc)];
        // (angle, measured error of the angle with G, without G, curvature ratio with G)
        for (deg, with_g, without_g, kappa) in [
            (15.0_f64, 1.87, 6.62, 0.751),
            (30.0, 1.01, 5.02, 0.809),
            (60.0, 0.18, 2.44, 0.907),
            (120.0, -0.18, -2.44, 0.907),
            (150.0, -1.01, -5.02, 0.809),
        ] {
            let (pts, exact_kappa) = meniscus_crossings(deg, lc, reach);
            let (_, theta, k) = fit_contact(&pts, tw, en, reach, g).expect("a fit");
            let (_, theta0, _) = fit_contact(&pts, tw, en, reach, [0.0, 0.0]).expect("a fit");
            let e = (
                theta.to_degrees() - deg,
                theta0.to_degrees() - deg,
                k / exact_kappa,
            );
            assert!(
                (e.0 - with_g).abs() < 0.05
                    && (e.1 - without_g).abs() < 0.05
                    && (e.2 - kappa).abs() < 0.005,
                "{deg}: {e:?}"
            );
        }
    }

    /// The hydrostatic arc (`fit_arc`) from the cubic fit's answer on the same exact menisci:
    /// measured angle errors +0.19 / +0.07 / +0.015 deg at 15 / 30 / 60 (mirrored at 120, 150)
    /// and the curvature within 0.2 % (the cubic: +1.87 / +1.01 / +0.18 deg, 0.75 .. 0.91).
    #[test]
    fn the_hydrostatic_arc_reads_the_exact_meniscus() {
        let lc = 4.0_f64;
        let reach = 6.0;
        let (tw, en) = ([0.0, -1.0], [1.0, 0.0]);
        let g = [0.0, -1.0 / (lc * lc)];
        let mut sc = super::ArcScratch::default();
        for (deg, tol) in [
            (15.0_f64, 0.2),
            (30.0, 0.08),
            (60.0, 0.02),
            (120.0, 0.02),
            (150.0, 0.08),
        ] {
            let (pts, exact_kappa) = meniscus_crossings(deg, lc, reach);
            let start = fit_contact(&pts, tw, en, reach, g).expect("a fit");
            let (_, theta, k) =
                super::fit_arc(&pts, tw, en, reach, g, start, &mut sc).expect("an arc");
            let e = (theta.to_degrees() - deg, k / exact_kappa - 1.0);
            assert!(e.0.abs() < tol && e.1.abs() < 0.003, "{deg}: {e:?}");
        }
    }
}
