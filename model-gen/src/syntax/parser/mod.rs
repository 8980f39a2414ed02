//! Recursive-descent parser for `.kane` specs: one function per grammar rule of
//! docs/spec-language.md.
//!
//! Errors do not stop the parse: the statement is abandoned, the parser skips to the next
//! statement (or, inside a `body`/`partials` block, the next line) and goes on, so one run
//! reports every mistake (up to [`MAX_ERRORS`]). Nesting is limited ([`MAX_NESTING`],
//! [`MAX_DEPTH`]) so that no input can overflow the stack, here or in later stages that
//! recurse over the AST.
//!
//! One file per part of the grammar, each an `impl Parser` block on `cursor` (the
//! token stream, the error and recovery machinery, the nesting limits): `statements`,
//! `clauses` (the small pieces statements share), `expr` and `predicate`.

use crate::syntax::ast::{Expr, Span, Spec};
use crate::syntax::diagnostic::{Diagnostic, Severity};
use crate::syntax::lexer::{lex, TokenKind};

mod clauses;
mod cursor;
mod expr;
mod predicate;
mod statements;

use cursor::Parser;
pub use cursor::{MAX_DEPTH, MAX_ERRORS, MAX_NESTING, STATEMENT_KEYWORDS};

/// Parses a whole spec. On failure returns every error found (sorted by position, at most
/// [`MAX_ERRORS`] plus a closing note).
pub fn parse(source: &str) -> Result<Spec, Vec<Diagnostic>> {
    let (tokens, lex_errors) = lex(source);
    let mut parser = Parser::new(source, tokens);
    let spec = parser.spec();
    finish(spec, lex_errors, parser.diags, parser.stopped_at)
}

/// Parses a single expression (e.g. a command-line query such as `v'@L`).
pub fn parse_expr(source: &str) -> Result<Expr, Vec<Diagnostic>> {
    let (tokens, lex_errors) = lex(source);
    let mut parser = Parser::new(source, tokens);
    let expr = parser.expr().and_then(|e| {
        parser.skip_newlines();
        if parser.at(TokenKind::Eof) {
            Ok(e)
        } else {
            Err(parser.unexpected("the end of the expression"))
        }
    });
    let expr = expr.unwrap_or(Expr::Number {
        text: String::new(),
        span: Span::default(),
    });
    finish(expr, lex_errors, parser.diags, None)
}

/// Merges lexer and parser errors in source order; `stopped_at` is where the parser gave
/// up because of too many errors.
fn finish<T>(
    value: T,
    mut diags: Vec<Diagnostic>,
    parse_errors: Vec<Diagnostic>,
    stopped_at: Option<Span>,
) -> Result<T, Vec<Diagnostic>> {
    if diags.is_empty() && parse_errors.is_empty() {
        return Ok(value);
    }
    diags.extend(parse_errors);
    diags.sort_by_key(|d| d.span.start);
    if diags.len() > MAX_ERRORS || stopped_at.is_some() {
        let at = diags
            .get(MAX_ERRORS)
            .map(|d| d.span)
            .or(stopped_at)
            .unwrap_or_default();
        diags.truncate(MAX_ERRORS);
        diags.push(Diagnostic::new(
            Severity::Note,
            at,
            format!("too many errors; stopped after the first {MAX_ERRORS}"),
        ));
    }
    Err(diags)
}
