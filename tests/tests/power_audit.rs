//! The pruning-consistency audit (model-gen/src/reduction/audit.rs) against cases whose
//! power balance is known by hand:
//!
//! - a turntable with a radial slider, T = (I θ̇² + m (ṡ² + s² θ̇²))/2: exact as derived
//!   (Kane's power is -dT/dt, nothing left over); with the Coriolis torque 2 m s ṡ θ̇
//!   neglected in the θ equation, the residual power is exactly +2 m s ṡ θ̇² (the
//!   centrifugal force's work m s θ̇² ṡ with nothing to pay for the inertia's growth), and
//!   its partner is the neglected term, found through the rule's line;
//! - a clamped Euler–Bernoulli beam with a tip mass, its section turning by the finite
//!   slope angle: nothing (the bending energy ½∫EI v''² is found through integration by
//!   parts in x, the boundary equations closing it); with the tip mass's inertia
//!   neglected in the tip equation, still nothing (a consistent drop: its kinetic energy
//!   goes with it); with the tip moment EI v''(L) neglected in the slope's end equation,
//!   exactly EI v''(L) v̇'(L), the moment's work at the free end that the dropped natural
//!   boundary condition paid;
//! - the rigid double pendulum (finite angles, gravity): nothing;
//! - the paper's arm before E17 (fixture from git history): the θ̇ (Coriolis) part of Vx,
//!   acting through the slopes, is flagged; today's arm, the foreshortening arm: nothing
//!   above the order their specs accept.

use model_gen::algebra::expr::{Atom, Expr};
use model_gen::print::spec::expr_text;
use model_gen::reduction::audit::{self, PowerAudit};
use model_gen::Derivation;
use workspace_tests::*;

fn audit_source(name: &str, src: &str) -> (Derivation, PowerAudit) {
    let dv = match model_gen::derive(src) {
        Ok(d) => d,
        Err(d) => panic!("{}", model_gen::render_all(&d, name, src)),
    };
    let spec = model_gen::syntax::parser::parse(src).expect("the spec parses");
    let pa = audit::run(&spec, &dv);
    (dv, pa)
}

fn audit_spec(name: &str) -> (Derivation, PowerAudit) {
    audit_source(name, &spec_source(name))
}

fn listing(dv: &Derivation, pa: &PowerAudit) -> String {
    pa.residual
        .iter()
        .map(|t| format!("{} (order {})", expr_text(&dv.model, &t.term), t.order))
        .collect::<Vec<_>>()
        .join("\n  ")
}

const TURNTABLE: &str = r#"
model turntable
epsilon = 0.1
parameter M = 2.0 order 0 "table mass"
parameter I = 1.0 order 0 "table inertia about r3"
parameter m = 0.5 order 0 "slider mass"
coordinate theta order 0 "table angle"
coordinate s order 0 "slider position along r1"
frame R inertial
frame r = R rotate theta about 3
body table rigid {
  frame r
  mass M
  inertia (0, 0, I) in r
  position 0*r1
}
body slider rigid {
  frame r
  mass m
  inertia (0, 0, 0) in r
  position s*r1
}
"#;

const NEGLECT_CORIOLIS: &str =
    "neglect dot(s) in equation theta \"the Coriolis torque, dropped on purpose\"\n";

#[test]
fn the_exact_turntable_has_no_residual() {
    let (dv, pa) = audit_source("turntable", TURNTABLE);
    assert!(!pa.incomplete);
    assert!(
        pa.residual.is_empty(),
        "residual of an exact model:\n  {}",
        listing(&dv, &pa)
    );
}

