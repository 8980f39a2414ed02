//! Effect predicates (`effect NAME = pred`): `|`, `&`, `!` over `has(...)`, `any(...)`,
//! `rate(...)` and `eq(...)`.

use super::cursor::{PResult, Parser};
use crate::syntax::ast::*;
use crate::syntax::diagnostic::{suggest, Diagnostic};
use crate::syntax::lexer::TokenKind;

const PREDICATES: &[&str] = &["has", "any", "rate", "eq"];

impl<'s> Parser<'s> {
    /// `pred := pterm ('|' pterm)*`
    pub(super) fn pred(&mut self) -> PResult<(Predicate, u32)> {
        self.enter()?;
        let start = self.peek().span.start;
        let (mut p, mut depth) = self.pterm()?;
        while self.at(TokenKind::Pipe) {
            self.bump();
            let (rhs, rd) = self.pterm()?;
            depth = self.deeper(depth.max(rd), start)?;
            p = Predicate::Or(Box::new(p), Box::new(rhs));
        }
        self.leave();
        Ok((p, depth))
    }

    /// `pterm := pfactor ('&' pfactor)*`
    fn pterm(&mut self) -> PResult<(Predicate, u32)> {
        let start = self.peek().span.start;
        let (mut p, mut depth) = self.pfactor()?;
        while self.at(TokenKind::Amp) {
            self.bump();
            let (rhs, rd) = self.pfactor()?;
            depth = self.deeper(depth.max(rd), start)?;
            p = Predicate::And(Box::new(p), Box::new(rhs));
        }
        Ok((p, depth))
    }

    /// `pfactor := '!' pfactor | '(' pred ')' | 'has' '(' expr ')' | 'any' '(' IDENT ')'
    ///           | 'rate' '(' IDENT ')' | 'eq' '(' IDENT ')'`
    fn pfactor(&mut self) -> PResult<(Predicate, u32)> {
        let t = self.peek();
        let start = t.span.start;
        match t.kind {
            TokenKind::Bang => {
                self.bump();
                self.enter()?;
                let (inner, d) = self.pfactor()?;
                self.leave();
                let d = self.deeper(d, start)?;
                Ok((Predicate::Not(Box::new(inner)), d))
            }
            TokenKind::LParen => {
                let open = self.open_paren()?;
                let inner = self.pred()?;
                self.close(open, "`)`")?;
                Ok(inner)
            }
            TokenKind::Ident => {
                let word = self.text(t);
                if !PREDICATES.contains(&word) {
                    let mut diag = Diagnostic::error(t.span, format!("unknown predicate `{word}`"))
                        .label("expected `has`, `any`, `rate`, `eq`, `!` or `(`")
                        .help("predicates are has(PATTERN), any(FIELD), rate(FIELD), eq(NAME), combined with &, | and !");
                    if let Some(hint) = suggest(word, PREDICATES.iter().copied()) {
                        diag.help = Some(format!("did you mean `{hint}`?"));
                    }
                    return Err(self.fail(diag));
                }
                self.bump();
                let open = self.open_paren()?;
                let pred = if word == "has" {
                    let (pattern, power) = self.has_pattern()?;
                    self.close(open, "`)`")?;
                    Predicate::Has {
                        pattern,
                        power,
                        span: self.span_from(start),
                    }
                } else {
                    let name = self.ident("a field or coordinate name")?;
                    self.close(open, "`)`")?;
                    let span = self.span_from(start);
                    match word {
                        "any" => Predicate::AnyOf { field: name, span },
                        "rate" => Predicate::RateOf { field: name, span },
                        _ => Predicate::InEquation { name, span },
                    }
                };
                Ok((pred, 2))
            }
            _ => Err(self.unexpected(
                "a predicate (`has(..)`, `any(..)`, `rate(..)`, `eq(..)`, `!` or `(`)",
            )),
        }
    }

    /// The argument of `has(...)`: a pattern, with a trailing `^N` meaning "exactly that power".
    fn has_pattern(&mut self) -> PResult<(Expr, Option<u32>)> {
        match self.expr()? {
            Expr::Pow { base, exp, span } => match u32::try_from(exp) {
                Ok(power) if power > 0 => Ok((*base, Some(power))),
                _ => {
                    let diag = Diagnostic::error(span, format!("`has` needs a positive power, found `^{exp}`"))
                        .label("not a positive power")
                        .help("`has(a^2)` matches terms containing exactly a^2; omit the power for any power");
                    Err(self.fail(diag))
                }
            },
            pattern => Ok((pattern, None)),
        }
    }
}
