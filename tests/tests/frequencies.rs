//! Natural frequencies of the generated arm, hub held fixed, against the exact frequency
//! equations of a uniform clamped Euler–Bernoulli beam (`model_runtime::modes::frequency`):
//! no payload (1 + cos b cosh b = 0), a tip mass, and a tip mass with rotary inertia.
//! The arm's v (about Iz, payload inertia I3C) and w (about Iy, I2C) blocks are checked
//! separately, after checking that the linearization does not couple them.
//!
//! The linearization is `model_runtime::linearize` with theta and d prescribed (held at
//! zero), gravity and damping off. Errors are in b = βL = (ω²ρL⁴/EI)^(1/4).
//!
//! Rayleigh–Ritz gives upper bounds, so every error printed is ≥ 0 up to rounding.
//! The default eigenfunctions are those of the beam with the spec's tip body (mC, and I3C
//! for v, I2C for w, passed by the generated `Model::new`), so they give every case to
//! rounding; polynomials (x/L)^(k+1) converge spectrally. Run with `-- --nocapture` for the convergence table (copied into
//! docs/modal-convergence.md).

use model_runtime::linearize::{
    linearize, symmetric_frequencies, JacobianMethod, LinearizeOptions, OperatingPoint,
};
use model_runtime::model::{Basis, Model, ModelDescription};
use model_runtime::modes::{cantilever_roots, tip_mass_inertia_roots, tip_mass_roots};
use nalgebra::DMatrix;
use workspace_tests::models::*;

const MODE_COUNTS: [usize; 5] = [1, 2, 4, 6, 8];

fn build(modes: usize, p: &[f64], basis: Basis) -> Box<dyn Model> {
    match modes {
        1 => Box::new(Arm1::new(p, basis).unwrap()),
        2 => Box::new(Arm2::new(p, basis).unwrap()),
        4 => Box::new(Arm4::new(p, basis).unwrap()),
        6 => Box::new(Arm6::new(p, basis).unwrap()),
        8 => Box::new(Arm8::new(p, basis).unwrap()),
        _ => unreachable!("no model compiled with {modes} modes"),
    }
}

fn param(desc: &ModelDescription, p: &[f64], name: &str) -> f64 {
    p[desc.parameter_index(name).unwrap()]
}

fn set(desc: &ModelDescription, p: &mut [f64], name: &str, value: f64) {
    p[desc.parameter_index(name).unwrap()] = value;
}

