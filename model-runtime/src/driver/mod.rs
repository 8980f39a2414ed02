//! The driver: a resolved [`Scene`] on a compiled model becomes a run.
//!
//! * [`plan`](plan::plan): which coordinates are unknowns and which are driven
//!   (prescribed motions, or removed because an effect that carries them is off), the
//!   initial state, input profiles, the effect mask, the damping law (α = 1: Kelvin–Voigt,
//!   D^α q = q̇; α < 1: a Caputo operator with memory, SOE or full), and the energy
//!   channels.
//! * The integrated system: the unknowns' equations with the driven coordinates'
//!   motions substituted, and one extra coordinate per energy channel (work of each input,
//!   of each moving drive, energy removed by each dissipative effect), integrated with the
//!   motion so the energy balance is checked to the integrator's tolerance.
//! * The run: [`run_scene`] writes `timeseries.csv` as it goes, the SVG plots and last
//!   `summary.json` (status `failed` with the reason if the integration stopped).
//! * [`linearize`](linearize::linearize) and
//!   [`natural_frequencies`](linearize::natural_frequencies) for `flexarm modes` and
//!   `flexarm linearize`.
//!
//! Energy balance: E = uᵀ M u / 2 + V(q) over every coordinate (driven ones included);
//! the residual E(t) − E(0) − Σ work(t) + Σ dissipated(t) is reported relative to the
//! largest energy that moved during the run (see [`Summary::energy_balance_scale_j`]).

mod core;
pub mod effect_study;
pub mod interrupt;
pub mod linearize;
pub mod plan;
pub mod preflight;
mod record;
mod reduced;
mod validity;

use crate::output::stderr_line;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::Instant;

use serde::Serialize;

use crate::fractional::{DampingDerivative, FractionalError};
use crate::integrate::{Flow, IntegrateError, Integrator, Method, Quantity, Stats};
use crate::model::{Basis, Model, ModelError};
use crate::output::{write_svg, OutputError, RunDir};
use crate::registry::{self, CompiledModel, RegistryError};
use crate::scene::Scene;

pub use linearize::{linearize, natural_frequencies, Frequencies, Linearization};
pub use plan::{plan, Channel, ChannelKind, DampingLaw, Held, Plan};
pub use record::{peak, Peak};
pub use validity::ValiditySummary;

use record::{header, Recorder};
use reduced::{FracTrace, ProgressState, ReducedSystem};

#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    #[error(transparent)]
    Registry(#[from] RegistryError),
    #[error("{0}")]
    Model(String),
    #[error("{message}")]
    Setup { message: String },
    #[error("fractional damping: {0}")]
    Fractional(#[from] FractionalError),
    #[error("output: {0}")]
    Output(#[from] OutputError),
    #[error("integrator settings: {0}")]
    Integrator(IntegrateError),
    /// A scene value refused before the run (preflight) or by the model, located at its key.
    #[error("{}", render_scene_errors(.0))]
    Scene(crate::scene::SceneErrors),
    /// Stopped by an interrupt; the files in `dir` are whole and `summary.json` says
    /// `interrupted`.
    #[error("run interrupted at t = {t} s (partial results in {})", dir.display())]
    Interrupted {
        t: f64,
        dir: PathBuf,
        summary: Box<Summary>,
    },
    /// The integration stopped; the files in `dir` hold everything computed before, and
    /// `summary.json` says `failed`.
    #[error("{message}\n(partial results in {})", dir.display())]
    RunFailed {
        message: String,
        dir: PathBuf,
        summary: Box<Summary>,
    },
}

/// Settings of a run that are not part of the scene.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub basis: Basis,
    /// The run talks to a person: a progress bar on a terminal (progress lines otherwise)
    /// and hints on stderr.
    pub progress: bool,
    /// Ctrl-C / SIGTERM stop the run cleanly ([`interrupt`]); for command-line runs, not
    /// for library users with their own signal handling.
    pub interruptible: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            basis: Basis::Eigenfunctions,
            progress: false,
            interruptible: false,
        }
    }
}

/// The energy balance's absolute floor, relative to the largest |T| + |V| of the run:
/// below it the balance resolves nothing (the solvers' tolerances are 1e-8 and finer, the
/// energies are sums of terms of that size), so a smaller scale is not divided by.
pub(crate) const ENERGY_FLOOR: f64 = 1e-9;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    Completed,
    Failed,
    /// Stopped by Ctrl-C or SIGTERM; the files hold everything up to `t_end`.
    Interrupted,
}

