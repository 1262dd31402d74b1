//! Exact linear normal modes of a 2D drop (a liquid cylinder of radius R in another fluid), the
//! reference of the oscillating-drop case beyond the inviscid formula of CASES.md.
//!
//! [`viscous_mode`]: the mode-n oscillation with both fluids viscous (unbounded outer fluid).
//! Perturbations go as e^{s t} (cos n theta, sin n theta); the velocity is grad(phi) +
//! curl(psi z), phi harmonic and (lap - s / nu) psi = 0 in each fluid:
//!
//! ```text
//! inside   phi = A (r / R)^n cos n theta,   psi = B I_n(q_i r) sin n theta,
//! outside  phi = C (R / r)^n cos n theta,   psi = D K_n(q_o r) sin n theta,
//! ```
//!
//! q = sqrt(s / nu), p = -rho s phi. At r = R: u_r, u_theta and the shear stress continuous,
//! and the normal stress jumps by the capillary pressure of the displacement eta = u_r / s,
//!
//! ```text
//! (p - 2 mu du_r/dr)_i - (p - 2 mu du_r/dr)_o = sigma (n^2 - 1) eta / R^2.
//! ```
//!
//! The root s = -gamma + i omega of the 4 x 4 determinant gives the period 2 pi / omega and the
//! amplitude damping rate gamma. With equal densities the inviscid flow's tangential velocity
//! jumps at the interface; viscosity turns the jump into a layer sqrt(2 nu / omega) thick, whose
//! inertia lengthens the period: nu = 1e-3 m^2/s, R = 0.2 m, sigma = 1 N/m, rho = 1 kg/m^3 on
//! both sides: +2.61 % (gamma 0.517 1/s); density ratio 100: +0.09 %.
//!
//! [`box_inertia_factor`]: the same mode, inviscid, in a closed square box centred on the drop:
//! the walls raise the outer fluid's added mass (half-width 2.5 R: x 1.0307, the period x 1.0076
//! at equal densities).
//!
//! Bessel functions of complex argument come from their integrals, scaled by e^{-z} (I) and e^{z}
//! (K) so large |z| (thin viscous layers) do not overflow; the scale of a column leaves the root
//! of the determinant where it is.

use nalgebra::{Complex, DMatrix, DVector, Matrix4};
use std::f64::consts::PI;

type C = Complex<f64>;

/// e^{-z} I_n(z) and e^{-z} I_n'(z) for integer n >= 1, Re z > 0:
///     I_n(z) = (1 / pi) int_0^pi exp(z cos t) cos(n t) dt
/// (the trapezoidal rule over the period converges exponentially once the panel count exceeds
/// about e |z| / 2); I_n' = (I_{n-1} + I_{n+1}) / 2.
fn bessel_i_scaled(n: u32, z: C) -> (C, C) {
    let m = (64.0 + 2.0 * z.norm()).ceil() as usize;
    let (mut lo, mut mid, mut hi) = (C::new(0.0, 0.0), C::new(0.0, 0.0), C::new(0.0, 0.0));
    for k in 0..=m {
        let t = PI * k as f64 / m as f64;
        let w = if k == 0 || k == m { 0.5 } else { 1.0 };
        let e = (z * (t.cos() - 1.0)).exp() * w;
        lo += e * ((n as f64 - 1.0) * t).cos();
        mid += e * (n as f64 * t).cos();
        hi += e * ((n as f64 + 1.0) * t).cos();
    }
    let s = 1.0 / m as f64;
    (mid * s, (lo + hi) * (0.5 * s))
}

/// e^{z} K_n(z) and e^{z} K_n'(z) for integer n >= 1, Re z > 0:
///     K_n(z) = int_0^inf exp(-z cosh t) cosh(n t) dt,
/// with u = sinh(t / 2) (cosh t - 1 = 2 u^2, dt = 2 du / sqrt(1 + u^2)): a Gaussian in u of width
/// about 1 / sqrt(|z|), even in u, so the trapezoidal rule converges exponentially;
/// K_n' = -(K_{n-1} + K_{n+1}) / 2.
fn bessel_k_scaled(n: u32, z: C) -> (C, C) {
    let umax = (60.0 / z.re).sqrt().clamp(1e-3, 20.0) * (1.0 + n as f64 / 8.0);
    let m = 4000;
    let du = umax / m as f64;
    let (mut lo, mut mid, mut hi) = (C::new(0.0, 0.0), C::new(0.0, 0.0), C::new(0.0, 0.0));
    for k in 0..=m {
        let u = du * k as f64;
        let t = 2.0 * u.asinh();
        let w = if k == 0 { 0.5 } else { 1.0 } * 2.0 / (1.0 + u * u).sqrt();
        let e = (-z * (2.0 * u * u)).exp() * w;
        lo += e * ((n as f64 - 1.0) * t).cosh();
        mid += e * (n as f64 * t).cosh();
        hi += e * ((n as f64 + 1.0) * t).cosh();
    }
    (mid * du, -(lo + hi) * (0.5 * du))
}

