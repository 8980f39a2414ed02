//! Property test over random well-formed specs (issue 10): a generator builds specs from
//! the language's grammar — a flexible link on an optional moving base, with fields of
//! both differential orders (bending: fourth order, `clamped` or `pinned`; axial and twist:
//! second order, `fixed`), any names, random couplings between the fields' resultants,
//! optional rotary inertia, payload, gravity, damping, and random pruning — not by
//! mutating the arm. Each spec goes through every stage `cargo build` runs
//! (`model_gen::fuzzing::through_emission`): it may be refused with a located error by
//! `check` (derivation or discretization), but it never crashes or hangs, and a spec that
//! checks also emits, at 1 to 3 modes per field, Rust that `syn` parses.
//!
//! The case count is bounded so that the test runs in seconds; a failure prints the spec,
//! which proptest shrinks first. Each case runs under a liveness guard (a hang fails
//! with its spec; not a timing assertion).

use model_gen::fuzzing::{through_emission, Reached};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::fmt::Write as _;
use std::sync::mpsc;
use std::time::Duration;

const GUARD: Duration = Duration::from_secs(60);
const CASES: u32 = 40;

#[derive(Debug, Clone, Copy)]
enum Support {
    Clamped,
    Pinned,
}

/// A random coupling: `k * a^(da) * b^(db)` added to resultant `target` (fields by index
/// in [`Plan::fields`], resultants by index in `RESULTANTS`).
#[derive(Debug, Clone)]
struct Coupling {
    target: usize,
    a: usize,
    da: usize,
    b: Option<(usize, usize)>,
}

const RESULTANTS: [&str; 6] = ["Vx", "Vy", "Vz", "Mx", "My", "Mz"];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Bending along the base frame's axis 2 (rotation of the section about 3).
    Bend2,
    /// Bending along axis 3 (rotation about -2).
    Bend3,
    /// Axial stretch along 1 (second order in x).
    Axial,
    /// Twist about the section's axis 1 (second order in x).
    Twist,
}

#[derive(Debug, Clone)]
struct Field {
    kind: Kind,
    name: &'static str,
    /// Order of magnitude.
    order: i32,
    support: Support,
}

#[derive(Debug, Clone)]
struct Plan {
    hub: Option<&'static str>,
    lift: Option<&'static str>,
    fields: Vec<Field>,
    rotary_inertia: bool,
    payload: bool,
    gravity: Option<u8>,
    damping: bool,
    base_damping: bool,
    couplings: Vec<Coupling>,
    time_order: i32,
    prune_all: Option<u8>,
    prune_partials: Option<u8>,
    /// (index into the equations' names, drop).
    prune_equations: Vec<(usize, u8)>,
    neglect_axial_inertia: bool,
    neglect_axial_in_kinematics: bool,
    effects: bool,
    modes: usize,
}

impl Plan {
    fn field(&self, kind: Kind) -> Option<&Field> {
        self.fields.iter().find(|f| f.kind == kind)
    }

