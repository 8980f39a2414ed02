//! The run's settings: `[solver]` (read against the integrators' table), `[damping]`,
//! `[validity]`, `[output]`, `[limits]` and `[study]`.

use std::path::{Path, PathBuf};

use super::reader::{owned, Cx, Rule, Section};
use crate::integrate::{Method, METHODS};
use crate::scene::schema::{
    Damping, Limits, OutputSettings, Solver, StudySettings, ValiditySettings, DEFAULT_ATOL,
    DEFAULT_EVERY, DEFAULT_RHO_INF, DEFAULT_RTOL, DEFAULT_RUNS_DIR, DEFAULT_SOE_TOL,
};

pub(super) const DAMPING_METHODS: &[&str] = &["soe", "full-memory"];
pub(super) const OUTPUT_KEYS: &[&str] = &["dir", "every", "plots"];
pub(super) const LIMIT_KEYS: &[&str] = &[
    "max_steps",
    "max_samples",
    "max_output_mb",
    "max_memory_mb",
    "max_wall_s",
];

pub(super) fn resolve_limits(cx: &mut Cx, root: &Section) -> Option<Limits> {
    let d = Limits::default();
    let Some((key_span, v)) = root.get("limits") else {
        return Some(d);
    };
    let sec = cx.table("limits", key_span, v, "[limits]".to_string())?;
    cx.check_keys(&sec, LIMIT_KEYS);
    let count = |cx: &mut Cx, key: &str, default: u64| -> Option<u64> {
        let Some(v) = sec.value(key) else {
            return Some(default);
        };
        let x = cx.number(&sec.key_name(key), v, Rule::Positive)?;
        if x.fract() != 0.0 || !(1.0..=1e18).contains(&x) {
            cx.invalid(
                v.span(),
                format!("`limits.{key}` must be a whole number from 1 to 1e18, got {x}"),
                String::new(),
            );
            return None;
        }
        Some(x as u64)
    };
    let max_steps = count(cx, "max_steps", d.max_steps);
    let max_samples = count(cx, "max_samples", d.max_samples);
    let max_output_mb = cx.optional(&sec, "max_output_mb", Rule::Positive, d.max_output_mb);
    let max_memory_mb = cx.optional(&sec, "max_memory_mb", Rule::Positive, d.max_memory_mb);
    let max_wall_s = match sec.value("max_wall_s") {
        Some(v) => Some(Some(cx.number("limits.max_wall_s", v, Rule::Positive)?)),
        None => Some(None),
    };
    Some(Limits {
        max_steps: max_steps?,
        max_samples: max_samples?,
        max_output_mb: max_output_mb?,
        max_memory_mb: max_memory_mb?,
        max_wall_s: max_wall_s?,
    })
}

/// `[study] reference = "file.csv"`, resolved against the scene file's folder.
pub(super) fn resolve_study(cx: &mut Cx, root: &Section, file: &str) -> Option<StudySettings> {
    let Some((key_span, v)) = root.get("study") else {
        return Some(StudySettings::default());
    };
    let sec = cx.table("study", key_span, v, "[study]".to_string())?;
    cx.check_keys(&sec, &["reference"]);
    let Some(r) = sec.value("reference") else {
        return Some(StudySettings::default());
    };
    let name = cx.string("study.reference", r)?;
    if name.is_empty() {
        cx.invalid(
            r.span(),
            "`study.reference` is empty".to_string(),
            "give a CSV file with a column t, e.g. \"reference/spinup.csv\"".to_string(),
        );
        return None;
    }
    cx.located
        .insert("study.reference".to_string(), cx.at(r.span()));
    let folder = Path::new(file).parent().unwrap_or(Path::new(""));
    Some(StudySettings {
        reference: Some(folder.join(name)),
    })
}

