//! The plain vocabulary the engine and the runtime share: what a parameter's value must
//! satisfy, a field's support at x = 0 and the family of admissible functions it gets.
//! The engine names these types (model-gen's `Support`, `FieldKind`, `Constraint` are
//! these) and writes their variants into generated code with `code()`; the runtime and
//! the preview use them as they are, so no crate maps one spelling onto another.
//! Plain enums with no dependency, compiled even without the default feature `runtime`, so
//! that the engine (model-gen, in every build script's host compile) names the runtime's
//! own types without compiling nalgebra.

/// What a parameter's value must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// A domain's length.
    Positive,
    NonNegative,
    /// 0 < value <= 1 (orders of fractional derivatives).
    UnitInterval,
    Any,
}

/// A field's support at x = 0, as a spec states it (`field v(x) clamped`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// f(0) = f'(0) = 0
    Clamped,
    /// f(0) = f''(0) = 0
    Pinned,
    /// f(0) = 0
    Fixed,
    Free,
}

/// What a field's admissible functions must be, as the engine read it off the spec: the
/// field's differential order (from its stiffness) and its support at x = 0. The free
/// end's conditions are natural, so the family only fixes the essential ones and, for the
/// eigenfunction families, which operator's modes to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FieldKind {
    /// Fourth order, clamped (φ = φ' = 0 at 0): bending.
    #[default]
    ClampedBeam,
    /// Fourth order, pinned (φ = 0, φ'' natural at 0): no eigenfunction family here yet,
    /// polynomials from x on.
    PinnedBeam,
    /// Second order, fixed (φ = 0 at 0): twist, axial stretch, a string.
    FixedShaft,
}

impl Constraint {
    /// The variant's name, as generated code writes it (`model::Constraint::Positive`).
    pub fn code(self) -> &'static str {
        match self {
            Constraint::Positive => "Positive",
            Constraint::NonNegative => "NonNegative",
            Constraint::UnitInterval => "UnitInterval",
            Constraint::Any => "Any",
        }
    }
}

impl FieldKind {
    /// The variant's name, as generated code writes it (`model::FieldKind::ClampedBeam`).
    pub fn code(self) -> &'static str {
        match self {
            FieldKind::ClampedBeam => "ClampedBeam",
            FieldKind::PinnedBeam => "PinnedBeam",
            FieldKind::FixedShaft => "FixedShaft",
        }
    }
}
