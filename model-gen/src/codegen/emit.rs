//! Emission: the reduced model as specialized Rust for one variant (mode counts per
//! field). Every term becomes a fixed loop nest over its mode indices with constant bounds
//! (the compiler unrolls and vectorizes them), parameter-dependent coefficients are
//! computed once at construction, each effect's terms sit behind one mask test, and the
//! modal constants are tables computed once per parameter set.

use crate::algebra::expr::{coef_f64, Atom};
use crate::codegen::discretize::{ModalModel, Row, Shape, TableFactor, TimeFactor};
use crate::codegen::layout::{err, layout, Column, LaidTerm, Layout, TableSpec, Variant};
use crate::codegen::names::{Coefficients, EffectBits};
use crate::codegen::ops::{term_ops, Ops};
use crate::codegen::rust_text::{doc_text, f64_lit, param_expr, rust_str, PROVENANCE};
use crate::mechanics::model::{Model, SymKind};
use crate::reduction::derivation::Derivation;
use crate::syntax::diagnostic::Diagnostic;
use std::collections::BTreeMap;
use std::fmt::Write;

mod agents;
mod mass_blocks;

// --------------------------------------------------------------------------- code

/// Entry of a term's table in the flat table array (`tb`, a fixed-size array reference, so
/// the compiler drops bounds checks for constant loop bounds).
fn table_access(lay: &Layout, t: &LaidTerm) -> String {
    let off = lay.table_offset(t.table);
    if t.slot_fields.is_empty() {
        format!("tb[{off}]")
    } else {
        format!("tb[{off} + {}]", table_index(lay, t))
    }
}

/// `body` inside loops over the term's mode slots `from..`, with constant bounds.
fn slot_loops(lay: &Layout, t: &LaidTerm, from: usize, body: &str) -> String {
    let n = t.slot_fields.len();
    let mut s = String::new();
    for j in from..n {
        let _ = writeln!(
            s,
            "for {} in 0..{} {{",
            slot_var(j as u8),
            lay.fields[t.slot_fields[j]].2
        );
    }
    s.push_str(body);
    if !body.ends_with('\n') {
        s.push('\n');
    }
    for _ in from..n {
        s.push_str("}\n");
    }
    s
}

fn slot_var(s: u8) -> String {
    format!("s{s}")
}

/// Index of a table entry: row-major over the slots.
fn table_index(lay: &Layout, t: &LaidTerm) -> String {
    if t.slot_fields.is_empty() {
        return "0".into();
    }
    let mut s = slot_var(0);
    for (k, f) in t.slot_fields.iter().enumerate().skip(1) {
        s = format!("({s}) * {} + {}", lay.fields[*f].2, slot_var(k as u8));
    }
    s
}

/// Rust for a time factor, or None for those hoisted out of the loops.
fn time_code(lay: &Layout, f: &TimeFactor, model: &Model) -> Result<(bool, String), Diagnostic> {
    // (inside loops?, code)
    Ok(match f {
        TimeFactor::Mode { slot, field, dt } => {
            let fi = lay
                .field_index(*field)
                .ok_or_else(|| err("unknown field"))?;
            let off = lay.fields[fi].1;
            let v = if *dt == 0 { "q" } else { "u" };
            (true, format!("{v}[{off} + {}]", slot_var(*slot)))
        }
        TimeFactor::Frac { slot, field } => {
            let fi = lay
                .field_index(*field)
                .ok_or_else(|| err("unknown field"))?;
            (
                true,
                format!("frac[{} + {}]", lay.fields[fi].1, slot_var(*slot)),
            )
        }
        TimeFactor::FracProduct(v) => (true, format!("frac[{}]", product_column(lay, v)?)),
        TimeFactor::Coord { sym, dt } => {
            let o = lay
                .coord_offset(*sym)
                .ok_or_else(|| err("unknown coordinate"))?;
            (false, format!("{}[{o}]", if *dt == 0 { "q" } else { "u" }))
        }
        TimeFactor::Input { sym, .. } => {
            let k = lay
                .inputs
                .iter()
                .position(|x| x == sym)
                .ok_or_else(|| err("unknown input"))?;
            (false, format!("inputs[{k}]"))
        }
        TimeFactor::Sin(e) | TimeFactor::Cos(e) => {
            let mut s = String::new();
            for (m, c) in &e.terms {
                let mut factors = Vec::new();
                let k = coef_f64(c);
                for (a, p) in &m.0 {
                    if let Atom::Coord { sym, dt: 0 } = a {
                        let o = lay
                            .coord_offset(*sym)
                            .ok_or_else(|| err("unknown coordinate"))?;
                        for _ in 0..*p {
                            factors.push(format!("q[{o}]"));
                        }
                    } else {
                        return Err(err(format!(
                            "cannot emit `{}`",
                            crate::print::spec::atom_text(model, a)
                        )));
                    }
                }
                // A unit coefficient is not written (x * 1 is x exactly), so the operation
                // count is of real work; see `factor_ops`.
                if k != 1.0 || factors.is_empty() {
                    factors.insert(0, f64_lit(k));
                }
                if !s.is_empty() {
                    s.push_str(" + ");
                }
                s.push_str(&factors.join(" * "));
            }
            let f = if matches!(f, TimeFactor::Sin(_)) {
                "sin"
            } else {
                "cos"
            };
            (false, format!("({s}).{f}()"))
        }
    })
}

/// The `frac` index a product factor reads inside its loops: the layout's number of the
/// product of the modes the slots hold (a literal table, row-major over the factors),
/// after the `dim` coordinates' own.
fn product_column(
    lay: &Layout,
    v: &[(u8, crate::algebra::expr::Sym)],
) -> Result<String, Diagnostic> {
    let fields = lay
        .product_fields(v)
        .ok_or_else(|| err("a product refers to a field without modes"))?;
    let map = lay
        .product_index
        .get(&fields)
        .ok_or_else(|| err("a product the layout did not number"))?;
    let mut index = String::new();
    for ((slot, _), f) in v.iter().zip(&fields) {
        index = if index.is_empty() {
            slot_var(*slot)
        } else {
            format!("({index}) * {} + {}", lay.fields[*f].2, slot_var(*slot))
        };
    }
    let entries: Vec<String> = map.iter().map(|k| (lay.dim + k).to_string()).collect();
    Ok(format!("[{}][{index}]", entries.join(", ")))
}

/// Generated code as a person reads it (`model-gen expand`): each provenance call, as
/// prettyplease prints it (on one line, or its string on the lines in between), becomes a
/// `//` comment with the term's text.
pub fn provenance_as_comments(pretty: &str) -> String {
    let open = format!("{PROVENANCE}!(");
    let mut out = String::with_capacity(pretty.len());
    let mut lines = pretty.lines();
    while let Some(line) = lines.next() {
        let Some(at) = line.find(&open) else {
            out.push_str(line);
            out.push('\n');
            continue;
        };
        let indent = &line[..at];
        let mut call = line[at + open.len()..].to_string();
        while !call.trim_end().ends_with(");") {
            match lines.next() {
                Some(more) => call.push_str(more.trim()),
                None => break,
            }
        }
        let literal = call.trim_end().trim_end_matches(");").trim();
        let text = syn::parse_str::<syn::LitStr>(literal)
            .map(|l| l.value())
            .unwrap_or_else(|_| literal.to_string());
        out.push_str(indent);
        out.push_str("// ");
        out.push_str(&text);
        out.push('\n');
    }
    out
}

