//! The scene's model as the integrators see it: the unknowns' equations
//! M_ff q̈_f = f_f − M_fh q̈_h (driven coordinates substituted by their motions), plus one
//! energy coordinate per channel whose velocity is the channel's integrated power.
//!
//! Carrying the work integrals as coordinates (unit mass, force = power) lets the
//! integrator integrate them with the same error control as the motion, so the energy
//! balance is checked to the integrator's tolerance rather than to a sampling quadrature.
//! They feed nothing back: their Jacobian rows are left zero (the Newton iterations of
//! the implicit methods then solve them in one extra iteration).

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

use nalgebra::DMatrix;

use crate::fractional::{DampingDerivative, StepErrorMonitor};
use crate::integrate::{MassView, SecondOrderSystem, SystemError};
use crate::model::Model;
use crate::output::Progress;

use super::core::{model_error, Core};
use super::plan::{ChannelKind, DampingLaw, Plan};

/// D^α of the modal coordinates at the last two accepted steps, for outputs at sample
/// times between them (the operator cannot be evaluated before its last accepted time).
#[derive(Debug, Clone)]
pub(crate) struct FracTrace {
    pub t_prev: f64,
    pub prev: Vec<f64>,
    pub t_cur: f64,
    pub cur: Vec<f64>,
}

impl FracTrace {
    pub fn new(n_modal: usize) -> Self {
        FracTrace {
            t_prev: 0.0,
            prev: vec![0.0; n_modal],
            t_cur: 0.0,
            cur: vec![0.0; n_modal],
        }
    }

    /// Linear interpolation between the last two accepted steps.
    pub fn at(&self, t: f64, out: &mut [f64]) {
        let h = self.t_cur - self.t_prev;
        let s = if h > 0.0 {
            ((t - self.t_prev) / h).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for ((o, a), b) in out.iter_mut().zip(&self.prev).zip(&self.cur) {
            *o = a + s * (b - a);
        }
    }
}

/// Draws the progress bar only once a run has taken more than a second; on a plain
/// stderr its lines carry the step count and mean step, and say when an explicit method's
/// step has collapsed (stiffness).
pub(crate) struct ProgressState {
    start: Instant,
    bar: Option<Progress>,
    duration: f64,
    label: String,
    /// The method's name when it is explicit (its step collapses on stiff problems).
    explicit: Option<&'static str>,
    steps: u64,
}

/// Steps still to go, at the current mean step, past which an explicit run is called stiff.
const COLLAPSED_STEPS: f64 = 1e7;

impl ProgressState {
    pub fn new(duration: f64, label: &str, explicit: Option<&'static str>) -> Self {
        ProgressState {
            start: Instant::now(),
            bar: None,
            duration,
            label: label.to_string(),
            explicit,
            steps: 0,
        }
    }

    pub fn update(&mut self, t: f64) {
        self.steps += 1;
        if self.bar.is_none() && self.start.elapsed().as_secs_f64() > 1.0 {
            self.bar = Some(Progress::new(self.duration, &self.label));
        }
        if let Some(bar) = &mut self.bar {
            let (steps, duration, explicit) = (self.steps, self.duration, self.explicit);
            bar.update_with(t, &|| {
                let h = t / steps as f64;
                let mut note = format!("{steps} steps, mean step {h:.3e} s");
                let to_go = (duration - t) / h;
                if let Some(name) = explicit.filter(|_| to_go > COLLAPSED_STEPS) {
                    note.push_str(&format!(
                        "; the step of {name} has collapsed (about {to_go:.1e} steps to go): the problem looks stiff, method = \"esdirk\" (implicit) would take steps by accuracy alone"
                    ));
                }
                note
            });
        }
    }

