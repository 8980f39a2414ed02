//! The interface every generated model implements, and what it tells the runtime about
//! itself: coordinates, parameters, inputs and effects.

use crate::modes::{
    AdmissibleFunctions, CantileverModes, ModesError, Polynomials, RayleighModes, ShaftModes,
};
use thiserror::Error;

pub use crate::kinds::{Constraint, FieldKind};

/// A parameter of a generated model, as the model, the registry and the scene layer see it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterDesc {
    pub name: &'static str,
    pub default: f64,
    pub constraint: Constraint,
    pub doc: &'static str,
}

#[derive(Clone, Debug)]
pub struct CoordinateDesc {
    /// `theta`, or for a field its name (its modal coordinates are `v[0]`, `v[1]`, ...).
    pub name: &'static str,
    /// Number of state coordinates: 1 for an ODE coordinate, the mode count for a field.
    pub count: usize,
    /// Position of the first one in the state vector.
    pub offset: usize,
    pub is_field: bool,
}

#[derive(Clone, Debug)]
pub struct EffectDesc {
    pub name: &'static str,
    pub doc: &'static str,
    /// Coordinates that disappear when the effect is off.
    pub carries: Vec<&'static str>,
    /// Coordinates (other than its own) that every one of the effect's terms involves:
    /// removing one of them while the effect is on is a contradiction.
    pub needs: Vec<&'static str>,
}

#[derive(Clone, Debug)]
pub struct ModelDescription {
    pub name: &'static str,
    pub coordinates: Vec<CoordinateDesc>,
    pub parameters: Vec<ParameterDesc>,
    pub inputs: Vec<&'static str>,
    pub effects: Vec<EffectDesc>,
    /// The parameter that is the (first) continuum's length, if any.
    pub length_parameter: Option<usize>,
    /// Per field with modes (state order), the parameter that is the length of its domain:
    /// each link of a chain has its own. Empty: every field on `length_parameter`.
    pub field_lengths: Vec<Option<usize>>,
    /// The parameter that is the order of the fractional derivative, if any.
    pub alpha_parameter: Option<usize>,
    /// Per field, the ordering's bound on max |field| / length: epsilon^(order of the
    /// field − order of the domain variable). Outside it the pruned model is not the
    /// spec's model any more; the driver's validity monitor warns there.
    pub deflection_bounds: Vec<(&'static str, f64)>,
}

impl ModelDescription {
    pub fn dim(&self) -> usize {
        self.coordinates.iter().map(|c| c.count).sum()
    }

    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    pub fn defaults(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    /// The length of the domain of field `i` (in state order) at parameters `p`; 1 where
    /// the spec's domain ends at no parameter.
    pub fn field_length(&self, i: usize, p: &[f64]) -> f64 {
        let k = match self.field_lengths.get(i) {
            Some(k) => *k,
            None => self.length_parameter,
        };
        k.and_then(|k| p.get(k).copied()).unwrap_or(1.0)
    }

    /// [`Self::field_length`] of every field with modes.
    pub fn field_length_values(&self, p: &[f64]) -> Vec<f64> {
        let n = self.coordinates.iter().filter(|c| c.is_field).count();
        (0..n).map(|i| self.field_length(i, p)).collect()
    }

    pub fn coordinate(&self, name: &str) -> Option<&CoordinateDesc> {
        self.coordinates.iter().find(|c| c.name == name)
    }

    /// Bit mask with every effect on.
    pub fn all_effects(&self) -> u64 {
        if self.effects.len() >= 64 {
            u64::MAX
        } else {
            (1u64 << self.effects.len()) - 1
        }
    }

    /// Check values against the parameters' constraints.
    pub fn validate(&self, values: &[f64]) -> Result<(), ModelError> {
        if values.len() != self.parameters.len() {
            return Err(ModelError::Dimension {
                what: "parameters",
                expected: self.parameters.len(),
                got: values.len(),
            });
        }
        for (p, v) in self.parameters.iter().zip(values) {
            let ok = v.is_finite()
                && match p.constraint {
                    Constraint::Positive => *v > 0.0,
                    Constraint::NonNegative => *v >= 0.0,
                    Constraint::UnitInterval => *v > 0.0 && *v <= 1.0,
                    Constraint::Any => true,
                };
            if !ok {
                return Err(ModelError::Parameter {
                    name: p.name,
                    value: *v,
                    constraint: p.constraint,
                });
            }
        }
        Ok(())
    }
}

/// Floating-point operations of one evaluation of generated code, as model-gen counts
/// them in what it writes: every add or subtract, multiply and divide times the trip count
/// of the loops around it, and every `sin`/`cos` call. Loads, stores and index arithmetic
/// do not count; the compiler may fuse or vectorize, but does not skip any of this work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    pub adds: u64,
    pub muls: u64,
    pub divs: u64,
    pub calls: u64,
}

impl OpCount {
    /// All operations, a call counting as one (a sine costs some tens of multiplies: read
    /// `calls` on its own where it matters).
    pub fn total(&self) -> u64 {
        self.adds + self.muls + self.divs + self.calls
    }
}

impl std::ops::Add for OpCount {
    type Output = OpCount;
    fn add(self, o: OpCount) -> OpCount {
        OpCount {
            adds: self.adds + o.adds,
            muls: self.muls + o.muls,
            divs: self.divs + o.divs,
            calls: self.calls + o.calls,
        }
    }
}

impl std::iter::Sum for OpCount {
    fn sum<I: Iterator<Item = OpCount>>(iter: I) -> OpCount {
        iter.fold(OpCount::default(), |a, b| a + b)
    }
}

/// One group of force terms: the terms that carry exactly the effects of `mask`, evaluated
/// only when all of them are on (mask 0: the always-on terms).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GroupCost {
    pub mask: u64,
    pub ops: OpCount,
}

