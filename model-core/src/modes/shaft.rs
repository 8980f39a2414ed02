//! Eigenfunctions of a second-order field (twist, axial stretch, a string) fixed at
//! x = 0: φ'' + β²φ = 0, φ(0) = 0, with the free end's natural condition
//! φ'(L) = μL β² φ(L) of a tip inertia (μ = tip inertia / (distributed inertia · L);
//! μ = 0 is the free end φ'(L) = 0). The beam eigenfunctions are admissible for such a
//! field but not its modes (they impose φ'(0) = 0 and φ''(L) = 0): a fixed–free shaft
//! converges only algebraically in them.

use super::basis::{check_args, AdmissibleFunctions, SpectralContent};
use super::error::{non_negative, positive, ModesError};
use std::f64::consts::{FRAC_PI_2, PI};

/// φ_k(x) = c_k sin(b_k x/L), b_k the k-th root of cos b = μ b sin b (b tan b = 1/μ),
/// scaled so that ∫₀ᴸ φ_k² dx + μL φ_k(L)² = L: orthonormal in the mass form of the
/// shaft with its tip inertia, like the cantilever modes are in ρ∫φφ.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaftModes {
    length: f64,
    tip_ratio: f64,
    roots: Vec<f64>,
    scale: Vec<f64>,
}

impl ShaftModes {
    /// Fixed at 0, free at L: b_k = (2k − 1)π/2.
    pub fn new(count: usize, length: f64) -> Result<Self, ModesError> {
        Self::with_tip(count, length, 0.0)
    }

    /// Fixed at 0 with a tip inertia at L, `tip_ratio` = μ = I_tip/(ρI_p L) for a twist
    /// (m_tip/(ρA L) for an axial field).
    pub fn with_tip(count: usize, length: f64, tip_ratio: f64) -> Result<Self, ModesError> {
        positive("shaft length L", length)?;
        non_negative("tip inertia ratio", tip_ratio)?;
        if count == 0 {
            return Err(ModesError::TooSmall {
                what: "number of shaft modes",
                min: 1,
                got: 0,
            });
        }
        let roots = shaft_tip_roots(tip_ratio, count)?;
        let scale = roots
            .iter()
            .map(|&b| {
                // ∫₀¹ sin²(bs) ds + μ sin² b = 1/2 − sin 2b/(4b) + μ sin² b.
                let s = b.sin();
                let norm = 0.5 - (2.0 * b).sin() / (4.0 * b) + tip_ratio * s * s;
                1.0 / norm.sqrt()
            })
            .collect();
        Ok(Self {
            length,
            tip_ratio,
            roots,
            scale,
        })
    }

    /// b_k = β_k L, in increasing order.
    pub fn roots(&self) -> &[f64] {
        &self.roots
    }

    /// μ, the tip inertia ratio the modes were built for.
    pub fn tip_ratio(&self) -> f64 {
        self.tip_ratio
    }
}

impl AdmissibleFunctions for ShaftModes {
    fn name(&self) -> &str {
        if self.tip_ratio == 0.0 {
            "fixed-free shaft modes"
        } else {
            "fixed shaft modes with a tip inertia"
        }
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
            phase: self.roots.last().copied().unwrap_or(0.0),
        }
    }
    fn eval(&self, i: usize, deriv: usize, x: f64) -> Result<f64, ModesError> {
        check_args(self, i, deriv, x)?;
        let b = self.roots[i];
        let k = b / self.length;
        // d^n/du^n sin u = sin(u + nπ/2), written out so that no rounding of nπ/2 enters.
        let u = k * x;
        let (s, c) = u.sin_cos();
        let v = match deriv % 4 {
            0 => s,
            1 => c,
            2 => -s,
            _ => -c,
        };
        Ok(self.scale[i] * k.powi(deriv as i32) * v)
    }
}

