//! Linearization of a model about an operating point: reduced mass, stiffness and damping
//! matrices, the first-order state space, and natural frequencies. The one linearizer:
//! the tests call it on models, the driver (`flexarm modes`, `linearize`, the preflight
//! and the validity monitor) on a scene's initial state through `driver::linearize`.
//!
//! M(q) u' = f(t, q, u, inputs, D^α q) is linearized about (q₀, u₀) in which some
//! coordinates are *prescribed*: held at their operating value (u₀ = 0) or driven at the
//! constant rate u₀ (a hub spinning at Ω). The remaining *free* coordinates obey
//!
//!   M_ff δq̈ + C δq̇ + K δq = F δinputs,   K = −∂f_f/∂q_f, C = −∂f_f/∂u_f, F = ∂f_f/∂inputs.
//!
//! The accelerations of every coordinate vanish at the operating point (free ones by
//! equilibrium, prescribed ones by their constant rate), so ∂M/∂q · u' drops out and only
//! M_ff enters. A spinning coordinate advances in time, so the linear system is
//! time-invariant only if f_f does not depend on its position: that is checked, and a model
//! where it does (a periodic operating point) is refused rather than silently frozen,
//! unless [`LinearizeOptions::frozen_time`] asks for the linearization at that instant.
//!
//! At a point that is not an equilibrium (a scene's initial state with a drive
//! accelerating) the accelerations q̈₀ are given in [`LinearizeOptions::accelerations`];
//! the stiffness then gains (∂M/∂q) q̈₀, by central differences of M (M is a low-degree
//! polynomial in q, so they are exact to round-off):
//! M δq̈ = (∂f/∂q − (∂M/∂q) q̈₀) δq + ∂f/∂q̇ δq̇ + ∂f/∂inputs δinputs.
//!
//! With a spinning coordinate the free coordinates are not at rest where they were at rest
//! without spin (with gravity on, the deflection under gravity changes with the centrifugal
//! stiffening), so by default the equilibrium f_f(q) = 0 is first solved by Newton's method
//! from q₀; with the load off it is q₀ itself and no step is taken.
//!
//! Jacobians come from [`Model::force_jacobians`] when the model has them; the ∂f/∂(D^α q)
//! part (Kelvin–Voigt: D^α q = u) and the input matrix are always by differences, since the
//! trait has no analytic form for them. Finite differences are central with step
//! h = δ·max(|x|, 1), δ = ε^(1/3) ≈ 6.1e-6: truncation error h²|f'''|/6 and rounding error
//! ε|f|/h balance at about ε^(2/3) ≈ 4e-11 relative to the force scale, for coordinates and
//! rates of order one or below in their units (angles, metres of travel and modal
//! amplitudes of a metre-long link); central differences are exact up to rounding for
//! forces at most quadratic in each variable (elastic, Coriolis, centrifugal terms). Set
//! [`LinearizeOptions::relative_step`] for other scalings.

use crate::model::{Model, ModelError};
use nalgebra::linalg::balancing::balance_parlett_reinsch;
use nalgebra::{Complex, DMatrix, DVector, Schur};
use thiserror::Error;

/// What is passed as the `frac` argument (D^α q) while linearizing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FractionalArgument {
    /// D^α q = 0: a fractional damping term (α < 1) has no finite-dimensional linear form;
    /// it is dropped (switch the effect off to say so explicitly).
    #[default]
    Zero,
    /// D^α q = u (α = 1, Kelvin–Voigt): its derivative is part of the damping matrix.
    Velocity,
}

/// Where the force Jacobians may come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum JacobianMethod {
    /// The model's analytic Jacobians if it has them, else finite differences.
    #[default]
    Auto,
    /// Always finite differences (to cross-check analytic Jacobians).
    FiniteDifference,
}

/// Where the force Jacobians did come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianSource {
    Analytic,
    FiniteDifference,
}

/// The point to linearize about. `u` holds the constant rates of spinning prescribed
/// coordinates; `q` of the free ones is the starting guess when the equilibrium is solved.
#[derive(Clone, Debug)]
pub struct OperatingPoint {
    pub t: f64,
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub inputs: Vec<f64>,
    /// Effect mask, as for [`Model::forces`].
    pub effects: u64,
}

#[derive(Clone, Debug)]
pub struct LinearizeOptions {
    /// Coordinates whose motion is prescribed (fixed, or spinning at their rate in u₀).
    pub prescribed: Vec<usize>,
    /// Solve f_f(q) = 0 for the free coordinates first (then their rates must be zero).
    pub solve_equilibrium: bool,
    pub fractional: FractionalArgument,
    pub jacobians: JacobianMethod,
    /// δ in the finite-difference step h = δ·max(|x|, 1).
    pub relative_step: f64,
    /// Newton stops when the step is below this times max(|q_f|∞, 1).
    pub newton_tolerance: f64,
    pub max_newton_iterations: usize,
    /// q̈ of every coordinate at the operating point; empty for zero (an equilibrium,
    /// constant rates). Not with `solve_equilibrium`.
    pub accelerations: Vec<f64>,
    /// Linearize at `t` even where the free forces depend on a moving prescribed
    /// coordinate (a drive's instant), instead of refusing the point as not steady.
    pub frozen_time: bool,
}

impl Default for LinearizeOptions {
    fn default() -> Self {
        Self {
            prescribed: Vec::new(),
            solve_equilibrium: true,
            fractional: FractionalArgument::Zero,
            jacobians: JacobianMethod::Auto,
            relative_step: f64::EPSILON.cbrt(),
            newton_tolerance: 1e-13,
            max_newton_iterations: 50,
            accelerations: Vec::new(),
            frozen_time: false,
        }
    }
}

