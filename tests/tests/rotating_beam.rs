//! Centrifugal stiffening: the generated arm spinning at a constant hub rate Ω against an
//! independent computation (`workspace_tests::rotating_reference`: the strong-form
//! rotating-beam eigenproblem by Chebyshev collocation, sharing no code with the model).
//!
//! First the reference is checked on its own: the clamped-free root 1.8751040687…, the
//! exact tip-mass root, the published rotating-beam frequencies of Wright, Smith, Thresher
//! & Wang (1982), the identity ω_v² = ω_w² − Ω² of a uniform beam (the in-plane softening
//! shifts λ = ω² by exactly Ω², tip mass included), the static beam formula, and its
//! convergence in the number of collocation points.
//!
//! Then the model: theta spinning at Ω (prescribed), d fixed, gravity and damping off,
//! payload inertias 0 (the reference has a point mass). Holding theta to its rate removes
//! the Coriolis coupling of v with theta (the only one that survives about v = w = 0),
//! which is what the reference describes.

use model_runtime::linearize::{
    linearize, symmetric_frequencies, Linearization, LinearizeOptions, OperatingPoint,
};
use model_runtime::model::{Basis, Model, ModelDescription};
use model_runtime::modes::tip_mass_roots;
use nalgebra::DMatrix;
use workspace_tests::models::*;
use workspace_tests::rotating_reference::{
    eigenvalue_near, first_frequency, static_tip_deflection, Direction, RotatingBeam,
};

/// Collocation intervals: converged to ~1e-12 (see `reference_converges`).
const POINTS: usize = 24;

const SPEEDS: [f64; 4] = [0.0, 2.0, 5.0, 10.0];

fn unit_beam(omega: f64) -> RotatingBeam {
    RotatingBeam {
        ei: 1.0,
        rho: 1.0,
        length: 1.0,
        tip_mass: 0.0,
        omega,
    }
}

#[test]
fn reference_reproduces_the_clamped_free_and_tip_mass_roots() {
    let b = first_frequency(&unit_beam(0.0), Direction::Flapwise, POINTS)
        .unwrap()
        .sqrt();
    assert!((b - 1.875_104_068_711_961).abs() < 1e-13, "{b}");
    let second = eigenvalue_near(&unit_beam(0.0), Direction::Flapwise, POINTS, 400.0).unwrap();
    assert!((second.sqrt().sqrt() - 4.694_091_132_974_175).abs() < 1e-12);
    for mu in [0.37, 1.0, 10.0] {
        let beam = RotatingBeam {
            tip_mass: mu,
            ..unit_beam(0.0)
        };
        let b = first_frequency(&beam, Direction::Flapwise, POINTS)
            .unwrap()
            .sqrt();
        let exact = tip_mass_roots(mu, 1).unwrap()[0];
        assert!((b - exact).abs() < 1e-12 * exact, "mu {mu}: {b} vs {exact}");
    }
}

/// Wright, Smith, Thresher & Wang, "Vibration modes of centrifugally stiffened beams",
/// J. Appl. Mech. 49 (1982) 197–202 (also tabulated by Banerjee, J. Sound Vib. 233 (2000)
/// 857–875): first and second flapwise ω/√(EI/ρL⁴) of a uniform cantilever without hub
/// radius at Ω/√(EI/ρL⁴) = 0 … 8, to their 5 printed digits.
#[test]
fn reference_reproduces_published_rotating_beam_frequencies() {
    let first = [
        3.5160, 3.6816, 4.1373, 4.7973, 5.5850, 6.4495, 7.3604, 8.2996, 9.2568,
    ];
    let second = [
        22.0345, 22.1810, 22.6149, 23.3203, 24.2733, 25.4461, 26.8091, 28.3341, 29.9954,
    ];
    for (k, (&w1, &w2)) in first.iter().zip(&second).enumerate() {
        let beam = unit_beam(k as f64);
        let got1 = first_frequency(&beam, Direction::Flapwise, POINTS).unwrap();
        let got2 = eigenvalue_near(&beam, Direction::Flapwise, POINTS, w2 * w2)
            .unwrap()
            .sqrt();
        println!("Omega = {k}: {got1:.6} (published {w1}), {got2:.6} (published {w2})");
        assert!((got1 - w1).abs() <= 5e-5 * 1.0001, "{k}: {got1} vs {w1}");
        assert!((got2 - w2).abs() <= 5e-5 * 1.0001, "{k}: {got2} vs {w2}");
    }
}