/// The two fluids and the interface of [`viscous_mode`] (SI or any consistent units).
#[derive(Debug, Clone, Copy)]
pub struct TwoFluidDrop {
    /// Drop radius R.
    pub radius: f64,
    /// Surface tension sigma.
    pub sigma: f64,
    /// Density inside.
    pub rho_in: f64,
    /// Density outside.
    pub rho_out: f64,
    /// Dynamic viscosity inside.
    pub mu_in: f64,
    /// Dynamic viscosity outside.
    pub mu_out: f64,
}

/// A normal mode: period 2 pi / omega and amplitude damping rate gamma (1/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Period (s).
    pub period: f64,
    /// Amplitude damping rate gamma (1/s): the amplitude goes as e^{-gamma t}.
    pub damping_rate: f64,
}

impl TwoFluidDrop {
    /// Inviscid angular frequency: omega^2 = (n^3 - n) sigma / (R^3 (rho_i + rho_o)).
    pub fn omega_inviscid(&self, n: u32) -> f64 {
        let n = n as f64;
        ((n * n * n - n) * self.sigma / (self.radius.powi(3) * (self.rho_in + self.rho_out))).sqrt()
    }

    /// The 4 x 4 determinant of the interface conditions at s (the module's formulas).
    fn determinant(&self, n: u32, s: C) -> C {
        let (r, nf) = (self.radius, n as f64);
        let q_in = (s * (self.rho_in / self.mu_in)).sqrt();
        let q_out = (s * (self.rho_out / self.mu_out)).sqrt();
        let (zi, zo) = (q_in * r, q_out * r);
        let (i0, i1) = bessel_i_scaled(n, zi);
        let (k0, k1) = bessel_k_scaled(n, zo);
        // Modified Bessel equation: F'' = (1 + n^2 / z^2) F - F' / z.
        let i2 = i0 * (C::new(1.0, 0.0) + nf * nf / (zi * zi)) - i1 / zi;
        let k2 = k0 * (C::new(1.0, 0.0) + nf * nf / (zo * zo)) - k1 / zo;
        let zero = C::new(0.0, 0.0);
        let re = |x: f64| C::new(x, 0.0);
        // Columns A, B, C, D: (f, f', f'', g, g', g'') at r = R, side sign, mu, rho.
        let cols = [
            (
                [re(1.0), re(nf / r), re(nf * (nf - 1.0) / (r * r))],
                [zero; 3],
                1.0,
                self.mu_in,
                self.rho_in,
            ),
            (
                [zero; 3],
                [i0, q_in * i1, q_in * q_in * i2],
                1.0,
                self.mu_in,
                self.rho_in,
            ),
            (
                [re(1.0), re(-nf / r), re(nf * (nf + 1.0) / (r * r))],
                [zero; 3],
                -1.0,
                self.mu_out,
                self.rho_out,
            ),
            (
                [zero; 3],
                [k0, q_out * k1, q_out * q_out * k2],
                -1.0,
                self.mu_out,
                self.rho_out,
            ),
        ];
        let mut m = Matrix4::<C>::zeros();
        for (c, (f, g, sgn, mu, rho)) in cols.iter().enumerate() {
            let ur = f[1] + g[0] * (nf / r);
            let ut = -f[0] * (nf / r) - g[1];
            let dur = f[2] + (g[1] / r - g[0] / (r * r)) * nf;
            let d_ut_r =
                -(f[1] / (r * r) - f[0] * (2.0 / (r * r * r))) * nf - (g[2] / r - g[1] / (r * r));
            let tau = (d_ut_r * r - ur * (nf / r)) * *mu;
            let p = -s * f[0] * *rho;
            m[(0, c)] = ur * *sgn;
            m[(1, c)] = ut * *sgn;
            m[(2, c)] = tau * *sgn;
            m[(3, c)] = (p - dur * (2.0 * mu)) * *sgn;
            if *sgn > 0.0 {
                m[(3, c)] -= ur / s * (self.sigma * (nf * nf - 1.0) / (r * r));
            }
        }
        m.determinant()
    }
}

