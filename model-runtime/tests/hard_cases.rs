//! The hard cases of `scenes/hard/` (short versions; `--ignored` runs the full ones) and
//! the validity monitor that every run carries.
//!
//! Truths used: the stability boundaries of RK4 (h|λ| ≤ 2√2 on the imaginary axis) and
//! DOPRI5 (≈ 3.3) against the linearization's eigenvalues; the convergence orders of RK4
//! (4) and generalized-α (2) under step halving; dimensional analysis (the mm–g–ms arm is
//! the SI arm with every parameter scaled by hand-derived powers of 1e3); conservation of
//! energy by the trapezoidal rule (generalized-α at ρ∞ = 1) on an undamped system; a second,
//! separately written method (ESDIRK) as reference; the tip value written by the generated
//! code against the monitor's own evaluation of the shape functions.

use std::path::{Path, PathBuf};

use model_runtime::driver::{self, DriverError, RunOptions, RunReport, RunStatus, Summary};
use model_runtime::model::Basis;
use model_runtime::scene::{Scene, Solver};

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

/// A scene file (relative to scenes/), its text edited by `edit`, output into `dir`.
fn scene(file: &str, dir: &Path, edit: impl Fn(String) -> String) -> Scene {
    let path = scenes().join(file);
    let text = edit(std::fs::read_to_string(&path).expect("scene readable"));
    let name = Path::new(file).file_stem().unwrap().to_string_lossy();
    let mut s = driver::parse(&text, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{file} does not validate:\n{}", e.render()));
    s.output.dir = dir.join(name.as_ref());
    s.output.plots = false;
    s
}

fn completed(s: &Scene) -> RunReport {
    match driver::run_scene(s, &RunOptions::default()) {
        Ok(r) => {
            assert_eq!(r.summary.status, RunStatus::Completed);
            r
        }
        Err(e) => panic!("{} failed: {e}", s.name),
    }
}

/// The run must fail; its summary and message.
fn failed(s: &Scene) -> (String, PathBuf, Summary) {
    match driver::run_scene(s, &RunOptions::default()) {
        Err(DriverError::RunFailed {
            message,
            dir,
            summary,
        }) => {
            assert_eq!(summary.status, RunStatus::Failed);
            (message, dir, *summary)
        }
        Ok(r) => panic!(
            "{} completed (energy error {:.3e}, validity {:?}) but should have failed",
            s.name, r.summary.energy_balance_error, r.summary.validity
        ),
        Err(e) => panic!("{} did not run: {e}", s.name),
    }
}

/// timeseries.csv: header and rows, every value a finite number.
fn read_csv(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    assert!(text.ends_with('\n'), "the CSV ends with a whole row");
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let row: Vec<f64> = l.split(',').map(|x| x.parse().expect("a number")).collect();
            assert_eq!(row.len(), header.len());
            assert!(row.iter().all(|x| x.is_finite()), "non-finite value in {l}");
            row
        })
        .collect();
    (header, rows)
}

fn column(csv: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let j = csv.0.iter().position(|h| h == name).expect("column");
    csv.1.iter().map(|r| r[j]).collect()
}

/// max_k |a_k − b_k| over common samples.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// Largest |λ| of the scene's linearization at t = 0.
fn lambda_max(s: &Scene) -> f64 {
    let (_, lin) = driver::linearize_scene(s, Basis::Eigenfunctions).expect("linearization");
    let fr = driver::natural_frequencies(&lin).expect("frequencies");
    fr.state_space_eigenvalues
        .iter()
        .map(|(re, im)| re.hypot(*im))
        .fold(0.0, f64::max)
}

fn set_solver(s: &mut Scene, solver: Solver) {
    s.solver = solver;
}

/// Observed order from three runs at h, h/2, h/4: log2 of the ratio of successive
/// differences of a whole history.
fn observed_order(runs: &[Vec<f64>; 3]) -> (f64, f64, f64) {
    let d1 = max_diff(&runs[0], &runs[1]);
    let d2 = max_diff(&runs[1], &runs[2]);
    ((d1 / d2).log2(), d1, d2)
}

fn vertical_move_rk4(dt: f64) -> impl Fn(String) -> String {
    move |t: String| {
        t.replace("duration = 2.5", "duration = 0.3").replace(
            "method = \"dopri5\"\nrtol = 1e-8\natol = 1e-10",
            &format!("method = \"rk4\"\ndt = {dt}"),
        )
    }
}

