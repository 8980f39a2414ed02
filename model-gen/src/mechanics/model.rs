//! The resolved model: symbols with orders, frames, bodies, loads and rules. Everything
//! later stages need, with the spans to point back at the spec.

use crate::algebra::expr::{Atom, Coef, Domain, Expr, Monomial, Point, Sym};
use crate::algebra::frames::{Comps, Frames};
use crate::syntax::ast::{Span, UnitText};
use std::collections::BTreeMap;

/// A field's support at x = 0: model-core's, shared with the runtime.
pub use model_core::kinds::Support;

#[derive(Clone, Debug)]
pub enum SymKind {
    Parameter {
        value: Coef,
    },
    Input,
    Coordinate,
    DomainVar,
    SectionVar,
    Field {
        support: Support,
        /// Where the spec states the support (None: not stated, i.e. free).
        support_span: Option<Span>,
    },
    /// A named derived field (e.g. an axial force); `def` in terms of the other symbols.
    DerivedField {
        def: Expr,
    },
    Effect,
}

#[derive(Clone, Debug)]
pub struct SymbolInfo {
    pub name: String,
    pub kind: SymKind,
    pub order: i32,
    pub span: Span,
    pub doc: Option<String>,
    /// The unit the spec states (`unit "N/m^2"`), read by the dimensional check only.
    pub unit: Option<UnitText>,
}

/// A spec has a handful of bodies; boxing the larger variant would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum BodyKind {
    Rigid {
        frame: usize,
        mass: Expr,
        /// Principal inertias about the mass centre, in `frame`.
        inertia: Comps,
        position: Comps,
        pos_frame: usize,
    },
    Beam {
        frame: usize,
        centroid: Comps,
        /// Frame of the centroid (must not depend on x).
        cframe: usize,
        offset: Comps,
        oframe: usize,
        /// Section integrals of the density: (power of first, power of second section
        /// coordinate) -> value.
        moments: BTreeMap<(i32, i32), Expr>,
        section: [Sym; 2],
        force: Comps,
        force_frame: usize,
        couple: Comps,
        couple_frame: usize,
        inboard: Option<usize>,
        outboard: Option<usize>,
        /// Index into `Model::domains`: the domain the beam lies over.
        domain: usize,
    },
}

#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub span: Span,
    pub kind: BodyKind,
}

#[derive(Clone, Debug)]
pub struct Load {
    pub body: usize,
    pub torque: bool,
    pub value: Comps,
    pub frame: usize,
    pub span: Span,
}

/// `E -> E*(1 + kappa*D(alpha))` applied to the internal resultants.
#[derive(Clone, Debug)]
pub struct DampingOp {
    pub modulus: Sym,
    pub kappa: Expr,
    pub alpha: Sym,
    pub span: Span,
}

pub fn raise_dt(a: &Atom, k: u8) -> Atom {
    match a {
        Atom::Coord { sym, dt } => Atom::Coord {
            sym: *sym,
            dt: dt + k,
        },
        Atom::Field { sym, dt, dx, at } => Atom::Field {
            sym: *sym,
            dt: dt + k,
            dx: *dx,
            at: *at,
        },
        Atom::Input { sym, dt } => Atom::Input {
            sym: *sym,
            dt: dt + k,
        },
        other => other.clone(),
    }
}

