//! Exact frequency equations of a uniform clamped Euler–Bernoulli beam (EI, ρ per unit
//! length, length L) with a payload at x = L: independent truth for the physics tests.
//!
//! With W(x) = C₁(cosh βx − cos βx) + C₂(sinh βx − sin βx) (clamped at 0), b = βL,
//! ω² = β⁴ EI/ρ, a tip point mass m and a tip rotary inertia J (about the bending axis),
//! the natural boundary conditions of EI∫W''δW'' = ω²(ρ∫WδW + m W(L)δW(L) + J W'(L)δW'(L))
//! are EI W''(L) = ω² J W'(L) and EI W'''(L) = −ω² m W(L). With μ = m/(ρL), ι = J/(ρL³)
//! they read
//!
//!   C₁[(ch + c) − ι b³(sh + s)] + C₂[(sh + s) − ι b³(ch − c)] = 0,
//!   C₁[(sh − s) + μ b (ch − c)] + C₂[(ch + c) + μ b (sh − s)] = 0,
//!
//! (c, s = cos b, sin b; ch, sh = cosh b, sinh b), and the determinant, halved, is
//!
//!   1 + c·ch + μ b (c·sh − s·ch) − ι b³ (c·sh + s·ch) + μ ι b⁴ (1 − c·ch) = 0.
//!
//! ι = 0 gives the tip-mass equation 1 + c·ch + μ b (c·sh − s·ch) = 0. Each is solved
//! divided by cosh b, so nothing overflows. Limits used for brackets and tests: μ → ∞
//! pins the tip (tan b = tanh b), ι → ∞ locks its slope (tan b = −tanh b).

use super::error::{non_negative, positive, ModesError};
use super::roots::{bisect, newton_bracketed};
use super::roots::{cantilever_roots, sech};
use std::f64::consts::PI;

/// ω = b² √(EI / (ρ L⁴)) for a root b = βL.
pub fn natural_frequency(beta_l: f64, ei: f64, rho: f64, length: f64) -> Result<f64, ModesError> {
    non_negative("βL", beta_l)?;
    positive("bending stiffness EI", ei)?;
    positive("mass per unit length ρ", rho)?;
    positive("beam length L", length)?;
    Ok(beta_l * beta_l * (ei / rho).sqrt() / (length * length))
}

/// Roots of tan b = tanh b (clamped-pinned beam; 3.9266, 7.0686, ...), one in each
/// (kπ, kπ + π/2).
pub fn clamped_pinned_roots(n: usize) -> Result<Vec<f64>, ModesError> {
    (1..=n)
        .map(|k| {
            let kf = k as f64;
            newton_bracketed(
                |b| {
                    let (s, c) = b.sin_cos();
                    let t = b.tanh();
                    let h = sech(b);
                    (s - c * t, c + s * t - c * h * h)
                },
                kf * PI,
                kf * PI + PI / 2.0,
                (kf + 0.25) * PI,
                "clamped-pinned frequency equation",
            )
        })
        .collect()
}

/// Roots of tan b = −tanh b (clamped-guided beam; 2.3650, 5.4978, ...), one in each
/// ((k − ½)π, kπ).
pub fn clamped_guided_roots(n: usize) -> Result<Vec<f64>, ModesError> {
    (1..=n)
        .map(|k| {
            let kf = k as f64;
            newton_bracketed(
                |b| {
                    let (s, c) = b.sin_cos();
                    let t = b.tanh();
                    let h = sech(b);
                    (s + c * t, c - s * t + c * h * h)
                },
                (kf - 0.5) * PI,
                kf * PI,
                (kf - 0.25) * PI,
                "clamped-guided frequency equation",
            )
        })
        .collect()
}