/// Issue 15's case: vertical_move at rk4, dt = 0.01 reported `completed` with
/// |w_tip| = 7.6e91 m. RK4 is unstable there by linear theory (h|λ| > 2√2), and the run
/// now stops as failed at the blow-up, naming the stiff mode and what to use; the files
/// written up to then are whole. Inside the stability region it completes.
#[test]
fn rk4_blow_up_on_vertical_move_is_failed_not_completed() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let s = scene("vertical_move.toml", tmp.path(), vertical_move_rk4(0.01));
    let lam = lambda_max(&s);
    println!(
        "vertical_move: |λ|max = {lam:.4e} 1/s, h|λ| at dt = 0.01: {:.2}",
        lam * 0.01
    );
    assert!(
        lam * 0.01 > 2.0 * 2f64.sqrt(),
        "linear theory predicts the blow-up"
    );
    let (message, dir, summary) = failed(&s);
    println!("{message}");
    assert!(message.contains("blew up"), "{message}");
    assert!(
        message.contains("stiffest mode") && message.contains("esdirk"),
        "{message}"
    );
    assert!(summary.validity.max_deflection_ratio.unwrap() > 1.0);
    assert!(
        summary.t_end < 0.3,
        "stopped at the blow-up, not integrated on"
    );
    let csv = read_csv(&dir);
    assert_eq!(csv.1.len() as u64, summary.samples);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["status"], "failed");
    assert!(json["validity"]["max_deflection_ratio"].as_f64().unwrap() > 1.0);

    // h|λ| = 2 is inside RK4's stability region: the same scene completes in bounds.
    let dt = 2.0 / lam;
    let ok = completed(&scene(
        "vertical_move.toml",
        tmp.path(),
        vertical_move_rk4(dt),
    ));
    let v = &ok.summary.validity;
    println!("dt = {dt:.3e}: {v:?}");
    assert!(v.within_bounds, "{:?}", ok.summary.warnings);
    assert!(ok.summary.warnings.is_empty());
}

/// The default arm pushed to |v|/L ≈ 0.3 warns that it leaves the ordering; the monitor's
/// maximum over stations equals the generated code's tip value where the maximum is at
/// the tip; a scene bound above it silences the deflection warning.
#[test]
fn large_torque_warns_that_it_leaves_the_ordering() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let s = scene("hard/large_torque.toml", tmp.path(), |t| t);
    let r = completed(&s);
    let v = &r.summary.validity;
    println!("{v:?}\n{:#?}", r.summary.warnings);
    let ratio = v.max_deflection_ratio.unwrap();
    assert!((0.25..0.35).contains(&ratio), "|v|/L = {ratio}");
    assert_eq!(v.max_deflection_ratio_field.as_deref(), Some("v"));
    assert_eq!(
        v.deflection_bounds["v"], 0.1,
        "epsilon^(1 - 0) from the spec"
    );
    assert!(!v.within_bounds);
    let w = r
        .summary
        .warnings
        .iter()
        .find(|w| w.contains("|v|/L"))
        .expect("a deflection warning");
    assert!(w.contains("ordering") && w.contains("0.1"), "{w}");
    // The generated tip value (CSV) against the monitor's stations (x = L among them).
    let csv = read_csv(&r.dir);
    let tip = max_abs(&column(&csv, "v_tip"));
    assert_eq!(v.max_deflection_ratio_x, Some(1.0));
    assert!((ratio - tip).abs() <= 1e-12 * tip, "{ratio} vs {tip}");

    let mut loose = scene("hard/large_torque.toml", tmp.path(), |t| {
        t.replace(
            "[output]",
            "[validity]\nmax_deflection_ratio = 0.5\n\n[output]",
        )
    });
    loose.output.dir = tmp.path().join("loose");
    let r = completed(&loose);
    assert_eq!(r.summary.validity.deflection_bound_source, "scene");
    assert!(r.summary.warnings.iter().all(|w| !w.contains("|v|/L")));
}

