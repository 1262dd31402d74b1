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
    let _ = bounds.0;
    Scene::from_value(serde_json::json!({
        "domain": {"min": bounds.1, "max": bounds.2},
        "spacing": 0.02,
        "phases": [{"name": "air", "density": 1.0, "viscosity": 0.01}, {"name": "water", "density": 1.0, "viscosity": 0.01}],
        "regions": [{"phase": "water", "shape": {"type": "circle", "center": center, "radius": r}}],
        "surface_tension": 1.0,
        "time": {"end": 1e-4},
        "output": {"interval": 1e-4, "frames": false}
    }))
    .unwrap()
}

fn measure(scene: &Scene) -> (f64, f64, f64, f64, f64) {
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
    )
}

#[test]
fn contact_angles_of_exact_caps() {
    for (theta_deg, wall) in [
        (90.0f64, "y_min"),
        (60.0, "y_min"),
        (120.0, "y_min"),
        (60.0, "x_min"),
    ] {
        let r = 0.3;
        let theta = theta_deg.to_radians();
        let offset = -r * theta.cos();
        let (l, rt, hw, w, h) = measure(&cap(r, offset, wall));
        let (w_exact, h_exact) = (2.0 * r * theta.sin(), r * (1.0 - theta.cos()));
        eprintln!("cap {theta_deg} on {wall}: left {l:.2}, right {rt:.2}, H/w {hw:.2}, w {w:.4} ({w_exact:.4}), H {h:.4} ({h_exact:.4})");
        // Measured: within 0.1 deg, w within 0.2 %, H exact to the lattice.
        assert!(
            (l - theta_deg).abs() < 0.5 && (rt - theta_deg).abs() < 0.5,
            "{l} {rt} vs {theta_deg}"
        );
        assert!((l - rt).abs() < 0.2);
        assert!((hw - theta_deg).abs() < 0.5, "{hw}");
        assert!(
            (w / w_exact - 1.0).abs() < 5e-3 && (h / h_exact - 1.0).abs() < 5e-3,
            "{w} {h}"
        );
    }
}