/// Why a run stopped early.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    pub message: String,
    /// Time at which the integrator gave up.
    pub t: f64,
    /// The equation or state entry at fault, when known (e.g. `equation of v4`).
    pub equation: Option<String>,
    /// Time of the last accepted step and the state there.
    pub t_last_accepted: f64,
    pub state: BTreeMap<String, f64>,
}

/// Contents of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub status: RunStatus,
    pub error: Option<Failure>,
    pub scene: String,
    pub description: Option<String>,
    pub model: String,
    pub modes: BTreeMap<String, usize>,
    pub basis: String,
    pub duration: f64,
    /// Time of the last sample written.
    pub t_end: f64,
    pub samples: u64,
    /// Per signal: `max_abs_<field>_tip`, `max_abs_<field>_tip_t`, `final_<field>_tip`,
    /// and the same for each prescribed coordinate's drive force `<name>_drive`.
    #[serde(flatten)]
    pub signals: BTreeMap<String, f64>,
    #[serde(rename = "energy_initial_J")]
    pub energy_initial_j: f64,
    #[serde(rename = "energy_final_J")]
    pub energy_final_j: f64,
    /// Integrated work of each input and each moving drive, J.
    #[serde(rename = "work_J")]
    pub work_j: BTreeMap<String, f64>,
    /// Energy removed by each dissipative effect that is on, J.
    #[serde(rename = "dissipated_J")]
    pub dissipated_j: BTreeMap<String, f64>,
    /// max over samples of |E(t) − E(0) − work(t) + dissipated(t)| / scale.
    pub energy_balance_error: f64,
    /// The same at the last sample.
    pub energy_balance_error_final: f64,
    #[serde(rename = "energy_balance_error_abs_J")]
    pub energy_balance_error_abs_j: f64,
    /// The scale: the largest of kinetic energy, |V(t) − V(0)|, and each |work| or
    /// dissipated energy, over all samples.
    #[serde(rename = "energy_balance_scale_J")]
    pub energy_balance_scale_j: f64,
    /// What `energy_balance_error` is relative to: `"relative"` (the scale above) or
    /// `"absolute_floor"` (a run that exchanges almost no energy, e.g. one at rest, is
    /// measured against `ENERGY_FLOOR` times the energy its state holds, not against
    /// its own vanishing scale).
    pub energy_balance_measure: &'static str,
    #[serde(rename = "energy_balance_floor_J")]
    pub energy_balance_floor_j: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evals: u64,
    /// Model force evaluations per right-hand side: 1 plus one per input or dissipation
    /// channel (the energy bookkeeping; for a generated model each of those is an
    /// `agent_forces` call, the agent's terms only, so pricing it as a whole `forces`
    /// call, as the studies' operation counts do, is an upper bound).
    pub force_evals_per_rhs: u64,
    pub jacobian_evals: u64,
    pub lu_factorizations: u64,
    pub newton_iterations: u64,
    /// Wall time of the whole run (model tables, integration, files), s.
    pub wall_s: f64,
    pub integration_wall_s: f64,
    pub effects_on: Vec<String>,
    pub effects_off: Vec<String>,
    pub unknowns: Vec<String>,
    pub prescribed: Vec<String>,
    /// Coordinates removed because an effect that carries them is off.
    pub removed: Vec<String>,
    pub damping: DampingSummary,
    /// Relative error of the sum-of-exponentials kernel against t^(−α)/Γ(1−α) over
    /// [δ, T], from its construction; 0 for full memory and Kelvin–Voigt, null when the
    /// internal damping is off. The history part of D^α q is in error by at most this
    /// times ∫ k(t−s)|q'(s)| ds (docs/fractional-damping.md).
    pub fractional_kernel_error: Option<f64>,
    /// Estimated time-step error of D^α q: max over accepted steps of the error that the
    /// cubic term of q (its third divided difference, read off the operator) causes in
    /// the piecewise-quadratic scheme, relative to max |D^α q|; O(h^(3−α)), 1–2× the true
    /// error in the tests. 0 for Kelvin–Voigt (D¹q = q̇ exactly), null when off.
    pub fractional_step_error: Option<f64>,
    /// The validity monitor: deflection over length against the ordering's bound, the
    /// energy balance against its threshold (`[validity]` in the scene).
    pub validity: ValiditySummary,
    /// Validity bounds crossed, and problems writing the plots (the run itself is
    /// unaffected by the latter).
    pub warnings: Vec<String>,
    /// The resolved scene, every default filled in (solver settings included).
    pub resolved_scene: Scene,
    /// Per field, its tip history at the samples (the `<field>_tip` column), kept in memory
    /// for the studies that compare runs; not written to summary.json.
    #[serde(skip)]
    pub tips: Vec<(String, Vec<f64>)>,
}

