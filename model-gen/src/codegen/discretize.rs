//! Assumed modes: every field f(x, t) = Σ_j φ_j(x) q_j(t). The pruned PDE model becomes
//! ordinary differential equations, one per ODE coordinate and one per mode of each field,
//! whose coefficients are modal constants (integrals of products of mode shapes, nested
//! outboard integrals, tip values) computed numerically once per parameter set.
//!
//! A field's modal equation is the Galerkin projection of its field equation and boundary
//! conditions: ∫ φ_i E_f dx + φ_i(L) E_{f@L} + φ_i'(L) E_{f'@L}, which is Kane's equation for
//! the modal speed (its partial velocities are φ_i times those of f, φ_i' times those of f').
//! The elastic terms are then integrated by parts into weak form; the strong form's
//! boundary terms cancel the boundary conditions' exactly, and the result is checked.

use crate::algebra::expr::{Atom, Coef, Domain, Expr, Monomial, Point, Sym};
use crate::mechanics::kane::EqKind;
use crate::mechanics::model::Model;
use crate::reduction::derivation::Derivation;
use crate::reduction::prune::Audit;
use crate::reduction::substitute::substitute;
use crate::syntax::diagnostic::Diagnostic;
use std::collections::BTreeMap;

/// A factor of a modal integrand: a function of the running coordinate.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum Shape {
    /// The `dx`-th derivative of mode `slot` of `field`.
    Mode { slot: u8, field: Sym, dx: u8 },
    /// x^p.
    Power(u32),
    /// ∫_x^L (product) dξ.
    Outboard(Vec<Shape>),
}

/// A factor of a modal constant.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum TableFactor {
    /// ∫_0^L (product) dx.
    Integral(Vec<Shape>),
    /// φ_slot^(dx)(L).
    Tip { slot: u8, field: Sym, dx: u8 },
}

/// A time-dependent factor of a modal term.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum TimeFactor {
    /// The `dt`-th time derivative of modal coordinate `slot` of `field`.
    Mode {
        slot: u8,
        field: Sym,
        dt: u8,
    },
    /// D^alpha of modal coordinate `slot` of `field`.
    Frac {
        slot: u8,
        field: Sym,
    },
    /// D^alpha of the product of modal coordinates (slot, field), sorted by field then
    /// slot: a signal the model publishes (`Model::frac_products`) for the runtime to keep.
    FracProduct(Vec<(u8, Sym)>),
    Coord {
        sym: Sym,
        dt: u8,
    },
    Input {
        sym: Sym,
        dt: u8,
    },
    /// sin / cos of a combination of (finite) coordinates.
    Sin(Expr),
    Cos(Expr),
}

/// `coef * Π time * Π table`, summed over the slots (slot 0 is the equation's own mode for
/// modal equations).
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub struct ModalTerm {
    pub time: Vec<TimeFactor>,
    pub table: Vec<TableFactor>,
    pub effects: Vec<Sym>,
    pub slots: u8,
}

/// Which equation: an ODE coordinate, or the family of modal equations of a field.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum Row {
    Coord(Sym),
    Field(Sym),
}

#[derive(Clone, Debug)]
pub struct ModalEquation {
    pub row: Row,
    /// Term structure -> exact coefficient (parameters).
    pub terms: BTreeMap<ModalTerm, Expr>,
}

#[derive(Clone, Debug)]
pub struct ModalModel {
    pub equations: Vec<ModalEquation>,
    /// The fields that get modes.
    pub fields: Vec<Sym>,
    /// Per field, the family of its admissible functions (`kind`).
    pub kinds: Vec<crate::codegen::kind::FieldKind>,
    pub coordinates: Vec<Sym>,
    pub audit: Audit,
}

fn err(msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(crate::syntax::ast::Span::default(), msg.into())
}

/// The pieces of a term being converted.
#[derive(Default)]
struct Builder {
    coef: Monomial,
    time: Vec<TimeFactor>,
    table: Vec<TableFactor>,
    pointwise: Vec<Shape>,
    effects: Vec<Sym>,
    slots: u8,
}

/// Modal amplitudes one term may multiply (its summed slots, the test function's
/// included). Terms are kept canonical by trying every renaming of their slots, which
/// grows as the factorial: a fuzzed spec with nothing pruned made products of ten
/// amplitudes and ran for over 10 s. The shipped arms need at most five.
const MAX_SLOTS: u8 = 7;

impl Builder {
    fn slot(&mut self) -> Result<u8, Diagnostic> {
        let s = self.slots;
        if s >= MAX_SLOTS {
            return Err(err(format!(
                "a term multiplies more than {MAX_SLOTS} modal amplitudes, more than the discretization handles"
            ))
            .help("such high products are normally pruned: check the orders of the fields and `derivative time`/`derivative space`, or add a `prune` rule"));
        }
        self.slots += 1;
        Ok(s)
    }
}

