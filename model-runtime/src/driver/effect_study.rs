//! `flexarm effects`: what each effect costs in the right-hand side and what it changes
//! in the result, so a user can decide which effects a scene needs.
//!
//! Cost: the operations of the force groups that need the effect (counted by model-gen
//! in the code it writes, `Model::force_groups`: exact and machine-independent), and the
//! measured time of one `forces` call with only that effect's bit on, minus
//! the time with no bit on (the always-on terms), the best of several batches of many
//! calls (the minimum is the least disturbed by other work on the machine). Influence:
//! the scene run once as given, and once per effect the scene has on with that effect
//! alone turned off; the tip trajectories are taken from each run
//! in memory (`Summary::tips`) and compared at the sample times.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use super::{build_model, run_scene, DriverError, RunOptions};
use crate::model::Model;
use crate::output::{write_bars_svg, BarChart, BarPanel};
use crate::scene::Scene;

/// Calls per timed batch, and batches (the fastest one counts).
const CALLS: usize = 50_000;
const BATCHES: usize = 7;

/// One effect's cost and influence.
#[derive(Debug, Clone)]
pub struct EffectRow {
    pub name: String,
    /// Whether the scene has it on (only those are turned off for the influence).
    pub on_in_scene: bool,
    /// Extra time of one `forces` call with this effect's terms, ns (may be slightly
    /// negative for effects with few terms: timer noise).
    pub cost_ns: f64,
    /// `cost_ns` over the time of one call with every effect on.
    pub cost_share: f64,
    /// Time saved per call by turning this effect alone off from the scene's choice, ns
    /// (NaN when the scene has it off): it also counts the terms this effect shares with
    /// others (a term needs all its effects).
    pub saved_ns: f64,
    /// Operations of one `forces` call in the groups that need this effect (with any
    /// others): what turning it alone off saves from the all-on call.
    pub ops_needing: u64,
    /// `ops_needing` over the operations of the all-on call.
    pub ops_share: f64,
    /// Operations saved by turning it off from the scene's choice (None: off there).
    pub ops_saved: Option<u64>,
    pub influence: Outcome,
}

/// What turning the effect off did.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// The scene has it off already.
    OffInScene,
    /// The scene cannot run without it (e.g. a prescribed coordinate it carries): why.
    NotPossible(String),
    Measured(Influence),
}

/// The run without the effect against the scene's run.
#[derive(Debug, Clone)]
pub struct Influence {
    /// Relative change of max |tip| per field (field name, change); a field the reduced
    /// run does not have counts as 0 (change −1).
    pub peak_change: Vec<(String, f64)>,
    /// max over fields and samples of |tip − tip_full|, over the full run's max |tip|
    /// of that field.
    pub max_difference: f64,
    /// The reduced run stopped early (for instance it diverged): why.
    pub failure: Option<String>,
}

#[derive(Debug, Clone)]
pub struct EffectStudy {
    pub scene: String,
    /// Time of one `forces` call with no effect on, with all on, and with the scene's
    /// effects on, ns.
    pub baseline_ns: f64,
    pub all_ns: f64,
    pub scene_ns: f64,
    /// Operations of one `forces` call with no effect, all and the scene's effects on,
    /// and of one `mass` call with all and with the scene's effects on.
    pub baseline_ops: u64,
    pub all_ops: u64,
    pub scene_ops: u64,
    pub mass_ops: u64,
    pub scene_mass_ops: u64,
    /// The tip fields of the scene's run and their max |tip|.
    pub full_peaks: Vec<(String, f64)>,
    pub rows: Vec<EffectRow>,
    pub dir: PathBuf,
    /// An interrupt stopped the study: the rows after the first one marked
    /// [`NOT_RUN_INTERRUPTED`] were not measured.
    pub interrupted: bool,
}

/// The reason of an effect an interrupt left unmeasured.
pub const NOT_RUN_INTERRUPTED: &str = "not run: the study was interrupted";

