//! One-dimensional root refinement inside a sign-change bracket.

use super::error::ModesError;
use std::f64::consts::PI;

/// Newton's method kept inside [lo, hi] (bisection whenever a step would leave the
/// bracket or not shrink it fast enough). `f` returns (f(x), f'(x)); f(lo), f(hi) must
/// differ in sign (or one of them be zero). Converges to within a few ulps.
pub(crate) fn newton_bracketed(
    f: impl Fn(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    guess: f64,
    what: &str,
) -> Result<f64, ModesError> {
    let (flo, _) = f(lo);
    let (fhi, _) = f(hi);
    if flo == 0.0 {
        return Ok(lo);
    }
    if fhi == 0.0 {
        return Ok(hi);
    }
    if !(flo.is_finite() && fhi.is_finite()) || flo.signum() == fhi.signum() {
        return Err(ModesError::RootNotFound(format!(
            "{what}: no sign change on [{lo}, {hi}] (f = {flo:e}, {fhi:e})"
        )));
    }
    let lo_sign = flo.signum();
    let mut x = if guess > lo && guess < hi {
        guess
    } else {
        0.5 * (lo + hi)
    };
    for _ in 0..200 {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return Ok(x);
        }
        if !fx.is_finite() {
            return Err(ModesError::RootNotFound(format!("{what}: f({x}) = {fx}")));
        }
        if fx.signum() == lo_sign {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - fx / dfx;
        let next = if dfx != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let step = (next - x).abs();
        x = next;
        if step <= 2.0 * f64::EPSILON * x.abs() || hi - lo <= 2.0 * f64::EPSILON * x.abs() {
            return Ok(x);
        }
    }
    Err(ModesError::RootNotFound(format!(
        "{what}: no convergence in [{lo}, {hi}]"
    )))
}

/// Bisection to adjacent floats: slow but needs no derivative and cannot fail once
/// a sign change is bracketed.
pub(crate) fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let lo_sign = f(lo).signum();
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let fm = f(mid);
        if fm == 0.0 {
            return mid;
        }
        if fm.signum() == lo_sign {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// sech b without overflow.
pub(crate) fn sech(b: f64) -> f64 {
    let e = (-b.abs()).exp();
    2.0 * e / (1.0 + e * e)
}

/// The first `n` roots b_k = β_k L of 1 + cos b cosh b = 0 (1.8751040687, 4.6940911330,
/// 7.8547574382, ...).
///
/// Solved as cos b + sech b = 0 (the equation divided by cosh b, so nothing
/// overflows), by bracketed Newton on [(k−1)π, kπ], which holds exactly one root; the
/// start is the asymptote (2k−1)π/2 + (−1)^{k+1} 2e^{−(2k−1)π/2}, already exact to
/// double precision for k ≥ 8.
pub fn cantilever_roots(n: usize) -> Result<Vec<f64>, ModesError> {
    (1..=n)
        .map(|k| {
            let kf = k as f64;
            let b0 = (2.0 * kf - 1.0) * PI / 2.0;
            let sign = if k % 2 == 1 { 1.0 } else { -1.0 };
            let guess = if k == 1 {
                1.875
            } else {
                b0 + sign * 2.0 * (-b0).exp()
            };
            newton_bracketed(
                |b| {
                    let sh = sech(b);
                    (b.cos() + sh, -b.sin() - sh * b.tanh())
                },
                (kf - 1.0) * PI,
                kf * PI,
                guess,
                "cantilever frequency equation",
            )
        })
        .collect()
}
