//! ODE integrators for the generated models.
//!
//! Two kinds of systems: first-order [`OdeSystem`] `y' = F(t, y)` and mechanical
//! [`SecondOrderSystem`] `M(q) q̈ = f(t, q, q̇)`. Four methods ([`Method`]):
//!
//! | name | kind | order | for |
//! |---|---|---|---|
//! | `rk4` | classical Runge–Kutta, fixed step | 4 | reference runs, smooth non-stiff |
//! | `dopri5` | Dormand–Prince 5(4), adaptive, dense output | 5 | non-stiff (default choice) |
//! | `esdirk` | Kennedy–Carpenter ARK4(3)6L\[2\]SA-ESDIRK, adaptive | 4 | stiff (many modes, stiff damping) |
//! | `generalized-alpha` | Chung–Hulbert, fixed step, second-order form | 2 | structural dynamics with controlled damping of unresolved modes |
//!
//! One driver ([`Integrator`]) handles what all share: breakpoints (no step crosses one;
//! stages ending on it see the inputs' left limit, the method restarts from the right
//! limit), output samples at exact times passed to an observer as soon as they exist, the
//! per-step hook, step limits, statistics, and errors (never a silent NaN).
//!
//! Hand-written rather than taken from a crate: see `docs/integrators.md` (no crate offers
//! state-dependent mass matrices, breakpoints, accepted-step hooks, generalized-α and
//! allocation-free stepping together). The step loops allocate nothing: every buffer is
//! sized when a run starts.

mod control;
mod dense;
mod dopri5;
mod esdirk;
mod generalized_alpha;
mod guard;
mod methods;
mod rk4;
mod system;
pub(crate) use system::mass_diagnosis;

#[cfg(test)]
mod tests;

use std::fmt;
use std::str::FromStr;

pub use dense::MassView;
pub use guard::StopFlag;
pub use methods::{MethodInfo, METHODS};
pub use system::{OdeSystem, SecondOrderAdapter, SecondOrderSystem, SystemError};

use control::{above, NonFinite};

/// What the observer returns when its own work (e.g. writing a file) fails.
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// The observer's answer: go on, or end the run here (not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    Rk4,
    Dopri5,
    Esdirk,
    GeneralizedAlpha,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::Rk4,
        Method::Dopri5,
        Method::Esdirk,
        Method::GeneralizedAlpha,
    ];

    /// Its row of the integrators' table.
    pub const fn info(self) -> &'static MethodInfo {
        &METHODS[self as usize]
    }

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// Classical order of the solution (global error `O(h^order)`).
    pub fn order(self) -> u32 {
        self.info().order
    }

    /// Adaptive methods control the step from `rtol`/`atol` unless `Options::step` is set.
    pub(crate) fn is_adaptive(self) -> bool {
        self.info().adaptive
    }

    /// Explicit methods are bounded by the stiffest mode (`MethodInfo::stability_boundary`).
    pub(crate) fn is_explicit(self) -> bool {
        !self.info().implicit
    }

    /// Every `[solver]` key some method reads.
    pub(crate) fn solver_keys() -> Vec<&'static str> {
        methods::solver_keys()
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = IntegrateError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                IntegrateError::InvalidInput(format!(
                    "unknown integrator {s:?}; expected one of {}",
                    methods::names().join(", ")
                ))
            })
    }
}

/// Settings of a run. `Options::default()` suits a mechanical model in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance (adaptive step control; Newton convergence for implicit methods).
    pub rtol: f64,
    /// Absolute tolerance, same role; must be positive.
    pub atol: f64,
    /// Fixed step size. Required by `rk4` and `generalized-alpha`; for `dopri5`/`esdirk`
    /// it switches step control off (convergence studies).
    pub step: Option<f64>,
    /// First step of an adaptive run; `None` = Hairer's estimate.
    pub initial_step: Option<f64>,
    pub max_step: f64,
    /// Adaptive runs fail with `StepSizeUnderflow` below `max(min_step, 16 ε |t|)`.
    pub min_step: f64,
    /// Limit on attempted (accepted + rejected) steps.
    pub max_steps: u64,
    /// Generalized-α spectral radius at infinite frequency, in `[0, 1]`.
    pub rho_inf: f64,
    /// Times of input discontinuities; no step crosses one. Need not be sorted.
    pub breakpoints: Vec<f64>,
    /// Observer is called at `t0 + k · interval` (exactly); `None` = at every step end.
    pub sample_interval: Option<f64>,
    /// Newton iterations per implicit stage before the attempt counts as failed.
    pub newton_max_iterations: usize,
    /// Components of the first-order state left out of the local error estimate:
    /// quadratures that nothing else reads (energy bookkeeping), so that adding them
    /// cannot change the steps the solution takes. Out-of-range indices are ignored.
    pub error_excluded: Vec<usize>,
    /// Read before every attempt and every Newton iteration: once raised, the run ends
    /// with [`IntegrateError::Interrupted`] at the last accepted state.
    pub stop: Option<StopFlag>,
    /// Wall-clock limit of the run, s: past it the run ends with
    /// [`IntegrateError::WallClock`]. `None`: no limit.
    pub max_wall_s: Option<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: 1e-9,
            step: None,
            initial_step: None,
            max_step: f64::INFINITY,
            min_step: 0.0,
            max_steps: 1_000_000,
            rho_inf: 0.9,
            breakpoints: Vec::new(),
            sample_interval: None,
            newton_max_iterations: 8,
            error_excluded: Vec::new(),
            stop: None,
            max_wall_s: None,
        }
    }
}

