//! The sections that name the model's own things: the variant (`modes`), `[parameters]`
//! and the effects (`effects`, `effects_off`) with the coordinates each one needs.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;

use toml::de::DeValue;

use super::motion::MotionSpec;
use super::reader::{Cx, Section};
use crate::scene::error::SceneError;
use crate::scene::model_info::ModelInfo;
use crate::scene::schema::{EffectSetting, InitialCondition, ParameterValue};

pub(super) fn resolve_variant(cx: &mut Cx, root: &Section, model: &ModelInfo) -> Option<usize> {
    let available: Vec<String> = model.variants.iter().map(|v| v.to_string()).collect();
    let Some((key_span, v)) = root.get("modes") else {
        if model.variants.len() == 1 {
            return Some(0);
        }
        cx.missing(
            0..0,
            "`modes`".to_string(),
            format!(
                "model `{}` has several compiled variants; choose one with modes = ...: {}",
                model.name,
                available.join("; ")
            ),
        );
        return None;
    };
    let sec = cx.table("modes", key_span, v, "`modes`".to_string())?;
    let fields: BTreeSet<&str> = model
        .variants
        .iter()
        .flat_map(|v| v.modes.keys().map(String::as_str))
        .collect();
    let field_names: Vec<String> = fields.iter().map(|s| s.to_string()).collect();
    let mut requested = BTreeMap::new();
    let mut ok = true;
    for (k, span, val) in sec.entries() {
        if !fields.contains(k) {
            cx.unknown(span, "modal field in `modes`", k, &field_names);
            ok = false;
            continue;
        }
        match cx.integer(&format!("modes.{k}"), val) {
            Some(n) if n >= 0 => {
                requested.insert(k.to_string(), n as usize);
            }
            Some(n) => {
                let at = cx.at(val.span());
                cx.errors.push(SceneError::BadNumber {
                    at,
                    key: format!("modes.{k}"),
                    value: n as f64,
                    requirement: "a non-negative integer".to_string(),
                });
                ok = false;
            }
            None => ok = false,
        }
    }
    if !ok {
        return None;
    }
    match model.variants.iter().position(|v| v.modes == requested) {
        Some(i) => Some(i),
        None => {
            let at = cx.at(v.span());
            let requested = crate::scene::model_info::Variant { modes: requested }.to_string();
            cx.errors.push(SceneError::NotCompiled {
                at,
                model: model.name.clone(),
                requested,
                available,
            });
            None
        }
    }
}

pub(super) fn resolve_parameters(
    cx: &mut Cx,
    root: &Section,
    model: &ModelInfo,
) -> Option<Vec<ParameterValue>> {
    let mut given: BTreeMap<&str, f64> = BTreeMap::new();
    let mut ok = true;
    if let Some((key_span, v)) = root.get("parameters") {
        cx.located
            .insert("parameters".to_string(), cx.at(key_span.clone()));
        let sec = cx.table("parameters", key_span, v, "[parameters]".to_string())?;
        let valid: Vec<String> = model
            .parameters
            .iter()
            .map(|p| p.name.to_string())
            .collect();
        for (k, span, val) in sec.entries() {
            let Some(info) = model.parameter(k) else {
                cx.unknown_in(&sec, span, "parameter", k, &valid);
                ok = false;
                continue;
            };
            match cx.number(&format!("parameters.{k}"), val, info.constraint.into()) {
                Some(x) => {
                    given.insert(k, x);
                }
                None => ok = false,
            }
        }
    }
    ok.then(|| {
        model
            .parameters
            .iter()
            .map(|p| ParameterValue {
                name: p.name.to_string(),
                value: given.get(p.name).copied().unwrap_or(p.default),
                from_scene: given.contains_key(p.name),
            })
            .collect()
    })
}