#[test]
fn a_neglected_coriolis_torque_leaves_its_hand_derived_power() {
    let src = format!("{TURNTABLE}{NEGLECT_CORIOLIS}");
    let (dv, pa) = audit_source("turntable", &src);
    assert!(!pa.incomplete);
    // By hand: P = ṡ(m s θ̇² - m s̈) + θ̇(-(I + m s²) θ̈) = -dT/dt + 2 m s ṡ θ̇².
    let expected = hand(&dv, "2*m*s*dot(s)*dot(theta)^2");
    assert_eq!(pa.residual.len(), 1, "residual:\n  {}", listing(&dv, &pa));
    let t = &pa.residual[0];
    assert_eq!(
        t.term.without_markers(),
        expected,
        "residual {}",
        expr_text(&dv.model, &t.term)
    );
    assert_eq!(t.order, -3, "m s ṡ θ̇²: 0 + 0 - 1 - 2");
    // Its two halves: the centrifugal work in the s equation, the torque's in θ's.
    let from: Vec<Atom> = t.sources.iter().map(|(a, _)| a.clone()).collect();
    assert!(from.contains(&coord(&dv, "s")) && from.contains(&coord(&dv, "theta")));
    let p = t.partner.as_ref().expect("a partner");
    assert!(
        p.exact,
        "restoring the neglected torque cancels the residual"
    );
    assert_eq!(
        p.term.without_markers(),
        hand(&dv, "-2*m*s*dot(s)*dot(theta)")
    );
    let line = src
        .lines()
        .position(|l| l.starts_with("neglect dot(s)"))
        .expect("the rule's line")
        + 1;
    let span = p.span.expect("the rule's span");
    assert_eq!(
        model_gen::syntax::diagnostic::line_col(&src, span.start).0,
        line
    );
    // Unaccepted until the spec says so, and silent once it does.
    assert_eq!(pa.unaccepted().len(), 1);
    let accepted = format!("{src}residual order -3 \"kept on purpose\"\n");
    let (_, pa) = audit_source("turntable", &accepted);
    assert!(pa.unaccepted().is_empty());
    assert_eq!(pa.accepted.as_ref().map(|a| a.order), Some(-3));
    let stricter = format!("{src}residual order -2 \"not enough\"\n");
    let (_, pa) = audit_source("turntable", &stricter);
    assert_eq!(pa.unaccepted().len(), 1);
}

