//! Weighted least-squares operators on jittered clouds (METHOD.md 2).

use meniscus::engine::least_squares::{FitQuality, Stencils};
use meniscus::engine::neighbours::Neighbours;

use super::support::{cloud, orders, unit_box};

fn build(m: usize, jitter: f64) -> (Vec<[f64; 2]>, Neighbours, Stencils, f64) {
    let (x, _, _) = cloud(m, jitter, 7);
    let h = 3.0 / m as f64;
    let mut nb = Neighbours::default();
    nb.build(&unit_box(), &x, h);
    let mut st = Stencils::default();
    st.build(&nb, h);
    (x, nb, st, h)
}

#[test]
fn neighbour_lists_match_brute_force() {
    let (x, nb, _, h) = build(20, 0.3);
    for i in (0..x.len()).step_by(37) {
        let mut brute: Vec<u32> = (0..x.len())
            .filter(|&j| {
                let d = [x[j][0] - x[i][0], x[j][1] - x[i][1]];
                d[0] * d[0] + d[1] * d[1] <= h * h
            })
            .map(|j| j as u32)
            .collect();
        let mut got: Vec<u32> = nb.range(i).map(|e| nb.index[e]).collect();
        assert_eq!(got[0] as usize, i, "the particle itself comes first");
        brute.sort_unstable();
        got.sort_unstable();
        assert_eq!(brute, got, "neighbours of {i}");
    }
}

#[test]
fn operators_are_exact_for_quadratics_on_a_jittered_cloud() {
    let (x, nb, st, _) = build(16, 0.3);
    let f: Vec<f64> = x
        .iter()
        .map(|p| {
            1.0 + 2.0 * p[0] - 3.0 * p[1] + 0.5 * p[0] * p[0] + 1.5 * p[0] * p[1]
                - 2.0 * p[1] * p[1]
        })
        .collect();
    let n = x.len();
    let mut gx = vec![0.0; n];
    let mut gy = vec![0.0; n];
    let mut lap = vec![0.0; n];
    st.apply(&nb, 1, &f, &mut gx);
    st.apply(&nb, 2, &f, &mut gy);
    st.laplacian(&nb, &f, &mut lap);
    let mut worst: f64 = 0.0;
    for i in 0..n {
        assert_eq!(st.quality[i], FitQuality::Second);
        let p = x[i];
        worst = worst
            .max((gx[i] - (2.0 + p[0] + 1.5 * p[1])).abs())
            .max((gy[i] - (-3.0 + 1.5 * p[0] - 4.0 * p[1])).abs())
            .max((lap[i] - (1.0 - 4.0)).abs());
    }
    // Round-off only, boundary points (one-sided clouds) included.
    assert!(worst < 1e-9, "worst error {worst:e}");
}

/// Gradient O(h^2) and Laplacian at least O(h) for a smooth function on jittered clouds.
#[test]
fn gradient_and_laplacian_converge_with_the_expected_orders() {
    let f = |p: [f64; 2]| (2.0 * p[0]).sin() * (3.0 * p[1]).cos();
    let fx = |p: [f64; 2]| 2.0 * (2.0 * p[0]).cos() * (3.0 * p[1]).cos();
    let lapf = |p: [f64; 2]| -13.0 * f(p);
    let mut eg = Vec::new();
    let mut el = Vec::new();
    for m in [20, 40, 80] {
        let (x, nb, st, _) = build(m, 0.25);
        let vals: Vec<f64> = x.iter().map(|&p| f(p)).collect();
        let n = x.len();
        let mut g = vec![0.0; n];
        let mut l = vec![0.0; n];
        st.apply(&nb, 1, &vals, &mut g);
        st.laplacian(&nb, &vals, &mut l);
        // Interior points at least h from the boundary (full clouds).
        let h = 3.0 / m as f64;
        // RMS over interior points at least h from the boundary (full clouds).
        let (mut a, mut b, mut k) = (0.0f64, 0.0f64, 0usize);
        for i in 0..n {
            let p = x[i];
            if p[0] < h || p[0] > 1.0 - h || p[1] < h || p[1] > 1.0 - h {
                continue;
            }
            a += (g[i] - fx(p)).powi(2);
            b += (l[i] - lapf(p)).powi(2);
            k += 1;
        }
        eg.push((a / k as f64).sqrt());
        el.push((b / k as f64).sqrt());
    }
    let og = orders(&eg);
    let ol = orders(&el);
    eprintln!("gradient errors {eg:?} orders {og:?}; laplacian errors {el:?} orders {ol:?}");
    assert!(og[0] > 1.6 && og[1] > 1.8, "gradient orders {og:?}");
    assert!(ol.iter().all(|&o| o > 0.9), "laplacian orders {ol:?}");
    assert!(eg[2] < 1e-3 && el[2] < 0.1, "finest errors {eg:?} {el:?}");
}

