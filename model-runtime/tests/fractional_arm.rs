//! Fractional internal damping E(1 + κD^α) on the compiled arm.
//!
//! Truths used (none from the fractional module itself):
//! * α → 1: D^(1−δ) q = I^δ q̇ = q̇ + O(δ), so the run converges to the Kelvin–Voigt run
//!   (exact q̇, no history) linearly in δ.
//! * With the hub held, gravity off and small amplitude, the arm is linear and its
//!   damping is κ K D^α q with K the elastic stiffness (checked on the α = 1
//!   linearization), so the modes of (M, K) decouple and each obeys
//!   m η'' + k(η + κ D^α η) = 0. Its exact free response (Laplace inversion: the pole pair
//!   of m s² + kκ s^α + k plus the branch-cut integral along the negative real axis, both
//!   computed here independently) and its pole give the decay rate and frequency.
//! * The kernel error in summary.json against a dense comparison of the SOE kernel with
//!   t^(−α)/Γ(1−α); the step error against its order 3 − α under step halving.

use std::f64::consts::PI;
use std::path::Path;

use model_runtime::driver::{self, RunOptions, RunReport};
use model_runtime::fractional::SoeKernel;
use model_runtime::model::Basis;
use model_runtime::scene::Scene;
use nalgebra::{Complex, DMatrix};

fn scene_text(text: &str, name: &str, dir: &Path) -> Scene {
    model_runtime::registry::install(models::MODELS);
    let mut s = driver::parse(text, &format!("{name}.toml"))
        .unwrap_or_else(|e| panic!("scene {name} does not validate:\n{}", e.render()));
    s.output.dir = dir.join(name);
    s
}

fn run(scene: &Scene) -> RunReport {
    match driver::run_scene(scene, &RunOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("run of {} failed: {e}", scene.name),
    }
}

/// Columns of timeseries.csv by name.
fn columns(dir: &Path, names: &[&str]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .unwrap_or_else(|| panic!("no column {n}"))
        })
        .collect();
    let mut cols = vec![Vec::new(); names.len()];
    for l in lines {
        let row: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        for (c, &j) in cols.iter_mut().zip(&idx) {
            c.push(row[j]);
        }
    }
    cols
}

fn summary_json(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json parses")
}

/// The planar arm swung by a smooth torque pulse and left to ring down, with the given
/// `[damping]` and `[solver]` lines and output interval.
fn swing_text(alpha: f64, damping: &str, solver: &str, every: f64) -> String {
    format!(
        r#"
model = "flexible_arm"
modes = {{ v = 2, w = 2 }}
duration = 0.5
effects_off = ["gravity", "vertical", "vw_coupling", "hub_translation"]
[parameters]
alpha = {alpha}
[inputs]
T = {{ kind = "table", points = [[0.0, 0.0], [0.1, 0.4], [0.2, 0.4], [0.3, 0.0]] }}
[damping]
{damping}
[solver]
{solver}
[output]
every = {every}
plots = false
"#
    )
}

/// The swing under DOPRI5 at a tight tolerance.
fn swing(alpha: f64, method: &str, name: &str, dir: &Path) -> Scene {
    let text = swing_text(
        alpha,
        &format!("method = \"{method}\""),
        "method = \"dopri5\"\nrtol = 1e-9\natol = 1e-13",
        0.002,
    );
    scene_text(&text, name, dir)
}