const BEAM: &str = r#"
model beam
epsilon = 0.1
parameter EI = 1.0 order 0 "bending stiffness"
parameter rho = 1.0 order 0 "linear density"
parameter L = 1.0 order 0 "length"
parameter mC = 0.5 order 0 "tip mass"
domain x in 0 .. L order 0
field v(x) order 1 clamped "deflection"
derivative time -1
derivative space 1
section y, z order 2
frame R inertial
frame j = R rotate v' about 3
let Vy = -EI*v'''
let Mz = EI*v''
body link beam over x {
  frame j
  centroid x*R1 + v*R2
  offset y*j2 + z*j3
  moment 1 = rho
  moment y = 0
  moment z = 0
  moment y^2 = 0
  moment z^2 = 0
  moment y*z = 0
  force Vy*R2
  couple Mz*R3
  outboard tip
}
body tip rigid {
  frame j@L
  mass mC
  inertia (0, 0, 0) in j@L
  position L*R1 + v@L*R2
}
"#;

#[test]
fn the_beam_with_a_tip_mass_has_no_residual() {
    let (dv, pa) = audit_source("beam", BEAM);
    assert!(!pa.incomplete);
    assert!(pa.residual.is_empty(), "{}", listing(&dv, &pa));
    let consistent = format!("{BEAM}neglect ddot(v) in equation v@L \"the tip mass's inertia\"\n");
    let (dv, pa) = audit_source("beam", &consistent);
    assert_eq!(dv.audit.dropped.len(), 1, "the tip inertia is dropped");
    assert!(pa.residual.is_empty(), "{}", listing(&dv, &pa));
}

#[test]
fn a_neglected_tip_moment_leaves_its_work_at_the_free_end() {
    let src = format!("{BEAM}neglect v'' in equation v'@L \"the tip moment\"\n");
    let (dv, pa) = audit_source("beam", &src);
    assert!(!pa.incomplete);
    assert_eq!(pa.residual.len(), 1, "{}", listing(&dv, &pa));
    let t = &pa.residual[0];
    assert_eq!(t.term.without_markers(), hand(&dv, "EI*v''@L*dot(v')@L"));
    assert_eq!(t.order, 4, "EI v''(L) v̇'(L): 0 + 3 + 1");
    let p = t.partner.as_ref().expect("a partner");
    assert!(p.exact);
    assert_eq!(p.term.without_markers(), hand(&dv, "-EI*v''@L"));
    assert_eq!(p.stage, "equation v'@L");
}

#[test]
fn the_double_pendulum_has_no_residual() {
    let (dv, pa) = audit_spec("rigid_double_pendulum.kane");
    assert!(!pa.incomplete);
    assert!(pa.residual.is_empty(), "{}", listing(&dv, &pa));
}

/// A residual term made of ρ, θ̇ and an outboard integral of a deflection rate: the
/// Coriolis part of Vx, 2ρθ̇ ∫_x^L v̇ dξ, doing work through the slopes.
fn coriolis_of_vx(dv: &Derivation, t: &Expr) -> bool {
    let theta_dot = coord(dv, "dot(theta)");
    let rho = hand(dv, "rho");
    let rho = rho.terms.keys().next().expect("rho").0[0].0.clone();
    t.terms.keys().any(|m| {
        m.any_atom(&mut |a| a == &theta_dot)
            && m.any_atom(&mut |a| a == &rho)
            && m.any_atom(&mut |a| {
                matches!(a, Atom::Outboard(i) if i.f.0.iter().any(|(b, _)| matches!(b, Atom::Field { dt: 1, .. })))
            })
    })
}

#[test]
fn the_arm_before_e17_is_flagged_for_the_coriolis_part_of_vx() {
    let src = include_str!("fixtures/flexible_arm_before_e17.kane");
    let (dv, pa) = audit_source("flexible_arm_before_e17.kane", src);
    assert!(!pa.incomplete);
    assert!(pa.accepted.is_none(), "the old spec accepts nothing");
    let flagged: Vec<_> = pa
        .unaccepted()
        .into_iter()
        .filter(|t| coriolis_of_vx(&dv, &t.term))
        .collect();
    assert!(
        !flagged.is_empty(),
        "the Coriolis part of Vx is not flagged; residual:\n  {}",
        listing(&dv, &pa)
    );
    // Its work lands in the deflection equations, and its likely partner is the u-dot
    // term `neglect dot(u) in modes` drops (the paper's rule after eq. 52).
    for t in &flagged {
        assert!(t
            .sources
            .iter()
            .all(|(a, _)| matches!(a, Atom::Field { .. })));
    }
    assert!(
        flagged.iter().any(|t| t
            .partner
            .as_ref()
            .is_some_and(|p| p.rule.contains("u-dot") && p.span.is_some())),
        "no partner names the u-dot rule"
    );
}

#[test]
fn todays_arm_leaves_nothing_above_its_accepted_order() {
    for name in ["flexible_arm.kane", "flexible_arm_foreshortening.kane"] {
        let (dv, pa) = audit_spec(name);
        assert!(!pa.incomplete, "{name}: budget");
        // The paper's arm drops the Coriolis part of Vx with u-dot (E17); the
        // foreshortening arm keeps both, and what it leaves of that shape is the work of
        // the foreshortening's neglected axial inertia, at the order it accepts.
        if name == "flexible_arm.kane" {
            assert!(
                pa.residual.iter().all(|t| !coriolis_of_vx(&dv, &t.term)),
                "{name}: the Coriolis part of Vx is back:\n  {}",
                listing(&dv, &pa)
            );
        }
        let over = pa.unaccepted();
        assert!(
            over.is_empty(),
            "{name}: unpaired terms above the accepted order {:?}:\n  {}",
            pa.accepted.as_ref().map(|a| a.order),
            over.iter()
                .map(|t| expr_text(&dv.model, &t.term))
                .collect::<Vec<_>>()
                .join("\n  ")
        );
    }
}

#[test]
fn the_audit_is_deterministic() {
    let (dv, a) = audit_spec("flexible_arm.kane");
    let (_, b) = audit_spec("flexible_arm.kane");
    assert_eq!(listing(&dv, &a), listing(&dv, &b));
}

#[test]
fn a_bad_residual_order_is_a_located_error() {
    for (line, col, msg) in [
        ("residual order 2.5 \"why\"", 16, "must be an integer"),
        ("residual 3 \"why\"", 10, "order"),
        ("residual order 3", 0, "reason"),
    ] {
        let src = format!("{TURNTABLE}{line}\n");
        let diags = match model_gen::syntax::parser::parse(&src) {
            Ok(_) => panic!("`{line}` parsed"),
            Err(d) => d,
        };
        let text = model_gen::render_all(&diags, "t.kane", &src);
        let row = src.lines().count();
        let at = if col > 0 {
            format!("t.kane:{row}:{col}")
        } else {
            format!("t.kane:{row}:")
        };
        assert!(
            text.contains(&at) && text.contains(msg),
            "`{line}`:\n{text}"
        );
    }
}
