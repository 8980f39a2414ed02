//! From a resolved scene and a model to what the run needs: which coordinates are
//! unknowns and which are driven, initial state, input profiles, effect mask, damping
//! law, the energy channels, and the integrator settings.

use crate::fractional::FractionalMethod;
use crate::integrate::{Method, Options};
use crate::model::{Model, ModelDescription};
use crate::registry::CompiledModel;
use crate::scene::{Damping, Motion, Profile, Scene};

use super::DriverError;

/// A coordinate that is not an unknown: driven by a prescribed motion, or removed because
/// an effect that carries it is off (held at its initial value, 0).
#[derive(Debug, Clone)]
pub struct Held {
    /// Index in the model's coordinate vector.
    pub index: usize,
    pub motion: Motion,
    /// `true` for a scene's `[prescribed]` entry; `false` for a coordinate an effect removed.
    pub prescribed: bool,
}

/// How the internal damping's D^α q is obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DampingLaw {
    /// The internal-damping effect is off: `frac` is unused and passed as zeros.
    Off,
    /// α = 1: D¹q = q̇, viscous damping of the modal coordinates.
    KelvinVoigt,
    /// 0 < α < 1: a Caputo operator over the modal coordinates with memory.
    Fractional {
        alpha: f64,
        method: FractionalMethod,
    },
}

/// What one energy channel integrates: the power of one non-conservative agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChannelKind {
    /// Work done by input `k`: u · (f − f with input k zeroed).
    Input(usize),
    /// Work done by the drive of held coordinate `h` (index into `Plan::held`):
    /// (M q̈ − f)_i · q̇_i.
    Motion(usize),
    /// Energy removed by effect bit `b`: −u · (f − f with bit b off).
    Dissipation(u32),
}

#[derive(Debug, Clone)]
pub struct Channel {
    pub kind: ChannelKind,
    /// CSV column name, e.g. `work_T`, `work_theta`, `dissipated_base_damping`.
    pub column: String,
}

impl Channel {
    /// +1 for energy put in, −1 for energy taken out (dissipation).
    pub fn sign(&self) -> f64 {
        match self.kind {
            ChannelKind::Dissipation(_) => -1.0,
            _ => 1.0,
        }
    }
}

/// Everything the run of one scene on one model needs, independent of the integrator.
#[derive(Debug, Clone)]
pub struct Plan {
    pub duration: f64,
    /// Full coordinate names in state order: `theta`, `d`, `v1`, ..., `w1`, ...
    pub names: Vec<String>,
    /// Model indices of the unknowns.
    pub free: Vec<usize>,
    pub held: Vec<Held>,
    /// Model indices of every modal (field) coordinate.
    pub modal: Vec<usize>,
    /// Scalar (ODE) coordinates: name and index.
    pub odes: Vec<(String, usize)>,
    /// Fields: name, index among the fields (for `Model::tip_value`).
    pub fields: Vec<(String, usize)>,
    pub q0: Vec<f64>,
    pub u0: Vec<f64>,
    pub input_names: Vec<String>,
    pub inputs: Vec<Profile>,
    /// Bit k = effect k of the description.
    pub effects: u64,
    pub effect_names: Vec<String>,
    pub damping: DampingLaw,
    pub channels: Vec<Channel>,
    pub method: Method,
    pub options: Options,
}

impl Plan {
    /// Number of unknowns (the reduced system's physical coordinates).
    pub fn n_free(&self) -> usize {
        self.free.len()
    }

    pub fn effects_on(&self) -> Vec<String> {
        self.effect_names
            .iter()
            .enumerate()
            .filter(|(k, _)| self.effects & (1 << k) != 0)
            .map(|(_, n)| n.clone())
            .collect()
    }

    pub fn effects_off(&self) -> Vec<String> {
        self.effect_names
            .iter()
            .enumerate()
            .filter(|(k, _)| self.effects & (1 << k) == 0)
            .map(|(_, n)| n.clone())
            .collect()
    }
}

