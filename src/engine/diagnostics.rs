//! Diagnostics computed at output times: the general ones of every run and, for a validation
//! case, the measured quantity next to its exact answer (`cases`).

use serde::ser::{Serialize, SerializeMap, Serializer};

use crate::cases;
use crate::scene::Case;

use super::domain::Vec2;
use super::drop_shape;
use super::simulation::Simulation;

/// One diagnostics record: named numbers in a fixed order (the CSV columns).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// (name, value) pairs.
    pub values: Vec<(&'static str, f64)>,
}

impl Record {
    /// Append a value.
    pub fn push(&mut self, name: &'static str, v: f64) {
        self.values.push((name, v));
    }

    /// Look a value up.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }
}

impl Serialize for Record {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.values.len()))?;
        for (k, v) in &self.values {
            // JSON has no NaN: a value that cannot be computed is written as null.
            if v.is_finite() {
                m.serialize_entry(k, v)?;
            } else {
                m.serialize_entry(k, &Option::<f64>::None)?;
            }
        }
        m.end()
    }
}

/// Exact answers and relative errors of a validation case at one time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaseValues {
    /// Measured quantities (go into `final`).
    pub measured: Record,
    /// Exact values.
    pub analytic: Record,
    /// Relative errors.
    pub errors: Record,
}

/// Compute the record of the current state.
pub fn record(sim: &mut Simulation) -> (Record, CaseValues) {
    let mut r = Record::default();
    let nw = sim.parts.n_wall;
    let nf = sim.parts.n_fluid();
    let vol = sim.particle_area();
    let (mut vmax, mut ke) = (0.0f64, 0.0);
    let scene = sim.scene().clone();
    let rho_of = |ph: u8| scene.phases[ph as usize].density;
    for i in nw..sim.parts.len() {
        let v = sim.parts.v[i];
        let s2 = v[0] * v[0] + v[1] * v[1];
        vmax = vmax.max(s2.sqrt());
        ke += 0.5 * rho_of(sim.parts.phase[i]) * s2 * vol;
    }
    let last = sim.last;
    let dx = sim.dx;
    let (nb, _) = sim.neighbours();
    let mut nn_min = f64::INFINITY;
    for i in nw..nb.len() {
        for e in nb.range(i).skip(1) {
            let d = nb.offset[e];
            nn_min = nn_min.min((d[0] * d[0] + d[1] * d[1]).sqrt());
        }
    }
    r.push("time", sim.time);
    r.push("step", sim.step as f64);
    r.push("dt", last.dt);
    r.push("dt_limit", last.limiter.code());
    r.push("particles", nf as f64);
    r.push("max_speed", vmax);
    r.push("kinetic_energy", ke);
    r.push("divergence_rms", last.divergence_rms);
    r.push("divergence_max_dt", last.divergence_max_dt);
    r.push("pressure_iterations", last.pressure.iterations as f64);
    r.push("pressure_residual", last.pressure.residual);
    r.push(
        "viscous_iterations",
        (last.viscous[0].iterations + last.viscous[1].iterations) as f64,
    );
    r.push("nn_min", nn_min / dx);
    r.push("fit_fallbacks", last.fallbacks as f64);
    if sim.two_part_pressure() {
        // Velocity parts solved again by the projection guard, so far in the run.
        r.push("projection_retries", sim.totals.projection_retries as f64);
    }
    if sim.has_wetting() {
        // Wall particles near the contact line: wanted, given, and refused the angle condition.
        r.push("wall_candidates", last.walls.candidates as f64);
        r.push("wall_constrained", last.walls.constrained as f64);
        r.push("wall_rejected", last.walls.rejected as f64);
        r.push("wall_slipping", last.walls.slipping as f64);
    }
    r.push("filled", sim.totals.filled as f64);
    r.push("merged", sim.totals.merged as f64);
    if sim.is_multiphase() {
        interface_diagnostics(sim, &mut r);
    }
    let cv = match &scene.case {
        Some(Case::Hydrostatic) => cases::hydrostatic(sim),
        Some(Case::Poiseuille) => cases::poiseuille(sim),
        Some(Case::TaylorGreen) => cases::taylor_green(sim),
        Some(Case::StaticDrop) => cases::static_drop(sim, &r),
        Some(Case::SquareDrop) => cases::square_drop(sim, &r),
        Some(Case::OscillatingDrop) => cases::oscillating_drop(sim, &r),
        Some(Case::RayleighTaylor) => cases::rayleigh_taylor(sim),
        Some(Case::SessileDrop) => cases::sessile_drop(sim, &r),
        Some(Case::Container) => cases::container(sim, &r),
        None => CaseValues::default(),
    };
    for (k, v) in &cv.measured.values {
        r.push(k, *v);
    }
    (r, cv)
}

/// The exact profile under gravity fitted to an interface (`engine::drop_shape`): the
/// contact angles (deg, inside the liquid) of the left and right half, and for a sessile drop
/// its base width and height (m), for a meniscus between two walls its depth (m, contact
/// height minus mid-gap height, that of the fitted profiles); NaN where not defined.
#[derive(Clone, Copy, Debug)]
pub struct ProfileFit {
    /// Left and right contact angle (deg).
    pub angles: [f64; 2],
    /// Sessile drop: distance between the fitted contact points (m).
    pub base_width: f64,
    /// Sessile drop: the fitted apex height above the wall (m), the halves' mean.
    pub height: f64,
    /// Meniscus between two walls: the depth of the fitted profiles, their mean (m).
    pub depth: f64,
}

/// +1 when the liquid (the phases other than `phases[0]`) lies on the low side of the
/// background along `axis` (their mean coordinates compared), -1 when on the high side.
pub fn liquid_below(sim: &Simulation, axis: usize) -> f64 {
    let (mut sum, mut n) = ([0.0; 2], [0.0; 2]);
    for i in sim.parts.n_wall..sim.parts.len() {
        let k = usize::from(sim.parts.phase[i] != 0);
        sum[k] += sim.parts.x[i][axis];
        n[k] += 1.0;
    }
    if n[0] > 0.0 && n[1] > 0.0 && sum[1] / n[1] > sum[0] / n[0] {
        -1.0
    } else {
        1.0
    }
}

