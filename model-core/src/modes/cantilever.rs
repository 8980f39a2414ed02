//! Clamped-free (cantilever) Euler–Bernoulli eigenfunctions, in a form that keeps full
//! precision for every mode, and the roots of 1 + cos β cosh β = 0.
//!
//! The textbook form φ = cosh u − cos u − σ (sinh u − sin u), u = βx, subtracts two
//! numbers of size e^{β}/2 to get O(1): by β ≈ 36 (mode 12) no digit is left. With
//! b = βL, s = x/L, u = b s, and σ = (cosh b + cos b)/(sinh b + sin b) (from φ''(L) = 0),
//! write cosh u − σ sinh u = ((1 − σ) e^{u} + (1 + σ) e^{−u}) / 2 and multiply σ's
//! numerator and denominator by 2e^{−b}:
//!
//!   D = 1 − e^{−2b} + 2 sin b e^{−b},
//!   σ = (1 + e^{−2b} + 2 cos b e^{−b}) / D,
//!   A = (1 − σ) e^{b} / 2 = (sin b − cos b − e^{−b}) / D,
//!   B = (1 + σ) / 2      = (1 + (sin b + cos b) e^{−b}) / D,
//!
//!   φ^(k)(x) = (b/L)^k [A e^{−b(1−s)} + (−1)^k B e^{−u} − cos^(k)(u) + σ sin^(k)(u)],
//!
//! where every term is O(1) on [0, L]. This normalization gives ∫_0^L φ_i² dx = L and
//! |φ_i(L)| = 2 (checked in the tests, not assumed).

use super::basis::{check_args, AdmissibleFunctions, SpectralContent, MAX_DERIV};
use super::error::{positive, ModesError};
use nalgebra::DMatrix;

/// The cantilever's frequency-equation roots live with the root finder (the payload's
/// frequency equations use them too); re-exported here, where they are documented.
pub use super::roots::cantilever_roots;

