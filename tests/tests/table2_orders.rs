//! The paper's Table 2 orders against the equations they must balance (issue 25 item 5).
//!
//! Table 2 gives each symbol an order of ε = 0.1 so that terms can be compared. A beam
//! vibrates only if, in its field equation, the inertia of the deflection and the bending
//! stiffness are of one order, and the payload's boundary equation likewise; the axial
//! equation, with its inertia neglected (section 3.3.1), balances the axial stiffness
//! against the centrifugal load that stretches the link; the spin's centrifugal term in the
//! beam's equation is held against the deflection's inertia, and the section's second
//! moments against their definition from the area and the section's size. The deflections
//! v and w, the basis of comparison, cancel from these balances (checked: they enter each
//! term of their own equation at most once). Here each of those terms is
//! taken from the engine's derived equations (not written by hand), its order computed
//! with the spec's (Table 2's) orders, and for each symbol the order that would balance
//! its equation is solved for and compared with the table's. What the engine assumes
//! instead, where the table does not balance, is in docs/paper-errata.md (E18).

use model_gen::algebra::expr::{Expr, Monomial};
use model_gen::print::spec::expr_text;
use model_gen::Derivation;
use workspace_tests::*;

/// The terms of `e` whose text has every one of `parts` (and none of `without`), with
/// their orders.
fn terms(dv: &Derivation, e: &Expr, parts: &[&str], without: &[&str]) -> Vec<(String, i32)> {
    e.terms
        .iter()
        .map(|(m, c)| {
            let one = Expr {
                terms: [(m.clone(), c.clone())].into_iter().collect(),
            };
            (expr_text(&dv.model, &one), m)
        })
        .filter(|(t, _)| {
            parts.iter().all(|p| t.contains(p)) && !without.iter().any(|w| t.contains(w))
        })
        .map(|(t, m): (String, &Monomial)| (t, dv.model.monomial_order(m)))
        .collect()
}

/// The order of the one kind of term `parts` picks (all such terms share it).
fn order(dv: &Derivation, e: &Expr, what: &str, parts: &[&str], without: &[&str]) -> i32 {
    let found = terms(dv, e, parts, without);
    assert!(
        !found.is_empty(),
        "{what}: no term with {parts:?} in {}",
        expr_text(&dv.model, e)
    );
    let o = found[0].1;
    assert!(found.iter().all(|(_, k)| *k == o), "{what}: {found:?}");
    println!("{what}: order {o}, e.g. {}", found[0].0);
    o
}

/// One symbol of Table 2: the equation it must balance and its two sides (terms picked by
/// their text in the derived equation).
struct Balance {
    symbol: &'static str,
    equation: &'static str,
    /// (what, parts, without) of the inertia-like and the stiffness-like side.
    inertia: Side,
    stiffness: Side,
    /// +1 where the symbol multiplies the stiffness side, -1 the inertia side.
    power: i32,
}

type Side = (
    &'static str,
    &'static [&'static str],
    &'static [&'static str],
);

