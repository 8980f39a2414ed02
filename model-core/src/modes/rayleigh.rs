//! Eigenfunctions of the clamped–free *Rayleigh* beam: EI w'''' + ρr²ω² w'' − ρω² w = 0
//! (the section's rotary inertia ρr² per length kept), w = w' = 0 at 0, w'' = 0 and the
//! shear condition EI w''' + ρr²ω² w' = 0 at L. The Euler–Bernoulli modes all have
//! w'''(L) = 0, so for a stubby section (r/L ~ 0.1) they miss that natural condition and
//! Ritz converges only algebraically in them; in these, Ritz is exact for the Rayleigh
//! beam's own modes.
//!
//! Nondimensional (ξ = x/L, b = kL, k⁴ = ρω²/EI, s = r/L, a = s²b⁴): the characteristic
//! roots λ² ∈ {p², −q²} of λ⁴ + aλ² − b⁴ give w = Y₁ − σY₂ with Y₁ = cosh pξ − cos qξ,
//! Y₂ = sinh pξ − (p/q) sin qξ. The free end's two rows give, divided by p cosh² p
//! (using p²q² = b⁴, q² − p² = a) and by b⁴,
//!
//! ```text
//! G(b) = 2 sech p + (2 + s⁴b⁴) cos q − s²b² tanh p sin q = 0,
//! ```
//!
//! which is 2(cos b + sech b) at s = 0, the cantilever's equation.

use super::basis::{check_args, AdmissibleFunctions, SpectralContent, MAX_DERIV};
use super::error::{non_negative, positive, ModesError};
use super::gauss::gauss_legendre;

/// Characteristic wavenumbers (p, q) at b for s = r/L.
fn wavenumbers(s: f64, b: f64) -> (f64, f64) {
    let b4 = b.powi(4);
    let a = s * s * b4;
    let root = (a * a + 4.0 * b4).sqrt();
    // p² = (root − a)/2 written without the cancellation for large a: 2b⁴/(root + a).
    let p = (2.0 * b4 / (root + a)).sqrt();
    let q = ((root + a) / 2.0).sqrt();
    (p, q)
}

/// The frequency function G(b) of the module doc.
fn frequency_function(s: f64, b: f64) -> f64 {
    let (p, q) = wavenumbers(s, b);
    let s2b2 = s * s * b * b;
    2.0 / p.cosh() + (2.0 + s2b2 * s2b2) * q.cos() - s2b2 * p.tanh() * q.sin()
}

/// The first `n` roots b = kL of the clamped–free Rayleigh beam with s = r/L: a scan in
/// steps small enough that q advances by at most 0.05 rad (G oscillates like cos q), each
/// sign change bisected to adjacent floats.
pub fn rayleigh_cantilever_roots(s: f64, n: usize) -> Result<Vec<f64>, ModesError> {
    non_negative("radius of gyration ratio r/L", s)?;
    let mut roots = Vec::with_capacity(n);
    let mut lo = 0.5;
    let mut flo = frequency_function(s, lo);
    while roots.len() < n {
        // q grows like b for small s b and like s b² for large: this step keeps Δq ≲ 0.05.
        let h = 0.05 / (1.0 + 2.0 * s * s * lo.max(1.0) * (1.0 + s * lo));
        let hi = lo + h.min(0.01);
        let fhi = frequency_function(s, hi);
        if !fhi.is_finite() || hi > 1e5 {
            return Err(ModesError::RootNotFound(format!(
                "Rayleigh cantilever root {} for r/L = {s} (scan reached b = {hi})",
                roots.len() + 1
            )));
        }
        if flo.signum() != fhi.signum() {
            let (mut a, mut c, fa) = (lo, hi, flo);
            loop {
                let m = 0.5 * (a + c);
                if m <= a || m >= c {
                    break;
                }
                if frequency_function(s, m).signum() == fa.signum() {
                    a = m;
                } else {
                    c = m;
                }
            }
            roots.push(0.5 * (a + c));
        }
        (lo, flo) = (hi, fhi);
    }
    Ok(roots)
}

/// One mode in the stable form w(ξ) = A e^{−p(1−ξ)} + B e^{−pξ} − cos qξ + σ(p/q) sin qξ
/// (every term O(1) on [0, 1]), times `scale`.
#[derive(Debug, Clone, PartialEq)]
struct Mode {
    p: f64,
    q: f64,
    a: f64,
    b: f64,
    sigma_r: f64,
    scale: f64,
}

