use std::collections::BTreeMap;
use std::path::PathBuf;

use proptest::prelude::*;

use super::*;

fn variant(v: usize, w: usize) -> Variant {
    Variant {
        modes: BTreeMap::from([("v".to_string(), v), ("w".to_string(), w)]),
    }
}

fn param(name: &'static str, default: f64, constraint: Constraint) -> ParameterDesc {
    ParameterDesc {
        name,
        default,
        constraint,
        doc: "",
    }
}

fn coord(name: &str, kind: CoordKind) -> CoordInfo {
    CoordInfo {
        name: name.to_string(),
        kind,
    }
}

fn arm() -> ModelInfo {
    ModelInfo {
        name: "flexible_arm".to_string(),
        variants: vec![variant(4, 4), variant(2, 2), variant(6, 0)],
        parameters: vec![
            param("E", 7.0e10, Constraint::Positive),
            param("rho", 2700.0, Constraint::Positive),
            param("L", 1.0, Constraint::Positive),
            param("c_v", 0.0, Constraint::NonNegative),
            param("g", 9.81, Constraint::Any),
        ],
        coordinates: vec![
            coord("theta", CoordKind::Ode),
            coord("d", CoordKind::Ode),
            coord("v", CoordKind::Field),
            coord("w", CoordKind::Field),
        ],
        inputs: vec!["T".to_string(), "F".to_string()],
        effects: ["gravity", "centrifugal", "coriolis", "fractional_damping"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        effect_links: vec![],
        not_compiled: None,
    }
}

const GOOD: &str = r#"model = "flexible_arm"
modes = { v = 4, w = 4 }
duration = 30.0
effects_off = ["gravity"]

[parameters]
E = 7.0e10
c_v = 0.5

[initial]
d = 0.1
v = [0.01, 0, 0, 0]
w_dot = [0, 0.5, 0, 0]

[inputs]
T = { kind = "bang-bang", amplitude = 2.0, t_switch = 0.5, t_end = 1.0 }
F = 1.5
"#;

fn parse(src: &str) -> Result<Scene, SceneErrors> {
    parse_scene(src, "scenes/spin.toml", &[arm()])
}

fn errors(src: &str) -> Vec<SceneError> {
    match parse(src) {
        Ok(s) => panic!("expected an error, parsed {s:?}"),
        Err(e) => e.0,
    }
}

/// The single error of `src`, checked to be on `line` at the first occurrence of `culprit`.
fn error_on(src: &str, line: usize, culprit: &str) -> SceneError {
    let text = src.lines().nth(line - 1).expect("line exists");
    let byte = text
        .find(culprit)
        .unwrap_or_else(|| panic!("`{culprit}` not on line {line}: {text}"));
    error_at(src, line, text[..byte].chars().count() + 1)
}

/// The error of `src` located on `line` at `culprit`, among possibly several.
fn error_among(src: &str, line: usize, culprit: &str) -> SceneError {
    let text = src.lines().nth(line - 1).expect("line exists");
    let col = text[..text.find(culprit).expect("culprit on line")]
        .chars()
        .count()
        + 1;
    let errs = errors(src);
    errs.iter()
        .find(|e| e.location().is_some_and(|l| (l.line, l.col) == (line, col)))
        .unwrap_or_else(|| panic!("no error at {line}:{col} in {errs:#?}"))
        .clone()
}

/// The single error of `src`, checked to be at `line:col`.
fn error_at(src: &str, line: usize, col: usize) -> SceneError {
    let errs = errors(src);
    assert_eq!(errs.len(), 1, "{errs:#?}");
    let e = errs.into_iter().next().unwrap();
    let at = e.location().expect("a location");
    assert_eq!((at.line, at.col), (line, col), "{}", e.render());
    assert_eq!(at.file, "scenes/spin.toml");
    e
}

fn assert_words(e: &SceneError, words: &[&str]) {
    let text = e.render();
    for w in words {
        assert!(text.contains(w), "`{w}` not in:\n{text}");
    }
}

/// GOOD with `line` (1-based) replaced.
fn with_line(line: usize, text: &str) -> String {
    let mut lines: Vec<&str> = GOOD.lines().collect();
    lines[line - 1] = text;
    lines.join("\n") + "\n"
}

#[test]
fn good_scene_parses_with_defaults_filled() {
    let s = parse(GOOD).unwrap();
    assert_eq!(s.name, "spin");
    assert_eq!(s.model, "flexible_arm");
    assert_eq!(s.variant_index, 0);
    assert_eq!(s.duration, 30.0);
    assert_eq!(s.parameter("E"), Some(7.0e10));
    assert_eq!(s.parameter("rho"), Some(2700.0));
    assert!(
        s.parameters
            .iter()
            .find(|p| p.name == "c_v")
            .unwrap()
            .from_scene
    );
    assert!(
        !s.parameters
            .iter()
            .find(|p| p.name == "g")
            .unwrap()
            .from_scene
    );
    let v = s.initial_of("v").unwrap();
    assert_eq!(
        (v.position.as_slice(), v.velocity.as_slice()),
        (&[0.01, 0.0, 0.0, 0.0][..], &[0.0; 4][..])
    );
    assert_eq!(
        s.initial_of("w").unwrap().velocity,
        vec![0.0, 0.5, 0.0, 0.0]
    );
    assert_eq!(s.initial_of("theta").unwrap().position, vec![0.0]);
    assert_eq!(s.initial_of("d").unwrap().position, vec![0.1]);
    assert_eq!(s.input("F"), Some(&Profile::Constant { value: 1.5 }));
    assert_eq!(
        s.input("T"),
        Some(&Profile::BangBang {
            amplitude: 2.0,
            t_start: 0.0,
            t_switch: 0.5,
            t_end: 1.0
        })
    );
    assert!(!s.effect_enabled("gravity") && s.effect_enabled("coriolis"));
    assert_eq!(
        s.solver,
        Solver::Dopri5 {
            rtol: 1e-8,
            atol: 1e-10,
            max_step: None
        }
    );
    assert_eq!(s.damping, Damping::Soe { tol: 1e-6 });
    assert_eq!(s.output.dir, PathBuf::from("runs/spin"));
    assert_eq!((s.output.every, s.output.plots), (0.01, true));
    assert!(s.prescribed.is_empty());
    assert_eq!(s.breakpoints(), vec![0.5, 1.0]);
}

#[test]
fn full_scene_with_every_section() {
    let src = r#"model = "flexible_arm"
description = "Kane–Ryan–Banerjee spin-up"
modes = { v = 2, w = 2 }
duration = 30
effects = ["centrifugal", "coriolis"]
[initial]
theta = 0.1
[prescribed]
theta = { kind = "spinup", omega = 4.0, ts = 15.0 }
d = "fixed"
[inputs]
T = { kind = "table", points = [[0, 0], [1, 2.0], [3, 0]] }
F = { kind = "sine", amplitude = 1.0, frequency = 2.0 }
[solver]
method = "generalized-alpha"
dt = 1e-3
[damping]
method = "full-memory"
[output]
dir = "out/x"
every = 0.05
plots = false
"#;
    let s = parse(src).unwrap();
    assert_eq!(s.variant_index, 1);
    assert_eq!(s.description.as_deref(), Some("Kane–Ryan–Banerjee spin-up"));
    assert_eq!(
        s.prescribed_motion("theta"),
        Some(&Motion::Spinup {
            position0: 0.1,
            omega: 4.0,
            ts: 15.0
        })
    );
    assert_eq!(
        s.prescribed_motion("d"),
        Some(&Motion::Fixed { position: 0.0 })
    );
    assert_eq!(
        s.solver,
        Solver::GeneralizedAlpha {
            dt: 1e-3,
            rho_inf: DEFAULT_RHO_INF
        }
    );
    assert_eq!(s.damping, Damping::FullMemory);
    assert!(
        s.effect_enabled("coriolis")
            && !s.effect_enabled("gravity")
            && !s.effect_enabled("fractional_damping")
    );
    assert_eq!(
        s.output,
        OutputSettings {
            dir: "out/x".into(),
            every: 0.05,
            plots: false
        }
    );
    assert_eq!(s.breakpoints(), vec![1.0, 3.0, 15.0]);
    assert_eq!(s.initial_of("v").unwrap().position.len(), 2);
    // The resolved scene goes into summary.json as is.
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["prescribed"][0]["motion"]["kind"], "spinup");
    assert_eq!(json["solver"]["method"], "generalized-alpha");
    assert_eq!(
        json["inputs"][0]["profile"]["points"][1],
        serde_json::json!([1.0, 2.0])
    );
}