pub(super) fn resolve_solver(cx: &mut Cx, root: &Section, duration: Option<f64>) -> Option<Solver> {
    let Some((key_span, v)) = root.get("solver") else {
        return Some(Solver::default());
    };
    let sec = cx.table("solver", key_span, v, "[solver]".to_string())?;
    // The methods, their names and the keys each reads: the integrators' table.
    let solver_keys = Method::solver_keys();
    cx.check_keys(&sec, &solver_keys);
    let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
    let methods = owned(&names);
    let info = match sec.value("method") {
        None => Solver::default().method().info(),
        Some(m) => {
            let name = cx.string("solver.method", m)?;
            let Some(info) = METHODS.iter().find(|i| i.name == name) else {
                cx.unknown(m.span(), "solver method", name, &methods);
                return None;
            };
            cx.located
                .insert("solver.method".to_string(), cx.at(m.span()));
            info
        }
    };
    let method = info.name;
    let mut ok = true;
    for (k, span, _) in sec.entries() {
        if k != "method" && solver_keys.contains(&k) && !info.settings.contains(&k) {
            cx.invalid(
                span,
                format!("`solver.{k}` does not apply to method = \"{method}\""),
                format!("{method} takes: {}", info.settings.join(", ")),
            );
            ok = false;
        }
    }
    let fixed_dt = |cx: &mut Cx| -> Option<f64> {
        let dt = cx.required(
            &sec,
            "dt",
            Rule::Positive,
            &format!("{method} is a fixed-step method: set dt = STEP (s)"),
        )?;
        if let Some(d) = duration {
            if dt > d {
                let span = sec.value("dt").map_or(sec.span.clone(), |v| v.span());
                cx.invalid(
                    span,
                    format!("`solver.dt` ({dt}) is longer than the duration ({d})"),
                    String::new(),
                );
                return None;
            }
        }
        Some(dt)
    };
    let adaptive = |cx: &mut Cx| -> Option<(f64, f64, Option<f64>)> {
        let rtol = cx.optional(&sec, "rtol", Rule::OpenUnitInterval, DEFAULT_RTOL);
        let atol = cx.optional(&sec, "atol", Rule::Positive, DEFAULT_ATOL);
        let max_step = match sec.value("max_step") {
            Some(m) => Some(cx.number("solver.max_step", m, Rule::Positive)?),
            None => None,
        };
        Some((rtol?, atol?, max_step))
    };
    let solver = match info.method {
        Method::Rk4 => Solver::Rk4 { dt: fixed_dt(cx)? },
        Method::GeneralizedAlpha => {
            let dt = fixed_dt(cx);
            let rho_inf = cx.optional(&sec, "rho_inf", Rule::UnitInterval, DEFAULT_RHO_INF);
            Solver::GeneralizedAlpha {
                dt: dt?,
                rho_inf: rho_inf?,
            }
        }
        Method::Dopri5 => {
            let (rtol, atol, max_step) = adaptive(cx)?;
            Solver::Dopri5 {
                rtol,
                atol,
                max_step,
            }
        }
        Method::Esdirk => {
            let (rtol, atol, max_step) = adaptive(cx)?;
            Solver::Esdirk {
                rtol,
                atol,
                max_step,
            }
        }
    };
    ok.then_some(solver)
}

pub(super) fn resolve_damping(cx: &mut Cx, root: &Section) -> Option<Damping> {
    let Some((key_span, v)) = root.get("damping") else {
        return Some(Damping::default());
    };
    let sec = cx.table("damping", key_span, v, "[damping]".to_string())?;
    cx.check_keys(&sec, &["method", "tol"]);
    let method = match sec.value("method") {
        None => "soe",
        Some(m) => {
            let name = cx.string("damping.method", m)?;
            if !DAMPING_METHODS.contains(&name) {
                cx.unknown(m.span(), "damping method", name, &owned(DAMPING_METHODS));
                return None;
            }
            name
        }
    };
    if method == "full-memory" {
        if let Some((span, _)) = sec.get("tol") {
            cx.invalid(
                span,
                "`damping.tol` does not apply to method = \"full-memory\" (it is exact)"
                    .to_string(),
                "remove tol, or use method = \"soe\"".to_string(),
            );
            return None;
        }
        return Some(Damping::FullMemory);
    }
    // The kernel's construction accepts [1e-13, 0.1] (below 1e-13 its certified error is
    // round-off; above 0.1 it is no approximation): checked here, where the key is.
    let tol = cx.optional(&sec, "tol", Rule::OpenUnitInterval, DEFAULT_SOE_TOL)?;
    if !(1e-13..=0.1).contains(&tol) {
        let span = sec.value("tol").map_or(sec.span.clone(), |v| v.span());
        cx.invalid(
            span,
            format!("`damping.tol` = {tol:e} is outside [1e-13, 0.1]"),
            "the sum-of-exponentials kernel is built to a relative accuracy from 1e-13 to 0.1"
                .to_string(),
        );
        return None;
    }
    Some(Damping::Soe { tol })
}