fn shape_of(
    model: &Model,
    b: &mut Builder,
    m: &Monomial,
    d: &Domain,
    out: &mut Vec<Shape>,
) -> Result<(), Diagnostic> {
    for (a, p) in &m.0 {
        // An integrand over one link's domain holds only that link's running values: the
        // kinetics keep another link's fields at their ends (a constant along this one).
        let foreign = match a {
            Atom::Var(s) => *s != d.var,
            Atom::Field {
                sym,
                at: Point::Var,
                ..
            } => !d.holds(*sym),
            Atom::Frac { arg, .. } => arg.0.iter().any(
                |(x, _)| matches!(x, Atom::Field { sym, at: Point::Var, .. } if !d.holds(*sym)),
            ),
            _ => false,
        };
        if foreign {
            return Err(err(format!(
                "`{}` stands in an integral over `{}`, along which it is not defined",
                crate::print::spec::atom_text(model, a),
                model.name(d.var)
            ))
            .help("a field varies along its own domain only; evaluate it at its end (`@END`) to use it along another link"));
        }
        for _ in 0..(*p).max(0) {
            match a {
                Atom::Var(_) => out.push(Shape::Power(1)),
                Atom::Field {
                    sym,
                    dt,
                    dx,
                    at: Point::Var,
                } => {
                    let s = b.slot()?;
                    b.time.push(TimeFactor::Mode {
                        slot: s,
                        field: *sym,
                        dt: *dt,
                    });
                    out.push(Shape::Mode {
                        slot: s,
                        field: *sym,
                        dx: *dx,
                    });
                }
                Atom::Outboard(inner) => {
                    let mut v = Vec::new();
                    shape_of(model, b, &inner.f, d, &mut v)?;
                    out.push(Shape::Outboard(normalize_shapes(v)));
                }
                Atom::Frac { arg, .. } => frac_factors(model, b, arg, Some(out))?,
                other => {
                    return Err(err(format!(
                        "`{}` cannot stand inside an integral over the domain",
                        crate::print::spec::atom_text(model, other)
                    )))
                }
            }
        }
    }
    Ok(())
}

/// D^alpha of a product of field values (`arg`): each factor gets a slot, its shape goes
/// pointwise into `out` (at x) or into a tip table (at L). One factor is the modal
/// coordinate's own D^alpha (`Frac`); more are one signal per product of coordinates.
fn frac_factors(
    model: &Model,
    b: &mut Builder,
    arg: &Monomial,
    mut out: Option<&mut Vec<Shape>>,
) -> Result<(), Diagnostic> {
    let refuse = || {
        err(format!(
            "a fractional derivative of `{}` cannot be discretized",
            crate::print::spec::monomial_text(model, arg)
        ))
        .help("D^alpha applies to products of field values and their space derivatives (w''*phi, v''*w'), not to rates, coordinates, inputs or negative powers")
    };
    let mut factors = Vec::new();
    for (a, p) in &arg.0 {
        let Atom::Field { sym, dt: 0, dx, at } = a else {
            return Err(refuse());
        };
        if *p < 1 {
            return Err(refuse());
        }
        for _ in 0..*p {
            let s = b.slot()?;
            match (at, out.as_deref_mut()) {
                (Point::Var, Some(o)) => o.push(Shape::Mode {
                    slot: s,
                    field: *sym,
                    dx: *dx,
                }),
                (Point::Hi, _) => b.table.push(TableFactor::Tip {
                    slot: s,
                    field: *sym,
                    dx: *dx,
                }),
                _ => return Err(refuse()),
            }
            factors.push((s, *sym));
        }
    }
    match factors.as_slice() {
        [] => return Err(refuse()),
        [(slot, field)] => b.time.push(TimeFactor::Frac {
            slot: *slot,
            field: *field,
        }),
        _ => b
            .time
            .push(TimeFactor::FracProduct(sorted_product(factors))),
    }
    Ok(())
}

/// A product's factors in canonical order: by field, then slot.
fn sorted_product(mut v: Vec<(u8, Sym)>) -> Vec<(u8, Sym)> {
    v.sort_by_key(|&(s, f)| (f, s));
    v
}

/// Merge powers of x and sort: the canonical product.
fn normalize_shapes(v: Vec<Shape>) -> Vec<Shape> {
    let mut p = 0;
    let mut out: Vec<Shape> = Vec::new();
    for s in v {
        match s {
            Shape::Power(k) => p += k,
            o => out.push(o),
        }
    }
    if p > 0 {
        out.push(Shape::Power(p));
    }
    out.sort();
    out
}

/// The test function an equation is projected on: Kane's partial velocity of the modal
/// speed q_i is φ_i^(k) times that of the field's k-th derivative.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Test {
    /// ∫ φ_i^(k) E dx: the field equation (k = 0) or a slope equation (k = 1), whose
    /// virtual displacement is the field's derivative.
    Domain(u8),
    /// φ_i^(k)(L) E: a boundary equation at the tip.
    Tip(u8),
}