#[test]
fn single_variant_models_need_no_modes() {
    let mut m = arm();
    m.variants.truncate(1);
    let s = parse_scene("model = \"flexible_arm\"\nduration = 1\n", "a.toml", &[m]).unwrap();
    assert_eq!(s.modes, variant(4, 4).modes);
}

#[test]
fn unknown_top_level_key_suggests() {
    // Also reported: the now missing `duration`.
    let e = error_among(&with_line(3, "duraton = 30.0"), 3, "duraton");
    assert!(matches!(&e, SceneError::Unknown { suggestion: Some(s), .. } if s == "duration"));
    assert_words(
        &e,
        &[
            "unknown key",
            "duraton",
            "did you mean `duration`",
            "valid:",
        ],
    );
}

#[test]
fn missing_required_values_point_at_their_table() {
    let e = error_at("model = \"flexible_arm\"\nmodes = { v = 4, w = 4 }\n", 1, 1);
    assert!(matches!(&e, SceneError::Missing { what, .. } if what.contains("duration")));
    let e = error_on(
        &(GOOD.to_string() + "[solver]\nmethod = \"rk4\"\n"),
        18,
        "solver",
    );
    assert_words(&e, &["missing `dt` in [solver]", "fixed-step"]);
    let e = error_on(&with_line(16, "T = { amplitude = 2.0 }"), 16, "{");
    assert_words(&e, &["missing `kind`", "bang-bang", "smooth-ramp"]);
}