#[test]
fn an_ill_conditioned_cloud_falls_back_and_says_so() {
    // Points on one line: no second-order (nor y-gradient) fit exists.
    let x: Vec<[f64; 2]> = (0..10).map(|i| [0.1 * i as f64, 0.5]).collect();
    let mut nb = Neighbours::default();
    nb.build(&unit_box(), &x, 0.35);
    let mut st = Stencils::default();
    st.build(&nb, 0.35);
    assert!(st.quality.iter().all(|q| *q != FitQuality::Second));
    assert!(st.fallbacks() == x.len());
    for c in &st.coef {
        assert!(c.iter().all(|v| v.is_finite()), "no garbage: {c:?}");
    }
}

/// Particle management: a close pair is merged, a hole is filled with least-squares values
/// (exact for a linear field), and nothing happens on a regular lattice.
#[test]
fn particle_management_merges_pairs_and_fills_holes() {
    use meniscus::engine::management::manage;
    use meniscus::engine::particles::Particles;
    let m = 20;
    let (mut x, _, _) = cloud(m, 0.0, 1);
    let h = 3.0 / m as f64;
    let dx = 1.0 / m as f64;
    let lin = |p: [f64; 2]| 2.0 + 3.0 * p[0] - p[1];
    let build = |x: &Vec<[f64; 2]>| {
        let n = x.len();
        Particles {
            x: x.clone(),
            v: x.iter().map(|&p| [lin(p), 0.0]).collect(),
            p: x.iter().map(|&p| lin(p)).collect(),
            phase: vec![0; n],
            phi: vec![0.0; n],
            n_wall: 0,
            wall_normal: vec![],
            wall_bc: vec![],
        }
    };
    let run = |parts: &mut Particles| {
        let mut nb = Neighbours::default();
        nb.build(&unit_box(), &parts.x, h);
        let mut st = Stencils::default();
        st.build(&nb, h);
        manage(parts, &nb, &st, &unit_box(), h, 0.5 * dx)
    };
    let mut regular = build(&x);
    let s = run(&mut regular);
    assert_eq!(
        (s.filled, s.merged),
        (0, 0),
        "a regular lattice needs nothing"
    );
    // Open a hole: remove the 3x3 block around the centre; add a close pair elsewhere.
    let centre = [0.5, 0.5];
    x.retain(|p| (p[0] - centre[0]).abs() > 1.5 * dx || (p[1] - centre[1]).abs() > 1.5 * dx);
    x.push([0.25 + 0.05 * dx, 0.25]);
    let n0 = x.len();
    let mut parts = build(&x);
    let s = run(&mut parts);
    assert_eq!(s.merged, 1, "the close pair");
    assert!(s.filled >= 1, "the hole");
    assert_eq!(parts.len(), n0 - 1 + s.filled);
    for i in n0 - 1..parts.len() {
        let p = parts.x[i];
        assert!(
            (p[0] - 0.5).abs() < 2.0 * dx && (p[1] - 0.5).abs() < 2.0 * dx,
            "filled at {p:?}"
        );
        assert!(
            (parts.p[i] - lin(p)).abs() < 1e-9,
            "LS value exact for a linear field"
        );
        assert!((parts.v[i][0] - lin(p)).abs() < 1e-9);
    }
}

