//! The reading layer under every section's resolver: the spanned TOML sections, the
//! context that collects errors (`Cx`) and its typed readers (numbers under a sign or range
//! rule, strings, tables, point lists, a table's `kind`), the top-level keys, and the
//! did-you-mean rule.

use std::collections::BTreeMap;
use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::scene::error::{Location, SceneError};
use crate::scene::model_info::Constraint;

/// The keys a scene may have at its top level (a section's key that is one of them was
/// probably meant for the top level).
pub(super) const TOP_KEYS: &[&str] = &[
    "model",
    "description",
    "modes",
    "duration",
    "parameters",
    "initial",
    "inputs",
    "prescribed",
    "effects",
    "effects_off",
    "solver",
    "damping",
    "output",
    "validity",
    "limits",
    "study",
];

pub(super) type Val<'i> = Spanned<DeValue<'i>>;

/// Sign/range rule for one number (finiteness is always required).
#[derive(Clone, Copy)]
pub(super) enum Rule {
    Any,
    Positive,
    NonNegative,
    UnitInterval,
    OpenUnitInterval,
    /// (0, 1]: the order of a fractional derivative.
    Order,
}

impl Rule {
    pub(super) fn holds(self, x: f64) -> bool {
        match self {
            Rule::Any => true,
            Rule::Positive => x > 0.0,
            Rule::NonNegative => x >= 0.0,
            Rule::UnitInterval => (0.0..=1.0).contains(&x),
            Rule::OpenUnitInterval => x > 0.0 && x < 1.0,
            Rule::Order => x > 0.0 && x <= 1.0,
        }
    }

    pub(super) fn describe(self) -> &'static str {
        match self {
            Rule::Any => "a finite number",
            Rule::Positive => "positive (> 0)",
            Rule::NonNegative => "non-negative (>= 0)",
            Rule::UnitInterval => "in [0, 1]",
            Rule::OpenUnitInterval => "in (0, 1)",
            Rule::Order => "in (0, 1]",
        }
    }
}

impl From<Constraint> for Rule {
    fn from(c: Constraint) -> Rule {
        match c {
            Constraint::Positive => Rule::Positive,
            Constraint::NonNegative => Rule::NonNegative,
            Constraint::UnitInterval => Rule::Order,
            Constraint::Any => Rule::Any,
        }
    }
}

/// A table plus what to call it and where to point when one of its keys is missing.
pub(super) struct Section<'t, 'i> {
    pub(super) table: &'t DeTable<'i>,
    /// Key prefix for messages, e.g. `solver.` or `inputs.T.`.
    pub(super) prefix: String,
    /// Human name, e.g. `[solver]`.
    pub(super) name: String,
    pub(super) span: Range<usize>,
}

impl<'t, 'i> Section<'t, 'i> {
    pub(super) fn get(&self, key: &str) -> Option<(Range<usize>, &'t Val<'i>)> {
        self.table
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == key)
            .map(|(k, v)| (k.span(), v))
    }

    pub(super) fn value(&self, key: &str) -> Option<&'t Val<'i>> {
        self.get(key).map(|(_, v)| v)
    }

    pub(super) fn key_name(&self, key: &str) -> String {
        format!("{}{key}", self.prefix)
    }

    pub(super) fn entries(&self) -> impl Iterator<Item = (&'t str, Range<usize>, &'t Val<'i>)> {
        self.table
            .iter()
            .map(|(k, v)| (k.get_ref().as_ref(), k.span(), v))
    }
}

pub(super) struct Cx<'a> {
    pub(super) file: &'a str,
    pub(super) src: &'a str,
    /// Line starts of `src`: a scene of 100,000 mistakes is located in linear time.
    pub(super) lines: source_diagnostics::LineIndex,
    pub(super) errors: Vec<SceneError>,
    /// Where each accepted value was written, by key (see `Scene::locations`).
    pub(super) located: BTreeMap<String, Location>,
}

impl<'a> Cx<'a> {
    pub(super) fn at(&self, span: Range<usize>) -> Location {
        Location::indexed(self.file, self.src, &self.lines, span)
    }

    pub(super) fn unknown(&mut self, span: Range<usize>, what: &str, name: &str, valid: &[String]) {
        let at = self.at(span);
        self.errors.push(SceneError::Unknown {
            at,
            what: what.to_string(),
            name: name.to_string(),
            suggestion: suggest(name, valid),
            valid: valid.to_vec(),
        });
    }

