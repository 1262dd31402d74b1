//! Engine benchmarks (`cargo bench`): the memory bandwidth of this machine (a STREAM-like
//! triad), neighbour search, stencil build, the pressure system's products and preconditioner,
//! and the whole step, on a two-phase static drop at several particle counts; one output record
//! of a sessile drop with and without gravity (the drop-shape fit's cost).
//! Particle-steps per second = particles / (seconds per step).
//!
//! `MENISCUS_BENCH_SIZES="10000,100000"` chooses the sizes (default 2 500 and 10 000). Before the
//! criterion groups a short report prints the derived figures of docs/PERFORMANCE.md: bytes per
//! Krylov iteration, the bandwidth floor of an iteration, and the measured iteration.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use meniscus::engine::least_squares::Stencils;
use meniscus::engine::linear_solver::{Precision, Preconditioner, SparseLu};
use meniscus::engine::neighbours::Neighbours;
use meniscus::engine::ordering::nested_dissection;
use meniscus::engine::sparse::Csr;
use meniscus::scene::presets;
use meniscus::Simulation;

/// A ratio-1000 static drop with about `n` particles (R/dx from the count: box 4R, N ~ (4 R/dx)^2;
/// the preset caps R/dx at 80, about 1e5 particles).
fn drop_scene(n: usize) -> meniscus::Scene {
    let res = ((n as f64).sqrt() / 4.0).round().min(80.0);
    let mut p = BTreeMap::new();
    p.insert("resolution".to_string(), serde_json::json!(res));
    p.insert("density_out".to_string(), serde_json::json!(0.001));
    presets::build("static-drop", &p).expect("preset")
}

fn sizes() -> Vec<usize> {
    std::env::var("MENISCUS_BENCH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|t| t.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![2_500, 10_000])
}

/// Smallest of `reps` timings of `f` (seconds): the least disturbed run on a shared machine.
fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Resident memory of this process (KiB) from /proc/self/status (`VmRSS`), 0 elsewhere.
fn rss_kib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0.0)
}

/// STREAM triad a = b + s c over `len` doubles; returns GB/s (24 bytes per element, rayon).
fn triad_bandwidth(len: usize) -> f64 {
    use rayon::prelude::*;
    let b = vec![1.0f64; len];
    let c = vec![2.0f64; len];
    let mut a = vec![0.0f64; len];
    let t = best_of(10, || {
        a.par_iter_mut()
            .zip(b.par_iter().zip(c.par_iter()))
            .for_each(|(ai, (bi, ci))| *ai = bi + 3.0 * ci);
        black_box(&a);
    });
    24.0 * len as f64 / t / 1e9
}

