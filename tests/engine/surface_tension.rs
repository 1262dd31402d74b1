//! Surface tension (METHOD.md 5, 5a-5c): static drops at density ratios 1, 10, 1000, convergence
//! with resolution, the textbook curvature for comparison.

use meniscus::engine::run::Status;
use meniscus::engine::simulation::stage;

use super::support::{error_of, preset, run_scene};

fn drop(sets: &[(&str, &str)]) -> (f64, f64, f64) {
    let (s, _, _) = run_scene(&preset("static-drop", sets));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    assert!(s.stages.contains(&stage::SURFACE_TENSION) && !s.stages.contains(&stage::GRAVITY));
    let (dp, ca, area) = (
        error_of(&s, "pressure_jump"),
        error_of(&s, "capillary_number"),
        error_of(&s, "liquid_area"),
    );
    eprintln!("static drop {sets:?}: pressure jump {dp:+.3e}, Ca {ca:.2e}, area {area:+.2e}");
    (dp, ca, area)
}

#[test]
fn static_drop_density_ratio_1() {
    // Targets: jump within 1 % at R/dx = 20 (goal 0.3 % at 12.5), Ca < 1e-4 after 10 viscous
    // times. Measured at R/dx = 10: +0.09 %, Ca 5.8e-6.
    let (dp, ca, area) = drop(&[]);
    assert!(dp.abs() < 3e-3, "pressure jump error {dp}");
    assert!(ca < 2e-5, "Ca {ca:e}");
    assert!(area.abs() < 5e-3, "area {area}");
}

#[test]
fn static_drop_density_ratio_10() {
    let (dp, ca, _) = drop(&[("density_out", "0.1")]);
    assert!(dp.abs() < 3e-3, "pressure jump error {dp}");
    assert!(ca < 5e-5, "Ca {ca:e}");
}

#[test]
fn static_drop_density_ratio_1000() {
    // Measured +0.08 %, Ca 1.7e-5 (air-like outer density, equal dynamic viscosity).
    let (dp, ca, _) = drop(&[("density_out", "0.001")]);
    assert!(dp.abs() < 3e-3, "pressure jump error {dp}");
    assert!(ca < 5e-5, "Ca {ca:e}");
}

#[test]
fn the_phase_colour_holds_a_static_drop_as_the_shepard_colour_does() {
    // `scheme.colour` "phase": F = sigma kappa G c with c each particle's own 0/1 phase is as
    // much a discrete gradient as with the Shepard colour, so the compatible projection balances
    // it. Measured at R/dx 10: +0.067 %, Ca 6e-6 (Shepard +0.053 %, 5e-6); ratio 1000: +0.072 %,
    // Ca 1.1e-5 (Shepard +0.063 %, 1.2e-5).
    let phase = ("scheme.colour", "\"phase\"");
    let (dp, ca, area) = drop(&[phase]);
    assert!(dp.abs() < 1e-3, "pressure jump error {dp}");
    assert!(ca < 1e-5, "Ca {ca:e}");
    assert!(area.abs() < 3e-3, "area {area}");
    let (dp, ca, _) = drop(&[phase, ("density_out", "0.001")]);
    assert!(dp.abs() < 1e-3, "ratio 1000: pressure jump error {dp}");
    assert!(ca < 2e-5, "ratio 1000: Ca {ca:e}");
}

/// Density ratio 1000 and gas viscosity 0.02 of the liquid's (METHOD.md 5c), La = 12000 on the
/// drop.
const WATER_AIR: [(&str, &str); 4] = [
    ("density_in", "1000"),
    ("density_out", "1"),
    ("viscosity_in", "0.1443"),
    ("viscosity_out", "0.002887"),
];

#[test]
fn static_drop_water_air_ratios() {
    // Density ratio 1000 and gas viscosity 0.02 of the liquid's (METHOD.md 5c, the stiff case),
    // La = 12000 on the drop. Measured at R/dx = 10: +0.075 %, Ca 2.4e-5 after 10 viscous times
    // (R/dx = 14: -0.026 %, Ca 2.4e-5 after 4; at R/dx = 20 the filtered viscous form grows a
    // spurious current, the incremental one holds Ca 5.6e-5: issue note).
    let (dp, ca, area) = drop(&WATER_AIR);
    assert!(dp.abs() < 2e-3, "pressure jump error {dp}");
    assert!(ca < 4e-5, "Ca {ca:e}");
    assert!(area.abs() < 5e-3, "area {area}");
}