/// Counters of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub steps: u64,
    pub rejected_steps: u64,
    /// Evaluations of `F` (first-order) or of the force (generalized-α), finite
    /// differences included.
    pub rhs_evaluations: u64,
    pub jacobian_evaluations: u64,
    pub lu_factorizations: u64,
    pub newton_iterations: u64,
}

/// How a successful run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Time of the returned state: `t_end`, or the sample at which the observer stopped.
    pub t: f64,
    pub stopped_by_observer: bool,
    pub stats: Stats,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    State,
    Derivative,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::State => "state",
            Quantity::Derivative => "derivative",
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum IntegrateError {
    #[error("non-finite {quantity} at t = {t}, component {component}")]
    NonFinite {
        t: f64,
        component: usize,
        quantity: Quantity,
    },
    #[error("step size underflow at t = {t} (h = {h:e})")]
    StepSizeUnderflow { t: f64, h: f64 },
    #[error("Newton iteration did not converge at t = {t} (h = {h:e}): {reason}")]
    NewtonFailure { t: f64, h: f64, reason: String },
    #[error("reached the limit of {max_steps} steps at t = {t}")]
    TooManySteps { t: f64, max_steps: u64 },
    /// The step has collapsed: over the last `window` attempts the run advanced so little
    /// that reaching its end would take more steps than its limit leaves.
    #[error(
        "no progress at t = {t}: the mean step over the last {window} steps is {mean_step:e}, \
         about {steps_to_go:.1e} more steps to the end, past the limit of {max_steps}"
    )]
    Stalled {
        t: f64,
        mean_step: f64,
        window: u64,
        steps_to_go: f64,
        max_steps: u64,
    },
    /// The run's [`Options::stop`] flag was raised; the state is the last accepted one.
    #[error("interrupted at t = {t}")]
    Interrupted { t: f64 },
    #[error("wall-clock limit of {limit_s} s reached at t = {t}")]
    WallClock { t: f64, limit_s: f64 },
    #[error("model error at t = {t}: {source}")]
    System {
        t: f64,
        #[source]
        source: SystemError,
    },
    #[error("observer failed at t = {t}: {source}")]
    Observer {
        t: f64,
        #[source]
        source: ObserverError,
    },
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// Run-wide counters and the diagnosis of rejected trials.
pub(crate) struct Work {
    pub stats: Stats,
    /// Last non-finite value that made an adaptive trial fail (cleared on acceptance).
    pub nonfinite: Option<NonFinite>,
    /// Interrupt and wall-clock checks, polled by the loop and the Newton iterations.
    pub guard: guard::Guard,
}

impl Work {
    pub(crate) fn new(opts: &Options) -> Self {
        Work {
            stats: Stats::default(),
            nonfinite: None,
            guard: guard::Guard::new(opts.stop, opts.max_wall_s),
        }
    }

    /// `Err` when the run must end now (interrupt, wall clock); `t`: the time reached.
    pub(crate) fn poll(&mut self, t: f64) -> Result<(), IntegrateError> {
        self.guard.poll(t)
    }
}

