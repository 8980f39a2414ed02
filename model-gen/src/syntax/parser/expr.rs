//! Expressions: sums, products, integer powers, primes and `@`, calls and tuples, each
//! rule returning its tree's depth so that no tree passes `MAX_DEPTH`; the diagnostics
//! of these recursive rules are built out of line to keep their stack frames small.

use super::cursor::{Fail, PResult, Parser};
use crate::syntax::ast::*;
use crate::syntax::diagnostic::Diagnostic;
use crate::syntax::lexer::TokenKind;

impl<'s> Parser<'s> {
    pub(super) fn expr(&mut self) -> PResult<Expr> {
        Ok(self.expr_d()?.0)
    }

    /// `expr := ['-'] term (('+' | '-') term)*`; returns the tree depth alongside.
    fn expr_d(&mut self) -> PResult<(Expr, u32)> {
        self.enter()?;
        let start = self.peek().span.start;
        let (lhs, depth) = if self.at(TokenKind::Minus) {
            self.bump();
            let (inner, d) = self.term()?;
            let d = self.deeper(d, start)?;
            (
                Expr::Neg {
                    inner: Box::new(inner),
                    span: self.span_from(start),
                },
                d,
            )
        } else {
            self.term()?
        };
        let additive = |k: &TokenKind| match k {
            TokenKind::Plus => Some(BinOp::Add),
            TokenKind::Minus => Some(BinOp::Sub),
            _ => None,
        };
        let folded = self.fold_left(start, lhs, depth, additive, Self::term)?;
        self.leave();
        Ok(folded)
    }

    /// `lhs (op next)*`, left-associative: the loop of every binary precedence level.
    fn fold_left(
        &mut self,
        start: usize,
        mut lhs: Expr,
        mut depth: u32,
        op_of: impl Fn(&TokenKind) -> Option<BinOp>,
        next: fn(&mut Self) -> PResult<(Expr, u32)>,
    ) -> PResult<(Expr, u32)> {
        while let Some(op) = op_of(&self.peek().kind) {
            self.bump();
            let (rhs, rd) = next(self)?;
            depth = self.deeper(depth.max(rd), start)?;
            lhs = Expr::Binary {
                op,
                lhs: Box::new(lhs),
                rhs: Box::new(rhs),
                span: self.span_from(start),
            };
        }
        Ok((lhs, depth))
    }

    /// `term := power (('*' | '/') power)*`
    fn term(&mut self) -> PResult<(Expr, u32)> {
        let start = self.peek().span.start;
        let (lhs, depth) = self.power()?;
        let multiplicative = |k: &TokenKind| match k {
            TokenKind::Star => Some(BinOp::Mul),
            TokenKind::Slash => Some(BinOp::Div),
            _ => None,
        };
        self.fold_left(start, lhs, depth, multiplicative, Self::power)
    }

    /// `power := postfix ['^' INT]`
    fn power(&mut self) -> PResult<(Expr, u32)> {
        let start = self.peek().span.start;
        let (base, depth) = self.postfix()?;
        if !self.at(TokenKind::Caret) {
            return Ok((base, depth));
        }
        self.bump();
        if !matches!(
            self.peek().kind,
            TokenKind::Number | TokenKind::Minus | TokenKind::Plus | TokenKind::Error
        ) {
            return Err(self.symbolic_exponent());
        }
        let exp = self.int("exponent")?.value;
        let depth = self.deeper(depth, start)?;
        let pow = Expr::Pow {
            base: Box::new(base),
            exp,
            span: self.span_from(start),
        };
        match self.peek().kind {
            TokenKind::Caret => Err(self.power_of_power()),
            TokenKind::Prime => Err(self.bad_prime("a power", "(a^2)'")),
            _ => Ok((pow, depth)),
        }
    }

    /// `postfix := primary "'"* ['@' primary]`
    fn postfix(&mut self) -> PResult<(Expr, u32)> {
        let start = self.peek().span.start;
        let (mut e, mut depth) = self.primary()?;
        if self.at(TokenKind::Prime) {
            if self.prev.map(|p| self.toks[p].kind) == Some(TokenKind::Number) {
                return Err(self.bad_prime("a number", "v'"));
            }
            if self.peek().span.start != self.prev_end {
                return Err(self.spaced_prime());
            }
            let mut count = 0u32;
            while self.at(TokenKind::Prime) && self.peek().span.start == self.prev_end {
                self.bump();
                count = count.saturating_add(1);
            }
            depth = self.deeper(depth, start)?;
            e = Expr::Prime {
                base: Box::new(e),
                count,
                span: self.span_from(start),
            };
        }
        if self.at(TokenKind::At) {
            self.bump();
            let (point, pd) = self.primary()?;
            depth = self.deeper(depth.max(pd), start)?;
            e = Expr::At {
                base: Box::new(e),
                point: Box::new(point),
                span: self.span_from(start),
            };
            if self.at(TokenKind::Prime) {
                return Err(self.bad_prime("a point evaluation `@`", "v'@L"));
            }
        }
        Ok((e, depth))
    }

