//! A spec run without compiling it: the engine's interpreted evaluation of the reduced
//! model (`model_gen::codegen::interpret`) behind the runtime's `Model` trait, so a test can
//! put an edited spec through the driver (scenes, integrators, energy bookkeeping) without
//! a `#[model]` type of its own. Slow (every call walks the term list and evaluates the
//! coefficients), but a second method: on the paper's spec it must reproduce the compiled
//! model's runs.

use model_gen::codegen::discretize::{Shape as GenShape, TableFactor, TimeFactor};
use model_gen::codegen::interpret::{interpret_forces, interpret_mass, interpret_terms, State};
use model_gen::codegen::layout::{layout, Layout, Variant};
use model_runtime::modal::{compute_tables, Factor, Shape, TableSpec};
use model_runtime::model::{
    Basis, FieldKind, Model, ModelDescription, ModelError, PrunedTerm, TipPayload,
};
use model_runtime::modes::AdmissibleFunctions;

pub struct InterpretedModel {
    model: model_gen::mechanics::model::Model,
    lay: Layout,
    /// The static (position-only) terms split by polynomial degree, for the potential.
    static_by_degree: Vec<(usize, Layout)>,
    /// Some static term has a sine or cosine of a coordinate: Euler's theorem does not
    /// apply, the potential is the line integral of the static forces.
    trigonometric_statics: bool,
    tables: Vec<Vec<f64>>,
    params: Vec<f64>,
    payloads: Vec<TipPayload>,
    desc: ModelDescription,
    basis: Basis,
    pruned_terms: Vec<PrunedTerm>,
    pruned: Vec<PrunedEval>,
}

/// A dropped term laid out alone, with its tables and the state rows of its equation.
struct PrunedEval {
    lay: Layout,
    tables: Vec<Vec<f64>>,
    rows: std::ops::Range<usize>,
}

fn shape(s: &GenShape) -> Shape {
    match s {
        GenShape::Mode { slot, dx, .. } => Shape::Mode {
            slot: *slot as usize,
            dx: *dx as usize,
        },
        GenShape::Power(p) => Shape::Power(*p),
        GenShape::Outboard(v) => Shape::Outboard(v.iter().map(shape).collect()),
    }
}

/// The runtime's form of a table the engine laid out (what the emitted `table_specs()`
/// spells as code).
pub fn table_spec(t: &model_gen::codegen::layout::TableSpec) -> TableSpec {
    TableSpec {
        slot_fields: t.slot_fields.clone(),
        factors: t
            .factors
            .iter()
            .map(|f| match f {
                TableFactor::Integral(v) => Factor::Integral(v.iter().map(shape).collect()),
                TableFactor::Tip { slot, dx, .. } => Factor::Tip {
                    slot: *slot as usize,
                    dx: *dx as usize,
                },
            })
            .collect(),
    }
}

/// Every modal table of a layout at parameters `p`, on `basis` with each field's domain
/// length in `lengths`: what a generated model computes in its constructor.
pub fn modal_tables(lay: &Layout, p: &[f64], lengths: &[f64], basis: Basis) -> Vec<Vec<f64>> {
    try_modal_tables(lay, p, lengths, basis).unwrap_or_else(|e| panic!("modal tables: {e}"))
}

/// Per field, the tip body its basis carries, as the generated `tip_payloads` reads it.
pub fn field_payloads(lay: &Layout, p: &[f64], lengths: &[f64]) -> Vec<TipPayload> {
    model_gen::codegen::interpret::mass_form_values(lay, p)
        .into_iter()
        .zip(lengths)
        .map(|([rho, m, j], l)| TipPayload::from_mass_form(rho, m, j, *l))
        .collect()
}

/// Per field, the section's r/L its basis carries, as the generated `rotary_gyrations`
/// reads it.
pub fn field_gyrations(lay: &Layout, p: &[f64], lengths: &[f64]) -> Vec<f64> {
    model_gen::codegen::interpret::rotary_values(lay, p)
        .into_iter()
        .zip(lengths)
        .map(|([rho, rotary], l)| model_runtime::model::rotary_gyration(rho, rotary, *l))
        .collect()
}

/// [`modal_tables`], with the basis or quadrature failure as an error: each field's
/// family from its kind, built for its tip body and its section's rotary inertia, as the
/// generated `new` does.
pub fn try_modal_tables(
    lay: &Layout,
    p: &[f64],
    lengths: &[f64],
    basis: Basis,
) -> Result<Vec<Vec<f64>>, ModelError> {
    let bases: Vec<Box<dyn AdmissibleFunctions + Send + Sync>> = lay
        .fields
        .iter()
        .zip(&lay.kinds)
        .zip(field_payloads(lay, p, lengths))
        .zip(field_gyrations(lay, p, lengths))
        .zip(lengths)
        .map(|(((((_, _, n), k), t), s), l)| basis.build_field_rotary(*k, *n, *l, t, s))
        .collect::<Result<_, _>>()?;
    let refs: Vec<&dyn AdmissibleFunctions> = bases
        .iter()
        .map(|b| b.as_ref() as &dyn AdmissibleFunctions)
        .collect();
    let specs: Vec<TableSpec> = lay.tables.iter().map(table_spec).collect();
    Ok(compute_tables(&specs, &refs)?)
}