fn convert(model: &Model, m: &Monomial, test: Option<(Sym, Test)>) -> Result<Builder, Diagnostic> {
    let mut b = Builder::default();
    if let Some((f, k)) = test {
        let s = b.slot()?;
        match k {
            Test::Domain(k) => b.pointwise.push(Shape::Mode {
                slot: s,
                field: f,
                dx: k,
            }),
            Test::Tip(k) => b.table.push(TableFactor::Tip {
                slot: s,
                field: f,
                dx: k,
            }),
        }
    }
    let pointwise_ok = matches!(test, Some((_, Test::Domain(_))));
    // The domain a field equation's density lives on: its own field's.
    let test_domain = match test {
        Some((f, Test::Domain(_))) => model.domain_of(f),
        _ => None,
    };
    for (a, p) in &m.0 {
        match a {
            Atom::Const(_) => b.coef = b.coef.mul(&Monomial(vec![(a.clone(), *p)])),
            Atom::Marker(s) => b.effects.push(*s),
            Atom::Coord { sym, dt } => {
                for _ in 0..*p {
                    b.time.push(TimeFactor::Coord { sym: *sym, dt: *dt });
                }
            }
            Atom::Input { sym, dt } => {
                for _ in 0..*p {
                    b.time.push(TimeFactor::Input { sym: *sym, dt: *dt });
                }
            }
            Atom::Sin(e) | Atom::Cos(e) => {
                if e.any_atom(&mut |x| !matches!(x, Atom::Coord { dt: 0, .. })) {
                    return Err(err(format!("`{}`: only sines and cosines of coordinates can be discretized", crate::print::spec::atom_text(model, a))));
                }
                for _ in 0..*p {
                    b.time.push(if matches!(a, Atom::Sin(_)) { TimeFactor::Sin((**e).clone()) } else { TimeFactor::Cos((**e).clone()) });
                }
            }
            Atom::Field { sym, dt, dx, at: Point::Hi } => {
                for _ in 0..*p {
                    let s = b.slot()?;
                    b.time.push(TimeFactor::Mode { slot: s, field: *sym, dt: *dt });
                    b.table.push(TableFactor::Tip { slot: s, field: *sym, dx: *dx });
                }
            }
            Atom::Frac { arg, .. } if !arg.0.iter().any(|(x, _)| matches!(x, Atom::Field { at: Point::Var, .. })) => {
                for _ in 0..*p {
                    frac_factors(model, &mut b, arg, None)?;
                }
            }
            Atom::Integral(inner) => {
                for _ in 0..*p {
                    let mut v = Vec::new();
                    shape_of(model, &mut b, &inner.f, &inner.domain, &mut v)?;
                    b.table.push(TableFactor::Integral(normalize_shapes(v)));
                }
            }
            Atom::Field { at: Point::Lo, .. } => {
                return Err(err(format!("`{}`: values at the root cannot be discretized (use the integrated form of the equation)", crate::print::spec::atom_text(model, a))))
            }
            Atom::Var(_) | Atom::Field { .. } | Atom::Outboard(_) | Atom::Frac { .. } => {
                if !pointwise_ok {
                    return Err(err(format!("`{}` depends on x outside an integral", crate::print::spec::atom_text(model, a))));
                }
                let mut v = Vec::new();
                let d = test_domain.cloned().unwrap_or_else(Model::no_domain);
                shape_of(model, &mut b, &Monomial(vec![(a.clone(), *p)]), &d, &mut v)?;
                b.pointwise.extend(v);
            }
        }
    }
    if pointwise_ok {
        let pw = normalize_shapes(std::mem::take(&mut b.pointwise));
        b.table.push(TableFactor::Integral(pw));
    }
    Ok(b)
}

// ------------------------------------------------------------------ canonical slots

fn relabel_shape(s: &Shape, map: &[u8]) -> Shape {
    match s {
        Shape::Mode { slot, field, dx } => Shape::Mode {
            slot: map[*slot as usize],
            field: *field,
            dx: *dx,
        },
        Shape::Power(p) => Shape::Power(*p),
        Shape::Outboard(v) => Shape::Outboard(normalize_shapes(
            v.iter().map(|x| relabel_shape(x, map)).collect(),
        )),
    }
}

fn relabel(t: &ModalTerm, map: &[u8]) -> ModalTerm {
    let mut time: Vec<TimeFactor> = t
        .time
        .iter()
        .map(|f| match f {
            TimeFactor::Mode { slot, field, dt } => TimeFactor::Mode {
                slot: map[*slot as usize],
                field: *field,
                dt: *dt,
            },
            TimeFactor::Frac { slot, field } => TimeFactor::Frac {
                slot: map[*slot as usize],
                field: *field,
            },
            TimeFactor::FracProduct(v) => TimeFactor::FracProduct(sorted_product(
                v.iter().map(|(s, f)| (map[*s as usize], *f)).collect(),
            )),
            o => o.clone(),
        })
        .collect();
    time.sort();
    let mut table: Vec<TableFactor> = t
        .table
        .iter()
        .map(|f| match f {
            TableFactor::Integral(v) => TableFactor::Integral(normalize_shapes(
                v.iter().map(|x| relabel_shape(x, map)).collect(),
            )),
            TableFactor::Tip { slot, field, dx } => TableFactor::Tip {
                slot: map[*slot as usize],
                field: *field,
                dx: *dx,
            },
        })
        .collect();
    table.sort();
    ModalTerm {
        time,
        table,
        effects: t.effects.clone(),
        slots: t.slots,
    }
}

fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for p in permutations(n - 1) {
        for i in 0..=p.len() {
            let mut q = p.clone();
            q.insert(i, n - 1);
            out.push(q);
        }
    }
    out
}

