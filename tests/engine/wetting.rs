//! Contact-angle diagnostics (METHOD.md 8) on exact caps: the measurement must return the
//! geometry it is given before any dynamics.

use meniscus::scene::Scene;

use super::support::run_scene;

/// A cap of radius r whose centre lies `offset` above the bottom wall of a unit-height box:
/// contact angle theta with cos(theta) = -offset / r.
fn cap(r: f64, offset: f64, wall: &str) -> Scene {
    let (center, bounds) = match wall {
        "y_min" => ([1.0, offset], ("y_min", [0.0, 0.0], [2.0, 1.0])),
        _ => ([offset, 0.5], ("x_min", [0.0, 0.0], [1.0, 1.0])),
    };
    // The wetted wall imposes the cap's own angle, so the wall rows of the normals agree.
    let theta_deg = (-offset / r).acos().to_degrees();
    let mut boundaries = serde_json::Map::new();
    for side in ["x_min", "x_max", "y_min", "y_max"] {
        let b = if side == bounds.0 {
            serde_json::json!({"type": "wall", "contact_angle_deg": theta_deg})
        } else {
            serde_json::json!({"type": "wall"})
        };
        boundaries.insert(side.into(), b);
    }
    Scene::from_value(serde_json::json!({
        "domain": {"min": bounds.1, "max": bounds.2},
        "boundaries": boundaries,
        "spacing": 0.02,
        "phases": [{"name": "air", "density": 1.0, "viscosity": 0.01}, {"name": "water", "density": 1.0, "viscosity": 0.01}],
        "regions": [{"phase": "water", "shape": {"type": "circle", "center": center, "radius": r}}],
        "surface_tension": 1.0,
        "time": {"end": 1e-4},
        "output": {"interval": 1e-4, "frames": false}
    }))
    .unwrap()
}

fn measure(scene: &Scene) -> (f64, f64, f64, f64, f64, [f64; 2], f64) {
    let (_, records, _) = run_scene(scene);
    let r = &records[0];
    let g = |k: &str| {
        r.get(k)
            .unwrap_or_else(|| panic!("no {k} in {:?}", r.values))
    };
    (
        g("contact_angle_left"),
        g("contact_angle_right"),
        g("contact_angle_height_width"),
        g("base_width"),
        g("height"),
        [
            g("contact_angle_local_left"),
            g("contact_angle_local_right"),
        ],
        g("liquid_area_contour"),
    )
}

#[test]
fn contact_angles_of_exact_caps() {
    for (theta_deg, wall, r) in [
        (90.0f64, "y_min", 0.3),
        (60.0, "y_min", 0.3),
        (120.0, "y_min", 0.3),
        (60.0, "x_min", 0.3),
        // A flat cap (height 4 dx) and a nearly round one.
        (30.0, "y_min", 0.6),
        (150.0, "y_min", 0.3),
    ] {
        let theta = theta_deg.to_radians();
        let offset = -r * theta.cos();
        let (l, rt, hw, w, h, local, area) = measure(&cap(r, offset, wall));
        let area_exact = r * r * (theta - theta.sin() * theta.cos());
        let (w_exact, h_exact) = (2.0 * r * theta.sin(), r * (1.0 - theta.cos()));
        eprintln!("cap {theta_deg} on {wall}: left {l:.2}, right {rt:.2}, H/w {hw:.2}, local {local:.2?}, area {:+.4} %, w {w:.4} ({w_exact:.4}), H {h:.4} ({h_exact:.4})", 100.0 * (area / area_exact - 1.0));
        // Measured: circle fits within 0.1 deg, w within 0.2 %, H exact to the lattice.
        assert!(
            (l - theta_deg).abs() < 0.5 && (rt - theta_deg).abs() < 0.5,
            "{l} {rt} vs {theta_deg}"
        );
        assert!((l - rt).abs() < 0.2);
        // The local angle from the normals at the contact points (measured within 0.2 deg).
        assert!(
            local.iter().all(|a| (a - theta_deg).abs() < 0.5),
            "local {local:?} vs {theta_deg}"
        );
        assert!((hw - theta_deg).abs() < 0.5, "{hw}");
        // The phi = 0 contour closed by the contact points.
        assert!(
            (area / area_exact - 1.0).abs() < 2e-3,
            "area {area} vs {area_exact}"
        );
        assert!(
            (w / w_exact - 1.0).abs() < 5e-3 && (h / h_exact - 1.0).abs() < 5e-3,
            "{w} {h}"
        );
    }
}

/// Deterministic scatter in [-1, 1) (SplitMix64), for the synthetic arcs below.
fn scatter(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    2.0 * (z >> 11) as f64 / (1u64 << 53) as f64 - 1.0
}

#[test]
fn circle_fit_of_short_scattered_arcs() {
    // The container meniscus at W/dx 20 is fitted on its middle 40 % (2 h from each wall): at
    // theta = 15 deg a 45 deg arc of R = 0.518 W whose sagitta is 0.8 spacings. Arcs of 45 and
    // 25 deg, 80 points scattered by up to 0.1 spacings (uniform) in both coordinates, 20
    // seeds: the geometric fit must return R unbiased. Measured: mean R -0.34 % / -0.46 %; the
    // algebraic (Kasa) fit (`fit_circle`), computed below on the same points, -5.4 % /
    // -36 % (the biased fit fails the bound). The container's arcs are read with the geometric
    // fit; a sessile drop's halves keep Kasa's (issue #4 note, session 33).
    use meniscus::engine::diagnostics::{fit_circle, fit_circle_geometric};
    let (r, dx) = (0.518f64, 0.05);
    for (arc_deg, tol, kasa_below) in [(45.0f64, 0.005, -0.04), (25.0, 0.007, -0.3)] {
        let (mut geometric, mut algebraic) = (0.0, 0.0);
        let seeds = 20;
        for seed in 0..seeds {
            let mut st = seed as u64 + 1;
            let half = 0.5 * arc_deg.to_radians();
            let pts: Vec<[f64; 2]> = (0..80)
                .map(|k| {
                    let a = -half + 2.0 * half * k as f64 / 79.0;
                    [
                        0.5 + r * a.sin() + 0.1 * dx * scatter(&mut st),
                        1.0 - r * a.cos() + 0.1 * dx * scatter(&mut st),
                    ]
                })
                .collect();
            let (_, rf) = fit_circle_geometric(&pts).expect("fit");
            geometric += (rf / r - 1.0) / seeds as f64;
            algebraic += (fit_circle(&pts).expect("kasa").1 / r - 1.0) / seeds as f64;
        }
        eprintln!("arc {arc_deg} deg: R {geometric:+.4} (Kasa {algebraic:+.4})");
        assert!(geometric.abs() < tol, "{arc_deg}: R bias {geometric}");
        assert!(algebraic < kasa_below, "{arc_deg}: Kasa {algebraic}");
    }
}

/// A sessile drop from a half-disc (R0 / dx = 10, no gravity, equal densities, Oh = 0.2) run
/// for 6 reference times, plus `sets`; returns (summary errors by name, final record).
fn sessile(theta: &str, sets: &[(&str, &str)]) -> meniscus::engine::run::Summary {
    let mut all = vec![("theta", theta), ("resolution", "10"), ("end_times", "6")];
    all.extend_from_slice(sets);
    run_sessile(&all)
}

/// The level-set wall condition (`contact_line` fitted), the `sessile-drop` preset's scheme
/// until session 23 (now the contact-line force scheme). The tests that measured it keep it,
/// so their bounds still guard that scheme (still a user's choice).
const FITTED: (&str, &str) = ("scheme.contact_line", "\"fitted\"");

/// The `sessile-drop` preset's scheme before session 20: the level-set wall condition, no
/// particle shifting, no stabilised projection. The tests that measured it keep it, so their
/// bounds still guard that scheme (still a user's choice); the preset's own scheme has its
/// own assertions next to them.
const UNSHIFTED: &[(&str, &str)] = &[
    FITTED,
    ("scheme.shifting", "0"),
    ("scheme.pressure_stabilisation", "0"),
];

/// A `sessile-drop` preset run with these parameters; it must complete and run the wall stage.
fn run_sessile(sets: &[(&str, &str)]) -> meniscus::engine::run::Summary {
    use meniscus::engine::run::Status;
    let (s, _, _) = run_scene(&super::support::preset("sessile-drop", sets));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let e = s.errors.as_ref().expect("errors");
    eprintln!("sessile drop {sets:?}: {:?}", e.values);
    assert!(
        s.stages
            .contains(&meniscus::engine::simulation::stage::WALLS),
        "{:?}",
        s.stages
    );
    s
}

#[test]
fn sessile_drop_90_stays_a_half_disc() {
    // Measured with the preset's scheme (the contact-line force scheme, shifting 0.1, tau
    // 0.01): angles +0.21 / +0.26 deg, height-width +0.30 deg, width -0.30 %, height +0.22 %,
    // area -0.15 % (the level-set wall condition with shifting: -0.14 / -0.11 deg, -0.06 deg,
    // +0.10 %, -0.01 %, -0.14 %; unshifted: -0.17 / -0.15, -0.09 deg, +0.15 %, -0.01 %,
    // -0.18 %).
    let s = sessile("90", &[]);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 0.5),
            ("contact_angle_right", 0.5),
            ("base_width", 0.005),
            ("height", 0.005),
            ("liquid_area", 0.005),
        ],
    );
}

#[test]
fn sessile_drop_spreads_from_90_to_60() {
    // The contact line moves from the half-disc to the 60 deg cap. Targets: within 2 deg, width
    // and height within 2 %, area within 1 %, left and right within 1 deg. Measured at
    // R0/dx = 10 with the level-set wall condition (shifting 0.1, tau 0.01; the preset's until
    // session 23): -0.27 / -0.01 deg, height-width -0.27 deg, width +0.40 %, height -0.14 %,
    // area +0.27 % (unshifted: +1.97 / +1.22 deg, +1.46 deg, -1.5 %, +1.4 %, -0.25 %; over
    // seeds 0..5 it reached 2 deg in 1 of 6, with shifting in 6 of 6). The preset's force
    // scheme at 60 deg: `force_contact_line_spreads_to_60_degrees_over_seeds`.
    let s = sessile("60", &[FITTED]);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 1.0),
            ("contact_angle_right", 1.0),
            ("contact_angle_height_width", 1.0),
            ("base_width", 0.01),
            ("height", 0.01),
            ("liquid_area", 0.004),
        ],
    );
    // The summary groups the circle-fit angles.
    let v = serde_json::to_value(&s).unwrap();
    let l = v["final"]["contact_angle_deg"]["left"].as_f64().unwrap();
    assert!((l - 60.0).abs() < 2.3, "{l}");
    assert_eq!(v["final"]["contact_angle_deg"]["fit"], "circle");
}

#[test]
fn sessile_drop_dewets_from_90_to_120() {
    // The unshifted scheme (the preset's before session 20; the preset's own is asserted over
    // seeds below). Targets as at 60 deg; NOT met at R0/dx = 10: measured -3.80 / -1.70 deg
    // (the line overshoots and the cloud near it clumps, nn_min 0.58 dx), height-width
    // -2.9 deg, width +4.2 %, height -1.6 %, area -0.05 %. From a 120 deg start the cap stays
    // within 0.3 deg. This asserts today's figures.
    let mut sets = vec![("theta", "120"), ("resolution", "10"), ("end_times", "6")];
    sets.extend_from_slice(UNSHIFTED);
    let s = run_sessile(&sets);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 6.0),
            ("contact_angle_right", 6.0),
            ("contact_angle_height_width", 4.5),
            ("base_width", 0.06),
            ("height", 0.03),
            ("liquid_area", 0.005),
        ],
    );
}