#[test]
fn reference_converges_and_softening_shifts_by_omega_squared() {
    for (m, omega) in [(0.0, 3.0), (0.37, 5.0), (0.37, 12.0)] {
        let beam = RotatingBeam {
            tip_mass: m,
            ..unit_beam(omega)
        };
        let w: Vec<f64> = [16, 24, 32, 40]
            .iter()
            .map(|&n| first_frequency(&beam, Direction::Flapwise, n).unwrap())
            .collect();
        // N = 16 is not yet converged at the highest tension; from N = 24 on it is.
        let spread = w[1..].iter().fold(0.0f64, |s, x| s.max((x - w[1]).abs())) / w[1];
        println!(
            "m {m} Omega {omega}: N = 16, 24, 32, 40 -> {w:.14?} (spread from 24 on {spread:.1e})"
        );
        assert!(spread < 1e-11);
        let v = first_frequency(&beam, Direction::InPlane, POINTS).unwrap();
        let shifted = (w[1] * w[1] - omega * omega).sqrt();
        assert!((v - shifted).abs() < 1e-11 * v, "{v} vs {shifted}");
    }
}

#[test]
fn reference_static_deflection_is_the_beam_formula() {
    let (p, tip) = (-2.0, -0.7);
    let got = static_tip_deflection(&unit_beam(0.0), Direction::Flapwise, POINTS, p, tip).unwrap();
    let exact = p / 8.0 + tip / 3.0;
    assert!((got - exact).abs() < 1e-13, "{got} vs {exact}");
}

fn param(desc: &ModelDescription, p: &[f64], name: &str) -> f64 {
    p[desc.parameter_index(name).unwrap()]
}

fn effects_without(desc: &ModelDescription, off: u64) -> u64 {
    desc.all_effects() & !off
}

/// Default parameters, payload inertias 0; `slender` divides the bending stiffness by 100
/// (Iy = Iz = 8.33e-12), so that Ω = 10 rad/s is three times the non-rotating frequency.
fn parameters(slender: bool) -> Vec<f64> {
    let desc = Arm6::description();
    let mut p = desc.defaults();
    for n in ["I1C", "I2C", "I3C"] {
        p[desc.parameter_index(n).unwrap()] = 0.0;
    }
    if slender {
        for n in ["Iy", "Iz"] {
            p[desc.parameter_index(n).unwrap()] = 8.33e-12;
        }
    }
    p
}

fn build(modes: usize, p: &[f64], basis: Basis) -> Box<dyn Model> {
    match modes {
        6 => Box::new(Arm6::new(p, basis).unwrap()),
        8 => Box::new(Arm8::new(p, basis).unwrap()),
        _ => unreachable!(),
    }
}

/// The arm with theta spinning at `omega`, d fixed.
fn spinning(model: &dyn Model, omega: f64, gravity: bool) -> Linearization {
    let desc = model.description();
    let n = model.dim();
    let mut u = vec![0.0; n];
    u[desc.coordinate("theta").unwrap().offset] = omega;
    let damping = Arm6::EFFECT_BASE_DAMPING | Arm6::EFFECT_INTERNAL_DAMPING;
    let off = if gravity {
        damping
    } else {
        damping | Arm6::EFFECT_GRAVITY
    };
    let op = OperatingPoint {
        t: 0.0,
        q: vec![0.0; n],
        u,
        inputs: vec![0.0; 2],
        effects: effects_without(desc, off),
    };
    let opts = LinearizeOptions {
        prescribed: vec![
            desc.coordinate("theta").unwrap().offset,
            desc.coordinate("d").unwrap().offset,
        ],
        ..Default::default()
    };
    linearize(model, &op, &opts).unwrap()
}

/// First frequencies of the v and w blocks, after checking the blocks are uncoupled.
fn first_v_w(model: &dyn Model, lin: &Linearization) -> (f64, f64) {
    let desc = model.description();
    let idx = |name: &str| -> Vec<usize> {
        let c = desc.coordinate(name).unwrap();
        (0..c.count)
            .map(|k| lin.reduced_index(c.offset + k).unwrap())
            .collect()
    };
    let (v, w) = (idx("v"), idx("w"));
    let sub = |x: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| x[(r[i], c[j])])
    };
    for x in [&lin.stiffness, &lin.mass, &lin.damping] {
        assert!(
            sub(x, &v, &w).amax() <= 1e-12 * x.amax().max(1e-300),
            "v-w coupling"
        );
    }
    // With theta held, the linearized Coriolis terms vanish about v = w = 0.
    assert!(
        lin.damping.amax() <= 1e-9 * lin.stiffness.amax(),
        "C = {}",
        lin.damping.amax()
    );
    let fv = symmetric_frequencies(&sub(&lin.stiffness, &v, &v), &sub(&lin.mass, &v, &v)).unwrap();
    let fw = symmetric_frequencies(&sub(&lin.stiffness, &w, &w), &sub(&lin.mass, &w, &w)).unwrap();
    // The state-space eigenvalues of the whole free system agree.
    let all = lin.frequencies().unwrap();
    let (lo, hi) = if fv[0] < fw[0] {
        (fv[0], fw[0])
    } else {
        (fw[0], fv[0])
    };
    assert!((all[0] - lo).abs() <= 1e-9 * lo && (all[1] - hi).abs() <= 1e-9 * hi);
    (fv[0], fw[0])
}