impl InterpretedModel {
    /// Derive and discretize `src` with `modes` per field; `desc` is the description of
    /// a compiled model with the same symbols (its parameter, coordinate and effect order
    /// must match the spec's: checked). Panics with the reason: for tests.
    pub fn new(
        src: &str,
        modes: &[(&str, usize)],
        desc: ModelDescription,
        params: &[f64],
        basis: Basis,
    ) -> Self {
        let dv = model_gen::derive(src).unwrap_or_else(|d| {
            panic!(
                "{}",
                model_gen::syntax::diagnostic::render_all(&d, "<spec>", src)
            )
        });
        let mm = model_gen::codegen::discretize::discretize(&dv).expect("discretizes");
        let mut variant = Variant::default();
        for (f, n) in modes {
            variant.modes.insert(f.to_string(), *n);
        }
        let lay = layout(&dv.model, &mm, &variant).expect("lays out");
        Self::from_layout(dv.model, lay, desc, params, basis).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The model of a laid-out derivation; `desc` must name its coordinates, parameters
    /// and effects in layout order (checked).
    pub fn from_layout(
        model: model_gen::mechanics::model::Model,
        lay: Layout,
        desc: ModelDescription,
        params: &[f64],
        basis: Basis,
    ) -> Result<Self, String> {
        if lay.dim != desc.dim() {
            return Err(format!(
                "state size {} differs from the description's {}",
                lay.dim,
                desc.dim()
            ));
        }
        let names = |syms: &[model_gen::algebra::expr::Sym]| -> Vec<String> {
            syms.iter().map(|s| model.name(*s).to_string()).collect()
        };
        let want: Vec<String> = desc.parameters.iter().map(|p| p.name.to_string()).collect();
        if names(&lay.params) != want {
            return Err(format!(
                "parameter order {:?} differs from {want:?}",
                names(&lay.params)
            ));
        }
        let want: Vec<String> = desc.effects.iter().map(|e| e.name.to_string()).collect();
        if names(&lay.effects) != want {
            return Err(format!(
                "effect order {:?} differs from {want:?}",
                names(&lay.effects)
            ));
        }
        if params.len() != lay.params.len() {
            return Err(format!(
                "{} parameter values for {} parameters",
                params.len(),
                lay.params.len()
            ));
        }
        // A model without a domain has no modal tables; the length only scales the bases.
        let lengths = desc.field_length_values(params);
        let tables = try_modal_tables(&lay, params, &lengths, basis).map_err(|e| e.to_string())?;
        let payloads = field_payloads(&lay, params, &lengths);
        let is_static = |t: &model_gen::codegen::layout::LaidTerm| {
            t.accel.is_none()
                && t.time.iter().all(|f| {
                    matches!(
                        f,
                        TimeFactor::Mode { dt: 0, .. } | TimeFactor::Coord { dt: 0, .. }
                    )
                })
        };
        let trigonometric_statics = lay.terms.iter().any(|t| {
            t.accel.is_none()
                && t.time
                    .iter()
                    .any(|f| matches!(f, TimeFactor::Sin(_) | TimeFactor::Cos(_)))
                && t.time.iter().all(|f| {
                    matches!(
                        f,
                        TimeFactor::Mode { dt: 0, .. }
                            | TimeFactor::Coord { dt: 0, .. }
                            | TimeFactor::Sin(_)
                            | TimeFactor::Cos(_)
                    )
                })
        });
        let mut degrees: Vec<usize> = lay
            .terms
            .iter()
            .filter(|t| is_static(t))
            .map(|t| t.time.len())
            .collect();
        degrees.sort_unstable();
        degrees.dedup();
        let static_by_degree = degrees
            .into_iter()
            .map(|k| {
                let mut l = lay.clone();
                l.terms.retain(|t| is_static(t) && t.time.len() == k);
                (k, l)
            })
            .collect();
        Ok(Self {
            model,
            lay,
            static_by_degree,
            trigonometric_statics,
            tables,
            params: params.to_vec(),
            payloads,
            desc,
            basis,
            pruned_terms: Vec::new(),
            pruned: Vec::new(),
        })
    }

    /// The dropped terms the validity monitor evaluates, each laid out alone at this
    /// model's mode counts (`model_gen::codegen::pruned`), on this model's modes.
    pub fn with_pruned(mut self, parts: Vec<(PrunedTerm, Layout)>) -> Result<Self, String> {
        let lengths = self.desc.field_length_values(&self.params);
        for (term, mut lay) in parts {
            // The same admissible functions as the kept terms, whatever the part's own
            // mass form would choose.
            lay.mass_forms = self.lay.mass_forms.clone();
            lay.kinds = self.lay.kinds.clone();
            let tables = try_modal_tables(&lay, &self.params, &lengths, self.basis)
                .map_err(|e| e.to_string())?;
            // As the compiled model: a dropped product's D^alpha is not monitored.
            let Some(row) = lay.terms.first().map(|t| t.row) else {
                continue;
            };
            if !lay.products.is_empty() {
                continue;
            }
            let start = lay.row_offset(row);
            let count = match row {
                model_gen::codegen::discretize::Row::Field(f) => {
                    lay.field_index(f).map_or(1, |i| lay.fields[i].2)
                }
                model_gen::codegen::discretize::Row::Coord(_) => 1,
            };
            self.pruned_terms.push(term);
            self.pruned.push(PrunedEval {
                lay,
                tables,
                rows: start..start + count,
            });
        }
        Ok(self)
    }

    /// The mass matrix, row-major, effects in `on`.
    pub fn mass_matrix(&self, q: &[f64], on: u64) -> Vec<f64> {
        interpret_mass(&self.lay, &self.params, &self.tables, &self.model, q, on)
    }
}

impl Model for InterpretedModel {
    fn description(&self) -> &ModelDescription {
        &self.desc
    }