/// The representative of a term under renaming of its summed slots (the smallest one);
/// slot 0 stays fixed when it is the equation's own mode.
fn canonical(t: &ModalTerm, fixed0: bool) -> ModalTerm {
    let n = t.slots as usize;
    let start = usize::from(fixed0 && n > 0);
    let free = n - start;
    if free <= 1 {
        return relabel(t, &(0..n as u8).collect::<Vec<_>>());
    }
    let mut best: Option<ModalTerm> = None;
    for p in permutations(free) {
        let mut map: Vec<u8> = (0..n as u8).collect();
        for (k, &pk) in p.iter().enumerate() {
            map[start + k] = (start + pk) as u8;
        }
        let r = relabel(t, &map);
        if best.as_ref().is_none_or(|b| r < *b) {
            best = Some(r);
        }
    }
    best.expect("at least one permutation")
}

// ----------------------------------------------------------- integration by parts

fn shape_dx(s: &Shape) -> Vec<(Coef, Vec<Shape>)> {
    match s {
        Shape::Mode { slot, field, dx } => vec![(
            crate::algebra::expr::int(1),
            vec![Shape::Mode {
                slot: *slot,
                field: *field,
                dx: dx + 1,
            }],
        )],
        Shape::Power(0) => vec![],
        Shape::Power(p) => vec![(
            crate::algebra::expr::int(*p as i64),
            if *p > 1 {
                vec![Shape::Power(p - 1)]
            } else {
                vec![]
            },
        )],
        Shape::Outboard(v) => vec![(crate::algebra::expr::int(-1), v.clone())],
    }
}

/// The domain an integral of mode shapes runs over: that of its modes' field.
fn integral_domain(model: &Model, v: &[Shape]) -> Domain {
    fn first_field(v: &[Shape]) -> Option<Sym> {
        v.iter().find_map(|s| match s {
            Shape::Mode { field, .. } => Some(*field),
            Shape::Outboard(w) => first_field(w),
            Shape::Power(_) => None,
        })
    }
    first_field(v)
        .and_then(|f| model.domain_of(f))
        .cloned()
        .unwrap_or_else(Model::no_domain)
}

/// Terms the weak form of one source term may produce: each integration by parts splits a
/// term in two or more. The measure below guarantees termination; this bounds the work.
const MAX_PARTS_TERMS: u32 = 20_000;

/// What one step of integration by parts may still move: the derivatives on modes other
/// than the test function, the powers of x and the outboard integrals (nested ones
/// counted with their contents). Every step that is continued lowers it.
fn parts_measure(t: &ModalTerm) -> u32 {
    fn shapes(v: &[Shape]) -> u32 {
        v.iter()
            .map(|s| match s {
                Shape::Mode { slot: 0, .. } => 0,
                Shape::Mode { dx, .. } => u32::from(*dx),
                Shape::Power(p) => *p,
                Shape::Outboard(w) => 1 + shapes(w),
            })
            .sum()
    }
    t.table
        .iter()
        .map(|f| match f {
            TableFactor::Integral(v) => shapes(v),
            TableFactor::Tip { .. } => 0,
        })
        .sum()
}

