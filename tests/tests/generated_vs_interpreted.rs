//! The generated code against the engine's own interpreted evaluation of the same reduced
//! model (same modal tables, same parameters), at 100 random states per variant; and the
//! generated analytic Jacobians against central differences of the generated forces.

use ::models::FlexibleArmTorsion4;
use model_gen::codegen::interpret::{interpret_forces, interpret_mass};
use model_gen::codegen::layout::{layout, Variant};
use model_runtime::model::{Agent, Basis, Model};
use workspace_tests::models::*;
use workspace_tests::*;

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = a
        .iter()
        .chain(b)
        .fold(0.0_f64, |m, x| m.max(x.abs()))
        .max(1e-300);
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn check<M: Model>(make: impl Fn(&[f64]) -> M, modes: usize, tables: impl Fn(&M) -> Vec<Vec<f64>>) {
    check_spec(
        "flexible_arm.kane",
        &[("v", modes), ("w", modes)],
        make,
        tables,
    );
}

/// `check` for any spec and variant (`field_modes`: the mode count per field).
fn check_spec<M: Model>(
    spec: &str,
    field_modes: &[(&str, usize)],
    make: impl Fn(&[f64]) -> M,
    tables: impl Fn(&M) -> Vec<Vec<f64>>,
) {
    let modes = field_modes.iter().map(|f| f.1).sum::<usize>();
    let dv = derive_spec(spec);
    let mm = model_gen::codegen::discretize::discretize(&dv).expect("discretizes");
    let mut variant = Variant::default();
    for (field, n) in field_modes {
        variant.modes.insert((*field).into(), *n);
    }
    let lay = layout(&dv.model, &mm, &variant).expect("lays out");
    let mut rng = Rng(0x9e3779b97f4a7c15 ^ modes as u64);
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for case in 0..100 {
        // Parameters: defaults scaled by random factors in [0.5, 1.5].
        let desc = make(&defaults_of(spec)).description().clone();
        let mut p = desc.defaults();
        for (k, x) in p.iter_mut().enumerate() {
            let s = 1.0 + 0.5 * rng.uniform();
            if desc.alpha_parameter == Some(k) {
                *x = (0.5 + 0.25 * rng.uniform()).clamp(0.1, 1.0);
            } else {
                *x *= s;
            }
        }
        let m = make(&p);
        let tb = tables(&m);
        let n = m.dim();
        let q: Vec<f64> = (0..n).map(|_| 0.05 * rng.uniform()).collect();
        let u: Vec<f64> = (0..n).map(|_| 2.0 * rng.uniform()).collect();
        // D^alpha of the coordinates, then of the products of coordinates (torsion arm).
        let nfrac = model_runtime::products::frac_len(&m);
        assert_eq!(nfrac, lay.frac_len(), "the products the model publishes");
        assert_eq!(m.frac_products(), lay.products);
        let frac: Vec<f64> = (0..nfrac).map(|_| rng.uniform()).collect();
        let inputs: Vec<f64> = desc.inputs.iter().map(|_| rng.uniform()).collect();
        let on = if case % 2 == 0 {
            desc.all_effects()
        } else {
            rng.0 & desc.all_effects()
        };
        let mut mg = vec![0.0; n * n];
        m.mass(&q, on, &mut mg).expect("mass");
        let mi = interpret_mass(&lay, &p, &tb, &dv.model, &q, on);
        let mut fg = vec![0.0; n];
        m.forces(
            &model_runtime::model::Point {
                t: 0.3,
                q: &q,
                u: &u,
                inputs: &inputs,
                frac: &frac,
                effects: on,
            },
            &mut fg,
        )
        .expect("forces");
        let fi = interpret_forces(
            &lay,
            &p,
            &tb,
            &dv.model,
            &model_gen::codegen::interpret::State {
                q: &q,
                u: &u,
                inputs: &inputs,
                frac: &frac,
                on,
            },
        );
        // The published block structure: no entry of M between two blocks.
        let blocks = m.mass_blocks();
        assert_eq!(blocks.len(), n, "a label per coordinate");
        for i in 0..n {
            for j in 0..n {
                if blocks[i] != blocks[j] {
                    assert_eq!(mi[i * n + j], 0.0, "M({i}, {j}) couples two blocks");
                }
            }
        }
        let (em, ef) = (rel_err(&mg, &mi), rel_err(&fg, &fi));
        worst = (worst.0.max(em), worst.1.max(ef), worst.2);
        let ea = agents_against_interpreted_difference(
            &m, &lay, &p, &tb, &dv.model, &q, &u, &inputs, &frac, on, &fi,
        );
        worst.2 = worst.2.max(ea);
        assert!(em <= 1e-12, "N={modes} case {case}: mass differs by {em:e}");
        assert!(
            ef <= 1e-12,
            "N={modes} case {case}: forces differ by {ef:e}"
        );
    }
    println!(
        "N = {modes}: worst relative difference, mass {:.1e}, forces {:.1e}, agents' forces {:.1e}",
        worst.0, worst.1, worst.2
    );
}