/// Which group of a generated model was entered, how often: the evidence that a group
/// whose effects are off is never evaluated. Generated code reports here only in
/// model-runtime's own unit-test build (it writes the call under `#[cfg(test)]`, which is
/// judged in `registry`, where the arm is compiled), so no other build pays for it. A
/// cargo feature could not do this: a feature a test enables through a dev-dependency is
/// also on in the same package's benches. Counts are per thread, so tests running in
/// parallel do not see each other's.
pub mod eval_counters {
    use std::cell::RefCell;
    use std::collections::BTreeMap;

    /// (model type, function, group mask).
    pub type Key = (&'static str, &'static str, u64);

    thread_local! {
        static COUNTS: RefCell<BTreeMap<Key, u64>> = const { RefCell::new(BTreeMap::new()) };
    }

    /// Called by generated code as it enters a group.
    pub fn enter(model: &'static str, function: &'static str, mask: u64) {
        COUNTS.with(|c| *c.borrow_mut().entry((model, function, mask)).or_default() += 1);
    }

    /// This thread's counts since the last `take`, cleared.
    pub fn take() -> BTreeMap<Key, u64> {
        COUNTS.with(|c| std::mem::take(&mut *c.borrow_mut()))
    }
}

/// Which admissible functions the modal coordinates use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Basis {
    /// Clamped-free beam eigenfunctions.
    #[default]
    Eigenfunctions,
    /// (x/L)^(k+1), k = 1..n.
    Polynomials,
}

impl Basis {
    /// The basis of a field with no tip body (the bare cantilever's eigenfunctions).
    pub fn build(
        self,
        count: usize,
        length: f64,
    ) -> Result<Box<dyn AdmissibleFunctions + Send + Sync>, ModesError> {
        self.build_for(count, length, TipPayload::NONE)
    }

    /// The basis of a field carrying `payload` at x = L: the eigenfunctions are those of
    /// the beam *with* its tip mass and rotary inertia, so Ritz is exact for the loaded
    /// beam's own modes at any payload (docs/admissible-functions.md); polynomials ignore it.
    pub fn build_for(
        self,
        count: usize,
        length: f64,
        payload: TipPayload,
    ) -> Result<Box<dyn AdmissibleFunctions + Send + Sync>, ModesError> {
        Ok(match self {
            Basis::Eigenfunctions if payload == TipPayload::NONE => {
                Box::new(CantileverModes::new(count, length)?)
            }
            Basis::Eigenfunctions => Box::new(CantileverModes::with_payload(
                count,
                length,
                payload.mass_ratio,
                payload.inertia_ratio,
            )?),
            Basis::Polynomials => Box::new(Polynomials::new(count, length)?),
        })
    }
}

