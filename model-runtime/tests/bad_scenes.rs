//! Issue 15's scene inputs, each a regression test: every one gives a located error (the
//! `file:line` of the key that set the value), a warning, or a completed run, within
//! seconds, and never a panic, an abort, a hang or gigabytes of output.
//!
//! Expected lines are found in the scene text itself, never copied from the program's
//! output. Runs happen under a liveness guard (a case that has not finished by then fails
//! as a hang; not a timing assertion).

use std::path::{Path, PathBuf};

use std::sync::mpsc;
use std::time::{Duration, Instant};

use model_runtime::driver::{self, DriverError, RunOptions, RunStatus};
use model_runtime::fractional::SoeKernel;

const GUARD: Duration = Duration::from_secs(60);

/// The default scene's physics (bang-bang hub torque, base held) with `extra` TOML merged
/// in: sections in `extra` replace the base's sections of the same name.
fn scene(extra: &str, dir: &Path) -> String {
    let base_top = "model = \"flexible_arm\"\nmodes = { v = 2, w = 2 }\nduration = 0.2\n";
    let sections = [
        ("[prescribed]", "[prescribed]\nd = \"fixed\"\n"),
        (
            "[inputs]",
            "[inputs]\nT = { kind = \"bang-bang\", amplitude = 0.5, t_start = 0.0, t_switch = 0.05, t_end = 0.1 }\n",
        ),
        ("[solver]", "[solver]\nmethod = \"dopri5\"\n"),
    ];
    let (top, rest) = match extra.find('[') {
        Some(i) => (&extra[..i], &extra[i..]),
        None => (extra, ""),
    };
    let mut text = String::new();
    // Top-level keys of `extra` replace the base's.
    for line in base_top.lines() {
        let key = line.split('=').next().unwrap().trim();
        if !top
            .lines()
            .any(|l| l.split('=').next().unwrap().trim() == key)
        {
            text.push_str(line);
            text.push('\n');
        }
    }
    text.push_str(top);
    for (name, body) in sections {
        if !rest.contains(name) {
            text.push_str(body);
        }
    }
    text.push_str(rest);
    if !rest.contains("[output]") {
        text.push_str(&format!(
            "[output]\ndir = \"{}\"\nevery = 0.01\n",
            dir.display()
        ));
    }
    text
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bad-scenes-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Parse and run `text` under the guard.
fn run(text: String, file: &str) -> Result<driver::RunReport, String> {
    let (tx, rx) = mpsc::channel();
    let file = file.to_string();
    std::thread::spawn(move || {
        let r = match driver::parse(&text, &file) {
            Err(e) => Err(e.render()),
            Ok(s) => driver::run_scene(&s, &RunOptions::default()).map_err(|e| e.to_string()),
        };
        let _ = tx.send(r);
    });
    rx.recv_timeout(GUARD).expect("the run finishes (no hang)")
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` in the scene"));
    text[..at].matches('\n').count() + 1
}

/// The run is refused with an error at `file:line` of `key_text`, saying `message`.
fn refused_at(extra: &str, key_text: &str, message: &str) -> String {
    let dir = tmp("refused");
    let text = scene(extra, &dir);
    let e = run(text.clone(), "bad.toml").expect_err("refused");
    let line = line_of(&text, key_text);
    assert!(
        e.contains(&format!("bad.toml:{line}:")),
        "at line {line}:\n{e}\n---\n{text}"
    );
    assert!(e.contains(message), "`{message}` in:\n{e}");
    assert!(
        !dir.join("timeseries.csv").exists(),
        "refused before any work"
    );
    e
}

#[test]
fn huge_durations_tiny_steps_and_intervals_are_refused_before_the_run() {
    model_runtime::registry::install(models::MODELS);
    // Over 1e308 s no sample interval of 0.01 s is resolved (nor any step).
    let e = refused_at(
        "duration = 1e308\n",
        "every = 0.01",
        "below what double precision resolves",
    );
    assert!(e.contains("1e308 s"), "{e}");
    refused_at(
        "duration = 1e5\n[output]\ndir = \"/nonexistent/never-created\"\nevery = 1e-3\n",
        "every = 1e-3",
        "limits.max_samples",
    );
    for dt in ["1e-300", "5e-324"] {
        refused_at(
            &format!("[solver]\nmethod = \"rk4\"\ndt = {dt}\n"),
            &format!("dt = {dt}"),
            "below what double precision resolves",
        );
    }
    refused_at(
        "[solver]\nmethod = \"dopri5\"\nmax_step = 5e-324\n",
        "max_step = 5e-324",
        "below what double precision resolves",
    );
    refused_at(
        "[solver]\nmethod = \"dopri5\"\nrtol = 5e-324\natol = 5e-324\n",
        "rtol = 5e-324",
        "solver.rtol",
    );
    let dir = tmp("every");
    for every in ["1e-9", "5e-324"] {
        let text = scene(
            &format!("[output]\ndir = \"{}\"\nevery = {every}\n", dir.display()),
            &dir,
        );
        let e = run(text.clone(), "bad.toml").expect_err("refused");
        let line = line_of(&text, &format!("every = {every}"));
        assert!(e.contains(&format!("bad.toml:{line}:")), "{e}");
        assert!(e.contains("output.every"), "{e}");
    }
}

#[test]
fn a_run_over_the_step_limit_names_the_key_to_raise_and_raising_it_runs() {
    model_runtime::registry::install(models::MODELS);
    // 0.2 s at dt = 1e-5: 20,000 steps.
    let e = refused_at(
        "[solver]\nmethod = \"rk4\"\ndt = 1e-5\n[limits]\nmax_steps = 1000\n",
        "dt = 1e-5",
        "limits.max_steps",
    );
    assert!(e.contains("2.000e4 steps"), "{e}");
    let dir = tmp("raised");
    let text = scene(
        "[solver]\nmethod = \"rk4\"\ndt = 1e-4\n[limits]\nmax_steps = 5000\n",
        &dir,
    );
    let r = run(text, "ok.toml").expect("runs with the raised limit");
    assert_eq!(r.summary.steps, 2000);
}

#[test]
fn stiff_kelvin_voigt_damping_with_dopri5_is_refused_with_a_hint_and_esdirk_runs() {
    model_runtime::registry::install(models::MODELS);
    let e = refused_at(
        "[parameters]\nkappa = 1e10\n[solver]\nmethod = \"dopri5\"\n",
        "method = \"dopri5\"",
        "esdirk",
    );
    assert!(e.contains("stiff"), "{e}");
    let dir = tmp("stiff-esdirk");
    let r = run(
        scene(
            "[parameters]\nkappa = 1e10\n[solver]\nmethod = \"esdirk\"\n",
            &dir,
        ),
        "ok.toml",
    )
    .expect("esdirk runs");
    assert_eq!(r.summary.status, RunStatus::Completed);
}

#[test]
fn an_explicit_fixed_step_outside_its_stability_region_is_warned() {
    model_runtime::registry::install(models::MODELS);
    // The 4-mode arm's fastest bending mode is near 10.996² √(EI/ρL⁴) ≈ 1.8e3 rad/s
    // without the payload: rk4 at dt = 0.01 (h|λ| ≈ 18 > 2.8) is far outside.
    let dir = tmp("rk4-unstable");
    let text = scene(
        "modes = { v = 4, w = 4 }\n[solver]\nmethod = \"rk4\"\ndt = 0.01\n",
        &dir,
    );
    let warnings = match run(text, "w.toml") {
        Ok(r) => r.summary.warnings,
        Err(e) => {
            let s: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join("summary.json")).expect("a summary"),
            )
            .unwrap();
            assert!(!e.is_empty());
            s["warnings"]
                .as_array()
                .unwrap()
                .iter()
                .map(|w| w.as_str().unwrap().to_string())
                .collect()
        }
    };
    assert!(
        warnings.iter().any(|w| w.contains("stability region")),
        "{warnings:?}"
    );
}

#[test]
fn esdirk_fractional_damping_with_a_step_input_at_a_breakpoint_completes() {
    model_runtime::registry::install(models::MODELS);
    // Once: "accepted time 0.010000000000443397 must be later than ... 0.01" at the step.
    // (esdirk's step stays near 1e-8 s for alpha >= 0.99 from the start, breakpoint or
    // not, so the run is kept short: the step lands at 2e-4 s, the run goes past it.)
    let dir = tmp("esdirk-frac");
    let text = scene(
        &format!(
            "duration = 3e-4\n[parameters]\nalpha = 0.999\nkappa = 0.01\n\
             [inputs]\nT = {{ kind = \"step\", amplitude = 0.5, t_step = 2e-4 }}\n\
             [solver]\nmethod = \"esdirk\"\n\
             [output]\ndir = \"{}\"\nevery = 1e-4\n",
            dir.display()
        ),
        &dir,
    );
    let r = run(text, "frac.toml").expect("completes");
    assert_eq!(r.summary.status, RunStatus::Completed);
    assert!((r.summary.t_end - 3e-4).abs() < 1e-15);
}

#[test]
fn scene_errors_found_after_parsing_point_at_their_keys() {
    model_runtime::registry::install(models::MODELS);
    let e = refused_at("[parameters]\nalpha = 1.5\n", "alpha = 1.5", "alpha");
    assert!(e.contains("(0, 1]"), "{e}");
    // A file where the output directory should be.
    let file = tmp("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let text = scene(
        &format!("[output]\ndir = \"{}\"\nevery = 0.01\n", file.display()),
        &file,
    );
    let e = run(text.clone(), "bad.toml").expect_err("refused");
    let line = line_of(&text, "dir = ");
    assert!(e.contains(&format!("bad.toml:{line}:")), "{e}");
    std::fs::remove_file(&file).unwrap();
}

#[test]
fn a_static_start_on_a_prescribed_coordinate_is_a_parse_error_at_the_value() {
    model_runtime::registry::install(models::MODELS);
    let text = scene("[initial]\nd = \"static\"\n", &tmp("static"));
    let e = driver::parse(&text, "s.toml").expect_err("refused");
    let r = e.render();
    let line = line_of(&text, "d = \"static\"");
    assert!(r.contains(&format!("s.toml:{line}:")), "{r}");
    assert!(r.contains("prescribed motion"), "{r}");
}

#[test]
fn bom_cr_only_and_invalid_utf8_scenes_are_handled_like_specs() {
    model_runtime::registry::install(models::MODELS);
    let dir = tmp("encodings");
    let text = scene("", &dir);
    let plain = driver::parse(&text, "e.toml").expect("parses");
    let bom = driver::parse(&format!("\u{feff}{text}"), "e.toml").expect("a BOM is accepted");
    assert_eq!(bom.duration, plain.duration);
    let cr = driver::parse(&text.replace('\n', "\r"), "e.toml").expect_err("CR-only");
    assert!(cr.render().contains("CR-only"), "{}", cr.render());
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad-utf8.toml");
    let mut bytes = b"model = \"flexible_arm\"\ndescription = \"caf".to_vec();
    bytes.push(0xe9);
    bytes.extend_from_slice(b"\"\n");
    std::fs::write(&path, &bytes).unwrap();
    let e = driver::load(&path).expect_err("invalid UTF-8");
    let offset = bytes.iter().position(|&b| b == 0xe9).unwrap();
    let r = e.render();
    assert!(r.contains(":2:"), "line 2: {r}");
    assert!(r.contains(&format!("byte offset {offset}")), "{r}");
}

#[test]
fn the_soe_kernel_is_small_and_accurate_for_orders_near_zero() {
    model_runtime::registry::install(models::MODELS);
    // Once: 8 GB in 30 s for alpha = 1e-9. The kernel t^(-alpha)/Gamma(1-alpha) is
    // computed here directly from its definition (libm's tgamma), not by the SOE code.
    for alpha in [1e-9, 1e-7, 1e-5, 1e-3, 0.5, 0.999] {
        let t0 = Instant::now();
        let (delta, big_t, tol) = (1e-4, 10.0, 1e-6);
        let k = SoeKernel::new(alpha, delta, big_t, tol).expect("builds");
        assert!(t0.elapsed() < GUARD);
        assert!(k.len() < 200, "alpha = {alpha}: {} terms", k.len());
        let g = libm::tgamma(1.0 - alpha);
        let mut worst: f64 = 0.0;
        for j in 0..=2000 {
            let u = delta * (big_t / delta).powf(j as f64 / 2000.0);
            let exact = u.powf(-alpha) / g;
            worst = worst.max((k.value(u) - exact).abs() / exact);
        }
        assert!(
            worst <= 1.1 * tol,
            "alpha = {alpha}: relative error {worst:e}"
        );
    }
}

#[test]
fn a_new_run_replaces_the_old_plots() {
    model_runtime::registry::install(models::MODELS);
    let dir = tmp("plots");
    let text = scene(
        &format!("[output]\ndir = \"{}\"\nevery = 0.01\n", dir.display()),
        &dir,
    );
    run(text.clone(), "p.toml").expect("runs");
    let stale = dir.join("from-an-older-run.svg");
    std::fs::write(&stale, "<svg/>").unwrap();
    let no_plots = text.replace("every = 0.01\n", "every = 0.01\nplots = false\n");
    run(no_plots, "p.toml").expect("runs");
    assert!(!stale.exists(), "old plots are cleared");
    let svgs = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert_eq!(svgs, 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn driver_errors_render_located() {
    model_runtime::registry::install(models::MODELS);
    // The model's constraint reaches the scene layer unchanged (one description type):
    // α's (0, 1] is checked where the scene is parsed, located, not first by the model.
    let dir = tmp("render");
    let text = scene("[parameters]\nalpha = 1.5\n", &dir);
    let e = driver::parse(&text, "r.toml").expect_err("alpha = 1.5 is refused");
    let r = e.render();
    assert!(r.contains("--> r.toml:") && r.contains('^'), "{r}");
    assert!(
        r.contains("parameters.alpha") && r.contains("in (0, 1]"),
        "{r}"
    );
    // DriverError::Scene (here the preflight's) renders like a parse error.
    let text = scene("duration = 1e308\n", &dir);
    let s = driver::parse(&text, "r.toml").expect("parses");
    match driver::run_scene(&s, &RunOptions::default()) {
        Err(e @ DriverError::Scene(_)) => {
            let r = e.to_string();
            assert!(r.contains("--> r.toml:"), "{r}");
            assert!(r.contains('^'), "{r}");
        }
        other => panic!(
            "expected a located scene error, got {:?}",
            other.map(|_| ())
        ),
    }
}
