//! model-core: the part of the runtime that generated models compile against.
//!
//! Kept apart from the driver, scenes and outputs (`model-runtime`) so that the compiled
//! models (crate `models`) depend on this small crate only: editing the driver does not
//! recompile the generated code, and editing a spec does not recompile the driver.

pub mod catalog;
pub mod modal;
pub mod model;
pub mod modes;
pub mod products;
pub mod terms;