/// Build the plan. `compiled` says which effects dissipate and which carries D^α.
pub fn plan(
    scene: &Scene,
    model: &dyn Model,
    compiled: &CompiledModel,
) -> Result<Plan, DriverError> {
    let desc = model.description();
    let coords = Coordinates::of(desc);
    let effects = effect_mask(desc, scene);
    let (mut q0, mut u0) = initial_state(desc, scene)?;
    let held = held_coordinates(desc, scene, effects, &coords.names, &mut q0, &mut u0)?;
    let free: Vec<usize> = (0..desc.dim())
        .filter(|i| !held.iter().any(|h| h.index == *i))
        .collect();
    let (input_names, inputs) = input_profiles(desc, scene);
    static_start(
        model,
        scene,
        &held,
        &inputs,
        effects,
        &coords.names,
        &mut q0,
    )?;
    let damping = damping_law(model, scene, compiled, effects, &coords.modal);
    let channels = energy_channels(
        desc,
        compiled,
        effects,
        &inputs,
        &input_names,
        &held,
        &coords.names,
    );

    let (method, mut options) = integrator_settings(scene);
    // The energy channels ride along as extra coordinates [nf, nf + nc) of the reduced
    // system, so in its first-order state [q; q'] at those offsets in both halves. They are
    // quadratures nothing reads back: keeping them out of the error estimate means adding
    // or dropping one (an effect off against its parameters zeroed) cannot move a step.
    let (nf, nc) = (free.len(), channels.len());
    options.error_excluded = (nf..nf + nc).chain(2 * nf + nc..2 * (nf + nc)).collect();
    Ok(Plan {
        duration: scene.duration,
        names: coords.names,
        free,
        held,
        modal: coords.modal,
        odes: coords.odes,
        fields: coords.fields,
        q0,
        u0,
        input_names,
        inputs,
        effects,
        effect_names: desc.effects.iter().map(|e| e.name.to_string()).collect(),
        damping,
        channels,
        method,
        options,
    })
}

fn setup(message: String) -> DriverError {
    DriverError::Setup { message }
}

/// The state's coordinates by name: the scalar ones, the fields and their modal
/// coordinates (`v1`, `v2`, ...).
struct Coordinates {
    names: Vec<String>,
    modal: Vec<usize>,
    odes: Vec<(String, usize)>,
    fields: Vec<(String, usize)>,
}

impl Coordinates {
    fn of(desc: &ModelDescription) -> Self {
        let mut c = Coordinates {
            names: vec![String::new(); desc.dim()],
            modal: Vec::new(),
            odes: Vec::new(),
            fields: Vec::new(),
        };
        for d in &desc.coordinates {
            if d.is_field {
                c.fields.push((d.name.to_string(), c.fields.len()));
                for j in 0..d.count {
                    c.names[d.offset + j] = format!("{}{}", d.name, j + 1);
                    c.modal.push(d.offset + j);
                }
            } else {
                c.names[d.offset] = d.name.to_string();
                c.odes.push((d.name.to_string(), d.offset));
            }
        }
        c
    }
}

/// Bit k set for every effect k the scene leaves on.
fn effect_mask(desc: &ModelDescription, scene: &Scene) -> u64 {
    let mut effects = 0u64;
    for (k, e) in desc.effects.iter().enumerate() {
        if scene.effect_enabled(e.name) {
            effects |= 1 << k;
        }
    }
    effects
}

/// Initial positions and rates from the scene (already checked for lengths and
/// finiteness against the model it was parsed for).
fn initial_state(
    desc: &ModelDescription,
    scene: &Scene,
) -> Result<(Vec<f64>, Vec<f64>), DriverError> {
    let n = desc.dim();
    let mut q0 = vec![0.0; n];
    let mut u0 = vec![0.0; n];
    for c in &desc.coordinates {
        let Some(ic) = scene.initial_of(c.name) else {
            continue;
        };
        if ic.position.len() != c.count || ic.velocity.len() != c.count {
            return Err(setup(format!(
                "initial state of `{}` has {} values, the model has {}",
                c.name,
                ic.position.len(),
                c.count
            )));
        }
        q0[c.offset..c.offset + c.count].copy_from_slice(&ic.position);
        u0[c.offset..c.offset + c.count].copy_from_slice(&ic.velocity);
    }
    Ok((q0, u0))
}

