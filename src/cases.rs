//! Exact answers of the validation cases (../shared/CASES.md), computed from the scene's own
//! parameters, and the measured quantity of the current state next to them.

use std::f64::consts::PI;

use crate::engine::diagnostics::{liquid_below, CaseValues, Record};
use crate::engine::drop_shape::{capillary_length_sq, gravity_depth, young_laplace_shape};
use crate::engine::particles::phase_at;
use crate::engine::Simulation;

pub mod normal_modes;

/// Start-up of plane Poiseuille flow between walls at y = 0 and y = W driven by a body force f
/// per unit mass, from rest:
///     u(y, t) = f y (W - y) / (2 nu) - sum_{n odd} 4 f W^2 / (nu pi^3 n^3) sin(n pi y / W) exp(-n^2 pi^2 nu t / W^2).
pub fn poiseuille_velocity(y: f64, t: f64, w: f64, nu: f64, f: f64) -> f64 {
    let steady = f * y * (w - y) / (2.0 * nu);
    let mut s = 0.0;
    let mut n = 1;
    while n < 2000 {
        let nf = n as f64;
        let decay = (-(nf * PI / w).powi(2) * nu * t).exp();
        let term =
            4.0 * f * w * w / (nu * PI.powi(3) * nf.powi(3)) * (nf * PI * y / w).sin() * decay;
        s += term;
        if decay < 1e-17 && n > 10 {
            break;
        }
        n += 2;
    }
    steady - s
}

/// Hydrostatic pressure relative to the top of the box: p(x) = integral of rho g along the
/// column above x (horizontal layers; one phase: p = rho g . (x - x_top)).
fn hydrostatic_pressure(sim: &Simulation, x: [f64; 2], g: [f64; 2]) -> f64 {
    let scene = sim.scene();
    if scene.phases.len() == 1 {
        return scene.phases[0].density * (g[0] * x[0] + g[1] * x[1]);
    }
    // Integrate rho g_y from the top of the box down to x along its column (midpoint rule).
    let top = sim.domain.max[1];
    let steps = 4000usize;
    let dy = (top - x[1]) / steps as f64;
    let mut p = 0.0;
    for k in 0..steps {
        let y = x[1] + (k as f64 + 0.5) * dy;
        let rho = scene.phases[phase_at(scene, [x[0], y]) as usize].density;
        p -= rho * g[1] * dy;
    }
    p
}

/// Hydrostatic tank: pressure error (max over fluid particles, after removing the mean offset)
/// relative to rho_max |g| H, and the spurious speed relative to sqrt(|g| H).
pub fn hydrostatic(sim: &Simulation) -> CaseValues {
    let g = sim.scene().gravity_vector().unwrap_or([0.0, 0.0]);
    let gm = (g[0] * g[0] + g[1] * g[1]).sqrt();
    let ext = sim.domain.extent();
    let height = if g[1] != 0.0 { ext[1] } else { ext[0] };
    let rho_max = sim
        .scene()
        .phases
        .iter()
        .map(|p| p.density)
        .fold(0.0, f64::max);
    let nw = sim.parts.n_wall;
    let n = sim.parts.len();
    let diffs: Vec<f64> = (nw..n)
        .map(|i| sim.parts.p[i] - hydrostatic_pressure(sim, sim.parts.x[i], g))
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len().max(1) as f64;
    let perr = diffs.iter().map(|d| (d - mean).abs()).fold(0.0, f64::max);
    let vmax = sim.parts.v[nw..]
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
        .fold(0.0, f64::max);
    let scale = rho_max * gm * height;
    let speed_scale = (gm * height).sqrt();
    let mut cv = CaseValues::default();
    cv.measured.push("pressure_error_max", perr);
    cv.analytic.push("pressure_scale", scale);
    cv.analytic.push("speed", 0.0);
    cv.errors.push("pressure", perr / scale);
    cv.errors.push("spurious_speed", vmax / speed_scale);
    cv
}

/// Poiseuille start-up: max |u - u_exact| over fluid particles relative to the exact centreline
/// speed at the same time, and the largest |v_y|.
pub fn poiseuille(sim: &Simulation) -> CaseValues {
    let scene = sim.scene();
    let f = scene.gravity_vector().map(|g| g[0]).unwrap_or(0.0);
    let nu = scene.phases[0].viscosity / scene.phases[0].density;
    let (y0, w) = (sim.domain.min[1], sim.domain.extent()[1]);
    let t = sim.time;
    let uc = poiseuille_velocity(0.5 * w, t, w, nu, f);
    let nw = sim.parts.n_wall;
    let (mut err, mut vy) = (0.0f64, 0.0f64);
    for i in nw..sim.parts.len() {
        let y = sim.parts.x[i][1] - y0;
        let ue = poiseuille_velocity(y, t, w, nu, f);
        err = err.max((sim.parts.v[i][0] - ue).abs());
        vy = vy.max(sim.parts.v[i][1].abs());
    }
    let mut cv = CaseValues::default();
    cv.measured.push("centreline_speed_exact", uc);
    cv.measured.push("velocity_error_max", err);
    cv.analytic.push("centreline_speed", uc);
    cv.errors
        .push("velocity", if uc > 0.0 { err / uc } else { f64::NAN });
    cv.errors
        .push("cross_velocity", if uc > 0.0 { vy / uc } else { f64::NAN });
    cv
}

