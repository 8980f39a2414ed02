//! Layout of one variant: which slots (mode indices) each reduced term loops over, its
//! modal table, coefficient and effect mask, and the state vector's order. Shared by the
//! emitter and the interpreter, so both evaluate the same terms.

use crate::algebra::expr::{Expr, Sym};
use crate::codegen::discretize::{ModalModel, ModalTerm, Row, Shape, TableFactor, TimeFactor};
use crate::mechanics::model::{Model, SymKind};
use crate::syntax::diagnostic::Diagnostic;
use std::collections::BTreeMap;

/// Mode counts per field, by field name.
#[derive(Clone, Debug, Default)]
pub struct Variant {
    pub modes: BTreeMap<String, usize>,
}

/// A modal constant with its slots' fields (indices into `Layout::fields`).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct TableSpec {
    pub slot_fields: Vec<usize>,
    pub factors: Vec<TableFactor>,
}

/// Where an acceleration factor puts a mass-matrix term.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    Coord(usize),
    Mode { field: usize, slot: u8 },
}

#[derive(Clone, Debug)]
pub struct LaidTerm {
    pub row: Row,
    pub term: ModalTerm,
    pub coef: Expr,
    pub table: usize,
    /// Some: a mass-matrix term (the acceleration factor removed from `time`).
    pub accel: Option<Column>,
    pub time: Vec<TimeFactor>,
    pub mask: u64,
    pub slot_fields: Vec<usize>,
}

/// State layout and term list of one variant.
#[derive(Clone, Debug)]
pub struct Layout {
    /// ODE coordinates and their state offsets.
    pub coords: Vec<(Sym, usize)>,
    /// Fields: (symbol, offset, mode count).
    pub fields: Vec<(Sym, usize, usize)>,
    pub dim: usize,
    pub params: Vec<Sym>,
    pub inputs: Vec<Sym>,
    pub effects: Vec<Sym>,
    pub tables: Vec<TableSpec>,
    pub terms: Vec<LaidTerm>,
    /// Per field, the table of its modes' tip values.
    pub tip_tables: Vec<usize>,
    /// Per field, the mass form its basis is built for (`tip`).
    pub mass_forms: Vec<super::tip::MassForm>,
    /// Per field, the family of its admissible functions (`kind`).
    pub kinds: Vec<super::kind::FieldKind>,
    /// The products of coordinates whose D^alpha the terms read (`FracProduct`), as
    /// sorted state indices: `frac[dim + k]` is D^alpha of product k. Empty for models
    /// whose damping is of single field derivatives.
    pub products: Vec<Vec<usize>>,
    /// Per product's fields (layout indices, in the factor order), the product index of
    /// each mode tuple, row-major over the factors.
    pub product_index: BTreeMap<Vec<usize>, Vec<usize>>,
}

pub(crate) fn err(msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(crate::syntax::ast::Span::default(), msg.into())
}

impl Layout {
    pub fn field_index(&self, s: Sym) -> Option<usize> {
        self.fields.iter().position(|f| f.0 == s)
    }

    pub fn coord_offset(&self, s: Sym) -> Option<usize> {
        self.coords.iter().find(|c| c.0 == s).map(|c| c.1)
    }

    pub fn row_offset(&self, row: Row) -> usize {
        match row {
            Row::Coord(c) => self.coord_offset(c).unwrap_or(0),
            Row::Field(f) => self.field_index(f).map(|i| self.fields[i].1).unwrap_or(0),
        }
    }

    /// Entries of table `k`.
    pub fn table_len(&self, k: usize) -> usize {
        self.tables[k]
            .slot_fields
            .iter()
            .map(|f| self.fields[*f].2)
            .product()
    }

    /// Offset of table `k` in the flat array of all tables.
    pub fn table_offset(&self, k: usize) -> usize {
        (0..k).map(|j| self.table_len(j)).sum()
    }

    pub fn flat_len(&self) -> usize {
        (0..self.tables.len()).map(|j| self.table_len(j)).sum()
    }

    /// Length of `frac`: D^alpha of every coordinate, then of every product.
    pub fn frac_len(&self) -> usize {
        self.dim + self.products.len()
    }

    /// The layout fields of a product's factors.
    pub fn product_fields(&self, v: &[(u8, Sym)]) -> Option<Vec<usize>> {
        v.iter().map(|(_, f)| self.field_index(*f)).collect()
    }