/// The generated `agent_forces` of every effect bit and every input against the
/// interpreter's f − f(without the agent) (`full`: the interpreted forces at `on`), as
/// the largest difference over the largest entry of `full`; asserts it is at most 1e-12.
#[allow(clippy::too_many_arguments)]
fn agents_against_interpreted_difference<M: Model>(
    m: &M,
    lay: &model_gen::codegen::layout::Layout,
    p: &[f64],
    tb: &[Vec<f64>],
    model: &model_gen::mechanics::model::Model,
    q: &[f64],
    u: &[f64],
    inputs: &[f64],
    frac: &[f64],
    on: u64,
    full: &[f64],
) -> f64 {
    let desc = m.description();
    let scale = full.iter().fold(1e-300_f64, |a, x| a.max(x.abs()));
    let interpreted = |inputs: &[f64], on: u64| {
        interpret_forces(
            lay,
            p,
            tb,
            model,
            &model_gen::codegen::interpret::State {
                q,
                u,
                inputs,
                frac,
                on,
            },
        )
    };
    let agents = (0..desc.effects.len() as u32)
        .map(Agent::Effect)
        .chain((0..desc.inputs.len()).map(Agent::Input));
    let mut worst = 0.0_f64;
    for agent in agents {
        let without = match agent {
            Agent::Effect(b) => interpreted(inputs, on & !(1u64 << b)),
            Agent::Input(k) => {
                let mut i = inputs.to_vec();
                i[k] = 0.0;
                interpreted(&i, on)
            }
        };
        let mut g = vec![f64::NAN; m.dim()];
        m.agent_forces(
            &model_runtime::model::Point {
                t: 0.3,
                q,
                u,
                inputs,
                frac,
                effects: on,
            },
            agent,
            full,
            &mut g,
        )
        .expect("agent forces");
        let e = g
            .iter()
            .zip(full.iter().zip(&without))
            .fold(0.0_f64, |a, (x, (f, w))| a.max((x - (f - w)).abs()))
            / scale;
        assert!(e <= 1e-12, "{agent:?} at effects {on:#x}: differs by {e:e}");
        worst = worst.max(e);
    }
    worst
}

fn defaults_of(spec: &str) -> Vec<f64> {
    match spec {
        "flexible_arm_torsion.kane" => FlexibleArmTorsion4::description().defaults(),
        _ => Arm1::description().defaults(),
    }
}

#[test]
fn generated_equals_interpreted_n1() {
    check(
        |p| Arm1::new(p, Basis::Eigenfunctions).expect("builds"),
        1,
        |m| m.tables().to_vec(),
    );
}

#[test]
fn generated_equals_interpreted_n2() {
    check(
        |p| Arm2::new(p, Basis::Polynomials).expect("builds"),
        2,
        |m| m.tables().to_vec(),
    );
}

#[test]
fn generated_equals_interpreted_n4() {
    check(
        |p| Arm4::new(p, Basis::Eigenfunctions).expect("builds"),
        4,
        |m| m.tables().to_vec(),
    );
}

