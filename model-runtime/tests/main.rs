//! Integration tests of the runtime on the compiled models: scenes, integrators, the driver.
//!
//! One test binary instead of one per file: each file here is a module of it, so the
//! workspace is linked once for all of them and their tests run in parallel (cargo runs
//! test binaries one after another). `autotests = false` in Cargo.toml keeps cargo from
//! also building each file alone; the test below fails if a file is not listed here.
//! Run one file's tests with `cargo test --release -p model-runtime --test all FILE::`.

mod bad_scenes;
mod driver;
mod effects;
mod every_model;
mod frac_products;
mod fractional_arm;
mod fuzz_targets;
mod hard_cases;
mod integrators_on_arm;
mod operation_counts;

/// A file beside this one that is not declared above would never be compiled or run.
#[test]
fn every_test_file_is_a_module_of_this_binary() {
    let main = include_str!("main.rs");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("the tests directory") {
        let path = entry.expect("a directory entry").path();
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        if path.extension().is_some_and(|x| x == "rs")
            && stem != "main"
            && !main.contains(&format!("\nmod {stem};\n"))
        {
            missing.push(path.display().to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "add `mod NAME;` to tests/main.rs for: {missing:?}"
    );
}