/// Taylor-Green vortex: the amplitude A(t) of the mode (least-squares projection of the particle
/// velocities onto u = -cos kx sin ky, v = sin kx cos ky at the particle positions), and the
/// decay rate from a least-squares fit of ln A over all records so far, against 2 nu k^2.
pub fn taylor_green(sim: &mut Simulation) -> CaseValues {
    let scene = sim.scene();
    let nu = scene.phases[0].viscosity / scene.phases[0].density;
    let l = sim.domain.extent()[0];
    let k = 2.0 * PI / l;
    let u0 = match scene.initial_velocity {
        crate::scene::InitialVelocity::TaylorGreen { amplitude } => amplitude,
        _ => 1.0,
    };
    let (mut num, mut den) = (0.0, 0.0);
    let nw = sim.parts.n_wall;
    for i in nw..sim.parts.len() {
        let x = sim.parts.x[i];
        let (xs, ys) = (x[0] - sim.domain.min[0], x[1] - sim.domain.min[1]);
        let m = [
            -(k * xs).cos() * (k * ys).sin(),
            (k * xs).sin() * (k * ys).cos(),
        ];
        let v = sim.parts.v[i];
        num += v[0] * m[0] + v[1] * m[1];
        den += m[0] * m[0] + m[1] * m[1];
    }
    let amp = num / den;
    let rate_exact = 2.0 * nu * k * k;
    if sim.history.last().map(|h| h[0]) != Some(sim.time) {
        sim.history.push([sim.time, amp]);
    }
    // Least-squares slope of ln A against t.
    let pts: Vec<[f64; 2]> = sim
        .history
        .iter()
        .filter(|h| h[1] > 0.0)
        .map(|h| [h[0], h[1].ln()])
        .collect();
    let rate = crate::engine::diagnostics::fit_line(&pts).map_or(f64::NAN, |(_, b)| -b);
    let amp_exact = u0 * (-rate_exact * sim.time).exp();
    let mut cv = CaseValues::default();
    cv.measured.push("amplitude", amp);
    cv.measured.push("decay_rate", rate);
    cv.analytic.push("amplitude", amp_exact);
    cv.analytic.push("decay_rate", rate_exact);
    cv.errors.push("amplitude", amp / amp_exact - 1.0);
    cv.errors.push("decay_rate", rate / rate_exact - 1.0);

    cv
}

/// The first region of a given kind and its phase's density.
fn first_region(
    sim: &Simulation,
    pick: impl Fn(&crate::scene::Shape) -> bool,
) -> Option<&crate::scene::Region> {
    sim.scene().regions.iter().find(|r| pick(&r.shape))
}

fn drop_values(sim: &Simulation, r: &Record, radius: f64) -> CaseValues {
    let sigma = sim.scene().sigma().unwrap_or(0.0);
    let mut cv = CaseValues::default();
    let jump = r.get("pressure_jump").unwrap_or(f64::NAN);
    let area = r.get("liquid_area_contour").unwrap_or(f64::NAN);
    let exact_area = std::f64::consts::PI * radius * radius;
    let measured_radius =
        0.25 * (r.get("x_extent").unwrap_or(f64::NAN) + r.get("y_extent").unwrap_or(f64::NAN));
    cv.measured.push("radius", measured_radius);
    cv.analytic.push("pressure_jump", sigma / radius);
    cv.analytic.push("radius", radius);
    cv.analytic.push("liquid_area", exact_area);
    cv.errors
        .push("pressure_jump", jump / (sigma / radius) - 1.0);
    cv.errors.push("radius", measured_radius / radius - 1.0);
    cv.errors.push("liquid_area", area / exact_area - 1.0);
    cv.errors.push(
        "capillary_number",
        r.get("capillary_number").unwrap_or(f64::NAN),
    );
    cv
}

/// Static drop (Laplace law): p_in - p_out = sigma / R, v = 0 (CASES.md).
pub fn static_drop(sim: &Simulation, r: &Record) -> CaseValues {
    let radius = match first_region(sim, |s| matches!(s, crate::scene::Shape::Circle { .. }))
        .map(|r| &r.shape)
    {
        Some(crate::scene::Shape::Circle { radius, .. }) => *radius,
        _ => f64::NAN,
    };
    drop_values(sim, r, radius)
}

/// Square to circle: R = a / sqrt(pi), p jump sigma / R (CASES.md).
pub fn square_drop(sim: &Simulation, r: &Record) -> CaseValues {
    let side = match first_region(sim, |s| matches!(s, crate::scene::Shape::Rectangle { .. }))
        .map(|r| &r.shape)
    {
        Some(crate::scene::Shape::Rectangle { min, max }) => {
            ((max[0] - min[0]) * (max[1] - min[1])).sqrt()
        }
        _ => f64::NAN,
    };
    drop_values(sim, r, side / PI.sqrt())
}

