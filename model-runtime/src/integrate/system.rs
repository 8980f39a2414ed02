//! What an integrator needs from a model: first-order `y' = F(t, y)` or mechanical
//! `M(q) q̈ = f(t, q, q̇)`, and the adapter that lets every first-order method run the latter.

use nalgebra::DMatrix;

use super::dense::{Cholesky, MassView};

/// A failure reported by the model itself (bad parameter, inadmissible state, ...).
///
/// It names the equation or component when the model knows it, so a user can find the
/// offending term without a debugger.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}{}{}",
    .equation.as_ref().map(|e| format!(" (equation {e})")).unwrap_or_default(),
    .component.map(|c| format!(" (component {c})")).unwrap_or_default())]
pub struct SystemError {
    pub message: String,
    /// Name of the equation, if the model has names (e.g. "w bending").
    pub equation: Option<String>,
    /// Index of the offending component of the state or of the equation vector.
    pub component: Option<usize>,
}

impl SystemError {
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            equation: None,
            component: None,
        }
    }

    pub(crate) fn with_component(mut self, component: usize) -> Self {
        self.component = Some(component);
        self
    }

    pub(crate) fn with_equation(mut self, equation: impl Into<String>) -> Self {
        self.equation = Some(equation.into());
        self
    }
}

/// A first-order system `y' = F(t, y)`.
pub trait OdeSystem {
    fn dim(&self) -> usize;

    /// Writes `F(t, y)` into `dy` (both of length `dim()`).
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError>;

    /// Writes `∂F/∂y` into `jac` (`dim × dim`). `None` means "not available": implicit
    /// methods then use finite differences.
    fn jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        _jac: &mut DMatrix<f64>,
    ) -> Option<Result<(), SystemError>> {
        None
    }

    /// Called once after every accepted step with the new state, so that operators with
    /// memory (fractional damping) can extend their history only with accepted values,
    /// never with trial stages.
    fn step_accepted(&mut self, _t: f64, _y: &[f64]) {}
}

/// A mechanical system `M(t, q) q̈ = f(t, q, q̇)` with `M` symmetric positive definite.
pub trait SecondOrderSystem {
    /// Number of coordinates `n` (the first-order state has `2n` entries).
    fn dim(&self) -> usize;

    /// Writes the mass matrix (`n × n`, symmetric; only the lower triangle is read).
    fn mass(&mut self, t: f64, q: &[f64], m: &mut DMatrix<f64>) -> Result<(), SystemError>;

    /// Writes the generalized force `f(t, q, v)` (everything but `M q̈`).
    fn force(&mut self, t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> Result<(), SystemError>;

    /// Writes `∂f/∂q` and `∂f/∂v`. `None` means "not available" (finite differences).
    fn force_jacobians(
        &mut self,
        _t: f64,
        _q: &[f64],
        _v: &[f64],
        _dfdq: &mut DMatrix<f64>,
        _dfdv: &mut DMatrix<f64>,
    ) -> Option<Result<(), SystemError>> {
        None
    }

    /// `true` if `M` depends neither on `t` nor on `q`: it is then factored only once.
    fn mass_is_constant(&self) -> bool {
        false
    }

    /// Called once after every accepted step (see [`OdeSystem::step_accepted`]).
    fn step_accepted(&mut self, _t: f64, _q: &[f64], _v: &[f64]) {}

    /// How many trailing coordinates have unit mass and no coupling in `M` (the energy
    /// channels the driver integrates beside the motion): the adapter then factors and
    /// solves only the leading block, with the same result.
    fn unit_tail(&self) -> usize {
        0
    }

    /// M's block structure over the leading `dim − unit_tail` coordinates: a label per
    /// coordinate, different labels never coupled; empty: one block. The adapter factors
    /// each block on its own (the same numbers, fewer operations).
    fn mass_blocks(&self) -> Vec<usize> {
        Vec::new()
    }

    /// M(t, q) over the leading `dim − unit_tail` coordinates where the system already
    /// holds it, for the adapter to factor in place of a `mass` copy; `None`: not held.
    fn mass_view(&mut self, _t: f64, _q: &[f64]) -> Option<Result<MassView<'_>, SystemError>> {
        None
    }
}