#[derive(Clone, Debug)]
pub struct PartialEntryIR {
    pub body: usize,
    pub angular: bool,
    pub value: Comps,
    pub frame: usize,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct PartialRowIR {
    pub coord: Atom,
    pub entries: Vec<PartialEntryIR>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TargetIR {
    Kinematics,
    Partials,
    All,
    /// The equation of a coordinate atom (field equation or boundary condition).
    Equation(Atom),
    Derived(Sym),
    /// The reduced (assumed-modes) model, before its coefficients are formed.
    Modes,
}

/// An atom pattern: a concrete atom, matched also inside integrals and fractional
/// derivatives.
#[derive(Clone, Debug)]
pub struct NeglectRule {
    pub pattern: Atom,
    pub target: TargetIR,
    pub reason: String,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct PruneRule {
    pub target: TargetIR,
    pub drop: i32,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct SolveRule {
    pub field: Sym,
    pub unknown: Sym,
    pub reason: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum PredicateIR {
    Has { atom: Atom, power: Option<i32> },
    AnyOf(Sym),
    RateOf(Sym),
    InEquation(Sym),
    And(Box<PredicateIR>, Box<PredicateIR>),
    Or(Box<PredicateIR>, Box<PredicateIR>),
    Not(Box<PredicateIR>),
}

#[derive(Clone, Debug)]
pub struct EffectRule {
    pub sym: Sym,
    pub predicate: PredicateIR,
    pub carries: Vec<Sym>,
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct OrderOverride {
    pub atom: Atom,
    pub order: i32,
    pub reason: String,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub epsilon: f64,
    pub symbols: Vec<SymbolInfo>,
    /// The continua, in declaration order: one per beam of a chain.
    pub domains: Vec<Domain>,
    pub time_shift: i32,
    pub space_shift: i32,
    pub frames: Frames,
    pub bodies: Vec<Body>,
    /// Acceleration of gravity and its frame.
    pub gravity: Option<(Comps, usize)>,
    pub loads: Vec<Load>,
    pub damping: Option<DampingOp>,
    pub partials: Vec<PartialRowIR>,
    pub neglects: Vec<NeglectRule>,
    pub prunes: Vec<PruneRule>,
    pub solves: Vec<SolveRule>,
    pub effects: Vec<EffectRule>,
    pub overrides: Vec<OrderOverride>,
    /// Names bound by `let`, for the report.
    pub lets: Vec<(String, Expr)>,
}

impl Model {
    pub fn sym(&self, name: &str) -> Option<Sym> {
        self.symbols
            .iter()
            .position(|s| s.name == name)
            .map(|i| Sym(i as u32))
    }

    pub fn info(&self, s: Sym) -> &SymbolInfo {
        &self.symbols[s.0 as usize]
    }

    pub fn name(&self, s: Sym) -> &str {
        &self.symbols[s.0 as usize].name
    }

    pub fn coordinates(&self) -> Vec<Sym> {
        self.symbols_of(|k| matches!(k, SymKind::Coordinate))
    }

    pub fn fields(&self) -> Vec<Sym> {
        self.symbols_of(|k| matches!(k, SymKind::Field { .. }))
    }

    pub(crate) fn symbols_of(&self, f: impl Fn(&SymKind) -> bool) -> Vec<Sym> {
        (0..self.symbols.len() as u32)
            .map(Sym)
            .filter(|s| f(&self.info(*s).kind))
            .collect()
    }

    /// Order of magnitude of an atom (Table 2 rules, then explicit overrides).
    pub(crate) fn atom_order(&self, a: &Atom) -> i32 {
        if let Some(o) = self.overrides.iter().find(|o| &o.atom == a) {
            return o.order;
        }
        match a {
            Atom::Const(s) | Atom::Var(s) => self.info(*s).order,
            Atom::Input { sym, dt } | Atom::Coord { sym, dt } => {
                self.info(*sym).order + self.time_shift * *dt as i32
            }
            Atom::Field { sym, dt, dx, .. } => {
                self.info(*sym).order + self.time_shift * *dt as i32 + self.space_shift * *dx as i32
            }
            // A small angle's sine is of the angle's order, its cosine of order 0; a finite
            // angle's sine and cosine are of order 0.
            Atom::Sin(e) => self.expr_order(e).max(0),
            Atom::Cos(_) => 0,
            Atom::Outboard(i) | Atom::Integral(i) => self.monomial_order(&i.f),
            Atom::Frac { arg, .. } => self.monomial_order(arg) + self.time_shift,
            Atom::Marker(_) => 0,
        }
    }

    pub fn monomial_order(&self, m: &Monomial) -> i32 {
        m.0.iter().map(|(a, p)| self.atom_order(a) * p).sum()
    }

    /// The order of the largest term.
    pub(crate) fn expr_order(&self, e: &Expr) -> i32 {
        e.terms
            .keys()
            .map(|m| self.monomial_order(m))
            .min()
            .unwrap_or(i32::MAX)
    }

    /// The domain a field (or derived field) lives on.
    pub fn domain_of(&self, field: Sym) -> Option<&Domain> {
        self.domains.iter().find(|d| d.holds(field))
    }

    /// The domain a beam body lies over (None for a rigid body).
    pub(crate) fn beam_domain(&self, body: usize) -> Option<&Domain> {
        match &self.bodies[body].kind {
            BodyKind::Beam { domain, .. } => self.domains.get(*domain),
            BodyKind::Rigid { .. } => None,
        }
    }

    /// The domain of body `body` for the algebra that takes one: its own for a beam, the
    /// placeholder [`Model::no_domain`] for a rigid body (nothing of a rigid body varies
    /// along a domain).
    pub fn body_domain(&self, body: usize) -> Domain {
        self.beam_domain(body)
            .cloned()
            .unwrap_or_else(Model::no_domain)
    }

    /// A domain to pass to algebra that needs one where no atom depends on it (rewriting
    /// atoms in place, for instance): a placeholder that no atom refers to.
    pub fn no_domain() -> Domain {
        Domain {
            var: Sym(u32::MAX),
            hi: Expr::zero(),
            fields: Vec::new(),
        }
    }

    /// Boundary conditions at the root: the atoms that vanish there.
    pub fn vanishes_at_root(&self, a: &Atom) -> bool {
        if let Atom::Field {
            sym,
            dx,
            at: Point::Lo,
            ..
        } = a
        {
            if let SymKind::Field { support, .. } = self.info(*sym).kind {
                return match support {
                    Support::Clamped => *dx <= 1,
                    Support::Pinned => *dx == 0 || *dx == 2,
                    Support::Fixed => *dx == 0,
                    Support::Free => false,
                };
            }
        }
        false
    }

    /// Apply the geometric boundary conditions at x = 0.
    pub(crate) fn apply_root_bcs(&self, e: &Expr) -> Expr {
        e.subst(&Self::no_domain(), &mut |a| {
            self.vanishes_at_root(a).then(Expr::zero)
        })
    }
}
