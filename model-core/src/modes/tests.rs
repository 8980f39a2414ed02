//! Cross-module tests: tables against analytic values, the stable eigenfunction form
//! against the textbook one, and the exact tip-mass roots against Rayleigh–Ritz.

use super::tables::*;
use super::*;
use nalgebra::DMatrix;

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// Largest deviation from orthonormality relative to the diagonal scale
/// (the worst |T − diag(d)| / d entry).
fn diag_error(t: &DMatrix<f64>, d: &[f64]) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..d.len() {
        for j in 0..d.len() {
            let want = if i == j { d[i] } else { 0.0 };
            let scale = (d[i] * d[j]).sqrt();
            worst = worst.max((t[(i, j)] - want).abs() / scale);
        }
    }
    worst
}

#[test]
fn eigenfunctions_are_orthonormal_through_mode_20() {
    let l = 1.3;
    let modes = CantileverModes::new(20, l).unwrap();
    let t = ModalTables::for_basis(&modes, 2).unwrap();
    let mass = t.product(0, 0, 0).unwrap();
    let err0 = diag_error(&mass, &[l; 20]);
    assert!(err0 < 1e-13, "∫φiφj: {err0}");
    // ∫ φ_i'' φ_j'' = (β_i/L)⁴ ∫ φ_i φ_j = b_i⁴ / L³ δ_ij.
    let d2: Vec<f64> = modes
        .roots()
        .iter()
        .map(|b| b.powi(4) / l.powi(3))
        .collect();
    let err2 = diag_error(&t.product(2, 2, 0).unwrap(), &d2);
    assert!(err2 < 1e-13, "∫φi''φj'': {err2}");
    // Integration by parts as a second route to ∫ φ_i' φ_j':
    // ∫ φ_i'φ_j' = φ_i(L) φ_j'(L) − ∫ φ_i φ_j''  (φ_i(0) = 0).
    let p11 = t.product(1, 1, 0).unwrap();
    let p02 = t.product(0, 2, 0).unwrap();
    let (tip0, tip1) = (t.tip_values(0).unwrap(), t.tip_values(1).unwrap());
    let by_parts = tip0 * tip1.transpose() - p02;
    let err11 = max_abs(&(&p11 - &by_parts)) / max_abs(&p11);
    assert!(err11 < 1e-13, "∫φi'φj' by parts: {err11}");
    println!("eigenfunctions, 20 modes, {} nodes: ∫φφ {err0:.1e}, ∫φ''φ'' {err2:.1e}, by parts {err11:.1e}", t.quadrature().len());
}

/// How the point count of `Quadrature::for_basis` was chosen: the table error against the
/// analytic values as the rule shrinks. The chosen rule must sit past the knee.
#[test]
fn quadrature_choice_resolves_the_highest_modes() {
    let l = 1.0;
    let modes = CantileverModes::new(20, l).unwrap();
    let chosen = Quadrature::for_basis(&modes, 0).unwrap().len();
    let d2: Vec<f64> = modes.roots().iter().map(|b| b.powi(4)).collect();
    let reference =
        ModalTables::new(&modes, Quadrature::uniform(0.0, l, 2, 2 * chosen).unwrap()).unwrap();
    let nested_ref = reference.nested_product(1, 1, 0).unwrap();
    let nested_scale = nested_ref.iter().map(max_abs).fold(0.0, f64::max);
    println!("20 cantilever modes: for_basis picks {chosen} points");
    println!(
        "{:>6} {:>10} {:>10} {:>10}",
        "points", "∫φφ", "∫φ''φ''", "nested"
    );
    let mut errors = Vec::new();
    for n in [chosen / 3, chosen / 2, 2 * chosen / 3, chosen] {
        let t = ModalTables::new(&modes, Quadrature::uniform(0.0, l, 1, n).unwrap()).unwrap();
        let e0 = diag_error(&t.product(0, 0, 0).unwrap(), &[l; 20]);
        let e2 = diag_error(&t.product(2, 2, 0).unwrap(), &d2);
        let nested = t.nested_product(1, 1, 0).unwrap();
        let en = nested
            .iter()
            .zip(&nested_ref)
            .map(|(a, b)| max_abs(&(a - b)))
            .fold(0.0, f64::max)
            / nested_scale;
        println!("{n:>6} {e0:>10.1e} {e2:>10.1e} {en:>10.1e}");
        errors.push((e0, e2, en));
    }
    let (e0, e2, en) = errors[3];
    assert!(
        e0 < 1e-13 && e2 < 1e-13 && en < 1e-13,
        "chosen rule: {e0} {e2} {en}"
    );
    // A third of the points must visibly fail, or the test shows nothing.
    assert!(
        errors[0].0 > 1e-6,
        "too few points still exact: {}",
        errors[0].0
    );
}

