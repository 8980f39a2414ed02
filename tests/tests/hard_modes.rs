//! Issue 14's mode-count refinement of the hard cases (`scenes/hard/`): each scene at
//! N = 4, 6 and 8 modes per field (the compiled variants around the scenes' own 4). The
//! differences of the whole histories, d(N, N') = max_t |tip_N(t) − tip_N'(t)|, shrink
//! at the rate the cantilever-mode series gives for the loads the scene applies
//! (docs/hard-cases.md, "Mode-count refinement"): a rigid acceleration of the base
//! (gravity, hub translation) and the geometric stiffening load mode n with a generalized
//! force falling as 1/β_n, the mode responds as 1/ω_n² ∝ 1/β_n⁴, so the tip series'
//! terms fall as (n − ½)^−(p+1) with p = 4 and its tail past N as N^−p; the hub's
//! rotation alone gives p = 5, and a payload-loaded tip one more. The observed p is the
//! exponent for which that series gives the measured ratio d(4, 6)/d(6, 8); the test
//! asserts p ≥ 3.5, the derived 4 less a margin for modes 5–8 not being asymptotic.

use std::path::{Path, PathBuf};

use model_runtime::driver::{self, RunOptions, RunStatus};
use model_runtime::scene::Solver;
use workspace_tests::histories::{max_abs_diff, successive_diffs};

/// The counts compared.
const COUNTS: [usize; 3] = [4, 6, 8];

/// The lower bound asserted on the observed rate (see the module's comment).
const MIN_RATE: f64 = 3.5;

/// The compiled arm's registry, checked to hold every count compared.
fn install() {
    model_runtime::registry::install(models::MODELS);
    let compiled = workspace_tests::histories::compiled_counts("flexible_arm", "v");
    for n in COUNTS {
        assert!(
            compiled.contains(&n),
            "the arm's {n}-mode variant is not compiled (compiled: {compiled:?}); build without FLEXARM_VARIANTS"
        );
    }
}

fn hard(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/hard")
        .join(file)
}

