//! The paper's equations 1-14 (the kinematics), Table 4 (the partial velocities), 17-28,
//! 32-45, 46 and 47-52, derived by hand (in these strings, in the spec's own syntax, or
//! built here from the hand-written rotation matrix) and held against the engine's output
//! in canonical form; and the order tables of the `model-gen equations` report.
//!
//! Where the printed equation differs, the hand derivation wins and the case is explained
//! in docs/paper-errata.md (cited here as E1, E2, ...).
//!
//! Conventions of the hand derivation: finite yaw-then-pitch rotation of the section
//! (eq. 1 to first order); `u` neglected against `x` in the kinematics (Table 4 note);
//! axial inertia `ddot(u)` neglected (section 3.3.1); the rate `dot(u)` of the quasi-static
//! stretch neglected together with the Coriolis (theta-dot) terms of V_x, by the paper's
//! own rule after eq. 52 (E17: the spec's deliberate change, which removes the printed
//! `2 u-dot theta-dot` terms of eqs. 17, 19, 24, 48, 51 and the theta-dot terms of eq. 46);
//! each equation pruned by the spec's
//! rule, i.e. terms `drop` orders below its leading term are gone. E(1 + kappa D^alpha)
//! applies to every bending resultant.

use model_gen::algebra::expr::{Atom, Expr, Point};
use model_gen::mechanics::model::{BodyKind, SymKind, TargetIR};
use model_gen::reduction::equation::PrunedEquation;
use model_gen::reduction::prune::Pruner;
use model_gen::Derivation;
use std::sync::OnceLock;
use workspace_tests::*;

fn arm() -> &'static Derivation {
    static D: OnceLock<Derivation> = OnceLock::new();
    D.get_or_init(|| derive_spec("flexible_arm.kane"))
}

fn eq(name: &str) -> &'static PrunedEquation {
    let dv = arm();
    let c = coord(dv, name);
    dv.equation(&c)
        .unwrap_or_else(|| panic!("no equation for {name}"))
}

fn piece<'a>(
    pieces: &'a [model_gen::mechanics::kane::Piece],
    body: &str,
) -> &'a model_gen::algebra::expr::Expr {
    &pieces
        .iter()
        .find(|p| p.body == body)
        .unwrap_or_else(|| panic!("no contribution of {body}"))
        .expr
}

// ------------------------------------------------ generalized inertia forces (eqs 17-28)