#[test]
fn a_nested_dissection_lu_solves_the_pressure_system_as_colamd_does() {
    use meniscus::engine::linear_solver::{gmres, Precision, SparseLu};
    use meniscus::engine::ordering::nested_dissection;
    let scene = super::support::preset("static-drop", &[("resolution", "12")]);
    let sim = meniscus::Simulation::new(&scene).unwrap();
    let (a, b) = sim.pressure_system();
    let order = nested_dissection(a, &sim.parts.x);
    let nd = SparseLu::with_order(a, &order, Precision::Double).unwrap();
    let colamd = SparseLu::new(a).unwrap();
    for lu in [&nd, &colamd] {
        let mut x = vec![0.0; a.n];
        let s = gmres(a, b, &mut x, lu, 30, 1e-12, 0.0, 50).unwrap();
        // An exact factorisation of the matrix itself: one iteration (measured: 1 for both).
        assert!(s.iterations <= 1 && s.residual < 1e-12, "{s:?}");
    }
    // f32 factors (the engine's choice from 2e4 unknowns): the f64 iteration still reaches
    // 1e-12, in a few more iterations.
    let single = SparseLu::with_order(a, &order, Precision::Single).unwrap();
    assert_eq!(single.precision(), Precision::Single);
    let mut x = vec![0.0; a.n];
    let s = gmres(a, b, &mut x, &single, 30, 1e-12, 0.0, 50).unwrap();
    assert!(s.iterations <= 8 && s.residual < 1e-12, "{s:?}");
    // An order that is not a permutation is refused, not factored.
    let mut bad = order.clone();
    bad[0] = bad[1];
    assert!(SparseLu::with_order(a, &bad, Precision::Double).is_err());
    assert!(SparseLu::with_order(a, &order[1..], Precision::Double).is_err());
}

#[test]
fn a_system_too_ill_conditioned_for_single_precision_factors_falls_back_to_double() {
    use meniscus::engine::linear_solver::{PcKind, Precision, SystemSolver, NESTED_DISSECTION_MIN};
    use meniscus::engine::sparse::Csr;
    // 2 x 2 blocks [-1, -1; -1, -(1 + 1e-9)]: regular in f64 (determinant -1e-9), singular once
    // rounded to f32, so the single-precision LU the solver tries first cannot serve.
    let blocks = NESTED_DISSECTION_MIN / 2;
    let mut a = Csr::default();
    a.clear(2 * blocks);
    let mut points = Vec::with_capacity(2 * blocks);
    for k in 0..blocks {
        let (i, j) = (2 * k as u32, 2 * k as u32 + 1);
        a.push_row(&mut [(i, -1.0), (j, -1.0)]);
        a.push_row(&mut [(i, -1.0), (j, -(1.0 + 1e-9))]);
        let p = [(k % 100) as f64, (k / 100) as f64];
        points.push(p);
        points.push([p[0] + 0.5, p[1]]);
    }
    // x = (1, 2) in every block.
    let mut b = vec![0.0; 2 * blocks];
    for k in 0..blocks {
        b[2 * k] = -3.0;
        b[2 * k + 1] = -(1.0 + 2.0 * (1.0 + 1e-9));
    }
    let mut solver = SystemSolver::new(PcKind::Lu, 1e-10);
    assert_eq!(solver.precision, Precision::Single);
    let mut x = vec![0.0; 2 * blocks];
    let s = solver.solve(&a, &b, &mut x, 0.0, Some(&points)).unwrap();
    assert_eq!(solver.precision, Precision::Double, "{s:?}");
    for k in 0..blocks {
        assert!((x[2 * k] - 1.0).abs() < 1e-4 && (x[2 * k + 1] - 2.0).abs() < 1e-4);
    }
}

