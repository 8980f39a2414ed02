//! The build layout of the compiled models: one crate per spec under `models/specs/`, and
//! crate `models`, the registry that re-exports them.
//!
//! Why a crate per spec: rustc's unit of work is the crate. With every spec in one crate,
//! an edit of one spec re-ran the crate-local ThinLTO over every other model's codegen
//! units too (docs/performance.md); in its own crate a spec's edit rebuilds that spec
//! only. Each spec crate is an optional dependency of `models` behind a cargo feature of
//! the spec's name, so a build compiles the specs it needs (`default`) and the rest on
//! demand (`--features models/NAME`, or `models/all`).
//!
//! Cargo cannot add a crate during a build, so `model-gen crates` writes the layout and
//! `models/build.rs` checks it: a spec without a crate still compiles (inside `models`,
//! with a warning naming the command), and a crate that `models/Cargo.toml` does not list
//! stops the build with the command to run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The first line of every file this module writes; a folder under `models/specs/` whose
/// manifest starts with it is ours to rewrite or remove.
pub const MARKER: &str = "# Written by `model-gen crates`; edit specs/ and run it again instead.";

/// The command that writes the layout, as messages quote it.
pub const COMMAND: &str = "cargo run --release -p model-gen -- crates";

/// A spec's file stem as a crate and feature name: ASCII letters, digits and `_`,
/// starting with a letter (the stems cargo and rustc both accept unchanged).
pub fn check_stem(stem: &str) -> Result<(), String> {
    let ok = stem.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && stem
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "`{stem}`: a spec with a crate of its own needs a file name of lower-case letters, \
             digits and `_`, starting with a letter (for example `my_arm.kane`)"
        ))
    }
}

/// `flexible_arm` -> `models-flexible-arm` (the package name).
pub fn package_name(stem: &str) -> String {
    format!("models-{}", stem.replace('_', "-"))
}

/// `flexible_arm` -> `models_flexible_arm` (the library name the registry uses).
pub fn lib_name(stem: &str) -> String {
    format!("models_{stem}")
}

/// The folder of a spec's crate, relative to crate `models`.
pub fn crate_dir(stem: &str) -> String {
    format!("specs/{stem}")
}

/// `models/specs/STEM/Cargo.toml` holds a crate written by `model-gen crates`.
pub fn has_crate(models_dir: &Path, stem: &str) -> bool {
    std::fs::read_to_string(models_dir.join(crate_dir(stem)).join("Cargo.toml"))
        .is_ok_and(|t| t.starts_with(MARKER))
}

/// `models/Cargo.toml` declares the feature that builds a spec's crate.
pub fn declares(manifest: &str, stem: &str) -> bool {
    let line = format!("{stem} = [\"dep:{}\"]", package_name(stem));
    manifest.lines().any(|l| l.trim() == line)
}

/// How a user compiles a spec left out of the build (the registry's hint).
pub fn build_hint(stem: &str) -> String {
    format!(
        "build with `--features models/{stem}` (for example `cargo run --release --features \
         models/{stem} -- run SCENE`), or `--features models/all` for every spec"
    )
}

/// The files of one spec's crate: (path relative to `models/`, contents).
pub fn crate_files(stem: &str) -> Vec<(String, String)> {
    let dir = crate_dir(stem);
    let manifest = format!(
        "{MARKER}\n[package]\nname = \"{}\"\ndescription = \"The compiled variants of specs/{stem}.kane (crate `models` is their registry).\"\nedition.workspace = true\nversion.workspace = true\nlicense.workspace = true\npublish = false\n\n[lib]\npath = \"lib.rs\"\n\n[dependencies]\n# Generated code names its runtime `::model_runtime`: the small interface crate.\nmodel_runtime = {{ package = \"model-core\", path = \"../../../model-core\" }}\nmodel-derive = {{ path = \"../../../model-derive\" }}\n",
        package_name(stem)
    );
    let lib = format!(
        "//! The variants `specs/{stem}.kane` states, and `MODEL`, its catalogue entry.\n//! Written by `model-gen crates`; edit the spec, not this file.\n\nmodel_derive::spec_models!(\"../../../specs/{stem}.kane\");\n"
    );
    vec![
        (format!("{dir}/Cargo.toml"), manifest),
        (format!("{dir}/lib.rs"), lib),
    ]
}