impl Basis {
    /// The basis of a field of kind `kind` carrying `payload` at x = L. For a
    /// second-order field the payload's `mass_ratio` is the tip inertia of its own form
    /// (I/(ρI_p L) for a twist), and its `inertia_ratio` is unused.
    pub fn build_field(
        self,
        kind: FieldKind,
        count: usize,
        length: f64,
        payload: TipPayload,
    ) -> Result<Box<dyn AdmissibleFunctions + Send + Sync>, ModesError> {
        Ok(match (kind, self) {
            (FieldKind::ClampedBeam, _) => self.build_for(count, length, payload)?,
            (FieldKind::FixedShaft, Basis::Eigenfunctions) => {
                Box::new(ShaftModes::with_tip(count, length, payload.mass_ratio)?)
            }
            (FieldKind::FixedShaft | FieldKind::PinnedBeam, _) => {
                Box::new(Polynomials::starting_at(count, length, 1)?)
            }
        })
    }
}

impl Basis {
    /// [`Basis::build_field`] for a clamped beam that keeps its section's rotary inertia:
    /// with no tip body, the eigenfunctions are the Rayleigh beam's (radius of gyration
    /// `gyration` = r/L, see [`rotary_gyration`]), which carry its free-end shear condition
    /// EI w''' + ρr²ω² w' = 0 that no Euler–Bernoulli mode has. With a tip body the
    /// payload's modes are kept (no family has both); other kinds ignore `gyration`.
    pub fn build_field_rotary(
        self,
        kind: FieldKind,
        count: usize,
        length: f64,
        payload: TipPayload,
        gyration: f64,
    ) -> Result<Box<dyn AdmissibleFunctions + Send + Sync>, ModesError> {
        match (self, kind) {
            (Basis::Eigenfunctions, FieldKind::ClampedBeam)
                if payload == TipPayload::NONE && gyration > 0.0 =>
            {
                Ok(Box::new(RayleighModes::new(count, length, gyration)?))
            }
            _ => self.build_field(kind, count, length, payload),
        }
    }
}

/// r/L from the coefficients of a field's mass form ρ∫φᵢφⱼ + ρr²∫φᵢ'φⱼ': 0 (the
/// Euler–Bernoulli modes) when the ratio is not a finite positive number.
pub fn rotary_gyration(density: f64, rotary: f64, length: f64) -> f64 {
    let r2 = rotary / density;
    let s = r2.sqrt() / length;
    if r2 > 0.0 && s.is_finite() {
        s
    } else {
        0.0
    }
}

/// The tip body a field's basis is built for, as the ratios of the exact frequency
/// equation: μ = m/(ρL) and ι = J/(ρL³).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipPayload {
    pub mass_ratio: f64,
    pub inertia_ratio: f64,
}

impl TipPayload {
    pub const NONE: TipPayload = TipPayload {
        mass_ratio: 0.0,
        inertia_ratio: 0.0,
    };

    /// From the coefficients of the field's mass form ρ∫φᵢφⱼ + m φᵢ(L)φⱼ(L) +
    /// J φᵢ'(L)φⱼ'(L) as the generated code evaluates them. A ratio that is not a finite
    /// non-negative number (no inertia term, or a spec whose signs differ) contributes
    /// nothing: the basis is only a choice of admissible functions, and the bare
    /// cantilever's is always admissible.
    pub fn from_mass_form(density: f64, tip_mass: f64, tip_inertia: f64, length: f64) -> Self {
        let ratio = |x: f64| {
            let r = x / density;
            if r.is_finite() && r > 0.0 {
                r
            } else {
                0.0
            }
        };
        TipPayload {
            mass_ratio: ratio(tip_mass / length),
            inertia_ratio: ratio(tip_inertia / length.powi(3)),
        }
    }
}

#[derive(Debug, Error)]
pub enum ModelError {
    #[error("{what}: expected {expected} values, got {got}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("parameter `{name}` = {value} is not valid ({constraint:?} required)")]
    Parameter {
        name: &'static str,
        value: f64,
        constraint: Constraint,
    },
    #[error("modal tables: {0}")]
    Modes(#[from] ModesError),
    /// Generated data that does not parse: an emitter bug, not an input error.
    #[error("term table: malformed at word {0}")]
    TermTable(usize),
}

/// Where the forces are evaluated: time, coordinates q, rates u, the inputs, `frac` =
/// D^alpha q (the runtime's fractional operator; the velocities for Kelvin-Voigt
/// damping), and `effects`, the bit mask of the effects to evaluate (bit k = effect k of
/// the description). One struct, so that every caller names what it passes.
#[derive(Clone, Copy, Debug)]
pub struct Point<'a> {
    pub t: f64,
    pub q: &'a [f64],
    pub u: &'a [f64],
    pub inputs: &'a [f64],
    pub frac: &'a [f64],
    pub effects: u64,
}