    pub fn finish(&mut self) {
        if let Some(bar) = &mut self.bar {
            bar.finish();
        }
    }
}

pub(crate) struct ReducedSystem<'a> {
    core: Core<'a>,
    nf: usize,
    nc: usize,
    operator: Option<DampingDerivative>,
    /// The time-step error estimate of D^α (fractional laws only).
    pub step_error: Option<StepErrorMonitor>,
    has_drive_channel: bool,
    xm: Vec<f64>,
    dm: Vec<f64>,
    jq: Vec<f64>,
    ju: Vec<f64>,
    jfr: Vec<f64>,
    /// An error met in the accepted-step hook, returned at the next evaluation.
    pending: Option<SystemError>,
    pub trace: Rc<RefCell<FracTrace>>,
    pub progress: Option<ProgressState>,
    pub last_accepted: f64,
    /// Stops an explicit adaptive run whose steps collapse to a stability limit.
    pub stiffness: Option<super::validity::StiffnessWatch>,
}

impl<'a> ReducedSystem<'a> {
    pub fn new(
        model: &'a dyn Model,
        plan: &'a Plan,
        operator: Option<DampingDerivative>,
        trace: Rc<RefCell<FracTrace>>,
    ) -> Self {
        let n = model.dim();
        let core = Core::new(model, plan);
        // The operator's signals: the modal coordinates, then the products.
        let nm = plan.modal.len() + core.products.len();
        let nfrac = core.frac.len();
        ReducedSystem {
            core,
            nf: plan.n_free(),
            nc: plan.channels.len(),
            step_error: operator
                .as_ref()
                .and_then(|op| op.operator())
                .map(|op| StepErrorMonitor::new(op, 0.0)),
            operator,
            has_drive_channel: plan
                .channels
                .iter()
                .any(|c| matches!(c.kind, ChannelKind::Motion(_))),
            xm: vec![0.0; nm],
            dm: vec![0.0; nm],
            jq: vec![0.0; n * n],
            ju: vec![0.0; n * n],
            jfr: vec![0.0; n * nfrac],
            pending: None,
            trace,
            progress: None,
            last_accepted: 0.0,
            stiffness: None,
        }
    }

    /// Reduced state size: unknowns plus energy channels.
    pub(crate) fn reduced_dim(&self) -> usize {
        self.nf + self.nc
    }

    pub(crate) fn take_pending(&mut self) -> Option<SystemError> {
        self.pending.take()
    }

    /// Whether some drive channel's coordinate moves at the current evaluation.
    fn drive_moves(&self) -> bool {
        let c = &self.core;
        c.plan.channels.iter().any(|ch| match ch.kind {
            ChannelKind::Motion(h) => c.u[c.plan.held[h].index] != 0.0,
            _ => false,
        })
    }

    /// The operator's signals at the current q: modal coordinates, then products.
    fn modal_positions(&mut self) {
        for (x, &i) in self.xm.iter_mut().zip(&self.core.plan.modal) {
            *x = self.core.q[i];
        }
        let nm = self.core.plan.modal.len();
        let c = &self.core;
        c.products.values(&c.q, &mut self.xm[nm..]);
    }

    fn eval_frac(&mut self, t: f64) -> Result<(), SystemError> {
        match self.core.plan.damping {
            DampingLaw::Off => {}
            DampingLaw::KelvinVoigt => {
                let c = &mut self.core;
                let n = c.n;
                c.frac[..n].copy_from_slice(&c.u);
                c.products.rates(&c.q, &c.u, &mut c.frac[n..]);
            }
            DampingLaw::Fractional { .. } => {
                self.modal_positions();
                if let Some(op) = &self.operator {
                    op.evaluate(t, &self.xm, &[], &mut self.dm).map_err(|e| {
                        SystemError::new(format!("fractional damping: {e}"))
                            .with_equation("internal damping D^alpha")
                    })?;
                }
                for (k, &i) in self.core.plan.modal.iter().enumerate() {
                    self.core.frac[i] = self.dm[k];
                }
                let (n, nm) = (self.core.n, self.core.plan.modal.len());
                self.core.frac[n..].copy_from_slice(&self.dm[nm..]);
            }
        }
        Ok(())
    }