impl<S: OdeSystem + ?Sized> OdeSystem for &mut S {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        (**self).rhs(t, y, dy)
    }
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut DMatrix<f64>,
    ) -> Option<Result<(), SystemError>> {
        (**self).jacobian(t, y, jac)
    }
    fn step_accepted(&mut self, t: f64, y: &[f64]) {
        (**self).step_accepted(t, y)
    }
}

impl<S: SecondOrderSystem + ?Sized> SecondOrderSystem for &mut S {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn mass(&mut self, t: f64, q: &[f64], m: &mut DMatrix<f64>) -> Result<(), SystemError> {
        (**self).mass(t, q, m)
    }
    fn force(&mut self, t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        (**self).force(t, q, v, f)
    }
    fn force_jacobians(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        dfdq: &mut DMatrix<f64>,
        dfdv: &mut DMatrix<f64>,
    ) -> Option<Result<(), SystemError>> {
        (**self).force_jacobians(t, q, v, dfdq, dfdv)
    }
    fn mass_is_constant(&self) -> bool {
        (**self).mass_is_constant()
    }
    fn step_accepted(&mut self, t: f64, q: &[f64], v: &[f64]) {
        (**self).step_accepted(t, q, v)
    }
    fn unit_tail(&self) -> usize {
        (**self).unit_tail()
    }
    fn mass_blocks(&self) -> Vec<usize> {
        (**self).mass_blocks()
    }
    fn mass_view(&mut self, t: f64, q: &[f64]) -> Option<Result<MassView<'_>, SystemError>> {
        (**self).mass_view(t, q)
    }
}

/// Presents a [`SecondOrderSystem`] as the first-order system `y = (q, v)`,
/// `y' = (v, M⁻¹ f)`.
///
/// The Cholesky factor of `M` is kept and reused while `(t, q)` is unchanged (always, if the
/// mass is constant), which saves the factorization on finite-difference columns that
/// perturb only `v`. All buffers are allocated in `new`; `rhs` and `jacobian` allocate nothing.
pub struct SecondOrderAdapter<S> {
    sys: S,
    n: usize,
    chol: Cholesky,
    /// `(t, q)` at which `chol` was factored; `None` = no valid factor.
    factored_at: Option<f64>,
    q_factored: Vec<f64>,
    dfdq: DMatrix<f64>,
    dfdv: DMatrix<f64>,
}

impl<S: SecondOrderSystem> SecondOrderAdapter<S> {
    pub fn new(sys: S) -> Self {
        let n = sys.dim();
        let chol = Cholesky::with_blocks(n, sys.unit_tail(), &sys.mass_blocks());
        Self {
            sys,
            n,
            chol,
            factored_at: None,
            q_factored: vec![0.0; n],
            dfdq: DMatrix::zeros(n, n),
            dfdv: DMatrix::zeros(n, n),
        }
    }

    pub fn inner(&self) -> &S {
        &self.sys
    }

    pub fn inner_mut(&mut self) -> &mut S {
        &mut self.sys
    }

    pub fn into_inner(self) -> S {
        self.sys
    }

    /// Factors `M(t, q)` unless the stored factor is still valid.
    fn ensure_factored(&mut self, t: f64, q: &[f64]) -> Result<(), SystemError> {
        let valid = match self.factored_at {
            None => false,
            Some(_) if self.sys.mass_is_constant() => true,
            Some(tf) => tf == t && self.q_factored.as_slice() == q,
        };
        if valid {
            return Ok(());
        }
        self.factored_at = None;
        let sys = &mut self.sys;
        let res = match sys.mass_view(t, q) {
            Some(view) => self.chol.factor_view(&view?),
            None => {
                let mut fill_err = None;
                let res = self.chol.factor_with(|m| {
                    if let Err(e) = sys.mass(t, q, m) {
                        fill_err = Some(e);
                    }
                });
                if let Some(e) = fill_err {
                    return Err(e);
                }
                res
            }
        };
        if let Err(j) = res {
            // The factorization overwrote the matrix: fill it again to say why (rare path).
            let n = q.len();
            let mut m = DMatrix::zeros(n, n);
            let why = match sys.mass(t, q, &mut m) {
                Ok(()) => mass_diagnosis(m.as_slice(), n, &|k| format!("component {k}")),
                Err(_) => String::new(),
            };
            return Err(SystemError::new(format!(
                "mass matrix is not positive definite (or not finite){why}"
            ))
            .with_component(j));
        }
        self.factored_at = Some(t);
        self.q_factored.copy_from_slice(q);
        Ok(())
    }
}

