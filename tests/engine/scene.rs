//! Scene parsing and validation: every error names the field and the reason.

use meniscus::scene::{presets, validate_scene, Limits, Scene};

fn base() -> serde_json::Value {
    serde_json::json!({
        "name": "t",
        "domain": {"min": [0.0, 0.0], "max": [1.0, 1.0]},
        "spacing": 0.05,
        "phases": [{"name": "a", "density": 1.0, "viscosity": 0.1},
                   {"name": "b", "density": 2.0, "viscosity": 0.1}],
        "regions": [{"phase": "b", "shape": {"type": "circle", "center": [0.5, 0.5], "radius": 0.2}}],
        "time": {"end": 0.1}
    })
}

fn field_of(v: serde_json::Value) -> String {
    match Scene::from_value(v).and_then(|s| validate_scene(&s, &Limits::default()).map(|_| s)) {
        Ok(_) => panic!("accepted"),
        Err(e) => {
            assert!(!e.reason.is_empty());
            e.field
        }
    }
}

#[test]
fn a_valid_scene_passes() {
    let s = Scene::from_value(base()).unwrap();
    validate_scene(&s, &Limits::default()).unwrap();
}

#[test]
fn errors_name_the_field() {
    let mut v = base();
    v["phases"][0]["density"] = serde_json::json!(-1.0);
    assert_eq!(field_of(v), "phases[0].density");
    let mut v = base();
    v["spacing"] = serde_json::json!(2.0);
    assert_eq!(field_of(v), "spacing");
    let mut v = base();
    v["regions"][0]["shape"]["center"] = serde_json::json!([5.0, 5.0]);
    assert_eq!(field_of(v), "regions[0].shape");
    let mut v = base();
    v["regions"][0]["shape"]["type"] = serde_json::json!("hexagon");
    assert!(field_of(v).starts_with("regions[0].shape"));
    let mut v = base();
    v["regions"][0]["shape"]["radius"] = serde_json::json!("big");
    let e = Scene::from_value(v).unwrap_err();
    // Inside a tagged shape serde reports the shape's path; the reason names the bad value.
    assert_eq!(e.field, "regions[0].shape");
    assert!(e.reason.contains("big"), "{}", e.reason);
    let mut v = base();
    v["regions"][0]["phase"] = serde_json::json!("nope");
    assert_eq!(field_of(v), "regions[0].phase");
    let mut v = base();
    v["boundaries"] = serde_json::json!({"x_min": {"type": "wall", "contact_angle_deg": 180.0}});
    assert_eq!(field_of(v), "boundaries.x_min.contact_angle_deg");
    let mut v = base();
    v["boundaries"] = serde_json::json!({"x_min": {"type": "periodic"}});
    assert_eq!(field_of(v), "boundaries.x_max");
    let mut v = base();
    v["spacing"] = serde_json::json!(1e-5);
    assert_eq!(field_of(v), "spacing", "particle count over the maximum");
    let text = base().to_string().replace("\"end\":0.1", "\"end\":1e400");
    assert_eq!(Scene::from_json(&text).unwrap_err().field, "time.end");
    let mut v = base();
    v["time"]["end"] = serde_json::json!(-1.0);
    assert_eq!(field_of(v), "time.end");
    let mut v = base();
    v["typo"] = serde_json::json!(1);
    assert_eq!(field_of(v), "typo", "an unknown field is named");
    let mut v = base();
    v["domain"]["max"] = serde_json::json!([1.0]);
    assert_eq!(field_of(v), "domain.max");
    for (k, bad) in [
        ("reinit_relaxation", 0.0),
        ("reinit_relaxation", 1.5),
        ("reinit_threshold", -0.1),
        ("reinit_check", -0.5),
        ("reinit_check", 11.0),
        ("pressure_stabilisation", -0.01),
        ("pressure_stabilisation", 0.6),
        ("contact_line_friction", -1.0),
        ("contact_line_friction", 2e6),
        // Without the force scheme there is no line force for the friction to slow.
        ("contact_line_friction", 1.0),
    ] {
        let mut v = base();
        v["scheme"] = serde_json::json!({ k: bad });
        assert_eq!(field_of(v), format!("scheme.{k}"), "{k} = {bad}");
    }
    for bad in [
        serde_json::json!({"viscous": "incremental", "velocity_filter": -0.1}),
        serde_json::json!({"viscous": "incremental", "velocity_filter": 11.0}),
        // The filtered form filters all of v every step: a filter rate there is a mistake.
        serde_json::json!({"velocity_filter": 0.3}),
    ] {
        let mut v = base();
        v["scheme"] = bad.clone();
        assert_eq!(field_of(v), "scheme.velocity_filter", "{bad}");
    }
    // Inviscid: there is no viscous predictor for the filter to act before.
    let mut v = base();
    v["phases"][0]["viscosity"] = serde_json::json!(0.0);
    v["phases"][1]["viscosity"] = serde_json::json!(0.0);
    v["scheme"] = serde_json::json!({"viscous": "incremental", "velocity_filter": 0.3});
    assert_eq!(field_of(v), "scheme.velocity_filter", "inviscid");
    let mut v = base();
    v["scheme"] = serde_json::json!({"contact_line": "sticky"});
    let e = Scene::from_value(v).unwrap_err();
    assert_eq!(e.field, "scheme.contact_line");
    assert!(e.reason.contains("extended"), "{}", e.reason);
}

