//! model-core: the part of the runtime that generated models compile against.
//!
//! Kept apart from the driver, scenes and outputs (`model-runtime`) so that the compiled
//! models (crate `models`) depend on this small crate only: editing the driver does not
//! recompile the generated code, and editing a spec does not recompile the driver.
//!
//! Without its default feature `runtime` only [`kinds`] is compiled (no nalgebra): the
//! engine depends on it that way for the enums it shares with the runtime.

#[cfg(feature = "runtime")]
pub mod catalog;
pub mod kinds;
#[cfg(feature = "runtime")]
pub mod modal;
#[cfg(feature = "runtime")]
pub mod model;
#[cfg(feature = "runtime")]
pub mod modes;
#[cfg(feature = "runtime")]
pub mod products;
#[cfg(feature = "runtime")]
pub mod terms;