#[test]
fn container_meniscus_at_60_degrees_settles() {
    // Target: meniscus depth within 0.01 W of W (1 - sin theta) / (2 cos theta). Measured at
    // W/dx = 20 with the preset's scheme (contact-line force, checked re-initialisation, since
    // session 32): +0.0008 W (+0.0015 through the circle's wall points, before session 33),
    // angles +0.12 / -0.73 deg, the depth's cap angle -0.18 deg (the level-set wall condition, the
    // preset's before: -0.0041 W, +1.25 / +0.50 deg; 120 deg: -0.0033 W, +1.07 / +0.32; 30 deg:
    // -0.0115 W, +2.5 / +1.5, and it diverged at 30 and 150 deg when run to 20 reference times).
    use meniscus::engine::run::Status;
    let (s, _, _) = run_scene(&super::support::preset(
        "container",
        &[("theta", "60"), ("resolution", "20"), ("end_times", "6")],
    ));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    eprintln!("container 60: {:?}", s.errors.as_ref().map(|e| &e.values));
    super::support::assert_errors_within(
        &s,
        &[
            ("meniscus_depth", 0.002),
            ("contact_angle_left", 1.0),
            ("contact_angle_right", 1.0),
            ("contact_angle_depth", 0.3),
        ],
    );
    // By 6 reference times the meniscus is at rest (the worse wall's angle error spreads over
    // less than 0.5 deg in the closing fifth of the run); 0.6 of one into its relaxation from a
    // flat layer, it is not (measured at W/dx 16: 5.97 .. 7.19 deg; 2.91 .. 4.28 with the
    // level-set wall condition), and the run says so.
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let (s, _, _) = run_scene(&super::support::preset(
        "container",
        &[("theta", "60"), ("resolution", "16"), ("end_times", "0.6")],
    ));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let codes: Vec<_> = s.warnings.iter().map(|w| w.code.as_str()).collect();
    assert_eq!(codes, ["not_settled"], "{:?}", s.warnings);
}

/// The container under gravity of the tests below: Bond 100 (W = 10 l_c), density ratio 10, a
/// box 0.6 W high half filled, W/dx 40 (l_c = 4 spacings).
const CONTAINER_GRAVITY: &[(&str, &str)] = &[
    ("bond", "100"),
    ("density_out", "0.1"),
    ("aspect", "0.6"),
    ("fill", "0.5"),
    ("resolution", "40"),
];

#[test]
fn container_meniscus_rises_at_the_walls_under_gravity() {
    // Target (#4): the rise at the wall within 5 % of l_c sqrt(2 (1 - sin theta)) in a wide
    // box. Bond 100 (W = 10 l_c), density ratio 10, 60 deg, W/dx 40 (l_c = 4 spacings), 2
    // reference times, the quadratic contact fit (`scheme.contact_fit`, the default before
    // session 48; the default's fit under gravity is the test below). Measured through the exact profile fitted to each half (drop-shape
    // analysis, which reads the exact profile within 0.45 % and 0.37 deg: the test below):
    // rise +7.12 % of the exact profile of this gap (the single-wall rise is 1.27 % above
    // it; the 5 % target is missed at this resolution), fitted angles -2.38 / -2.00 deg;
    // through the contact heights read at the walls (biased low) +2.66 %, local angles +1.17 /
    // +0.29 deg.
    use meniscus::engine::run::Status;
    let (s, _, _) = run_scene(&super::support::preset(
        "container",
        &[
            CONTAINER_GRAVITY,
            &[
                ("theta", "60"),
                ("end_times", "2"),
                ("scheme.contact_fit", "\"quadratic\""),
            ],
        ]
        .concat(),
    ));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    eprintln!(
        "container under gravity: {:?}",
        s.errors.as_ref().map(|e| &e.values)
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    super::support::assert_errors_within(
        &s,
        &[
            ("meniscus_rise", 0.075),
            ("contact_angle_left", 2.5),
            ("contact_angle_right", 2.1),
            ("meniscus_rise_direct", 0.035),
            ("meniscus_depth", 0.002),
            ("contact_angle_local_left", 1.5),
            ("contact_angle_local_right", 1.0),
            ("contact_angle_depth", 1.2),
        ],
    );
    // The exact answer itself: the profile of a gap of 10 l_c rises 1.27 % less than at a
    // single wall (cases::container_gravity; its limits are unit-tested).
    let analytic = |k: &str| {
        s.analytic
            .as_ref()
            .and_then(|a| a.get(k))
            .unwrap_or(f64::NAN)
    };
    let (depth, wide) = (
        analytic("meniscus_depth"),
        analytic("meniscus_rise_wide_box"),
    );
    assert!((depth / wide - 0.9873).abs() < 5e-4, "{depth} / {wide}");
}

#[test]
fn hydrostatic_contact_fit_brings_container_menisci_to_their_exact_rise() {
    // The test above with the default contact fit (`scheme.contact_fit` `auto`, since session
    // 48; here `hydrostatic`, l_c being 4 spacings; issue #4 note, session 47): the
    // force scheme's fit holds the cubic term of the curvature gradient (rho_l - rho_g) g /
    // sigma, which a quadratic over 2 h = 1.5 l_c misses (on the exact meniscus it reads 30
    // deg at 35.0 and 60 at 62.4: unit test `contact_fit_of_a_meniscus_under_gravity_...`), so
    // the line no longer climbs past equilibrium. W/dx 40, measured: 60 deg at 2 reference
    // times: rise +2.65 % (quadratic +7.12 %), fitted angles -0.88 / -0.75 deg (-2.38 / -2.00),
    // local +0.86 / +0.81, direct rise -2.74 %, depth -0.0014 W, depth angle +0.84 deg. 30 deg at
    // 4 reference times: rise -0.69 % (quadratic, at 6: +6.4 %), fitted -1.99 / +2.87 deg, local
    // +3.55 / +7.18 (still relaxing: warned `not_settled`), direct -7.7 %, depth -0.0076 W.
    // Without the extension's stop at the chord's bisector this 30 deg run ends at rise +3.99 %
    // and fitted left angle -3.39 deg; run on to 6 reference times it collapses the gas phi
    // along the left wall at t = 3.3 s (the profile fit clamps at 0.5 deg from t = 3.45).
    use meniscus::engine::run::Status;
    let run = |theta: &str, times: &str| {
        let (s, _, _) = run_scene(&super::support::preset(
            "container",
            &[CONTAINER_GRAVITY, &[("theta", theta), ("end_times", times)]].concat(),
        ));
        assert_eq!(s.status, Status::Completed, "{theta}: {:?}", s.reason);
        eprintln!(
            "hydrostatic fit, container {theta} under gravity: {:?}",
            s.errors.as_ref().map(|e| &e.values)
        );
        s
    };
    let s = run("60", "2");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    super::support::assert_errors_within(
        &s,
        &[
            ("meniscus_rise", 0.031),
            ("contact_angle_left", 1.05),
            ("contact_angle_right", 0.9),
            ("meniscus_rise_direct", 0.032),
            ("meniscus_depth", 0.0017),
            ("contact_angle_local_left", 1.0),
            ("contact_angle_local_right", 0.95),
            ("contact_angle_depth", 1.0),
        ],
    );
    let s = run("30", "4");
    super::support::assert_errors_within(
        &s,
        &[
            ("meniscus_rise", 0.012),
            ("contact_angle_left", 2.3),
            ("contact_angle_right", 3.3),
            ("meniscus_rise_direct", 0.085),
            ("meniscus_depth", 0.0085),
            ("contact_angle_local_left", 4.0),
            ("contact_angle_local_right", 7.6),
        ],
    );
}

/// phi of a container meniscus: the signed distance to the circle of radius r about c, the
/// liquid below its lower arc and the centre's height (concave), or inside the circle and
/// below the centre (convex).
fn set_container_arc(
    sim: &mut meniscus::engine::simulation::Simulation,
    c: [f64; 2],
    r: f64,
    convex: bool,
) {
    for i in 0..sim.parts.len() {
        let x = sim.parts.x[i];
        let d = ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2)).sqrt() - r;
        let phi = if convex {
            (-d).max(c[1] - x[1])
        } else {
            d.min(c[1] - x[1])
        };
        sim.parts.phi[i] = phi;
        if i >= sim.parts.n_wall {
            sim.parts.phase[i] = u8::from(phi > 0.0);
        }
    }
}

/// The preset container at W/dx 20 with CASES.md's exact meniscus of angle `theta_deg` set as
/// phi before any dynamics (radius R = W / (2 |cos theta|)), its contact line at 0.8 W
/// (concave, the centre above it) or 0.4 W (convex, the centre below): the simulation, R and
/// the contact height.
fn exact_container_arc(theta_deg: f64) -> (meniscus::engine::simulation::Simulation, f64, f64) {
    let scene = super::support::preset(
        "container",
        &[("theta", &theta_deg.to_string()), ("resolution", "20")],
    );
    let mut sim = meniscus::engine::simulation::Simulation::new(&scene).expect("scene");
    let r = 0.5 / theta_deg.to_radians().cos().abs();
    let convex = theta_deg > 90.0;
    let level = if convex { 0.4 } else { 0.8 };
    let off = (r * r - 0.25).sqrt();
    let c = if convex {
        [0.5, level - off]
    } else {
        [0.5, level + off]
    };
    set_container_arc(&mut sim, c, r, convex);
    (sim, r, level)
}

#[test]
fn contact_angles_and_depth_of_exact_container_arcs() {
    // The exact meniscus of CASES.md (R = W / (2 |cos theta|), depth W (1 - sin theta) /
    // (2 cos theta)) set as phi at W/dx 20 before any dynamics: the circle's wall angles, the
    // local angles, the depth (from the interface's own wall points since session 33) and the
    // angle of the cap of chord W and that depth, against theta. Measured (circle deg, local
    // deg, depth W, depth angle deg): 15: +1.41 / +1.30, -0.89 / -0.95, +0.0029, -0.42; 30:
    // +0.81 / +0.81, -0.52 / -0.47, +0.0003, -0.05; 60: +0.04 / +0.02, +0.03, -0.0003, +0.05;
    // 120: -0.06 / -0.08, -0.03, +0.0003, -0.07; 150: -0.05 / -0.09, +0.56 / +0.51, -0.0001,
    // +0.03; 165: -0.46 / -0.55, +0.98 / +0.93, -0.0034, +0.48. The one circle, fitted to the
    // middle 40 % of the gap, reads the concave 15 and 30 deg arcs 0.07 spacings too large
    // (residuals of 0.005 spacings on a 45 deg arc of sagitta 0.8 spacings); the depth through
    // the circle's wall points read -0.0090 W at 15 deg, -0.0046 at 30 (session 32).
    use meniscus::engine::diagnostics::record;
    // (theta, wall angles, local angles, depth, depth angle) bounds.
    for (theta_deg, tol_angle, tol_local, tol_depth, tol_cap) in [
        (15.0f64, 1.5, 1.2, 0.004, 0.6),
        (30.0, 1.0, 0.7, 0.001, 0.1),
        (60.0, 0.1, 0.1, 5e-4, 0.1),
        (120.0, 0.1, 0.1, 5e-4, 0.1),
        (150.0, 0.1, 0.7, 5e-4, 0.1),
        (165.0, 0.6, 1.2, 0.0035, 0.6),
    ] {
        let (mut sim, _, _) = exact_container_arc(theta_deg);
        let theta = theta_deg.to_radians();
        let depth = (1.0 - theta.sin()) / (2.0 * theta.cos());
        let (rec, cv) = record(&mut sim);
        let g = |k: &str| rec.get(k).unwrap_or(f64::NAN);
        // Without gravity no drop-shape fit and none of its columns.
        assert!(rec.get("contact_angle_profile_left").is_none());
        let d = cv.measured.get("meniscus_depth").expect("depth");
        eprintln!(
            "container arc {theta_deg}: left {:.3} right {:.3} local {:.3} / {:.3} depth {d:.5} ({depth:.5})",
            g("contact_angle_left"),
            g("contact_angle_right"),
            g("contact_angle_local_left"),
            g("contact_angle_local_right"),
        );
        let cap = g("contact_angle_height_width");
        eprintln!(
            "  contact heights {:.5} / {:.5} (circle {:.5} / {:.5}), depth angle {cap:.3}",
            g("contact_local_left"),
            g("contact_local_right"),
            g("contact_left"),
            g("contact_right"),
        );
        for k in ["contact_angle_left", "contact_angle_right"] {
            assert!(
                (g(k) - theta_deg).abs() < tol_angle,
                "{theta_deg}: {k} {}",
                g(k)
            );
        }
        for k in ["contact_angle_local_left", "contact_angle_local_right"] {
            assert!(
                (g(k) - theta_deg).abs() < tol_local,
                "{theta_deg}: {k} {}",
                g(k)
            );
        }
        assert!((d - depth).abs() < tol_depth, "{theta_deg}: {d} vs {depth}");
        assert!(
            (cap - theta_deg).abs() < tol_cap,
            "{theta_deg}: depth angle {cap}"
        );
    }
}