/// One method's stepping, driven by [`drive`]. `S` is the system type it works on.
pub(crate) trait Stepper<S: ?Sized> {
    /// Set up at `(t0, y0)`; derivatives at `t_eval` (`t0`, or just above it if `t0` is a
    /// breakpoint).
    fn start(
        &mut self,
        sys: &mut S,
        t0: f64,
        t_eval: f64,
        y0: &[f64],
        work: &mut Work,
    ) -> Result<(), IntegrateError>;
    /// Forget stage/FSAL/acceleration data after a breakpoint; derivatives at `t_eval`.
    fn restart(&mut self, sys: &mut S, t_eval: f64, work: &mut Work) -> Result<(), IntegrateError>;
    fn proposed_step(&self) -> f64;
    /// Tries the step `[t, t_new]`. `Ok(true)`: accepted, state advanced. `Ok(false)`:
    /// rejected, state kept, proposal reduced.
    fn attempt(
        &mut self,
        sys: &mut S,
        t: f64,
        t_new: f64,
        at_break: bool,
        work: &mut Work,
    ) -> Result<bool, IntegrateError>;
    /// Current state (`(q, v)` for second-order methods).
    fn state(&self) -> &[f64];
    /// State at `t` inside the last accepted step.
    fn interpolate(&self, t: f64, out: &mut [f64]);
    /// Calls the system's accepted-step hook.
    fn notify_accepted(&mut self, sys: &mut S, t: f64);
}

/// Runs a method: one of the user's calls to [`Integrator`].
pub struct Integrator {
    method: Method,
    options: Options,
    last_stats: Stats,
}

impl Integrator {
    pub fn new(method: Method, options: Options) -> Result<Self, IntegrateError> {
        validate(method, &options)?;
        Ok(Self {
            method,
            options,
            last_stats: Stats::default(),
        })
    }

    pub fn method(&self) -> Method {
        self.method
    }

    pub fn options(&self) -> &Options {
        &self.options
    }

    /// Statistics of the last run, also when it failed.
    pub(crate) fn last_stats(&self) -> &Stats {
        &self.last_stats
    }

    /// Integrates `sys` from `(t0, y)` to `t_end`; `y` is overwritten with the final state
    /// (on error: with the last accepted state). `generalized-alpha` needs a second-order
    /// system ([`Integrator::integrate_second_order`]).
    pub fn integrate<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        observer: F,
    ) -> Result<Outcome, IntegrateError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(f64, &[f64]) -> Result<Flow, ObserverError>,
    {
        let n = sys.dim();
        if y.len() != n {
            return Err(IntegrateError::InvalidInput(format!(
                "state has {} entries, system dimension is {n}",
                y.len()
            )));
        }
        let opts = self.options.clone();
        let mut work = Work::new(&opts);
        let result = match self.method {
            Method::Rk4 => {
                let mut st = rk4::Rk4::new(n, &opts);
                drive(&mut st, sys, (t0, t_end), y, &opts, &mut work, observer)
            }
            Method::Dopri5 => {
                let mut st = dopri5::Dopri5::new(n, &opts, t_end - t0);
                drive(&mut st, sys, (t0, t_end), y, &opts, &mut work, observer)
            }
            Method::Esdirk => {
                let mut st = esdirk::Esdirk::new(n, &opts, t_end - t0);
                drive(&mut st, sys, (t0, t_end), y, &opts, &mut work, observer)
            }
            Method::GeneralizedAlpha => Err(IntegrateError::InvalidInput(
                "generalized-alpha works on the second-order form: use integrate_second_order"
                    .into(),
            )),
        };
        self.last_stats = work.stats;
        result
    }

    /// Integrates a mechanical system from `(t0, q, v)` to `t_end`; `q`, `v` are
    /// overwritten with the final state. The observer sees `y = (q, v)` (length `2n`).
    /// First-order methods run on a [`SecondOrderAdapter`].
    pub(crate) fn integrate_second_order<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        q: &mut [f64],
        v: &mut [f64],
        t_end: f64,
        observer: F,
    ) -> Result<Outcome, IntegrateError>
    where
        S: SecondOrderSystem + ?Sized,
        F: FnMut(f64, &[f64]) -> Result<Flow, ObserverError>,
    {
        let n = sys.dim();
        if q.len() != n || v.len() != n {
            return Err(IntegrateError::InvalidInput(format!(
                "q has {} and v {} entries, system dimension is {n}",
                q.len(),
                v.len()
            )));
        }
        let mut y = Vec::with_capacity(2 * n);
        y.extend_from_slice(q);
        y.extend_from_slice(v);
        let result = if self.method == Method::GeneralizedAlpha {
            let opts = self.options.clone();
            let mut work = Work::new(&opts);
            let mut st = generalized_alpha::GeneralizedAlpha::new(n, &opts);
            let r = drive(
                &mut st,
                sys,
                (t0, t_end),
                &mut y,
                &opts,
                &mut work,
                observer,
            );
            self.last_stats = work.stats;
            r
        } else {
            let mut adapter = SecondOrderAdapter::new(&mut *sys);
            self.integrate(&mut adapter, t0, &mut y, t_end, observer)
        };
        q.copy_from_slice(&y[..n]);
        v.copy_from_slice(&y[n..]);
        result
    }
}