    pub fn mass_is_constant(&self) -> bool {
        self.terms
            .iter()
            .filter(|t| t.accel.is_some())
            .all(|t| t.time.is_empty())
    }
}

/// Lay out the reduced model for a variant.
pub fn layout(model: &Model, mm: &ModalModel, variant: &Variant) -> Result<Layout, Diagnostic> {
    layout_with(model, mm, variant, false)
}

/// [`layout`] for terms that are only evaluated, never integrated (the validity monitor's
/// dropped terms): an acceleration may be multiplied by rates, inputs or damping there
/// (the payload's `dot(theta)*ddot(v')@L*w'@L^2`), which no mass matrix could hold.
pub fn layout_part(
    model: &Model,
    mm: &ModalModel,
    variant: &Variant,
) -> Result<Layout, Diagnostic> {
    layout_with(model, mm, variant, true)
}

fn layout_with(
    model: &Model,
    mm: &ModalModel,
    variant: &Variant,
    evaluated_only: bool,
) -> Result<Layout, Diagnostic> {
    let mut off = 0;
    let mut coords = Vec::new();
    for c in &mm.coordinates {
        coords.push((*c, off));
        off += 1;
    }
    let mut fields = Vec::new();
    for f in &mm.fields {
        let name = model.name(*f);
        let n = *variant.modes.get(name).ok_or_else(|| {
            err(format!(
                "no mode count for field `{name}`: give modes({name} = N, ...)"
            ))
        })?;
        if n == 0 || n > 64 {
            return Err(err(format!(
                "mode count for `{name}` must be between 1 and 64, got {n}"
            )));
        }
        fields.push((*f, off, n));
        off += n;
    }
    for k in variant.modes.keys() {
        if !mm.fields.iter().any(|f| model.name(*f) == k) {
            let names: Vec<&str> = mm.fields.iter().map(|f| model.name(*f)).collect();
            return Err(err(format!(
                "`{k}` is not a field with modes; the fields are: {}",
                names.join(", ")
            )));
        }
    }
    let params = model.symbols_of(|k| matches!(k, SymKind::Parameter { .. }));
    let inputs = model.symbols_of(|k| matches!(k, SymKind::Input));
    let effects: Vec<Sym> = model.effects.iter().map(|e| e.sym).collect();
    let mut lay = Layout {
        coords,
        fields,
        dim: off,
        params,
        inputs,
        effects,
        tables: Vec::new(),
        terms: Vec::new(),
        tip_tables: Vec::new(),
        mass_forms: mm
            .fields
            .iter()
            .map(|f| super::tip::mass_form(mm, *f))
            .collect(),
        kinds: mm.kinds.clone(),
        products: Vec::new(),
        product_index: BTreeMap::new(),
    };
    let mut table_ids: BTreeMap<TableSpec, usize> = BTreeMap::new();
    for eq in &mm.equations {
        for (t, coef) in &eq.terms {
            let mut slot_fields = vec![usize::MAX; t.slots as usize];
            if let Row::Field(f) = eq.row {
                if !slot_fields.is_empty() {
                    slot_fields[0] = lay.field_index(f).unwrap_or(usize::MAX);
                }
            }
            for tf in &t.time {
                let held = match tf {
                    TimeFactor::Mode { slot, field, .. } | TimeFactor::Frac { slot, field } => {
                        vec![(*slot, *field)]
                    }
                    TimeFactor::FracProduct(v) => v.clone(),
                    _ => Vec::new(),
                };
                for (slot, field) in held {
                    slot_fields[slot as usize] = lay
                        .field_index(field)
                        .ok_or_else(|| err("a term refers to a field without modes"))?;
                }
            }
            fn walk(v: &[Shape], lay: &Layout, sf: &mut [usize]) {
                for s in v {
                    match s {
                        Shape::Mode { slot, field, .. } => {
                            sf[*slot as usize] = lay.field_index(*field).unwrap_or(usize::MAX)
                        }
                        Shape::Outboard(w) => walk(w, lay, sf),
                        Shape::Power(_) => {}
                    }
                }
            }
            for tf in &t.table {
                match tf {
                    TableFactor::Integral(v) => walk(v, &lay, &mut slot_fields),
                    TableFactor::Tip { slot, field, .. } => {
                        slot_fields[*slot as usize] = lay.field_index(*field).unwrap_or(usize::MAX)
                    }
                }
            }
            if slot_fields.contains(&usize::MAX) {
                return Err(err("a modal term has a slot with no field"));
            }
            let spec = TableSpec {
                slot_fields: slot_fields.clone(),
                factors: t.table.clone(),
            };
            let next = table_ids.len();
            let table = *table_ids.entry(spec.clone()).or_insert(next);
            if table == next {
                lay.tables.push(spec);
            }
            let mut time = t.time.clone();
            let acc_pos = time.iter().position(|f| {
                matches!(
                    f,
                    TimeFactor::Mode { dt: 2, .. } | TimeFactor::Coord { dt: 2, .. }
                )
            });
            let accel = match acc_pos {
                Some(p) => {
                    let a = time.remove(p);
                    if time.iter().any(|f| {
                        matches!(
                            f,
                            TimeFactor::Mode { dt: 2, .. } | TimeFactor::Coord { dt: 2, .. }
                        )
                    }) {
                        return Err(err("a term is not linear in the accelerations"));
                    }
                    Some(match a {
                        TimeFactor::Coord { sym, .. } => Column::Coord(
                            lay.coord_offset(sym)
                                .ok_or_else(|| err("unknown coordinate"))?,
                        ),
                        TimeFactor::Mode { slot, field, .. } => Column::Mode {
                            field: lay.field_index(field).ok_or_else(|| err("unknown field"))?,
                            slot,
                        },
                        _ => unreachable!("matched an acceleration"),
                    })
                }
                None => None,
            };
            if accel.is_some()
                && !evaluated_only
                && time.iter().any(|f| {
                    matches!(
                        f,
                        TimeFactor::Mode { dt: 1.., .. }
                            | TimeFactor::Coord { dt: 1.., .. }
                            | TimeFactor::Input { .. }
                            | TimeFactor::Frac { .. }
                            | TimeFactor::FracProduct(_)
                    )
                })
            {
                return Err(err("a mass-matrix term depends on velocities, inputs or damping; only coordinates may enter M(q)"));
            }
            let mut mask = 0u64;
            for e in &t.effects {
                if let Some(k) = lay.effects.iter().position(|x| x == e) {
                    mask |= 1 << k;
                }
            }
            lay.terms.push(LaidTerm {
                row: eq.row,
                term: t.clone(),
                coef: coef.clone(),
                table,
                accel,
                time,
                mask,
                slot_fields,
            });
        }
    }
    collect_products(&mut lay)?;
    // Tip values of every field, for outputs.
    for fi in 0..lay.fields.len() {
        let spec = TableSpec {
            slot_fields: vec![fi],
            factors: vec![TableFactor::Tip {
                slot: 0,
                field: lay.fields[fi].0,
                dx: 0,
            }],
        };
        let next = table_ids.len();
        let id = *table_ids.entry(spec.clone()).or_insert(next);
        if id == next {
            lay.tables.push(spec);
        }
        lay.tip_tables.push(id);
    }
    Ok(lay)
}

