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
//! The model, linearized with θ and d held, gravity, damping and the payload off: the
//! compiled `rayleigh_arm` on its default basis (the Rayleigh beam's modes for the r/L
//! its mass form gives, `rotary_gyrations`) and, for contrast, on the Euler–Bernoulli
//! modes; the interpreted spec (model-preview) at 6 modes on its default basis and on
//! polynomials.

use model_runtime::linearize::symmetric_frequencies;
use model_runtime::modal::compute_tables;
use model_runtime::model::{Basis, Model, ModelDescription};
use model_runtime::modes::AdmissibleFunctions;
use models::RayleighArm4;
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

/// The defaults with the payload off and a square section of radius of gyration r = s L.
fn section(desc: &ModelDescription, s: f64) -> Vec<f64> {
    let index = |name: &str| desc.parameter_index(name).expect(name);
    let mut p = desc.defaults();
    for name in ["mC", "I1C", "I2C", "I3C"] {
        p[index(name)] = 0.0;
    }
    let (a, l) = (p[index("A")], p[index("L")]);
    p[index("Iy")] = s * s * l * l * a;
    p[index("Iz")] = s * s * l * l * a;
    p
}

/// b = kL of the v block of `model` (parameters `p`) at rest, θ and d held.
fn v_roots(model: &dyn Model, p: &[f64]) -> Vec<f64> {
    let desc = model.description();
    let index = |name: &str| desc.parameter_index(name).expect(name);
    let lin = workspace_tests::linearize_at_rest(
        model,
        &["gravity", "base_damping", "internal_damping"],
        vec![0, 1],
    );
    let c = desc.coordinate("v").expect("v");
    let idx: Vec<usize> = (0..c.count)
        .map(|k| lin.reduced_index(c.offset + k).unwrap())
        .collect();
    let n = idx.len();
    let sub = |x: &DMatrix<f64>| DMatrix::from_fn(n, n, |i, j| x[(idx[i], idx[j])]);
    let omega = symmetric_frequencies(&sub(&lin.stiffness), &sub(&lin.mass)).unwrap();
    let (rho, l, ei) = (
        p[index("rho")],
        p[index("L")],
        p[index("E")] * p[index("Iz")],
    );
    omega
        .iter()
        .map(|w| (w * w * rho * l.powi(4) / ei).powf(0.25))
        .collect()
}

/// Relative errors of `got` against the Rayleigh cantilever for r/L = s, checked: Ritz
/// bounds from above, within `tol`, and far closer to the Rayleigh beam than to the
/// Euler–Bernoulli one (a tenth of the rotary inertia's shift).
fn check(what: &str, s: f64, got: &[f64], tol: &[f64]) -> Vec<f64> {
    let n = tol.len();
    let exact = exact_roots(s, n);
    let bare = exact_roots(0.0, n);
    let err: Vec<f64> = (0..n).map(|k| (got[k] - exact[k]) / exact[k]).collect();
    let shift: Vec<f64> = (0..n).map(|k| (exact[k] - bare[k]) / bare[k]).collect();
    let show = |v: &[f64]| v.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>();
    println!(
        "r/L = {s}, {what}: b = {:?}, rel. errors {:?}, rotary inertia moves b by {:?}",
        &got[..n],
        show(&err),
        show(&shift)
    );
    for k in 0..n {
        assert!(
            err[k] > -1e-9 && err[k] <= tol[k],
            "r/L = {s}, {what}, mode {}: {:e}",
            k + 1,
            err[k]
        );
        assert!(
            err[k].abs() < 0.1 * shift[k].abs(),
            "{what}, mode {}",
            k + 1
        );
    }
    err
}

/// The compiled model as a user builds it (`new` with the default basis): each bending
/// field gets the Rayleigh beam's modes for the r/L its mass form gives, so all four
/// frequencies at its 4 modes are the exact ones, for the paper's strip and a stubby
/// section. Measured: ≤ 1e-15 for both (asserted 1e-6). On the Euler–Bernoulli modes
/// (every one has w'''(L) = 0 where the Rayleigh beam's free end has EI w''' = −ρr²ω² w')
/// the stubby section misses b₂ by more than 1e-6.
#[test]
fn compiled_rayleigh_arm_has_the_rayleigh_cantilever_frequencies() {
    let desc = RayleighArm4::description();
    for s in [2.886e-3, 0.1] {
        let p = section(&desc, s);
        let model = RayleighArm4::new(&p, Basis::Eigenfunctions).expect("builds");
        // The exported r/L is √(I/A)/L, from the section moments ρIz/A and ρIy/A.
        let gyrations = model.field_gyrations();
        assert_eq!(gyrations.len(), 2);
        for g in &gyrations {
            assert!((g - s).abs() <= 1e-12 * s, "gyration {g} for r/L = {s}");
        }
        check(
            "compiled, default basis",
            s,
            &v_roots(&model, &p),
            &[1e-6; 4],
        );
    }
    let p = section(&desc, 0.1);
    let l = p[desc.parameter_index("L").expect("L")];
    let bases: Vec<Box<dyn AdmissibleFunctions + Send + Sync>> = RayleighArm4::MODES
        .iter()
        .map(|n| Basis::Eigenfunctions.build(*n, l).expect("basis"))
        .collect();
    let refs: Vec<&dyn AdmissibleFunctions> = bases
        .iter()
        .map(|b| b.as_ref() as &dyn AdmissibleFunctions)
        .collect();
    let tb = compute_tables(&RayleighArm4::table_specs(), &refs).expect("tables");
    let eb = RayleighArm4::with_tables(&p, tb).expect("builds");
    let err = check(
        "compiled, Euler-Bernoulli modes",
        0.1,
        &v_roots(&eb, &p),
        &[1e-6, 5e-3, 5e-2, 5e-2],
    );
    assert!(
        err[1] > 1e-6,
        "the Euler–Bernoulli modes miss b₂: {:e}",
        err[1]
    );
}

