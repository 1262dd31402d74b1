//! The engine's results do not depend on the number of rayon threads (issue #8): every parallel
//! reduction and assembly works in fixed chunks and the sparse LU is sequential, so a run on one
//! thread and on two gives the same summary bit for bit.

use meniscus::engine::run::Summary;
use meniscus::Simulation;

use super::support::{preset, run_scene};

fn run_on(threads: usize, scene: &meniscus::Scene) -> (Summary, Simulation) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let (s, _, sim) = run_scene(scene);
        (s, sim)
    })
}

/// |a - b| <= 1e-9 max(|a|, |b|, floor).
fn close(a: f64, b: f64, floor: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(floor)
}

fn check(scene: meniscus::Scene) {
    let (s1, a) = run_on(1, &scene);
    let (s2, b) = run_on(2, &scene);
    assert_eq!(s1.status, s2.status, "{:?} / {:?}", s1.reason, s2.reason);
    assert!(s1.steps >= 3, "the run takes a few steps ({})", s1.steps);
    assert_eq!(s1.steps, s2.steps);
    assert_eq!(s1.particles, s2.particles);
    assert_eq!(
        s1.solver, s2.solver,
        "solver totals (iterations, factorisations)"
    );
    assert_eq!(s1.final_.values.len(), s2.final_.values.len());
    for ((k1, v1), (k2, v2)) in s1.final_.values.iter().zip(&s2.final_.values) {
        assert_eq!(k1, k2);
        // Residual-like values are round-off themselves: compare them on their own scale.
        let floor = if k1.contains("residual") || k1.contains("divergence") {
            1e3
        } else {
            1e-12
        };
        assert!(
            close(*v1, *v2, floor),
            "final {k1}: {v1:e} (1 thread) vs {v2:e} (2 threads)"
        );
    }
    // Bit for bit: the parallel parts work in fixed chunks and the sparse LU is sequential
    // (linear_solver::SparseLu), so nothing depends on the thread count.
    for ((k1, v1), (_, v2)) in s1.final_.values.iter().zip(&s2.final_.values) {
        assert!(
            v1.to_bits() == v2.to_bits() || (v1.is_nan() && v2.is_nan()),
            "final {k1}: {v1:e} (1 thread) vs {v2:e} (2 threads), not bit for bit"
        );
    }
    assert_eq!(a.parts.x, b.parts.x, "positions bit for bit");
    assert_eq!(a.parts.p, b.parts.p, "pressures bit for bit");
    let pmax = a.parts.p.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    let vmax = a
        .parts
        .v
        .iter()
        .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
    for i in 0..a.parts.len() {
        assert!(close(a.parts.p[i], b.parts.p[i], pmax), "p[{i}]");
        for k in 0..2 {
            assert!(close(a.parts.x[i][k], b.parts.x[i][k], 1.0), "x[{i}]");
            assert!(close(a.parts.v[i][k], b.parts.v[i][k], vmax), "v[{i}]");
        }
    }
}

#[test]
fn one_and_two_threads_give_the_same_two_phase_run() {
    // A density-ratio-1000 static drop in a closed box: walls, surface tension, the implicit
    // viscous step, particle management and the bordered pressure solve all run.
    check(preset(
        "static-drop",
        &[
            ("resolution", "8"),
            ("density_out", "0.001"),
            ("viscous_times", "0.5"),
        ],
    ));
}

#[test]
fn one_and_two_threads_give_the_same_single_phase_run() {
    check(preset(
        "taylor-green",
        &[("resolution", "16"), ("end_decay", "0.02")],
    ));
}

#[test]
fn one_and_two_threads_give_the_same_shifted_oscillating_drop() {
    // Particle shifting, the incremental viscous form and the re-initialisation relaxed every
    // step (the oscillating-drop preset's scheme).
    check(preset(
        "oscillating-drop",
        &[
            ("resolution", "6"),
            ("v0", "0"),
            ("amplitude", "0.05"),
            ("periods", "0.5"),
            ("kinematic_viscosity", "0.001"),
        ],
    ));
}
