//! Admissible functions φ_i(x) on the beam 0 ≤ x ≤ L (clamped at 0): the trait the
//! tables are built from, the polynomial basis (x/L)^(k+1), and a basis from closures.

use super::error::{non_negative, positive, ModesError};
use nalgebra::DMatrix;

/// Highest x-derivative a basis must provide (Euler–Bernoulli needs φ''''
/// for strong-form checks; the weak form needs up to φ'').
pub const MAX_DERIV: usize = 4;

/// Resolution a basis needs, used to choose quadratures: every function and derivative
/// is, to round-off, a polynomial of degree ≤ `poly_degree` times combinations of
/// e^{±iκx/L}, e^{±κx/L} with κ ≤ `phase` (dimensionless: radians across the beam).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralContent {
    pub poly_degree: usize,
    pub phase: f64,
}

/// A family of admissible functions. Indices are 0-based; `deriv` is d^deriv/dx^deriv
/// in physical units (x in the same unit as [`Self::length`]).
pub trait AdmissibleFunctions {
    /// Short human-readable name (reports, errors).
    fn name(&self) -> &str;
    /// Number of functions.
    fn count(&self) -> usize;
    /// Beam length L.
    fn length(&self) -> f64;
    /// What a quadrature must resolve (see [`SpectralContent`]).
    fn content(&self) -> SpectralContent;
    /// φ_i^(deriv)(x), for i < count, deriv ≤ [`MAX_DERIV`], x in [0, L].
    fn eval(&self, i: usize, deriv: usize, x: f64) -> Result<f64, ModesError>;

    /// Φ(m, i) = φ_i^(deriv)(x_m): every function at every point, for table building.
    fn eval_batch(&self, deriv: usize, xs: &[f64]) -> Result<DMatrix<f64>, ModesError> {
        let mut out = DMatrix::zeros(xs.len(), self.count());
        for i in 0..self.count() {
            for (m, &x) in xs.iter().enumerate() {
                out[(m, i)] = self.eval(i, deriv, x)?;
            }
        }
        Ok(out)
    }

    /// [`Self::eval_batch`] for every derivative 0..=[`MAX_DERIV`]; override when the
    /// derivatives share work (the cantilever modes share their exponentials and trig).
    fn eval_all_derivs(&self, xs: &[f64]) -> Result<Vec<DMatrix<f64>>, ModesError> {
        (0..=MAX_DERIV).map(|d| self.eval_batch(d, xs)).collect()
    }
}

/// Shared argument checks, so every basis reports bad input the same way.
pub(crate) fn check_args(
    basis: &(impl AdmissibleFunctions + ?Sized),
    i: usize,
    deriv: usize,
    x: f64,
) -> Result<(), ModesError> {
    if i >= basis.count() {
        return Err(ModesError::ModeIndex {
            basis: basis.name().to_string(),
            index: i,
            count: basis.count(),
        });
    }
    if deriv > MAX_DERIV {
        return Err(ModesError::DerivOrder {
            deriv,
            max: MAX_DERIV,
        });
    }
    let l = basis.length();
    // A little slack so that a node computed as L(1 + ε) is still accepted.
    let slack = 1e-12 * l;
    if !x.is_finite() || x < -slack || x > l + slack {
        return Err(ModesError::OutOfDomain { x, length: l });
    }
    Ok(())
}

/// φ_k(x) = (x/L)^(k+1), k = 1..=n (index i = k − 1): clamped (φ(0) = φ'(0) = 0),
/// complete in the limit, but ill-conditioned (a Hilbert-like mass matrix) beyond ~10.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomials {
    count: usize,
    length: f64,
    first: usize,
}

impl Polynomials {
    pub fn new(count: usize, length: f64) -> Result<Self, ModesError> {
        Self::starting_at(count, length, 2)
    }

    /// (x/L)^(first + i): the fallback family for any support, `first` being the number
    /// of derivatives that vanish at x = 0 (1 for a fixed twist or a pinned beam, 2 for a
    /// clamped beam). Complete in the limit whatever the natural conditions at L.
    pub fn starting_at(count: usize, length: f64, first: usize) -> Result<Self, ModesError> {
        positive("beam length L", length)?;
        if count == 0 {
            return Err(ModesError::TooSmall {
                what: "number of polynomial functions",
                min: 1,
                got: 0,
            });
        }
        Ok(Self {
            count,
            length,
            first,
        })
    }

    /// Exponent of function i: (x/L)^(i + first), (x/L)^(i+2) for the clamped family.
    pub fn exponent(&self, i: usize) -> usize {
        i + self.first
    }
}

