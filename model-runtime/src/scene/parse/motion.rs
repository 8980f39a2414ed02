//! The coordinates' motion: `[prescribed]` (fixed, rate, spin-up, rate ramp, table) and
//! `[initial]`, combined so that a prescribed coordinate starts where its motion does.

use std::collections::BTreeMap;
use std::ops::Range;

use toml::de::DeValue;

use super::reader::{kind_of, owned, Cx, Rule, Section, Val};
use crate::scene::error::SceneError;
use crate::scene::model_info::{CoordKind, ModelInfo};
use crate::scene::profiles::{CubicSpline, Motion, SplineError};
use crate::scene::schema::{InitialCondition, PrescribedCoordinate};

pub(super) const MOTION_KINDS: &[&str] = &["fixed", "rate", "spinup", "rate-ramp", "table"];
/// Parsed but not yet combined with the initial conditions.
pub(super) enum MotionSpec {
    Fixed,
    Rate {
        omega: f64,
    },
    Spinup {
        omega: f64,
        ts: f64,
    },
    RateRamp {
        omega: f64,
        ts: f64,
        stop_at_corner: bool,
    },
    Table(CubicSpline),
}

impl MotionSpec {
    fn kind(&self) -> &'static str {
        match self {
            MotionSpec::Fixed => "fixed",
            MotionSpec::Rate { .. } => "rate",
            MotionSpec::Spinup { .. } => "spinup",
            MotionSpec::RateRamp { .. } => "rate-ramp",
            MotionSpec::Table(_) => "table",
        }
    }
}

pub(super) fn resolve_prescribed(
    cx: &mut Cx,
    root: &Section,
    model: &ModelInfo,
) -> Option<Vec<(String, MotionSpec)>> {
    let Some((key_span, v)) = root.get("prescribed") else {
        return Some(Vec::new());
    };
    let sec = cx.table("prescribed", key_span, v, "[prescribed]".to_string())?;
    let odes: Vec<String> = model
        .coordinates
        .iter()
        .filter(|c| c.kind == CoordKind::Ode)
        .map(|c| c.name.clone())
        .collect();
    let mut out = Vec::new();
    let mut ok = true;
    for (k, span, val) in sec.entries() {
        match model.coordinate(k) {
            None => {
                cx.unknown_in(&sec, span, "coordinate in [prescribed]", k, &odes);
                ok = false;
                continue;
            }
            Some(c) if c.kind == CoordKind::Field => {
                cx.invalid(
                    span,
                    format!("`{k}` is a modal field and cannot be prescribed"),
                    format!("coordinates that can be prescribed: {}", odes.join(", ")),
                );
                ok = false;
                continue;
            }
            Some(_) => {}
        }
        match motion_spec(cx, &format!("prescribed.{k}"), span, val) {
            Some(spec) => out.push((k.to_string(), spec)),
            None => ok = false,
        }
    }
    ok.then_some(out)
}

pub(super) fn motion_spec(
    cx: &mut Cx,
    key: &str,
    key_span: Range<usize>,
    v: &Val,
) -> Option<MotionSpec> {
    let kinds = owned(MOTION_KINDS);
    if let DeValue::String(s) = v.get_ref() {
        if s == "fixed" {
            return Some(MotionSpec::Fixed);
        }
        cx.invalid(
            v.span(),
            format!(
                "`{key}` must be a table {{ kind = ... }} (only \"fixed\" may be written alone)"
            ),
            format!("kinds: {}", kinds.join(", ")),
        );
        return None;
    }
    let sec = cx.table(key, key_span, v, format!("`{key}`"))?;
    let sec = Section {
        span: v.span(),
        ..sec
    };
    let kind = kind_of(cx, &sec, "prescribed motion", &kinds)?;
    let motion = match kind {
        "fixed" => {
            cx.check_keys(&sec, &["kind"]);
            MotionSpec::Fixed
        }
        "rate" => {
            cx.check_keys(&sec, &["kind", "omega"]);
            MotionSpec::Rate {
                omega: cx.required(&sec, "omega", Rule::Any, "the constant rate, rad/s")?,
            }
        }
        "spinup" => {
            cx.check_keys(&sec, &["kind", "omega", "ts"]);
            let omega = cx.required(&sec, "omega", Rule::Any, "the final rate Ωs, rad/s");
            let ts = cx.required(&sec, "ts", Rule::Positive, "the spin-up time Ts, s");
            MotionSpec::Spinup {
                omega: omega?,
                ts: ts?,
            }
        }
        "rate-ramp" => {
            cx.check_keys(&sec, &["kind", "omega", "ts", "stop_at_corner"]);
            let omega = cx.required(&sec, "omega", Rule::Any, "the final rate, rad/s");
            let ts = cx.required(&sec, "ts", Rule::Positive, "the ramp time Ts, s");
            let stop_at_corner = match sec.value("stop_at_corner") {
                Some(b) => cx.boolean(&sec.key_name("stop_at_corner"), b)?,
                None => true,
            };
            MotionSpec::RateRamp {
                omega: omega?,
                ts: ts?,
                stop_at_corner,
            }
        }
        _ => {
            cx.check_keys(&sec, &["kind", "points", "rate_start", "rate_end"]);
            let points = match sec.value("points") {
                Some(p) => cx.points(&sec.key_name("points"), p),
                None => {
                    cx.missing(
                        sec.span.clone(),
                        format!("`points` in {}", sec.name),
                        "points = [[t, position], ...]".to_string(),
                    );
                    None
                }
            };
            let rate_start = match sec.value("rate_start") {
                Some(r) => Some(cx.number(&sec.key_name("rate_start"), r, Rule::Any)?),
                None => None,
            };
            let rate_end = match sec.value("rate_end") {
                Some(r) => Some(cx.number(&sec.key_name("rate_end"), r, Rule::Any)?),
                None => None,
            };
            match CubicSpline::new(&points?, rate_start, rate_end) {
                Ok(s) => MotionSpec::Table(s),
                Err(
                    e @ (SplineError::TooFewPoints(_)
                    | SplineError::NotIncreasing { .. }
                    | SplineError::NotFinite(_)),
                ) => {
                    // `points()` already checked all of these; keep the message if it ever disagrees.
                    cx.invalid(sec.span.clone(), format!("`{key}`: {e}"), String::new());
                    return None;
                }
            }
        }
    };
    Some(motion)
}