/// Oscillating drop, mode 2 in 2D: omega^2 = 6 sigma / (R^3 (rho_i + rho_o)); the period is
/// measured from the quarter-period events (extrema and zero crossings) of the interface's
/// mode-2 amplitude a_2 / a_0 (`mode2_amplitude`: a least-squares fit of r(theta) to the
/// phi = 0 crossings). The particle moment sum (x - xc)^2 - (y - yc)^2 (`shape_moment`) was the
/// signal before: it also sees the particles rearranging inside the drop, which moved its
/// events by several per cent (R/dx 8: period +6.0 % from it, +19.0 % from the interface;
/// its errors did not fall with resolution, the interface's do).
pub fn oscillating_drop(sim: &mut Simulation, r: &Record) -> CaseValues {
    // The scene's numbers are read first (the scene is borrowed from `sim`, which the
    // interface measurement below needs mutably).
    let scene = sim.scene();
    let reg = drop_region(scene);
    let (radius, rho_i) = match reg {
        Some(reg) => {
            let rad = match &reg.shape {
                crate::scene::Shape::Circle { radius, .. } => *radius,
                crate::scene::Shape::Ellipse { radii, .. } => (radii[0] * radii[1]).sqrt(),
                _ => f64::NAN,
            };
            (
                rad,
                scene.phases[scene.phase_index(&reg.phase).unwrap_or(0)].density,
            )
        }
        None => (f64::NAN, f64::NAN),
    };
    let rho_o = scene.phases[0].density;
    let sigma = scene.sigma().unwrap_or(0.0);
    let omega = (6.0 * sigma / (radius.powi(3) * (rho_i + rho_o))).sqrt();
    let period_exact = 2.0 * PI / omega;
    let pts = crate::engine::diagnostics::zero_crossings(sim);
    let m = crate::engine::diagnostics::contour_mode(&pts, 2).unwrap_or(f64::NAN);
    if sim.history.last().map(|h| h[0]) != Some(sim.time) {
        sim.history.push([sim.time, m]);
    }
    let period = period_from_extrema(&sim.history);
    let mut cv = drop_values(sim, r, radius);
    cv.measured.push("mode2_amplitude", m);
    cv.measured.push("period", period);
    cv.analytic.push("period", period_exact);
    cv.errors.push("period", period / period_exact - 1.0);
    // The scene's own exact period: the viscous two-fluid mode, times the inertia the walls of a
    // closed square box centred on the drop add (normal_modes; each a small correction of the
    // other's, combined as a product).
    if sim.case_constants.is_none() {
        let scene = sim.scene();
        let c = oscillating_constants(
            scene,
            drop_region(scene),
            radius,
            rho_i,
            rho_o,
            sigma,
            period_exact,
        );
        sim.case_constants = Some(c);
    }
    for &(k, v) in sim.case_constants.iter().flatten() {
        cv.analytic.push(k, v);
        if k == "period_viscous_box" {
            cv.errors.push(k, period / v - 1.0);
        }
    }
    cv
}

/// The drop of an oscillating-drop scene: its first circle or ellipse region.
fn drop_region(scene: &crate::scene::Scene) -> Option<&crate::scene::Region> {
    scene.regions.iter().find(|r| {
        matches!(
            r.shape,
            crate::scene::Shape::Circle { .. } | crate::scene::Shape::Ellipse { .. }
        )
    })
}

/// The oscillating drop's exact values that depend on the scene alone: `period_viscous` and
/// `damping_rate` of the viscous two-fluid mode, and `period_viscous_box` = that period (the
/// inviscid one in the inviscid limit) times the inertia the walls of a closed square box
/// centred on the drop add (normal_modes; each a small correction of the other's, combined as
/// a product). An overdamped mode has no period: then none is reported. `period_inviscid` is
/// the inviscid unbounded period (s).
fn oscillating_constants(
    scene: &crate::scene::Scene,
    reg: Option<&crate::scene::Region>,
    radius: f64,
    rho_i: f64,
    rho_o: f64,
    sigma: f64,
    period_inviscid: f64,
) -> Vec<(&'static str, f64)> {
    let mut out = Vec::new();
    let idx = reg.and_then(|reg| scene.phase_index(&reg.phase));
    let mu_i = idx.map_or(f64::NAN, |k| scene.phases[k].viscosity);
    let mu_o = scene.phases[0].viscosity;
    let drop = normal_modes::TwoFluidDrop {
        radius,
        sigma,
        rho_in: rho_i,
        rho_out: rho_o,
        mu_in: mu_i,
        mu_out: mu_o,
    };
    let viscous = match normal_modes::viscous_mode(&drop, 2) {
        normal_modes::ViscousMode::Oscillating(m) => {
            out.push(("period_viscous", m.period));
            out.push(("damping_rate", m.damping_rate));
            Some(m.period)
        }
        normal_modes::ViscousMode::InviscidLimit => Some(period_inviscid),
        normal_modes::ViscousMode::NotFound => None,
    };
    let confined = centred_square_box(scene, reg)
        .and_then(|l| normal_modes::box_inertia_factor(radius, l, rho_i, rho_o));
    if let Some(tv) = viscous {
        out.push(("period_viscous_box", tv * confined.unwrap_or(1.0)));
    }
    out
}

