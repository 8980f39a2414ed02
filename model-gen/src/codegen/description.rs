//! The model's description (coordinates, parameters with their constraints, inputs,
//! effects, lengths, the ordering's deflection bounds), built once from the layout. The
//! emitter writes it as the generated type's `description()` literal; the preview turns it
//! into the runtime's `ModelDescription` field by field. One builder, so that a compiled
//! model and its preview cannot describe one spec differently (the way serde_derive builds
//! one `internals::ast` for both of its back ends). The engine depends on model-core's
//! `kinds` only (the rest would put nalgebra into every build script's host compile), so
//! the structs here mirror model-core's; the enums are model-core's own.

use super::discretize::{Row, TimeFactor};
use super::layout::{Column, LaidTerm, Layout};
use super::rust_text::{f64_lit, rust_str};
use crate::algebra::expr::{coef_f64, Atom, Domain, Sym};
use crate::mechanics::model::{Model, SymKind};

/// What a parameter's value must satisfy: model-core's `model::Constraint` itself.
pub use model_core::kinds::Constraint;

#[derive(Clone, Debug, PartialEq)]
pub struct Coordinate {
    pub name: String,
    /// 1 for an ODE coordinate, the mode count for a field.
    pub count: usize,
    pub offset: usize,
    pub is_field: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub default: f64,
    pub constraint: Constraint,
    pub doc: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Effect {
    pub name: String,
    pub doc: String,
    /// Symbols the effect's own terms carry.
    pub carries: Vec<String>,
    /// Symbols its terms also need from other effects.
    pub needs: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Description {
    pub name: String,
    pub coordinates: Vec<Coordinate>,
    pub parameters: Vec<Parameter>,
    pub inputs: Vec<String>,
    pub effects: Vec<Effect>,
    /// The parameter that is the first domain's length.
    pub length_parameter: Option<usize>,
    /// Per field with modes, the parameter that is its domain's length.
    pub field_lengths: Vec<Option<usize>>,
    /// The fractional damping's order.
    pub alpha_parameter: Option<usize>,
    /// Per field, the ordering's bound on max |field| / length, for the validity monitor:
    /// epsilon^(order of the field - order of its domain's variable). The spec's Table 1
    /// orders (`field v(x) order 1`, `domain x in 0 .. L order 0`, `epsilon = 0.1`) state
    /// it; a spec without a domain compares the field with 1.
    pub deflection_bounds: Vec<(String, f64)>,
}

/// The index of the parameter that is a domain's upper end, if it is one.
fn domain_length(lay: &Layout, d: &Domain) -> Option<usize> {
    match d.hi.terms.keys().next().map(|m| m.0.as_slice()) {
        Some([(Atom::Const(s), 1)]) => lay.params.iter().position(|p| p == s),
        _ => None,
    }
}

/// The description of `model` in the layout of one variant.
pub fn describe(model: &Model, lay: &Layout) -> Description {
    let name = |s| model.name(s).to_string();
    let mut coordinates: Vec<Coordinate> = lay
        .coords
        .iter()
        .map(|(c, o)| Coordinate {
            name: name(*c),
            count: 1,
            offset: *o,
            is_field: false,
        })
        .collect();
    coordinates.extend(lay.fields.iter().map(|(f, o, n)| Coordinate {
        name: name(*f),
        count: *n,
        offset: *o,
        is_field: true,
    }));
    let lengths: Vec<Option<usize>> = model
        .domains
        .iter()
        .map(|d| domain_length(lay, d))
        .collect();
    let alpha_parameter = model
        .damping
        .as_ref()
        .and_then(|d| lay.params.iter().position(|p| *p == d.alpha));
    let parameters = lay
        .params
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let info = model.info(*p);
            Parameter {
                name: info.name.clone(),
                default: match &info.kind {
                    SymKind::Parameter { value } => coef_f64(value),
                    _ => 0.0,
                },
                constraint: if lengths.contains(&Some(k)) {
                    Constraint::Positive
                } else if Some(k) == alpha_parameter {
                    Constraint::UnitInterval
                } else {
                    Constraint::NonNegative
                },
                doc: info.doc.clone().unwrap_or_default(),
            }
        })
        .collect();
    let needs = effect_needs(lay);
    let effects = model
        .effects
        .iter()
        .map(|e| Effect {
            name: name(e.sym),
            doc: e.doc.clone().unwrap_or_default(),
            carries: e.carries.iter().map(|c| name(*c)).collect(),
            needs: lay
                .effects
                .iter()
                .position(|x| *x == e.sym)
                .map(|b| {
                    needs[b]
                        .iter()
                        .filter(|c| !e.carries.contains(c))
                        .map(|c| name(*c))
                        .collect()
                })
                .unwrap_or_default(),
        })
        .collect();
    Description {
        name: model.name.clone(),
        coordinates,
        parameters,
        inputs: lay.inputs.iter().map(|i| name(*i)).collect(),
        effects,
        length_parameter: model.domains.first().and_then(|d| domain_length(lay, d)),
        field_lengths: lay
            .fields
            .iter()
            .map(|(f, _, _)| model.domain_of(*f).and_then(|d| domain_length(lay, d)))
            .collect(),
        alpha_parameter,
        deflection_bounds: lay
            .fields
            .iter()
            .map(|(f, _, _)| {
                let x_order = model.domain_of(*f).map_or(0, |d| model.info(d.var).order);
                (name(*f), model.epsilon.powi(model.info(*f).order - x_order))
            })
            .collect(),
    }
}