/// The provenance statement of term `t`: its equation and the term in the listing's
/// syntax (`model-gen modal`), effects included.
fn provenance(model: &Model, t: &LaidTerm) -> String {
    let text = format!(
        "equation {}: {}",
        super::discretize::row_text(model, t.row),
        super::discretize::term_text(model, &t.term, &t.coef)
    );
    format!("{PROVENANCE}!({});\n", rust_str(&text))
}

/// The loop nest of one term, adding into `f` (or `m` for mass terms); `coef` is the
/// local holding its coefficient.
fn term_code(lay: &Layout, coef: &str, t: &LaidTerm, model: &Model) -> Result<String, Diagnostic> {
    let mut outer = vec![coef.to_string()];
    let mut inner = vec![table_access(lay, t)];
    for f in &t.time {
        let (inside, code) = time_code(lay, f, model)?;
        if inside {
            inner.push(code);
        } else {
            outer.push(code);
        }
    }
    let row_is_field = matches!(t.row, Row::Field(_));
    let row_off = lay.row_offset(t.row);
    let mut s = String::new();
    let bound = |k: usize| lay.fields[t.slot_fields[k]].2;
    let _ = writeln!(s, "{{ let k = {};", outer.join(" * "));
    match t.accel {
        None => {
            if row_is_field {
                let _ = writeln!(s, "for s0 in 0..{} {{ let mut acc = 0.0_f64;", bound(0));
                s.push_str(&slot_loops(
                    lay,
                    t,
                    1,
                    &format!("acc += {};", inner.join(" * ")),
                ));
                let _ = writeln!(s, "f[{row_off} + s0] += k * acc; }}");
            } else {
                s.push_str("let mut acc = 0.0_f64;\n");
                s.push_str(&slot_loops(
                    lay,
                    t,
                    0,
                    &format!("acc += {};", inner.join(" * ")),
                ));
                let _ = writeln!(s, "f[{row_off}] += k * acc;");
            }
        }
        Some(col) => {
            // M = -(coefficient of the acceleration).
            let row = if row_is_field {
                format!("{row_off} + s0")
            } else {
                format!("{row_off}")
            };
            let colc = match col {
                Column::Coord(o) => format!("{o}"),
                Column::Mode { field, slot } => {
                    format!("{} + {}", lay.fields[field].1, slot_var(slot))
                }
            };
            let body = format!(
                "m[({row}) * {} + {colc}] -= k * {};",
                lay.dim,
                inner.join(" * ")
            );
            s.push_str(&slot_loops(lay, t, 0, &body));
        }
    }
    s.push_str("}\n");
    Ok(s)
}

/// Whether a time factor is a state variable: Some((is_velocity, column code)).
fn state_var(lay: &Layout, f: &TimeFactor) -> Option<(bool, String)> {
    match f {
        TimeFactor::Mode { slot, field, dt } if *dt <= 1 => {
            let fi = lay.field_index(*field)?;
            Some((
                *dt == 1,
                format!("{} + {}", lay.fields[fi].1, slot_var(*slot)),
            ))
        }
        TimeFactor::Coord { sym, dt } if *dt <= 1 => {
            Some((*dt == 1, format!("{}", lay.coord_offset(*sym)?)))
        }
        _ => None,
    }
}

/// d(term)/d(state) for every occurrence of a state variable, and d/d(frac).
fn jacobian_code(
    lay: &Layout,
    coef: &str,
    t: &LaidTerm,
    model: &Model,
) -> Result<String, Diagnostic> {
    let mut s = String::new();
    let row_is_field = matches!(t.row, Row::Field(_));
    let row_off = lay.row_offset(t.row);
    let row = if row_is_field {
        format!("{row_off} + s0")
    } else {
        format!("{row_off}")
    };
    for (pos, f) in t.time.iter().enumerate() {
        let (target, col) = match f {
            TimeFactor::FracProduct(v) => ("dfdfrac", product_column(lay, v)?),
            TimeFactor::Frac { slot, field } => {
                let fi = lay
                    .field_index(*field)
                    .ok_or_else(|| err("unknown field"))?;
                (
                    "dfdfrac",
                    format!("{} + {}", lay.fields[fi].1, slot_var(*slot)),
                )
            }
            TimeFactor::Sin(e) | TimeFactor::Cos(e) => {
                // d sin(a)/dq = cos(a) da/dq, d cos(a)/dq = -sin(a) da/dq, a linear in q.
                for (m, c) in &e.terms {
                    if let [(Atom::Coord { sym, dt: 0 }, 1)] = m.0.as_slice() {
                        let o = lay
                            .coord_offset(*sym)
                            .ok_or_else(|| err("unknown coordinate"))?;
                        let mut other = vec![coef.to_string(), table_access(lay, t)];
                        for (p2, g) in t.time.iter().enumerate() {
                            if p2 != pos {
                                other.push(time_code(lay, g, model)?.1);
                            }
                        }
                        let (_, code) = time_code(lay, f, model)?;
                        let d = if matches!(f, TimeFactor::Sin(_)) {
                            code.replace(".sin()", ".cos()")
                        } else {
                            format!("(-{})", code.replace(".cos()", ".sin()"))
                        };
                        other.push(d);
                        other.push(f64_lit(coef_f64(c)));
                        let body = format!(
                            "dfdq[({row}) * {} + {o}] += {};",
                            lay.dim,
                            other.join(" * ")
                        );
                        let _ = writeln!(s, "{{\n{}}}", slot_loops(lay, t, 0, &body));
                    } else {
                        return Err(err("only sines and cosines of linear combinations of coordinates are supported"));
                    }
                }
                continue;
            }
            other => match state_var(lay, other) {
                Some((vel, col)) => (if vel { "dfdu" } else { "dfdq" }, col),
                None => continue,
            },
        };
        let mut factors = vec![coef.to_string(), table_access(lay, t)];
        for (p2, g) in t.time.iter().enumerate() {
            if p2 != pos {
                factors.push(time_code(lay, g, model)?.1);
            }
        }
        // df/dfrac is dim x frac_len (frac_len = dim without products).
        let stride = if target == "dfdfrac" {
            lay.frac_len()
        } else {
            lay.dim
        };
        let body = format!(
            "{target}[({row}) * {stride} + {col}] += {};",
            factors.join(" * ")
        );
        let _ = writeln!(s, "{{\n{}}}", slot_loops(lay, t, 0, &body));
    }
    Ok(s)
}