/// Every effect except those of `off` (the generated type's named bits).
fn effects_without(desc: &ModelDescription, off: u64) -> u64 {
    desc.all_effects() & !off
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Case {
    /// mC = 0, no payload inertia.
    Bare,
    /// Default mC, payload inertias 0.
    TipMass,
    /// Default mC and I2C, I3C (I1C only enters through the hub angle).
    TipMassInertia,
}

impl Case {
    fn parameters(self, desc: &ModelDescription) -> Vec<f64> {
        let mut p = desc.defaults();
        if self != Case::TipMassInertia {
            for n in ["I1C", "I2C", "I3C"] {
                set(desc, &mut p, n, 0.0);
            }
        }
        if self == Case::Bare {
            set(desc, &mut p, "mC", 0.0);
        }
        p
    }

    /// Exact b = βL for field `v` (false: w), first `n`.
    fn exact(self, desc: &ModelDescription, p: &[f64], v: bool, n: usize) -> Vec<f64> {
        let (rho, l) = (param(desc, p, "rho"), param(desc, p, "L"));
        let mu = param(desc, p, "mC") / (rho * l);
        match self {
            Case::Bare => cantilever_roots(n).unwrap(),
            Case::TipMass => tip_mass_roots(mu, n).unwrap(),
            Case::TipMassInertia => {
                let j = param(desc, p, if v { "I3C" } else { "I2C" });
                tip_mass_inertia_roots(mu, j / (rho * l.powi(3)), n).unwrap()
            }
        }
    }
}

/// b = βL of the v and w blocks, hub fixed.
struct Roots {
    v: Vec<f64>,
    w: Vec<f64>,
}

fn roots(modes: usize, case: Case, basis: Basis, method: JacobianMethod) -> (Roots, DMatrix<f64>) {
    let desc = Arm1::description();
    let p = case.parameters(&desc);
    let model = build(modes, &p, basis);
    let desc = model.description();
    let n = model.dim();
    let op = OperatingPoint {
        t: 0.0,
        q: vec![0.0; n],
        u: vec![0.0; n],
        inputs: vec![0.0; 2],
        effects: effects_without(
            desc,
            Arm1::EFFECT_GRAVITY | Arm1::EFFECT_BASE_DAMPING | Arm1::EFFECT_INTERNAL_DAMPING,
        ),
    };
    let opts = LinearizeOptions {
        prescribed: vec![0, 1],
        jacobians: method,
        ..Default::default()
    };
    let lin = linearize(model.as_ref(), &op, &opts).unwrap();
    let vo = desc.coordinate("v").unwrap().offset;
    let wo = desc.coordinate("w").unwrap().offset;
    let vi: Vec<usize> = (0..modes)
        .map(|k| lin.reduced_index(vo + k).unwrap())
        .collect();
    let wi: Vec<usize> = (0..modes)
        .map(|k| lin.reduced_index(wo + k).unwrap())
        .collect();
    let sub = |x: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| x[(r[i], c[j])])
    };
    // No coupling between the two bending directions about the undeflected state.
    for x in [&lin.stiffness, &lin.mass] {
        assert!(sub(x, &vi, &wi).amax() <= 1e-12 * x.amax(), "v-w coupling");
    }
    assert_eq!(lin.damping.amax(), 0.0, "damping is off");
    let (ei_v, ei_w) = (
        param(desc, &p, "E") * param(desc, &p, "Iz"),
        param(desc, &p, "E") * param(desc, &p, "Iy"),
    );
    let (rho, l) = (param(desc, &p, "rho"), param(desc, &p, "L"));
    let to_b = |w: f64, ei: f64| (w * w * rho * l.powi(4) / ei).powf(0.25);
    let fv =
        symmetric_frequencies(&sub(&lin.stiffness, &vi, &vi), &sub(&lin.mass, &vi, &vi)).unwrap();
    let fw =
        symmetric_frequencies(&sub(&lin.stiffness, &wi, &wi), &sub(&lin.mass, &wi, &wi)).unwrap();
    // The whole free system gives the union of both blocks, from A's eigenvalues too.
    let mut both: Vec<f64> = fv.iter().chain(&fw).copied().collect();
    both.sort_by(f64::total_cmp);
    let from_a = lin.frequencies().unwrap();
    for (a, b) in from_a.iter().zip(&both) {
        assert!(
            (a - b).abs() <= 1e-9 * b,
            "state-space {a} vs symmetric {b}"
        );
    }
    (
        Roots {
            v: fv.iter().map(|&w| to_b(w, ei_v)).collect(),
            w: fw.iter().map(|&w| to_b(w, ei_w)).collect(),
        },
        lin.stiffness,
    )
}

fn rel_errors(got: &[f64], exact: &[f64]) -> Vec<f64> {
    got.iter().zip(exact).map(|(g, e)| (g - e) / e).collect()
}

#[test]
fn bare_cantilever_roots_with_eigenfunctions() {
    let desc = Arm4::description();
    let p = Case::Bare.parameters(&desc);
    let exact = Case::Bare.exact(&desc, &p, true, 3);
    let (r, _) = roots(4, Case::Bare, Basis::Eigenfunctions, JacobianMethod::Auto);
    for (name, got) in [("v", &r.v), ("w", &r.w)] {
        let err = rel_errors(&got[..3], &exact);
        let shown: Vec<String> = err.iter().map(|e| format!("{e:.2e}")).collect();
        println!(
            "bare, eigenfunctions, 4 modes, {name}: b = {:?}, rel. errors {shown:?}",
            &got[..3]
        );
        assert!(err.iter().all(|e| e.abs() < 1e-9), "{name}: {err:?}");
    }
}

#[test]
fn tip_mass_first_root() {
    let desc = Arm4::description();
    let p = Case::TipMass.parameters(&desc);
    let exact = Case::TipMass.exact(&desc, &p, true, 1)[0];
    for basis in [Basis::Polynomials, Basis::Eigenfunctions] {
        let (r, _) = roots(4, Case::TipMass, basis, JacobianMethod::Auto);
        for (name, got) in [("v", r.v[0]), ("w", r.w[0])] {
            let err = (got - exact) / exact;
            println!("tip mass, {basis:?}, 4 modes, {name}: b1 = {got:.12} exact {exact:.12} rel. error {err:.2e}");
            assert!(err > -1e-12, "Rayleigh–Ritz bounds from above");
            match basis {
                Basis::Polynomials => assert!(err < 1e-6, "{name}: {err:e}"),
                // The loaded beam's own modes (the bare cantilever's gave 5.7e-5).
                Basis::Eigenfunctions => assert!(err < 1e-12, "{name}: {err:e}"),
            }
        }
    }
}