#[derive(Debug, Clone, Serialize)]
pub struct DampingSummary {
    /// `off`, `kelvin-voigt` or `fractional`.
    pub law: String,
    pub alpha: Option<f64>,
    pub method: Option<String>,
    /// Max relative error of the history kernel (0 when exact).
    pub kernel_error_bound: f64,
    /// Number K of exponentials of the history kernel (SOE only).
    pub kernel_terms: Option<usize>,
    /// [δ, T]: the arguments over which the kernel error holds (SOE only).
    pub kernel_range: Option<[f64; 2]>,
    /// The step-error estimate in the units of D^α q (fractional only).
    pub step_error_abs: Option<f64>,
}

/// What a finished run leaves besides its files.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub dir: PathBuf,
    pub summary: Summary,
    pub stats: Stats,
}

/// Build the scene's model from the registry (parameters in description order).
pub fn build_model(
    scene: &Scene,
    basis: Basis,
) -> Result<(Box<dyn Model>, &'static CompiledModel), DriverError> {
    let compiled = registry::find_model(&scene.model)?;
    let variant = registry::variant(compiled, &scene.modes)?;
    let desc = (variant.description)();
    let mut values = desc.defaults();
    for p in &scene.parameters {
        if let Some(k) = desc.parameter_index(&p.name) {
            values[k] = p.value;
        }
    }
    let model = variant.build(&values, basis).map_err(|e| match e {
        ModelError::Parameter {
            name,
            value,
            constraint,
        } => DriverError::Scene(crate::scene::SceneErrors(vec![scene.error_at(
            &format!("parameters.{name}"),
            format!(
                "parameter `{name}` = {value} is not valid: {}",
                match constraint {
                    crate::model::Constraint::UnitInterval => "it must lie in (0, 1]",
                    crate::model::Constraint::Positive => "it must be positive",
                    crate::model::Constraint::NonNegative => "it must be non-negative",
                    crate::model::Constraint::Any => "it must be finite",
                }
            ),
            String::new(),
        )])),
        // Building the tables fails only through the parameters' values.
        other => DriverError::Scene(crate::scene::SceneErrors(vec![scene.error_at(
            "parameters",
            format!(
                "model `{}` cannot be built with these parameters: {other}",
                scene.model
            ),
            "check the magnitudes of the parameters set here against the model's units".into(),
        )])),
    })?;
    Ok((model, compiled))
}

/// Run a scene on the compiled model it names.
pub fn run_scene(scene: &Scene, options: &RunOptions) -> Result<RunReport, DriverError> {
    let start = Instant::now();
    let (model, compiled) = build_model(scene, options.basis)?;
    run_model(scene, model.as_ref(), compiled, options, start)
}

