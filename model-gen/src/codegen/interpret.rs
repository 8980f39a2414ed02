//! The engine's own evaluation of a layout without generated code: the independent check
//! of the emitter (tests) and the path that runs an edited spec without a rebuild.

use crate::algebra::expr::{coef_f64, Atom, Expr};
use crate::codegen::discretize::{Row, TimeFactor};
use crate::codegen::layout::{Column, LaidTerm, Layout};
use crate::mechanics::model::Model;

/// The engine's own interpreted evaluation of the reduced model (no generated code): the
/// independent check of the emitter.
pub fn interpret_mass(
    lay: &Layout,
    p: &[f64],
    tb: &[Vec<f64>],
    model: &Model,
    q: &[f64],
    on: u64,
) -> Vec<f64> {
    let mut m = vec![0.0; lay.dim * lay.dim];
    let at = State {
        q,
        u: q,
        inputs: &[],
        frac: &[],
        on,
    };
    for t in lay
        .terms
        .iter()
        .filter(|t| t.accel.is_some() && on & t.mask == t.mask)
    {
        let k = eval_coef(lay, &t.coef, p);
        for_each_slots(lay, t, &mut |idx| {
            let v = k * tb[t.table][flat(lay, t, idx)] * eval_time(lay, &t.time, model, idx, &at);
            let row = lay.row_offset(t.row)
                + if matches!(t.row, Row::Field(_)) {
                    idx[0]
                } else {
                    0
                };
            let col = match t.accel {
                Some(Column::Coord(o)) => o,
                Some(Column::Mode { field, slot }) => lay.fields[field].1 + idx[slot as usize],
                None => 0,
            };
            m[row * lay.dim + col] -= v;
        });
    }
    m
}

/// Where the interpreter evaluates the forces: coordinates, rates, inputs, D^α q and the
/// effect mask, as the generated `Model::forces` takes them.
#[derive(Clone, Copy, Debug)]
pub struct State<'a> {
    pub q: &'a [f64],
    pub u: &'a [f64],
    pub inputs: &'a [f64],
    pub frac: &'a [f64],
    pub on: u64,
}

pub fn interpret_forces(
    lay: &Layout,
    p: &[f64],
    tb: &[Vec<f64>],
    model: &Model,
    at: &State,
) -> Vec<f64> {
    let on = at.on;
    let mut f = vec![0.0; lay.dim];
    for t in lay
        .terms
        .iter()
        .filter(|t| t.accel.is_none() && on & t.mask == t.mask)
    {
        let k = eval_coef(lay, &t.coef, p);
        for_each_slots(lay, t, &mut |idx| {
            let v = k * tb[t.table][flat(lay, t, idx)] * eval_time(lay, &t.time, model, idx, at);
            let row = lay.row_offset(t.row)
                + if matches!(t.row, Row::Field(_)) {
                    idx[0]
                } else {
                    0
                };
            f[row] += v;
        });
    }
    f
}

pub(crate) fn eval_coef(lay: &Layout, e: &Expr, p: &[f64]) -> f64 {
    let mut s = 0.0;
    for (m, c) in &e.terms {
        let mut t = coef_f64(c);
        for (a, k) in &m.0 {
            if let Atom::Const(sym) = a {
                if let Some(i) = lay.params.iter().position(|x| x == sym) {
                    t *= p[i].powi(*k);
                }
            }
        }
        s += t;
    }
    s
}

fn flat(lay: &Layout, t: &LaidTerm, idx: &[usize]) -> usize {
    let mut s = 0;
    for (k, f) in t.slot_fields.iter().enumerate() {
        s = s * lay.fields[*f].2 + idx[k];
    }
    s
}

fn for_each_slots(lay: &Layout, t: &LaidTerm, f: &mut dyn FnMut(&[usize])) {
    let counts: Vec<usize> = t.slot_fields.iter().map(|x| lay.fields[*x].2).collect();
    let total: usize = counts.iter().product();
    let mut idx = vec![0usize; counts.len()];
    for _ in 0..total {
        f(&idx);
        for s in (0..idx.len()).rev() {
            idx[s] += 1;
            if idx[s] < counts[s] {
                break;
            }
            idx[s] = 0;
        }
    }
}