/// The coordinates that are not unknowns: the prescribed ones, then those an effect that is
/// off removes (which must start at rest at 0), sorted by index; their initial state is set
/// from their motions.
fn held_coordinates(
    desc: &ModelDescription,
    scene: &Scene,
    effects: u64,
    names: &[String],
    q0: &mut [f64],
    u0: &mut [f64],
) -> Result<Vec<Held>, DriverError> {
    let mut held: Vec<Held> = Vec::new();
    for p in &scene.prescribed {
        let Some(c) = desc.coordinate(&p.name) else {
            return Err(setup(format!(
                "prescribed coordinate `{}` is not in the model",
                p.name
            )));
        };
        if c.is_field {
            return Err(setup(format!(
                "`{}` is a field; only scalar coordinates can be prescribed",
                p.name
            )));
        }
        held.push(Held {
            index: c.offset,
            motion: p.motion.clone(),
            prescribed: true,
        });
    }
    for (k, e) in desc.effects.iter().enumerate() {
        if effects & (1 << k) != 0 {
            continue;
        }
        for carried in &e.carries {
            let Some(c) = desc.coordinate(carried) else {
                continue;
            };
            if scene.prescribed_motion(carried).is_some() {
                return Err(setup(format!(
                    "`{carried}` is prescribed, but effect `{}` is off, which removes `{carried}` from the model; \
                     keep the effect on or drop the prescription",
                    e.name
                )));
            }
            for j in c.offset..c.offset + c.count {
                if q0[j] != 0.0 || u0[j] != 0.0 {
                    return Err(setup(format!(
                        "effect `{}` is off, which removes `{carried}`, so its initial value and rate must be 0 \
                         (`{}` has {} and {})",
                        e.name, names[j], q0[j], u0[j]
                    )));
                }
                if !held.iter().any(|h| h.index == j) {
                    held.push(Held {
                        index: j,
                        motion: Motion::Fixed { position: 0.0 },
                        prescribed: false,
                    });
                }
            }
        }
    }
    held.sort_by_key(|h| h.index);
    for h in &held {
        let s = h.motion.state(0.0);
        q0[h.index] = s.position;
        u0[h.index] = s.velocity;
    }
    Ok(held)
}

/// Every model input's profile by name (0 where the scene has none).
fn input_profiles(desc: &ModelDescription, scene: &Scene) -> (Vec<String>, Vec<Profile>) {
    let names = desc.inputs.iter().map(|s| s.to_string()).collect();
    let profiles = desc
        .inputs
        .iter()
        .map(|name| {
            scene
                .input(name)
                .cloned()
                .unwrap_or(Profile::Constant { value: 0.0 })
        })
        .collect();
    (names, profiles)
}

