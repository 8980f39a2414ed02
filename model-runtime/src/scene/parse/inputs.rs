//! `[inputs]`: one profile per input of the model (constant, step, ramps, bang-bang,
//! table, sine).

use std::collections::BTreeMap;
use std::ops::Range;

use toml::de::DeValue;

use super::reader::{kind_of, owned, Cx, Rule, Section, Val};
use crate::scene::model_info::ModelInfo;
use crate::scene::profiles::Profile;
use crate::scene::schema::InputSetting;

pub(super) const PROFILE_KINDS: &[&str] = &[
    "constant",
    "step",
    "ramp",
    "smooth-ramp",
    "bang-bang",
    "table",
    "sine",
];
pub(super) fn resolve_inputs(
    cx: &mut Cx,
    root: &Section,
    model: &ModelInfo,
) -> Option<Vec<InputSetting>> {
    let mut given: BTreeMap<&str, Profile> = BTreeMap::new();
    let mut ok = true;
    if let Some((key_span, v)) = root.get("inputs") {
        let sec = cx.table("inputs", key_span, v, "[inputs]".to_string())?;
        for (k, span, val) in sec.entries() {
            if !model.inputs.iter().any(|i| i == k) {
                cx.unknown_in(&sec, span, "input", k, &model.inputs);
                ok = false;
                continue;
            }
            match profile(cx, &format!("inputs.{k}"), span, val) {
                Some(p) => {
                    given.insert(k, p);
                }
                None => ok = false,
            }
        }
    }
    ok.then(|| {
        model
            .inputs
            .iter()
            .map(|name| InputSetting {
                name: name.clone(),
                profile: given
                    .remove(name.as_str())
                    .unwrap_or(Profile::Constant { value: 0.0 }),
            })
            .collect()
    })
}

pub(super) fn profile(cx: &mut Cx, key: &str, key_span: Range<usize>, v: &Val) -> Option<Profile> {
    if matches!(v.get_ref(), DeValue::Integer(_) | DeValue::Float(_)) {
        return Some(Profile::Constant {
            value: cx.number(key, v, Rule::Any)?,
        });
    }
    let kinds = owned(PROFILE_KINDS);
    let sec = match v.get_ref() {
        DeValue::Table(_) => cx.table(key, key_span, v, format!("`{key}`"))?,
        _ => {
            cx.wrong_type(key, v, "a number (constant) or a table { kind = ... }");
            return None;
        }
    };
    let sec = Section {
        span: v.span(),
        ..sec
    };
    let kind = kind_of(cx, &sec, "input profile", &kinds)?;
    let p = match kind {
        "constant" => {
            cx.check_keys(&sec, &["kind", "value"]);
            Profile::Constant {
                value: cx.required(&sec, "value", Rule::Any, "the constant value")?,
            }
        }
        "step" => {
            cx.check_keys(&sec, &["kind", "amplitude", "t_step", "offset"]);
            let amplitude = cx.required(&sec, "amplitude", Rule::Any, "the size of the step");
            let t_step = cx.required(&sec, "t_step", Rule::NonNegative, "the time of the step, s");
            let offset = cx.optional(&sec, "offset", Rule::Any, 0.0);
            Profile::Step {
                amplitude: amplitude?,
                t_step: t_step?,
                offset: offset?,
            }
        }
        "ramp" | "smooth-ramp" => {
            cx.check_keys(&sec, &["kind", "amplitude", "t_start", "t_end", "offset"]);
            let amplitude = cx.required(&sec, "amplitude", Rule::Any, "the total change");
            let t_start = cx.optional(&sec, "t_start", Rule::NonNegative, 0.0);
            let t_end = cx.required(&sec, "t_end", Rule::Positive, "the time the ramp ends, s");
            let offset = cx.optional(&sec, "offset", Rule::Any, 0.0);
            let (amplitude, t_start, t_end, offset) = (amplitude?, t_start?, t_end?, offset?);
            if !cx.ordered(&sec, ("t_start", t_start), ("t_end", t_end)) {
                return None;
            }
            if kind == "ramp" {
                Profile::Ramp {
                    amplitude,
                    t_start,
                    t_end,
                    offset,
                }
            } else {
                Profile::SmoothRamp {
                    amplitude,
                    t_start,
                    t_end,
                    offset,
                }
            }
        }
        "bang-bang" => {
            cx.check_keys(&sec, &["kind", "amplitude", "t_start", "t_switch", "t_end"]);
            let amplitude =
                cx.required(&sec, "amplitude", Rule::Any, "the magnitude of both pulses");
            let t_start = cx.optional(&sec, "t_start", Rule::NonNegative, 0.0);
            let t_switch = cx.required(
                &sec,
                "t_switch",
                Rule::Positive,
                "the time the sign flips, s",
            );
            let t_end = cx.required(
                &sec,
                "t_end",
                Rule::Positive,
                "the time the input returns to 0, s",
            );
            let (amplitude, t_start, t_switch, t_end) = (amplitude?, t_start?, t_switch?, t_end?);
            if !cx.ordered(&sec, ("t_start", t_start), ("t_switch", t_switch))
                || !cx.ordered(&sec, ("t_switch", t_switch), ("t_end", t_end))
            {
                return None;
            }
            Profile::BangBang {
                amplitude,
                t_start,
                t_switch,
                t_end,
            }
        }
        "table" => {
            cx.check_keys(&sec, &["kind", "points"]);
            match sec.value("points") {
                Some(p) => Profile::Table {
                    points: cx.points(&sec.key_name("points"), p)?,
                },
                None => {
                    cx.missing(
                        sec.span.clone(),
                        format!("`points` in {}", sec.name),
                        "points = [[t, value], ...]".to_string(),
                    );
                    return None;
                }
            }
        }
        _ => {
            cx.check_keys(&sec, &["kind", "amplitude", "frequency", "phase", "offset"]);
            let amplitude = cx.required(&sec, "amplitude", Rule::Any, "the amplitude");
            let frequency = cx.required(&sec, "frequency", Rule::Positive, "the frequency, Hz");
            let phase = cx.optional(&sec, "phase", Rule::Any, 0.0);
            let offset = cx.optional(&sec, "offset", Rule::Any, 0.0);
            Profile::Sine {
                amplitude: amplitude?,
                frequency: frequency?,
                phase: phase?,
                offset: offset?,
            }
        }
    };
    Some(p)
}
