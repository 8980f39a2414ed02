//! `flexarm run SCENE --spec FILE`: an edited spec run through the interpreter, with its
//! description, variants and energy bookkeeping taken from the spec itself, so a spec the
//! build has never seen (new parameters, effects, fields) runs as the compiled one would.

use std::path::Path;
use std::time::Instant;

use model_gen::codegen::layout::{layout, layout_part, Layout, Variant as GenVariant};
use model_gen::codegen::registry::RuntimeDecl;
use model_gen::pipeline::declare;
use model_gen::syntax::diagnostic::render_all;
use model_gen::Derivation;
use model_gen::ModalModel;
use model_runtime::driver::{self, DriverError, RunOptions, RunReport};
use model_runtime::model::{
    Basis, CoordinateDesc, EffectDesc, Model, ModelDescription, ParameterDesc, PrunedTerm,
};
use model_runtime::registry::{self, CompiledModel};
use model_runtime::scene::{self, Scene, SceneErrors, Variant};

use crate::interpreted::InterpretedModel;

#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Rendered diagnostics with the spec's `file:line:col`.
    #[error("{0}")]
    Spec(String),
    #[error("{}", .0.render())]
    Scene(SceneErrors),
    #[error("{0}")]
    Model(String),
    #[error(transparent)]
    Driver(#[from] DriverError),
}

/// A spec ready to run: derived and discretized once, a model built per scene.
pub struct PreviewSpec {
    dv: Derivation,
    mm: ModalModel,
    decl: RuntimeDecl,
    /// The dropped terms, each named with its rule's location, for the validity monitor.
    pruned: Vec<(PrunedTerm, ModalModel)>,
    /// Dropped terms the monitor cannot evaluate: not projected on the modes (more modal
    /// amplitudes than a term may have) or not laid out.
    pub pruned_unevaluated: usize,
    /// The spec's file name, for messages.
    shown: String,
    /// Seconds from reading the spec to its discretization.
    pub prepare_s: f64,
}

fn leak(s: &str) -> &'static str {
    // The preview is one run per process: its names live as long as the process.
    Box::leak(s.to_string().into_boxed_str())
}

impl PreviewSpec {
    pub fn load(path: &Path) -> Result<Self, PreviewError> {
        Self::from_source(&read_spec(path)?, &path.display().to_string())
    }

    pub fn from_source(source: &str, shown: &str) -> Result<Self, PreviewError> {
        let t0 = Instant::now();
        let render = |d: &[model_gen::syntax::diagnostic::Diagnostic]| {
            PreviewError::Spec(render_all(d, shown, source))
        };
        let spec = model_gen::syntax::parser::parse(source).map_err(|d| render(&d))?;
        let (dv, mm, decl) = declare(&spec, source).map_err(|d| render(&d))?;
        let (parts, unprojected) = model_gen::codegen::pruned::pruned_parts(&dv);
        // Not laid out, or laid out with D^alpha of a product, of which the monitor keeps
        // no history (the compiled model leaves those out too).
        let unlaid = parts
            .iter()
            .filter(|p| {
                layout_part(&dv.model, &p.modal, &any_variant(&p.modal, &dv))
                    .map_or(true, |l| !l.products.is_empty())
            })
            .count();
        let pruned = parts
            .into_iter()
            .map(|p| {
                let at = p
                    .span
                    .map(|s| {
                        let (line, col) = source_diagnostics::line_col(source, s.start);
                        format!(" ({shown}:{line}:{col})")
                    })
                    .unwrap_or_default();
                let term = PrunedTerm {
                    equation: p.equation,
                    term: p.term,
                    rule: format!("{}{at}", p.rule),
                    bound: p.bound,
                };
                (term, p.modal)
            })
            .collect();
        Ok(Self {
            dv,
            mm,
            decl,
            pruned,
            pruned_unevaluated: unprojected + unlaid,
            shown: shown.to_string(),
            prepare_s: t0.elapsed().as_secs_f64(),
        })
    }

