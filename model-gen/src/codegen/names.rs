//! The names generated code gives its numbers: each distinct parameter-only coefficient a
//! local named from the expression it holds (`c_neg_rho_L`: `-rho*L`), each effect bit an
//! associated constant named from the spec's effect (`EFFECT_CENTRIFUGAL = 1 << 1`). The
//! names change no number: a coefficient is evaluated by the same Rust expression as
//! before, once per distinct expression (two terms whose coefficients are written alike
//! read the same value), and a mask test reads the same bits.

use super::layout::Layout;
use super::rust_text::{param_expr, rust_str};
use crate::algebra::expr::{Atom, Coef, Expr};
use crate::mechanics::model::Model;
use crate::syntax::diagnostic::Diagnostic;
use num_traits::{One, Signed};
use std::collections::{BTreeMap, BTreeSet};

/// Past this length a coefficient's name keeps its first monomial only (and `_etc`); its
/// whole expression is in the label above its definition.
const NAME_CHARS: usize = 40;

/// One distinct coefficient: its local's name, its Rust expression (parameters as `p[k]`)
/// and its expression in spec syntax.
pub(crate) struct Coefficient {
    pub(crate) name: String,
    pub(crate) code: String,
    pub(crate) text: String,
}

/// The coefficients of one variant's terms, by name.
pub(crate) struct Coefficients {
    /// Distinct coefficients, in the order of the first term that reads each.
    pub(crate) entries: Vec<Coefficient>,
    /// Per laid term, the index of its coefficient in `entries`.
    of_term: Vec<usize>,
}

impl Coefficients {
    /// The terms' coefficients of `lay`, merged where their Rust expressions are the same
    /// text (so the same bits).
    pub(crate) fn new(model: &Model, lay: &Layout) -> Result<Self, Diagnostic> {
        let mut entries: Vec<Coefficient> = Vec::new();
        let mut by_code: BTreeMap<String, usize> = BTreeMap::new();
        let mut taken = BTreeSet::new();
        let mut of_term = Vec::with_capacity(lay.terms.len());
        for t in &lay.terms {
            let code = param_expr(lay, &t.coef)?;
            let k = match by_code.get(&code) {
                Some(k) => *k,
                None => {
                    let name = unique(format!("c_{}", expr_name(model, &t.coef)), &mut taken);
                    let text = crate::print::spec::expr_text(model, &t.coef);
                    entries.push(Coefficient {
                        name,
                        code: code.clone(),
                        text,
                    });
                    by_code.insert(code, entries.len() - 1);
                    entries.len() - 1
                }
            };
            of_term.push(k);
        }
        Ok(Coefficients { entries, of_term })
    }

    /// The local that holds term `k`'s coefficient.
    pub(crate) fn of(&self, k: usize) -> &str {
        &self.entries[self.of_term[k]].name
    }

    /// Per laid term, the index of its coefficient in the model's `c` (which the validity
    /// monitor's term table names).
    pub(crate) fn indices(&self) -> &[usize] {
        &self.of_term
    }

    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }

    /// The coefficients bound by name from the fixed-size array `c`, as every evaluating
    /// function (and each part of a split one) starts.
    pub(crate) fn bindings(&self) -> String {
        let names: Vec<&str> = self.entries.iter().map(|e| e.name.as_str()).collect();
        format!("let [{}] = *c;\n", names.join(", "))
    }

    /// At construction: each coefficient computed into its local under a label with its
    /// expression in spec syntax, then `c`, the array the model keeps.
    pub(crate) fn definitions(&self) -> String {
        let mut s = String::new();
        for e in &self.entries {
            let label = format!("coefficient {} = {}", e.name, e.text);
            s.push_str(&format!(
                "{}!({});\nlet {}: f64 = {};\n",
                super::rust_text::PROVENANCE,
                rust_str(&label),
                e.name,
                e.code
            ));
        }
        let names: Vec<&str> = self.entries.iter().map(|e| e.name.as_str()).collect();
        s.push_str(&format!("let c = vec![{}];\n", names.join(", ")));
        s
    }
}

/// `name`, or with the first free `_2`, `_3`, ... after it.
fn unique(name: String, taken: &mut BTreeSet<String>) -> String {
    let mut candidate = name.clone();
    let mut n = 2;
    while taken.contains(&candidate) {
        candidate = format!("{name}_{n}");
        n += 1;
    }
    taken.insert(candidate.clone());
    candidate
}

