//! The Rayleigh arm (specs/rayleigh_arm.kane) against the Rayleigh cantilever's exact
//! frequency equation. The spec keeps the section's rotary inertia ρI/A, so the engine
//! derives a slope equation and projects it on φᵢ' (codegen/discretize.rs); the weak form
//! EI∫w''δw'' = ω²(ρ∫wδw + ρr²∫w'δw') carries the free end's shear condition
//! EI w'''(L) + ρr²ω² w'(L) = 0 as its natural boundary condition.
//!
//! Truth, written here: w'''' + a w'' − k⁴ w = 0 (a = ρr²ω²/EI, k⁴ = ρω²/EI) has
//! w = C₁(cosh pξ − cos qξ) + C₂(sinh pξ − (p/q) sin qξ) with p², −q² the roots of
//! s² + a s − k⁴ (nondimensional, ξ = x/L), clamped at 0; the two free-end rows
//! w''(L) = 0 and w'''(L) + a w'(L) = 0 give a determinant, divided by cosh p by hand so
//! that nothing overflows, scanned in b = kL and refined by bisection.
//! The model: the interpreted spec (model-preview) linearized with θ and d held, gravity,
//! damping and the payload off, hub-fixed Ritz on the Euler–Bernoulli modes, polynomials,
//! and each field's own eigenfunctions (the Rayleigh beam's).

use model_runtime::linearize::symmetric_frequencies;
use model_runtime::model::Basis;
use nalgebra::DMatrix;
use workspace_tests::interpreted::InterpretedModel;
use workspace_tests::models::Arm6;
use workspace_tests::spec_source;

/// det / (e cosh² p), e = sech p, of the free-end rows at b = kL for s = r/L.
fn determinant(s: f64, b: f64) -> f64 {
    let b4 = b.powi(4);
    let a = s * s * b4;
    let root = (a * a + 4.0 * b4).sqrt();
    let p = ((root - a) / 2.0).sqrt();
    let q = ((root + a) / 2.0).sqrt();
    let (sn, cs) = q.sin_cos();
    let t = p.tanh();
    let e = 1.0 / p.cosh();
    let big_p = p * p * p + a * p;
    let big_q = q * q - a;
    let det = e * (p * p * big_p + p * q * q * big_q)
        + p * p * p * cs * big_q
        + q * q * cs * big_p
        + t * q * sn * (p * p * big_q - p * big_p);
    det / (1.0 + b.powi(5))
}

fn exact_roots(s: f64, n: usize) -> Vec<f64> {
    let mut roots = Vec::new();
    let (mut lo, mut flo) = (0.5, determinant(s, 0.5));
    while roots.len() < n {
        let hi = lo + 1e-3;
        let fhi = determinant(s, hi);
        if flo.signum() != fhi.signum() {
            let (mut a, mut b, mut fa) = (lo, hi, flo);
            for _ in 0..100 {
                let m = 0.5 * (a + b);
                let fm = determinant(s, m);
                if fm.signum() == fa.signum() {
                    (a, fa) = (m, fm);
                } else {
                    b = m;
                }
            }
            roots.push(0.5 * (a + b));
        }
        (lo, flo) = (hi, fhi);
        assert!(lo < 60.0, "no root below b = 60");
    }
    roots
}