/// What [`viscous_mode`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViscousMode {
    /// An oscillating root.
    Oscillating(Mode),
    /// No viscosity, or a viscous layer under 1e-3 R: the correction to the inviscid period is
    /// below about 0.1 % and the inviscid formula is the answer.
    InviscidLimit,
    /// No oscillating root near the inviscid one: an overdamped mode (or no convergence).
    NotFound,
}

/// The mode-n normal mode of `drop` with both fluids viscous: a secant iteration on the
/// determinant in the complex s plane from the inviscid root.
pub fn viscous_mode(drop: &TwoFluidDrop, n: u32) -> ViscousMode {
    let w0 = drop.omega_inviscid(n);
    if !(w0.is_finite() && w0 > 0.0) {
        return ViscousMode::NotFound;
    }
    if !(drop.mu_in > 0.0 && drop.mu_out > 0.0) {
        return ViscousMode::InviscidLimit;
    }
    // Layer thickness sqrt(2 nu / omega) against R on the thinner side.
    let nu_min = (drop.mu_in / drop.rho_in).min(drop.mu_out / drop.rho_out);
    if (2.0 * nu_min / w0).sqrt() < 1e-3 * drop.radius {
        return ViscousMode::InviscidLimit;
    }
    let mut s0 = C::new(-0.01 * w0, w0);
    let mut s1 = C::new(-0.02 * w0, 0.99 * w0);
    let (mut f0, mut f1) = (drop.determinant(n, s0), drop.determinant(n, s1));
    for _ in 0..100 {
        let den = f1 - f0;
        if den.norm() == 0.0 || !den.norm().is_finite() {
            return ViscousMode::NotFound;
        }
        let s2 = s1 - f1 * (s1 - s0) / den;
        if !(s2.re.is_finite() && s2.im.is_finite()) || s2.im <= 0.0 || s2.re >= 0.0 {
            return ViscousMode::NotFound;
        }
        if (s2 - s1).norm() < 1e-13 * w0 {
            return ViscousMode::Oscillating(Mode {
                period: 2.0 * PI / s2.im,
                damping_rate: -s2.re,
            });
        }
        (s0, f0) = (s1, f1);
        s1 = s2;
        f1 = drop.determinant(n, s1);
    }
    ViscousMode::NotFound
}