#[test]
fn static_drops_at_r_dx_20_hold_with_the_stabilised_projection() {
    // The preset solves the velocity part of the pressure with (1 - tau) D S G + tau lap, tau =
    // 0.01 (`scheme.pressure_stabilisation`), the body-force part with D S G. Without it, at
    // R/dx = 20 the filtered viscous rows and the compatible projection amplified an isolated
    // particle-scale mode of the jittered cloud (linear step map: |lambda| = 1.142 at one spot,
    // bench/studies/projection_spectrum.py): equal densities Ca 1.06e-3, jump -0.26 % after 10
    // viscous times; water/air-like Ca 3.2e-3, jump -0.49 %. Measured with it: Ca 2.6e-6, jump
    // +1.7e-4; water/air-like Ca 1.3e-5, jump +1.6e-5.
    let (dp, ca, area) = drop(&[("resolution", "20")]);
    assert!(dp.abs() < 5e-4, "pressure jump error {dp}");
    assert!(ca < 1e-5, "Ca {ca:e}");
    assert!(area.abs() < 1e-3, "area {area}");
    let (dp, ca, _) = drop(&[&[("resolution", "20")][..], &WATER_AIR[..]].concat());
    assert!(dp.abs() < 2e-4, "water/air-like: pressure jump error {dp}");
    assert!(ca < 4e-5, "water/air-like: Ca {ca:e}");
}

#[test]
fn static_drop_error_falls_with_resolution() {
    let (e10, _, _) = drop(&[("viscous_times", "4")]);
    let (e20, ca20, _) = drop(&[("viscous_times", "4"), ("resolution", "20")]);
    let order = (e10.abs() / e20.abs()).log2();
    eprintln!("pressure jump order 10 -> 20: {order:.2}");
    assert!(e20.abs() < 0.6 * e10.abs(), "{e10} -> {e20}");
    assert!(e20.abs() < 1e-3 && ca20 < 1e-4);
}

#[test]
fn textbook_colour_curvature_is_much_worse() {
    // METHOD.md 5a: -div n of the smoothed colour does not converge on particles.
    let (dp_c, ca_c, _) = drop(&[("viscous_times", "4"), ("scheme.curvature", "\"colour\"")]);
    let (dp, ca, _) = drop(&[("viscous_times", "4")]);
    assert!(
        dp_c.abs() > 10.0 * dp.abs(),
        "colour {dp_c} vs level set {dp}"
    );
    assert!(ca_c > 10.0 * ca, "colour Ca {ca_c:e} vs {ca:e}");
}

#[test]
fn square_drop_relaxes_to_the_circle_of_the_same_area() {
    // Targets: radius within 1 % of a / sqrt(pi), pressure jump within 2 %.
    let (s, _, _) = run_scene(&preset("square-drop", &[("end", "0.4")]));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let (r, dp, area) = (
        error_of(&s, "radius"),
        error_of(&s, "pressure_jump"),
        error_of(&s, "liquid_area"),
    );
    eprintln!("square drop: radius {r:+.2e}, pressure jump {dp:+.2e}, area {area:+.2e}");
    assert!(r.abs() < 0.01, "radius error {r}");
    assert!(dp.abs() < 0.02, "pressure jump error {dp}");
    assert!(area.abs() < 0.01, "area error {area}");
}

#[test]
fn contour_mode_recovers_a_mode_2_amplitude_off_centre() {
    use meniscus::engine::diagnostics::contour_mode;
    // r = R (1 + eps cos 2 theta) about (0.3, -0.2), unevenly spaced angles (as crossings are).
    let (r0, eps) = (0.2, 0.05);
    let pts: Vec<[f64; 2]> = (0..97)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * (k as f64 + 0.3 * (k as f64).sin()) / 97.0;
            let r = r0 * (1.0 + eps * (2.0 * t).cos());
            [0.3 + r * t.cos(), -0.2 + r * t.sin()]
        })
        .collect();
    let a = contour_mode(&pts, 2).expect("fit");
    assert!((a - eps).abs() < 2e-3 * eps, "a2 / a0 = {a}, exact {eps}");
    assert!(contour_mode(&pts[..5], 2).is_none());
}

