// A mode count for a name that is not a field of the spec (a typo for `w`).
// (Spec paths here are relative to trybuild's project directory; see compile_errors.rs.)
use model_derive::model;

#[model(spec = "specs/flexible_arm.kane", modes(v = 2, w = 2, ww = 2))]
pub struct Arm;

fn main() {}
