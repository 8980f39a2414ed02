//! The statements of a spec, one rule each (`model`, `parameter`, `field`, `frame`,
//! `body`, `partials`, `neglect`, `effect`, ...), with the recovery that skips a bad one.

use super::cursor::{Ctx, Fail, PResult, Parser, STATEMENT_KEYWORDS};
use crate::syntax::ast::*;
use crate::syntax::diagnostic::{suggest, Diagnostic};
use crate::syntax::lexer::{Token, TokenKind};

const SUPPORTS: &[&str] = &["clamped", "pinned", "fixed", "free"];
const TARGETS: &[&str] = &[
    "kinematics",
    "partials",
    "all",
    "equation",
    "derived",
    "modes",
];

impl<'s> Parser<'s> {
    /// `spec := item*`
    pub(super) fn spec(&mut self) -> Spec {
        let mut items = Vec::new();
        loop {
            self.skip_newlines();
            if self.at(TokenKind::Eof) {
                break;
            }
            if self.too_many_errors() {
                self.stopped_at = Some(self.peek().span);
                break;
            }
            let before = self.pos;
            match self.item() {
                Ok(item) => items.push(item),
                Err(Fail) => {
                    self.recover(Ctx::Top);
                    if self.pos == before && self.toks[self.pos].kind != TokenKind::Eof {
                        self.pos += 1;
                    }
                }
            }
        }
        Spec { items }
    }

    /// Skips to where parsing can resume: the next line break outside parentheses and
    /// braces, a statement keyword at the start of a line, or (in a block) its `}`.
    fn recover(&mut self, ctx: Ctx) {
        let mut parens = self.error_parens;
        let mut braces = 0u32;
        self.parens = 0;
        self.nesting = 0;
        let mut i = self.pos;
        loop {
            let t = self.toks[i];
            let line_ctx = if braces > 0 { Ctx::Body } else { ctx };
            if self.starts_statement(i, line_ctx) {
                break;
            }
            match t.kind {
                TokenKind::Eof => break,
                TokenKind::Newline if parens == 0 && braces == 0 => {
                    i += 1;
                    break;
                }
                TokenKind::LParen => parens += 1,
                TokenKind::RParen => parens = parens.saturating_sub(1),
                TokenKind::LBrace => braces += 1,
                TokenKind::RBrace if braces > 0 => braces -= 1,
                TokenKind::RBrace if ctx != Ctx::Top => break,
                _ => {}
            }
            i += 1;
        }
        self.pos = i;
    }

    fn item(&mut self) -> PResult<Item> {
        let t = self.peek();
        if t.kind != TokenKind::Ident {
            return Err(self.unexpected("a statement"));
        }
        let word = self.text(t);
        let start = t.span.start;
        let kind = match word {
            "model" => {
                self.bump();
                ItemKind::Model(self.ident("a model name")?)
            }
            "epsilon" => self.epsilon()?,
            "parameter" => self.parameter()?,
            "input" | "coordinate" => self.input_or_coordinate(word)?,
            "domain" => self.domain()?,
            "field" => self.field()?,
            "section" => self.section()?,
            "derivative" => self.derivative()?,
            "let" => self.let_binding()?,
            "frame" => self.frame()?,
            "body" => self.body()?,
            "load" => self.load()?,
            "gravity" => {
                self.bump();
                ItemKind::Gravity(self.expr()?)
            }
            "damping" => self.damping()?,
            "partials" => self.partials()?,
            "neglect" => self.neglect()?,
            "prune" => self.prune()?,
            "solve" => self.solve()?,
            "effect" => self.effect()?,
            "order" => self.order_override()?,
            "residual" => self.residual_order()?,
            "variant" | "dissipative" | "fractional" => self.runtime_statement(word)?,
            _ => return Err(self.unknown_statement(t)),
        };
        let span = self.span_from(start);
        self.end_of_line(word)?;
        Ok(Item { kind, span })
    }