/// A meniscus between the walls x_min and x_max under gravity along -y, the liquid below:
/// the exact profile of the gap (`drop_shape::fit_gravity_profile`) fitted to the interface
/// points `pts` of each half. None in any other setting or with too few points.
fn gap_profile_fit(sim: &Simulation, pts: &[[f64; 2]]) -> Option<ProfileFit> {
    let lc = drop_shape::capillary_length_sq(sim.scene())?.sqrt();
    if liquid_below(sim, 1) < 0.0 {
        return None;
    }
    let d = sim.domain;
    let (w, xc) = (d.max[0] - d.min[0], 0.5 * (d.min[0] + d.max[0]));
    let (left, right): (Vec<[f64; 2]>, Vec<[f64; 2]>) = pts
        .iter()
        .filter(|p| p[0] > d.min[0] && p[0] < d.max[0])
        .partition(|p| p[0] < xc);
    let angles = [
        drop_shape::fit_gravity_profile(lc, w, xc, &left)?,
        drop_shape::fit_gravity_profile(lc, w, xc, &right)?,
    ];
    let depth = 0.5
        * angles
            .iter()
            .map(|t| drop_shape::gravity_depth(lc, w, t.to_radians(), 4000, 100))
            .sum::<f64>();
    Some(ProfileFit {
        angles,
        base_width: f64::NAN,
        height: f64::NAN,
        depth,
    })
}

/// A drop on the wall `side` under gravity towards it, heavier than the background: the
/// Young-Laplace profile (`drop_shape::fit_young_laplace`) fitted to the interface points
/// `pts`, started from the wall contact `c` (its contact points and height) and the apex
/// radius of the exact drop of the liquid's area at the wall's angle. None in any other
/// setting or where no profile fits.
fn sessile_profile_fit(
    sim: &Simulation,
    pts: &[[f64; 2]],
    side: usize,
    c: &WallContact,
) -> Option<ProfileFit> {
    let scene = sim.scene();
    let g = scene.gravity_vector()?;
    let inward = [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]][side];
    let gn = g[0] * inward[0] + g[1] * inward[1];
    let drho = scene.phases.get(1)?.density - scene.phases[0].density;
    let sigma = scene.sigma()?;
    if gn <= 0.0 || drho <= 0.0 || scene.background_wets() {
        return None;
    }
    let lc2 = sigma / (drho * gn);
    let d = sim.domain;
    let ts: Vec<[f64; 2]> = pts
        .iter()
        .map(|&p| {
            let t = if side < 2 { p[1] } else { p[0] };
            [t, d.distance_to_side(side, p)]
        })
        .filter(|q| q[1] > 0.0)
        .collect();
    let [cl, cr] = if c.contact_local.iter().all(|t| t.is_finite()) {
        c.contact_local
    } else {
        [c.contact_left, c.contact_right]
    };
    let area = (sim.parts.n_wall..sim.parts.len())
        .filter(|&i| sim.parts.phase[i] != 0)
        .count() as f64
        * sim.particle_area();
    let theta = scene.contact_angle_deg(side).to_radians();
    if !(cl.is_finite() && cr.is_finite() && c.height > 0.0 && area > 0.0) {
        return None;
    }
    let [b, _, _] = drop_shape::young_laplace_shape(area, lc2, theta, area.sqrt())?;
    let [fl, fr] = drop_shape::fit_young_laplace(lc2, [0.5 * (cl + cr), b, c.height], &ts)?;
    Some(ProfileFit {
        angles: [fl[0], fr[0]],
        base_width: fr[1] - fl[1],
        height: 0.5 * (fl[2] + fr[2]),
        depth: f64::NAN,
    })
}

/// Points where phi changes sign along close neighbour pairs (linear interpolation).
pub fn zero_crossings(sim: &mut Simulation) -> Vec<[f64; 2]> {
    let h = sim.h;
    let nw = sim.parts.n_wall;
    let phi = sim.parts.phi.clone();
    let x = sim.parts.x.clone();
    let dom = sim.domain;
    let (nb, _) = sim.neighbours();
    let mut pts = Vec::new();
    for i in nw..nb.len() {
        if phi[i] < 0.0 {
            continue;
        }
        for e in nb.range(i).skip(1) {
            let j = nb.index[e] as usize;
            if j < nw || phi[j] >= 0.0 {
                continue;
            }
            let d = nb.offset[e];
            if d[0] * d[0] + d[1] * d[1] > 0.25 * h * h {
                continue;
            }
            let t = phi[i] / (phi[i] - phi[j]);
            pts.push(dom.wrap([x[i][0] + t * d[0], x[i][1] + t * d[1]]));
        }
    }
    pts
}

/// Area inside a closed star-shaped contour given by unordered points (sorted by angle about
/// their centroid, shoelace formula), with the centroid.
pub fn contour_area(pts: &[[f64; 2]]) -> (f64, [f64; 2]) {
    if pts.len() < 3 {
        return (0.0, [f64::NAN, f64::NAN]);
    }
    let c = mean_point(pts);
    let mut sorted: Vec<(f64, [f64; 2])> = pts
        .iter()
        .map(|p| ((p[1] - c[1]).atan2(p[0] - c[0]), *p))
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut a = 0.0;
    for k in 0..sorted.len() {
        let p = sorted[k].1;
        let q = sorted[(k + 1) % sorted.len()].1;
        a += p[0] * q[1] - q[0] * p[1];
    }
    (0.5 * a.abs(), c)
}

/// The mean of a non-empty point set.
fn mean_point(pts: &[[f64; 2]]) -> [f64; 2] {
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1]));
    [sx / m, sy / m]
}

/// Relative amplitude a_n / a_0 of the cos(n theta) mode of a closed contour given by unordered
/// points, from the least-squares fit about the points' mean
///     r(theta) = a_0 + b_1 cos(theta) + c_1 sin(theta) + a_n cos(n theta) + c_n sin(n theta)
/// (the mode-1 terms absorb an off-centre mean). Unlike a particle moment it sees only the
/// interface, so the particles' rearrangement inside the drop does not enter it. None with
/// fewer than 8 points or a singular fit.
pub fn contour_mode(pts: &[[f64; 2]], n: u32) -> Option<f64> {
    if pts.len() < 8 {
        return None;
    }
    let c = mean_point(pts);
    let k = f64::from(n);
    let mut a = nalgebra::SMatrix::<f64, 5, 5>::zeros();
    let mut b = nalgebra::SVector::<f64, 5>::zeros();
    for p in pts {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        let (r, t) = (dx.hypot(dy), dy.atan2(dx));
        let f =
            nalgebra::SVector::<f64, 5>::new(1.0, t.cos(), t.sin(), (k * t).cos(), (k * t).sin());
        a += f * f.transpose();
        b += f * r;
    }
    let x = a.cholesky()?.solve(&b);
    Some(x[3] / x[0])
}

