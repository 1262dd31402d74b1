//! Solver study: the bordered pressure system of a static drop after one step, solved with
//! several preconditioners.
use std::collections::BTreeMap;
use std::time::Instant;

use algebra_linear::sparse::amgcl::*;
use meniscus::engine::linear_solver::*;
use meniscus::scene::presets;
use meniscus::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let res: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(25.0);
    let dout: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let mut p = BTreeMap::new();
    p.insert("resolution".to_string(), serde_json::json!(res));
    p.insert("density_out".to_string(), serde_json::json!(dout));
    let scene = presets::build("static-drop", &p).expect("preset");
    let mut sim = Simulation::new(&scene).expect("starts");
    let mut cscene = scene.clone();
    cscene.scheme.pressure = meniscus::scene::PressureScheme::Classic;
    let csim = Simulation::new(&cscene).expect("starts");
    let classic = csim.pressure_system().0.clone();
    if std::env::var("CLASSIC").is_ok() {
        let cb = csim.pressure_system().1.to_vec();
        let t = Instant::now();
        let pc = BorderedAmg::new(&classic).expect("amg");
        let setup = t.elapsed().as_secs_f64();
        let mut x = vec![0.0; classic.n];
        let t = Instant::now();
        let r = gmres(&classic, &cb, &mut x, &pc, 40, 1e-10, 0.0, 400);
        println!(
            "classic system, AMG agg+GS L{}: setup {setup:.3}s solve {:.3}s {r:?}",
            pc.levels,
            t.elapsed().as_secs_f64()
        );
        return;
    }
    if std::env::var("STEP").is_ok() {
        sim.step().expect("step");
    }
    let (a, b) = sim.pressure_system();
    let (a, b) = (a.clone(), b.to_vec());
    let n = a.n;
    println!(
        "n = {n}, nnz = {}, nnz/row = {:.1}",
        a.nnz(),
        a.nnz() as f64 / n as f64
    );
    let x0: Vec<f64> = vec![0.0; n];
    let tol = 1e-10;
    let run = |name: &str, pc: &dyn Preconditioner, setup: f64| {
        let mut x = x0.clone();
        let t = Instant::now();
        let r = gmres(&a, &b, &mut x, pc, 40, tol, 0.0, 400);
        println!(
            "{name:40} setup {setup:.3}s solve {:.3}s {:?}",
            t.elapsed().as_secs_f64(),
            r
        );
    };
    let variants: Vec<(&str, AmgParams)> = vec![
        (
            "agg+GS",
            AmgParams {
                coarsening: Coarsening::Aggregation(AggregationParams::default()),
                ..AmgParams::default()
            },
        ),
        ("RS+GS", AmgParams::default()),
        (
            "SA+GS",
            AmgParams {
                coarsening: Coarsening::SmoothedAggregation(SmoothedAggregationParams::default()),
                ..AmgParams::default()
            },
        ),
        (
            "agg+ILU0",
            AmgParams {
                coarsening: Coarsening::Aggregation(AggregationParams::default()),
                smoother: Smoother::Ilu0(Ilu0Params::default()),
                ..AmgParams::default()
            },
        ),
        (
            "agg+spai0",
            AmgParams {
                coarsening: Coarsening::Aggregation(AggregationParams::default()),
                smoother: Smoother::Spai0,
                ..AmgParams::default()
            },
        ),
        (
            "RS+ILU0",
            AmgParams {
                smoother: Smoother::Ilu0(Ilu0Params::default()),
                ..AmgParams::default()
            },
        ),
    ];
    let only = std::env::var("ONLY").unwrap_or_default();
    for (name, prm) in variants {
        if !only.is_empty() && !only.split(',').any(|o| o == name) {
            continue;
        }
        let t = Instant::now();
        match BorderedAmg::with_params(&a, prm) {
            Ok(pc) => {
                let s = t.elapsed().as_secs_f64();
                let nm = format!("{name} L{} oc{:.2}", pc.levels, pc.operator_complexity);
                run(&nm, &pc, s)
            }
            Err(e) => println!("{name}: {e}"),
        }
    }
    let t = Instant::now();
    match Ilu0::new(&block(&a)) {
        Ok(pc) => run("ilu0", &BIlu(pc, n - 1), t.elapsed().as_secs_f64()),
        Err(e) => println!("ilu0 {e}"),
    }
    let t = Instant::now();
    let mut sh = a.clone();
    for i in 0..sh.n {
        for k in sh.row_ptr[i]..sh.row_ptr[i + 1] {
            if sh.col[k] as usize == i && sh.val[k] < 0.0 {
                sh.val[k] *= 1.0 + 1e-8;
            }
        }
    }
    if let Ok(pc) = SparseLu::new(&sh) {
        run("lu", &pc, t.elapsed().as_secs_f64());
    }
    for drop in [1e-3, 1e-2, 3e-2, 1e-1] {
        let mut d = meniscus::engine::sparse::Csr::default();
        d.clear(n);
        for i in 0..n {
            let m = (sh.row_ptr[i]..sh.row_ptr[i + 1])
                .map(|k| sh.val[k].abs())
                .fold(0.0, f64::max);
            for k in sh.row_ptr[i]..sh.row_ptr[i + 1] {
                let c = sh.col[k] as usize;
                if c == i || c == n - 1 || i == n - 1 || sh.val[k].abs() >= drop * m {
                    d.col.push(sh.col[k]);
                    d.val.push(sh.val[k]);
                }
            }
            d.row_ptr.push(d.col.len());
        }
        let t = Instant::now();
        match SparseLu::new(&d) {
            Ok(pc) => run(
                &format!("lu drop {drop} nnz/row {:.1}", d.nnz() as f64 / n as f64),
                &pc,
                t.elapsed().as_secs_f64(),
            ),
            Err(e) => println!("drop {drop}: {e}"),
        }
    }
    // The classic compact operator, rows scaled to the compatible diagonal, as the LU.
    let ad = a.diagonal();
    let cd = classic.diagonal();
    let mut c = classic.clone();
    for i in 0..n - 1 {
        let f = if cd[i] != 0.0 { ad[i] / cd[i] } else { 1.0 };
        for k in c.row_ptr[i]..c.row_ptr[i + 1] {
            c.val[k] *= f;
        }
    }
    // gauge column as in the compatible matrix
    let t = Instant::now();
    match SparseLu::new(&c) {
        Ok(pc) => run(
            &format!("lu classic nnz/row {:.1}", c.nnz() as f64 / n as f64),
            &pc,
            t.elapsed().as_secs_f64(),
        ),
        Err(e) => println!("classic: {e}"),
    }
}

/// ILU(0) of the operator block, identity on the multiplier.
pub struct BIlu(pub Ilu0, pub usize);
impl Preconditioner for BIlu {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let n = self.1;
        self.0.apply(&r[..n], &mut z[..n]);
        z[n] = r[n];
    }
}
pub fn block(a: &meniscus::engine::sparse::Csr) -> meniscus::engine::sparse::Csr {
    let n = a.n - 1;
    let mut m = meniscus::engine::sparse::Csr::default();
    m.clear(n);
    for i in 0..n {
        for k in a.row_ptr[i]..a.row_ptr[i + 1] {
            if (a.col[k] as usize) < n {
                m.col.push(a.col[k]);
                m.val.push(a.val[k]);
            }
        }
        m.row_ptr.push(m.col.len());
    }
    m
}