/// The manifest of crate `models`: every spec crate an optional dependency behind a
/// feature of its name; `default` lists the specs a plain build compiles, `all` every one.
pub fn models_manifest(stems: &[String], default: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{MARKER}");
    s.push_str(
        "[package]\nname = \"models\"\ndescription = \"The models compiled from specs/: the registry table, re-exporting one crate per spec (models/specs/).\"\nedition.workspace = true\nversion.workspace = true\nlicense.workspace = true\nbuild = \"build.rs\"\n\n[dependencies]\n# Generated code names its runtime `::model_runtime`; here that is the small interface\n# crate, so the models do not depend on (and are not rebuilt with) the driver.\nmodel_runtime = { package = \"model-core\", path = \"../model-core\" }\nmodel-derive = { path = \"../model-derive\" }\n",
    );
    for stem in stems {
        let _ = writeln!(
            s,
            "{} = {{ path = \"{}\", optional = true }}",
            package_name(stem),
            crate_dir(stem)
        );
    }
    s.push_str("\n[build-dependencies]\nmodel-gen = { path = \"../model-gen\", default-features = false }\n\n");
    s.push_str("# One feature per spec crate. `default`: what a plain `cargo build` compiles; the\n# others compile on demand (`--features models/NAME`), `all` compiles every spec.\n[features]\n");
    let quoted = |v: &[String]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(s, "default = [{}]", quoted(default));
    let _ = writeln!(s, "all = [{}]", quoted(stems));
    for stem in stems {
        let _ = writeln!(s, "{stem} = [\"dep:{}\"]", package_name(stem));
    }
    s
}

/// The `default` features of an existing `models/Cargo.toml`, so that running the command
/// again keeps the user's choice of what compiles by default.
pub fn default_features(manifest: &str) -> Option<Vec<String>> {
    let line = manifest
        .lines()
        .find_map(|l| l.trim().strip_prefix("default = ["))?;
    let inner = line.strip_suffix(']')?;
    Some(
        inner
            .split(',')
            .map(|x| x.trim().trim_matches('"').to_string())
            .filter(|x| !x.is_empty())
            .collect(),
    )
}

/// What `model-gen crates` did.
#[derive(Debug, Default)]
pub struct LayoutReport {
    pub written: Vec<PathBuf>,
    pub removed: Vec<PathBuf>,
    pub unchanged: usize,
    pub default: Vec<String>,
    pub on_demand: Vec<String>,
}

