//! Emission: the reduced model as specialized Rust for one variant (mode counts per
//! field). Every term becomes a fixed loop nest over its mode indices with constant bounds
//! (the compiler unrolls and vectorizes them), parameter-dependent coefficients are
//! computed once at construction, each effect's terms sit behind one mask test, and the
//! modal constants are tables computed once per parameter set.

use crate::algebra::expr::{coef_f64, Atom, Expr, Sym};
use crate::codegen::discretize::{ModalModel, Row, Shape, TableFactor, TimeFactor};
use crate::codegen::layout::{err, layout, Column, LaidTerm, Layout, TableSpec, Variant};
use crate::codegen::ops::{term_ops, Ops};
use crate::mechanics::model::{Model, SymKind};
use crate::pipeline::Derivation;
use crate::syntax::diagnostic::Diagnostic;
use std::collections::BTreeMap;
use std::fmt::Write;

// --------------------------------------------------------------------------- code

fn f64_lit(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        format!("{s}_f64")
    } else {
        format!("{s}.0_f64")
    }
}

/// A parameter-only expression as Rust, reading parameter k as `p[k]`.
fn param_expr(lay: &Layout, e: &Expr) -> Result<String, Diagnostic> {
    if e.is_zero() {
        return Ok("0.0_f64".into());
    }
    let mut parts = Vec::new();
    for (m, c) in &e.terms {
        let mut s = f64_lit(coef_f64(c));
        for (a, p) in &m.0 {
            match a {
                Atom::Const(sym) => {
                    let k = lay
                        .params
                        .iter()
                        .position(|x| x == sym)
                        .ok_or_else(|| err("unknown parameter"))?;
                    s.push_str(&if *p == 1 {
                        format!(" * p[{k}]")
                    } else {
                        format!(" * p[{k}].powi({p})")
                    });
                }
                Atom::Marker(_) => {}
                _ => return Err(err("a coefficient depends on more than parameters")),
            }
        }
        parts.push(format!("({s})"));
    }
    Ok(parts.join(" + "))
}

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

/// The loop nest of one term, adding into `f` (or `m` for mass terms).
fn term_code(lay: &Layout, k: usize, t: &LaidTerm, model: &Model) -> Result<String, Diagnostic> {
    let mut outer = vec![format!("c[{k}]")];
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
    k: usize,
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
                        let mut other = vec![format!("c[{k}]"), table_access(lay, t)];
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
        let mut factors = vec![format!("c[{k}]"), table_access(lay, t)];
        for (p2, g) in t.time.iter().enumerate() {
            if p2 != pos {
                factors.push(time_code(lay, g, model)?.1);
            }
        }
        let body = format!(
            "{target}[({row}) * {} + {col}] += {};",
            lay.dim,
            factors.join(" * ")
        );
        let _ = writeln!(s, "{{\n{}}}", slot_loops(lay, t, 0, &body));
    }
    Ok(s)
}

