//! The build layout that `model-gen crates` writes (issue 16): the spec crates under
//! models/specs/ and models/Cargo.toml in the repository are what the command writes from
//! specs/ (so none is stale or edited by hand), and the registry this suite links (crate
//! `models` with feature `all`) compiles every spec of the folder.

use std::path::{Path, PathBuf};

use model_gen::codegen::spec_crates::{self, COMMAND};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn stems() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(root().join("specs"))
        .expect("specs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "kane"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    v.sort();
    v
}

/// The command run on a copy of specs/ and models/Cargo.toml writes exactly the files the
/// repository holds, and nothing is left to write.
#[test]
fn the_checked_in_layout_is_what_the_command_writes() {
    let copy = tempfile::tempdir().expect("temp dir");
    std::fs::create_dir_all(copy.path().join("specs")).unwrap();
    std::fs::create_dir_all(copy.path().join("models")).unwrap();
    for stem in stems() {
        let f = format!("specs/{stem}.kane");
        std::fs::copy(root().join(&f), copy.path().join(&f)).unwrap();
    }
    std::fs::copy(
        root().join("models/Cargo.toml"),
        copy.path().join("models/Cargo.toml"),
    )
    .unwrap();
    let report = spec_crates::write_layout(copy.path(), None).expect("writes the layout");
    for written in &report.written {
        let rel = written.strip_prefix(copy.path()).unwrap();
        let ours = std::fs::read_to_string(root().join(rel)).unwrap_or_default();
        let theirs = std::fs::read_to_string(written).unwrap();
        assert_eq!(
            ours,
            theirs,
            "{} is not what `{COMMAND}` writes",
            rel.display()
        );
    }
    let manifest = std::fs::read_to_string(root().join("models/Cargo.toml")).unwrap();
    for stem in stems() {
        assert!(
            spec_crates::has_crate(&root().join("models"), &stem)
                && spec_crates::declares(&manifest, &stem),
            "specs/{stem}.kane has no crate of its own: run `{COMMAND}`"
        );
    }
    // What a plain build compiles includes the README's main job, the default scene's arm.
    let default = spec_crates::default_features(&manifest).expect("a default list");
    assert!(default.contains(&"flexible_arm".to_string()), "{default:?}");
}

/// With feature `all` every spec's models are in the table, in file-name order, with
/// variants and no "not compiled" hint.
#[test]
fn the_registry_with_every_feature_compiles_every_spec() {
    let specs: Vec<String> = models::MODELS.iter().map(|m| m.spec.to_string()).collect();
    let files: Vec<String> = stems().iter().map(|s| format!("{s}.kane")).collect();
    assert_eq!(specs, files);
    for m in models::MODELS {
        assert!(
            m.not_compiled.is_none(),
            "{} left out: {:?}",
            m.name,
            m.not_compiled
        );
        assert!(!m.variants.is_empty(), "{} has no variant", m.name);
    }
}
