//! Term tables: a compiled model's terms as static data, evaluated one term at a time. The
//! generated `forces` and `mass` sum their terms per row, which is what integration needs;
//! the validity monitor needs each term's own share ([`crate::model::Model::pruned_ratios`]:
//! a dropped term against the magnitudes of the kept ones). Describing the terms as data
//! and evaluating them here keeps that second evaluation out of the generated code (a
//! second set of loop nests per variant) and out of the build.
//!
//! A table is a sequence of `u64` words, one term after another:
//! `row, field_row, coef, table, mask, nslots, count × nslots, nfactors, (kind, a, b) × nfactors`.
//! The term's value at slot indices `s` (each below its count) is
//! `c[coef] · tb[table + index(s)] · Π factors`, added to row `row + s₀` for a field's
//! equation (`field_row` = 1), to `row` otherwise; `index` is row-major over the slots. A
//! factor reads state offset `a`, plus slot `b − 1` when `b > 0` (a field's mode): [`Q`],
//! [`U`], [`ACCEL`] (the acceleration), [`FRAC`] (D^α q); [`INPUT`] reads input `a`;
//! [`SIN`] and [`COS`] take the sine or cosine of a polynomial in the coordinates: `b`
//! monomials from `args[a]`, each `coefficient, n, n state offsets` (a power repeats its
//! offset). The term is skipped unless every effect of `mask` is on.

use crate::model::{ModelError, Point, PrunedTerm};

pub const Q: u64 = 0;
pub const U: u64 = 1;
pub const ACCEL: u64 = 2;
pub const FRAC: u64 = 3;
pub const INPUT: u64 = 4;
pub const SIN: u64 = 5;
pub const COS: u64 = 6;

/// A term table with what it reads: coefficients `c` and the flat modal tables `tb`.
#[derive(Clone, Copy, Debug)]
pub struct Terms<'a> {
    pub code: &'a [u64],
    pub args: &'a [f64],
    pub c: &'a [f64],
    pub tb: &'a [f64],
}

fn malformed(at: usize) -> ModelError {
    ModelError::TermTable(at)
}

fn word(code: &[u64], k: usize) -> Result<usize, ModelError> {
    code.get(k).map(|w| *w as usize).ok_or_else(|| malformed(k))
}

fn read(v: &[f64], k: usize, at: usize) -> Result<f64, ModelError> {
    v.get(k).copied().ok_or_else(|| malformed(at))
}

/// One factor's value: state offset `o` (a slot's mode already added), or for a sine or
/// cosine its `b` monomials from `args[a]`.
fn factor(
    terms: &Terms,
    at: &Point,
    accel: &[f64],
    kind: u64,
    o: usize,
    b: usize,
    pos: usize,
) -> Result<f64, ModelError> {
    Ok(match kind {
        Q => read(at.q, o, pos)?,
        U => read(at.u, o, pos)?,
        ACCEL => read(accel, o, pos)?,
        FRAC => read(at.frac, o, pos)?,
        INPUT => read(at.inputs, o, pos)?,
        SIN | COS => {
            let (mut arg, mut k) = (0.0, o);
            for _ in 0..b {
                let mut t = read(terms.args, k, pos)?;
                let n = read(terms.args, k + 1, pos)? as usize;
                for j in 0..n {
                    let q = read(terms.args, k + 2 + j, pos)? as usize;
                    t *= read(at.q, q, pos)?;
                }
                arg += t;
                k += 2 + n;
            }
            if kind == SIN {
                arg.sin()
            } else {
                arg.cos()
            }
        }
        _ => return Err(malformed(pos)),
    })
}

