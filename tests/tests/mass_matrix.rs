//! The generated mass matrix is symmetric and positive definite at any state, and constant
//! exactly when the build says so.

use model_runtime::model::{Basis, Model};
use nalgebra::DMatrix;
use workspace_tests::models::*;

fn check<M: Model>(m: &M) {
    let n = m.dim();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..50 {
        let q: Vec<f64> = (0..n).map(|_| 0.1 * rnd()).collect();
        let mut mm = vec![0.0; n * n];
        m.mass(&q, u64::MAX, &mut mm).expect("mass");
        let a = DMatrix::from_row_slice(n, n, &mm);
        let scale = a.amax();
        let asym = (&a - a.transpose()).amax() / scale;
        assert!(asym <= 1e-14, "mass matrix not symmetric: {asym:e}");
        assert!(
            a.clone().cholesky().is_some(),
            "mass matrix not positive definite at q = {q:?}"
        );
    }
}

#[test]
fn mass_matrix_symmetric_positive_definite() {
    let p = Arm1::description().defaults();
    check(&Arm1::new(&p, Basis::Eigenfunctions).expect("builds"));
    check(&Arm4::new(&p, Basis::Eigenfunctions).expect("builds"));
    check(&Arm6::new(&p, Basis::Polynomials).expect("builds"));
}

#[test]
fn mass_matrix_depends_on_the_deflection_as_derived() {
    // The hub inertia grows with the deflection (rho int v^2, mC v_L^2): M is not constant.
    const { assert!(!Arm4::MASS_IS_CONSTANT) };
    let p = Arm4::description().defaults();
    let m = Arm4::new(&p, Basis::Eigenfunctions).expect("builds");
    let n = m.dim();
    let (mut m0, mut m1) = (vec![0.0; n * n], vec![0.0; n * n]);
    m.mass(&vec![0.0; n], u64::MAX, &mut m0).expect("mass");
    let mut q = vec![0.0; n];
    q[2] = 0.01; // first v mode
    m.mass(&q, u64::MAX, &mut m1).expect("mass");
    assert!(
        m1[0] > m0[0],
        "deflecting the link raises the hub's inertia"
    );
    // Only the theta-theta entry changes with a v deflection.
    for k in 1..n * n {
        assert_eq!(m0[k], m1[k], "entry {k} changed");
    }
}

#[test]
fn named_parameters_default_to_the_spec_and_are_validated() {
    let p = Arm4Params::default();
    assert_eq!(p.to_vec(), Arm4::description().defaults());
    assert_eq!(p.E, 7.1e10);
    let bad = Arm4Params { L: -1.0, ..p };
    let Err(e) = Arm4::from_params(&bad, Basis::Eigenfunctions) else {
        panic!("negative length is rejected")
    };
    assert!(e.to_string().contains("`L`"), "{e}");
    let nan = Arm4Params { rho: f64::NAN, ..p };
    assert!(
        Arm4::from_params(&nan, Basis::Eigenfunctions).is_err(),
        "NaN is rejected"
    );
}
