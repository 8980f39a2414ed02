// A spec the engine derives but cannot discretize: the error must become a compile error
// naming the spec's file:line:col with a caret (not `file: message`).
// (Spec paths here are relative to trybuild's project directory; see compile_errors.rs.)
use model_derive::model;

#[model(spec = "ui/discretize_error.kane", modes(v = 2, w = 2))]
pub struct BadArm;

fn main() {}