/// Kane, Ryan & Banerjee's spin-up at Ωs = 10: |v|/L ≈ 0.086 stays inside the ordering,
/// so no warning; the ratio is the tip deflection over L = 10 m.
#[test]
fn spin_up_reports_its_deflection_ratio_without_warning() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let r = completed(&scene("spinup.toml", tmp.path(), |t| t));
    let v = &r.summary.validity;
    println!("{v:?}");
    let ratio = v.max_deflection_ratio.unwrap();
    assert!((0.08..0.09).contains(&ratio), "{ratio}");
    let tip = r.summary.signals["max_abs_v_tip"];
    // The summary's tip peak is refined between samples; the monitor's is a sample.
    assert!(
        (ratio - tip / 10.0).abs() < 1e-4 * ratio,
        "{ratio} vs {tip}"
    );
    assert!(
        v.within_bounds && r.summary.warnings.is_empty(),
        "{:?}",
        r.summary.warnings
    );
    // Its cost, measured inside the run.
    println!(
        "monitor {:.3e} s of {:.3e} s integrating ({:.2} %)",
        v.monitor_wall_s,
        r.summary.integration_wall_s,
        100.0 * v.monitor_wall_s / r.summary.integration_wall_s
    );
}

/// Energy: a run whose balance error passes the threshold never says a bare
/// `completed`; past the blow-up threshold it is failed.
#[test]
fn energy_balance_error_past_its_threshold_warns_or_fails() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    // Generalized-α at ρ∞ = 0 and a coarse step damps the arm numerically: energy leaves
    // that no dissipation channel accounts for.
    let dissipative = |t: String| {
        t.replace(
            "method = \"dopri5\"\nrtol = 1e-8\natol = 1e-10",
            "method = \"generalized-alpha\"\ndt = 0.01\nrho_inf = 0.0",
        )
    };
    let r = completed(&scene("default.toml", tmp.path(), dissipative));
    let e = r.summary.energy_balance_error;
    println!("energy balance error {e:.3e}: {:?}", r.summary.warnings);
    assert!(e > 0.01);
    assert!(r
        .summary
        .warnings
        .iter()
        .any(|w| w.contains("energy balance")));
    assert!(!r.summary.validity.within_bounds);

    let mut strict = scene("default.toml", tmp.path(), |t| {
        dissipative(t).replace(
            "[output]",
            &format!(
                "[validity]\nblowup_energy_balance_error = {}\n\n[output]",
                e / 2.0
            ),
        )
    });
    strict.output.dir = tmp.path().join("strict");
    let (message, dir, _) = failed(&strict);
    assert!(message.contains("energy balance error"), "{message}");
    read_csv(&dir);

    // The same scene as shipped closes its balance: no warning.
    let r = completed(&scene("default.toml", tmp.path(), |t| t));
    assert!(r.summary.energy_balance_error < 0.01);
    assert!(r.summary.warnings.is_empty(), "{:?}", r.summary.warnings);
}

