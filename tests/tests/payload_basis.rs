//! The clamped-free eigenfunctions with a tip mass and rotary inertia
//! (`CantileverModes::with_payload`) against the exact frequency equation, over the payload
//! grid μ = m/(ρL) ∈ [0, 10], ι = J/(ρL³) ∈ [0, 0.1].
//!
//! Truth: the roots b = βL of the 2×2 boundary-condition determinant of
//! W = C₁(cosh βx − cos βx) + C₂(sinh βx − sin βx), written out here from EI W''(L) = ω²J W'(L)
//! and EI W'''(L) = −ω² m W(L) (not the expanded closed form the runtime solves), its
//! cancelling e^{2b} part removed by hand, scanned in steps of 1e-3 and refined by the
//! Illinois regula falsi (the runtime scans by 0.01 and bisects).
//!
//! Ritz with the basis: ρ∫φᵢφⱼ + mφᵢ(L)φⱼ(L) + Jφᵢ'(L)φⱼ'(L) and EI∫φᵢ''φⱼ'' by Gauss–Legendre
//! quadrature, then the symmetric generalized eigenproblem. Because the basis holds the
//! beam's own modes, the first three frequencies must match to rounding at 8 modes, and
//! all 14 at 14 modes (the evaluation is stable: every term is O(1)). The bare cantilever
//! basis is printed alongside: its first three are off by up to percents at heavy payloads.

use model_runtime::modes::{gauss_legendre, AdmissibleFunctions, CantileverModes};
use nalgebra::DMatrix;

const MU: [f64; 7] = [0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0];
const IOTA: [f64; 5] = [0.0, 1e-3, 0.01, 0.03, 0.1];

/// det of the boundary rows divided by h = e^b/2, normalized by the size of its terms.
/// Rows (EI W''(L) = ω²J W'(L) and EI W'''(L) = −ω²m W(L), ω² = β⁴EI/ρ, J = ιρL³, m = μρL):
///
///   A C₁ + B C₂ = 0,  A = (ch + c) − ιb³(sh + s),  B = (sh + s) − ιb³(ch − c),
///   C C₁ + D C₂ = 0,  C = (sh − s) + μb(ch − c),   D = (ch + c) + μb(sh − s).
///
/// With ch = h + p, sh = h − p (p = e^{−b}/2) every entry is h·(its O(1) factor) + x₀, and
/// the h² terms of AD − BC cancel identically, so
/// (AD − BC)/h = (1 − ιb³)(d₀ − c₀) + (1 + μb)(a₀ − b₀) + (a₀d₀ − b₀c₀)/h, all O(1): the
/// determinant keeps its digits at any b (scaled naively it is e^{−b} times rounding).
fn determinant(mu: f64, iota: f64, b: f64) -> f64 {
    let p = 0.5 * (-b).exp();
    let (s, c) = b.sin_cos();
    let b3 = b * b * b;
    let a0 = p + c + iota * b3 * (p - s);
    let b0 = -p + s - iota * b3 * (p - c);
    let c0 = -p - s + mu * b * (p - c);
    let d0 = p + c - mu * b * (p + s);
    let det =
        (1.0 - iota * b3) * (d0 - c0) + (1.0 + mu * b) * (a0 - b0) + 4.0 * p * (a0 * d0 - b0 * c0);
    det / ((1.0 + iota * b3) * (1.0 + mu * b))
}