/// Interface diagnostics of a multiphase state.
fn interface_diagnostics(sim: &mut Simulation, r: &mut Record) {
    let h = sim.h;
    let nw = sim.parts.n_wall;
    let n = sim.parts.len();
    let vol = sim.particle_area();
    let scene = sim.scene().clone();
    let (mut nl, mut cx, mut cy) = (0usize, 0.0, 0.0);
    for i in nw..n {
        if sim.parts.phase[i] != 0 {
            nl += 1;
            cx += sim.parts.x[i][0];
            cy += sim.parts.x[i][1];
        }
    }
    let (cx, cy) = if nl > 0 {
        (cx / nl as f64, cy / nl as f64)
    } else {
        (f64::NAN, f64::NAN)
    };
    let mut moment = 0.0;
    let (mut pin, mut nin, mut pout, mut nout) = (0.0, 0usize, 0.0, 0usize);
    for i in nw..n {
        let x = sim.parts.x[i];
        if sim.parts.phase[i] != 0 {
            moment += (x[0] - cx).powi(2) - (x[1] - cy).powi(2);
        }
        let phi = sim.parts.phi[i];
        if phi > 2.0 * h {
            pin += sim.parts.p[i];
            nin += 1;
        } else if phi < -2.0 * h {
            pout += sim.parts.p[i];
            nout += 1;
        }
    }
    let jump = if nin > 0 && nout > 0 {
        pin / nin as f64 - pout / nout as f64
    } else {
        f64::NAN
    };
    let pts = zero_crossings(sim);
    let normals = interface_normals(sim, h);
    let (mut container_axis, mut wall_side): (Option<usize>, Option<usize>) = (None, None);
    // The contact points of a drop on a wall (world coordinates), to close its contour.
    let mut contact_points: Vec<[f64; 2]> = Vec::new();
    // Contact angles on the first wall the liquid touches (within 1.5 dx), METHOD.md 8.
    let dx = sim.dx;
    let dom = sim.domain;
    let touches = |side: usize| -> bool {
        (nw..n).any(|i| {
            if sim.parts.phase[i] == 0 {
                return false;
            }
            dom.distance_to_side(side, sim.parts.x[i]) < 1.5 * dx
        })
    };
    let sides = [
        (0usize, &scene.boundaries.x_min),
        (1, &scene.boundaries.x_max),
        (2, &scene.boundaries.y_min),
        (3, &scene.boundaries.y_max),
    ];
    // A fixed set of columns in every record of a scene with walls (NaN when not measurable:
    // no wall touched, or too few interface points), so the CSV keeps one header.
    if sides.iter().any(|(_, b)| b.is_wall()) {
        let wet: Vec<usize> = sides
            .iter()
            .filter(|(k, b)| b.is_wall() && touches(*k))
            .map(|(k, _)| *k)
            .collect();
        // A liquid spanning two opposite walls is a meniscus between them (a container);
        // otherwise a drop on the first wall it touches.
        let container = [(0usize, 1usize), (2, 3)]
            .into_iter()
            .find(|(a, b)| wet.contains(a) && wet.contains(b));
        container_axis = container.map(|(a, _)| a / 2);
        wall_side = match container {
            Some(_) => None,
            None => wet.first().copied(),
        };
        let c = match container {
            Some((a, _)) => container_contact(sim, &pts, &normals, a / 2, 2.0 * h).map(|c| (a, c)),
            None => wet.first().and_then(|&side| {
                wall_contact(sim, &pts, &normals, side, 2.0 * h).map(|c| (side, c))
            }),
        };
        let nan = f64::NAN;
        let (side, c) = match c {
            Some((s, c)) => (s as f64, c),
            None => (
                nan,
                WallContact {
                    angle_left: nan,
                    angle_right: nan,
                    angle_height_width: nan,
                    angle_local_left: nan,
                    angle_local_right: nan,
                    contact_left: nan,
                    contact_right: nan,
                    base_width: nan,
                    base_width_local: nan,
                    contact_local: [nan; 2],
                    height: nan,
                },
            ),
        };
        if let Some(ws) = wall_side {
            // Under gravity the interface's own wall points (the circles' miss a puddle's
            // edge: Bond 10, 90 deg, R0/dx 10, 5.04 wide against 3.96, contour area -12 %).
            let ends = if scene.gravity_vector().is_some()
                && c.contact_local.iter().all(|t| t.is_finite())
            {
                c.contact_local
            } else {
                [c.contact_left, c.contact_right]
            };
            for t in ends {
                if t.is_finite() {
                    contact_points.push(match ws {
                        0 => [dom.min[0], t],
                        1 => [dom.max[0], t],
                        2 => [t, dom.min[1]],
                        _ => [t, dom.max[1]],
                    });
                }
            }
        }
        r.push("contact_wall", side);
        r.push("contact_angle_left", c.angle_left);
        r.push("contact_angle_right", c.angle_right);
        r.push("contact_angle_height_width", c.angle_height_width);
        r.push("contact_angle_local_left", c.angle_local_left);
        r.push("contact_angle_local_right", c.angle_local_right);
        r.push("contact_left", c.contact_left);
        r.push("contact_right", c.contact_right);
        r.push("contact_local_left", c.contact_local[0]);
        r.push("contact_local_right", c.contact_local[1]);
        r.push("base_width", c.base_width);
        r.push("base_width_local", c.base_width_local);
        r.push("height", c.height);
        // Under gravity a drop or meniscus is no circle: the exact profile fitted to each half
        // (drop-shape analysis), in columns of their own (NaN where not measurable).
        if scene.gravity_vector().is_some() {
            let fit = match (container_axis, wall_side) {
                (Some(0), _) => gap_profile_fit(sim, &pts),
                (None, Some(ws)) => sessile_profile_fit(sim, &pts, ws, &c),
                _ => None,
            };
            let f = fit.unwrap_or(ProfileFit {
                angles: [nan; 2],
                base_width: nan,
                height: nan,
                depth: nan,
            });
            r.push("contact_angle_profile_left", f.angles[0]);
            r.push("contact_angle_profile_right", f.angles[1]);
            r.push("base_width_profile", f.base_width);
            r.push("height_profile", f.height);
            r.push("meniscus_depth_profile", f.depth);
        }
    }
    // A drop on a wall: close its contour along the wall (the crossings stop about a spacing
    // above it) by the two contact points, or without them by the projections on the wall of
    // the crossings within 2 dx of it (those lose the wedge at a small angle, -1.3 % at 30 deg
    // and R0 / dx = 10, and add the gas under the overhang at a large one, +0.9 % at 150). A liquid
    // between two opposite walls (a container) has no closed contour: its area is the
    // particles'.
    let area_c = match (&wall_side, container_axis) {
        (_, Some(_)) => f64::NAN,
        (Some(side), None) => {
            let mut closed = pts.clone();
            closed.extend_from_slice(&contact_points);
            for p in pts.iter().filter(|_| contact_points.len() < 2) {
                let q = match side {
                    0 => [dom.min[0], p[1]],
                    1 => [dom.max[0], p[1]],
                    2 => [p[0], dom.min[1]],
                    _ => [p[0], dom.max[1]],
                };
                if (p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 2.0 * dx {
                    closed.push(q);
                }
            }
            contour_area(&closed).0
        }
        (None, None) => contour_area(&pts).0,
    };
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &pts {
        xmin = xmin.min(p[0]);
        xmax = xmax.max(p[0]);
        ymin = ymin.min(p[1]);
        ymax = ymax.max(p[1]);
    }
    let mu_max = scene.phases.iter().map(|p| p.viscosity).fold(0.0, f64::max);
    let vmax = r.get("max_speed").unwrap_or(0.0);
    r.push("liquid_area", nl as f64 * vol);
    r.push("liquid_area_contour", area_c);
    r.push("centroid_x", cx);
    r.push("centroid_y", cy);
    r.push("x_extent", xmax - xmin);
    r.push("y_extent", ymax - ymin);
    r.push(
        "shape_moment",
        if nl > 0 { moment / nl as f64 } else { f64::NAN },
    );
    r.push("pressure_jump", jump);
    if let Some(sigma) = scene.sigma() {
        r.push("capillary_number", mu_max * vmax / sigma);
        r.push(
            "phi_gradient_deviation",
            sim.interface.phi_gradient_deviation,
        );
    }
}

/// Fluid particles within h of the zero level: (position, grad phi from the stencils, phi).
fn interface_normals(sim: &mut Simulation, h: f64) -> Vec<(Vec2, Vec2, f64)> {
    let nw = sim.parts.n_wall;
    let phi = sim.parts.phi.clone();
    let x = sim.parts.x.clone();
    let (nb, st) = sim.neighbours();
    (nw..nb.len())
        .filter(|&i| phi[i].abs() < h)
        .map(|i| {
            let mut g = [0.0; 2];
            for e in nb.range(i) {
                let pj = phi[nb.index[e] as usize];
                g[0] += st.coef[e][1] * pj;
                g[1] += st.coef[e][2] * pj;
            }
            (x[i], g, phi[i])
        })
        .collect()
}

/// The local contact angle at x_c (degrees, inside the liquid). Each particle of `normals`
/// within `radius` of x_c gives the angle of its unit normal n_i = grad phi / |grad phi|,
///     theta_i = atan2(n_i . t_w, n_i . n_w),
/// with n_w the wall normal into the wall and t_w the wall tangent into the liquid (at the
/// contact line n = n_w cos(theta) plus t_w sin(theta)). The angle returned is the value at the
/// wall (s = 0) of the weighted least-squares line theta_i = a + b s_i, s_i the distance from
/// the wall of the particle's foot point x_i - phi_i n_i on the zero level, weights
/// (1 - r / radius)^2: the mean alone reads the curved interface above the wall (a half-disc
/// reads 84 deg at h = 3 dx). NaN when no particle is close enough.
pub fn local_angle(
    normals: &[(Vec2, Vec2, f64)],
    xc: Vec2,
    n_w: Vec2,
    t_w: Vec2,
    radius: f64,
) -> f64 {
    let (mut sw, mut ss, mut st, mut sss, mut sst) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, g, phi) in normals {
        let d = [x[0] - xc[0], x[1] - xc[1]];
        let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if r >= radius || (g[0] == 0.0 && g[1] == 0.0) {
            continue;
        }
        let w = (1.0 - r / radius).powi(2);
        let th = (g[0] * t_w[0] + g[1] * t_w[1])
            .atan2(g[0] * n_w[0] + g[1] * n_w[1])
            .to_degrees();
        // The height of the particle's foot point x - phi n on the zero level.
        let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
        let s = -(d[0] * n_w[0] + d[1] * n_w[1]) + phi * (g[0] * n_w[0] + g[1] * n_w[1]) / gn;
        sw += w;
        ss += w * s;
        st += w * th;
        sss += w * s * s;
        sst += w * s * th;
    }
    if sw == 0.0 {
        return f64::NAN;
    }
    let var = sss / sw - (ss / sw).powi(2);
    if var <= 1e-6 * radius * radius {
        return st / sw;
    }
    let b = (sst / sw - ss / sw * st / sw) / var;
    st / sw - b * ss / sw
}