/// Many modes: 8 per field, stiffness ratio (ω_max/ω₁)² > 1e4. Generalized-α is stable at
/// a step several times the highest period; rk4 at that step blows up and dopri5 (with
/// the internal damping's fast real modes) collapses its step; both name the stiff mode
/// and suggest an implicit method.
#[test]
fn stiff_modes_implicit_survive_explicit_stop_with_the_mode_named() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let short = |t: String| t.replace("duration = 2.0", "duration = 0.5");
    let s = scene("hard/stiff_modes.toml", tmp.path(), short);
    let (_, lin) = driver::linearize_scene(&s, Basis::Eigenfunctions).unwrap();
    let fr = driver::natural_frequencies(&lin).unwrap();
    let flexible = fr.elastic();
    let (w1, wmax) = (flexible[0], *flexible.last().unwrap());
    let period_min = 2.0 * std::f64::consts::PI / wmax;
    println!(
        "ω₁ = {w1:.3}, ω_max = {wmax:.1} rad/s, ratio² = {:.3e}, T_min = {period_min:.3e} s",
        (wmax / w1).powi(2)
    );
    assert!((wmax / w1).powi(2) > 1e4);
    let dt = 0.005;
    assert!(
        dt > 5.0 * period_min,
        "the step is far above the highest period"
    );
    let r = completed(&s);
    read_csv(&r.dir);
    assert!(r.summary.validity.within_bounds, "{:?}", r.summary.warnings);

    let mut rk4 = s.clone();
    set_solver(&mut rk4, Solver::Rk4 { dt });
    rk4.output.dir = tmp.path().join("rk4");
    let (message, dir, _) = failed(&rk4);
    println!("rk4: {message}");
    assert!(
        // The highest bending mode: v8 and w8 tie for a symmetric section (Iy = Iz).
        message.contains("stiffest mode")
            && (message.contains("mostly `w8`") || message.contains("mostly `v8`")),
        "{message}"
    );
    assert!(message.contains("implicit"));
    read_csv(&dir);

    let mut dp = scene("hard/stiff_modes.toml", tmp.path(), |t| {
        short(t).replace(", \"internal_damping\"]", "]")
    });
    // Kelvin–Voigt damping κ ω² puts real eigenvalues at −5e4 1/s.
    let lam = lambda_max(&dp);
    set_solver(
        &mut dp,
        Solver::Dopri5 {
            rtol: 1e-3,
            atol: 1e-6,
            max_step: None,
        },
    );
    dp.output.dir = tmp.path().join("dopri5");
    let (message, dir, summary) = failed(&dp);
    println!("dopri5: {message}");
    assert!(
        message.contains("step-size collapse") && message.contains("implicit"),
        "{message}"
    );
    // Stopped at the stability limit of the fast mode, 3.3/|λ|, within a factor 2.
    let h = summary.t_end / summary.steps as f64;
    println!(
        "|λ| = {lam:.4e}, mean h = {h:.3e}, 3.3/|λ| = {:.3e}",
        3.3 / lam
    );
    assert!(h * lam > 0.5 && h * lam < 3.5);
    read_csv(&dir);

    // The implicit method takes the same damped case at its own step.
    let mut es = dp.clone();
    set_solver(
        &mut es,
        Solver::Esdirk {
            rtol: 1e-6,
            atol: 1e-9,
            max_step: None,
        },
    );
    es.output.dir = tmp.path().join("esdirk");
    let r = completed(&es);
    // DOPRI5 would need duration / (3.3/|λ|) steps; ESDIRK takes a small fraction.
    let explicit_steps = es.duration * lam / 3.3;
    println!(
        "esdirk: {} steps over {} s (dopri5 at its limit: {explicit_steps:.0})",
        r.summary.steps, es.duration
    );
    assert!((r.summary.steps as f64) < 0.1 * explicit_steps);
    assert!(r.summary.validity.max_deflection_ratio.unwrap() < 0.1);
}

/// Fast spin-up, Ωs = 20 rad/s: RK4 converges at 4th order in the whole v_tip history
/// (three step halvings), and DOPRI5's run agrees with the finest RK4.
#[test]
fn spin_up_20_converges_at_fourth_order() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let short = |t: String| t.replace("duration = 30.0", "duration = 6.0");
    let mut tips: Vec<Vec<f64>> = Vec::new();
    for (k, dt) in [0.02, 0.01, 0.005].into_iter().enumerate() {
        let mut s = scene("hard/spinup_20.toml", tmp.path(), short);
        s.output.every = 0.02;
        set_solver(&mut s, Solver::Rk4 { dt });
        s.output.dir = tmp.path().join(format!("rk4_{k}"));
        let r = completed(&s);
        tips.push(column(&read_csv(&r.dir), "v_tip"));
    }
    let runs: [Vec<f64>; 3] = [tips[0].clone(), tips[1].clone(), tips[2].clone()];
    let (p, d1, d2) = observed_order(&runs);
    println!("spin-up 20: RK4 differences {d1:.3e}, {d2:.3e}, observed order {p:.3}");
    assert!((3.5..4.5).contains(&p), "observed order {p}");
    let mut s = scene("hard/spinup_20.toml", tmp.path(), short);
    s.output.every = 0.02;
    let r = completed(&s);
    let dp = column(&read_csv(&r.dir), "v_tip");
    let scale = max_abs(&dp);
    // The finest RK4's error is about d2/15 (Richardson).
    assert!(max_diff(&dp, &runs[2]) < d2 / 15.0 * 3.0 + 1e-7 * scale);
}

/// Heavy payload, mC/(ρL) = 10: generalized-α converges at 2nd order in the v_tip and
/// w_tip histories, towards the DOPRI5 run.
#[test]
fn heavy_payload_converges_at_second_order_with_generalized_alpha() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let short = |t: String| t.replace("duration = 2.0", "duration = 1.0");
    let reference = completed(&scene("hard/payload_heavy.toml", tmp.path(), short));
    let ref_csv = read_csv(&reference.dir);
    for field in ["v_tip", "w_tip"] {
        let exact = column(&ref_csv, field);
        let mut errors = Vec::new();
        for (k, dt) in [0.002, 0.001, 0.0005].into_iter().enumerate() {
            let mut s = scene("hard/payload_heavy.toml", tmp.path(), short);
            set_solver(&mut s, Solver::GeneralizedAlpha { dt, rho_inf: 0.8 });
            s.output.dir = tmp.path().join(format!("ga_{k}"));
            let r = completed(&s);
            errors.push(max_diff(&column(&read_csv(&r.dir), field), &exact));
        }
        let p1 = (errors[0] / errors[1]).log2();
        let p2 = (errors[1] / errors[2]).log2();
        println!(
            "heavy payload {field}: errors {:.3e}, {:.3e}, {:.3e}; orders {p1:.3}, {p2:.3}",
            errors[0], errors[1], errors[2]
        );
        assert!((1.8..2.3).contains(&p1) && (1.8..2.3).contains(&p2));
    }
}

