//! Static tip deflection of the arm under its own weight and the payload's, hub held fixed,
//! against Euler–Bernoulli beam theory: a uniform load ρg and a tip load mC·g on a
//! clamped-free beam give
//!
//!   w(L) = −(ρ g L⁴ / (8 EI_y) + mC g L³ / (3 EI_y))
//!
//! (w is along r3 and gravity is −g r3, so the tip goes down). The deflected shape is a
//! quartic, x²(6L² − 4Lx + x²) and x²(3L − x), so with 3 or more polynomial modes
//! (x/L)², (x/L)³, (x/L)⁴ the Ritz solution is the exact shape. The tip value is exact
//! already from 2 modes: the tip's influence function G(ξ) = ξ²(3L − ξ)/(6EI) (deflection
//! under a unit tip load) is a cubic, in the span, and for any Ritz solution w_h,
//! w_h(L) = a(G, w_h) = f(G) = a(G, w) = w(L) (a the bending energy form, f the load).
//! So from 2 modes only rounding is left (asserted to 1e-12). The default eigenfunctions
//! are those of the beam with its payload: their tip shear is the dynamic −ω²mC φ(L), not
//! the static load's EI w'''(L) = mC g, so they are close but not exact (printed; 1.1e-6
//! at 4 modes, 1.4e-7 at 8; the bare cantilever's, zero tip shear, gave 3.3e-4, 4.0e-5).
//!
//! K q = f_gravity with K = −∂f/∂q and f_gravity = f(q = 0) (the gravity load), over the
//! free coordinates (theta and d prescribed), from `model_runtime::linearize`; then
//! w(L) = Σ φ_j(L) q_j with φ_j(L) from the same basis (`Basis::build_for` with the
//! model's `tip_payloads`). The model's `tip_value` must give the same number.

use model_runtime::linearize::{linearize, LinearizeOptions, OperatingPoint};
use model_runtime::model::{Basis, Model, ModelDescription, TipPayload};
use nalgebra::DVector;
use workspace_tests::models::*;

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

fn tip_payloads(modes: usize, p: &[f64]) -> Vec<TipPayload> {
    match modes {
        1 => Arm1::tip_payloads(p),
        2 => Arm2::tip_payloads(p),
        4 => Arm4::tip_payloads(p),
        6 => Arm6::tip_payloads(p),
        8 => Arm8::tip_payloads(p),
        _ => unreachable!("no model compiled with {modes} modes"),
    }
    .unwrap()
}

fn param(desc: &ModelDescription, p: &[f64], name: &str) -> f64 {
    p[desc.parameter_index(name).unwrap()]
}

fn exact_tip(desc: &ModelDescription, p: &[f64]) -> f64 {
    let g = |n| param(desc, p, n);
    let ei = g("E") * g("Iy");
    let l = g("L");
    -(g("rho") * g("g") * l.powi(4) / (8.0 * ei) + g("mC") * g("g") * l.powi(3) / (3.0 * ei))
}

struct Deflection {
    /// From K q = f(0) and φ_j(L).
    linear: f64,
    /// From the Newton equilibrium of the nonlinear model.
    newton: f64,
    /// `Model::tip_value` of the linear solution (0 while not emitted).
    tip_value: f64,
    /// Largest |v| modal coordinate (no load acts in v).
    v_max: f64,
    /// f·q = f·K⁻¹f, the work of the load (twice the strain energy).
    compliance: f64,
}

/// ∫p w + P w(L) of the exact solution, for p = ρg, P = mC g:
/// p²L⁵/(20EI) + pPL⁴/(4EI) + P²L³/(3EI). The Ritz value is a lower bound (the discrete
/// structure is stiffer), reached once the exact shape is in the span.
fn exact_compliance(desc: &ModelDescription, p: &[f64]) -> f64 {
    let g = |n| param(desc, p, n);
    let ei = g("E") * g("Iy");
    let l = g("L");
    let (pl, pt) = (g("rho") * g("g"), g("mC") * g("g"));
    pl * pl * l.powi(5) / (20.0 * ei)
        + pl * pt * l.powi(4) / (4.0 * ei)
        + pt * pt * l.powi(3) / (3.0 * ei)
}

