//! Code generation: `reduction::derivation::Derivation` -> `discretize::ModalModel` (assumed modes)
//! -> `layout::Layout` for one variant -> Rust source (`emit`), with its operation counts
//! (`ops`); `interpret` evaluates the same layout without generated code.

pub mod description;
pub mod discretize;
pub mod emit;
pub mod interpret;
pub mod kind;
pub mod layout;
mod names;
pub mod ops;
pub mod pruned;
mod pruned_code;
pub mod registry;
mod rust_text;
pub mod spec_crates;
pub mod tip;