/// ASCII letters, digits and `_` as they are; anything else `_`.
fn ident_chars(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// A rational's magnitude as name words: `2`, `1_over_3`.
fn coef_words(a: &Coef) -> String {
    if a.is_integer() {
        a.numer().to_string()
    } else {
        format!("{}_over_{}", a.numer(), a.denom())
    }
}

/// A monomial's magnitude and parameters as name words: `1_over_2_rho_L_pow2`.
fn monomial_name(model: &Model, m: &crate::algebra::expr::Monomial, c: &Coef) -> String {
    let mut words = Vec::new();
    let params: Vec<String> =
        m.0.iter()
            .filter(|(a, _)| !matches!(a, Atom::Marker(_)))
            .map(|(a, p)| {
                let base = match a {
                    Atom::Const(s) => ident_chars(model.name(*s)),
                    other => ident_chars(&crate::print::spec::atom_text(model, other)),
                };
                match *p {
                    1 => base,
                    p if p < 0 => format!("{base}_pow_neg{}", -p),
                    p => format!("{base}_pow{p}"),
                }
            })
            .collect();
    let a = c.abs();
    if !a.is_one() || params.is_empty() {
        words.push(coef_words(&a));
    }
    words.extend(params);
    words.join("_")
}

/// A parameter-only expression as name words: `neg_rho_L_minus_mC`, `zero`, `1`.
fn expr_name(model: &Model, e: &Expr) -> String {
    if e.is_zero() {
        return "zero".into();
    }
    let mut s = String::new();
    let mut first_monomial = String::new();
    for (i, (m, c)) in e.terms.iter().enumerate() {
        let sign = match (i == 0, c.is_negative()) {
            (true, true) => "neg_",
            (true, false) => "",
            (false, true) => "_minus_",
            (false, false) => "_plus_",
        };
        let word = monomial_name(model, m, c);
        s.push_str(sign);
        s.push_str(&word);
        if i == 0 {
            first_monomial = s.clone();
        }
    }
    if s.len() > NAME_CHARS {
        format!("{first_monomial}_etc")
    } else {
        s
    }
}

/// The effects' bits by name, as the generated type's associated constants.
pub(crate) struct EffectBits {
    /// Per bit, the constant's name (`EFFECT_CENTRIFUGAL`).
    names: Vec<String>,
}

impl EffectBits {
    pub(crate) fn new(model: &Model, lay: &Layout) -> Self {
        let mut taken = BTreeSet::new();
        let names = lay
            .effects
            .iter()
            .map(|e| {
                let upper = ident_chars(model.name(*e)).to_ascii_uppercase();
                unique(format!("EFFECT_{upper}"), &mut taken)
            })
            .collect();
        EffectBits { names }
    }

    /// The constants' declarations, each with its effect's name and doc.
    pub(crate) fn declarations(&self, model: &Model, lay: &Layout) -> String {
        let mut s = String::new();
        for (b, (name, sym)) in self.names.iter().zip(&lay.effects).enumerate() {
            let doc = model
                .effects
                .iter()
                .find(|e| e.sym == *sym)
                .and_then(|e| e.doc.as_deref())
                .map(|d| format!(": {}", super::rust_text::doc_text(d)))
                .unwrap_or_default();
            s.push_str(&format!(
                "    /// The bit of effect `{}`{doc} in `Point::effects`.\n    pub const {name}: u64 = 1 << {b};\n",
                model.name(*sym)
            ));
        }
        s
    }

    /// `mask` as an expression of the constants of type `ty`: `0_u64`,
    /// `ty::EFFECT_GRAVITY`, `(ty::EFFECT_CENTRIFUGAL | ty::EFFECT_STIFFENING)`.
    pub(crate) fn mask(&self, ty: &str, mask: u64) -> String {
        let named: Vec<String> = (0..64)
            .filter(|b| mask & (1u64 << b) != 0)
            .map(|b| match self.names.get(b) {
                Some(n) => format!("{ty}::{n}"),
                None => format!("(1_u64 << {b})"),
            })
            .collect();
        match named.len() {
            0 => "0_u64".into(),
            1 => named[0].clone(),
            _ => format!("({})", named.join(" | ")),
        }
    }
}