/// Half-width of the domain when it is a square closed by walls on all four sides with the
/// region's centre at its centre (to 1e-6 of the width); None otherwise.
fn centred_square_box(
    scene: &crate::scene::Scene,
    reg: Option<&crate::scene::Region>,
) -> Option<f64> {
    let b = &scene.boundaries;
    let walls = [&b.x_min, &b.x_max, &b.y_min, &b.y_max]
        .iter()
        .all(|s| matches!(s, crate::scene::Boundary::Wall { .. }));
    let centre = match reg.map(|r| &r.shape) {
        Some(crate::scene::Shape::Circle { center, .. })
        | Some(crate::scene::Shape::Ellipse { center, .. }) => center.as_slice(),
        _ => return None,
    };
    let (lo, hi) = (scene.domain.min.as_slice(), scene.domain.max.as_slice());
    if centre.len() < 2 || lo.len() < 2 || hi.len() < 2 {
        return None;
    }
    let (wx, wy) = (hi[0] - lo[0], hi[1] - lo[1]);
    let tol = 1e-6 * wx.max(wy);
    let centred = (centre[0] - 0.5 * (lo[0] + hi[0])).abs() < tol
        && (centre[1] - 0.5 * (lo[1] + hi[1])).abs() < tol;
    (walls && centred && (wx - wy).abs() < tol).then_some(0.5 * wx)
}

/// Period of a signal oscillating about zero from its quarter-period events: zero crossings
/// (linear interpolation) and one extremum per half cycle (the largest |value| between two
/// crossings, refined by a parabola; not the first or the last sample). Crossings and extrema
/// are each spaced by T / 2, also in a damped signal e^{-gamma t} cos(omega t + c), whose extrema
/// come atan(gamma / omega) / omega before the midpoints of the crossings: so
/// T = 2 (sum of the spans of crossings and of extrema) / (number of intervals), each kind on
/// its own, and only with fewer than two of either kind T = 4 x the mean spacing of all events
/// (then biased by that shift: -17 % at gamma / omega = 0.3).
/// An event counts only where the signal is oscillating: the half cycles on both sides of a
/// crossing, and the half cycle of an extremum, reach a tenth of the starting |value| (so the
/// wiggles of an overdamped or decayed signal are no period). NaN with fewer than 2 events.
pub fn period_from_extrema(h: &[[f64; 2]]) -> f64 {
    if h.len() < 3 {
        return f64::NAN;
    }
    let floor = 0.1 * h[0][1].abs();
    // Half cycles: index ranges between sign changes (a change between k - 1 and k starts one at k).
    let mut starts = vec![0];
    for k in 1..h.len() {
        let (a, b) = (h[k - 1][1], h[k][1]);
        if a != 0.0 && a.signum() != b.signum() {
            starts.push(k);
        }
    }
    let ends: Vec<usize> = starts[1..].iter().copied().chain([h.len()]).collect();
    let peak: Vec<(usize, f64)> = starts
        .iter()
        .zip(&ends)
        .map(|(&s, &e)| {
            (s..e)
                .map(|k| (k, h[k][1].abs()))
                .fold((s, f64::NEG_INFINITY), |m, x| if x.1 > m.1 { x } else { m })
        })
        .collect();
    let mut crossings = Vec::new();
    for c in 1..starts.len() {
        if peak[c - 1].1 < floor || peak[c].1 < floor {
            continue;
        }
        let k = starts[c];
        let (a, b) = (h[k - 1], h[k]);
        crossings.push(a[0] + (b[0] - a[0]) * a[1] / (a[1] - b[1]));
    }
    let mut ext = Vec::new();
    for &(k, m) in &peak {
        if k == 0 || k + 1 >= h.len() || m < floor {
            continue;
        }
        // Vertex of the parabola through the three samples.
        let (a, b, c) = (h[k - 1], h[k], h[k + 1]);
        let (t0, t1, t2) = (a[0], b[0], c[0]);
        let den = (t0 - t1) * (t0 - t2) * (t1 - t2);
        let aa = (t2 * (b[1] - a[1]) + t1 * (a[1] - c[1]) + t0 * (c[1] - b[1])) / den;
        let bb =
            (t2 * t2 * (a[1] - b[1]) + t1 * t1 * (c[1] - a[1]) + t0 * t0 * (b[1] - c[1])) / den;
        let tv = if aa != 0.0 { -bb / (2.0 * aa) } else { t1 };
        ext.push(tv.clamp(t0, t2));
    }
    ext.sort_by(|a, b| a.total_cmp(b));
    let (mut span, mut intervals) = (0.0, 0usize);
    for ev in [&crossings, &ext] {
        if ev.len() >= 2 {
            span += ev[ev.len() - 1] - ev[0];
            intervals += ev.len() - 1;
        }
    }
    if intervals > 0 {
        return 2.0 * span / intervals as f64;
    }
    let mut all: Vec<f64> = crossings.into_iter().chain(ext).collect();
    if all.len() < 2 {
        return f64::NAN;
    }
    all.sort_by(|a, b| a.total_cmp(b));
    4.0 * (all[all.len() - 1] - all[0]) / (all.len() - 1) as f64
}