/// Least-squares quartic l = sum_k c_k x^k, x = (u - mid) / half, through points (u, l); None
/// with fewer than 8 points or a singular fit.
pub fn fit_quartic(pts: &[[f64; 2]], mid: f64, half: f64) -> Option<[f64; 5]> {
    if pts.len() < 8 {
        return None;
    }
    let mut m = nalgebra::Matrix5::<f64>::zeros();
    let mut r = nalgebra::Vector5::<f64>::zeros();
    for p in pts {
        let x = (p[0] - mid) / half;
        let b = nalgebra::Vector5::new(1.0, x, x * x, x * x * x, x * x * x * x);
        m += b * b.transpose();
        r += p[1] * b;
    }
    let c = m.cholesky()?.solve(&r);
    c.iter()
        .all(|v| v.is_finite())
        .then(|| [c[0], c[1], c[2], c[3], c[4]])
}

/// Least-squares line y = a + b x through the points: (a, b), or None with fewer than two
/// points (b is NaN when every x is the same).
pub fn fit_line(pts: &[[f64; 2]]) -> Option<(f64, f64)> {
    if pts.len() < 2 {
        return None;
    }
    let [xm, ym] = mean_point(pts);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for p in pts {
        sxy += (p[0] - xm) * (p[1] - ym);
        sxx += (p[0] - xm) * (p[0] - xm);
    }
    let b = sxy / sxx;
    Some((ym - b * xm, b))
}

/// Algebraic (Kasa) circle fit: minimises sum (x^2 + y^2 + D x + E y + F)^2; returns
/// (centre, radius) or None when the points are too few or collinear. The halves of a sessile
/// drop are read with it. On a short scattered arc it is biased towards small circles (test
/// `circle_fit_of_short_scattered_arcs`), but the geometric fit was measured to move the
/// readings of thin 30 deg caps at R0/dx 10 (halves of 10-15 deg of arc) by up to 2.3 deg
/// (the extended scheme's seeds 0 and 2: under 2 -> 3.7 deg, test
/// `extended_contact_line_spreads_to_30_degrees_over_seeds`) with no exact answer to say which is
/// right, so the sessile readings keep it (issue #4 note, session 33).
pub fn fit_circle(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if pts.len() < 3 {
        return None;
    }
    // Centre the data for conditioning.
    let c = mean_point(pts);
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for p in pts {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        let row = nalgebra::Vector3::new(x, y, 1.0);
        a += row * row.transpose();
        b -= row * (x * x + y * y);
    }
    let s = a.lu().solve(&b)?;
    let (d, e, f) = (s[0], s[1], s[2]);
    let xc = -0.5 * d;
    let yc = -0.5 * e;
    let r2 = xc * xc + yc * yc - f;
    (r2 > 0.0 && r2.is_finite()).then(|| ([xc + c[0], yc + c[1]], r2.sqrt()))
}