/// Run a scene on a given model; `start` is when the run began (for `wall_s`).
pub fn run_model(
    scene: &Scene,
    model: &dyn Model,
    compiled: &CompiledModel,
    options: &RunOptions,
    start: Instant,
) -> Result<RunReport, DriverError> {
    let mut plan = plan::plan(scene, model, compiled)?;
    let pre = preflight_hook(scene, model, &mut plan, options)?;
    let operator = match plan.damping {
        DampingLaw::Fractional { alpha, method } => {
            // One history per modal coordinate and per product of coordinates.
            let products = crate::products::FracProducts::of(model);
            let nm = plan.modal.len();
            let mut op = DampingDerivative::new(alpha, nm + products.len(), method)?;
            let mut x0: Vec<f64> = plan.modal.iter().map(|&i| plan.q0[i]).collect();
            x0.resize(nm + products.len(), 0.0);
            products.values(&plan.q0, &mut x0[nm..]);
            op.reset(0.0, &x0)?;
            Some(op)
        }
        _ => None,
    };
    let mut damping = DampingSummary {
        law: match plan.damping {
            DampingLaw::Off => "off",
            DampingLaw::KelvinVoigt => "kelvin-voigt",
            DampingLaw::Fractional { .. } => "fractional",
        }
        .into(),
        alpha: match plan.damping {
            DampingLaw::Off => None,
            DampingLaw::KelvinVoigt => Some(1.0),
            DampingLaw::Fractional { alpha, .. } => Some(alpha),
        },
        method: match plan.damping {
            DampingLaw::Fractional { method, .. } => Some(format!("{method:?}")),
            _ => None,
        },
        kernel_error_bound: operator.as_ref().map_or(0.0, |o| o.kernel_error_bound()),
        kernel_terms: None,
        kernel_range: None,
        step_error_abs: None,
    };
    if let Some(k) = operator
        .as_ref()
        .and_then(|o| o.operator())
        .and_then(|o| o.history_kernel())
    {
        damping.kernel_terms = Some(k.len());
        damping.kernel_range = Some([k.min_arg(), k.max_arg()]);
    }

    let run_dir = RunDir::create(&scene.output.dir).map_err(|e| {
        let help = match e {
            // The message says what to do.
            OutputError::Busy { .. } => String::new(),
            _ => "give a directory that can be created and written (not an existing file)".into(),
        };
        DriverError::Scene(crate::scene::SceneErrors(vec![scene.error_at(
            "output.dir",
            format!("cannot use the output directory: {e}"),
            help,
        )]))
    })?;
    let csv = run_dir.timeseries(&header(&plan))?;
    let trace = Rc::new(RefCell::new(FracTrace::new(
        plan.modal.len() + model.frac_products().len(),
    )));
    let mut sys = ReducedSystem::new(model, &plan, operator, trace.clone());
    if options.progress {
        let explicit = plan.method.is_explicit().then(|| plan.method.name());
        sys.progress = Some(ProgressState::new(plan.duration, &scene.name, explicit));
    }
    sys.stiffness = validity::StiffnessWatch::new(model, &plan);
    let monitor = validity::ValidityMonitor::new(model, &plan, options.basis, &scene.validity)?;
    let mut rec = Recorder::new(model, &plan, csv, trace, scene.output.plots, monitor);
    let nr = sys.reduced_dim();
    let mut q = vec![0.0; nr];
    let mut v = vec![0.0; nr];
    for (k, &i) in plan.free.iter().enumerate() {
        q[k] = plan.q0[i];
        v[k] = plan.u0[i];
    }
    let mut integ_options = plan.options.clone();
    integ_options.max_wall_s = scene.limits.max_wall_s;
    if options.interruptible {
        match interrupt::install() {
            Ok(()) => integ_options.stop = Some(interrupt::flag()),
            Err(e) => stderr_line!("warning: Ctrl-C will not stop this run cleanly: {e}"),
        }
    } else if interrupt::honoured(false) {
        integ_options.stop = Some(interrupt::flag());
    }
    let mut integ = Integrator::new(plan.method, integ_options).map_err(DriverError::Integrator)?;
    let t_int = Instant::now();
    let mut interrupted = false;
    let mut result =
        integ.integrate_second_order(&mut sys, 0.0, &mut q, &mut v, plan.duration, |t, y| {
            rec.sample(t, y)?;
            if interrupt::honoured(options.interruptible) && interrupt::requested() {
                interrupted = true;
                return Ok(Flow::Stop);
            }
            // A blown-up state is stopped here rather than integrated on to overflow.
            Ok(if rec.validity.blown_up() {
                Flow::Stop
            } else {
                Flow::Continue
            })
        });
    let integration_wall_s = t_int.elapsed().as_secs_f64();
    // Heard between samples (inside a step, a Newton iteration): the files end at the
    // last sample, as when the observer stops the run.
    if let Err(IntegrateError::Interrupted { t }) = result {
        interrupted = true;
        result = Ok(crate::integrate::Outcome {
            t,
            stopped_by_observer: true,
            stats: *integ.last_stats(),
        });
    }
    let pending = sys.take_pending();
    let collapsed = sys.stiffness.as_ref().and_then(|w| w.tripped);
    let step_error = sys.step_error.take();
    if let Some(p) = &mut sys.progress {
        p.finish();
    }
    let stats = *integ.last_stats();
    let reduced_names: Vec<String> = plan
        .free
        .iter()
        .map(|&i| plan.names[i].clone())
        .chain(plan.channels.iter().map(|c| c.column.clone()))
        .collect();
    // Failures an explicit method's stability limit can cause get the stiff mode named.
    let stiff_at = match &result {
        Err(IntegrateError::StepSizeUnderflow { t, h }) => Some((*t, Some(*h))),
        Err(IntegrateError::TooManySteps { t, .. }) | Err(IntegrateError::NonFinite { t, .. }) => {
            Some((*t, plan.options.step))
        }
        _ => None,
    };
    let mut failure = match (result, pending) {
        (Err(e), _) => Some(describe_failure(
            &e,
            &plan,
            &reduced_names,
            sys.last_accepted,
            &q,
            &v,
        )),
        (Ok(_), Some(e)) => Some(describe_failure(
            &IntegrateError::System {
                t: sys.last_accepted,
                source: e,
            },
            &plan,
            &reduced_names,
            sys.last_accepted,
            &q,
            &v,
        )),
        (Ok(_), None) => None,
    };
    let t_accepted = sys.last_accepted;
    drop(sys);

    let energy_error = relative(rec.max_residual, EnergyMeasure::of(&rec).denominator);
    let verdict = rec.validity.verdict(model, energy_error, plan.method);
    let blown_up_at = verdict
        .failure
        .as_ref()
        .filter(|_| failure.is_none() && rec.validity.blown_up())
        .map(|(t, _, _)| (*t, plan.options.step));
    if let (Some(f), Some((t, h))) = (failure.as_mut(), collapsed) {
        // The watch stopped the run through the system's pending error: say what it saw.
        f.message = format!(
            "run stopped at t = {t} s: step-size collapse, {} steps in a row held near {}'s \
             stability limit (h = {h:e})\nstate at the last accepted step (t = {} s): {}",
            validity::StiffnessWatch::STEPS,
            plan.method.name(),
            f.t_last_accepted,
            shown_state(&f.state)
        );
        f.equation = Some("stiffness".into());
        if let Some(note) = validity::stiffness_note(model, &plan, t, Some(h)) {
            f.message = format!("{}\n{note}", f.message);
        }
    } else if let (Some(f), Some((t, h))) = (failure.as_mut(), stiff_at) {
        if let Some(note) = validity::stiffness_note(model, &plan, t, h) {
            f.message = format!("{}\n{note}", f.message);
        }
    }
    let mut failure = failure.or_else(|| {
        verdict.failure.as_ref().map(|(t, what, message)| {
            let t = if t.is_finite() { *t } else { rec.t_last };
            let state = state_map(&plan, &reduced_names, &q, &v);
            Failure {
                message: format!(
                    "run failed at t = {t} s: {message}\nstate at the last accepted step \
                     (t = {t_accepted} s): {}",
                    shown_state(&state)
                ),
                t,
                equation: Some(what.clone()),
                t_last_accepted: t_accepted,
                state,
            }
        })
    });
    if let (Some(f), Some((t, h))) = (failure.as_mut(), blown_up_at) {
        if let Some(note) = validity::stiffness_note(model, &plan, t, h) {
            f.message = format!("{}\n{note}", f.message);
        }
    }
    let mut warnings = pre.warnings;
    warnings.extend(verdict.warnings);
    if scene.output.plots {
        for (file, plot) in rec.plots(&plan) {
            if let Err(e) = write_svg(&run_dir.path(file), &plot) {
                warnings.push(format!("{file}: {e}"));
            }
        }
    }
    let fractional_errors = match plan.damping {
        DampingLaw::Off => None,
        DampingLaw::KelvinVoigt => Some((0.0, 0.0)),
        DampingLaw::Fractional { .. } => {
            damping.step_error_abs = step_error.as_ref().map(|m| m.absolute());
            Some((
                damping.kernel_error_bound,
                step_error.as_ref().map_or(0.0, |m| m.relative()),
            ))
        }
    };
    let end = RunEnd {
        stats: &stats,
        failure,
        validity: verdict.summary,
        damping,
        fractional_errors,
        warnings,
    };
    let timing = Timing {
        start,
        integration_wall_s,
    };
    let mut summary = summarize(scene, &plan, &rec, end, options, timing);
    if interrupted && summary.error.is_none() {
        summary.status = RunStatus::Interrupted;
    }
    let dir = run_dir.dir().to_path_buf();
    run_dir.finish(rec.into_csv(), &summary)?;
    if summary.status == RunStatus::Interrupted {
        return Err(DriverError::Interrupted {
            t: summary.t_end,
            dir,
            summary: Box::new(summary),
        });
    }
    match &summary.error {
        Some(f) => Err(DriverError::RunFailed {
            message: f.message.clone(),
            dir,
            summary: Box::new(summary),
        }),
        None => Ok(RunReport {
            dir,
            summary,
            stats,
        }),
    }
}

