//! Linearization of a scene's model about its initial state, the driven coordinates
//! held to their motions: the scene's operating point (drives, inputs, damping law) handed
//! to the one linearizer, [`crate::linearize`], with the scene's names, and the natural
//! frequencies `flexarm modes` reports.
//!
//! M(q) q̈ = f(t, q, q̇, inputs) linearized at (q₀, q̇₀, q̈₀):
//! M δq̈ = (∂f/∂q − (∂M/∂q) q̈₀) δq + ∂f/∂q̇ δq̇ + ∂f/∂inputs δinputs.

use nalgebra::{Complex, DMatrix};

use crate::linearize::{FractionalArgument, JacobianSource, LinearizeOptions, OperatingPoint};
use crate::model::Model;
use crate::scene::Scene;

use super::core::Core;
use super::plan::{DampingLaw, Plan};
use super::DriverError;

/// The model's linearization ([`crate::linearize::Linearization`], over the scene's
/// unknowns) with the scene's names and what it leaves out.
#[derive(Debug, Clone)]
pub struct Linearization {
    pub t: f64,
    /// Names of the state: the unknowns, then their rates (`name_dot`).
    pub state_names: Vec<String>,
    pub input_names: Vec<String>,
    /// ẋ = A x + B u for x = (δq_f, δq̇_f); M_ff; the tangent stiffness
    /// K = −(∂f/∂q − (∂M/∂q) q̈₀) and the damping −∂f/∂q̇ of the unknowns.
    pub system: crate::linearize::Linearization,
    /// Caveats: what the linearization leaves out.
    pub notes: Vec<String>,
}

/// A scene's linearization reads as the model's (its matrices `a`, `mass`, ...).
impl std::ops::Deref for Linearization {
    type Target = crate::linearize::Linearization;
    fn deref(&self) -> &Self::Target {
        &self.system
    }
}

impl Linearization {
    /// ∂f/∂q̇ of the unknowns (damping and gyroscopic terms), the negated damping.
    pub fn velocity_jacobian(&self) -> DMatrix<f64> {
        -&self.system.damping
    }
}

/// Natural frequencies: √λ of K φ = λ M φ with K symmetrized, ascending.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Frequencies {
    /// rad/s; zeros are rigid-body modes; a negative entry −√(−λ) marks a divergent
    /// (statically unstable) mode.
    pub frequencies_rad_s: Vec<f64>,
    /// ‖K − Kᵀ‖ / (2‖K‖) (Frobenius): how far the tangent stiffness is from symmetric.
    pub stiffness_asymmetry: f64,
    /// Eigenvalues (re, im) of A, with damping and gyroscopic terms, sorted by |λ|.
    pub state_space_eigenvalues: Vec<(f64, f64)>,
    /// Per frequency (same order): the unknown that dominates its mode (index among the
    /// unknowns) and that unknown's share of the mode's kinetic energy φᵢ(Mφ)ᵢ/φᵀMφ. A
    /// list of 16 frequencies of two fields says little until each is tied to a field.
    pub dominant: Vec<(usize, f64)>,
}

impl Frequencies {
    /// The positive frequencies, ascending: the elastic modes, without the rigid-body
    /// zeros and the divergent (negative) entries.
    pub fn elastic(&self) -> Vec<f64> {
        self.frequencies_rad_s
            .iter()
            .copied()
            .filter(|w| *w > 0.0)
            .collect()
    }
}

/// The scene's model linearized at time t about its initial unknowns, the driven (and
/// removed) coordinates prescribed at their motions: the accelerations there are the
/// drives' and the unknowns' under their forces, so the stiffness carries (∂M/∂q) q̈₀,
/// and a drive the forces depend on is linearized at that instant.
pub fn linearize(model: &dyn Model, plan: &Plan, t: f64) -> Result<Linearization, DriverError> {
    let fail = |e: &dyn std::fmt::Display| DriverError::Setup {
        message: format!("linearization at t = {t}: {e}"),
    };
    let mut c = Core::new(model, plan);
    let qf: Vec<f64> = plan.free.iter().map(|&i| plan.q0[i]).collect();
    let uf: Vec<f64> = plan.free.iter().map(|&i| plan.u0[i]).collect();
    c.fill(t, &qf, Some(&uf));
    c.eval_inputs(t);
    let mut notes = Vec::new();
    let fractional = match plan.damping {
        DampingLaw::Off => FractionalArgument::Zero,
        DampingLaw::KelvinVoigt => {
            let n = c.n;
            c.frac[..n].copy_from_slice(&c.u);
            c.products.rates(&c.q, &c.u, &mut c.frac[n..]);
            FractionalArgument::Velocity
        }
        DampingLaw::Fractional { alpha, .. } => {
            notes.push(format!(
                "fractional damping D^{alpha} has memory and is not part of A (taken as 0)"
            ));
            FractionalArgument::Zero
        }
    };
    // The unknowns' accelerations at the point, beside the drives'.
    c.forces(t).map_err(|e| fail(&e))?;
    c.mass().map_err(|e| fail(&e))?;
    c.solve_free().map_err(|e| fail(&e))?;
    let op = OperatingPoint {
        t,
        q: c.q.clone(),
        u: c.u.clone(),
        inputs: c.inputs.clone(),
        effects: plan.effects,
    };
    let opts = LinearizeOptions {
        prescribed: (0..model.dim())
            .filter(|i| !plan.free.contains(i))
            .collect(),
        solve_equilibrium: false,
        fractional,
        accelerations: c.a.clone(),
        frozen_time: true,
        ..Default::default()
    };
    let system = crate::linearize::linearize(model, &op, &opts).map_err(|e| fail(&e))?;
    if system.jacobian_source == JacobianSource::FiniteDifference {
        notes.push("the model has no analytic Jacobians: central differences".into());
    }
    let mut state_names: Vec<String> = plan.free.iter().map(|&i| plan.names[i].clone()).collect();
    state_names.extend(plan.free.iter().map(|&i| format!("{}_dot", plan.names[i])));
    Ok(Linearization {
        t,
        state_names,
        input_names: plan.input_names.clone(),
        system,
        notes,
    })
}