/// The inviscid mode-2 period in a closed square box of half-width `half_width` centred on the
/// drop, over the period in an unbounded fluid: sqrt((rho_i m_i + rho_o m_o,box) / (rho_i m_i +
/// rho_o m_o)), m the added masses per unit density of the interface velocity cos 2 theta
/// (m_i = m_o = pi R^2 / 4 unbounded). The outer potential is a series with the box's symmetry,
///     phi = sum_m (a_m (R / r)^k + b_m (r / L)^k) cos k theta,   k = 4 m + 2,
/// fitted in least squares to u_r = cos 2 theta on the circle and zero normal velocity on the
/// wall x = L (the other walls follow by symmetry); m_o = -pi R (a_0 + b_0 (R / L)^2) / 2 from
/// the energy integral over the circle. None unless R < L.
pub fn box_inertia_factor(radius: f64, half_width: f64, rho_in: f64, rho_out: f64) -> Option<f64> {
    let (r0, l) = (radius, half_width);
    if !(r0 > 0.0 && l > r0 && rho_in > 0.0 && rho_out >= 0.0) {
        return None;
    }
    let nm = 10;
    let npts = 300;
    let ks: Vec<f64> = (0..nm).map(|m| (4 * m + 2) as f64).collect();
    let mut a = DMatrix::<f64>::zeros(nm + npts, 2 * nm);
    let mut b = DVector::<f64>::zeros(nm + npts);
    // The circle's conditions, weighted so that they hold to round-off.
    let wt = 100.0;
    for (m, &k) in ks.iter().enumerate() {
        a[(m, m)] = -k / r0 * wt;
        a[(m, nm + m)] = k / r0 * (r0 / l).powf(k) * wt;
        b[m] = if m == 0 { wt } else { 0.0 };
    }
    for p in 0..npts {
        let (x, y) = (l, l * p as f64 / (npts - 1) as f64);
        let r = (x * x + y * y).sqrt();
        let th = y.atan2(x);
        for (m, &k) in ks.iter().enumerate() {
            let (c, s) = ((k * th).cos(), (k * th).sin());
            let (fa, dfa) = ((r0 / r).powf(k), -k * (r0 / r).powf(k) / r);
            let (fb, dfb) = ((r / l).powf(k), k * (r / l).powf(k) / r);
            // d/dx [f(r) cos(k theta)] = f' cos(k theta) x / r + f k sin(k theta) y / r^2.
            a[(nm + p, m)] = dfa * c * x / r + fa * k * s * y / (r * r);
            a[(nm + p, nm + m)] = dfb * c * x / r + fb * k * s * y / (r * r);
        }
    }
    let coef = a.svd(true, true).solve(&b, 1e-14).ok()?;
    let m_box = -0.5 * PI * r0 * (coef[0] + coef[nm] * (r0 / l).powi(2));
    let m_inf = PI * r0 * r0 / 4.0;
    let f = ((rho_in * m_inf + rho_out * m_box) / ((rho_in + rho_out) * m_inf)).sqrt();
    f.is_finite().then_some(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drop(rho_out: f64, nu: f64) -> TwoFluidDrop {
        TwoFluidDrop {
            radius: 0.2,
            sigma: 1.0,
            rho_in: 1.0,
            rho_out,
            mu_in: nu,
            mu_out: nu * rho_out,
        }
    }

    #[test]
    fn bessel_functions_against_known_values() {
        // I_2(1) = 0.1357476698, K_2(1) = 1.6248388986 (Abramowitz and Stegun), I_2'(1) and
        // K_2'(1) from the recurrences with I_1(1) = 0.5651591040, I_3(1) = 0.0221684249,
        // K_1(1) = 0.6019072302, K_3(1) = 7.1012628247.
        let z = C::new(1.0, 0.0);
        let (i, di) = bessel_i_scaled(2, z);
        let (k, dk) = bessel_k_scaled(2, z);
        let e = 1f64.exp();
        assert!((i.re * e - 0.1357476698).abs() < 1e-9, "{i}");
        assert!((di.re * e - 0.5 * (0.5651591040 + 0.0221684249)).abs() < 1e-9);
        assert!((k.re / e - 1.6248388986).abs() < 1e-9, "{k}");
        assert!((dk.re / e + 0.5 * (0.6019072302 + 7.1012628247)).abs() < 1e-9);
    }

    #[test]
    fn viscous_mode_against_an_independent_root() {
        // The same dispersion relation solved with mpmath (besseli / besselk of complex
        // argument, numerical derivatives, findroot; this session, 20 digits):
        // nu 1e-3, ratio 1: omega 18.87288 (inviscid 19.36492), gamma 0.5170;
        // ratio 100: omega 27.22501 (inviscid 27.25022), gamma 0.1182.
        let mode = |d: TwoFluidDrop| match viscous_mode(&d, 2) {
            ViscousMode::Oscillating(m) => m,
            other => panic!("{other:?}"),
        };
        let m = mode(drop(1.0, 1e-3));
        assert!((2.0 * PI / m.period - 18.87288).abs() < 1e-4, "{m:?}");
        assert!((m.damping_rate - 0.5170).abs() < 1e-4, "{m:?}");
        let m = mode(drop(0.01, 1e-3));
        assert!((2.0 * PI / m.period - 27.22501).abs() < 1e-4, "{m:?}");
        assert!((m.damping_rate - 0.1182).abs() < 1e-4, "{m:?}");
        // The correction falls as sqrt(nu): a tenth of nu, about a third of the shift.
        let w0 = drop(1.0, 1e-5).omega_inviscid(2);
        let m = mode(drop(1.0, 1e-5));
        let shift = 1.0 - 2.0 * PI / m.period / w0;
        assert!(shift > 0.0 && shift < 0.004, "{shift}");
        // Oh = 1 (nu = 0.447): no oscillating root; no viscosity: the inviscid limit.
        assert_eq!(
            viscous_mode(&drop(1.0, 0.4472136), 2),
            ViscousMode::NotFound
        );
        assert_eq!(viscous_mode(&drop(1.0, 0.0), 2), ViscousMode::InviscidLimit);
    }

    #[test]
    fn box_factor_tends_to_one_for_a_wide_box() {
        // Half-width 2.5 R: added mass x 1.0307 (numpy least squares, this session), period
        // x 1.0076 at equal densities, x 1.0002 at ratio 100; 5 R: x 1.0005.
        let f = box_inertia_factor(0.2, 0.5, 1.0, 1.0).expect("factor");
        assert!((f - 1.0076).abs() < 1e-4, "{f}");
        let f = box_inertia_factor(0.2, 0.5, 1.0, 0.01).expect("factor");
        assert!((f - 1.0002).abs() < 5e-5, "{f}");
        let f = box_inertia_factor(0.2, 1.0, 1.0, 1.0).expect("factor");
        assert!((f - 1.0005).abs() < 1e-4, "{f}");
        assert!(box_inertia_factor(0.2, 0.1, 1.0, 1.0).is_none());
    }
}