fn validate(method: Method, o: &Options) -> Result<(), IntegrateError> {
    let bad = |msg: String| Err(IntegrateError::InvalidInput(msg));
    if !(o.rtol > 0.0 && o.rtol.is_finite()) {
        return bad(format!("rtol must be positive and finite, got {}", o.rtol));
    }
    if !(o.atol > 0.0 && o.atol.is_finite()) {
        return bad(format!("atol must be positive and finite, got {}", o.atol));
    }
    if let Some(h) = o.step {
        if !(h > 0.0 && h.is_finite()) {
            return bad(format!("step must be positive and finite, got {h}"));
        }
    } else if !method.is_adaptive() {
        return bad(format!("{method} is a fixed-step method: set `step`"));
    }
    if let Some(h) = o.initial_step {
        if !(h > 0.0 && h.is_finite()) {
            return bad(format!("initial_step must be positive and finite, got {h}"));
        }
    }
    if o.max_step.is_nan() || o.max_step <= 0.0 {
        return bad(format!("max_step must be positive, got {}", o.max_step));
    }
    if !(o.min_step >= 0.0 && o.min_step.is_finite()) {
        return bad(format!(
            "min_step must be >= 0 and finite, got {}",
            o.min_step
        ));
    }
    if o.max_steps == 0 {
        return bad("max_steps must be at least 1".into());
    }
    if !(0.0..=1.0).contains(&o.rho_inf) {
        return bad(format!("rho_inf must lie in [0, 1], got {}", o.rho_inf));
    }
    if let Some(i) = o.breakpoints.iter().position(|b| !b.is_finite()) {
        return bad(format!("breakpoint {i} is not finite"));
    }
    if let Some(dt) = o.sample_interval {
        if !(dt > 0.0 && dt.is_finite()) {
            return bad(format!(
                "sample_interval must be positive and finite, got {dt}"
            ));
        }
    }
    if let Some(s) = o.max_wall_s.filter(|s| !(*s > 0.0 && s.is_finite())) {
        return bad(format!("max_wall_s must be positive and finite, got {s}"));
    }
    if o.newton_max_iterations == 0 {
        return bad("newton_max_iterations must be at least 1".into());
    }
    Ok(())
}

/// Sample times `t0 + k dt` up to `t_end`; the last one is snapped onto `t_end` when it
/// misses it by rounding only.
struct Sampler {
    t0: f64,
    dt: Option<f64>,
    k: u64,
    t_end: f64,
}

impl Sampler {
    fn next_time(&self) -> Option<f64> {
        let dt = self.dt?;
        let t = self.t0 + self.k as f64 * dt;
        let slack = 1e-9 * dt;
        if t <= self.t_end - slack {
            Some(t)
        } else if t <= self.t_end + slack {
            Some(self.t_end)
        } else {
            None
        }
    }
}

/// The loop shared by all methods. On return `y` holds the final state, the state at which
/// the observer stopped, or (on error) the last accepted state.
fn drive<S, St, F>(
    st: &mut St,
    sys: &mut S,
    (t0, t_end): (f64, f64),
    y: &mut [f64],
    opts: &Options,
    work: &mut Work,
    mut observer: F,
) -> Result<Outcome, IntegrateError>
where
    S: ?Sized,
    St: Stepper<S>,
    F: FnMut(f64, &[f64]) -> Result<Flow, ObserverError>,
{
    if !t0.is_finite() || !t_end.is_finite() || t_end < t0 {
        return Err(IntegrateError::InvalidInput(format!(
            "need finite t0 <= t_end, got t0 = {t0}, t_end = {t_end}"
        )));
    }
    if let Some(component) = control::first_non_finite(y) {
        return Err(IntegrateError::NonFinite {
            t: t0,
            component,
            quantity: Quantity::State,
        });
    }
    let mut breaks: Vec<f64> = opts
        .breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 && b < t_end)
        .collect();
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let t0_is_break = opts.breakpoints.contains(&t0);
    st.start(sys, t0, if t0_is_break { above(t0) } else { t0 }, y, work)?;

    let mut sample = vec![0.0; y.len()];
    let span = Span {
        t0,
        t_end,
        breaks: &breaks,
    };
    let result = run(st, sys, span, opts, work, &mut observer, &mut sample);
    match &result {
        Ok(out) if out.stopped_by_observer => y.copy_from_slice(&sample),
        _ => y.copy_from_slice(st.state()),
    }
    result
}

