//! `flexarm study` on short spin-ups (the first seconds of `scenes/spinup.toml`):
//! the setting a target names meets it when run on its own against the shipped
//! geometrically exact reference, the errors fall as a knob is refined, and the plots
//! are well-formed SVG with labelled axes and non-empty series.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use model_runtime::driver::{self, RunOptions};
use model_runtime::study::{self, Knob, StudyOptions, StudyReport};

fn scenes() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

/// `scenes/spinup.toml` cut to `duration` seconds, with or without its reference.
fn short_spinup(duration: f64, with_reference: bool, modes: Option<usize>) -> (String, String) {
    model_runtime::registry::install(models::MODELS);
    let file = scenes().join("spinup.toml");
    let text = std::fs::read_to_string(&file).expect("scene");
    for line in [
        "duration = 30.0\n",
        "[study]\n",
        "modes = { v = 4, w = 4 }\n",
    ] {
        assert_eq!(text.matches(line).count(), 1, "spinup.toml: `{line}`");
    }
    let mut text = text.replace("duration = 30.0\n", &format!("duration = {duration:?}\n"));
    if let Some(n) = modes {
        text = text.replace(
            "modes = { v = 4, w = 4 }\n",
            &format!("modes = {{ v = {n}, w = {n} }}\n"),
        );
    }
    if !with_reference {
        let cut = text.find("[study]\n").expect("[study]");
        let end = text[cut..].find("\n\n").map_or(text.len(), |k| cut + k + 1);
        text.replace_range(cut..end, "");
    }
    (text, file.display().to_string())
}

fn largest_variant(model: &str) -> usize {
    model_runtime::registry::install(models::MODELS);
    let m = model_runtime::registry::find_model(model).expect("model");
    m.variants
        .iter()
        .map(|v| v.modes_map().values().copied().max().unwrap_or(0))
        .max()
        .expect("a variant")
}

fn options(knobs: &[Knob], target: Option<f64>, out: &Path) -> StudyOptions {
    StudyOptions {
        knobs: knobs.to_vec(),
        target,
        out: out.to_path_buf(),
        repeats: 1,
        progress: false,
        channels: None,
        ..StudyOptions::default()
    }
}

/// (t, column) of a CSV with a header, read here rather than by the study.
fn column(path: &Path, name: &str) -> Vec<(f64, f64)> {
    workspace_tests::histories::Csv::read(path).history(name)
}