/// Potential of a position-only polynomial term of degree k: -(1/(k+1)) q_row * term.
fn potential_code(
    lay: &Layout,
    k: usize,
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
    let mut factors = vec![format!("c[{k}]"), table_access(lay, t)];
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

/// Per effect bit, the coordinates every one of its terms involves (in its row, its
/// factors or its acceleration column): the effect does nothing without them, so a scene
/// that removes one of them while the effect is on asks for something that cannot hold.
/// (Coordinates inside sin/cos arguments are not counted: the set may be smaller than
/// the truth, never larger.)
pub fn effect_needs(lay: &Layout) -> Vec<Vec<Sym>> {
    let coord_at = |offset: usize| lay.coords.iter().find(|c| c.1 == offset).map(|c| c.0);
    let involved = |t: &LaidTerm| -> std::collections::BTreeSet<Sym> {
        let mut s = std::collections::BTreeSet::new();
        match t.row {
            Row::Coord(c) | Row::Field(c) => {
                s.insert(c);
            }
        }
        for f in &t.time {
            match f {
                TimeFactor::Mode { field, .. } | TimeFactor::Frac { field, .. } => {
                    s.insert(*field);
                }
                TimeFactor::Coord { sym, .. } => {
                    s.insert(*sym);
                }
                _ => {}
            }
        }
        match t.accel {
            Some(Column::Coord(o)) => s.extend(coord_at(o)),
            Some(Column::Mode { field, .. }) => {
                s.insert(lay.fields[field].0);
            }
            None => {}
        }
        s
    };
    (0..lay.effects.len())
        .map(|b| {
            let mut common: Option<std::collections::BTreeSet<Sym>> = None;
            for t in lay.terms.iter().filter(|t| t.mask & (1 << b) != 0) {
                let s = involved(t);
                common = Some(match common {
                    None => s,
                    Some(c) => c.intersection(&s).copied().collect(),
                });
            }
            common.map(|c| c.into_iter().collect()).unwrap_or_default()
        })
        .collect()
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

fn rust_str(s: &str) -> String {
    format!("{s:?}")
}

/// Rust source of the model type `name` for one variant. `spec_path` is included with
/// `include_str!` so that editing the spec rebuilds.
pub fn emit(
    dv: &Derivation,
    mm: &ModalModel,
    variant: &Variant,
    name: &str,
    spec_path: Option<&str>,
) -> Result<String, Diagnostic> {
    let model = &dv.model;
    let lay = layout(model, mm, variant)?;
    let rt = "::model_runtime";
    let mut s = String::new();
    let _ = writeln!(
        s,
        "/// The `{}` model, generated from its spec by model-gen.",
        model.name
    );
    let _ = writeln!(s, "pub struct {name} {{ p: Vec<f64>, c: Vec<f64>, tb: Vec<Vec<f64>>, flat: Vec<f64>, m0: Vec<f64>, m_base: Vec<f64>, m_switched: Vec<(u64, Vec<(usize, f64)>)>, desc: {rt}::model::ModelDescription }}");
    // Description.
    let mut coords = String::new();
    for (c, o) in &lay.coords {
        let _ = write!(
            coords,
            "{rt}::model::CoordinateDesc {{ name: {}, count: 1, offset: {o}, is_field: false }},",
            rust_str(model.name(*c))
        );
    }
    for (f, o, n) in &lay.fields {
        let _ = write!(
            coords,
            "{rt}::model::CoordinateDesc {{ name: {}, count: {n}, offset: {o}, is_field: true }},",
            rust_str(model.name(*f))
        );
    }
    let length = model.domain.as_ref().and_then(|d| {
        match d.hi.terms.keys().next().map(|m| m.0.as_slice()) {
            Some([(Atom::Const(s), 1)]) => lay.params.iter().position(|p| p == s),
            _ => None,
        }
    });
    let alpha = model
        .damping
        .as_ref()
        .and_then(|d| lay.params.iter().position(|p| *p == d.alpha));
    let mut params = String::new();
    for (k, p) in lay.params.iter().enumerate() {
        let info = model.info(*p);
        let value = match &info.kind {
            SymKind::Parameter { value } => coef_f64(value),
            _ => 0.0,
        };
        let cons = if Some(k) == length {
            "Positive"
        } else if Some(k) == alpha {
            "UnitInterval"
        } else {
            "NonNegative"
        };
        let _ = write!(
            params,
            "{rt}::model::ParameterDesc {{ name: {}, default: {}, constraint: {rt}::model::Constraint::{cons}, doc: {} }},",
            rust_str(&info.name),
            f64_lit(value),
            rust_str(info.doc.as_deref().unwrap_or(""))
        );
    }
    let inputs: Vec<String> = lay
        .inputs
        .iter()
        .map(|i| rust_str(model.name(*i)))
        .collect();
    let mut effects = String::new();
    let needs = effect_needs(&lay);
    for e in &model.effects {
        let carries: Vec<String> = e.carries.iter().map(|c| rust_str(model.name(*c))).collect();
        let needed: Vec<String> = lay
            .effects
            .iter()
            .position(|x| *x == e.sym)
            .map(|b| {
                needs[b]
                    .iter()
                    .filter(|c| !e.carries.contains(c))
                    .map(|c| rust_str(model.name(*c)))
                    .collect()
            })
            .unwrap_or_default();
        let _ = write!(
            effects,
            "{rt}::model::EffectDesc {{ name: {}, doc: {}, carries: vec![{}], needs: vec![{}] }},",
            rust_str(model.name(e.sym)),
            rust_str(e.doc.as_deref().unwrap_or("")),
            carries.join(", "),
            needed.join(", ")
        );
    }
    let opt = |o: Option<usize>| o.map(|k| format!("Some({k})")).unwrap_or("None".into());
    let bounds = super::validity::deflection_bounds(model, &lay.fields);
    let specs: Vec<String> = lay.tables.iter().map(spec_code).collect();
    let coefs: Vec<String> = lay
        .terms
        .iter()
        .map(|t| param_expr(&lay, &t.coef))
        .collect::<Result<_, _>>()?;
    let field_counts: String = lay
        .fields
        .iter()
        .map(|f| f.2.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    // The constant part of M is formed once, at construction; only the terms that depend
    // on the coordinates are evaluated per call.
    // Both parts are switched by the effects like the forces: the constant part is formed
    // per effect group at construction (summed in group order, so a group switched off
    // gives the same bits as its parameters set to zero), the rest sits behind mask tests.
    let mut mass_body = String::new();
    let mut mass_const = String::new();
    let mut const_mask = 0u64;
    for (mask, ks) in group_by_mask(&lay, true) {
        let (constant, varying): (Vec<usize>, Vec<usize>) =
            ks.into_iter().partition(|k| lay.terms[*k].time.is_empty());
        if !constant.is_empty() {
            const_mask |= mask;
            let _ = writeln!(
                mass_const,
                "{{\nlet mut m = vec![0.0_f64; {}];",
                lay.dim * lay.dim
            );
            for k in constant {
                mass_const.push_str(&term_code(&lay, k, &lay.terms[k], model)?);
            }
            let _ = writeln!(mass_const, "groups.push(({mask:#x}_u64, m));\n}}");
        }
        if !varying.is_empty() {
            if mask == 0 {
                mass_body.push_str("{\n");
            } else {
                let _ = writeln!(mass_body, "if on & {mask:#x} == {mask:#x} {{");
            }
            for k in varying {
                mass_body.push_str(&term_code(&lay, k, &lay.terms[k], model)?);
            }
            mass_body.push_str("}\n");
        }
    }
    let length_code = match length {
        Some(k) => format!("p[{k}]"),
        None => "1.0_f64".into(),
    };
    let _ = writeln!(
        s,
        r#"
#[allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, non_snake_case)]
impl {name} {{
    /// Number of coordinates (and speeds).
    pub const DIM: usize = {dim};
    /// Mode counts per field, in state order.
    pub const MODES: &'static [usize] = &[{field_counts}];
    /// Whether the mass matrix is independent of the coordinates.
    pub const MASS_IS_CONSTANT: bool = {mconst};
    /// The spec this model was generated from (included so that editing it rebuilds).
    pub const SPEC: &'static str = {spec_src};

    pub fn description() -> {rt}::model::ModelDescription {{
        {rt}::model::ModelDescription {{
            name: {mname},
            coordinates: vec![{coords}],
            parameters: vec![{params}],
            inputs: vec![{inputs}],
            effects: vec![{effects}],
            length_parameter: {lenp},
            alpha_parameter: {alphap},
            deflection_bounds: vec![{bounds}],
        }}
    }}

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
        let length = {length_code};
        let mut bases = Vec::new();
        for n in Self::MODES {{
            bases.push(basis.build(*n, length)?);
        }}
        let refs: Vec<&dyn {rt}::modes::AdmissibleFunctions> = bases.iter().map(|b| b.as_ref() as &dyn {rt}::modes::AdmissibleFunctions).collect();
        let tb = {rt}::modal::compute_tables(&Self::table_specs(), &refs)?;
        Self::with_tables(p, tb)
    }}

    /// Per field, the tip body its basis is built for: the tip terms of the field's mass
    /// form, from the bodies attached at x = L.
    pub fn tip_payloads(p: &[f64]) -> Result<Vec<{rt}::model::TipPayload>, {rt}::model::ModelError> {{
        Self::description().validate(p)?;
        let length = {length_code};
        Ok(vec![{payloads}])
    }}

    /// Build from precomputed tables (in `table_specs()` order).
    pub fn with_tables(p: &[f64], tb: Vec<Vec<f64>>) -> Result<Self, {rt}::model::ModelError> {{
        let desc = Self::description();
        desc.validate(p)?;
        {rt}::model::check_len("tables", tb.len(), {ntables})?;
        const TABLE_LENS: [usize; {ntables}] = [{lens}];
        for (k, t) in tb.iter().enumerate() {{
            {rt}::model::check_len("table entries", t.len(), TABLE_LENS[k])?;
        }}
        let c = vec![{coefs}];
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
        Ok(Self {{ p: p.to_vec(), c, tb, flat, m0, m_base, m_switched, desc }})
    }}

    /// The part of M that does not depend on the coordinates, one matrix per effect
    /// group (by mask).
    fn constant_mass(c: &[f64], flat: &[f64]) -> Result<Vec<(u64, Vec<f64>)>, {rt}::model::ModelError> {{
        let c: &[f64; {ncoef}] = {rt}::model::fixed("coefficients", c)?;
        let tb: &[f64; {nflat}] = {rt}::model::fixed("tables", flat)?;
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
}}
"#,
        dim = lay.dim,
        mconst = lay.mass_is_constant(),
        spec_src = match spec_path {
            Some(p) => format!("include_str!({})", rust_str(p)),
            None => "\"\"".into(),
        },
        mname = rust_str(&model.name),
        lenp = opt(length),
        alphap = opt(alpha),
        specs = specs.join(",\n"),
        coefs = coefs.join(",\n"),
        payloads = super::tip::payloads_code(&lay.mass_forms, rt, |e| param_expr(&lay, e))?,
        ntables = lay.tables.len(),
        inputs = inputs.join(", "),
        lens = (0..lay.tables.len())
            .map(|k| lay.table_len(k).to_string())
            .collect::<Vec<_>>()
            .join(", "),
        ncoef = lay.terms.len(),
        nflat = lay.flat_len(),
        dim2 = lay.dim * lay.dim,
    );

    // A parameter struct with the spec's names and defaults.
    {
        let mut fields = String::new();
        let mut defaults = String::new();
        let mut to_vec = Vec::new();
        for p in &lay.params {
            let info = model.info(*p);
            let value = match &info.kind {
                SymKind::Parameter { value } => coef_f64(value),
                _ => 0.0,
            };
            let _ = writeln!(
                fields,
                "    /// {}\n    pub {}: f64,",
                info.doc.as_deref().unwrap_or(&info.name),
                info.name
            );
            let _ = writeln!(defaults, "            {}: {},", info.name, f64_lit(value));
            to_vec.push(format!("self.{}", info.name));
        }
        let _ = writeln!(
            s,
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
        );
    }
    // Mass and forces.
    let mut force_body = String::new();
    let mut groups = Vec::new();
    // In model-runtime's own unit-test build only (`cfg(test)` is judged where `#[model]`
    // expands), each group reports that it is entered: the proof that switched-off groups
    // are never evaluated. No other build carries the call.
    let counter = |function: &str, mask: u64| {
        format!(
            "#[cfg(test)]\n{rt}::model::eval_counters::enter({}, {}, {mask:#x});\n",
            rust_str(name),
            rust_str(function)
        )
    };
    for (mask, ks) in group_by_mask(&lay, false) {
        let mut ops = Ops::default();
        for k in &ks {
            ops += term_ops(&lay, &lay.terms[*k]);
        }
        groups.push(format!(
            "{rt}::model::GroupCost {{ mask: {mask:#x}, ops: {} }}",
            ops.code(rt)
        ));
        if mask == 0 {
            force_body.push_str("{\n");
        } else {
            let names: Vec<&str> = (0..lay.effects.len())
                .filter(|b| mask & (1 << b) != 0)
                .map(|b| model.name(lay.effects[b]))
                .collect();
            let _ = writeln!(
                force_body,
                "// {}\nif on & {mask:#x} == {mask:#x} {{",
                names.join(" + ")
            );
        }
        force_body.push_str(&counter("forces", mask));
        for k in ks {
            force_body.push_str(&term_code(&lay, k, &lay.terms[k], model)?);
        }
        force_body.push_str("}\n");
    }
    let mut jac_body = String::new();
    let mut pot_body = String::new();
    let mut potential_ok = true;
    for (mask, ks) in group_by_mask(&lay, false) {
        let open = if mask == 0 {
            "{\n".to_string()
        } else {
            format!("if on & {mask:#x} == {mask:#x} {{\n")
        };
        jac_body.push_str(&open);
        jac_body.push_str(&counter("force_jacobians", mask));
        pot_body.push_str(&open);
        for k in ks {
            jac_body.push_str(&jacobian_code(&lay, k, &lay.terms[k], model)?);
            let t = &lay.terms[k];
            if t.time
                .iter()
                .any(|f| matches!(f, TimeFactor::Sin(_) | TimeFactor::Cos(_)))
                && t.time.iter().all(|f| {
                    !matches!(
                        f,
                        TimeFactor::Mode { dt: 1.., .. }
                            | TimeFactor::Coord { dt: 1.., .. }
                            | TimeFactor::Input { .. }
                            | TimeFactor::Frac { .. }
                    )
                })
            {
                potential_ok = false;
            }
            if let Some(code) = potential_code(&lay, k, t, model)? {
                pot_body.push_str(&code);
            }
        }
        jac_body.push_str("}\n");
        pot_body.push_str("}\n");
    }
    let mut mass_groups = Vec::new();
    for (mask, ks) in group_by_mask(&lay, true) {
        let mut ops = Ops::default();
        for k in ks.iter().filter(|k| !lay.terms[**k].time.is_empty()) {
            ops += term_ops(&lay, &lay.terms[*k]);
        }
        if ops != Ops::default() {
            mass_groups.push(format!(
                "{rt}::model::GroupCost {{ mask: {mask:#x}, ops: {} }}",
                ops.code(rt)
            ));
        }
    }
    let _ = writeln!(
        s,
        r#"
impl {name} {{
    /// Operations of each group of force terms (one per effect combination, gated by
    /// `on & mask == mask`), counted as written (model-gen's `emit::Ops`).
    pub const FORCE_GROUPS: &'static [{rt}::model::GroupCost] = &[{groups}];
    /// Operations of each group of coordinate-dependent mass terms (the constant part is
    /// formed once, at construction).
    pub const MASS_GROUPS: &'static [{rt}::model::GroupCost] = &[{mass_groups}];
}}
"#,
        groups = groups.join(",\n"),
        mass_groups = mass_groups.join(", ")
    );
    let tip_arms: String = lay
        .fields
        .iter()
        .enumerate()
        .map(|(fi, (_, off, n))| {
            format!(
                "{fi} => (0..{n}).map(|j| self.flat[{} + j] * q[{off} + j]).sum(),",
                lay.table_offset(lay.tip_tables[fi])
            )
        })
        .collect::<Vec<_>>()
        .join("\n");
    let potential_fn = if potential_ok {
        format!(
            r#"fn potential_energy(&self, q: &[f64], on: u64) -> Result<f64, {rt}::model::ModelError> {{
        {rt}::model::check_len("q", q.len(), {dim})?;
        let c: &[f64; {ncoef}] = {rt}::model::fixed("coefficients", &self.c)?;
        let tb: &[f64; {nflat}] = {rt}::model::fixed("tables", &self.flat)?;
        let mut v = 0.0_f64;
        {pot_body}
        Ok(v)
    }}"#,
            dim = lay.dim,
            ncoef = lay.terms.len(),
            nflat = lay.flat_len(),
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        r#"
#[allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, non_snake_case, unused_parens)]
impl {rt}::model::Model for {name} {{
    fn force_jacobians(&self, t: f64, q: &[f64], u: &[f64], inputs: &[f64], frac: &[f64], on: u64, dfdq: &mut [f64], dfdu: &mut [f64], dfdfrac: &mut [f64]) -> Option<Result<(), {rt}::model::ModelError>> {{
        let checks = (|| {{
            {rt}::model::check_len("q", q.len(), {dim})?;
            {rt}::model::check_len("u", u.len(), {dim})?;
            {rt}::model::check_len("frac", frac.len(), {dim})?;
            {rt}::model::check_len("inputs", inputs.len(), {ninputs})?;
            {rt}::model::check_len("df/dq", dfdq.len(), {dim2})?;
            {rt}::model::check_len("df/du", dfdu.len(), {dim2})?;
            {rt}::model::check_len("df/dfrac", dfdfrac.len(), {dim2})
        }})();
        if let Err(e) = checks {{
            return Some(Err(e));
        }}
        let c: &[f64; {ncoef}] = match {rt}::model::fixed("coefficients", &self.c) {{ Ok(c) => c, Err(e) => return Some(Err(e)) }};
        let tb: &[f64; {nflat}] = match {rt}::model::fixed("tables", &self.flat) {{ Ok(t) => t, Err(e) => return Some(Err(e)) }};
        for x in dfdq.iter_mut().chain(dfdu.iter_mut()).chain(dfdfrac.iter_mut()) {{
            *x = 0.0;
        }}
        {jac_body}
        Some(Ok(()))
    }}

    {potential_fn}

    fn tip_value(&self, field: usize, q: &[f64]) -> f64 {{
        if q.len() != {dim} {{
            return f64::NAN;
        }}
        match field {{
            {tip_arms}
            _ => f64::NAN,
        }}
    }}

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

    fn mass(&self, q: &[f64], on: u64, m: &mut [f64]) -> Result<(), {rt}::model::ModelError> {{
        {rt}::model::check_len("q", q.len(), {dim})?;
        {rt}::model::check_len("mass matrix", m.len(), {dim2})?;
        let q: &[f64; {dim}] = {rt}::model::fixed("q", q)?;
        let m: &mut [f64; {dim2}] = {rt}::model::fixed_mut("mass matrix", m)?;
        let c: &[f64; {ncoef}] = {rt}::model::fixed("coefficients", &self.c)?;
        let tb: &[f64; {nflat}] = {rt}::model::fixed("tables", &self.flat)?;
        if on & {const_mask:#x} == {const_mask:#x} {{
            m.copy_from_slice(&self.m0);
        }} else {{
            m.copy_from_slice(&self.m_base);
            Self::add_switched(&self.m_switched, on, m);
        }}
        {mass_body}
        Ok(())
    }}

    fn forces(&self, t: f64, q: &[f64], u: &[f64], inputs: &[f64], frac: &[f64], on: u64, f: &mut [f64]) -> Result<(), {rt}::model::ModelError> {{
        {rt}::model::check_len("q", q.len(), {dim})?;
        {rt}::model::check_len("u", u.len(), {dim})?;
        {rt}::model::check_len("frac", frac.len(), {dim})?;
        {rt}::model::check_len("inputs", inputs.len(), {ninputs})?;
        {rt}::model::check_len("f", f.len(), {dim})?;
        let q: &[f64; {dim}] = {rt}::model::fixed("q", q)?;
        let u: &[f64; {dim}] = {rt}::model::fixed("u", u)?;
        let frac: &[f64; {dim}] = {rt}::model::fixed("frac", frac)?;
        let f: &mut [f64; {dim}] = {rt}::model::fixed_mut("f", f)?;
        let c: &[f64; {ncoef}] = {rt}::model::fixed("coefficients", &self.c)?;
        let tb: &[f64; {nflat}] = {rt}::model::fixed("tables", &self.flat)?;
        for x in f.iter_mut() {{
            *x = 0.0;
        }}
        {force_body}
        Ok(())
    }}
}}
"#,
        dim = lay.dim,
        dim2 = lay.dim * lay.dim,
        ninputs = lay.inputs.len(),
        ncoef = lay.terms.len(),
        nflat = lay.flat_len(),
    );
    Ok(s)
}