#[test]
fn unknown_parameter_suggests_and_lists() {
    let e = error_on(&with_line(7, "Ee = 7.0e10"), 7, "Ee");
    assert_words(
        &e,
        &[
            "unknown parameter `Ee`",
            "did you mean `E`",
            "E, rho, L, c_v, g",
        ],
    );
}

#[test]
fn bad_numbers_are_rejected_with_the_rule() {
    let e = error_on(&with_line(7, "E = -7.0e10"), 7, "-7");
    assert!(matches!(&e, SceneError::BadNumber { value, .. } if *value == -7.0e10));
    assert_words(&e, &["parameters.E", "positive"]);
    let e = error_on(&with_line(8, "c_v = -0.1"), 8, "-0.1");
    assert_words(&e, &["non-negative"]);
    let e = error_on(&with_line(3, "duration = nan"), 3, "nan");
    assert_words(&e, &["duration", "finite", "NaN"]);
    let e = error_on(&with_line(3, "duration = 0"), 3, "0");
    assert_words(&e, &["positive"]);
    let e = error_on(&with_line(11, "d = -inf"), 11, "-inf");
    assert_words(&e, &["initial.d", "finite"]);
    let e = error_on(&with_line(12, "v = [0.01, inf, 0, 0]"), 12, "inf");
    assert_words(&e, &["initial.v[1]", "finite"]);
    let e = error_on(&(GOOD.to_string() + "[solver]\nrtol = 1.5\n"), 19, "1.5");
    assert_words(&e, &["solver.rtol", "in (0, 1)"]);
}