/// The first `count` clamped-free eigenfunctions of a beam of length L.
#[derive(Debug, Clone, PartialEq)]
pub struct CantileverModes {
    length: f64,
    roots: Vec<f64>,
    sigma: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl CantileverModes {
    pub fn new(count: usize, length: f64) -> Result<Self, ModesError> {
        positive("beam length L", length)?;
        if count == 0 {
            return Err(ModesError::TooSmall {
                what: "number of cantilever modes",
                min: 1,
                got: 0,
            });
        }
        let roots = cantilever_roots(count)?;
        let mut sigma = Vec::with_capacity(count);
        let mut a = Vec::with_capacity(count);
        let mut b = Vec::with_capacity(count);
        for &r in &roots {
            let e = (-r).exp();
            let (s, c) = r.sin_cos();
            let d = 1.0 - e * e + 2.0 * s * e;
            sigma.push((1.0 + e * e + 2.0 * c * e) / d);
            a.push((s - c - e) / d);
            b.push((1.0 + (s + c) * e) / d);
        }
        Ok(Self {
            length,
            roots,
            sigma,
            a,
            b,
        })
    }

    /// The first `count` eigenfunctions of the clamped beam carrying a tip mass and a tip
    /// rotary inertia, μ = m/(ρL), ι = J/(ρL³) (the roots of the exact frequency
    /// equation, [`super::frequency::tip_mass_inertia_roots`]). With W = cosh u − cos u −
    /// σ(sinh u − sin u), the tip-shear condition EI W'''(L) = −ω² m W(L) gives
    /// σ = [(sh − s) + μb(ch − c)] / [(ch + c) + μb(sh − s)]; scaled by 2e^{−b} as for
    /// the bare cantilever (E = e^{−b}),
    ///
    ///   D = 1 + E² + 2cE + μb(1 − E² − 2sE),
    ///   σ = (1 − E² − 2sE + μb(1 + E² − 2cE)) / D,
    ///   A = (1 − σ)e^{b}/2 = (E + c + s + μb(c − s − E)) / D,
    ///   B = (1 + σ)/2      = (1 + E(c − s) + μb(1 − E(c + s))) / D,
    ///
    /// every term O(1) for any mode and payload, so the same evaluation serves. At a root
    /// the moment condition holds too (the two rows are dependent), ι entering through b.
    /// These span the beam's own first modes: Ritz is exact for them at any payload.
    pub fn with_payload(
        count: usize,
        length: f64,
        mass_ratio: f64,
        inertia_ratio: f64,
    ) -> Result<Self, ModesError> {
        positive("beam length L", length)?;
        if count == 0 {
            return Err(ModesError::TooSmall {
                what: "number of cantilever modes",
                min: 1,
                got: 0,
            });
        }
        let roots = super::frequency::tip_mass_inertia_roots(mass_ratio, inertia_ratio, count)?;
        let mut sigma = Vec::with_capacity(count);
        let mut a = Vec::with_capacity(count);
        let mut b = Vec::with_capacity(count);
        for &r in &roots {
            let e = (-r).exp();
            let (s, c) = r.sin_cos();
            let mb = mass_ratio * r;
            let d = 1.0 + e * e + 2.0 * c * e + mb * (1.0 - e * e - 2.0 * s * e);
            sigma.push((1.0 - e * e - 2.0 * s * e + mb * (1.0 + e * e - 2.0 * c * e)) / d);
            a.push((e + c + s + mb * (c - s - e)) / d);
            b.push((1.0 + e * (c - s) + mb * (1.0 - e * (c + s))) / d);
        }
        Ok(Self {
            length,
            roots,
            sigma,
            a,
            b,
        })
    }

    /// b_i = β_i L (None past the last mode).
    pub fn beta_l(&self, i: usize) -> Option<f64> {
        self.roots.get(i).copied()
    }

    /// All b_i = β_i L.
    pub fn roots(&self) -> &[f64] {
        &self.roots
    }

    /// σ_i of φ = cosh − cos − σ (sinh − sin).
    pub fn sigmas(&self) -> &[f64] {
        &self.sigma
    }

    /// φ_i^(0..=4)(x) at once (the exponentials and trig are shared).
    fn all_derivs(&self, i: usize, x: f64) -> [f64; 5] {
        let l = self.length;
        let r = self.roots[i];
        let s = x / l;
        let u = r * s;
        let tip = self.a[i] * (-(r * ((l - x) / l))).exp();
        let root = self.b[i] * (-u).exp();
        let (sn, cs) = u.sin_cos();
        let sig = self.sigma[i];
        let k = r / l;
        // d^k cos u: cos, −sin, −cos, sin, cos; d^k sin u: sin, cos, −sin, −cos, sin.
        let bracket = [
            tip + root - cs + sig * sn,
            tip - root + sn + sig * cs,
            tip + root + cs - sig * sn,
            tip - root - sn - sig * cs,
            tip + root - cs + sig * sn,
        ];
        let mut out = [0.0; 5];
        let mut scale = 1.0;
        for d in 0..5 {
            out[d] = scale * bracket[d];
            scale *= k;
        }
        out
    }
}

impl AdmissibleFunctions for CantileverModes {
    fn name(&self) -> &str {
        "clamped-free beam eigenfunctions"
    }
    fn count(&self) -> usize {
        self.roots.len()
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn content(&self) -> SpectralContent {
        SpectralContent {
            poly_degree: 0,
            phase: self.roots[self.roots.len() - 1],
        }
    }
    fn eval(&self, i: usize, deriv: usize, x: f64) -> Result<f64, ModesError> {
        check_args(self, i, deriv, x)?;
        Ok(self.all_derivs(i, x)[deriv])
    }

    fn eval_all_derivs(&self, xs: &[f64]) -> Result<Vec<DMatrix<f64>>, ModesError> {
        let mut out = vec![DMatrix::zeros(xs.len(), self.count()); MAX_DERIV + 1];
        for i in 0..self.count() {
            for (m, &x) in xs.iter().enumerate() {
                check_args(self, i, 0, x)?;
                for (d, v) in self.all_derivs(i, x).into_iter().enumerate() {
                    out[d][(m, i)] = v;
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The loaded modes satisfy their four boundary conditions at every root, to 12 modes
    /// and over heavy payloads (the values are O(1), so residuals are absolute).
    #[test]
    fn payload_modes_satisfy_their_boundary_conditions() {
        let l = 2.0;
        for (mu, iota) in [
            (0.0, 0.0),
            (1.0, 0.01),
            (10.0, 0.1),
            (0.3, 0.0),
            (0.0, 0.05),
        ] {
            let m = CantileverModes::with_payload(14, l, mu, iota).unwrap();
            for i in 0..14 {
                let d = m.all_derivs(i, l);
                let k = m.roots[i] / l;
                // EI W''(L) = ω² J W'(L), EI W'''(L) = −ω² m W(L), ω² = β⁴ EI/ρ (ρ = EI = 1).
                let k4 = k.powi(4);
                let moment = d[2] - k4 * iota * l.powi(3) * d[1];
                let shear = d[3] + k4 * mu * l * d[0];
                let size =
                    d[2].abs() + k4 * (d[0].abs() + d[1].abs()) * (mu * l + iota * l.powi(3) + 1.0);
                assert!(
                    moment.abs() < 1e-11 * size,
                    "μ={mu} ι={iota} mode {i}: moment {moment:e}"
                );
                assert!(
                    shear.abs() < 1e-11 * size,
                    "μ={mu} ι={iota} mode {i}: shear {shear:e}"
                );
                let r = m.all_derivs(i, 0.0);
                assert!(r[0].abs() < 1e-12 && r[1].abs() < 1e-12 * k, "clamped root");
            }
        }
        // No payload: the bare cantilever's modes exactly.
        let (p, c) = (
            CantileverModes::with_payload(12, l, 0.0, 0.0).unwrap(),
            CantileverModes::new(12, l).unwrap(),
        );
        for i in 0..12 {
            for x in [0.3, 1.1, 2.0] {
                let (a, b) = (p.all_derivs(i, x), c.all_derivs(i, x));
                for d in 0..5 {
                    assert!((a[d] - b[d]).abs() < 1e-12 * (c.roots[i] / l).powi(d as i32));
                }
            }
        }
    }

    /// Literature values (Blevins, Formulas for Natural Frequency and Mode Shape, table
    /// 8-1; also Young & Felgar 1949) to the digits given there.
    const LITERATURE: [f64; 5] = [
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
        10.995_540_734_875_47,
        14.137_168_391_046_47,
    ];

    #[test]
    fn roots_match_literature_and_asymptote() {
        let r = cantilever_roots(40).unwrap();
        for (k, want) in LITERATURE.iter().enumerate() {
            assert!(
                (r[k] - want).abs() < 2e-14 * want,
                "root {}: {} vs {want}",
                k + 1,
                r[k]
            );
        }
        for (k, &got) in r.iter().enumerate().skip(7) {
            let kf = (k + 1) as f64;
            let b0 = (2.0 * kf - 1.0) * PI / 2.0;
            let sign = if (k + 1) % 2 == 1 { 1.0 } else { -1.0 };
            let asym = b0 + sign * 2.0 * (-b0).exp();
            assert!(
                (got - asym).abs() <= 4.0 * f64::EPSILON * asym,
                "root {}",
                k + 1
            );
        }
        // The residual of the undivided equation, relative to its terms' size.
        for &b in &r[..12] {
            let res = 1.0 + b.cos() * b.cosh();
            assert!(res.abs() < 1e-14 * b.cosh() * b, "residual {res} at {b}");
        }
    }

    #[test]
    fn boundary_conditions_hold_to_round_off() {
        let l = 1.3;
        let m = CantileverModes::new(25, l).unwrap();
        for i in 0..25 {
            let k = m.roots()[i] / l;
            let at0 = m.all_derivs(i, 0.0);
            let at_l = m.all_derivs(i, l);
            assert!(at0[0].abs() < 1e-14, "mode {i}: φ(0) = {}", at0[0]);
            assert!(at0[1].abs() < 1e-14 * k, "mode {i}: φ'(0) = {}", at0[1]);
            assert!(
                at_l[2].abs() < 1e-13 * k * k,
                "mode {i}: φ''(L) = {}",
                at_l[2]
            );
            assert!(
                at_l[3].abs() < 1e-13 * k.powi(3),
                "mode {i}: φ'''(L) = {}",
                at_l[3]
            );
            assert!(
                (at_l[0].abs() - 2.0).abs() < 1e-13,
                "mode {i}: |φ(L)| = {}",
                at_l[0]
            );
        }
    }

    /// φ'''' = (β/L)⁴ φ at arbitrary points: the stable form solves the beam equation.
    #[test]
    fn fourth_derivative_is_beta_to_the_fourth_times_phi() {
        let l = 0.8;
        let m = CantileverModes::new(20, l).unwrap();
        // Deterministic pseudo-random points in (0, L).
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        for i in 0..20 {
            let k4 = (m.roots()[i] / l).powi(4);
            for _ in 0..25 {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let x = l * (seed >> 11) as f64 / (1u64 << 53) as f64;
                let d = m.all_derivs(i, x);
                // Relative to the size the terms can have (|φ| ≤ ~2), not to φ's local value.
                let err = (d[4] - k4 * d[0]).abs() / (k4 * d[0].abs().max(1.0));
                assert!(err < 1e-9, "mode {}, x = {x}: rel error {err}", i + 1);
            }
        }
    }
}
