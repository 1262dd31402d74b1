//! Shared helpers.

use std::collections::BTreeMap;

use meniscus::engine::diagnostics::Record;
use meniscus::engine::domain::{Box2, Vec2};
use meniscus::engine::particles::SplitMix;
use meniscus::engine::run::{run, Control, Observer, Summary};
use meniscus::scene::{presets, Scene};
use meniscus::Simulation;

/// A square lattice on [0, 1]^2 with spacing 1/m, interior points jittered by up to
/// `jitter` dx; returns (points, is_boundary, outward normals).
pub fn cloud(m: usize, jitter: f64, seed: u64) -> (Vec<Vec2>, Vec<bool>, Vec<Vec2>) {
    let dx = 1.0 / m as f64;
    let mut rng = SplitMix::new(seed);
    let (mut x, mut b, mut nrm) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..=m {
        for i in 0..=m {
            let mut p = [i as f64 * dx, j as f64 * dx];
            let bx = i == 0 || i == m;
            let by = j == 0 || j == m;
            if !bx && !by {
                p[0] += jitter * dx * (2.0 * rng.next_f64() - 1.0);
                p[1] += jitter * dx * (2.0 * rng.next_f64() - 1.0);
            }
            let mut n = [0.0f64, 0.0];
            if i == 0 {
                n[0] = -1.0;
            } else if i == m {
                n[0] = 1.0;
            }
            if j == 0 {
                n[1] = -1.0;
            } else if j == m {
                n[1] = 1.0;
            }
            let l = (n[0] * n[0] + n[1] * n[1]).sqrt();
            if l > 0.0 {
                n = [n[0] / l, n[1] / l];
            }
            x.push(p);
            b.push(bx || by);
            nrm.push(n);
        }
    }
    (x, b, nrm)
}

/// The unit box without periodic sides.
pub fn unit_box() -> Box2 {
    Box2 {
        min: [0.0, 0.0],
        max: [1.0, 1.0],
        periodic: [false, false],
    }
}

/// Order of convergence from errors at spacings halving each time: log2(e_k / e_{k+1}).
pub fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// Build a preset with overrides given as (key, JSON text).
pub fn preset(name: &str, sets: &[(&str, &str)]) -> Scene {
    let mut params = BTreeMap::new();
    for (k, v) in sets {
        params.insert(k.to_string(), serde_json::from_str(v).expect("JSON value"));
    }
    presets::build(name, &params).expect("valid preset")
}

/// An observer that keeps the records.
#[derive(Default)]
pub struct Keep {
    pub records: Vec<Record>,
}

impl Observer for Keep {
    fn output(&mut self, _sim: &Simulation, _index: u64, record: &Record) -> Result<(), String> {
        self.records.push(record.clone());
        Ok(())
    }
    fn step(&mut self, _sim: &Simulation) -> Control {
        Control::Continue
    }
}

/// Run a scene to the end and return the summary and the records (the engine moves the run to
/// a worker of the rayon pool itself, `engine::simulation::on_pool`).
pub fn run_scene(scene: &Scene) -> (Summary, Vec<Record>, Simulation) {
    let mut sim = Simulation::new(scene).expect("scene starts");
    let mut keep = Keep::default();
    let s = run(&mut sim, &mut keep);
    (s, keep.records, sim)
}

/// A value of the summary's errors.
pub fn error_of(s: &Summary, name: &str) -> f64 {
    s.errors
        .as_ref()
        .and_then(|e| e.get(name))
        .expect("error present")
}

/// Asserts |errors[name]| < bound for every (name, bound) and names every error that misses
/// (a summary error is relative, or degrees for angles; the bounds are the tests' own).
pub fn assert_errors_within(s: &Summary, bounds: &[(&str, f64)]) {
    let misses: Vec<String> = bounds
        .iter()
        .filter_map(|&(name, bound)| {
            let v = error_of(s, name);
            if v.abs() < bound {
                None
            } else {
                Some(format!("{name} = {v:+.4e} (bound {bound})"))
            }
        })
        .collect();
    assert!(
        misses.is_empty(),
        "outside their bounds: {}",
        misses.join(", ")
    );
}