#[test]
fn table_2_against_the_equations_it_must_balance() {
    let dv = derive_spec("flexible_arm.kane");
    // Table 2's order of a symbol as the spec states it; theta-dot is theta's (0) shifted by
    // one time derivative (-1), Table 2's row "theta-dot: eps^-1".
    let table = |name: &str| {
        let (name, rate) = match name.strip_prefix("dot(") {
            Some(rest) => (rest.trim_end_matches(')'), dv.model.time_shift),
            None => (name, 0),
        };
        let s = dv
            .model
            .sym(name)
            .unwrap_or_else(|| panic!("no symbol {name}"));
        dv.model.info(s).order + rate
    };
    let no_damping: &[&str] = &["kappa"];
    let rho_v: Side = ("rho*ddot(v)", &["rho", "ddot(v)"], &["theta", "ddot(d)"]);
    let bend_v: Side = ("E*Iz*v''''", &["E*Iz", "v''''"], no_damping);
    let checks = [
        Balance {
            symbol: "E",
            equation: "v",
            inertia: rho_v,
            stiffness: bend_v,
            power: 1,
        },
        Balance {
            symbol: "rho",
            equation: "v",
            inertia: rho_v,
            stiffness: bend_v,
            power: -1,
        },
        Balance {
            // The spin's centrifugal term against the deflection's inertia: the spin rate
            // is of the order of the beam's own time scale.
            symbol: "dot(theta)",
            equation: "v",
            inertia: rho_v,
            stiffness: (
                "rho*v*dot(theta)^2",
                &["rho", "dot(theta)^2", "v"],
                &["'", "x", "L", "mC", "kappa"],
            ),
            power: 2,
        },
        Balance {
            symbol: "Iz",
            equation: "v",
            inertia: rho_v,
            stiffness: bend_v,
            power: 1,
        },
        Balance {
            symbol: "Iy",
            equation: "w",
            inertia: ("rho*ddot(w)", &["rho", "ddot(w)"], &["theta", "ddot(d)"]),
            stiffness: ("E*Iy*w''''", &["E*Iy", "w''''"], no_damping),
            power: 1,
        },
        Balance {
            symbol: "mC",
            equation: "v@L",
            inertia: ("mC*ddot(v)@L", &["mC", "ddot(v)@L"], &["theta"]),
            stiffness: ("E*Iz*v'''@L", &["E*Iz", "v'''@L"], no_damping),
            power: -1,
        },
        Balance {
            symbol: "A",
            equation: "u",
            inertia: ("rho*x*dot(theta)^2", &["rho", "dot(theta)^2"], &["v", "w"]),
            stiffness: ("Vx' = E*A*u''", &["Vx'"], &["v", "w"]),
            power: 1,
        },
        Balance {
            symbol: "u",
            equation: "u",
            inertia: ("rho*x*dot(theta)^2", &["rho", "dot(theta)^2"], &["v", "w"]),
            stiffness: ("Vx' = E*A*u''", &["Vx'"], &["v", "w"]),
            power: 1,
        },
    ];
    let mut found = Vec::new();
    for b in &checks {
        let eq = dv
            .equation(&coord(&dv, b.equation))
            .unwrap_or_else(|| panic!("no equation {}", b.equation));
        // Each side is looked for among the inertia and the active forces alike (the
        // centrifugal load is an inertia force, the resultants are active ones).
        let mut both = eq.inertia_total.clone();
        for (m, c) in &eq.active_total.terms {
            both.terms.insert(m.clone(), c.clone());
        }
        let (iw, ip, ix) = b.inertia;
        let (sw, sp, sx) = b.stiffness;
        let oi = order(&dv, &both, &format!("{} eq., {iw}", b.equation), ip, ix);
        let os = order(&dv, &both, &format!("{} eq., {sw}", b.equation), sp, sx);
        let t = table(b.symbol);
        let balancing = t + (oi - os) / b.power;
        println!(
            "{}: Table 2 order {t}; the {} equation ({iw} ~ {sw}) balances at order {balancing}: {}",
            b.symbol,
            b.equation,
            if t == balancing {
                "balances"
            } else {
                "does not balance"
            }
        );
        found.push((b.symbol, b.equation, t, balancing));
    }
    // By hand, with Table 2's orders (E -10, rho 1, A 4, Iy = Iz 6, mC 0, v = w 1, u 4; a
    // space derivative +1, a time derivative -1, theta-dot -1, x 0): rho*ddot(v) is 0 and
    // E*Iz*v'''' is 1; rho*v*dot(theta)^2 is 0; mC*ddot(v)@L is -1 and E*Iz*v'''@L is 0;
    // rho*x*dot(theta)^2 is -1 and Vx' = E*A*u'' is 0. Bending and axial stiffness come out
    // one order below the forces they balance, so every symbol of those balances misses by
    // one (rho, on the inertia side, the other way); only the spin rate balances (E18).
    assert_eq!(
        found,
        [
            ("E", "v", -10, -11),
            ("rho", "v", 1, 2),
            ("dot(theta)", "v", -1, -1),
            ("Iz", "v", 6, 5),
            ("Iy", "w", 6, 5),
            ("mC", "v@L", 0, 1),
            ("A", "u", 4, 3),
            ("u", "u", 4, 3),
        ]
    );
}

/// Table 2's section: I_z = int y^2 dA and I_y = int z^2 dA tie the second moments to the
/// area and the section's size, so with A of order 4 and y, z of order 2 they are of order
/// 8, not the table's 6. The section's size balances the table's I at order 1 instead.
#[test]
fn table_2_second_moments_against_area_and_section_size() {
    let dv = derive_spec("flexible_arm.kane");
    let order = |name: &str| {
        let s = dv
            .model
            .sym(name)
            .unwrap_or_else(|| panic!("no symbol {name}"));
        dv.model.info(s).order
    };
    let mut found = Vec::new();
    for (i, coordinate) in [("Iz", "y"), ("Iy", "z")] {
        let (oi, oa, oc) = (order(i), order("A"), order(coordinate));
        // int coordinate^2 dA: the area's order plus twice the coordinate's.
        let by_definition = oa + 2 * oc;
        // The coordinate's order that would make the definition give the table's I
        // (an odd difference would leave a half order, which Table 2 does not use).
        assert_eq!((oi - oa) % 2, 0, "{i}");
        found.push((i, oi, by_definition, coordinate, oc, (oi - oa) / 2));
    }
    // By hand: A is 4, y = z are 2, so A*y^2 is 8; Table 2 prints 6 for I_y, I_z; y, z would
    // have to be of order 1 for that.
    assert_eq!(found, [("Iz", 6, 8, "y", 2, 1), ("Iy", 6, 8, "z", 2, 1)]);
}

/// The symbols no balance fixes: v and w are the basis of comparison (Table 2) and enter
/// each term of their own equation at most once, so their order cancels from the balance
/// of inertia, bending and spin; how large they are against the hub's loads (the terms
/// without them) depends on the torque, whose order the paper does not give.
#[test]
fn table_2_deflections_cancel_from_their_balances() {
    let dv = derive_spec("flexible_arm.kane");
    for (field, equation) in [("v", "v"), ("w", "w")] {
        let sym = dv.model.sym(field).expect("the field");
        let e = dv.equation(&coord(&dv, equation)).expect("the equation");
        for total in [&e.inertia_total, &e.active_total] {
            for m in total.terms.keys() {
                let degree: i32 =
                    m.0.iter()
                        .filter(|(a, _)| {
                            matches!(a, model_gen::algebra::expr::Atom::Field { sym: s, .. } if *s == sym)
                        })
                        .map(|(_, p)| *p)
                        .sum();
                // Terms without the field (the hub's x*ddot(theta), gravity, the base's
                // ddot(d)) are loads on the beam, not part of its free balance.
                assert!(
                    degree <= 1,
                    "{equation} equation: degree {degree} in {field}"
                );
            }
        }
    }
}