#[test]
fn alpha_to_one_reproduces_kelvin_voigt_at_first_order() {
    let tmp = tempfile::tempdir().unwrap();
    let kv = run(&swing(1.0, "soe", "kv", tmp.path()));
    assert_eq!(kv.summary.damping.law, "kelvin-voigt");
    let reference = columns(&kv.dir, &["v_tip", "theta"]);
    let scale: Vec<f64> = reference
        .iter()
        .map(|c| c.iter().fold(0.0f64, |m, x| m.max(x.abs())))
        .collect();
    let deviation = |r: &RunReport| -> f64 {
        let cols = columns(&r.dir, &["v_tip", "theta"]);
        cols.iter()
            .zip(&reference)
            .zip(&scale)
            .map(|((a, b), s)| {
                a.iter()
                    .zip(b)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / s))
            })
            .fold(0.0, f64::max)
    };
    for method in ["soe", "full-memory"] {
        let mut devs = Vec::new();
        for delta in [0.1, 0.01, 0.001] {
            let r = run(&swing(
                1.0 - delta,
                method,
                &format!("{method}{delta}"),
                tmp.path(),
            ));
            assert_eq!(r.summary.damping.law, "fractional");
            let d = deviation(&r);
            println!(
                "{method}: α = 1 − {delta}: max |Δ| / max |KV| over v_tip, θ = {d:.4e} ({} steps, KV {})",
                r.summary.steps, kv.summary.steps
            );
            devs.push(d);
        }
        // D^(1−δ)q − q̇ = (I^δ − 1) q̇ = O(δ) (the kernel t^(δ−1)/Γ(δ) → Dirac delta with
        // an O(δ) logarithmic correction), so the deviation falls tenfold per decade.
        for w in devs.windows(2) {
            let rate = (w[0] / w[1]).log10();
            println!("{method}: order in δ {rate:.3}");
            assert!((rate - 1.0).abs() < 0.07, "{method}: order {rate}");
        }
        assert!(
            devs[2] < 1e-3,
            "{method}: α = 0.999 within 1e-3 of Kelvin–Voigt"
        );
    }
}

/// Laplace transform of the modal response m η'' + k(η + κ D^α η) = 0, η(0) = 1,
/// η'(0) = 0, with ω² = k/m: H(s) = (s + ω²κ s^(α−1)) / (s² + ω²κ s^α + ω²), from
/// L[D^α η] = s^α H − s^(α−1) (Caputo). Powers are on the principal sheet, given as
/// modulus and argument so that the two sides of the cut are explicit.
fn modal_transform(r: f64, arg: f64, omega2: f64, kappa: f64, alpha: f64) -> Complex<f64> {
    let s = Complex::from_polar(r, arg);
    let sa = Complex::from_polar(r.powf(alpha), alpha * arg);
    let sa1 = Complex::from_polar(r.powf(alpha - 1.0), (alpha - 1.0) * arg);
    (s + sa1 * (omega2 * kappa)) / (s * s + sa * (omega2 * kappa) + omega2)
}

/// The oscillatory root of s² + ω²κ s^α + ω² = 0, by Newton from iω (the test's own
/// solver, independent of `fractional_oscillator_damping_ratio`).
fn pole(omega2: f64, kappa: f64, alpha: f64) -> Complex<f64> {
    let mut s = Complex::new(0.0, omega2.sqrt());
    for _ in 0..60 {
        let f = s * s + s.powf(alpha) * (omega2 * kappa) + omega2;
        let df = s * 2.0 + s.powf(alpha - 1.0) * (omega2 * kappa * alpha);
        s -= f / df;
    }
    s
}

/// The non-oscillatory part of the response: (1/π) ∫₀^∞ e^(−rt) Im H(r e^(−iπ)) dr,
/// by the trapezoidal rule in x = ln r (the integrand decays like e^(αx) to the left and
/// doubly exponentially to the right).
fn branch_cut_part(t: f64, omega2: f64, kappa: f64, alpha: f64) -> f64 {
    let (x_lo, x_hi, dx) = (-120.0, (80.0 / t).ln(), 0.01);
    let n = ((x_hi - x_lo) / dx) as usize;
    let mut sum = 0.0;
    for j in 0..=n {
        let r = (x_lo + j as f64 * dx).exp();
        let w = if j == 0 || j == n { 0.5 } else { 1.0 };
        sum += w * (-r * t).exp() * modal_transform(r, -PI, omega2, kappa, alpha).im * r;
    }
    sum * dx / PI
}

/// The exact response: the residues at the pole pair plus the branch-cut part.
fn exact_modal_response(t: f64, omega2: f64, kappa: f64, alpha: f64) -> f64 {
    let s0 = pole(omega2, kappa, alpha);
    let num = s0 + s0.powf(alpha - 1.0) * (omega2 * kappa);
    let den = s0 * 2.0 + s0.powf(alpha - 1.0) * (omega2 * kappa * alpha);
    2.0 * (num / den * (s0 * t).exp()).re + branch_cut_part(t, omega2, kappa, alpha)
}