/// Whose forces [`Model::agent_forces`] evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Agent {
    /// The terms of effect bit k: the groups whose mask contains it (those `effects`
    /// switches on); none when the bit is off.
    Effect(u32),
    /// The terms that read input k (they vanish with it).
    Input(usize),
}

/// [`Model::agent_forces`] as f(at) − f(at without the agent): `full` minus one more
/// `forces` call with the effect bit cleared, or the input set to 0.
pub fn agent_forces_by_difference<M: Model + ?Sized>(
    model: &M,
    at: &Point,
    agent: Agent,
    full: &[f64],
    f: &mut [f64],
) -> Result<(), ModelError> {
    check_len("full forces", full.len(), f.len())?;
    let mut inputs_without;
    let without = match agent {
        Agent::Effect(b) => Point {
            effects: at.effects & !1u64.checked_shl(b).unwrap_or(0),
            ..*at
        },
        Agent::Input(k) => {
            inputs_without = at.inputs.to_vec();
            if let Some(x) = inputs_without.get_mut(k) {
                *x = 0.0;
            }
            Point {
                inputs: &inputs_without,
                ..*at
            }
        }
    };
    model.forces(&without, f)?;
    for (x, a) in f.iter_mut().zip(full) {
        *x = a - *x;
    }
    Ok(())
}

/// A term the spec's pruning dropped, as the validity monitor names it.
#[derive(Clone, Debug, PartialEq)]
pub struct PrunedTerm {
    /// The equation it was dropped from: its virtual displacement in spec syntax.
    pub equation: String,
    /// The term in spec syntax.
    pub term: String,
    /// The rule that dropped it and where the rule is (`file:line:col`).
    pub rule: String,
    /// The spec's bound on its ratio to the kept terms (epsilon²: docs/hard-cases.md).
    pub bound: f64,
}

/// The outputs of [`Model::force_jacobians`], each row-major `dim x dim`.
#[derive(Debug)]
pub struct Jacobians<'a> {
    pub dfdq: &'a mut [f64],
    pub dfdu: &'a mut [f64],
    pub dfdfrac: &'a mut [f64],
}

/// A compiled model: M(q) u' = f(t, q, u, inputs, D^alpha q), with u = q'.
pub trait Model: Send + Sync {
    fn description(&self) -> &ModelDescription;

    fn dim(&self) -> usize {
        self.description().dim()
    }

    /// Whether M is independent of q (then it is factored once).
    fn mass_is_constant(&self) -> bool;

    /// The generalized mass matrix, row-major `dim x dim`, with the inertia of the effects
    /// in the `effects` mask (as for [`Model::forces`]): switching `payload_inertia` off
    /// must remove the payload's rotary inertia from M too, not only its forces.
    fn mass(&self, q: &[f64], effects: u64, m: &mut [f64]) -> Result<(), ModelError>;

    /// M's block structure: per coordinate a label, coordinates of different labels
    /// coupled by no entry of M at any state or effect mask (so each block factors on
    /// its own). Empty: not known, one block.
    fn mass_blocks(&self) -> &[usize] {
        &[]
    }

    /// The generalized forces at `at` (see [`Point`]), into `f`.
    fn forces(&self, at: &Point, f: &mut [f64]) -> Result<(), ModelError>;

    /// One agent's share of the forces at `at`, into `f`: f(at) − f(at without the
    /// agent), the agent's terms alone (an energy channel's power is u·f of it).
    /// `full` is `forces(at)`. The default takes that difference with one more `forces`
    /// call; generated models evaluate only the agent's terms, which is the same sum
    /// without the cancellation (equal to rounding).
    fn agent_forces(
        &self,
        at: &Point,
        agent: Agent,
        full: &[f64],
        f: &mut [f64],
    ) -> Result<(), ModelError> {
        agent_forces_by_difference(self, at, agent, full, f)
    }