/// Write the layout for the specs in `root/specs/`: a crate per spec under
/// `root/models/specs/`, and `root/models/Cargo.toml`. `on_demand` names the specs a plain
/// build leaves out; `None` keeps the current manifest's choice (new specs compile by
/// default). Files are rewritten only when their text changes, and crates of removed
/// specs (folders with our marker) are deleted.
pub fn write_layout(root: &Path, on_demand: Option<&[String]>) -> Result<LayoutReport, String> {
    let specs_dir = root.join("specs");
    let models_dir = root.join("models");
    let mut stems: Vec<String> = std::fs::read_dir(&specs_dir)
        .map_err(|e| format!("cannot read {}: {e}", specs_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "kane"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    stems.sort();
    if stems.is_empty() {
        return Err(format!("no .kane spec in {}", specs_dir.display()));
    }
    let bad: Vec<String> = stems.iter().filter_map(|s| check_stem(s).err()).collect();
    if !bad.is_empty() {
        return Err(bad.join("\n"));
    }
    let manifest_path = models_dir.join("Cargo.toml");
    let current = std::fs::read_to_string(&manifest_path).unwrap_or_default();
    let default: Vec<String> = match on_demand {
        Some(off) => {
            if let Some(x) = off.iter().find(|x| !stems.contains(x)) {
                return Err(format!(
                    "--on-demand: no spec `specs/{x}.kane`; the specs are: {}",
                    stems.join(", ")
                ));
            }
            stems.iter().filter(|s| !off.contains(s)).cloned().collect()
        }
        None => match default_features(&current) {
            // Keep the choice for the specs it covers; a spec new to the manifest compiles
            // by default.
            Some(old) => stems
                .iter()
                .filter(|s| old.contains(s) || !declares(&current, s))
                .cloned()
                .collect(),
            None => stems.clone(),
        },
    };
    let mut report = LayoutReport {
        on_demand: stems
            .iter()
            .filter(|s| !default.contains(s))
            .cloned()
            .collect(),
        default: default.clone(),
        ..LayoutReport::default()
    };
    let mut files = vec![("Cargo.toml".to_string(), models_manifest(&stems, &default))];
    for stem in &stems {
        files.extend(crate_files(stem));
    }
    for (rel, text) in files {
        let path = models_dir.join(&rel);
        if std::fs::read_to_string(&path).ok().as_deref() == Some(text.as_str()) {
            report.unchanged += 1;
            continue;
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        report.written.push(path);
    }
    let crates_dir = models_dir.join("specs");
    if let Ok(entries) = std::fs::read_dir(&crates_dir) {
        let mut stale: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .is_some_and(|n| !stems.iter().any(|s| s.as_str() == n))
            })
            .filter(|p| {
                std::fs::read_to_string(p.join("Cargo.toml")).is_ok_and(|t| t.starts_with(MARKER))
            })
            .collect();
        stale.sort();
        for dir in stale {
            std::fs::remove_dir_all(&dir)
                .map_err(|e| format!("cannot remove {}: {e}", dir.display()))?;
            report.removed.push(dir);
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_stem_and_bad_stems_are_refused() {
        assert_eq!(package_name("flexible_arm"), "models-flexible-arm");
        assert_eq!(lib_name("flexible_arm"), "models_flexible_arm");
        assert!(check_stem("arm_2").is_ok());
        for bad in ["2arm", "my-arm", "Arm", "arm.v2", ""] {
            assert!(check_stem(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_manifest_declares_each_spec_and_keeps_the_default_choice() {
        let stems = vec!["arm".to_string(), "torsion".to_string()];
        let m = models_manifest(&stems, &stems[..1]);
        assert!(declares(&m, "arm") && declares(&m, "torsion"), "{m}");
        assert!(!declares(&m, "pendulum"));
        assert_eq!(default_features(&m), Some(vec!["arm".to_string()]));
        assert!(m.contains("all = [\"arm\", \"torsion\"]"), "{m}");
        assert!(m.contains("models-torsion = { path = \"specs/torsion\", optional = true }"));
    }

    /// Run twice on a folder of specs: the second run writes nothing; a spec removed
    /// takes its crate along, a spec added compiles by default, the on-demand choice stays.
    #[test]
    fn the_layout_is_written_once_and_follows_the_specs_folder() {
        let root = tempfile::tempdir().expect("temp dir");
        let specs = root.path().join("specs");
        std::fs::create_dir_all(&specs).unwrap();
        for s in ["a", "b"] {
            std::fs::write(specs.join(format!("{s}.kane")), "model x\n").unwrap();
        }
        let off = vec!["b".to_string()];
        let r = write_layout(root.path(), Some(&off)).expect("writes");
        assert_eq!(r.written.len(), 5, "{r:?}");
        assert_eq!(r.default, vec!["a".to_string()]);
        let again = write_layout(root.path(), None).expect("writes");
        assert!(again.written.is_empty(), "{again:?}");
        assert_eq!(again.on_demand, off);
        std::fs::remove_file(specs.join("a.kane")).unwrap();
        std::fs::write(specs.join("c.kane"), "model y\n").unwrap();
        let r = write_layout(root.path(), None).expect("writes");
        assert_eq!(r.removed, vec![root.path().join("models/specs/a")]);
        assert_eq!(r.default, vec!["c".to_string()]);
        assert_eq!(r.on_demand, off);
        assert!(has_crate(&root.path().join("models"), "c"));
        assert!(!has_crate(&root.path().join("models"), "a"));
        let e = write_layout(root.path(), Some(&["z".to_string()])).unwrap_err();
        assert!(e.contains("no spec `specs/z.kane`"), "{e}");
    }
}