/// The first `n` roots of cos b = μ b sin b (b tan b = 1/μ): the fixed shaft with a tip
/// inertia ratio μ. Root k lies in ((k−1)π, (k−1)π + π/2), where cos b − μ b sin b
/// changes sign once (cot b falls from +∞ to 0 while μb rises); refined by bisection to
/// adjacent floats. μ = 0 gives (2k − 1)π/2 exactly as written.
pub fn shaft_tip_roots(tip_ratio: f64, n: usize) -> Result<Vec<f64>, ModesError> {
    non_negative("tip inertia ratio", tip_ratio)?;
    if tip_ratio == 0.0 {
        return Ok((1..=n).map(|k| (2 * k - 1) as f64 * FRAC_PI_2).collect());
    }
    let f = |b: f64| b.cos() - tip_ratio * b * b.sin();
    (1..=n)
        .map(|k| {
            let mut lo = (k - 1) as f64 * PI;
            let mut hi = lo + FRAC_PI_2;
            let lo_sign = if k == 1 { 1.0 } else { f(lo).signum() };
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if f(mid).signum() == lo_sign {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let b = 0.5 * (lo + hi);
            if b.is_finite() && b > 0.0 {
                Ok(b)
            } else {
                Err(ModesError::RootNotFound(format!(
                    "shaft root {k} for tip ratio {tip_ratio}"
                )))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modes::tables::ModalTables;

    /// The fixed–free roots are the odd multiples of π/2, and the modes are the textbook
    /// √2 sin((2k−1)πx/(2L)).
    #[test]
    fn fixed_free_modes_are_the_quarter_wave_sines() {
        let l = 1.7;
        let m = ShaftModes::new(5, l).unwrap();
        for (k, b) in m.roots().iter().enumerate() {
            let want = (2 * k + 1) as f64 * PI / 2.0;
            assert!((b - want).abs() <= 1e-15 * want, "{b} vs {want}");
            let x = 0.37 * l;
            let exact = 2f64.sqrt() * (want * x / l).sin();
            assert!((m.eval(k, 0, x).unwrap() - exact).abs() < 1e-14);
        }
    }

    /// Root k of cos b = μ b sin b by its residual, its bracket, and the limits: small μ
    /// moves b₁ by −μ b₁ (implicit function theorem at μ = 0: ∂/∂μ = −b sin b,
    /// ∂/∂b = −sin b), large μ gives the rigid tip on the shaft as a spring with a third
    /// of its inertia, b₁²(μ + 1/3) → 1, and b_k → (k−1)π.
    #[test]
    fn tip_roots_solve_the_frequency_equation() {
        for mu in [1e-3, 0.1, 1.0, 10.0, 1e4] {
            let r = shaft_tip_roots(mu, 8).unwrap();
            for (k, &b) in r.iter().enumerate() {
                let resid = b.cos() - mu * b * b.sin();
                // The rounding of b itself: |f'(b)| ulp(b), f' ~ (1 + μ)(1 + b).
                let scale = (1.0 + mu) * (1.0 + b) * b;
                assert!(
                    resid.abs() < 4.0 * f64::EPSILON * scale,
                    "μ {mu} k {k}: {resid}"
                );
                assert!(b > k as f64 * PI && b < k as f64 * PI + FRAC_PI_2);
            }
        }
        let mu = 1e-6;
        let b = shaft_tip_roots(mu, 1).unwrap()[0];
        let b0 = FRAC_PI_2;
        assert!(((b - b0) / (-mu * b0) - 1.0).abs() < 1e-5);
        let mu = 1e6;
        let r = shaft_tip_roots(mu, 3).unwrap();
        assert!(
            (r[0] * r[0] * (mu + 1.0 / 3.0) - 1.0).abs() < 1e-9,
            "{}",
            r[0]
        );
        assert!((r[1] - PI).abs() < 1e-5 && (r[2] - 2.0 * PI).abs() < 1e-5);
    }

    /// Orthonormal in the mass form ∫φᵢφⱼ + μL φᵢ(L)φⱼ(L) = L δᵢⱼ, the stiffness
    /// ∫φᵢ'φⱼ' = (b_i/L)² L δᵢⱼ, φ(0) = 0, the tip condition φ'(L) = μL β² φ(L), and
    /// φ'' = −β²φ at every derivative order: the eigenfunctions of the shaft.
    #[test]
    fn modes_are_orthonormal_in_the_shaft_mass_form() {
        let l = 1.3;
        for mu in [0.0, 0.05, 0.7, 20.0] {
            let m = ShaftModes::with_tip(10, l, mu).unwrap();
            let t = ModalTables::for_basis(&m, 0).unwrap();
            let mass = t.product(0, 0, 0).unwrap();
            let stiff = t.product(1, 1, 0).unwrap();
            for i in 0..10 {
                let bi = m.roots()[i] / l;
                let ti = m.eval(i, 0, l).unwrap();
                assert!(m.eval(i, 0, 0.0).unwrap().abs() < 1e-15);
                let dti = m.eval(i, 1, l).unwrap();
                assert!((dti - mu * l * bi * bi * ti).abs() < 1e-11 * (1.0 + dti.abs()));
                for d in 0..3 {
                    let x = 0.29 * l;
                    let lhs = m.eval(i, d + 2, x).unwrap();
                    let rhs = -bi * bi * m.eval(i, d, x).unwrap();
                    assert!((lhs - rhs).abs() < 1e-12 * (1.0 + rhs.abs()));
                }
                for j in 0..10 {
                    let tj = m.eval(j, 0, l).unwrap();
                    let want = if i == j { l } else { 0.0 };
                    let got = mass[(i, j)] + mu * l * ti * tj;
                    assert!((got - want).abs() < 1e-12, "μ {mu} ({i},{j}): {got}");
                    // ∫φᵢ'φⱼ' = [φᵢφⱼ']₀ᴸ + βⱼ²∫φᵢφⱼ = βⱼ²(μLφᵢ(L)φⱼ(L) + ∫φᵢφⱼ).
                    let bj = m.roots()[j] / l;
                    let want = if i == j { bi * bi * l } else { 0.0 };
                    assert!(
                        (stiff[(i, j)] - want).abs() < 1e-11 * (1.0 + bi * bj),
                        "μ {mu} ({i},{j}): {}",
                        stiff[(i, j)]
                    );
                }
            }
        }
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(ShaftModes::new(0, 1.0).is_err());
        assert!(ShaftModes::new(3, -1.0).is_err());
        assert!(ShaftModes::with_tip(3, 1.0, f64::NAN).is_err());
        assert!(ShaftModes::with_tip(3, 1.0, -0.1).is_err());
        let m = ShaftModes::new(3, 1.0).unwrap();
        assert!(m.eval(3, 0, 0.5).is_err());
        assert!(m.eval(0, 0, 1.5).is_err());
    }
}