/// The textbook form, for comparison only.
fn naive_phi(b: f64, l: f64, x: f64) -> f64 {
    let sigma = (b.cosh() + b.cos()) / (b.sinh() + b.sin());
    let u = b * x / l;
    u.cosh() - u.cos() - sigma * (u.sinh() - u.sin())
}

#[test]
fn stable_form_agrees_with_naive_form_where_it_works_and_survives_where_it_fails() {
    let l = 1.0;
    let modes = CantileverModes::new(20, l).unwrap();
    let xs: Vec<f64> = (0..=50).map(|k| l * k as f64 / 50.0).collect();
    let q = Quadrature::for_basis(&modes, 0).unwrap();
    println!(
        "{:>4} {:>14} {:>16} {:>16}",
        "mode", "max|naive−stable|", "naive ∫φ²/L − 1", "stable ∫φ²/L − 1"
    );
    for i in 0..20 {
        let b = modes.roots()[i];
        let diff = xs
            .iter()
            .map(|&x| (naive_phi(b, l, x) - modes.eval(i, 0, x).unwrap()).abs())
            .fold(0.0, f64::max);
        let naive_norm = q.integrate(|x| naive_phi(b, l, x).powi(2)).unwrap() / l - 1.0;
        let stable_norm = q
            .integrate(|x| modes.eval(i, 0, x).unwrap().powi(2))
            .unwrap()
            / l
            - 1.0;
        println!(
            "{:>4} {diff:>14.1e} {naive_norm:>16.1e} {stable_norm:>16.1e}",
            i + 1
        );
        assert!(
            stable_norm.abs() < 1e-13,
            "mode {}: stable norm {stable_norm}",
            i + 1
        );
        // The naive form's own round-off is ~ε cosh b; beyond that the forms must agree.
        assert!(
            diff < 8.0 * f64::EPSILON * b.cosh(),
            "mode {}: forms disagree by {diff}",
            i + 1
        );
        if i >= 11 {
            assert!(
                diff > 1e-2,
                "mode {}: naive form unexpectedly accurate ({diff})",
                i + 1
            );
        }
        // The stable form keeps |φ(L)| = 2 for every mode.
        assert!((modes.eval(i, 0, l).unwrap().abs() - 2.0).abs() < 1e-13);
    }
}