impl<S: SecondOrderSystem> OdeSystem for SecondOrderAdapter<S> {
    fn dim(&self) -> usize {
        2 * self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        let n = self.n;
        let (q, v) = y.split_at(n);
        self.ensure_factored(t, q)?;
        let (dq, dv) = dy.split_at_mut(n);
        // The forces straight into dv (then solved in place): no copy.
        self.sys.force(t, q, v, dv)?;
        dq.copy_from_slice(v);
        // A non-finite force entry is passed on unsolved: solving would smear it over all
        // coupled accelerations, and the integrator's error should name equation `i` (as
        // state component `n + i`).
        if dv.iter().all(|f| f.is_finite()) {
            self.chol.solve(dv);
        }
        Ok(())
    }

    /// `[[0, I], [M⁻¹ ∂f/∂q, M⁻¹ ∂f/∂v]]`. The term `-M⁻¹ (∂M/∂q) q̈` is left out: the
    /// Jacobian only drives a simplified Newton iteration, whose convergence tolerates
    /// that approximation, and models do not provide `∂M/∂q`.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut DMatrix<f64>,
    ) -> Option<Result<(), SystemError>> {
        let n = self.n;
        let (q, v) = y.split_at(n);
        match self
            .sys
            .force_jacobians(t, q, v, &mut self.dfdq, &mut self.dfdv)?
        {
            Ok(()) => {}
            Err(e) => return Some(Err(e)),
        }
        if let Err(e) = self.ensure_factored(t, q) {
            return Some(Err(e));
        }
        self.chol.solve_columns(&mut self.dfdq);
        self.chol.solve_columns(&mut self.dfdv);
        jac.fill(0.0);
        for i in 0..n {
            jac[(i, n + i)] = 1.0;
        }
        jac.view_mut((n, 0), (n, n)).copy_from(&self.dfdq);
        jac.view_mut((n, n), (n, n)).copy_from(&self.dfdv);
        Some(Ok(()))
    }

    fn step_accepted(&mut self, t: f64, y: &[f64]) {
        let (q, v) = y.split_at(self.n);
        self.sys.step_accepted(t, q, v);
    }
}

/// Why a symmetric mass matrix fails to factor when its structure is sound: an entry that
/// overflowed, or a diagonal spanning more than double precision resolves (a payload of
/// 1e30 kg on a link of 0.3 kg); empty otherwise. `m` is n×n in either storage order;
/// `name` names a row. For the failure path only: one pass over the matrix.
pub(crate) fn mass_diagnosis(m: &[f64], n: usize, name: &dyn Fn(usize) -> String) -> String {
    if let Some(k) = m.iter().position(|x| !x.is_finite()) {
        return format!(
            ": entry ({}, {}) is {}, a parameter or the state overflowed double precision",
            name(k / n),
            name(k % n),
            m[k]
        );
    }
    let diag = |i: usize| m[i * n + i].abs();
    let (lo, hi) = (0..n).fold((0, 0), |(lo, hi), i| {
        (
            if diag(i) < diag(lo) { i } else { lo },
            if diag(i) > diag(hi) { i } else { hi },
        )
    });
    if n > 0 && diag(hi) > diag(lo) / f64::EPSILON {
        return format!(
            ": its diagonal spans {:.1e} ({}) to {:.1e} ({}), more than double precision \
             resolves; a parameter is many orders of magnitude larger than the rest",
            diag(hi),
            name(hi),
            diag(lo),
            name(lo)
        );
    }
    String::new()
}