#[test]
fn local_angles_and_rise_of_exact_menisci_under_gravity() {
    // The exact profile under gravity (Bond 100, W = 10 l_c, the validation cases'
    // container-gravity-* scene at W/dx 40: l_c = 4 spacings) set as phi before any dynamics:
    // what the measurements read on the answer itself. The exact profile family fitted to
    // each half (drop-shape analysis, the case's angles and rise under gravity): angles
    // -0.22 / -0.37, -0.13 / -0.13, +0.04 / +0.09 deg, rise +0.45 / +0.44 / +0.22 % at 30 /
    // 60 / 120 deg. The contact heights read at the walls and the local angles (the
    // diagnostics' own, `meniscus_rise_direct`): local 43.78 / 44.10, 65.80 / 65.81,
    // 114.05 / 114.12 deg, rise -9.71 / -3.81 / -4.72 %, the depth's angle +6.30 / +1.17 /
    // -1.45 deg: they come from a circle through the crossings within 2 h of the wall, where
    // the curvature falls from rise / l_c^2 at the wall (a radius of 4 spacings at 30 deg) to a
    // fifth of it, so the circle is too flat, the contact heights read low and the local
    // angles too open. The bounds hold both where they are today.
    use meniscus::engine::diagnostics::record;
    for (theta_deg, tol_local, tol_rise, tol_depth_angle) in [
        (30.0f64, 14.3, 0.100, 6.5),
        (60.0, 6.0, 0.040, 1.4),
        (120.0, 6.1, 0.050, 1.7),
    ] {
        let scene = super::support::preset(
            "container",
            &[
                ("theta", &theta_deg.to_string()),
                ("bond", "100"),
                ("density_out", "0.1"),
                ("aspect", "0.6"),
                ("fill", "0.5"),
                ("resolution", "40"),
            ],
        );
        let mut sim = meniscus::engine::simulation::Simulation::new(&scene).expect("scene");
        let theta = theta_deg.to_radians();
        // The exact profile (engine::drop_shape::gravity_profile, whose end is unit-tested against the
        // depth the errors use), dense enough that the distance to it is phi's to 1e-4 W.
        let half = meniscus::engine::drop_shape::gravity_profile(0.1, 1.0, theta, 4000);
        // The curve across the gap, mid-gap level 0.28 W; liquid (phi > 0) below it.
        let level = 0.28;
        let mut curve: Vec<[f64; 2]> = half
            .iter()
            .rev()
            .map(|p| [0.5 - p[0], level + p[1]])
            .collect();
        curve.extend(half.iter().skip(1).map(|p| [0.5 + p[0], level + p[1]]));
        let height_at = |x: f64| -> f64 {
            let k = curve
                .partition_point(|p| p[0] < x)
                .clamp(1, curve.len() - 1);
            let (a, b) = (curve[k - 1], curve[k]);
            a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]).max(1e-300)
        };
        for i in 0..sim.parts.len() {
            let x = sim.parts.x[i];
            let d = curve
                .iter()
                .map(|p| (p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2))
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            let phi = if x[1] < height_at(x[0].clamp(0.0, 1.0)) {
                d
            } else {
                -d
            };
            sim.parts.phi[i] = phi;
            if i >= sim.parts.n_wall {
                sim.parts.phase[i] = u8::from(phi > 0.0);
            }
        }
        let (rec, cv) = record(&mut sim);
        let g = |k: &str| rec.get(k).unwrap_or(f64::NAN);
        let e = |k: &str| cv.errors.get(k).unwrap_or(f64::NAN);
        eprintln!(
            "gravity meniscus {theta_deg}: fitted {:+.3} / {:+.3}, rise {:+.5}; local {:.3} / {:.3}, rise {:+.4}, depth angle {:+.3}, contact {:.5} / {:.5} (exact {:.5})",
            e("contact_angle_left"),
            e("contact_angle_right"),
            e("meniscus_rise"),
            g("contact_angle_local_left"),
            g("contact_angle_local_right"),
            e("meniscus_rise_direct"),
            e("contact_angle_depth"),
            g("contact_local_left"),
            g("contact_local_right"),
            level + half[half.len() - 1][1],
        );
        for k in ["contact_angle_local_left", "contact_angle_local_right"] {
            assert!(
                (g(k) - theta_deg).abs() < tol_local,
                "{theta_deg}: {k} {}",
                g(k)
            );
        }
        assert!(
            e("meniscus_rise_direct").abs() < tol_rise,
            "{theta_deg}: rise at the walls {}",
            e("meniscus_rise_direct")
        );
        // The fitted profile: the answer within 0.5 % and 0.4 deg.
        assert!(
            e("meniscus_rise").abs() < 0.005,
            "{theta_deg}: fitted rise {}",
            e("meniscus_rise")
        );
        for k in ["contact_angle_left", "contact_angle_right"] {
            assert!(e(k).abs() < 0.4, "{theta_deg}: fitted {k} {}", e(k));
        }
        // The depth angle reads the rise through the exact profile, so it errs by the rise's
        // error over d(rise)/d(theta): 1 deg is 1.5 % of the rise at 30 deg, 3.3 % at 60.
        assert!(
            e("contact_angle_depth").abs() < tol_depth_angle,
            "{theta_deg}: {}",
            e("contact_angle_depth")
        );
    }
}

/// The sessile-drop preset at `theta_deg`, `bond` and R0/dx `resolution` (density ratio 10,
/// the validation cases' sessile-gravity-*) with its exact Young-Laplace shape of the same area
/// set as phi (signed distance, positive inside; wall particles by their distance to the
/// profile, inside below its base), the phases from it; returns the simulation (without the
/// preset's validation case unless `case`).
fn exact_sessile_drop_under_gravity(
    theta_deg: f64,
    bond: f64,
    resolution: f64,
    case: bool,
) -> meniscus::engine::simulation::Simulation {
    exact_sessile_drop_under_gravity_with(theta_deg, bond, resolution, case, &[])
}

/// [`exact_sessile_drop_under_gravity`] with further preset settings `sets`.
fn exact_sessile_drop_under_gravity_with(
    theta_deg: f64,
    bond: f64,
    resolution: f64,
    case: bool,
    sets: &[(&str, &str)],
) -> meniscus::engine::simulation::Simulation {
    let (theta_s, bond_s, res_s) = (
        theta_deg.to_string(),
        bond.to_string(),
        resolution.to_string(),
    );
    let mut scene = super::support::preset(
        "sessile-drop",
        &[
            &[
                ("theta", theta_s.as_str()),
                ("bond", bond_s.as_str()),
                ("density_out", "0.1"),
                ("resolution", res_s.as_str()),
            ][..],
            sets,
        ]
        .concat(),
    );
    if !case {
        scene.case = None;
    }
    let mut sim = meniscus::engine::simulation::Simulation::new(&scene).expect("scene");
    // R0 = 1, the half-disc's area; l_c^2 = R0^2 / Bond.
    let (area, lc2) = (0.5 * std::f64::consts::PI, 1.0 / bond);
    let theta = theta_deg.to_radians();
    let [b, x_end, height] =
        meniscus::engine::drop_shape::young_laplace_shape(area, lc2, theta, 1.0).expect("a shape");
    let (half, psi) =
        meniscus::engine::drop_shape::young_laplace_profile(b, lc2, height).expect("a profile");
    assert!((psi - theta).abs() < 1e-6, "{psi} vs {theta}");
    let (dom, xc) = (sim.domain, 0.5 * (sim.domain.min[0] + sim.domain.max[0]));
    let y0 = dom.min[1];
    // The closed outline: the left half from its wall point to the apex, the right half down.
    let mut poly: Vec<[f64; 2]> = half
        .iter()
        .rev()
        .map(|p| [xc - p[0], y0 + height - p[1]])
        .collect();
    poly.extend(half.iter().skip(1).map(|p| [xc + p[0], y0 + height - p[1]]));
    let inside = |q: [f64; 2]| -> bool {
        if q[1] < y0 {
            return (q[0] - xc).abs() < x_end;
        }
        // Even-odd rule, the wall closing the outline.
        let mut c = false;
        for k in 0..poly.len() {
            let (a, e) = (poly[k], poly[(k + 1) % poly.len()]);
            if (a[1] > q[1]) != (e[1] > q[1])
                && q[0] < a[0] + (q[1] - a[1]) / (e[1] - a[1]) * (e[0] - a[0])
            {
                c = !c;
            }
        }
        c
    };
    for i in 0..sim.parts.len() {
        let q = sim.parts.x[i];
        let d = poly
            .windows(2)
            .map(|s| {
                let (a, e) = (s[0], s[1]);
                let (dx, dy) = (e[0] - a[0], e[1] - a[1]);
                let t = (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / (dx * dx + dy * dy))
                    .clamp(0.0, 1.0);
                (a[0] + t * dx - q[0]).powi(2) + (a[1] + t * dy - q[1]).powi(2)
            })
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        let phi = if inside(q) { d } else { -d };
        sim.parts.phi[i] = phi;
        if i >= sim.parts.n_wall {
            sim.parts.phase[i] = u8::from(phi > 0.0);
        }
    }
    sim
}

#[test]
fn angles_and_widths_of_exact_drops_under_gravity() {
    // The exact Young-Laplace drop (CASES.md's first integral, density ratio 10) set as phi
    // before any dynamics: what the measurements read on the answer itself. The profile
    // family fitted to each half (drop-shape analysis, the case's angles and width under
    // gravity since session 44) reads every drop here within 0.07 deg and its base within
    // 0.12 %. The local angles (a circle through the crossings within 2 h of the wall) and the
    // interface's own wall points are biased where the curvature changes along the wall's 2 h:
    // local -0.49 / -0.47 deg at Bond 1 and 90 deg, +6.1 / +5.8 at 30, -14.0 / -13.6 at 150;
    // at Bond 10 (R0/dx 16) +3.5 / +3.4 at 60, -1.7 / -1.7 at 90 (-2.5 at R0/dx 12), -7.9 /
    // -7.7 at 120; their base -0.9 % at 30 deg, +6.5 % at 150. Those bounds hold where they
    // are today.
    use meniscus::engine::diagnostics::record;
    for (theta_deg, bond, resolution, tol_local, tol_width_local) in [
        (90.0f64, 1.0f64, 10.0f64, 0.6, 0.0025),
        (60.0, 10.0, 16.0, 3.6, 0.005),
        (90.0, 10.0, 16.0, 1.8, 0.0025),
        (120.0, 10.0, 16.0, 8.1, 0.003),
        (90.0, 10.0, 12.0, 2.6, 0.0035),
        (30.0, 1.0, 10.0, 6.3, 0.01),
        (150.0, 1.0, 10.0, 14.1, 0.066),
    ] {
        let mut sim = exact_sessile_drop_under_gravity(theta_deg, bond, resolution, true);
        let (rec, cv) = record(&mut sim);
        let g = |k: &str| rec.get(k).unwrap_or(f64::NAN);
        let e = |k: &str| cv.errors.get(k).unwrap_or(f64::NAN);
        // The fit is the diagnostics' own: a scene without a case gets the same columns.
        let mut bare = exact_sessile_drop_under_gravity(theta_deg, bond, resolution, false);
        let (rec_bare, cv_bare) = record(&mut bare);
        assert!(cv_bare.errors.values.is_empty());
        for k in [
            "contact_angle_profile_left",
            "contact_angle_profile_right",
            "base_width_profile",
        ] {
            assert_eq!(rec_bare.get(k), rec.get(k), "{k}");
            assert!(g(k).is_finite(), "{k}");
        }
        eprintln!(
            "exact drop {theta_deg} Bond {bond} R0/dx {resolution}: fitted {:+.3} / {:+.3}, local {:+.3} / {:+.3}, width profile {:+.4} local {:+.4}, height {:+.4}, area {:+.4}",
            e("contact_angle_left"),
            e("contact_angle_right"),
            g("contact_angle_local_left") - theta_deg,
            g("contact_angle_local_right") - theta_deg,
            e("base_width"),
            e("base_width_local"),
            e("height"),
            e("liquid_area"),
        );
        let at = format!("{theta_deg} deg, Bond {bond}, R0/dx {resolution}");
        for k in ["contact_angle_left", "contact_angle_right"] {
            assert!(e(k).abs() < 0.1, "{at}: fitted {k} {}", e(k));
        }
        assert!(e("base_width").abs() < 0.002, "{at}: {}", e("base_width"));
        assert!(e("height").abs() < 1e-3, "{at}: height {}", e("height"));
        assert!(e("liquid_area").abs() < 0.003, "{at}: {}", e("liquid_area"));
        for k in ["contact_angle_local_left", "contact_angle_local_right"] {
            assert!(e(k).abs() < tol_local, "{at}: {k} {}", e(k));
        }
        assert!(
            e("base_width_local").abs() < tol_width_local,
            "{at}: {}",
            e("base_width_local")
        );
    }
}