    fn unknown_statement(&mut self, t: Token) -> Fail {
        let word = self.text(t);
        let mut diag =
            Diagnostic::error(t.span, format!("unknown statement `{word}`")).label(format!(
                "expected one of: {}, ...",
                STATEMENT_KEYWORDS[..5].join(", ")
            ));
        let next = self.toks[self.peek_index() + 1];
        diag = if let Some(hint) = suggest(word, STATEMENT_KEYWORDS.iter().copied()) {
            diag.help(format!("did you mean `{hint}`?"))
        } else if next.kind == TokenKind::Eq {
            diag.help(format!(
                "to name a value write `let {word} = ...` or `parameter {word} = ... order N`"
            ))
        } else {
            diag.help(format!(
                "a statement starts with one of: {}",
                STATEMENT_KEYWORDS.join(", ")
            ))
        };
        self.fail(diag)
    }

    /// The statement must end here: a line break, the end of the file or a block's `}`.
    fn end_of_line(&mut self, statement: &str) -> PResult<()> {
        match self.peek().kind {
            TokenKind::Newline => {
                self.bump();
                Ok(())
            }
            TokenKind::Eof => Ok(()),
            TokenKind::RBrace if statement.is_empty() => Ok(()),
            _ if statement.is_empty() => Err(self.unexpected("the end of the line")),
            _ => Err(self.unexpected(&format!("the end of the `{statement}` statement"))),
        }
    }

    /// `'epsilon' '=' NUMBER`
    fn epsilon(&mut self) -> PResult<ItemKind> {
        self.bump();
        self.expect(TokenKind::Eq, "`=`")?;
        let t = self.expect(
            TokenKind::Number,
            "a number (epsilon is a positive literal such as `0.1`)",
        )?;
        Ok(ItemKind::Epsilon(Expr::Number {
            text: self.text(t).to_string(),
            span: t.span,
        }))
    }

    /// `'parameter' IDENT '=' expr 'order' INT [STRING]`
    fn parameter(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("a parameter name")?;
        self.expect(TokenKind::Eq, "`=` and the parameter's value")?;
        let value = self.expr()?;
        let order = self.order_clause("parameter")?;
        let unit = self.opt_unit()?;
        let doc = self.opt_string();
        Ok(ItemKind::Parameter {
            name,
            value,
            order,
            doc,
            unit,
        })
    }

