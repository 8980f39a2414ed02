//! Issue 15's spec inputs, each a regression test: what once overflowed the stack, ran
//! without bound or was silently accepted now gives a located error (a `file:line:col`
//! inside the spec, with the caret under the text the message is about) within seconds.
//!
//! Expected locations are found in the edited source itself, never copied from the
//! engine's output. Each case runs on its own thread under a liveness guard: a case that
//! has not finished by then fails as a hang (not a timing assertion; each takes
//! milliseconds).

use model_gen::syntax::diagnostic::Diagnostic;
use std::sync::mpsc;
use std::time::Duration;

const FILE: &str = "specs/flexible_arm.kane";
const GUARD: Duration = Duration::from_secs(20);

fn arm() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/flexible_arm.kane");
    std::fs::read_to_string(path).expect("specs/flexible_arm.kane is readable")
}

/// The arm with `from` (which must occur exactly once) replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    let src = arm();
    assert_eq!(src.matches(from).count(), 1, "`{from}` occurs once");
    src.replacen(from, to, 1)
}

/// Every diagnostic of the spec through discretization, computed under the guard.
fn diagnostics(src: String) -> Vec<Diagnostic> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            let r = match model_gen::derive(&src) {
                Err(d) => d,
                Ok(dv) => match model_gen::discretize(&dv) {
                    Err(d) => vec![d],
                    Ok(_) => vec![],
                },
            };
            let _ = tx.send(r);
        })
        .expect("spawn");
    rx.recv_timeout(GUARD)
        .expect("the engine finishes (no hang, no abort)")
}

/// The error containing `message`; its caret must sit on `target`, found after `context`.
fn located(src: &str, message: &str, context: &str, target: &str) -> Diagnostic {
    let diags = diagnostics(src.to_string());
    let all = model_gen::syntax::diagnostic::render_all(&diags, FILE, src);
    let d = diags
        .iter()
        .find(|d| d.is_error() && d.message.contains(message))
        .unwrap_or_else(|| panic!("no error containing `{message}` among:\n{all}"))
        .clone();
    let at = src.find(context).expect("context in the source");
    let start = at + src[at..].find(target).expect("target after the context");
    assert_eq!(
        (d.span.start, d.span.end),
        (start, start + target.len()),
        "caret under `{target}`:\n{all}"
    );
    let (line, col) = model_gen::syntax::diagnostic::line_col(src, start);
    assert!(
        d.render(FILE, src)
            .contains(&format!("{FILE}:{line}:{col}")),
        "{all}"
    );
    d
}

#[test]
fn derivative_time_zero_discretizes_and_emits_not_a_stack_overflow() {
    // Every term keeps its order, nothing is pruned, and the weak form holds products such
    // as phi_i v''w'' whose integration by parts once cycled between the two modes (first
    // a SIGABRT, then a located "does not close" error). It now terminates by a measure
    // (codegen/discretize.rs), so each ordering goes through to emitted code.
    for k in ["0", "1", "2"] {
        let src = edit("derivative time -1", &format!("derivative time {k}"));
        let (tx, rx) = mpsc::channel();
        std::thread::Builder::new()
            .stack_size(8 << 20)
            .spawn(move || {
                let r = model_gen::derive(&src)
                    .map_err(|d| format!("{d:?}"))
                    .and_then(|dv| {
                        let mm = model_gen::discretize(&dv).map_err(|d| d.message)?;
                        let mut variant = model_gen::codegen::layout::Variant::default();
                        variant.modes.insert("v".into(), 2);
                        variant.modes.insert("w".into(), 2);
                        model_gen::codegen::emit::emit(&dv, &mm, &variant, "Arm", None)
                            .map_err(|d| d.message)
                    });
                let _ = tx.send(r);
            })
            .expect("spawn");
        let code = rx
            .recv_timeout(GUARD)
            .expect("finishes within the guard")
            .unwrap_or_else(|e| panic!("derivative time {k}: {e}"));
        assert!(code.contains("impl Arm"), "derivative time {k}");
    }
}

#[test]
fn a_power_of_a_sum_past_the_bound_names_the_expression() {
    // (5 terms)^64 has C(68, 4) = 814,385 terms: once minutes and gigabytes.
    let src = edit(
        "epsilon = 0.1\n",
        "epsilon = 0.1\nlet big = (mB + mC + L + IB + g)^64\n",
    );
    let d = located(
        &src,
        "too large to expand",
        "let big = ",
        "(mB + mC + L + IB + g)^64",
    );
    assert!(d.label.unwrap().contains("far more than"));
    // (5 terms)^4 = C(8, 4) = 70 terms is fine.
    let ok = edit(
        "epsilon = 0.1\n",
        "epsilon = 0.1\nlet small = (mB + mC + L + IB + g)^4\n",
    );
    assert!(diagnostics(ok).is_empty());
}