#[test]
fn malformed_and_deeply_nested_json_is_an_error_not_a_panic() {
    assert!(Scene::from_json("{").is_err());
    assert!(Scene::from_json("").is_err());
    let deep = "[".repeat(100_000);
    assert!(Scene::from_json(&deep).is_err());
}

#[test]
fn every_preset_builds_a_valid_scene_and_refuses_bad_parameters() {
    for p in presets::list() {
        let s = presets::build(p.name, &Default::default()).unwrap();
        validate_scene(&s, &Limits::default()).unwrap();
        let mut bad = std::collections::BTreeMap::new();
        bad.insert(
            p.params[0].name.to_string(),
            serde_json::json!(p.params[0].max * 10.0 + 1.0),
        );
        let e = presets::build(p.name, &bad).unwrap_err();
        assert_eq!(e.field, format!("params.{}", p.params[0].name));
    }
    assert_eq!(
        presets::build("nope", &Default::default())
            .unwrap_err()
            .field,
        "preset"
    );
}

#[test]
fn sessile_preset_box_holds_the_puddle_under_gravity() {
    // A drop taller than the puddle height H_p = 2 l_c sin(theta / 2) flattens to a puddle of
    // base ~ area / H_p + 2 l_c (exact at Bond 10, 90 deg: 3.96 R0 for R0 = 1); the box must hold it with R0 to spare on each side (before, Bond 10 at
    // 90 deg, R0/dx = 18, reached both side walls of a 4 R0 box and blew up in the corner).
    let build = |bond: f64, theta: f64| {
        let mut p = std::collections::BTreeMap::new();
        p.insert("bond".to_string(), serde_json::json!(bond));
        p.insert("theta".to_string(), serde_json::json!(theta));
        presets::build("sessile-drop", &p).unwrap()
    };
    let area = 0.5 * std::f64::consts::PI; // half-disc of R0 = 1
    for (bond, theta) in [(10.0, 90.0), (100.0, 90.0), (50.0, 150.0), (10.0, 30.0)] {
        let s = build(bond, theta);
        validate_scene(&s, &Limits::default()).unwrap();
        let l_c = 1.0 / f64::sqrt(bond);
        let t = f64::to_radians(theta);
        let cap_r = (area / (t - t.sin() * t.cos())).sqrt();
        let h_cap = cap_r * (1.0 - t.cos());
        let h_p = 2.0 * l_c * (0.5 * t).sin();
        assert!(h_p < h_cap);
        let puddle = area / h_p + 2.0 * l_c;
        let width = s.domain.max[0] - s.domain.min[0];
        assert!(
            width >= puddle + 2.0 - 1e-9,
            "Bond {bond}, {theta} deg: box {width}, puddle {puddle}"
        );
        let cx = match &s.regions[0].shape {
            meniscus::scene::Shape::Circle { center, .. } => center[0],
            other => panic!("{other:?}"),
        };
        assert!((cx - 0.5 * width).abs() < 1e-9);
    }
    // Without gravity, or where the drop is lower than the puddle height, the box is unchanged.
    for bond in [0.0, 0.136, 1.0] {
        let w = build(bond, 60.0).domain.max[0];
        assert!(
            (w - build(0.0, 60.0).domain.max[0]).abs() < 1e-12,
            "Bond {bond}: {w}"
        );
    }
    // `margin` (R0 of clearance at each end, default 1) widens the box along the wall only, and
    // keeps the drop centred.
    let mut p = std::collections::BTreeMap::new();
    p.insert("theta".to_string(), serde_json::json!(30.0));
    let narrow = presets::build("sessile-drop", &p).unwrap();
    p.insert("margin".to_string(), serde_json::json!(3.0));
    let wide = presets::build("sessile-drop", &p).unwrap();
    validate_scene(&wide, &Limits::default()).unwrap();
    let w = |s: &meniscus::Scene| s.domain.max[0] - s.domain.min[0];
    assert!(
        (w(&wide) - w(&narrow) - 4.0).abs() < 1e-9,
        "{} {}",
        w(&wide),
        w(&narrow)
    );
    assert_eq!(wide.domain.max[1], narrow.domain.max[1]);
    let cx = match &wide.regions[0].shape {
        meniscus::scene::Shape::Circle { center, .. } => center[0],
        other => panic!("{other:?}"),
    };
    assert!((cx - 0.5 * w(&wide)).abs() < 1e-9);
}

