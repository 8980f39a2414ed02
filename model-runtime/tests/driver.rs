//! The driver and `flexarm` on the compiled arm: files, failures, energy, the spin-up
//! benchmark, natural frequencies and the linearization.
//!
//! Truths used: the CSV/JSON/SVG formats (parsed back), momentum and energy balances,
//! the ordering's prediction of how the pruning remainder scales with amplitude, the
//! rigid-body torque of a prescribed spin-up, the divergence of a spinning beam without
//! geometric stiffening, the clamped-free frequency 1.8751² √(EI/ρL⁴) and the Southwell
//! coefficient of a rotating cantilever, finite differences of M⁻¹ f.

use std::path::{Path, PathBuf};
use std::time::Instant;

use model_runtime::driver::{self, DriverError, RunOptions, RunReport, RunStatus};
use model_runtime::model::Basis;
use model_runtime::scene::Scene;

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

fn scene_text(text: &str, name: &str, dir: &Path) -> Scene {
    model_runtime::registry::install(models::MODELS);
    let mut s = driver::parse(text, &format!("{name}.toml"))
        .unwrap_or_else(|e| panic!("scene {name} does not validate:\n{}", e.render()));
    s.output.dir = dir.join(name);
    s
}

fn example(name: &str, dir: &Path) -> Scene {
    let path = scenes_dir().join(format!("{name}.toml"));
    model_runtime::registry::install(models::MODELS);
    let mut s = driver::load(&path)
        .unwrap_or_else(|e| panic!("{} does not validate:\n{}", path.display(), e.render()));
    s.output.dir = dir.join(name);
    s
}

fn run(scene: &Scene) -> RunReport {
    match driver::run_scene(scene, &RunOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("run of {} failed: {e}", scene.name),
    }
}

struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Csv {
    fn read(path: &Path) -> Csv {
        let text = std::fs::read_to_string(path).expect("timeseries.csv readable");
        assert!(text.ends_with('\n'), "the CSV ends with a whole row");
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .expect("a header")
            .split(',')
            .map(str::to_string)
            .collect();
        let rows: Vec<Vec<f64>> = lines
            .enumerate()
            .map(|(k, l)| {
                let row: Vec<f64> = l
                    .split(',')
                    .map(|x| {
                        x.parse::<f64>()
                            .unwrap_or_else(|_| panic!("row {k}: `{x}` is not a number"))
                    })
                    .collect();
                assert_eq!(row.len(), header.len(), "row {k} has every column");
                row
            })
            .collect();
        Csv { header, rows }
    }

    fn col(&self, name: &str) -> Vec<f64> {
        let j = self
            .header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[j]).collect()
    }
}

fn summary_json(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json exists");
    serde_json::from_str(&text).expect("summary.json parses")
}