/// Geometric circle fit: the centre c and radius R minimising the orthogonal distances
///     sum_i (|p_i - c| - R)^2,
/// by Levenberg-Marquardt from Taubin's algebraic fit. Returns (centre, radius), or None when
/// the points are too few or collinear. The container's meniscus and the interface next to a
/// container's walls are read with it: the one arc is fitted on the middle 40 % of the gap
/// at W/dx 20 (2 h from each wall), a 45 deg arc at theta = 15, and with the points scattered
/// by up to 0.1 spacings the Kasa fit reads R 5.4 % small, this one 0.3 % (test
/// `circle_fit_of_short_scattered_arcs`).
pub fn fit_circle_geometric(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    let (c0, r0) = fit_circle_taubin(pts)?;
    Some(refine_circle(pts, c0, r0).unwrap_or((c0, r0)))
}

/// Taubin's algebraic circle fit (G. Taubin, IEEE PAMI 13, 1991), solved by Newton's method on
/// its characteristic cubic (N. Chernov, "Circular and linear regression", 2010, section 5.9):
/// the gradient-weighted algebraic distance, nearly free of the Kasa fit's small-circle bias.
fn fit_circle_taubin(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if pts.len() < 3 {
        return None;
    }
    let m = pts.len() as f64;
    let c = mean_point(pts);
    // Second and third moments of the centred data, z = x^2 + y^2.
    let (mut mxx, mut myy, mut mxy, mut mxz, mut myz, mut mzz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in pts {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        let z = x * x + y * y;
        mxx += x * x;
        myy += y * y;
        mxy += x * y;
        mxz += x * z;
        myz += y * z;
        mzz += z * z;
    }
    let (mxx, myy, mxy, mxz, myz, mzz) = (mxx / m, myy / m, mxy / m, mxz / m, myz / m, mzz / m);
    let mz = mxx + myy;
    let cov_xy = mxx * myy - mxy * mxy;
    let var_z = mzz - mz * mz;
    // The characteristic polynomial P(eta) = a0 + a1 eta + a2 eta^2 + a3 eta^3; its smallest
    // non-negative root, reached by Newton from eta = 0 (P is convex and decreasing there).
    let a3 = 4.0 * mz;
    let a2 = -3.0 * mz * mz - mzz;
    let a1 = var_z * mz + 4.0 * cov_xy * mz - mxz * mxz - myz * myz;
    let a0 = mxz * (mxz * myy - myz * mxy) + myz * (myz * mxx - mxz * mxy) - var_z * cov_xy;
    let (mut eta, mut p) = (0.0f64, a0);
    for _ in 0..100 {
        let dp = a1 + eta * (2.0 * a2 + 3.0 * a3 * eta);
        let next = eta - p / dp;
        if !next.is_finite() || next == eta {
            break;
        }
        let pn = a0 + next * (a1 + next * (a2 + next * a3));
        if pn.abs() >= p.abs() {
            break;
        }
        eta = next;
        p = pn;
    }
    let det = eta * eta - eta * mz + cov_xy;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let xc = (mxz * (myy - eta) - myz * mxy) / (2.0 * det);
    let yc = (myz * (mxx - eta) - mxz * mxy) / (2.0 * det);
    let r2 = xc * xc + yc * yc + mz;
    (r2 > 0.0 && r2.is_finite() && xc.is_finite() && yc.is_finite())
        .then(|| ([xc + c[0], yc + c[1]], r2.sqrt()))
}

/// Levenberg-Marquardt on the orthogonal residuals d_i = |p_i - c| - R from (c0, r0), taking only
/// steps that lower the sum of d_i^2; None when the result is not finite.
fn refine_circle(pts: &[[f64; 2]], c0: [f64; 2], r0: f64) -> Option<([f64; 2], f64)> {
    let cost = |c: [f64; 2], r: f64| -> f64 {
        pts.iter()
            .map(|p| ((p[0] - c[0]).hypot(p[1] - c[1]) - r).powi(2))
            .sum()
    };
    let (mut c, mut r) = (c0, r0);
    let mut f = cost(c, r);
    let f0 = f;
    let mut lambda = 1e-3;
    for _ in 0..100 {
        // J^T J and J^T d, with the Jacobian row (-(x - a) / |p - c|, -(y - b) / |p - c|, -1).
        let mut jtj = nalgebra::Matrix3::<f64>::zeros();
        let mut jtd = nalgebra::Vector3::<f64>::zeros();
        for p in pts {
            let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
            let dist = dx.hypot(dy);
            if dist == 0.0 {
                continue;
            }
            let row = nalgebra::Vector3::new(-dx / dist, -dy / dist, -1.0);
            jtj += row * row.transpose();
            jtd += row * (dist - r);
        }
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj;
            for k in 0..3 {
                a[(k, k)] *= 1.0 + lambda;
            }
            let Some(step) = a.lu().solve(&(-jtd)) else {
                lambda *= 10.0;
                continue;
            };
            let (cn, rn) = ([c[0] + step[0], c[1] + step[1]], r + step[2]);
            let fn_ = cost(cn, rn);
            if fn_.is_finite() && rn > 0.0 && fn_ <= f {
                let small = step.norm() <= 1e-12 * r;
                c = cn;
                r = rn;
                f = fn_;
                lambda = (lambda * 0.1).max(1e-12);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (f <= f0 && r.is_finite() && c[0].is_finite() && c[1].is_finite()).then_some((c, r))
}

/// Contact-angle diagnostics of the liquid on one wall (METHOD.md 8), in wall coordinates: `t`
/// along the wall, `s` the distance from it into the fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// Apparent angle from a circle fit of the left half of the interface (degrees, inside the
    /// liquid), left meaning smaller t.
    pub angle_left: f64,
    /// Same, right half.
    pub angle_right: f64,
    /// Angle from height and base width, tan(theta/2) = 2 H / w (degrees).
    pub angle_height_width: f64,
    /// Local angle at the left contact point from the interface normals next to it (degrees):
    /// theta = atan2(n . t_w, n . n_w) with n the kernel-weighted mean of grad phi / |grad phi|
    /// over fluid particles near the zero level within 1.5 h of the contact point, n_w the wall
    /// normal into the wall and t_w the wall tangent into the liquid.
    pub angle_local_left: f64,
    /// Same at the right contact point.
    pub angle_local_right: f64,
    /// Contact points along the wall (t of the fitted circles' wall intersections).
    pub contact_left: f64,
    /// Right contact point.
    pub contact_right: f64,
    /// Base width (m): the gap between `contact_left` and `contact_right`.
    pub base_width: f64,
    /// Base width between the interface's own wall points (m): each half's zero crossings
    /// within 2 h of the wall, t fitted as a quadratic (a line with few points) in the distance
    /// s from the wall and taken at s = 0. It follows a drop that is not a circle (a puddle
    /// under gravity), where the circles' wall points, extrapolated from the interface away
    /// from the wall, do not (Bond 1, 90 deg, R0/dx 10: circles +7 %). NaN for a container.
    pub base_width_local: f64,
    /// The interface's own wall points (t, as `contact_left` and `contact_right`).
    pub contact_local: [f64; 2],
    /// Height of the interface above the wall (m).
    pub height: f64,
}

/// Measure the contact of the liquid with the wall at side `side` (0 x_min, 1 x_max, 2 y_min,
/// 3 y_max) from the interface points `pts`; points within `skip` of the wall are left out of
/// the circle fits.
pub fn wall_contact(
    sim: &Simulation,
    pts: &[[f64; 2]],
    normals: &[(Vec2, Vec2, f64)],
    side: usize,
    skip: f64,
) -> Option<WallContact> {
    let d = &sim.domain;
    // (t, s) coordinates: s = distance from the wall into the box, t along it, oriented so that
    // the fluid is to the left of increasing t when looking from the wall (any fixed choice).
    let to_ts = |p: [f64; 2]| -> [f64; 2] {
        match side {
            0 => [p[1], p[0] - d.min[0]],
            1 => [p[1], d.max[0] - p[0]],
            2 => [p[0], p[1] - d.min[1]],
            _ => [p[0], d.max[1] - p[1]],
        }
    };
    let ts: Vec<[f64; 2]> = pts.iter().map(|&p| to_ts(p)).collect();
    if ts.len() < 6 {
        return None;
    }
    let height = ts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    // A flat drop (a small angle, or a puddle under gravity) has little interface more than 2 h
    // from the wall: fit what lies above half its height then.
    let skip = skip.min(0.5 * height);
    let far: Vec<[f64; 2]> = ts.iter().copied().filter(|p| p[1] > skip).collect();
    let whole = fit_circle(&far)?;
    let tmid = whole.0[0];
    let left: Vec<[f64; 2]> = far.iter().copied().filter(|p| p[0] <= tmid).collect();
    let right: Vec<[f64; 2]> = far.iter().copied().filter(|p| p[0] >= tmid).collect();
    // Each half: the angle from the fitted circle, cos(theta) = -s_c / R, and its wall point.
    let half = |pts: &[[f64; 2]], sign: f64| -> (f64, f64) {
        match fit_circle(pts) {
            Some((c, r)) => {
                let ct = (-c[1] / r).clamp(-1.0, 1.0);
                let h2 = r * r - c[1] * c[1];
                let t = if h2 >= 0.0 {
                    c[0] + sign * h2.sqrt()
                } else {
                    f64::NAN
                };
                (ct.acos().to_degrees(), t)
            }
            None => (f64::NAN, f64::NAN),
        }
    };
    let (al, tl) = half(&left, -1.0);
    let (ar, tr) = half(&right, 1.0);
    let w = tr - tl;
    // Within 2 h of the wall, and below half the height (a puddle is flatter than 2 h).
    let near = (2.0 * sim.h).min(0.5 * height);
    let foot = |left_half: bool| -> f64 {
        let mut pn: Vec<[f64; 2]> = ts
            .iter()
            .copied()
            .filter(|p| (p[0] <= tmid) == left_half && p[1] <= near)
            .collect();
        pn.sort_by(|a, b| a[1].total_cmp(&b[1]));
        wall_foot(&pn)
    };
    let local_points = [foot(true), foot(false)];
    // Local angles at the lowest crossing of each half (the contact point as the particles see
    // it, independent of the circle, which a flattened drop does not follow).
    let (e_t, n_w, origin): (Vec2, Vec2, Vec2) = match side {
        0 => ([0.0, 1.0], [-1.0, 0.0], [d.min[0], 0.0]),
        1 => ([0.0, 1.0], [1.0, 0.0], [d.max[0], 0.0]),
        2 => ([1.0, 0.0], [0.0, -1.0], [0.0, d.min[1]]),
        _ => ([1.0, 0.0], [0.0, 1.0], [0.0, d.max[1]]),
    };
    let lowest = |left_half: bool| -> Option<f64> {
        ts.iter()
            .filter(|p| (p[0] <= tmid) == left_half)
            .min_by(|a, b| a[1].total_cmp(&b[1]))
            .map(|p| p[0])
    };
    let local = |t: Option<f64>, sign: f64| -> f64 {
        match t {
            Some(t) => {
                let xc = [origin[0] + t * e_t[0], origin[1] + t * e_t[1]];
                local_angle(
                    normals,
                    xc,
                    n_w,
                    [sign * e_t[0], sign * e_t[1]],
                    1.5 * sim.h,
                )
            }
            None => f64::NAN,
        }
    };
    Some(WallContact {
        angle_left: al,
        angle_right: ar,
        angle_height_width: (2.0 * (2.0 * height / w).atan()).to_degrees(),
        angle_local_left: local(lowest(true), 1.0),
        angle_local_right: local(lowest(false), -1.0),
        contact_left: tl,
        contact_right: tr,
        base_width: w,
        base_width_local: local_points[1] - local_points[0],
        contact_local: local_points,
        height,
    })
}

/// t at s = 0 of the least-squares fit t = a + b s + c s^2 to interface points (t, s) next to a
/// wall (a line with fewer than 6 points or when the quadratic is degenerate; NaN with fewer than 2).
fn wall_foot(pts: &[[f64; 2]]) -> f64 {
    let fit = |k: usize| -> Option<f64> {
        let mut m = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut r = nalgebra::DVector::<f64>::zeros(k);
        for p in pts {
            let v: Vec<f64> = (0..k).map(|e| p[1].powi(e as i32)).collect();
            for a in 0..k {
                r[a] += v[a] * p[0];
                for b in 0..k {
                    m[(a, b)] += v[a] * v[b];
                }
            }
        }
        let c = m.lu().solve(&r)?;
        c[0].is_finite().then_some(c[0])
    };
    let spread = pts.last().map(|p| p[1]).unwrap_or(0.0) - pts.first().map(|p| p[1]).unwrap_or(0.0);
    if pts.len() >= 6 && spread > 0.0 {
        if let Some(t) = fit(3) {
            return t;
        }
    }
    if pts.len() >= 2 && spread > 0.0 {
        fit(2).unwrap_or(f64::NAN)
    } else {
        f64::NAN
    }
}

/// t where the interface through points (t, s) next to a wall (s the distance from it, t along
/// it) meets the wall s = 0. With 6 points or more: a geometric circle through them, cut with
/// the wall at the intersection nearest the point closest to it, or read at its point nearest
/// the wall when it turns along the wall before reaching it. Otherwise (or when that circle is
/// all but straight): the points' least-squares quadratic b = c0 + c1 a + c2 a^2 in the frame of
/// their principal axes (a along the major one), so an interface at any angle to the wall is a
/// graph, continued to the wall at the root nearest the point closest to it (the line c2 = 0
/// when the parabola misses the wall or with fewer than 6 points). NaN with fewer than 2 points.
fn wall_crossing(pts: &[[f64; 2]]) -> f64 {
    if pts.len() < 2 {
        return f64::NAN;
    }
    let m = mean_point(pts);
    let (mut stt, mut sts, mut sss) = (0.0, 0.0, 0.0);
    for p in pts {
        let (t, s) = (p[0] - m[0], p[1] - m[1]);
        stt += t * t;
        sts += t * s;
        sss += s * s;
    }
    // Major axis e1 = (cos phi, sin phi) of the scatter matrix; e2 normal to it.
    let phi = 0.5 * (2.0 * sts).atan2(stt - sss);
    let e1 = [phi.cos(), phi.sin()];
    let e2 = [-e1[1], e1[0]];
    let ab: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let d = [p[0] - m[0], p[1] - m[1]];
            [d[0] * e1[0] + d[1] * e1[1], d[0] * e2[0] + d[1] * e2[1]]
        })
        .collect();
    let fit = |k: usize| -> Option<[f64; 3]> {
        let mut a = nalgebra::Matrix3::<f64>::identity();
        let mut r = nalgebra::Vector3::<f64>::zeros();
        for i in 0..k {
            a[(i, i)] = 0.0;
        }
        for q in &ab {
            let v = [1.0, q[0], q[0] * q[0]];
            for i in 0..k {
                r[i] += v[i] * q[1];
                for j in 0..k {
                    a[(i, j)] += v[i] * v[j];
                }
            }
        }
        let c = a.lu().solve(&r)?;
        c.iter().all(|v| v.is_finite()).then(|| [c[0], c[1], c[2]])
    };
    // The a of the point nearest the wall: the root wanted is the one next to it.
    let a_near = pts
        .iter()
        .zip(&ab)
        .min_by(|x, y| x.0[1].total_cmp(&y.0[1]))
        .map_or(0.0, |(_, q)| q[0]);
    // s(a) = m_s + a e1_s + b(a) e2_s = 0, a quadratic in a.
    let meet = |c: [f64; 3]| -> Option<f64> {
        let (q2, q1, q0) = (c[2] * e2[1], e1[1] + c[1] * e2[1], m[1] + c[0] * e2[1]);
        let roots: Vec<f64> = if q2.abs() <= 1e-12 * (q1.abs() + q0.abs()) {
            (q1 != 0.0).then(|| -q0 / q1).into_iter().collect()
        } else {
            let disc = q1 * q1 - 4.0 * q2 * q0;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            vec![(-q1 + sq) / (2.0 * q2), (-q1 - sq) / (2.0 * q2)]
        };
        let a = roots
            .into_iter()
            .filter(|a| a.is_finite())
            .min_by(|x, y| (x - a_near).abs().total_cmp(&(y - a_near).abs()))?;
        let b = c[0] + a * (c[1] + a * c[2]);
        Some(m[0] + a * e1[0] + b * e2[0])
    };
    // A circle through the points first: next to the wall a meniscus is an arc that turns by
    // tens of degrees within 2 h (15 deg at W/dx 20: from 15 to 67 deg off the wall), more than
    // a parabola follows (it read the exact arc's contact 0.23 spacings low).
    let t_near = pts
        .iter()
        .min_by(|x, y| x[1].total_cmp(&y[1]))
        .map_or(m[0], |p| p[0]);
    let span = (stt + sss).sqrt();
    let circle = (pts.len() >= 6)
        .then(|| fit_circle_geometric(pts))
        .flatten()
        .filter(|(_, r)| *r < 1e3 * span)
        .map(|(c, r)| {
            // A circle that turns along the wall before it (a near-semicircle meniscus at 15 or
            // 165 deg) meets it at its nearest point, as `container_contact` reads its arc.
            let h = (r * r - c[1] * c[1]).max(0.0).sqrt();
            let (t1, t2) = (c[0] - h, c[0] + h);
            if (t1 - t_near).abs() <= (t2 - t_near).abs() {
                t1
            } else {
                t2
            }
        });
    let quadratic = || {
        if pts.len() >= 6 {
            fit(3).and_then(meet)
        } else {
            None
        }
    };
    circle
        .or_else(quadratic)
        .or_else(|| fit(2).and_then(meet))
        .unwrap_or(f64::NAN)
}