#[test]
fn polynomial_tables_match_closed_forms() {
    let l = 1.7;
    let n = 8;
    let poly = Polynomials::new(n, l).unwrap();
    let t = ModalTables::for_basis(&poly, 3).unwrap();
    let e = |i: usize| (i + 2) as f64;
    let falling = |ex: f64, d: usize| (0..d).map(|k| ex - k as f64).product::<f64>();
    for (a, b, p) in [
        (0, 0, 0u32),
        (1, 1, 0),
        (2, 2, 0),
        (0, 0, 3),
        (1, 1, 2),
        (0, 2, 1),
    ] {
        let got = t.product(a, b, p).unwrap();
        for i in 0..n {
            for j in 0..n {
                let ea = e(i) - a as f64;
                let eb = e(j) - b as f64;
                let exact = falling(e(i), a)
                    * falling(e(j), b)
                    * l.powi(p as i32 + 1 - a as i32 - b as i32)
                    / (ea + eb + p as f64 + 1.0);
                assert!(
                    (got[(i, j)] - exact).abs() < 2e-15 * exact.abs().max(1.0),
                    "a={a} b={b} p={p} ({i},{j})"
                );
            }
        }
    }
    // Moments ∫ x φ_i = L² / (e + 2) and tip values φ^(a)(L) = e!/(e−a)! / L^a.
    let m = t.moment(0, 1).unwrap();
    for i in 0..n {
        assert!((m[i] - l * l / (e(i) + 2.0)).abs() < 1e-15);
        let tip = t.tip_values(2).unwrap()[i];
        assert!((tip - falling(e(i), 2) / (l * l)).abs() < 1e-13);
        assert_eq!(t.root_values(1).unwrap()[i], 0.0);
    }
    // Nested: ∫ φ_i'φ_j' (∫_x^L φ_k dξ) dx = e_i e_j/(e_k + 1) [1/(e_i+e_j−1) − 1/(e_i+e_j+e_k)].
    let nested = t.nested_product(1, 1, 0).unwrap();
    let mut worst = 0.0f64;
    for (k, table) in nested.iter().enumerate() {
        for i in 0..n {
            for j in 0..n {
                let (ei, ej, ek) = (e(i), e(j), e(k));
                let exact = ei * ej / (ek + 1.0) * (1.0 / (ei + ej - 1.0) - 1.0 / (ei + ej + ek));
                worst = worst.max((table[(i, j)] - exact).abs() / exact);
            }
        }
    }
    assert!(worst < 1e-14, "nested polynomial tables: {worst}");
    // ∫ φ_i'φ_j' (∫_x^L ξ dξ) dx through the closure outboard = closed form with (L² − x²)/2.
    let w = t.quadrature().outboard(|xi| xi).unwrap();
    let via_outboard = t.weighted_product(1, 1, &w).unwrap();
    for i in 0..n {
        for j in 0..n {
            let (ei, ej) = (e(i), e(j));
            let exact = 0.5 * l * ei * ej * (1.0 / (ei + ej - 1.0) - 1.0 / (ei + ej + 1.0));
            assert!((via_outboard[(i, j)] - exact).abs() < 1e-14 * exact);
        }
    }
}

/// For eigenfunctions: ∫ φ_i'φ_j' (∫_x^L ξ dξ) equals ½(L² ∫φ_i'φ_j' − ∫x²φ_i'φ_j') when
/// the outboard integral comes from either path, and ∫_x^L φ_k matches its closed form
/// ∫_x^L φ_k = (φ_k'''(L) − φ_k'''(x)) / β_k⁴ = −φ_k'''(x) / β_k⁴ (from φ'''' = β⁴φ).
#[test]
fn eigenfunction_outboard_integrals_match_closed_forms() {
    let l = 0.9;
    let modes = CantileverModes::new(20, l).unwrap();
    // One panel (the default) and three uneven panels (the carried tail sums).
    let single = ModalTables::for_basis(&modes, 2).unwrap();
    let panels = ModalTables::new(
        &modes,
        Quadrature::composite(&[0.0, 0.2, 0.5, l], 70).unwrap(),
    )
    .unwrap();
    for t in [single, panels] {
        check_eigenfunction_outboard(&modes, &t);
    }
}

fn check_eigenfunction_outboard(modes: &CantileverModes, t: &ModalTables) {
    let l = t.length();
    let q = t.quadrature();
    let by_powers = (t.product(1, 1, 0).unwrap() * (l * l) - t.product(1, 1, 2).unwrap()) * 0.5;
    let scale = max_abs(&by_powers);
    for w in [
        q.outboard(|xi| xi).unwrap(),
        q.outboard_sampled(q.nodes()).unwrap(),
    ] {
        let got = t.weighted_product(1, 1, &w).unwrap();
        let err = max_abs(&(&got - &by_powers)) / scale;
        assert!(err < 1e-14, "(L²−x²)/2 weight: {err}");
    }
    let h = t.outboard_modes(0).unwrap();
    let d3 = t.samples(3).unwrap();
    let mut worst = 0.0f64;
    for k in 0..20 {
        let k4 = (modes.roots()[k] / l).powi(4);
        for m in 0..q.len() {
            // Relative to the outboard integral's scale L/β (it is ~1/β for high modes).
            let exact = -d3[(m, k)] / k4;
            worst = worst.max((h[(m, k)] - exact).abs() * modes.roots()[k] / l);
        }
    }
    assert!(worst < 1e-13, "∫_x^L φ_k: {worst}");
}