/// Numbers every distinct product of coordinates the terms' `FracProduct` factors read, in
/// the order the terms first meet them (deterministic), and each factor list's map from
/// mode tuples to those numbers.
fn collect_products(lay: &mut Layout) -> Result<(), Diagnostic> {
    let mut ids: BTreeMap<Vec<usize>, usize> = BTreeMap::new();
    let mut products = Vec::new();
    let mut index = BTreeMap::new();
    for t in &lay.terms {
        for tf in &t.time {
            let TimeFactor::FracProduct(v) = tf else {
                continue;
            };
            let fields = lay
                .product_fields(v)
                .ok_or_else(|| err("a product refers to a field without modes"))?;
            if index.contains_key(&fields) {
                continue;
            }
            let counts: Vec<usize> = fields.iter().map(|f| lay.fields[*f].2).collect();
            let total: usize = counts.iter().product();
            let mut map = Vec::with_capacity(total);
            let mut tuple = vec![0usize; counts.len()];
            for _ in 0..total {
                let mut states: Vec<usize> = fields
                    .iter()
                    .zip(&tuple)
                    .map(|(f, j)| lay.fields[*f].1 + j)
                    .collect();
                states.sort_unstable();
                let next = ids.len();
                let id = *ids.entry(states.clone()).or_insert(next);
                if id == next {
                    products.push(states);
                }
                map.push(id);
                for s in (0..tuple.len()).rev() {
                    tuple[s] += 1;
                    if tuple[s] < counts[s] {
                        break;
                    }
                    tuple[s] = 0;
                }
            }
            index.insert(fields, map);
        }
    }
    lay.products = products;
    lay.product_index = index;
    Ok(())
}
