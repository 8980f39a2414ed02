//! `scenes/reference/`: the example scenes' reference histories, made by the project's
//! independent solutions (not by the model), and a check that the shipped files are what
//! those solutions give today.
//!
//! `spinup.csv` and `spinup_4.csv`: the geometrically exact beam of
//! `workspace_tests::elastica_reference` (inextensible elastica in its slope angle, Ritz on
//! 8 Legendre slopes, 24 nodes, RK4 at 0.5 ms; converged to 2e-5 of the peak,
//! `tests/tests/foreshortening_spinup.rs`) for `scenes/spinup.toml` (Ωs = 10 rad/s) and
//! `scenes/spinup_4.toml` (Ωs = 4 rad/s), v_tip along the hub frame's r2 every 0.01 s.
//!
//! Regenerate: `FLEXARM_WRITE_REFERENCE=1 cargo test --release -p workspace-tests --test
//! reference_data`. Without the variable the test recomputes every file and compares it
//! with the shipped one.

use std::path::PathBuf;

use workspace_tests::elastica_reference;
use workspace_tests::spinup_reference::SpinupBeam;

const DURATION: f64 = 30.0;
const EVERY: f64 = 0.01;

/// The spin-up scenes' beam (their `[parameters]`: EI = E Iz, ρ, L; Ts = 15 s).
fn beam(omega: f64) -> SpinupBeam {
    SpinupBeam {
        ei: 7.0e10 * 2.0e-7,
        rho: 1.2,
        length: 10.0,
        omega,
        ts: 15.0,
    }
}

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/reference")
}

fn csv(history: &[(f64, f64)]) -> String {
    let mut out = String::from("t,v_tip\n");
    for (t, v) in history {
        // Shortest round-trip text: the file holds the computed doubles exactly.
        out.push_str(&format!("{t},{v:e}\n"));
    }
    out
}

fn read(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .skip(1)
        .map(|l| {
            let (t, v) = l.split_once(',').expect("two columns");
            (t.parse().expect("t"), v.parse().expect("v_tip"))
        })
        .collect()
}

#[test]
fn the_shipped_references_are_what_the_exact_beam_gives() {
    let write = std::env::var_os("FLEXARM_WRITE_REFERENCE").is_some();
    for (file, omega) in [("spinup.csv", 10.0), ("spinup_4.csv", 4.0)] {
        let fresh = elastica_reference::tip_history(&beam(omega), 8, 24, DURATION, EVERY, 20)
            .expect("elastica");
        let path = reference_dir().join(file);
        if write {
            std::fs::write(&path, csv(&fresh)).expect("write the reference");
        }
        let shipped = read(&std::fs::read_to_string(&path).expect("scenes/reference file"));
        assert_eq!(shipped.len(), fresh.len(), "{file}: rows");
        let peak = fresh.iter().fold(0.0_f64, |m, (_, v)| m.max(v.abs()));
        for ((ts, vs), (tf, vf)) in shipped.iter().zip(&fresh) {
            assert!((ts - tf).abs() < 1e-12, "{file}: t {ts} vs {tf}");
            assert!(
                (vs - vf).abs() <= 1e-12 * peak,
                "{file}: at t = {tf}: shipped {vs}, fresh {vf}"
            );
        }
        println!(
            "{file}: {} rows, peak {peak:.6} m, equal to a fresh run",
            fresh.len()
        );
    }
}

/// The reference is the truth the study measures against, so it must be independent of
/// the model and agree with a second geometrically exact solution written by others:
/// Exudyn's ANCF cable, 16 elements, h = 1.25 ms (bench/peers/results; extensible, so it
/// differs from the inextensible elastica by the axial strain, 2e-4 at the root). Whole
/// histories, every 0.01 s, over the peak.
#[test]
fn the_references_agree_with_exudyn_over_the_whole_history() {
    let peers = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../bench/peers/results");
    for (file, peer) in [
        ("spinup.csv", "exudyn_spinup_10.csv"),
        ("spinup_4.csv", "exudyn_spinup_4.csv"),
    ] {
        let ours = read(&std::fs::read_to_string(reference_dir().join(file)).expect("file"));
        let theirs = read(&std::fs::read_to_string(peers.join(peer)).expect("peer file"));
        assert_eq!(ours.len(), theirs.len(), "{file}: rows");
        let peak = ours.iter().fold(0.0_f64, |m, (_, v)| m.max(v.abs()));
        let mut worst = 0.0_f64;
        for ((t, a), (tp, b)) in ours.iter().zip(&theirs) {
            assert!((t - tp).abs() < 1e-9, "{t} vs {tp}");
            worst = worst.max((a - b).abs() / peak);
        }
        println!("{file}: peak {peak:.6} m; max |elastica - Exudyn ANCF| / peak = {worst:.2e}");
        assert!(worst <= 2e-3, "{file}: {worst:e}");
    }
}