#[test]
fn the_exact_equation_reduces_to_the_cantilever() {
    for (got, want) in exact_roots(0.0, 3).iter().zip([
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
    ]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
}

/// The basis a Ritz run uses: a family for every field, or each field's own
/// eigenfunctions as the spec's mass form gives them (the Rayleigh beam's here).
#[derive(Clone, Copy, Debug)]
enum Family {
    All(Basis),
    Own,
}

/// b = kL of the v block at 6 modes for radius of gyration r = s L.
fn ritz_roots(s: f64, family: Family) -> Vec<f64> {
    let desc = Arm6::description();
    let index = |name: &str| desc.parameter_index(name).expect(name);
    let mut p = desc.defaults();
    for name in ["mC", "I1C", "I2C", "I3C"] {
        p[index(name)] = 0.0;
    }
    let (a, l) = (p[index("A")], p[index("L")]);
    let second = s * s * l * l * a;
    p[index("Iy")] = second;
    p[index("Iz")] = second;
    let basis = match family {
        Family::All(b) => b,
        Family::Own => Basis::Eigenfunctions,
    };
    let mut model = InterpretedModel::new(
        &spec_source("rayleigh_arm.kane"),
        &[("v", 6), ("w", 6)],
        desc.clone(),
        &p,
        basis,
    );
    if let Family::Own = family {
        model = model.on_own_eigenfunctions().expect("own eigenfunctions");
    }
    let lin = workspace_tests::linearize_at_rest(
        &model,
        &["gravity", "base_damping", "internal_damping"],
        vec![0, 1],
    );
    let o = desc.coordinate("v").expect("v").offset;
    let idx: Vec<usize> = (0..6).map(|k| lin.reduced_index(o + k).unwrap()).collect();
    let sub = |x: &DMatrix<f64>| DMatrix::from_fn(6, 6, |i, j| x[(idx[i], idx[j])]);
    let omega = symmetric_frequencies(&sub(&lin.stiffness), &sub(&lin.mass)).unwrap();
    let (rho, ei) = (p[index("rho")], p[index("E")] * second);
    omega
        .iter()
        .map(|w| (w * w * rho * l.powi(4) / ei).powf(0.25))
        .collect()
}

/// Why the stubby section missed 1e-6 on the Euler–Bernoulli modes, and the fix. Every
/// Euler–Bernoulli mode has w'''(L) = 0, while the Rayleigh beam's free end has
/// EI w'''(L) = −ρr²ω² w'(L) ≠ 0: the weak form imposes it only in the limit, so Ritz
/// converges algebraically (the model's equations are right: a basis that has the
/// condition is exact). On each field's own eigenfunctions, the Rayleigh beam's with the
/// r/L the discretized mass form gives (`on_own_eigenfunctions`), all six frequencies
/// match.
///
/// Measured at 6 modes (relative error of b₁, b₂, b₃): Euler–Bernoulli modes, slender
/// 1.2e-13, 5.3e-11, 9.1e-10, stubby 1.3e-7, 4.6e-5, 4.4e-4; polynomials, stubby 2.9e-11,
/// 5.1e-6, 1.6e-4; own eigenfunctions ≤ 1.4e-15 on all six for both sections; against a
/// rotary-inertia shift of 1.1e-2 to 1.3e-1 (stubby). The bounds leave an order of
/// margin; each is far below the shift it checks.
#[test]
fn rayleigh_arm_frequencies_match_the_exact_equation() {
    let eb = Family::All(Basis::Eigenfunctions);
    // The paper's strip (r/L = 2.9e-3) and a stubby section (r/L = 0.1).
    for (s, family, tol) in [
        (2.886e-3, eb, vec![1e-9, 1e-9, 1e-8]),
        (0.1, eb, vec![1e-6, 5e-4, 5e-3]),
        (0.1, Family::All(Basis::Polynomials), vec![1e-9, 5e-5, 2e-3]),
        (2.886e-3, Family::Own, vec![1e-6; 6]),
        (0.1, Family::Own, vec![1e-6; 6]),
    ] {
        let n = tol.len();
        let exact = exact_roots(s, n);
        let bare = exact_roots(0.0, n);
        let got = ritz_roots(s, family);
        let err: Vec<f64> = (0..n).map(|k| (got[k] - exact[k]) / exact[k]).collect();
        let shift: Vec<f64> = (0..n).map(|k| (exact[k] - bare[k]) / bare[k]).collect();
        let show = |v: &[f64]| v.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>();
        println!(
            "r/L = {s}, {family:?}, 6 modes: b = {:?}, rel. errors {:?}, rotary inertia moves b by {:?}",
            &got[..n],
            show(&err),
            show(&shift)
        );
        for k in 0..n {
            // Ritz bounds from above, and close to the Rayleigh beam, not Euler–Bernoulli.
            assert!(
                err[k] > -1e-9 && err[k] <= tol[k],
                "r/L = {s}, {family:?}, mode {}: {:e}",
                k + 1,
                err[k]
            );
            assert!(err[k].abs() < 0.1 * shift[k].abs());
        }
    }
}