/// A failure of the linearization or of the frequencies, located at the scene line that
/// set what failed: the mass matrix comes from the parameters (and the initial state
/// they are evaluated at); non-finite forces from the input largest at `t` (T = 1e308),
/// or from the parameters when no input acts. Other errors pass unchanged.
pub(crate) fn locate_failure(scene: &Scene, plan: &Plan, t: f64, e: DriverError) -> DriverError {
    let DriverError::Setup { message } = e else {
        return e;
    };
    let largest_input = plan
        .inputs
        .iter()
        .map(|p| p.value(t).abs())
        .enumerate()
        .filter(|(_, v)| *v > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| format!("inputs.{}", plan.input_names[i]));
    let (key, help) = match largest_input {
        Some(key) if !message.contains("mass matrix") => (
            key,
            "the model's forces overflow at this input: check its magnitude against the \
             model's units",
        ),
        _ => (
            "parameters".to_string(),
            "check the magnitudes of the parameters set here (masses, inertias, stiffnesses) \
             against the model's units",
        ),
    };
    DriverError::Scene(crate::scene::SceneErrors(vec![scene.error_at(
        &key,
        message,
        help.into(),
    )]))
}

/// Eigenvalues of a state matrix, or None when it has a non-finite entry or the QR
/// iteration does not converge: nalgebra's unbounded `complex_eigenvalues` never returns on
/// a NaN (found by the scene fuzz target once scenes reached the linearization).
pub(crate) fn state_eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if !a.iter().all(|x| x.is_finite()) {
        return None;
    }
    let n = a.nrows().max(1);
    let schur = nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, 1000 * n)?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// Relative size below which an eigenvalue λ of K φ = λ M φ counts as a rigid-body zero.
const ZERO_EIGENVALUE: f64 = 1e-10;

pub fn natural_frequencies(lin: &Linearization) -> Result<Frequencies, DriverError> {
    let k = &lin.stiffness;
    let ks = (k + k.transpose()) * 0.5;
    let asym = (k - k.transpose()).norm() / (2.0 * k.norm()).max(f64::MIN_POSITIVE);
    let chol = lin
        .mass
        .clone()
        .cholesky()
        .ok_or_else(|| DriverError::Setup {
            message: "natural frequencies: the mass matrix is not positive definite".into(),
        })?;
    let l_factor = chol.l();
    let linv = l_factor
        .clone()
        .try_inverse()
        .ok_or_else(|| DriverError::Setup {
            message: "natural frequencies: the mass matrix is singular".into(),
        })?;
    let cmat = &linv * ks * linv.transpose();
    let cmat = (&cmat + cmat.transpose()) * 0.5;
    let not_finite = || DriverError::Setup {
        message: "natural frequencies: the linearization is not finite (an overflowed parameter?)"
            .into(),
    };
    if !cmat.iter().all(|x| x.is_finite()) {
        return Err(not_finite());
    }
    let n = cmat.nrows().max(1);
    let eig = nalgebra::linalg::SymmetricEigen::try_new(cmat, f64::EPSILON, 1000 * n)
        .ok_or_else(not_finite)?;
    let lmax = eig.eigenvalues.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let mut modes: Vec<(f64, (usize, f64))> = eig
        .eigenvalues
        .iter()
        .enumerate()
        .map(|(k, &l)| {
            let w = if l.abs() <= ZERO_EIGENVALUE * lmax {
                0.0
            } else if l > 0.0 {
                l.sqrt()
            } else {
                -(-l).sqrt()
            };
            // y = Lᵀφ is the unit eigenvector: φ = L⁻ᵀy and Mφ = L y, so the shares
            // φᵢ(Mφ)ᵢ sum to yᵀy = 1.
            let y = eig.eigenvectors.column(k);
            let phi = linv.transpose() * y;
            let m_phi = &l_factor * y;
            let dominant = (0..phi.len())
                .map(|i| (i, phi[i] * m_phi[i]))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::NAN));
            (w, dominant)
        })
        .collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (omega, dominant): (Vec<f64>, Vec<(usize, f64)>) = modes.into_iter().unzip();
    let mut ev: Vec<Complex<f64>> = if lin.a.nrows() > 0 {
        state_eigenvalues(&lin.a).ok_or_else(not_finite)?
    } else {
        Vec::new()
    };
    ev.sort_by(|x, y| x.norm().total_cmp(&y.norm()).then(x.im.total_cmp(&y.im)));
    Ok(Frequencies {
        frequencies_rad_s: omega,
        stiffness_asymmetry: asym,
        state_space_eigenvalues: ev.iter().map(|z| (z.re, z.im)).collect(),
        dominant,
    })
}
