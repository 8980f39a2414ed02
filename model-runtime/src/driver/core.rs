//! Evaluation of the model on the full coordinate vector from the unknowns and the
//! driven coordinates' motions: forces, mass (cached per configuration), the unknowns'
//! accelerations, the drive forces and the channels' powers. Shared by the integrated
//! system, the recorder and the linearization, each with its own buffers.

use crate::integrate::mass_diagnosis;
use crate::integrate::SystemError;
use crate::model::{Agent, Model};
use crate::scene::Motion;

use super::plan::{ChannelKind, Plan};

pub(crate) struct Core<'a> {
    pub model: &'a dyn Model,
    pub plan: &'a Plan,
    pub n: usize,
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    /// Accelerations: the held coordinates' from their motions; the unknowns' after
    /// [`Core::solve_free`].
    pub a: Vec<f64>,
    pub inputs: Vec<f64>,
    /// D^α of the coordinates, then of the model's products of coordinates.
    pub frac: Vec<f64>,
    pub products: model_core::products::FracProducts,
    pub f: Vec<f64>,
    f_tmp: Vec<f64>,
    /// Row-major full mass matrix at `m_q`.
    pub m: Vec<f64>,
    m_q: Vec<f64>,
    m_valid: bool,
    /// Scratch for the unknowns' block (row-major), factored in place.
    mff: Vec<f64>,
    rhs: Vec<f64>,
    /// Model indices of the held coordinates that can accelerate (not `fixed`).
    moving: Vec<usize>,
}

pub(crate) fn model_error(e: impl std::fmt::Display) -> SystemError {
    SystemError::new(e.to_string())
}

impl<'a> Core<'a> {
    pub fn new(model: &'a dyn Model, plan: &'a Plan) -> Self {
        let n = model.dim();
        let nf = plan.n_free();
        Core {
            model,
            plan,
            n,
            q: plan.q0.clone(),
            u: plan.u0.clone(),
            a: vec![0.0; n],
            inputs: vec![0.0; plan.inputs.len()],
            frac: vec![0.0; model_core::products::frac_len(model)],
            products: model_core::products::FracProducts::of(model),
            f: vec![0.0; n],
            f_tmp: vec![0.0; n],
            m: vec![0.0; n * n],
            m_q: vec![0.0; n],
            m_valid: false,
            mff: vec![0.0; nf * nf],
            rhs: vec![0.0; nf],
            moving: plan
                .held
                .iter()
                .filter(|h| !matches!(h.motion, Motion::Fixed { .. }))
                .map(|h| h.index)
                .collect(),
        }
    }

    /// Full positions (and, with `uf`, velocities) at time t from the unknowns `qf`;
    /// driven coordinates from their motions (also their accelerations).
    pub(crate) fn fill(&mut self, t: f64, qf: &[f64], uf: Option<&[f64]>) {
        let free = &self.plan.free;
        match uf {
            Some(uf) => {
                for ((&i, &x), &v) in free.iter().zip(qf).zip(uf) {
                    self.q[i] = x;
                    self.u[i] = v;
                }
            }
            None => {
                for (&i, &x) in free.iter().zip(qf) {
                    self.q[i] = x;
                }
            }
        }
        for h in &self.plan.held {
            let s = h.motion.state(t);
            self.q[h.index] = s.position;
            self.u[h.index] = s.velocity;
            self.a[h.index] = s.acceleration;
        }
    }

    pub(crate) fn eval_inputs(&mut self, t: f64) {
        for (v, p) in self.inputs.iter_mut().zip(&self.plan.inputs) {
            *v = p.value(t);
        }
    }

    /// `f` at the current `q`, `u`, `inputs`, `frac`, all effects of the plan.
    pub fn forces(&mut self, t: f64) -> Result<(), SystemError> {
        self.model
            .forces(
                &crate::model::Point {
                    t,
                    q: &self.q,
                    u: &self.u,
                    inputs: &self.inputs,
                    frac: &self.frac,
                    effects: self.plan.effects,
                },
                &mut self.f,
            )
            .map_err(model_error)
    }

    /// Full mass matrix at the current `q` (recomputed only when `q` changed).
    pub fn mass(&mut self) -> Result<(), SystemError> {
        if self.m_valid && self.m_q == self.q {
            return Ok(());
        }
        self.m_valid = false;
        self.model
            .mass(&self.q, self.plan.effects, &mut self.m)
            .map_err(model_error)?;
        self.m_q.copy_from_slice(&self.q);
        self.m_valid = true;
        Ok(())
    }

    /// Whether [`Core::free_rhs`] reads M: only when a held coordinate can accelerate.
    pub(crate) fn rhs_reads_mass(&self) -> bool {
        !self.moving.is_empty()
    }