/// Per row, the sum of the terms' values (`value`) and of their magnitudes (`magnitude`),
/// each term's share of a row summed over its other slots before its magnitude is taken,
/// at `at` with the accelerations `accel`. Both are added to.
pub fn shares(
    terms: &Terms,
    at: &Point,
    accel: &[f64],
    value: &mut [f64],
    magnitude: &mut [f64],
) -> Result<(), ModelError> {
    let code = terms.code;
    let dim = value.len();
    crate::model::check_len("term magnitudes", magnitude.len(), dim)?;
    let mut share = vec![0.0; dim];
    let mut idx: Vec<usize> = Vec::new();
    let mut per_slot: Vec<Vec<f64>> = Vec::new();
    let mut pos = 0;
    while pos < code.len() {
        let (row, field_row, coef, table) = (
            word(code, pos)?,
            word(code, pos + 1)? == 1,
            word(code, pos + 2)?,
            word(code, pos + 3)?,
        );
        let mask = code
            .get(pos + 4)
            .copied()
            .ok_or_else(|| malformed(pos + 4))?;
        let nslots = word(code, pos + 5)?;
        let counts = code
            .get(pos + 6..pos + 6 + nslots)
            .ok_or_else(|| malformed(pos + 6))?;
        let nf = word(code, pos + 6 + nslots)?;
        let first = pos + 7 + nslots;
        let factors = code
            .get(first..first + 3 * nf)
            .ok_or_else(|| malformed(first))?;
        pos = first + 3 * nf;
        if at.effects & mask != mask {
            continue;
        }
        // The factors of no slot once per term, those of slot s once per mode index:
        // the loop over the slots then multiplies one value per slot.
        let mut k = read(terms.c, coef, pos)?;
        per_slot.clear();
        per_slot.extend(counts.iter().map(|n| vec![1.0; *n as usize]));
        for f in factors.chunks_exact(3) {
            let (a, b) = (f[1] as usize, f[2] as usize);
            // A sine's `b` counts its monomials, not a slot.
            if b == 0 || f[0] == SIN || f[0] == COS {
                k *= factor(terms, at, accel, f[0], a, b, pos)?;
            } else {
                let values = per_slot.get_mut(b - 1).ok_or_else(|| malformed(pos))?;
                for (i, v) in values.iter_mut().enumerate() {
                    *v *= factor(terms, at, accel, f[0], a + i, 0, pos)?;
                }
            }
        }
        share.iter_mut().for_each(|s| *s = 0.0);
        let total = counts.iter().product::<u64>() as usize;
        let tb = terms
            .tb
            .get(table..table + total)
            .ok_or_else(|| malformed(pos))?;
        // The table is row-major over the slots: the last slot is a dot product with its
        // values, unless it is the row's own (a field equation's only slot).
        let split = if field_row && nslots == 1 {
            1
        } else {
            nslots.saturating_sub(1)
        };
        let inner = counts[split..].iter().product::<u64>() as usize;
        let ones = [1.0];
        let last = if split < nslots {
            &per_slot[split][..]
        } else {
            &ones[..]
        };
        idx.clear();
        idx.resize(split, 0);
        for chunk in tb.chunks_exact(inner) {
            let mut v = k;
            for (i, values) in idx.iter().zip(&per_slot) {
                v *= values[*i];
            }
            let dot: f64 = chunk.iter().zip(last).map(|(a, b)| a * b).sum();
            let r = row
                + if field_row {
                    idx.first().copied().unwrap_or(0)
                } else {
                    0
                };
            *share.get_mut(r).ok_or_else(|| malformed(pos))? += v * dot;
            for s in (0..split).rev() {
                idx[s] += 1;
                if (idx[s] as u64) < counts[s] {
                    break;
                }
                idx[s] = 0;
            }
        }
        for ((s, v), m) in share.iter().zip(value.iter_mut()).zip(magnitude.iter_mut()) {
            *v += s;
            *m += s.abs();
        }
    }
    Ok(())
}