#[test]
fn uncompiled_variant_lists_available_ones() {
    let e = error_on(&with_line(2, "modes = { v = 3, w = 4 }"), 2, "{");
    assert_words(
        &e,
        &[
            "modes { v = 3, w = 4 } are not compiled",
            "{ v = 4, w = 4 }; { v = 2, w = 2 }; { v = 6, w = 0 }",
        ],
    );
    let e = error_on(&with_line(2, "modes = { v = 4, u = 4 }"), 2, "u");
    assert_words(&e, &["unknown modal field", "`u`", "v, w"]);
}

#[test]
fn modal_arrays_must_match_the_variant() {
    let e = error_on(&with_line(12, "v = [0.01, 0, 0]"), 12, "[");
    assert!(matches!(
        &e,
        SceneError::WrongLength {
            expected: 4,
            found: 3,
            ..
        }
    ));
    assert_words(
        &e,
        &["initial.v", "needs 4 values, found 3", "`v` has 4 modes"],
    );
    let e = error_on(&with_line(12, "v = 0.01"), 12, "0.01");
    assert_words(
        &e,
        &["must be an array of 4 numbers", "found the float 0.01"],
    );
}

#[test]
fn unsorted_tables_point_at_the_offending_time() {
    let e = error_on(
        &with_line(
            16,
            "T = { kind = \"table\", points = [[0, 0], [1, 1], [0.5, 2]] }",
        ),
        16,
        "0.5",
    );
    assert!(
        matches!(&e, SceneError::NotSorted { previous, t, .. } if *previous == 1.0 && *t == 0.5)
    );
    assert_words(
        &e,
        &["inputs.T.points", "not sorted", "t = 0.5 comes after t = 1"],
    );
    let e = error_on(
        &with_line(16, "T = { kind = \"table\", points = [[0, 0], [1, 1, 3]] }"),
        16,
        "[1, 1, 3]",
    );
    assert_words(
        &e,
        &[
            "inputs.T.points[1]",
            "needs 2 values, found 3",
            "[t, value]",
        ],
    );
}

#[test]
fn unknown_kinds_effects_inputs_and_coordinates_suggest() {
    let e = error_on(
        &with_line(16, "T = { kind = \"bangbang\", amplitude = 2.0 }"),
        16,
        "\"bangbang",
    );
    assert_words(
        &e,
        &[
            "unknown kind of input profile `bangbang`",
            "did you mean `bang-bang`",
        ],
    );
    let e = error_on(&with_line(4, "effects_off = [\"gravty\"]"), 4, "\"gravty");
    assert_words(&e, &["unknown effect `gravty`", "did you mean `gravity`"]);
    let e = error_on(&with_line(17, "f = 1.5"), 17, "f");
    assert_words(&e, &["unknown input `f`", "did you mean `F`"]);
    let e = error_on(&with_line(13, "w_dt = [0, 0.5, 0, 0]"), 13, "w_dt");
    assert_words(
        &e,
        &[
            "unknown coordinate in [initial] `w_dt`",
            "did you mean `w_dot`",
        ],
    );
    let src = with_line(
        16,
        "T = { kind = \"bang-bang\", amplitude = 2.0, t_swich = 0.5, t_end = 1.0 }",
    );
    let e = error_among(&src, 16, "t_swich");
    assert_words(&e, &["t_swich", "did you mean `t_switch`"]);
    assert_words(
        &error_among(&src, 16, "{"),
        &["missing `t_switch` in `inputs.T`"],
    );
    let e = error_on(&with_line(1, "model = \"flexible_armm\""), 1, "\"");
    assert_words(&e, &["unknown model", "did you mean `flexible_arm`"]);
}