/// Rayleigh–Ritz for a clamped beam with tip mass m (and tip inertia J):
/// K c = ω² M c, M = ρ∫φφ + m φ(L)φ(L)ᵀ + J φ'(L)φ'(L)ᵀ, K = EI ∫φ''φ''. Returns βL values.
fn rayleigh_ritz(t: &ModalTables, n: usize, rho: f64, ei: f64, m: f64, j: f64) -> Vec<f64> {
    let l = t.length();
    let sub = |a: &DMatrix<f64>| a.view((0, 0), (n, n)).into_owned();
    let tip0 = t.tip_values(0).unwrap().rows(0, n).into_owned();
    let tip1 = t.tip_values(1).unwrap().rows(0, n).into_owned();
    let mass = sub(&t.product(0, 0, 0).unwrap()) * rho
        + &tip0 * tip0.transpose() * m
        + &tip1 * tip1.transpose() * j;
    let stiff = sub(&t.product(2, 2, 0).unwrap()) * ei;
    let chol = mass.cholesky().expect("mass matrix is SPD");
    let lower = chol.l();
    // A = L⁻¹ K L⁻ᵀ
    let y = lower.solve_lower_triangular(&stiff).unwrap();
    let a = lower.solve_lower_triangular(&y.transpose()).unwrap();
    let a = (&a + a.transpose()) * 0.5;
    let mut w2: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
    w2.sort_by(|x, y| x.partial_cmp(y).unwrap());
    w2.iter()
        .map(|w2| (w2 * rho * l.powi(4) / ei).powf(0.25))
        .collect()
}

fn ritz_study(m_ratio: f64, j_ratio: f64, exact: &[f64]) -> Vec<(usize, Vec<f64>, Vec<f64>)> {
    let (l, rho, ei) = (1.3, 2.7, 5.1);
    let m = m_ratio * rho * l;
    let j = j_ratio * rho * l.powi(3);
    let eig = ModalTables::for_basis(&CantileverModes::new(8, l).unwrap(), 0).unwrap();
    let poly = ModalTables::for_basis(&Polynomials::new(8, l).unwrap(), 0).unwrap();
    (1..=8)
        .map(|n| {
            let rel = |b: Vec<f64>| -> Vec<f64> {
                b.iter().zip(exact).map(|(b, e)| (b - e) / e).collect()
            };
            (
                n,
                rel(rayleigh_ritz(&eig, n, rho, ei, m, j)),
                rel(rayleigh_ritz(&poly, n, rho, ei, m, j)),
            )
        })
        .collect()
}

