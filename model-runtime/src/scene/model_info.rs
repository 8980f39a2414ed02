//! What the scene parser needs to know about a compiled model.
//!
//! The model layer fills this in at run time; the scene layer only validates names,
//! values and array lengths against it, so it never depends on generated code.

use std::collections::BTreeMap;

use serde::Serialize;

/// A parameter as the generated model describes it: the one description from the model to
/// the scene (name, default, constraint, doc).
pub use crate::model::{Constraint, ParameterDesc};

/// A compiled model as the scene layer sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelInfo {
    pub name: String,
    /// The mode-count combinations compiled into the binary.
    pub variants: Vec<Variant>,
    #[serde(serialize_with = "serialize_parameters")]
    pub parameters: Vec<ParameterDesc>,
    pub coordinates: Vec<CoordInfo>,
    /// Input names, e.g. `T` (hub torque), `F` (base force).
    pub inputs: Vec<String>,
    /// Effect groups that a scene may switch off, e.g. `gravity`.
    pub effects: Vec<String>,
    /// What switching effects off may contradict: the coordinates each effect removes
    /// when off, and those it needs when on (by effect name; effects with neither may be
    /// left out).
    pub effect_links: Vec<EffectLinks>,
    /// Set for a model declared in specs/ whose crate this build leaves out: how to
    /// compile it. Such a model has nothing else to validate a scene against.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_compiled: Option<String>,
}

/// The coordinates an effect carries (removed when it is off) and needs (every one of its
/// terms involves them).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct EffectLinks {
    pub effect: String,
    pub carries: Vec<String>,
    pub needs: Vec<String>,
}

/// One compiled mode-count combination, e.g. `{ v = 4, w = 4 }`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Variant {
    /// Field name → number of assumed modes.
    pub modes: BTreeMap<String, usize>,
}

/// The parameters as JSON objects `{name, default, constraint, doc}` (model-core has no
/// serde).
fn serialize_parameters<S: serde::Serializer>(
    parameters: &[ParameterDesc],
    s: S,
) -> Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct Parameter<'a> {
        name: &'a str,
        default: f64,
        constraint: String,
        doc: &'a str,
    }
    s.collect_seq(parameters.iter().map(|p| Parameter {
        name: p.name,
        default: p.default,
        constraint: format!("{:?}", p.constraint),
        doc: p.doc,
    }))
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CoordInfo {
    pub name: String,
    pub kind: CoordKind,
}

/// `Ode`: one scalar generalized coordinate (θ, d). `Field`: a continuum field whose
/// state is a modal array whose length is set by the variant (v, w).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CoordKind {
    Ode,
    Field,
}

impl Variant {
    /// Number of modes of `field` in this variant (0 if the variant does not list it).
    pub fn modes_of(&self, field: &str) -> usize {
        self.modes.get(field).copied().unwrap_or(0)
    }
}

impl std::fmt::Display for Variant {
    /// TOML inline-table form, as a scene would write it: `{ v = 4, w = 4 }`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let body: Vec<String> = self
            .modes
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        write!(f, "{{ {} }}", body.join(", "))
    }
}

impl ModelInfo {
    pub fn parameter(&self, name: &str) -> Option<&ParameterDesc> {
        self.parameters.iter().find(|p| p.name == name)
    }

    pub fn coordinate(&self, name: &str) -> Option<&CoordInfo> {
        self.coordinates.iter().find(|c| c.name == name)
    }
}
