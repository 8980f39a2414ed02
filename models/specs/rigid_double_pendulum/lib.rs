//! The variants `specs/rigid_double_pendulum.kane` states, and `MODEL`, its catalogue entry.
//! Written by `model-gen crates`; edit the spec, not this file.

model_derive::spec_models!("../../../specs/rigid_double_pendulum.kane");