pub(super) fn resolve_initial(
    cx: &mut Cx,
    root: &Section,
    model: &ModelInfo,
    modes: &BTreeMap<String, usize>,
    prescribed: &Option<Vec<(String, MotionSpec)>>,
    variant_known: bool,
) -> Option<Vec<InitialCondition>> {
    let len_of = |c: &crate::scene::model_info::CoordInfo| match c.kind {
        CoordKind::Ode => 1,
        CoordKind::Field => modes.get(&c.name).copied().unwrap_or(0),
    };
    let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut statics: Vec<String> = Vec::new();
    let mut ok = true;
    if let Some((key_span, v)) = root.get("initial") {
        let sec = cx.table("initial", key_span, v, "[initial]".to_string())?;
        let valid: Vec<String> = model
            .coordinates
            .iter()
            .flat_map(|c| [c.name.clone(), format!("{}_dot", c.name)])
            .collect();
        for (k, span, val) in sec.entries() {
            let (coord_name, is_rate) = match k.strip_suffix("_dot") {
                Some(base) if model.coordinate(base).is_some() => (base, true),
                _ => (k, false),
            };
            let Some(coord) = model.coordinate(coord_name) else {
                cx.unknown_in(&sec, span, "coordinate in [initial]", k, &valid);
                ok = false;
                continue;
            };
            if let Some(Some((_, spec))) = prescribed
                .as_ref()
                .map(|p| p.iter().find(|(n, _)| n == coord_name))
            {
                let sets_position = matches!(spec, MotionSpec::Table(_));
                if is_rate || sets_position {
                    cx.invalid(
                        span.clone(),
                        format!(
                            "`{k}` is set by the prescribed motion of `{coord_name}` (kind = \"{}\")",
                            spec.kind()
                        ),
                        format!("remove `{k}` from [initial]"),
                    );
                    ok = false;
                    continue;
                }
            }
            let key = format!("initial.{k}");
            // `"static"`: the position that balances the loads at t = 0 (solved by the
            // driver, which has the model).
            let is_prescribed = prescribed
                .as_ref()
                .is_some_and(|p| p.iter().any(|(n, _)| n == coord_name));
            if let DeValue::String(text) = val.get_ref() {
                let (position, text) = (!is_rate, text.as_ref());
                if !initial_text(cx, (&key, val, text), coord_name, position, is_prescribed) {
                    ok = false;
                } else if position {
                    statics.push(coord_name.to_string());
                }
                continue;
            }
            match coord.kind {
                CoordKind::Ode => match cx.number(&key, val, Rule::Any) {
                    Some(x) => {
                        values.insert(k.to_string(), vec![x]);
                    }
                    None => ok = false,
                },
                CoordKind::Field => {
                    let n = len_of(coord);
                    match initial_modes(
                        cx,
                        &key,
                        val,
                        coord_name,
                        n,
                        variant_known.then_some(modes),
                    ) {
                        None => ok = false,
                        Some(None) => {}
                        Some(Some(xs)) => {
                            values.insert(k.to_string(), xs);
                        }
                    }
                }
            }
        }
    }
    ok.then(|| {
        model
            .coordinates
            .iter()
            .map(|c| {
                let zeros = vec![0.0; len_of(c)];
                InitialCondition {
                    name: c.name.clone(),
                    kind: c.kind,
                    position_static: statics.contains(&c.name),
                    position: values
                        .get(&c.name)
                        .cloned()
                        .unwrap_or_else(|| zeros.clone()),
                    velocity: values
                        .get(&format!("{}_dot", c.name))
                        .cloned()
                        .unwrap_or(zeros),
                }
            })
            .collect()
    })
}

