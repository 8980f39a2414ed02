//! Spec errors surface as compile errors of `#[model]` (trybuild compile-fail tests in
//! `tests/ui/`, kept in this crate so that trybuild's project depends on the macro alone):
//! a wrong partial velocity in the spec is reported at the spec's `file:line:col` with a
//! caret under the offending entry; so are an error of the discretize stage (a term the
//! weak form cannot project) and one of the emit stage (a rotation angle not linear in the
//! coordinates, located at its equation's coordinate);
//! a mode count for a name that is not a field is rejected.
//!
//! `#[model(spec = ...)]` resolves the spec against `CARGO_MANIFEST_DIR`, which inside
//! trybuild is trybuild's own project directory (`<target>/tests/trybuild/<crate>/`), not
//! this crate's. So this test mirrors the specs the ui cases read into that directory
//! first (`ui/*.kane` and `specs/*.kane`), and the ui cases name them relative to it; the
//! messages then show the short relative paths, independent of where the target dir is.
//! Set `TRYBUILD=overwrite` to regenerate the `.stderr` files.

use std::fs;
use std::path::{Path, PathBuf};

/// trybuild's project directory for this crate: it derives it from cargo's target dir,
/// of which `CARGO_TARGET_TMPDIR` is the `tmp` subdirectory.
fn trybuild_project_dir() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let target = tmp.parent().expect("CARGO_TARGET_TMPDIR is <target>/tmp");
    target
        .join("tests")
        .join("trybuild")
        .join(env!("CARGO_PKG_NAME"))
}

fn mirror_kane_files(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap_or_else(|e| panic!("cannot create {}: {e}", to.display()));
    let entries =
        fs::read_dir(from).unwrap_or_else(|e| panic!("cannot list {}: {e}", from.display()));
    for entry in entries {
        let path = entry.expect("directory entry").path();
        if path.extension().is_some_and(|x| x == "kane") {
            let dest = to.join(path.file_name().expect("file name"));
            fs::copy(&path, &dest).unwrap_or_else(|e| {
                panic!("cannot copy {} to {}: {e}", path.display(), dest.display())
            });
        }
    }
}

#[test]
fn spec_errors_are_compile_errors() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let project = trybuild_project_dir();
    mirror_kane_files(&here.join("tests").join("ui"), &project.join("ui"));
    mirror_kane_files(&here.join("..").join("specs"), &project.join("specs"));
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