#[test]
fn the_setting_named_for_1e_3_meets_it_on_its_own() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let duration = 4.0;
    let (text, file) = short_spinup(duration, true, None);
    let report = study::study(
        &text,
        &file,
        &options(
            &[Knob::Modes, Knob::Solver, Knob::Grid],
            Some(1e-3),
            tmp.path(),
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(!report.self_referenced);
    let answer = report.target.as_ref().expect("target answer");
    let row = &report.rows[answer.row.unwrap_or_else(|| {
        panic!(
            "no setting meets 1e-3; the best reached {:e}",
            answer.best_error
        )
    })];
    println!(
        "named: {} {:?} {:?}, error {:.3e}, dominant: {:?}",
        row.setting.model, row.setting.modes, row.setting.solver, row.error_max, answer.dominant
    );
    assert!(answer.dominant.is_some() && !answer.sources.is_empty());

    // Run it on its own: the scene text with the named modes, the named solver, compared
    // here with the shipped reference over the scene's span.
    let n = row.setting.modes["v"];
    let (own_text, own_file) = short_spinup(duration, true, Some(n));
    let mut scene = driver::parse(&own_text, &own_file).expect("scene");
    assert_eq!(row.setting.model, scene.model);
    scene.solver = row.setting.solver;
    scene.output.dir = tmp.path().join("on_its_own");
    scene.output.plots = false;
    let run = driver::run_scene(&scene, &RunOptions::default()).expect("run");
    let v = column(&run.dir.join("timeseries.csv"), "v_tip");
    let reference = column(&scenes().join("reference/spinup.csv"), "v_tip");
    let peak = reference
        .iter()
        .filter(|(t, _)| *t <= duration + 1e-9)
        .fold(0.0_f64, |m, (_, x)| m.max(x.abs()));
    let mut worst = 0.0_f64;
    for ((t, x), (tr, r)) in v.iter().zip(&reference) {
        assert!((t - tr).abs() < 1e-9, "sample times {t} vs {tr}");
        worst = worst.max((x - r).abs() / peak);
    }
    assert_eq!(v.len(), (duration / 0.01).round() as usize + 1);
    println!("on its own: max error {worst:.3e} of the peak {peak:.4} m");
    assert!(worst <= 1e-3, "{worst:e}");
    assert!(
        (worst - row.error_max).abs() <= 1e-9,
        "{worst} vs {}",
        row.error_max
    );
}

/// The errors of one series, ordered from the coarsest to the finest setting.
fn series(report: &StudyReport, name: &str) -> Vec<(String, f64)> {
    report
        .rows
        .iter()
        .filter(|r| r.setting.series == name && r.completed())
        .map(|r| (r.setting.label.clone(), r.error_max))
        .collect()
}

fn assert_falls(what: &str, errors: &[(String, f64)], min_len: usize) {
    println!("{what}: {errors:?}");
    assert!(errors.len() >= min_len, "{what}: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1].1 < w[0].1, "{what}: {} then {}", w[0].0, w[1].0);
    }
}

#[test]
fn the_error_falls_as_modes_and_tolerances_are_refined() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let duration = 3.0;
    // Modes against the self-reference (most modes, dopri5 1e-11): the scene's dopri5 at
    // 1e-8 leaves only the modes' truncation.
    let (text, file) = short_spinup(duration, false, None);
    let report = study::study(
        &text,
        &file,
        &options(&[Knob::Modes], None, &tmp.path().join("m")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(report.self_referenced);
    let compiled = model_runtime::registry::find_model("flexible_arm")
        .expect("model")
        .variants
        .len();
    let modes = series(&report, "modes (eigenfunctions), dopri5 rtol 1e-8");
    assert_falls("modes", &modes, compiled.min(3));

    // Tolerances at the most modes compiled, where the reference differs only in the step.
    let n = largest_variant("flexible_arm");
    let (text, file) = short_spinup(duration, false, Some(n));
    let report = study::study(
        &text,
        &file,
        &options(&[Knob::Solver], None, &tmp.path().join("s")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let tag: BTreeMap<_, _> = [("v", n), ("w", n)].into_iter().collect();
    let tag = tag
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(",");
    assert_falls("dopri5", &series(&report, &format!("dopri5 {tag}")), 4);
    assert_falls("esdirk", &series(&report, &format!("esdirk {tag}")), 4);
    check_plots(&report);
}

/// Each SVG parses, names both axes, and draws every series with points.
fn check_plots(report: &StudyReport) {
    let lines: std::collections::BTreeSet<&str> = report
        .rows
        .iter()
        .filter(|r| r.completed() && r.error_max > 0.0)
        .map(|r| r.setting.series.as_str())
        .collect();
    for (file, x_label) in [
        (
            "work_precision_wall.svg",
            "integration wall time, median of the repeats (s)",
        ),
        (
            "work_precision_rhs.svg",
            "right-hand-side evaluations (count)",
        ),
    ] {
        let text = std::fs::read_to_string(report.out.join(file)).expect("svg");
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
        let texts: Vec<String> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .map(|n| n.text().unwrap_or_default().trim().to_string())
            .collect();
        assert!(texts.iter().any(|t| t == x_label), "{file}: x label");
        assert!(
            texts
                .iter()
                .any(|t| t.starts_with("max error over the history")),
            "{file}: y label"
        );
        for name in &lines {
            assert!(
                texts.iter().any(|t| t == name),
                "{file}: legend entry {name}"
            );
        }
        // Every plotted setting is a marker; the front's settings get a ring as well.
        let plotted = report
            .rows
            .iter()
            .filter(|r| r.completed() && r.error_max > 0.0 && r.error_max.is_finite())
            .count();
        let circles = doc
            .descendants()
            .filter(|n| n.has_tag_name("circle"))
            .count();
        assert!(
            circles > plotted,
            "{file}: {circles} markers for {plotted} settings"
        );
        let lines_drawn = doc
            .descendants()
            .filter(|n| n.has_tag_name("polyline"))
            .filter(|n| {
                n.attribute("points")
                    .unwrap_or_default()
                    .split_whitespace()
                    .count()
                    >= 2
            })
            .count();
        assert!(
            lines_drawn >= lines.len(),
            "{file}: {lines_drawn} lines for {} series",
            lines.len()
        );
    }
}