#[test]
fn the_force_schemes_contact_points_on_exact_drops_under_gravity() {
    // The exact Young-Laplace drop (density ratio 10) set as phi before any dynamics: the force
    // scheme's own angle at each contact point (what its line force balances against theta)
    // with the quadratic contact fit and with the hydrostatic one (`scheme.contact_fit`), and
    // its curvature against the exact kappa_c = 1 / b + H / l_c^2 (b the apex radius, H the
    // height). Measured, angle errors left / right (deg), quadratic -> hydrostatic:
    //   Bond 1, R0/dx 10 (l_c 10 spacings): 30 -1.21 / -1.01 -> -0.15 / +0.23; 60 -1.59 / -1.84
    //   -> -0.32 / -0.53; 90 -2.23 / -2.14 -> -0.78 / -0.70; 150 -5.32 / -6.41 -> -3.61 / -4.76.
    //   Bond 10: R0/dx 16 (l_c 5.1): 60 -5.54 / -5.50 -> -1.61 / -1.60; 90 -7.83 / -7.93 ->
    //   -3.67 / -3.68; 120 -12.6 / -11.1 -> -8.25 / -6.68; 90 at R0/dx 14 -10.5 / -10.2 ->
    //   -5.28 / -5.13, at 12 -13.7 / -13.3 -> -7.27 / -7.37.
    // On a convex drop the quadratic reads the angle low (on a concave meniscus high: unit test
    // `contact_fit_of_a_meniscus_under_gravity_...`), so its line force holds the line short
    // of the exact base: the height +4.4 % of the Bond 10 validation case at R0/dx 16. The
    // hydrostatic fit halves that bias and more, but at Bond 10 it stays 3.7 deg at 90 and 16:
    // over 2 h = 1.2 l_c the puddle's edge turns by more than the small-slope cubic of the fit
    // models (curvature read at 0.67 of the exact). The hydrostatic arc (`hydrostatic_arc`,
    // the Young-Laplace arc from the contact point fitted by Gauss-Newton) reads: Bond 1: 30
    // -0.11 / +0.28, 60 -0.05 / -0.16, 90 -0.06 / -0.05, 150 +0.74 / -1.07; Bond 10 at 16: 60
    // +0.16 / +0.19, 90 -0.23 / -0.13, 120 -1.79 / -0.14; 90 at 14 -0.74 / -0.82, at 12 -0.86 /
    // -0.83; its curvature within 3.2 % of the exact. In a run the line settles where the
    // scheme reads theta on the re-initialised phi, not on this one: the Bond 10 drop at R0/dx
    // 16 ends within +0.58 / +0.87 deg by the fitted profile (validation report).
    use std::f64::consts::PI;
    let cases = [
        // (theta, Bond, R0/dx, hydrostatic bound deg, arc bound deg)
        (30.0f64, 1.0f64, 10.0f64, 0.35f64, 0.35f64),
        (60.0, 1.0, 10.0, 0.65, 0.2),
        (90.0, 1.0, 10.0, 0.9, 0.1),
        (150.0, 1.0, 10.0, 4.9, 1.2),
        (60.0, 10.0, 16.0, 1.75, 0.25),
        (90.0, 10.0, 16.0, 3.8, 0.3),
        (120.0, 10.0, 16.0, 8.4, 1.9),
        (90.0, 10.0, 14.0, 5.4, 0.9),
        (90.0, 10.0, 12.0, 7.5, 0.95),
    ];
    for (theta_deg, bond, res, tol, tol_arc) in cases {
        let read = |fit: &str| {
            let mut sim = exact_sessile_drop_under_gravity_with(
                theta_deg,
                bond,
                res,
                false,
                &[("scheme.contact_fit", fit)],
            );
            force_points_on(&mut sim)
        };
        let (quadratic, hydrostatic, arc) = (
            read("\"quadratic\""),
            read("\"hydrostatic\""),
            read("\"hydrostatic_arc\""),
        );
        let lc2 = 1.0 / bond;
        let [b, _, height] = meniscus::engine::drop_shape::young_laplace_shape(
            0.5 * PI,
            lc2,
            theta_deg.to_radians(),
            1.0,
        )
        .expect("a shape");
        let kappa = 1.0 / b + height / lc2;
        let at = format!("{theta_deg} deg, Bond {bond}, R0/dx {res}");
        eprintln!(
            "exact drop {at}: quadratic {:?}, hydrostatic {:?}, arc {:?} (angle error deg, kappa / exact)",
            quadratic
                .iter()
                .map(|p| (p.1 - theta_deg, p.2 / kappa))
                .collect::<Vec<_>>(),
            hydrostatic
                .iter()
                .map(|p| (p.1 - theta_deg, p.2 / kappa))
                .collect::<Vec<_>>(),
            arc.iter()
                .map(|p| (p.1 - theta_deg, p.2 / kappa))
                .collect::<Vec<_>>()
        );
        assert_eq!(quadratic.len(), 2, "{at}: {quadratic:?}");
        assert_eq!(hydrostatic.len(), 2, "{at}: {hydrostatic:?}");
        for (q, h) in quadratic.iter().zip(&hydrostatic) {
            let (eq, eh) = (q.1 - theta_deg, h.1 - theta_deg);
            assert!(eh.abs() < tol, "{at}: hydrostatic {eh:+.2} deg");
            assert!(
                eh.abs() < eq.abs(),
                "{at}: {eh:+.2} against quadratic {eq:+.2}"
            );
            assert!(h.2 > q.2, "{at}: curvature {} against {}", h.2, q.2);
        }
        assert_eq!(arc.len(), 2, "{at}: {arc:?}");
        for a in &arc {
            assert!(
                (a.1 - theta_deg).abs() < tol_arc,
                "{at}: arc {:+.2} deg",
                a.1 - theta_deg
            );
            assert!(
                (a.2 / kappa - 1.0).abs() < 0.035,
                "{at}: arc kappa {}",
                a.2 / kappa
            );
        }
    }
}

#[test]
fn a_container_liquid_above_its_meniscus_has_its_depth_downwards() {
    // The exact 60 deg arc of the test above (concave, contact line at 0.8 W) with the phases
    // swapped: the liquid fills the upper part and meets the walls at 120 deg, the same
    // interface. Its depth, from the liquid towards the gas, is downwards: -0.1340 W, CASES.md's
    // 120 deg value (before, the case measured it upwards, +0.1340, a 0.268 W error).
    use meniscus::engine::diagnostics::record;
    use meniscus::engine::simulation::Simulation;
    let scene = super::support::preset("container", &[("theta", "120"), ("resolution", "20")]);
    let mut sim = Simulation::new(&scene).expect("scene");
    let r = 0.5 / 60f64.to_radians().cos();
    set_container_arc(&mut sim, [0.5, 0.8 + (r * r - 0.25).sqrt()], r, false);
    for i in 0..sim.parts.len() {
        sim.parts.phi[i] = -sim.parts.phi[i];
        if i >= sim.parts.n_wall {
            sim.parts.phase[i] = 1 - sim.parts.phase[i];
        }
    }
    let (rec, cv) = record(&mut sim);
    let depth = cv.measured.get("meniscus_depth").expect("depth");
    let exact = cv.analytic.get("meniscus_depth").expect("exact");
    assert!((exact + 0.13397).abs() < 1e-4, "{exact}");
    assert!((depth - exact).abs() < 5e-4, "{depth} vs {exact}");
    for k in [
        "contact_angle_left",
        "contact_angle_right",
        "contact_angle_height_width",
    ] {
        let a = rec.get(k).unwrap_or(f64::NAN);
        assert!((a - 120.0).abs() < 0.1, "{k} {a}");
    }
}

/// The force scheme's contact points (`Wetting::find_contact_points`, the local angle and
/// curvature the line force and the extension use) on an exact interface set as phi, located
/// by the simulation's own wall treatment after its phi update
/// (`Simulation::locate_contact_points`): per point, in order along the wall, (position along
/// the wall, local angle in deg, signed curvature kappa).
fn force_points_on(sim: &mut meniscus::Simulation) -> Vec<(f64, f64, f64)> {
    let mut p: Vec<(f64, f64, f64)> = sim
        .locate_contact_points()
        .iter()
        .map(|p| {
            let along = if p.side < 2 { p.x[1] } else { p.x[0] };
            (along, p.theta.to_degrees(), p.kappa)
        })
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    p
}