#[derive(Debug, Error)]
pub enum LinearizeError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("{what}: expected {expected} values, got {got}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("option `{name}` = {value} is not valid: {why}")]
    BadOption {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("prescribed coordinate {index} is out of range (the model has {dim})")]
    PrescribedOutOfRange { index: usize, dim: usize },
    #[error("coordinate {index} is prescribed twice")]
    PrescribedTwice { index: usize },
    #[error("every coordinate is prescribed: nothing is left to linearize")]
    NoFreeCoordinates,
    #[error(
        "free coordinate {index} moves at the operating point (rate {rate}): an equilibrium \
         needs the free rates to be zero (prescribe it, or set solve_equilibrium = false)"
    )]
    FreeCoordinateMoving { index: usize, rate: f64 },
    #[error("the model returned a non-finite {what} in row {row} (perturbing {column})")]
    ModelNonFinite {
        what: &'static str,
        row: usize,
        column: &'static str,
    },
    #[error(
        "the forces on the free coordinates depend on the position of spinning coordinate \
         {index} (|∂f/∂q| = {dependence:.3e} relative to the stiffness): the operating point \
         is periodic, not steady; hold it fixed instead"
    )]
    NotSteady { index: usize, dependence: f64 },
    #[error(
        "no equilibrium found after {iterations} Newton iterations (last step {step:.3e}, \
         residual {residual:.3e})"
    )]
    EquilibriumNotFound {
        iterations: usize,
        step: f64,
        residual: f64,
    },
    #[error(
        "the stiffness of the free coordinates is singular at iteration {iteration} while \
         the forces are not balanced (residual {residual:.3e}): no isolated equilibrium \
         (a free rigid-body coordinate under load?)"
    )]
    SingularStiffness { iteration: usize, residual: f64 },
    #[error("the reduced mass matrix is singular")]
    SingularMass,
    #[error("the reduced mass matrix is not positive definite")]
    MassNotPositiveDefinite,
    #[error(
        "the {what} matrix is not symmetric (relative asymmetry {asymmetry:.3e} > {tolerance:.1e})"
    )]
    Unsymmetric {
        what: &'static str,
        asymmetry: f64,
        tolerance: f64,
    },
    #[error("the eigenvalue iteration did not converge")]
    EigenNoConvergence,
}

/// The linearized system over the free coordinates (reduced indices follow `free`).
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Full-state indices of the free coordinates, increasing.
    pub free: Vec<usize>,
    /// The operating point actually used (the equilibrium, if solved), full state.
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub mass: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    /// ∂f_f/∂inputs, n × inputs.
    pub input_forces: DMatrix<f64>,
    /// x = (δq_f, δu_f): ẋ = A x + B δinputs.
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    /// f_f at the operating point (zero at an equilibrium, up to rounding).
    pub residual: Vec<f64>,
    pub jacobian_source: JacobianSource,
    pub newton_iterations: usize,
}

/// Relative asymmetry max|X − Xᵀ| / max|X| (0 for a zero matrix).
pub fn asymmetry(x: &DMatrix<f64>) -> f64 {
    let scale = x.amax();
    if scale == 0.0 {
        return 0.0;
    }
    (x - x.transpose()).amax() / scale
}

/// Tolerance on the asymmetry of K and M below which the undamped problem is solved: above
/// finite-difference noise (~1e-10), below any physical non-conservative coupling worth
/// keeping.
pub(crate) const SYMMETRY_TOLERANCE: f64 = 1e-8;

/// √λ of K x = λ M x for symmetric K, M (M positive definite), by Cholesky reduction to
/// L⁻¹ K L⁻ᵀ. Sorted by λ; a negative λ (static instability, e.g. buckling or centrifugal
/// softening beyond the stiffness) is reported as −√|λ|, its divergence rate.
pub fn symmetric_frequencies(
    k: &DMatrix<f64>,
    m: &DMatrix<f64>,
) -> Result<Vec<f64>, LinearizeError> {
    let n = k.nrows();
    if k.ncols() != n || m.nrows() != n || m.ncols() != n {
        return Err(LinearizeError::Dimension {
            what: "mass matrix (square, same size as the stiffness)",
            expected: n * n,
            got: m.len(),
        });
    }
    for (what, x) in [("stiffness", k), ("mass", m)] {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(LinearizeError::NonFinite {
                what,
                index: i,
                value: x[i],
            });
        }
        let a = asymmetry(x);
        if a > SYMMETRY_TOLERANCE {
            return Err(LinearizeError::Unsymmetric {
                what,
                asymmetry: a,
                tolerance: SYMMETRY_TOLERANCE,
            });
        }
    }
    let ms = (m + m.transpose()) * 0.5;
    let ks = (k + k.transpose()) * 0.5;
    let chol = ms
        .cholesky()
        .ok_or(LinearizeError::MassNotPositiveDefinite)?;
    let l = chol.l();
    // L⁻¹ K L⁻ᵀ by two triangular solves (no explicit inverse).
    let y = l
        .solve_lower_triangular(&ks)
        .ok_or(LinearizeError::MassNotPositiveDefinite)?;
    let z = l
        .solve_lower_triangular(&y.transpose())
        .ok_or(LinearizeError::MassNotPositiveDefinite)?;
    let z = (&z + z.transpose()) * 0.5;
    let eig = nalgebra::SymmetricEigen::try_new(z, f64::EPSILON, 1000 * n.max(1))
        .ok_or(LinearizeError::EigenNoConvergence)?;
    let mut lam: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    lam.sort_by(f64::total_cmp);
    Ok(lam
        .into_iter()
        .map(|l| if l >= 0.0 { l.sqrt() } else { -(-l).sqrt() })
        .collect())
}

impl Linearization {
    pub fn dim(&self) -> usize {
        self.free.len()
    }

    /// Position of full-state coordinate `index` among the free ones.
    pub fn reduced_index(&self, index: usize) -> Option<usize> {
        self.free.iter().position(|&i| i == index)
    }

    /// Undamped natural frequencies (rad/s) from K x = ω² M x; needs K and M symmetric
    /// (gyroscopic and damping terms ignored). Rigid-body zeros included.
    pub fn undamped_frequencies(&self) -> Result<Vec<f64>, LinearizeError> {
        symmetric_frequencies(&self.stiffness, &self.mass)
    }