    fn mass_is_constant(&self) -> bool {
        self.lay.mass_is_constant()
    }

    fn mass(&self, q: &[f64], effects: u64, m: &mut [f64]) -> Result<(), ModelError> {
        m.copy_from_slice(&self.mass_matrix(q, effects));
        Ok(())
    }

    fn forces(&self, at: &model_runtime::model::Point, f: &mut [f64]) -> Result<(), ModelError> {
        let model_runtime::model::Point {
            t: _t,
            q,
            u,
            inputs,
            frac,
            effects,
        } = *at;
        // The interpreter indexes frac's product entries directly: refuse a short one.
        model_runtime::model::check_len("frac", frac.len(), self.lay.frac_len())?;
        let r = interpret_forces(
            &self.lay,
            &self.params,
            &self.tables,
            &self.model,
            &model_gen::codegen::interpret::State {
                q,
                u,
                inputs,
                frac,
                on: effects,
            },
        );
        f.copy_from_slice(&r);
        Ok(())
    }

    fn parameters(&self) -> &[f64] {
        &self.params
    }

    /// Euler's theorem, as the emitter uses it: a gradient field homogeneous of degree k
    /// is −∇V with q·∇V = (k + 1) V.
    fn potential_energy(&self, q: &[f64], effects: u64) -> Result<f64, ModelError> {
        if self.trigonometric_statics {
            return model_runtime::model::line_integral_potential(self, q, effects);
        }
        let zero = vec![0.0; q.len()];
        let mut v = 0.0;
        for (k, l) in &self.static_by_degree {
            let f = interpret_forces(
                l,
                &self.params,
                &self.tables,
                &self.model,
                &model_gen::codegen::interpret::State {
                    q,
                    u: &zero,
                    inputs: &vec![0.0; self.desc.inputs.len()],
                    frac: &zero,
                    on: effects,
                },
            );
            v -= q.iter().zip(&f).map(|(a, b)| a * b).sum::<f64>() / (*k as f64 + 1.0);
        }
        Ok(v)
    }

    fn pruned_terms(&self) -> &[PrunedTerm] {
        &self.pruned_terms
    }

    fn pruned_ratios(
        &self,
        at: &model_runtime::model::Point,
        accel: &[f64],
        ratios: &mut [f64],
    ) -> Result<(), ModelError> {
        model_runtime::model::check_len("pruned ratios", ratios.len(), self.pruned.len())?;
        model_runtime::model::check_len("frac", at.frac.len(), self.lay.frac_len())?;
        let state = State {
            q: at.q,
            u: at.u,
            inputs: at.inputs,
            frac: at.frac,
            on: at.effects,
        };
        let (_, kept) = interpret_terms(
            &self.lay,
            &self.params,
            &self.tables,
            &self.model,
            &state,
            accel,
        );
        for (r, p) in ratios.iter_mut().zip(&self.pruned) {
            let (value, _) =
                interpret_terms(&p.lay, &self.params, &p.tables, &self.model, &state, accel);
            let top = |v: &[f64]| {
                v[p.rows.clone()]
                    .iter()
                    .fold(0.0_f64, |a, b| a.max(b.abs()))
            };
            *r = model_runtime::terms::ratio(top(&value), top(&kept));
        }
        Ok(())
    }

    fn tip_value(&self, field: usize, q: &[f64]) -> f64 {
        let (_, off, n) = self.lay.fields[field];
        let tip = &self.tables[self.lay.tip_tables[field]];
        (0..n).map(|j| tip[j] * q[off + j]).sum()
    }

    fn field_payloads(&self) -> Vec<TipPayload> {
        self.payloads.clone()
    }

    fn field_kinds(&self) -> Vec<FieldKind> {
        self.lay.kinds.clone()
    }

    fn field_gyrations(&self) -> Vec<f64> {
        let lengths = self.desc.field_length_values(&self.params);
        field_gyrations(&self.lay, &self.params, &lengths)
    }

    fn frac_products(&self) -> Vec<Vec<usize>> {
        self.lay.products.clone()
    }
}