/// Potential of a position-only polynomial term of degree k: -(1/(k+1)) q_row * term.
fn potential_code(
    lay: &Layout,
    coef: &str,
    t: &LaidTerm,
    model: &Model,
) -> Result<Option<String>, Diagnostic> {
    let static_term = t.time.iter().all(|f| {
        matches!(
            f,
            TimeFactor::Mode { dt: 0, .. } | TimeFactor::Coord { dt: 0, .. }
        )
    });
    if !static_term {
        return Ok(None);
    }
    let degree = t.time.len();
    let mut factors = vec![coef.to_string(), table_access(lay, t)];
    for g in &t.time {
        factors.push(time_code(lay, g, model)?.1);
    }
    let row_is_field = matches!(t.row, Row::Field(_));
    let row_off = lay.row_offset(t.row);
    let qrow = if row_is_field {
        format!("q[{row_off} + s0]")
    } else {
        format!("q[{row_off}]")
    };
    factors.push(qrow);
    let body = format!(
        "v -= {} * {};",
        f64_lit(1.0 / (degree as f64 + 1.0)),
        factors.join(" * ")
    );
    let mut s = format!("{{\n{}", slot_loops(lay, t, 0, &body));
    s.push_str("}\n");
    Ok(Some(s))
}

fn group_by_mask(lay: &Layout, mass: bool) -> BTreeMap<u64, Vec<usize>> {
    let mut g: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (k, t) in lay.terms.iter().enumerate() {
        if t.accel.is_some() == mass {
            g.entry(t.mask).or_default().push(k);
        }
    }
    g
}

/// Above this many bytes of terms, an evaluating function's body is split into parts
/// (see `Emitter::split_body`), counted as emitted, before formatting; the paper's arm (7 kB at
/// most) stays one function.
const SPLIT_BYTES: usize = 12_000;
/// The size each part of a split body aims at.
const PART_BYTES: usize = 4_000;

/// One effect group of an evaluating function: the terms behind one mask test.
struct Group {
    /// The line naming the group's effects, if it is named.
    comment: String,
    /// Its mask test's opening (`Emitter::group_open`).
    open: String,
    /// The `cfg(test)` entry counter, reported once per call of the group.
    counter: String,
    terms: Vec<String>,
}

impl Group {
    fn len(&self) -> usize {
        self.comment.len()
            + self.counter.len()
            + self.open.len()
            + self.terms.iter().map(String::len).sum::<usize>()
    }

    /// The group's code for some of its terms: its mask test around them, and its counter
    /// when `first`.
    fn wrap(&self, terms: &str, first: bool) -> String {
        let counter = if first { self.counter.as_str() } else { "" };
        format!("{}{}{counter}{terms}}}\n", self.comment, self.open)
    }
}

/// How the parts of a split function are declared and called.
struct Part {
    /// The function's name, in the parts' module names.
    function: &'static str,
    params: String,
    args: &'static str,
    /// The potential's parts take and return the running sum `v`.
    returns_v: bool,
}

fn shape_code(s: &Shape) -> String {
    match s {
        Shape::Mode { slot, dx, .. } => format!("Shape::Mode {{ slot: {slot}, dx: {dx} }}"),
        Shape::Power(p) => format!("Shape::Power({p})"),
        Shape::Outboard(v) => format!(
            "Shape::Outboard(vec![{}])",
            v.iter().map(shape_code).collect::<Vec<_>>().join(", ")
        ),
    }
}

fn spec_code(t: &TableSpec) -> String {
    let factors: Vec<String> = t
        .factors
        .iter()
        .map(|f| match f {
            TableFactor::Integral(v) => format!(
                "Factor::Integral(vec![{}])",
                v.iter().map(shape_code).collect::<Vec<_>>().join(", ")
            ),
            TableFactor::Tip { slot, dx, .. } => {
                format!("Factor::Tip {{ slot: {slot}, dx: {dx} }}")
            }
        })
        .collect();
    format!(
        "TableSpec {{ slot_fields: vec![{}], factors: vec![{}] }}",
        t.slot_fields
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        factors.join(", ")
    )
}

const RT: &str = "::model_runtime";

/// Rust source of the model type `name` for one variant. `spec_path` is included with
/// `include_str!` so that editing the spec rebuilds.
///
/// The source is assembled from named pieces (the struct, its constructors, the named
/// parameters, the operation counts, the `Model` impl), each from the bodies the terms
/// give; the pieces are computed in the order their errors should be reported.
pub fn emit(
    dv: &Derivation,
    mm: &ModalModel,
    variant: &Variant,
    name: &str,
    spec_path: Option<&str>,
) -> Result<String, Diagnostic> {
    let model = &dv.model;
    let mut lay = layout(model, mm, variant)?;
    let kept_tables = lay.tables.len();
    // The validity monitor's dropped terms; appends their tables to the layout's.
    let coefs = Coefficients::new(model, &lay)?;
    let pruned =
        super::pruned_code::pruned_functions(dv, &mut lay, variant, spec_path, RT, coefs.indices());
    let e = Emitter {
        rt: RT,
        name,
        model,
        lay: &lay,
        kept_tables,
        coefs,
        effects: EffectBits::new(model, &lay),
    };
    let mass = e.mass_bodies()?;
    let (forces, force_parts) = e.split_body(&e.force_term_groups()?, &e.forces_part());
    let (agent_forces, agent_parts) = e.agent_forces_fn()?;
    let (jacobian_groups, potential_groups) = e.jacobian_and_potential_groups()?;
    let (jacobians, jacobian_parts) = e.split_body(&jacobian_groups, &e.jacobians_part());
    let (potential, potential_parts) = match potential_groups {
        Some(g) => {
            let (body, parts) = e.split_body(&g, &e.potential_part());
            (Some(body), parts)
        }
        None => (None, String::new()),
    };
    let [payloads, gyrations] =
        super::tip::basis_code(&lay.mass_forms, e.rt, |x| param_expr(&lay, x))?;
    Ok([
        format!(
            "/// Labels a generated block with the term it computes; expands to nothing.\n#[allow(unused_macros)]\nmacro_rules! {PROVENANCE} {{ ($($t:tt)*) => {{}}; }}\n"
        ),
        e.struct_decl(),
        e.inherent_impl(spec_path, &mass, [&payloads, &gyrations]),
        e.params_struct(),
        e.group_costs(),
        e.model_impl(
            &mass,
            &forces,
            &jacobians,
            potential.as_deref(),
            &pruned,
            &(agent_forces + &e.mass_blocks_fn()),
        ),
        force_parts,
        agent_parts,
        jacobian_parts,
        potential_parts,
    ]
    .concat())
}

/// What every piece of one model's code reads: the runtime's path, the type's name, the
/// spec's model and its layout for the variant.
struct Emitter<'a> {
    rt: &'static str,
    name: &'a str,
    model: &'a Model,
    lay: &'a Layout,
    /// The model's own tables; the validity monitor's follow them.
    kept_tables: usize,
    /// The terms' coefficients, each a local named from its expression.
    coefs: Coefficients,
    /// The effects' bits, each a constant named from its effect.
    effects: EffectBits,
}