/// Weak form, by a worklist: while the equation's own mode (slot 0) is at least two
/// derivatives below another mode factor of the same integral, move one derivative off
/// the most-differentiated such mode B: ∫ A B' = [A B]_0^L − ∫ A' B. Of the product rule's
/// terms in A', only those where the derivative lands on the test function, a power of x
/// or an outboard integral are worked on further (each lowers [`parts_measure`] by at
/// least one, so the loop ends); where it lands on another mode the term is kept as it is,
/// which is exact (every step is an identity) and keeps the highest derivative from
/// growing, since B was the most differentiated. This is what ends the ping-pong of
/// ∫ φᵢ v''w'' between v and w.
fn integrate_by_parts(
    model: &Model,
    t: &ModalTerm,
    c: &Expr,
    out: &mut BTreeMap<ModalTerm, Expr>,
) -> Result<(), Diagnostic> {
    let mut work: Vec<(ModalTerm, Expr)> = vec![(t.clone(), c.clone())];
    let mut produced: u32 = 0;
    while let Some((t, c)) = work.pop() {
        produced += 1;
        if produced > MAX_PARTS_TERMS {
            return Err(err(format!(
                "the weak form of this term is too large: integrating it by parts gave more than {MAX_PARTS_TERMS} terms (the last one `{}`)",
                term_text(model, &t, &c)
            ))
            .help("products of many differentiated fields multiply under the product rule; check the orders (`derivative space`, `derivative time`) and the pruning rules, which normally drop such terms"));
        }
        let pick = t.table.iter().enumerate().find_map(|(ti, f)| match f {
            TableFactor::Integral(v) => {
                let test = v.iter().find_map(|s| match s {
                    Shape::Mode { slot: 0, dx, .. } => Some(*dx),
                    _ => None,
                })?;
                let mut best: Option<(usize, u8)> = None;
                for (si, s) in v.iter().enumerate() {
                    if let Shape::Mode { slot, dx, .. } = s {
                        if *slot != 0 && *dx >= test + 2 && best.is_none_or(|(_, b)| *dx > b) {
                            best = Some((si, *dx));
                        }
                    }
                }
                best.map(|(si, _)| (ti, si))
            }
            _ => None,
        });
        let Some((ti, si)) = pick else {
            out.entry(canonical(&t, true)).or_default().add_assign(&c);
            continue;
        };
        let TableFactor::Integral(v) = &t.table[ti] else {
            unreachable!("picked an integral")
        };
        // The integral runs over the domain of its modes (one domain: `shape_of`).
        let d = integral_domain(model, v);
        let (b_slot, b_field, b_dx) = match &v[si] {
            Shape::Mode { slot, field, dx } => (*slot, *field, *dx),
            _ => unreachable!("picked a mode"),
        };
        let a: Vec<Shape> = v
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != si)
            .map(|(_, s)| s.clone())
            .collect();
        let b_lower = Shape::Mode {
            slot: b_slot,
            field: b_field,
            dx: b_dx - 1,
        };
        let others: Vec<TableFactor> = t
            .table
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != ti)
            .map(|(_, f)| f.clone())
            .collect();
        let term = |table: Vec<TableFactor>| ModalTerm {
            time: t.time.clone(),
            table,
            effects: t.effects.clone(),
            slots: t.slots,
        };
        // Boundary term at L: every factor at the tip (an outboard integral vanishes there).
        if !a.iter().any(|s| matches!(s, Shape::Outboard(_))) {
            let mut table = others.clone();
            let mut coef = c.clone();
            for s in a.iter().chain(std::iter::once(&b_lower)) {
                match s {
                    Shape::Mode { slot, field, dx } => table.push(TableFactor::Tip {
                        slot: *slot,
                        field: *field,
                        dx: *dx,
                    }),
                    Shape::Power(p) => coef = coef.mul(&d.hi.pow(*p)),
                    Shape::Outboard(_) => {}
                }
            }
            // No integral is left in it: nothing more to move.
            let tip = term(table);
            out.entry(canonical(&tip, true))
                .or_default()
                .add_assign(&coef);
        }
        // Boundary term at 0 must vanish.
        let vanishes_at_root = a.iter().chain(std::iter::once(&b_lower)).any(|s| match s {
            Shape::Power(p) => *p > 0,
            Shape::Mode { field, dx, .. } => model.vanishes_at_root(&Atom::Field {
                sym: *field,
                dt: 0,
                dx: *dx,
                at: Point::Lo,
            }),
            Shape::Outboard(_) => false,
        });
        if !vanishes_at_root {
            return Err(err("integration by parts leaves a term at the root that the boundary conditions do not remove")
                .help("give the field a support at the root: `clamped`, `pinned` or `fixed` after its order"));
        }
        for (i, s) in a.iter().enumerate() {
            let onward = !matches!(s, Shape::Mode { slot, .. } if *slot != 0);
            for (k, ds) in shape_dx(s) {
                let mut prod: Vec<Shape> = a[..i].to_vec();
                prod.extend(ds);
                prod.extend_from_slice(&a[i + 1..]);
                prod.push(b_lower.clone());
                let mut table = others.clone();
                table.push(TableFactor::Integral(normalize_shapes(prod)));
                let next = (term(table), c.scale(&(-k)));
                if onward {
                    debug_assert!(parts_measure(&next.0) < parts_measure(&t));
                    work.push(next);
                } else {
                    out.entry(canonical(&next.0, true))
                        .or_default()
                        .add_assign(&next.1);
                }
            }
        }
    }
    Ok(())
}

/// Discretize the pruned PDE model.
pub fn discretize(dv: &Derivation) -> Result<ModalModel, Diagnostic> {
    discretize_with(dv, true)
}

/// `weak_form = false` keeps the Galerkin projection in strong form (elastic terms with
/// fourth derivatives, plus the boundary conditions' tip terms): only to check that the
/// two forms agree.
pub fn discretize_with(dv: &Derivation, weak_form: bool) -> Result<ModalModel, Diagnostic> {
    let mut audit = Audit::default();
    let mut mm = project(dv, weak_form, &mut audit, &mut |eq, audit| {
        Some(substitute(
            dv, &eq.total, &eq.coord, eq.leading, eq.drop, audit,
        ))
    })?;
    mm.audit = audit;
    symmetrize_mass(&dv.model, &mut mm)?;
    Ok(mm)
}

/// The Galerkin projection of `term` alone, as a term of the equation of `coord` (every
/// other equation empty, nothing pruned again, the mass not symmetrized): the generalized
/// force a dropped term would have added, for the validity monitor.
pub fn discretize_part(
    dv: &Derivation,
    coord: &Atom,
    term: &Expr,
) -> Result<ModalModel, Diagnostic> {
    let mut audit = Audit::default();
    project(dv, true, &mut audit, &mut |eq, audit| {
        (&eq.coord == coord).then(|| substitute(dv, term, &eq.coord, eq.leading, None, audit))
    })
}