pub(super) fn resolve_effects(
    cx: &mut Cx,
    root: &Section,
    model: &ModelInfo,
) -> Option<Vec<EffectSetting>> {
    let on = root.get("effects");
    let off = root.get("effects_off");
    if let (Some(_), Some((span, _))) = (&on, &off) {
        cx.invalid(
            span.clone(),
            "`effects` and `effects_off` cannot both be given".to_string(),
            "list the effects to keep in `effects`, or the ones to drop in `effects_off`"
                .to_string(),
        );
        return None;
    }
    let (key, listed_enabled, (_, v)) = match (on, off) {
        (Some(e), _) => ("effects", true, e),
        (None, Some(e)) => ("effects_off", false, e),
        (None, None) => {
            return Some(
                model
                    .effects
                    .iter()
                    .map(|e| EffectSetting {
                        name: e.clone(),
                        enabled: true,
                    })
                    .collect(),
            )
        }
    };
    let items = cx.array(key, v, "an array of effect names")?;
    let mut listed: BTreeSet<&str> = BTreeSet::new();
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        let Some(name) = cx.string(&format!("{key}[{i}]"), item) else {
            ok = false;
            continue;
        };
        if !model.effects.iter().any(|e| e == name) {
            cx.unknown(item.span(), "effect", name, &model.effects);
            ok = false;
        } else if !listed.insert(name) {
            cx.invalid(
                item.span(),
                format!("effect `{name}` is listed twice in `{key}`"),
                String::new(),
            );
            ok = false;
        }
    }
    ok.then(|| {
        model
            .effects
            .iter()
            .map(|e| EffectSetting {
                name: e.clone(),
                enabled: listed.contains(e.as_str()) == listed_enabled,
            })
            .collect()
    })
}

/// Effects switched off against what the rest of the scene asks for: an effect off removes
/// the coordinates it carries, so none of them may be prescribed or start away from 0,
/// and no effect that stays on may need one. Errors point at the effect's entry in
/// `effects_off` (or at the `effects` list that leaves it out).
pub(super) fn check_effect_links(
    cx: &mut Cx,
    root: &Section,
    model: &ModelInfo,
    effects: &[EffectSetting],
    initial: &[InitialCondition],
    prescribed: &[(String, MotionSpec)],
) {
    let enabled = |name: &str| effects.iter().any(|e| e.name == name && e.enabled);
    let span_of = |name: &str| -> Range<usize> {
        if let Some((key_span, v)) = root.get("effects_off") {
            if let DeValue::Array(items) = v.get_ref() {
                for item in items.iter() {
                    if matches!(item.get_ref(), DeValue::String(s) if s.as_ref() == name) {
                        return item.span();
                    }
                }
            }
            return key_span;
        }
        root.get("effects").map(|(_, v)| v.span()).unwrap_or(0..0)
    };
    for off in model.effect_links.iter().filter(|l| !enabled(&l.effect)) {
        for c in &off.carries {
            let why = if prescribed.iter().any(|(n, _)| n == c) {
                Some(format!("`{c}` is prescribed"))
            } else {
                initial
                    .iter()
                    .find(|i| &i.name == c)
                    // "static" is fine: a removed coordinate's rest position is 0.
                    .filter(|i| i.position.iter().chain(&i.velocity).any(|x| *x != 0.0))
                    .map(|_| format!("`{c}` is given an initial value in [initial]"))
            };
            if let Some(why) = why {
                cx.invalid(
                    span_of(&off.effect),
                    format!(
                        "effect `{}` is off, which removes `{c}` from the model, but {why}",
                        off.effect
                    ),
                    format!("keep `{}` on, or leave `{c}` at rest at 0", off.effect),
                );
            }
            for on in model
                .effect_links
                .iter()
                .filter(|l| enabled(&l.effect) && l.needs.contains(c))
            {
                cx.invalid(
                    span_of(&off.effect),
                    format!(
                        "effect `{}` is off, which removes `{c}`, but effect `{}` is on and every one of its terms involves `{c}`",
                        off.effect, on.effect
                    ),
                    format!("switch `{}` off too, or keep `{}` on", on.effect, off.effect),
                );
            }
        }
    }
}
