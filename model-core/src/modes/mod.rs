//! Assumed-modes discretization of the beam fields: admissible functions, the
//! Gauss–Legendre quadrature that integrates their products to round-off, and exact
//! frequency equations used as independent truth by physics tests.
//!
//! Layout (one job per file):
//! - [`gauss`]: Gauss–Legendre nodes and weights on [-1, 1].
//! - [`quadrature`]: composite rule on [a, b] with integrate / outboard / inboard operators.
//! - [`basis`]: the [`AdmissibleFunctions`] trait, polynomials and closure-supplied bases.
//! - [`cantilever`]: clamped-free eigenfunctions in a stable form, and their roots.
//! - [`rayleigh`]: clamped-free Rayleigh-beam eigenfunctions (rotary inertia kept).
//! - [`shaft`]: eigenfunctions of second-order fields (twist, axial) fixed at 0.
//! - `tables` (test builds only): modal-integral tables, which the basis tests use to run
//!   Rayleigh–Ritz independently of the generated code (that code integrates its own terms).
//! - [`frequency`]: exact frequency equations (tip mass, tip rotary inertia).
//!
//! Indexing: mode indices are 0-based everywhere (`i = 0` is the first mode); functions
//! returning roots return the first `n` roots in increasing order.

pub mod basis;
pub mod cantilever;
mod error;
pub mod frequency;
pub mod gauss;
pub mod quadrature;
pub mod rayleigh;
mod roots;
pub mod shaft;
#[cfg(test)]
mod tables;
#[cfg(test)]
mod tests;

pub use basis::{AdmissibleFunctions, ClosureBasis, Polynomials, SpectralContent, MAX_DERIV};
pub use cantilever::{cantilever_roots, CantileverModes};
pub use error::ModesError;
pub use frequency::{
    clamped_guided_roots, clamped_pinned_roots, natural_frequency, tip_mass_inertia_roots,
    tip_mass_roots,
};
pub use gauss::{gauss_legendre, GaussLegendre};
pub use quadrature::Quadrature;
pub use rayleigh::{rayleigh_cantilever_roots, RayleighModes};
pub use shaft::{shaft_tip_roots, ShaftModes};
