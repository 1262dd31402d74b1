//! Manufactured solutions of the constrained least-squares Poisson problem (METHOD.md 3).

use meniscus::engine::poisson::{solve, Condition};

use super::support::{cloud, orders, unit_box};

fn exact(p: [f64; 2]) -> f64 {
    (1.3 * p[0]).sin() * (0.7 * p[1] + 0.4).cosh()
}

fn grad(p: [f64; 2]) -> [f64; 2] {
    [
        1.3 * (1.3 * p[0]).cos() * (0.7 * p[1] + 0.4).cosh(),
        0.7 * (1.3 * p[0]).sin() * (0.7 * p[1] + 0.4).sinh(),
    ]
}

/// lap u = (0.49 - 1.69) u.
fn source(p: [f64; 2]) -> f64 {
    (0.49 - 1.69) * exact(p)
}

fn max_error(m: usize, neumann_sides: bool) -> f64 {
    let (x, boundary, nrm) = cloud(m, 0.2, 11);
    let h = 3.0 / m as f64;
    let f: Vec<f64> = x.iter().map(|&p| source(p)).collect();
    let cond: Vec<Condition> = (0..x.len())
        .map(|i| {
            if !boundary[i] {
                return Condition::Interior;
            }
            let p = x[i];
            // Neumann on x = 0 and y = 1 (corners stay Dirichlet), Dirichlet elsewhere.
            let side_neumann = neumann_sides
                && ((p[0] == 0.0 && p[1] > 0.0 && p[1] < 1.0)
                    || (p[1] == 1.0 && p[0] > 0.0 && p[0] < 1.0));
            if side_neumann {
                let n = nrm[i];
                let g = grad(p);
                Condition::Neumann(n, n[0] * g[0] + n[1] * g[1])
            } else {
                Condition::Dirichlet(exact(p))
            }
        })
        .collect();
    let (u, stats) = solve(&unit_box(), &x, h, 0.0, 1.0, &f, &cond, None).expect("solves");
    assert!(stats.residual < 1e-10);
    x.iter()
        .zip(&u)
        .map(|(&p, &v)| (v - exact(p)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn dirichlet_problem_converges() {
    let e: Vec<f64> = [10, 20, 40].iter().map(|&m| max_error(m, false)).collect();
    let o = orders(&e);
    eprintln!("Dirichlet errors {e:?} orders {o:?}");
    assert!(o.iter().all(|&k| k > 1.5), "orders {o:?}");
    assert!(e[2] < 1e-4, "errors {e:?}");
}

#[test]
fn mixed_dirichlet_neumann_problem_converges() {
    let e: Vec<f64> = [10, 20, 40].iter().map(|&m| max_error(m, true)).collect();
    let o = orders(&e);
    eprintln!("Neumann errors {e:?} orders {o:?}");
    assert!(o.iter().all(|&k| k > 1.0), "orders {o:?}");
    assert!(e[2] < 1e-3, "errors {e:?}");
}