/// The rendered errors without the leading `error: ` the binaries add.
fn render_scene_errors(e: &crate::scene::SceneErrors) -> String {
    let text = e.render();
    text.strip_prefix("error: ")
        .unwrap_or(&text)
        .trim_end()
        .to_string()
}

/// The preflight of a scene alone: build its model and plan, estimate, check; no run.
pub(crate) fn preflight_scene(scene: &Scene) -> Result<preflight::Preflight, DriverError> {
    let (model, compiled) = build_model(scene, Basis::Eigenfunctions)?;
    let mut plan = plan::plan(scene, model.as_ref(), compiled)?;
    preflight_hook(scene, model.as_ref(), &mut plan, &RunOptions::default())
}

/// Preflight of a planned run (its estimate is checked against the scene's limits, which
/// also bound the integrator's steps); hints go to stderr when the run talks there.
fn preflight_hook(
    scene: &Scene,
    model: &dyn Model,
    plan: &mut Plan,
    options: &RunOptions,
) -> Result<preflight::Preflight, DriverError> {
    let explicit = plan.method.is_explicit();
    let rho = explicit
        .then(|| linearize::linearize(model, plan, 0.0).ok())
        .flatten()
        .and_then(|lin| {
            let ev = linearize::state_eigenvalues(&lin.a)?;
            ev.iter()
                .map(|z| z.norm())
                .filter(|r| r.is_finite())
                .reduce(f64::max)
        });
    let pre = preflight::check(scene, plan, header(plan).len(), rho).map_err(DriverError::Scene)?;
    plan.options.max_steps = scene.limits.max_steps;
    // A command-line run says what it found before it starts, bar or no bar: a stiffness
    // warning read only at the end of an hour-long run is read too late.
    if options.progress || options.interruptible {
        for w in &pre.warnings {
            stderr_line!("warning: {w}");
        }
    }
    Ok(pre)
}