    /// The names `prune equation` may name: coordinates and fields with their equations.
    fn equation_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .hub
            .iter()
            .chain(&self.lift)
            .map(|s| s.to_string())
            .collect();
        for f in &self.fields {
            v.push(f.name.to_string());
            if self.payload {
                v.push(format!("{}@L", f.name));
            }
        }
        v
    }

    fn source(&self) -> String {
        let mut s = String::new();
        let base = if self.hub.is_some() { "r" } else { "R" };
        let f = |k| self.field(k).map(|f| f.name);
        let w = &mut s;
        let _ = writeln!(w, "model random_link\nepsilon = 0.1");
        for (name, value, order) in [
            ("E", "7.1e10", -10),
            ("rho", "0.27", 1),
            ("A", "1.0e-4", 4),
            ("Iy", "8.33e-10", 6),
            ("Iz", "6.0e-10", 6),
            ("G", "2.7e10", -10),
            ("J", "1.4e-9", 6),
            ("L", "1.0", 0),
            ("mB", "5.0", 0),
            ("IB", "0.05", 0),
            ("mC", "0.1", 0),
            ("I1C", "1.0e-5", 0),
            ("I2C", "2.0e-4", 0),
            ("I3C", "2.0e-4", 0),
            ("g", "9.81", -1),
            ("c", "0.05", 0),
            ("kc", "1.0e-3", 0),
            ("kappa", "1.0e-3", 2),
            ("alpha", "0.5", 0),
        ] {
            let _ = writeln!(w, "parameter {name} = {value} order {order} \"{name}\"");
        }
        if self.hub.is_some() {
            let _ = writeln!(w, "input T order -2 \"hub torque\"");
        }
        if self.lift.is_some() {
            let _ = writeln!(w, "input F order -2 \"base force\"");
        }
        for c in self.hub.iter().chain(&self.lift) {
            let _ = writeln!(w, "coordinate {c} order 0");
        }
        let _ = writeln!(w, "domain x in 0 .. L order 0");
        for fl in &self.fields {
            let support = match (fl.kind, fl.support) {
                (Kind::Axial | Kind::Twist, _) => "fixed",
                (_, Support::Clamped) => "clamped",
                (_, Support::Pinned) => "pinned",
            };
            let _ = writeln!(w, "field {}(x) order {} {support}", fl.name, fl.order);
        }
        let _ = writeln!(w, "section y, z order 2");
        let _ = writeln!(
            w,
            "derivative time {}\nderivative space 1\nframe R inertial",
            self.time_order
        );
        if let Some(h) = self.hub {
            let _ = writeln!(w, "frame r = R rotate {h} about 3");
        }
        let mut rotations = Vec::new();
        if let Some(n) = f(Kind::Bend2) {
            rotations.push(format!("rotate {n}' about 3"));
        }
        if let Some(n) = f(Kind::Bend3) {
            rotations.push(format!("rotate -{n}' about 2"));
        }
        if let Some(n) = f(Kind::Twist) {
            rotations.push(format!("rotate {n} about 1"));
        }
        let section = if rotations.is_empty() {
            base.to_string()
        } else {
            let _ = writeln!(w, "frame j = {base} {}", rotations.join(" then "));
            "j".to_string()
        };
        // The resultants, each the sum of its constitutive term and the couplings on it.
        let mut res: Vec<Vec<String>> = vec![Vec::new(); 6];
        if let Some(n) = f(Kind::Axial) {
            res[0].push(format!("E*A*{n}'"));
        }
        if let Some(n) = f(Kind::Bend2) {
            res[1].push(format!("-E*Iz*{n}'''"));
            res[5].push(format!("E*Iz*{n}''"));
        }
        if let Some(n) = f(Kind::Bend3) {
            res[2].push(format!("-E*Iy*{n}'''"));
            res[4].push(format!("-E*Iy*{n}''"));
        }
        if let Some(n) = f(Kind::Twist) {
            res[3].push(format!("G*J*{n}'"));
        }
        let deriv = |k: usize, d: usize| format!("{}{}", self.fields[k].name, "'".repeat(d));
        for c in &self.couplings {
            let mut term = format!("E*kc*Iy*{}", deriv(c.a, c.da));
            if let Some((b, db)) = c.b {
                let _ = write!(term, "*{}", deriv(b, db));
            }
            res[c.target].push(term);
        }
        for (name, terms) in RESULTANTS.iter().zip(&res) {
            if !terms.is_empty() {
                let _ = writeln!(w, "let {name} = {}", terms.join(" + ").replace("+ -", "- "));
            }
        }
        if self.damping {
            let _ = writeln!(w, "damping E -> E*(1 + kappa*D(alpha))");
        }
        let has_base = self.hub.is_some() || self.lift.is_some();
        if has_base {
            let pos = match self.lift {
                Some(d) => format!("{d}*{base}3"),
                None => format!("0*{base}3"),
            };
            let _ = writeln!(
                w,
                "body base rigid {{\n  frame {base}\n  mass mB\n  inertia (0, 0, IB) in {base}\n  position {pos}\n}}"
            );
        }
        // The position along the base frame's axes at `x` (`x`, or `L` with `at = "@L"`).
        let position = |x: &str, at: &str| -> String {
            let mut parts = Vec::new();
            for axis in 1..=3 {
                let kind = [Kind::Axial, Kind::Bend2, Kind::Bend3][axis - 1];
                let mut terms: Vec<String> = Vec::new();
                if axis == 1 {
                    terms.push(x.to_string());
                }
                if let Some(n) = f(kind) {
                    terms.push(format!("{n}{at}"));
                }
                if axis == 3 {
                    terms.extend(self.lift.map(String::from));
                }
                match terms.len() {
                    0 => {}
                    1 => parts.push(format!("{}*{base}{axis}", terms[0])),
                    _ => parts.push(format!("({})*{base}{axis}", terms.join(" + "))),
                }
            }
            parts.join(" + ")
        };
        let _ = writeln!(
            w,
            "body link beam over x {{\n  frame {section}\n  centroid {}",
            position("x", "")
        );
        let _ = writeln!(
            w,
            "  offset y*{section}2 + z*{section}3\n  moment 1 = rho\n  moment y = 0\n  moment z = 0\n  moment y*z = 0"
        );
        if self.rotary_inertia {
            let _ = writeln!(w, "  moment y^2 = rho*Iz/A\n  moment z^2 = rho*Iy/A");
        } else {
            let _ = writeln!(w, "  moment y^2 = 0\n  moment z^2 = 0");
        }
        let vector = |range: std::ops::Range<usize>| -> Option<String> {
            let parts: Vec<String> = range
                .filter(|&k| !res[k].is_empty())
                .map(|k| format!("{}*{section}{}", RESULTANTS[k], k % 3 + 1))
                .collect();
            (!parts.is_empty()).then(|| parts.join(" + "))
        };
        if let Some(v) = vector(0..3) {
            let _ = writeln!(w, "  force {v}");
        }
        if let Some(v) = vector(3..6) {
            let _ = writeln!(w, "  couple {v}");
        }
        if has_base {
            let _ = writeln!(w, "  inboard base");
        }
        if self.payload {
            let _ = writeln!(w, "  outboard payload");
        }
        let _ = writeln!(w, "}}");
        if self.payload {
            let frame = if section == "j" {
                "j@L".to_string()
            } else {
                section.clone()
            };
            let _ = writeln!(
                w,
                "body payload rigid {{\n  frame {frame}\n  mass mC\n  inertia (I1C, I2C, I3C) in {frame}\n  position {}\n}}",
                position("L", "@L")
            );
        }
        if let Some(axis) = self.gravity {
            let _ = writeln!(w, "gravity -g*R{axis}");
        }
        if let Some(h) = self.hub {
            let _ = writeln!(w, "load base torque T*r3");
            if self.base_damping {
                let _ = writeln!(w, "load base torque -c*dot({h})*r3");
            }
        }
        if let Some(d) = self.lift {
            let _ = writeln!(w, "load base force F*{base}3");
            if self.base_damping {
                let _ = writeln!(w, "load base force -c*dot({d})*{base}3");
            }
        }
        if let Some(a) = f(Kind::Axial) {
            if self.neglect_axial_in_kinematics {
                let _ = writeln!(w, "neglect {a} in kinematics \"axial stretch is small\"");
            }
            if self.neglect_axial_inertia {
                let _ = writeln!(w, "neglect ddot({a}) \"axial inertia\"");
            }
        }
        if let Some(k) = self.prune_partials {
            let _ = writeln!(w, "prune partials drop {k}");
        }
        if let Some(k) = self.prune_all {
            let _ = writeln!(w, "prune all drop {k}");
        }
        let names = self.equation_names();
        for (i, k) in &self.prune_equations {
            let _ = writeln!(w, "prune equation {} drop {k}", names[i % names.len()]);
        }
        if self.effects {
            let first = self.fields[0].name;
            let _ = writeln!(w, "effect stiff = has(E) \"elastic terms\"");
            let _ = writeln!(w, "effect first = any({first}) \"terms holding {first}\"");
            if self.gravity.is_some() {
                let _ = writeln!(w, "effect weight = has(g) \"gravity\"");
            }
        }
        s
    }
}