/// The derived figures: bytes per Krylov iteration against the triad bandwidth.
fn report() {
    let gbs = triad_bandwidth(20_000_000);
    println!("triad bandwidth: {gbs:.1} GB/s (best of 10, 480 MB moved)");
    for n in sizes() {
        let scene = drop_scene(n);
        let rss0 = rss_kib();
        let mut sim = Simulation::new(&scene).expect("starts");
        let t = Instant::now();
        sim.step().expect("steps");
        let step = t.elapsed().as_secs_f64();
        let rss1 = rss_kib();
        let np = sim.parts.len();
        let (a, b): (Csr, Vec<f64>) = {
            let (a, b) = sim.pressure_system();
            (a.clone(), b.to_vec())
        };
        let x = vec![1.0; a.n];
        let mut y = vec![0.0; a.n];
        let spmv = best_of(20, || a.mul(black_box(&x), &mut y));
        let spmv_bytes = (a.nnz() * 12 + a.n * 8 * 3) as f64;
        // faer's own COLAMD order, for comparison with the engine's nested dissection below.
        let t = Instant::now();
        drop(SparseLu::new(&a));
        let factor_colamd = t.elapsed().as_secs_f64();
        let rss_a = rss_kib();
        let t = Instant::now();
        let order = nested_dissection(&a, &sim.parts.x);
        let lu = SparseLu::with_order(&a, &order, Precision::Double);
        let factor = t.elapsed().as_secs_f64();
        let lu_kib = rss_kib() - rss_a;
        let (lu_apply, lu_bytes) = match &lu {
            Ok(lu) => (
                best_of(5, || lu.apply(black_box(&b), &mut y)),
                lu_kib * 1024.0,
            ),
            Err(_) => (f64::NAN, f64::NAN),
        };
        // The engine's choice above 2e4 unknowns: the same order, f32 factors.
        let t = Instant::now();
        let single = SparseLu::with_order(&a, &order, Precision::Single);
        let factor_single = t.elapsed().as_secs_f64();
        let apply_single = match &single {
            Ok(lu) => best_of(5, || lu.apply(black_box(&b), &mut y)),
            Err(_) => f64::NAN,
        };
        drop(single);
        // A GMRES iteration: one preconditioner application, one product, and about ten
        // vector sweeps (Gram-Schmidt against a short basis, norms, updates).
        let iter_bytes = spmv_bytes + lu_bytes + 10.0 * 8.0 * a.n as f64;
        let floor = iter_bytes / (gbs * 1e9);
        println!(
            "n = {np}: first step {step:.3} s ({:.0} particle-steps/s); resident {:.0} B/particle \
             after the first step; pressure matrix {} nnz ({:.0} per row, {:.0} B/particle); \
             SpMV {:.2} ms ({:.1} GB/s effective); LU factor {factor:.2} s with the nested-dissection \
             order (COLAMD: {factor_colamd:.2} s), factors ~{:.0} B/particle, \
             LU apply {:.2} ms (f32 factors: factor {factor_single:.2} s, apply \
             {:.2} ms); Krylov iteration bytes {:.1} MB, floor {:.2} ms, measured SpMV + LU \
             {:.2} ms ({:.1}x the floor)",
            np as f64 / step,
            (rss1 - rss0) * 1024.0 / np as f64,
            a.nnz(),
            a.nnz() as f64 / a.n as f64,
            a.bytes() as f64 / np as f64,
            spmv * 1e3,
            spmv_bytes / spmv / 1e9,
            lu_bytes / np as f64,
            lu_apply * 1e3,
            apply_single * 1e3,
            iter_bytes / 1e6,
            floor * 1e3,
            (spmv + lu_apply) * 1e3,
            (spmv + lu_apply) / floor,
        );
    }
}

fn bench(c: &mut Criterion) {
    report();
    let mut g = c.benchmark_group("static_drop");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    for n in sizes() {
        let scene = drop_scene(n);
        let mut sim = Simulation::new(&scene).expect("starts");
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
        sim.step().expect("steps");
        let a = sim.pressure_system().0.clone();
        let v = vec![1.0; a.n];
        let mut y = vec![0.0; a.n];
        g.bench_with_input(BenchmarkId::new("pressure_spmv", np), &np, |b, _| {
            b.iter(|| a.mul(black_box(&v), &mut y));
        });
        // `step` moves itself to a worker of the rayon pool (`engine::simulation::on_pool`).
        g.bench_with_input(BenchmarkId::new("step", np), &np, |b, _| {
            b.iter(|| sim.step().expect("steps"));
        });
    }
    g.finish();
}

/// A sessile drop (90 deg half-disc, density ratio 10, R0/dx `res`) at Bond number `bond`.
fn sessile_scene(bond: f64, res: f64) -> meniscus::Scene {
    let mut p = BTreeMap::new();
    p.insert("theta".to_string(), serde_json::json!(90));
    p.insert("bond".to_string(), serde_json::json!(bond));
    p.insert("density_out".to_string(), serde_json::json!(0.1));
    p.insert("resolution".to_string(), serde_json::json!(res));
    presets::build("sessile-drop", &p).expect("preset")
}

/// One output record of a sessile drop (the half-disc) without gravity and at Bond 1 (l_c = R0):
/// the difference is the drop-shape fit under gravity (engine::drop_shape, the Young-Laplace
/// profile fitted to each half). Not Bond 10: no equilibrium drop there is taller than 2 l_c =
/// 0.63 R0, so the half-disc has no profile to fit (the fit gives up, NaN).
fn bench_record(c: &mut Criterion) {
    let mut g = c.benchmark_group("record");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1));
    for res in [10.0, 16.0] {
        for bond in [0.0, 1.0] {
            let mut sim = Simulation::new(&sessile_scene(bond, res)).expect("starts");
            let (r, _) = meniscus::engine::diagnostics::record(&mut sim);
            let fitted = r
                .get("contact_angle_profile_left")
                .is_some_and(f64::is_finite);
            assert_eq!(fitted, bond > 0.0, "the fit runs under gravity only");
            let id = format!("sessile_bond_{bond}_r0dx_{res}");
            g.bench_function(id, |b| {
                b.iter(|| meniscus::engine::diagnostics::record(black_box(&mut sim)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, bench_record);
criterion_main!(benches);