/// How a run ended: the integrator's counts, the failure if any, and what the monitors
/// and the damping report.
struct RunEnd<'a> {
    stats: &'a Stats,
    failure: Option<Failure>,
    validity: ValiditySummary,
    damping: DampingSummary,
    fractional_errors: Option<(f64, f64)>,
    warnings: Vec<String>,
}

/// When the run started, and how long the integration itself took.
struct Timing {
    start: Instant,
    integration_wall_s: f64,
}

fn summarize(
    scene: &Scene,
    plan: &Plan,
    rec: &Recorder,
    end: RunEnd,
    options: &RunOptions,
    timing: Timing,
) -> Summary {
    let RunEnd {
        stats,
        failure,
        validity,
        damping,
        fractional_errors,
        warnings,
    } = end;
    let Timing {
        start,
        integration_wall_s,
    } = timing;
    let mut signals = BTreeMap::new();
    let mut put = |name: String, series: &[f64]| {
        let p = rec.peak(series);
        signals.insert(format!("max_abs_{name}"), p.value);
        signals.insert(format!("max_abs_{name}_t"), p.t);
        signals.insert(
            format!("final_{name}"),
            series.last().copied().unwrap_or(f64::NAN),
        );
    };
    for (k, (field, _)) in plan.fields.iter().enumerate() {
        put(format!("{field}_tip"), &rec.tips[k]);
    }
    for (k, h) in plan.held.iter().filter(|h| h.prescribed).enumerate() {
        put(format!("{}_drive", plan.names[h.index]), &rec.drives[k]);
    }
    let mut work_j = BTreeMap::new();
    let mut dissipated_j = BTreeMap::new();
    for (k, c) in plan.channels.iter().enumerate() {
        let value = rec.channel_last[k];
        match c.kind {
            ChannelKind::Input(i) => work_j.insert(plan.input_names[i].clone(), value),
            ChannelKind::Motion(h) => work_j.insert(plan.names[plan.held[h].index].clone(), value),
            ChannelKind::Dissipation(_) => dissipated_j.insert(
                c.column.trim_start_matches("dissipated_").to_string(),
                value,
            ),
        };
    }
    let EnergyMeasure {
        name: measure,
        denominator,
        floor,
    } = EnergyMeasure::of(rec);
    let rel = |x: f64| relative(x, denominator);
    Summary {
        status: if failure.is_some() {
            RunStatus::Failed
        } else {
            RunStatus::Completed
        },
        error: failure,
        scene: scene.name.clone(),
        description: scene.description.clone(),
        model: scene.model.clone(),
        modes: scene.modes.clone(),
        basis: format!("{:?}", options.basis).to_lowercase(),
        duration: scene.duration,
        t_end: rec.t_last,
        samples: rec.samples,
        signals,
        energy_initial_j: rec.e0,
        energy_final_j: rec.e_last,
        work_j,
        dissipated_j,
        energy_balance_error: rel(rec.max_residual),
        energy_balance_error_final: rel(rec.last_residual.abs()),
        energy_balance_error_abs_j: rec.max_residual,
        energy_balance_scale_j: rec.scale,
        energy_balance_measure: measure,
        energy_balance_floor_j: floor,
        steps: stats.steps,
        rejected_steps: stats.rejected_steps,
        rhs_evals: stats.rhs_evaluations,
        force_evals_per_rhs: 1 + plan
            .channels
            .iter()
            .filter(|c| !matches!(c.kind, ChannelKind::Motion(_)))
            .count() as u64,
        jacobian_evals: stats.jacobian_evaluations,
        lu_factorizations: stats.lu_factorizations,
        newton_iterations: stats.newton_iterations,
        wall_s: start.elapsed().as_secs_f64(),
        integration_wall_s,
        effects_on: plan.effects_on(),
        effects_off: plan.effects_off(),
        unknowns: plan.free.iter().map(|&i| plan.names[i].clone()).collect(),
        prescribed: plan
            .held
            .iter()
            .filter(|h| h.prescribed)
            .map(|h| plan.names[h.index].clone())
            .collect(),
        removed: plan
            .held
            .iter()
            .filter(|h| !h.prescribed)
            .map(|h| plan.names[h.index].clone())
            .collect(),
        damping,
        fractional_kernel_error: fractional_errors.map(|e| e.0),
        fractional_step_error: fractional_errors.map(|e| e.1),
        validity,
        warnings,
        resolved_scene: scene.clone(),
        tips: plan
            .fields
            .iter()
            .zip(&rec.tips)
            .map(|((field, _), series)| (field.clone(), series.clone()))
            .collect(),
    }
}

