//! Property test over the scene parser and validator: arbitrary JSON never panics, and every
//! rejection names a field and a reason.

use proptest::prelude::*;

use meniscus::scene::{validate_scene, Limits, Scene};

fn json_value() -> impl Strategy<Value = serde_json::Value> {
    let leaf = prop_oneof![
        Just(serde_json::Value::Null),
        any::<bool>().prop_map(serde_json::Value::Bool),
        any::<f64>()
            .prop_filter("finite", |f| f.is_finite())
            .prop_map(|f| serde_json::json!(f)),
        (-5i64..5).prop_map(|i| serde_json::json!(i)),
        "[a-z_]{0,8}".prop_map(serde_json::Value::String),
    ];
    leaf.prop_recursive(4, 32, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(serde_json::Value::Array),
            prop::collection::btree_map("[a-z_]{1,8}", inner, 0..5)
                .prop_map(|m| serde_json::Value::Object(m.into_iter().collect())),
        ]
    })
}

/// A valid scene with one field replaced by an arbitrary value.
fn mutated_scene() -> impl Strategy<Value = serde_json::Value> {
    let fields = prop::sample::select(vec![
        "domain",
        "spacing",
        "phases",
        "regions",
        "time",
        "boundaries",
        "gravity",
        "output",
        "initial_velocity",
        "surface_tension",
        "jitter",
        "scheme",
        "case",
        "smoothing_factor",
    ]);
    (fields, json_value()).prop_map(|(f, v)| {
        let mut s = serde_json::json!({
            "domain": {"min": [0.0, 0.0], "max": [1.0, 1.0]},
            "spacing": 0.1,
            "phases": [{"name": "a", "density": 1.0, "viscosity": 0.1}, {"name": "b", "density": 2.0}],
            "regions": [{"phase": "b", "shape": {"type": "circle", "center": [0.5, 0.5], "radius": 0.2}}],
            "time": {"end": 0.1}
        });
        s[f] = v;
        s
    })
}

fn check(v: serde_json::Value) {
    let text = v.to_string();
    let limits = Limits {
        max_particles: 100_000,
        max_outputs: 10_000,
    };
    match Scene::from_json(&text).and_then(|s| validate_scene(&s, &limits).map(|_| s)) {
        Ok(s) => {
            // An accepted scene must also start (or fail with an error, never a panic).
            if s.spacing >= 0.02 {
                let _ = meniscus::Simulation::new(&s);
            }
        }
        Err(e) => {
            assert!(!e.field.is_empty(), "no field for {text}");
            assert!(!e.reason.is_empty(), "no reason for {text}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_json_never_panics(v in json_value()) {
        check(v);
    }

}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_are_rejected_with_a_field(v in mutated_scene()) {
        check(v);
    }
}

#[test]
fn arbitrary_bytes_never_panic() {
    let mut rng = meniscus::engine::particles::SplitMix::new(3);
    for _ in 0..2000 {
        let n = (rng.next_f64() * 200.0) as usize;
        let bytes: Vec<u8> = (0..n).map(|_| (rng.next_f64() * 256.0) as u8).collect();
        let text = String::from_utf8_lossy(&bytes);
        let _ = Scene::from_json(&text);
    }
}