#[test]
fn the_force_schemes_contact_points_on_exact_caps_and_arcs() {
    // Sessile caps of the half-disc's area (R0 = 1) and container arcs set as phi before any
    // dynamics: the two contact points, where they sit, their local angle against theta and
    // their curvature against 1 / R. Measured, angle errors left / right (deg):
    //   caps at R0/dx 10: 30 +0.01 / +0.01, 60 -0.09 / -0.07, 90 -0.61 / -0.66, 120 -0.76 /
    //   -0.99, 150 -1.47 / -2.29 (the base is 2.4 h: the fits of the two lines overlap);
    //   at R0/dx 16: 30 +0.03 / -0.02, 60 -0.14 / +0.06, 90 -0.19 / -0.18, 120 -0.22 / -0.40,
    //   150 -0.15 / -0.21, 165 -0.08 / -0.04; kappa R 0.92 .. 1.01 at 16, 30 .. 150 (165:
    //   0.88 / 0.89).
    //   15 deg: +0.71 / +0.02 at 10, -0.04 / +0.31 at 16, kappa R 0.97 / 1.22 at 16. (Until
    //   session 40 it found no point on its exact cap at R0/dx 8 .. 16: the first fluid row
    //   meets the 15 deg wedge about 1.24 h from the line, beyond the h the search asked a
    //   crossing within; the radius now follows the wall's angle, issue #4 note, session 40.)
    // Positions within 4e-4 R0 of x0 -/+ R sin(theta) at 16 (165: 0.0027 / 0.0031; 15: 5e-4 /
    // 0.0035).
    use meniscus::engine::simulation::Simulation;
    // (theta, angle bound deg, position bound R0, |kappa R - 1| bound); positions and
    // curvatures checked at R0/dx 16 only.
    let at_10 = [
        (15.0f64, 0.8f64, 0.0f64, 0.0f64),
        (30.0, 0.05, 0.0, 0.0),
        (60.0, 0.15, 0.0, 0.0),
        (90.0, 0.8, 0.0, 0.0),
        (120.0, 1.2, 0.0, 0.0),
        (150.0, 2.5, 0.0, 0.0),
    ];
    let at_16 = [
        (15.0, 0.4, 0.004, 0.25),
        (30.0, 0.05, 5e-4, 0.02),
        (60.0, 0.2, 5e-4, 0.04),
        (90.0, 0.25, 5e-4, 0.04),
        (120.0, 0.5, 5e-4, 0.07),
        (150.0, 0.3, 0.001, 0.09),
        (165.0, 0.15, 0.004, 0.13),
    ];
    for (res, cases) in [("10", &at_10[..]), ("16", &at_16[..])] {
        for &(theta_deg, tol, tol_x, tol_kappa) in cases {
            let scene = super::support::preset(
                "sessile-drop",
                &[("theta", &theta_deg.to_string()), ("resolution", res)],
            );
            let mut sim = Simulation::new(&scene).expect("scene");
            let theta = theta_deg.to_radians();
            let (r, _, _) = meniscus::cases::circular_cap(0.5 * std::f64::consts::PI, theta);
            let d = sim.domain;
            let x0 = 0.5 * (d.min[0] + d.max[0]);
            let c = [x0, d.min[1] - r * theta.cos()];
            for i in 0..sim.parts.len() {
                let x = sim.parts.x[i];
                let phi = r - ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2)).sqrt();
                sim.parts.phi[i] = phi;
                if i >= sim.parts.n_wall {
                    sim.parts.phase[i] = u8::from(phi > 0.0);
                }
            }
            let p = force_points_on(&mut sim);
            eprintln!("cap {theta_deg} at R0/dx {res}: {p:?} (R {r:.4})");
            assert_eq!(p.len(), 2, "{theta_deg} at {res}: {p:?}");
            for (k, &(x, a, kappa)) in p.iter().enumerate() {
                let exact = x0 + if k == 0 { -1.0 } else { 1.0 } * r * theta.sin();
                assert!(
                    (a - theta_deg).abs() < tol,
                    "{theta_deg} at {res}: angle {a}"
                );
                if res == "16" {
                    assert!(
                        (x - exact).abs() < tol_x,
                        "{theta_deg}: x {x} against {exact}"
                    );
                    let kr = kappa * r;
                    assert!((kr - 1.0).abs() < tol_kappa, "{theta_deg}: kappa R {kr}");
                }
            }
        }
    }
    // Container arcs at W/dx 20, set as in the diagnostics test above (contact heights 0.8 W
    // concave, 0.4 W convex). Measured, angle errors (deg) / contact heights (W) / kappa R,
    // left and right: 15 -0.84 / -1.78, +0.0072 / +0.0115, 0.86 / 0.88; 30 -0.22 / -0.34,
    // +0.0014 / +0.0016, 0.93 / 0.94; 60 +0.03 / -0.08, +0.0001, 0.98 / 1.00; 120 +0.11 /
    // +0.06, -0.0002, 1.00 / 0.99; 150 -0.07 / -0.10, -0.0007, 0.92; 165 +4.38 / +2.00,
    // -0.023 / -0.012, 0.91 / 0.88. The 15 deg wedge of the wetting phase (the liquid at 15,
    // the gas at 165) reads 1-4 deg thinner here and +2.1 / +2.4 thicker with the contact at
    // 0.47 W: at a thin wedge the local angle depends on where the line sits between the
    // particle rows by that much, and the force scheme's equilibrium with it (issue #4 note,
    // session 36).
    for (theta_deg, tol, tol_y, tol_kappa) in [
        (15.0f64, 2.0f64, 0.012f64, 0.15f64),
        (30.0, 0.4, 0.002, 0.07),
        (60.0, 0.1, 2e-4, 0.02),
        (120.0, 0.15, 3e-4, 0.01),
        (150.0, 0.15, 0.001, 0.08),
        (165.0, 4.6, 0.025, 0.13),
    ] {
        let (mut sim, r, level) = exact_container_arc(theta_deg);
        let p = force_points_on(&mut sim);
        eprintln!("arc {theta_deg} at W/dx 20: {p:?} (R {r:.4})");
        assert_eq!(p.len(), 2, "{theta_deg}: {p:?}");
        for &(y, a, kappa) in &p {
            assert!((a - theta_deg).abs() < tol, "{theta_deg}: angle {a}");
            assert!((y - level).abs() < tol_y, "{theta_deg}: height {y}");
            let kr = kappa.abs() * r;
            assert!((kr - 1.0).abs() < tol_kappa, "{theta_deg}: kappa R {kr}");
        }
    }
}

#[test]
fn a_container_meniscus_whose_circle_misses_a_wall_is_read_at_its_nearest_point() {
    // A 15 deg meniscus is nearly a semicircle: 0.016 W off the middle (a third of a spacing at
    // W/dx 20, as measured when run to rest) its circle no longer reaches the near wall. phi
    // is set to the signed distance to such an arc (radius 0.5 W, centre (0.516 W, 0.93 W),
    // liquid below it): the far wall's angle is the arc's, acos(0.484 / 0.5) = 14.5 deg, and
    // the near wall's reads 0 at the circle's centre height (the height was NaN, and with it the
    // meniscus depth); the local angle there stays undefined (the interface runs along the wall).
    use meniscus::engine::diagnostics::record;
    use meniscus::engine::simulation::Simulation;
    let scene = super::support::preset("container", &[("theta", "15"), ("resolution", "20")]);
    let mut sim = Simulation::new(&scene).expect("scene");
    let (c, r) = ([0.516, 0.93], 0.5);
    set_container_arc(&mut sim, c, r, false);
    let (rec, cv) = record(&mut sim);
    let g = |k: &str| rec.get(k).unwrap_or(f64::NAN);
    eprintln!(
        "left {:.3} (local {:.3}) at {:.4}, right {:.3} (local {:.3}) at {:.4}, depth {:?}",
        g("contact_angle_left"),
        g("contact_angle_local_left"),
        g("contact_left"),
        g("contact_angle_right"),
        g("contact_angle_local_right"),
        g("contact_right"),
        cv.measured.get("meniscus_depth")
    );
    let right = (0.484f64 / 0.5).acos().to_degrees();
    assert!((g("contact_angle_right") - right).abs() < 1.0, "{right}");
    assert!(g("contact_angle_left") < 1e-6);
    assert!((g("contact_left") - c[1]).abs() < 0.02);
    assert!(g("contact_angle_local_left").is_nan());
    assert!((g("contact_angle_local_right") - right).abs() < 2.0);
    // Depth: the mean contact height (the centre's at the near wall, the arc's at the far one)
    // less the arc's level at mid-gap. Since session 33 the contact heights are the
    // interface's own (a circle through its crossings within 2 h of each wall, read at its
    // point nearest the wall when it misses it, as the one arc is): measured +0.0024 W (the
    // one arc's wall points: within 0.005).
    let arc = |x: f64| c[1] - (r * r - (x - c[0]).powi(2)).sqrt();
    let exact = 0.5 * (c[1] + arc(1.0)) - arc(0.5);
    let depth = cv.measured.get("meniscus_depth").expect("depth");
    assert!((depth - exact).abs() < 0.005, "{depth} vs {exact}");
    // The clamped angle is flagged at the final record, on the near wall only.
    let mut q = meniscus::engine::quality::Quality::default();
    q.observe(&sim, &rec);
    assert!(q.warnings().is_empty(), "{:?}", q.warnings());
    sim.time = scene.time.end;
    q.observe(&sim, &rec);
    let w: Vec<_> = q
        .warnings()
        .into_iter()
        .map(|w| (w.code.as_str(), w.side))
        .collect();
    assert_eq!(w, [("arc_misses_wall", Some("x_min".to_string()))], "{w:?}");
    // One line of prose: no run of spaces left by a broken string continuation.
    let msg = &q.warnings()[0].message;
    assert!(!msg.contains("  "), "{msg}");
}

#[test]
fn sessile_caps_at_30_and_150_hold_their_angle() {
    // The wall condition at the extreme angles the CI covers, on caps started at equilibrium
    // (R0/dx = 14, 4 reference times): the drop must stay the cap it is. Measured with the
    // preset's scheme (the contact-line force scheme): 30: +0.01 / +0.03 deg, width -0.05 %,
    // height +0.04 %, area -0.04 %; 150: +0.34 / +0.28 deg, width -1.07 %, height +0.09 %,
    // area -0.20 %. (The level-set wall condition, the preset's until session 23: 30: -0.01 /
    // -0.00 deg, width and height 1e-4, area -0.04 %; 150: +0.61 / +0.53 deg, width -1.9 %,
    // height +0.2 %, area -0.16 %.) From the half-disc at R0/dx 10 the force scheme reaches
    // 150 within 2.7 deg; the level-set condition lifts off (issue #4 notes).
    for theta in ["30", "150"] {
        let s = run_sessile(&[
            ("theta", theta),
            ("initial_angle", theta),
            ("resolution", "14"),
            ("end_times", "4"),
        ]);
        super::support::assert_errors_within(
            &s,
            &[
                ("contact_angle_left", 1.0),
                ("contact_angle_right", 1.0),
                ("base_width", 0.025),
                ("height", 0.01),
                ("liquid_area", 0.01),
            ],
        );
    }
}

/// A contact-line scheme (`scheme.contact_line`, shifting 0.1, plus `sets`) from a half-disc
/// at R0/dx = 10, 6 reference times, over the jitter seeds `seeds`: every run must complete;
/// returns the worse side's |angle error| and the contour-area error per seed.
fn over_seeds(
    scheme: &str,
    theta: &str,
    seeds: std::ops::Range<u64>,
    sets: &[(&str, &str)],
) -> Vec<(f64, f64)> {
    let scheme = format!("\"{scheme}\"");
    seeds
        .map(|seed| {
            let seed = seed.to_string();
            let mut all = vec![
                ("theta", theta),
                ("resolution", "10"),
                ("end_times", "6"),
                ("seed", &seed),
                ("scheme.contact_line", &scheme),
                ("scheme.shifting", "0.1"),
            ];
            all.extend_from_slice(sets);
            worse_side_and_area(&run_sessile(&all))
        })
        .collect()
}

/// The worse side's |contact-angle error| (deg) and the contour-area error of a sessile run.
fn worse_side_and_area(s: &meniscus::engine::run::Summary) -> (f64, f64) {
    let e = |k| super::support::error_of(s, k);
    let worse = e("contact_angle_left")
        .abs()
        .max(e("contact_angle_right").abs());
    (worse, e("liquid_area"))
}

/// Runs `over_seeds` and asserts that at least `min_within` of them reach the angle within
/// `tol` degrees on both sides and that every contour-area error is below `area`; returns the
/// runs for further checks.
#[allow(clippy::too_many_arguments)]
fn check_over_seeds(
    scheme: &str,
    theta: &str,
    seeds: std::ops::Range<u64>,
    sets: &[(&str, &str)],
    tol: f64,
    min_within: usize,
    area: f64,
) -> Vec<(f64, f64)> {
    let runs = over_seeds(scheme, theta, seeds, sets);
    eprintln!("{scheme} {theta}: {runs:?}");
    assert!(
        runs.iter().filter(|r| r.0 < tol).count() >= min_within,
        "{runs:?}"
    );
    assert!(runs.iter().all(|r| r.1.abs() < area), "{runs:?}");
    runs
}

/// `check_over_seeds` for `scheme.contact_line = "extended"`.
/// The extended scheme's settings in these tests, as measured: shifting 0.1 without the
/// stabilised projection.
const EXTENDED_SETS: &[(&str, &str)] = &[("scheme.pressure_stabilisation", "0")];

fn check_extended(theta: &str, seeds: u64, tol: f64, min_within: usize, area: f64) {
    check_over_seeds(
        "extended",
        theta,
        0..seeds,
        EXTENDED_SETS,
        tol,
        min_within,
        area,
    );
}