/// The mass matrix's terms: the constant part, per effect group, formed once at
/// construction (summed in group order, so a group switched off gives the same bits as its
/// parameters set to zero), and the coordinate-dependent rest behind mask tests.
struct MassBodies {
    constant: String,
    varying: String,
    /// The effects of the groups that have a constant part.
    constant_mask: u64,
}

impl Emitter<'_> {
    /// The group's opening: always-on terms in a plain block, the others behind
    /// `on & mask == mask`, the mask named by its effects' constants.
    fn group_open(&self, mask: u64) -> String {
        if mask == 0 {
            "{\n".to_string()
        } else {
            format!("if {}::effects_on(on, {}) {{\n", self.name, self.mask(mask))
        }
    }

    /// `mask` by the type's effect constants (see `names::EffectBits::mask`).
    fn mask(&self, mask: u64) -> String {
        self.effects.mask(self.name, mask)
    }

    /// In model-runtime's own unit-test build only (`cfg(test)` is judged where `#[model]`
    /// expands), each group reports that it is entered: the proof that switched-off groups
    /// are never evaluated. No other build carries the call.
    fn counter(&self, function: &str, mask: u64) -> String {
        format!(
            "#[cfg(test)]\n{}::model::eval_counters::enter({}, {}, {mask:#x});\n",
            self.rt,
            rust_str(self.name),
            rust_str(function)
        )
    }

    /// Operation counts of a set of terms, as the runtime's `GroupCost`.
    fn group_cost(&self, mask: u64, ops: &Ops) -> String {
        format!(
            "{rt}::model::GroupCost {{ mask: {}, ops: {} }}",
            self.mask(mask),
            ops.code(self.rt),
            rt = self.rt
        )
    }

    /// An error of this stage (whose terms carry no spans) pointed at the declaration of
    /// the coordinate or field whose equation the term is in.
    fn at_row(&self, t: &LaidTerm, d: Diagnostic) -> Diagnostic {
        if d.span != crate::syntax::ast::Span::default() {
            return d;
        }
        let (Row::Coord(sym) | Row::Field(sym)) = t.row;
        let Some(info) = self.model.symbols.get(sym.0 as usize) else {
            return d;
        };
        Diagnostic {
            span: info.span,
            label: Some(format!("in the equation of `{}`", info.name)),
            ..d
        }
    }

    /// The loop nest of term `k` (see [`term_code`]), its errors located.
    fn term(&self, k: usize) -> Result<String, Diagnostic> {
        let t = &self.lay.terms[k];
        let code =
            term_code(self.lay, self.coefs.of(k), t, self.model).map_err(|d| self.at_row(t, d))?;
        Ok(provenance(self.model, t) + &code)
    }

    fn mass_bodies(&self) -> Result<MassBodies, Diagnostic> {
        let lay = self.lay;
        let mut out = MassBodies {
            constant: String::new(),
            varying: String::new(),
            constant_mask: 0,
        };
        for (mask, ks) in group_by_mask(lay, true) {
            let (constant, varying): (Vec<usize>, Vec<usize>) =
                ks.into_iter().partition(|k| lay.terms[*k].time.is_empty());
            if !constant.is_empty() {
                out.constant_mask |= mask;
                let _ = writeln!(
                    out.constant,
                    "{{\nlet mut m = vec![0.0_f64; {}];",
                    lay.dim * lay.dim
                );
                for k in constant {
                    out.constant.push_str(&self.term(k)?);
                }
                let _ = writeln!(out.constant, "groups.push(({}, m));\n}}", self.mask(mask));
            }
            if !varying.is_empty() {
                out.varying.push_str(&self.group_label(mask));
                out.varying.push_str(&self.group_open(mask));
                for k in varying {
                    out.varying.push_str(&self.term(k)?);
                }
                out.varying.push_str("}\n");
            }
        }
        Ok(out)
    }

    /// The provenance label of an effect group: the effects whose bits its mask test
    /// reads (`0x6`: `centrifugal + stiffening`), or that its terms are always on.
    fn group_label(&self, mask: u64) -> String {
        let lay = self.lay;
        let text = if mask == 0 {
            "always on: terms of no effect".to_string()
        } else {
            let names: Vec<&str> = (0..lay.effects.len())
                .filter(|b| mask & (1 << b) != 0)
                .map(|b| self.model.name(lay.effects[b]))
                .collect();
            format!("effects {mask:#x}: {}", names.join(" + "))
        };
        format!("{PROVENANCE}!({});\n", rust_str(&text))
    }

    /// The force terms, one group per effect combination, each named by its effects.
    fn force_term_groups(&self) -> Result<Vec<Group>, Diagnostic> {
        let lay = self.lay;
        let mut groups = Vec::new();
        for (mask, ks) in group_by_mask(lay, false) {
            let comment = self.group_label(mask);
            let terms = ks.iter().map(|k| self.term(*k)).collect::<Result<_, _>>()?;
            groups.push(Group {
                comment,
                open: self.group_open(mask),
                counter: self.counter("forces", mask),
                terms,
            });
        }
        Ok(groups)
    }

    /// The Jacobians' groups and, when every static term is polynomial in q, the
    /// closed-form potential's (None: a static sine or cosine term, for which the trait's
    /// line integral serves).
    fn jacobian_and_potential_groups(
        &self,
    ) -> Result<(Vec<Group>, Option<Vec<Group>>), Diagnostic> {
        let lay = self.lay;
        let mut jac = Vec::new();
        let mut pot = Vec::new();
        let mut polynomial = true;
        for (mask, ks) in group_by_mask(lay, false) {
            let mut j = Group {
                comment: self.group_label(mask),
                open: self.group_open(mask),
                counter: self.counter("force_jacobians", mask),
                terms: Vec::new(),
            };
            let mut v = Group {
                comment: String::new(),
                open: self.group_open(mask),
                counter: String::new(),
                terms: Vec::new(),
            };
            for k in ks {
                let t = &lay.terms[k];
                let coef = self.coefs.of(k);
                j.terms.push(match jacobian_code(lay, coef, t, self.model) {
                    // A term with no state factor has no Jacobian: no block, no label.
                    Ok(code) if code.trim().is_empty() => code,
                    Ok(code) => provenance(self.model, t) + &code,
                    Err(d) => return Err(self.at_row(t, d)),
                });
                if is_static_trigonometric(t) {
                    polynomial = false;
                }
                if let Some(code) =
                    potential_code(lay, coef, t, self.model).map_err(|d| self.at_row(t, d))?
                {
                    v.terms.push(code);
                }
            }
            jac.push(j);
            pot.push(v);
        }
        Ok((jac, polynomial.then_some(pot)))
    }

    /// One evaluating function's body from its groups, and the items it calls. A body up
    /// to [`SPLIT_BYTES`] stays inline, as one function. A larger one is cut, in term
    /// order, into parts of about [`PART_BYTES`], each a non-inlined function in a module
    /// of its own: rustc's borrow checker and LLVM grow faster than linearly with one
    /// function's size (the torsion arm's 120 kB Jacobian spent 11 s in borrow checking
    /// alone), and separate modules land in separate codegen units, which build in
    /// parallel. The parts run in the original order on the same accumulators, so the
    /// results are the same bits.
    fn split_body(&self, groups: &[Group], part: &Part) -> (String, String) {
        self.split_body_as(groups, part, self.name)
    }

    /// `split_body` with the parts' modules named after `prefix` (an agent's share of the
    /// forces has parts of its own beside those of `forces`).
    fn split_body_as(&self, groups: &[Group], part: &Part, prefix: &str) -> (String, String) {
        let whole: usize = groups.iter().map(Group::len).sum();
        if whole <= SPLIT_BYTES {
            let body = groups
                .iter()
                .map(|g| g.wrap(&g.terms.concat(), true))
                .collect();
            return (body, String::new());
        }
        let mut parts: Vec<String> = Vec::new();
        let mut current = String::new();
        for g in groups {
            let mut first = true;
            let mut piece = String::new();
            for t in &g.terms {
                let started = !current.is_empty() || !piece.is_empty();
                if started && current.len() + piece.len() + t.len() > PART_BYTES {
                    if !piece.is_empty() {
                        current.push_str(&g.wrap(&piece, first));
                        first = false;
                        piece.clear();
                    }
                    parts.push(std::mem::take(&mut current));
                }
                piece.push_str(t);
            }
            if !piece.is_empty() || first {
                current.push_str(&g.wrap(&piece, first));
            }
        }
        if !current.is_empty() {
            parts.push(current);
        }
        let mut body = String::new();
        let mut items = String::new();
        for (i, code) in parts.iter().enumerate() {
            let module = format!("__{prefix}_{}_{i}", part.function);
            let _ = writeln!(
                items,
                "#[doc(hidden)]\n#[allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, unused_imports, non_snake_case, unused_parens)]\nmod {module} {{\nuse super::{};\n#[inline(never)]\npub(super) fn run({}){} {{\n{}{code}{}}}\n}}",
                self.name,
                part.params,
                if part.returns_v { " -> f64" } else { "" },
                self.coefs.bindings(),
                if part.returns_v { "v\n" } else { "" },
            );
            if part.returns_v {
                let _ = writeln!(body, "v = {module}::run({});", part.args);
            } else {
                let _ = writeln!(body, "{module}::run({});", part.args);
            }
        }
        (body, items)
    }

    fn struct_decl(&self) -> String {
        format!(
            "/// The `{}` model, generated from its spec by model-gen.\n\
             pub struct {} {{ p: Vec<f64>, c: Vec<f64>, tb: Vec<Vec<f64>>, flat: Vec<f64>, m0: Vec<f64>, m_base: Vec<f64>, m_switched: Vec<(u64, Vec<(usize, f64)>)>, payloads: Vec<{}::model::TipPayload>, desc: {}::model::ModelDescription }}\n",
            self.model.name, self.name, self.rt, self.rt
        )
    }

    /// `description()`: what the model tells the runtime about itself, from the one
    /// description builder (`codegen::description`) the preview also uses.
    fn description_fn(&self) -> String {
        let rt = self.rt;
        format!(
            "\n    pub fn description() -> {rt}::model::ModelDescription {{\n        {}\n    }}\n",
            super::description::describe(self.model, self.lay).rust(rt)
        )
    }

    /// The constants, `description()`, `table_specs()`, the constructors and the constant
    /// mass groups.
    fn inherent_impl(
        &self,
        spec_path: Option<&str>,
        mass: &MassBodies,
        [payloads, gyrations]: [&str; 2],
    ) -> String {
        let (rt, name, lay) = (self.rt, self.name, self.lay);
        let field_counts: Vec<String> = lay.fields.iter().map(|f| f.2.to_string()).collect();
        let field_kinds: Vec<String> = lay
            .kinds
            .iter()
            .map(|k| format!("{rt}::model::FieldKind::{}", k.code()))
            .collect();
        let spec_src = match spec_path {
            Some(p) => format!("include_str!({})", rust_str(p)),
            None => "\"\"".into(),
        };
        let specs: Vec<String> = lay.tables.iter().map(spec_code).collect();
        let lens: Vec<String> = (0..lay.tables.len())
            .map(|k| lay.table_len(k).to_string())
            .collect();
        format!(
            r#"
#[allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, non_snake_case)]
impl {name} {{
    /// Number of coordinates (and speeds).
    pub const DIM: usize = {dim};
    /// Mode counts per field, in state order.
    pub const MODES: &'static [usize] = &[{field_counts}];
    /// Per field, its basis family (differential order and support, as the engine read them).
    pub const FIELD_KINDS: &'static [{rt}::model::FieldKind] = &[{field_kinds}];
    /// Whether the mass matrix is independent of the coordinates.
    pub const MASS_IS_CONSTANT: bool = {mconst};
    /// The spec this model was generated from (included so that editing it rebuilds).
    pub const SPEC: &'static str = {spec_src};
{effect_bits}{description}
    /// The modal constants, one per distinct table.
    pub fn table_specs() -> Vec<{rt}::modal::TableSpec> {{
        use {rt}::modal::{{Factor, Shape, TableSpec}};
        vec![{specs}]
    }}

    /// Build with parameter values in description order (see `description()`), the
    /// admissible functions of every field from `basis`.
    pub fn new(p: &[f64], basis: {rt}::model::Basis) -> Result<Self, {rt}::model::ModelError> {{
        let desc = Self::description();
        desc.validate(p)?;
        let lengths = desc.field_length_values(p);
        let payloads = Self::tip_payloads(p)?;
        let gyrations = Self::rotary_gyrations(p)?;
        let mut bases = Vec::new();
        for ((((n, kind), payload), gyration), length) in Self::MODES.iter().zip(Self::FIELD_KINDS).zip(&payloads).zip(&gyrations).zip(&lengths) {{
            bases.push(basis.build_field_rotary(*kind, *n, *length, *payload, *gyration)?);
        }}
        let refs: Vec<&dyn {rt}::modes::AdmissibleFunctions> = bases.iter().map(|b| b.as_ref() as &dyn {rt}::modes::AdmissibleFunctions).collect();
        {compute}
        Self::with_tables_for(p, tb, payloads)
    }}

    /// Per field, the tip body its basis is built for: the tip terms of the field's mass
    /// form, from the bodies attached at x = L.
    pub fn tip_payloads(p: &[f64]) -> Result<Vec<{rt}::model::TipPayload>, {rt}::model::ModelError> {{
        let desc = Self::description();
        desc.validate(p)?;
        let lengths = desc.field_length_values(p);
        Ok(vec![{payloads}])
    }}

    /// Per field, the section's radius of gyration over L its basis is built for (0: no
    /// rotary inertia), from the ∫φᵢ'φⱼ' and ∫φᵢφⱼ terms of the field's mass form.
    pub fn rotary_gyrations(p: &[f64]) -> Result<Vec<f64>, {rt}::model::ModelError> {{
        let desc = Self::description();
        desc.validate(p)?;
        let lengths = desc.field_length_values(p);
        Ok(vec![{gyrations}])
    }}

    /// Build from precomputed tables (in `table_specs()` order) on the bases `new` builds
    /// for these parameters (each field with its `tip_payloads`).
    pub fn with_tables(p: &[f64], tb: Vec<Vec<f64>>) -> Result<Self, {rt}::model::ModelError> {{
        Self::with_tables_for(p, tb, Self::tip_payloads(p)?)
    }}

    /// Build from tables computed on bases built for `payloads` (one per field), which
    /// may differ from these parameters' (an effect's parameters zeroed on the full
    /// model's basis); the validity monitor rebuilds the shapes from them.
    pub fn with_tables_for(p: &[f64], tb: Vec<Vec<f64>>, payloads: Vec<{rt}::model::TipPayload>) -> Result<Self, {rt}::model::ModelError> {{
        let desc = Self::description();
        desc.validate(p)?;
        {rt}::model::check_len("tip payloads", payloads.len(), Self::MODES.len())?;
        {rt}::model::check_len("tables", tb.len(), {ntables})?;
        const TABLE_LENS: [usize; {ntables}] = [{lens}];
        for (k, t) in tb.iter().enumerate() {{
            {rt}::model::check_len("table entries", t.len(), TABLE_LENS[k])?;
        }}
        {coefs}
        let flat: Vec<f64> = tb.iter().flatten().copied().collect();
        // The always-on group dense, the switched ones as their non-zero entries: an
        // effect off costs a copy and the other groups' entries, not a dense sum.
        let mut m_base = vec![0.0_f64; {dim2}];
        let mut m_switched = Vec::new();
        for (mask, g) in Self::constant_mass(&c, &flat)? {{
            if mask == 0 {{
                m_base = g;
            }} else {{
                let entries: Vec<(usize, f64)> = g.iter().copied().enumerate().filter(|e| e.1 != 0.0).collect();
                m_switched.push((mask, entries));
            }}
        }}
        let mut m0 = m_base.clone();
        Self::add_switched(&m_switched, u64::MAX, &mut m0);
        Ok(Self {{ p: p.to_vec(), c, tb, flat, m0, m_base, m_switched, payloads, desc }})
    }}

    /// The part of M that does not depend on the coordinates, one matrix per effect
    /// group (by mask).
    fn constant_mass(c: &[f64], flat: &[f64]) -> Result<Vec<(u64, Vec<f64>)>, {rt}::model::ModelError> {{
        let c: &[f64; {ncoef}] = {rt}::model::fixed("coefficients", c)?;
        let tb: &[f64; {nflat}] = {rt}::model::fixed("tables", flat)?;
        {bindings}
        let mut groups = Vec::new();
        {mass_const}
        Ok(groups)
    }}

    /// Add the switched constant groups whose effects are all on, in group order (the
    /// same order for every mask, so an effect off gives the bits of its parameters at 0).
    fn add_switched(groups: &[(u64, Vec<(usize, f64)>)], on: u64, m: &mut [f64]) {{
        for (mask, entries) in groups {{
            if on & mask == *mask {{
                for &(i, v) in entries {{
                    m[i] += v;
                }}
            }}
        }}
    }}

    /// The tables the model reads.
    pub fn tables(&self) -> &[Vec<f64>] {{
        &self.tb
    }}

    /// Whether every effect of `mask` is on in `on` (a group's test).
    #[inline(always)]
    const fn effects_on(on: u64, mask: u64) -> bool {{
        on & mask == mask
    }}
}}
"#,
            dim = lay.dim,
            field_counts = field_counts.join(", "),
            field_kinds = field_kinds.join(", "),
            mconst = lay.mass_is_constant(),
            description = self.description_fn(),
            specs = specs.join(",\n"),
            ntables = lay.tables.len(),
            lens = lens.join(", "),
            coefs = self.coefs.definitions(),
            bindings = self.coefs.bindings(),
            effect_bits = self.effects.declarations(self.model, lay),
            dim2 = lay.dim * lay.dim,
            ncoef = self.coefs.len(),
            nflat = lay.flat_len(),
            mass_const = mass.constant,
            payloads = payloads,
            compute = self.compute_tables_code(),
            gyrations = gyrations,
        )
    }

    /// `let tb = ...` in `new`: the validity monitor's tables on a quadrature of their own
    /// (`compute_tables` fits one rule to all it is given), so the model's own tables are
    /// bit for bit those of a build without them.
    fn compute_tables_code(&self) -> String {
        let rt = self.rt;
        if self.kept_tables == self.lay.tables.len() {
            return format!("let tb = {rt}::modal::compute_tables(&Self::table_specs(), &refs)?;");
        }
        format!(
            "let specs = Self::table_specs();
                     let mut tb = {rt}::modal::compute_tables(&specs[..{k}], &refs)?;
                     tb.extend({rt}::modal::compute_tables(&specs[{k}..], &refs)?);",
            k = self.kept_tables
        )
    }

    /// A parameter struct with the spec's names and defaults.
    fn params_struct(&self) -> String {
        let (rt, name) = (self.rt, self.name);
        let mut fields = String::new();
        let mut defaults = String::new();
        let mut to_vec = Vec::new();
        for p in &self.lay.params {
            let info = self.model.info(*p);
            let _ = writeln!(
                fields,
                "    /// {}\n    pub {}: f64,",
                doc_text(info.doc.as_deref().unwrap_or(&info.name)),
                info.name
            );
            let _ = writeln!(
                defaults,
                "            {}: {},",
                info.name,
                f64_lit(parameter_default(&info.kind))
            );
            to_vec.push(format!("self.{}", info.name));
        }
        format!(
            r#"
/// Parameters of [`{name}`], by the spec's names, defaulting to the spec's values.
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct {name}Params {{
{fields}}}

impl Default for {name}Params {{
    fn default() -> Self {{
        Self {{
{defaults}        }}
    }}
}}

impl {name}Params {{
    /// The values in the model's parameter order.
    pub fn to_vec(&self) -> Vec<f64> {{
        vec![{to_vec}]
    }}
}}

impl {name} {{
    /// Build from named parameters (validated against the spec's constraints).
    pub fn from_params(p: &{name}Params, basis: {rt}::model::Basis) -> Result<Self, {rt}::model::ModelError> {{
        Self::new(&p.to_vec(), basis)
    }}
}}
"#,
            to_vec = to_vec.join(", ")
        )
    }

    /// `FORCE_GROUPS` and `MASS_GROUPS`: the operation counts of each effect group.
    fn group_costs(&self) -> String {
        let (rt, name, lay) = (self.rt, self.name, self.lay);
        let mut groups = Vec::new();
        for (mask, ks) in group_by_mask(lay, false) {
            let mut ops = Ops::default();
            for k in &ks {
                ops += term_ops(lay, &lay.terms[*k]);
            }
            groups.push(self.group_cost(mask, &ops));
        }
        let mut mass_groups = Vec::new();
        for (mask, ks) in group_by_mask(lay, true) {
            let mut ops = Ops::default();
            for k in ks.iter().filter(|k| !lay.terms[**k].time.is_empty()) {
                ops += term_ops(lay, &lay.terms[*k]);
            }
            if ops != Ops::default() {
                mass_groups.push(self.group_cost(mask, &ops));
            }
        }
        format!(
            r#"
impl {name} {{
    /// Operations of each group of force terms (one per effect combination, gated by
    /// `on & mask == mask`), counted as written (model-gen's `codegen::ops::Ops`).
    pub const FORCE_GROUPS: &'static [{rt}::model::GroupCost] = &[{groups}];
    /// Operations of each group of coordinate-dependent mass terms (the constant part is
    /// formed once, at construction).
    pub const MASS_GROUPS: &'static [{rt}::model::GroupCost] = &[{mass_groups}];
}}
"#,
            groups = groups.join(",\n"),
            mass_groups = mass_groups.join(", ")
        )
    }

    /// How the parts of a split function take their arguments: the state as the function
    /// has bound it (`state`), the fixed-size coefficients and tables, then `out`.
    fn part(&self, function: &'static str, state: &str, out: &str, args: &'static str) -> Part {
        Part {
            function,
            params: format!(
                "{state}, c: &[f64; {nc}], tb: &[f64; {nf}], {out}",
                nc = self.coefs.len(),
                nf = self.lay.flat_len()
            ),
            args,
            returns_v: function == "potential_energy",
        }
    }

    fn forces_part(&self) -> Part {
        let (dim, nfrac) = (self.lay.dim, self.lay.frac_len());
        self.part(
            "forces",
            &format!("t: f64, q: &[f64; {dim}], u: &[f64; {dim}], inputs: &[f64], frac: &[f64; {nfrac}], on: u64"),
            &format!("f: &mut [f64; {dim}]"),
            "t, q, u, inputs, frac, on, c, tb, f",
        )
    }

    fn jacobians_part(&self) -> Part {
        self.part(
            "force_jacobians",
            "t: f64, q: &[f64], u: &[f64], inputs: &[f64], frac: &[f64], on: u64",
            "dfdq: &mut [f64], dfdu: &mut [f64], dfdfrac: &mut [f64]",
            "t, q, u, inputs, frac, on, c, tb, dfdq, dfdu, dfdfrac",
        )
    }

    /// The potential's parts take and return its running sum `v`.
    fn potential_part(&self) -> Part {
        self.part(
            "potential_energy",
            "q: &[f64], on: u64",
            "mut v: f64",
            "q, on, c, tb, v",
        )
    }

    /// The `let c` and `let tb` bindings every evaluating function starts with: the
    /// coefficients and the flat tables as fixed-size arrays, then each coefficient by
    /// its name.
    fn fixed_arrays(&self, c: &str, flat: &str) -> String {
        format!(
            "let c: &[f64; {ncoef}] = {rt}::model::fixed(\"coefficients\", {c})?;\n\
             let tb: &[f64; {nflat}] = {rt}::model::fixed(\"tables\", {flat})?;\n{bindings}",
            rt = self.rt,
            ncoef = self.coefs.len(),
            nflat = self.lay.flat_len(),
            bindings = self.coefs.bindings(),
        )
    }

    fn force_jacobians_fn(&self, body: &str) -> String {
        let (rt, lay) = (self.rt, self.lay);
        format!(
            r#"
    fn force_jacobians(&self, at: &{rt}::model::Point, jac: {rt}::model::Jacobians) -> Option<Result<(), {rt}::model::ModelError>> {{
        let {rt}::model::Point {{ t, q, u, inputs, frac, effects: on }} = *at;
        let {rt}::model::Jacobians {{ dfdq, dfdu, dfdfrac }} = jac;
        let checks = (|| {{
            {rt}::model::check_len("q", q.len(), {dim})?;
            {rt}::model::check_len("u", u.len(), {dim})?;
            {rt}::model::check_len("frac", frac.len(), {nfrac})?;
            {rt}::model::check_len("inputs", inputs.len(), {ninputs})?;
            {rt}::model::check_len("df/dq", dfdq.len(), {dim2})?;
            {rt}::model::check_len("df/du", dfdu.len(), {dim2})?;
            {rt}::model::check_len("df/dfrac", dfdfrac.len(), {nfrac2})
        }})();
        if let Err(e) = checks {{
            return Some(Err(e));
        }}
        let c: &[f64; {ncoef}] = match {rt}::model::fixed("coefficients", &self.c) {{ Ok(c) => c, Err(e) => return Some(Err(e)) }};
        let tb: &[f64; {nflat}] = match {rt}::model::fixed("tables", &self.flat) {{ Ok(t) => t, Err(e) => return Some(Err(e)) }};
        {bindings}
        for x in dfdq.iter_mut().chain(dfdu.iter_mut()).chain(dfdfrac.iter_mut()) {{
            *x = 0.0;
        }}
        {body}
        Some(Ok(()))
    }}
"#,
            dim = lay.dim,
            dim2 = lay.dim * lay.dim,
            nfrac = lay.frac_len(),
            nfrac2 = lay.dim * lay.frac_len(),
            ninputs = lay.inputs.len(),
            ncoef = self.coefs.len(),
            nflat = lay.flat_len(),
            bindings = self.coefs.bindings(),
        )
    }

    fn potential_energy_fn(&self, body: &str) -> String {
        format!(
            r#"
    fn potential_energy(&self, q: &[f64], on: u64) -> Result<f64, {rt}::model::ModelError> {{
        {rt}::model::check_len("q", q.len(), {dim})?;
        {fixed}
        let mut v = 0.0_f64;
        {body}
        Ok(v)
    }}
"#,
            rt = self.rt,
            dim = self.lay.dim,
            fixed = self.fixed_arrays("&self.c", "&self.flat"),
        )
    }

    /// `tip_value`: Σ φ_j(L) q_j of a field, from its tip table; `field_payloads`: the
    /// tip bodies the tables' bases were built for.
    fn tip_value_fn(&self) -> String {
        let lay = self.lay;
        let arms: Vec<String> = lay
            .fields
            .iter()
            .enumerate()
            .map(|(fi, (_, off, n))| {
                format!(
                    "{fi} => (0..{n}).map(|j| self.flat[{} + j] * q[{off} + j]).sum(),",
                    lay.table_offset(lay.tip_tables[fi])
                )
            })
            .collect();
        format!(
            r#"
    fn tip_value(&self, field: usize, q: &[f64]) -> f64 {{
        if q.len() != {dim} {{
            return f64::NAN;
        }}
        match field {{
            {arms}
            _ => f64::NAN,
        }}
    }}

    fn field_payloads(&self) -> Vec<{rt}::model::TipPayload> {{
        self.payloads.clone()
    }}

    fn field_kinds(&self) -> Vec<{rt}::model::FieldKind> {{
        Self::FIELD_KINDS.to_vec()
    }}

    fn field_gyrations(&self) -> Vec<f64> {{
        Self::rotary_gyrations(&self.p).unwrap_or_default()
    }}
"#,
            rt = self.rt,
            dim = lay.dim,
            arms = arms.join("\n"),
        )
    }

    /// The trait's accessors: description, constant-mass flag, group costs, parameters.
    fn accessor_fns(&self) -> String {
        let rt = self.rt;
        format!(
            r#"
    fn description(&self) -> &{rt}::model::ModelDescription {{
        &self.desc
    }}

    fn mass_is_constant(&self) -> bool {{
        Self::MASS_IS_CONSTANT
    }}

    fn force_groups(&self) -> &'static [{rt}::model::GroupCost] {{
        Self::FORCE_GROUPS
    }}

    fn mass_groups(&self) -> &'static [{rt}::model::GroupCost] {{
        Self::MASS_GROUPS
    }}

    fn parameters(&self) -> &[f64] {{
        &self.p
    }}
