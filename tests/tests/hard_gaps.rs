//! Issue 14's remaining hard cases (`scenes/hard/`): damping extremes and discontinuous
//! inputs. Each runs at three steps h, h/2, h/4 and the test asserts the observed order of
//! the whole history's differences, log2(|r_h − r_h/2| / |r_h/2 − r_h/4|), against the
//! order theory gives for the method and the scene, not merely that the run finished.
//! The overdamped case also holds its linearization against the closed form of
//! stiffness-proportional damping, and two cases report their mode-count refinement.

use std::path::{Path, PathBuf};

use model_runtime::driver::{self, RunOptions, RunStatus};
use model_runtime::model::Basis;
use model_runtime::scene::{Scene, Solver};
use workspace_tests::histories::{max_abs_diff, successive_diffs};

fn hard(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/hard")
        .join(file)
}

fn load(file: &str, edit: impl Fn(String) -> String) -> Scene {
    model_runtime::registry::install(models::MODELS);
    let path = hard(file);
    let text = edit(std::fs::read_to_string(&path).expect("scene"));
    driver::parse(&text, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{file}:\n{}", e.render()))
}

/// Run into `dir`; every CSV value finite; the named columns.
fn run(mut s: Scene, dir: &Path, columns: &[&str]) -> (Vec<Vec<f64>>, driver::Summary) {
    s.output.dir = dir.to_path_buf();
    s.output.plots = false;
    let r = driver::run_scene(&s, &RunOptions::default())
        .unwrap_or_else(|e| panic!("{} failed: {e}", s.name));
    assert_eq!(r.summary.status, RunStatus::Completed);
    let csv = workspace_tests::histories::Csv::read(&r.dir.join("timeseries.csv"));
    for row in &csv.rows {
        assert!(
            row.iter().all(|x| x.is_finite()),
            "non-finite value: {row:?}"
        );
    }
    let cols = columns.iter().map(|c| csv.column(c)).collect();
    (cols, r.summary)
}

/// Observed orders per column from runs at the three solvers.
fn orders(file: &str, solvers: [Solver; 3], columns: &[&str], tmp: &Path) -> Vec<f64> {
    let runs: Vec<Vec<Vec<f64>>> = solvers
        .iter()
        .enumerate()
        .map(|(k, &solver)| {
            let mut s = load(file, |t| t);
            s.solver = solver;
            run(s, &tmp.join(format!("{file}-{k}")), columns).0
        })
        .collect();
    columns
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let (d1, d2) = successive_diffs(&runs[0][c], &runs[1][c], &runs[2][c]);
            let p = (d1 / d2).log2();
            println!("{file} {name}: differences {d1:.3e}, {d2:.3e}; observed order {p:.3}");
            p
        })
        .collect()
}

fn rk4(h: f64) -> [Solver; 3] {
    [h, h / 2.0, h / 4.0].map(|dt| Solver::Rk4 { dt })
}

/// α < 1: the fractional operator's piecewise-quadratic history is O(h^(3−α))
/// (docs/fractional-damping.md), so RK4 converges at 3 − α at the least; at α = 0.05 the
/// operator's error constant is small and RK4's own fourth order shows at these steps.
#[test]
fn fractional_damping_near_alpha_0_converges_at_least_at_3_minus_alpha() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for p in orders(
        "damping_alpha_005.toml",
        rk4(2e-3),
        &["v_tip", "w_tip"],
        tmp.path(),
    ) {
        assert!((2.85..4.3).contains(&p), "order {p}");
    }
}

#[test]
fn fractional_damping_near_alpha_1_converges_at_3_minus_alpha() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for p in orders(
        "damping_alpha_0999.toml",
        rk4(2e-3),
        &["v_tip", "w_tip"],
        tmp.path(),
    ) {
        assert!((1.8..2.25).contains(&p), "order {p} (3 - alpha = 2.001)");
    }
}

/// α = 1 is Kelvin–Voigt: no memory, D¹q = q̇ is a state, RK4 keeps order 4.
#[test]
fn kelvin_voigt_damping_keeps_fourth_order() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for p in orders(
        "damping_kelvin_voigt.toml",
        rk4(2e-3),
        &["v_tip", "w_tip"],
        tmp.path(),
    ) {
        assert!((3.8..5.0).contains(&p), "order {p}");
    }
}