/// Measure every effect of the scene's model; the runs go under the scene's output
/// directory (`without_<effect>/` for each reduced run).
pub fn study_effects(scene: &Scene, options: &RunOptions) -> Result<EffectStudy, DriverError> {
    let (model, _) = build_model(scene, options.basis)?;
    let desc = model.description().clone();
    let all = desc.all_effects();
    let scene_mask = desc
        .effects
        .iter()
        .enumerate()
        .filter(|(_, e)| scene.effect_enabled(e.name))
        .fold(0u64, |m, (k, _)| m | 1 << k);
    let [baseline_ns, all_ns, scene_ns] = time_forces(model.as_ref(), [0, all, scene_mask])?;
    let ops = |mask: u64| model.force_operations(mask).total();

    let mut quiet = options.clone();
    quiet.progress = false;
    let mut full_scene = scene.clone();
    full_scene.output.plots = false;
    let full = run_scene(&full_scene, &quiet)?;
    let full_tips = full.summary.tips.clone();
    let full_peaks: Vec<(String, f64)> = full_tips
        .iter()
        .map(|(f, x)| (f.clone(), max_abs(x)))
        .collect();

    let stop_requested =
        || super::interrupt::honoured(options.interruptible) && super::interrupt::requested();
    let mut rows = Vec::new();
    for (k, e) in desc.effects.iter().enumerate() {
        if stop_requested() {
            rows.push(EffectRow {
                name: e.name.to_string(),
                on_in_scene: scene.effect_enabled(e.name),
                cost_ns: f64::NAN,
                cost_share: f64::NAN,
                saved_ns: f64::NAN,
                ops_needing: 0,
                ops_share: f64::NAN,
                ops_saved: None,
                influence: Outcome::NotPossible(NOT_RUN_INTERRUPTED.into()),
            });
            continue;
        }
        // Each difference from timings taken in alternation, so that a change of the
        // machine's load during the study falls on both.
        let [base, alone] = time_forces(model.as_ref(), [0, 1 << k])?;
        let on_in_scene = scene.effect_enabled(e.name);
        let saved_ns = if on_in_scene {
            let [on, without] = time_forces(model.as_ref(), [scene_mask, scene_mask & !(1 << k)])?;
            on - without
        } else {
            f64::NAN
        };
        let cost_ns = alone - base;
        let influence = if on_in_scene {
            let mut s = full_scene.clone();
            s.name = format!("{}_without_{}", scene.name, e.name);
            s.output.dir = full.dir.join(format!("without_{}", e.name));
            for setting in &mut s.effects {
                if setting.name == e.name {
                    setting.enabled = false;
                }
            }
            let run = match run_scene(&s, &quiet) {
                Ok(r) => Ok((r.summary.tips, None)),
                Err(DriverError::RunFailed {
                    message, summary, ..
                }) => Ok((summary.tips, Some(message))),
                // Output trouble is the study's failure, not the effect's.
                Err(e @ DriverError::Output(_)) => return Err(e),
                Err(DriverError::Interrupted { .. }) => Err(NOT_RUN_INTERRUPTED.into()),
                Err(other) => Err(other.to_string()),
            };
            match run {
                Ok((tips, failure)) => Outcome::Measured(compare(&full_tips, &tips, failure)),
                Err(why) => Outcome::NotPossible(why),
            }
        } else {
            Outcome::OffInScene
        };
        let ops_needing = ops(all) - ops(all & !(1 << k));
        rows.push(EffectRow {
            name: e.name.to_string(),
            on_in_scene,
            cost_ns,
            cost_share: cost_ns / all_ns,
            saved_ns,
            ops_needing,
            ops_share: ops_needing as f64 / ops(all).max(1) as f64,
            ops_saved: on_in_scene.then(|| ops(scene_mask) - ops(scene_mask & !(1 << k))),
            influence,
        });
    }
    Ok(EffectStudy {
        scene: scene.name.clone(),
        baseline_ns,
        all_ns,
        scene_ns,
        baseline_ops: ops(0),
        all_ops: ops(all),
        scene_ops: ops(scene_mask),
        mass_ops: model.mass_operations(all).total(),
        scene_mass_ops: model.mass_operations(scene_mask).total(),
        full_peaks,
        rows,
        dir: full.dir,
        interrupted: stop_requested(),
    })
}

