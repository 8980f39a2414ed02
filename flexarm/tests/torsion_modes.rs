//! `flexarm modes scenes/torsion_modes.toml --json` (the arm with torsion at rest: θ and
//! d held, gravity off, no deflection) against exact frequency equations written here.
//!
//! Truth, from the scene's parameters:
//! - twist: a shaft of stiffness GJ and inertia ρI_p per length (I_p = Iy + Iz, ρ/A the
//!   density per area) fixed at 0; free at L, ω_k = (2k−1)π/(2L)·√(GJ/(ρI_p)); with the
//!   payload's I1C at L, GJφ'(L) = ω²I1C φ(L), i.e. βL·tan(βL) = ρI_pL/I1C, solved as
//!   b sin b − c cos b = 0 by bisection on each ((k−1)π, (k−1)π + π/2);
//! - bending of the square section (v and w alike): the cantilever with the payload's mass
//!   m and rotary inertia J at L, and the section's own rotary inertia ρr² (r² = I/A),
//!   which the torsion spec keeps: EI w'''' + ρr²ω² w'' − ρω² w = 0, clamped at 0, and at L
//!   EI w'' = ω²J w' (moment) and EI w''' + ρr²ω² w' + mω² w = 0 (shear). Its 2×2
//!   determinant is scanned and bisected; at r = 0 it is the cos βL cosh βL equation with
//!   the payload, held below against that classic closed form.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/torsion_modes.toml")
}

/// `NAME = number` lines of the scene's `[parameters]` table.
fn scene_parameters(text: &str) -> BTreeMap<String, f64> {
    let mut inside = false;
    let mut p = BTreeMap::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            inside = line == "[parameters]";
        } else if let (true, Some((name, value))) = (inside, line.split_once('=')) {
            let value = value.trim().parse().expect("a number");
            p.insert(name.trim().to_string(), value);
        }
    }
    p
}