fn field_strategy(kind: Kind) -> impl Strategy<Value = Field> {
    let names: &'static [&'static str] = match kind {
        Kind::Bend2 => &["v", "eta", "flap", "y2"],
        Kind::Bend3 => &["w", "zeta", "lag", "q3"],
        Kind::Axial => &["u", "stretch", "ax"],
        Kind::Twist => &["phi", "tw", "beta"],
    };
    let orders = match kind {
        Kind::Axial => prop::sample::select(vec![3, 4]),
        _ => prop::sample::select(vec![1, 2]),
    };
    (
        prop::sample::select(names),
        orders,
        prop::bool::ANY.prop_map(|c| if c { Support::Clamped } else { Support::Pinned }),
    )
        .prop_map(move |(name, order, support)| Field {
            kind,
            name,
            order,
            support,
        })
}

fn plan() -> impl Strategy<Value = Plan> {
    let fields = (
        prop::option::weighted(0.8, field_strategy(Kind::Bend2)),
        prop::option::weighted(0.5, field_strategy(Kind::Bend3)),
        prop::option::weighted(0.4, field_strategy(Kind::Axial)),
        prop::option::weighted(0.4, field_strategy(Kind::Twist)),
    )
        .prop_map(|(a, b, c, d)| [a, b, c, d].into_iter().flatten().collect::<Vec<_>>())
        // A beam carries a force: a twist alone has none to write.
        .prop_filter("a bending or axial field", |f: &Vec<Field>| {
            f.iter().any(|f| f.kind != Kind::Twist)
        });
    let coupling = (
        0usize..6,
        0usize..4,
        0usize..3,
        prop::option::of((0usize..4, 0usize..3)),
    );
    (
        (
            prop::option::of(prop::sample::select(vec!["theta", "hub", "psi"])),
            prop::option::of(prop::sample::select(vec!["d", "lift", "h"])),
            fields,
            prop::bool::weighted(0.3),
            prop::bool::ANY,
            prop::option::of(1u8..=3),
            prop::bool::weighted(0.3),
            prop::bool::ANY,
        ),
        (
            prop::collection::vec(coupling, 0..3),
            prop::sample::select(vec![-1, -1, -1, 0]),
            prop::option::weighted(0.85, 2u8..=6),
            prop::option::of(1u8..=3),
            prop::collection::vec((0usize..16, 2u8..=7), 0..3),
            prop::bool::ANY,
            prop::bool::ANY,
            prop::bool::ANY,
            1usize..=3,
        ),
    )
        .prop_map(
            |(
                (hub, lift, fields, rotary_inertia, payload, gravity, damping, base_damping),
                (
                    couplings,
                    time_order,
                    prune_all,
                    prune_partials,
                    prune_equations,
                    neglect_axial_inertia,
                    neglect_axial_in_kinematics,
                    effects,
                    modes,
                ),
            )| {
                let n = fields.len();
                let couplings = couplings
                    .into_iter()
                    .map(|(target, a, da, b)| Coupling {
                        target,
                        a: a % n,
                        da,
                        b: b.map(|(b, db)| (b % n, db)),
                    })
                    .collect();
                Plan {
                    hub,
                    lift,
                    fields,
                    rotary_inertia,
                    payload,
                    gravity,
                    damping,
                    base_damping,
                    couplings,
                    time_order,
                    prune_all,
                    prune_partials,
                    prune_equations,
                    neglect_axial_inertia,
                    neglect_axial_in_kinematics,
                    effects,
                    modes,
                }
            },
        )
}

