//! Operation counts of the generated code, for the emitted `OPS` figures and the benches.

use crate::algebra::expr::{coef_f64, Atom};
use crate::codegen::discretize::{Row, TimeFactor};
use crate::codegen::layout::{LaidTerm, Layout};

/// Floating-point operations of generated code, counted as written: every `+`, `-` (adds),
/// `*` (muls) and `/` (divs) times the trip count of the loops around it, and every
/// `sin`/`cos` call (calls). The accumulator's first `0.0 + x` counts as an add; index
/// arithmetic and loads do not count. It is the work the spec's terms ask for, not what
/// the compiler finally issues (it may fuse or vectorize, but it cannot skip any of it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Ops {
    pub adds: u64,
    pub muls: u64,
    pub divs: u64,
    pub calls: u64,
}

impl std::ops::AddAssign for Ops {
    fn add_assign(&mut self, o: Ops) {
        self.adds += o.adds;
        self.muls += o.muls;
        self.divs += o.divs;
        self.calls += o.calls;
    }
}

impl Ops {
    pub(crate) fn code(&self, rt: &str) -> String {
        format!(
            "{rt}::model::OpCount {{ adds: {}, muls: {}, divs: {}, calls: {} }}",
            self.adds, self.muls, self.divs, self.calls
        )
    }
}

/// Operations of evaluating a time factor once, as `time_code` writes it: a sine or cosine
/// of `a1 q.. + a2 q.. + ...` costs one call, a multiply per factor beyond the first of
/// each monomial (a unit coefficient is not written) and an add between monomials.
pub(crate) fn factor_ops(f: &TimeFactor) -> Ops {
    match f {
        TimeFactor::Sin(e) | TimeFactor::Cos(e) => {
            let mut ops = Ops {
                calls: 1,
                adds: e.terms.len().saturating_sub(1) as u64,
                ..Ops::default()
            };
            for (m, c) in &e.terms {
                let q: u64 =
                    m.0.iter()
                        .filter(|(a, _)| matches!(a, Atom::Coord { dt: 0, .. }))
                        .map(|(_, p)| (*p).max(0) as u64)
                        .sum();
                let written = q + u64::from(coef_f64(c) != 1.0 || q == 0);
                ops.muls += written.saturating_sub(1);
            }
            ops
        }
        _ => Ops::default(),
    }
}

/// Operations of one evaluation of a term's loop nest as `term_code` writes it (for
/// forces: `k = c * outer..` once, `acc += table * inner..` per slot combination,
/// `f += k * acc` per row; for the mass: `m -= k * table * inner..` per combination).
pub(crate) fn term_ops(lay: &Layout, t: &LaidTerm) -> Ops {
    let bounds: Vec<u64> = t
        .slot_fields
        .iter()
        .map(|f| lay.fields[*f].2 as u64)
        .collect();
    let combos: u64 = bounds.iter().product();
    let mut ops = Ops::default();
    let mut outer = 1u64; // c[k]
    let mut inner = 1u64; // the table entry
    for f in &t.time {
        match f {
            TimeFactor::Mode { .. } | TimeFactor::Frac { .. } | TimeFactor::FracProduct(_) => {
                inner += 1
            }
            _ => {
                outer += 1;
                ops += factor_ops(f);
            }
        }
    }
    ops.muls += outer - 1;
    match t.accel {
        None => {
            // Field rows write once per s0, coordinate rows once.
            let rows = if matches!(t.row, Row::Field(_)) {
                bounds.first().copied().unwrap_or(1)
            } else {
                1
            };
            ops.muls += combos * (inner - 1) + rows;
            ops.adds += combos + rows;
        }
        Some(_) => {
            ops.muls += combos * inner;
            ops.adds += combos;
        }
    }
    ops
}
