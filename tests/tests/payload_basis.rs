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

/// The compiled arm (8 modes per field) with its *default* basis, run the way a user
/// runs `flexarm modes SCENE`: a scene (θ and d held, gravity and damping off) parsed and
/// linearized by the driver, `natural_frequencies` of the whole free system. The generated
/// `Model::new` reads each field's tip body off the spec's mass form (mC, and I3C for v,
/// I2C for w), so the first three frequencies of each field are the loaded beam's over the
/// whole grid. v and w get different rotary inertias and Iy = 2 Iz, so the test sees that
/// each field carries its own payload; their spectra are told apart by sorting the union
/// of both fields' exact first 8 (all 8 are the loaded beam's own modes). Truth is
/// `exact_roots`.
#[test]
fn the_compiled_arm_default_basis_matches_the_payload_grid() {
    use model_runtime::driver;
    use model_runtime::model::Basis;

    model_runtime::registry::install(models::MODELS);
    let desc = workspace_tests::models::Arm8::description();
    let value = |name: &str| desc.defaults()[desc.parameter_index(name).expect(name)];
    let (rho, l, e, iz) = (value("rho"), value("L"), value("E"), value("Iz"));
    let iy = 2.0 * iz;
    let mut worst: f64 = 0.0;
    for mu in MU {
        for (k, iota_v) in IOTA.into_iter().enumerate() {
            let iota_w = IOTA[(k + 2) % IOTA.len()];
            let text = format!(
                "model = \"flexible_arm\"\nmodes = {{ v = 8, w = 8 }}\nduration = 1.0\n\
                 effects_off = [\"gravity\", \"base_damping\", \"internal_damping\"]\n\
                 [parameters]\nmC = {}\nI3C = {}\nI2C = {}\nIy = {iy}\n\
                 [prescribed]\ntheta = \"fixed\"\nd = \"fixed\"\n",
                mu * rho * l,
                iota_v * rho * l.powi(3),
                iota_w * rho * l.powi(3),
            );
            let scene = driver::parse(&text, "payload_grid.toml")
                .unwrap_or_else(|e| panic!("{}", e.render()));
            let (plan, lin) =
                driver::linearize_scene(&scene, Basis::default()).expect("linearizes");
            assert_eq!(plan.n_free(), 16, "v and w free, θ and d held");
            let omega = driver::natural_frequencies(&lin)
                .expect("frequencies")
                .frequencies_rad_s;
            // ω from b = βL: ω = b² √(EI/(ρL⁴)); (ω, field, mode) ascending.
            let mut exact: Vec<(f64, &str, usize)> = Vec::new();
            for (field, iota, ei) in [("v", iota_v, e * iz), ("w", iota_w, e * iy)] {
                for (m, b) in exact_roots(mu, iota, 8).into_iter().enumerate() {
                    exact.push((b * b * (ei / (rho * l.powi(4))).sqrt(), field, m));
                }
            }
            exact.sort_by(|a, b| a.0.total_cmp(&b.0));
            assert_eq!(omega.len(), exact.len());
            for (got, (want, field, m)) in omega.iter().zip(&exact) {
                let err = (got - want).abs() / want;
                if *m < 3 {
                    assert!(
                        err <= 1e-6,
                        "μ = {mu}, ι = {iota_v} (v), {iota_w} (w), {field} mode {}: ω = {got} vs {want} ({err:e})",
                        m + 1
                    );
                    worst = worst.max(err);
                }
            }
        }
    }
    println!(
        "compiled arm through the scene path, default basis, 8 modes: worst rel. error of ω₁..₃ of v and w over the grid {worst:.1e}"
    );
}

fn heavy_scene() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/hard/payload_heavy.toml")
}