    /// Eigenvalues of A, sorted by |Im| then Re.
    ///
    /// Computed on a similar, better conditioned matrix: with M = L Lᵀ (symmetric positive
    /// definite M) the state y = (Lᵀ δq, Lᵀ δq̇) has the blocks L⁻¹ K L⁻ᵀ, L⁻¹ C L⁻ᵀ,
    /// whereas M⁻¹K carries the condition number of M (large for polynomial bases) into
    /// every entry. The Schur iteration then runs on a balanced copy: the blocks mix an
    /// identity with entries of order ω_max², and without balancing the low eigenvalues
    /// would carry errors of order ε·ω_max².
    pub fn eigenvalues(&self) -> Result<Vec<Complex<f64>>, LinearizeError> {
        let mut a = self
            .symmetrized_state_matrix()
            .unwrap_or_else(|| self.a.clone());
        balance_parlett_reinsch(&mut a);
        let n = a.nrows();
        let schur = Schur::try_new(a, f64::EPSILON, 1000 * n.max(1))
            .ok_or(LinearizeError::EigenNoConvergence)?;
        let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
        ev.sort_by(|x, y| {
            x.im.abs()
                .total_cmp(&y.im.abs())
                .then(x.re.total_cmp(&y.re))
        });
        Ok(ev)
    }

    /// The state matrix in y = (Lᵀ δq, Lᵀ δq̇), if M is symmetric positive definite.
    fn symmetrized_state_matrix(&self) -> Option<DMatrix<f64>> {
        if asymmetry(&self.mass) > SYMMETRY_TOLERANCE {
            return None;
        }
        let l = ((&self.mass + self.mass.transpose()) * 0.5).cholesky()?.l();
        let congruent = |x: &DMatrix<f64>| -> Option<DMatrix<f64>> {
            let y = l.solve_lower_triangular(x)?;
            Some(l.solve_lower_triangular(&y.transpose())?.transpose())
        };
        let k = congruent(&self.stiffness)?;
        let c = congruent(&self.damping)?;
        let n = self.dim();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
        }
        a.view_mut((n, 0), (n, n)).copy_from(&(-k));
        a.view_mut((n, n), (n, n)).copy_from(&(-c));
        a.iter().all(|v| v.is_finite()).then_some(a)
    }

    /// One frequency per degree of freedom: |Im λ| of the eigenvalues of A, sorted. Each
    /// complex pair gives one; real eigenvalues (rigid-body modes, overdamped or divergent
    /// motion) come in pairs and give zeros.
    pub fn frequencies(&self) -> Result<Vec<f64>, LinearizeError> {
        let ev = self.eigenvalues()?;
        Ok(ev.iter().skip(1).step_by(2).map(|z| z.im.abs()).collect())
    }
}

/// Forces with the fractional argument chosen by the options.
struct Eval<'a> {
    model: &'a dyn Model,
    t: f64,
    effects: u64,
    fractional: FractionalArgument,
    /// D^α = 0 of the coordinates and of the model's products.
    zeros: Vec<f64>,
    products: crate::products::FracProducts,
}

impl Eval<'_> {
    fn forces(
        &self,
        q: &[f64],
        u: &[f64],
        inputs: &[f64],
        column: &'static str,
        f: &mut [f64],
    ) -> Result<(), LinearizeError> {
        let frac = match self.fractional {
            FractionalArgument::Zero => self.zeros.clone(),
            FractionalArgument::Velocity => self.products.kelvin_voigt(q, u),
        };
        self.model.forces(
            &crate::model::Point {
                t: self.t,
                q,
                u,
                inputs,
                frac: &frac,
                effects: self.effects,
            },
            f,
        )?;
        check_finite_output("force", column, f)
    }
}

fn check_finite_output(
    what: &'static str,
    column: &'static str,
    f: &[f64],
) -> Result<(), LinearizeError> {
    match f.iter().position(|v| !v.is_finite()) {
        Some(row) => Err(LinearizeError::ModelNonFinite { what, row, column }),
        None => Ok(()),
    }
}

