//! The parser's state and the machinery every rule uses: the token stream (peek, bump,
//! expect), the diagnostics and how a rule gives up on a statement (`Fail`), and the
//! limits that keep any input from overflowing the stack.

use crate::syntax::ast::{Ident, Span};
use crate::syntax::diagnostic::{suggest, Diagnostic};
use crate::syntax::lexer::{Token, TokenKind};

/// Deepest expression or predicate tree accepted (operators, calls, parentheses), so that
/// later stages can recurse over any tree this parser returns.
pub const MAX_DEPTH: u32 = 200;
/// Deepest nesting of parentheses, calls and `!` accepted. The rules recurse once per
/// level, about 10 KB of stack per level in a debug build (2 KB optimised), so this keeps
/// the parser well inside a 2 MB test thread.
pub const MAX_NESTING: u32 = 100;
/// Errors reported before giving up.
pub const MAX_ERRORS: usize = 20;

/// The first word of every statement; public so that the fuzz tests draw from the same list.
pub const STATEMENT_KEYWORDS: &[&str] = &[
    "model",
    "epsilon",
    "parameter",
    "input",
    "coordinate",
    "domain",
    "field",
    "section",
    "derivative",
    "let",
    "frame",
    "body",
    "load",
    "gravity",
    "damping",
    "partials",
    "neglect",
    "prune",
    "solve",
    "effect",
    "order",
    "variant",
    "dissipative",
    "fractional",
    "residual",
];

/// The statement was abandoned; its diagnostic has been recorded.
pub(super) struct Fail;
pub(super) type PResult<T> = Result<T, Fail>;

/// Where the parser is, for recovery and for telling a new statement from a block line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Ctx {
    Top,
    Body,
    Partials,
}

pub(super) struct Parser<'s> {
    pub(super) src: &'s str,
    pub(super) toks: Vec<Token>,
    /// Index of the next unconsumed token.
    pub(super) pos: usize,
    /// Index and end of the last consumed token ("expected ... after `=`").
    pub(super) prev: Option<usize>,
    pub(super) prev_end: usize,
    /// Open parentheses: inside them line breaks do not end the statement.
    pub(super) parens: u32,
    /// Recursion depth of expression and predicate rules.
    pub(super) nesting: u32,
    /// `parens` when the last error was raised, for recovery.
    pub(super) error_parens: u32,
    pub(super) diags: Vec<Diagnostic>,
    /// Where parsing stopped early because of too many errors.
    pub(super) stopped_at: Option<Span>,
}

impl<'s> Parser<'s> {
    pub(super) fn new(src: &'s str, toks: Vec<Token>) -> Self {
        Parser {
            src,
            toks,
            pos: 0,
            prev: None,
            prev_end: 0,
            parens: 0,
            nesting: 0,
            error_parens: 0,
            diags: Vec::new(),
            stopped_at: None,
        }
    }

    // ---- Token access ------------------------------------------------------------------

    /// Index of the next significant token: continuations are skipped, and so are line
    /// breaks inside parentheses. `Eof` is last, so this always stops.
    pub(super) fn peek_index(&self) -> usize {
        let mut i = self.pos;
        loop {
            match self.toks[i].kind {
                TokenKind::Continuation => i += 1,
                TokenKind::Newline if self.parens > 0 => i += 1,
                _ => return i,
            }
        }
    }

    pub(super) fn peek(&self) -> Token {
        self.toks[self.peek_index()]
    }

    pub(super) fn at(&self, kind: TokenKind) -> bool {
        self.peek().kind == kind
    }

    pub(super) fn at_word(&self, word: &str) -> bool {
        let t = self.peek();
        t.kind == TokenKind::Ident && t.text(self.src) == word
    }

    pub(super) fn bump(&mut self) -> Token {
        let i = self.peek_index();
        let t = self.toks[i];
        if t.kind != TokenKind::Eof {
            self.pos = i + 1;
        }
        // A consumed line break is not "the previous token" of the next line's errors.
        if t.kind != TokenKind::Newline {
            self.prev = Some(i);
            self.prev_end = t.span.end;
        }
        t
    }