/// κ = 0.1 s overdamps the first mode. Kelvin–Voigt damping E κ ∂ₜ of the bending
/// stiffness is stiffness-proportional, C = κK, so a mode of undamped frequency ω gets
/// ζ = κω/2 and, overdamped, the real eigenvalues −ω(ζ ± √(ζ² − 1)). The damped
/// linearization has them (ω from the undamped one), and generalized-α, unconditionally
/// stable with the highest mode at −κω_max² ≈ −2.4e5 1/s, converges at order 2.
#[test]
fn overdamped_first_mode_is_real_and_generalized_alpha_converges_at_second_order() {
    let undamped = load("overdamped.toml", |t| {
        t.replace("kappa = 0.1", "kappa = 0.0")
    });
    let (_, lin) = driver::linearize_scene(&undamped, Basis::Eigenfunctions).expect("lin");
    let fr = driver::natural_frequencies(&lin).expect("frequencies");
    let omega1 = fr
        .frequencies_rad_s
        .iter()
        .copied()
        .find(|w| *w > 1.0)
        .expect("a flexible mode");
    let zeta = 0.1 * omega1 / 2.0;
    assert!(zeta > 1.0, "zeta = {zeta}");
    let (_, lin) = driver::linearize_scene(&load("overdamped.toml", |t| t), Basis::Eigenfunctions)
        .expect("lin");
    let damped = driver::natural_frequencies(&lin).expect("eigenvalues");
    for lambda in [
        -omega1 * (zeta - (zeta * zeta - 1.0).sqrt()),
        -omega1 * (zeta + (zeta * zeta - 1.0).sqrt()),
    ] {
        let nearest = damped
            .state_space_eigenvalues
            .iter()
            .min_by(|a, b| {
                (a.0 - lambda)
                    .hypot(a.1)
                    .total_cmp(&(b.0 - lambda).hypot(b.1))
            })
            .expect("eigenvalues");
        println!("omega1 = {omega1:.4} rad/s, zeta = {zeta:.4}: predicted {lambda:.4}, linearization {nearest:?}");
        assert!(
            nearest.1.abs() <= 1e-9 * lambda.abs(),
            "overdamped: real, got {nearest:?}"
        );
        assert!(
            (nearest.0 - lambda).abs() <= 5e-3 * lambda.abs(),
            "{nearest:?} vs {lambda}"
        );
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let ga = [2e-3, 1e-3, 5e-4].map(|dt| Solver::GeneralizedAlpha { dt, rho_inf: 0.8 });
    for p in orders("overdamped.toml", ga, &["v_tip", "w_tip"], tmp.path()) {
        assert!((1.85..2.2).contains(&p), "order {p}");
    }
}

/// No base damping: RK4's fourth order, and the hub keeps its rate after the pulse up to
/// what the flexible modes exchange with it.
#[test]
fn base_damping_zero_converges_at_fourth_order() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for p in orders(
        "base_undamped.toml",
        rk4(1e-3),
        &["theta", "v_tip", "w_tip"],
        tmp.path(),
    ) {
        assert!((3.8..4.4).contains(&p), "order {p}");
    }
}

/// The torque jumps at three breakpoints; the integrators stop there, so RK4 keeps order 4
/// (stepping across a jump would give order 1 in the state). Inside the ordering: no
/// validity warning.
#[test]
fn bang_bang_at_the_highest_amplitude_keeps_fourth_order_inside_the_ordering() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for p in orders(
        "bang_bang_max.toml",
        rk4(1e-3),
        &["theta", "v_tip", "w_tip"],
        tmp.path(),
    ) {
        assert!((3.8..4.4).contains(&p), "order {p}");
    }
    let (_, summary) = run(
        load("bang_bang_max.toml", |t| t),
        &tmp.path().join("as_is"),
        &[],
    );
    let ratio = summary
        .validity
        .max_deflection_ratio
        .expect("deflection ratio");
    println!(
        "bang_bang_max: max |field|/L = {ratio:.4}, warnings {:?}",
        summary.warnings
    );
    assert!(ratio < 0.1, "{ratio}");
    assert!(ratio > 0.08, "the highest amplitude inside: {ratio}");
    assert!(summary.warnings.is_empty(), "{:?}", summary.warnings);
}