/// A message a person can act on: when, what, which equation, and the state there.
fn describe_failure(
    e: &IntegrateError,
    plan: &Plan,
    reduced: &[String],
    t_last: f64,
    q: &[f64],
    v: &[f64],
) -> Failure {
    let nr = reduced.len();
    let name_of = |k: usize| reduced.get(k).cloned().unwrap_or_else(|| format!("#{k}"));
    let (t, what, equation) = match e {
        IntegrateError::NonFinite {
            t,
            component,
            quantity,
        } => {
            let c = *component;
            let (what, eq) = match (quantity, plan.method) {
                (Quantity::Derivative, Method::GeneralizedAlpha) => (
                    "non-finite force".to_string(),
                    Some(format!("equation of {}", name_of(c))),
                ),
                (Quantity::Derivative, _) if c >= nr => (
                    "non-finite acceleration".to_string(),
                    Some(format!("equation of {}", name_of(c - nr))),
                ),
                (Quantity::Derivative, _) => (
                    "non-finite rate".to_string(),
                    Some(format!("rate of {}", name_of(c))),
                ),
                (Quantity::State, _) if c >= nr => (
                    "non-finite state".to_string(),
                    Some(format!("{}_dot", name_of(c - nr))),
                ),
                (Quantity::State, _) => ("non-finite state".to_string(), Some(name_of(c))),
            };
            (*t, what, eq)
        }
        IntegrateError::StepSizeUnderflow { t, h } => (
            *t,
            format!(
                "step size too small (h = {h:e}, below 16 ε |t| or no advance at all): the \
                 solution is too stiff or singular here"
            ),
            None,
        ),
        IntegrateError::NewtonFailure { t, h, reason } => (
            *t,
            format!("Newton iteration failed (h = {h:e}): {reason}"),
            None,
        ),
        IntegrateError::TooManySteps { t, max_steps } => {
            (*t, format!("step limit of {max_steps} reached"), None)
        }
        IntegrateError::Stalled {
            t,
            mean_step,
            window,
            steps_to_go,
            max_steps,
        } => (
            *t,
            format!(
                "no progress: the mean step over the last {window} steps is {mean_step:e} s, \
                 so the end needs about {steps_to_go:.1e} more steps, past `[limits] \
                 max_steps` = {max_steps}; the solution is too stiff or too fast for this \
                 method and tolerance here (the step has collapsed)"
            ),
            None,
        ),
        IntegrateError::WallClock { t, limit_s } => (
            *t,
            format!(
                "wall-clock limit of {limit_s} s reached (`[limits] max_wall_s` or --max-wall)"
            ),
            None,
        ),
        IntegrateError::Interrupted { t } => (*t, "interrupted".to_string(), None),
        IntegrateError::System { t, source } => {
            let eq = source
                .equation
                .clone()
                .or_else(|| source.component.map(|c| format!("row of {}", name_of(c))));
            (
                *t,
                format!("model evaluation failed: {}", source.message),
                eq,
            )
        }
        IntegrateError::Observer { t, source } => (
            *t,
            format!("computing or writing the sample failed: {source}"),
            source
                .downcast_ref::<crate::integrate::SystemError>()
                .and_then(|e| {
                    e.equation
                        .clone()
                        .or_else(|| e.component.map(|c| format!("row of {}", name_of(c))))
                }),
        ),
        IntegrateError::InvalidInput(m) => (0.0, format!("invalid integrator input: {m}"), None),
    };
    let state = state_map(plan, reduced, q, v);
    let message = format!(
        "run failed at t = {t} s: {what}{}\nstate at the last accepted step (t = {t_last} s): {}",
        equation
            .as_ref()
            .map(|e| format!(" in the {e}"))
            .unwrap_or_default(),
        shown_state(&state)
    );
    Failure {
        message,
        t,
        equation,
        t_last_accepted: t_last,
        state,
    }
}