#[test]
fn level_set_contact_line_reaches_60_and_120_degrees_over_seeds() {
    // The level-set wall condition (`contact_line` fitted, with shifting 0.1 and tau 0.01; the
    // preset's scheme until session 23) from the half-disc at R0/dx = 10, seeds 0..2 (at 60
    // deg 1 and 2 here). Measured over seeds 0..5 (worse side): 60: 0.27, 0.62, 0.68, 1.25, 1.24, 1.50 deg, area +0.17 .. +0.30 %;
    // 120: 0.58, 1.31, 2.98, 5.71, 1.82, 1.83 deg, area -0.50 .. -0.61 % (unshifted: 60 1 of
    // 6 within 2 deg, 120 2 of 6, one of each diverged).
    // Seed 0 at 60 deg is `sessile_drop_spreads_from_90_to_60` (the same run, its bounds as
    // tight as these).
    check_over_seeds("fitted", "60", 1..3, &[], 1.0, 2, 0.004);
    let runs = check_over_seeds("fitted", "120", 0..3, &[], 1.5, 2, 0.007);
    assert!(runs.iter().all(|r| r.0 < 3.5), "{runs:?}");
}

#[test]
fn level_set_contact_line_reaches_60_degrees_on_the_side_walls_and_the_ceiling() {
    // Issue #4 case 4: the same physics rotated, with the level-set wall condition (shifting
    // 0.1, tau 0.01; the preset's until session 23), seeds 1 and 2 (the floor's seed-0 run is
    // the test above; the force scheme's rotated drop: the test below). Measured (worse side): x_min 0.33 / 1.95,
    // x_max 0.15 / 0.58, ceiling 1.37 / 0.30 deg, contour area +0.11 .. +0.26 %; seed 0:
    // 1.11 / 4.13 / 0.19 deg; the floor over seeds 0..2: 0.27 / 0.62 / 0.68 deg.
    let mut runs = Vec::new();
    for side in ["0", "1", "3"] {
        for seed in ["1", "2"] {
            let s = run_sessile(&[
                ("theta", "60"),
                ("resolution", "10"),
                ("end_times", "6"),
                ("side", side),
                ("seed", seed),
                FITTED,
            ]);
            let (worse, area) = worse_side_and_area(&s);
            runs.push((side, seed, worse, area));
        }
    }
    eprintln!("preset, 60 deg, rotated: {runs:?}");
    assert!(runs.iter().all(|r| r.2 < 2.0), "{runs:?}");
    assert!(runs.iter().filter(|r| r.2 < 1.5).count() >= 5, "{runs:?}");
    assert!(runs.iter().all(|r| r.3.abs() < 0.004), "{runs:?}");
}

#[test]
fn extended_contact_line_spreads_to_60_degrees_over_seeds() {
    // The moving line is sensitive to the cloud: with the default scheme the 60 deg drop of
    // seeds 0..5 reads (worse side) 2.0, 13.4, 3.3, diverged, 21.1, 4.4 deg (1 of 6 within
    // 2 deg). Extended (measured): 1.5, 1.8, 0.6, 0.4, 1.7, 17.4 deg (seed 5: one side
    // overshoots), contour area +0.53, +1.22, +0.55, +0.44, +0.54, +1.37 %.
    check_extended("60", 6, 2.0, 5, 0.015);
}

#[test]
fn extended_contact_line_dewets_to_120_degrees_over_seeds() {
    // Default scheme, seeds 0..5 (worse side): 3.8, 0.7, 1.1, 14.6, 4.1, diverged (2 of 6
    // within 2 deg). Extended (measured): 1.1, 19.1, 3.9, 2.04, 1.0, 1.5 deg, contour area
    // -0.69, -0.47, -0.68, -0.68, -0.61, -0.65 %.
    check_extended("120", 6, 2.1, 4, 0.008);
}

#[test]
fn extended_contact_line_spreads_to_30_degrees_over_seeds() {
    // Default scheme, seeds 0..2: the line stalls 20-25 deg short (24.1 / 25.5, 22.5 / 24.3,
    // 20.8 / 20.3). Extended (measured): 1.4, 11.0, 1.6 deg; contour area +1.2, +2.4,
    // +4.7 % (target 1 %, NOT met: the particles keep their area, the c~ = 0.5 contour of a
    // cap 5.6 dx thick, under 2 h, reads it thick).
    // With the re-initialisation before session 45 (`reinit_support` false): with the support
    // test, the default since, the same runs stall 9.2 / 9.9 / 12.0 deg short (area +3.8 / +4.8
    // / +4.2 %): here the gas phi ahead of the line collapsing along the floor led the line on.
    let sets = [EXTENDED_SETS, &[("scheme.reinit_support", "false")]].concat();
    check_over_seeds("extended", "30", 0..3, &sets, 2.0, 2, 0.05);
}

/// The contact-line force scheme's settings in these tests: the stabilised projection (tau
/// 0.01; without it a 30 deg run of seed 0 grew a pressure mode in the gas ahead of the line).
const FORCE_SETS: &[(&str, &str)] = &[("scheme.pressure_stabilisation", "0.01")];

#[test]
fn force_contact_line_spreads_to_60_degrees_over_seeds() {
    // `scheme.contact_line = "force"`: a neutral wall phi and the unbalanced Young force
    // sigma (cos theta - cos theta_d) at each contact point. Measured over seeds 0..5 (worse
    // side): 0.65, 0.17, 0.11, 0.32, 0.38, 0.20 deg, area +0.33 .. +0.48 % (default 1 of 6
    // within 2 deg, extended 5 of 6). Seeds 0 and 1 here (CI time).
    check_over_seeds("force", "60", 0..2, FORCE_SETS, 1.0, 2, 0.006);
}

#[test]
fn force_contact_line_dewets_to_120_degrees_over_seeds() {
    // Measured over seeds 0..5: 0.14, 0.56, 0.74, 0.58, 0.35, 0.56 deg, area -0.54 .. -0.62 %
    // (default 2 of 6 within 2 deg, extended 4 of 6 within 2.1). Seeds 0 and 1 here.
    check_over_seeds("force", "120", 0..2, FORCE_SETS, 1.0, 2, 0.007);
}

#[test]
fn force_contact_line_spreads_to_30_degrees_over_seeds() {
    // Measured over seeds 0..2: 2.85, 1.57, 1.62 deg; contour area +0.94, +1.48, +2.15 % (the
    // 1 % target NOT met in two: a cap 5.6 dx thick, under 2 h, reads thick by its c~ = 0.5
    // contour). Default: stalls 20-25 deg short; extended: 1.4, 11.0, 1.6 deg.
    // These with the re-initialisation before session 45 (`reinit_support` false). With the
    // support test (the default since, second part) the same seeds read 2.45, 1.35, 4.06 deg,
    // contour area +1.56, +1.74, +3.43 %: the gas phi ahead of the line no longer collapses
    // along the floor, and that collapse had led the line on (the extended scheme loses more).
    let old = [FORCE_SETS, &[("scheme.reinit_support", "false")]].concat();
    let runs = check_over_seeds("force", "30", 0..3, &old, 2.0, 2, 0.025);
    assert!(runs.iter().all(|r| r.0 < 3.0), "{runs:?}");
    let runs = check_over_seeds("force", "30", 0..3, FORCE_SETS, 2.5, 2, 0.036);
    assert!(runs.iter().all(|r| r.0 < 4.3), "{runs:?}");
}

#[test]
fn checked_reinitialisation_keeps_a_long_30_degree_spread_settled() {
    // The preset run to rest (20 reference times, R0/dx 10) with the re-initialisation
    // checked against the sampled zero level (`scheme.reinit_check` 0.5, with its in-cloud
    // refusal). Unchecked, the gas ahead of the line keeps a stale phi that re-initialisation
    // ratchets to zero along the first wall layer: measured -2.26 deg and not settled at
    // R0/dx 10, break-up at 12. Checked (measured): +0.89 deg, width -0.67 %, height +2.2 %,
    // area +1.68 % (the 1 % target NOT met, as at 6 reference times), at rest (no warning).
    let s = run_sessile(&[
        ("theta", "30"),
        ("resolution", "10"),
        ("end_times", "20"),
        ("scheme.reinit_check", "0.5"),
    ]);
    let (worse, area) = worse_side_and_area(&s);
    assert!(worse < 1.2 && area.abs() < 0.02, "{worse} {area}");
    super::support::assert_errors_within(&s, &[("base_width", 0.01), ("height", 0.025)]);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn force_contact_line_holds_on_a_side_wall_and_the_ceiling() {
    // The 60 deg drop of seed 0 rotated onto x_max and the ceiling (same physics). Measured:
    // x_max -0.08 / -0.23, ceiling -0.55 / -0.59 deg, area +0.43 / +0.41 % (x_min, not run
    // here: +0.16 / +0.05, +0.33 %; the default: x_max -9.6 / -6.6 deg, x_min and ceiling
    // diverge).
    for side in ["1", "3"] {
        let s = run_sessile(&[
            ("theta", "60"),
            ("resolution", "10"),
            ("end_times", "6"),
            ("side", side),
            ("scheme.contact_line", "\"force\""),
            ("scheme.shifting", "0.1"),
            ("scheme.pressure_stabilisation", "0.01"),
        ]);
        eprintln!(
            "force, side {side}: {:?}",
            s.errors.as_ref().map(|e| &e.values)
        );
        super::support::assert_errors_within(
            &s,
            &[
                ("contact_angle_left", 1.0),
                ("contact_angle_right", 1.0),
                ("liquid_area", 0.006),
            ],
        );
    }
}

/// A 1 mm water drop in air (SI: rho 1000 / 1.2 kg/m^3, mu 1e-3 / 1.8e-5 Pa s, sigma
/// 0.072 N/m; Oh = 3.7e-3, density ratio 833, viscosity ratio 56) on the floor, 5 capillary
/// times sqrt(rho R0^3 / sigma) = 3.7 ms each unless `sets` says otherwise.
fn water_air_sessile(theta: &str, sets: &[(&str, &str)]) -> meniscus::engine::run::Summary {
    let mut all = vec![
        ("theta", theta),
        ("initial_angle", theta),
        ("radius", "1e-3"),
        ("sigma", "0.072"),
        ("density_in", "1000"),
        ("density_out", "1.2"),
        ("viscosity_in", "1e-3"),
        ("viscosity_out", "1.8e-5"),
        ("resolution", "10"),
        ("end_times", "5"),
    ];
    all.extend_from_slice(sets);
    run_sessile(&all)
}

#[test]
fn water_air_sessile_drops_at_30_and_90_hold() {
    // Issue #7: water/air sessile drops must complete. Caps started at equilibrium, R0/dx = 10.
    // Before the capillary step carried sqrt(rho_mean / rho_max), the 90 deg drop grew a
    // gas-side current (max|v| 0.005 -> 0.14 m/s) and blew up after ~1100 steps. Measured:
    // 30 with the preset's scheme (the contact-line force scheme): +0.001 / -0.004 deg, width
    // -1e-4, height -1e-4, area -0.08 % (the level-set wall condition with shifting: -0.02 /
    // -0.01 deg, +2e-4, -3e-4, -0.07 %; unshifted -0.016 / -0.014 deg, 1e-4, -3e-4, -0.07 %,
    // max|v| 1.5e-4 m/s); 90 unshifted (level-set): +1.10 / +0.25 deg, width -0.8 %, height
    // +0.4 %, area -0.18 %, max|v| 0.019 m/s.
    let s = water_air_sessile("30", &[]);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 0.1),
            ("contact_angle_right", 0.1),
            ("base_width", 0.002),
            ("height", 0.002),
            ("liquid_area", 0.002),
        ],
    );
    let s = water_air_sessile("90", UNSHIFTED);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 1.5),
            ("contact_angle_right", 1.5),
            ("base_width", 0.012),
            ("height", 0.007),
            ("liquid_area", 0.003),
        ],
    );
    // The preset's scheme (the contact-line force scheme, shifting 0.1, tau 0.01; the 30 deg
    // cap above is run with it). Measured: +0.09 / +0.10 deg, width -0.13 %, height +0.13 %,
    // area -0.13 % (the level-set wall condition with shifting: -1.66 / -0.76 deg, width
    // +1.40 %, height -0.80 %, area -0.15 %).
    let s = water_air_sessile("90", &[]);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 2.0),
            ("contact_angle_right", 1.2),
            ("base_width", 0.016),
            ("height", 0.01),
            ("liquid_area", 0.003),
        ],
    );
}