/// The ODE and modal equations of what `pick` gives for each pruned equation (None: that
/// equation adds nothing).
fn project(
    dv: &Derivation,
    weak_form: bool,
    audit: &mut Audit,
    pick: &mut dyn FnMut(&crate::reduction::equation::PrunedEquation, &mut Audit) -> Option<Expr>,
) -> Result<ModalModel, Diagnostic> {
    let model = &dv.model;
    let fields: Vec<Sym> = model
        .fields()
        .into_iter()
        .filter(|f| !dv.eliminations.iter().any(|e| e.field == *f))
        .filter(|f| {
            dv.equations
                .iter()
                .any(|e| matches!(e.coord, Atom::Field { sym, .. } if sym == *f) && !e.eliminated)
        })
        .collect();
    // A support that does not fit the field's order is a spec error at the support,
    // found before integration by parts would trip over the boundary terms it leaves.
    let kinds = crate::codegen::kind::field_kinds(dv, &fields)?;
    let coordinates = model.coordinates();
    let mut equations = Vec::new();
    for c in &coordinates {
        let a = Atom::Coord { sym: *c, dt: 0 };
        let Some(eq) = dv.equation(&a) else { continue };
        let e = pick(eq, audit).unwrap_or_default();
        let mut terms = BTreeMap::new();
        for (m, coef) in &e.terms {
            let b = convert(model, m, None)
                .and_then(|b| with_modes(model, &fields, b))
                .map_err(|d| at_equation(model, &a, in_term(model, d, m)))?;
            let t = ModalTerm {
                time: b.time,
                table: b.table,
                effects: sorted(b.effects),
                slots: b.slots,
            };
            let k = Expr::term(coef.clone(), b.coef);
            let entry: &mut Expr = terms.entry(canonical(&t, false)).or_default();
            entry.add_assign(&k);
        }
        terms.retain(|_, v: &mut Expr| !v.is_zero());
        equations.push(ModalEquation {
            row: Row::Coord(*c),
            terms,
        });
    }
    for f in &fields {
        let mut terms: BTreeMap<ModalTerm, Expr> = BTreeMap::new();
        for eq in dv.equations.iter().filter(|e| !e.eliminated) {
            // The field equation, its slope equation (rotary inertia, distributed couples)
            // and its tip equations, each on the matching derivative of the test function.
            let test = match eq.coord {
                Atom::Field {
                    sym,
                    dx,
                    at: Point::Var,
                    ..
                } if sym == *f && dx <= 1 => Some((*f, Test::Domain(dx))),
                Atom::Field {
                    sym,
                    at: Point::Var,
                    ..
                } if sym == *f && !eq.total.is_zero() => {
                    return Err(at_equation(model, &eq.coord, err(format!(
                        "the equation of `{}` (a second or higher derivative as virtual displacement) is not identically zero after pruning; only field and slope equations can be projected",
                        crate::print::spec::atom_text(model, &eq.coord)
                    ))));
                }
                Atom::Field {
                    sym,
                    dx,
                    at: Point::Hi,
                    ..
                } if sym == *f => Some((*f, Test::Tip(dx))),
                _ => None,
            };
            // A slope equation pruned to nothing adds nothing (not even to the audit).
            let Some(test) = test.filter(|_| !eq.total.is_zero()) else {
                continue;
            };
            debug_assert!(matches!(eq.kind, EqKind::Field | EqKind::Boundary));
            let Some(e) = pick(eq, audit) else {
                continue;
            };
            for (m, coef) in &e.terms {
                let b = convert(model, m, Some(test))
                    .and_then(|b| with_modes(model, &fields, b))
                    .map_err(|d| at_equation(model, &eq.coord, in_term(model, d, m)))?;
                let t = ModalTerm {
                    time: b.time,
                    table: b.table,
                    effects: sorted(b.effects),
                    slots: b.slots,
                };
                let k = Expr::term(coef.clone(), b.coef);
                if weak_form {
                    integrate_by_parts(model, &t, &k, &mut terms)
                        .map_err(|d| at_equation(model, &eq.coord, in_term(model, d, m)))?;
                } else {
                    terms.entry(canonical(&t, true)).or_default().add_assign(&k);
                }
            }
        }
        terms.retain(|_, v| !v.is_zero());
        equations.push(ModalEquation {
            row: Row::Field(*f),
            terms,
        });
    }
    Ok(ModalModel {
        equations,
        fields,
        kinds,
        coordinates,
        audit: Audit::default(),
    })
}

/// The same mass-matrix term seen from the other equation: M_rc -> M_cr.
fn transpose(row: Row, t: &ModalTerm) -> Option<(Row, ModalTerm)> {
    let pos = t.time.iter().position(|f| {
        matches!(
            f,
            TimeFactor::Mode { dt: 2, .. } | TimeFactor::Coord { dt: 2, .. }
        )
    })?;
    let mut time = t.time.clone();
    let acc = time.remove(pos);
    let n = t.slots as usize;
    let mut map: Vec<u8> = (0..n as u8).collect();
    let (new_row, new_acc, fixed0) = match (row, acc) {
        (Row::Field(f), TimeFactor::Coord { sym, .. }) => (
            Row::Coord(sym),
            TimeFactor::Mode {
                slot: 0,
                field: f,
                dt: 2,
            },
            false,
        ),
        (Row::Coord(r), TimeFactor::Mode { slot, field, .. }) => {
            map.swap(0, slot as usize);
            (Row::Field(field), TimeFactor::Coord { sym: r, dt: 2 }, true)
        }
        (Row::Field(f), TimeFactor::Mode { slot, field, .. }) => {
            map.swap(0, slot as usize);
            (
                Row::Field(field),
                TimeFactor::Mode {
                    slot: map[0],
                    field: f,
                    dt: 2,
                },
                true,
            )
        }
        (Row::Coord(r), TimeFactor::Coord { sym, .. }) => {
            (Row::Coord(sym), TimeFactor::Coord { sym: r, dt: 2 }, false)
        }
        _ => return None,
    };
    // Relabel the remaining factors, then add the acceleration (already in new labels).
    let mut moved = relabel(
        &ModalTerm {
            time,
            table: t.table.clone(),
            effects: t.effects.clone(),
            slots: t.slots,
        },
        &map,
    );
    moved.time.push(new_acc);
    moved.time.sort();
    Some((new_row, canonical(&moved, fixed0)))
}