#[test]
fn a_simulation_is_validated_against_the_limits_it_is_given() {
    // 2e5 output records: over the engine's default cap (1e5), under a service's configured
    // 3e5. The service's worker builds with its own limits, so a scene it accepted at
    // submission is not refused again by the defaults.
    let mut scene = Scene::from_value(base()).unwrap();
    scene.output.interval = Some(scene.time.end / 2e5);
    let e = meniscus::Simulation::new(&scene)
        .err()
        .expect("refused under the default limits");
    assert!(e.to_string().contains("output.interval"), "{e}");
    let limits = Limits {
        max_outputs: 300_000,
        ..Limits::default()
    };
    assert!(meniscus::Simulation::with_limits(&scene, &limits).is_ok());
}

#[test]
fn the_velocity_filter_time_is_the_capillary_or_else_the_viscous_time_at_the_spacing() {
    use meniscus::engine::timestep::filter_time;
    let dx = 0.05;
    // Surface tension: t_c = sqrt(rho_mean dx^3 / (2 pi sigma)), rho_mean = (1 + 2) / 2.
    let mut v = base();
    v["surface_tension"] = serde_json::json!(0.5);
    let s = Scene::from_value(v).unwrap();
    let tc = (1.5 * dx * dx * dx / (2.0 * std::f64::consts::PI * 0.5)).sqrt();
    let t = filter_time(&s, dx).expect("capillary time");
    assert!((t / tc - 1.0).abs() < 1e-12, "{t} vs {tc}");
    // No surface tension: dx^2 / nu_max, nu_max = max(0.1 / 1, 0.1 / 2).
    let s = Scene::from_value(base()).unwrap();
    let t = filter_time(&s, dx).expect("viscous time");
    assert!((t / (dx * dx / 0.1) - 1.0).abs() < 1e-12, "{t}");
    // Neither: no time scale (and validation refuses a filter there).
    let mut v = base();
    v["phases"][0]["viscosity"] = serde_json::json!(0.0);
    v["phases"][1]["viscosity"] = serde_json::json!(0.0);
    assert_eq!(filter_time(&Scene::from_value(v).unwrap(), dx), None);
}