/// The interval a run covers and the breakpoints inside it (sorted, without repeats).
struct Span<'a> {
    t0: f64,
    t_end: f64,
    breaks: &'a [f64],
}

/// Steps over `span`. When the observer stops the run, the state it was given is left in
/// `sample`.
fn run<S, St, F>(
    st: &mut St,
    sys: &mut S,
    span: Span,
    opts: &Options,
    work: &mut Work,
    observer: &mut F,
    sample: &mut [f64],
) -> Result<Outcome, IntegrateError>
where
    S: ?Sized,
    St: Stepper<S>,
    F: FnMut(f64, &[f64]) -> Result<Flow, ObserverError>,
{
    let Span { t0, t_end, breaks } = span;
    let fixed = opts.step.is_some();
    // Hairer's rule: stretch a step by up to 1 % rather than leave a sliver before a
    // barrier; fixed steps only absorb rounding.
    let stretch = if fixed { 1e-9 } else { 0.01 };
    let mut emit = |t: f64, s: &[f64], sample: &mut [f64]| -> Result<bool, IntegrateError> {
        match observer(t, s) {
            Ok(Flow::Continue) => Ok(false),
            Ok(Flow::Stop) => {
                sample.copy_from_slice(s);
                Ok(true)
            }
            Err(source) => Err(IntegrateError::Observer { t, source }),
        }
    };
    let stopped = |t: f64, work: &Work| Outcome {
        t,
        stopped_by_observer: true,
        stats: work.stats,
    };

    let mut sampler = Sampler {
        t0,
        dt: opts.sample_interval,
        k: 0,
        t_end,
    };
    let mut interp = vec![0.0; sample.len()];
    if emit(t0, st.state(), sample)? {
        return Ok(stopped(t0, work));
    }
    sampler.k = 1;

    let mut t = t0;
    let mut next_break = 0;
    let mut attempts: u64 = 0;
    let mut stall = guard::StallWatch::new(t0);
    let h_min = |t: f64| opts.min_step.max(16.0 * f64::EPSILON * t.abs());
    while t < t_end {
        let barrier = breaks.get(next_break).copied().unwrap_or(t_end);
        let h = st.proposed_step();
        let (t_new, at_break) = if t + h * (1.0 + stretch) >= barrier {
            (barrier, barrier < t_end)
        } else {
            (t + h, false)
        };
        // Hairer's "step size too small", on every attempt and not only after a
        // rejection: an accepted step below it, or one that rounds to no step at all,
        // advances nothing. A step that ends on a barrier always advances.
        if !fixed && t_new < barrier && (t_new <= t || h < h_min(t)) {
            return Err(IntegrateError::StepSizeUnderflow { t, h });
        }
        if attempts >= opts.max_steps {
            return Err(IntegrateError::TooManySteps {
                t,
                max_steps: opts.max_steps,
            });
        }
        work.poll(t)?;
        attempts += 1;
        let accepted = st.attempt(sys, t, t_new, at_break, work)?;
        if !fixed {
            stall.check(attempts, t, t_end, opts.max_steps)?;
        }
        if !accepted {
            work.stats.rejected_steps += 1;
            let h_next = st.proposed_step();
            if h_next.is_nan() || h_next < h_min(t) {
                return Err(match work.nonfinite.take() {
                    Some(nf) => nf.into_error(),
                    None => IntegrateError::StepSizeUnderflow { t, h: h_next },
                });
            }
            continue;
        }
        work.stats.steps += 1;
        work.nonfinite = None;
        st.notify_accepted(sys, t_new);

        while let Some(ts) = sampler.next_time() {
            if ts > t_new {
                break;
            }
            let s: &[f64] = if ts == t_new {
                st.state()
            } else {
                st.interpolate(ts, &mut interp);
                &interp
            };
            if emit(ts, s, sample)? {
                return Ok(stopped(ts, work));
            }
            sampler.k += 1;
        }
        if sampler.dt.is_none() && emit(t_new, st.state(), sample)? {
            return Ok(stopped(t_new, work));
        }
        t = t_new;
        if at_break {
            next_break += 1;
            st.restart(sys, above(t), work)?;
        }
    }
    Ok(Outcome {
        t,
        stopped_by_observer: false,
        stats: work.stats,
    })
}