impl AdmissibleFunctions for Polynomials {
    fn name(&self) -> &str {
        match self.first {
            2 => "polynomials (x/L)^(k+1)",
            1 => "polynomials (x/L)^k",
            _ => "polynomials (x/L)^(k+first-1)",
        }
    }
    fn count(&self) -> usize {
        self.count
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn content(&self) -> SpectralContent {
        SpectralContent {
            poly_degree: self.count + self.first - 1,
            phase: 0.0,
        }
    }
    fn eval(&self, i: usize, deriv: usize, x: f64) -> Result<f64, ModesError> {
        check_args(self, i, deriv, x)?;
        let e = self.exponent(i);
        if deriv > e {
            return Ok(0.0);
        }
        // e (e−1) ... (e−deriv+1) s^(e−deriv) / L^deriv
        let falling: f64 = (0..deriv).map(|k| (e - k) as f64).product();
        let s = x / self.length;
        Ok(falling * s.powi((e - deriv) as i32) / self.length.powi(deriv as i32))
    }
}

/// A basis from a user closure `f(i, deriv, x) = φ_i^(deriv)(x)`. The closure must supply
/// all derivatives 0..=[`MAX_DERIV`] it will be asked for and state its spectral content
/// honestly, since quadratures are sized from it.
pub struct ClosureBasis<F>
where
    F: Fn(usize, usize, f64) -> f64,
{
    name: String,
    count: usize,
    length: f64,
    content: SpectralContent,
    f: F,
}

impl<F> ClosureBasis<F>
where
    F: Fn(usize, usize, f64) -> f64,
{
    pub fn new(
        name: impl Into<String>,
        count: usize,
        length: f64,
        content: SpectralContent,
        f: F,
    ) -> Result<Self, ModesError> {
        positive("beam length L", length)?;
        if count == 0 {
            return Err(ModesError::TooSmall {
                what: "number of closure functions",
                min: 1,
                got: 0,
            });
        }
        non_negative("spectral phase", content.phase)?;
        Ok(Self {
            name: name.into(),
            count,
            length,
            content,
            f,
        })
    }
}

impl<F> AdmissibleFunctions for ClosureBasis<F>
where
    F: Fn(usize, usize, f64) -> f64,
{
    fn name(&self) -> &str {
        &self.name
    }
    fn count(&self) -> usize {
        self.count
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn content(&self) -> SpectralContent {
        self.content
    }
    fn eval(&self, i: usize, deriv: usize, x: f64) -> Result<f64, ModesError> {
        check_args(self, i, deriv, x)?;
        let v = (self.f)(i, deriv, x);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(ModesError::NonFiniteValue {
                what: format!("{} function {i} derivative {deriv}", self.name),
                x,
                value: v,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomials_have_exact_derivatives_and_clamped_root() {
        let l = 2.5;
        let p = Polynomials::new(4, l).unwrap();
        // φ_2 = (x/L)^4: φ'' = 12 x² / L⁴.
        let x = 0.7;
        assert!((p.eval(2, 0, x).unwrap() - (x / l).powi(4)).abs() < 1e-16);
        assert!((p.eval(2, 2, x).unwrap() - 12.0 * x * x / l.powi(4)).abs() < 1e-15);
        assert!((p.eval(2, 4, x).unwrap() - 24.0 / l.powi(4)).abs() < 1e-15);
        assert_eq!(p.eval(0, 3, x).unwrap(), 0.0);
        for i in 0..4 {
            assert_eq!(p.eval(i, 0, 0.0).unwrap(), 0.0);
            assert_eq!(p.eval(i, 1, 0.0).unwrap(), 0.0);
            assert_eq!(p.eval(i, 0, l).unwrap(), 1.0);
        }
    }

    #[test]
    fn closure_basis_forwards_and_checks() {
        let content = SpectralContent {
            poly_degree: 0,
            phase: 3.0,
        };
        let b = ClosureBasis::new("sines", 2, 1.0, content, |i, d, x| {
            let k = (i + 1) as f64;
            match d {
                0 => (k * x).sin(),
                1 => k * (k * x).cos(),
                _ => f64::NAN,
            }
        })
        .unwrap();
        assert!((b.eval(1, 1, 0.3).unwrap() - 2.0 * 0.6f64.cos()).abs() < 1e-16);
        assert!(matches!(
            b.eval(0, 2, 0.3),
            Err(ModesError::NonFiniteValue { .. })
        ));
        assert!(matches!(
            b.eval(2, 0, 0.3),
            Err(ModesError::ModeIndex { .. })
        ));
        assert!(matches!(
            b.eval(0, 5, 0.3),
            Err(ModesError::DerivOrder { .. })
        ));
        assert!(matches!(
            b.eval(0, 0, 1.5),
            Err(ModesError::OutOfDomain { .. })
        ));
        assert!(matches!(
            b.eval(0, 0, f64::NAN),
            Err(ModesError::OutOfDomain { .. })
        ));
        let m = b.eval_batch(0, &[0.1, 0.2]).unwrap();
        assert_eq!(m.shape(), (2, 2));
        assert!((m[(1, 1)] - 0.4f64.sin()).abs() < 1e-16);
    }
}
