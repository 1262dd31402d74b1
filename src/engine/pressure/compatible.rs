//! The compatible projection (METHOD.md 4 step 3, 5a, 6a):
//!     fluid rows:  D S (1/rho) G p = D(v*)/dt,
//!     wall rows:   n_w . G p = n_w . (rho g + F_s),
//! with D and G the very least-squares divergence and gradient of the correction
//! v = v* - dt S (G p)/rho. Then the corrected field satisfies D v = 0 to solver tolerance, and a
//! force that is a discrete gradient is balanced exactly (a constant-curvature drop, a hydrostatic
//! column). The stencil of a row reaches 2h.

use super::{PressureEquation, PressureInput, RowAccumulator};

/// The compatible discretisation (the default).
#[derive(Debug, Default, Clone, Copy)]
pub struct Compatible;

impl PressureEquation for Compatible {
    fn name(&self) -> &'static str {
        "compatible"
    }

    fn row(
        &self,
        inp: &PressureInput<'_>,
        i: usize,
        acc: &mut RowAccumulator,
        _scratch: &mut Vec<f64>,
    ) -> f64 {
        let (nb, st) = (inp.nb, inp.st);
        if inp.parts.is_wall(i) {
            let n = inp.parts.wall_normal[i];
            for e in nb.range(i) {
                let c = &st.coef[e];
                acc.add(nb.index[e] as usize, n[0] * c[1] + n[1] * c[2]);
            }
            let s = inp.source[i];
            return n[0] * s[0] + n[1] * s[1];
        }
        let mut div = 0.0;
        for e1 in nb.range(i) {
            let k = nb.index[e1] as usize;
            let d = [st.coef[e1][1], st.coef[e1][2]];
            let vs = inp.vstar[k];
            div += d[0] * vs[0] + d[1] * vs[1];
            let s = inp.projector[k];
            let r = 1.0 / inp.rho[k];
            // w = D_ik^T S_k / rho_k
            let w = [
                (d[0] * s[0] + d[1] * s[2]) * r,
                (d[0] * s[1] + d[1] * s[3]) * r,
            ];
            if w[0] == 0.0 && w[1] == 0.0 {
                continue;
            }
            for e2 in nb.range(k) {
                let c = &st.coef[e2];
                acc.add(nb.index[e2] as usize, w[0] * c[1] + w[1] * c[2]);
            }
        }
        div / inp.dt
    }
}