/// scenes/hard/payload_heavy.toml (μ = 10, gravity applied at t = 0) with the default
/// basis. The last attempt at this default reported it blown up (|w|/L = 1.007 at
/// 0.218 s): the validity monitor read the payload basis's coordinates through the bare
/// cantilever's shapes. Now the monitor rebuilds the model's own basis; its maximum at
/// the tip must equal the generated code's tip value (tip tables), and the run must
/// look like linear theory: gravity applied suddenly to a beam at rest gives a first
/// peak of twice the static sag, w_s = mC g L³/(3EI) + ρ g L⁴/(8EI), half a first
/// period π/ω₁ after the start (ω₁ of the loaded beam, `exact_roots`). Tolerance 5 %:
/// the torque pulse, the damping and the ordering's terms (|w|/L reaches 0.3 here).
#[test]
fn the_heavy_payload_runs_and_the_monitor_reads_the_models_own_shapes() {
    use model_runtime::driver::{self, RunOptions, RunStatus};
    use model_runtime::model::Basis;

    model_runtime::registry::install(models::MODELS);
    let path = heavy_scene();
    let mut scene = driver::load(&path).unwrap_or_else(|e| panic!("{}", e.render()));
    let tmp = tempfile::tempdir().unwrap();
    scene.output.dir = tmp.path().join("payload_heavy");
    scene.output.plots = false;
    let options = RunOptions {
        basis: Basis::default(),
        ..RunOptions::default()
    };
    let report = driver::run_scene(&scene, &options).expect("runs");
    assert_eq!(report.summary.status, RunStatus::Completed);
    let text = std::fs::read_to_string(report.dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (it, iw) = (col("t"), col("w_tip"));
    let (mut peak, mut t_peak) = (0.0_f64, 0.0);
    for line in lines {
        let row: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        if row[iw].abs() > peak {
            (peak, t_peak) = (row[iw].abs(), row[it]);
        }
    }
    let desc = workspace_tests::models::Arm4::description();
    let mut p = desc.defaults();
    for x in &scene.parameters {
        p[desc.parameter_index(&x.name).unwrap()] = x.value;
    }
    let v = |n: &str| p[desc.parameter_index(n).unwrap()];
    let (l, rho, ei, mc, g) = (v("L"), v("rho"), v("E") * v("Iy"), v("mC"), v("g"));
    let validity = &report.summary.validity;
    println!("{validity:?}");
    assert_eq!(
        validity.max_deflection_ratio_x,
        Some(l),
        "the maximum is at the tip"
    );
    let w_ratio = validity.deflection_ratios["w"];
    // The monitor samples at the output times, as the CSV does.
    assert!(
        (w_ratio - peak / l).abs() <= 1e-9 * w_ratio,
        "monitor {w_ratio} vs tip value {}",
        peak / l
    );
    let sag = mc * g * l.powi(3) / (3.0 * ei) + rho * g * l.powi(4) / (8.0 * ei);
    let b1 = exact_roots(mc / (rho * l), v("I2C") / (rho * l.powi(3)), 1)[0];
    let half_period = std::f64::consts::PI / (b1 * b1 * (ei / (rho * l.powi(4))).sqrt());
    println!(
        "peak |w_tip| {peak:.5} m at {t_peak:.4} s; twice the static sag {:.5} m, π/ω₁ = {half_period:.4} s",
        2.0 * sag
    );
    assert!((peak / (2.0 * sag) - 1.0).abs() < 0.05);
    assert!((t_peak / half_period - 1.0).abs() < 0.05);
}

/// A model whose tables are not on the basis it reports (`with_tables_for` given the
/// bare cantilever's tables but the payload's tip bodies) is refused by the validity
/// monitor, which would otherwise misread every deflection; given the tip bodies that
/// match (none), the same tables run.
#[test]
fn a_model_on_other_shapes_than_it_reports_is_refused() {
    use model_runtime::driver::{self, DriverError, RunOptions};
    use model_runtime::model::{Basis, TipPayload};
    use workspace_tests::models::Arm4;

    model_runtime::registry::install(models::MODELS);
    let path = heavy_scene();
    let mut scene = driver::load(&path).unwrap_or_else(|e| panic!("{}", e.render()));
    let tmp = tempfile::tempdir().unwrap();
    scene.output.dir = tmp.path().join("mismatch");
    scene.output.plots = false;
    scene.duration = 0.05;
    let desc = Arm4::description();
    let mut p = desc.defaults();
    for x in &scene.parameters {
        p[desc.parameter_index(&x.name).unwrap()] = x.value;
    }
    let l = p[desc.parameter_index("L").unwrap()];
    let bare: Vec<_> = Arm4::MODES
        .iter()
        .map(|n| Basis::Eigenfunctions.build(*n, l).unwrap())
        .collect();
    let refs: Vec<&dyn AdmissibleFunctions> = bare
        .iter()
        .map(|b| b.as_ref() as &dyn AdmissibleFunctions)
        .collect();
    let tables = model_runtime::modal::compute_tables(&Arm4::table_specs(), &refs).unwrap();
    let compiled = model_runtime::registry::find_model("flexible_arm").unwrap();
    let run = |payloads: Vec<TipPayload>| {
        let model = Arm4::with_tables_for(&p, tables.clone(), payloads).unwrap();
        driver::run_model(
            &scene,
            &model,
            compiled,
            &RunOptions::default(),
            std::time::Instant::now(),
        )
    };
    match run(Arm4::tip_payloads(&p).unwrap()) {
        Err(DriverError::Setup { message }) => {
            println!("{message}");
            assert!(message.contains("validity monitor, field `v`"), "{message}");
        }
        other => panic!("not refused: {:?}", other.map(|r| r.summary.status)),
    }
    run(vec![TipPayload::NONE; 2]).expect("the bare tables with the bare shapes run");
}