#[test]
fn period_from_quarter_period_events_ignores_wiggles() {
    use meniscus::cases::period_from_extrema;
    let t_exact = 0.37;
    let w = 2.0 * std::f64::consts::PI / t_exact;
    // 1.1 periods of a cosine, 40 samples per period.
    let osc: Vec<[f64; 2]> = (0..45)
        .map(|k| {
            let t = k as f64 * t_exact / 40.0;
            [t, 0.05 * (w * t).cos()]
        })
        .collect();
    let p = period_from_extrema(&osc);
    assert!(
        (p / t_exact - 1.0).abs() < 2e-3,
        "period {p}, exact {t_exact}"
    );
    // A strongly damped cosine (gamma / omega = 0.3, the Morris start's nu = 0.05 gives 0.32),
    // 2 periods: its extrema come 0.046 T early, the crossings do not; the mean spacing of
    // all events read 0.94 T, each kind on its own reads T.
    let g = 0.3 * w;
    let damped: Vec<[f64; 2]> = (0..81)
        .map(|k| {
            let t = k as f64 * t_exact / 40.0;
            [t, 0.05 * (-g * t).exp() * (w * t).cos()]
        })
        .collect();
    let p = period_from_extrema(&damped);
    assert!(
        (p / t_exact - 1.0).abs() < 2e-3,
        "damped: period {p}, exact {t_exact}"
    );
    // An overdamped (creeping) decay with sample-scale wiggles has no period.
    let creep: Vec<[f64; 2]> = (0..45)
        .map(|k| {
            let t = k as f64 * 0.01;
            [
                t,
                0.05 * (1.0 - 0.1 * t) + if k % 7 == 3 { 2e-5 } else { 0.0 },
            ]
        })
        .collect();
    assert!(period_from_extrema(&creep).is_nan());
}

#[test]
fn oscillating_drop_period_at_density_ratios_1_and_100() {
    // Target: within 2 % of the exact 2D period, at density ratios 1 and 100 (the inviscid
    // formula of CASES.md, and the scene's own: the viscous mode in the 5 R box). The
    // preset uses the incremental viscous form (the filtered default damps resolved motion: TGV at
    // nu = 2e-3 decays 58x too fast over 260 steps) with particle shifting 0.1 (without it the
    // drop blew up at R/dx = 12 and at ratio 100), and phi relaxed towards a distance every step
    // (`reinit_relaxation` 0.1): the default, a full re-initialisation when |grad phi| drifts
    // by 0.15, stiffened the restoring force at once and pumped energy into the mode (second
    // kinetic-energy peak / first: 1.50 / 1.39 / 1.17 at R/dx 8 / 10 / 12). The period comes
    // from the interface's mode-2 amplitude (`contour_mode` of the phi = 0 crossings). Measured
    // over 1.1 periods, nu = 1e-3, ratio 1: R/dx = 8 / 10 / 12: +14.9 / +11.5 / +10.0 % (full
    // re-initialisation: +19.0 / +13.8 / +11.6, and R/dx 15 / 20: +9.0 / +6.9 %), energy-peak
    // ratio 0.93 / 0.98 / 0.98. First order, proportional to the neighbour radius (R/dx = 10,
    // full re-initialisation, h = 2.5 / 3 / 3.5 dx: +11.6 / +13.8 / +17.4 %): the tangential
    // velocity, which jumps across the inviscid interface, is smeared over the +-h stencil
    // (added inertia). Ratio 100, R/dx = 10: +4.6 % (full: +4.2 %). Session 19: the force on
    // each particle's own phase (`scheme.colour` "phase", not the Shepard colour's second
    // smoothing over h) and the velocity filter 0.3 (the preset's now): R/dx 8 / 10 / 12
    // +11.7 / +9.3 / +7.9 % (against the scene's exact period +8.1 / +5.7 / +4.4 %, Shepard
    // +11.0 / +7.8 / +6.5), ratio 100 at R/dx 10 +2.1 % (+2.0 % against its exact period),
    // energy-peak ratio 0.86 / 0.95 / 0.93. This asserts today's figures, the order and the
    // energy.
    let run = |rho_out: &str, res: &str| {
        let (s, rec, _) = run_scene(&preset(
            "oscillating-drop",
            &[
                ("v0", "0"),
                ("amplitude", "0.05"),
                ("periods", "1.1"),
                ("kinematic_viscosity", "0.001"),
                ("density_out", rho_out),
                ("resolution", res),
            ],
        ));
        assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
        let t = error_of(&s, "period");
        // The scene's own exact period (cases::normal_modes): the viscous two-fluid mode times
        // the inertia the 5 R box adds, against the inviscid unbounded one: +3.39 % at ratio 1
        // (viscous +2.61 %, box +0.76 %), +0.11 % at ratio 100.
        let a = s.analytic.as_ref().expect("analytic");
        let exact = a.get("period_viscous_box").expect("scene's exact period");
        let shift = exact / a.get("period").expect("period") - 1.0;
        let want = if rho_out == "1" { 0.0339 } else { 0.0011 };
        assert!((shift - want).abs() < 2e-4, "exact period shift {shift}");
        let tv = error_of(&s, "period_viscous_box");
        assert!(
            ((1.0 + t) / (1.0 + shift) - 1.0 - tv).abs() < 1e-12,
            "{t} {shift} {tv}"
        );
        // Kinetic-energy peaks of the first and the second half period (equal in the inviscid
        // problem; in the viscous one the mode's amplitude damping, 0.517 1/s at nu = 1e-3 and
        // ratio 1, from the two-fluid boundary layer, makes it exp(-2 x 0.517 x 0.18 s) = 0.83:
        // the coarse runs damp too little, R/dx 24 reads 0.88, issue #3 note of session 18; the
        // bound was 0.9..1.05 before session 19, which excluded the exact 0.83: R/dx 8 now reads
        // 0.86, and the upper bound still catches the noise's energy growth).
        let ke: Vec<f64> = rec
            .iter()
            .map(|r| r.get("kinetic_energy").unwrap_or(f64::NAN))
            .collect();
        let half = ke.len() / 2;
        let peak = |k: &[f64]| k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ratio = peak(&ke[half..]) / peak(&ke[..half]);
        eprintln!(
            "oscillating drop, outer density {rho_out}, R/dx {res}: period error {t:+.3e} \
             (against the scene's exact period {tv:+.3e}), energy-peak ratio {ratio:.3}"
        );
        assert!(t.is_finite(), "period error {t}");
        assert!(
            (0.85..1.05).contains(&ratio),
            "energy-peak ratio {ratio} (R/dx {res}, outer density {rho_out})"
        );
        (t, tv)
    };
    let ((e8, _), (e10, v10)) = (run("1", "8"), run("1", "10"));
    assert!(e10.abs() < 0.095, "ratio 1, R/dx 10: period error {e10}");
    // Against the scene's exact period: +5.67 % (the 2 % target NOT met at this resolution).
    assert!(
        v10.abs() < 0.058,
        "ratio 1, R/dx 10: {v10} from the viscous period in the box"
    );
    let order = (e8 / e10).ln() / (10.0f64 / 8.0).ln();
    assert!(
        order > 1.0,
        "period error order {order} (R/dx 8: {e8}, 10: {e10})"
    );
    let (e100, _) = run("0.01", "10");
    assert!(
        e100.abs() < 0.022,
        "ratio 100, R/dx 10: period error {e100}"
    );
}