pub(super) const VALIDITY_KEYS: &[&str] = &[
    "max_deflection_ratio",
    "max_pruned_ratio",
    "max_energy_balance_error",
    "blowup_deflection_ratio",
    "blowup_energy_balance_error",
];

pub(super) fn resolve_validity(cx: &mut Cx, root: &Section) -> Option<ValiditySettings> {
    let d = ValiditySettings::default();
    let Some((key_span, v)) = root.get("validity") else {
        return Some(d);
    };
    let sec = cx.table("validity", key_span, v, "[validity]".to_string())?;
    cx.check_keys(&sec, VALIDITY_KEYS);
    let ratio = match sec.value("max_deflection_ratio") {
        Some(v) => Some(cx.number("validity.max_deflection_ratio", v, Rule::Positive)?),
        None => None,
    };
    let pruned = match sec.value("max_pruned_ratio") {
        Some(v) => Some(cx.number("validity.max_pruned_ratio", v, Rule::Positive)?),
        None => None,
    };
    let energy = cx.optional(
        &sec,
        "max_energy_balance_error",
        Rule::Positive,
        d.max_energy_balance_error,
    );
    let blowup = cx.optional(
        &sec,
        "blowup_deflection_ratio",
        Rule::Positive,
        d.blowup_deflection_ratio,
    );
    let blowup_energy = cx.optional(
        &sec,
        "blowup_energy_balance_error",
        Rule::Positive,
        d.blowup_energy_balance_error,
    );
    Some(ValiditySettings {
        max_deflection_ratio: ratio,
        max_pruned_ratio: pruned,
        max_energy_balance_error: energy?,
        blowup_deflection_ratio: blowup?,
        blowup_energy_balance_error: blowup_energy?,
    })
}

pub(super) fn resolve_output(cx: &mut Cx, root: &Section, file: &str) -> Option<OutputSettings> {
    let default_dir = PathBuf::from(DEFAULT_RUNS_DIR).join(scene_stem(file));
    let Some((key_span, v)) = root.get("output") else {
        return Some(OutputSettings {
            dir: default_dir,
            every: DEFAULT_EVERY,
            plots: true,
        });
    };
    let sec = cx.table("output", key_span, v, "[output]".to_string())?;
    cx.check_keys(&sec, OUTPUT_KEYS);
    let dir = match sec.value("dir") {
        None => Some(default_dir),
        Some(d) => match cx.string("output.dir", d) {
            Some("") => {
                cx.invalid(
                    d.span(),
                    "`output.dir` is empty".to_string(),
                    "give a directory, e.g. \"runs/spinup\"".to_string(),
                );
                None
            }
            Some(s) => {
                cx.located.insert("output.dir".to_string(), cx.at(d.span()));
                Some(PathBuf::from(s))
            }
            None => None,
        },
    };
    let every = cx.optional(&sec, "every", Rule::Positive, DEFAULT_EVERY);
    let plots = match sec.value("plots") {
        None => Some(true),
        Some(p) => cx.boolean("output.plots", p),
    };
    Some(OutputSettings {
        dir: dir?,
        every: every?,
        plots: plots?,
    })
}

pub(super) fn scene_stem(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "scene".to_string())
}