/// The unknowns and their rates by name.
fn state_map(plan: &Plan, reduced: &[String], q: &[f64], v: &[f64]) -> BTreeMap<String, f64> {
    let mut state = BTreeMap::new();
    for (k, name) in reduced.iter().enumerate().take(plan.n_free()) {
        state.insert(name.clone(), q.get(k).copied().unwrap_or(f64::NAN));
        state.insert(format!("{name}_dot"), v.get(k).copied().unwrap_or(f64::NAN));
    }
    state
}

fn shown_state(state: &BTreeMap<String, f64>) -> String {
    let shown: Vec<String> = state.iter().map(|(k, x)| format!("{k} = {x:e}")).collect();
    shown.join(", ")
}

/// What the energy balance is measured against: the largest energy that moved, or, for a
/// run where (nearly) nothing moved, `ENERGY_FLOOR` times the energy the state holds, so a
/// run at rest does not read 100 % error.
struct EnergyMeasure {
    name: &'static str,
    denominator: f64,
    floor: f64,
}

impl EnergyMeasure {
    fn of(rec: &Recorder) -> Self {
        let floor = ENERGY_FLOOR * rec.held;
        let (name, denominator) = if rec.scale >= floor {
            ("relative", rec.scale)
        } else {
            ("absolute_floor", floor)
        };
        EnergyMeasure {
            name,
            denominator,
            floor,
        }
    }
}

/// x relative to the energy balance's scale (infinite when nothing moved but x is not 0).
fn relative(x: f64, scale: f64) -> f64 {
    if scale > 0.0 {
        x / scale
    } else if x == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Load a scene file against the compiled models.
pub fn load(path: &Path) -> Result<Scene, crate::scene::SceneErrors> {
    crate::scene::load_scene(path, &registry::model_infos())
}

/// Parse scene text (`file` names it in messages and gives the default output name).
pub fn parse(text: &str, file: &str) -> Result<Scene, crate::scene::SceneErrors> {
    crate::scene::parse_scene(text, file, &registry::model_infos())
}

/// Linearization of a scene's model at t = 0 (its initial state, drives at their motion).
pub fn linearize_scene(scene: &Scene, basis: Basis) -> Result<(Plan, Linearization), DriverError> {
    let (model, compiled) = build_model(scene, basis)?;
    linearize_model(scene, model.as_ref(), compiled)
}

/// [`linearize_scene`] on a given model (the preview's interpreted one, for instance).
pub fn linearize_model(
    scene: &Scene,
    model: &dyn Model,
    compiled: &CompiledModel,
) -> Result<(Plan, Linearization), DriverError> {
    let plan = plan::plan(scene, model, compiled)?;
    let lin = linearize::linearize(model, &plan, 0.0)
        .map_err(|e| linearize::locate_failure(scene, &plan, 0.0, e))?;
    Ok((plan, lin))
}

/// The natural frequencies of a scene's linearization ([`linearize_scene`]), a failure
/// located at the scene line it comes from.
pub fn scene_frequencies(
    scene: &Scene,
    plan: &Plan,
    lin: &Linearization,
) -> Result<Frequencies, DriverError> {
    natural_frequencies(lin).map_err(|e| linearize::locate_failure(scene, plan, lin.t, e))
}