/// Extrema (t, value) of a sampled signal, refined by the parabola through three samples.
fn extrema(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let dt = t[1] - t[0];
    (1..y.len() - 1)
        .filter(|&k| (y[k] - y[k - 1]) * (y[k + 1] - y[k]) < 0.0)
        .map(|k| {
            let (a, b, c) = (y[k - 1], y[k], y[k + 1]);
            let p = 0.5 * (a - c) / (a - 2.0 * b + c);
            (t[k] + p * dt, b - 0.25 * (a - c) * p)
        })
        .collect()
}

/// Least-squares slope and intercept of y against x.
fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

/// (σ, ω_d) of a damped oscillation from its extrema: successive extrema of
/// e^(σt) cos(ω_d t + φ) are exactly π/ω_d apart and in ratio e^(σπ/ω_d).
fn decay_and_frequency(ext: &[(f64, f64)]) -> (f64, f64) {
    let ts: Vec<f64> = ext.iter().map(|e| e.0).collect();
    let logs: Vec<f64> = ext.iter().map(|e| e.1.abs().ln()).collect();
    let index: Vec<f64> = (0..ext.len()).map(|k| k as f64).collect();
    let (half_period, _) = line_fit(&index, &ts);
    let (sigma, _) = line_fit(&ts, &logs);
    (sigma, PI / half_period)
}

/// Hub and base held, gravity and base damping off, w removed: the in-plane modes only.
fn held_arm(alpha: f64, kappa: f64, v0: &[f64], duration: f64, name: &str, dir: &Path) -> Scene {
    let v: Vec<String> = v0.iter().map(|x| format!("{x:e}")).collect();
    let text = format!(
        r#"
model = "flexible_arm"
modes = {{ v = 4, w = 4 }}
duration = {duration}
effects_off = ["gravity", "vertical", "vw_coupling", "hub_translation", "base_damping"]
[parameters]
alpha = {alpha}
kappa = {kappa}
[prescribed]
theta = "fixed"
[initial]
v = [{}]
[solver]
method = "dopri5"
rtol = 1e-11
atol = 1e-16
[output]
every = 0.001
plots = false
"#,
        v.join(", ")
    );
    scene_text(&text, name, dir)
}