/// The torsion arm's forces and Jacobians are long enough that the emitter splits them
/// into parts (emit.rs, `split_body`): the parts together must still be the model.
#[test]
fn generated_torsion_arm_in_parts_equals_interpreted() {
    check_spec(
        "flexible_arm_torsion.kane",
        &[("v", 4), ("w", 4), ("phi", 4)],
        |p| FlexibleArmTorsion4::new(p, Basis::Eigenfunctions).expect("builds"),
        |m| m.tables().to_vec(),
    );
}

#[test]
fn analytic_jacobians_match_central_differences() {
    let m = Arm4::new(&Arm4::description().defaults(), Basis::Eigenfunctions).expect("builds");
    // The arm's forces are at most quadratic in each state variable, so central
    // differences are exact but for round-off; a large step keeps that small.
    jacobians_match_differences(&m, 1e-2, 1e-9);
}

/// The torsion arm's Jacobians, emitted in parts. Some of its terms are cubic in one
/// amplitude, so the differences carry an error of order h squared.
#[test]
fn analytic_jacobians_in_parts_match_central_differences() {
    let d = FlexibleArmTorsion4::description();
    let m = FlexibleArmTorsion4::new(&d.defaults(), Basis::Eigenfunctions).expect("builds");
    jacobians_match_differences(&m, 1e-4, 1e-7);
}

fn jacobians_match_differences(m: &dyn Model, h: f64, tol: f64) {
    let d = m.description().clone();
    let n = m.dim();
    let mut rng = Rng(7);
    let q: Vec<f64> = (0..n).map(|_| 0.05 * rng.uniform()).collect();
    let u: Vec<f64> = (0..n).map(|_| 2.0 * rng.uniform()).collect();
    let nfrac = model_runtime::products::frac_len(m);
    let frac: Vec<f64> = (0..nfrac).map(|_| rng.uniform()).collect();
    let inputs: Vec<f64> = d.inputs.iter().map(|_| rng.uniform()).collect();
    let on = d.all_effects();
    let (mut jq, mut ju, mut jf) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * nfrac]);
    m.force_jacobians(
        &model_runtime::model::Point {
            t: 0.0,
            q: &q,
            u: &u,
            inputs: &inputs,
            frac: &frac,
            effects: on,
        },
        model_runtime::model::Jacobians {
            dfdq: &mut jq,
            dfdu: &mut ju,
            dfdfrac: &mut jf,
        },
    )
    .expect("has Jacobians")
    .expect("evaluates");
    let f_at = |q: &[f64], u: &[f64], fr: &[f64]| {
        let mut f = vec![0.0; n];
        m.forces(
            &model_runtime::model::Point {
                t: 0.0,
                q,
                u,
                inputs: &inputs,
                frac: fr,
                effects: on,
            },
            &mut f,
        )
        .expect("forces");
        f
    };
    let mut worst: f64 = 0.0;
    // df/dfrac has a column per entry of frac (the products' after the coordinates').
    for (which, jac, cols) in [(0, &jq, n), (1, &ju, n), (2, &jf, nfrac)] {
        for j in 0..cols {
            let (mut a, mut b) = (
                vec![q.clone(), u.clone(), frac.clone()],
                vec![q.clone(), u.clone(), frac.clone()],
            );
            a[which][j] += h;
            b[which][j] -= h;
            let fp = f_at(&a[0], &a[1], &a[2]);
            let fm = f_at(&b[0], &b[1], &b[2]);
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let scale = jac.iter().fold(0.0_f64, |m, x| m.max(x.abs())).max(1e-12);
                let e = (fd - jac[i * cols + j]).abs() / scale;
                worst = worst.max(e);
                assert!(
                    e < tol,
                    "Jacobian {which} entry ({i},{j}): analytic {} vs differences {fd}",
                    jac[i * cols + j]
                );
            }
        }
    }
    println!("worst Jacobian difference (relative to the largest entry): {worst:.1e}");
}