/// No payload, zero rotary inertias: M stays positive definite through the link's own
/// inertia; DOPRI5 and ESDIRK (separately written) agree on the whole history.
#[test]
fn zero_payload_runs_and_two_methods_agree() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let a = completed(&scene("hard/payload_zero.toml", tmp.path(), |t| t));
    let mut s = scene("hard/payload_zero.toml", tmp.path(), |t| t);
    set_solver(
        &mut s,
        Solver::Esdirk {
            rtol: 1e-10,
            atol: 1e-13,
            max_step: None,
        },
    );
    s.output.dir = tmp.path().join("esdirk");
    let b = completed(&s);
    let (ca, cb) = (read_csv(&a.dir), read_csv(&b.dir));
    for field in ["theta", "v_tip", "w_tip"] {
        let (x, y) = (column(&ca, field), column(&cb, field));
        let rel = max_diff(&x, &y) / max_abs(&x);
        println!("zero payload {field}: dopri5 vs esdirk {rel:.3e}");
        assert!(rel < 1e-6);
    }
}

/// Runs of `file` (edited by `edit`), one per solver, into `dir`: for each named column,
/// its three histories (every CSV value checked finite by `read_csv`).
fn refined(
    file: &str,
    dir: &Path,
    edit: impl Fn(String) -> String + Copy,
    solvers: [Solver; 3],
    columns: &[&str],
) -> Vec<[Vec<f64>; 3]> {
    let csvs: Vec<_> = solvers
        .into_iter()
        .enumerate()
        .map(|(k, solver)| {
            let mut s = scene(file, dir, edit);
            set_solver(&mut s, solver);
            s.output.dir = dir.join(format!("refined_{k}"));
            read_csv(&completed(&s).dir)
        })
        .collect();
    columns
        .iter()
        .map(|c| [0, 1, 2].map(|k| column(&csvs[k], c)))
        .collect()
}

/// Observed orders of `columns`, printed with their differences.
fn orders_of(
    what: &str,
    file: &str,
    dir: &Path,
    edit: impl Fn(String) -> String + Copy,
    solvers: [Solver; 3],
    columns: &[&str],
) -> Vec<f64> {
    refined(file, dir, edit, solvers, columns)
        .iter()
        .zip(columns)
        .map(|(runs, c)| {
            let (p, d1, d2) = observed_order(runs);
            println!("{what} {c}: differences {d1:.3e}, {d2:.3e}; observed order {p:.3}");
            p
        })
        .collect()
}

fn rk4_halvings(h: f64) -> [Solver; 3] {
    [h, h / 2.0, h / 4.0].map(|dt| Solver::Rk4 { dt })
}

fn alpha_halvings(h: f64, rho_inf: f64) -> [Solver; 3] {
    [h, h / 2.0, h / 4.0].map(|dt| Solver::GeneralizedAlpha { dt, rho_inf })
}

/// `stiff_modes` at its compiled 8 modes: generalized-α (ρ∞ = 0.8) at 5, 2.5 and 1.25 ms,
/// every step above the top period (0.99 ms, h·ω_max = 32, 16, 8), converges at its
/// order 2 in the whole v_tip and w_tip histories. Both fields start in their first
/// eigenfunction; w also carries the top mode's kick, which no step here resolves and
/// generalized-α damps by design, but its share of the tip is far below the first mode's
/// error, so w_tip shows order 2 as well (1.997 for both, measured).
#[test]
fn stiff_modes_at_8_modes_converge_at_second_order_with_generalized_alpha() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let short = |t: String| t.replace("duration = 2.0", "duration = 0.5");
    let p = orders_of(
        "stiff_modes (8 modes), generalized-α 5, 2.5, 1.25 ms",
        "hard/stiff_modes.toml",
        tmp.path(),
        short,
        alpha_halvings(0.005, 0.8),
        &["v_tip", "w_tip"],
    );
    for p in p {
        assert!((p - 2.0).abs() < 0.1, "observed order {p}");
    }
}

