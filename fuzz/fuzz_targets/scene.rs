//! Fuzz target `scene`: arbitrary bytes into the scene parser and validator, and accepted
//! scenes with few particles into `Simulation::new`. A panic anywhere is a bug; a rejection must
//! name a field and a reason.
//!
//! Run (nightly): `cargo +nightly fuzz run scene fuzz/corpus/scene fuzz/seeds/scene -- -max_total_time=300 -dict=fuzz/scene.dict`

#![no_main]

use libfuzzer_sys::fuzz_target;
use meniscus::scene::{validate_scene, Limits, Scene};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let limits = Limits {
        max_particles: 100_000,
        max_outputs: 10_000,
    };
    match Scene::from_json(&text).and_then(|s| validate_scene(&s, &limits).map(|_| s)) {
        Ok(s) => {
            // Starting a scene builds particles, neighbours and the first pressure solve:
            // only small ones, so that the fuzzer keeps its pace.
            let small = Limits {
                max_particles: 2_000,
                max_outputs: 10_000,
            };
            if validate_scene(&s, &small).is_ok() {
                let _ = meniscus::Simulation::new(&s);
            }
        }
        Err(e) => {
            assert!(!e.field.is_empty(), "rejection without a field: {e:?}");
            assert!(!e.reason.is_empty(), "rejection without a reason: {e:?}");
        }
    }
});
