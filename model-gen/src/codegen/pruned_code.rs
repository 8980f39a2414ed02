//! What a compiled model needs for the validity monitor's pruned-term ratio: the dropped
//! terms ([`super::pruned`]) laid out at the variant's mode counts, their modal tables
//! appended to the model's own (computed once, on the same basis, by whatever builds the
//! model), and both the kept and the dropped terms as term tables
//! (`model_core::terms`) that the runtime evaluates one term at a time at the monitor's
//! samples. Data rather than loop nests: a few kilobytes per variant, no CAS at run time.

use crate::algebra::expr::{coef_f64, Atom};
use crate::codegen::discretize::{Row, TimeFactor};
use crate::codegen::layout::{layout_part, Column, LaidTerm, Layout, Variant};
use crate::codegen::rust_text::{f64_lit, param_expr, rust_str};
use crate::reduction::derivation::Derivation;
use std::fmt::Write;

// The factor kinds of `model_core::terms`.
const Q: u64 = 0;
const U: u64 = 1;
const ACCEL: u64 = 2;
const FRAC: u64 = 3;
const INPUT: u64 = 4;
const SIN: u64 = 5;
const COS: u64 = 6;

/// The words of one term (see `model_core::terms`), its sines' arguments into `args`; None
/// for a factor the table cannot spell (then the model reports no pruned terms).
fn term_words(
    lay: &Layout,
    t: &LaidTerm,
    coef: usize,
    table: usize,
    args: &mut Vec<f64>,
) -> Option<Vec<u64>> {
    let mut w = vec![
        lay.row_offset(t.row) as u64,
        u64::from(matches!(t.row, Row::Field(_))),
        coef as u64,
        table as u64,
        t.mask,
        t.slot_fields.len() as u64,
    ];
    w.extend(t.slot_fields.iter().map(|f| lay.fields[*f].2 as u64));
    let mut factors: Vec<[u64; 3]> = Vec::new();
    let field_at = |field| lay.field_index(field).map(|i| lay.fields[i].1 as u64);
    for f in &t.time {
        factors.push(match f {
            TimeFactor::Mode { slot, field, dt } => {
                let kind = [Q, U, ACCEL].get(*dt as usize).copied()?;
                [kind, field_at(*field)?, u64::from(*slot) + 1]
            }
            TimeFactor::Frac { slot, field } => [FRAC, field_at(*field)?, u64::from(*slot) + 1],
            // The term tables spell one coordinate per factor, not a product's history.
            TimeFactor::FracProduct(_) => return None,
            TimeFactor::Coord { sym, dt } => {
                let kind = [Q, U, ACCEL].get(*dt as usize).copied()?;
                [kind, lay.coord_offset(*sym)? as u64, 0]
            }
            TimeFactor::Input { sym, .. } => {
                [INPUT, lay.inputs.iter().position(|x| x == sym)? as u64, 0]
            }
            TimeFactor::Sin(e) | TimeFactor::Cos(e) => {
                let start = args.len() as u64;
                for (m, c) in &e.terms {
                    args.push(coef_f64(c));
                    let at = args.len();
                    args.push(0.0);
                    for (a, p) in &m.0 {
                        let Atom::Coord { sym, dt: 0 } = a else {
                            return None;
                        };
                        let o = lay.coord_offset(*sym)? as f64;
                        for _ in 0..*p {
                            args.push(o);
                            args[at] += 1.0;
                        }
                    }
                }
                let kind = if matches!(f, TimeFactor::Sin(_)) {
                    SIN
                } else {
                    COS
                };
                [kind, start, e.terms.len() as u64]
            }
        });
    }
    match t.accel {
        Some(Column::Coord(o)) => factors.push([ACCEL, o as u64, 0]),
        Some(Column::Mode { field, slot }) => {
            factors.push([ACCEL, lay.fields[field].1 as u64, u64::from(slot) + 1])
        }
        None => {}
    }
    w.push(factors.len() as u64);
    w.extend(factors.into_iter().flatten());
    Some(w)
}

fn words(w: &[u64]) -> String {
    w.iter().map(u64::to_string).collect::<Vec<_>>().join(",")
}