/// No payload (mC = 0, zero rotary inertias): RK4 converges at its order 4 in the θ,
/// v_tip and w_tip histories, so the mass matrix without the payload's rows is solved
/// as smoothly as with them. The steps divide the torque's switch times, which the
/// integrators stop at anyway. 0.5 ms is h·|λ|max ≈ 0.9: at 1 ms (1.8, still stable) the
/// top mode's RK4 error is not yet h⁴ and w_tip showed 4.93.
#[test]
fn zero_payload_converges_at_fourth_order() {
    rk4_converges_at_fourth_order("payload_zero");
}

/// RK4 at 0.5, 0.25 and 0.125 ms on `scenes/hard/NAME.toml`, checked to be well inside its
/// stability region (h·|λ|max < 1): the observed order of θ, v_tip and w_tip is 4 ± 0.3.
fn rk4_converges_at_fourth_order(name: &str) {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let file = format!("hard/{name}.toml");
    let s = scene(&file, tmp.path(), |t| t);
    let lam = lambda_max(&s);
    println!(
        "{name}: |λ|max = {lam:.4e} 1/s, h|λ| at 0.5 ms: {:.2}",
        lam * 5e-4
    );
    assert!(lam * 5e-4 < 1.0, "well inside RK4's stability region");
    for p in orders_of(
        &format!("{name}, rk4 0.5, 0.25, 0.125 ms"),
        &file,
        tmp.path(),
        |t| t,
        rk4_halvings(5e-4),
        &["theta", "v_tip", "w_tip"],
    ) {
        assert!((p - 4.0).abs() < 0.3, "observed order {p}");
    }
}

/// The long run's integrator, generalized-α at ρ∞ = 1 (the trapezoidal rule), converges
/// at order 2 on a shortened horizon (10 first-mode periods): its error is a phase
/// error, ω³h²t/12 per mode, with no amplitude error, so the ratio of successive
/// differences is 4 to within the next term. From 5 ms the observed order was 1.930,
/// from 2.5 ms 1.984: the h⁴ term fading as it should.
#[test]
fn long_run_trapezoidal_rule_converges_at_second_order() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let short = |t: String| t.replace("duration = 191.5", "duration = 1.915");
    for p in orders_of(
        "long_run (10 periods), generalized-α ρ∞ = 1 at 2.5, 1.25, 0.625 ms",
        "hard/long_run.toml",
        tmp.path(),
        short,
        alpha_halvings(0.0025, 1.0),
        &["v_tip", "w_tip"],
    ) {
        assert!((p - 2.0).abs() < 0.1, "observed order {p}");
    }
}

/// Both unit scenes converge at RK4's order 4, and at the same observed order: the
/// mm–g–ms steps are the SI steps × 1e3, so the two runs take the same steps in scaled
/// time, and the orders, ratios of differences, do not depend on the units. They agree
/// to the histories' own agreement (≤ 2.6e-14 of their size, the test above) over the
/// smallest difference: θ's d(h/2, h/4) = 2.8e-11 gives a gap of 2.0e-4 (measured), the
/// tips' larger differences 2e-7 and 4e-9; 1e-3 is asserted.
#[test]
fn unit_scenes_converge_at_the_same_fourth_order() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let columns = ["theta", "v_tip", "w_tip"];
    let si = orders_of(
        "units_si, rk4 0.5, 0.25, 0.125 ms",
        "hard/units_si.toml",
        &tmp.path().join("si"),
        |t| t,
        rk4_halvings(5e-4),
        &columns,
    );
    let mm = orders_of(
        "units_mm_g_ms, rk4 0.5, 0.25, 0.125 (ms)",
        "hard/units_mm_g_ms.toml",
        &tmp.path().join("mm"),
        |t| t,
        rk4_halvings(0.5),
        &columns,
    );
    for (a, b) in si.iter().zip(&mm) {
        println!("observed order SI − mm–g–ms: {:.2e}", a - b);
        assert!((a - 4.0).abs() < 0.3, "SI: observed order {a}");
        assert!((a - b).abs() < 1e-3, "SI {a} against mm–g–ms {b}");
    }
}