"#
        )
    }

    fn mass_fn(&self, mass: &MassBodies) -> String {
        let (rt, lay) = (self.rt, self.lay);
        format!(
            r#"
    fn mass(&self, q: &[f64], on: u64, m: &mut [f64]) -> Result<(), {rt}::model::ModelError> {{
        {rt}::model::check_len("q", q.len(), {dim})?;
        {rt}::model::check_len("mass matrix", m.len(), {dim2})?;
        let q: &[f64; {dim}] = {rt}::model::fixed("q", q)?;
        let m: &mut [f64; {dim2}] = {rt}::model::fixed_mut("mass matrix", m)?;
        {fixed}
        if Self::effects_on(on, {const_mask}) {{
            m.copy_from_slice(&self.m0);
        }} else {{
            m.copy_from_slice(&self.m_base);
            Self::add_switched(&self.m_switched, on, m);
        }}
        {body}
        Ok(())
    }}
"#,
            dim = lay.dim,
            dim2 = lay.dim * lay.dim,
            fixed = self.fixed_arrays("&self.c", "&self.flat"),
            const_mask = self.mask(mass.constant_mask),
            body = mass.varying,
        )
    }

    fn forces_fn(&self, body: &str) -> String {
        let rt = self.rt;
        format!(
            r#"
    fn forces(&self, at: &{rt}::model::Point, f: &mut [f64]) -> Result<(), {rt}::model::ModelError> {{
{prelude}
        {body}
        Ok(())
    }}
"#,
            prelude = self.forces_prelude(),
        )
    }

    /// The opening `forces` and `agent_forces` share: the point unpacked, every slice's
    /// length checked and fixed, the tables bound, `f` zeroed.
    pub(super) fn forces_prelude(&self) -> String {
        let (rt, lay) = (self.rt, self.lay);
        format!(
            r#"        let {rt}::model::Point {{ t, q, u, inputs, frac, effects: on }} = *at;
        {rt}::model::check_len("q", q.len(), {dim})?;
        {rt}::model::check_len("u", u.len(), {dim})?;
        {rt}::model::check_len("frac", frac.len(), {nfrac})?;
        {rt}::model::check_len("inputs", inputs.len(), {ninputs})?;
        {rt}::model::check_len("f", f.len(), {dim})?;
        let q: &[f64; {dim}] = {rt}::model::fixed("q", q)?;
        let u: &[f64; {dim}] = {rt}::model::fixed("u", u)?;
        let frac: &[f64; {nfrac}] = {rt}::model::fixed("frac", frac)?;
        let f: &mut [f64; {dim}] = {rt}::model::fixed_mut("f", f)?;
        {fixed}
        for x in f.iter_mut() {{
            *x = 0.0;
        }}"#,
            dim = lay.dim,
            nfrac = lay.frac_len(),
            ninputs = lay.inputs.len(),
            fixed = self.fixed_arrays("&self.c", "&self.flat"),
        )
    }

    /// `frac_products`, only for a model whose damping reads products (the others keep
    /// the trait's empty default, and their code stays as it was).
    fn frac_products_fn(&self) -> String {
        if self.lay.products.is_empty() {
            return String::new();
        }
        let list: Vec<String> = self
            .lay
            .products
            .iter()
            .map(|p| {
                let v: Vec<String> = p.iter().map(|i| i.to_string()).collect();
                format!("vec![{}]", v.join(", "))
            })
            .collect();
        format!(
            "
    fn frac_products(&self) -> Vec<Vec<usize>> {{
        vec![{}]
    }}
",
            list.join(", ")
        )
    }

    /// `impl Model`: the functions in the order the runtime's trait lists them;
    /// `step_loop`: those only the step loop reads (the agents' forces, M's blocks).
    fn model_impl(
        &self,
        mass: &MassBodies,
        forces: &str,
        jacobians: &str,
        potential: Option<&str>,
        pruned: &str,
        step_loop: &str,
    ) -> String {
        format!(
            r#"
#[allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, non_snake_case, unused_parens)]
impl {rt}::model::Model for {name} {{
{jacobians}
{potential}
{tip}
{pruned}
{accessors}
{mass}
{forces}{products}
{step_loop}
}}
"#,
            rt = self.rt,
            name = self.name,
            jacobians = self.force_jacobians_fn(jacobians),
            potential = potential
                .map(|b| self.potential_energy_fn(b))
                .unwrap_or_default(),
            tip = self.tip_value_fn(),
            accessors = self.accessor_fns(),
            mass = self.mass_fn(mass),
            forces = self.forces_fn(forces),
            products = self.frac_products_fn(),
        )
    }
}

/// A parameter's spec value (0 for a symbol that is not a parameter).
fn parameter_default(kind: &SymKind) -> f64 {
    match kind {
        SymKind::Parameter { value } => coef_f64(value),
        _ => 0.0,
    }
}

/// A position-only term with a sine or cosine: its potential has no closed form here.
fn is_static_trigonometric(t: &LaidTerm) -> bool {
    t.time
        .iter()
        .any(|f| matches!(f, TimeFactor::Sin(_) | TimeFactor::Cos(_)))
        && t.time.iter().all(|f| {
            !matches!(
                f,
                TimeFactor::Mode { dt: 1.., .. }
                    | TimeFactor::Coord { dt: 1.., .. }
                    | TimeFactor::Input { .. }
                    | TimeFactor::Frac { .. }
                    | TimeFactor::FracProduct(_)
            )
        })
}