/// One incremental viscous predictor (mu = 0, so v* is the start velocity) on a jittered cloud
/// with a filter fraction `eps`: the particle-scale noise's rms left (of the noise given) and
/// the worst change of the smooth part, over particles at least h from the box's edges.
fn filtered_predictor(m: usize, eps: f64, noise: f64) -> (f64, f64) {
    use meniscus::engine::particles::{Particles, SplitMix};
    use meniscus::engine::viscous::{Viscous, ViscousInput};
    let (x, nb, st, h) = build(m, 0.3);
    let n = x.len();
    let tau = 2.0 * std::f64::consts::PI;
    let smooth: Vec<[f64; 2]> = x
        .iter()
        .map(|p| {
            [
                (tau * p[0]).sin() * (tau * p[1]).cos(),
                -(tau * p[0]).cos() * (tau * p[1]).sin(),
            ]
        })
        .collect();
    let mut rng = SplitMix::new(3);
    let eta: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            [
                noise * (2.0 * rng.next_f64() - 1.0),
                noise * (2.0 * rng.next_f64() - 1.0),
            ]
        })
        .collect();
    let v: Vec<[f64; 2]> = smooth
        .iter()
        .zip(&eta)
        .map(|(s, e)| [s[0] + e[0], s[1] + e[1]])
        .collect();
    let parts = Particles {
        x: x.clone(),
        v: v.clone(),
        p: vec![0.0; n],
        phase: vec![0; n],
        phi: vec![0.0; n],
        n_wall: 0,
        wall_normal: Vec::new(),
        wall_bc: Vec::new(),
    };
    let (rho, mu) = (vec![1.0; n], vec![0.0; n]);
    let inp = ViscousInput {
        nb: &nb,
        st: &st,
        parts: &parts,
        rho: &rho,
        mu: &mu,
        grad_mu: None,
        rhs: &v,
        dt: 1e-3,
        incremental: true,
        filter: eps,
    };
    let mut vstar = vec![[0.0; 2]; n];
    Viscous::new(1e-12)
        .solve(&inp, &mut vstar)
        .expect("viscous solve");
    let interior = |p: &[f64; 2]| p.iter().all(|c| *c > h && *c < 1.0 - h);
    let (mut e2, mut left2, mut smooth_err, mut count) = (0.0, 0.0, 0.0f64, 0usize);
    for i in (0..n).filter(|&i| interior(&x[i])) {
        for c in 0..2 {
            e2 += eta[i][c] * eta[i][c];
            let d = vstar[i][c] - smooth[i][c];
            left2 += d * d;
            if noise == 0.0 {
                smooth_err = smooth_err.max(d.abs());
            }
        }
        count += 1;
    }
    assert!(count > 0);
    let left = if e2 > 0.0 { (left2 / e2).sqrt() } else { 0.0 };
    (left, smooth_err)
}

#[test]
fn the_velocity_filter_removes_particle_scale_noise_and_keeps_a_resolved_field() {
    // `scheme.velocity_filter`: v <- v - eps (v - Q v), Q v the value of the local quadratic
    // fit, before an incremental predictor. Uniform noise of 0.1 on a Taylor-Green field, 32
    // across, jitter 0.3 dx, h = 3 dx.
    let (off, _) = filtered_predictor(32, 0.0, 0.1);
    let (half, _) = filtered_predictor(32, 0.5, 0.1);
    let (full, _) = filtered_predictor(32, 1.0, 0.1);
    // The resolved field alone: the filter's change is its quadratic fit's misfit, O(h^3).
    let (_, s16) = filtered_predictor(16, 1.0, 0.0);
    let (_, s32) = filtered_predictor(32, 1.0, 0.0);
    let order = (s16 / s32).log2();
    eprintln!(
        "velocity filter: noise left {off:.4} / {half:.4} / {full:.4} at eps 0 / 0.5 / 1; \
         smooth field changed by {s16:.3e} / {s32:.3e} at 16 / 32 across (order {order:.2})"
    );
    assert!((off - 1.0).abs() < 1e-9, "no filter: noise left {off}");
    // Measured: 0.8404 / 0.7064 (the fit passes the neighbours' share of white noise), and
    // 4.66e-3 / 6.85e-4, order 2.77.
    assert!(half < 0.845 && full < 0.71, "noise left {half} / {full}");
    assert!(
        s32 < 7e-4 && order > 2.7,
        "smooth change {s32}, order {order}"
    );
}