    /// Right-hand side of the unknowns' equations: f_f − M_fh a_h (needs `f`, and `mass`
    /// when [`Core::rhs_reads_mass`]).
    pub(crate) fn free_rhs(&self, out: &mut [f64]) {
        let n = self.n;
        for (k, &i) in self.plan.free.iter().enumerate() {
            let mut r = self.f[i];
            for &j in &self.moving {
                r -= self.m[i * n + j] * self.a[j];
            }
            out[k] = r;
        }
    }

    /// Solves M_ff a_f = f_f − M_fh a_h and stores a_f in `a` (needs `f`, `mass`).
    pub(crate) fn solve_free(&mut self) -> Result<(), SystemError> {
        let nf = self.plan.n_free();
        if nf == 0 {
            return Ok(());
        }
        let mut rhs = std::mem::take(&mut self.rhs);
        self.free_rhs(&mut rhs);
        let n = self.n;
        for (r, &i) in self.plan.free.iter().enumerate() {
            for (c, &j) in self.plan.free.iter().enumerate() {
                self.mff[r * nf + c] = self.m[i * n + j];
            }
        }
        let result = cholesky_solve(&mut self.mff, nf, &mut rhs).map_err(|pivot| {
            // The factorization overwrote M_ff; its entries are still in M (rare path).
            let mff: Vec<f64> = self
                .plan
                .free
                .iter()
                .flat_map(|&i| self.plan.free.iter().map(move |&j| (i, j)))
                .map(|(i, j)| self.m[i * n + j])
                .collect();
            let name = |k: usize| self.plan.names[self.plan.free[k]].clone();
            SystemError::new(format!(
                "mass matrix of the unknowns is not positive definite (pivot of {}){}",
                name(pivot),
                mass_diagnosis(&mff, nf, &name)
            ))
            .with_component(pivot)
        });
        if result.is_ok() {
            for (k, &i) in self.plan.free.iter().enumerate() {
                self.a[i] = rhs[k];
            }
        }
        self.rhs = rhs;
        result
    }

    /// Generalized force the drive of held coordinate `h` applies: (M q̈ − f)_i (needs
    /// `f`, `mass`, `solve_free`).
    pub fn drive(&self, h: usize) -> f64 {
        let i = self.plan.held[h].index;
        let n = self.n;
        let mut r = -self.f[i];
        for j in 0..n {
            r += self.m[i * n + j] * self.a[j];
        }
        r
    }

    /// Power of one channel at the current evaluation (needs `f`; drives need
    /// `solve_free`). Dissipation is returned as the positive rate of energy removed.
    pub(crate) fn channel_power(&mut self, t: f64, kind: ChannelKind) -> Result<f64, SystemError> {
        match kind {
            ChannelKind::Input(k) => {
                // An input at zero does no work: the forces without it are the forces.
                if self.inputs[k] == 0.0 {
                    return Ok(0.0);
                }
                self.agent_forces(t, Agent::Input(k))?;
                Ok(self.dot_u_agent())
            }
            ChannelKind::Dissipation(b) => {
                self.agent_forces(t, Agent::Effect(b))?;
                Ok(-self.dot_u_agent())
            }
            ChannelKind::Motion(h) => {
                let i = self.plan.held[h].index;
                // At rest the drive does no work (and `solve_free` may not have run).
                if self.u[i] == 0.0 {
                    return Ok(0.0);
                }
                Ok(self.drive(h) * self.u[i])
            }
        }
    }

    /// The agent's share of the forces into `f_tmp` (needs `f`).
    fn agent_forces(&mut self, t: f64, agent: Agent) -> Result<(), SystemError> {
        self.model
            .agent_forces(
                &crate::model::Point {
                    t,
                    q: &self.q,
                    u: &self.u,
                    inputs: &self.inputs,
                    frac: &self.frac,
                    effects: self.plan.effects,
                },
                agent,
                &self.f,
                &mut self.f_tmp,
            )
            .map_err(model_error)
    }

    /// u · f_tmp.
    fn dot_u_agent(&self) -> f64 {
        self.u.iter().zip(&self.f_tmp).map(|(u, g)| u * g).sum()
    }

    /// u^T M u / 2 over every coordinate (needs `mass`).
    pub fn kinetic_energy(&self) -> f64 {
        let n = self.n;
        let mut s = 0.0;
        for i in 0..n {
            let mut r = 0.0;
            for j in 0..n {
                r += self.m[i * n + j] * self.u[j];
            }
            s += self.u[i] * r;
        }
        0.5 * s
    }
}

/// In-place Cholesky factorization of the row-major SPD matrix `a` (lower triangle read)
/// and solution of `a x = b` into `b`. `Err(k)`: pivot `k` is not positive (or not
/// finite). Hand-written rather than nalgebra's because it must name the failing pivot
/// (the message points at the coordinate) and allocate nothing.
fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> Result<(), usize> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}