/// Best per-call time of `forces` with each mask, ns, batches of the masks alternating,
/// at a generic state (the generated code does not branch on values, so any finite
/// state times the same).
fn time_forces<const K: usize>(
    model: &dyn Model,
    masks: [u64; K],
) -> Result<[f64; K], DriverError> {
    let n = model.dim();
    let q: Vec<f64> = (0..n).map(|i| 0.01 * (1.0 + i as f64).sin()).collect();
    let u: Vec<f64> = (0..n).map(|i| 0.1 * (2.0 + i as f64).cos()).collect();
    let inputs = vec![0.1; model.description().inputs.len()];
    let frac = crate::products::FracProducts::of(model).kelvin_voigt(&q, &u);
    let mut f = vec![0.0; n];
    let mut best = [f64::INFINITY; K];
    for _ in 0..BATCHES {
        for (slot, &mask) in best.iter_mut().zip(&masks) {
            let start = Instant::now();
            for _ in 0..CALLS {
                model
                    .forces(
                        &crate::model::Point {
                            t: 0.0,
                            q: std::hint::black_box(&q),
                            u: &u,
                            inputs: &inputs,
                            frac: &frac,
                            effects: mask,
                        },
                        &mut f,
                    )
                    .map_err(|e| DriverError::Model(format!("forces: {e}")))?;
                std::hint::black_box(&f);
            }
            *slot = slot.min(start.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
        }
    }
    Ok(best)
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

fn compare(
    full: &[(String, Vec<f64>)],
    reduced: &[(String, Vec<f64>)],
    failure: Option<String>,
) -> Influence {
    let mut peak_change = Vec::new();
    let mut max_difference: f64 = 0.0;
    for (field, a) in full {
        let peak = max_abs(a);
        let b = reduced.iter().find(|(f, _)| f == field).map(|(_, x)| x);
        let peak_b = b.map_or(0.0, |b| max_abs(b));
        let rel = |x: f64| if peak > 0.0 { x / peak } else { 0.0 };
        peak_change.push((field.clone(), rel(peak_b - peak)));
        // Samples are at the same times (the output interval); a run that stopped
        // early is compared over what it has.
        let diff = a.iter().enumerate().fold(0.0_f64, |m, (i, x)| {
            let y = b.and_then(|b| b.get(i)).copied();
            match (b, y) {
                (Some(_), Some(y)) => m.max((x - y).abs()),
                (None, _) => m.max(x.abs()),
                (Some(_), None) => m,
            }
        });
        max_difference = max_difference.max(rel(diff));
    }
    Influence {
        peak_change,
        max_difference,
        failure,
    }
}

fn percent(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e4 {
        format!("{:+.3}%", 100.0 * x)
    } else {
        format!("{:+.2e}%", 100.0 * x)
    }
}

/// The study as a Markdown table (also what `flexarm effects` prints).
pub fn render_markdown(s: &EffectStudy) -> String {
    let mut out = String::new();
    let fields: Vec<&str> = s.full_peaks.iter().map(|(f, _)| f.as_str()).collect();
    let _ = writeln!(out, "# Effects of scene `{}`\n", s.scene);
    let _ = writeln!(
        out,
        "One `forces` call: {} operations ({:.0} ns) with no effect on (always-on terms), \
         {} ({:.0} ns) with all on, {} ({:.0} ns) with the scene's effects on; one `mass` \
         call: {} operations with all on, {} with the scene's effects on.",
        s.baseline_ops,
        s.baseline_ns,
        s.all_ops,
        s.all_ns,
        s.scene_ops,
        s.scene_ns,
        s.mass_ops,
        s.scene_mass_ops
    );
    let peaks: Vec<String> = s
        .full_peaks
        .iter()
        .map(|(f, p)| format!("max |{f}_tip| = {p:.4e} m"))
        .collect();
    if peaks.is_empty() {
        let _ = writeln!(out, "Scene's run: its model has no modal field (no tip).\n");
    } else {
        let _ = writeln!(out, "Scene's run: {}.\n", peaks.join(", "));
    }
    if s.rows.is_empty() {
        let _ = writeln!(
            out,
            "The model declares no effects (no `effect` in its spec): there is nothing to \
             turn off, so there is no table and no plot."
        );
        return out;
    }
    let _ = write!(
        out,
        "| effect | ops needing it | share of all-on ops | ops saved when off | alone: extra ns/call | share of all-on | saved when off: ns/call |"
    );
    for f in &fields {
        let _ = write!(out, " Δ max \\|{f}_tip\\| |");
    }
    let _ = writeln!(out, " max Δ tip / max tip | note |");
    let _ = write!(out, "|---|---:|---:|---:|---:|---:|---:|");
    for _ in &fields {
        let _ = write!(out, "---:|");
    }
    let _ = writeln!(out, "---:|---|");
    for r in &s.rows {
        let _ = write!(
            out,
            "| {} | {} | {:.1}% | {} | {:.1} | {:.1}% | {} |",
            r.name,
            r.ops_needing,
            100.0 * r.ops_share,
            r.ops_saved.map_or(String::new(), |o| o.to_string()),
            r.cost_ns,
            100.0 * r.cost_share,
            if r.saved_ns.is_nan() {
                String::new()
            } else {
                format!("{:.1}", r.saved_ns)
            }
        );
        match &r.influence {
            Outcome::Measured(inf) => {
                for f in &fields {
                    let c = inf
                        .peak_change
                        .iter()
                        .find(|(g, _)| g == f)
                        .map_or("".into(), |(_, c)| percent(*c));
                    let _ = write!(out, " {c} |");
                }
                let note = match &inf.failure {
                    Some(m) => format!(
                        "run failed: {}",
                        m.lines().next().unwrap_or("").replace('|', "/")
                    ),
                    None => String::new(),
                };
                let _ = writeln!(out, " {} | {note} |", percent(inf.max_difference));
            }
            Outcome::OffInScene | Outcome::NotPossible(_) => {
                for _ in &fields {
                    let _ = write!(out, " |");
                }
                let note = match &r.influence {
                    Outcome::NotPossible(why) if why == NOT_RUN_INTERRUPTED => why.clone(),
                    Outcome::NotPossible(why) => format!(
                        "cannot be off: {}",
                        why.lines().next().unwrap_or("").replace('|', "/")
                    ),
                    _ => "off in the scene".into(),
                };
                let _ = writeln!(out, " | {note} |");
            }
        }
    }
    let _ = writeln!(
        out,
        "\nOps: floating-point operations of one `forces` call (adds, multiplies, divides and \
         sin/cos calls, as model-gen writes them); needing it: those of the term groups \
         that carry this effect (with any others), i.e. what turning it alone off saves from \
         all on; saved when off: from the scene's choice. Alone: one call with only that effect's bit added to the always-on terms, minus \
         the always-on call; terms that need this effect and another are not in it. Saved \
         when off: the call with the scene's effects minus the call with this effect also off. Each time \
         is the best of {BATCHES} batches of {CALLS} calls; differences of a few ns are \
         timer noise. Influence: \
         the scene run with that effect alone off, against the scene's run, at the sample \
         times; a field the reduced run lacks counts as 0."
    );
    if s.interrupted {
        let _ = writeln!(
            out,
            "\n**Interrupted:** the rows marked `{NOT_RUN_INTERRUPTED}` were not measured."
        );
    }
    out
}

/// `effects.svg` in the study's directory: per effect, the share of the all-on force
/// operations that need it, and its influence (max Δ tip / max tip, log scale). Both come
/// from operation counts and runs, not timings, so the plot is the same on every machine.
/// `None` for a model with no effects: a chart of no bars says nothing (the table says
/// why).
pub fn write_plot(s: &EffectStudy) -> Result<Option<PathBuf>, DriverError> {
    if s.rows.is_empty() {
        return Ok(None);
    }
    let influence = s
        .rows
        .iter()
        .map(|r| match &r.influence {
            Outcome::Measured(i) => i.max_difference,
            _ => f64::NAN,
        })
        .collect();
    let title = format!("Effects of scene `{}`: cost and influence", s.scene);
    let chart = BarChart {
        title: &title,
        categories: s.rows.iter().map(|r| r.name.as_str()).collect(),
        panels: vec![
            BarPanel {
                y_label: "force ops needing it / all-on ops",
                values: s.rows.iter().map(|r| r.ops_share).collect(),
                log: false,
            },
            BarPanel {
                y_label: "max |Δ tip| / max |tip| when off",
                values: influence,
                log: true,
            },
        ],
    };
    let path = s.dir.join("effects.svg");
    write_bars_svg(&path, &chart)?;
    Ok(Some(path))
}

#[cfg(test)]
mod tests {
    //! Disabled groups are never evaluated. The generated code of model-runtime's own
    //! unit-test build reports each group it enters (`model::eval_counters`); a short run
    //! of a scene through the real driver, with one effect off at a time, must never
    //! enter a group that needs that effect, and must enter every group whose effects
    //! are all on.

    use crate::driver::{parse, run_scene, RunOptions};
    use crate::model::{eval_counters, Model};
    use crate::registry::{self, CompiledModel, CompiledVariant};

    /// Compiled here, not taken from crate `models`: generated code reports to the
    /// counters only in the unit-test build of the crate that compiles it.
    #[model_derive::model(spec = "../specs/flexible_arm.kane", modes(v = 4, w = 4))]
    pub struct FlexibleArm4;

    /// The registry's arm entry with this counting variant in place of the compiled ones.
    fn install_counting_arm() {
        let arm = models::MODELS
            .iter()
            .find(|m| m.name == "flexible_arm")
            .expect("the arm is compiled");
        let model: &'static CompiledModel = Box::leak(Box::new(CompiledModel {
            variants: &[CompiledVariant {
                type_name: "FlexibleArm4",
                modes: &[("v", 4), ("w", 4)],
                description: FlexibleArm4::description,
                build: |p, b| Ok(Box::new(FlexibleArm4::new(p, b)?) as Box<dyn Model>),
            }],
            ..*arm
        }));
        registry::install(std::slice::from_ref(model));
    }

    /// A free arm (no prescribed coordinate, so every effect can be off) driven by a hub
    /// torque, under gravity, with a velocity field so every term is live; the
    /// coordinates the effect `off` carries start at 0. `method` is
    /// the solver: generalized-α also calls the analytic force Jacobians.
    fn scene_text(method: &str, off: &str) -> String {
        format!(
            r#"
model = "flexible_arm"
modes = {{ v = 4, w = 4 }}
duration = 0.01

[initial]
v = [0.01, 0.0, 0.0, 0.0]
v_dot = [0.1, 0.0, 0.0, 0.0]
theta_dot = 1.0
{w}{d}
[inputs]
T = {{ kind = "constant", value = 0.5 }}

[solver]
method = "{method}"
{step}

[output]
every = 0.005
plots = false
"#,
            step = if method == "dopri5" { "" } else { "dt = 1e-3" },
            // A coordinate an effect carries is gone when it is off: no initial value.
            w = if off.contains("vertical") {
                ""
            } else {
                "w = [0.01, 0.0, 0.0, 0.0]\nw_dot = [0.1, 0.0, 0.0, 0.0]\n"
            },
            d = if off.contains("hub_translation") {
                ""
            } else {
                "d_dot = 0.1\n"
            },
        )
    }

    #[test]
    fn groups_of_an_effect_that_is_off_are_never_entered() {
        install_counting_arm();
        let tmp = tempfile::tempdir().expect("temp dir");
        let desc = FlexibleArm4::description();
        let masks: Vec<u64> = FlexibleArm4::FORCE_GROUPS.iter().map(|g| g.mask).collect();
        let all = desc.all_effects();
        let mut checked = 0;
        for method in ["dopri5", "generalized-alpha"] {
            // None: all on, then each effect alone off.
            let cases = std::iter::once(None).chain(desc.effects.iter().map(|e| Some(e.name)));
            for off in cases {
                let quoted = off.map(|e| format!("\"{e}\"")).unwrap_or_default();
                let mut scene = parse(&scene_text(method, &quoted), "counters.toml")
                    .unwrap_or_else(|e| panic!("scene: {}", e.render()));
                // Switched off here, not in the text: alone, `vertical` off would be a
                // scene error (`vw_coupling` needs w), and this test wants each alone.
                for e in &mut scene.effects {
                    if Some(e.name.as_str()) == off {
                        e.enabled = false;
                    }
                }
                scene.output.dir = tmp
                    .path()
                    .join(format!("{method}_{}", off.unwrap_or("all")));
                let on = off.map_or(all, |e| {
                    all & !(1 << desc.effects.iter().position(|x| x.name == e).unwrap())
                });
                eval_counters::take();
                let report = run_scene(&scene, &RunOptions::default())
                    .unwrap_or_else(|e| panic!("{method}, {off:?} off: {e}"));
                let counts = eval_counters::take();
                // The summary names the effects that were evaluated.
                let names: Vec<&str> = desc
                    .effects
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| on & (1 << k) != 0)
                    .map(|(_, e)| e.name)
                    .collect();
                assert_eq!(report.summary.effects_on, names, "{method}, {off:?} off");
                let functions: &[&str] = if method == "dopri5" {
                    &["forces"]
                } else {
                    &["forces", "force_jacobians"]
                };
                for function in functions {
                    for &mask in &masks {
                        let n = counts
                            .get(&("FlexibleArm4", function, mask))
                            .copied()
                            .unwrap_or(0);
                        if mask & on == mask {
                            assert!(n > 0, "{method}, {off:?} off: {function} group {mask:#x} (all its effects on) never entered");
                        } else {
                            assert_eq!(n, 0, "{method}, {off:?} off: {function} group {mask:#x} entered {n} times");
                        }
                        checked += 1;
                    }
                }
                // Nothing but this model's groups was reported.
                assert!(counts
                    .keys()
                    .all(|(m, _, mask)| *m == "FlexibleArm4" && masks.contains(mask)));
            }
        }
        println!("{checked} (run, function, group) pairs checked");
    }

    /// The count itself: `force_operations` of a mask is the sum over the groups the
    /// counters see entered by one `forces` call with that mask.
    #[test]
    fn one_forces_call_enters_exactly_the_groups_it_is_charged_for() {
        let desc = FlexibleArm4::description();
        let arm = FlexibleArm4::new(&desc.defaults(), crate::model::Basis::default())
            .expect("arm builds");
        let n = desc.dim();
        let (q, mut f) = (vec![0.01; n], vec![0.0; n]);
        let inputs = vec![0.1; desc.inputs.len()];
        for mask in [0, desc.all_effects(), 0b1010_1010, 0b0101_0101] {
            eval_counters::take();
            arm.forces(
                &crate::model::Point {
                    t: 0.0,
                    q: &q,
                    u: &q,
                    inputs: &inputs,
                    frac: &q,
                    effects: mask,
                },
                &mut f,
            )
            .expect("forces");
            let entered: crate::model::OpCount = eval_counters::take()
                .iter()
                .map(|((_, _, m), k)| {
                    assert_eq!(*k, 1);
                    FlexibleArm4::FORCE_GROUPS
                        .iter()
                        .find(|g| g.mask == *m)
                        .expect("a known group")
                        .ops
                })
                .sum();
            assert_eq!(entered, arm.force_operations(mask), "mask {mask:#b}");
        }
    }

    /// The generated `agent_forces` equals the trait's difference method
    /// (`agent_forces_by_difference`: f − f without the agent) to rounding, at random
    /// states and effect masks, for every effect bit and input; and it enters only the
    /// groups of its effect bit (the counters).
    #[test]
    fn agent_forces_equal_the_difference_method() {
        use crate::model::{agent_forces_by_difference, Agent, Point};
        let desc = FlexibleArm4::description();
        let arm = FlexibleArm4::new(&desc.defaults(), crate::model::Basis::default())
            .expect("arm builds");
        let n = desc.dim();
        // xorshift64*: uniform in [-1, 1).
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        let agents: Vec<Agent> = (0..desc.effects.len() as u32)
            .map(Agent::Effect)
            .chain((0..desc.inputs.len()).map(Agent::Input))
            .collect();
        let mut worst = 0.0_f64;
        for case in 0..200 {
            let q: Vec<f64> = (0..n).map(|_| 0.05 * uniform()).collect();
            let u: Vec<f64> = (0..n).map(|_| 2.0 * uniform()).collect();
            let frac: Vec<f64> = (0..n).map(|_| uniform()).collect();
            let inputs: Vec<f64> = desc.inputs.iter().map(|_| uniform()).collect();
            let on = if case % 2 == 0 {
                desc.all_effects()
            } else {
                ((uniform() + 1.0) * 1e6) as u64 & desc.all_effects()
            };
            let at = Point {
                t: 0.2,
                q: &q,
                u: &u,
                inputs: &inputs,
                frac: &frac,
                effects: on,
            };
            let mut full = vec![0.0; n];
            arm.forces(&at, &mut full).expect("forces");
            let scale = full.iter().fold(1e-300_f64, |a, x| a.max(x.abs()));
            for &agent in &agents {
                let (mut cheap, mut diff) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                eval_counters::take();
                arm.agent_forces(&at, agent, &full, &mut cheap)
                    .expect("agent forces");
                for ((_, function, mask), _) in eval_counters::take() {
                    assert_eq!(function, "agent_forces");
                    assert_eq!(mask & on, mask, "{agent:?}: group {mask:#x} is off");
                    if let Agent::Effect(b) = agent {
                        assert_ne!(mask & (1 << b), 0, "{agent:?}: group {mask:#x}");
                    }
                }
                agent_forces_by_difference(&arm, &at, agent, &full, &mut diff).expect("difference");
                let e = cheap
                    .iter()
                    .zip(&diff)
                    .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()))
                    / scale;
                assert!(e <= 1e-12, "case {case}, {agent:?}, effects {on:#x}: {e:e}");
                worst = worst.max(e);
            }
        }
        println!("worst difference over the largest force: {worst:.1e}");
    }
}