    /// `('input' | 'coordinate') IDENT 'order' INT [STRING]`
    fn input_or_coordinate(&mut self, word: &str) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident(&format!("a name for the {word}"))?;
        let order = self.order_clause(word)?;
        let unit = self.opt_unit()?;
        let doc = self.opt_string();
        Ok(if word == "input" {
            ItemKind::Input {
                name,
                order,
                doc,
                unit,
            }
        } else {
            ItemKind::Coordinate {
                name,
                order,
                doc,
                unit,
            }
        })
    }

    /// `'domain' IDENT 'in' expr '..' expr 'order' INT`
    fn domain(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("the name of the domain coordinate")?;
        self.expect_word("in")?;
        let lo = self.expr()?;
        self.expect(TokenKind::DotDot, "`..` between the ends of the domain")?;
        let hi = self.expr()?;
        let order = self.order_clause("domain")?;
        let unit = self.opt_unit()?;
        Ok(ItemKind::Domain {
            name,
            lo,
            hi,
            order,
            unit,
        })
    }

    /// `'field' IDENT '(' IDENT ')' 'order' INT [support] [STRING]`
    /// | `'field' IDENT '(' IDENT ')' '=' expr [STRING]`
    fn field(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("a field name")?;
        let open = self.expect(
            TokenKind::LParen,
            "`(` and the field's domain coordinate, as in `v(x)`",
        )?;
        let domain = self.ident("the domain coordinate")?;
        self.close_paren(open, "`)`")?;
        if self.at(TokenKind::Eq) {
            self.bump();
            let def = self.expr()?;
            let unit = self.opt_unit()?;
            let doc = self.opt_string();
            return Ok(ItemKind::DerivedField {
                name,
                domain,
                def,
                doc,
                unit,
            });
        }
        let order = self.order_clause("field")?;
        let support = if self.at(TokenKind::Ident) && !self.at_word("unit") {
            Some(self.choice(SUPPORTS)?)
        } else {
            None
        };
        let unit = self.opt_unit()?;
        let doc = self.opt_string();
        Ok(ItemKind::Field {
            name,
            domain,
            order,
            support,
            doc,
            unit,
        })
    }

    /// `'section' IDENT (',' IDENT)* 'order' INT`
    fn section(&mut self) -> PResult<ItemKind> {
        self.bump();
        let mut coords = vec![self.ident("a section coordinate")?];
        while self.at(TokenKind::Comma) {
            self.bump();
            coords.push(self.ident("a section coordinate")?);
        }
        let order = self.order_clause("section")?;
        let unit = self.opt_unit()?;
        Ok(ItemKind::Section {
            coords,
            order,
            unit,
        })
    }

    /// `'derivative' ('time' | 'space') INT`
    fn derivative(&mut self) -> PResult<ItemKind> {
        self.bump();
        let which = self.choice(&["time", "space"])?;
        let shift = self.int("order shift")?;
        Ok(ItemKind::DerivativeRule { which, shift })
    }

    /// `'let' IDENT '=' expr`
    fn let_binding(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("a name")?;
        self.expect(TokenKind::Eq, "`=`")?;
        let value = self.expr()?;
        Ok(ItemKind::Let { name, value })
    }

    /// `'frame' IDENT 'inertial' | 'frame' IDENT '=' IDENT rotation ('then' rotation)*`
    fn frame(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("a frame name")?;
        if self.at_word("inertial") {
            self.bump();
            return Ok(ItemKind::FrameInertial(name));
        }
        if !self.at(TokenKind::Eq) {
            let hint = self.at(TokenKind::Ident)
                && suggest(self.text(self.peek()), ["inertial"]).is_some();
            return Err(self.unexpected_then(
                "`inertial` or `= PARENT rotate ANGLE about AXIS`",
                |d| {
                    if hint {
                        d.help("did you mean `inertial`?")
                    } else {
                        d
                    }
                },
            ));
        }
        self.bump();
        let parent_start = self.peek().span.start;
        let mut parent = Expr::Symbol(self.ident("the parent frame")?);
        if self.at(TokenKind::At) {
            self.bump();
            let (point, _) = self.primary()?;
            parent = Expr::At {
                base: Box::new(parent),
                point: Box::new(point),
                span: self.span_from(parent_start),
            };
        }
        let mut rotations = vec![self.rotation()?];
        while self.at_word("then") {
            self.bump();
            rotations.push(self.rotation()?);
        }
        Ok(ItemKind::Frame {
            name,
            parent,
            rotations,
        })
    }

    /// `rotation := 'rotate' expr 'about' ('1' | '2' | '3')`
    fn rotation(&mut self) -> PResult<Rotation> {
        let start = self.expect_word("rotate")?.span.start;
        let angle = self.expr()?;
        self.expect_word("about")?;
        let t = self.peek();
        let axis = match (t.kind, self.text(t)) {
            (TokenKind::Number, "1") => 1,
            (TokenKind::Number, "2") => 2,
            (TokenKind::Number, "3") => 3,
            _ => return Err(self.unexpected("a rotation axis `1`, `2` or `3`")),
        };
        self.bump();
        Ok(Rotation {
            angle,
            axis,
            span: self.span_from(start),
        })
    }

    /// `'body' IDENT 'rigid' '{' prop* '}' | 'body' IDENT 'beam' 'over' IDENT '{' prop* '}'`
    fn body(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("a body name")?;
        let kind = match self.choice(&["rigid", "beam"])?.name.as_str() {
            "rigid" => BodyKind::Rigid,
            _ => {
                self.expect_word("over")?;
                BodyKind::Beam {
                    domain: self.ident("the beam's domain coordinate")?,
                }
            }
        };
        let owner = format!("body `{}`", name.name);
        let props = self.block(Ctx::Body, &owner, Self::prop)?;
        Ok(ItemKind::Body { name, kind, props })
    }

    /// `'{' line* '}'` with one `line` per line; a bad line is skipped and the block goes on.
    fn block<T>(
        &mut self,
        ctx: Ctx,
        owner: &str,
        line: fn(&mut Self) -> PResult<T>,
    ) -> PResult<Vec<T>> {
        let open = self.expect(TokenKind::LBrace, "`{`")?;
        let mut out = Vec::new();
        loop {
            self.skip_newlines();
            if self.too_many_errors() {
                return Err(Fail);
            }
            let i = self.peek_index();
            let t = self.toks[i];
            if t.kind == TokenKind::RBrace {
                self.bump();
                return Ok(out);
            }
            if t.kind == TokenKind::Eof || self.starts_statement(i, ctx) {
                let (span, label) = if t.kind == TokenKind::Eof {
                    (
                        Span::new(self.prev_end, self.prev_end),
                        "expected `}` before the end of the file".to_string(),
                    )
                } else {
                    (
                        t.span,
                        format!("expected `}}` before this `{}` statement", self.text(t)),
                    )
                };
                let diag = Diagnostic::error(span, format!("unclosed `{{` of {owner}"))
                    .label(label)
                    .note(open.span, "the block opens here");
                return Err(self.fail(diag));
            }
            let before = self.pos;
            match line(self).and_then(|x| self.end_of_line("").map(|()| x)) {
                Ok(x) => out.push(x),
                Err(Fail) => {
                    self.recover(ctx);
                    if self.pos == before && self.toks[self.pos].kind != TokenKind::Eof {
                        self.pos += 1;
                    }
                }
            }
        }
    }

    /// `prop := IDENT expr ['=' expr] ['in' expr]`
    fn prop(&mut self) -> PResult<Prop> {
        let key = self.ident("a property name (`frame`, `mass`, `position`, ...) or `}`")?;
        let start = key.span.start;
        let value = self.expr()?;
        let rhs = if self.at(TokenKind::Eq) {
            self.bump();
            Some(self.expr()?)
        } else {
            None
        };
        let frame = if self.at_word("in") {
            self.bump();
            Some(self.expr()?)
        } else {
            None
        };
        Ok(Prop {
            key,
            value,
            rhs,
            frame,
            span: self.span_from(start),
        })
    }

    /// `'load' IDENT ('force' | 'torque') expr`
    fn load(&mut self) -> PResult<ItemKind> {
        self.bump();
        let body = self.ident("the body the load acts on")?;
        let what = self.choice(&["force", "torque"])?;
        let value = self.expr()?;
        Ok(ItemKind::Load { body, what, value })
    }

    /// `'damping' IDENT '->' expr`
    fn damping(&mut self) -> PResult<ItemKind> {
        self.bump();
        let modulus = self.ident("the modulus being damped")?;
        self.expect(TokenKind::Arrow, "`->` and the damped operator")?;
        let replacement = self.expr()?;
        Ok(ItemKind::Damping {
            modulus,
            replacement,
        })
    }

    /// `'partials' '{' row* '}'`
    fn partials(&mut self) -> PResult<ItemKind> {
        self.bump();
        let rows = self.block(Ctx::Partials, "`partials`", Self::row)?;
        Ok(ItemKind::Partials(rows))
    }

    /// `row := expr ':' entry (',' entry)*`
    fn row(&mut self) -> PResult<PartialRow> {
        let start = self.peek().span.start;
        let coord = self.expr()?;
        self.expect(TokenKind::Colon, "`:` after the coordinate")?;
        let mut entries = vec![self.entry()?];
        while self.at(TokenKind::Comma) {
            let comma = self.bump();
            let i = self.peek_index();
            // `..., payload.v = r3,` at the end of a row joins the next row to it.
            if self.toks[i - 1].kind == TokenKind::Continuation
                && self
                    .toks
                    .get(i + 1)
                    .is_some_and(|t| t.kind == TokenKind::Colon)
            {
                let diag = Diagnostic::error(
                    comma.span,
                    "a `,` at the end of a row continues the row on the next line",
                )
                .label("remove this `,`")
                .note(self.toks[i].span, "this line starts the next row");
                return Err(self.fail(diag));
            }
            entries.push(self.entry()?);
        }
        Ok(PartialRow {
            coord,
            entries,
            span: self.span_from(start),
        })
    }

    /// `entry := IDENT '.' ('v' | 'omega') '=' expr`
    fn entry(&mut self) -> PResult<PartialEntry> {
        let body = self.ident("a body name, as in `link.v = ...`")?;
        let start = body.span.start;
        self.expect(TokenKind::Dot, "`.v` or `.omega` after the body")?;
        let which = self.choice(&["v", "omega"])?;
        self.expect(TokenKind::Eq, "`=`")?;
        let value = self.expr()?;
        Ok(PartialEntry {
            body,
            which,
            value,
            span: self.span_from(start),
        })
    }

    /// `'neglect' expr ['in' target] STRING`
    fn neglect(&mut self) -> PResult<ItemKind> {
        self.bump();
        let pattern = self.expr()?;
        let target = if self.at_word("in") {
            self.bump();
            Some(self.target()?)
        } else {
            None
        };
        let reason = self.reason("neglect")?;
        Ok(ItemKind::Neglect {
            pattern,
            target,
            reason,
        })
    }

    /// `target := 'kinematics' | 'partials' | 'all' | 'modes' | 'equation' expr | 'derived' IDENT`
    fn target(&mut self) -> PResult<Target> {
        let kind = self.choice(TARGETS)?;
        let start = kind.span.start;
        let name = match kind.name.as_str() {
            "equation" => Some(self.expr()?),
            "derived" => Some(Expr::Symbol(self.ident("the name of a derived field")?)),
            _ => None,
        };
        Ok(Target {
            kind,
            name,
            span: self.span_from(start),
        })
    }

    /// `'prune' target 'drop' INT`
    fn prune(&mut self) -> PResult<ItemKind> {
        self.bump();
        let target = self.target()?;
        self.expect_word("drop")?;
        let drop = self.int("number of orders to drop")?;
        Ok(ItemKind::Prune { target, drop })
    }

    /// `'solve' IDENT 'for' IDENT [STRING]`
    fn solve(&mut self) -> PResult<ItemKind> {
        self.bump();
        let field = self.ident("the field to eliminate")?;
        self.expect_word("for")?;
        let unknown = self.ident("the derived field to solve for")?;
        let reason = self.opt_string();
        Ok(ItemKind::Solve {
            field,
            unknown,
            reason,
        })
    }

    /// `'effect' IDENT '=' pred ['carries' IDENT (',' IDENT)*] [STRING]`
    fn effect(&mut self) -> PResult<ItemKind> {
        self.bump();
        let name = self.ident("an effect name")?;
        self.expect(TokenKind::Eq, "`=` and a predicate")?;
        let predicate = self.pred()?.0;
        let mut carries = Vec::new();
        if self.at_word("carries") {
            self.bump();
            carries.push(self.ident("a coordinate")?);
            while self.at(TokenKind::Comma) {
                self.bump();
                carries.push(self.ident("a coordinate")?);
            }
        }
        let doc = self.opt_string();
        Ok(ItemKind::Effect {
            name,
            predicate,
            carries,
            doc,
        })
    }

    /// What the runtime needs and the equations do not say:
    /// `variant FIELD = N, ...` (a mode-count combination to compile),
    /// `dissipative EFFECT, ...` (effects whose power the energy balance integrates),
    /// `fractional EFFECT` (the effect that carries the fractional damping).
    fn runtime_statement(&mut self, word: &str) -> PResult<ItemKind> {
        self.bump();
        if word == "variant" {
            let mut modes = Vec::new();
            loop {
                let field = self.ident("a field name")?;
                self.expect(TokenKind::Eq, "`=` and a mode count")?;
                modes.push((field, self.int("mode count")?));
                if !self.at(TokenKind::Comma) {
                    break;
                }
                self.bump();
            }
            return Ok(ItemKind::Variant(modes));
        }
        let mut effects = vec![self.ident("an effect name")?];
        if word == "fractional" {
            return Ok(ItemKind::Fractional(effects.remove(0)));
        }
        while self.at(TokenKind::Comma) {
            self.bump();
            effects.push(self.ident("an effect name")?);
        }
        Ok(ItemKind::Dissipative(effects))
    }

    /// `'residual' 'order' INT STRING`
    fn residual_order(&mut self) -> PResult<ItemKind> {
        self.bump();
        self.expect_word("order")?;
        let order = self.int("residual order")?;
        let reason = self.reason("residual order")?;
        Ok(ItemKind::ResidualOrder { order, reason })
    }

    /// `'order' expr '=' INT STRING`
    fn order_override(&mut self) -> PResult<ItemKind> {
        self.bump();
        let atom = self.expr()?;
        self.expect(TokenKind::Eq, "`=` and the order")?;
        let order = self.int("order")?;
        let reason = self.reason("order")?;
        Ok(ItemKind::OrderOverride {
            atom,
            order,
            reason,
        })
    }
}