    pub fn name(&self) -> &str {
        &self.decl.model
    }

    fn layout(&self, modes: &[(String, usize)]) -> Result<Layout, PreviewError> {
        let mut variant = GenVariant::default();
        for (f, n) in modes {
            variant.modes.insert(f.clone(), *n);
        }
        layout(&self.dv.model, &self.mm, &variant)
            .map_err(|d| PreviewError::Spec(format!("{}: {}", self.shown, d.message)))
    }

    /// The derivation the spec gave.
    pub fn derivation(&self) -> &Derivation {
        &self.dv
    }

    /// The layout at the scene's mode counts (a field the scene gives none has none).
    pub fn layout_for(&self, scene: &Scene) -> Result<Layout, PreviewError> {
        self.layout(&self.scene_modes(scene))
    }

    fn scene_modes(&self, scene: &Scene) -> Vec<(String, usize)> {
        self.mm
            .fields
            .iter()
            .map(|f| {
                let n = self.dv.model.name(*f);
                (n.to_string(), scene.modes.get(n).copied().unwrap_or(0))
            })
            .collect()
    }

    /// What a generated model's `description()` would return at these mode counts.
    pub fn description(&self, modes: &[(String, usize)]) -> Result<ModelDescription, PreviewError> {
        let lay = self.layout(modes)?;
        Ok(self.describe(&lay))
    }

    /// The runtime's description of the model in `lay`: the engine's one description
    /// builder (`codegen::description`, which also writes the compiled model's
    /// `description()`), its strings leaked to the `'static` the runtime's type holds.
    fn describe(&self, lay: &Layout) -> ModelDescription {
        use model_gen::codegen::description;
        let d = description::describe(&self.dv.model, lay);
        let names = |v: &[String]| v.iter().map(|s| leak(s)).collect();
        ModelDescription {
            name: leak(&d.name),
            coordinates: d
                .coordinates
                .iter()
                .map(|c| CoordinateDesc {
                    name: leak(&c.name),
                    count: c.count,
                    offset: c.offset,
                    is_field: c.is_field,
                })
                .collect(),
            parameters: d
                .parameters
                .iter()
                .map(|p| ParameterDesc {
                    name: leak(&p.name),
                    default: p.default,
                    constraint: p.constraint,
                    doc: leak(&p.doc),
                })
                .collect(),
            inputs: names(&d.inputs),
            effects: d
                .effects
                .iter()
                .map(|e| EffectDesc {
                    name: leak(&e.name),
                    doc: leak(&e.doc),
                    carries: names(&e.carries),
                    needs: names(&e.needs),
                })
                .collect(),
            length_parameter: d.length_parameter,
            field_lengths: d.field_lengths,
            alpha_parameter: d.alpha_parameter,
            deflection_bounds: d
                .deflection_bounds
                .iter()
                .map(|(f, b)| (leak(f), *b))
                .collect(),
        }
    }

    /// The scene layer's view, with the variants the spec declares.
    pub fn info(&self) -> Result<scene::ModelInfo, PreviewError> {
        let first = self.decl.variants.first().cloned().unwrap_or_default();
        let desc = self.description(&first)?;
        let variants = self
            .decl
            .variants
            .iter()
            .map(|v| Variant {
                modes: v.iter().cloned().collect(),
            })
            .collect();
        Ok(registry::describe(&self.decl.model, &desc, variants))
    }

    /// Parse scene text against this spec (its model, parameters, effects and variants).
    pub fn parse_scene(&self, text: &str, file: &str) -> Result<Scene, PreviewError> {
        scene::parse_scene(text, file, &[self.info()?]).map_err(PreviewError::Scene)
    }