impl Mode {
    /// σ = Y₁''(1)/Y₂''(1) (from w''(L) = 0), with E = e^{−p}:
    /// σ = (p²(1 + E²) + 2q² cos q E)/D, A = (1 − σ)e^p/2 = (pq sin q − q² cos q − p²E)/D,
    /// B = (1 + σ)/2, D = p²(1 − E²) + 2pq sin q E.
    fn new(s: f64, root: f64) -> Self {
        let (p, q) = wavenumbers(s, root);
        let e = (-p).exp();
        let (sn, cs) = q.sin_cos();
        let d = p * p * (1.0 - e * e) + 2.0 * p * q * sn * e;
        let sigma = (p * p * (1.0 + e * e) + 2.0 * q * q * cs * e) / d;
        Mode {
            p,
            q,
            a: (p * q * sn - q * q * cs - p * p * e) / d,
            b: 0.5 * (1.0 + sigma),
            sigma_r: sigma * p / q,
            scale: 1.0,
        }
    }

    /// d^k w/dξ^k at ξ (unscaled).
    fn eval(&self, k: usize, xi: f64) -> f64 {
        let (p, q) = (self.p, self.q);
        let grow = self.a * p.powi(k as i32) * (-p * (1.0 - xi)).exp();
        let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        let decay = self.b * sign * p.powi(k as i32) * (-p * xi).exp();
        let (sn, cs) = (q * xi).sin_cos();
        // d^k cos, d^k sin of qξ over q^k.
        let (dcos, dsin) = match k % 4 {
            0 => (cs, sn),
            1 => (-sn, cs),
            2 => (-cs, -sn),
            _ => (sn, -cs),
        };
        grow + decay + q.powi(k as i32) * (self.sigma_r * dsin - dcos)
    }
}

/// The first `count` clamped–free Rayleigh-beam eigenfunctions for r/L = `gyration`,
/// scaled so that ∫₀ᴸ (φ² + r²φ'²) dx = L (orthonormal in the Rayleigh beam's mass form,
/// as the Euler–Bernoulli modes are in ∫φφ).
#[derive(Debug, Clone, PartialEq)]
pub struct RayleighModes {
    length: f64,
    gyration: f64,
    roots: Vec<f64>,
    modes: Vec<Mode>,
}

impl RayleighModes {
    pub fn new(count: usize, length: f64, gyration: f64) -> Result<Self, ModesError> {
        positive("beam length L", length)?;
        non_negative("radius of gyration ratio r/L", gyration)?;
        if count == 0 {
            return Err(ModesError::TooSmall {
                what: "number of Rayleigh modes",
                min: 1,
                got: 0,
            });
        }
        let roots = rayleigh_cantilever_roots(gyration, count)?;
        let mut modes: Vec<Mode> = roots.iter().map(|&b| Mode::new(gyration, b)).collect();
        // The norm by a Gauss rule that resolves the products (entire functions of
        // bandwidth 2 max(p, q)): exact to round-off with a margin of 40 points.
        let band = modes.iter().map(|m| m.p.max(m.q)).fold(0.0, f64::max);
        let rule = gauss_legendre((2.0 * band) as usize + 40)?;
        let (xs, ws) = rule.mapped(0.0, 1.0);
        let s2 = gyration * gyration;
        for m in &mut modes {
            let norm: f64 = xs
                .iter()
                .zip(&ws)
                .map(|(&x, &w)| w * (m.eval(0, x).powi(2) + s2 * m.eval(1, x).powi(2)))
                .sum();
            m.scale = 1.0 / norm.sqrt();
        }
        Ok(Self {
            length,
            gyration,
            roots,
            modes,
        })
    }

    /// b_k = k_k L, in increasing order.
    pub fn roots(&self) -> &[f64] {
        &self.roots
    }

    /// r/L, the radius of gyration ratio the modes were built for.
    pub fn gyration(&self) -> f64 {
        self.gyration
    }
}