    /// The parameter values the model was built with.
    fn parameters(&self) -> &[f64];

    /// Operation counts of the groups of force terms (empty if the model does not know).
    fn force_groups(&self) -> &'static [GroupCost] {
        &[]
    }

    /// Operations of one `forces` call with effect mask `effects`: the groups whose
    /// effects are all on.
    fn force_operations(&self, effects: u64) -> OpCount {
        self.force_groups()
            .iter()
            .filter(|g| g.mask & effects == g.mask)
            .map(|g| g.ops)
            .sum()
    }

    /// Operation counts of the groups of coordinate-dependent mass terms (empty if the
    /// model does not know).
    fn mass_groups(&self) -> &'static [GroupCost] {
        &[]
    }

    /// Operations of one `mass` call with effect mask `effects` (its coordinate-dependent
    /// part; the constant part is formed at construction, and re-summed, one add per
    /// entry and group, only when some of its groups are off).
    fn mass_operations(&self, effects: u64) -> OpCount {
        self.mass_groups()
            .iter()
            .filter(|g| g.mask & effects == g.mask)
            .map(|g| g.ops)
            .sum()
    }

    /// Analytic Jacobians of the forces, df/dq, df/du and df/d(frac) (row-major
    /// `dim x dim`), at the same point as [`Model::forces`]; `None` if the model has
    /// none. The forces are linear in `frac` (the internal damping's structured form), so
    /// the runtime composes df/d(frac) with its fractional operator's weights.
    fn force_jacobians(&self, _at: &Point, _jac: Jacobians) -> Option<Result<(), ModelError>> {
        None
    }

    /// Potential energy of the conservative position-only forces (elastic, gravity), with
    /// the same effect mask as the forces. Kinetic energy is u^T M u / 2.
    ///
    /// Generated models override this with the closed form when their static terms are
    /// polynomial in q. The default serves the others (trigonometric terms of finite
    /// rotations): V(q) = −∫₀¹ f_s(s q)·q ds along the straight path from q = 0, f_s the
    /// forces at rest with no inputs, by 24-point Gauss–Legendre (exact to round-off for
    /// the smooth forces of a few radians' rotation). Exact when f_s is a gradient, as
    /// gravity and elastic forces are; a non-conservative position force would show in
    /// the energy balance.
    fn potential_energy(&self, q: &[f64], effects: u64) -> Result<f64, ModelError> {
        line_integral_potential(self, q, effects)
    }

    /// The dropped terms [`Model::pruned_ratios`] evaluates; empty when the model cannot
    /// (generated models carry them as term tables, `crate::terms`: docs/hard-cases.md).
    fn pruned_terms(&self) -> &[PrunedTerm] {
        &[]
    }

    /// Per term of [`Model::pruned_terms`], into `ratios`: its generalized force over the
    /// sum of the kept terms' magnitudes in the same equation (for a field, the largest of
    /// its modal equations' values over the largest of their kept sums), at `at` with the
    /// accelerations `accel` (all coordinates).
    fn pruned_ratios(
        &self,
        _at: &Point,
        _accel: &[f64],
        _ratios: &mut [f64],
    ) -> Result<(), ModelError> {
        Ok(())
    }

    /// Value at the end of the domain (x = L) of field `field` (index among the fields, in
    /// state order) for coordinates q: Σ φ_j(L) q_j.
    fn tip_value(&self, _field: usize, _q: &[f64]) -> f64 {
        0.0
    }

    /// Per field (state order), the tip body its admissible functions were built for
    /// (`Basis::build_for`), so that code evaluating the fields' shapes (the validity
    /// monitor) rebuilds the model's own basis; empty: every field bare. From the
    /// parameters with every effect on: an effect switch changes the equations, never
    /// the basis.
    fn field_payloads(&self) -> Vec<TipPayload> {
        Vec::new()
    }

    /// Per field (state order), the family its admissible functions were chosen from
    /// (the spec's order and support, [`Basis::build_field`]); empty: every field a
    /// clamped beam. With [`Model::field_payloads`] it rebuilds the model's own basis.
    fn field_kinds(&self) -> Vec<FieldKind> {
        Vec::new()
    }

    /// Per field (state order), the section's radius of gyration over L its basis was
    /// built for ([`Basis::build_field_rotary`], from the mass form's ∫φᵢ'φⱼ' term); empty
    /// or 0: no rotary inertia (Euler–Bernoulli). With the payloads and kinds it rebuilds
    /// the model's own basis.
    fn field_gyrations(&self) -> Vec<f64> {
        Vec::new()
    }

    /// The products of coordinates (state indices, repeated for powers) whose D^alpha the
    /// forces read after the coordinates' own: `frac[dim + k]` is D^alpha of product k,
    /// and `frac` and the columns of df/dfrac are `dim + frac_products().len()` long.
    /// Empty (the default) when the damping is of single field derivatives.
    fn frac_products(&self) -> Vec<Vec<usize>> {
        Vec::new()
    }
}