/// The interpreted spec at 6 modes per field (issue 10's figure): on its default basis
/// (the Rayleigh beam's modes, as the compiled model's) all six frequencies match for
/// both sections; polynomials, which have no free-end condition built in, converge
/// algebraically. Measured (relative error of b₁, b₂, b₃): default ≤ 1.4e-15 on all six
/// for both sections; polynomials, stubby, 2.9e-11, 5.1e-6, 1.6e-4.
#[test]
fn interpreted_rayleigh_arm_frequencies_match_the_exact_equation() {
    let desc = Arm6::description();
    for (s, basis, tol) in [
        (2.886e-3, Basis::Eigenfunctions, vec![1e-6; 6]),
        (0.1, Basis::Eigenfunctions, vec![1e-6; 6]),
        (0.1, Basis::Polynomials, vec![1e-9, 5e-5, 2e-3]),
    ] {
        let p = section(&desc, s);
        let model = InterpretedModel::new(
            &spec_source("rayleigh_arm.kane"),
            &[("v", 6), ("w", 6)],
            desc.clone(),
            &p,
            basis,
        );
        check(
            &format!("interpreted, {basis:?}"),
            s,
            &v_roots(&model, &p),
            &tol,
        );
    }
}

/// A run of the compiled model as `flexarm run` builds it (its validity monitor rebuilds
/// the fields' shapes from `field_gyrations`, and refuses a basis whose tip values differ
/// from the model's tables): the stubby section, no payload, started in the first
/// Rayleigh mode with θ and d held, rings in that mode alone, q_v1(t) = a cos ω₁t with ω₁
/// from the exact equation, the other modes at rest (the default modes are the Rayleigh
/// beam's, orthogonal in its mass and stiffness). Measured over three periods: the whole
/// history within 5.3e-11 a of the cosine, the other modes below 1.4e-16 a.
#[test]
fn a_compiled_run_rings_in_the_first_rayleigh_mode() {
    model_runtime::registry::install(models::MODELS);
    let desc = RayleighArm4::description();
    let s = 0.1;
    let p = section(&desc, s);
    let value = |name: &str| p[desc.parameter_index(name).expect(name)];
    let (rho, l, ei) = (value("rho"), value("L"), value("E") * value("Iz"));
    let b1 = exact_roots(s, 1)[0];
    let omega = b1 * b1 * (ei / rho).sqrt() / (l * l);
    let period = 2.0 * std::f64::consts::PI / omega;
    let a = 1e-4;
    let scene = format!(
        r#"
model = "rayleigh_arm"
modes = {{ v = 4, w = 4 }}
duration = {duration:e}
effects_off = ["gravity", "internal_damping", "base_damping"]
[parameters]
mC = 0.0
I1C = 0.0
I2C = 0.0
I3C = 0.0
Iy = {iy:e}
Iz = {iy:e}
[initial]
v = [{a:e}, 0, 0, 0]
[prescribed]
theta = "fixed"
d = "fixed"
[solver]
method = "dopri5"
rtol = 1e-11
atol = 1e-16
[output]
every = {every:e}
"#,
        duration = 3.0 * period,
        iy = value("Iz"),
        every = period / 50.0,
    );
    let mut sc = model_runtime::driver::parse(&scene, "rayleigh_ring.toml")
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let dir = std::env::temp_dir().join(format!("rayleigh-ring-{}", std::process::id()));
    sc.output.dir = dir.clone();
    sc.output.plots = false;
    let r = model_runtime::driver::run_scene(&sc, &model_runtime::driver::RunOptions::default())
        .expect("runs");
    assert_eq!(
        r.summary.status,
        model_runtime::driver::RunStatus::Completed
    );
    let csv = std::fs::read_to_string(r.dir.join("timeseries.csv")).expect("csv");
    let _ = std::fs::remove_dir_all(&dir);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (t, v1) = (col("t"), col("v1"));
    let others: Vec<usize> = ["v2", "v3", "v4", "w1", "w2", "w3", "w4"]
        .iter()
        .map(|n| col(n))
        .collect();
    let (mut worst, mut leak, mut rows) = (0.0_f64, 0.0_f64, 0);
    for line in lines {
        let row: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().expect("number"))
            .collect();
        worst = worst.max((row[v1] - a * (omega * row[t]).cos()).abs());
        leak = leak.max(others.iter().map(|&k| row[k].abs()).fold(0.0, f64::max));
        rows += 1;
    }
    println!(
        "r/L = {s}, ω₁ = {omega} rad/s, {rows} samples over 3 periods: |q_v1 − a cos ω₁t| ≤ {:.1e} a, other modes ≤ {:.1e} a",
        worst / a,
        leak / a
    );
    assert!(rows >= 150, "{rows} samples");
    assert!(
        worst <= 1e-8 * a,
        "q_v1 off the cosine by {:e} a",
        worst / a
    );
    assert!(leak <= 1e-12 * a, "other modes excited to {:e} a", leak / a);
}
