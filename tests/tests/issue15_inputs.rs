//! Issue 15's scene inputs that had no regression test of their own (the others are in
//! model-runtime/tests/bad_scenes.rs and hard_cases.rs; docs/fuzzing.md lists every
//! input with its test). Each gives a located error, a warning or a completed run within
//! seconds. Expected lines are found in the scene text, never copied from the output.

use std::sync::mpsc;
use std::time::Duration;

use model_runtime::driver::{self, RunOptions, RunStatus};

const GUARD: Duration = Duration::from_secs(60);

/// The 4-mode arm (the variant every build compiles), base held, a short bang-bang, with
/// `extra` appended (its own tables).
fn scene(extra: &str, dir: &std::path::Path) -> String {
    format!(
        "model = \"flexible_arm\"\nmodes = {{ v = 4, w = 4 }}\nduration = 0.05\n\
         [prescribed]\nd = \"fixed\"\n[inputs]\n\
         T = {{ kind = \"bang-bang\", amplitude = 0.5, t_start = 0.0, t_switch = 0.01, t_end = 0.02 }}\n\
         [output]\ndir = \"{}\"\nevery = 0.005\nplots = false\n{extra}",
        dir.display()
    )
}

/// Parse and run under the liveness guard: the report, or the rendered error.
fn run(text: String) -> Result<driver::RunReport, String> {
    model_runtime::registry::install(models::MODELS);
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = match driver::parse(&text, "i15.toml") {
            Err(e) => Err(e.render()),
            Ok(s) => {
                let options = RunOptions {
                    progress: false,
                    ..RunOptions::default()
                };
                driver::run_scene(&s, &options).map_err(|e| e.to_string())
            }
        };
        let _ = tx.send(r);
    });
    rx.recv_timeout(GUARD).expect("the run finishes (no hang)")
}

fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` in the scene"));
    text[..at].matches('\n').count() + 1
}

/// The longest run of decimal digits in `s`.
fn longest_digit_run(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

/// The docs once said (0, 1) for `[damping] tol`, the check [1e-13, 0.1]. Both ends of
/// the checked range run; outside it is an error at the key that states the range, and
/// docs/scenes.md states the same range.
#[test]
fn damping_tol_outside_its_range_is_refused_at_the_key_with_the_documented_range() {
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/scenes.md"))
        .expect("docs/scenes.md");
    let row = docs
        .lines()
        .find(|l| l.starts_with("| `tol`"))
        .expect("the damping table's tol row");
    assert!(row.contains("[1e-13, 0.1]"), "{row}");
    let tmp = tempfile::tempdir().unwrap();
    for tol in ["0.5", "1e-14"] {
        let text = scene(
            &format!("[parameters]\nalpha = 0.5\n[damping]\ntol = {tol}\n"),
            tmp.path(),
        );
        let e = run(text.clone()).expect_err("refused");
        let line = line_of(&text, &format!("tol = {tol}"));
        assert!(e.contains(&format!("i15.toml:{line}:")), "{e}");
        assert!(
            e.contains("1e-13") && e.contains("0.1"),
            "the valid range: {e}"
        );
    }
    for tol in ["0.1", "1e-13"] {
        let dir = tmp.path().join(tol);
        let text = scene(
            &format!("[parameters]\nalpha = 0.5\n[damping]\ntol = {tol}\n"),
            &dir,
        );
        let r = run(text).unwrap_or_else(|e| panic!("tol = {tol}: {e}"));
        assert_eq!(r.summary.status, RunStatus::Completed, "tol = {tol}");
    }
}

/// `L = 1e-300` once failed with "sampled integrand is not finite at x = 0.000…" and a
/// 300-digit number, with no location: it is refused before the run, at the
/// `[parameters]` table that set it (the key itself is not singled out yet), with its
/// numbers in exponent form.
#[test]
fn a_link_length_of_1e_minus_300_is_a_located_error_with_readable_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let text = scene("[parameters]\nL = 1e-300\n", tmp.path());
    let e = run(text.clone()).expect_err("refused");
    let key = line_of(&text, "L = 1e-300");
    let table = line_of(&text, "[parameters]");
    assert!(
        e.contains(&format!("i15.toml:{key}:")) || e.contains(&format!("i15.toml:{table}:")),
        "{e}"
    );
    assert!(longest_digit_run(&e) < 20, "no 300-digit number: {e}");
    assert!(
        !tmp.path().join("timeseries.csv").exists(),
        "refused before any work"
    );
}

/// κ = 1e10 and E = 7.1e16 were reported as "mass matrix is not positive definite in the
/// row of theta" from an all-zero state. Each now completes (esdirk), warns, or fails
/// naming the parameter — never that misleading message, and never a non-finite number
/// reported as a result.
#[test]
fn stiff_and_overflowing_parameters_never_give_the_misleading_mass_matrix_message() {
    let tmp = tempfile::tempdir().unwrap();
    for (key, value) in [("kappa", "1e10"), ("E", "7.1e16")] {
        let dir = tmp.path().join(key);
        let text = scene(
            &format!("[parameters]\n{key} = {value}\n[solver]\nmethod = \"esdirk\"\n"),
            &dir,
        );
        match run(text.clone()) {
            Ok(r) => {
                println!(
                    "{key} = {value}: {:?}, warnings {:?}",
                    r.summary.status, r.summary.warnings
                );
                assert!(
                    r.summary.energy_balance_error.is_finite(),
                    "{key} = {value}"
                );
                for (name, v) in &r.summary.signals {
                    assert!(v.is_finite(), "{key} = {value}: {name} = {v}");
                }
            }
            Err(e) => {
                println!("{key} = {value}: {e}");
                assert!(!e.contains("not positive definite"), "{key} = {value}: {e}");
                let line = line_of(&text, &format!("{key} = {value}"));
                assert!(
                    e.contains(key) || e.contains(&format!("i15.toml:{line}:")),
                    "{key} = {value}: the error names the parameter: {e}"
                );
            }
        }
    }
}

/// A payload of 1e30 kg on the 0.27 kg link: the mass matrix is finite but its diagonal
/// spans more than double precision resolves, so the factorization fails at t = 0. The
/// error must say so (the quantity that defeats it), not only "not positive definite".
#[test]
fn a_payload_of_1e30_says_the_mass_matrix_spans_more_than_double_precision() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = scene("[parameters]\nmC = 1e30\n", tmp.path());
    let err = match run(text) {
        Ok(r) => panic!("a 1e30 payload ran as {:?}", r.summary.status),
        Err(e) => e,
    };
    assert!(
        err.contains("diagonal spans") && err.contains("more than double precision"),
        "{err}"
    );
    // The span it reports covers the payload's 1e30 against the link's modal masses.
    assert!(err.contains("e30") || err.contains("e31"), "{err}");
}
