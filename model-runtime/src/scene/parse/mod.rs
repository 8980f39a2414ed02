//! Scene TOML → validated [`Scene`].
//!
//! We walk toml's spanned document tree by hand instead of deriving `Deserialize`:
//! serde's `deny_unknown_fields` gives neither spans for the offending key nor a
//! "did you mean", valid names depend on the model chosen at run time, and we want
//! every problem in one pass rather than the first one only.
//!
//! This file reads `model` and `description` and puts the scene together; each group of
//! sections has a file of its own, all on `reader` (the spanned tables and the context
//! that collects the errors): `model` (variant, parameters, effects), `motion`
//! (`[prescribed]`, `[initial]`), `inputs` and `settings` (solver, damping, validity,
//! output, limits, study).

use std::collections::BTreeMap;
use std::path::Path;

use toml::de::DeTable;

use super::error::{Location, SceneError, SceneErrors};
use super::model_info::ModelInfo;
use super::schema::Scene;

mod inputs;
mod model;
mod motion;
mod reader;
mod settings;

use inputs::resolve_inputs;
use model::{check_effect_links, resolve_effects, resolve_parameters, resolve_variant};
use motion::{prescribed_motions, resolve_initial, resolve_prescribed, started_on_motions};
use reader::{Cx, Rule, Section, TOP_KEYS};
use settings::{
    resolve_damping, resolve_limits, resolve_output, resolve_solver, resolve_study,
    resolve_validity, scene_stem,
};

/// Parse and validate a scene. `file` names the scene in messages and its stem names the
/// default output directory; `models` are the compiled models the scene may choose from.
pub fn parse_scene(text: &str, file: &str, models: &[ModelInfo]) -> Result<Scene, SceneErrors> {
    // A byte-order mark is not text (specs accept it too); columns are counted after it.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut cx = Cx {
        file,
        src: text,
        lines: source_diagnostics::LineIndex::new(text),
        errors: Vec::new(),
        located: BTreeMap::new(),
    };
    if let Some(i) = lone_cr(text) {
        return Err(SceneErrors(vec![SceneError::Invalid {
            at: cx.at(i..i + 1),
            message: "a carriage return without a line feed: this file has CR-only (old Mac) line endings".to_string(),
            help: "save the file with LF (or CRLF) line endings".to_string(),
        }]));
    }
    cx.located.insert(String::new(), cx.at(0..0));
    let doc = match DeTable::parse(text) {
        Ok(doc) => doc,
        Err(e) => {
            let at = cx.at(e.span().unwrap_or(0..0));
            let message = e.message().trim().to_string();
            return Err(SceneErrors(vec![SceneError::Syntax { at, message }]));
        }
    };
    let root = Section {
        table: doc.get_ref(),
        prefix: String::new(),
        name: "the scene".to_string(),
        span: 0..0,
    };
    let scene = resolve(&mut cx, &root, file, models);
    let mut errors = cx.errors;
    match scene {
        Some(scene) if errors.is_empty() => Ok(scene),
        _ => {
            if errors.is_empty() {
                // Unreachable by construction (every None path reports); kept so a slip is an error, not a panic.
                errors.push(SceneError::Invalid {
                    at: Location::from_span(file, text, 0..0),
                    message: "scene could not be resolved".to_string(),
                    help: String::new(),
                });
            }
            errors.sort_by_key(|e| e.location().map(|l| (l.line, l.col)));
            Err(SceneErrors(errors))
        }
    }
}

/// The first carriage return not followed by a line feed.
fn lone_cr(text: &str) -> Option<usize> {
    let b = text.as_bytes();
    (0..b.len()).find(|&i| b[i] == b'\r' && b.get(i + 1) != Some(&b'\n'))
}

/// Read and parse a scene file.
pub fn load_scene(path: &Path, models: &[ModelInfo]) -> Result<Scene, SceneErrors> {
    let text = read_scene_text(path)?;
    parse_scene(&text, &path.display().to_string(), models)
}