#[test]
fn a_product_of_large_sums_is_bounded_too() {
    let sum = "(mB + mC + L + IB + g + E + rho + A + Iy + Iz)";
    let src = edit(
        "epsilon = 0.1\n",
        &format!("epsilon = 0.1\nlet p = {sum}^3 * {sum}^3\n"),
    );
    // 220 * 220 = 48,400 > 10,000 terms.
    located(
        &src,
        "too large to expand",
        "let p = ",
        &format!("{sum}^3 * {sum}^3"),
    );
}

#[test]
fn a_million_digit_literal_is_refused_where_written() {
    let digits = "1".repeat(1_000_000);
    let src = edit(
        "parameter mB       = 5.0",
        &format!("parameter mB       = {digits}"),
    );
    located(&src, "digits", "parameter mB       = ", &digits);
}

#[test]
fn numbers_that_overflow_or_underflow_a_double_are_errors() {
    let src = edit("parameter E        = 7.1e10", "parameter E        = 1e400");
    located(
        &src,
        "overflows to infinity",
        "parameter E        = ",
        "1e400",
    );
    let src = edit("parameter E        = 7.1e10", "parameter E        = 1e-400");
    located(
        &src,
        "underflows to zero",
        "parameter E        = ",
        "1e-400",
    );
}

#[test]
fn second_model_and_derivative_statements_are_errors() {
    let src = edit("epsilon = 0.1\n", "epsilon = 0.1\nmodel another\n");
    let d = located(
        &src,
        "a second `model` statement",
        "model another",
        "model another",
    );
    assert_eq!(d.notes.len(), 1, "points at the first one too");
    let src = edit(
        "derivative space 1\n",
        "derivative space 1\nderivative time 0\n",
    );
    located(
        &src,
        "a second `derivative time` statement",
        "derivative space 1\n",
        "derivative time 0",
    );
}

#[test]
fn a_duplicated_partials_row_is_an_error() {
    let src = edit(
        "  w:     link.v = r3\n",
        "  w:     link.v = r3\n  w:     link.v = r3\n",
    );
    let diags = diagnostics(src.clone());
    let d = diags
        .iter()
        .find(|d| d.message.contains("a second row"))
        .unwrap_or_else(|| panic!("{diags:?}"));
    let second = src.rfind("  w:     link.v = r3").unwrap() + 2;
    let line = |o: usize| model_gen::syntax::diagnostic::line_col(&src, o).0;
    assert_eq!(line(d.span.start), line(second), "{d:?}");
    assert_eq!(
        line(d.notes[0].0.start),
        line(second) - 1,
        "the first row is noted"
    );
}

#[test]
fn a_forward_frame_reference_says_so() {
    let src = edit(
        "frame r = R rotate theta about 3\n",
        "frame q = j rotate theta about 1\nframe r = R rotate theta about 3\n",
    );
    let d = located(&src, "used before its declaration", "frame q = ", "j");
    assert!(d.help.unwrap().contains("move the declaration"));
}

#[test]
fn a_field_without_a_boundary_condition_fails_check_at_the_field() {
    // Free at the root: integration by parts leaves a root term. `check` must say so,
    // at the field, rather than accept it and let `expand` fail with no location.
    let src = edit("field w(x) order 1 clamped", "field w(x) order 1");
    let diags = diagnostics(src.clone());
    let d = diags.first().expect("an error");
    let w = src.find("field w(x)").unwrap() + "field ".len();
    assert_eq!(d.span.start, w, "{d:?}");
}

#[test]
fn a_sine_of_a_slope_in_a_rotation_fails_check_at_the_field() {
    let src = edit(
        "frame j = r rotate v' about 3 then rotate -w' about 2",
        "frame j = r rotate sin(v') about 3 then rotate -w' about 2",
    );
    let diags = diagnostics(src.clone());
    let d = diags.first().expect("an error");
    assert!(d.span != Default::default(), "located: {d:?}");
    let r = d.render(FILE, &src);
    assert!(r.contains(&format!("{FILE}:")), "{r}");
}

#[test]
fn cr_only_line_endings_are_one_clear_error() {
    let src = arm().replace('\n', "\r");
    let diags = diagnostics(src.clone());
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert!(diags[0].message.contains("CR-only"), "{:?}", diags[0]);
    assert_eq!(diags[0].span.start, src.find('\r').unwrap());
}

#[test]
fn crlf_and_a_byte_order_mark_derive_like_the_plain_spec() {
    let plain = model_gen::derive(&arm()).expect("the arm derives");
    for src in [arm().replace('\n', "\r\n"), format!("\u{feff}{}", arm())] {
        let dv = model_gen::derive(&src).unwrap_or_else(|d| panic!("{d:?}"));
        assert_eq!(model_gen::markdown(&dv), model_gen::markdown(&plain));
    }
}

