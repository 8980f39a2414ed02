//! The body of the `spec_pipeline` fuzz target (fuzz/, docs/fuzzing.md), here so that the
//! ordinary test suite runs the same checks under proptest.

use crate::syntax::diagnostic::Diagnostic;

/// Every diagnostic must point inside the source and render.
fn check_diagnostic(d: &Diagnostic, source: &str) {
    assert!(
        d.span.start <= d.span.end && d.span.end <= source.len(),
        "span {:?} outside a source of {} bytes: {}",
        d.span,
        source.len(),
        d.message
    );
    let _ = d.render("fuzz.kane", source);
}

/// How far a spec went through the stages `cargo build` runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reached {
    /// Refused by parsing, resolution or derivation (what `model-gen check` reports first);
    /// the message of the first diagnostic.
    Derive(String),
    /// Derived, refused by the discretization (the rest of `model-gen check`).
    Discretize(String),
    /// Checked, then refused by emission: a spec that checks and does not build.
    Emit(String),
    /// Emitted; the generated Rust parses.
    Emitted,
}

/// Spec text through derivation, the power audit, discretization (`modes` per field) and
/// emission. A panic, a diagnostic outside the source or generated code that does not
/// parse fails here; a located refusal is returned with the stage that made it.
pub fn through_emission(source: &str, modes: usize) -> Reached {
    let dv = match crate::derive(source) {
        Ok(dv) => dv,
        Err(diags) => {
            assert!(!diags.is_empty(), "a failed derivation says why");
            for d in &diags {
                check_diagnostic(d, source);
            }
            return Reached::Derive(diags[0].message.clone());
        }
    };
    // `check` audits the reduced model's power too; its warnings are not refusals.
    if let Ok(spec) = crate::syntax::parser::parse(source) {
        let _ = crate::reduction::audit::run(&spec, &dv);
    }
    let mm = match crate::codegen::discretize::discretize(&dv) {
        Ok(mm) => mm,
        Err(d) => {
            check_diagnostic(&d, source);
            return Reached::Discretize(d.message);
        }
    };
    let mut variant = crate::codegen::layout::Variant::default();
    for f in &mm.fields {
        variant.modes.insert(dv.model.name(*f).to_string(), modes);
    }
    match crate::codegen::emit::emit(&dv, &mm, &variant, "Fuzzed", None) {
        Ok(code) => {
            if let Err(e) = syn::parse_file(&code) {
                panic!("the generated code does not parse: {e}");
            }
            Reached::Emitted
        }
        Err(d) => {
            check_diagnostic(&d, source);
            Reached::Emit(d.message)
        }
    }
}

/// Spec text through derivation, discretization (2 modes per field) and emission: the
/// result is generated Rust that parses, or located diagnostics; anything else (a panic,
/// a span outside the source, code that does not parse) fails.
pub fn spec_pipeline(source: &str) {
    let _ = through_emission(source, 2);
}