fn eval_time(lay: &Layout, time: &[TimeFactor], model: &Model, idx: &[usize], at: &State) -> f64 {
    let State {
        q, u, inputs, frac, ..
    } = *at;
    let mut v = 1.0;
    for f in time {
        v *= match f {
            TimeFactor::Mode { slot, field, dt } => {
                let o = lay
                    .field_index(*field)
                    .map(|i| lay.fields[i].1)
                    .unwrap_or(0)
                    + idx[*slot as usize];
                if *dt == 0 {
                    q[o]
                } else {
                    u[o]
                }
            }
            TimeFactor::Frac { slot, field } => {
                frac[lay
                    .field_index(*field)
                    .map(|i| lay.fields[i].1)
                    .unwrap_or(0)
                    + idx[*slot as usize]]
            }
            TimeFactor::FracProduct(v) => frac[lay.dim + product_of(lay, v, idx).unwrap_or(0)],
            TimeFactor::Coord { sym, dt } => {
                let o = lay.coord_offset(*sym).unwrap_or(0);
                if *dt == 0 {
                    q[o]
                } else {
                    u[o]
                }
            }
            TimeFactor::Input { sym, .. } => {
                inputs[lay.inputs.iter().position(|x| x == sym).unwrap_or(0)]
            }
            TimeFactor::Sin(e) | TimeFactor::Cos(e) => {
                let mut a = 0.0;
                for (m, c) in &e.terms {
                    let mut t = coef_f64(c);
                    for (at, p) in &m.0 {
                        if let Atom::Coord { sym, .. } = at {
                            t *= q[lay.coord_offset(*sym).unwrap_or(0)].powi(*p);
                        }
                    }
                    a += t;
                }
                if matches!(f, TimeFactor::Sin(_)) {
                    a.sin()
                } else {
                    a.cos()
                }
            }
        };
    }
    let _ = model;
    v
}

/// The number of the product a `FracProduct` factor reads at mode indices `idx` (its
/// entry in `Layout::products`).
pub fn product_of(
    lay: &Layout,
    v: &[(u8, crate::algebra::expr::Sym)],
    idx: &[usize],
) -> Option<usize> {
    let fields = lay.product_fields(v)?;
    let map = lay.product_index.get(&fields)?;
    let mut k = 0;
    for ((slot, _), f) in v.iter().zip(&fields) {
        k = k * lay.fields[*f].2 + idx[*slot as usize];
    }
    map.get(k).copied()
}

/// Per field, [density, tip mass, tip inertia] at parameter values `p` (layout order):
/// what the generated `tip_payloads` evaluates. Here rather than in `tip`, which the
/// layout uses, so that no module circle forms.
pub fn mass_form_values(lay: &Layout, p: &[f64]) -> Vec<[f64; 3]> {
    let value = |e: &crate::algebra::expr::Expr| eval_coef(lay, e, p);
    lay.mass_forms
        .iter()
        .map(|f| [value(&f.density), value(&f.tip_mass), value(&f.tip_inertia)])
        .collect()
}

/// Per row, the equation's value and the sum of its terms' magnitudes at `at` with the
/// accelerations `accel` (every term, the inertia ones times their acceleration): the
/// validity monitor's measure of a pruned term (the value of its part) against the kept
/// ones (the magnitudes of the whole layout, so that cancelling terms do not hide their
/// size). A field row is one modal equation; a term's share of it is summed over its
/// other slots before its magnitude is taken.
pub fn interpret_terms(
    lay: &Layout,
    p: &[f64],
    tb: &[Vec<f64>],
    model: &Model,
    at: &State,
    accel: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let mut value = vec![0.0; lay.dim];
    let mut magnitude = vec![0.0; lay.dim];
    let mut share = vec![0.0; lay.dim];
    for t in lay.terms.iter().filter(|t| at.on & t.mask == t.mask) {
        let k = eval_coef(lay, &t.coef, p);
        share.iter_mut().for_each(|s| *s = 0.0);
        for_each_slots(lay, t, &mut |idx| {
            let a = match t.accel {
                Some(Column::Coord(o)) => accel[o],
                Some(Column::Mode { field, slot }) => {
                    accel[lay.fields[field].1 + idx[slot as usize]]
                }
                None => 1.0,
            };
            let v = k * tb[t.table][flat(lay, t, idx)] * eval_time(lay, &t.time, model, idx, at);
            let row = lay.row_offset(t.row)
                + if matches!(t.row, Row::Field(_)) {
                    idx[0]
                } else {
                    0
                };
            share[row] += v * a;
        });
        for ((s, v), m) in share.iter().zip(&mut value).zip(&mut magnitude) {
            *v += s;
            *m += s.abs();
        }
    }
    (value, magnitude)
}

/// Per field, [density, the section's rotary inertia per length] at parameter values `p`:
/// the Rayleigh-beam modes' radius of gyration is √(rotary/density).
pub fn rotary_values(lay: &Layout, p: &[f64]) -> Vec<[f64; 2]> {
    let value = |e: &crate::algebra::expr::Expr| eval_coef(lay, e, p);
    lay.mass_forms
        .iter()
        .map(|f| [value(&f.density), value(&f.rotary)])
        .collect()
}