/// cos b sinh b − sin b cosh b, which cancels to −2b³/3 for small b: summed as
/// Σ_j (−1)^{j+1} 4^{j+1} b^{4j+3} / (4j+3)! there (the real minus imaginary part of
/// sinh((1+i)b)), directly from b = 1 on.
fn cos_sinh_minus_sin_cosh(b: f64) -> f64 {
    if b.abs() >= 1.0 {
        return b.cos() * b.sinh() - b.sin() * b.cosh();
    }
    let b4 = b.powi(4);
    let mut term = -4.0 * b.powi(3) / 6.0;
    let mut sum = term;
    for j in 1..10 {
        let m = (4 * j) as f64;
        term *= -4.0 * b4 / (m * (m + 1.0) * (m + 2.0) * (m + 3.0));
        sum += term;
    }
    sum
}

/// 1 − cos b cosh b = Σ_{j≥1} (−1)^{j+1} 4^j b^{4j} / (4j)! below b = 1 (cancels to b⁴/6).
fn one_minus_cos_cosh(b: f64) -> f64 {
    if b.abs() >= 1.0 {
        return 1.0 - b.cos() * b.cosh();
    }
    let b4 = b.powi(4);
    let mut term = 4.0 * b4 / 24.0;
    let mut sum = term;
    for j in 2..10 {
        let m = (4 * j) as f64;
        term *= -4.0 * b4 / ((m - 3.0) * (m - 2.0) * (m - 1.0) * m);
        sum += term;
    }
    sum
}

/// g = cos b tanh b − sin b without cancellation, and g' (from (c·sh − s·ch)' = −2 s·sh).
fn pinning_term(b: f64) -> (f64, f64) {
    let t = b.tanh();
    let g = if b.abs() >= 1.0 {
        b.cos() * t - b.sin()
    } else {
        cos_sinh_minus_sin_cosh(b) / b.cosh()
    };
    (g, -2.0 * b.sin() * t - g * t)
}

/// The tip-mass equation divided by cosh b, and its derivative.
fn tip_mass_equation(mu: f64, b: f64) -> (f64, f64) {
    let (s, c) = b.sin_cos();
    let t = b.tanh();
    let h = sech(b);
    let (g, dg) = pinning_term(b);
    let f = c + h + mu * b * g;
    let df = -s - h * t + mu * (g + b * dg);
    (f, df)
}

/// The first `n` roots b = βL of 1 + cos b cosh b + μ b (cos b sinh b − sin b cosh b) = 0,
/// μ = m/(ρL).
///
/// Brackets from interlacing (adding mass lowers every frequency, and an infinite mass
/// pins the tip): root k lies in [r_{k−1}, c_k] with c_k the cantilever roots, r_k the
/// clamped-pinned roots and r₀ = 0; f has opposite signs at the ends for every μ > 0.
/// Safeguarded Newton then converges to a few ulps, for μ up to ~1e12.
pub fn tip_mass_roots(mass_ratio: f64, n: usize) -> Result<Vec<f64>, ModesError> {
    let mu = non_negative("tip mass ratio m/(ρL)", mass_ratio)?;
    let free = cantilever_roots(n)?;
    if mu == 0.0 {
        return Ok(free);
    }
    let pinned = clamped_pinned_roots(n.saturating_sub(1))?;
    (0..n)
        .map(|k| {
            let lo = if k == 0 { 0.0 } else { pinned[k - 1] };
            let hi = free[k];
            // Root 1 tends to the spring–mass value b⁴ = 3/(μ + 33/140) as μ grows.
            let guess = if k == 0 {
                (3.0 / (mu + 33.0 / 140.0)).powf(0.25).min(0.999 * hi)
            } else {
                0.5 * (lo + hi)
            };
            newton_bracketed(
                |b| tip_mass_equation(mu, b),
                lo,
                hi,
                guess,
                "tip-mass frequency equation",
            )
        })
        .collect()
}