/// A modal vector `[a, 0, 0, ...]` of the scene resized to `n` entries.
fn resize_vectors(text: &str, n: usize) -> String {
    text.lines()
        .map(|l| match l.split_once(" = [") {
            Some((key, rest)) if ["v", "w", "v_dot", "w_dot"].contains(&key.trim()) => {
                let values: Vec<&str> = rest.trim_end_matches(']').split(", ").collect();
                let mut out: Vec<String> = values.iter().take(n).map(|s| s.to_string()).collect();
                assert!(
                    values.iter().skip(n).all(|v| v.parse::<f64>() == Ok(0.0)),
                    "{l}: the modes past {n} must start at rest"
                );
                out.resize(n, "0.0".to_string());
                format!("{key} = [{}]", out.join(", "))
            }
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// One column's refinement: the differences d(4, 6) and d(6, 8), the series' exponent
/// that gives their ratio, the time-integration floor (the 8-mode run against the same at a finer
/// tolerance or step), and the scale max |column| at 8 modes.
struct Column {
    name: String,
    d1: f64,
    d2: f64,
    rate: f64,
    floor: f64,
    scale: f64,
}

/// `file` edited by `edit` at `n` modes per field with `solver`, into `dir`: the named
/// columns, every CSV value checked finite.
fn run(
    file: &str,
    text: &str,
    n: usize,
    solver: Solver,
    columns: &[&str],
    dir: &Path,
) -> Vec<Vec<f64>> {
    let path = hard(file);
    let modes = text
        .lines()
        .find(|l| l.starts_with("modes = "))
        .expect("a modes line");
    let text = resize_vectors(
        &text.replace(modes, &format!("modes = {{ v = {n}, w = {n} }}")),
        n,
    );
    let mut s = driver::parse(&text, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{file}:\n{}", e.render()));
    s.solver = solver;
    s.output.dir = dir.to_path_buf();
    s.output.plots = false;
    let r = driver::run_scene(&s, &RunOptions::default())
        .unwrap_or_else(|e| panic!("{file} at {n} modes: {e}"));
    assert_eq!(r.summary.status, RunStatus::Completed);
    let csv = workspace_tests::histories::Csv::read(&r.dir.join("timeseries.csv"));
    assert!(
        csv.rows.iter().flatten().all(|x| x.is_finite()),
        "{file} at {n} modes: a non-finite value"
    );
    columns.iter().map(|c| csv.column(c)).collect()
}

/// The tail exponent p for which the series of terms (n − ½)^−(p+1) (β_n L ≈ (n − ½)π)
/// has the observed ratio of partial sums: Σ over COUNTS[0] < n ≤ COUNTS[1] against
/// COUNTS[1] < n ≤ COUNTS[2] equal to d1/d2. The ratio grows with p: bisection.
fn series_rate(d1: f64, d2: f64) -> f64 {
    let [a, b, c] = COUNTS;
    let sum = |from: usize, to: usize, p: f64| -> f64 {
        (from + 1..=to)
            .map(|n| (n as f64 - 0.5).powf(-(p + 1.0)))
            .sum()
    };
    let ratio = |p: f64| sum(a, b, p) / sum(b, c, p);
    let target = d1 / d2;
    if !(target.is_finite() && target > ratio(0.0)) {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (0.0, 40.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `file` edited by `edit` at each count with `solver`, and at 8 modes with `finer` for
/// the time floor.
fn refine(
    file: &str,
    edit: impl Fn(String) -> String,
    (solver, finer): (Solver, Solver),
    columns: &[&str],
    dir: &Path,
) -> Vec<Column> {
    let text = edit(std::fs::read_to_string(hard(file)).expect("scene"));
    let runs: Vec<Vec<Vec<f64>>> = COUNTS
        .iter()
        .map(|&n| {
            run(
                file,
                &text,
                n,
                solver,
                columns,
                &dir.join(format!("{file}-{n}")),
            )
        })
        .collect();
    let fine = run(
        file,
        &text,
        8,
        finer,
        columns,
        &dir.join(format!("{file}-fine")),
    );
    columns
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let (d1, d2) = successive_diffs(&runs[0][c], &runs[1][c], &runs[2][c]);
            let floor = max_abs_diff(&runs[2][c], &fine[c]);
            let scale = runs[2][c].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let rate = series_rate(d1, d2);
            println!(
                "{file} {name}: max |{name}| {scale:.4e}; d(4,6) = {d1:.3e}, d(6,8) = {d2:.3e}, time floor {floor:.1e}; observed rate {rate:.2}"
            );
            Column {
                name: name.to_string(),
                d1,
                d2,
                rate,
                floor,
                scale,
            }
        })
        .collect()
}

/// ESDIRK (stable at 8 modes with the Kelvin–Voigt damping's fast real modes), and the
/// same at a tenth of the tolerance.
fn esdirk() -> (Solver, Solver) {
    let at = |rtol: f64| Solver::Esdirk {
        rtol,
        atol: rtol * 1e-3,
        max_step: None,
    };
    (at(1e-10), at(1e-11))
}

/// Every tip column whose d(6, 8) stands clear of the time floor (ten times it) shrinks
/// at least at `MIN_RATE`; one that does not is converged in the modes to below what
/// the time integration resolves, which is said, and then d(4, 6) must be small.
fn assert_rates(file: &str, columns: &[Column]) {
    for c in columns.iter().filter(|c| c.name.ends_with("_tip")) {
        if c.d2 > 10.0 * c.floor {
            assert!(
                c.rate >= MIN_RATE,
                "{file} {}: the differences shrink as N^-{:.2}, slower than N^-{MIN_RATE}",
                c.name,
                c.rate
            );
        } else {
            println!(
                "{file} {}: d(6, 8) = {:.1e} is within ten times the time floor {:.1e}: no rate",
                c.name, c.d2, c.floor
            );
            assert!(
                c.d1 < 1e-6 * c.scale,
                "{file} {}: d(4, 6) = {:e}",
                c.name,
                c.d1
            );
        }
    }
}

/// A scene, its shortening, and the columns compared.
type Case = (&'static str, fn(String) -> String, &'static [&'static str]);

/// CI's set: no payload (the bare cantilever's basis; gravity and the hub's torque), the
/// heavy payload (the payload-aware basis at mC/(ρL) = 10), and the fast spin-up (the
/// stiffening, Ωs = 20 rad/s), each shortened.
#[test]
fn hard_cases_converge_in_the_mode_count_at_the_series_rate() {
    install();
    let tmp = tempfile::tempdir().expect("tempdir");
    let cases: [Case; 3] = [
        (
            "payload_zero.toml",
            |t| t.replace("duration = 1.5", "duration = 0.75"),
            &["theta", "v_tip", "w_tip"],
        ),
        (
            "payload_heavy.toml",
            |t| t.replace("duration = 2.0", "duration = 1.0"),
            &["theta", "v_tip", "w_tip"],
        ),
        (
            "spinup_20.toml",
            |t| t.replace("duration = 30.0", "duration = 6.0"),
            &["v_tip"],
        ),
    ];
    for (file, edit, columns) in cases {
        let r = refine(file, edit, esdirk(), columns, tmp.path());
        assert_rates(file, &r);
    }
}

/// `long_run` holds θ and d, with gravity and damping off, and starts in the first
/// eigenfunction of the payload-loaded beam: the equations are then linear and the
/// basis decouples them, so no other mode is excited and the history must not depend on
/// the mode count at all, to round-off. A check that the payload-aware basis is the
/// loaded beam's eigenbasis, in the whole run (rather than a rate: there is nothing to
/// converge).
#[test]
fn long_run_does_not_depend_on_the_mode_count() {
    install();
    let tmp = tempfile::tempdir().expect("tempdir");
    let ga = |dt| Solver::GeneralizedAlpha { dt, rho_inf: 1.0 };
    let r = refine(
        "long_run.toml",
        |t| t.replace("duration = 191.5", "duration = 1.915"),
        (ga(0.005), ga(0.0025)),
        &["v_tip", "w_tip"],
        tmp.path(),
    );
    for c in &r {
        assert!(
            c.d1.max(c.d2) < 1e-12 * c.scale,
            "{}: d(4,6) = {:e}, d(6,8) = {:e} of {:e}",
            c.name,
            c.d1,
            c.d2,
            c.scale
        );
    }
}

/// The full table (docs/hard-cases.md): every scene of `scenes/hard/` where a mode count
/// means something, at its whole duration. Not in CI (minutes):
/// `cargo test --release -p workspace-tests --test all hard_modes::full_ -- --ignored --nocapture`.
#[test]
#[ignore]
fn full_mode_refinement_table() {
    install();
    let tmp = tempfile::tempdir().expect("tempdir");
    let columns = ["theta", "v_tip", "w_tip"];
    let files = [
        "payload_zero.toml",
        "payload_heavy.toml",
        "spinup_20.toml",
        "large_torque.toml",
        "units_si.toml",
        "units_mm_g_ms.toml",
        "damping_kelvin_voigt.toml",
        "overdamped.toml",
        "base_undamped.toml",
        "bang_bang_max.toml",
        "input_table_many.toml",
        "rate_ramp_corner.toml",
        "damping_alpha_005.toml",
        "damping_alpha_0999.toml",
    ];
    let mut rows = Vec::new();
    for file in files {
        // Prescribed θ: the same history at every count, nothing to compare; no w.
        let cols: &[&str] = if ["spinup_20.toml", "rate_ramp_corner.toml"].contains(&file) {
            &columns[1..2]
        } else {
            &columns
        };
        // ESDIRK crawls on a fractional operator (docs/hard-cases.md); generalized-α's
        // time error is the low modes', common to every count, at this step.
        let ga = |dt| Solver::GeneralizedAlpha { dt, rho_inf: 0.8 };
        let solver = if file.starts_with("damping_alpha") {
            (ga(2.5e-4), ga(1.25e-4))
        } else {
            esdirk()
        };
        let r = refine(file, |t| t, solver, cols, tmp.path());
        rows.push((file, r));
    }
    println!("\n| scene | column | max \\|column\\| (8 modes) | d(4,6) | d(6,8) | time floor | p |\n|---|---|---|---|---|---|---|");
    for (file, r) in &rows {
        for c in r {
            println!(
                "| `{file}` | {} | {:.3e} | {:.2e} | {:.2e} | {:.1e} | {:.2} |",
                c.name, c.scale, c.d1, c.d2, c.floor, c.rate
            );
        }
    }
    // What the full durations add to CI's checks: the series rate, or (printed in the
    // table as a rate below it) differences below 1e-5 of the column's size. At Ωs = 20
    // the centrifugal tension outweighs the bending stiffness up to β L = Ω L² √(ρ/2EI)
    // = 13 (mode 4.7): modes 4–8 are string-like there, ω_n² ∝ β_n², which takes two
    // from the exponent.
    for (file, r) in &rows {
        let min = if *file == "spinup_20.toml" {
            2.0
        } else {
            MIN_RATE
        };
        for c in r.iter().filter(|c| c.name.ends_with("_tip")) {
            assert!(
                c.rate >= min || c.d1.max(c.d2) <= 1e-5 * c.scale,
                "{file} {}: N^-{:.2} with d(4,6) = {:e}, d(6,8) = {:e} of {:e}",
                c.name,
                c.rate,
                c.d1,
                c.d2,
                c.scale
            );
        }
    }
}
