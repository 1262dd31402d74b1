//! Drop-shape analysis: the exact static interface shapes under gravity (CASES.md's 2D first
//! integrals: the sessile Young-Laplace profile and the meniscus between two vertical walls)
//! and their least-squares fits to an interface's points, which read the contact angles of a
//! drop or meniscus that gravity has made no circle (the way experimenters read sessile drops,
//! ADSA). The diagnostics fit them every output record under gravity; the validation cases
//! take the same shapes as their exact answers.

use std::f64::consts::PI;

/// The 2D sessile profile under gravity (CASES.md) marched by RK4 from the apex in arc-length
/// steps `ds`: dx/ds = cos(psi), dy/ds = sin(psi), dpsi/ds = 1/b + y / lc2 (y down from the
/// apex; lc2 = sigma / (drho g), negative for a pendant drop), with the state [x, y, psi, q],
/// q = -2 int y dx (the area is q + 2 x H at a depth H). It stops at the first step where
/// `until(state)` turns >= 0, stepped back to its zero (secant on the last step's length),
/// and returns that state;
/// `visit` sees every state from the apex on. None when `until` turns NaN (the caller's
/// abort), the state is not finite, the curvature vanishes or 400000 steps do not reach it.
fn laplace_march(
    b: f64,
    lc2: f64,
    ds: f64,
    until: impl Fn(&[f64; 4]) -> f64,
    mut visit: impl FnMut(&[f64; 4]),
) -> Option<[f64; 4]> {
    let f = |st: [f64; 4]| -> [f64; 4] {
        let (y, psi) = (st[1], st[2]);
        [
            psi.cos(),
            psi.sin(),
            1.0 / b + y / lc2,
            -2.0 * y * psi.cos(),
        ]
    };
    let add = |a: [f64; 4], k: [f64; 4], h: f64| {
        [
            a[0] + h * k[0],
            a[1] + h * k[1],
            a[2] + h * k[2],
            a[3] + h * k[3],
        ]
    };
    let rk4 = |st: [f64; 4], h: f64| -> [f64; 4] {
        let k1 = f(st);
        let k2 = f(add(st, k1, 0.5 * h));
        let k3 = f(add(st, k2, 0.5 * h));
        let k4 = f(add(st, k3, h));
        let mut out = st;
        for i in 0..4 {
            out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    };
    let mut st = [0.0f64; 4];
    visit(&st);
    let mut u = until(&st);
    for _ in 0..400_000 {
        if u.is_nan() {
            return None;
        }
        if u >= 0.0 {
            return Some(st);
        }
        let (prev, u_prev) = (st, u);
        st = rk4(prev, ds);
        u = until(&st);
        if u >= 0.0 {
            // Secant steps on the step length back to the zero of `until` (a linear
            // interpolation of the state read 150 deg 0.013 deg off at 200 steps a half-turn).
            let (mut s0, mut u0, mut s1, mut u1) = (0.0, u_prev, ds, u);
            for _ in 0..4 {
                if u1 == u0 {
                    break;
                }
                let s2 = (s1 - u1 * (s1 - s0) / (u1 - u0)).clamp(0.0, ds);
                st = rk4(prev, s2);
                (s0, u0, s1, u1) = (s1, u1, s2, until(&st));
                if u1.abs() < 1e-13 {
                    break;
                }
            }
            visit(&st);
            return Some(st);
        }
        if !st.iter().all(|v| v.is_finite()) || 1.0 / b + st[1] / lc2 <= 0.0 {
            return None;
        }
        visit(&st);
    }
    None
}

/// The 2D sessile shape under gravity (CASES.md, [`laplace_march`]) of apex radius `b` up to
/// psi = `theta` (rad): (half base, height, area).
fn young_laplace(b: f64, lc2: f64, theta: f64) -> Option<(f64, f64, f64)> {
    // Step: a 4000th of the apex arc b theta, or of 10 l_c for a flat puddle (b >> l_c), whose
    // edge turns over a capillary length (a step of b theta / 4000 there, 0.3 at Bond 10 and
    // 60 deg against l_c = 0.32, returned a negative height).
    let ds = ((b * theta).min(10.0 * lc2.sqrt()) / 4000.0).max(1e-12);
    let st = laplace_march(b, lc2, ds, |st| st[2] - theta, |_| {})?;
    Some((st[0], st[1], st[3] + 2.0 * st[0] * st[1]))
}

/// The sessile drop under gravity of area `area` (m^2 per unit depth) at angle `theta` (rad),
/// `lc2` = sigma / (drho g) > 0: its apex radius b (bisection on ln b, the area growing with b,
/// bracketed by `r_guess` 1e-3 .. 1e4), half base and height; None where no shape is found.
pub fn young_laplace_shape(area: f64, lc2: f64, theta: f64, r_guess: f64) -> Option<[f64; 3]> {
    let (mut lo, mut hi) = ((r_guess * 1e-3).ln(), (r_guess * 1e4).ln());
    let mut best = None;
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        match young_laplace(mid.exp(), lc2, theta) {
            Some((x, y, a)) => {
                best = Some([mid.exp(), x, y]);
                if a > area {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            None => hi = mid,
        }
    }
    best
}

/// The half-profile of the sessile drop under gravity of apex radius `b` from its apex down to
/// `depth` below it ([`laplace_march`], 200 steps over the shorter of b and l_c turning
/// half a circle): the points (distance from the axis, depth below the apex) and the angle psi
/// (rad) at `depth`, the contact angle of a wall there. None when the profile turns over
/// (psi > 180 deg) before it gets that deep.
pub fn young_laplace_profile(b: f64, lc2: f64, depth: f64) -> Option<(Vec<[f64; 2]>, f64)> {
    let ds = b.min(lc2.abs().sqrt()) * PI / 200.0;
    let mut pts = Vec::with_capacity(512);
    let end = laplace_march(
        b,
        lc2,
        ds.max(1e-12 * depth),
        |st| {
            if st[2] > PI {
                f64::NAN
            } else {
                st[1] - depth
            }
        },
        |st| pts.push([st[0], st[1]]),
    )?;
    Some((pts, end[2]))
}

/// A few Nelder-Mead steps (reflection 1, expansion 2, contraction and shrink 1/2) minimising
/// `f` from `x0` with initial simplex steps `step`: at most `evals` evaluations, or until the
/// simplex's values agree within `ftol`. Returns the best vertex and its value.
fn nelder_mead<const N: usize>(
    f: impl Fn(&[f64; N]) -> f64,
    x0: [f64; N],
    step: [f64; N],
    evals: usize,
    ftol: f64,
) -> ([f64; N], f64) {
    let mut simplex: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    simplex.push((x0, f(&x0)));
    for k in 0..N {
        let mut x = x0;
        x[k] += step[k];
        simplex.push((x, f(&x)));
    }
    let mut n_eval = N + 1;
    let along = |a: &[f64; N], b: &[f64; N], t: f64| -> [f64; N] {
        let mut x = *a;
        for k in 0..N {
            x[k] = a[k] + t * (b[k] - a[k]);
        }
        x
    };
    while n_eval < evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[N].1);
        if (worst - best).abs() <= ftol {
            break;
        }
        let mut c = [0.0; N];
        for v in &simplex[..N] {
            for k in 0..N {
                c[k] += v.0[k] / N as f64;
            }
        }
        let w = simplex[N].0;
        let r = along(&c, &w, -1.0);
        let fr = f(&r);
        n_eval += 1;
        if fr < best {
            let e = along(&c, &w, -2.0);
            let fe = f(&e);
            n_eval += 1;
            simplex[N] = if fe < fr { (e, fe) } else { (r, fr) };
        } else if fr < simplex[N - 1].1 {
            simplex[N] = (r, fr);
        } else {
            let k = along(&c, &w, 0.5);
            let fk = f(&k);
            n_eval += 1;
            if fk < worst {
                simplex[N] = (k, fk);
            } else {
                let x_best = simplex[0].0;
                for v in &mut simplex[1..] {
                    v.0 = along(&x_best, &v.0, 0.5);
                    v.1 = f(&v.0);
                }
                n_eval += N;
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

/// Squared distance of `p` to the polyline `curve`.
fn polyline_distance_sq(curve: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let mut best = f64::INFINITY;
    for s in curve.windows(2) {
        let (a, b) = (s[0], s[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (ex, ey) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
        best = best.min(ex * ex + ey * ey);
    }
    best
}

/// Drop-shape analysis (ADSA) of a sessile drop under gravity: the Young-Laplace profile
/// ([`young_laplace_profile`]) that fits the interface points `pts` = (t along the wall, s
/// above it) best in the least-squares normal distance (Nelder-Mead). First the whole drop,
/// its apex abscissa t_a, apex radius b and height H free (from `start` = [t_a, b, H]); then
/// each half (t below and above t_a) with t_a kept, b and H free. Returns, for the left and the
/// right half, [theta (deg), the contact point's t, H]; None with fewer than 5 points a half
/// or where no profile fits. The family is the exact answer's, as a circle is without gravity.
pub fn fit_young_laplace(lc2: f64, start: [f64; 3], pts: &[[f64; 2]]) -> Option<[[f64; 3]; 2]> {
    let [t0, b0, h0] = start;
    if !(b0 > 0.0 && h0 > 0.0 && lc2 > 0.0) {
        return None;
    }
    // Cost of profile (b, H) with apex abscissa ta over points on `side` (-1 left, +1 right,
    // 0 both); the profile's angle and half base with it.
    let cost = |ta: f64, b: f64, h: f64, side: f64| -> (f64, f64, f64) {
        let Some((curve, psi)) = (b > 0.0 && h > 0.0)
            .then(|| young_laplace_profile(b, lc2, h))
            .flatten()
        else {
            return (f64::INFINITY, f64::NAN, f64::NAN);
        };
        let mut c = 0.0;
        for p in pts {
            let dt = p[0] - ta;
            if dt * side < 0.0 {
                continue;
            }
            c += polyline_distance_sq(&curve, [dt.abs(), h - p[1]]);
        }
        let x_end = curve.last().map_or(f64::NAN, |q| q[0]);
        (c, psi, x_end)
    };
    let halves = [-1.0, 1.0].map(|s| pts.iter().filter(|p| (p[0] - t0) * s > 0.0).count());
    if halves.iter().any(|&n| n < 5) {
        return None;
    }
    let scale = h0.min(b0);
    let ([ta, lb, h], c) = nelder_mead(
        |x| cost(x[0], x[1].exp(), x[2], 0.0).0,
        [t0, b0.ln(), h0],
        [0.05 * scale, 0.2, 0.05 * h0],
        400,
        1e-14 * scale * scale,
    );
    if !c.is_finite() {
        return None;
    }
    let mut out = [[f64::NAN; 3]; 2];
    for (k, side) in [-1.0, 1.0].into_iter().enumerate() {
        let ([lbs, hs], cs) = nelder_mead(
            |x| cost(ta, x[0].exp(), x[1], side).0,
            [lb, h],
            [0.1, 0.02 * h],
            300,
            1e-14 * scale * scale,
        );
        if !cs.is_finite() {
            return None;
        }
        let (_, psi, x_end) = cost(ta, lbs.exp(), hs, side);
        out[k] = [psi.to_degrees(), ta + side * x_end, hs];
    }
    Some(out)
}

/// l_c^2 = sigma / (drho g) of a scene with gravity along -y and the heavier phase `phases[1]`;
/// None otherwise.
pub fn capillary_length_sq(scene: &crate::scene::Scene) -> Option<f64> {
    // G = (rho_1 - rho_0) g / sigma must point down (-y): a heavier drop under gravity along -y.
    let [gx, gy] = scene.capillary_gradient(1)?;
    if gx != 0.0 || gy >= 0.0 {
        return None;
    }
    Some(-1.0 / gy)
}

/// The meniscus depth between two vertical walls a gap `w` apart under gravity along -y
/// (CASES.md, the 2D first integral): with l_c the capillary length `lc`, psi the interface
/// inclination and a the distance of the mid-gap level above the level of zero curvature,
///     sigma (1 - cos psi) = (drho g / 2) ((y - y0)^2 - a^2),
///     w / 2 = l_c^2 int_0^psi_w cos(psi) / sqrt(a^2 + 2 l_c^2 (1 - cos psi)) dpsi,
/// psi_w = |90 deg - theta| ([`mid_gap_offset`] finds a, `panels` Simpson panels and `iters`
/// bisection steps on ln a); the depth (contact height minus mid-gap height) is
/// sign(cos theta) (sqrt(a^2 + 2 l_c^2 (1 - sin theta)) - a), `theta` in rad. For w >> l_c it
/// tends to the single-wall rise l_c sqrt(2 (1 - sin theta)), for l_c >> w to the arc's
/// w (1 - sin theta) / (2 cos theta).
pub fn gravity_depth(lc: f64, w: f64, theta: f64, panels: usize, iters: usize) -> f64 {
    let psi_w = (0.5 * PI - theta).abs();
    if psi_w < 1e-12 {
        return 0.0;
    }
    let a = mid_gap_offset(lc, w, psi_w, panels, iters);
    let d = (a * a + 2.0 * lc * lc * (1.0 - theta.sin())).sqrt() - a;
    theta.cos().signum() * d
}

/// The integrand of the half-gap in z, with u = sin(psi / 2) = (a / 2 l_c) sinh(z) capped at
/// the wall's u_w: (1 - 2 u^2) / sqrt(1 - u^2), and that u.
fn half_gap_integrand(lc: f64, a: f64, uw: f64, z: f64) -> (f64, f64) {
    let u = (a / (2.0 * lc) * z.sinh()).min(uw);
    ((1.0 - 2.0 * u * u) / (1.0 - u * u).sqrt(), u)
}

/// The mid-gap offset a of [`gravity_depth`]'s profile that meets the walls of a gap `w`
/// at inclination `psi_w`. With u = sin(psi / 2) = (a / 2 l_c) sinh(z) the half-gap integrand
/// is smooth even as a -> 0 (a wide box, where it nears 1 / psi):
///     w / 2 = l_c int_0^Z (1 - 2 u^2) / sqrt(1 - u^2) dz,  Z = asinh(2 l_c sin(psi_w / 2) / a)
/// (Simpson, `panels`); it falls as a grows, so `iters` bisection steps on ln a find it.
fn mid_gap_offset(lc: f64, w: f64, psi_w: f64, panels: usize, iters: usize) -> f64 {
    let uw = (0.5 * psi_w).sin();
    let half = |a: f64| -> f64 {
        let m = panels;
        let z_end = (2.0 * lc * uw / a).asinh();
        let hstep = z_end / m as f64;
        let f = |z: f64| half_gap_integrand(lc, a, uw, z).0;
        let mut s = f(0.0) + f(z_end);
        for k in 1..m {
            s += f(k as f64 * hstep) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        lc * s * hstep / 3.0
    };
    let (mut lo, mut hi) = ((1e-30 * lc).ln(), (1e6 * (lc + w)).ln());
    for _ in 0..iters {
        let mid = 0.5 * (lo + hi);
        if half(mid.exp()) > 0.5 * w {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// The exact profile of [`gravity_depth`] from mid-gap to a wall, `samples` + 1 points
/// (distance from mid-gap, height over mid-gap: up towards the wall for theta < 90 deg),
/// uniform in z (nearly so in the distance), rescaled to end at w / 2 exactly; `lc` the
/// capillary length, `theta` in rad.
pub fn gravity_profile(lc: f64, w: f64, theta: f64, samples: usize) -> Vec<[f64; 2]> {
    let psi_w = (0.5 * PI - theta).abs();
    if psi_w < 1e-9 {
        return vec![[0.0, 0.0], [0.5 * w, 0.0]];
    }
    let uw = (0.5 * psi_w).sin();
    let a = mid_gap_offset(lc, w, psi_w, 200, 45);
    let sign = theta.cos().signum();
    let z_end = (2.0 * lc * uw / a).asinh();
    let dz = z_end / samples as f64;
    let mut pts = Vec::with_capacity(samples + 1);
    pts.push([0.0, 0.0]);
    let mut x = 0.0;
    for k in 0..samples {
        let (z0, z1) = (k as f64 * dz, (k + 1) as f64 * dz);
        let f = |z: f64| half_gap_integrand(lc, a, uw, z).0;
        x += lc * dz / 6.0 * (f(z0) + 4.0 * f(0.5 * (z0 + z1)) + f(z1));
        let u = half_gap_integrand(lc, a, uw, z1).1;
        pts.push([x, sign * ((a * a + 4.0 * lc * lc * u * u).sqrt() - a)]);
    }
    let scale = 0.5 * w / x;
    for p in &mut pts {
        p[0] *= scale;
    }
    pts
}

/// Drop-shape analysis of one half of a meniscus under gravity: the angle theta (deg) of the
/// exact profile ([`gravity_profile`]) that fits interface points `pts` best (least squares
/// in height, the mid-gap level free: the mean residual), `xc` the mid-gap
/// abscissa. A scan of theta at 4 deg and a golden-section search about its best; None with
/// fewer than 5 points. The family is the exact answer's, as a circle is without gravity.
pub fn fit_gravity_profile(lc: f64, w: f64, xc: f64, pts: &[[f64; 2]]) -> Option<f64> {
    if pts.len() < 5 {
        return None;
    }
    let cost = |deg: f64| -> f64 {
        let prof = gravity_profile(lc, w, deg.to_radians(), 400);
        let res: Vec<f64> = pts
            .iter()
            .map(|p| {
                let s = (p[0] - xc).abs().min(0.5 * w);
                let k = prof.partition_point(|q| q[0] < s).clamp(1, prof.len() - 1);
                let (a, b) = (prof[k - 1], prof[k]);
                let t = (s - a[0]) / (b[0] - a[0]).max(1e-300);
                p[1] - (a[1] + t * (b[1] - a[1]))
            })
            .collect();
        let level = res.iter().sum::<f64>() / res.len() as f64;
        res.iter().map(|r| (r - level).powi(2)).sum::<f64>()
    };
    let (mut best, mut best_cost) = (1.0, f64::INFINITY);
    for k in 0..45 {
        let deg = 1.0 + 4.0 * k as f64;
        let c = cost(deg);
        if c < best_cost {
            (best, best_cost) = (deg, c);
        }
    }
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = ((best - 4.0).max(0.5), (best + 4.0).min(179.5));
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (cost(c), cost(d));
    for _ in 0..30 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = cost(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = cost(d);
        }
    }
    Some(0.5 * (a + b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn young_laplace_meets_the_first_integral_up_to_flat_puddles() {
        // CASES.md: 1 - cos(theta) = H / b + H^2 / (2 l_c^2), from a round cap (b ~ l_c) to a
        // puddle (b = 1e3 l_c: H -> 2 l_c sin(theta / 2)).
        for lc2 in [1.0f64, 0.1] {
            for deg in [30.0f64, 60.0, 120.0, 150.0] {
                let t = deg.to_radians();
                for b in [0.3, 1.0, 10.0, 1e3] {
                    let (x, h, area) = young_laplace(b, lc2, t).expect("a shape");
                    let res = 1.0 - t.cos() - (h / b + h * h / (2.0 * lc2));
                    assert!(res.abs() < 1e-5, "lc2 {lc2}, {deg} deg, b {b}: {res}");
                    assert!(x > 0.0 && h > 0.0 && area > 0.0, "{x} {h} {area}");
                }
            }
        }
    }

    #[test]
    fn the_gravity_profile_ends_at_the_wall_with_the_depth() {
        // The profile the drop-shape fit uses against the depth the errors use: the same
        // first integral by two quadratures (400 samples in z against 4000 Simpson panels).
        for lc in [1.0f64, 0.1] {
            for deg in [15.0f64, 30.0, 60.0, 120.0, 165.0] {
                let t = deg.to_radians();
                let prof = gravity_profile(lc, 1.0, t, 400);
                let end = prof[prof.len() - 1];
                let depth = gravity_depth(lc, 1.0, t, 4000, 100);
                assert!(
                    (end[0] - 0.5).abs() < 1e-12,
                    "{lc} {deg}: ends at {}",
                    end[0]
                );
                let rise = end[1];
                assert!(
                    (rise / depth - 1.0).abs() < 1e-4,
                    "lc {lc}, {deg} deg: {rise} vs {depth}"
                );
                // Monotone from mid-gap to the wall.
                assert!(prof
                    .windows(2)
                    .all(|p| p[1][0] > p[0][0] && t.cos().signum() * (p[1][1] - p[0][1]) >= 0.0));
            }
        }
    }
}
