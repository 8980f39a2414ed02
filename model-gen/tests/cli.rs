//! `model-gen` as a user runs it: `check` on a spec of their own, outside the repository,
//! and output that a closed pipe cuts short (`model-gen expand ... | head -1`).

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_model-gen");

/// A single pendulum, as a user would write it: no fields, one coordinate.
const SWING: &str = "\
model swing
epsilon = 0.1
parameter m = 2.0 order 0 \"bob mass\"
parameter l = 0.5 order 0 \"rod length\"
parameter g = 9.81 order 0 \"gravity\"
coordinate q order 0 \"angle from the downward vertical\"
frame N inertial
frame A = N rotate q about 3
body bob rigid {
  frame A
  mass m
  inertia (0, 0, 0) in A
  position l*A1
}
gravity g*N1
partials {
  q: bob.omega = A3, bob.v = l*A2
}
";

#[test]
fn check_accepts_a_spec_outside_the_repository_and_locates_its_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("swing.kane");
    std::fs::write(&good, SWING).unwrap();
    let out = Command::new(BIN).arg("check").arg(&good).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("ok: model `swing`, 1 equations"),
        "{stdout}"
    );

    // The later stages take it too (no fields: nothing to discretize).
    let out = Command::new(BIN).arg("modal").arg(&good).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let bad = tmp.path().join("bad.kane");
    std::fs::write(&bad, SWING.replace("bob.v = l*A2", "bob.v = l*A1")).unwrap();
    let out = Command::new(BIN).arg("check").arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let line = SWING.lines().position(|l| l.contains("bob.v")).unwrap() + 1;
    assert!(
        err.contains(&format!("{}:{line}:", bad.display())),
        "the error names the file, line and column: {err}"
    );
    assert!(
        err.contains("wrong partial velocity bob.v for `q`"),
        "{err}"
    );
}