#[test]
fn default_scene_runs_and_writes_parseable_files() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = example("default", tmp.path());
    let t0 = Instant::now();
    let report = run(&scene);
    println!("default scene: wall {:.3} s", t0.elapsed().as_secs_f64());
    let csv = Csv::read(&report.dir.join("timeseries.csv"));
    let mut expected: Vec<String> = "t,theta,theta_dot,d,d_dot,v_tip,w_tip,energy"
        .split(',')
        .map(str::to_string)
        .collect();
    for f in ["v", "w"] {
        expected.extend((1..=4).map(|k| format!("{f}{k}")));
    }
    for f in ["v", "w"] {
        expected.extend((1..=4).map(|k| format!("{f}{k}_dot")));
    }
    assert_eq!(&csv.header[..expected.len()], expected.as_slice());
    let t = csv.col("t");
    assert_eq!(t.len(), 1001, "2 s sampled every 2 ms, both ends");
    assert!(t.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(*t.last().unwrap(), 2.0);
    assert!(csv.rows.iter().flatten().all(|x| x.is_finite()));

    // The summary: its keys, and agreement with the time series it summarizes.
    let s = summary_json(&report.dir);
    assert_eq!(s["status"], "completed");
    for key in [
        "max_abs_v_tip",
        "max_abs_v_tip_t",
        "max_abs_w_tip",
        "max_abs_w_tip_t",
        "final_v_tip",
        "final_w_tip",
        "energy_balance_error",
        "steps",
        "rejected_steps",
        "rhs_evals",
        "wall_s",
    ] {
        assert!(s[key].is_number(), "summary.json lacks {key}");
    }
    // The default scene exchanges energy well above the floor.
    assert_eq!(s["energy_balance_measure"], "relative");
    let v_tip = csv.col("v_tip");
    let sampled_max = v_tip.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let peak = s["max_abs_v_tip"].as_f64().unwrap();
    assert!(peak >= sampled_max && peak < sampled_max * 1.01);
    assert_eq!(
        s["final_w_tip"].as_f64().unwrap(),
        *csv.col("w_tip").last().unwrap()
    );
    assert!(s["effects_on"].as_array().unwrap().len() == 10);

    // Vertical momentum: the mean force holding the base equals the weight carried,
    // up to the (small) vertical momentum the arm has at the end.
    let p = &scene.parameters;
    let val = |n: &str| p.iter().find(|x| x.name == n).unwrap().value;
    let weight = (val("mB") + val("rho") * val("L") + val("mC")) * val("g");
    let drive = csv.col("d_drive");
    let mean = drive[..drive.len() - 1].iter().sum::<f64>() / (drive.len() - 1) as f64;
    println!("mean d_drive {mean:.4} N vs weight {weight:.4} N");
    assert!((mean - weight).abs() < 0.01 * weight);

    // Plots: well-formed SVG.
    for f in ["hub_angle.svg", "tip_deflections.svg", "energy_balance.svg"] {
        let text = std::fs::read_to_string(report.dir.join(f)).unwrap();
        roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

#[test]
fn failed_run_leaves_valid_csv_and_a_failed_summary() {
    // RK4 just past its stability limit for the highest of 8 modes, undamped: the step is
    // derived from the scene's own linearization (h|λ|max = 2.85 > 2√2 on the imaginary
    // axis), so it follows the basis. RK4's amplification R(hλ) = Σ_{k≤4} (hλ)^k/k! of that
    // mode exceeds 1 by ~5 % a step, so it grows from rounding to an inadmissible state
    // within a few hundred steps, well inside the run. (With the internal damping on,
    // that mode is overdamped, its fast real eigenvalue is far outside RK4's region and
    // the run fails at once.)
    let tmp = tempfile::tempdir().unwrap();
    let template = r#"
model = "flexible_arm"
modes = { v = 8, w = 8 }
duration = 2.0
effects_off = ["internal_damping"]
[prescribed]
d = "fixed"
[inputs]
T = 0.5
[solver]
method = "rk4"
dt = DT
[output]
every = 1e-3
"#;
    let probe = scene_text(&template.replace("DT", "1e-3"), "probe", tmp.path());
    let (_, lin) = driver::linearize_scene(&probe, Basis::default()).unwrap();
    let eig = driver::natural_frequencies(&lin)
        .unwrap()
        .state_space_eigenvalues;
    let &(re, im) = eig
        .iter()
        .max_by(|a, b| a.0.hypot(a.1).total_cmp(&b.0.hypot(b.1)))
        .unwrap();
    let dt = 2.85 / re.hypot(im);
    // |R(hλ)| by complex Horner: R(z) = 1 + z(1 + z/2(1 + z/3(1 + z/4))).
    let (zr, zi) = (re * dt, im * dt);
    let mut r = (1.0, 0.0);
    for k in [4.0, 3.0, 2.0, 1.0] {
        let (ar, ai) = (r.0 * zr - r.1 * zi, r.0 * zi + r.1 * zr);
        r = (1.0 + ar / k, ai / k);
    }
    let growth = r.0.hypot(r.1);
    println!("top eigenvalue {re:.3e} ± {im:.4e}i 1/s, dt = {dt:.4e} s, |R(hλ)| = {growth:.4}");
    assert!(growth > 1.04, "linear theory: the top mode grows");
    let text = template.replace("DT", &format!("{dt:e}"));
    let scene = scene_text(&text, "blowup", tmp.path());
    let err = driver::run_scene(&scene, &RunOptions::default()).expect_err("RK4 blows up");
    let DriverError::RunFailed { message, dir, .. } = err else {
        panic!("not a run failure: {err}");
    };
    println!("{message}");
    assert!(message.contains("run failed at t = "));
    assert!(message.contains("state at the last accepted step"));
    let s = summary_json(&dir);
    assert_eq!(s["status"], "failed");
    let t_fail = s["error"]["t"].as_f64().unwrap();
    assert!(t_fail > 0.02 && t_fail < 2.0, "fails midway: {t_fail}");
    assert!(s["error"]["equation"].is_string());
    let csv = Csv::read(&dir.join("timeseries.csv"));
    let t = csv.col("t");
    assert!(!t.is_empty() && *t.last().unwrap() <= t_fail);
    assert!(csv.rows.iter().flatten().all(|x| x.is_finite()));
    assert_eq!(s["samples"].as_u64().unwrap(), t.len() as u64);
}

#[test]
fn free_vibration_conserves_energy_up_to_the_pruning_remainder() {
    let tmp = tempfile::tempdir().unwrap();
    let d1 = free_vibration(0.01, 1e-10, "", tmp.path());
    let d2 = free_vibration(0.005, 1e-10, "", tmp.path());
    let d1_loose = free_vibration(0.01, 1e-8, "", tmp.path());
    println!("relative energy drift: A = 0.01: {d1:.3e} (rtol 1e-10), {d1_loose:.3e} (rtol 1e-8); A = 0.005: {d2:.3e}");
    println!("drift ratio on halving the amplitude: {:.3}", d1 / d2);
    // The remainder is not the integrator's: a 100x looser tolerance leaves it unchanged.
    assert!((d1_loose - d1).abs() < 0.01 * d1);
    // Energy is O(A²); the terms the ordering drops are two orders higher, so the
    // relative remainder scales as A²: halving A divides it by 4.
    let ratio = d1 / d2;
    assert!((3.6..4.4).contains(&ratio), "ratio {ratio}");
    assert!(d1 < 5e-3);
    // Where it comes from: with the stiffening terms (axial force through the slopes,
    // θ̈ dropped from V_x by the spec) off, what is left is two orders smaller.
    let d_nostiff = free_vibration(0.01, 1e-10, r#", "stiffening""#, tmp.path());
    println!("with stiffening off: {d_nostiff:.3e}");
    assert!(d_nostiff < 0.02 * d1);
}

/// The default scene with its loads (hub torque and gravity) scaled by `s` and the
/// solver's rtol set: its relative energy balance error.
fn default_scaled(s: f64, rtol: f64, dir: &Path) -> f64 {
    let text = std::fs::read_to_string(scenes_dir().join("default.toml")).unwrap();
    let text = text
        .replace("amplitude = 0.5", &format!("amplitude = {}", 0.5 * s))
        .replace("rtol = 1e-8", &format!("rtol = {rtol:e}"));
    let text = format!("{text}\n[parameters]\ng = {}\n", 9.81 * s);
    let name = format!("default_scaled_{s}_{rtol:e}");
    run(&scene_text(&text, &name, dir))
        .summary
        .energy_balance_error
}

/// With torque, gravity and both dampings on, the balance closes to the ordering's
/// remainder: it is not the integrator's (a 100x looser tolerance leaves it unchanged) and
/// it shrinks as the ordering predicts. Every displacement, rate and energy of the scene
/// is proportional to the loads at leading order, and the terms the ordering drops (the
/// foreshortening's share of the hub inertia, see docs/paper-errata.md E16) are two
/// orders above the energy, so halving the loads divides the relative error by 4.
#[test]
fn energy_balance_remainder_shrinks_as_the_ordering_predicts() {
    let tmp = tempfile::tempdir().unwrap();
    let e1 = default_scaled(1.0, 1e-8, tmp.path());
    let e1_loose = default_scaled(1.0, 1e-6, tmp.path());
    let e2 = default_scaled(0.5, 1e-8, tmp.path());
    let e4 = default_scaled(0.25, 1e-8, tmp.path());
    println!(
        "relative balance error: loads x1 {e1:.3e} (rtol 1e-8), {e1_loose:.3e} (rtol 1e-6); \
         x1/2 {e2:.3e}; x1/4 {e4:.3e}; ratios {:.3}, {:.3}",
        e1 / e2,
        e2 / e4
    );
    assert!((e1_loose - e1).abs() < 0.02 * e1);
    for ratio in [e1 / e2, e2 / e4] {
        assert!((3.6..4.4).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn energy_balance_closes_with_torque_gravity_and_damping() {
    let tmp = tempfile::tempdir().unwrap();
    let r = run(&example("default", tmp.path()));
    let s = &r.summary;
    let w = s.work_j["T"];
    let (db, di) = (
        s.dissipated_j["base_damping"],
        s.dissipated_j["internal_damping"],
    );
    let de = s.energy_final_j - s.energy_initial_j;
    println!(
        "default: ΔE = {de:.6e} J, work of T = {w:.6e} J, dissipated: base {db:.6e} J, internal {di:.6e} J"
    );
    println!(
        "energy balance error {:.3e} (final {:.3e}) of scale {:.4e} J",
        s.energy_balance_error, s.energy_balance_error_final, s.energy_balance_scale_j
    );
    assert!(w > 0.0 && db > 0.0 && di > 0.0);
    // Without the dissipation the books would be off by far more than the error.
    assert!((de - w).abs() / s.energy_balance_scale_j > 100.0 * s.energy_balance_error);
    assert!(s.energy_balance_error < 1e-3);

    // The remainder is the stiffening terms' pruning: without them it closes to the
    // integrator's tolerance.
    let mut no_stiff = example("default", tmp.path());
    no_stiff.name = "default_no_stiffening".into();
    no_stiff.output.dir = tmp.path().join("ns");
    for e in &mut no_stiff.effects {
        if e.name == "stiffening" {
            e.enabled = false;
        }
    }
    let r2 = run(&no_stiff);
    println!(
        "stiffening off: energy balance error {:.3e}",
        r2.summary.energy_balance_error
    );
    assert!(r2.summary.energy_balance_error < 1e-6);

    // A prescribed motion's work: lifting the arm 0.2 m takes m g Δd plus the vibration
    // energy left at the end.
    let r3 = run(&example("vertical_move", tmp.path()));
    let s3 = &r3.summary;
    let p = &s3.resolved_scene.parameters;
    let val = |n: &str| p.iter().find(|x| x.name == n).unwrap().value;
    let mg = (val("mB") + val("rho") * val("L") + val("mC")) * val("g");
    let work_d = s3.work_j["d"];
    println!(
        "vertical move: work of d = {work_d:.6} J, m g Δd = {:.6} J, balance error {:.2e}",
        mg * 0.2,
        s3.energy_balance_error
    );
    assert!(s3.energy_balance_error < 1e-7);
    // The integrated drive power against the sampled drive force times the sampled
    // rate (trapezoid on 2 ms samples).
    let csv = Csv::read(&r3.dir.join("timeseries.csv"));
    let (t, f, v) = (csv.col("t"), csv.col("d_drive"), csv.col("d_dot"));
    let quad: f64 = (1..t.len())
        .map(|k| 0.5 * (t[k] - t[k - 1]) * (f[k] * v[k] + f[k - 1] * v[k - 1]))
        .sum();
    println!("  trapezoid of d_drive * d_dot: {quad:.6} J");
    assert!((quad - work_d).abs() < 1e-4 * work_d);
    // Mostly m g Δd; the rest is the sag and vibration of the arm, which starts
    // undeflected under gravity.
    assert!((work_d - mg * 0.2).abs() < 0.05 * mg * 0.2);
}

fn spinup(omega: f64, modes: usize, stiffening: bool, dir: &Path) -> RunReport {
    run(&spinup_scene(omega, modes, stiffening, dir))
}

fn spinup_scene(omega: f64, modes: usize, stiffening: bool, dir: &Path) -> Scene {
    let text = std::fs::read_to_string(scenes_dir().join("spinup.toml"))
        .unwrap()
        .replace(
            "modes = { v = 4, w = 4 }",
            &format!("modes = {{ v = {modes}, w = {modes} }}"),
        );
    let name = format!("spinup_{omega}_{modes}_{stiffening}");
    let mut s = scene_text(&text, &name, dir);
    s.output.every = 0.02;
    s.output.plots = false;
    if let Some(p) = s.prescribed.iter_mut().find(|p| p.name == "theta") {
        if let model_runtime::scene::Motion::Spinup { omega: o, .. } = &mut p.motion {
            *o = omega;
        }
    }
    for e in &mut s.effects {
        if e.name == "stiffening" {
            e.enabled = stiffening;
        }
    }
    s
}

#[test]
fn spin_up_stays_bounded_and_diverges_without_stiffening() {
    let tmp = tempfile::tempdir().unwrap();
    let t0 = Instant::now();
    let r = spinup(10.0, 4, true, tmp.path());
    let wall = t0.elapsed().as_secs_f64();
    let s = &r.summary;
    let (peak, t_peak) = (s.signals["max_abs_v_tip"], s.signals["max_abs_v_tip_t"]);
    println!(
        "spin-up Ωs = 10, v = 4: max |v_tip| = {peak:.6} m at t = {t_peak:.3} s, final {:.5} m; {} steps, wall {wall:.3} s",
        s.signals["final_v_tip"], s.steps
    );
    let csv = Csv::read(&r.dir.join("timeseries.csv"));
    let (t, v) = (csv.col("t"), csv.col("v_tip"));
    let max_after = t
        .iter()
        .zip(&v)
        .filter(|(t, _)| **t >= 20.0)
        .fold(0.0_f64, |m, (_, v)| m.max(v.abs()));
    // Bounded: below the static tip deflection of a non-rotating cantilever under the
    // peak angular acceleration (2Ω/Ts) ρ x, 11 ρ a L⁵ / (120 EI) = 1.05 m, and the free
    // vibration after the spin-up does not grow.
    assert!(peak < 1.05 && peak > 0.1);
    assert!(max_after < peak);
    // The drive torque: the rigid inertia times the peak acceleration, plus a little.
    let inertia = 1.2 * 1000.0 / 3.0 + 0.05;
    let rigid = inertia * 2.0 * 10.0 / 15.0;
    let torque = s.signals["max_abs_theta_drive"];
    println!("max drive torque {torque:.3} N m vs rigid {rigid:.3} N m");
    assert!((torque - rigid).abs() < 0.03 * rigid);

    let r4 = spinup(4.0, 4, true, tmp.path());
    println!(
        "spin-up Ωs = 4, v = 4: max |v_tip| = {:.6} m at t = {:.3} s",
        r4.summary.signals["max_abs_v_tip"], r4.summary.signals["max_abs_v_tip_t"]
    );
    assert!(r4.summary.signals["max_abs_v_tip"] < peak);

    // Without geometric stiffening the spinning beam loses its bending stiffness
    // (Ω > ω₁ = 3.8 rad/s) and diverges (Kane, Ryan & Banerjee's point).
    // The validity monitor stops it as failed once the deflection passes the link's
    // length (10 m): a divergence is never reported as a completed run.
    let bad = spinup_scene(10.0, 4, false, tmp.path());
    match driver::run_scene(&bad, &RunOptions::default()) {
        Err(DriverError::RunFailed {
            message, summary, ..
        }) => {
            println!(
                "without stiffening: max |v_tip| = {:.3e} m at t = {:.3} s: {message}",
                summary.signals["max_abs_v_tip"], summary.t_end
            );
            assert!(summary.signals["max_abs_v_tip"] > 10.0);
            assert!(message.contains("blew up"), "{message}");
        }
        other => panic!("the unstiffened spin-up should diverge and fail: {other:?}"),
    }
}

#[test]
fn spin_up_peak_converges_with_the_number_of_modes() {
    let tmp = tempfile::tempdir().unwrap();
    let mut peaks = Vec::new();
    for n in [1, 2, 4, 6, 8] {
        let t0 = Instant::now();
        let r = spinup(10.0, n, true, tmp.path());
        let p = r.summary.signals["max_abs_v_tip"];
        println!(
            "v = w = {n}: max |v_tip| = {p:.7} m at t = {:.4} s ({} steps, {:.3} s wall)",
            r.summary.signals["max_abs_v_tip_t"],
            r.summary.steps,
            t0.elapsed().as_secs_f64()
        );
        peaks.push(p);
    }
    let d: Vec<f64> = peaks.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    println!(
        "successive differences: {:?}",
        d.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>()
    );
    assert!(d[3] < d[1] && d[2] < d[1]);
    assert!(d[3] < 1e-3 * peaks[4]);
}

/// Frequencies of the KRB beam (no payload), d held, θ at a constant rate.
fn rotating_frequencies(omega: f64) -> Vec<f64> {
    let text = format!(
        r#"
model = "flexible_arm"
modes = {{ v = 4, w = 4 }}
duration = 1.0
effects_off = ["gravity", "base_damping", "internal_damping"]
[parameters]
L = 10.0
rho = 1.2
E = 7.0e10
A = 4.0e-4
Iz = 2.0e-7
Iy = 2.0e-7
mC = 0.0
I1C = 0.0
I2C = 0.0
I3C = 0.0
[prescribed]
theta = {{ kind = "rate", omega = {omega:?} }}
d = "fixed"
"#
    );
    model_runtime::registry::install(models::MODELS);
    let scene = driver::parse(&text, "rotating.toml").expect("valid");
    let (_, lin) = driver::linearize_scene(&scene, Basis::Eigenfunctions).expect("linearizes");
    let f = driver::natural_frequencies(&lin).expect("frequencies");
    assert!(f.stiffness_asymmetry < 1e-10, "{}", f.stiffness_asymmetry);
    f.frequencies_rad_s
}

#[test]
fn natural_frequencies_match_the_cantilever_and_southwell() {
    let scale = (7.0e10_f64 * 2.0e-7 / (1.2 * 1.0e4)).sqrt();
    let w0 = rotating_frequencies(0.0);
    let exact = [
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
    ];
    println!("Ω = 0: {:?}", &w0[..4]);
    for (k, b) in exact.iter().enumerate() {
        // v and w have the same stiffness: each cantilever frequency appears twice.
        for j in [2 * k, 2 * k + 1] {
            let rel = (w0[j] - b * b * scale).abs() / (b * b * scale);
            assert!(rel < 1e-9, "mode {j}: {} vs {}", w0[j], b * b * scale);
        }
    }
    let om = 0.3;
    let w = rotating_frequencies(om);
    // In-plane (v): ω² = ω₀² + (K − 1)Ω²; out-of-plane (w): ω² = ω₀² + KΩ², with the
    // Southwell coefficient K = 1.1933 of the fundamental mode of a uniform cantilever.
    let kv = (w[0] * w[0] - w0[0] * w0[0]) / (om * om);
    let kw = (w[1] * w[1] - w0[1] * w0[1]) / (om * om);
    println!("Southwell: in-plane {kv:.5} (expect 0.1933), out-of-plane {kw:.5} (expect 1.1933)");
    assert!((kv - 0.1933).abs() < 0.003);
    assert!((kw - 1.1933).abs() < 0.003);
}

#[test]
fn linearization_matches_differences_of_the_equations() {
    model_runtime::registry::install(models::MODELS);
    let scene = driver::load(&scenes_dir().join("default.toml")).unwrap();
    let (plan, lin) = driver::linearize_scene(&scene, Basis::Eigenfunctions).unwrap();
    let (model, _) = driver::build_model(&scene, Basis::Eigenfunctions).unwrap();
    let n = model.dim();
    let nf = plan.free.len();
    // x' = F(x) for the unknowns, written out from the Model trait alone.
    let rhs = |qf: &[f64], uf: &[f64], inputs: &[f64]| -> Vec<f64> {
        let mut q = plan.q0.clone();
        let mut u = plan.u0.clone();
        for (k, &i) in plan.free.iter().enumerate() {
            q[i] = qf[k];
            u[i] = uf[k];
        }
        let mut m = vec![0.0; n * n];
        model.mass(&q, plan.effects, &mut m).unwrap();
        let mut f = vec![0.0; n];
        model
            .forces(
                &model_runtime::model::Point {
                    t: 0.0,
                    q: &q,
                    u: &u,
                    inputs,
                    frac: &u,
                    effects: plan.effects,
                },
                &mut f,
            )
            .unwrap();
        let mm = nalgebra::DMatrix::from_fn(nf, nf, |r, c| m[plan.free[r] * n + plan.free[c]]);
        let ff = nalgebra::DVector::from_fn(nf, |r, _| f[plan.free[r]]);
        let a = mm.cholesky().unwrap().solve(&ff);
        uf.iter().copied().chain(a.iter().copied()).collect()
    };
    let q0: Vec<f64> = plan.free.iter().map(|&i| plan.q0[i]).collect();
    let u0: Vec<f64> = plan.free.iter().map(|&i| plan.u0[i]).collect();
    let inputs = [0.5, 0.0];
    let mut worst: f64 = 0.0;
    let amax = lin.a.abs().max();
    for j in 0..2 * nf {
        let h = 1e-6;
        let (mut qp, mut up, mut qm, mut um) = (q0.clone(), u0.clone(), q0.clone(), u0.clone());
        if j < nf {
            qp[j] += h;
            qm[j] -= h;
        } else {
            up[j - nf] += h;
            um[j - nf] -= h;
        }
        let fp = rhs(&qp, &up, &inputs);
        let fm = rhs(&qm, &um, &inputs);
        for i in 0..2 * nf {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            worst = worst.max((fd - lin.a[(i, j)]).abs() / amax);
        }
    }
    println!("A vs central differences: worst {worst:.2e} of max |A| = {amax:.3e}");
    assert!(worst < 1e-7);
    // B: unit torque → the unknowns' accelerations.
    let f1 = rhs(&q0, &u0, &[1.0, 0.0]);
    let f0 = rhs(&q0, &u0, &[0.0, 0.0]);
    for i in 0..2 * nf {
        assert!((f1[i] - f0[i] - lin.b[(i, 0)]).abs() < 1e-9 * lin.b.abs().max());
    }
}

#[test]
fn every_example_scene_validates() {
    model_runtime::registry::install(models::MODELS);
    let infos = model_runtime::registry::model_infos();
    for entry in std::fs::read_dir(scenes_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            model_runtime::scene::load_scene(&path, &infos)
                .unwrap_or_else(|e| panic!("{}:\n{}", path.display(), e.render()));
        }
    }
    assert_eq!(RunStatus::Completed, RunStatus::Completed);
}

/// `w = "static"`: the driver starts the arm at the deflection that balances the loads.
/// Truth: the Euler–Bernoulli cantilever under its weight and a tip weight,
/// δ = ρgL⁴/(8EI) + m_C g L³/(3EI), exact for polynomial modes (the deflection is a
/// quartic); and a held arm started there stays at rest.
#[test]
fn static_initial_position_is_the_cantilever_sag_and_stays_at_rest() {
    let tmp = tempfile::tempdir().unwrap();
    let text = r#"
model = "flexible_arm"
modes = { v = 4, w = 4 }
duration = 0.5
effects_off = ["internal_damping"]
[initial]
w = "static"
[prescribed]
theta = "fixed"
d = "fixed"
[solver]
method = "dopri5"
rtol = 1e-10
atol = 1e-14
[output]
every = 0.01
plots = false
"#;
    let scene = scene_text(text, "static_sag", tmp.path());
    let options = RunOptions {
        basis: Basis::Polynomials,
        ..RunOptions::default()
    };
    let r = driver::run_scene(&scene, &options).unwrap();
    let p = &r.summary.resolved_scene.parameters;
    let val = |n: &str| p.iter().find(|x| x.name == n).unwrap().value;
    let (ei, l, g) = (val("E") * val("Iy"), val("L"), val("g"));
    let exact = -(val("rho") * g * l.powi(4) / (8.0 * ei) + val("mC") * g * l.powi(3) / (3.0 * ei));
    let w = Csv::read(&r.dir.join("timeseries.csv")).col("w_tip");
    let drift = w.iter().fold(0.0_f64, |m, x| m.max((x - w[0]).abs()));
    println!(
        "static sag {:.12e} m (cantilever {exact:.12e} m), drift at rest {drift:.2e} m",
        w[0]
    );
    assert!((w[0] - exact).abs() <= 1e-10 * exact.abs());
    assert!(drift <= 1e-9 * exact.abs());
    // At rest the run exchanges no energy: the balance is measured against the floor (it
    // read 1.0 against its own vanishing scale before).
    let s = &r.summary;
    println!(
        "at rest: balance {:.2e} ({}), scale {:.2e} J, floor {:.2e} J",
        s.energy_balance_error,
        s.energy_balance_measure,
        s.energy_balance_scale_j,
        s.energy_balance_floor_j
    );
    assert_eq!(s.energy_balance_measure, "absolute_floor");
    assert!(s.energy_balance_error < 1e-3, "{}", s.energy_balance_error);
    // 8 polynomial modes (condition number ~1e10): the Newton stops at the rounding
    // floor of the residual instead of waiting for steps that never shrink.
    // Only the start matters here: a short run (8 polynomial modes are stiff for DOPRI5).
    let eight = text
        .replace("modes = { v = 4, w = 4 }", "modes = { v = 8, w = 8 }")
        .replace("duration = 0.5", "duration = 1e-6")
        .replace("every = 0.01", "every = 1e-6");
    let r8 = driver::run_scene(&scene_text(&eight, "static_sag_8", tmp.path()), &options).unwrap();
    let w8 = Csv::read(&r8.dir.join("timeseries.csv")).col("w_tip");
    println!(
        "8 polynomial modes: static sag {:.12e} m, error {:.2e}",
        w8[0],
        (w8[0] - exact) / exact
    );
    assert!((w8[0] - exact).abs() <= 1e-8 * exact.abs());

    // A prescribed coordinate cannot be solved for (refused where it is written); one an
    // effect removes stays at 0.
    let held = text.replace("w = \"static\"", "w = \"static\"\nd = \"static\"");
    let e = driver::parse(&held, "static_held.toml")
        .unwrap_err()
        .render();
    assert!(
        e.contains("prescribed motion") && e.contains("d = \"static\""),
        "{e}"
    );
    let off = text.replace(
        "effects_off = [\"internal_damping\"]",
        "effects_off = [\"vertical\", \"vw_coupling\"]",
    );
    let r = driver::run_scene(&scene_text(&off, "static_off", tmp.path()), &options).unwrap();
    assert!(!r.summary.unknowns.iter().any(|u| u.starts_with('w')));
    // Only "static" is a valid word.
    let bad = text.replace("w = \"static\"", "w = \"rest\"");
    model_runtime::registry::install(models::MODELS);
    let e = driver::parse(&bad, "bad.toml").unwrap_err().render();
    println!("{e}");
    assert!(
        e.contains("bad.toml:7:5") && e.contains("\"static\""),
        "{e}"
    );
}

/// Free vibration: gravity, damping and torque off, nothing prescribed, an initial
/// deflection of the first v and w modes. Returns the relative energy drift.
fn free_vibration(amplitude: f64, rtol: f64, extra_off: &str, dir: &Path) -> f64 {
    let text = format!(
        r#"
model = "flexible_arm"
modes = {{ v = 2, w = 2 }}
duration = 0.5
effects_off = ["gravity", "base_damping", "internal_damping"{extra_off}]
[initial]
v = [{amplitude}, 0]
w = [{amplitude}, 0]
[solver]
method = "dopri5"
rtol = {rtol:e}
atol = 1e-14
[output]
every = 1e-3
plots = false
"#
    );
    let name = format!("free_{amplitude}_{rtol:e}{}", extra_off.len());
    let r = run(&scene_text(&text, &name, dir));
    let s = &r.summary;
    assert!(s.work_j.is_empty() && s.dissipated_j.is_empty());
    assert!(s.energy_initial_j > 0.0);
    s.energy_balance_error
}