#[test]
fn modal_damping_ratio_matches_the_fractional_oscillator_pole() {
    let tmp = tempfile::tempdir().unwrap();
    // M and K of the held arm at rest; with α = 1 the damping is in A: it must be κK.
    let kappa_kv = 0.01;
    let (_, lin) = driver::linearize_scene(
        &held_arm(1.0, kappa_kv, &[0.0; 4], 1.0, "lin", tmp.path()),
        Basis::Eigenfunctions,
    )
    .expect("linearization");
    let (m, k) = (&lin.mass, &lin.stiffness);
    let c = &lin.velocity_jacobian();
    assert_eq!(m.nrows(), 4, "unknowns v1..v4");
    let defect = (c + k * kappa_kv).norm() / (k * kappa_kv).norm();
    println!("‖∂f/∂q̇ + κK‖ / ‖κK‖ = {defect:.2e}");
    assert!(defect < 1e-10, "internal damping is κ K applied to D^α q");
    // Modes of (M, K): M = L Lᵀ, L⁻¹ K L⁻ᵀ = Y Λ Yᵀ, Φ = L⁻ᵀ Y, η = Yᵀ Lᵀ q.
    let l = m.clone().cholesky().expect("M is SPD").l();
    let l_inv = l.clone().try_inverse().unwrap();
    let ks = &l_inv * k * l_inv.transpose();
    let eig = nalgebra::SymmetricEigen::new((&ks + ks.transpose()) * 0.5);
    let first = eig.eigenvalues.imin();
    let omega2 = eig.eigenvalues[first];
    let y1 = eig.eigenvectors.column(first).into_owned();
    let phi1 = l_inv.transpose() * &y1;
    let to_modal: DMatrix<f64> = eig.eigenvectors.transpose() * l.transpose();
    println!(
        "mode 1: ω = {:.6} rad/s, φ₁ = {:.4e}",
        omega2.sqrt(),
        phi1.transpose()
    );

    let amplitude = 1e-4 / phi1.amax();
    let v0: Vec<f64> = phi1.iter().map(|x| x * amplitude).collect();
    for (alpha, kappa) in [(0.5, 0.01), (0.8, 0.0025)] {
        let r = run(&held_arm(
            alpha,
            kappa,
            &v0,
            3.0,
            &format!("free{alpha}"),
            tmp.path(),
        ));
        let cols = columns(&r.dir, &["t", "v1", "v2", "v3", "v4"]);
        let t = &cols[0];
        let eta: Vec<Vec<f64>> = (0..4)
            .map(|j| {
                (0..t.len())
                    .map(|i| {
                        (0..4)
                            .map(|c| to_modal[(j, c)] * cols[1 + c][i])
                            .sum::<f64>()
                    })
                    .collect()
            })
            .collect();
        let eta1: Vec<f64> = eta[first].iter().map(|x| x / amplitude).collect();
        let leak = (0..4)
            .filter(|&j| j != first)
            .map(|j| eta[j].iter().fold(0.0f64, |m, x| m.max(x.abs())) / amplitude)
            .fold(0.0, f64::max);
        // The whole response against its exact Laplace inversion.
        let err = t
            .iter()
            .zip(&eta1)
            .step_by(10)
            .map(|(&ti, &e)| (e - exact_modal_response(ti.max(1e-9), omega2, kappa, alpha)).abs())
            .fold(0.0, f64::max);
        // The non-oscillatory part decays only like κ t^(−α)/Γ(1−α) (about 0.6 % of the
        // initial amplitude at t = 1 s for α = 0.5), enough to bias a log decrement of
        // the raw peaks; it is computed exactly and removed, which leaves the pole pair.
        let oscillatory: Vec<f64> = t
            .iter()
            .zip(&eta1)
            .map(|(&ti, &e)| {
                if ti < 0.05 {
                    e
                } else {
                    e - branch_cut_part(ti, omega2, kappa, alpha)
                }
            })
            .collect();
        let window = |ext: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            ext.into_iter().filter(|e| e.0 > 0.1).collect()
        };
        let (sigma, omega_d) = decay_and_frequency(&window(extrema(t, &oscillatory)));
        let (sigma_raw, _) = decay_and_frequency(&window(extrema(t, &eta1)));
        let s0 = pole(omega2, kappa, alpha);
        let zeta = -sigma / sigma.hypot(omega_d);
        let zeta_pole = -s0.re / s0.norm();
        let (wd_lib, zeta_lib) = model_runtime::fractional::fractional_oscillator_damping_ratio(
            1.0, omega2, kappa, alpha,
        )
        .unwrap();
        println!(
            "α = {alpha}, κ = {kappa}: pole {s0:.6}, ζ = {zeta_pole:.6e} (library {zeta_lib:.6e}, ω_d {wd_lib:.6})"
        );
        println!(
            "  measured σ = {sigma:.6} (raw peaks {sigma_raw:.6}), ω_d = {omega_d:.6}, ζ = {zeta:.6e}; \
             other modes ≤ {leak:.1e}; max |η₁ − exact| = {err:.2e} ({} steps)",
            r.summary.steps
        );
        assert!(leak < 1e-6, "modes stay decoupled");
        assert!(err < 5e-6, "free response matches the exact inversion");
        assert!((sigma - s0.re).abs() < 1e-4 * s0.re.abs(), "decay rate");
        assert!((omega_d - s0.im).abs() < 1e-6 * s0.im, "damped frequency");
        assert!((zeta - zeta_pole).abs() < 1e-4 * zeta_pole, "damping ratio");
        assert!((zeta_lib - zeta_pole).abs() < 1e-10 * zeta_pole);
        assert!((wd_lib - s0.im).abs() < 1e-10 * s0.im);
    }
}

fn swing_rk4(alpha: f64, method: &str, tol: f64, dt: f64, name: &str, dir: &Path) -> Scene {
    scene_text(&swing_rk4_text(alpha, method, tol, dt), name, dir)
}