    /// An unknown key inside `sec`; a top-level key there almost always means it was
    /// written after a `[table]` header, which TOML then puts into that table.
    pub(super) fn unknown_in(
        &mut self,
        sec: &Section,
        span: Range<usize>,
        what: &str,
        name: &str,
        valid: &[String],
    ) {
        if sec.name.starts_with('[') && TOP_KEYS.contains(&name) {
            self.invalid(
                span,
                format!("`{name}` is a top-level key but sits inside {}", sec.name),
                format!("TOML puts every key after a [table] header into that table: move `{name}` above the first [table] header"),
            );
        } else {
            self.unknown(span, what, name, valid);
        }
    }

    pub(super) fn invalid(&mut self, span: Range<usize>, message: String, help: String) {
        let at = self.at(span);
        self.errors.push(SceneError::Invalid { at, message, help });
    }

    pub(super) fn missing(&mut self, span: Range<usize>, what: String, help: String) {
        let at = self.at(span);
        self.errors.push(SceneError::Missing { at, what, help });
    }

    pub(super) fn wrong_type(&mut self, key: &str, v: &Val, expected: &str) {
        let at = self.at(v.span());
        self.errors.push(SceneError::WrongType {
            at,
            key: key.to_string(),
            expected: expected.to_string(),
            found: describe_value(v.get_ref()),
        });
    }

    /// Report keys of `sec` not in `allowed`.
    pub(super) fn check_keys(&mut self, sec: &Section, allowed: &[&str]) {
        let valid = owned(allowed);
        for (k, span, _) in sec.entries() {
            if !allowed.contains(&k) {
                self.unknown_in(sec, span, &format!("key in {}", sec.name), k, &valid);
            }
        }
    }

    pub(super) fn table<'t, 'i>(
        &mut self,
        key: &str,
        key_span: Range<usize>,
        v: &'t Val<'i>,
        name: String,
    ) -> Option<Section<'t, 'i>> {
        match v.get_ref() {
            DeValue::Table(t) => Some(Section {
                table: t,
                prefix: format!("{key}."),
                name,
                span: key_span,
            }),
            _ => {
                self.wrong_type(key, v, "a table");
                None
            }
        }
    }