fn reference_beam(p: &[f64], omega: f64) -> RotatingBeam {
    let desc = Arm6::description();
    let g = |n| param(&desc, p, n);
    assert_eq!(g("Iy"), g("Iz"), "one EI for both directions");
    RotatingBeam {
        ei: g("E") * g("Iy"),
        rho: g("rho"),
        length: g("L"),
        tip_mass: g("mC"),
        omega,
    }
}

/// Tolerance: Rayleigh–Ritz gives upper bounds, so ω₆ − ω_ref = (ω₆ − ω₈) + (ω₈ − ω_ref)
/// with both terms ≥ 0. With polynomials convergence is spectral (the 8-mode error is
/// orders below the 6-to-8 gap, see docs/modal-convergence.md), so the error must lie
/// below 2|ω₆ − ω₈| plus the finite-difference / rounding floor 1e-9; eigenfunctions
/// converge as n⁻³ (zero tip shear), error(6) ≈ gap / (1 − (6/8)³) ≈ 1.7 gap: 4 gaps.
#[test]
fn spinning_arm_matches_the_reference() {
    println!("| beam | basis | Ω (rad/s) | ω_w ref | ω_w err (6) | ω_w err (8) | ω_v ref | ω_v err (6) | ω_v err (8) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for slender in [false, true] {
        let p = parameters(slender);
        for basis in [Basis::Polynomials, Basis::Eigenfunctions] {
            let m6 = build(6, &p, basis);
            let m8 = build(8, &p, basis);
            let mut previous: Option<(f64, f64)> = None;
            let (mut v0, mut w0) = (0.0, 0.0);
            for omega in SPEEDS {
                let (v6, w6) = first_v_w(m6.as_ref(), &spinning(m6.as_ref(), omega, false));
                let (v8, w8) = first_v_w(m8.as_ref(), &spinning(m8.as_ref(), omega, false));
                let beam = reference_beam(&p, omega);
                let rw = first_frequency(&beam, Direction::Flapwise, POINTS).unwrap();
                let rv = first_frequency(&beam, Direction::InPlane, POINTS).unwrap();
                let e = |x: f64, r: f64| (x - r) / r;
                println!(
                    "| {} | {basis:?} | {omega} | {rw:.10} | {:.2e} | {:.2e} | {rv:.10} | {:.2e} | {:.2e} |",
                    if slender { "slender" } else { "default" },
                    e(w6, rw),
                    e(w8, rw),
                    e(v6, rv),
                    e(v8, rv)
                );
                let factor = if basis == Basis::Polynomials {
                    2.0
                } else {
                    4.0
                };
                for (got, got8, exact) in [(w6, w8, rw), (v6, v8, rv)] {
                    assert!(
                        got >= exact * (1.0 - 1e-10) && got8 >= exact * (1.0 - 1e-10),
                        "upper bound"
                    );
                    let tol = factor * (got - got8).abs() + 1e-9 * exact;
                    assert!((got - exact).abs() <= tol, "{got} vs {exact} (tol {tol:e})");
                }
                // The identity of the uniform beam holds in the model too.
                assert!((v6 * v6 - (w6 * w6 - omega * omega)).abs() <= 1e-9 * w6 * w6);
                if let Some((pv, pw)) = previous {
                    assert!(w6 > pw, "flapwise frequency rises with the spin");
                    assert!(v6 - v0 < w6 - w0 && v6 >= pv, "in-plane rises less");
                } else {
                    (v0, w0) = (v6, w6);
                }
                previous = Some((v6, w6));
            }
        }
    }
}