/// Kane's mass matrix is symmetric (its entries are dot products of partial velocities),
/// but pruning each equation against its own leading term can keep a mass term in one
/// equation and drop its transpose from the other. Keep the union, so that M stays
/// symmetric; each restored term is recorded in the audit.
fn symmetrize_mass(model: &Model, mm: &mut ModalModel) -> Result<(), Diagnostic> {
    // Effects are bookkeeping, not identity: compare M's entries by structure, summing the
    // coefficients of a structure's effect variants.
    type Key = (Vec<TimeFactor>, Vec<TableFactor>, u8);
    let key = |t: &ModalTerm| -> Key { (t.time.clone(), t.table.clone(), t.slots) };
    let totals = |eq: &ModalEquation| -> BTreeMap<Key, Expr> {
        let mut m: BTreeMap<Key, Expr> = BTreeMap::new();
        for (t, c) in &eq.terms {
            m.entry(key(t)).or_default().add_assign(c);
        }
        m
    };
    let all: Vec<(Row, BTreeMap<Key, Expr>)> =
        mm.equations.iter().map(|e| (e.row, totals(e))).collect();
    let mut additions: Vec<(Row, ModalTerm, Expr)> = Vec::new();
    for eq in &mm.equations {
        let mine = totals(eq);
        for (t, c) in &eq.terms {
            let Some((row, tt)) = transpose(eq.row, t) else {
                continue;
            };
            let Some((_, theirs)) = all.iter().find(|(r, _)| *r == row) else {
                continue;
            };
            match theirs.get(&key(&tt)) {
                None => additions.push((row, tt, c.clone())),
                Some(c2) => {
                    let c1 = mine.get(&key(t)).cloned().unwrap_or_default();
                    if *c2 == c1 {
                        continue;
                    }
                    // The two equations' own pruning thresholds can keep different parts
                    // of one coefficient (a chain's outboard link adds a higher-order part
                    // to the inboard tip's): the union of the parts is kept, as for whole
                    // terms. A part both keep with different values is an error.
                    let conflict = c1
                        .terms
                        .iter()
                        .any(|(m, k)| c2.terms.get(m).is_some_and(|k2| k2 != k));
                    if conflict {
                        return Err(err(format!(
                            "the mass matrix is not symmetric: `{}` against `{}`",
                            term_text(model, t, &c1),
                            term_text(model, &tt, c2)
                        )));
                    }
                    let missing = c.filter(|m, _| !c2.terms.contains_key(m));
                    if !missing.is_zero() {
                        additions.push((row, tt, missing));
                    }
                }
            }
        }
    }
    for (row, t, c) in additions {
        mm.audit.dropped.push(crate::reduction::prune::Dropped {
            stage: "modes".into(),
            piece: "restored for the symmetry of M".into(),
            term: Expr::zero(),
            order: 0,
            leading: None,
            rule: format!("restored: {}", term_text(model, &t, &c)),
        });
        if let Some(eq) = mm.equations.iter_mut().find(|e| e.row == row) {
            eq.terms.entry(t).or_default().add_assign(&c);
        }
    }
    Ok(())
}

/// A term may only hold fields that get modes: one that was eliminated (`solve`) or has no
/// equation of its own left would reach the layout as a slot without a basis.
fn with_modes(model: &Model, fields: &[Sym], b: Builder) -> Result<Builder, Diagnostic> {
    for f in &b.time {
        let held: Vec<Sym> = match f {
            TimeFactor::Mode { field, .. } | TimeFactor::Frac { field, .. } => vec![*field],
            TimeFactor::FracProduct(v) => v.iter().map(|x| x.1).collect(),
            _ => Vec::new(),
        };
        for field in &held {
            if !fields.contains(field) {
                let name = model.name(*field);
                return Err(err(format!(
                    "`{name}` has no modes (it is eliminated, or no equation of its own is left), but this equation still holds it"
                ))
                .help(format!(
                    "prune the term with the equation's `prune` rule, or drop `{name}` from it with `neglect {name} in modes`"
                )));
            }
        }
    }
    Ok(b)
}

/// Point an error of this stage (whose terms carry no spans) at the declaration of the
/// coordinate or field whose equation it is in.
fn at_equation(model: &Model, coord: &Atom, d: Diagnostic) -> Diagnostic {
    let sym = match coord {
        Atom::Coord { sym, .. } | Atom::Field { sym, .. } => *sym,
        _ => return d,
    };
    if d.span != crate::syntax::ast::Span::default() {
        return d;
    }
    let Some(info) = model.symbols.get(sym.0 as usize) else {
        return d;
    };
    Diagnostic {
        span: info.span,
        label: Some(format!(
            "in the equation of `{}`",
            crate::print::spec::atom_text(model, coord)
        )),
        ..d
    }
}

