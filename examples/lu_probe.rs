//! Ordering study (docs/PERFORMANCE.md, session 15): the bordered pressure system of a static
//! drop (density ratio 1000, the system of the initial pressure) factored with faer's COLAMD
//! order and with the engine's nested dissection of the particles (f64 factors, and f32 as the
//! engine uses from 2e4 unknowns, session 16): factorisation time, resident growth, the cost of
//! one LU application, and the solve.
//!
//! `cargo run --release --example lu_probe -- R [colamd|nested|single|all]` (R = R/dx; run one
//! per process for a clean resident figure). With `DUMP=DIR` it writes the matrix (`a.txt`:
//! n, then `row col value` lines) and the particle positions (`x.txt`) for an offline study.
use std::collections::BTreeMap;
use std::time::Instant;

use meniscus::engine::linear_solver::{gmres, Precision, Preconditioner, SparseLu};
use meniscus::engine::ordering::nested_dissection;
use meniscus::scene::presets;
use meniscus::Simulation;

fn rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = s
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    pages * 4096.0 / 1048576.0
}

fn dump(dir: &str, a: &meniscus::engine::sparse::Csr, x: &[[f64; 2]]) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(format!("{dir}/x.txt"))?);
    for p in x {
        writeln!(f, "{} {}", p[0], p[1])?;
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(format!("{dir}/a.txt"))?);
    writeln!(f, "{}", a.n)?;
    for i in 0..a.n {
        for k in a.row_ptr[i]..a.row_ptr[i + 1] {
            writeln!(f, "{} {} {:e}", i, a.col[k], a.val[k])?;
        }
    }
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let res: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(25.0);
    let which = args.get(2).cloned().unwrap_or_else(|| "all".into());
    let mut p = BTreeMap::new();
    p.insert("resolution".to_string(), serde_json::json!(res));
    p.insert("density_out".to_string(), serde_json::json!(0.001));
    p.insert("viscous_times".to_string(), serde_json::json!(0.01));
    let scene = presets::build("static-drop", &p).expect("the preset accepts these parameters");
    let sim = Simulation::new(&scene).expect("the static drop starts");
    let (a, b) = sim.pressure_system();
    let (a, b) = (a.clone(), b.to_vec());
    let points = sim.parts.x.clone();
    drop(sim);
    if let Ok(dir) = std::env::var("DUMP") {
        dump(&dir, &a, &points).expect("dump written");
        return;
    }
    println!(
        "n = {}, nnz/row = {:.1}, resident {:.0} MiB",
        a.n,
        a.nnz() as f64 / a.n as f64,
        rss_mib()
    );
    for name in ["colamd", "nested", "single"] {
        if which != "all" && which != name {
            continue;
        }
        let r0 = rss_mib();
        let t = Instant::now();
        let lu = match name {
            "colamd" => SparseLu::new(&a),
            "nested" => {
                SparseLu::with_order(&a, &nested_dissection(&a, &points), Precision::Double)
            }
            _ => SparseLu::with_order(&a, &nested_dissection(&a, &points), Precision::Single),
        }
        .expect("factorisation");
        let factor = t.elapsed().as_secs_f64();
        let grown = rss_mib() - r0;
        let mut z = vec![0.0; a.n];
        let mut apply = f64::INFINITY;
        for _ in 0..10 {
            let t = Instant::now();
            lu.apply(&b, &mut z);
            apply = apply.min(t.elapsed().as_secs_f64());
        }
        let mut x = vec![0.0; a.n];
        let st = gmres(&a, &b, &mut x, &lu, 40, 1e-10, 0.0, 100);
        println!(
            "{name:8} factor {factor:.2} s, resident +{grown:.0} MiB ({:.1} KB/unknown), \
             apply {:.2} ms (best of 10), GMRES {st:?}",
            grown * 1048.576 / a.n as f64,
            apply * 1e3,
        );
    }
}