/// A model that specs/ declares but this build leaves out (its crate's feature off) is
/// an error at the scene's `model` value that says how to compile it.
#[test]
fn a_model_left_out_of_the_build_says_how_to_compile_it() {
    let left_out = ModelInfo {
        name: "torsion_arm".into(),
        variants: vec![],
        parameters: vec![],
        coordinates: vec![],
        inputs: vec![],
        effects: vec![],
        effect_links: vec![],
        not_compiled: Some("build with `--features models/torsion_arm`".into()),
    };
    let src = GOOD.replacen("\"flexible_arm\"", "\"torsion_arm\"", 1);
    let e = match parse_scene(&src, "scenes/spin.toml", &[arm(), left_out]) {
        Ok(s) => panic!("parsed {s:?}"),
        Err(e) => e.0,
    };
    assert_eq!(e.len(), 1, "{e:#?}");
    let at = e[0].location().expect("located");
    assert_eq!((at.line, at.col), (1, 9));
    assert_words(
        &e[0],
        &[
            "`torsion_arm` is declared in specs/ but not compiled",
            "--features models/torsion_arm",
        ],
    );
}

#[test]
fn inconsistent_values_are_explained() {
    let e = error_on(
        &with_line(
            16,
            "T = { kind = \"bang-bang\", amplitude = 2.0, t_switch = 1.5, t_end = 1.0 }",
        ),
        16,
        "1.0 }",
    );
    assert_words(
        &e,
        &["`inputs.T.t_end` (1) must be after `inputs.T.t_switch` (1.5)"],
    );
    let e = error_on(
        &with_line(4, "effects_off = [\"gravity\"]\neffects = [\"coriolis\"]"),
        4,
        "effects_off",
    );
    assert_words(&e, &["`effects` and `effects_off` cannot both be given"]);
    let e = error_at(
        &with_line(4, "effects_off = [\"gravity\", \"gravity\"]"),
        4,
        27,
    );
    assert_words(&e, &["listed twice"]);
    let e = error_on(
        &(GOOD.to_string() + "[solver]\nmethod = \"rk4\"\ndt = 0.001\nrtol = 1e-6\n"),
        21,
        "rtol",
    );
    assert_words(
        &e,
        &[
            "`solver.rtol` does not apply to method = \"rk4\"",
            "rk4 takes: dt",
        ],
    );
    let e = error_on(
        &(GOOD.to_string() + "[solver]\nmethod = \"dopri\"\n"),
        19,
        "\"dopri",
    );
    assert_words(&e, &["did you mean `dopri5`"]);
}

#[test]
fn top_level_keys_after_a_table_header_are_explained() {
    let e = error_on(
        &(GOOD.to_string() + "effects = [\"coriolis\"]\n"),
        18,
        "effects",
    );
    assert_words(
        &e,
        &[
            "`effects` is a top-level key but sits inside [inputs]",
            "above the first [table] header",
        ],
    );
}

#[test]
fn prescribed_motions_own_their_coordinate() {
    let src = GOOD.replace("d = 0.1\n", "d_dot = 0.2\n")
        + "[prescribed]\nd = { kind = \"rate\", omega = 2.0 }\n";
    let e = error_on(&src, 11, "d_dot");
    assert_words(
        &e,
        &[
            "`d_dot` is set by the prescribed motion of `d` (kind = \"rate\")",
            "remove `d_dot`",
        ],
    );
    let e = error_on(
        &(GOOD.to_string() + "[prescribed]\nv = \"fixed\"\n"),
        19,
        "v",
    );
    assert_words(
        &e,
        &["`v` is a modal field and cannot be prescribed", "theta, d"],
    );
    let e = error_on(
        &(GOOD.to_string() + "[prescribed]\ntheta = { kind = \"spinup\", omega = 4.0 }\n"),
        19,
        "{",
    );
    assert_words(&e, &["missing `ts`"]);
    // Rate motion starts from the initial position and sets the initial velocity.
    let s = parse(&(GOOD.to_string() + "[prescribed]\nd = { kind = \"rate\", omega = 2.0 }\n"))
        .unwrap();
    assert_eq!(
        s.prescribed_motion("d"),
        Some(&Motion::Rate {
            position0: 0.1,
            omega: 2.0
        })
    );
    assert_eq!(s.initial_of("d").unwrap().velocity, vec![2.0]);
}

