//! The arm with torsion (specs/flexible_arm_torsion.kane: the Rayleigh arm plus a twist
//! field φ) against the shaft's exact frequencies, the arm without torsion, and its own
//! energy balance in a run.
//!
//! Truth, written here: a uniform shaft fixed at 0, with stiffness GJ and inertia ρI_p per
//! length (I_p = Iy + Iz: the section's polar moment, ρ/A its density per area), free at L
//! has ω_k = (2k−1)π/(2L)·√(GJ/(ρI_p)); with a tip inertia I at L its end condition
//! GJφ'(L) = ω²Iφ(L) gives βL·tan(βL) = ρI_pL/I, ω = β√(GJ/(ρI_p)), solved below as
//! b = (k−1)π + atan(c/b) by bisection (the library solves cos b = μ b sin b instead).
//! The model: the compiled `flexible_arm_torsion` linearized with θ and d held, gravity
//! and damping off; the φ block of its mass and stiffness matrices.

use model_runtime::driver::{self, RunOptions, RunStatus};
use model_runtime::linearize::{symmetric_frequencies, Linearization};
use model_runtime::modal::compute_tables;
use model_runtime::model::{Basis, Model};
use model_runtime::modes::AdmissibleFunctions;
use models::{FlexibleArmTorsion4 as Torsion4, RayleighArm4};
use nalgebra::DMatrix;
use std::f64::consts::PI;

const OFF: [&str; 2] = ["gravity", "base_damping"];

fn params(edit: &[(&str, f64)]) -> Vec<f64> {
    let desc = Torsion4::description();
    let mut p = desc.defaults();
    for (name, value) in edit {
        p[desc.parameter_index(name).expect(name)] = *value;
    }
    p
}

fn value(p: &[f64], name: &str) -> f64 {
    p[Torsion4::description().parameter_index(name).expect(name)]
}

/// The linearization at rest with θ and d held (state indices 0, 1).
fn at_rest(model: &dyn Model) -> Linearization {
    workspace_tests::linearize_at_rest(model, &OFF, vec![0, 1])
}

/// Reduced indices of a field's modal coordinates.
fn indices(model: &dyn Model, lin: &Linearization, field: &str) -> Vec<usize> {
    let c = model.description().coordinate(field).expect(field).clone();
    (0..c.count)
        .map(|k| lin.reduced_index(c.offset + k).expect("free"))
        .collect()
}

fn block(x: &DMatrix<f64>, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), cols.len(), |i, j| x[(rows[i], cols[j])])
}

/// The frequencies of one field's block (rad/s), after checking that the block does not
/// couple to the other free coordinates at rest (so its eigenvalues are the model's).
fn field_frequencies(model: &dyn Model, lin: &Linearization, field: &str) -> Vec<f64> {
    let own = indices(model, lin, field);
    let rest: Vec<usize> = (0..lin.free.len()).filter(|i| !own.contains(i)).collect();
    for (name, x) in [("stiffness", &lin.stiffness), ("mass", &lin.mass)] {
        let off = block(x, &own, &rest);
        let scale = block(x, &own, &own).abs().max();
        assert!(
            off.abs().max() <= 1e-14 * scale,
            "{field}: {name} couples to the other coordinates at rest: {:e}",
            off.abs().max()
        );
    }
    symmetric_frequencies(
        &block(&lin.stiffness, &own, &own),
        &block(&lin.mass, &own, &own),
    )
    .expect("frequencies")
}

/// √(GJ/(ρI_p)) / L: ω = b · this.
fn shaft_rate(p: &[f64]) -> f64 {
    let polar = value(p, "rho") * (value(p, "Iy") + value(p, "Iz")) / value(p, "A");
    (value(p, "G") * value(p, "J") / polar).sqrt() / value(p, "L")
}