/// 201 breakpoints, a kink in the torque at each: fourth order all the same.
#[test]
fn input_table_with_many_breakpoints_keeps_fourth_order() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for p in orders(
        "input_table_many.toml",
        rk4(1e-3),
        &["theta", "v_tip", "w_tip"],
        tmp.path(),
    ) {
        assert!((3.8..4.4).contains(&p), "order {p}");
    }
}

/// Mode-count refinement of the discontinuous-input cases: the history's change from N to
/// the next compiled N shrinks as N grows (the eigenfunction expansion converges), with
/// ESDIRK at a tolerance far below those changes.
#[test]
fn mode_count_refinement_of_the_discontinuous_inputs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    model_runtime::registry::install(models::MODELS);
    let counts: Vec<usize> = workspace_tests::histories::compiled_counts("flexible_arm", "v")
        .into_iter()
        .filter(|&n| n >= 2)
        .collect();
    assert!(counts.len() >= 3, "compiled: {counts:?}");
    for file in ["bang_bang_max.toml", "input_table_many.toml"] {
        let runs: Vec<Vec<f64>> = counts
            .iter()
            .map(|&n| {
                let mut s = load(file, |t| {
                    t.replace(
                        "modes = { v = 4, w = 4 }",
                        &format!("modes = {{ v = {n}, w = {n} }}"),
                    )
                });
                // RK4 at the scenes' step is past its stability limit from 6 modes on.
                s.solver = Solver::Esdirk {
                    rtol: 1e-9,
                    atol: 1e-11,
                    max_step: None,
                };
                run(s, &tmp.path().join(format!("{file}-{n}")), &["v_tip"]).0[0].clone()
            })
            .collect();
        let diffs: Vec<f64> = runs
            .windows(2)
            .map(|w| max_abs_diff(&w[0], &w[1]))
            .collect();
        println!("{file}: v_tip change between mode counts {counts:?}: {diffs:?}");
        for w in diffs.windows(2) {
            assert!(w[1] < w[0], "{file}: {diffs:?}");
        }
    }
}

/// A prescribed motion whose acceleration jumps (`rate-ramp`: θ̈ = Ω/Ts, then 0 at Ts).
/// The jump is a step in the right-hand side of every bending mode (the drive's inertial
/// load). RK4 on steps that land on it keeps order 4 (each step sees a smooth right-hand
/// side). Stepping across it, one step's quadrature of the step function is off by
/// O(h)·jump (with Simpson's weights, (θ − 1/6)·h·jump for the jump at θh into the step
/// when θ < 1/2, (1/6 − θ)·h·jump past it), so the run is first order. Ts = 1 s lies at
/// θ = 1/3, 2/3, 1/3 of the steps 3, 1.5, 0.75 ms: the same |1/6|·h·jump each time, so the
/// ratio of differences is exactly 2 up to the smooth O(h⁴) part.
#[test]
fn prescribed_acceleration_jump_is_fourth_order_on_the_corner_and_first_across_it() {
    let tmp = tempfile::tempdir().expect("tempdir");
    // Ts = 0.99 s is a multiple of 3, 1.5 and 0.75 ms: every step sequence lands on it.
    for p in orders("rate_ramp_corner.toml", rk4(3e-3), &["v_tip"], tmp.path()) {
        assert!((3.8..4.4).contains(&p), "landing on the jump: order {p}");
    }
    // The corner moved to Ts = 1 s and hidden from the integrators: steps straddle it.
    let across = |dt: f64, k: usize| {
        let mut s = load("rate_ramp_corner.toml", |t| {
            t.replace(
                "omega = 0.5, ts = 0.99 }",
                "omega = 0.5, ts = 1.0, stop_at_corner = false }",
            )
        });
        s.solver = Solver::Rk4 { dt };
        run(s, &tmp.path().join(format!("across-{k}")), &["v_tip"]).0[0].clone()
    };
    let runs: Vec<Vec<f64>> = [3e-3, 1.5e-3, 0.75e-3]
        .iter()
        .enumerate()
        .map(|(k, &dt)| across(dt, k))
        .collect();
    let (d1, d2) = successive_diffs(&runs[0], &runs[1], &runs[2]);
    let p = (d1 / d2).log2();
    println!("rate_ramp_corner across the jump v_tip: differences {d1:.3e}, {d2:.3e}; observed order {p:.3}");
    assert!(
        (0.85..1.2).contains(&p),
        "stepping across the jump: order {p}"
    );
    // The same corner announced: the integrators split the straddling step and are back
    // at fourth order.
    let mut stopped = Vec::new();
    for (k, dt) in [3e-3, 1.5e-3, 0.75e-3].into_iter().enumerate() {
        let mut s = load("rate_ramp_corner.toml", |t| {
            t.replace("omega = 0.5, ts = 0.99 }", "omega = 0.5, ts = 1.0 }")
        });
        s.solver = Solver::Rk4 { dt };
        stopped.push(run(s, &tmp.path().join(format!("stop-{k}")), &["v_tip"]).0[0].clone());
    }
    let d1 = max_abs_diff(&stopped[0], &stopped[1]);
    let d2 = max_abs_diff(&stopped[1], &stopped[2]);
    let p = (d1 / d2).log2();
    println!("rate_ramp_corner stopping at the jump v_tip: differences {d1:.3e}, {d2:.3e}; observed order {p:.3}");
    assert!(p > 3.0, "splitting the step at the jump: order {p}");
}