/// Rayleigh-Taylor: the interface mode amplitude a(t) (least-squares cosine fit of the phi = 0
/// crossings) against the linear theory. From rest, a(t) = a0 cosh(s t) for s^2 > 0 and
/// a0 cos(sqrt(-s^2) t) for s^2 < 0; the measured rate is acosh(a / a0) / t at the latest record
/// still in the linear regime (a < a0 + 0.1 / k), the exact one sqrt(A g k - sigma k^3 /
/// (rho_h + rho_l)) (NaN when the mode is stable: then `amplitude_growth` = max a / a0 - 1 is
/// what to watch).
pub fn rayleigh_taylor(sim: &mut Simulation) -> CaseValues {
    let scene = sim.scene();
    let (level, a0, lambda) = scene
        .regions
        .iter()
        .find_map(|r| match r.shape {
            crate::scene::Shape::Wave {
                level,
                amplitude,
                wavelength,
            } => Some((level, amplitude, wavelength)),
            _ => None,
        })
        .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let k = 2.0 * PI / lambda;
    let g = scene.gravity_vector().map(|g| -g[1]).unwrap_or(0.0);
    // Heavy above: phases[0] the background above the wave, the region's phase below.
    let rho_up = scene.phases[0].density;
    let rho_down = scene
        .regions
        .iter()
        .find(|r| matches!(r.shape, crate::scene::Shape::Wave { .. }))
        .and_then(|r| scene.phase_index(&r.phase))
        .map(|i| scene.phases[i].density)
        .unwrap_or(f64::NAN);
    let atwood = (rho_up - rho_down) / (rho_up + rho_down);
    let sigma = scene.sigma().unwrap_or(0.0);
    let s2 = atwood * g * k - sigma * k.powi(3) / (rho_up + rho_down);
    let pts = crate::engine::diagnostics::zero_crossings(sim);
    let (mut c, mut m) = (0.0, 0.0);
    let x0 = sim.domain.min[0];
    for p in &pts {
        let w = (k * (p[0] - x0)).cos();
        c += (p[1] - level) * w;
        m += w * w;
    }
    let amp = if m > 0.0 { c / m } else { f64::NAN };
    if sim.history.last().map(|h| h[0]) != Some(sim.time) {
        sim.history.push([sim.time, amp]);
    }
    let linear: Vec<[f64; 2]> = sim
        .history
        .iter()
        .copied()
        .filter(|h| h[0] > 0.0 && h[1].abs() < a0.abs() + 0.1 / k)
        .collect();
    let rate = linear
        .last()
        .map(|h| ((h[1] / a0).max(1.0)).acosh() / h[0])
        .unwrap_or(f64::NAN);
    let growth = sim
        .history
        .iter()
        .map(|h| h[1] / a0)
        .fold(f64::NEG_INFINITY, f64::max)
        - 1.0;
    let exact = if s2 > 0.0 { s2.sqrt() } else { f64::NAN };
    let mut cv = CaseValues::default();
    cv.measured.push("interface_amplitude", amp);
    cv.measured.push("growth_rate", rate);
    cv.measured.push("amplitude_growth", growth);
    cv.analytic.push("growth_rate", exact);
    cv.analytic.push("growth_rate_squared", s2);
    cv.errors.push("growth_rate", rate / exact - 1.0);
    cv.errors.push("amplitude_growth", growth);
    cv
}

/// The contact angle (degrees) of the wall at `side` (0 x_min, 1 x_max, 2 y_min, 3 y_max) as
/// seen from the non-background phases; 90 for neutral walls.
pub fn angle_of_side(scene: &crate::scene::Scene, side: usize) -> f64 {
    let theta = scene.contact_angle_deg(side);
    if scene.background_wets() {
        180.0 - theta
    } else {
        theta
    }
}

/// The 2D circular cap of area `area` (m^2 per unit depth) meeting a wall at `theta` (rad)
/// (CASES.md, sessile drop): R = sqrt(A / (theta - sin(theta) cos(theta))), base width
/// w = 2 R sin(theta), height H = R (1 - cos(theta)); returns (R, w, H).
pub fn circular_cap(area: f64, theta: f64) -> (f64, f64, f64) {
    let r = (area / (theta - theta.sin() * theta.cos())).sqrt();
    (r, 2.0 * r * theta.sin(), r * (1.0 - theta.cos()))
}