/// Roots of b tan b = c, c = ρI_pL/I, each by bisection on b − (k−1)π − atan(c/b), which
/// increases from −π/2 to above 0 on ((k−1)π, (k−1)π + π/2].
fn tip_inertia_roots(c: f64, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|k| {
            let base = (k - 1) as f64 * PI;
            let g = |b: f64| b - base - (c / b).atan();
            let (mut lo, mut hi) = (base + 1e-300, base + PI / 2.0);
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if g(m) < 0.0 {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

/// The model with the twist on the shaft modes of no tip body: admissible for the
/// loaded shaft, but not its modes (the contrast to the default, which carries I1C).
fn on_unloaded_shaft_modes(p: &[f64]) -> Torsion4 {
    let l = value(p, "L");
    let none = model_runtime::model::TipPayload::NONE;
    let bases: Vec<Box<dyn AdmissibleFunctions + Send + Sync>> = Torsion4::MODES
        .iter()
        .zip(Torsion4::FIELD_KINDS)
        .map(|(n, kind)| {
            Basis::Eigenfunctions
                .build_field(*kind, *n, l, none)
                .expect("basis")
        })
        .collect();
    let refs: Vec<&dyn AdmissibleFunctions> = bases
        .iter()
        .map(|b| b.as_ref() as &dyn AdmissibleFunctions)
        .collect();
    let tb = compute_tables(&Torsion4::table_specs(), &refs).expect("tables");
    Torsion4::with_tables(p, tb).expect("builds")
}

fn relative(got: &[f64], want: &[f64]) -> Vec<f64> {
    got.iter().zip(want).map(|(g, w)| (g - w) / w).collect()
}

fn show(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format!("{x:.1e}")).collect()
}

/// Measured: at 4 modes all four within 6.4e-16 of the shaft formula (asserted 1e-9).
#[test]
fn the_free_twist_has_the_clamped_free_shaft_frequencies() {
    let p = params(&[("I1C", 0.0)]);
    let model = Torsion4::new(&p, Basis::Eigenfunctions).expect("builds");
    let lin = at_rest(&model);
    let got = field_frequencies(&model, &lin, "phi");
    let exact: Vec<f64> = (1..=4)
        .map(|k| (2 * k - 1) as f64 * PI / 2.0 * shaft_rate(&p))
        .collect();
    let err = relative(&got, &exact);
    println!(
        "phi, fixed-free, 4 modes: ω = {got:?}, rel. errors {:?}",
        show(&err)
    );
    for (k, e) in err.iter().enumerate() {
        assert!(e.abs() <= 1e-9, "mode {}: {e:e}", k + 1);
    }
}

/// Measured: worst of the four 1.1e-15 on the default (tip-loaded) shaft modes, for the spec's I1C
/// (ρI_pL/I = 0.45) and a tenth of it (4.5); the unloaded shaft modes miss by 3e-3 to 6e-2.
#[test]
fn the_twist_with_the_payload_inertia_has_the_tip_inertia_frequencies() {
    for i1c in [1.0e-5, 1.0e-6] {
        let p = params(&[("I1C", i1c)]);
        let polar = value(&p, "rho") * (value(&p, "Iy") + value(&p, "Iz")) / value(&p, "A");
        let c = polar * value(&p, "L") / i1c;
        let exact: Vec<f64> = tip_inertia_roots(c, 4)
            .iter()
            .map(|b| b * shaft_rate(&p))
            .collect();
        // The default build: the twist's basis carries its tip inertia (`tip_payloads`).
        let model = Torsion4::new(&p, Basis::Eigenfunctions).expect("builds");
        let lin = at_rest(&model);
        let got = field_frequencies(&model, &lin, "phi");
        let err = relative(&got, &exact);
        let bare = on_unloaded_shaft_modes(&p);
        let bare_err = relative(&field_frequencies(&bare, &at_rest(&bare), "phi"), &exact);
        println!(
            "phi with I1C = {i1c} (ρI_pL/I = {c:.3}): rel. errors {:?}; on the unloaded shaft modes {:?}",
            show(&err),
            show(&bare_err)
        );
        for (k, e) in err.iter().enumerate() {
            assert!(e.abs() <= 1e-6, "I1C {i1c} mode {}: {e:e}", k + 1);
        }
    }
}

/// A symmetric section (Iy = Iz): v and w vibrate as in the arm without torsion (the
/// Rayleigh arm, the same spec less φ), to round-off. Measured 4.5e-16.
#[test]
fn bending_of_a_symmetric_section_is_the_arm_without_torsion() {
    let p = params(&[]);
    assert_eq!(value(&p, "Iy"), value(&p, "Iz"));
    let torsion = Torsion4::new(&p, Basis::Eigenfunctions).expect("builds");
    let lin = at_rest(&torsion);
    // The Rayleigh arm's own defaults, with every parameter the two share taken from the
    // torsion arm (its internal damping is off in both linearizations).
    let rdesc = RayleighArm4::description();
    let tdesc = Torsion4::description();
    let rp: Vec<f64> = rdesc
        .parameters
        .iter()
        .map(|q| tdesc.parameter_index(q.name).map_or(q.default, |k| p[k]))
        .collect();
    let rayleigh = RayleighArm4::new(&rp, Basis::Eigenfunctions).expect("builds");
    let rlin = workspace_tests::linearize_at_rest(
        &rayleigh,
        &["gravity", "base_damping", "internal_damping"],
        vec![0, 1],
    );
    for field in ["v", "w"] {
        let got = field_frequencies(&torsion, &lin, field);
        let want = field_frequencies(&rayleigh, &rlin, field);
        let err = relative(&got, &want);
        println!(
            "{field}: ω = {got:?}, against the arm without torsion {:?}",
            show(&err)
        );
        for e in err {
            assert!(e.abs() <= 1e-12, "{field}: {e:e}");
        }
    }
}

/// Runs scenes/torsion.toml (θ and d held, gravity off) with `iz` for Iz and the initial
/// w modal amplitudes `w0`: the φ_tip and v_tip histories and the energy balance error.
fn run(iz: f64, w0: &str) -> (Vec<f64>, Vec<f64>, f64) {
    model_runtime::registry::install(models::MODELS);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/torsion.toml");
    let text = std::fs::read_to_string(&path).expect("scene");
    assert_eq!(text.matches("Iz = 8.33e-10").count(), 1);
    assert_eq!(text.matches("w = [0.01, 0, 0, 0]").count(), 1);
    let edited = text
        .replace("Iz = 8.33e-10", &format!("Iz = {iz:e}"))
        .replace("w = [0.01, 0, 0, 0]", &format!("w = {w0}"));
    let mut s = driver::parse(&edited, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let dir = std::env::temp_dir().join(format!(
        "torsion-run-{}-{iz:e}-{}",
        std::process::id(),
        w0.len()
    ));
    s.output.dir = dir.clone();
    s.output.plots = false;
    let r = driver::run_scene(&s, &RunOptions::default()).expect("runs");
    assert_eq!(r.summary.status, RunStatus::Completed);
    let csv = workspace_tests::histories::Csv::read(&r.dir.join("timeseries.csv"));
    let _ = std::fs::remove_dir_all(&dir);
    (
        csv.column("phi_tip"),
        csv.column("v_tip"),
        r.summary.energy_balance_error,
    )
}

fn peak(x: &[f64]) -> f64 {
    x.iter().map(|v| v.abs()).fold(0.0, f64::max)
}

/// The coupling in a run, on the whole histories. Bent in one plane only, the twist stays
/// exactly zero whatever the section (no term drives φ from v alone). Bent in both, the
/// twist responds: the section frame's twist rate is φ' + v''w', so the start carries
/// torsional strain; and doubling Iz adds the section's own drive E(Iz − Iy)v''w'', which
/// changes the twist history by a fraction of its size. The energy balance closes in
/// every run (measured 7e-12 to 5e-11 at rtol 1e-9: with the hub held, the ordering's remainder is of
/// order 3, products of the twist with the payload inertia).
#[test]
fn an_unsymmetric_section_couples_bending_into_twist_in_a_run() {
    let square = 8.33e-10;
    let (phi_v, _, e0) = run(2.0 * square, "[0, 0, 0, 0]");
    assert_eq!(peak(&phi_v), 0.0, "v alone twists the section");
    let (phi_sym, v_sym, e1) = run(square, "[0.01, 0, 0, 0]");
    let (phi_uns, _, e2) = run(2.0 * square, "[0.01, 0, 0, 0]");
    let change: Vec<f64> = phi_sym.iter().zip(&phi_uns).map(|(a, b)| a - b).collect();
    println!(
        "max |phi_tip|: square {:.3e} rad, Iz = 2 Iy {:.3e} rad, their difference {:.3e} rad (max |v_tip| {:.3e} m); energy balance errors {e0:.1e}, {e1:.1e}, {e2:.1e}",
        peak(&phi_sym),
        peak(&phi_uns),
        peak(&change),
        peak(&v_sym)
    );
    assert!(
        peak(&phi_sym) > 1e-3 * peak(&v_sym),
        "bending does not reach the twist"
    );
    assert!(
        peak(&change) > 0.1 * peak(&phi_sym),
        "Iz - Iy does not drive the twist"
    );
    for e in [e0, e1, e2] {
        assert!(e < 1e-8, "energy balance {e:e}");
    }
}