/// The sorted natural frequencies (rad/s) `flexarm modes --json` prints for `scene`.
fn modes(scene: &Path) -> Vec<f64> {
    let out = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .arg("modes")
        .arg(scene)
        .arg("--json")
        .output()
        .expect("flexarm runs");
    assert!(
        out.status.success(),
        "flexarm modes failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let unknowns = json["unknowns"].as_array().expect("unknowns");
    assert_eq!(unknowns.len(), 12, "the 12 modal coordinates, θ and d held");
    let mut w: Vec<f64> = json["frequencies_rad_s"]
        .as_array()
        .expect("frequencies")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

/// b = βL of the twist: (2k−1)π/2 without a tip inertia, else the roots of b tan b = c.
fn twist_roots(c: Option<f64>, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|k| {
            let base = (k - 1) as f64 * PI;
            let Some(c) = c else {
                return base + PI / 2.0;
            };
            // b sin b − c cos b goes from −c (or 0 at b = 0) to (k−1)π + π/2 > 0.
            let f = |b: f64| b * b.sin() - c * b.cos();
            let (mut lo, mut hi) = (base, base + PI / 2.0);
            let sign_lo = f(base + 1e-12).signum();
            while hi - lo > 4.0 * f64::EPSILON * hi {
                let m = 0.5 * (lo + hi);
                if f(m).signum() == sign_lo {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

/// The free-end determinant at b = kL of the clamped Rayleigh beam (s = r/L) with a tip
/// mass μ = m/(ρL) and rotary inertia ι = J/(ρL³): rows w''(1) − ιb⁴w'(1) and
/// w''' + s²b⁴w' + μb⁴w at ξ = 1 of w = Y₁ = cosh pξ − cos qξ and Y₂ = sinh pξ − (p/q) sin qξ,
/// p², −q² the roots of λ⁴ + s²b⁴λ² − b⁴; divided by cosh² p (nothing overflows).
fn bending_determinant(s: f64, mu: f64, iota: f64, b: f64) -> f64 {
    let b4 = b.powi(4);
    let a = s * s * b4;
    let root = (a * a + 4.0 * b4).sqrt();
    let p = (2.0 * b4 / (root + a)).sqrt();
    let q = ((root + a) / 2.0).sqrt();
    let (sn, cs) = q.sin_cos();
    let (sh, ch) = (p.sinh(), p.cosh());
    // [value, slope, curvature, third derivative] at ξ = 1.
    let y1 = [
        ch - cs,
        p * sh + q * sn,
        p * p * ch + q * q * cs,
        p.powi(3) * sh - q.powi(3) * sn,
    ];
    let y2 = [
        sh - p / q * sn,
        p * ch - p * cs,
        p * p * sh + p * q * sn,
        p.powi(3) * ch + p * q * q * cs,
    ];
    let moment = |y: &[f64; 4]| y[2] - iota * b4 * y[1];
    let shear = |y: &[f64; 4]| y[3] + a * y[1] + mu * b4 * y[0];
    (moment(&y1) * shear(&y2) - moment(&y2) * shear(&y1)) / (ch * ch * (1.0 + b4))
}

/// Roots of `f` above 0.3 by a scan in steps of 1e-3 and bisection to adjacent floats.
fn scanned_roots(f: impl Fn(f64) -> f64, n: usize) -> Vec<f64> {
    let mut roots = Vec::new();
    let (mut lo, mut flo) = (0.3, f(0.3));
    while roots.len() < n {
        let hi = lo + 1e-3;
        let fhi = f(hi);
        if flo.signum() != fhi.signum() {
            let (mut a, mut c) = (lo, hi);
            loop {
                let m = 0.5 * (a + c);
                if m <= a || m >= c {
                    break;
                }
                if f(m).signum() == flo.signum() {
                    a = m;
                } else {
                    c = m;
                }
            }
            roots.push(0.5 * (a + c));
        }
        (lo, flo) = (hi, fhi);
        assert!(lo < 100.0, "fewer than {n} roots below b = 100");
    }
    roots
}

fn bending_roots(s: f64, mu: f64, iota: f64, n: usize) -> Vec<f64> {
    scanned_roots(|b| bending_determinant(s, mu, iota, b), n)
}

/// At r = 0 the determinant is the Euler–Bernoulli cantilever's with the payload:
/// 1 + cos b cosh b + μb(cos b sinh b − sin b cosh b) − ιb³(cosh b sin b + sinh b cos b)
/// + μιb⁴(1 − cos b cosh b) = 0, and the bare cantilever's 1.8751, 4.6941, 7.8548.
#[test]
fn the_bending_determinant_reduces_to_the_classic_equations() {
    for (got, want) in bending_roots(0.0, 0.0, 0.0, 3).iter().zip([
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
    ]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    for (mu, iota) in [(0.37, 7.4e-4), (1.0, 0.0), (0.5, 0.05)] {
        let classic = |b: f64| {
            let (s, c, sh, ch) = (b.sin(), b.cos(), b.sinh(), b.cosh());
            (1.0 + c * ch + mu * b * (c * sh - s * ch) - iota * b.powi(3) * (ch * s + sh * c)
                + mu * iota * b.powi(4) * (1.0 - c * ch))
                / (ch * (1.0 + b.powi(4)))
        };
        let want = scanned_roots(classic, 4);
        let got = bending_roots(0.0, mu, iota, 4);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12 * w, "μ {mu} ι {iota}: {g} vs {w}");
        }
    }
    // Tip mass ratio 1, no inertia: b₁ = 1.24792 (the published first root).
    assert!((bending_roots(0.0, 1.0, 0.0, 1)[0] - 1.24792).abs() < 1e-5);
}

/// The frequencies `flexarm modes` prints, against the truth for the scene's parameters
/// with I1C replaced by `i1c`; the largest relative errors of the twist and the bending.
fn compare(i1c: f64) -> (f64, f64) {
    let text = std::fs::read_to_string(scene_path()).expect("the scene");
    assert_eq!(text.matches("I1C = 1.0e-5").count(), 1);
    let edited = text.replace("I1C = 1.0e-5", &format!("I1C = {i1c:e}"));
    let tmp = tempfile::tempdir().expect("a temporary directory");
    let scene = tmp.path().join("torsion_modes.toml");
    std::fs::write(&scene, &edited).expect("writes");
    let p = scene_parameters(&edited);
    let v = |name: &str| {
        *p.get(name)
            .unwrap_or_else(|| panic!("the scene sets {name}"))
    };
    assert_eq!(v("Iy"), v("Iz"), "a symmetric section");
    assert_eq!(v("I2C"), v("I3C"), "a symmetric payload");
    let (rho, l, area) = (v("rho"), v("L"), v("A"));
    let polar = rho * (v("Iy") + v("Iz")) / area;
    let twist_rate = (v("G") * v("J") / polar).sqrt() / l;
    let c = (i1c > 0.0).then(|| polar * l / i1c);
    let twist: Vec<f64> = twist_roots(c, 4).iter().map(|b| b * twist_rate).collect();
    let s = (v("Iz") / area).sqrt() / l;
    let (mu, iota) = (v("mC") / (rho * l), v("I3C") / (rho * l.powi(3)));
    let bend_rate = (v("E") * v("Iz") / rho).sqrt() / (l * l);
    let bending: Vec<f64> = bending_roots(s, mu, iota, 4)
        .iter()
        .map(|b| b * b * bend_rate)
        .collect();
    // What the section's rotary inertia moves the bending frequencies by: the truth's
    // accuracy must be far finer than that for the comparison to tell it.
    let shift = bending_roots(0.0, mu, iota, 4)
        .iter()
        .zip(&bending)
        .map(|(b, w)| ((w - b * b * bend_rate) / w).abs())
        .fold(f64::INFINITY, f64::min);
    // v and w alike: each bending frequency twice.
    let mut want: Vec<(f64, bool)> = twist.iter().map(|w| (*w, true)).collect();
    want.extend(bending.iter().chain(&bending).map(|w| (*w, false)));
    want.sort_by(|a, b| a.0.total_cmp(&b.0));
    let got = modes(&scene);
    assert_eq!(got.len(), want.len());
    let (mut twist_err, mut bend_err) = (0.0_f64, 0.0_f64);
    for (g, (w, is_twist)) in got.iter().zip(&want) {
        let e = ((g - w) / w).abs();
        if *is_twist {
            twist_err = twist_err.max(e);
        } else {
            bend_err = bend_err.max(e);
        }
    }
    println!(
        "I1C = {i1c:e}: twist ω = {twist:?}, bending ω = {bending:?}; largest rel. errors \
         twist {twist_err:.1e}, bending {bend_err:.1e} (the section's rotary inertia moves \
         them by {shift:.1e} at least)"
    );
    assert!(
        bend_err < 0.01 * shift,
        "bending: {bend_err:e} against {shift:e}"
    );
    (twist_err, bend_err)
}

/// Free twist: the clamped–free shaft's (2k−1)π/(2L)·√(GJ/(ρI_p)) to 1e-9 at 4 modes.
/// Measured: twist 6.4e-16, bending 1.5e-8 (its basis is the Euler–Bernoulli beam's with
/// the payload, which misses the section's rotary inertia in the free-end shear).
#[test]
fn flexarm_modes_gives_the_free_shaft_frequencies() {
    let (twist, bending) = compare(0.0);
    assert!(twist <= 1e-9, "twist: {twist:e}");
    assert!(bending <= 1e-7, "bending: {bending:e}");
}

/// With the payload's I1C: the roots of βL tan βL = ρI_pL/I1C to 1e-6 at 4 modes, and
/// the bending of the symmetric section unchanged by the twist. Measured: twist 4.0e-16,
/// bending 1.5e-8.
#[test]
fn flexarm_modes_gives_the_tip_inertia_shaft_frequencies() {
    let (twist, bending) = compare(1.0e-5);
    assert!(twist <= 1e-6, "twist: {twist:e}");
    assert!(bending <= 1e-7, "bending: {bending:e}");
}
