//! The catalogue of compiled models: the types of the table that crate `models` generates
//! from `specs/` and the runtime looks models up in.

use std::collections::BTreeMap;

use crate::model::{Basis, Model, ModelDescription, ModelError};

/// Builds a variant with parameter values in description order.
pub type Builder = fn(&[f64], Basis) -> Result<Box<dyn Model>, ModelError>;

/// One compiled mode-count combination of a model.
#[derive(Clone, Copy)]
pub struct CompiledVariant {
    /// The generated Rust type, for messages and `flexarm models`.
    pub type_name: &'static str,
    /// Field name → number of modes, in state order.
    pub modes: &'static [(&'static str, usize)],
    pub description: fn() -> ModelDescription,
    pub build: Builder,
}

impl CompiledVariant {
    pub fn modes_map(&self) -> BTreeMap<String, usize> {
        self.modes
            .iter()
            .map(|(f, n)| (f.to_string(), *n))
            .collect()
    }

    /// Build with parameter values in description order.
    pub fn build(&self, parameters: &[f64], basis: Basis) -> Result<Box<dyn Model>, ModelError> {
        (self.build)(parameters, basis)
    }
}

/// A compiled model and what the driver must know about it beyond its equations, as its
/// spec states it (`dissipative`, `fractional`).
#[derive(Clone, Copy)]
pub struct CompiledModel {
    pub name: &'static str,
    /// The spec's file name in `specs/`.
    pub spec: &'static str,
    pub variants: &'static [CompiledVariant],
    /// Effects whose forces dissipate (or, for a fractional law, store and dissipate)
    /// energy: their power is integrated separately for the energy balance.
    pub dissipative_effects: &'static [&'static str],
    /// The effect that carries the internal damping E κ D^α: only when it is on does the
    /// driver build a fractional operator.
    pub fractional_effect: Option<&'static str>,
    /// For a spec whose crate this build leaves out (a cargo feature of crate `models`):
    /// how to compile it. Such an entry has no variants.
    pub not_compiled: Option<&'static str>,
}

impl CompiledModel {
    /// The variant with exactly these mode counts.
    pub fn find_variant(
        &self,
        modes: &BTreeMap<String, usize>,
    ) -> Option<&'static CompiledVariant> {
        self.variants.iter().find(|v| &v.modes_map() == modes)
    }

    /// Names, parameters and effects, shared by every variant (taken from the first).
    pub fn description(&self) -> Option<ModelDescription> {
        self.variants.first().map(|v| (v.description)())
    }
}