/// The swing under RK4 at step `dt` (SOE at tolerance `tol`).
fn swing_rk4_text(alpha: f64, method: &str, tol: f64, dt: f64) -> String {
    let damping = if method == "soe" {
        format!("method = \"{method}\"\ntol = {tol:e}")
    } else {
        format!("method = \"{method}\"")
    };
    swing_text(
        alpha,
        &damping,
        &format!("method = \"rk4\"\ndt = {dt:e}"),
        0.01,
    )
}

#[test]
fn summary_reports_kernel_and_step_errors_separately() {
    let tmp = tempfile::tempdir().unwrap();
    let alpha = 0.5;
    let tol = 1e-8;
    let soe = run(&swing_rk4(alpha, "soe", tol, 1e-3, "soe", tmp.path()));
    let s = summary_json(&soe.dir);
    let kernel_error = s["fractional_kernel_error"].as_f64().unwrap();
    let step_error = s["fractional_step_error"].as_f64().unwrap();
    let range = &s["damping"]["kernel_range"];
    let (delta, horizon) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
    let terms = s["damping"]["kernel_terms"].as_u64().unwrap();
    println!(
        "SOE tol {tol:e}: K = {terms}, [δ, T] = [{delta:e}, {horizon}], kernel error {kernel_error:.3e}, step error {step_error:.3e}"
    );
    assert!(kernel_error > 0.0 && kernel_error <= tol);
    assert!(delta <= 1e-3 && horizon >= 0.5);

    // The reported kernel error against a dense direct comparison of the same kernel
    // with t^(−α)/Γ(1−α): 400 points per unit of ln t, offset from any construction grid.
    let kernel = SoeKernel::new(alpha, delta, horizon, tol).unwrap();
    assert_eq!(kernel.len() as u64, terms);
    let g = libm::tgamma(1.0 - alpha);
    let span = (horizon / delta).ln();
    let n = (400.0 * span) as usize;
    let dense = (0..=n)
        .map(|j| delta * (span * (j as f64 + 0.37).min(n as f64) / n as f64).exp())
        .map(|u| {
            let exact = u.powf(-alpha) / g;
            (kernel.value(u) - exact).abs() / exact
        })
        .fold(0.0, f64::max);
    println!("dense max relative kernel error {dense:.4e} vs reported {kernel_error:.4e}");
    assert!(
        (dense - kernel_error).abs() < 0.05 * dense,
        "reported = dense maximum to 5 %"
    );

    // Full memory: no kernel error, the same step error (same scheme, same steps).
    let full = run(&swing_rk4(
        alpha,
        "full-memory",
        tol,
        1e-3,
        "full",
        tmp.path(),
    ));
    let f = summary_json(&full.dir);
    assert_eq!(f["fractional_kernel_error"].as_f64(), Some(0.0));
    let full_step = f["fractional_step_error"].as_f64().unwrap();
    assert!((full_step - step_error).abs() < 1e-4 * step_error);

    // Step halving: the estimate falls like h^(3−α).
    let half = run(&swing_rk4(alpha, "soe", tol, 5e-4, "half", tmp.path()));
    let step_half = summary_json(&half.dir)["fractional_step_error"]
        .as_f64()
        .unwrap();
    let observed = (step_error / step_half).log2();
    println!("step error {step_error:.3e} → {step_half:.3e} on halving h: order {observed:.3}");
    assert!((observed - (3.0 - alpha)).abs() < 0.2, "order {observed}");

    // Kelvin–Voigt: D¹q = q̇ exactly, nothing to report; internal damping off: null.
    let kv = run(&swing_rk4(1.0, "soe", tol, 1e-3, "kv", tmp.path()));
    let k = summary_json(&kv.dir);
    assert_eq!(k["fractional_kernel_error"].as_f64(), Some(0.0));
    assert_eq!(k["fractional_step_error"].as_f64(), Some(0.0));
    let off = swing_rk4_text(alpha, "soe", tol, 1e-3).replace(
        r#""hub_translation"]"#,
        r#""hub_translation", "internal_damping"]"#,
    );
    let o = summary_json(&run(&scene_text(&off, "off", tmp.path())).dir);
    assert!(o["fractional_kernel_error"].is_null() && o["fractional_step_error"].is_null());
}