/// The hub left free (d still fixed), spinning or not: the linearized Coriolis terms
/// vanish about v = w = 0 (they are 2Ω × velocity along r1, which acts through the axial
/// motion: quadratic in the deflection once u is eliminated), so C = 0; theta couples to v
/// only through the mass matrix (ρ∫x v̈ + mC L v̈(L) in the hub equation). Freeing one
/// coordinate of a symmetric pencil interlaces the frequencies (Cauchy): with the rigid
/// zero counted, ω_k(free) ≤ ω_k(held) ≤ ω_{k+1}(free).
#[test]
fn free_hub_frequencies_interlace_the_held_ones() {
    let p = parameters(true);
    let model = build(6, &p, Basis::Polynomials);
    let desc = model.description();
    let n = model.dim();
    let (th, d) = (
        desc.coordinate("theta").unwrap().offset,
        desc.coordinate("d").unwrap().offset,
    );
    for omega in [0.0, 5.0] {
        let held = spinning(model.as_ref(), omega, false);
        let held_f = held.undamped_frequencies().unwrap();
        let mut u = vec![0.0; n];
        u[th] = omega;
        let op = OperatingPoint {
            t: 0.0,
            q: vec![0.0; n],
            u,
            inputs: vec![0.0; 2],
            effects: effects_without(
                desc,
                Arm6::EFFECT_GRAVITY | Arm6::EFFECT_BASE_DAMPING | Arm6::EFFECT_INTERNAL_DAMPING,
            ),
        };
        let opts = LinearizeOptions {
            prescribed: vec![d],
            solve_equilibrium: false,
            ..Default::default()
        };
        let free = linearize(model.as_ref(), &op, &opts).unwrap();
        assert_eq!(
            free.damping.amax(),
            0.0,
            "linearized Coriolis about v = w = 0"
        );
        let t = free.reduced_index(th).unwrap();
        let coupling = (0..free.dim())
            .filter(|&j| j != t)
            .map(|j| free.mass[(t, j)].abs())
            .fold(0.0, f64::max);
        assert!(coupling > 0.0, "theta couples to v through M");
        let f = free.undamped_frequencies().unwrap();
        let fa = free.frequencies().unwrap();
        println!("Omega {omega}: held {:.6?}", &held_f[..4]);
        println!(
            "Omega {omega}: free {:.6?} (state space {:.6?})",
            &f[..5],
            &fa[..5]
        );
        assert!(f[0].abs() < 1e-6 * f[1], "rigid-body zero");
        assert!(fa[0] < 1e-4 * f[1], "rigid-body zero in the state space");
        for k in 0..held_f.len() {
            let slack = 1e-9 * held_f[k];
            assert!(
                f[k] <= held_f[k] + slack && held_f[k] <= f[k + 1] + slack,
                "interlacing at {k}"
            );
            assert!((fa[k + 1] - f[k + 1]).abs() <= 1e-8 * f[k + 1]);
        }
    }
}

/// With gravity on, the spinning arm's equilibrium is deflected (Newton in `linearize`),
/// less so as the spin stiffens it; against the reference's static solution. The tension
/// T ≈ 23 N at Ω = 10 rad/s gives the slender beam a bending boundary layer of width
/// √(EI/T) ≈ 0.16 L that polynomials of degree ≤ 7 resolve only slowly, so the tolerance
/// is the 6-to-8-mode gap (twice, as for the frequencies) plus a rounding floor.
#[test]
fn spinning_arm_sags_less_under_gravity() {
    println!("| beam | Ω | w(L) model (6) | w(L) model (8) | reference | err (6) | err (8) |");
    println!("|---|---|---|---|---|---|---|");
    for slender in [false, true] {
        let p = parameters(slender);
        let desc = Arm6::description();
        let l = param(&desc, &p, "L");
        let g = param(&desc, &p, "g");
        let tip = |modes: usize, omega: f64| -> (f64, usize) {
            let model = build(modes, &p, Basis::Polynomials);
            let w = model.description().coordinate("w").unwrap().clone();
            let phi = Basis::Polynomials.build(w.count, l).unwrap();
            let lin = spinning(model.as_ref(), omega, true);
            let t = (0..w.count)
                .map(|j| phi.eval(j, 0, l).unwrap() * lin.q[w.offset + j])
                .sum();
            (t, lin.newton_iterations)
        };
        let mut previous = f64::INFINITY;
        for omega in SPEEDS {
            let ((t6, it), (t8, _)) = (tip(6, omega), tip(8, omega));
            let beam = reference_beam(&p, omega);
            let exact = static_tip_deflection(
                &beam,
                Direction::Flapwise,
                POINTS,
                -beam.rho * g,
                -beam.tip_mass * g,
            )
            .unwrap();
            let (e6, e8) = ((t6 - exact) / exact, (t8 - exact) / exact);
            println!(
                "| {} | {omega} | {t6:.10e} | {t8:.10e} | {exact:.10e} | {e6:.2e} | {e8:.2e} |",
                if slender { "slender" } else { "default" }
            );
            assert!(
                it <= 3,
                "Newton took {it} iterations on a problem linear in w"
            );
            let tol = 2.0 * (t6 - t8).abs() + 1e-9 * exact.abs();
            assert!((t6 - exact).abs() <= tol, "{t6} vs {exact}");
            assert!(t6 < 0.0 && t6.abs() < previous);
            previous = t6.abs();
        }
    }
}