fn in_term(model: &Model, d: Diagnostic, m: &Monomial) -> Diagnostic {
    let msg = format!(
        "{} (in the term `{}`)",
        d.message,
        crate::print::spec::monomial_text(model, m)
    );
    Diagnostic { message: msg, ..d }
}

fn sorted(mut v: Vec<Sym>) -> Vec<Sym> {
    v.sort();
    v.dedup();
    v
}

// ------------------------------------------------------------------------ printing

fn shape_text(model: &Model, s: &Shape) -> String {
    let slot = |k: &u8| {
        ["i", "j", "k", "l", "m", "n"]
            .get(*k as usize)
            .copied()
            .unwrap_or("p")
            .to_string()
    };
    match s {
        Shape::Mode { slot: k, field, dx } => format!(
            "phi_{}[{}]{}",
            model.name(*field),
            slot(k),
            "'".repeat(*dx as usize)
        ),
        Shape::Power(1) => "x".into(),
        Shape::Power(p) => format!("x^{p}"),
        Shape::Outboard(v) => format!(
            "outboard({})",
            v.iter()
                .map(|x| shape_text(model, x))
                .collect::<Vec<_>>()
                .join("*")
        ),
    }
}

/// One line per term: coefficient, time factors, modal constant, effects.
pub fn term_text(model: &Model, t: &ModalTerm, coef: &Expr) -> String {
    let slot = |k: &u8| {
        ["i", "j", "k", "l", "m", "n"]
            .get(*k as usize)
            .copied()
            .unwrap_or("p")
            .to_string()
    };
    let time: Vec<String> = t
        .time
        .iter()
        .map(|f| match f {
            TimeFactor::Mode { slot: k, field, dt } => {
                let q = format!("q_{}[{}]", model.name(*field), slot(k));
                match dt {
                    0 => q,
                    1 => format!("dot({q})"),
                    _ => format!("ddot({q})"),
                }
            }
            TimeFactor::Frac { slot: k, field } => {
                format!("D(q_{}[{}])", model.name(*field), slot(k))
            }
            TimeFactor::FracProduct(v) => format!(
                "D({})",
                v.iter()
                    .map(|(k, field)| format!("q_{}[{}]", model.name(*field), slot(k)))
                    .collect::<Vec<_>>()
                    .join("*")
            ),
            TimeFactor::Coord { sym, dt } => {
                crate::print::spec::atom_text(model, &Atom::Coord { sym: *sym, dt: *dt })
            }
            TimeFactor::Input { sym, dt } => {
                crate::print::spec::atom_text(model, &Atom::Input { sym: *sym, dt: *dt })
            }
            TimeFactor::Sin(e) => format!("sin({})", crate::print::spec::expr_text(model, e)),
            TimeFactor::Cos(e) => format!("cos({})", crate::print::spec::expr_text(model, e)),
        })
        .collect();
    let table: Vec<String> = t
        .table
        .iter()
        .map(|f| match f {
            TableFactor::Integral(v) => format!(
                "int({})",
                v.iter()
                    .map(|x| shape_text(model, x))
                    .collect::<Vec<_>>()
                    .join("*")
            ),
            TableFactor::Tip { slot: k, field, dx } => format!(
                "phi_{}[{}]{}(L)",
                model.name(*field),
                slot(k),
                "'".repeat(*dx as usize)
            ),
        })
        .collect();
    let eff: Vec<&str> = t.effects.iter().map(|s| model.name(*s)).collect();
    format!(
        "({}) * {} * {}{}",
        crate::print::spec::expr_text(model, coef),
        if time.is_empty() {
            "1".into()
        } else {
            time.join("*")
        },
        if table.is_empty() {
            "1".into()
        } else {
            table.join("*")
        },
        if eff.is_empty() {
            String::new()
        } else {
            format!("   [{}]", eff.join(", "))
        }
    )
}

/// An equation's name as the listings write it: `theta`, or `v[i]` for a field's modes.
pub fn row_text(model: &Model, row: Row) -> String {
    match row {
        Row::Coord(c) => model.name(c).to_string(),
        Row::Field(f) => format!("{}[i]", model.name(f)),
    }
}

pub fn text(model: &Model, mm: &ModalModel) -> String {
    let mut s = String::new();
    for eq in &mm.equations {
        let name = row_text(model, eq.row);
        s.push_str(&format!("equation {name}: {} terms\n", eq.terms.len()));
        for (t, c) in &eq.terms {
            s.push_str("  ");
            s.push_str(&term_text(model, t, c));
            s.push('\n');
        }
    }
    s.push_str("audit of the reduced model:\n");
    for d in &mm.audit.dropped {
        if d.term.is_zero() {
            s.push_str(&format!("  {}: {}\n", d.stage, d.rule));
        } else {
            s.push_str(&format!(
                "  {} ({}): dropped {} of order {}: {}\n",
                d.stage,
                d.piece,
                crate::print::spec::expr_text(model, &d.term),
                d.order,
                d.rule
            ));
        }
    }
    s
}