fn exact_roots(mu: f64, iota: f64, n: usize) -> Vec<f64> {
    let f = |b: f64| determinant(mu, iota, b);
    let mut roots = Vec::new();
    let (mut a, mut fa) = (0.05, f(0.05));
    while roots.len() < n {
        let b = a + 1e-3;
        let fb = f(b);
        if fa.signum() != fb.signum() {
            // Illinois regula falsi.
            let (mut lo, mut hi, mut flo, mut fhi) = (a, b, fa, fb);
            let mut side = 0;
            for _ in 0..200 {
                let x = (lo * fhi - hi * flo) / (fhi - flo);
                let fx = f(x);
                if fx == 0.0 || hi - lo < 4.0 * f64::EPSILON * x {
                    lo = x;
                    hi = x;
                    break;
                }
                if fx.signum() == flo.signum() {
                    lo = x;
                    flo = fx;
                    if side == -1 {
                        fhi *= 0.5;
                    }
                    side = -1;
                } else {
                    hi = x;
                    fhi = fx;
                    if side == 1 {
                        flo *= 0.5;
                    }
                    side = 1;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        (a, fa) = (b, fb);
        assert!(a < 100.0, "no root found below b = 100");
    }
    roots
}

/// Ritz roots b = (ω²ρL⁴/EI)^{1/4} (ρ = EI = 1) of a basis, ascending.
fn ritz_roots(basis: &dyn AdmissibleFunctions, mu: f64, iota: f64) -> Vec<f64> {
    let (n, l) = (basis.count(), basis.length());
    let (nodes, weights) = {
        let g = gauss_legendre(40).unwrap();
        (g.nodes().to_vec(), g.weights().to_vec())
    };
    // Composite rule, 8 panels of 40 points: exact for these functions to rounding.
    let panels = 8;
    let mut m = DMatrix::<f64>::zeros(n, n);
    let mut k = DMatrix::<f64>::zeros(n, n);
    for p in 0..panels {
        let (a, b) = (
            p as f64 * l / panels as f64,
            (p + 1) as f64 * l / panels as f64,
        );
        for (t, w) in nodes.iter().zip(&weights) {
            let x = 0.5 * (a + b) + 0.5 * (b - a) * t;
            let w = 0.5 * (b - a) * w;
            let f0: Vec<f64> = (0..n).map(|i| basis.eval(i, 0, x).unwrap()).collect();
            let f2: Vec<f64> = (0..n).map(|i| basis.eval(i, 2, x).unwrap()).collect();
            for i in 0..n {
                for j in 0..n {
                    m[(i, j)] += w * f0[i] * f0[j];
                    k[(i, j)] += w * f2[i] * f2[j];
                }
            }
        }
    }
    let t0: Vec<f64> = (0..n).map(|i| basis.eval(i, 0, l).unwrap()).collect();
    let t1: Vec<f64> = (0..n).map(|i| basis.eval(i, 1, l).unwrap()).collect();
    for i in 0..n {
        for j in 0..n {
            m[(i, j)] += mu * l * t0[i] * t0[j] + iota * l.powi(3) * t1[i] * t1[j];
        }
    }
    let chol = m.cholesky().expect("M positive definite");
    let linv = chol.l().try_inverse().expect("invertible");
    let a = &linv * k * linv.transpose();
    let a = 0.5 * (&a + a.transpose());
    let mut lambda: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
    lambda.sort_by(f64::total_cmp);
    lambda
        .iter()
        .map(|v| (v * l.powi(4)).sqrt().sqrt())
        .collect()
}

#[test]
fn the_exact_roots_are_right() {
    // Bare cantilever (Blevins 8-1) and the tip-mass root of μ = 1 (1.2479, Blevins 8-1).
    let bare = exact_roots(0.0, 0.0, 3);
    for (got, want) in bare.iter().zip([
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
    ]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    assert!((exact_roots(1.0, 0.0, 1)[0] - 1.247_917_6).abs() < 1e-6);
}

#[test]
fn payload_eigenfunctions_give_the_exact_frequencies() {
    let l = 1.0;
    println!("| μ | ι | worst rel. err ω₁..₃, payload basis (8) | bare cantilever basis (8) |");
    println!("|---|---|---|---|");
    let mut worst_all: f64 = 0.0;
    for mu in MU {
        for iota in IOTA {
            let exact = exact_roots(mu, iota, 3);
            let err = |r: &[f64]| {
                (0..3)
                    .map(|k| (r[k] * r[k] - exact[k] * exact[k]).abs() / (exact[k] * exact[k]))
                    .fold(0.0, f64::max)
            };
            let loaded = CantileverModes::with_payload(8, l, mu, iota).unwrap();
            let bare = CantileverModes::new(8, l).unwrap();
            let (e, eb) = (
                err(&ritz_roots(&loaded, mu, iota)),
                err(&ritz_roots(&bare, mu, iota)),
            );
            println!("| {mu} | {iota} | {e:.1e} | {eb:.1e} |");
            assert!(e <= 1e-6, "μ = {mu}, ι = {iota}: {e:e}");
            worst_all = worst_all.max(e);
        }
    }
    println!("worst over the grid: {worst_all:.1e}");
}

#[test]
fn payload_eigenfunctions_are_stable_to_14_modes() {
    for (mu, iota) in [(0.0, 0.0), (1.0, 0.01), (10.0, 0.1)] {
        let exact = exact_roots(mu, iota, 14);
        let basis = CantileverModes::with_payload(14, 1.0, mu, iota).unwrap();
        let r = ritz_roots(&basis, mu, iota);
        let worst = (0..14)
            .map(|k| (r[k] - exact[k]).abs() / exact[k])
            .fold(0.0, f64::max);
        println!("μ = {mu}, ι = {iota}: 14 modes, worst rel. err in b {worst:.1e}");
        assert!(worst <= 1e-9, "{worst:e}");
    }
}

/// The compiled arm (8 modes per field) on the payload basis the engine chooses for it:
/// the generated `tip_payloads` reads the tip body off the spec's mass form (mC, and I3C
/// for v, I2C for w), `Basis::build_for` makes the loaded beam's modes, and the model is
/// built on their tables, so its first three frequencies are the loaded beam's over the
/// whole grid. (Opt-in: `Model::new` still builds the bare cantilever, see
/// docs/admissible-functions.md.) Linearized by the runtime with θ and d prescribed,
/// gravity and damping off; truth is `exact_roots`.
#[test]
fn the_compiled_arm_on_its_payload_basis_matches_the_payload_grid() {
    use model_runtime::linearize::symmetric_frequencies;
    use model_runtime::model::Basis;
    use workspace_tests::models::Arm8;

    let desc = Arm8::description();
    let index = |name: &str| desc.parameter_index(name).expect(name);
    let mut worst: f64 = 0.0;
    for mu in MU {
        for iota in IOTA {
            let mut p = desc.defaults();
            let (rho, l) = (p[index("rho")], p[index("L")]);
            p[index("mC")] = mu * rho * l;
            p[index("I2C")] = iota * rho * l.powi(3);
            p[index("I3C")] = iota * rho * l.powi(3);
            let bases: Vec<_> = Arm8::tip_payloads(&p)
                .expect("valid parameters")
                .into_iter()
                .map(|t| Basis::Eigenfunctions.build_for(8, l, t).expect("basis"))
                .collect();
            let refs: Vec<&dyn AdmissibleFunctions> = bases
                .iter()
                .map(|b| b.as_ref() as &dyn AdmissibleFunctions)
                .collect();
            let tables =
                model_runtime::modal::compute_tables(&Arm8::table_specs(), &refs).expect("tables");
            let model = Arm8::with_tables(&p, tables).expect("builds");
            let lin = workspace_tests::linearize_at_rest(
                &model,
                &["gravity", "base_damping", "internal_damping"],
                vec![0, 1],
            );
            let exact = exact_roots(mu, iota, 3);
            for (field, second_moment) in [("v", "Iz"), ("w", "Iy")] {
                let o = desc.coordinate(field).expect(field).offset;
                let idx: Vec<usize> = (0..8).map(|k| lin.reduced_index(o + k).unwrap()).collect();
                let sub = |x: &DMatrix<f64>| {
                    DMatrix::from_fn(idx.len(), idx.len(), |i, j| x[(idx[i], idx[j])])
                };
                let omega = symmetric_frequencies(&sub(&lin.stiffness), &sub(&lin.mass)).unwrap();
                let ei = p[index("E")] * p[index(second_moment)];
                for k in 0..3 {
                    // ω from b = βL: ω = b² √(EI/(ρL⁴)).
                    let want = exact[k] * exact[k] * (ei / (rho * l.powi(4))).sqrt();
                    let err = (omega[k] - want).abs() / want;
                    assert!(
                        err <= 1e-6,
                        "μ = {mu}, ι = {iota}, {field}, mode {}: ω = {} vs {want} ({err:e})",
                        k + 1,
                        omega[k]
                    );
                    worst = worst.max(err);
                }
            }
        }
    }
    println!(
        "compiled arm, default basis, 8 modes: worst rel. error of ω₁..₃ over the grid {worst:.1e}"
    );
}