#[test]
fn water_air_sessile_drop_at_150_holds() {
    // R0/dx = 14 (at 10 the 150 deg base is narrower than 2.5 h and the drop lifts off, as at
    // equal densities), 4 capillary times, the level-set wall condition (the preset's scheme
    // until session 23). Measured: +0.43 / +0.16 deg, width -0.81 %, height +0.02 %, area
    // -0.16 % (unshifted: +0.35 / +0.35 deg, -0.95 %, +0.01 %, -0.16 %). The preset's force
    // scheme: +0.68 / +0.89 deg, width -2.40 % (the 2 % target missed), height +0.15 %, area
    // -0.21 %; not asserted here.
    let s = water_air_sessile("150", &[("resolution", "14"), ("end_times", "4"), FITTED]);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 0.7),
            ("contact_angle_right", 0.7),
            ("base_width", 0.015),
            ("height", 0.005),
            ("liquid_area", 0.003),
        ],
    );
}

#[test]
fn sessile_drop_at_bond_1_takes_the_young_laplace_shape() {
    // Bond 1 (l_c = R0), 90 deg, density ratio 10, from the half-disc, R0/dx = 10, 6 reference
    // times: the Young-Laplace shape of the same area (CASES.md first integral; width 2.269 R0,
    // height 0.883 R0). Under gravity the errors take the local angle and the interface's own
    // wall points: the circles fitted away from the wall read 74 deg and a base 7-11 % wide
    // (the validation report's "no" before session 10). Measured with the level-set wall
    // condition (shifting 0.1, tau 0.01): local angles -0.49 / -0.91 deg, width +1.13 %, height -0.98 %, contour area -0.31 %
    // (unshifted: -0.10 / +0.83 deg, +0.73 %, -0.80 %, -0.40 %; R0/dx 8: -1.6 / -1.4 deg,
    // +5.7 %, -2.6 %; 12: -0.76 / -0.90 deg, +1.1 %, -0.90 %). These are the level-set wall
    // condition's (the preset's scheme until session 23). The preset's force scheme: local
    // angles +0.84 / +0.02 deg, width -1.35 %, height +0.78 %, contour area -0.11 % (the 2 %
    // and 3 % targets met; the width outside this test's bound).
    // Since session 44 the errors' angles and width are those of the Young-Laplace profile
    // fitted to each half (drop-shape analysis; it reads the exact drop within 0.02 deg where
    // the local angles read -0.49 / -0.47 deg, test angles_and_widths_of_exact_drops_under_
    // gravity): -1.33 / -1.56 deg, width +1.27 %; the local readings keep their bounds.
    let s = run_sessile(&[
        ("theta", "90"),
        ("bond", "1"),
        ("density_out", "0.1"),
        ("resolution", "10"),
        ("end_times", "6"),
        FITTED,
    ]);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_local_left", 1.0),
            ("contact_angle_local_right", 1.5),
            ("base_width_local", 0.012),
            ("contact_angle_left", 1.5),
            ("contact_angle_right", 1.7),
            ("base_width", 0.014),
            ("height", 0.012),
            ("liquid_area", 0.006),
        ],
    );
}

/// The 60 deg drop at Bond 1 of the two tests below: density ratio 10, from the half-disc, R0/dx
/// 10, 6 reference times, `scheme.contact_line = "force"` with shifting 0.1 and tau 0.01.
const BOND_1_FORCE_60: &[(&str, &str)] = &[
    ("theta", "60"),
    ("bond", "1"),
    ("density_out", "0.1"),
    ("resolution", "10"),
    ("end_times", "6"),
    ("scheme.contact_line", "\"force\""),
    ("scheme.shifting", "0.1"),
    ("scheme.pressure_stabilisation", "0.01"),
];

#[test]
fn force_contact_line_under_gravity_at_60_degrees() {
    // Bond 1, 60 deg, ratio 10, from the half-disc, R0/dx = 10, 6 reference times, with
    // `scheme.contact_line = "force"` (shifting 0.1, tau 0.01). Measured, seeds 0 / 1 / 2: local
    // angles -0.99 / -2.26, -0.38 / -0.01, +0.19 / +0.36 deg; width +0.68, -0.87, -0.90 %;
    // height +0.80, +1.08, +0.94 %; contour area +0.59, +0.55, +0.47 %. The default scheme:
    // -6.7 / -4.2, +1.7 / +2.9, +9.4 / -4.2 deg, height -3.3, +1.1, +6.1 %. Seed 0 here.
    // The fitted Young-Laplace profile (the errors' angles and width since session 44), seed
    // 0: +0.52 / +0.54 deg, width -0.21 %.
    // Measured with the re-initialisation before session 45 (`reinit_support` false). With the
    // support test (the default since) the same run reads +0.49 / +0.87 deg, width -0.32 %,
    // height +0.94 %, contour area +0.69 %: the drop is still spreading at t = 6 (the angles
    // fell 0.6 deg over the last 1.5 s in both), and the two part at the level of a seed's
    // change (seeds 0..2 above spread by 2 deg). With the quadratic contact fit (the default
    // until session 48; the default's fit under gravity is the test below).
    let s = run_sessile(
        &[
            BOND_1_FORCE_60,
            &[
                ("scheme.reinit_support", "false"),
                ("scheme.contact_fit", "\"quadratic\""),
            ],
        ]
        .concat(),
    );
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_local_left", 1.5),
            ("contact_angle_local_right", 2.8),
            ("base_width_local", 0.012),
            ("contact_angle_left", 0.8),
            ("contact_angle_right", 0.8),
            ("base_width", 0.005),
            ("height", 0.012),
            ("liquid_area", 0.008),
        ],
    );
}

#[test]
fn the_default_contact_fit_under_gravity_holds_the_60_degree_drop_at_bond_1() {
    // The scene of the test above with the default re-initialisation and contact fit
    // (`scheme.contact_fit` `auto`: hydrostatic, l_c = R0 = 10 spacings). Measured: fitted
    // Young-Laplace angles +0.07 / +0.33 deg (quadratic, old re-initialisation: +0.52 / +0.54;
    // default re-initialisation +0.49 / +0.87), width +0.20 %, height +0.42 %, contour area
    // +0.77 %, kinetic energy 2.5e-6 J/m at t = 6 (settled). The local angles read -4.02 / -0.96
    // deg and the local width +1.78 %; on the exact drop of this scene they read +3.84 / +3.85
    // deg and -0.38 % (the local circle within 2 h misses the curvature gradient: test
    // `angles_and_widths_of_exact_drops_under_gravity`), so they are not the errors here and
    // are held only where they are.
    let s = run_sessile(BOND_1_FORCE_60);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 0.25),
            ("contact_angle_right", 0.5),
            ("base_width", 0.004),
            ("height", 0.0065),
            ("liquid_area", 0.009),
            ("contact_angle_local_left", 4.3),
            ("contact_angle_local_right", 1.3),
            ("base_width_local", 0.02),
        ],
    );
}

#[test]
fn a_bond_10_puddle_comes_to_rest_and_the_gas_phi_keeps_its_distance() {
    // Bond 10, 90 deg, density ratio 10, from the half-disc, R0/dx 12 (l_c 3.8 spacings, warned
    // unresolved), the preset's force scheme, 3 reference times. Before session 45 the closest-
    // point re-initialisation (every other step here) took up to a quarter off |phi| towards
    // zeros that only the one-sided models next to the floor had: the gas along the floor
    // ratcheted to phi = 0 from t = 1, the wall phi extrapolated from it changed sign far
    // from the drop, and from t = 1.8 the line force at those false contact points drove the
    // puddle (`reinit_support` false, measured: kinetic energy 0.025 J/m at the end, 171 wall
    // particles in slip, fitted left angle -22.8 deg, width +17.5 %, contour area +7.4 %; at
    // R0/dx 16 over 12 reference times it spread to 51 / 66 deg). With the support test
    // (measured): 3.9e-5 J/m, 44 in slip, fitted angles +5.01 / +6.20 deg, width -4.18 %, height
    // +5.09 %, contour area +0.68 % (the 2 and 3 % targets missed at this l_c; R0/dx 16 over 12
    // reference times: +1.70 / +1.49 deg, width -1.01 %, height +2.41 %), and no gas particle
    // more than 2 h from the liquid below 0.78 of its distance minus h (before: phi = 0).
    // The default contact fit (`auto`) is the quadratic here (l_c under 4 spacings). With the
    // hydrostatic fit (measured, 6 reference times) the line kept moving: kinetic energy
    // 8.1e-4 J/m at t = 3 and 1e-4 at 6, local angles jumping by 10-15 deg, fitted angles
    // +1.35 / +1.21 deg, height +5.9 %.
    use meniscus::engine::run::Status;
    let scene = super::support::preset(
        "sessile-drop",
        &[
            ("theta", "90"),
            ("bond", "10"),
            ("density_out", "0.1"),
            ("resolution", "12"),
            ("end_times", "3"),
        ],
    );
    let (s, records, sim) = run_scene(&scene);
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let last = records.last().expect("records");
    let ke = last.get("kinetic_energy").expect("kinetic_energy");
    let slipping = last.get("wall_slipping").expect("wall_slipping");
    let h = scene.smoothing_factor * scene.spacing;
    let p = &sim.parts;
    let liquid: Vec<[f64; 2]> = (p.n_wall..p.len())
        .filter(|&i| p.phase[i] != 0)
        .map(|i| p.x[i])
        .collect();
    let worst = (p.n_wall..p.len())
        .filter(|&i| p.phase[i] == 0)
        .filter_map(|i| {
            let d = liquid
                .iter()
                .map(|y| ((y[0] - p.x[i][0]).powi(2) + (y[1] - p.x[i][1]).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min);
            (d > 2.0 * h).then(|| p.phi[i].abs() / (d - h))
        })
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "Bond 10 puddle: KE {ke:.3e} J/m, {slipping} wall particles in slip, gas |phi| / (d - h) at least {worst:.3}"
    );
    assert!(ke < 2e-4, "kinetic energy {ke}");
    assert!(slipping < 60.0, "{slipping} wall particles in slip");
    assert!(worst > 0.7, "gas phi collapsed: |phi| / (d - h) = {worst}");
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 5.5),
            ("contact_angle_right", 6.7),
            ("base_width", 0.045),
            ("height", 0.055),
            ("liquid_area", 0.008),
        ],
    );
}