fn check_finite(what: &'static str, x: &[f64]) -> Result<(), LinearizeError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(LinearizeError::NonFinite {
            what,
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

/// A central-difference step that is exactly representable as (x + h) − x.
fn step(x: f64, delta: f64) -> f64 {
    let h = delta * x.abs().max(1.0);
    (x + h) - x
}

/// Full Jacobians ∂f/∂q and ∂f/∂u (dim × dim), the latter including ∂f/∂frac when
/// frac = u.
fn jacobians(
    ev: &Eval,
    q: &[f64],
    u: &[f64],
    inputs: &[f64],
    opts: &LinearizeOptions,
) -> Result<(DMatrix<f64>, DMatrix<f64>, JacobianSource), LinearizeError> {
    let n = q.len();
    if opts.jacobians == JacobianMethod::Auto {
        let mut dq = vec![0.0; n * n];
        let mut du = vec![0.0; n * n];
        let nfrac = ev.zeros.len();
        let mut dfr = vec![0.0; n * nfrac];
        let frac: Vec<f64> = match opts.fractional {
            FractionalArgument::Zero => ev.zeros.clone(),
            FractionalArgument::Velocity => ev.products.kelvin_voigt(q, u),
        };
        if let Some(r) = ev.model.force_jacobians(
            &crate::model::Point {
                t: ev.t,
                q,
                u,
                inputs,
                frac: &frac,
                effects: ev.effects,
            },
            crate::model::Jacobians {
                dfdq: &mut dq,
                dfdu: &mut du,
                dfdfrac: &mut dfr,
            },
        ) {
            r?;
            check_finite_output("analytic df/dq", "q", &dq)?;
            check_finite_output("analytic df/du", "u", &du)?;
            check_finite_output("analytic df/dfrac", "frac", &dfr)?;
            if opts.fractional == FractionalArgument::Velocity {
                // Kelvin-Voigt: frac = (u, ds/dt), so df/du gains df/dfrac (through
                // ds/dq for the products, which also add ∂(ds/dt)/∂q to df/dq).
                for i in 0..n {
                    for j in 0..n {
                        du[i * n + j] += dfr[i * nfrac + j];
                    }
                }
                ev.products
                    .compose_kelvin_voigt(&dfr, q, u, &mut dq, &mut du);
            }
            let dfdq = DMatrix::from_row_slice(n, n, &dq);
            let dfdu = DMatrix::from_row_slice(n, n, &du);
            return Ok((dfdq, dfdu, JacobianSource::Analytic));
        }
    }
    let dfdq = difference_columns(ev, q, u, inputs, Perturb::Q, opts.relative_step)?;
    let dfdu = difference_columns(ev, q, u, inputs, Perturb::U, opts.relative_step)?;
    Ok((dfdq, dfdu, JacobianSource::FiniteDifference))
}

#[derive(Clone, Copy)]
enum Perturb {
    Q,
    U,
    Inputs,
}

/// Central-difference ∂f/∂(q | u | inputs), all rows.
fn difference_columns(
    ev: &Eval,
    q: &[f64],
    u: &[f64],
    inputs: &[f64],
    which: Perturb,
    delta: f64,
) -> Result<DMatrix<f64>, LinearizeError> {
    let n = q.len();
    let (base, column): (&[f64], &'static str) = match which {
        Perturb::Q => (q, "q"),
        Perturb::U => (u, "u"),
        Perturb::Inputs => (inputs, "inputs"),
    };
    let cols = base.len();
    let mut out = DMatrix::zeros(n, cols);
    let mut fp = vec![0.0; n];
    let mut fm = vec![0.0; n];
    let mut xp = base.to_vec();
    let mut xm = base.to_vec();
    for j in 0..cols {
        let h = step(base[j], delta);
        xp[j] = base[j] + h;
        xm[j] = base[j] - h;
        match which {
            Perturb::Q => {
                ev.forces(&xp, u, inputs, column, &mut fp)?;
                ev.forces(&xm, u, inputs, column, &mut fm)?;
            }
            Perturb::U => {
                ev.forces(q, &xp, inputs, column, &mut fp)?;
                ev.forces(q, &xm, inputs, column, &mut fm)?;
            }
            Perturb::Inputs => {
                ev.forces(q, u, &xp, column, &mut fp)?;
                ev.forces(q, u, &xm, column, &mut fm)?;
            }
        }
        xp[j] = base[j];
        xm[j] = base[j];
        for i in 0..n {
            out[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    Ok(out)
}

fn submatrix(x: &DMatrix<f64>, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), cols.len(), |i, j| x[(rows[i], cols[j])])
}

fn free_coordinates(dim: usize, prescribed: &[usize]) -> Result<Vec<usize>, LinearizeError> {
    let mut is_prescribed = vec![false; dim];
    for &p in prescribed {
        if p >= dim {
            return Err(LinearizeError::PrescribedOutOfRange { index: p, dim });
        }
        if is_prescribed[p] {
            return Err(LinearizeError::PrescribedTwice { index: p });
        }
        is_prescribed[p] = true;
    }
    let free: Vec<usize> = (0..dim).filter(|&i| !is_prescribed[i]).collect();
    if free.is_empty() {
        return Err(LinearizeError::NoFreeCoordinates);
    }
    Ok(free)
}

fn check_inputs(
    model: &dyn Model,
    op: &OperatingPoint,
    opts: &LinearizeOptions,
) -> Result<(), LinearizeError> {
    let n = model.dim();
    let ni = model.description().inputs.len();
    for (what, got, expected) in [
        ("operating point q", op.q.len(), n),
        ("operating point u", op.u.len(), n),
        ("operating point inputs", op.inputs.len(), ni),
    ] {
        if got != expected {
            return Err(LinearizeError::Dimension {
                what,
                expected,
                got,
            });
        }
    }
    if !opts.accelerations.is_empty() && opts.accelerations.len() != n {
        return Err(LinearizeError::Dimension {
            what: "operating point accelerations",
            expected: n,
            got: opts.accelerations.len(),
        });
    }
    if opts.solve_equilibrium && opts.accelerations.iter().any(|a| *a != 0.0) {
        return Err(LinearizeError::BadOption {
            name: "accelerations",
            value: opts.accelerations.iter().fold(0.0, |m, a| a.abs().max(m)),
            why: "an equilibrium has none (set solve_equilibrium = false)",
        });
    }
    check_finite("operating point q", &op.q)?;
    check_finite("operating point u", &op.u)?;
    check_finite("operating point accelerations", &opts.accelerations)?;
    check_finite("operating point inputs", &op.inputs)?;
    if !op.t.is_finite() {
        return Err(LinearizeError::NonFinite {
            what: "operating point t",
            index: 0,
            value: op.t,
        });
    }
    let d = opts.relative_step;
    if !(d.is_finite() && d > 0.0 && d < 0.1) {
        return Err(LinearizeError::BadOption {
            name: "relative_step",
            value: d,
            why: "must lie in (0, 0.1)",
        });
    }
    let tol = opts.newton_tolerance;
    if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
        return Err(LinearizeError::BadOption {
            name: "newton_tolerance",
            value: tol,
            why: "must lie in (0, 1)",
        });
    }
    Ok(())
}

/// Newton on f_f(q) = 0 over the free coordinates, with backtracking on |f_f|∞.
fn solve_equilibrium(
    ev: &Eval,
    q: &mut [f64],
    u: &[f64],
    inputs: &[f64],
    free: &[usize],
    opts: &LinearizeOptions,
) -> Result<usize, LinearizeError> {
    let n = q.len();
    let mut f = vec![0.0; n];
    let residual = |f: &[f64]| free.iter().map(|&i| f[i].abs()).fold(0.0, f64::max);
    ev.forces(q, u, inputs, "q", &mut f)?;
    let mut r = residual(&f);
    if r == 0.0 {
        return Ok(0);
    }
    let r0 = r;
    let mut last_step = f64::INFINITY;
    let mut iterations_done = 0;
    for iteration in 1..=opts.max_newton_iterations {
        iterations_done = iteration;
        let (dfdq, _, _) = jacobians(ev, q, u, inputs, opts)?;
        let j = submatrix(&dfdq, free, free);
        // The residual cannot drop below the rounding of the terms f sums: the initial
        // load and the forces J q (an ill-conditioned J turns that noise into steps
        // larger than the step tolerance, so this test comes first).
        let q_size = free.iter().map(|&i| q[i].abs()).fold(0.0, f64::max);
        let noise = 64.0 * f64::EPSILON * r0.max(j.amax() * q_size);
        if iteration > 1 && r <= noise {
            return Ok(iteration - 1);
        }
        let rhs = DVector::from_iterator(free.len(), free.iter().map(|&i| -f[i]));
        let lu = j.lu();
        let dx = lu
            .solve(&rhs)
            .filter(|d| d.iter().all(|v| v.is_finite()))
            .ok_or(LinearizeError::SingularStiffness {
                iteration,
                residual: r,
            })?;
        let scale = free.iter().map(|&i| q[i].abs()).fold(1.0, f64::max);
        let q_old: Vec<f64> = q.to_vec();
        if dx.amax() <= opts.newton_tolerance * scale {
            // A step at the rounding level: take it and stop (the residual may not drop).
            for (k, &i) in free.iter().enumerate() {
                q[i] = q_old[i] + dx[k];
            }
            return Ok(iteration);
        }
        // Backtracking: the full step unless it raises the residual.
        let mut lambda = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            for (k, &i) in free.iter().enumerate() {
                q[i] = q_old[i] + lambda * dx[k];
            }
            ev.forces(q, u, inputs, "q", &mut f)?;
            let r_new = residual(&f);
            if r_new <= r {
                r = r_new;
                accepted = true;
                break;
            }
            lambda *= 0.5;
        }
        last_step = lambda * dx.amax();
        if !accepted {
            q.copy_from_slice(&q_old);
            break;
        }
        if r == 0.0 {
            return Ok(iteration);
        }
    }
    Err(LinearizeError::EquilibriumNotFound {
        iterations: iterations_done,
        step: last_step,
        residual: r,
    })
}

