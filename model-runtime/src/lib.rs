//! model-runtime: what the generated models run on.

// Generated models name their runtime `::model_runtime`; this makes that path resolve
// inside the crate too, for the model the unit tests compile (driver/effect_study.rs).
#[cfg(test)]
extern crate self as model_runtime;

pub mod driver;
pub mod fractional;
pub mod integrate;
pub mod linearize;
pub mod output;
pub mod registry;
pub mod scene;
pub mod study;
pub mod sweep;

// The interface the generated models compile against lives in model-core (so the models
// do not depend on the driver); its paths stay available here.
pub use model_core::{modal, model, modes, products, terms};
