//! The classic FPM pressure row (METHOD.md 3, 4 step 3): per particle, the constrained least
//! squares of the Taylor rows plus the PDE row
//!     lap p + rho grad(1/rho) . grad p = rho D(v*)/dt
//! and, at wall particles, the Neumann row n . grad p = n . (rho g + F_s). The fitted value gives
//! p_i - sum_j beta_ij p_j = gamma_i. Kept as a selectable scheme: it does not make the corrected
//! field discretely divergence-free and cannot hold a two-phase equilibrium (METHOD.md 5a, 5c).

use super::{PressureEquation, PressureInput, RowAccumulator};
use crate::engine::least_squares::{constrained_row, PdeRow};

/// The classic constrained-LS row.
#[derive(Debug, Default, Clone, Copy)]
pub struct Classic;

impl PressureEquation for Classic {
    fn name(&self) -> &'static str {
        "classic"
    }

    fn row(
        &self,
        inp: &PressureInput<'_>,
        i: usize,
        acc: &mut RowAccumulator,
        scratch: &mut Vec<f64>,
    ) -> f64 {
        let (nb, st) = (inp.nb, inp.st);
        let mut div = 0.0;
        let mut ginv = [0.0, 0.0];
        for e in nb.range(i) {
            let k = nb.index[e] as usize;
            let c = &st.coef[e];
            let vs = inp.vstar[k];
            div += c[1] * vs[0] + c[2] * vs[1];
            let r = 1.0 / inp.rho[k];
            ginv[0] += c[1] * r;
            ginv[1] += c[2] * r;
        }
        let rho = inp.rho[i];
        let neumann = if inp.parts.is_wall(i) {
            let n = inp.parts.wall_normal[i];
            let s = inp.source[i];
            Some((n, n[0] * s[0] + n[1] * s[1]))
        } else {
            None
        };
        let row = PdeRow {
            a: 0.0,
            b: [rho * ginv[0], rho * ginv[1]],
            c: 1.0,
            g: rho * div / inp.dt,
            neumann,
        };
        acc.add(i, 1.0);
        match constrained_row(nb, st, i, &row, scratch) {
            Some(gamma) => {
                for (e, b) in nb.range(i).zip(scratch.iter()) {
                    acc.add(nb.index[e] as usize, -b);
                }
                gamma
            }
            // An ill-posed augmented fit: hold the pressure at its neighbours' mean instead.
            None => {
                let cnt = nb.range(i).len() as f64;
                for e in nb.range(i) {
                    acc.add(nb.index[e] as usize, -1.0 / cnt);
                }
                0.0
            }
        }
    }
}