fn deflection(modes: usize, basis: Basis) -> Deflection {
    let desc = Arm1::description();
    let p = desc.defaults();
    let model = build(modes, &p, basis);
    let desc = model.description();
    let n = model.dim();
    let op = OperatingPoint {
        t: 0.0,
        q: vec![0.0; n],
        u: vec![0.0; n],
        inputs: vec![0.0; 2],
        effects: desc.all_effects(),
    };
    let fixed_hub = LinearizeOptions {
        prescribed: vec![0, 1],
        solve_equilibrium: false,
        ..Default::default()
    };
    let lin = linearize(model.as_ref(), &op, &fixed_hub).unwrap();
    let f = DVector::from_column_slice(&lin.residual);
    let q_free = lin.stiffness.clone().lu().solve(&f).unwrap();
    let compliance = f.dot(&q_free);
    let mut q = vec![0.0; n];
    for (k, &i) in lin.free.iter().enumerate() {
        q[i] = q_free[k];
    }
    let w = desc.coordinate("w").unwrap();
    let v = desc.coordinate("v").unwrap();
    let l = param(desc, &p, "L");
    // w's basis as the model builds it: with its tip body (field 1 of `MODES`).
    let phi = basis
        .build_for(w.count, l, tip_payloads(modes, &p)[1])
        .unwrap();
    let tip = |q: &[f64]| -> f64 {
        (0..w.count)
            .map(|j| phi.eval(j, 0, l).unwrap() * q[w.offset + j])
            .sum()
    };
    let linear = tip(&q);
    let tip_value = model.tip_value(1, &q);
    let v_max = (0..v.count)
        .map(|j| q[v.offset + j].abs())
        .fold(0.0, f64::max);

    let newton_opts = LinearizeOptions {
        prescribed: vec![0, 1],
        ..Default::default()
    };
    let eq = linearize(model.as_ref(), &op, &newton_opts).unwrap();
    let newton = tip(&eq.q);
    // The residual left at the equilibrium is rounding against the gravity load.
    let load = f.amax();
    let left = eq.residual.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    assert!(left <= 1e-10 * load, "residual {left:e} vs load {load:e}");
    Deflection {
        linear,
        newton,
        tip_value,
        v_max,
        compliance,
    }
}

#[test]
fn gravity_tip_deflection() {
    let desc = Arm1::description();
    let exact = exact_tip(&desc, &desc.defaults());
    println!("exact w(L) = {exact:.12e} m");
    let exact_work = exact_compliance(&desc, &desc.defaults());
    println!(
        "| basis | modes | w(L) error (K q = f_g) | Newton equilibrium error | compliance error |"
    );
    println!("|---|---|---|---|---|");
    for basis in [Basis::Polynomials, Basis::Eigenfunctions] {
        let mut previous = f64::INFINITY;
        for modes in [1, 2, 4, 6, 8] {
            let d = deflection(modes, basis);
            let err = (d.linear - exact) / exact;
            let err_newton = (d.newton - exact) / exact;
            let err_work = (d.compliance - exact_work) / exact_work;
            println!("| {basis:?} | {modes} | {err:.2e} | {err_newton:.2e} | {err_work:.2e} |");
            assert!(err_work <= 1e-12, "the Ritz compliance is a lower bound");
            if basis == Basis::Polynomials && modes >= 3 {
                assert!(
                    err_work.abs() < 1e-12,
                    "exact shape in the span: {err_work:e}"
                );
            }
            assert!(d.v_max == 0.0, "no load acts in v, got {}", d.v_max);
            // The hub-fixed static problem is linear in w: Newton lands on the same point.
            assert!((d.newton - d.linear).abs() <= 1e-12 * exact.abs());
            if d.tip_value != 0.0 {
                assert!(
                    (d.tip_value - d.linear).abs() <= 1e-13 * exact.abs(),
                    "tip_value {} vs Σ φ_j(L) q_j {}",
                    d.tip_value,
                    d.linear
                );
            }
            match basis {
                // The tip's influence function is in the span from 2 modes on.
                Basis::Polynomials if modes >= 2 => {
                    assert!(err.abs() < 1e-12, "{modes}: {err:e}")
                }
                _ => {
                    // Not a theorem for the tip value alone (it is for the compliance), but
                    // measured: |w(L) error| falls as modes are added. The loaded modes
                    // overshoot (their tip shear is the dynamic −ω²mφ(L), not the static
                    // load's), so the sign is not asserted.
                    assert!(err.abs() <= previous + 1e-12, "{modes}: {err:e}");
                    previous = err.abs();
                }
            }
        }
    }
}
