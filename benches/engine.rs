//! Engine benchmarks (`cargo bench`): neighbour search, stencil build, pressure assembly and
//! solve, and the whole step, on a two-phase static drop at several particle counts.
//! Particle-steps per second = particles / (seconds per step).

use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use meniscus::engine::least_squares::Stencils;
use meniscus::engine::neighbours::Neighbours;
use meniscus::scene::presets;
use meniscus::Simulation;

/// A ratio-1000 static drop with about `n` particles (R/dx from the count: box 4R, N ~ (4 R/dx)^2).
fn drop_scene(n: usize) -> meniscus::Scene {
    let res = ((n as f64).sqrt() / 4.0).round();
    let mut p = BTreeMap::new();
    p.insert("resolution".to_string(), serde_json::json!(res));
    p.insert("density_out".to_string(), serde_json::json!(0.001));
    presets::build("static-drop", &p).expect("preset")
}

fn sizes() -> Vec<usize> {
    // 1e4 by default; MENISCUS_BENCH_SIZES="10000,100000" for the scaling study.
    std::env::var("MENISCUS_BENCH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|t| t.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![2_500, 10_000])
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("static_drop");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    for n in sizes() {
        let scene = drop_scene(n);
        let sim = Simulation::new(&scene).expect("starts");
        let np = sim.parts.len();
        g.throughput(Throughput::Elements(np as u64));
        let h = sim.h;
        let x = sim.parts.x.clone();
        let dom = sim.domain;
        g.bench_with_input(BenchmarkId::new("neighbours", np), &np, |b, _| {
            let mut nb = Neighbours::default();
            b.iter(|| nb.build(&dom, black_box(&x), h));
        });
        let mut nb = Neighbours::default();
        nb.build(&dom, &x, h);
        g.bench_with_input(BenchmarkId::new("stencils", np), &np, |b, _| {
            let mut st = Stencils::default();
            b.iter(|| st.build(black_box(&nb), h));
        });
        g.bench_with_input(BenchmarkId::new("step", np), &np, |b, _| {
            let mut s = Simulation::new(&scene).expect("starts");
            b.iter(|| s.step().expect("steps"));
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