fn print_and_check_study(title: &str, exact: &[f64], study: &[(usize, Vec<f64>, Vec<f64>)]) {
    println!(
        "{title}: exact βL = {:.12}, {:.12}, {:.12}",
        exact[0], exact[1], exact[2]
    );
    println!("| n | eig: mode 1 | eig: mode 2 | eig: mode 3 | poly: mode 1 | poly: mode 2 | poly: mode 3 |");
    println!("|---|---|---|---|---|---|---|");
    for (n, e, p) in study {
        let cell =
            |v: &Vec<f64>, k: usize| v.get(k).map_or("—".to_string(), |x| format!("{x:.2e}"));
        println!(
            "| {n} | {} | {} | {} | {} | {} | {} |",
            cell(e, 0),
            cell(e, 1),
            cell(e, 2),
            cell(p, 0),
            cell(p, 1),
            cell(p, 2)
        );
    }
    // From above (Rayleigh–Ritz is an upper bound), and not increasing with n, up to the
    // round-off the polynomial basis's conditioning allows.
    for basis in 0..2 {
        for k in 0..3 {
            let errs: Vec<f64> = study
                .iter()
                .filter_map(|(_, e, p)| if basis == 0 { e } else { p }.get(k).copied())
                .collect();
            for (i, &err) in errs.iter().enumerate() {
                assert!(
                    err > -1e-9,
                    "{title}: basis {basis} mode {} below the exact root: {err}",
                    k + 1
                );
                if i > 0 {
                    assert!(
                        err <= errs[i - 1] + 1e-9,
                        "{title}: basis {basis} mode {} not decreasing",
                        k + 1
                    );
                }
            }
        }
    }
}

#[test]
fn tip_mass_roots_agree_with_rayleigh_ritz() {
    let mu = 1.0;
    let exact = tip_mass_roots(mu, 3).unwrap();
    let study = ritz_study(mu, 0.0, &exact);
    print_and_check_study("tip mass m/(ρL) = 1", &exact, &study);
    // Eigenfunctions miss the tip shear EI φ'''(L) = −ω² m φ(L) (each has φ'''(L) = 0), so
    // they converge algebraically; polynomials reach round-off by 6 terms.
    let (e4, e8) = (study[3].1[0], study[7].1[0]);
    assert!(
        e4 / e8 > 6.0,
        "eigenfunctions: error ratio 4→8 modes {}",
        e4 / e8
    );
    assert!(
        e8 < 2e-5 && study[7].2[0] < 1e-9,
        "8 functions: {e8} {}",
        study[7].2[0]
    );
}

#[test]
fn tip_mass_inertia_roots_agree_with_rayleigh_ritz() {
    let (mu, iota) = (1.0, 0.1);
    let exact = tip_mass_inertia_roots(mu, iota, 3).unwrap();
    let study = ritz_study(mu, iota, &exact);
    print_and_check_study("tip mass m/(ρL) = 1, inertia J/(ρL³) = 0.1", &exact, &study);
    // Now the eigenfunctions also miss the tip moment (φ''(L) = 0 but EI W''(L) = ω² J W'(L)),
    // which sits in the energy norm: slower still.
    let (e4, e8) = (study[3].1[0], study[7].1[0]);
    assert!(e4 / e8 > 2.0 && e8 < 1e-3, "eigenfunctions: {e4} → {e8}");
    assert!(study[7].2[0] < 1e-9, "polynomials: {}", study[7].2[0]);
}

#[test]
fn tables_reject_bad_input() {
    let modes = CantileverModes::new(3, 1.0).unwrap();
    let wrong = Quadrature::uniform(0.0, 2.0, 1, 10).unwrap();
    assert!(matches!(
        ModalTables::new(&modes, wrong),
        Err(ModesError::DomainMismatch { .. })
    ));
    let t = ModalTables::for_basis(&modes, 0).unwrap();
    assert!(matches!(
        t.product(5, 0, 0),
        Err(ModesError::DerivOrder { .. })
    ));
    assert!(matches!(
        t.weighted_product(0, 0, &[1.0]),
        Err(ModesError::LengthMismatch { .. })
    ));
    let mut w = vec![1.0; t.quadrature().len()];
    w[3] = f64::INFINITY;
    assert!(matches!(
        t.weighted_product(0, 0, &w),
        Err(ModesError::NonFiniteValue { .. })
    ));
    assert!(matches!(
        CantileverModes::new(3, -1.0),
        Err(ModesError::NonPositive { .. })
    ));
    assert!(matches!(
        modes.eval(3, 0, 0.5),
        Err(ModesError::ModeIndex { .. })
    ));
    // product_table is the one-call convenience form.
    let p = product_table(&modes, 0, 0, 0).unwrap();
    assert!((p[(1, 1)] - 1.0).abs() < 1e-14);
}
