//! Errors of the modes module: every user-influenced input is checked and named.

/// What went wrong while building quadratures, bases, tables or roots.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesError {
    #[error("{what} must be finite, got {value}")]
    NonFinite { what: &'static str, value: f64 },
    #[error("{what} must be positive, got {value}")]
    NonPositive { what: &'static str, value: f64 },
    #[error("{what} must be non-negative, got {value}")]
    Negative { what: &'static str, value: f64 },
    #[error("{what} must be at least {min}, got {got}")]
    TooSmall {
        what: &'static str,
        min: usize,
        got: usize,
    },
    #[error("{what} must be at most {max}, got {got}")]
    TooLarge {
        what: &'static str,
        max: usize,
        got: usize,
    },
    #[error("mode index {index} out of range: basis `{basis}` has {count} functions")]
    ModeIndex {
        basis: String,
        index: usize,
        count: usize,
    },
    #[error("derivative order {deriv} exceeds the supported maximum {max}")]
    DerivOrder { deriv: usize, max: usize },
    #[error("x = {x} lies outside the beam [0, {length}]")]
    OutOfDomain { x: f64, length: f64 },
    #[error("{what}: expected {expected} values, got {got}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what} is not finite ({value}) at x = {x:e}")]
    NonFiniteValue { what: String, x: f64, value: f64 },
    #[error("breakpoints must be finite and strictly increasing (problem at index {index})")]
    Breakpoints { index: usize },
    #[error("quadrature interval [{a}, {b}] differs from the basis domain [0, {length}]")]
    DomainMismatch { a: f64, b: f64, length: f64 },
    #[error("root finding failed: {0}")]
    RootNotFound(String),
}

/// Rejects NaN and infinities with the name of the offending input.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64, ModesError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModesError::NonFinite { what, value })
    }
}

/// Finite and strictly positive.
pub(crate) fn positive(what: &'static str, value: f64) -> Result<f64, ModesError> {
    finite(what, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ModesError::NonPositive { what, value })
    }
}

/// Finite and not negative.
pub(crate) fn non_negative(what: &'static str, value: f64) -> Result<f64, ModesError> {
    finite(what, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ModesError::Negative { what, value })
    }
}