#[test]
fn type_and_syntax_errors() {
    let e = error_on(&with_line(3, "duration = \"30\""), 3, "\"30");
    assert_words(
        &e,
        &["`duration` must be a number, found the string \"30\""],
    );
    let e = error_at(&with_line(6, "[parameters"), 6, 12);
    assert!(matches!(e, SceneError::Syntax { .. }), "{e:?}");
    let e = error_on(&(GOOD.to_string() + "[output]\nplots = 1\n"), 19, "1");
    assert_words(&e, &["true or false"]);
}

#[test]
fn all_errors_are_reported_in_source_order() {
    let src = GOOD
        .replace("E = 7.0e10", "E = -1")
        .replace("v = [0.01, 0, 0, 0]", "v = [1]")
        .replace("duration = 30.0", "duration = -3");
    let errs = errors(&src);
    let lines: Vec<usize> = errs.iter().map(|e| e.location().unwrap().line).collect();
    assert_eq!(lines, vec![3, 7, 12], "{errs:#?}");
    let text = SceneErrors(errs).render();
    assert!(text.ends_with("3 errors in scene\n"), "{text}");
}

#[test]
fn render_shows_line_and_caret_under_the_culprit() {
    // Multi-byte characters before and inside the culprit: columns count characters.
    let src = "model = \"flexible_arm\"\nmodes = { v = 2, w = 2 }\nduration = 1\n[parameters]\n  \"ρ_x\" = 2\n";
    let e = error_at(src, 5, 3);
    let r = e.render();
    let expected_snippet = " --> scenes/spin.toml:5:3\n  |\n5 |   \"ρ_x\" = 2\n  |   ^^^^^\n";
    assert!(r.contains(expected_snippet), "{r}");
    assert!(r.starts_with("error: unknown parameter `ρ_x`\n"), "{r}");
    assert!(r.contains("help: valid: E, rho, L, c_v, g"), "{r}");
    assert_eq!(
        e.to_string(),
        "scenes/spin.toml:5:3: unknown parameter `ρ_x`"
    );
}

#[test]
fn load_scene_reports_missing_files() {
    let e = load_scene(std::path::Path::new("/nonexistent/x.toml"), &[arm()]).unwrap_err();
    assert!(matches!(e.first(), Some(SceneError::Io { .. })));
}

/// Edits that tend to produce almost-valid TOML: the interesting inputs for a validator.
fn mutate(src: &str, edits: &[(usize, usize, char)]) -> String {
    let mut chars: Vec<char> = src.chars().collect();
    for &(op, pos, c) in edits {
        if chars.is_empty() {
            chars.push(c);
            continue;
        }
        let i = pos % chars.len();
        match op % 3 {
            0 => chars.insert(i, c),
            1 => {
                chars.remove(i);
            }
            _ => chars[i] = c,
        }
    }
    chars.into_iter().collect()
}

