//! Integration tests of the whole workspace against independent references.
//!
//! One test binary instead of one per file: each file here is a module of it, so the
//! workspace is linked once for all of them and their tests run in parallel (cargo runs
//! test binaries one after another). `autotests = false` in Cargo.toml keeps cargo from
//! also building each file alone; the test below fails if a file is not listed here.
//! Run one file's tests with `cargo test --release -p workspace-tests --test all FILE::`.

mod build_layout;
mod foreshortening;
mod foreshortening_spinup;
mod frac_products;
mod frequencies;
mod generated_vs_interpreted;
mod hard_gaps;
mod hard_modes;
mod hard_pruned;
mod hard_stiff12;
mod issue15_inputs;
mod kane_vs_lagrange;
mod mass_matrix;
mod modes_preview;
mod new_spec;
mod paper_equations;
mod payload_basis;
mod pendulum;
mod power_audit;
mod rayleigh;
mod reference_data;
mod rotating_beam;
mod spec_rebuild;
mod spinup;
mod spinup_table;
mod static_deflection;
mod study;
mod table2_orders;
mod torsion;
mod two_link;
mod two_link_exudyn;
mod two_link_published;
mod weak_form;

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