    pub(super) fn text(&self, t: Token) -> &'s str {
        t.text(self.src)
    }

    pub(super) fn skip_newlines(&mut self) {
        while matches!(
            self.toks[self.pos].kind,
            TokenKind::Newline | TokenKind::Continuation
        ) {
            self.pos += 1;
        }
    }

    /// A statement keyword at the start of a line (not a partials row `order: ...`, and in a
    /// body block `frame` is a property).
    pub(super) fn starts_statement(&self, i: usize, ctx: Ctx) -> bool {
        let t = self.toks[i];
        let word = t.text(self.src);
        t.kind == TokenKind::Ident
            && STATEMENT_KEYWORDS.contains(&word)
            && (i == 0
                || matches!(
                    self.toks[i - 1].kind,
                    TokenKind::Newline | TokenKind::Continuation
                ))
            && !matches!(self.toks.get(i + 1), Some(n) if n.kind == TokenKind::Colon)
            && !(ctx == Ctx::Body && word == "frame")
    }

    /// The next token is a statement keyword at column 1 of a line that continues the
    /// previous one (`let a = b +` then `let c = 1`): the expression was left unfinished.
    /// Keywords are valid names, but a continuation line is indented in practice.
    pub(super) fn abandons_continuation(&self) -> bool {
        let i = self.peek_index();
        let start = self.toks[i].span.start;
        i > 0
            && self.toks[i - 1].kind == TokenKind::Continuation
            && (start == 0 || self.src.as_bytes()[start - 1] == b'\n')
            && self.starts_statement(i, Ctx::Top)
    }

    pub(super) fn too_many_errors(&self) -> bool {
        self.diags.len() >= MAX_ERRORS
    }

    // ---- Errors ------------------------------------------------------------------------

    pub(super) fn fail(&mut self, diag: Diagnostic) -> Fail {
        self.diags.push(diag);
        self.error_parens = self.parens;
        Fail
    }

    /// A token the lexer already reported: abandon the statement without a second message.
    pub(super) fn silent_fail(&mut self) -> Fail {
        self.error_parens = self.parens;
        Fail
    }

    pub(super) fn describe(&self, t: Token) -> String {
        use TokenKind::*;
        match t.kind {
            Ident => format!("`{}`", self.text(t)),
            Number => format!("number `{}`", self.text(t)),
            Str => "a string".into(),
            Newline | Continuation => "end of line".into(),
            Eof => "end of file".into(),
            Error => "invalid text".into(),
            _ => format!("`{}`", self.text(t)),
        }
    }

    /// Span to blame for a missing piece: the token found, or just after the previous token
    /// when what was found is the end of the line (the caret then sits where text is missing).
    pub(super) fn blame(&self, t: Token) -> Span {
        match t.kind {
            TokenKind::Newline | TokenKind::Eof | TokenKind::Continuation => {
                Span::new(self.prev_end, self.prev_end)
            }
            _ => t.span,
        }
    }

    /// "expected {expected}, found X", with the special cases that deserve their own words.
    pub(super) fn unexpected(&mut self, expected: &str) -> Fail {
        self.unexpected_then(expected, |d| d)
    }

    /// [`Self::unexpected`], with `amend` adding context (help, notes) to the message.
    pub(super) fn unexpected_then(
        &mut self,
        expected: &str,
        amend: impl FnOnce(Diagnostic) -> Diagnostic,
    ) -> Fail {
        match self.unexpected_diag(expected) {
            Some(diag) => self.fail(amend(diag)),
            None => self.silent_fail(),
        }
    }

    /// None when the token found is one the lexer already reported.
    pub(super) fn unexpected_diag(&self, expected: &str) -> Option<Diagnostic> {
        let i = self.peek_index();
        let t = self.toks[i];
        if t.kind == TokenKind::Error {
            return None;
        }
        // `a = b +` and the next line is a statement: the expression was left unfinished.
        if i > 0
            && self.toks[i - 1].kind == TokenKind::Continuation
            && self.starts_statement(i, Ctx::Top)
        {
            if let Some(p) = self.prev {
                let op = self.toks[p];
                let diag = Diagnostic::error(
                    Span::new(op.span.end, op.span.end),
                    format!("expected {expected} after `{}`, found the end of the line", self.text(op)),
                )
                .label(format!("expected {expected}"))
                .note(
                    t.span,
                    format!("a line ending in `{}` continues on the next line, which starts a `{}` statement", self.text(op), self.text(t)),
                );
                return Some(diag);
            }
        }
        let found = self.describe(t);
        let mut diag =
            Diagnostic::error(self.blame(t), format!("expected {expected}, found {found}"))
                .label(format!("expected {expected}"));
        match t.kind {
            TokenKind::RParen if self.parens == 0 => diag = diag.help("this `)` has no matching `(`"),
            TokenKind::RBrace if self.parens == 0 => diag = diag.help("this `}` has no matching `{`"),
            TokenKind::Prime => {
                diag = diag.help("`'` is a space derivative: it follows a name or `)` directly, as in `v'` or `(v*w)'`")
            }
            _ => {}
        }
        Some(diag)
    }

    pub(super) fn ident(&mut self, what: &str) -> PResult<Ident> {
        if self.at(TokenKind::Ident) {
            let t = self.bump();
            Ok(Ident {
                name: self.text(t).to_string(),
                span: t.span,
            })
        } else {
            Err(self.unexpected(what))
        }
    }

    pub(super) fn expect(&mut self, kind: TokenKind, what: &str) -> PResult<Token> {
        if self.at(kind) {
            Ok(self.bump())
        } else {
            Err(self.unexpected(what))
        }
    }

    pub(super) fn expect_word(&mut self, word: &str) -> PResult<Token> {
        self.choice(&[word]).map(|id| Token {
            kind: TokenKind::Ident,
            span: id.span,
        })
    }

    /// One of a fixed set of words, with "did you mean" for a near miss.
    pub(super) fn choice(&mut self, words: &[&str]) -> PResult<Ident> {
        let t = self.peek();
        let found = self.text(t);
        if t.kind == TokenKind::Ident && words.contains(&found) {
            return self.ident("");
        }
        let expected = match words {
            [one] => format!("`{one}`"),
            _ => format!(
                "one of {}",
                words
                    .iter()
                    .map(|w| format!("`{w}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let hint = if t.kind == TokenKind::Ident {
            suggest(found, words.iter().copied())
        } else {
            None
        };
        Err(self.unexpected_then(&expected, |d| match hint {
            Some(hint) => d.help(format!("did you mean `{hint}`?")),
            None => d,
        }))
    }

    /// `)` closing the `(` at `open`; the note points at the opening one.
    pub(super) fn close_paren(&mut self, open: Token, expected: &str) -> PResult<()> {
        if self.at(TokenKind::RParen) {
            self.bump();
            return Ok(());
        }
        let line_broken = self.toks[self.pos..self.peek_index()]
            .iter()
            .any(|t| t.kind == TokenKind::Newline);
        Err(self.unexpected_then(expected, |mut d| {
            if line_broken && d.help.is_none() {
                d.help = Some("inside parentheses a line break does not end the statement".into());
            }
            d.note(open.span, "unclosed `(` opened here")
        }))
    }

    pub(super) fn open_paren(&mut self) -> PResult<Token> {
        let open = self.expect(TokenKind::LParen, "`(`")?;
        self.parens += 1;
        Ok(open)
    }

    pub(super) fn close(&mut self, open: Token, expected: &str) -> PResult<()> {
        self.close_paren(open, expected)?;
        self.parens -= 1;
        Ok(())
    }

    pub(super) fn enter(&mut self) -> PResult<()> {
        self.nesting += 1;
        if self.nesting > MAX_NESTING {
            let diag = Diagnostic::error(
                self.peek().span,
                format!(
                    "expression nested too deeply (more than {MAX_NESTING} levels of parentheses)"
                ),
            )
            .label("the limit is reached here")
            .help("split the expression with `let` bindings");
            return Err(self.fail(diag));
        }
        Ok(())
    }

    pub(super) fn leave(&mut self) {
        self.nesting -= 1;
    }

    pub(super) fn too_deep(&mut self, span: Span) -> Fail {
        self.fail(
            Diagnostic::error(
                span,
                format!("expression too deep (more than {MAX_DEPTH} levels of operators)"),
            )
            .label("the limit is reached here")
            .help("split the expression with `let` bindings"),
        )
    }

    /// Depth of a new node over children of depth `child`; errors past [`MAX_DEPTH`] (long
    /// operator chains build deep trees too).
    pub(super) fn deeper(&mut self, child: u32, start: usize) -> PResult<u32> {
        if child >= MAX_DEPTH {
            let span = self.span_from(start);
            return Err(self.too_deep(span));
        }
        Ok(child + 1)
    }

    pub(super) fn span_from(&self, start: usize) -> Span {
        Span::new(start, self.prev_end.max(start))
    }
}
