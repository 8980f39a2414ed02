//! The elastic terms are projected in weak form; the strong form's boundary terms cancel
//! the boundary conditions' — symbolically, and numerically the two forms agree.

use model_gen::codegen::discretize::{discretize_with, ModalModel, Row, TableFactor};
use model_gen::codegen::interpret::{interpret_forces, interpret_mass};
use model_gen::codegen::layout::{layout, Variant};
use model_runtime::model::Basis;
use workspace_tests::interpreted::modal_tables;
use workspace_tests::*;

/// Terms of a field's modal equations that hold the equation's own mode at the tip and a
/// modulus or the axial force: the strong form's boundary terms.
fn tip_terms(dv: &model_gen::Derivation, mm: &ModalModel) -> Vec<String> {
    let e = dv.model.sym("E").expect("E");
    let stiff = dv.model.sym("stiffening").expect("stiffening effect");
    let mut out = Vec::new();
    for eq in &mm.equations {
        if !matches!(eq.row, Row::Field(_)) {
            continue;
        }
        for (t, c) in &eq.terms {
            let own_tip = t
                .table
                .iter()
                .any(|f| matches!(f, TableFactor::Tip { slot: 0, .. }));
            let elastic = c.any_atom(&mut |a| *a == model_gen::algebra::expr::Atom::Const(e))
                || t.effects.contains(&stiff);
            if own_tip && elastic {
                out.push(model_gen::codegen::discretize::term_text(&dv.model, t, c));
            }
        }
    }
    out
}

#[test]
fn strong_form_boundary_terms_cancel() {
    let dv = derive_spec("flexible_arm.kane");
    let strong = discretize_with(&dv, false).expect("strong form");
    let weak = discretize_with(&dv, true).expect("weak form");
    let st = tip_terms(&dv, &strong);
    assert!(
        st.len() >= 4,
        "the strong form has the elastic and axial tip terms: {st:#?}"
    );
    let wt = tip_terms(&dv, &weak);
    assert!(
        wt.is_empty(),
        "after integration by parts no elastic tip term is left: {wt:#?}"
    );

    // Numerically the two forms are the same equations.
    let mut variant = Variant::default();
    variant.modes.insert("v".into(), 4);
    variant.modes.insert("w".into(), 4);
    let d = workspace_tests::models::Arm4::description();
    let p = d.defaults();
    let length = p[d.length_parameter.expect("L")];

    let eval = |mm: &ModalModel| {
        let lay = layout(&dv.model, mm, &variant).expect("layout");
        let tb = modal_tables(&lay, &p, length, Basis::Polynomials);
        let n = lay.dim;
        let q: Vec<f64> = (0..n).map(|i| 0.01 * ((i * 7 % 5) as f64 - 2.0)).collect();
        let u: Vec<f64> = (0..n).map(|i| 0.3 * ((i * 3 % 4) as f64 - 1.5)).collect();
        let m = interpret_mass(&lay, &p, &tb, &dv.model, &q, d.all_effects());
        let f = interpret_forces(
            &lay,
            &p,
            &tb,
            &dv.model,
            &q,
            &u,
            &[0.2, 0.1],
            &u,
            d.all_effects(),
        );
        (m, f)
    };
    let (ms, fs) = eval(&strong);
    let (mw, fw) = eval(&weak);
    let scale = fw.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let df = fs
        .iter()
        .zip(&fw)
        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()))
        / scale;
    let dm = ms
        .iter()
        .zip(&mw)
        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
    println!("strong vs weak form: forces differ by {df:.1e} (relative), mass by {dm:.1e}");
    assert!(df < 1e-9, "strong and weak forms disagree: {df:e}");
    assert!(dm < 1e-12);
}
