//! How the emitters write values as Rust: float literals, parameter-only coefficients and
//! string literals, doc text and the provenance label. Its own module so that the model's
//! emitter (`emit`), the validity monitor's (`pruned_code`) and the namer (`names`) share
//! it without importing each other.

use crate::algebra::expr::{coef_f64, Atom, Expr};
use crate::codegen::layout::{err, Layout};
use crate::syntax::diagnostic::Diagnostic;

/// A float as a Rust literal that reads back to the same bits.
pub(crate) fn f64_lit(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        format!("{s}_f64")
    } else {
        format!("{s}.0_f64")
    }
}

/// A parameter-only expression as Rust, reading parameter k as `p[k]`.
pub(crate) fn param_expr(lay: &Layout, e: &Expr) -> Result<String, Diagnostic> {
    if e.is_zero() {
        return Ok("0.0_f64".into());
    }
    let mut parts = Vec::new();
    for (m, c) in &e.terms {
        let mut s = f64_lit(coef_f64(c));
        for (a, p) in &m.0 {
            match a {
                Atom::Const(sym) => {
                    let k = lay
                        .params
                        .iter()
                        .position(|x| x == sym)
                        .ok_or_else(|| err("unknown parameter"))?;
                    s.push_str(&if *p == 1 {
                        format!(" * p[{k}]")
                    } else {
                        format!(" * p[{k}].powi({p})")
                    });
                }
                Atom::Marker(_) => {}
                _ => return Err(err("a coefficient depends on more than parameters")),
            }
        }
        parts.push(format!("({s})"));
    }
    Ok(parts.join(" + "))
}

/// A string as a Rust literal.
pub(crate) fn rust_str(s: &str) -> String {
    format!("{s:?}")
}

/// The name of the no-op macro that labels each term's block with where it comes from
/// (`__provenance!("equation v[i]: (rho) * q_v[j]*dot(theta)*dot(theta) * ...")`). A
/// macro call rather than a comment, because comments do not survive the token stream
/// (nor prettyplease in `model-gen expand`, which turns these calls back into comments).
pub(crate) const PROVENANCE: &str = "__provenance";

/// Spec text for a `///` comment: rustc refuses control characters there (a bare carriage
/// return is an error), so every one becomes a space, whatever the lexer let through.
pub(crate) fn doc_text(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}