/// Outside the ordering (|v|/L = 0.31) the pruned model is still an ODE that RK4 solves
/// at its order 4: θ, v_tip and w_tip at 0.5, 0.25, 0.125 ms (h·|λ|max ≈ 0.7; the steps
/// divide the torque's switch times).
#[test]
fn large_torque_converges_at_fourth_order() {
    rk4_converges_at_fourth_order("large_torque");
}

/// Units: the mm–g–ms arm equals the SI arm to 1e-10 relative over the whole history.
/// The scale factors are derived here by hand from each quantity's dimension
/// (mass^a length^b time^c → 1e3^(a+b+c) for g, mm, ms).
#[test]
fn mm_g_ms_arm_equals_the_si_arm() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let si = scene("hard/units_si.toml", tmp.path(), |t| t);
    let mm = scene("hard/units_mm_g_ms.toml", tmp.path(), |t| t);
    let k = 1e3_f64;
    let factors: [(&str, f64); 17] = [
        ("E", k.powi(1 - 1 - 2)),
        ("rho", k.powi(1 - 1)),
        ("A", k.powi(2)),
        ("Iy", k.powi(4)),
        ("Iz", k.powi(4)),
        ("L", k),
        ("mB", k),
        ("mC", k),
        ("IB", k.powi(1 + 2)),
        ("I1C", k.powi(1 + 2)),
        ("I2C", k.powi(1 + 2)),
        ("I3C", k.powi(1 + 2)),
        ("g", k.powi(1 - 2)),
        ("mu_theta", k.powi(1 + 2 - 1)),
        ("mu_d", k.powi(1 - 1)),
        ("kappa", k),
        ("alpha", 1.0),
    ];
    for (name, f) in factors {
        let (a, b) = (si.parameter(name).unwrap(), mm.parameter(name).unwrap());
        assert!(
            (b - a * f).abs() <= 1e-12 * (a * f).abs(),
            "{name}: {b} vs {a} × {f}"
        );
    }
    assert_eq!(mm.duration, si.duration * k);
    let (rs, rm) = (completed(&si), completed(&mm));
    let (cs, cm) = (read_csv(&rs.dir), read_csv(&rm.dir));
    assert_eq!(cs.1.len(), cm.1.len());
    // Column → its scale factor: times and lengths 1e3, energies (kg m² s⁻²) 1e3,
    // forces (kg m s⁻²) 1e3·1e3/1e6 = 1, angles 1.
    let modal = |h: &str| h.starts_with('v') || h.starts_with('w');
    for (j, h) in cs.0.iter().enumerate() {
        let f = match h.as_str() {
            "t" => k,
            "theta" => 1.0,
            "theta_dot" => 1.0 / k,
            "d" => k,
            "d_dot" | "d_drive" | "F" => 1.0,
            "T" => k.powi(1 + 2 - 2),
            "energy" | "kinetic_energy" | "potential_energy" | "energy_residual" => k,
            h if h.starts_with("work_") || h.starts_with("dissipated_") => k,
            h if h.ends_with("_dot") && modal(h) => 1.0,
            h if modal(h) => k,
            other => panic!("no hand-derived factor for column {other}"),
        };
        let a: Vec<f64> = cs.1.iter().map(|r| r[j] * f).collect();
        let b: Vec<f64> = cm.1.iter().map(|r| r[j]).collect();
        let scale = max_abs(&a);
        let rel = if scale > 0.0 {
            max_diff(&a, &b) / scale
        } else {
            max_diff(&a, &b)
        };
        if h != "energy_residual" {
            assert!(rel <= 1e-10, "{h}: relative difference {rel:e}");
        }
        println!("{h:>20}: relative difference {rel:.2e}");
    }
}