impl Description {
    /// The description as a Rust expression of the runtime's `model::ModelDescription`
    /// (`rt` is the path generated code names the runtime by). Lists are `Vec::from([..])`,
    /// not `vec![..]`, so that prettyplease (`model-gen expand`) formats them: it leaves a
    /// macro's tokens as they come.
    pub fn rust(&self, rt: &str) -> String {
        let opt = |o: Option<usize>| o.map(|k| format!("Some({k})")).unwrap_or("None".into());
        let list = |items: Vec<String>| items.join(", ");
        let coordinates = list(
            self.coordinates
                .iter()
                .map(|c| {
                    format!(
                        "{rt}::model::CoordinateDesc {{ name: {}, count: {}, offset: {}, is_field: {} }}",
                        rust_str(&c.name),
                        c.count,
                        c.offset,
                        c.is_field
                    )
                })
                .collect(),
        );
        let parameters = list(
            self.parameters
                .iter()
                .map(|p| {
                    format!(
                        "{rt}::model::ParameterDesc {{ name: {}, default: {}, constraint: {rt}::model::Constraint::{}, doc: {} }}",
                        rust_str(&p.name),
                        f64_lit(p.default),
                        p.constraint.code(),
                        rust_str(&p.doc)
                    )
                })
                .collect(),
        );
        let strings = |v: &[String]| list(v.iter().map(|s| rust_str(s)).collect());
        let effects = list(
            self.effects
                .iter()
                .map(|e| {
                    format!(
                        "{rt}::model::EffectDesc {{ name: {}, doc: {}, carries: Vec::from([{}]), needs: Vec::from([{}]) }}",
                        rust_str(&e.name),
                        rust_str(&e.doc),
                        strings(&e.carries),
                        strings(&e.needs)
                    )
                })
                .collect(),
        );
        let bounds = list(
            self.deflection_bounds
                .iter()
                .map(|(f, b)| format!("({}, {b:?}_f64)", rust_str(f)))
                .collect(),
        );
        format!(
            "{rt}::model::ModelDescription {{\n    name: {},\n    coordinates: Vec::from([{coordinates}]),\n    parameters: Vec::from([{parameters}]),\n    inputs: Vec::from([{}]),\n    effects: Vec::from([{effects}]),\n    length_parameter: {},\n    field_lengths: Vec::from([{}]),\n    alpha_parameter: {},\n    deflection_bounds: Vec::from([{bounds}]),\n}}",
            rust_str(&self.name),
            strings(&self.inputs),
            opt(self.length_parameter),
            list(self.field_lengths.iter().map(|o| opt(*o)).collect()),
            opt(self.alpha_parameter),
        )
    }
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
                TimeFactor::FracProduct(v) => s.extend(v.iter().map(|x| x.1)),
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