/// Kinetic energy u^T M u / 2 (M from [`Model::mass`]); `m` is a `dim x dim` scratch.
pub fn kinetic_energy(
    model: &dyn Model,
    q: &[f64],
    u: &[f64],
    effects: u64,
    m: &mut [f64],
) -> Result<f64, ModelError> {
    model.mass(q, effects, m)?;
    let n = u.len();
    let mut t = 0.0;
    for i in 0..n {
        for j in 0..n {
            t += u[i] * m[i * n + j] * u[j];
        }
    }
    Ok(0.5 * t)
}

/// Shared length check for generated code.
pub fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), ModelError> {
    if got == expected {
        Ok(())
    } else {
        Err(ModelError::Dimension {
            what,
            expected,
            got,
        })
    }
}

/// A slice as a fixed-size array reference: generated code indexes it with constant
/// bounds, so the compiler can drop the bounds checks.
pub fn fixed<'a, const N: usize>(
    what: &'static str,
    s: &'a [f64],
) -> Result<&'a [f64; N], ModelError> {
    s.try_into().map_err(|_| ModelError::Dimension {
        what,
        expected: N,
        got: s.len(),
    })
}

pub fn fixed_mut<'a, const N: usize>(
    what: &'static str,
    s: &'a mut [f64],
) -> Result<&'a mut [f64; N], ModelError> {
    let got = s.len();
    s.try_into().map_err(|_| ModelError::Dimension {
        what,
        expected: N,
        got,
    })
}

/// The default [`Model::potential_energy`]: V(q) = −∫₀¹ f_s(s q)·q ds, f_s the forces at
/// rest with no inputs, by 24-point Gauss–Legendre on the straight path from q = 0.
pub fn line_integral_potential<M: Model + ?Sized>(
    model: &M,
    q: &[f64],
    effects: u64,
) -> Result<f64, ModelError> {
    let n = q.len();
    let ninputs = model.description().inputs.len();
    let (zero, inputs) = (vec![0.0; n], vec![0.0; ninputs]);
    let (mut qs, mut f) = (vec![0.0; n], vec![0.0; n]);
    let rule = crate::modes::gauss_legendre(24)?;
    let mut v = 0.0;
    for (s, w) in rule.nodes().iter().zip(rule.weights()) {
        let s = 0.5 * (s + 1.0);
        for (x, y) in qs.iter_mut().zip(q) {
            *x = s * y;
        }
        let at = Point {
            t: 0.0,
            q: &qs,
            u: &zero,
            inputs: &inputs,
            frac: &zero,
            effects,
        };
        model.forces(&at, &mut f)?;
        v -= 0.5 * w * f.iter().zip(q).map(|(a, b)| a * b).sum::<f64>();
    }
    Ok(v)
}

#[cfg(test)]
mod basis_tests {
    use super::*;

    #[test]
    fn tip_payload_ratios_and_fallbacks() {
        // ρ = 0.27, L = 1.3, m = 0.1, J = 2e-4 (the modal equation's signs are negative).
        let p = TipPayload::from_mass_form(-0.27, -0.1, -2e-4, 1.3);
        assert!((p.mass_ratio - 0.1 / (0.27 * 1.3)).abs() < 1e-15);
        assert!((p.inertia_ratio - 2e-4 / (0.27 * 1.3f64.powi(3))).abs() < 1e-15);
        // No inertia term, opposite signs, NaN: nothing is added to the bare cantilever.
        assert_eq!(
            TipPayload::from_mass_form(0.0, 1.0, 1.0, 1.0),
            TipPayload::NONE
        );
        assert_eq!(
            TipPayload::from_mass_form(1.0, -1.0, 0.0, 1.0),
            TipPayload::NONE
        );
        assert_eq!(
            TipPayload::from_mass_form(f64::NAN, 1.0, 1.0, 1.0),
            TipPayload::NONE
        );
    }