#[test]
fn eq17_inertia_force_theta() {
    // (E4, E8) the v^2, v_L^2 and w'_L^2 terms of the hub inertia are kept: they are of the
    // same order as the Coriolis terms the paper keeps, and are their d/dt partners.
    // (E17) the paper's 2 x u-dot theta-dot terms are gone with the rule on dot(u).
    assert_same(
        arm(),
        "eq. 17 F*_theta",
        &eq("theta").inertia_total,
        "-IB*ddot(theta)
         - rho*int(x*ddot(v) + (x^2 + v^2)*ddot(theta) + 2*v*dot(v)*dot(theta))
         - mC*(L*ddot(v@L) + (L^2 + (v@L)^2)*ddot(theta) + 2*v@L*dot(v@L)*dot(theta))
         - I3C*(ddot(v'@L) + ddot(theta))
         - (I1C - I3C)*(2*w'@L*dot(w'@L)*dot(theta) + (w'@L)^2*ddot(theta))",
    );
}

#[test]
fn eq18_inertia_force_d() {
    assert_same(
        arm(),
        "eq. 18 F*_d",
        &eq("d").inertia_total,
        "-mB*ddot(d) - rho*int(ddot(d) + ddot(w)) - mC*(ddot(d) + ddot(w@L))",
    );
}

#[test]
fn eq19_to_23_section_inertia_forces() {
    let dv = arm();
    // (E1) the Coriolis term is 2 u-dot theta-dot, not 2 v-dot theta-dot: it is in the
    // acceleration; (E17) the spec then neglects u-dot, so the force lacks it.
    let link = dv
        .model
        .bodies
        .iter()
        .position(|b| b.name == "link")
        .expect("link");
    assert_same(
        dv,
        "eq. 12 a_2 of the centroid",
        &dv.kinematics.bodies[link].acc[1],
        "ddot(v) + x*ddot(theta) + 2*dot(u)*dot(theta) - v*dot(theta)^2",
    );
    assert_same(
        dv,
        "eq. 19 dF*_v",
        &eq("v").inertia_total,
        "-rho*(ddot(v) + x*ddot(theta) - v*dot(theta)^2)",
    );
    assert_same(dv, "eq. 20 dF*_v'", &eq("v'").inertia_total, "0");
    assert_same(
        dv,
        "eq. 21 dF*_w",
        &eq("w").inertia_total,
        "-rho*(ddot(d) + ddot(w))",
    );
    assert_same(dv, "eq. 22 dF*_w'", &eq("w'").inertia_total, "0");
    // (E15) rho*ddot(u) is neglected by the spec's axial-inertia rule.
    assert_same(
        dv,
        "eq. 23 dF*_u",
        &eq("u").inertia_total,
        "-rho*(-v*ddot(theta) - 2*dot(v)*dot(theta) - x*dot(theta)^2)",
    );
}

#[test]
fn eq24_to_28_payload_inertia_forces() {
    let dv = arm();
    // (E2) 2 u-dot_L theta-dot in the acceleration; (E17) neglected with u-dot.
    assert_same(
        dv,
        "eq. 24 F*_vL",
        &eq("v@L").inertia_total,
        "-mC*(ddot(v@L) + L*ddot(theta) - v@L*dot(theta)^2)",
    );
    // (E3) accelerations, not velocities; (E4) the w'_L^2 term of the finite rotation.
    assert_same(
        dv,
        "eq. 25 F*_v'L",
        &eq("v'@L").inertia_total,
        "-(ddot(v'@L) + ddot(theta))*I3C - (I1C - I3C)*(2*w'@L*dot(w'@L)*dot(theta) + (w'@L)^2*ddot(theta))",
    );
    assert_same(
        dv,
        "eq. 26 F*_wL",
        &eq("w@L").inertia_total,
        "-mC*(ddot(d) + ddot(w@L))",
    );
    // (E5) the sign of the gyroscopic stiffness: + (I1C - I3C).
    assert_same(
        dv,
        "eq. 27 F*_w'L",
        &eq("w'@L").inertia_total,
        "-ddot(w'@L)*I2C + w'@L*(2*dot(v'@L)*dot(theta) + dot(theta)^2)*(I1C - I3C)",
    );
    assert_same(
        dv,
        "eq. 28 F*_uL",
        &eq("u@L").inertia_total,
        "-mC*(-v@L*ddot(theta) - 2*dot(v@L)*dot(theta) - L*dot(theta)^2)",
    );
}

// --------------------------------------------------- generalized active forces (32-45)

#[test]
fn eq32_active_force_theta_by_body() {
    let dv = arm();
    let e = eq("theta");
    // Base: torque, damping, and the root bending moment of the link.
    assert_same(
        dv,
        "eq. 32 base",
        piece(&e.active, "base"),
        "T - mu_theta*dot(theta) + E*Iz*(v''@0 + kappa*D(alpha, v''@0))",
    );
    // Link: int(-v dF_u + x dF_v + dF_v') with dF_u = Vx', dF_v = (v'Vx)' + Vy',
    // dF_v' = Mz' + Vy = 0.
    assert_same(
        dv,
        "eq. 32 link",
        piece(&e.active, "link"),
        "int(-v*Vx' + x*(v'*Vx)' - E*Iz*x*(v'''' + kappa*D(alpha, v'''')))",
    );
    // Payload: -v_L F_uL + L F_vL + F_v'L with the tip resultants, to the order kept.
    assert_same(
        dv,
        "eq. 32 payload",
        piece(&e.active, "payload"),
        "v@L*Vx@L - L*v'@L*Vx@L + E*Iz*(L*(v'''@L + kappa*D(alpha, v'''@L)) - (v''@L + kappa*D(alpha, v''@L)))
         + E*Iz*(v@L*v'@L*v'''@L + 1/2*(w'@L)^2*v''@L) + E*Iy*v@L*w'@L*w'''@L",
    );
}

#[test]
fn eq33_active_force_d_by_body() {
    let dv = arm();
    let e = eq("d");
    assert_same(
        dv,
        "eq. 33 base",
        piece(&e.active, "base"),
        "F - mu_d*dot(d) - mB*g - E*Iy*(w'''@0 + kappa*D(alpha, w'''@0))",
    );
    assert_same(
        dv,
        "eq. 33 link",
        piece(&e.active, "link"),
        "int((w'*Vx)' - E*Iy*(w'''' + kappa*D(alpha, w'''')) - rho*g)",
    );
    assert_same(
        dv,
        "eq. 33 payload",
        piece(&e.active, "payload"),
        "E*Iy*(w'''@L + kappa*D(alpha, w'''@L)) - w'@L*Vx@L - mC*g",
    );
}

#[test]
fn eq34_to_38_section_active_forces() {
    let dv = arm();
    assert_same(
        dv,
        "eq. 34 dF_v",
        &eq("v").active_total,
        "-E*Iz*(v'''' + kappa*D(alpha, v'''')) + (v'*Vx)'",
    );
    assert_same(dv, "eq. 35 dF_v'", &eq("v'").active_total, "0");
    assert_same(
        dv,
        "eq. 36 dF_w",
        &eq("w").active_total,
        "-E*Iy*(w'''' + kappa*D(alpha, w'''')) + (w'*Vx)' - rho*g",
    );
    assert_same(dv, "eq. 37 dF_w'", &eq("w'").active_total, "0");
    // (E6) the neglected terms are (v' EIz v''')' and (w' EIy w''')', of order eps^3.
    assert_same(dv, "eq. 38 dF_u", &eq("u").active_total, "Vx'");
}

#[test]
fn eq39_to_43_payload_active_forces() {
    let dv = arm();
    assert_same(
        dv,
        "eq. 39 F_vL",
        &eq("v@L").active_total,
        "E*Iz*(v'''@L + kappa*D(alpha, v'''@L)) - v'@L*Vx@L",
    );
    assert_same(
        dv,
        "eq. 40 F_v'L",
        &eq("v'@L").active_total,
        "-E*Iz*(v''@L + kappa*D(alpha, v''@L))",
    );
    assert_same(
        dv,
        "eq. 41 F_wL",
        &eq("w@L").active_total,
        "E*Iy*(w'''@L + kappa*D(alpha, w'''@L)) - w'@L*Vx@L - mC*g",
    );
    assert_same(
        dv,
        "eq. 42 F_w'L",
        &eq("w'@L").active_total,
        "-E*Iy*(w''@L + kappa*D(alpha, w''@L))",
    );
    assert_same(dv, "eq. 43 F_uL", &eq("u@L").active_total, "-Vx@L");
}

#[test]
fn eq44_45_internal_forces_do_no_work_on_the_base_coordinates() {
    let dv = arm();
    assert_same(
        dv,
        "eq. 44 F_theta",
        &eq("theta").active_total,
        "T - mu_theta*dot(theta)",
    );
    assert_same(
        dv,
        "eq. 45 F_d",
        &eq("d").active_total,
        "F - mu_d*dot(d) - (mB + rho*L + mC)*g",
    );
}

// ------------------------------------------------------------ elimination of u (eq 46)

#[test]
fn eq46_axial_force() {
    let dv = arm();
    let el = &dv.eliminations[0];
    // Before the steady-spin assumption: the theta-ddot terms are there, of the same order
    // as the Coriolis ones (E10).
    assert_same(
        dv,
        "V_x'",
        &el.derivative,
        "-rho*(v*ddot(theta) + 2*dot(v)*dot(theta) + x*dot(theta)^2)",
    );
    assert_same(
        dv,
        "V_x(L)",
        &el.at_tip,
        "mC*(v@L*ddot(theta) + 2*dot(v@L)*dot(theta) + L*dot(theta)^2)",
    );
    // (E7) the paper's v^(-1) is an antiderivative: rho*(V(L) - V(x)) = rho*int_x^L.
    // (E17) its theta-dot terms 2*(rho*outboard(dot(v)) + mC*dot(v@L))*dot(theta) go with
    // u-dot, by the paper's rule after eq. 52; the centrifugal tension stays.
    assert_same(
        dv,
        "eq. 46 V_x",
        &el.unknown_expr,
        "(rho*L^2/2*(1 - x^2/L^2) + mC*L)*dot(theta)^2",
    );
    assert_same(dv, "u(x)", &el.field_expr, "(int(Vx) - outboard(Vx))/(E*A)");
    let d = dv
        .audit
        .dropped
        .iter()
        .filter(|d| d.stage == "derived Vx")
        .count();
    assert_eq!(
        d, 4,
        "the steady-spin rule removes the two theta-ddot terms of V_x, E17 the two theta-dot ones"
    );
}

// ------------------------------------------------------ the model's equations (47-52)

#[test]
fn eq47_49_base_body_balances() {
    let dv = arm();
    let t = eq("theta");
    let base_theta = piece(&t.inertia, "base").add(piece(&t.active, "base"));
    assert_same(
        dv,
        "eq. 47",
        &base_theta,
        "T - IB*ddot(theta) - mu_theta*dot(theta) + E*Iz*v''@0 + kappa*E*Iz*D(alpha, v''@0)",
    );
    let d = eq("d");
    let base_d = piece(&d.inertia, "base").add(piece(&d.active, "base"));
    assert_same(
        dv,
        "eq. 49",
        &base_d,
        "F - mB*ddot(d) - mu_d*dot(d) - mB*g - E*Iy*w'''@0 - kappa*E*Iy*D(alpha, w'''@0)",
    );
}

#[test]
fn eq48_theta_equation() {
    // (E8, E4) with the v^2, v_L^2, w'_L^2 inertia terms; (E17) without u-dot.
    assert_same(
        arm(),
        "eq. 48",
        &eq("theta").total,
        "T - IB*ddot(theta) - mu_theta*dot(theta)
         - int(rho*(x*ddot(v) + (x^2 + v^2)*ddot(theta) + 2*v*dot(v)*dot(theta)))
         - mC*(L*ddot(v@L) + (L^2 + (v@L)^2)*ddot(theta) + 2*v@L*dot(v@L)*dot(theta))
         - (ddot(v'@L) + ddot(theta))*I3C - (2*w'@L*dot(w'@L)*dot(theta) + (w'@L)^2*ddot(theta))*(I1C - I3C)",
    );
}

#[test]
fn eq50_d_equation() {
    assert_same(
        arm(),
        "eq. 50",
        &eq("d").total,
        "F - (mB + rho*L + mC)*g - mB*ddot(d) - mu_d*dot(d) - int(rho*(ddot(d) + ddot(w))) - mC*(ddot(d) + ddot(w@L))",
    );
}

#[test]
fn eq51_v_equation_and_boundary_conditions() {
    let dv = arm();
    assert_same(
        dv,
        "eq. 51",
        &eq("v").total,
        "-rho*(ddot(v) + x*ddot(theta) - v*dot(theta)^2) - E*Iz*v'''' - kappa*E*Iz*D(alpha, v'''') + (v'*Vx)'",
    );
    // (E12) v'''_L, not v''''_L: the shear force.
    assert_same(
        dv,
        "eq. 51 BC at L (force)",
        &eq("v@L").total,
        "-mC*(ddot(v@L) + L*ddot(theta) - v@L*dot(theta)^2) + E*Iz*v'''@L + kappa*E*Iz*D(alpha, v'''@L) - v'@L*Vx@L",
    );
    assert_same(
        dv,
        "eq. 51 BC at L (moment)",
        &eq("v'@L").total,
        "-(ddot(v'@L) + ddot(theta))*I3C - (2*w'@L*dot(w'@L)*dot(theta) + (w'@L)^2*ddot(theta))*(I1C - I3C)
         - E*Iz*v''@L - kappa*E*Iz*D(alpha, v''@L)",
    );
}

#[test]
fn eq52_w_equation_and_boundary_conditions() {
    let dv = arm();
    assert_same(
        dv,
        "eq. 52",
        &eq("w").total,
        "-rho*(ddot(d) + ddot(w)) - E*Iy*w'''' - kappa*E*Iy*D(alpha, w'''') + (w'*Vx)' - rho*g",
    );
    assert_same(
        dv,
        "eq. 52 BC at L (force)",
        &eq("w@L").total,
        "-mC*(ddot(d) + ddot(w@L)) + E*Iy*w'''@L + kappa*E*Iy*D(alpha, w'''@L) - w'@L*Vx@L - mC*g",
    );
    // (E5) + (I1C - I3C).
    assert_same(
        dv,
        "eq. 52 BC at L (moment)",
        &eq("w'@L").total,
        "-ddot(w'@L)*I2C + w'@L*(2*dot(v'@L)*dot(theta) + dot(theta)^2)*(I1C - I3C) - E*Iy*w''@L - kappa*E*Iy*D(alpha, w''@L)",
    );
}

#[test]
fn geometric_boundary_conditions_and_eliminated_equations() {
    let dv = arm();
    for f in ["v@0", "v'@0", "w@0", "w'@0", "u@0"] {
        let a = coord(dv, f);
        assert!(
            dv.model.vanishes_at_root(&a),
            "{f} must vanish at the clamp"
        );
    }
    assert!(
        eq("u").eliminated && eq("u@L").eliminated,
        "u is replaced by V_x (eq. 46)"
    );
    let live: Vec<String> = dv
        .equations
        .iter()
        .filter(|e| !e.eliminated)
        .map(|e| model_gen::print::spec::atom_text(&dv.model, &e.coord))
        .collect();
    assert_eq!(
        live,
        ["theta", "d", "v", "v'", "w", "w'", "v@L", "v'@L", "w@L", "w'@L"]
    );
}

#[test]
fn audit_lists_the_papers_neglected_terms() {
    let dv = arm();
    let text = |e: &model_gen::algebra::expr::Expr| model_gen::print::spec::expr_text(&dv.model, e);
    // Axial inertia rho*ddot(u) (order eps^3) against the leading terms of the u equation.
    let rho_udd = dv
        .audit
        .dropped
        .iter()
        .find(|d| d.stage == "equation u" && text(&d.term) == "-rho*ddot(u)")
        .expect("rho*ddot(u) is in the audit");
    assert_eq!(rho_udd.order, 3);
    // (v' EIz v''')' in dF_u: order eps^3, dropped by the u equation's rule.
    let shear = dv
        .audit
        .dropped
        .iter()
        .filter(|d| d.stage == "equation u" && d.rule.starts_with("order"))
        .any(|d| text(&d.term).contains("v'") && text(&d.term).contains("v'''") && d.order == 3);
    assert!(shear, "(v' EIz v''')' appears in the audit with order 3");
    // The u equation's leading term is of order eps^-1 (rho x theta-dot^2); V_x' is eps^0.
    assert_eq!(eq("u").leading, -1);
}

// ------------------------------------------------------------ kinematics (eqs. 3-14)

/// The body `name`'s derived kinematics, each vector checked to be written in frame r (the
/// paper writes every vector there).
fn kin(name: &str) -> &'static model_gen::mechanics::kinematics::BodyKin {
    let dv = arm();
    let b = dv
        .model
        .bodies
        .iter()
        .position(|b| b.name == name)
        .unwrap_or_else(|| panic!("no body {name}"));
    let k = &dv.kinematics.bodies[b];
    assert_eq!(dv.model.frames.list[k.lin_frame].name, "r", "{name}");
    k
}

fn assert_vec(what: &str, engine: &[model_gen::algebra::expr::Expr; 3], hand: [&str; 3]) {
    for (i, (e, h)) in engine.iter().zip(hand).enumerate() {
        assert_same(arm(), &format!("{what}, r{}", i + 1), e, h);
    }
}

#[test]
fn eqs3_10_11_base_kinematics() {
    let base = kin("base");
    assert_eq!(arm().model.frames.list[base.ang_frame].name, "r");
    assert_vec("eq. 3 omega^B", &base.omega, ["0", "0", "dot(theta)"]);
    assert_vec("eq. 3 v^B", &base.vel, ["0", "0", "dot(d)"]);
    assert_vec("eq. 10 alpha^B", &base.alpha, ["0", "0", "ddot(theta)"]);
    assert_vec("eq. 11 a^B", &base.acc, ["0", "0", "ddot(d)"]);
}

#[test]
fn eqs7_and_12_section_centroid_velocity_and_acceleration() {
    // Eq. 7 and 12 at y = z = 0 (the centroid; the spec's `offset` carries y, z), with
    // the spec's `x + u = x` (Table 4 note) and u's rates kept. (E1) the r2 Coriolis term
    // of eq. 12 is 2 u-dot theta-dot (x1-dot = u-dot), as the paper's own eq. 12 reads.
    let link = kin("link");
    assert_vec(
        "eq. 7 v^A",
        &link.vel,
        [
            "dot(u) - v*dot(theta)",
            "dot(v) + x*dot(theta)",
            "dot(d) + dot(w)",
        ],
    );
    assert_vec(
        "eq. 12 a^A",
        &link.acc,
        [
            "ddot(u) - v*ddot(theta) - 2*dot(v)*dot(theta) - x*dot(theta)^2",
            "ddot(v) + x*ddot(theta) + 2*dot(u)*dot(theta) - v*dot(theta)^2",
            "ddot(d) + ddot(w)",
        ],
    );
}

#[test]
fn eqs9_and_14_payload_velocity_and_acceleration() {
    // (E19) eq. 9 prints `(x + u_L) theta-dot` in r2; at the payload x = L, as eq. 14's
    // `(L + u_L)` has it (and the spec's `L + u_L = L`).
    let payload = kin("payload");
    assert_vec(
        "eq. 9 v^C",
        &payload.vel,
        [
            "dot(u@L) - v@L*dot(theta)",
            "dot(v@L) + L*dot(theta)",
            "dot(d) + dot(w@L)",
        ],
    );
    assert_vec(
        "eq. 14 a^C",
        &payload.acc,
        [
            "ddot(u@L) - v@L*ddot(theta) - 2*dot(v@L)*dot(theta) - L*dot(theta)^2",
            "ddot(v@L) + L*ddot(theta) + 2*dot(u@L)*dot(theta) - v@L*dot(theta)^2",
            "ddot(d) + ddot(w@L)",
        ],
    );
}

// ------------------------------------- kinematics to first order (eqs. 1, 2, 4-6, 8, 13)
//
// The paper's eq. 1 is the section's rotation to first order in the slopes, and every
// kinematic equation it derives from it is first order in the deflections. The spec states
// the finite rotation; here each engine quantity is held exactly against a hand derivation
// with that rotation, and its first order against the printed equation.

type Vec3 = [Expr; 3];
type Mat3 = [Vec3; 3];

/// First order in the deflections: the sines and cosines of the slopes expanded, then every
/// term of degree two or more in the fields dropped (y, z and the base coordinates are not
/// deflections).
fn first_order(e: &Expr) -> Expr {
    let m = &arm().model;
    Pruner::new(m).expand_small(e, 20).filter(|mono, _| {
        let degree: i32 = mono
            .0
            .iter()
            .filter(|(a, _)| {
                matches!(a, Atom::Field { sym, .. }
                    if matches!(m.info(*sym).kind, SymKind::Field { .. }))
            })
            .map(|(_, p)| *p)
            .sum();
        degree <= 1
    })
}

fn first3(v: &Vec3) -> Vec3 {
    [first_order(&v[0]), first_order(&v[1]), first_order(&v[2])]
}

fn hand3(t: [&str; 3]) -> Vec3 {
    t.map(|s| hand(arm(), s))
}

fn dot(a: &Vec3, b: &Vec3) -> Expr {
    a[0].mul(&b[0]).add(&a[1].mul(&b[1])).add(&a[2].mul(&b[2]))
}

fn mat_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

fn transpose(m: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[j][i].clone()))
}

fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let bt = transpose(b);
    std::array::from_fn(|i| std::array::from_fn(|j| dot(&a[i], &bt[j])))
}

/// The section frame by hand, r <- j: yaw by a = v' about r3, then pitch by -b = -w' about
/// the turned 2-axis (the spec's `rotate v' about 3 then rotate -w' about 2`). `at` is ""
/// for the section at x, "@L" for the payload.
fn rotation(at: &str) -> [[String; 3]; 3] {
    let (sa, ca) = (format!("sin(v'{at})"), format!("cos(v'{at})"));
    let (sb, cb) = (format!("sin(w'{at})"), format!("cos(w'{at})"));
    [
        [
            format!("{ca}*{cb}"),
            format!("-{sa}"),
            format!("-{ca}*{sb}"),
        ],
        [format!("{sa}*{cb}"), ca.clone(), format!("-{sa}*{sb}")],
        [sb, "0".into(), cb],
    ]
}

fn rotation_expr(at: &str) -> Mat3 {
    rotation(at).map(|row| row.map(|s| hand(arm(), &s)))
}

fn frame(name: &str) -> &'static model_gen::algebra::frames::Frame {
    let frames = &arm().model.frames;
    let f = frames
        .find(name)
        .unwrap_or_else(|| panic!("no frame {name}"));
    &frames.list[f]
}

#[test]
fn eq1_rotation_matrix_of_the_section() {
    let dv = arm();
    // Eq. 1 read column by column: j1 = r1 + v' r2 + w' r3, j2 = -v' r1 + r2,
    // j3 = -w' r1 + r3; it is the first order of the finite yaw-then-pitch rotation.
    let paper = [["1", "-v'", "-w'"], ["v'", "1", "0"], ["w'", "0", "1"]];
    for (name, at) in [("j", ""), ("j@L", "@L")] {
        let f = frame(name);
        assert_eq!(dv.model.frames.list[f.parent.expect("parent")].name, "r");
        let exact = rotation(at);
        for i in 0..3 {
            for k in 0..3 {
                let what = format!("eq. 1 R[{}][{}] of {name}", i + 1, k + 1);
                assert_same(dv, &what, &f.to_parent[i][k], &exact[i][k]);
                let first = paper[i][k].replace('\'', &format!("'{at}"));
                assert_same(dv, &what, &first_order(&f.to_parent[i][k]), &first);
            }
        }
    }
    // Euler-Bernoulli: the section stays normal to the centroid line, j1 along its tangent
    // d/dx[(x + u) r1 + v r2 + (w + d) r3] (to first order; u' is a stretch, no rotation).
    let tangent = &kin("link").beam.as_ref().expect("a beam").tangent;
    assert_vec(
        "tangent of the centroid line",
        tangent,
        ["1 + u'", "v'", "w'"],
    );
}

#[test]
fn eq2_position_of_a_mass_element() {
    let dv = arm();
    let body = |name: &str| {
        &dv.model
            .bodies
            .iter()
            .find(|b| b.name == name)
            .expect(name)
            .kind
    };
    let BodyKind::Beam {
        centroid, cframe, ..
    } = body("link")
    else {
        panic!("the link is a beam")
    };
    assert_eq!(dv.model.frames.list[*cframe].name, "r");
    // B r^A + R r^B: the centroid, the base's d along r3.
    assert_vec("eq. 2 centroid", centroid, ["x + u", "v", "w + d"]);
    // A r^dm = y j2 + z j3 in r: the second and third columns of the rotation.
    let offset = &kin("link").beam.as_ref().expect("a beam").offset;
    assert_vec(
        "eq. 2 A r^dm (finite rotation)",
        offset,
        [
            "-y*sin(v') - z*cos(v')*sin(w')",
            "y*cos(v') - z*sin(v')*sin(w')",
            "z*cos(w')",
        ],
    );
    let position: Vec3 = std::array::from_fn(|i| centroid[i].add(&offset[i]));
    assert_vec(
        "eq. 2 R r^dm (first order)",
        &first3(&position),
        ["x + u - y*v' - z*w'", "v + y", "w + z + d"],
    );
    // The payload is eq. 2 at x = L, y = z = 0 (Table 1: its mass centre at x = L).
    let BodyKind::Rigid {
        position,
        pos_frame,
        ..
    } = body("payload")
    else {
        panic!("the payload is rigid")
    };
    assert_eq!(dv.model.frames.list[*pos_frame].name, "r");
    assert_vec("payload position", position, ["L + u@L", "v@L", "w@L + d"]);
    let li = dv
        .model
        .bodies
        .iter()
        .position(|b| b.name == "link")
        .expect("link");
    let d = dv.model.body_domain(li);
    for i in 0..3 {
        assert_eq!(centroid[i].at(Point::Hi, &d), position[i], "r{}", i + 1);
    }
}

#[test]
fn eq4_angular_velocity_from_the_rotation_matrix() {
    let dv = arm();
    let f = frame("j");
    let rot = &f.to_parent;
    // Exactly: R^T dR/dt is skew, and its entries are B omega A in j components (the paper
    // calls them r components; dR/dt R^T would give those, E20).
    let w = mat_mul(&transpose(rot), &rot.clone().map(|row| row.map(|e| e.dt())));
    for (i, row) in w.iter().enumerate() {
        for (k, e) in row.iter().enumerate() {
            assert!(e.add(&w[k][i]).is_zero(), "R^T R' skew at {i},{k}");
        }
    }
    let omega_j = [w[2][1].clone(), w[0][2].clone(), w[1][0].clone()];
    assert_vec(
        "eq. 4 B omega A in j (finite rotation)",
        &omega_j,
        ["dot(v')*sin(w')", "-dot(w')", "dot(v')*cos(w')"],
    );
    // In r it is what the engine composes from the rotation chain without differentiating
    // a matrix (algebra/frames.rs).
    let in_r = ["dot(w')*sin(v')", "-dot(w')*cos(v')", "dot(v')"];
    assert_vec("eq. 4 B omega A in r", &mat_vec(rot, &omega_j), in_r);
    assert_vec("engine: omega of j relative to r", &f.omega_rel, in_r);
    // The paper's first-order matrix: R1^T dR1/dt = S' + S^T S'. The second part is not
    // skew; every one of its terms (a slope times a slope rate) is of order eps^3 by Table
    // 2, as the text after eq. 4 says.
    let paper =
        [["1", "-v'", "-w'"], ["v'", "1", "0"], ["w'", "0", "1"]].map(|r| r.map(|s| hand(dv, s)));
    let w1 = mat_mul(
        &transpose(&paper),
        &paper.clone().map(|row| row.map(|e| e.dt())),
    );
    let printed = [
        ["v'*dot(v') + w'*dot(w')", "-dot(v')", "-dot(w')"],
        ["dot(v')", "v'*dot(v')", "v'*dot(w')"],
        ["dot(w')", "w'*dot(v')", "w'*dot(w')"],
    ];
    for i in 0..3 {
        for k in 0..3 {
            assert_same(
                dv,
                &format!("R1^T R1' [{i}][{k}]"),
                &w1[i][k],
                printed[i][k],
            );
            for m in w1[i][k].terms.keys() {
                if m.0.len() > 1 {
                    assert_eq!(dv.model.monomial_order(m), 3, "[{i}][{k}]");
                }
            }
        }
    }
    // Without them, eq. 5's B omega A = -w'-dot r2 + v'-dot r3 ...
    assert_vec(
        "eq. 4 first order",
        &first3(&omega_j),
        ["0", "-dot(w')", "dot(v')"],
    );
    // ... and they cannot be kept: the skew part of S^T S' gives omega_1 = (b a' - a b')/2,
    // which is neither the finite rotation's j component (a' b) nor its r component
    // (b' a). At eps^3 the angular velocity depends on how eq. 1 is completed (E4, E20).
    let skew1 = w1[2][1]
        .sub(&w1[1][2])
        .scale(&model_gen::algebra::expr::ratio(1, 2));
    assert_same(dv, "skew part", &skew1, "(w'*dot(v') - v'*dot(w'))/2");
    assert_same(
        dv,
        "finite, in j, eps^3",
        &Pruner::new(&dv.model).expand_small(&omega_j[0], 5),
        "w'*dot(v')",
    );
    assert_same(
        dv,
        "finite, in r, eps^3",
        &Pruner::new(&dv.model).expand_small(&f.omega_rel[0], 5),
        "v'*dot(w')",
    );
}

#[test]
fn eq5_angular_velocity_of_the_section() {
    let dv = arm();
    let link = kin("link");
    assert_eq!(dv.model.frames.list[link.ang_frame].name, "r");
    assert_vec(
        "eq. 5 omega^A (finite rotation)",
        &link.omega,
        [
            "dot(w')*sin(v')",
            "-dot(w')*cos(v')",
            "dot(theta) + dot(v')",
        ],
    );
    assert_vec(
        "eq. 5 omega^A (first order)",
        &first3(&link.omega),
        ["0", "-dot(w')", "dot(v') + dot(theta)"],
    );
    // The r1 term eq. 5 drops, w'-dot v', is the eps^3 of the text, four orders below
    // theta-dot.
    let r1 = Pruner::new(&dv.model).expand_small(&link.omega[0], 4);
    assert_same(dv, "eq. 5 dropped", &r1, "v'*dot(w')");
    let (m, _) = r1.terms.iter().next().expect("one term");
    assert_eq!(dv.model.monomial_order(m), 3);
}

#[test]
fn eqs6_7_12_velocity_and_acceleration_of_a_mass_element() {
    // Eq. 6, d*/dt R_r^dm + theta-dot r3 x R_r^dm, with eq. 2's position for the finite
    // rotation; then u (not its rates) neglected, x + u = x (Table 4 note, E11).
    let s = kin("link").beam.as_ref().expect("a beam");
    assert_vec(
        "eq. 6 v^dm (finite rotation)",
        &s.dm_vel,
        [
            "dot(u) - y*cos(v')*dot(v') + z*sin(v')*sin(w')*dot(v') - z*cos(v')*cos(w')*dot(w')
             - dot(theta)*(v + y*cos(v') - z*sin(v')*sin(w'))",
            "dot(v) - y*sin(v')*dot(v') - z*cos(v')*sin(w')*dot(v') - z*sin(v')*cos(w')*dot(w')
             + dot(theta)*(x - y*sin(v') - z*cos(v')*sin(w'))",
            "dot(d) + dot(w) - z*sin(w')*dot(w')",
        ],
    );
    // Eq. 7 with y, z: x1 = x - y v' - z w', x1-dot = u-dot - y v'-dot - z w'-dot.
    assert_vec(
        "eq. 7 v^dm (first order)",
        &first3(&s.dm_vel),
        [
            "dot(u) - y*dot(v') - z*dot(w') - (v + y)*dot(theta)",
            "dot(v) + (x - y*v' - z*w')*dot(theta)",
            "dot(d) + dot(w)",
        ],
    );
    // Eq. 12 with y, z: the transport theorem once more on eq. 7.
    assert_vec(
        "eq. 12 a^dm (first order)",
        &first3(&s.dm_acc),
        [
            "ddot(u) - y*ddot(v') - z*ddot(w') - (v + y)*ddot(theta) - 2*dot(v)*dot(theta)
             - (x - y*v' - z*w')*dot(theta)^2",
            "ddot(v) + (x - y*v' - z*w')*ddot(theta) + 2*(dot(u) - y*dot(v') - z*dot(w'))*dot(theta)
             - (v + y)*dot(theta)^2",
            "ddot(d) + ddot(w)",
        ],
    );
}

#[test]
fn eqs8_13_payload_angular_velocity_and_acceleration() {
    let dv = arm();
    let p = kin("payload");
    // The engine writes the payload's rotation in its own frame j@L (the inertia is
    // diagonal there): omega = Omega (sin b j1 + cos b j3) - b-dot j2, Omega = theta-dot +
    // a-dot (E4).
    assert_eq!(dv.model.frames.list[p.ang_frame].name, "j@L");
    let om = "(dot(theta) + dot(v'@L))";
    let al = "(ddot(theta) + ddot(v'@L))";
    assert_vec(
        "omega^C in j@L",
        &p.omega,
        [
            &format!("{om}*sin(w'@L)"),
            "-dot(w'@L)",
            &format!("{om}*cos(w'@L)"),
        ],
    );
    assert_vec(
        "alpha^C in j@L",
        &p.alpha,
        [
            &format!("{al}*sin(w'@L) + {om}*cos(w'@L)*dot(w'@L)"),
            "-ddot(w'@L)",
            &format!("{al}*cos(w'@L) - {om}*sin(w'@L)*dot(w'@L)"),
        ],
    );
    // In r (the paper's frame), with eq. 1 at L by hand.
    let rot = rotation_expr("@L");
    let omega_r = mat_vec(&rot, &p.omega);
    assert_vec(
        "omega^C in r (finite rotation)",
        &omega_r,
        [
            "dot(w'@L)*sin(v'@L)",
            "-dot(w'@L)*cos(v'@L)",
            "dot(theta) + dot(v'@L)",
        ],
    );
    assert_vec(
        "eq. 8 omega^C (first order)",
        &first3(&omega_r),
        ["0", "-dot(w'@L)", "dot(theta) + dot(v'@L)"],
    );
    // alpha in r: d*/dt omega_r + theta-dot r3 x omega_r.
    let alpha_r = mat_vec(&rot, &p.alpha);
    assert_vec(
        "alpha^C in r (finite rotation)",
        &alpha_r,
        [
            &format!("ddot(w'@L)*sin(v'@L) + dot(w'@L)*{om}*cos(v'@L)"),
            &format!("-ddot(w'@L)*cos(v'@L) + dot(w'@L)*{om}*sin(v'@L)"),
            "ddot(theta) + ddot(v'@L)",
        ],
    );
    assert_vec(
        "eq. 13 alpha^C (first order)",
        &first3(&alpha_r),
        [
            "dot(w'@L)*dot(theta)",
            "-ddot(w'@L)",
            "ddot(theta) + ddot(v'@L)",
        ],
    );
}

// ------------------------------------------------ Table 4: partial velocities (section 3.1.4)

/// The engine's partial velocity of `body` for `coord`, pruned with the spec's `prune
/// partials`, and the frame it is written in.
fn derived_partial(coord: &str, body: &str, angular: bool) -> (&'static Vec3, &'static str) {
    let dv = arm();
    let c = coord_atom(coord);
    let p = dv
        .partials
        .iter()
        .find(|p| p.coord == c && dv.model.bodies[p.body].name == body && p.angular == angular)
        .unwrap_or_else(|| panic!("no derived partial of {body} for {coord}"));
    (&p.value, &dv.model.frames.list[p.frame].name)
}

fn coord_atom(text: &str) -> Atom {
    coord(arm(), text)
}

/// The exact partial velocity (no pruning) of `body` for `coord`, in the body's frame.
fn exact_partial(coord: &str, body: &str, angular: bool) -> Vec3 {
    let speed = model_gen::mechanics::model::raise_dt(&coord_atom(coord), 1);
    let k = kin(body);
    let v = if angular { &k.omega } else { &k.vel };
    v.clone().map(|e| e.partial(&speed))
}

#[test]
fn table4_partial_velocities() {
    let dv = arm();
    // The table as printed (in r; "—" is zero), row by row. Columns: base, section A,
    // payload; angular then linear. Each follows from eqs. 3, 5, 7, 8, 9 by d/d(speed) of the
    // coordinate: e.g. theta-dot enters v^A = [u-dot - v theta-dot] r1 + [v-dot + x theta-dot]
    // r2 + ..., so v_theta^A = -v r1 + x r2.
    let z = ["0", "0", "0"];
    let (r1, r2, r3, m_r2) = (
        ["1", "0", "0"],
        ["0", "1", "0"],
        ["0", "0", "1"],
        ["0", "-1", "0"],
    );
    let table: [(&str, [[&str; 3]; 6]); 12] = [
        (
            "theta",
            [r3, r3, r3, z, ["-v", "x", "0"], ["-v@L", "L", "0"]],
        ),
        ("d", [z, z, z, r3, r3, r3]),
        ("v", [z, z, z, z, r2, z]),
        ("v'", [z, r3, z, z, z, z]),
        ("w", [z, z, z, z, r3, z]),
        ("w'", [z, m_r2, z, z, z, z]),
        ("u", [z, z, z, z, r1, z]),
        ("v@L", [z, z, z, z, z, r2]),
        ("v'@L", [z, z, r3, z, z, z]),
        ("w@L", [z, z, z, z, z, r3]),
        ("w'@L", [z, z, m_r2, z, z, z]),
        ("u@L", [z, z, z, z, z, r1]),
    ];
    let bodies = ["base", "link", "payload"];
    for (coord, row) in &table {
        for (col, entry) in row.iter().enumerate() {
            let (body, angular) = (bodies[col % 3], col < 3);
            let (value, frame) = derived_partial(coord, body, angular);
            let what = format!(
                "Table 4, {coord}: {body}.{}",
                if angular { "omega" } else { "v" }
            );
            if *entry != z {
                assert_eq!(frame, "r", "{what}");
            }
            assert_vec(&what, value, *entry);
        }
    }
    // The derived table is the printed one at the spec's depth for partial velocities:
    // terms two orders below an entry's leading term are dropped. The exact partials
    // differ only in the w' and w'_L rows (E21): the section's -j2 = sin(v') r1 - cos(v') r2,
    // whose sin(v') (order 2) that depth drops; the payload's is -j2@L exactly.
    let pr = Pruner::new(&dv.model);
    assert_eq!(pr.threshold(&TargetIR::Partials), Some(2));
    assert_vec(
        "exact link.omega for w'",
        &exact_partial("w'", "link", true),
        ["sin(v')", "-cos(v')", "0"],
    );
    let rot = rotation_expr("");
    assert_vec(
        "exact link.omega for w', in j",
        &mat_vec(&transpose(&rot), &exact_partial("w'", "link", true)),
        ["0", "-1", "0"],
    );
    assert_vec(
        "exact payload.omega for w'@L, in j@L",
        &exact_partial("w'@L", "payload", true),
        ["0", "-1", "0"],
    );
    // Used literally, -r2 instead of -j2@L would bring into eq. 42 the r2 component of the
    // couple on the payload beyond -M_y. That couple is the beam's reaction at L, -(M_y j2 +
    // M_z j3) with fig. 5's M_y = -EI_y w'', M_z = EI_z v'': the sign eqs. 40 and 42 need
    // with their partials r3 and -r2. The extra terms are of order eps^3, above the w'_L
    // equation's cutoff, and eq. 42 (above, exact) does not have them. So the engine keeps
    // the exact partials in the equations and checks the table only to its depth.
    let rot_l = rotation_expr("@L");
    let minus_r2_in_j = mat_vec(&transpose(&rot_l), &hand3(["0", "-1", "0"]));
    let couple = hand3(["0", "E*Iy*w''@L", "-E*Iz*v''@L"]);
    let exact = exact_partial("w'@L", "payload", true);
    assert_same(
        dv,
        "eq. 42 from the exact partial",
        &dot(&exact, &couple),
        "-E*Iy*w''@L",
    );
    let extra = dot(&minus_r2_in_j, &couple).sub(&dot(&exact, &couple));
    let e = eq("w'@L");
    let cutoff = e.leading + e.drop.expect("the w'_L equation is pruned");
    let kept = pr
        .expand_small(&extra, cutoff)
        .filter(|m, _| dv.model.monomial_order(m) < cutoff);
    assert_same(
        dv,
        "what Table 4's -r2 would add to eq. 42",
        &kept,
        "1/2*E*Iy*(v'@L)^2*w''@L - E*Iz*v'@L*w'@L*v''@L",
    );
    assert!(kept.terms.keys().all(|m| dv.model.monomial_order(m) == 3));
    assert_eq!(cutoff, 4);
    // The table's note, u neglected w.r.t. x: the spec's `neglect u in kinematics` removes
    // u theta-dot from the r2 velocity of the section and of the payload (and their
    // accelerations), so v_theta = -v r1 + x r2 and -v_L r1 + L r2 as printed.
    for (piece, term) in [
        ("v^link[2]", "u*dot(theta)"),
        ("v^payload[2]", "u@L*dot(theta)"),
    ] {
        let term = hand(dv, term);
        let dropped: Vec<&Expr> = dv
            .audit
            .dropped
            .iter()
            .filter(|d| d.stage == "kinematics" && d.piece == piece)
            .map(|d| &d.term)
            .collect();
        assert!(
            dropped.contains(&&term),
            "{piece}: u theta-dot dropped by `neglect u in kinematics`, found {dropped:?}"
        );
    }
    // The relation after the table: v_theta^A = -v v_u^A + x v_v^A.
    let (vt, _) = derived_partial("theta", "link", false);
    let (vu, _) = derived_partial("u", "link", false);
    let (vv, _) = derived_partial("v", "link", false);
    let (v, x) = (hand(dv, "v"), hand(dv, "x"));
    for i in 0..3 {
        assert_eq!(vt[i], vu[i].mul(&v).neg().add(&vv[i].mul(&x)), "r{}", i + 1);
    }
}

// ---------------------------------------------------- the report's orders (issue 25 item 5)

/// Every force, elimination and equation of `model-gen equations` is followed by a table of
/// its terms with their orders, and the orders are Table 2's: checked by hand for eq. 19.
#[test]
fn the_report_gives_every_term_its_order() {
    let report = model_gen::reduction::report::markdown(arm());
    let start = report.find("## 3.").expect("section 3");
    let end = report.find("## 9.").expect("section 9");
    let body = &report[start..end];
    let parts: Vec<&str> = body.split("$$\n").collect();
    let mut shown = 0;
    for (display, after) in parts.iter().zip(&parts[1..]).skip(1).step_by(2) {
        // Zero needs no table.
        if display.trim_end().ends_with("= 0") {
            continue;
        }
        let table = after.trim_start();
        assert!(
            table.starts_with("| term | order | effects |")
                || table.starts_with("| component | term | order |"),
            "no order table under `{}`",
            display.trim()
        );
        shown += 1;
    }
    // Kinematics: omega, v, a of three bodies and a^dm of the link; forces: 12 inertia
    // forces less the 2 zeros (eqs. 20, 22), 3 + 3 body pieces of the theta and d forces,
    // 12 active totals less 2 zeros (eqs. 35, 37); V_x', V_x(L), V_x(x) and u(x); the 10
    // equations of the model less the two zero ones of v' and w'.
    assert_eq!(shown, 10 + 10 + 6 + 10 + 4 + 8);
    // The eps^3 term eq. 5 drops is in the link's omega, with its order.
    let link = &body[body.find("**link**").expect("the link's kinematics")..];
    let row = link
        .lines()
        .find(|l| l.starts_with("| $\\mathbf{r}_1$ |") && l.contains("v' \\dot{w}'"))
        .expect("the link's omega_1 term");
    assert!(row.ends_with("| $\\epsilon^{3}$ |"), "{row}");
    // u(x) from u' = V_x/(EA), integrated: E^-1 (10), A^-1 (-4), V_x (-1) and the integral
    // over x at its integrand's order give eps^5, one above u's eps^4: Table 2 raises the
    // order by one per space derivative but has no rule for an integral (E22).
    let u = body.split("\nu(x) = ").nth(1).expect("u(x) in section 7");
    let rows: Vec<&str> = u
        .lines()
        .skip_while(|l| !l.starts_with("| term"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!(
        rows.iter().all(|l| l.contains("| $\\epsilon^{5}$ |")),
        "{rows:?}"
    );
    // Eq. 19 with Table 2 (rho 1, x 0, v 1, a time derivative -1): rho x theta-ddot is
    // eps^-1, rho theta-dot^2 v and rho v-ddot eps^0.
    let v = body
        .split("dF^*_{v} = ")
        .nth(1)
        .expect("eq. 19 in section 5");
    let table: Vec<&str> = v
        .lines()
        .skip_while(|l| !l.starts_with("| term"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    let orders: Vec<&str> = table
        .iter()
        .map(|l| l.split('|').nth(2).unwrap_or_default().trim())
        .collect();
    assert_eq!(
        orders,
        ["$\\epsilon^{-1}$", "$\\epsilon^{0}$", "$\\epsilon^{0}$"],
        "{table:?}"
    );
}
