// A spec the engine discretizes but cannot emit: the error must become a compile error at
// the spec's file:line:col (the coordinate whose equation holds the term), not at 1:1.
// (Spec paths here are relative to trybuild's project directory; see compile_errors.rs.)
use model_derive::model;

#[model(spec = "ui/emit_error.kane")]
pub struct BadPendulum;

fn main() {}