    /// The interpreted model at the scene's mode counts and parameter values.
    pub fn model(&self, scene: &Scene, basis: Basis) -> Result<InterpretedModel, PreviewError> {
        let modes = self.scene_modes(scene);
        let lay = self.layout(&modes)?;
        let desc = self.describe(&lay);
        let mut values = desc.defaults();
        for p in &scene.parameters {
            if let Some(k) = desc.parameter_index(&p.name) {
                values[k] = p.value;
            }
        }
        let mut variant = GenVariant::default();
        for (f, n) in &modes {
            variant.modes.insert(f.clone(), *n);
        }
        // A dropped term the layout cannot take is left out, counted in
        // `pruned_unevaluated`.
        let parts = self
            .pruned
            .iter()
            .filter_map(|(term, mm)| {
                layout_part(&self.dv.model, mm, &variant)
                    .ok()
                    .map(|l| (term.clone(), l))
            })
            .collect::<Vec<_>>();
        InterpretedModel::from_layout(self.dv.model.clone(), lay, desc, &values, basis)
            .and_then(|m| m.with_pruned(parts))
            .map_err(PreviewError::Model)
    }

    /// What the driver needs beyond the model: the spec's dissipative and fractional
    /// effects (no compiled variants).
    pub fn catalog_entry(&self) -> &'static CompiledModel {
        Box::leak(Box::new(CompiledModel {
            name: leak(&self.decl.model),
            spec: leak(&self.shown),
            variants: &[],
            dissipative_effects: Box::leak(
                self.decl
                    .dissipative
                    .iter()
                    .map(|e| leak(e))
                    .collect::<Vec<_>>()
                    .into_boxed_slice(),
            ),
            fractional_effect: self.decl.fractional.as_deref().map(leak),
            not_compiled: None,
        }))
    }

    /// Run `scene` on the interpreted model through the ordinary driver.
    pub fn run(&self, scene: &Scene, options: &RunOptions) -> Result<RunReport, PreviewError> {
        let start = Instant::now();
        let model = self.model(scene, options.basis)?;
        Ok(driver::run_model(
            scene,
            &model,
            self.catalog_entry(),
            options,
            start,
        )?)
    }
}

/// A spec file, read by the binaries' reader: a regular file under the input cap (a FIFO
/// or /dev/zero as `--spec` is refused, not read for ever).
pub fn read_spec(path: &Path) -> Result<String, PreviewError> {
    source_diagnostics::read_source(path).map_err(|m| PreviewError::Read {
        path: path.display().to_string(),
        source: std::io::Error::other(m),
    })
}

/// One mode per field: whether a part lays out does not depend on the counts.
fn any_variant(mm: &ModalModel, dv: &Derivation) -> GenVariant {
    let mut v = GenVariant::default();
    for f in &mm.fields {
        v.modes.insert(dv.model.name(*f).to_string(), 1);
    }
    v
}

/// Mean seconds per right-hand side (mass matrix and forces) of `model` at the scene's
/// initial state, over at least `min_s` seconds: for the preview's cost ratio to the
/// compiled model.
pub fn rhs_cost(model: &dyn Model, q: &[f64], u: &[f64], min_s: f64) -> Result<f64, PreviewError> {
    let desc = model.description();
    let n = desc.dim();
    let all = desc.all_effects();
    let inputs = vec![0.0; desc.inputs.len()];
    let (mut m, mut f) = (vec![0.0; n * n], vec![0.0; n]);
    let frac = model_runtime::products::FracProducts::of(model).kelvin_voigt(q, u);
    let start = Instant::now();
    let mut calls = 0u64;
    while calls < 3 || start.elapsed().as_secs_f64() < min_s {
        model
            .mass(q, all, &mut m)
            .and_then(|()| {
                model.forces(
                    &model_runtime::model::Point {
                        t: 0.0,
                        q,
                        u,
                        inputs: &inputs,
                        frac: &frac,
                        effects: all,
                    },
                    &mut f,
                )
            })
            .map_err(|e| PreviewError::Model(e.to_string()))?;
        calls += 1;
    }
    Ok(start.elapsed().as_secs_f64() / calls as f64)
}