impl AdmissibleFunctions for RayleighModes {
    fn name(&self) -> &str {
        "clamped-free Rayleigh beam modes"
    }
    fn count(&self) -> usize {
        self.modes.len()
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn content(&self) -> SpectralContent {
        SpectralContent {
            poly_degree: 0,
            phase: self.modes.iter().map(|m| m.p.max(m.q)).fold(0.0, f64::max),
        }
    }
    fn eval(&self, i: usize, deriv: usize, x: f64) -> Result<f64, ModesError> {
        check_args(self, i, deriv, x)?;
        debug_assert!(deriv <= MAX_DERIV);
        let m = &self.modes[i];
        let xi = (x / self.length).clamp(0.0, 1.0);
        Ok(m.scale * m.eval(deriv, xi) / self.length.powi(deriv as i32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modes::tables::ModalTables;
    use crate::modes::{cantilever_roots, CantileverModes};

    /// s = 0 is the Euler–Bernoulli cantilever: the same roots and the same shapes.
    #[test]
    fn no_rotary_inertia_gives_the_cantilever() {
        let l = 1.4;
        let want = cantilever_roots(8).unwrap();
        let r = RayleighModes::new(8, l, 0.0).unwrap();
        let eb = CantileverModes::new(8, l).unwrap();
        for (i, &b) in want.iter().enumerate() {
            assert!((r.roots()[i] - b).abs() < 1e-13 * b, "{i}");
            for x in [0.1, 0.5, 0.9, 1.4] {
                for d in 0..=4 {
                    let (got, want) = (r.eval(i, d, x).unwrap(), eb.eval(i, d, x).unwrap());
                    let size = (b / l).powi(d as i32);
                    assert!(
                        (got - want).abs() < 1e-10 * size,
                        "mode {i} d{d} x {x}: {got} vs {want}"
                    );
                }
            }
        }
    }

    /// The field equation at interior points and the four boundary conditions, for a
    /// slender and two stubby sections, through 10 modes.
    #[test]
    fn modes_solve_the_rayleigh_beam_and_its_end_conditions() {
        let l = 0.8;
        for s in [3e-3, 0.1, 0.3] {
            let m = RayleighModes::new(10, l, s).unwrap();
            for (i, &b) in m.roots().iter().enumerate() {
                let k4 = (b / l).powi(4);
                let a = (s * l).powi(2) * k4; // ρr²ω²/EI
                let f = |d, x| m.eval(i, d, x).unwrap();
                let size = k4 * f(0, l).abs().max(1.0);
                for x in [0.13 * l, 0.5 * l, 0.91 * l] {
                    let r = f(4, x) + a * f(2, x) - k4 * f(0, x);
                    assert!(r.abs() < 1e-9 * size, "s {s} mode {i}: {r:e}");
                }
                assert!(f(0, 0.0).abs() < 1e-12 && f(1, 0.0).abs() < 1e-12 * b / l);
                assert!(f(2, l).abs() < 1e-10 * (b / l).powi(2), "s {s} mode {i}");
                let shear = f(3, l) + a * f(1, l);
                assert!(
                    shear.abs() < 1e-10 * (b / l).powi(3),
                    "s {s} mode {i}: {shear:e}"
                );
            }
        }
    }

    /// Orthonormal in the Rayleigh mass form and diagonal in the stiffness with the
    /// roots: ∫φᵢφⱼ + r²∫φᵢ'φⱼ' = L δᵢⱼ, ∫φᵢ''φⱼ'' = (bᵢ/L)⁴ L δᵢⱼ. That is what makes Ritz
    /// exact in them.
    #[test]
    fn modes_are_orthonormal_in_the_rayleigh_mass_form() {
        let l = 1.1;
        for s in [0.0, 0.1, 0.25] {
            let m = RayleighModes::new(8, l, s).unwrap();
            let t = ModalTables::for_basis(&m, 0).unwrap();
            let (m0, m1, k2) = (
                t.product(0, 0, 0).unwrap(),
                t.product(1, 1, 0).unwrap(),
                t.product(2, 2, 0).unwrap(),
            );
            let r2 = (s * l).powi(2);
            for i in 0..8 {
                let bi = (m.roots()[i] / l).powi(4);
                for j in 0..8 {
                    let (mw, kw) = if i == j { (l, bi * l) } else { (0.0, 0.0) };
                    let mass = m0[(i, j)] + r2 * m1[(i, j)];
                    assert!((mass - mw).abs() < 1e-11, "s {s} ({i},{j}): {mass}");
                    assert!(
                        (k2[(i, j)] - kw).abs() < 1e-10 * bi.max(1.0),
                        "s {s} ({i},{j})"
                    );
                }
            }
        }
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(RayleighModes::new(0, 1.0, 0.1).is_err());
        assert!(RayleighModes::new(3, 0.0, 0.1).is_err());
        assert!(RayleighModes::new(3, 1.0, -0.1).is_err());
        assert!(RayleighModes::new(3, 1.0, f64::INFINITY).is_err());
        let m = RayleighModes::new(3, 1.0, 0.1).unwrap();
        assert!(m.eval(0, 5, 0.5).is_err());
        assert!(m.eval(3, 0, 0.5).is_err());
    }
}