#[test]
fn oscillating_drop_with_a_resolved_viscous_layer_takes_the_viscous_period() {
    // The Morris start's viscosity, nu = 0.05 (Oh = 0.11), 5 % shape start, 2 periods, R/dx 8:
    // the layer sqrt(2 nu / omega) is 3.2 dx thick, resolved, and the period is the viscous
    // two-fluid mode's in the 5 R box (cases::normal_modes: 0.4063 s, 25 % over the inviscid
    // 0.3245 s; amplitude damping 4.90 1/s). Measured: +1.24 % (R/dx 10 / 12: +2.36 / +1.74 %;
    // ratio 100 at R/dx 10: +3.1 %); against nu = 1e-3, whose layer is under a spacing: +7.8 %
    // at R/dx 10. Before the period counted crossings and extrema apart, the damped extrema's
    // shift read -5.0 % here. Session 19 (the preset's phase colour and velocity filter):
    // +0.46 % (Shepard colour with the filter +2.14, without it +1.24).
    let (s, _, _) = run_scene(&preset(
        "oscillating-drop",
        &[
            ("v0", "0"),
            ("amplitude", "0.05"),
            ("periods", "2"),
            ("kinematic_viscosity", "0.05"),
            ("resolution", "8"),
        ],
    ));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let a = s.analytic.as_ref().expect("analytic");
    let exact = a.get("period_viscous_box").expect("exact period");
    assert!((exact - 0.40626).abs() < 1e-4, "exact period {exact}");
    let e = error_of(&s, "period_viscous_box");
    eprintln!("oscillating drop, nu 0.05, R/dx 8: {e:+.3e} from the viscous period");
    assert!(e.abs() < 0.006, "period error {e} against the viscous mode");
}