/// Appends the dropped terms' tables to `lay` and returns the `Model` functions
/// `pruned_terms` and `pruned_ratios` (empty when nothing was dropped, or a term cannot be
/// spelled as a table: the trait's defaults then say "no pruned terms"). A dropped term
/// that does not lay out at this variant is left out, as the interpreter leaves it.
pub(crate) fn pruned_functions(
    dv: &Derivation,
    lay: &mut Layout,
    variant: &Variant,
    spec_path: Option<&str>,
    rt: &str,
    coef_of: &[usize],
) -> String {
    let model = &dv.model;
    let (parts, _) = super::pruned::pruned_parts(dv);
    let mut laid = Vec::new();
    for part in parts {
        let Ok(pl) = layout_part(model, &part.modal, variant) else {
            continue;
        };
        if pl.coords != lay.coords || pl.fields != lay.fields || pl.terms.is_empty() {
            continue;
        }
        let Ok(coefs) = pl
            .terms
            .iter()
            .map(|t| param_expr(&pl, &t.coef))
            .collect::<Result<Vec<_>, _>>()
        else {
            continue;
        };
        let tables: Vec<usize> = pl
            .tables
            .iter()
            .map(|spec| match lay.tables.iter().position(|t| t == spec) {
                Some(k) => k,
                None => {
                    lay.tables.push(spec.clone());
                    lay.tables.len() - 1
                }
            })
            .collect();
        // A dropped product's D^alpha is no factor the term tables spell: not monitored.
        if pl.products.is_empty() {
            laid.push((part, pl, coefs, tables));
        }
    }
    if laid.is_empty() {
        return String::new();
    }
    let mut args = Vec::new();
    let mut kept = Vec::new();
    for (k, t) in lay.terms.iter().enumerate() {
        // Nor a kept one's: left out of the kept sums, so the ratios can only err large.
        if t.time
            .iter()
            .any(|f| matches!(f, TimeFactor::FracProduct(_)))
        {
            continue;
        }
        match term_words(lay, t, coef_of[k], lay.table_offset(t.table), &mut args) {
            Some(w) => kept.extend(w),
            None => return String::new(),
        }
    }
    // The spec the model includes, for the rules' places (none without a readable path).
    let source = spec_path.and_then(|p| std::fs::read_to_string(p).ok());
    let file = spec_path
        .and_then(|p| std::path::Path::new(p).file_name())
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (mut pruned, mut spans, mut names, mut ncoef) = (Vec::new(), Vec::new(), Vec::new(), 0);
    let mut rules: Vec<String> = Vec::new();
    for (part, pl, _, tables) in &laid {
        let start = pruned.len();
        for t in &pl.terms {
            let table = lay.table_offset(tables[t.table]);
            match term_words(pl, t, ncoef, table, &mut args) {
                Some(w) => pruned.extend(w),
                None => return String::new(),
            }
            ncoef += 1;
        }
        let row = pl.terms[0].row;
        let rows = match row {
            Row::Field(f) => pl.field_index(f).map_or(1, |i| pl.fields[i].2),
            Row::Coord(_) => 1,
        };
        spans.push(format!(
            "{start},{},{},{rows}",
            pruned.len(),
            pl.row_offset(row)
        ));
        // The place as `file:line:col`, not a byte offset: an edit earlier on the rule's
        // line or before it (a parameter's default) changes nothing here.
        let place = match (&source, part.span) {
            (Some(src), Some(span)) => {
                let (line, col) = source_diagnostics::line_col(src, span.start);
                format!(" ({file}:{line}:{col})")
            }
            _ => String::new(),
        };
        let text = format!("{}{place}", part.rule);
        let rule = match rules.iter().position(|r| r == &text) {
            Some(k) => k,
            None => {
                rules.push(text);
                rules.len() - 1
            }
        };
        names.push(format!(
            "({}, {}, {rule})",
            rust_str(&part.equation),
            rust_str(&part.term),
        ));
    }
    let coefs: Vec<String> = laid.iter().flat_map(|(_, _, c, _)| c.clone()).collect();
    let args: Vec<String> = args.iter().map(|a| f64_lit(*a)).collect();
    let mut s = String::new();
    let _ = write!(
        s,
        r#"
    fn pruned_terms(&self) -> &[{rt}::model::PrunedTerm] {{
        static TERMS: ::std::sync::OnceLock<Vec<{rt}::model::PrunedTerm>> = ::std::sync::OnceLock::new();
        const RULES: &[&str] = &[{rules}];
        TERMS.get_or_init(|| {rt}::terms::named(&[{names}], RULES, {bound}))
    }}

    fn pruned_ratios(&self, at: &{rt}::model::Point, accel: &[f64], ratios: &mut [f64]) -> Result<(), {rt}::model::ModelError> {{
        const KEPT: &[u64] = &[{kept}];
        const PRUNED: &[u64] = &[{pruned}];
        const ARGS: &[f64] = &[{args}];
        const PARTS: &[usize] = &[{parts}];
        let p = &self.p;
        let pc = [{coefs}];
        let kept = {rt}::terms::Terms {{ code: KEPT, args: ARGS, c: &self.c, tb: &self.flat }};
        let pruned = {rt}::terms::Terms {{ code: PRUNED, args: ARGS, c: &pc, tb: &self.flat }};
        {rt}::terms::pruned_ratios(&kept, &pruned, PARTS, at, accel, ratios)
    }}
"#,
        names = names.join(", "),
        rules = rules
            .iter()
            .map(|r| rust_str(r))
            .collect::<Vec<_>>()
            .join(", "),
        bound = f64_lit(model.epsilon.powi(2)),
        kept = words(&kept),
        pruned = words(&pruned),
        args = args.join(", "),
        parts = spans.join(","),
        coefs = coefs.join(", "),
    );
    s
}