/// A scene file's text: a regular file within the input size cap
/// (`source_diagnostics::read_input`), valid UTF-8.
pub fn read_scene_text(path: &Path) -> Result<String, SceneErrors> {
    let file = path.display().to_string();
    let bytes = source_diagnostics::read_input(path).map_err(|message| {
        SceneErrors(vec![SceneError::Io {
            path: file.clone(),
            message,
        }])
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        // Invalid UTF-8: the line and column of the first bad byte, and its offset.
        let offset = e.utf8_error().valid_up_to();
        let valid = String::from_utf8_lossy(&e.as_bytes()[..offset]).into_owned();
        SceneErrors(vec![SceneError::Invalid {
            at: Location::from_span(&file, &valid, offset..offset),
            message: format!(
                "the file is not valid UTF-8 (byte offset {offset}, byte 0x{:02x})",
                e.as_bytes()[offset]
            ),
            help: "save the scene as UTF-8".to_string(),
        }])
    })?;
    Ok(text)
}

fn resolve(cx: &mut Cx, root: &Section, file: &str, models: &[ModelInfo]) -> Option<Scene> {
    cx.check_keys(root, TOP_KEYS);

    let model = resolve_model(cx, root, models)?;
    let description = match root.value("description") {
        Some(v) => Some(cx.string("description", v)?.to_string()),
        None => None,
    };
    let duration = cx.required(root, "duration", Rule::Positive, "add duration = SECONDS");
    let model = model?;

    let variant_index = resolve_variant(cx, root, model);
    let modes = variant_index
        .map(|i| model.variants[i].modes.clone())
        .unwrap_or_default();

    let parameters = resolve_parameters(cx, root, model);
    let prescribed_specs = resolve_prescribed(cx, root, model);
    let initial = resolve_initial(
        cx,
        root,
        model,
        &modes,
        &prescribed_specs,
        variant_index.is_some(),
    );
    let inputs = resolve_inputs(cx, root, model);
    let effects = resolve_effects(cx, root, model);
    let solver = resolve_solver(cx, root, duration);
    let damping = resolve_damping(cx, root);
    let output = resolve_output(cx, root, file);
    let validity = resolve_validity(cx, root);
    let limits = resolve_limits(cx, root);
    let study = resolve_study(cx, root, file);

    let initial = initial?;
    if let (Some(effects), Some(prescribed)) = (&effects, &prescribed_specs) {
        check_effect_links(cx, root, model, effects, &initial, prescribed);
    }
    let prescribed = prescribed_motions(prescribed_specs?, &initial);
    let initial = started_on_motions(initial, &prescribed);

    Some(Scene {
        name: scene_stem(file),
        description,
        model: model.name.clone(),
        variant_index: variant_index?,
        modes,
        duration: duration?,
        parameters: parameters?,
        initial,
        inputs: inputs?,
        prescribed,
        effects: effects?,
        solver: solver?,
        damping: damping?,
        output: output?,
        validity: validity?,
        limits: limits?,
        study: study?,
        locations: std::mem::take(&mut cx.located),
    })
}

/// `model = "NAME"`, one of `models`. None ends the scene's resolution (`model` is not a
/// string, or names a model declared but not compiled into this build); Some(None) is a
/// missing or unknown model, reported while the other sections are still read.
fn resolve_model<'m>(
    cx: &mut Cx,
    root: &Section,
    models: &'m [ModelInfo],
) -> Option<Option<&'m ModelInfo>> {
    let model_names: Vec<String> = models.iter().map(|m| m.name.clone()).collect();
    Some(match root.value("model") {
        None => {
            cx.missing(
                0..0,
                "`model`".to_string(),
                format!(
                    "add model = \"NAME\"; compiled models: {}",
                    model_names.join(", ")
                ),
            );
            None
        }
        Some(v) => {
            let name = cx.string("model", v)?;
            let found = models.iter().find(|m| m.name == name);
            match found {
                None => cx.unknown(v.span(), "model", name, &model_names),
                Some(ModelInfo {
                    not_compiled: Some(how),
                    ..
                }) => {
                    cx.invalid(
                        v.span(),
                        format!(
                            "model `{name}` is declared in specs/ but not compiled into this build"
                        ),
                        how.clone(),
                    );
                    return None;
                }
                Some(_) => {}
            }
            found
        }
    })
}