    /// `primary := NUMBER | IDENT | IDENT '(' expr (',' expr)* ')' | '(' expr (',' expr)* ')'`
    pub(super) fn primary(&mut self) -> PResult<(Expr, u32)> {
        let t = self.peek();
        match t.kind {
            TokenKind::Number => {
                self.bump();
                Ok((
                    Expr::Number {
                        text: self.text(t).to_string(),
                        span: t.span,
                    },
                    1,
                ))
            }
            TokenKind::Ident if self.abandons_continuation() => {
                Err(self.unexpected("an expression"))
            }
            TokenKind::Ident => {
                let func = self.ident("a name")?;
                if self.at(TokenKind::LParen) {
                    self.call(func)
                } else {
                    Ok((Expr::Symbol(func), 1))
                }
            }
            TokenKind::LParen => self.group(),
            TokenKind::Prime => Err(self.prime_without_base()),
            TokenKind::Minus => Err(self.inner_minus()),
            _ => Err(self.expected_expression()),
        }
    }

    /// `IDENT '(' expr (',' expr)* ')'`
    fn call(&mut self, func: Ident) -> PResult<(Expr, u32)> {
        let start = func.span.start;
        let open = self.open_paren()?;
        let (args, depth) = self.expr_list(Some(&func.name))?;
        self.close(open, "`,` or `)`")?;
        let depth = self.deeper(depth, start)?;
        Ok((
            Expr::Call {
                func,
                args,
                span: self.span_from(start),
            },
            depth,
        ))
    }

    /// `'(' expr (',' expr)* ')'`: a parenthesised expression or a tuple.
    fn group(&mut self) -> PResult<(Expr, u32)> {
        let open = self.open_paren()?;
        let (mut items, depth) = self.expr_list(None)?;
        self.close(open, "`,` or `)`")?;
        if items.len() == 1 {
            return Ok((items.remove(0), depth));
        }
        let depth = self.deeper(depth, open.span.start)?;
        Ok((
            Expr::Tuple {
                items,
                span: self.span_from(open.span.start),
            },
            depth,
        ))
    }

    /// `expr (',' expr)*` inside parentheses (of a call of `func`, if given); returns the
    /// deepest item's depth.
    fn expr_list(&mut self, func: Option<&str>) -> PResult<(Vec<Expr>, u32)> {
        let mut items = Vec::new();
        let mut depth = 0;
        loop {
            if self.at(TokenKind::RParen) {
                return Err(self.missing_list_item(func, items.is_empty()));
            }
            let (e, d) = self.expr_d()?;
            items.push(e);
            depth = depth.max(d);
            if !self.at(TokenKind::Comma) {
                return Ok((items, depth));
            }
            self.bump();
        }
    }

    // Error builders of the expression rules live out of line: those rules recurse, and
    // their stack frames stay small only if the diagnostics are built elsewhere.

    #[cold]
    #[inline(never)]
    fn symbolic_exponent(&mut self) -> Fail {
        let t = self.peek();
        let found = self.describe(t);
        let diag = Diagnostic::error(
            self.blame(t),
            format!("the exponent must be an integer literal, found {found}"),
        )
        .label("expected an integer such as `2` or `-1`")
        .help("powers are exact integer powers; write other functions out explicitly");
        self.fail(diag)
    }

    #[cold]
    #[inline(never)]
    fn power_of_power(&mut self) -> Fail {
        let diag = Diagnostic::error(self.peek().span, "a power of a power needs parentheses")
            .label("second `^`")
            .help("write `(a^2)^3` or the single power `a^6`");
        self.fail(diag)
    }

    #[cold]
    #[inline(never)]
    fn bad_prime(&mut self, after: &str, instead: &str) -> Fail {
        let diag = Diagnostic::error(
            self.peek().span,
            format!("`'` after {after} cannot be a derivative"),
        )
        .label("unexpected `'`")
        .help(format!(
            "a prime follows a name or `)` directly; write `{instead}`"
        ));
        self.fail(diag)
    }

    #[cold]
    #[inline(never)]
    fn spaced_prime(&mut self) -> Fail {
        let diag = Diagnostic::error(
            self.peek().span,
            "a prime `'` must directly follow what it differentiates",
        )
        .label("remove the space before this `'`");
        self.fail(diag)
    }

    #[cold]
    #[inline(never)]
    fn prime_without_base(&mut self) -> Fail {
        let diag = Diagnostic::error(
            self.peek().span,
            "`'` must follow the name it differentiates, as in `v'`",
        )
        .label("nothing to differentiate")
        .help("strings are written with double quotes: \"...\"");
        self.fail(diag)
    }

    #[cold]
    #[inline(never)]
    fn inner_minus(&mut self) -> Fail {
        let diag = Diagnostic::error(self.peek().span, "a minus sign here needs parentheses")
            .label("unexpected `-`")
            .help("a unary minus may only start an expression: write `a*(-b)` or `a - b`");
        self.fail(diag)
    }

    #[cold]
    #[inline(never)]
    fn expected_expression(&mut self) -> Fail {
        let expected = match self.prev {
            Some(p) => format!("an expression after `{}`", self.text(self.toks[p])),
            None => "an expression".into(),
        };
        self.unexpected(&expected)
    }

    #[cold]
    #[inline(never)]
    fn missing_list_item(&mut self, func: Option<&str>, first: bool) -> Fail {
        let what = match func {
            Some(f) => format!("an argument of `{f}`"),
            None => "an expression".into(),
        };
        let help = match (first, func) {
            (true, None) => "empty parentheses `()` are not an expression",
            (true, Some(_)) => "every builtin takes at least one argument",
            (false, _) => "remove the trailing `,`",
        };
        self.unexpected_then(&what, |d| d.help(help))
    }
}