/// `[initial]` text for coordinate `coord_name` (`key = val`, its string `text`): only
/// `"static"` on a position that no motion holds, the position that balances the loads at
/// t = 0 (solved by the driver, which has the model). False after reporting anything else.
fn initial_text(
    cx: &mut Cx,
    (key, val, text): (&str, &Val, &str),
    coord_name: &str,
    position: bool,
    is_prescribed: bool,
) -> bool {
    if position && text == "static" && is_prescribed {
        cx.invalid(
            val.span(),
            format!("`{key}` = \"static\" on `{coord_name}`, which has a prescribed motion: the motion holds it, not the loads"),
            format!("give the initial position of `{coord_name}` as a number"),
        );
        false
    } else if position && text == "static" {
        cx.located.insert(key.to_string(), cx.at(val.span()));
        true
    } else {
        cx.invalid(
            val.span(),
            format!("`{key}` = \"{text}\" is not a valid initial value"),
            if !position {
                "give a number, or an array of one number per mode".to_string()
            } else {
                "give a number, an array of one number per mode, or \"static\" \
                 (the position that balances the loads at t = 0)"
                    .to_string()
            },
        );
        false
    }
}

/// `[initial]` values of field `coord_name`, one per mode (`n` of them in the chosen
/// variant, whose modes are None when the variant is unknown: its error already explains,
/// and the length cannot be checked). None after an error, Some(None) when unchecked.
fn initial_modes(
    cx: &mut Cx,
    key: &str,
    val: &Val,
    coord_name: &str,
    n: usize,
    variant: Option<&BTreeMap<String, usize>>,
) -> Option<Option<Vec<f64>>> {
    let expected = format!("an array of {n} numbers (one per mode of `{coord_name}`)");
    let items = cx.array(key, val, &expected)?;
    let Some(modes) = variant else {
        return Some(None);
    };
    if items.len() != n {
        let at = cx.at(val.span());
        cx.errors.push(SceneError::WrongLength {
            at,
            key: key.to_string(),
            expected: n,
            found: items.len(),
            why: format!(
                "`{coord_name}` has {n} modes in the chosen variant {}",
                crate::scene::model_info::Variant {
                    modes: modes.clone()
                }
            ),
        });
        return None;
    }
    let xs: Vec<Option<f64>> = items
        .iter()
        .enumerate()
        .map(|(i, x)| cx.number(&format!("{key}[{i}]"), x, Rule::Any))
        .collect();
    xs.into_iter().collect::<Option<Vec<f64>>>().map(Some)
}

/// Each prescribed coordinate's motion, starting from its initial position.
pub(super) fn prescribed_motions(
    specs: Vec<(String, MotionSpec)>,
    initial: &[InitialCondition],
) -> Vec<PrescribedCoordinate> {
    specs
        .into_iter()
        .map(|(name, spec)| {
            let position0 = initial
                .iter()
                .find(|c| c.name == name)
                .and_then(|c| c.position.first().copied())
                .unwrap_or(0.0);
            let motion = match spec {
                MotionSpec::Fixed => Motion::Fixed {
                    position: position0,
                },
                MotionSpec::Rate { omega } => Motion::Rate { position0, omega },
                MotionSpec::Spinup { omega, ts } => Motion::Spinup {
                    position0,
                    omega,
                    ts,
                },
                MotionSpec::RateRamp {
                    omega,
                    ts,
                    stop_at_corner,
                } => Motion::RateRamp {
                    position0,
                    omega,
                    ts,
                    stop_at_corner,
                },
                MotionSpec::Table(s) => Motion::Table(s),
            };
            PrescribedCoordinate { name, motion }
        })
        .collect()
}

/// The prescribed motion sets the coordinate's initial state; record it so the state
/// vector a driver builds from `initial` is consistent with the motion at t = 0.
pub(super) fn started_on_motions(
    initial: Vec<InitialCondition>,
    prescribed: &[PrescribedCoordinate],
) -> Vec<InitialCondition> {
    initial
        .into_iter()
        .map(|mut c| {
            if let Some(p) = prescribed.iter().find(|p| p.name == c.name) {
                let s = p.motion.state(0.0);
                c.position = vec![s.position];
                c.velocity = vec![s.velocity];
            }
            c
        })
        .collect()
}