    /// The loaded basis has the tip conditions of the loaded beam, the bare one zero tip
    /// shear: EI φ'''(L) = −ω² m φ(L), ω² = (β/L)⁴ EI/ρ (ρ = EI = 1 here).
    #[test]
    fn build_for_carries_the_payload_into_the_eigenfunctions() {
        let (l, mu) = (1.0, 2.0);
        let payload = TipPayload {
            mass_ratio: mu,
            inertia_ratio: 0.0,
        };
        let loaded = Basis::Eigenfunctions.build_for(6, l, payload).unwrap();
        let roots = crate::modes::tip_mass_roots(mu, 6).unwrap();
        for (i, b) in roots.iter().enumerate() {
            let (w, w3) = (loaded.eval(i, 0, l).unwrap(), loaded.eval(i, 3, l).unwrap());
            assert!((w3 + b.powi(4) * mu * w).abs() < 1e-9 * b.powi(4) * w.abs().max(1.0));
        }
        let bare = Basis::Eigenfunctions.build(6, l).unwrap();
        assert!(bare.eval(0, 3, l).unwrap().abs() < 1e-12);
        // Polynomials ignore the payload.
        let poly = Basis::Polynomials.build_for(3, l, payload).unwrap();
        assert_eq!(poly.eval(2, 0, 0.5).unwrap(), 0.5f64.powi(4));
    }

    /// The family follows the field's kind: shaft modes (with the tip inertia) for a fixed
    /// second-order field, the payload's eigenfunctions for a clamped beam, polynomials from x for
    /// it and for a pinned beam, the Rayleigh beam's modes when a clamped beam has rotary
    /// inertia and no tip body.
    #[test]
    fn the_basis_follows_the_field_kind() {
        let l = 1.5;
        let tip = TipPayload {
            mass_ratio: 0.5,
            inertia_ratio: 0.01,
        };
        let shaft = Basis::Eigenfunctions
            .build_field(FieldKind::FixedShaft, 3, l, tip)
            .unwrap();
        assert_eq!(shaft.name(), "fixed shaft modes with a tip inertia");
        // sin(bx/L) with cos b = μ b sin b: φ'(L) = μ L β² φ(L).
        let b = crate::modes::shaft_tip_roots(0.5, 1).unwrap()[0];
        let (t, dt) = (shaft.eval(0, 0, l).unwrap(), shaft.eval(0, 1, l).unwrap());
        assert!((dt - 0.5 * l * (b / l).powi(2) * t).abs() < 1e-12);
        let beam = Basis::Eigenfunctions
            .build_field(FieldKind::ClampedBeam, 3, l, tip)
            .unwrap();
        let loaded = CantileverModes::with_payload(3, l, 0.5, 0.01).unwrap();
        for x in [0.3, 1.0, l] {
            assert_eq!(beam.eval(2, 3, x).unwrap(), loaded.eval(2, 3, x).unwrap());
        }
        for kind in [FieldKind::FixedShaft, FieldKind::PinnedBeam] {
            let p = Basis::Polynomials.build_field(kind, 2, l, tip).unwrap();
            assert!(
                (p.eval(0, 1, 0.0).unwrap() - 1.0 / l).abs() < 1e-15,
                "x/L first"
            );
        }
        let r = Basis::Eigenfunctions
            .build_field_rotary(FieldKind::ClampedBeam, 3, l, TipPayload::NONE, 0.1)
            .unwrap();
        assert_eq!(r.name(), "clamped-free Rayleigh beam modes");
        let loaded = Basis::Eigenfunctions
            .build_field_rotary(FieldKind::ClampedBeam, 3, l, tip, 0.1)
            .unwrap();
        assert_ne!(loaded.name(), r.name());
        assert!((rotary_gyration(-2.0, -2.0 * 0.09 * l * l, l) - 0.3).abs() < 1e-15);
        assert_eq!(rotary_gyration(2.0, 0.0, l), 0.0);
        assert_eq!(rotary_gyration(0.0, 1.0, l), 0.0);
    }
}