/// Undamped free vibration with generalized-α at ρ∞ = 1 (no numerical dissipation): the
/// energy stays at its initial value to a bounded drift, while ρ∞ = 0.8 loses energy.
/// Short version: 50 first-mode periods (the full 1000: `full_long_run_energy_drift`).
#[test]
fn long_run_energy_drift_is_bounded_without_numerical_dissipation() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let short = |t: String| t.replace("duration = 191.5", "duration = 9.575");
    let drift = |rho_inf: f64| {
        let mut s = scene("hard/long_run.toml", tmp.path(), short);
        set_solver(&mut s, Solver::GeneralizedAlpha { dt: 0.005, rho_inf });
        s.output.dir = tmp.path().join(format!("ga_{rho_inf}"));
        let r = completed(&s);
        let e = column(&read_csv(&r.dir), "energy");
        let e0 = e[0];
        let half = e.len() / 2;
        let d1 = e[..half].iter().map(|x| (x - e0).abs()).fold(0.0, f64::max) / e0;
        let d2 = e[half..].iter().map(|x| (x - e0).abs()).fold(0.0, f64::max) / e0;
        let end = (e.last().unwrap() - e0) / e0;
        (d1, d2, end)
    };
    let (a1, a2, a_end) = drift(1.0);
    let (_, _, b_end) = drift(0.8);
    println!("ρ∞ = 1: max drift first half {a1:.3e}, second half {a2:.3e}, final {a_end:.3e}; ρ∞ = 0.8: final {b_end:.3e}");
    assert!(a2 < 1e-3, "bounded");
    assert!(a2 < 2.0 * a1 + 1e-9, "not growing");
    assert!(b_end < -10.0 * a2, "ρ∞ = 0.8 dissipates numerically");
}

/// The full long run (1000 first-mode periods, 191.5 s) per integrator: the energy drift
/// max |E(t) − E(0)| / E(0) and the final E/E(0) − 1, printed as the table of
/// docs/hard-cases.md. Not in CI (about five minutes):
/// `cargo test --release -p model-runtime --test all hard_cases::full_ -- --ignored --nocapture`.
#[test]
#[ignore]
fn full_long_run_energy_drift_per_integrator() {
    model_runtime::registry::install(models::MODELS);
    let tmp = tempfile::tempdir().unwrap();
    let solvers = [
        (
            "generalized-alpha ρ∞ = 1, dt = 5 ms",
            Solver::GeneralizedAlpha {
                dt: 0.005,
                rho_inf: 1.0,
            },
        ),
        (
            "generalized-alpha ρ∞ = 0.8, dt = 5 ms",
            Solver::GeneralizedAlpha {
                dt: 0.005,
                rho_inf: 0.8,
            },
        ),
        (
            "generalized-alpha ρ∞ = 1, dt = 2.5 ms",
            Solver::GeneralizedAlpha {
                dt: 0.0025,
                rho_inf: 1.0,
            },
        ),
        ("rk4, dt = 1 ms", Solver::Rk4 { dt: 0.001 }),
        (
            "dopri5, rtol 1e-8",
            Solver::Dopri5 {
                rtol: 1e-8,
                atol: 1e-10,
                max_step: None,
            },
        ),
        (
            "esdirk, rtol 1e-8",
            Solver::Esdirk {
                rtol: 1e-8,
                atol: 1e-10,
                max_step: None,
            },
        ),
    ];
    println!("| integrator | steps | max drift | final drift | wall (s) |\n|---|---|---|---|---|");
    for (k, (name, solver)) in solvers.into_iter().enumerate() {
        let mut s = scene("hard/long_run.toml", tmp.path(), |t| t);
        set_solver(&mut s, solver);
        s.output.dir = tmp.path().join(format!("long_{k}"));
        match driver::run_scene(&s, &RunOptions::default()) {
            Ok(r) => {
                let e = column(&read_csv(&r.dir), "energy");
                let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0];
                let end = e.last().unwrap() / e[0] - 1.0;
                println!(
                    "| {name} | {} | {drift:.2e} | {end:+.2e} | {:.2} |",
                    r.summary.steps, r.summary.wall_s
                );
            }
            Err(e) => println!(
                "| {name} | failed: {} |",
                e.to_string().lines().next().unwrap_or("")
            ),
        }
    }
}

/// `[validity]` is checked like every other section: a bad value or key says where.
#[test]
fn validity_section_errors_are_located() {
    model_runtime::registry::install(models::MODELS);
    let base = std::fs::read_to_string(scenes().join("default.toml")).unwrap();
    let bad = format!("{base}\n[validity]\nmax_deflection_ratio = -0.2\n");
    let e = driver::parse(&bad, "bad.toml").expect_err("negative bound");
    let text = e.render();
    println!("{text}");
    assert!(text.contains("validity.max_deflection_ratio") && text.contains("bad.toml:"));
    let typo = format!("{base}\n[validity]\nmax_deflection = 0.2\n");
    let text = driver::parse(&typo, "typo.toml")
        .expect_err("unknown key")
        .render();
    println!("{text}");
    assert!(
        text.contains("max_deflection_ratio"),
        "suggests the key: {text}"
    );
}