    pub(super) fn number(&mut self, key: &str, v: &Val, rule: Rule) -> Option<f64> {
        let x = match v.get_ref() {
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(n) => n as f64,
                Err(_) => {
                    self.invalid(
                        v.span(),
                        format!("`{key}`: integer out of range"),
                        String::new(),
                    );
                    return None;
                }
            },
            DeValue::Float(f) => match f.as_str().parse::<f64>() {
                Ok(x) => x,
                Err(_) => {
                    self.invalid(
                        v.span(),
                        format!("`{key}`: unreadable float"),
                        String::new(),
                    );
                    return None;
                }
            },
            _ => {
                self.wrong_type(key, v, "a number");
                return None;
            }
        };
        let requirement = if !x.is_finite() {
            "a finite number"
        } else if !rule.holds(x) {
            rule.describe()
        } else {
            self.located.insert(key.to_string(), self.at(v.span()));
            return Some(x);
        };
        let at = self.at(v.span());
        self.errors.push(SceneError::BadNumber {
            at,
            key: key.to_string(),
            value: x,
            requirement: requirement.to_string(),
        });
        None
    }

    pub(super) fn integer(&mut self, key: &str, v: &Val) -> Option<i64> {
        match v.get_ref() {
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(n) => Some(n),
                Err(_) => {
                    self.invalid(
                        v.span(),
                        format!("`{key}`: integer out of range"),
                        String::new(),
                    );
                    None
                }
            },
            _ => {
                self.wrong_type(key, v, "an integer");
                None
            }
        }
    }

    pub(super) fn string<'v>(&mut self, key: &str, v: &'v Val) -> Option<&'v str> {
        match v.get_ref() {
            DeValue::String(s) => Some(s.as_ref()),
            _ => {
                self.wrong_type(key, v, "a string");
                None
            }
        }
    }

    pub(super) fn boolean(&mut self, key: &str, v: &Val) -> Option<bool> {
        match v.get_ref() {
            DeValue::Boolean(b) => Some(*b),
            _ => {
                self.wrong_type(key, v, "true or false");
                None
            }
        }
    }

    pub(super) fn array<'t, 'i>(
        &mut self,
        key: &str,
        v: &'t Val<'i>,
        expected: &str,
    ) -> Option<&'t [Val<'i>]> {
        match v.get_ref() {
            DeValue::Array(a) => Some(a.as_ref()),
            _ => {
                self.wrong_type(key, v, expected);
                None
            }
        }
    }

    /// A required number of `sec`.
    pub(super) fn required(
        &mut self,
        sec: &Section,
        key: &str,
        rule: Rule,
        help: &str,
    ) -> Option<f64> {
        match sec.value(key) {
            Some(v) => self.number(&sec.key_name(key), v, rule),
            None => {
                self.missing(
                    sec.span.clone(),
                    format!("`{key}` in {}", sec.name),
                    help.to_string(),
                );
                None
            }
        }
    }

    /// An optional number of `sec`; `Some(default)` when absent, `None` when invalid.
    pub(super) fn optional(
        &mut self,
        sec: &Section,
        key: &str,
        rule: Rule,
        default: f64,
    ) -> Option<f64> {
        match sec.value(key) {
            Some(v) => self.number(&sec.key_name(key), v, rule),
            None => Some(default),
        }
    }

    /// `[t, value]` pairs, strictly increasing in t, at least two.
    pub(super) fn points(&mut self, key: &str, v: &Val) -> Option<Vec<(f64, f64)>> {
        let items = self.array(key, v, "an array of [t, value] pairs")?;
        if items.len() < 2 {
            self.invalid(
                v.span(),
                format!("`{key}` needs at least 2 points, found {}", items.len()),
                "write points = [[t0, value0], [t1, value1], ...]".to_string(),
            );
            return None;
        }
        let mut out = Vec::with_capacity(items.len());
        let mut ok = true;
        for (i, item) in items.iter().enumerate() {
            let name = format!("{key}[{i}]");
            let Some(pair) = self.array(&name, item, "a [t, value] pair") else {
                ok = false;
                continue;
            };
            if pair.len() != 2 {
                let at = self.at(item.span());
                self.errors.push(SceneError::WrongLength {
                    at,
                    key: name,
                    expected: 2,
                    found: pair.len(),
                    why: "each point is [t, value]".to_string(),
                });
                ok = false;
                continue;
            }
            let t = self.number(&format!("{name}[0]"), &pair[0], Rule::Any);
            let y = self.number(&format!("{name}[1]"), &pair[1], Rule::Any);
            match (t, y) {
                (Some(t), Some(y)) => {
                    if let Some(&(previous, _)) = out.last() {
                        if t <= previous {
                            let at = self.at(pair[0].span());
                            self.errors.push(SceneError::NotSorted {
                                at,
                                key: key.to_string(),
                                previous,
                                t,
                            });
                            ok = false;
                            continue;
                        }
                    }
                    out.push((t, y));
                }
                _ => ok = false,
            }
        }
        ok.then_some(out)
    }

    /// `later` must exceed `earlier` (both already valid); report at `later`'s value.
    pub(super) fn ordered(
        &mut self,
        sec: &Section,
        earlier: (&str, f64),
        later: (&str, f64),
    ) -> bool {
        if later.1 > earlier.1 {
            return true;
        }
        let span = sec.value(later.0).map_or(sec.span.clone(), |v| v.span());
        self.invalid(
            span,
            format!(
                "`{}` ({}) must be after `{}` ({})",
                sec.key_name(later.0),
                later.1,
                sec.key_name(earlier.0),
                earlier.1
            ),
            String::new(),
        );
        false
    }
}

pub(super) fn owned(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

pub(super) fn describe_value(v: &DeValue) -> String {
    match v {
        DeValue::String(s) => format!("the string \"{s}\""),
        DeValue::Integer(i) => format!("the integer {i}"),
        DeValue::Float(f) => format!("the float {f}"),
        DeValue::Boolean(b) => format!("the boolean {b}"),
        DeValue::Datetime(d) => format!("the datetime {d}"),
        DeValue::Array(_) => "an array".to_string(),
        DeValue::Table(_) => "a table".to_string(),
    }
}

/// The closest candidate, if close enough to be a typo (the engine's rule).
fn suggest(name: &str, candidates: &[String]) -> Option<String> {
    source_diagnostics::suggest(name, candidates.iter().map(String::as_str)).map(str::to_string)
}

/// The `kind` of a profile or motion table, validated against `kinds`.
pub(super) fn kind_of<'t>(
    cx: &mut Cx,
    sec: &Section<'t, '_>,
    what: &str,
    kinds: &[String],
) -> Option<&'t str> {
    let Some(v) = sec.value("kind") else {
        cx.missing(
            sec.span.clone(),
            format!("`kind` in {}", sec.name),
            format!("kinds of {what}: {}", kinds.join(", ")),
        );
        return None;
    };
    let kind = cx.string(&sec.key_name("kind"), v)?;
    if !kinds.iter().any(|k| k == kind) {
        cx.unknown(v.span(), &format!("kind of {what}"), kind, kinds);
        return None;
    }
    Some(kind)
}
