//! The models compiled from `specs/`: the registry. `build.rs` reads every `specs/*.kane`
//! and writes the table `MODELS`. A spec with a crate of its own (models/specs/NAME,
//! written by `model-gen crates`) is compiled there, when the cargo feature NAME of this
//! crate is on (`default` lists those a plain build compiles; `all` is every spec), and
//! its types are re-exported here; its `MODELS` entry says how to compile it otherwise.
//! A spec without a crate is compiled here, with no Rust edit and no command to run.
//!
//! Which variants compile: all that a spec declares, unless the build-time setting
//! `FLEXARM_VARIANTS` narrows them (`FLEXARM_VARIANTS=flexible_arm=4 cargo build
//! --release` compiles only the arm's 4-mode variant; see docs/performance.md).

include!(concat!(env!("OUT_DIR"), "/registry.rs"));