// ------------------------------------------------------------- the pruned-term ratio

/// The paper's arm through the interpreter, which carries the pruned terms.
fn arm_preview() -> model_preview::preview::PreviewSpec {
    let spec = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../specs/flexible_arm.kane");
    model_preview::preview::PreviewSpec::load(&spec).unwrap_or_else(|e| panic!("{e}"))
}

fn preview_run(
    preview: &model_preview::preview::PreviewSpec,
    path: &Path,
    edit: impl Fn(String) -> String,
    dir: &Path,
) -> driver::Summary {
    let text = edit(std::fs::read_to_string(path).expect("scene"));
    let mut scene = preview
        .parse_scene(&text, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{e}"));
    scene.output.dir = dir.to_path_buf();
    scene.output.plots = false;
    let report = preview
        .run(&scene, &RunOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.summary.status, RunStatus::Completed);
    report.summary
}

/// Pushed to |v|/L ≈ 0.3 the arm's dropped terms are no longer small: the largest reaches
/// a sizeable share of its equation's kept terms, far above the spec's bound, and the run
/// warns, naming the term and its rule with its place in the spec.
#[test]
fn large_torque_reports_a_large_pruned_ratio_and_a_warning() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let preview = arm_preview();
    println!("unevaluated pruned terms: {}", preview.pruned_unevaluated);
    let summary = preview_run(&preview, &hard("large_torque.toml"), |t| t, tmp.path());
    let v = &summary.validity;
    println!(
        "large_torque: {}",
        workspace_tests::histories::validity_line(v, summary.integration_wall_s)
    );
    let ratio = v
        .max_pruned_ratio
        .expect("the interpreter carries pruned terms");
    let bound = v.max_pruned_ratio_bound.expect("bound");
    assert!(ratio > bound, "{ratio} against {bound}");
    let term = v.max_pruned_ratio_term.as_deref().expect("term");
    assert!(term.contains("flexible_arm.kane:"), "rule located: {term}");
    assert!(
        summary
            .warnings
            .iter()
            .any(|w| w.contains("pruned term") && w.contains("no longer holds")),
        "{:?}",
        summary.warnings
    );
    assert!(!v.within_bounds);
}

/// The Ωs = 10 spin-up stays inside the ordering (|v|/L = 0.086): its dropped terms stay
/// small against the kept ones and no pruned-term warning is raised.
#[test]
fn spinup_reports_a_small_pruned_ratio() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/spinup.toml");
    let summary = preview_run(&arm_preview(), &path, |t| t, tmp.path());
    let v = &summary.validity;
    println!(
        "spinup: {}; warnings {:?}",
        workspace_tests::histories::validity_line(v, summary.integration_wall_s),
        summary.warnings
    );
    let ratio = v.max_pruned_ratio.expect("pruned ratio");
    assert!(ratio < v.max_pruned_ratio_bound.expect("bound"), "{ratio}");
    assert!(
        !summary.warnings.iter().any(|w| w.contains("pruned term")),
        "{:?}",
        summary.warnings
    );
}

