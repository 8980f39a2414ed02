//! The small pieces several statements share: an `order` clause, an integer, a unit,
//! a doc string and a required reason.

use super::cursor::{PResult, Parser};
use crate::syntax::ast::*;
use crate::syntax::diagnostic::{suggest, Diagnostic};
use crate::syntax::lexer::{string_value, TokenKind};

/// Largest integer (order, drop, shift, exponent) accepted: epsilon^1000 is far below any
/// precision, and orders are summed over products of atoms in i32, which must not overflow.
const MAX_INT: i64 = 1000;

impl<'s> Parser<'s> {
    /// `'order' INT`, with a dedicated message when it is missing.
    pub(super) fn order_clause(&mut self, what: &str) -> PResult<Order> {
        if self.at_word("order") {
            self.bump();
            return self.int("order");
        }
        let t = self.peek();
        if t.kind == TokenKind::Error {
            return Err(self.silent_fail());
        }
        let found = self.describe(t);
        let extra = if what == "field" {
            " (or `= EXPR` for a derived field)"
        } else {
            ""
        };
        let mut diag = Diagnostic::error(self.blame(t), format!("missing `order`: expected `order N` here, found {found}"))
            .label("expected `order N`")
            .help(format!(
                "every {what} needs an order of magnitude{extra}: `order N` means size epsilon^N, e.g. `order 0`"
            ));
        if t.kind == TokenKind::Ident && suggest(self.text(t), ["order"]).is_some() {
            diag.help = Some("did you mean `order`?".into());
        }
        Err(self.fail(diag))
    }

    /// `INT := ['-' | '+'] digits`
    pub(super) fn int(&mut self, what: &str) -> PResult<Order> {
        let start = self.peek().span.start;
        let negative = match self.peek().kind {
            TokenKind::Minus => {
                self.bump();
                true
            }
            TokenKind::Plus => {
                self.bump();
                false
            }
            _ => false,
        };
        let t = self.peek();
        if t.kind != TokenKind::Number {
            return Err(self.unexpected(&format!("an integer {what}")));
        }
        let text = self.text(t);
        if text.contains(['.', 'e', 'E']) {
            let diag = Diagnostic::error(
                t.span,
                format!("the {what} must be an integer, found `{text}`"),
            )
            .label("not an integer");
            return Err(self.fail(diag));
        }
        self.bump();
        let span = self.span_from(start);
        let magnitude: Option<i64> = text.parse().ok();
        match magnitude
            .filter(|m| *m <= MAX_INT)
            .map(|m| if negative { -m } else { m })
            .and_then(|v| i32::try_from(v).ok())
        {
            Some(value) => Ok(Order { value, span }),
            None => Err(self.fail(
                Diagnostic::error(span, format!("the {what} `{text}` is out of range"))
                    .label(format!("too large: at most {MAX_INT}")),
            )),
        }
    }

    /// `['unit' STRING]` on a declaration; the string is read by `units::check`.
    pub(super) fn opt_unit(&mut self) -> PResult<Option<UnitText>> {
        if !self.at_word("unit") {
            return Ok(None);
        }
        self.bump();
        let t = self.expect(
            TokenKind::Str,
            "the unit as a string, e.g. `unit \"N/m^2\"`",
        )?;
        Ok(Some(UnitText {
            text: string_value(self.text(t)),
            span: t.span,
        }))
    }

    pub(super) fn opt_string(&mut self) -> Option<String> {
        if self.at(TokenKind::Str) {
            let t = self.bump();
            Some(string_value(self.text(t)))
        } else {
            None
        }
    }

    /// A required "reason" string: modelling decisions must say why.
    pub(super) fn reason(&mut self, statement: &str) -> PResult<String> {
        if let Some(s) = self.opt_string() {
            return Ok(s);
        }
        let t = self.peek();
        if t.kind == TokenKind::Error {
            return Err(self.silent_fail());
        }
        let found = self.describe(t);
        let diag = Diagnostic::error(
            self.blame(t),
            format!("missing reason: expected a string, found {found}"),
        )
        .label("expected a \"reason\"")
        .help(format!(
            "every `{statement}` statement records why, e.g. `\"small compared to x\"`"
        ));
        Err(self.fail(diag))
    }
}