fn check_never_panics(src: &str) {
    if let Err(e) = parse(src) {
        let lines = src.split('\n').count();
        for err in &e.0 {
            if let Some(at) = err.location() {
                assert!(at.line >= 1 && at.line <= lines && at.col >= 1, "{at:?}");
            }
            let _ = err.render();
        }
        let _ = e.render();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_never_panic(
        edits in prop::collection::vec(
            (0usize..3, 0usize..10_000, prop::sample::select(vec!['"', '[', ']', '{', '}', '=', ',', '.', '\n', '-', '0', '9', 'e', 'x', ' ', 'é', '#', '\'', 'n', 'i'])),
            1..8,
        )
    ) {
        check_never_panics(&mutate(GOOD, &edits));
    }

    #[test]
    fn arbitrary_text_never_panics(src in "\\PC{0,200}") {
        check_never_panics(&src);
    }

    #[test]
    fn random_values_in_a_valid_shape_never_panic(
        key in prop::sample::select(vec!["duration", "E", "theta", "v", "dt", "every", "t_end", "omega", "ts", "rho_inf"]),
        value in prop::sample::select(vec!["0", "-1", "1e308", "1e309", "-0.0", "nan", "-inf", "[]", "[1, 2]", "{}", "\"x\"", "true", "1979-05-27", "0x7f", "9223372036854775808"]),
    ) {
        let src = format!("{GOOD}[solver]\nmethod = \"generalized-alpha\"\ndt = 0.001\n[prescribed]\ntheta = {{ kind = \"spinup\", omega = 1, ts = 2 }}\n[output]\nevery = 0.1\n")
            .replace(&format!("\n{key} = "), &format!("\n{key} = {value} #"));
        check_never_panics(&src);
    }
}

#[test]
fn the_documented_example_parses() {
    let doc = include_str!("../../../docs/scenes.md");
    let start = doc.find("```toml\n").expect("an example") + 8;
    let end = start + doc[start..].find("```").expect("closed");
    let s = parse_scene(&doc[start..end], "spinup.toml", &[arm()])
        .unwrap_or_else(|e| panic!("{}", e.render()));
    assert_eq!(
        s.prescribed_motion("theta"),
        Some(&Motion::Spinup {
            position0: 0.0,
            omega: 4.0,
            ts: 15.0
        })
    );
    assert_eq!(
        s.solver,
        Solver::Dopri5 {
            rtol: 1e-9,
            atol: DEFAULT_ATOL,
            max_step: None
        }
    );
    assert_eq!(s.output.dir, PathBuf::from("runs/spinup"));
}

/// `rate-ramp` parses with its corner announced by default, `stop_at_corner = false`
/// hides it, and a wrong value is located at its key with what is valid.
#[test]
fn rate_ramp_motion_parses_and_its_errors_are_located() {
    let base = "model = \"flexible_arm\"\nmodes = { v = 4, w = 4 }\nduration = 2.0\n[prescribed]\n";
    let s = parse(&format!(
        "{base}theta = {{ kind = \"rate-ramp\", omega = 0.5, ts = 0.99 }}\n"
    ))
    .unwrap();
    assert_eq!(
        s.prescribed_motion("theta"),
        Some(&Motion::RateRamp {
            position0: 0.0,
            omega: 0.5,
            ts: 0.99,
            stop_at_corner: true
        })
    );
    assert_eq!(s.breakpoints(), vec![0.99]);
    let s = parse(&format!(
        "{base}theta = {{ kind = \"rate-ramp\", omega = 0.5, ts = 0.99, stop_at_corner = false }}\n"
    ))
    .unwrap();
    assert!(s.breakpoints().is_empty());
    let e = error_on(
        &format!("{base}theta = {{ kind = \"rate-ramp\", omega = 0.5, ts = -1.0 }}\n"),
        5,
        "-1.0",
    );
    assert_words(&e, &["ts"]);
    let e = error_on(
        &format!(
            "{base}theta = {{ kind = \"rate-ramp\", omega = 0.5, ts = 1.0, stop_at_corner = 1 }}\n"
        ),
        5,
        "1 }",
    );
    assert_words(&e, &["stop_at_corner"]);
    let e = error_on(
        &format!("{base}theta = {{ kind = \"rate-ramp\", omega = 0.5 }}\n"),
        5,
        "{",
    );
    assert_words(&e, &["ts"]);
}

#[test]
fn validity_max_pruned_ratio_is_read_and_must_be_positive() {
    let base = "model = \"flexible_arm\"\nmodes = { v = 4, w = 4 }\nduration = 2.0\n[validity]\n";
    let s = parse(&format!("{base}max_pruned_ratio = 0.05\n")).unwrap();
    assert_eq!(s.validity.max_pruned_ratio, Some(0.05));
    assert_eq!(
        parse(&format!("{base}max_deflection_ratio = 0.2\n"))
            .unwrap()
            .validity
            .max_pruned_ratio,
        None
    );
    let e = error_on(&format!("{base}max_pruned_ratio = 0.0\n"), 5, "0.0");
    assert_words(&e, &["max_pruned_ratio"]);
}