/// A double pendulum whose elbow angle θ₂ is small (order 1), pruned two orders below
/// each equation's leading term. Rates are of order −1 (the spec language's default), so
/// the upper angle's equation leads with its inertia, ε⁻²: the θ₂² part of the mass term
/// 2 m₂l₁l₂ cos θ₂ θ̈₁ (cos θ₂ = 1 − θ₂²/2), −m₂l₁l₂ θ₂² θ̈₁, is dropped, and so is gravity
/// (order 0, two below). By hand at θ = (0.3, 0.1), at rest, θ̈ = (1, 0), all parameters 1
/// and g = 9.81, the only kept term that does not vanish is the inertia
/// ((m₁ + m₂)l₁² + m₂l₂² + 2m₂l₁l₂) θ̈₁ = 5 (the θ̈₂ term and every rate term are zero), so
/// the θ₂² θ̈₁ term's ratio is 0.1²/5 and the upper mass's weight, m₁ g l₁ sin θ₁, has
/// 9.81 sin 0.3 / 5 = 0.58: far beyond the ordering, as a pendulum swinging this slowly is.
#[test]
fn pruned_ratio_matches_a_hand_evaluation_on_a_small_angle_pendulum() {
    let spec = "model small_elbow
epsilon = 0.1
parameter m1 = 1.0 order 0 \"upper mass\"
parameter m2 = 1.0 order 0 \"lower mass\"
parameter l1 = 1.0 order 0 \"upper rod\"
parameter l2 = 1.0 order 0 \"lower rod\"
parameter g = 9.81 order 0 \"gravity\"
coordinate theta1 order 0 \"upper angle\"
coordinate theta2 order 1 \"elbow angle, small\"
frame N inertial
frame A = N rotate theta1 about 3
frame B = A rotate theta2 about 3
body bob1 rigid {
  frame A
  mass m1
  inertia (0, 0, 0) in A
  position l1*A1
}
body bob2 rigid {
  frame B
  mass m2
  inertia (0, 0, 0) in B
  position l1*A1 + l2*B1
}
gravity g*N1
prune all drop 2
";
    let preview = model_preview::preview::PreviewSpec::from_source(spec, "small_elbow.kane")
        .unwrap_or_else(|e| panic!("{e}"));
    let scene = preview
        .parse_scene("model = \"small_elbow\"\nduration = 1.0\n", "elbow.toml")
        .unwrap_or_else(|e| panic!("{e}"));
    let model = preview
        .model(&scene, Basis::Eigenfunctions)
        .unwrap_or_else(|e| panic!("{e}"));
    use model_runtime::model::Model;
    let terms = model.pruned_terms();
    for t in terms {
        println!(
            "{} | {} | {} | bound {}",
            t.equation, t.term, t.rule, t.bound
        );
    }
    let k = terms
        .iter()
        .position(|t| {
            t.equation == "theta1" && t.term.contains("ddot(theta1)") && t.term.contains("theta2^2")
        })
        .expect("the θ₂² θ̈₁ term of the theta1 equation");
    assert!(
        terms[k].rule.contains("small_elbow.kane:"),
        "{}",
        terms[k].rule
    );
    assert!((terms[k].bound - 0.01).abs() < 1e-15, "epsilon^2");
    let (q, u, accel) = ([0.3, 0.1], [0.0, 0.0], [1.0, 0.0]);
    let at = model_runtime::model::Point {
        t: 0.0,
        q: &q,
        u: &u,
        inputs: &[],
        frac: &[0.0, 0.0],
        effects: model.description().all_effects(),
    };
    let mut ratios = vec![0.0; terms.len()];
    model
        .pruned_ratios(&at, &accel, &mut ratios)
        .expect("ratios");
    let weight = terms
        .iter()
        .position(|t| t.equation == "theta1" && t.term == "-m1*l1*g*sin(theta1)")
        .expect("the upper weight, dropped");
    for (k, hand) in [(k, 0.01 / 5.0), (weight, 9.81 * 0.3_f64.sin() / 5.0)] {
        println!(
            "{}: ratio {:.6e}, by hand {hand:.6e}",
            terms[k].term, ratios[k]
        );
        assert!(
            (ratios[k] - hand).abs() <= 1e-12 * hand,
            "{} vs {hand}",
            ratios[k]
        );
    }
}