/// Static initial positions: what balances the loads at t = 0, everything at rest. A
/// coordinate an effect removes stays at 0; a prescribed one follows its motion.
fn static_start(
    model: &dyn Model,
    scene: &Scene,
    held: &[Held],
    inputs: &[Profile],
    effects: u64,
    names: &[String],
    q0: &mut [f64],
) -> Result<(), DriverError> {
    let mut statics: Vec<usize> = model
        .description()
        .coordinates
        .iter()
        .filter(|c| {
            scene
                .initial_of(c.name)
                .is_some_and(|ic| ic.position_static)
        })
        .flat_map(|c| c.offset..c.offset + c.count)
        .collect();
    if let Some(h) = held
        .iter()
        .find(|h| h.prescribed && statics.contains(&h.index))
    {
        return Err(setup(format!(
            "`{}` cannot start \"static\": it is prescribed, so its motion sets its position",
            names[h.index]
        )));
    }
    statics.retain(|j| !held.iter().any(|h| h.index == *j));
    if statics.is_empty() {
        return Ok(());
    }
    let at_t0: Vec<f64> = inputs.iter().map(|p| p.value(0.0)).collect();
    static_position(model, &statics, &at_t0, effects, q0).map_err(|e| {
        // The scene line that asked for it: the first coordinate given "static".
        let key = model
            .description()
            .coordinates
            .iter()
            .find(|c| {
                scene
                    .initial_of(c.name)
                    .is_some_and(|ic| ic.position_static)
            })
            .map_or("initial".to_string(), |c| format!("initial.{}", c.name));
        DriverError::Scene(crate::scene::SceneErrors(vec![scene.error_at(
            &key,
            format!(
                "the \"static\" initial position of {}: {e}",
                statics
                    .iter()
                    .map(|&j| names[j].as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            "give a number instead (a coordinate with no stiffness, such as a rigid-body \
             angle, has no rest position), or check the loads and parameters at t = 0"
                .into(),
        )]))
    })
}

/// How D^α q is obtained: off unless the effect that carries it is on and the model has
/// modal coordinates; α = 1 is Kelvin–Voigt, below it a fractional operator.
fn damping_law(
    model: &dyn Model,
    scene: &Scene,
    compiled: &CompiledModel,
    effects: u64,
    modal: &[usize],
) -> DampingLaw {
    let desc = model.description();
    let fractional_on = compiled
        .fractional_effect
        .and_then(|name| desc.effects.iter().position(|e| e.name == name))
        .is_some_and(|b| effects & (1 << b) != 0);
    if !fractional_on || modal.is_empty() {
        return DampingLaw::Off;
    }
    let alpha = desc
        .alpha_parameter
        .map(|k| model.parameters()[k])
        .unwrap_or(1.0);
    if alpha == 1.0 {
        return DampingLaw::KelvinVoigt;
    }
    let method = match scene.damping {
        Damping::FullMemory => FractionalMethod::FullMemory,
        Damping::Soe { tol } => FractionalMethod::SumOfExponentials {
            min_step: soe_min_step(scene),
            // Stage times never pass the end; the margin absorbs rounding.
            horizon: scene.duration * (1.0 + 1e-6) + 1e-9,
            tolerance: tol,
        },
    };
    DampingLaw::Fractional { alpha, method }
}

/// Energy channels: inputs that are not identically zero, drives that move, and the
/// dissipative effects that are on.
fn energy_channels(
    desc: &ModelDescription,
    compiled: &CompiledModel,
    effects: u64,
    inputs: &[Profile],
    input_names: &[String],
    held: &[Held],
    names: &[String],
) -> Vec<Channel> {
    let mut channels = Vec::new();
    for (k, p) in inputs.iter().enumerate() {
        if *p != (Profile::Constant { value: 0.0 }) {
            channels.push(Channel {
                kind: ChannelKind::Input(k),
                column: format!("work_{}", input_names[k]),
            });
        }
    }
    for (h, held_c) in held.iter().enumerate() {
        if held_c.prescribed && !matches!(held_c.motion, Motion::Fixed { .. }) {
            channels.push(Channel {
                kind: ChannelKind::Motion(h),
                column: format!("work_{}", names[held_c.index]),
            });
        }
    }
    for name in compiled.dissipative_effects {
        if let Some(b) = desc.effects.iter().position(|e| e.name == *name) {
            if effects & (1 << b) != 0 {
                channels.push(Channel {
                    kind: ChannelKind::Dissipation(b as u32),
                    column: format!("dissipated_{name}"),
                });
            }
        }
    }
    channels
}

/// Newton on the equations of the coordinates `unknown` for the positions where their
/// generalized forces vanish with every rate, D^α q and acceleration at 0 (the other
/// coordinates at their values in `q`): a deflection at rest under the loads at t = 0,
/// gravity's sag for instance. Uses the model's analytic ∂f/∂q, or central differences
/// if it has none.
fn static_position(
    model: &dyn Model,
    unknown: &[usize],
    inputs: &[f64],
    effects: u64,
    q: &mut [f64],
) -> Result<(), String> {
    const MAX_ITERATIONS: usize = 50;
    let n = q.len();
    let k = unknown.len();
    let zero = vec![0.0; n];
    let zero_frac = vec![0.0; crate::products::frac_len(model)];
    let residual = |q: &[f64]| -> Result<Vec<f64>, String> {
        let mut f = vec![0.0; n];
        model
            .forces(
                &crate::model::Point {
                    t: 0.0,
                    q,
                    u: &zero,
                    inputs,
                    frac: &zero_frac,
                    effects,
                },
                &mut f,
            )
            .map_err(|e| e.to_string())?;
        Ok(unknown.iter().map(|&j| f[j]).collect())
    };
    let jacobian = |q: &[f64]| -> Result<nalgebra::DMatrix<f64>, String> {
        let (mut dq, mut du, mut dfr) = (
            vec![0.0; n * n],
            vec![0.0; n * n],
            vec![0.0; n * zero_frac.len()],
        );
        match model.force_jacobians(
            &crate::model::Point {
                t: 0.0,
                q,
                u: &zero,
                inputs,
                frac: &zero_frac,
                effects,
            },
            crate::model::Jacobians {
                dfdq: &mut dq,
                dfdu: &mut du,
                dfdfrac: &mut dfr,
            },
        ) {
            Some(r) => r.map_err(|e| e.to_string())?,
            None => {
                for &c in unknown {
                    let h = 1e-7 * q[c].abs().max(1e-3);
                    let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
                    qp[c] += h;
                    qm[c] -= h;
                    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
                    model
                        .forces(
                            &crate::model::Point {
                                t: 0.0,
                                q: &qp,
                                u: &zero,
                                inputs,
                                frac: &zero_frac,
                                effects,
                            },
                            &mut fp,
                        )
                        .map_err(|e| e.to_string())?;
                    model
                        .forces(
                            &crate::model::Point {
                                t: 0.0,
                                q: &qm,
                                u: &zero,
                                inputs,
                                frac: &zero_frac,
                                effects,
                            },
                            &mut fm,
                        )
                        .map_err(|e| e.to_string())?;
                    for r in 0..n {
                        dq[r * n + c] = (fp[r] - fm[r]) / (2.0 * h);
                    }
                }
            }
        }
        Ok(nalgebra::DMatrix::from_fn(k, k, |r, c| {
            dq[unknown[r] * n + unknown[c]]
        }))
    };
    let mut last = f64::INFINITY;
    let mut r0 = None;
    for iteration in 0..MAX_ITERATIONS {
        let f = residual(q)?;
        if f.iter().any(|x| !x.is_finite()) {
            return Err("the forces are not finite at the Newton iterate".into());
        }
        let r = f.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let j = jacobian(q)?;
        // The rounding floor, as in linearize: the residual cannot drop below the rounding
        // of what the forces sum (the initial load and the elastic forces J q). An
        // ill-conditioned J (polynomials at 8 modes) turns that noise into steps that
        // never fall below the step tolerance, so this test comes first.
        let r0 = *r0.get_or_insert(r);
        let q_size = unknown.iter().fold(0.0_f64, |m, &c| m.max(q[c].abs()));
        if iteration > 0 && r <= 64.0 * f64::EPSILON * r0.max(j.amax() * q_size) {
            return Ok(());
        }
        let lu = j.lu();
        let step = lu
            .solve(&nalgebra::DVector::from_vec(f))
            .ok_or("the stiffness of these coordinates is singular (no unique rest position)")?;
        let mut size: f64 = 0.0;
        for (r, &j) in unknown.iter().enumerate() {
            q[j] -= step[r];
            size = size.max(step[r].abs());
        }
        let scale = unknown.iter().fold(1e-300_f64, |m, &j| m.max(q[j].abs()));
        // Converged, or at the round-off floor (the step stopped shrinking).
        if size <= 1e-13 * scale || (size >= last && size <= 1e-10 * scale) {
            return Ok(());
        }
        last = size;
    }
    Err(format!(
        "Newton did not converge in {MAX_ITERATIONS} iterations"
    ))
}

/// The sum-of-exponentials history must cover every step down to its `min_step`
/// (shorter steps are still exact, only slower): the fixed step, or for adaptive methods
/// a millionth of the run, below which steps are rare.
fn soe_min_step(scene: &Scene) -> f64 {
    scene
        .solver
        .fixed_step()
        .unwrap_or((scene.duration * 1e-6).max(1e-12))
}

fn integrator_settings(scene: &Scene) -> (Method, Options) {
    let mut o = Options {
        breakpoints: scene.breakpoints(),
        sample_interval: Some(scene.output.every),
        // A long run with small steps is not an error; the user can stop it.
        max_steps: u64::MAX,
        ..Options::default()
    };
    let solver = &scene.solver;
    o.step = solver.fixed_step();
    if let Some((rtol, atol, max_step)) = solver.tolerances() {
        o.rtol = rtol;
        o.atol = atol;
        o.max_step = max_step.unwrap_or(f64::INFINITY);
    }
    if let Some(rho_inf) = solver.rho_inf() {
        o.rho_inf = rho_inf;
    }
    let method = solver.method();
    (method, o)
}