    fn prepare(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), SystemError> {
        if let Some(e) = self.pending.take() {
            return Err(e);
        }
        let nf = self.nf;
        self.core.fill(t, &q[..nf], Some(&v[..nf]));
        self.core.eval_inputs(t);
        self.eval_frac(t)
    }
}

impl SecondOrderSystem for ReducedSystem<'_> {
    fn dim(&self) -> usize {
        self.reduced_dim()
    }

    fn mass(&mut self, t: f64, q: &[f64], m: &mut DMatrix<f64>) -> Result<(), SystemError> {
        let nf = self.nf;
        self.core.fill(t, &q[..nf], None);
        self.core.mass()?;
        let n = self.core.n;
        let dim = nf + self.nc;
        // Column by column into the column-major matrix: M_ff through the unknowns' index
        // map, then the energy channels' unit diagonal.
        let free = &self.core.plan.free;
        for (c, col) in m.as_mut_slice().chunks_exact_mut(dim).enumerate() {
            col.fill(0.0);
            if let Some(&j) = free.get(c) {
                for (x, &i) in col.iter_mut().zip(free) {
                    *x = self.core.m[i * n + j];
                }
            } else {
                col[c] = 1.0;
            }
        }
        Ok(())
    }

    fn unit_tail(&self) -> usize {
        self.nc
    }

    /// The model's blocks (`Model::mass_blocks`) through the unknowns' index map.
    fn mass_blocks(&self) -> Vec<usize> {
        let labels = self.core.model.mass_blocks();
        let free = &self.core.plan.free;
        if free.iter().any(|&i| i >= labels.len()) {
            return Vec::new();
        }
        free.iter().map(|&i| labels[i]).collect()
    }

    /// M_ff where the core holds it (the full M, row-major), read through the unknowns'
    /// index map: no copy.
    fn mass_view(&mut self, t: f64, q: &[f64]) -> Option<Result<MassView<'_>, SystemError>> {
        let nf = self.nf;
        self.core.fill(t, &q[..nf], None);
        if let Err(e) = self.core.mass() {
            return Some(Err(e));
        }
        Some(Ok(MassView {
            data: &self.core.m,
            stride: self.core.n,
            map: &self.core.plan.free,
        }))
    }

    fn force(&mut self, t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        self.prepare(t, q, v)?;
        let nf = self.nf;
        self.core.forces(t)?;
        // M is read here only by the held coordinates' inertia (M_fh q̈_h) and the drive
        // channels; otherwise its cache check is skipped.
        if self.core.rhs_reads_mass() || self.has_drive_channel {
            self.core.mass()?;
        }
        self.core.free_rhs(&mut f[..nf]);
        if self.nc > 0 {
            // A drive does no work while its coordinate is at rest (a held `fixed`
            // coordinate always): its power is then 0 whatever the drive force, and the
            // accelerations the drive force needs are not solved for.
            if self.has_drive_channel && self.drive_moves() {
                if f[..nf].iter().any(|x| !x.is_finite()) {
                    // Let the integrator name the non-finite equation.
                    f[nf..].fill(f64::NAN);
                    return Ok(());
                }
                self.core.solve_free()?;
            }
            let plan = self.core.plan;
            for (k, ch) in plan.channels.iter().enumerate() {
                f[nf + k] = self.core.channel_power(t, ch.kind)?;
            }
        }
        Ok(())
    }

    /// ∂f/∂q and ∂f/∂q̇ of the unknowns' rows from the model's analytic Jacobians, with
    /// ∂f/∂(D^α q) composed with the damping law: Kelvin–Voigt adds it to ∂f/∂q̇, a
    /// fractional operator adds it times its diagonal weight w(t) to ∂f/∂q. Columns of
    /// products of coordinates go through ∂s/∂q (and, for α = 1, ∂ṡ/∂q): exact. The
    /// configuration dependence of M_fh q̈_h and the channel rows are left out (they
    /// only feed Newton iterations).
    fn force_jacobians(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        dfdq: &mut DMatrix<f64>,
        dfdv: &mut DMatrix<f64>,
    ) -> Option<Result<(), SystemError>> {
        if let Err(e) = self.prepare(t, q, v) {
            return Some(Err(e));
        }
        let c = &self.core;
        let r = c.model.force_jacobians(
            &crate::model::Point {
                t,
                q: &c.q,
                u: &c.u,
                inputs: &c.inputs,
                frac: &c.frac,
                effects: c.plan.effects,
            },
            crate::model::Jacobians {
                dfdq: &mut self.jq,
                dfdu: &mut self.ju,
                dfdfrac: &mut self.jfr,
            },
        )?;
        if let Err(e) = r {
            return Some(Err(model_error(e)));
        }
        let n = c.n;
        // df/dfrac is n x (n + products): row stride `nfrac`.
        let nfrac = c.frac.len();
        match c.plan.damping {
            DampingLaw::Off => {}
            DampingLaw::KelvinVoigt => {
                for (a, b) in self
                    .ju
                    .chunks_exact_mut(n)
                    .zip(self.jfr.chunks_exact(nfrac))
                {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                }
                c.products
                    .compose_kelvin_voigt(&self.jfr, &c.q, &c.u, &mut self.jq, &mut self.ju);
            }
            DampingLaw::Fractional { .. } => {
                let w = match self.operator.as_ref().map(|op| op.weights(t)) {
                    Some(Ok(w)) => w.on_x,
                    Some(Err(e)) => {
                        return Some(Err(SystemError::new(format!("fractional damping: {e}"))))
                    }
                    None => 0.0,
                };
                for i in 0..n {
                    for &j in &c.plan.modal {
                        self.jq[i * n + j] += w * self.jfr[i * nfrac + j];
                    }
                }
                c.products
                    .compose_fractional(&self.jfr, &c.q, w, &mut self.jq);
            }
        }
        dfdq.fill(0.0);
        dfdv.fill(0.0);
        for (r, &i) in c.plan.free.iter().enumerate() {
            for (cc, &j) in c.plan.free.iter().enumerate() {
                dfdq[(r, cc)] = self.jq[i * n + j];
                dfdv[(r, cc)] = self.ju[i * n + j];
            }
        }
        Some(Ok(()))
    }

    fn mass_is_constant(&self) -> bool {
        self.core.model.mass_is_constant()
    }

    fn step_accepted(&mut self, t: f64, q: &[f64], _v: &[f64]) {
        self.last_accepted = t;
        if let Some(p) = &mut self.progress {
            p.update(t);
        }
        if self.stiffness.as_mut().is_some_and(|w| w.step(t)) && self.pending.is_none() {
            self.pending = Some(SystemError::new("stiff: see the stiffness watch"));
        }
        if self.operator.is_none() {
            return;
        }
        let nf = self.nf;
        self.core.fill(t, &q[..nf], None);
        self.modal_positions();
        let Some(op) = &mut self.operator else {
            return;
        };
        let monitored = match (op.operator(), &mut self.step_error) {
            (Some(frac), Some(mon)) => mon.observe(frac, t, &self.xm),
            _ => Ok(()),
        };
        let result = monitored
            .and_then(|()| op.accept(t, &self.xm))
            .and_then(|()| op.evaluate(t, &self.xm, &[], &mut self.dm));
        match result {
            Ok(()) => {
                let mut tr = self.trace.borrow_mut();
                let tr = &mut *tr;
                std::mem::swap(&mut tr.prev, &mut tr.cur);
                tr.t_prev = tr.t_cur;
                tr.cur.copy_from_slice(&self.dm);
                tr.t_cur = t;
            }
            Err(e) => {
                self.pending = Some(
                    SystemError::new(format!("fractional damping history: {e}"))
                        .with_equation("internal damping D^alpha"),
                );
            }
        }
    }
}