#[test]
fn water_air_drop_of_1_mm_under_gravity() {
    // A 1 mm water drop (R0 of the half-disc of the same area) at 60 deg under gravity, Bond
    // rho g R0^2 / sigma = 0.136 (g = 9.8 m/s^2), from the cap: the height against the exact
    // first integral (CASES.md), 0.784 mm here (2 % below the cap without gravity). The circle
    // fit does not apply to a drop flattened by gravity; the local angle at the contact line
    // and the interface's own wall points do (the case's errors use them under gravity).
    // Measured: height +0.03 %, width -0.16 % (the circles' wall points: +0.8 %), local angles
    // -1.43 / -0.71 deg (circle fit 57.9 / 58.1 deg), contour area -0.22 %: the unshifted
    // scheme. The drop still oscillates at 5 capillary times (height 0.766 - 0.788 mm over the
    // last three), so the figure is read at a phase of that oscillation.
    // The fitted Young-Laplace profile (the errors' angles and width since session 44):
    // -0.04 / +0.05 deg, width -0.09 %; the preset's scheme below +0.14 / +0.15 deg, -0.19 %.
    let mut sets = vec![("bond", "0.136")];
    sets.extend_from_slice(UNSHIFTED);
    let s = water_air_sessile("60", &sets);
    super::support::assert_errors_within(
        &s,
        &[
            ("height", 0.003),
            ("base_width_local", 0.005),
            ("base_width", 0.003),
            ("contact_angle_left", 0.3),
            ("contact_angle_right", 0.3),
            ("liquid_area", 0.003),
        ],
    );
    let v = serde_json::to_value(&s).expect("summary");
    for k in ["contact_angle_local_left", "contact_angle_local_right"] {
        let a = v["final"][k].as_f64().expect(k);
        assert!((a - 60.0).abs() < 2.0, "{k} {a}");
    }
    // Under gravity the summary's angles are the fitted profile's (the circle's read 57.9 /
    // 58.1 deg here).
    let angles = &v["final"]["contact_angle_deg"];
    assert_eq!(angles["fit"], "profile");
    for k in ["left", "right"] {
        let a = angles[k].as_f64().expect(k);
        assert!((a - 60.0).abs() < 0.3, "{k} {a}");
    }
    // The preset's scheme (the contact-line force scheme, shifting 0.1, tau 0.01). Measured:
    // height +0.04 %, width -0.58 %, local angles -0.06 / -0.06 deg, contour area -0.12 %
    // (the level-set wall condition with shifting: +1.33 %, -1.12 %, -0.88 / -0.27 deg,
    // -0.16 %; the oscillation's phase at the end differs between the runs).
    let s = water_air_sessile("60", &[("bond", "0.136")]);
    super::support::assert_errors_within(
        &s,
        &[
            ("height", 0.017),
            ("base_width_local", 0.014),
            ("contact_angle_local_left", 1.2),
            ("contact_angle_local_right", 0.6),
            ("base_width", 0.005),
            ("contact_angle_left", 0.4),
            ("contact_angle_right", 0.4),
            ("liquid_area", 0.003),
        ],
    );
}

#[test]
fn contact_line_friction_is_the_backward_euler_drag_of_the_line() {
    // scheme.contact_line_friction (issue #4 note, session 24): at each contact point the line
    // feels F_f = -zeta U / (1 + dt zeta k) on top of the Young force, U the mass-weighted fluid
    // velocity along the wall at the line. Exact properties, on the 90 deg half-disc of the
    // preset with a uniform velocity u along the floor (so U = u t exactly):
    // - dt -> 0: F_f = -zeta U (the friction law itself);
    // - backward Euler: (zeta U / |F_f| - 1) / (dt zeta) is the same k for every dt, and the line
    //   velocity after the step, U / (1 + dt zeta k), is never reversed;
    // - the Young force (the returned total) does not depend on zeta or on u.
    use meniscus::engine::neighbours::Neighbours;
    let scene = super::support::preset("sessile-drop", &[("theta", "60"), ("resolution", "10")]);
    let mut sim = meniscus::Simulation::new(&scene).expect("scene");
    let (dom, h, dx, vol) = (sim.domain, sim.h, sim.dx, sim.particle_area());
    let u = 0.3;
    for v in sim.parts.v.iter_mut() {
        *v = [u, 0.0];
    }
    let mut nb = Neighbours::default();
    nb.build(&dom, &sim.parts.x, h);
    let nw = sim.parts.n_wall;
    // The line force of each contact point: sum_i f_i V over the fluid particles on its side of
    // the drop (the two points are two radii apart, each spreads within h), and the total. The
    // wall treatment is the simulation's own (the preset's: 60 deg floor, force scheme), with
    // the friction of each call.
    let forces = |zeta: f64, dt: f64| {
        let mut w = sim
            .wetting()
            .expect("a drop on a wall")
            .clone()
            .with_friction(zeta);
        assert_eq!(w.find_contact_points(&sim.parts, &nb, &dom, h, dx), 2);
        let mut f = vec![[0.0; 2]; sim.parts.len()];
        let total = w.line_force(&sim.parts, &nb, &dom, &sim.rho, h, vol, 1.0, dt, &mut f);
        let cx = 0.5 * (dom.min[0] + dom.max[0]);
        let mut per = [[0.0f64; 2]; 2];
        for (fi, xi) in f.iter().zip(&sim.parts.x).skip(nw) {
            let k = usize::from(xi[0] > cx);
            per[k][0] += fi[0] * vol;
            per[k][1] += fi[1] * vol;
        }
        let dirs: Vec<[f64; 2]> = {
            let mut p: Vec<_> = w.points().to_vec();
            p.sort_by(|a, b| a.x[0].total_cmp(&b.x[0]));
            p.iter().map(|p| [-p.tw[0], -p.tw[1]]).collect()
        };
        (per, total, dirs)
    };
    let zeta = 2.0;
    let (young, total0, dirs) = forces(0.0, 0.0);
    // Outward along the floor at both ends.
    assert!(dirs[0][0] < -0.99 && dirs[1][0] > 0.99, "{dirs:?}");
    let friction = |dt: f64| {
        let (f, total, _) = forces(zeta, dt);
        assert!((total - total0).abs() <= 1e-12 * total0, "{total} {total0}");
        [0, 1].map(|k| {
            // Along the point's outward direction; U = u dir_x.
            let d = dirs[k];
            let along = (f[k][0] - young[k][0]) * d[0] + (f[k][1] - young[k][1]) * d[1];
            (along, u * d[0])
        })
    };
    for (along, cap_u) in friction(0.0) {
        assert!(
            (along + zeta * cap_u).abs() < 1e-12 * zeta * u,
            "{along} {cap_u}"
        );
    }
    let ks: Vec<[f64; 2]> = [1e-3, 0.1, 10.0]
        .iter()
        .map(|&dt| {
            friction(dt).map(|(along, cap_u)| {
                assert!(along * cap_u < 0.0, "the drag opposes the line");
                let k = (zeta * cap_u.abs() / along.abs() - 1.0) / (dt * zeta);
                let after = cap_u / (1.0 + dt * zeta * k);
                assert!(after * cap_u > 0.0 && after.abs() < cap_u.abs());
                k
            })
        })
        .collect();
    eprintln!("friction k per point (dt 1e-3, 0.1, 10): {ks:?}");
    // The same k at every dt (the dt = 1e-3 figure carries the round-off of
    // 1 - |F_f| / (zeta U) ~ 1e-3): measured 25.6 and 26.8 for the two points (the preset is
    // non-dimensional), the same to 1e-13.
    for k in 0..2 {
        assert!(ks[2][k] > 0.0, "{ks:?}");
        for row in &ks[..2] {
            assert!((row[k] - ks[2][k]).abs() < 1e-6 * ks[2][k], "{ks:?}");
        }
    }
}

#[test]
fn a_drop_whose_cap_the_cloud_cannot_hold_is_warned_at_the_start() {
    // The half-disc's equilibrium cap (no gravity, R0/dx 8, h = 3 spacings): at 165 deg its
    // base is 0.37 R0 = 0.98 h, at 5 deg its height 0.23 R0 = 0.61 h; at 90 deg both are
    // several h. The warning is a property of the scene, given at the first record.
    use meniscus::engine::diagnostics::record;
    use meniscus::engine::quality::{Quality, WarningCode};
    use meniscus::engine::simulation::Simulation;
    let warned_at = |theta: &str, resolution: &str| {
        let scene = super::support::preset(
            "sessile-drop",
            &[("theta", theta), ("resolution", resolution)],
        );
        let mut sim = Simulation::new(&scene).expect("scene");
        let (rec, _) = record(&mut sim);
        let mut q = Quality::default();
        q.observe(&sim, &rec);
        q.warnings()
            .into_iter()
            .filter(|w| w.code == WarningCode::CapUnresolved)
            .map(|w| (w.side.unwrap_or_default(), w.message))
            .collect::<Vec<_>>()
    };
    let warned = |theta: &str| warned_at(theta, "8");
    assert!(warned("90").is_empty());
    assert_eq!(warned("150").len(), 1, "1.89 h of base");
    let w = warned("165");
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].0, "y_min");
    assert!(
        w[0].1.contains("0.98 h wide") && w[0].1.contains("base"),
        "{}",
        w[0].1
    );
    let w = warned("5");
    assert!(
        w[0].1.contains("0.61 h high") && w[0].1.contains("film"),
        "{}",
        w[0].1
    );
    // The spacing it asks for resolves it: 165 deg at R0/dx 17 is not warned.
    assert!(w[0].1.contains("spacing <="));
    assert!(warned_at("165", "17").is_empty());
}

/// Exchanging the phase labels of a scene whose phases have the same properties changes
/// nothing physical: phi -> -phi, phase -> 1 - phase, theta -> 180 deg - theta. The engine must
/// then follow the same trajectory to round-off. Before session 35 a 165 deg container meniscus
/// at W/dx 20 and its mirror (phase 1 above, wetting at 15 deg) parted at the first contact-point
/// fit: the fit gathered its crossings through the neighbours of the neighbours of the pair's
/// phi > 0 wall particle, a set that misses part of the disc and depends on which end it starts
/// from (11 against 14 crossings at one wall); it now starts from the end in the phase that wets.
#[test]
fn a_scene_and_its_mirror_with_the_phases_exchanged_follow_one_trajectory() {
    use meniscus::engine::simulation::Simulation;
    let scene = super::support::preset(
        "container",
        &[("theta", "165"), ("resolution", "16"), ("end_times", "1")],
    );
    let mut v = serde_json::to_value(&scene).expect("scene serialises");
    assert_eq!(v["phases"][0]["density"], v["phases"][1]["density"]);
    assert_eq!(v["phases"][0]["viscosity"], v["phases"][1]["viscosity"]);
    // Phase 1 fills the upper part instead (phase 0 is the fill outside the regions), at 15 deg
    // on the walls.
    let region = &mut v["regions"][0]["shape"];
    let level = region["max"][1].clone();
    region["min"][1] = level;
    region["max"][1] = serde_json::json!(10.0);
    for side in ["x_min", "x_max"] {
        v["boundaries"][side]["contact_angle_deg"] = serde_json::json!(15.0);
    }
    let mirror: Scene = serde_json::from_value(v).expect("mirror scene");
    let mut a = Simulation::new(&scene).expect("scene starts");
    let mut b = Simulation::new(&mirror).expect("mirror starts");
    // With the search started from each pair's phi > 0 end this failed already here: the
    // creation's contact-point extension then gathered different fluid pairs in the mirror.
    assert!(
        b.parts.phi.iter().zip(&a.parts.phi).all(|(p, q)| *p == -*q),
        "the mirror's phi at creation is not the negated phi"
    );
    let mut worst = (0.0f64, 0.0f64);
    for step in 0..150 {
        let (ia, ib) = (a.step().expect("step"), b.step().expect("mirror step"));
        assert_eq!(ia.dt.to_bits(), ib.dt.to_bits(), "dt at step {step}");
        assert_eq!(a.parts.len(), b.parts.len(), "particles at step {step}");
        for i in 0..a.parts.len() {
            let (xa, xb) = (a.parts.x[i], b.parts.x[i]);
            worst.0 = worst
                .0
                .max((xa[0] - xb[0]).abs().max((xa[1] - xb[1]).abs()));
            worst.1 = worst.1.max((a.parts.phi[i] + b.parts.phi[i]).abs());
            if i >= a.parts.n_wall {
                assert_eq!(
                    a.parts.phase[i],
                    1 - b.parts.phase[i],
                    "phase at step {step}"
                );
            }
        }
        assert!(
            worst.0 < 1e-12 && worst.1 < 1e-12,
            "the mirror parted by step {step}: |dx| {:.3e} m, |phi_a + phi_b| {:.3e} m",
            worst.0,
            worst.1
        );
    }
    eprintln!(
        "mirror over 150 steps: |dx| {:.3e}, |dphi| {:.3e}",
        worst.0, worst.1
    );
}
