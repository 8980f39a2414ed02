// A spec whose declared partial velocity contradicts the derived kinematics: the engine's
// diagnostic must become a compile error naming the spec's file:line:col with a caret.
// (Spec paths here are relative to trybuild's project directory; see compile_errors.rs.)
use model_derive::model;

#[model(spec = "ui/bad_spec.kane", modes(v = 2, w = 2))]
pub struct BadArm;

fn main() {}