/// (∂M/∂q_j) a over the free rows and columns, by central differences of M.
fn mass_derivative_times(
    model: &dyn Model,
    q: &[f64],
    effects: u64,
    a: &[f64],
    free: &[usize],
) -> Result<DMatrix<f64>, LinearizeError> {
    let n = q.len();
    let mut out = DMatrix::zeros(free.len(), free.len());
    let mut m = vec![0.0; n * n];
    let mut qs = q.to_vec();
    for (col, &j) in free.iter().enumerate() {
        let h = step(q[j], 1e-5);
        for s in [1.0, -1.0] {
            qs[j] = q[j] + s * h;
            model.mass(&qs, effects, &mut m)?;
            check_finite_output("mass entry", "q", &m)?;
            for (row, &i) in free.iter().enumerate() {
                let ma: f64 = m[i * n..(i + 1) * n]
                    .iter()
                    .zip(a)
                    .map(|(x, y)| x * y)
                    .sum();
                out[(row, col)] += s * ma / (2.0 * h);
            }
        }
        qs[j] = q[j];
    }
    Ok(out)
}

/// Linearize `model` about `op` with the coordinates in `opts.prescribed` prescribed.
pub fn linearize(
    model: &dyn Model,
    op: &OperatingPoint,
    opts: &LinearizeOptions,
) -> Result<Linearization, LinearizeError> {
    check_inputs(model, op, opts)?;
    let n = model.dim();
    let free = free_coordinates(n, &opts.prescribed)?;
    let ev = Eval {
        model,
        t: op.t,
        effects: op.effects,
        fractional: opts.fractional,
        zeros: vec![0.0; crate::products::frac_len(model)],
        products: crate::products::FracProducts::of(model),
    };
    let mut q = op.q.clone();
    let u = op.u.clone();
    let mut newton_iterations = 0;
    if opts.solve_equilibrium {
        if let Some(&i) = free.iter().find(|&&i| u[i] != 0.0) {
            return Err(LinearizeError::FreeCoordinateMoving {
                index: i,
                rate: u[i],
            });
        }
        newton_iterations = solve_equilibrium(&ev, &mut q, &u, &op.inputs, &free, opts)?;
    }

    let (dfdq, dfdu, jacobian_source) = jacobians(&ev, &q, &u, &op.inputs, opts)?;
    let mut stiffness = -submatrix(&dfdq, &free, &free);
    if opts.accelerations.iter().any(|a| *a != 0.0) {
        stiffness += mass_derivative_times(model, &q, op.effects, &opts.accelerations, &free)?;
    }
    let damping = -submatrix(&dfdu, &free, &free);

    // A spinning coordinate moves: the reduced system is steady only if f_f ignores it.
    let k_scale = stiffness.amax().max(f64::MIN_POSITIVE);
    for &p in &opts.prescribed {
        if u[p] != 0.0 && !opts.frozen_time {
            let dependence = free.iter().map(|&i| dfdq[(i, p)].abs()).fold(0.0, f64::max) / k_scale;
            if dependence > 1e-6 {
                return Err(LinearizeError::NotSteady {
                    index: p,
                    dependence,
                });
            }
        }
    }

    let ni = op.inputs.len();
    let dfdi = difference_columns(&ev, &q, &u, &op.inputs, Perturb::Inputs, opts.relative_step)?;
    let input_forces = submatrix(&dfdi, &free, &(0..ni).collect::<Vec<_>>());

    let mut mm = vec![0.0; n * n];
    model.mass(&q, op.effects, &mut mm)?;
    check_finite_output("mass entry", "nothing: the operating point", &mm)?;
    let full_mass = DMatrix::from_row_slice(n, n, &mm);
    let mass = submatrix(&full_mass, &free, &free);

    let nf = free.len();
    let lu = mass.clone().lu();
    let minv_k = lu.solve(&stiffness).ok_or(LinearizeError::SingularMass)?;
    let minv_c = lu.solve(&damping).ok_or(LinearizeError::SingularMass)?;
    let minv_b = lu
        .solve(&input_forces)
        .ok_or(LinearizeError::SingularMass)?;
    if minv_k.iter().chain(minv_c.iter()).any(|v| !v.is_finite()) {
        return Err(LinearizeError::SingularMass);
    }
    let mut a = DMatrix::zeros(2 * nf, 2 * nf);
    for i in 0..nf {
        a[(i, nf + i)] = 1.0;
    }
    a.view_mut((nf, 0), (nf, nf)).copy_from(&(-minv_k));
    a.view_mut((nf, nf), (nf, nf)).copy_from(&(-minv_c));
    let mut b = DMatrix::zeros(2 * nf, ni);
    b.view_mut((nf, 0), (nf, ni)).copy_from(&minv_b);

    let mut f = vec![0.0; n];
    ev.forces(&q, &u, &op.inputs, "nothing: the operating point", &mut f)?;
    let residual = free.iter().map(|&i| f[i]).collect();

    Ok(Linearization {
        free,
        q,
        u,
        mass,
        stiffness,
        damping,
        input_forces,
        a,
        b,
        residual,
        jacobian_source,
        newton_iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{CoordinateDesc, ModelDescription};

    const NAMES: [&str; 4] = ["a", "b", "c", "e"];

    fn description(n: usize, inputs: usize) -> ModelDescription {
        ModelDescription {
            name: "test",
            coordinates: (0..n)
                .map(|i| CoordinateDesc {
                    name: NAMES[i],
                    count: 1,
                    offset: i,
                    is_field: false,
                })
                .collect(),
            parameters: vec![],
            inputs: ["T", "F"][..inputs].to_vec(),
            effects: vec![],
            length_parameter: None,
            field_lengths: Vec::new(),
            alpha_parameter: None,
            deflection_bounds: vec![],
        }
    }

    /// f = −K q − C u − C_f D^α q + B inputs, optionally with analytic Jacobians.
    struct LinearModel {
        desc: ModelDescription,
        m: DMatrix<f64>,
        k: DMatrix<f64>,
        c: DMatrix<f64>,
        cf: DMatrix<f64>,
        b: DMatrix<f64>,
        analytic: bool,
        nan: bool,
    }

    impl LinearModel {
        fn new(m: DMatrix<f64>, k: DMatrix<f64>, c: DMatrix<f64>, b: DMatrix<f64>) -> Self {
            let n = m.nrows();
            Self {
                desc: description(n, b.ncols()),
                cf: DMatrix::zeros(n, n),
                m,
                k,
                c,
                b,
                analytic: false,
                nan: false,
            }
        }
    }

    impl Model for LinearModel {
        fn description(&self) -> &ModelDescription {
            &self.desc
        }
        fn mass_is_constant(&self) -> bool {
            true
        }
        fn mass(&self, _q: &[f64], _effects: u64, m: &mut [f64]) -> Result<(), ModelError> {
            let n = self.m.nrows();
            for i in 0..n {
                for j in 0..n {
                    m[i * n + j] = self.m[(i, j)];
                }
            }
            Ok(())
        }
        fn forces(&self, at: &crate::model::Point, f: &mut [f64]) -> Result<(), ModelError> {
            let crate::model::Point {
                t: _t,
                q,
                u,
                inputs,
                frac,
                effects: _effects,
            } = *at;
            let q = DVector::from_column_slice(q);
            let u = DVector::from_column_slice(u);
            let fr = DVector::from_column_slice(frac);
            let i = DVector::from_column_slice(inputs);
            let r = -(&self.k * q) - &self.c * u - &self.cf * fr + &self.b * i;
            f.copy_from_slice(r.as_slice());
            if self.nan {
                f[1] = f64::NAN;
            }
            Ok(())
        }
        fn parameters(&self) -> &[f64] {
            &[]
        }
        fn force_jacobians(
            &self,
            at: &crate::model::Point,
            jac: crate::model::Jacobians,
        ) -> Option<Result<(), ModelError>> {
            let crate::model::Point {
                t: _t,
                q: _q,
                u: _u,
                inputs: _inputs,
                frac: _frac,
                effects: _effects,
            } = *at;
            let crate::model::Jacobians {
                dfdq,
                dfdu,
                dfdfrac,
            } = jac;
            if !self.analytic {
                return None;
            }
            let n = self.m.nrows();
            for i in 0..n {
                for j in 0..n {
                    dfdq[i * n + j] = -self.k[(i, j)];
                    dfdu[i * n + j] = -self.c[(i, j)];
                    dfdfrac[i * n + j] = -self.cf[(i, j)];
                }
            }
            Some(Ok(()))
        }
    }

    /// A bead of mass m on a rod spinning about a fixed axis (hub inertia I), held by a
    /// spring k (r − r0) + k3 (r − r0)³; optional gravity g in the plane of rotation.
    /// Coordinates θ, r; input T on θ.
    struct Bead {
        desc: ModelDescription,
        p: [f64; 6],
    }

    impl Bead {
        fn new(g: f64) -> Self {
            // I, m, k, k3, r0, g
            Self {
                desc: description(2, 1),
                p: [0.3, 2.0, 50.0, 400.0, 0.5, g],
            }
        }
    }

    impl Model for Bead {
        fn description(&self) -> &ModelDescription {
            &self.desc
        }
        fn mass_is_constant(&self) -> bool {
            false
        }
        fn mass(&self, q: &[f64], _effects: u64, m: &mut [f64]) -> Result<(), ModelError> {
            let [i, mass, ..] = self.p;
            m.copy_from_slice(&[i + mass * q[1] * q[1], 0.0, 0.0, mass]);
            Ok(())
        }
        fn forces(&self, at: &crate::model::Point, f: &mut [f64]) -> Result<(), ModelError> {
            let crate::model::Point {
                t: _t,
                q,
                u,
                inputs,
                frac: _frac,
                effects: _effects,
            } = *at;
            let [_, m, k, k3, r0, g] = self.p;
            let (th, r) = (q[0], q[1]);
            let (thd, rd) = (u[0], u[1]);
            let s = r - r0;
            f[0] = inputs[0] - 2.0 * m * r * rd * thd - m * g * r * th.cos();
            f[1] = m * r * thd * thd - k * s - k3 * s * s * s - m * g * th.sin();
            Ok(())
        }
        fn parameters(&self) -> &[f64] {
            &self.p
        }
    }

    fn op(q: &[f64], u: &[f64], inputs: &[f64]) -> OperatingPoint {
        OperatingPoint {
            t: 0.0,
            q: q.to_vec(),
            u: u.to_vec(),
            inputs: inputs.to_vec(),
            effects: 0,
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// Two masses in a chain with Rayleigh damping C = a M + b K: exact frequencies from
    /// the 2 × 2 characteristic polynomial, damped ones from ζ = (a/ω + b ω)/2.
    fn chain(analytic: bool) -> (LinearModel, [f64; 2], f64, f64) {
        let (m1, m2, k1, k2) = (1.5, 0.7, 300.0, 120.0);
        let m = DMatrix::from_row_slice(2, 2, &[m1, 0.0, 0.0, m2]);
        let k = DMatrix::from_row_slice(2, 2, &[k1 + k2, -k2, -k2, k2]);
        let (ra, rb) = (0.4, 1e-3);
        let c = &m * ra + &k * rb;
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let mut model = LinearModel::new(m, k, c, b);
        model.analytic = analytic;
        // m1 m2 λ² − (m1 k2 + m2 (k1 + k2)) λ + k1 k2 = 0
        let (qa, qb, qc) = (m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let l1 = 2.0 * qc / (-qb + disc);
        let l2 = (-qb + disc) / (2.0 * qa);
        (model, [l1.sqrt(), l2.sqrt()], ra, rb)
    }

    #[test]
    fn chain_matrices_frequencies_and_damped_eigenvalues() {
        for analytic in [false, true] {
            let (model, w, ra, rb) = chain(analytic);
            let lin = linearize(
                &model,
                &op(&[0.0; 2], &[0.0; 2], &[0.0]),
                &Default::default(),
            )
            .unwrap();
            let expect = if analytic {
                JacobianSource::Analytic
            } else {
                JacobianSource::FiniteDifference
            };
            assert_eq!(lin.jacobian_source, expect);
            assert!((&lin.stiffness - &model.k).amax() <= 1e-9 * model.k.amax());
            assert!((&lin.damping - &model.c).amax() <= 1e-9 * model.c.amax());
            assert!((lin.b[(3, 0)] - 1.0 / 0.7).abs() < 1e-12 && lin.b[(2, 0)] == 0.0);
            let und = lin.undamped_frequencies().unwrap();
            for i in 0..2 {
                assert!(rel(und[i], w[i]) < 1e-12, "{und:?} vs {w:?}");
                let zeta = 0.5 * (ra / w[i] + rb * w[i]);
                let wd = w[i] * (1.0 - zeta * zeta).sqrt();
                let ev = lin.eigenvalues().unwrap();
                let z = ev[2 * i + 1];
                assert!(rel(z.im.abs(), wd) < 1e-12 && rel(-z.re, zeta * w[i]) < 1e-10);
                assert!(rel(lin.frequencies().unwrap()[i], wd) < 1e-12);
            }
        }
    }

    #[test]
    fn kelvin_voigt_argument_adds_to_damping_also_beside_analytic_jacobians() {
        for analytic in [false, true] {
            let (mut model, ..) = chain(analytic);
            model.cf = DMatrix::from_row_slice(2, 2, &[0.5, -0.2, -0.2, 0.3]);
            let opts = LinearizeOptions {
                fractional: FractionalArgument::Velocity,
                ..Default::default()
            };
            let lin = linearize(&model, &op(&[0.0; 2], &[0.0; 2], &[0.0]), &opts).unwrap();
            let want = &model.c + &model.cf;
            assert!((&lin.damping - &want).amax() <= 1e-9 * want.amax());
            let lin0 = linearize(
                &model,
                &op(&[0.0; 2], &[0.0; 2], &[0.0]),
                &Default::default(),
            )
            .unwrap();
            assert!((&lin0.damping - &model.c).amax() <= 1e-9 * model.c.amax());
        }
    }

    #[test]
    fn spinning_bead_equilibrium_and_softened_frequency() {
        let bead = Bead::new(0.0);
        let [_, m, k, k3, r0, _] = bead.p;
        let omega = 4.0;
        let opts = LinearizeOptions {
            prescribed: vec![0],
            ..Default::default()
        };
        let lin = linearize(&bead, &op(&[0.0, r0], &[omega, 0.0], &[0.0]), &opts).unwrap();
        let r = lin.q[1];
        let s = r - r0;
        // m r Ω² = k s + k3 s³, to rounding.
        let balance = m * r * omega * omega;
        assert!(rel(k * s + k3 * s * s * s, balance) < 1e-13, "r = {r}");
        assert!(lin.newton_iterations >= 3, "{}", lin.newton_iterations);
        let w = ((k + 3.0 * k3 * s * s - m * omega * omega) / m).sqrt();
        assert!(rel(lin.undamped_frequencies().unwrap()[0], w) < 1e-9);
        assert!(rel(lin.frequencies().unwrap()[0], w) < 1e-9);
        assert!(lin.residual[0].abs() < 1e-12 * balance);
    }

    #[test]
    fn free_spinning_hub_gives_a_rigid_zero_and_the_coriolis_stiffened_frequency() {
        let bead = Bead::new(0.0);
        let [i, m, k, k3, r0, _] = bead.p;
        let omega = 4.0;
        let held = linearize(
            &bead,
            &op(&[0.0, r0], &[omega, 0.0], &[0.0]),
            &LinearizeOptions {
                prescribed: vec![0],
                ..Default::default()
            },
        )
        .unwrap();
        let r = held.q[1];
        let s = r - r0;
        let opts = LinearizeOptions {
            solve_equilibrium: false,
            ..Default::default()
        };
        let lin = linearize(&bead, &op(&[0.0, r], &[omega, 0.0], &[0.0]), &opts).unwrap();
        let f = lin.frequencies().unwrap();
        let w2 = (k + 3.0 * k3 * s * s - m * omega * omega) / m
            + 4.0 * m * r * r * omega * omega / (i + m * r * r);
        assert!(f[0] < 1e-6 * f[1], "{f:?}");
        assert!(rel(f[1], w2.sqrt()) < 1e-9, "{f:?} vs {}", w2.sqrt());
        // Coriolis shows as an antisymmetric pair in C.
        let c = &lin.damping;
        assert!(
            (c[(0, 1)] - 2.0 * m * r * omega).abs() < 1e-8
                && (c[(1, 0)] + 2.0 * m * r * omega).abs() < 1e-8
        );
        // With the solve requested, a moving free coordinate is refused.
        let err = linearize(
            &bead,
            &op(&[0.0, r], &[omega, 0.0], &[0.0]),
            &Default::default(),
        );
        assert!(matches!(
            err,
            Err(LinearizeError::FreeCoordinateMoving { index: 0, .. })
        ));
    }

    #[test]
    fn periodic_operating_point_is_refused() {
        let bead = Bead::new(9.81);
        let opts = LinearizeOptions {
            prescribed: vec![0],
            solve_equilibrium: false,
            ..Default::default()
        };
        let err = linearize(&bead, &op(&[0.0, 0.5], &[4.0, 0.0], &[0.0]), &opts);
        assert!(
            matches!(err, Err(LinearizeError::NotSteady { index: 0, .. })),
            "{err:?}"
        );
        // Held fixed (rate 0), the same point is fine: gravity is then a constant load.
        let fixed = linearize(&bead, &op(&[0.3, 0.5], &[0.0, 0.0], &[0.0]), &opts);
        assert!(fixed.is_ok());
    }

    #[test]
    fn accelerating_point_adds_the_mass_derivative_and_frozen_time_accepts_a_drive() {
        // M = diag(I + m r², m): (∂M/∂q_j) a has the single entry ∂(M a)_θ/∂r = 2 m r a_θ.
        let bead = Bead::new(9.81);
        let [_, m, ..] = bead.p;
        let (r, a_theta) = (0.6, 3.0);
        let at = |accelerations: Vec<f64>| LinearizeOptions {
            solve_equilibrium: false,
            accelerations,
            ..Default::default()
        };
        let point = op(&[0.2, r], &[0.0, 0.0], &[0.0]);
        let still = linearize(&bead, &point, &at(Vec::new())).unwrap();
        let moving = linearize(&bead, &point, &at(vec![a_theta, -1.5])).unwrap();
        let gained = &moving.stiffness - &still.stiffness;
        let want = 2.0 * m * r * a_theta;
        assert!(rel(gained[(0, 1)], want) < 1e-9, "{gained}");
        for (i, j) in [(0, 0), (1, 0), (1, 1)] {
            assert!(gained[(i, j)].abs() < 1e-9 * want, "{gained}");
        }
        // The drive's instant: refused as periodic unless asked for at that time.
        let spun = op(&[0.0, 0.5], &[4.0, 0.0], &[0.0]);
        let frozen = LinearizeOptions {
            prescribed: vec![0],
            frozen_time: true,
            ..at(Vec::new())
        };
        assert!(linearize(&bead, &spun, &frozen).is_ok());
        let equilibrium_with_acceleration = LinearizeOptions {
            solve_equilibrium: true,
            ..at(vec![1.0, 0.0])
        };
        assert!(matches!(
            linearize(&bead, &point, &equilibrium_with_acceleration),
            Err(LinearizeError::BadOption {
                name: "accelerations",
                ..
            })
        ));
    }

    #[test]
    fn loaded_free_rigid_coordinate_has_no_equilibrium() {
        let bead = Bead::new(0.0);
        let err = linearize(
            &bead,
            &op(&[0.0, 0.5], &[0.0, 0.0], &[1.0]),
            &Default::default(),
        );
        assert!(
            matches!(err, Err(LinearizeError::SingularStiffness { .. })),
            "{err:?}"
        );
        // Unloaded: the rigid mode is a zero frequency beside the spring's √(k/m); the cubic
        // spring's truncation error k3 h²/k ≈ 3e-10 is the documented finite-difference one.
        let lin = linearize(
            &bead,
            &op(&[0.0, 0.5], &[0.0, 0.0], &[0.0]),
            &Default::default(),
        )
        .unwrap();
        let f = lin.undamped_frequencies().unwrap();
        assert!(
            f[0].abs() < 1e-9 && rel(f[1], (50.0f64 / 2.0).sqrt()) < 1e-9,
            "{f:?}"
        );
    }

    #[test]
    fn unsymmetric_stiffness_is_named_and_the_state_space_still_answers() {
        let m = DMatrix::identity(2, 2);
        let k = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 0.0, 1.0]);
        let model = LinearModel::new(m, k, DMatrix::zeros(2, 2), DMatrix::zeros(2, 0));
        let lin = linearize(&model, &op(&[0.0; 2], &[0.0; 2], &[]), &Default::default()).unwrap();
        assert!(matches!(
            lin.undamped_frequencies(),
            Err(LinearizeError::Unsymmetric {
                what: "stiffness",
                ..
            })
        ));
        let f = lin.frequencies().unwrap();
        assert!(
            rel(f[0], 1.0) < 1e-12 && rel(f[1], 2f64.sqrt()) < 1e-12,
            "{f:?}"
        );
    }

    #[test]
    fn bad_inputs_are_reported() {
        let (mut model, ..) = chain(false);
        let ok = op(&[0.0; 2], &[0.0; 2], &[0.0]);
        let mut bad = ok.clone();
        bad.q[1] = f64::NAN;
        let d = LinearizeOptions::default();
        assert!(matches!(
            linearize(&model, &bad, &d),
            Err(LinearizeError::NonFinite {
                what: "operating point q",
                index: 1,
                ..
            })
        ));
        let mut short = ok.clone();
        short.u.pop();
        assert!(matches!(
            linearize(&model, &short, &d),
            Err(LinearizeError::Dimension { .. })
        ));
        let pres = |p: Vec<usize>| LinearizeOptions {
            prescribed: p,
            ..Default::default()
        };
        assert!(matches!(
            linearize(&model, &ok, &pres(vec![2])),
            Err(LinearizeError::PrescribedOutOfRange { index: 2, dim: 2 })
        ));
        assert!(matches!(
            linearize(&model, &ok, &pres(vec![1, 1])),
            Err(LinearizeError::PrescribedTwice { index: 1 })
        ));
        assert!(matches!(
            linearize(&model, &ok, &pres(vec![0, 1])),
            Err(LinearizeError::NoFreeCoordinates)
        ));
        let step = LinearizeOptions {
            relative_step: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            linearize(&model, &ok, &step),
            Err(LinearizeError::BadOption {
                name: "relative_step",
                ..
            })
        ));
        model.nan = true;
        assert!(matches!(
            linearize(&model, &ok, &d),
            Err(LinearizeError::ModelNonFinite { row: 1, .. })
        ));
        let not_pd = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        assert!(matches!(
            symmetric_frequencies(&DMatrix::identity(2, 2), &not_pd),
            Err(LinearizeError::MassNotPositiveDefinite)
        ));
    }
}