/// Issue 15: `model-gen expand … | head -1` once panicked on the broken pipe. The reader
/// takes one line and closes the pipe; the generated code is more than a pipe (64 KiB)
/// and the reader's buffer hold, so a later write must fail, and it must end with exit 1
/// and one line on stderr, never a panic.
#[test]
fn expand_into_a_closed_pipe_ends_with_a_message_not_a_panic() {
    // The largest expansion of the shipped specs (94 kB at 4 modes; the arm's is 59 kB).
    let spec =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/flexible_arm_foreshortening.kane");
    let args = [
        "expand".as_ref(),
        spec.as_os_str(),
        "--modes".as_ref(),
        "v=4,w=4".as_ref(),
    ];
    let whole = Command::new(BIN).args(args).output().unwrap();
    assert!(whole.status.success());
    let size = whole.stdout.len();
    assert!(
        size > 80_000,
        "the expansion is {size} bytes, more than a pipe holds"
    );

    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader (and with it the pipe's read end) is gone here, as `head -1` exits.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!first.is_empty());
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
}

/// Issue 15: `model-gen expand … > /dev/full` (and the other commands that print) end
/// with exit 1 and a message, not "failed printing to stdout".
#[test]
fn a_full_disk_on_stdout_ends_with_a_message_not_a_panic() {
    if std::fs::metadata("/dev/full").is_err() {
        eprintln!("no /dev/full here; skipped");
        return;
    }
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/flexible_arm.kane");
    let spec = spec.to_str().unwrap();
    for args in [
        vec!["expand", spec, "--modes", "v=2,w=2"],
        vec!["modal", spec],
        vec!["equations", spec],
        vec!["check", spec],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(BIN)
            .args(&args)
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// Issue 27, item 5: a failed write to stderr (`2>/dev/full`) is no panic (exit code
/// 101): each command exits with its own code (2 for a file it cannot read or a wrong
/// argument, 0 for a spec that checks), whatever becomes of its messages.
#[test]
fn a_full_disk_on_stderr_is_no_panic() {
    if std::fs::metadata("/dev/full").is_err() {
        eprintln!("no /dev/full here; skipped");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let swing = tmp.path().join("swing.kane");
    std::fs::write(&swing, SWING).unwrap();
    let swing = swing.to_str().unwrap();
    for (args, code) in [
        (vec!["check", "/nonexistent.kane"], 2),
        (vec!["check", swing], 0),
        (vec!["--bogus"], 2),
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(BIN)
            .args(&args)
            .stdout(Stdio::null())
            .stderr(full)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(code), "{args:?}");
    }
}

/// Issue 27, item 8: a FIFO with no writer (which blocked `check` for ever), a device
/// (read until memory ran out) and a directory are refused with what they are; a spec
/// of 2,000,000 `let` lines (50 MB, which aborted the allocator under a 4 GiB limit) is
/// refused by the size cap before the engine sees it, naming the variable that raises
/// the cap.
#[test]
fn spec_paths_that_are_not_files_or_too_large_are_refused_with_what_they_are() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    assert!(Command::new("mkfifo")
        .arg(dir.join("pipe.kane"))
        .status()
        .unwrap()
        .success());
    let mut big = String::from(SWING);
    for i in 0..2_000_000 {
        big.push_str(&format!("let z{i} = m*l\n"));
    }
    std::fs::write(dir.join("big.kane"), big).unwrap();
    let pipe = dir.join("pipe.kane");
    let big = dir.join("big.kane");
    for (path, said) in [
        (pipe.to_str().unwrap(), "is not a regular file"),
        ("/dev/zero", "is not a regular file"),
        (dir.to_str().unwrap(), "is a directory"),
        (big.to_str().unwrap(), "FLEXARM_MAX_INPUT_MB"),
    ] {
        let mut child = Command::new(BIN)
            .args(["check", path])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > std::time::Duration::from_secs(30) {
                let _ = child.kill();
                panic!("check {path} still running after 30 s");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{path}: {err}");
        assert!(err.contains(said), "{path}: {err}");
    }
}

/// Issue 27, item 10: `expand --name` must be a Rust type name (a keyword, an empty
/// name, `1abc` or `a b` gave "internal error: the generated code does not parse"), and
/// `--modes` must not give a field twice (`v=2,v=3,w=2` was accepted).
#[test]
fn expand_validates_its_arguments() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/flexible_arm.kane");
    let spec = spec.to_str().unwrap();
    let expand = |args: &[&str]| {
        let out = Command::new(BIN)
            .args(["expand", spec])
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    for name in ["fn", "", "1abc", "a b", "self", "r#fn", "_"] {
        let (code, err) = expand(&["--modes", "v=2,w=2", "--name", name]);
        assert_eq!(code, Some(2), "--name {name:?}: {err}");
        assert!(err.contains("is not a Rust type name"), "{name:?}: {err}");
        assert!(!err.contains("internal error"), "{name:?}: {err}");
    }
    let (code, err) = expand(&["--modes", "v=2,v=3,w=2"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("v=2 and v=3"), "{err}");
    let (code, err) = expand(&["--modes", "v=2,w=2", "--name", "Arm2"]);
    assert_eq!(code, Some(0), "{err}");
}

/// Issue 27, item 11: the paper's arm without its payload and without the pruning rule
/// on the axial boundary equation fails to solve for Vx; the message now says which
/// rule is missing.
#[test]
fn a_non_constant_coefficient_in_a_solve_hints_at_the_missing_pruning_rule() {
    let arm = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/flexible_arm.kane"),
    )
    .unwrap();
    let body = arm.find("body payload rigid {").unwrap();
    let body_end = body + arm[body..].find("}\n").unwrap() + 2;
    let spec: String = format!("{}{}", &arm[..body], &arm[body_end..])
        .replace("  outboard payload\n", "")
        .replace(", payload.omega = r3,\n", ",\n")
        .replace(", payload.v = -v@L*r1 + L*r2", "")
        .replace(", payload.v = r3", "")
        .lines()
        .filter(|l| {
            let payload_row = l.contains("payload.") && l.contains("@L:");
            let dropped =
                l.starts_with("effect payload_inertia") || *l == "prune equation u@L drop 4";
            !(payload_row || dropped)
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("no_payload.kane");
    std::fs::write(&path, spec).unwrap();
    let out = Command::new(BIN).arg("check").arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("the coefficient of Vx(L) is not a constant"),
        "{err}"
    );
    assert!(err.contains("`prune equation u@L drop N`"), "{err}");
}

/// Issue 27, item 11: a parameter named like a frame (`R`, the arm's inertial frame) is
/// one error at the frame, not the right first error and then about ten misleading
/// ones ("frame `r` is used before its declaration", "unknown symbol `r3`").
#[test]
fn a_parameter_named_like_a_frame_is_one_error() {
    let arm = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/flexible_arm.kane"),
    )
    .unwrap();
    let spec = arm.replacen(
        "parameter mC ",
        "parameter R = 1.0 order 0 \"a radius\"\nparameter mC ",
        1,
    );
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("clash.kane");
    std::fs::write(&path, spec).unwrap();
    let out = Command::new(BIN).arg("check").arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    assert!(err.contains("`R` is declared twice"), "{err}");
}

/// `model-gen expand` says where each block comes from: for every term of the reduced
/// model (`model-gen modal`'s listing, made by another printer path from the modal model,
/// not from the emitted code), the expanded code carries a comment with that equation and
/// term, and as many of them as the code has term blocks. The paper's arm at 2 modes.
#[test]
fn expand_names_the_term_of_every_block() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/flexible_arm.kane");
    let run = |args: &[&str]| {
        let out = Command::new(BIN)
            .args(args)
            .output()
            .expect("model-gen runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).expect("utf-8")
    };
    let code = run(&["expand", spec, "--modes", "v=2,w=2"]);
    let listing = run(&["modal", spec]);
    let mut terms = 0;
    let mut row = String::new();
    for line in listing.lines() {
        if line.starts_with("audit") {
            break;
        }
        if let Some(rest) = line.strip_prefix("equation ") {
            row = rest.split(':').next().unwrap_or_default().to_string();
            continue;
        }
        let term = line.trim();
        if term.is_empty() {
            continue;
        }
        terms += 1;
        let comment = format!("// equation {row}: {term}");
        assert!(
            code.contains(&comment),
            "no block of the expanded code says `{comment}`"
        );
    }
    assert!(terms > 40, "the listing has {terms} terms");
    // Every label heads a block: the line after it opens one.
    let lines: Vec<&str> = code.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        if l.trim_start().starts_with("// equation ") {
            let next = lines.get(i + 1).map_or("", |n| n.trim());
            assert!(next.starts_with('{'), "label `{}` heads `{next}`", l.trim());
        }
    }
    // Every mass and force term block (a `let k = c_..` nest, the coefficient's local
    // named from its expression) is labelled.
    let blocks = code.matches("let k = c_").count();
    let labelled = lines
        .windows(3)
        .filter(|w| w[0].trim_start().starts_with("// equation ") && w[2].contains("let k = c_"))
        .count();
    assert_eq!(
        labelled, blocks,
        "{labelled} of {blocks} term blocks labelled"
    );
    assert!(
        !code.contains("__provenance!("),
        "a label left as a macro call"
    );
}