/// [`crate::model::Model::pruned_ratios`] from term tables. `parts` holds four numbers per
/// dropped term: its words in the pruned table (`start, end`) and the state rows of its
/// equation (`row, rows`). Per part, the largest
/// magnitude of its value over its equation's rows, over the largest sum of the kept
/// terms' magnitudes there (infinite when a part is non-zero where nothing is kept).
pub fn pruned_ratios(
    kept: &Terms,
    pruned: &Terms,
    parts: &[usize],
    at: &Point,
    accel: &[f64],
    ratios: &mut [f64],
) -> Result<(), ModelError> {
    crate::model::check_len("pruned ratios", 4 * ratios.len(), parts.len())?;
    let dim = at.q.len();
    crate::model::check_len("accelerations", accel.len(), dim)?;
    let (mut value, mut scale) = (vec![0.0; dim], vec![0.0; dim]);
    shares(kept, at, accel, &mut value, &mut scale)?;
    let mut magnitude = vec![0.0; dim];
    for (r, p) in ratios.iter_mut().zip(parts.chunks_exact(4)) {
        let &[start, end, row, count] = p else {
            return Err(malformed(0));
        };
        value.iter_mut().for_each(|v| *v = 0.0);
        let code = pruned
            .code
            .get(start..end)
            .ok_or_else(|| malformed(start))?;
        shares(
            &Terms { code, ..*pruned },
            at,
            accel,
            &mut value,
            &mut magnitude,
        )?;
        let rows = row..row + count;
        let top = |v: &[f64]| -> Result<f64, ModelError> {
            Ok(v.get(rows.clone())
                .ok_or_else(|| malformed(row))?
                .iter()
                .fold(0.0_f64, |a, b| a.max(b.abs())))
        };
        *r = ratio(top(&value)?, top(&scale)?);
    }
    Ok(())
}

/// A dropped term's `value` over its equation's kept `scale`: infinite when it is
/// non-zero where nothing is kept.
pub fn ratio(value: f64, scale: f64) -> f64 {
    if scale > 0.0 {
        value / scale
    } else if value == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// The dropped terms' names as the monitor shows them: (equation, term, index into
/// `rules`, each rule with its place in the spec); every term has the spec's `bound`
/// (epsilon²).
pub fn named(terms: &[(&str, &str, usize)], rules: &[&str], bound: f64) -> Vec<PrunedTerm> {
    terms
        .iter()
        .map(|(equation, term, rule)| PrunedTerm {
            equation: equation.to_string(),
            term: term.to_string(),
            rule: rules.get(*rule).copied().unwrap_or("").to_string(),
            bound,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three terms on a state (θ, a₁, a₂), evaluated by hand: a field term
    /// 2 Σ_j T_ij a_j θ̇ (T = [[1, 2], [3, 4]]), and in θ's row 5 sin θ and −5 θ, whose
    /// magnitudes add where their values cancel.
    #[test]
    fn shares_match_a_hand_evaluation() {
        #[rustfmt::skip]
        let code = [
            1, 1, 0, 0, 0, 2, 2, 2, 2, Q, 1, 2, U, 0, 0,
            0, 0, 1, 4, 0, 0, 1, SIN, 0, 1,
            0, 0, 2, 4, 1, 0, 1, Q, 0, 0,
        ];
        let terms = Terms {
            code: &code,
            args: &[1.0, 1.0, 0.0],
            c: &[2.0, 1.0, -1.0],
            tb: &[1.0, 2.0, 3.0, 4.0, 5.0],
        };
        let (q, u) = ([0.5, 2.0, 3.0], [3.0, 0.0, 0.0]);
        let at = Point {
            t: 0.0,
            q: &q,
            u: &u,
            inputs: &[],
            frac: &[0.0; 3],
            effects: 1,
        };
        let (mut value, mut magnitude) = (vec![0.0; 3], vec![0.0; 3]);
        shares(&terms, &at, &[0.0; 3], &mut value, &mut magnitude).unwrap();
        let s = 5.0 * 0.5_f64.sin();
        assert_eq!(value, vec![s - 2.5, 48.0, 108.0]);
        assert_eq!(magnitude, vec![s + 2.5, 48.0, 108.0]);
        // The third term's effect off: only the sine is left in θ's row.
        let off = Point { effects: 0, ..at };
        let (mut value, mut magnitude) = (vec![0.0; 3], vec![0.0; 3]);
        shares(&terms, &off, &[0.0; 3], &mut value, &mut magnitude).unwrap();
        assert_eq!(value[0], s);
        // A truncated table is an error, not a panic.
        let cut = Terms {
            code: &code[..20],
            ..terms
        };
        assert!(shares(&cut, &at, &[0.0; 3], &mut value, &mut magnitude).is_err());
        assert_eq!(ratio(0.0, 0.0), 0.0);
        assert_eq!(ratio(1.0, 0.0), f64::INFINITY);
    }
}