/// The tip mass + rotary inertia equation divided by cosh b, normalized by the size of
/// its terms so that sign changes are found at any μ, ι.
fn tip_mass_inertia_equation(mu: f64, iota: f64, b: f64) -> f64 {
    let (s, c) = b.sin_cos();
    let t = b.tanh();
    let h = sech(b);
    let b3 = b * b * b;
    let (g, _) = pinning_term(b);
    let one_minus = if b.abs() >= 1.0 {
        h - c
    } else {
        one_minus_cos_cosh(b) / b.cosh()
    };
    let f = h + c + mu * b * g - iota * b3 * (c * t + s) + mu * iota * b3 * b * one_minus;
    f / (1.0 + mu * b + iota * b3 + mu * iota * b3 * b)
}

/// The first `n` roots of
/// 1 + c·ch + μ b (c·sh − s·ch) − ι b³ (c·sh + s·ch) + μ ι b⁴ (1 − c·ch) = 0 (derived in the
/// module docs), μ = m/(ρL), ι = J/(ρL³).
///
/// Found by scanning the normalized equation for sign changes (geometric steps of 1 %
/// below b = 1, then steps of 0.01, finer than any root spacing of this problem) and
/// bisecting each to adjacent floats.
pub fn tip_mass_inertia_roots(
    mass_ratio: f64,
    inertia_ratio: f64,
    n: usize,
) -> Result<Vec<f64>, ModesError> {
    let mu = non_negative("tip mass ratio m/(ρL)", mass_ratio)?;
    let iota = non_negative("tip inertia ratio J/(ρL³)", inertia_ratio)?;
    if iota == 0.0 {
        return tip_mass_roots(mu, n);
    }
    let f = |b: f64| tip_mass_inertia_equation(mu, iota, b);
    // The smallest root is at least (3/(μ + 3ι))^{1/4} (small-b expansion); start below it.
    let mut b = 0.2 * (3.0 / (mu + 3.0 * iota)).powf(0.25).min(1.0);
    let b_max = (n as f64 + 2.0) * PI;
    let mut roots = Vec::with_capacity(n);
    let mut fb = f(b);
    while roots.len() < n && b < b_max {
        let next = if b < 1.0 {
            (b * 1.01).min(1.0)
        } else {
            b + 0.01
        };
        let fnext = f(next);
        if fnext == 0.0 {
            roots.push(next);
        } else if fb != 0.0 && fb.signum() != fnext.signum() {
            roots.push(bisect(f, b, next));
        }
        b = next;
        fb = fnext;
    }
    if roots.len() < n {
        return Err(ModesError::RootNotFound(format!(
            "tip mass + inertia equation: found {} of {n} roots below {b_max}",
            roots.len()
        )));
    }
    Ok(roots)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_equations_match_literature() {
        // Blevins table 8-1: clamped-pinned 3.92660231, 7.06858275; clamped-guided
        // 2.36502037, 5.49780392.
        let p = clamped_pinned_roots(3).unwrap();
        assert!((p[0] - 3.926_602_312_047_919).abs() < 1e-13);
        assert!((p[1] - 7.068_582_745_628_732).abs() < 1e-13);
        let g = clamped_guided_roots(2).unwrap();
        assert!((g[0] - 2.365_020_372_431_352).abs() < 1e-13);
        assert!((g[1] - 5.497_803_919_000_836).abs() < 1e-13);
    }

    /// μ → 0: the cantilever roots, with slope db/dμ = −b (first-order perturbation:
    /// ω² = EI∫φ''²/(ρ∫φ² + mφ(L)²) and ∫φ² = L, φ(L)² = 4 give b⁴ ≈ b₀⁴ / (1 + 4μ)).
    #[test]
    fn small_tip_mass_perturbs_the_cantilever_roots() {
        let free = cantilever_roots(10).unwrap();
        let mu = 1e-7;
        let r = tip_mass_roots(mu, 10).unwrap();
        for k in 0..10 {
            let slope = (r[k] - free[k]) / mu;
            assert!(
                (slope + free[k]).abs() < 1e-5 * free[k],
                "root {k}: slope {slope}"
            );
        }
        assert_eq!(
            tip_mass_roots(0.0, 4).unwrap(),
            cantilever_roots(4).unwrap()
        );
    }

    /// μ → ∞: root 1 → spring–mass b⁴ = 3/(μ + 33/140), root k+1 → clamped-pinned k.
    #[test]
    fn large_tip_mass_limits() {
        let pinned = clamped_pinned_roots(5).unwrap();
        for mu in [1e4, 1e6, 1e9] {
            let r = tip_mass_roots(mu, 6).unwrap();
            let spring = r[0].powi(4) * (mu + 33.0 / 140.0) / 3.0;
            assert!(
                (spring - 1.0).abs() < 10.0 / (mu * mu) + 1e-14,
                "μ={mu}: {spring}"
            );
            for k in 1..6 {
                assert!(
                    r[k] > pinned[k - 1] && r[k] - pinned[k - 1] < 2.0 / mu,
                    "μ={mu} k={k}"
                );
            }
        }
    }

    #[test]
    fn tip_mass_roots_satisfy_the_undivided_equation() {
        for mu in [0.1, 1.0, 7.5] {
            for b in tip_mass_roots(mu, 8).unwrap() {
                let (s, c, sh, ch) = (b.sin(), b.cos(), b.sinh(), b.cosh());
                let res = 1.0 + c * ch + mu * b * (c * sh - s * ch);
                let size = ch * (1.0 + mu * b);
                // A root good to an ulp of b leaves |f'| b ε ≈ size · b · ε.
                assert!(
                    res.abs() < 4.0 * f64::EPSILON * size * b,
                    "μ={mu} b={b}: {res}"
                );
            }
        }
    }

    #[test]
    fn small_argument_series_match_direct_forms_where_both_are_accurate() {
        for b in [0.6f64, 0.8, 0.99] {
            let direct = b.cos() * b.sinh() - b.sin() * b.cosh();
            assert!((cos_sinh_minus_sin_cosh(b) - direct).abs() < 1e-15, "b={b}");
            let direct = 1.0 - b.cos() * b.cosh();
            assert!((one_minus_cos_cosh(b) - direct).abs() < 1e-15, "b={b}");
        }
        // Leading terms where the direct forms have lost everything.
        let b = 1e-4f64;
        assert!((cos_sinh_minus_sin_cosh(b) / (-2.0 * b.powi(3) / 3.0) - 1.0).abs() < 1e-15);
        assert!((one_minus_cos_cosh(b) / (b.powi(4) / 6.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn rotary_inertia_limits_and_consistency() {
        // ι → 0 continuously joins the tip-mass roots.
        let a = tip_mass_inertia_roots(0.7, 1e-12, 6).unwrap();
        let b = tip_mass_roots(0.7, 6).unwrap();
        for k in 0..6 {
            assert!(
                (a[k] - b[k]).abs() < 1e-9 * b[k],
                "k={k}: {} vs {}",
                a[k],
                b[k]
            );
        }
        // μ = 0, ι → ∞: b₁⁴ ι → 1 (a rigid inertia on a massless cantilever), the rest
        // tend to the clamped-guided roots.
        let iota = 1e6;
        let r = tip_mass_inertia_roots(0.0, iota, 5).unwrap();
        assert!(
            (r[0].powi(4) * iota - 1.0).abs() < 1e-5,
            "{}",
            r[0].powi(4) * iota
        );
        let guided = clamped_guided_roots(4).unwrap();
        for k in 1..5 {
            assert!((r[k] - guided[k - 1]).abs() < 1e-5, "k={k}");
        }
    }

    #[test]
    fn frequency_and_bad_input() {
        let w = natural_frequency(2.0, 8.0, 2.0, 0.5).unwrap();
        assert!((w - 4.0 * 2.0 / 0.25).abs() < 1e-14);
        assert!(matches!(
            tip_mass_roots(-1.0, 2),
            Err(ModesError::Negative { .. })
        ));
        assert!(matches!(
            tip_mass_roots(f64::NAN, 2),
            Err(ModesError::NonFinite { .. })
        ));
        assert!(matches!(
            natural_frequency(1.0, 0.0, 1.0, 1.0),
            Err(ModesError::NonPositive { .. })
        ));
    }
}