/// The meniscus between the two walls normal to `axis` (0: walls x_min and x_max; 1: y_min and
/// y_max) from a circle fit of the interface points more than `skip` from both walls (a quartic
/// in the gap coordinate under gravity, where the meniscus is not an arc; a line when it is
/// flat) (CASES.md, container). In the returned contact: `angle_left`/`angle_right` at the
/// min/max wall (degrees, inside the liquid), `contact_left`/`contact_right` the contact heights
/// (the fitted curve at each wall), `contact_local` where the interface itself meets each wall,
/// `base_width` the gap, `height` the level at mid-gap, `angle_height_width` the angle of the
/// cap of chord W through the middle and the mean of `contact_local` (NaN under gravity).
pub fn container_contact(
    sim: &Simulation,
    pts: &[[f64; 2]],
    normals: &[(Vec2, Vec2, f64)],
    axis: usize,
    skip: f64,
) -> Option<WallContact> {
    let d = &sim.domain;
    let (lo, hi) = (d.min[axis], d.max[axis]);
    let other = 1 - axis;
    // (u across the gap, l along the walls).
    let ul: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| [p[axis], p[other]])
        .filter(|q| q[0] > lo + skip && q[0] < hi - skip)
        .collect();
    if ul.len() < 6 {
        return None;
    }
    // A circle, or a straight line when the meniscus is flat (the circle fit then fails or
    // its radius dwarfs the gap); under gravity (not an arc) a quartic in the gap coordinate.
    let mid = 0.5 * (lo + hi);
    let half_gap = 0.5 * (hi - lo);
    let quartic = if sim.scene().gravity_vector().is_some() {
        fit_quartic(&ul, mid, half_gap)
    } else {
        None
    };
    let circle = if quartic.is_some() {
        None
    } else {
        fit_circle_geometric(&ul).filter(|(_, r)| *r < 100.0 * (hi - lo))
    };
    let poly = |c: &[f64; 5], u: f64| -> (f64, f64) {
        let x = (u - mid) / half_gap;
        let v = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * c[4])));
        let d = c[1] + x * (2.0 * c[2] + x * (3.0 * c[3] + x * 4.0 * c[4]));
        (v, d / half_gap)
    };
    let lmean = ul.iter().map(|q| q[1]).sum::<f64>() / ul.len() as f64;
    let line = match fit_line(&ul) {
        Some((a, b)) if b.is_finite() => (a, b),
        _ => (lmean, 0.0),
    };
    // The branch of the circle through the data.
    let up = match circle {
        Some((c, _)) if lmean < c[1] => -1.0,
        _ => 1.0,
    };
    let level = |u: f64| -> f64 {
        if let Some(c) = &quartic {
            return poly(c, u).0;
        }
        match circle {
            Some((c, r)) => {
                // A circle that does not reach the wall (a near-semicircle meniscus at 15 or
                // 165 deg a fraction of a spacing off the middle) is read at its point nearest
                // that wall, where its tangent runs along the wall: the contact height is the
                // circle's centre height (it was NaN, and with it the meniscus depth; the angle
                // there read 0 or 180 deg already, clamped). The local angle stays NaN there:
                // the interface runs along the wall and its extrapolation to it is ill-posed.
                let h2 = r * r - (u - c[0]).powi(2);
                c[1] + up * h2.max(0.0).sqrt()
            }
            None => line.0 + line.1 * u,
        }
    };
    // Liquid side along the walls: the mean phase of the particles just below/above the middle.
    let lm = level(mid);
    let probe = |sgn: f64| -> f64 {
        let (mut s, mut n) = (0.0, 0.0);
        for i in sim.parts.n_wall..sim.parts.len() {
            let x = sim.parts.x[i];
            let (u, l) = (x[axis], x[other]);
            if (u - mid).abs() < 2.0 * sim.dx
                && sgn * (l - lm) > sim.dx
                && sgn * (l - lm) < 4.0 * sim.dx
            {
                s += if sim.parts.phase[i] != 0 { 1.0 } else { 0.0 };
                n += 1.0;
            }
        }
        if n > 0.0 {
            s / n
        } else {
            f64::NAN
        }
    };
    // +1 when the liquid lies towards larger l (above the interface in a y-axis box).
    let liquid_up = if probe(1.0) > probe(-1.0) { 1.0 } else { -1.0 };
    // Angle inside the liquid at each wall: the interface normal into the liquid n against the
    // wall normal n_w (into the wall), cos(theta) = n . n_w.
    let angle_at = |u: f64, nw_u: f64| -> f64 {
        let n = match circle {
            Some((c, r)) => {
                let l = level(u);
                // Unit normal of the circle at (u, l), pointing away from the centre; into the
                // liquid when the liquid is on the far side of the arc.
                let g = [(u - c[0]) / r, (l - c[1]) / r];
                let s = if liquid_up * up > 0.0 { 1.0 } else { -1.0 };
                [s * g[0], s * g[1]]
            }
            None => {
                // The line's (or the quartic's) normal towards larger l, flipped towards the
                // liquid.
                let b = quartic.as_ref().map_or(line.1, |c| poly(c, u).1);
                let m = (1.0 + b * b).sqrt();
                [-b / m * liquid_up, liquid_up / m]
            }
        };
        (n[0] * nw_u).clamp(-1.0, 1.0).acos().to_degrees()
    };
    let reaches = |u: f64| match circle {
        Some((c, r)) => r * r >= (u - c[0]).powi(2),
        None => true,
    };
    // The contact heights where the interface itself meets each wall: its crossings within
    // 2 h of the wall, fitted by a circle and continued to the wall (`wall_crossing`; at 15 deg
    // the interface there runs nearly along the wall, so it is no graph over the distance from
    // it). The one arc's wall points extrapolate the middle 40 % of the gap (2 h from each wall
    // at W/dx 20), which at 15 deg is a 45 deg arc whose sagitta is 0.8 spacings: residuals of
    // 0.005 spacings moved them by 0.2 spacings on the exact arc (-0.009 W of depth; issue #4
    // note, session 33).
    let near = 2.0 * sim.h;
    let foot = |wall: f64, dir: f64| -> f64 {
        let pn: Vec<[f64; 2]> = pts
            .iter()
            .map(|p| [p[other], dir * (p[axis] - wall)])
            .filter(|q| q[1] >= 0.0 && q[1] <= near)
            .collect();
        wall_crossing(&pn)
    };
    let contact_local = [foot(lo, 1.0), foot(hi, -1.0)];
    // The meniscus as a cap of chord W and sagitta d between the interface's own wall points
    // and its middle: tan((90 deg - theta) / 2) = 2 d / W, with d positive when the contact
    // points lie on the far side of the middle from the liquid (a wetting meniscus).
    let sagitta = -liquid_up * (0.5 * (contact_local[0] + contact_local[1]) - lm);
    // Under gravity the meniscus is no cap: not measured.
    let angle_depth = if quartic.is_some() {
        f64::NAN
    } else {
        90.0 - (2.0 * (2.0 * sagitta / (hi - lo)).atan()).to_degrees()
    };
    let local_at = |u: f64, nw_u: f64| -> f64 {
        if !reaches(u) {
            return f64::NAN;
        }
        let mut xc = [0.0; 2];
        xc[axis] = u;
        xc[other] = level(u);
        let mut n_w = [0.0; 2];
        n_w[axis] = nw_u;
        let mut t_w = [0.0; 2];
        t_w[other] = liquid_up;
        local_angle(normals, xc, n_w, t_w, 1.5 * sim.h)
    };
    Some(WallContact {
        angle_left: angle_at(lo, -1.0),
        angle_right: angle_at(hi, 1.0),
        angle_height_width: angle_depth,
        angle_local_left: local_at(lo, -1.0),
        angle_local_right: local_at(hi, 1.0),
        contact_left: level(lo),
        contact_right: level(hi),
        base_width: hi - lo,
        base_width_local: f64::NAN,
        contact_local,
        height: lm,
    })
}