/// The diagnostics' drop-shape fit in record `r` (engine::drop_shape): the left and right
/// fitted angles (deg) and the column `third`, None unless all three are finite.
fn profile_fit(r: &Record, third: &str) -> Option<[f64; 3]> {
    let v = [
        "contact_angle_profile_left",
        "contact_angle_profile_right",
        third,
    ]
    .map(|k| r.get(k).unwrap_or(f64::NAN));
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// Sessile drop (CASES.md): the cap of the same area and the wall's angle; with gravity
/// towards the wall, the Young-Laplace shape of that area. Angle errors are in degrees
/// (absolute); width, height and area errors relative.
pub fn sessile_drop(sim: &mut Simulation, r: &Record) -> CaseValues {
    let scene = sim.scene();
    let d = sim.domain;
    let mut cv = CaseValues::default();
    let Some(crate::scene::Region {
        shape: crate::scene::Shape::Circle { center, radius },
        ..
    }) = first_region(sim, |s| matches!(s, crate::scene::Shape::Circle { .. }))
    else {
        return cv;
    };
    let (center, radius) = ([center[0], center[1]], *radius);
    // The wall the circle crosses (or nearest): signed distance from the centre into the box.
    let dist = [
        center[0] - d.min[0],
        d.max[0] - center[0],
        center[1] - d.min[1],
        d.max[1] - center[1],
    ];
    let side = (0..4)
        .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
        .unwrap_or(2);
    let c = dist[side].clamp(-radius, radius);
    let area = radius * radius * (-c / radius).acos() + c * (radius * radius - c * c).sqrt();
    let theta_deg = angle_of_side(scene, side);
    let theta = theta_deg.to_radians();
    let sigma = scene.sigma().unwrap_or(0.0);
    let (cap_r, mut width, mut height) = circular_cap(area, theta);
    // Gravity towards the wall: the Young-Laplace shape of the same area.
    let inward = [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]][side];
    if let Some(g) = scene.gravity_vector() {
        let gn = g[0] * inward[0] + g[1] * inward[1];
        let rho_l = scene.phases.get(1).map(|p| p.density).unwrap_or(0.0);
        let rho_g = scene.phases[0].density;
        let drho = rho_l - rho_g;
        if gn != 0.0 && drho != 0.0 && sigma > 0.0 {
            let lc2 = sigma / (drho * gn);
            if let Some([_, x, y]) = young_laplace_shape(area, lc2, theta, cap_r) {
                width = 2.0 * x;
                height = y;
            }
        }
    }
    let get = |k: &str| r.get(k).unwrap_or(f64::NAN);
    // Under gravity the drop is no circle: a circle fitted to its interface away from the wall
    // reads a smaller angle and a wider base than it has (Bond 1, 90 deg, R0/dx 10: 74 deg and
    // +7 % where the local angle reads 90.8 deg). The errors then take the angles of the
    // Young-Laplace profile fitted to each half (drop-shape analysis), the local angles (from
    // the normal at the contact line) reported beside them and taken where the fit finds no
    // profile; the width likewise (the fitted profile's, else the interface's own wall points).
    let shaped = scene.gravity_vector().is_some();
    // The diagnostics' fit (engine::drop_shape), for a drop heavier than the background.
    let fitted = profile_fit(r, "base_width_profile");
    let local = (
        get("contact_angle_local_left"),
        get("contact_angle_local_right"),
    );
    let (al, ar) = match (shaped, fitted) {
        (true, Some([fl, fr, _])) => {
            cv.errors
                .push("contact_angle_local_left", local.0 - theta_deg);
            cv.errors
                .push("contact_angle_local_right", local.1 - theta_deg);
            cv.errors
                .push("base_width_local", get("base_width_local") / width - 1.0);
            (fl, fr)
        }
        (true, None) => local,
        (false, _) => (get("contact_angle_left"), get("contact_angle_right")),
    };
    let measured_width = match (shaped, fitted) {
        (true, Some([_, _, w])) => w,
        (true, None) => get("base_width_local"),
        (false, _) => get("base_width"),
    };
    cv.analytic.push("contact_angle", theta_deg);
    cv.analytic.push("base_width", width);
    cv.analytic.push("height", height);
    cv.analytic.push("liquid_area", area);
    if scene.gravity_vector().is_none() {
        cv.analytic.push("pressure_jump", sigma / cap_r);
    }
    cv.errors.push("contact_angle_left", al - theta_deg);
    cv.errors.push("contact_angle_right", ar - theta_deg);
    cv.errors.push(
        "contact_angle_height_width",
        get("contact_angle_height_width") - theta_deg,
    );
    cv.errors.push("base_width", measured_width / width - 1.0);
    cv.errors.push("height", get("height") / height - 1.0);
    cv.errors
        .push("liquid_area", get("liquid_area_contour") / area - 1.0);
    // Time to equilibrium: the first output time from which both angles stayed within 1 deg
    // of theta (NaN while they are not within it).
    record_angle_error(sim, (al - theta_deg).abs().max((ar - theta_deg).abs()));
    let settled = sim
        .history
        .iter()
        .rposition(|h| h[1] > 1.0)
        .map_or(0, |k| k + 1);
    cv.measured.push(
        "time_to_within_1deg",
        sim.history.get(settled).map_or(f64::NAN, |h| h[0]),
    );
    cv
}