#[test]
fn rayleigh_taylor_growth_and_a_stable_wavelength() {
    // Target: growth rate within 10 % of linear theory. Measured at 24 / 36 / 48 / 64 particles
    // per wavelength: -13.6 / -9.4 / -7.9 / -6.3 % (order ~0.8: the smeared density band lowers
    // the effective Atwood number; k h = 0.8 at 24). The target is met from 36 on.
    for (res, bound) in [("24", 0.16), ("36", 0.10)] {
        let (s, _, _) = run_scene(&preset("rayleigh-taylor", &[("resolution", res)]));
        assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
        let e = error_of(&s, "growth_rate");
        eprintln!("rayleigh-taylor, {res} per wavelength: growth rate error {e:+.3e}");
        assert!(
            e.abs() < bound,
            "growth rate error {e} at {res} per wavelength"
        );
    }
    // Below the cut-off the mode must not grow.
    let (s, _, _) = run_scene(&preset("rayleigh-taylor", &[("wavelength", "0.3")]));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let g = error_of(&s, "amplitude_growth");
    eprintln!("rayleigh-taylor stable: amplitude growth {g:+.3e}");
    assert!(g < 0.01, "a stable mode grew by {g}");
}

#[test]
fn reinitialisation_checked_against_the_sampled_zero_level_repairs_a_collapsed_phi() {
    // A static drop (R = 0.25, R/dx = 10, jittered cloud, walls around) with phi the exact
    // signed distance, then a band of liquid particles 3..7 dx inside the interface pushed to
    // phi = 0.01 dx: the state measured next to the floor under a receding 150 deg drop, where
    // re-initialisation had ratcheted phi towards zero (issue #4 note, session 17). The plain
    // closest-point step refuses corrections larger than a quarter of phi / |grad phi| and
    // leaves the band collapsed; checked against the distance to the sampled zero level it
    // restores it. On the uncorrupted field the check changes nothing.
    use meniscus::engine::least_squares::Stencils;
    use meniscus::engine::neighbours::Neighbours;
    use meniscus::engine::particles::{domain_of, initial_particles, signed_distance};
    use meniscus::engine::surface_tension::{reinitialise, Reinitialisation, ZeroLevel};

    let scene = preset("static-drop", &[]);
    let dom = domain_of(&scene);
    let dx = scene.spacing;
    let h = scene.smoothing_factor * dx;
    let clean = initial_particles(&scene);
    let mut nb = Neighbours::default();
    nb.build(&dom, &clean.x, h);
    let mut st = Stencils::default();
    st.build(&nb, h);
    let exact: Vec<f64> = clean
        .x
        .iter()
        .map(|&x| signed_distance(&scene, &dom, x))
        .collect();
    let nw = clean.n_wall;
    let plain_settings = Reinitialisation {
        band: 3.5 * h,
        h,
        relaxation: 1.0,
        support: true,
        check: 0.0,
    };
    let checked_settings = Reinitialisation {
        check: 0.5 * dx,
        ..plain_settings
    };
    let mut zl = ZeroLevel::default();

    // Uncorrupted: identical with and without the check.
    let (mut a, mut b) = (clean.clone(), clean.clone());
    reinitialise(&mut a, &nb, &st, &plain_settings, &mut zl);
    reinitialise(&mut b, &nb, &st, &checked_settings, &mut zl);
    assert_eq!(a.phi, b.phi, "the check must leave a good level set alone");

    let hit: Vec<usize> = (nw..clean.len())
        .filter(|&i| exact[i] > 3.0 * dx && exact[i] < 7.0 * dx)
        .collect();
    assert!(hit.len() > 50, "{} particles in the band", hit.len());
    let mut bad = clean.clone();
    for &i in &hit {
        bad.phi[i] = 0.01 * dx;
    }
    let worst = |p: &[f64]| {
        hit.iter()
            .map(|&i| (p[i] - exact[i]).abs())
            .fold(0.0f64, f64::max)
    };
    let (mut plain, mut checked) = (bad.clone(), bad.clone());
    reinitialise(&mut plain, &nb, &st, &plain_settings, &mut zl);
    reinitialise(&mut checked, &nb, &st, &checked_settings, &mut zl);
    let (e_plain, e_checked) = (worst(&plain.phi), worst(&checked.phi));
    eprintln!(
        "collapsed band: worst |phi - d| plain {:.2} dx, checked {:.3} dx",
        e_plain / dx,
        e_checked / dx
    );
    assert!(
        e_plain > 2.0 * dx,
        "plain re-initialisation repaired it: {e_plain}"
    );
    assert!(e_checked < 0.1 * dx, "checked: worst error {e_checked}");
}