#[test]
fn invalid_utf8_gives_the_line_and_byte_offset() {
    let dir = std::env::temp_dir().join(format!("bad-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.kane");
    let mut bytes = b"model m\nparameter a = 1 order 0\nlet b = a\xff\n".to_vec();
    bytes.extend_from_slice(b"\n");
    std::fs::write(&path, &bytes).unwrap();
    let e = model_gen::syntax::diagnostic::read_source(&path).unwrap_err();
    let offset = bytes.iter().position(|&b| b == 0xff).unwrap();
    assert!(e.contains("bad.kane:3:10:"), "{e}");
    assert!(e.contains(&format!("byte offset {offset}")), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_control_character_in_a_string_is_refused_where_it_is() {
    // Found by `cargo fuzz run spec_pipeline` after 543,807 executions: a lone carriage
    // return inside a parameter's description went into a generated `///` comment, which
    // rustc refuses ("bare CR not allowed in doc-comment").
    for bad in ["\r", "\u{7}", "\u{0}"] {
        let src = edit("\"Young's modulus\"", &format!("\"Young's{bad} modulus\""));
        located(&src, "control character", "parameter E", bad);
    }
    // A tab is whitespace and stays allowed.
    let src = edit("\"Young's modulus\"", "\"Young's\tmodulus\"");
    assert!(
        diagnostics(src).iter().all(|d| !d.is_error()),
        "a tab in a string is accepted"
    );
}

#[test]
fn an_eliminated_field_left_in_an_equation_is_located() {
    // Rotary inertia kept, time derivatives not lowering the order and the slope equation
    // of v pruned less: E*Iz*v''*u'' terms of the curvature survive in it while u is
    // eliminated by `solve u for Vx`. Once an unlocated layout error at 1:1.
    let src = edit("moment z^2 = 0", "moment z^2 = rho*Iy/A")
        .replacen("derivative time -1", "derivative time 0", 1)
        .replacen("prune equation v' drop 4", "prune equation v' drop 6", 1);
    let d = located(&src, "`u` has no modes", "field v(x)", "v");
    assert!(
        d.help
            .as_deref()
            .unwrap_or("")
            .contains("neglect u in modes"),
        "{d:?}"
    );
}

#[test]
fn a_product_of_many_modal_amplitudes_is_refused_not_ground_through() {
    // Found by `cargo fuzz run spec_pipeline` (a timeout: 10.9 s in discretization): the
    // arm mutated to keep nearly everything gave terms like w'@L^7 dot(w')@L, whose
    // canonical form was searched over every renaming of nine slots.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fuzz/corpus/spec_pipeline/many_amplitudes.kane"
    );
    let src = std::fs::read_to_string(path).expect("the corpus file is readable");
    let diags = diagnostics(src.clone());
    let d = diags
        .iter()
        .find(|d| d.message.contains("modal amplitudes"))
        .unwrap_or_else(|| panic!("a bound on the amplitudes: {diags:?}"));
    assert!(
        d.span.end > d.span.start && d.span.end <= src.len(),
        "{d:?}"
    );
}

/// The torsion spec (a second-order twist field beside the arm's bending fields).
fn torsion() -> String {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../specs/flexible_arm_torsion.kane"
    );
    std::fs::read_to_string(path).expect("specs/flexible_arm_torsion.kane is readable")
}

#[test]
fn the_torsion_spec_checks_and_its_twist_gets_shaft_modes() {
    let src = torsion();
    let diags = diagnostics(src.clone());
    assert!(
        diags.iter().all(|d| !d.is_error()),
        "{}",
        model_gen::render_all(&diags, FILE, &src)
    );
    let dv = model_gen::derive(&src).expect("derives");
    let mm = model_gen::discretize(&dv).expect("discretizes");
    let kinds: Vec<(&str, _)> = mm
        .fields
        .iter()
        .map(|f| dv.model.name(*f))
        .zip(mm.kinds.iter().copied())
        .collect();
    use model_gen::codegen::kind::FieldKind::*;
    assert_eq!(
        kinds,
        [("v", ClampedBeam), ("w", ClampedBeam), ("phi", FixedShaft)]
    );
}

#[test]
fn clamped_on_a_second_order_field_is_too_many_conditions_at_the_support() {
    // `clamped` says phi = phi' = 0 at the hub; the twist's equation G*J*phi'' takes one.
    let src = torsion().replacen(
        "field phi(x) order 1 fixed",
        "field phi(x) order 1 clamped",
        1,
    );
    let d = located(
        &src,
        "second-order field",
        "field phi(x) order 1 ",
        "clamped",
    );
    assert!(d.help.as_deref().unwrap_or("").contains("`fixed`"), "{d:?}");
    let src = torsion().replacen(
        "field phi(x) order 1 fixed",
        "field phi(x) order 1 pinned",
        1,
    );
    located(
        &src,
        "takes one condition",
        "field phi(x) order 1 ",
        "pinned",
    );
}

#[test]
fn fixed_on_a_fourth_order_field_is_too_few_conditions_at_the_support() {
    // `fixed` (w = 0 only) on the bending field w: its root term E*Iy*w''*dw' would need
    // w' = 0 too. Said at the support, with both valid fourth-order supports.
    let src = edit("field w(x) order 1 clamped", "field w(x) order 1 fixed");
    let d = located(&src, "fourth-order field", "field w(x) order 1 ", "fixed");
    let help = d.help.as_deref().unwrap_or("");
    assert!(
        help.contains("`clamped`") && help.contains("`pinned`"),
        "{d:?}"
    );
}