/// `through_emission` on its own thread with a big stack, under the liveness guard.
fn guarded(source: String, modes: usize) -> Result<Reached, String> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .stack_size(16 << 20)
        .spawn(move || {
            let r = std::panic::catch_unwind(|| through_emission(&source, modes));
            let _ = tx.send(r.map_err(|p| {
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            }));
        })
        .map_err(|e| e.to_string())?;
    match rx.recv_timeout(GUARD) {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(m)) => Err(format!("panicked: {m}")),
        Err(_) => Err(format!("did not finish within {GUARD:?}")),
    }
}

#[test]
fn random_well_formed_specs_never_crash_check_and_every_spec_that_checks_emits() {
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    });
    let tally = std::cell::RefCell::new(Vec::<Reached>::new());
    let result = runner.run(&plan(), |p| {
        let src = p.source();
        if std::env::var_os("SHOW_SPECS").is_some() {
            println!("----\n{src}");
        }
        match guarded(src.clone(), p.modes) {
            Ok(Reached::Emit(m)) => Err(TestCaseError::fail(format!(
                "a spec that checks does not emit: {m}\n{src}"
            ))),
            Ok(r) => {
                tally.borrow_mut().push(r);
                Ok(())
            }
            Err(e) => Err(TestCaseError::fail(format!("{e} on:\n{src}"))),
        }
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let tally = tally.into_inner();
    let emitted = tally.iter().filter(|r| **r == Reached::Emitted).count();
    let mut refusals: Vec<String> = tally
        .iter()
        .filter_map(|r| match r {
            Reached::Derive(m) => Some(format!("check (derive): {m}")),
            Reached::Discretize(m) => Some(format!("check (discretize): {m}")),
            _ => None,
        })
        .collect();
    refusals.sort();
    println!(
        "{} specs: {emitted} emitted, {} refused by check:\n  {}",
        tally.len(),
        refusals.len(),
        refusals.join("\n  ")
    );
    // Not vacuous: most generated specs go all the way.
    assert!(
        2 * emitted >= tally.len(),
        "only {emitted} of {} random specs emitted",
        tally.len()
    );
}

/// Issue 15: "a 50-line spec with no pruning rules" once overflowed the stack in
/// `modal`/`expand` after `check` had accepted it. Here the generator's fullest link (hub,
/// lift, two bending fields, payload, gravity) with no pruning rule at all, for both time
/// orderings: it goes through emission or is refused with a located error, in bounded
/// time, never a crash.
#[test]
fn a_link_spec_without_any_pruning_rule_goes_through_or_is_refused_located() {
    let field = |kind, name| Field {
        kind,
        name,
        order: 1,
        support: Support::Clamped,
    };
    for time_order in [-1, 0] {
        let plan = Plan {
            hub: Some("theta"),
            lift: Some("d"),
            fields: vec![field(Kind::Bend2, "v"), field(Kind::Bend3, "w")],
            rotary_inertia: false,
            payload: true,
            gravity: Some(3),
            damping: false,
            base_damping: true,
            couplings: Vec::new(),
            time_order,
            prune_all: None,
            prune_partials: None,
            prune_equations: Vec::new(),
            neglect_axial_inertia: false,
            neglect_axial_in_kinematics: false,
            effects: false,
            modes: 2,
        };
        let src = plan.source();
        assert!(!src.contains("prune") && src.lines().count() >= 50, "{src}");
        match guarded(src.clone(), 2) {
            Ok(Reached::Emit(m)) => panic!("checks but does not emit: {m}\n{src}"),
            Ok(r) => println!("derivative time {time_order}: {r:?}"),
            Err(e) => panic!("{e} on:\n{src}"),
        }
    }
}