/// Keep (time, worse side's |contact-angle error| deg) of this record in the case history (an
/// undefined angle, a lost line, as infinite), once per output time; at the final record judge
/// whether the run settled (engine::quality::SETTLE_DEG), so its numbers are the equilibrium's.
fn record_angle_error(sim: &mut Simulation, worse: f64) {
    if sim.history.last().map(|h| h[0]) != Some(sim.time) {
        let e = if worse.is_finite() {
            worse
        } else {
            f64::INFINITY
        };
        sim.history.push([sim.time, e]);
    }
    if sim.finished() {
        sim.quality.check_settled(&sim.history);
    }
}

/// The meniscus depth between two vertical walls a gap w apart under gravity along -y (CASES.md,
/// the 2D first integral, [`gravity_depth`]). Returns (l_c^2, depth), None without gravity
/// along y.
fn container_gravity(scene: &crate::scene::Scene, w: f64, theta: f64) -> Option<(f64, f64)> {
    let lc2 = capillary_length_sq(scene)?;
    Some((lc2, gravity_depth(lc2.sqrt(), w, theta, 4000, 100)))
}

/// The wall angle (deg) whose exact profile under gravity ([`container_gravity`]) has depth
/// `depth` in a gap `w`: the container's counterpart of the cap angle from the depth without
/// gravity. The depth falls monotonically with theta; Illinois regula falsi on theta in
/// [0.5, 179.5] deg, with a cheaper quadrature (800 panels, 60 bisection steps: the round trip
/// theta -> depth -> theta within 1e-3 deg, unit test). None outside that range.
fn gravity_angle(lc2: f64, w: f64, depth: f64) -> Option<f64> {
    let lc = lc2.sqrt();
    let f = |t: f64| gravity_depth(lc, w, t, 800, 60) - depth;
    let (mut a, mut b) = (0.5f64.to_radians(), 179.5f64.to_radians());
    let (mut fa, mut fb) = (f(a), f(b));
    if !depth.is_finite() || fa < 0.0 || fb > 0.0 {
        return None;
    }
    let mut side = 0;
    for _ in 0..100 {
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = f(c);
        if fc.abs() < 1e-12 * lc || (b - a) < 1e-9 {
            return Some(c.to_degrees());
        }
        if fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    Some((0.5 * (a + b)).to_degrees())
}

/// Container (CASES.md): both side walls at theta; meniscus depth (contact height minus centre
/// height) d = W (1 - sin theta) / (2 cos theta) without gravity, [`container_gravity`] with it.
/// Angle errors in degrees, the depth error as a fraction of W (the measure); settled or
/// not judged as the sessile drop's ([`record_angle_error`]). The walls are the pair the
/// diagnostics read (x_min and x_max, or y_min and y_max); the depth is measured from the
/// liquid towards the other phase.
pub fn container(sim: &mut Simulation, r: &Record) -> CaseValues {
    let get = |k: &str| r.get(k).unwrap_or(f64::NAN);
    // The walls of the meniscus: x_min and x_max, or y_min and y_max (`contact_wall` 2).
    let axis = usize::from(get("contact_wall") == 2.0);
    let other = 1 - axis;
    let below = liquid_below(sim, other);
    // The diagnostics' fit of the exact profile of the gap (engine::drop_shape).
    let fitted = profile_fit(r, "meniscus_depth_profile");
    let scene = sim.scene();
    // Without gravity the meniscus is an arc, under gravity the first-integral profile.
    let d = sim.domain;
    let mut cv = CaseValues::default();
    let w = d.max[axis] - d.min[axis];
    let theta_deg = 0.5 * (angle_of_side(scene, 2 * axis) + angle_of_side(scene, 2 * axis + 1));
    let theta = theta_deg.to_radians();
    let mut depth = w * (1.0 - theta.sin()) / (2.0 * theta.cos());
    let gravity = container_gravity(scene, w, theta);
    if let Some((lc2, d_g)) = gravity {
        depth = d_g;
        // A wide box: the rise at a single wall, l_c sqrt(2 (1 - sin theta)).
        cv.analytic.push(
            "meniscus_rise_wide_box",
            theta.cos().signum() * (2.0 * lc2 * (1.0 - theta.sin())).sqrt(),
        );
    }
    // Contact height minus centre height, the contact heights where the interface itself meets
    // the walls (those of the fitted curve when that is not measurable), measured from the
    // liquid towards the other phase (CASES.md has the liquid in the lower part; a liquid
    // filling the upper part has its depth downwards).
    let (cl, cr) = match (get("contact_local_left"), get("contact_local_right")) {
        (l, r) if l.is_finite() && r.is_finite() => (l, r),
        _ => (get("contact_left"), get("contact_right")),
    };
    let measured = below * (0.5 * (cl + cr) - get("height"));
    cv.measured.push("meniscus_depth", measured);
    cv.analytic.push("contact_angle", theta_deg);
    cv.analytic.push("meniscus_depth", depth);
    if let (Some(sigma), None) = (scene.sigma(), scene.gravity_vector()) {
        cv.analytic
            .push("pressure_jump", 2.0 * sigma * theta.cos() / w);
    }
    // Under gravity the meniscus is no arc, so the one circle misreads its wall angles (Bond
    // 64, 60 deg, W/dx 32: 70.5 deg where the local angles read 60.3 / 59.0). The errors take
    // the angles of the exact profile fitted to each half (drop-shape analysis), with the
    // local angles reported beside them; the local angles where the fit has too few points.
    let (el, er) = match (&gravity, fitted) {
        (Some(_), Some([tl, tr, fit_depth])) => {
            if depth != 0.0 {
                cv.errors.push("meniscus_rise", fit_depth / depth - 1.0);
            }
            cv.errors.push(
                "contact_angle_local_left",
                get("contact_angle_local_left") - theta_deg,
            );
            cv.errors.push(
                "contact_angle_local_right",
                get("contact_angle_local_right") - theta_deg,
            );
            (tl - theta_deg, tr - theta_deg)
        }
        (Some(_), None) => (
            get("contact_angle_local_left") - theta_deg,
            get("contact_angle_local_right") - theta_deg,
        ),
        (None, _) => (
            get("contact_angle_left") - theta_deg,
            get("contact_angle_right") - theta_deg,
        ),
    };
    cv.errors.push("contact_angle_left", el);
    cv.errors.push("contact_angle_right", er);
    // The angle of the cap of chord W through the middle and the interface's own wall points,
    // tan((90 deg - theta) / 2) = 2 d / W (the container's height-width angle): without gravity
    // the meniscus is that cap, and it reads the exact arcs at 15 .. 165 deg within 0.5 deg
    // where the one circle reads 15 deg 1.4 deg high (test
    // contact_angles_and_depth_of_exact_container_arcs).
    // Under gravity the same reading through the exact profile: the wall angle whose profile
    // in this gap has the measured depth.
    let depth_angle = match gravity {
        Some((lc2, _)) => gravity_angle(lc2, w, measured).unwrap_or(f64::NAN),
        None => get("contact_angle_height_width"),
    };
    cv.errors
        .push("contact_angle_depth", depth_angle - theta_deg);
    cv.errors.push("meniscus_depth", (measured - depth) / w);
    // Under gravity the depth is the rise (or fall) at the walls, a few l_c wide whatever W:
    // a fraction of W says little there, so it is also measured against itself, through the
    // fitted profile (above) and through the contact heights read at the walls. The latter
    // are biased low where the curvature changes fast along the wall's 2 h (test
    // local_angles_and_rise_of_exact_menisci_under_gravity).
    if gravity.is_some() && depth != 0.0 {
        cv.errors
            .push("meniscus_rise_direct", measured / depth - 1.0);
        if fitted.is_none() {
            cv.errors.push("meniscus_rise", measured / depth - 1.0);
        }
    }
    record_angle_error(sim, el.abs().max(er.abs()));
    cv
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(bond_lc2: f64) -> crate::scene::Scene {
        // sigma = 1, drho = 1: l_c^2 = 1 / g.
        crate::scene::Scene::from_value(serde_json::json!({
            "domain": {"min": [0.0, 0.0], "max": [1.0, 1.0]},
            "spacing": 0.05,
            "phases": [{"name": "gas", "density": 1.0, "viscosity": 0.1},
                       {"name": "liquid", "density": 2.0, "viscosity": 0.1}],
            "surface_tension": 1.0,
            "gravity": [0.0, -1.0 / bond_lc2],
            "time": {"end": 1.0}
        }))
        .expect("scene")
    }

    #[test]
    fn the_angle_of_a_depth_under_gravity_inverts_the_depth() {
        for lc2 in [1.0f64, 0.01] {
            for deg in [5.0f64, 30.0, 60.0, 89.0, 91.0, 120.0, 165.0] {
                let (_, d) =
                    container_gravity(&scene(lc2), 1.0, deg.to_radians()).expect("gravity");
                let back = gravity_angle(lc2, 1.0, d).expect("an angle");
                assert!((back - deg).abs() < 1e-3, "lc2 {lc2}, {deg} deg: {back}");
            }
        }
        assert!(
            gravity_angle(0.01, 1.0, 1.0).is_none(),
            "a depth no angle gives"
        );
    }

    #[test]
    fn container_under_gravity_meets_both_limits() {
        for deg in [30.0f64, 60.0, 120.0] {
            let t = deg.to_radians();
            // Wide box (w = 40 l_c): the single-wall rise.
            let (lc2, d) = container_gravity(&scene(1.0), 40.0, t).expect("gravity");
            let wide = t.cos().signum() * (2.0 * lc2 * (1.0 - t.sin())).sqrt();
            assert!((d / wide - 1.0).abs() < 1e-6, "{deg}: {d} vs {wide}");
            // Narrow box (w = l_c / 100): the arc.
            let (_, d) = container_gravity(&scene(1.0), 0.01, t).expect("gravity");
            let arc = 0.01 * (1.0 - t.sin()) / (2.0 * t.cos());
            assert!((d / arc - 1.0).abs() < 1e-3, "{deg}: {d} vs {arc}");
        }
    }
}