/// Tip mass and rotary inertia, polynomials. Tolerance from the Ritz convergence: the error
/// at n modes is bounded by the gap to the 8-mode value plus its own error; measured at
/// 4 modes ~1e-7 (mode 1); 1e-6 at 4 modes and 1e-10 at 8 modes leave an order of margin.
#[test]
fn tip_mass_and_rotary_inertia_with_polynomials() {
    let desc = Arm4::description();
    let p = Case::TipMassInertia.parameters(&desc);
    for (modes, tol) in [(4, 1e-6), (8, 1e-10)] {
        let (r, _) = roots(
            modes,
            Case::TipMassInertia,
            Basis::Polynomials,
            JacobianMethod::Auto,
        );
        for (name, got, v) in [("v", &r.v, true), ("w", &r.w, false)] {
            let exact = Case::TipMassInertia.exact(&desc, &p, v, 1)[0];
            let err = (got[0] - exact) / exact;
            println!("tip mass + inertia, polynomials, {modes} modes, {name}: b1 = {:.12} exact {exact:.12} rel. error {err:.2e}", got[0]);
            assert!(err > -1e-12 && err < tol, "{name}: {err:e}");
        }
    }
}

/// Analytic Jacobians, once the emitter provides them, must agree with differences.
#[test]
fn analytic_jacobians_agree_with_differences() {
    let (_, k_auto) = roots(
        4,
        Case::TipMassInertia,
        Basis::Polynomials,
        JacobianMethod::Auto,
    );
    let (_, k_fd) = roots(
        4,
        Case::TipMassInertia,
        Basis::Polynomials,
        JacobianMethod::FiniteDifference,
    );
    let diff = (&k_auto - &k_fd).amax() / k_fd.amax();
    println!("analytic vs finite-difference stiffness: max rel. difference {diff:.2e}");
    assert!(diff < 1e-8);
}

/// The table in docs/modal-convergence.md: relative error of b1..b3 (w block; the v block
/// is identical since Iy = Iz and I2C = I3C by default).
#[test]
fn convergence_table() {
    let desc = Arm1::description();
    println!("| case | basis | modes | b1 error | b2 error | b3 error |");
    println!("|---|---|---|---|---|---|");
    for case in [Case::Bare, Case::TipMass, Case::TipMassInertia] {
        let p = case.parameters(&desc);
        let exact = case.exact(&desc, &p, false, 3);
        let exact_v = case.exact(&desc, &p, true, 3);
        for basis in [Basis::Eigenfunctions, Basis::Polynomials] {
            let mut previous = f64::INFINITY;
            for modes in MODE_COUNTS {
                let (r, _) = roots(modes, case, basis, JacobianMethod::Auto);
                let err = rel_errors(&r.w, &exact);
                let err_v = rel_errors(&r.v, &exact_v);
                for (a, b) in err.iter().zip(&err_v) {
                    assert!(
                        (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                        "v and w differ: {a} {b}"
                    );
                }
                let cells: Vec<String> = (0..3)
                    .map(|k| err.get(k).map_or("—".into(), |e| format!("{e:.2e}")))
                    .collect();
                println!(
                    "| {case:?} | {basis:?} | {modes} | {} | {} | {} |",
                    cells[0], cells[1], cells[2]
                );
                // Upper bounds that improve as modes are added (down to rounding: at 6 and 8
                // polynomial modes the floor of the Hilbert-like mass matrix, measured from
                // −5e-12 to 2.6e-11 as the generated code's summation order changes).
                assert!(err[0] > -1e-11, "{case:?} {basis:?} {modes}: {}", err[0]);
                assert!(
                    err[0] <= previous + 5e-11,
                    "{case:?} {basis:?} {modes}: not converging"
                );
                previous = err[0];
            }
        }
    }
}

/// The generated type's named effect bits are the bits the runtime gives the effects: an
/// effect's position in the description, in every variant of the spec.
#[test]
fn the_named_effect_bits_follow_the_description() {
    let desc = Arm1::description();
    let bit = |name: &str| 1u64 << desc.effects.iter().position(|e| e.name == name).unwrap();
    assert_eq!(Arm1::EFFECT_GRAVITY, bit("gravity"));
    assert_eq!(Arm1::EFFECT_CENTRIFUGAL, bit("centrifugal"));
    assert_eq!(Arm1::EFFECT_STIFFENING, bit("stiffening"));
    assert_eq!(Arm1::EFFECT_BASE_DAMPING, bit("base_damping"));
    assert_eq!(Arm1::EFFECT_INTERNAL_DAMPING, bit("internal_damping"));
    assert_eq!(Arm8::EFFECT_INTERNAL_DAMPING, Arm1::EFFECT_INTERNAL_DAMPING);
}
