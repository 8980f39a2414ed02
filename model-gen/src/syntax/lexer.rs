//! Tokens of the spec language (docs/spec-language.md, "Lexical structure").
//!
//! Line breaks are tokens because statements end at a newline. The lexer already decides
//! which line breaks continue a statement (the line ends in `,`, an operator, `=`, `->` or
//! `then`) and marks them [`TokenKind::Continuation`]; breaks inside parentheses are left
//! to the parser, which knows where the parentheses are even when they are unbalanced.
//! Malformed text becomes a reported [`TokenKind::Error`] token, so that the parser can
//! stay silent about it instead of adding a second, confusing message.

use crate::syntax::ast::Span;
use crate::syntax::diagnostic::Diagnostic;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum TokenKind {
    Ident,
    /// A number literal, kept as text: `12`, `0.27`, `7.1e10`, `1.0e-4`.
    Number,
    /// A string literal including its quotes; see [`string_value`].
    Str,
    LParen,
    RParen,
    LBrace,
    RBrace,
    Comma,
    Colon,
    Eq,
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    Prime,
    At,
    Dot,
    DotDot,
    Amp,
    Pipe,
    Bang,
    Arrow,
    /// A line break that ends a statement (consecutive blank lines give one token).
    Newline,
    /// A line break that does not end the statement, because of the token before it.
    Continuation,
    /// Text the lexer has already reported.
    Error,
    /// Always the last token; its span is empty, at the end of the source.
    Eof,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Token {
    pub kind: TokenKind,
    pub span: Span,
}

impl Token {
    pub fn text<'s>(&self, source: &'s str) -> &'s str {
        source.get(self.span.start..self.span.end).unwrap_or("")
    }
}

/// Splits `source` into tokens (always ending with [`TokenKind::Eof`]) and the lexical
/// errors found on the way.
pub(crate) fn lex(source: &str) -> (Vec<Token>, Vec<Diagnostic>) {
    let mut lexer = Lexer {
        src: source,
        bytes: source.as_bytes(),
        pos: 0,
        tokens: Vec::new(),
        diags: Vec::new(),
    };
    lexer.run();
    (lexer.tokens, lexer.diags)
}

/// The text of a string literal token without its quotes, with `\"` and `\\` resolved.
pub(crate) fn string_value(literal: &str) -> String {
    let inner = literal.strip_prefix('"').unwrap_or(literal);
    let inner = inner.strip_suffix('"').unwrap_or(inner);
    let mut out = String::with_capacity(inner.len());
    let mut chars = inner.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some(next @ ('"' | '\\')) => out.push(next),
                Some(other) => {
                    out.push('\\');
                    out.push(other);
                }
                None => out.push('\\'),
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// The error for CR-only line endings, shared in wording with the scene loader.
fn cr_only(at: usize) -> Diagnostic {
    Diagnostic::error(
        Span::new(at, at + 1),
        "a carriage return without a line feed: this file has CR-only (old Mac) line endings",
    )
    .label("line ends here")
    .help("save the file with LF (or CRLF) line endings")
}

const NUMBER_HELP: &str = "numbers are written like `12`, `0.27`, `7.1e10` or `1.0e-4`";

struct Lexer<'s> {
    src: &'s str,
    bytes: &'s [u8],
    pos: usize,
    tokens: Vec<Token>,
    diags: Vec<Diagnostic>,
}

fn is_ident_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_'
}

fn is_ident_char(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Characters that cannot start any token; a run of them is reported once.
fn is_stray(c: char) -> bool {
    let starts_token = c.is_ascii_alphanumeric()
        || matches!(c, '_' | ' ' | '\t' | '\r' | '\n' | '#' | '"')
        || "(){},:=+-*/^'@.&|!".contains(c);
    !starts_token
}

impl Lexer<'_> {
    fn byte(&self, at: usize) -> u8 {
        self.bytes.get(at).copied().unwrap_or(0)
    }

    fn push(&mut self, kind: TokenKind, start: usize, end: usize) {
        self.tokens.push(Token {
            kind,
            span: Span::new(start, end),
        });
    }

    /// A carriage return not followed by a line feed: an old-Mac line ending.
    fn lone_cr(&self, at: usize) -> bool {
        self.byte(at) == b'\r' && self.byte(at + 1) != b'\n'
    }

    fn run(&mut self) {
        // A byte-order mark is not text (scenes accept it too).
        if self.src.starts_with('\u{feff}') {
            self.pos = '\u{feff}'.len_utf8();
        }
        let mut reported_cr = false;
        while self.pos < self.bytes.len() {
            let start = self.pos;
            let b = self.bytes[start];
            match b {
                b'\n' => {
                    self.newline(start);
                    self.pos += 1;
                }
                b'\r' if self.lone_cr(start) => {
                    // Lexed as a line end so one error is all the user sees.
                    if !reported_cr {
                        reported_cr = true;
                        self.diags.push(cr_only(start));
                    }
                    self.newline(start);
                    self.pos += 1;
                }
                b' ' | b'\t' | b'\r' => self.pos += 1,
                b'#' => {
                    while self.pos < self.bytes.len()
                        && self.bytes[self.pos] != b'\n'
                        && !self.lone_cr(self.pos)
                    {
                        self.pos += 1;
                    }
                }
                b'"' => self.string(),
                b'0'..=b'9' => self.number(),
                b'.' if self.byte(start + 1).is_ascii_digit() && !self.follows_operand(start) => {
                    self.pos += 1;
                    self.eat_word();
                    self.malformed_number(
                        start,
                        "a number needs a digit before the decimal point, e.g. `0.5`",
                    );
                }
                _ if is_ident_start(b) => {
                    while is_ident_char(self.byte(self.pos)) {
                        self.pos += 1;
                    }
                    self.push(TokenKind::Ident, start, self.pos);
                }
                _ => self.punct(start),
            }
        }
        let end = self.bytes.len();
        self.push(TokenKind::Eof, end, end);
    }

    /// Whether the `.` at `at` directly follows a name or `)` (then `x.1` is a field access
    /// gone wrong, not a number).
    fn follows_operand(&self, at: usize) -> bool {
        at > 0 && (is_ident_char(self.bytes[at - 1]) || self.bytes[at - 1] == b')')
    }

    fn newline(&mut self, at: usize) {
        let Some(last) = self.tokens.last() else {
            return;
        };
        use TokenKind::*;
        let kind = match last.kind {
            Newline | Continuation => return,
            Comma | Plus | Minus | Star | Slash | Eq | Amp | Pipe | Arrow => Continuation,
            Ident if last.text(self.src) == "then" => Continuation,
            _ => Newline,
        };
        self.push(kind, at, at + 1);
    }

    fn punct(&mut self, start: usize) {
        use TokenKind::*;
        let b = self.bytes[start];
        let next = self.byte(start + 1);
        let (kind, len) = match b {
            b'(' => (LParen, 1),
            b')' => (RParen, 1),
            b'{' => (LBrace, 1),
            b'}' => (RBrace, 1),
            b',' => (Comma, 1),
            b':' => (Colon, 1),
            b'=' => (Eq, 1),
            b'+' => (Plus, 1),
            b'-' if next == b'>' => (Arrow, 2),
            b'-' => (Minus, 1),
            b'*' => (Star, 1),
            b'/' => (Slash, 1),
            b'^' => (Caret, 1),
            b'\'' => (Prime, 1),
            b'@' => (At, 1),
            b'.' if next == b'.' => (DotDot, 2),
            b'.' => (Dot, 1),
            b'&' => (Amp, 1),
            b'|' => (Pipe, 1),
            b'!' => (Bang, 1),
            _ => return self.stray(start),
        };
        self.pos = start + len;
        self.push(kind, start, self.pos);
    }

    fn stray(&mut self, start: usize) {
        let rest = &self.src[start..];
        let first = rest.chars().next().unwrap_or('?');
        let run: usize = rest
            .chars()
            .take_while(|&c| is_stray(c))
            .map(char::len_utf8)
            .sum();
        self.pos = start + run.max(first.len_utf8());
        let text = &self.src[start..self.pos];
        let shown: String = text.chars().flat_map(char::escape_debug).collect();
        let message = if text.chars().count() == 1 {
            format!("unexpected character `{shown}`")
        } else {
            format!("unexpected characters `{shown}`")
        };
        let mut diag = Diagnostic::error(Span::new(start, self.pos), message)
            .label("not part of the spec language");
        diag = match first {
            ';' => diag.help("statements end at the end of the line; no `;` is needed"),
            '[' | ']' => {
                diag.help("group with parentheses `( )`; a list of components is `(a, b, c)`")
            }
            c if c.is_alphabetic() => diag.help("names are ASCII: letters, digits and `_`"),
            _ => diag,
        };
        self.diags.push(diag);
        self.push(TokenKind::Error, start, self.pos);
    }

    /// Consumes the rest of a word-like run (letters, digits, `_`, and `.` inside it), so that
    /// a malformed literal is reported as one piece.
    fn eat_word(&mut self) {
        loop {
            let b = self.byte(self.pos);
            if is_ident_char(b) || (b == b'.' && is_ident_char(self.byte(self.pos + 1))) {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    fn number(&mut self) {
        let start = self.pos;
        let digits = |lx: &mut Self| {
            let from = lx.pos;
            while lx.byte(lx.pos).is_ascii_digit() {
                lx.pos += 1;
            }
            lx.pos > from
        };
        digits(self);
        if self.byte(self.pos) == b'.' && self.byte(self.pos + 1) != b'.' {
            self.pos += 1;
            if !digits(self) {
                self.eat_word();
                return self.malformed_number(start, "expected digits after the decimal point");
            }
        }
        if matches!(self.byte(self.pos), b'e' | b'E') {
            self.pos += 1;
            if matches!(self.byte(self.pos), b'+' | b'-') {
                self.pos += 1;
            }
            if !digits(self) {
                self.eat_word();
                return self.malformed_number(start, "expected digits in the exponent");
            }
        }
        let b = self.byte(self.pos);
        if is_ident_char(b) || (b == b'.' && self.byte(self.pos + 1).is_ascii_digit()) {
            self.eat_word();
            return self.malformed_number(start, "a number cannot continue with these characters");
        }
        self.push(TokenKind::Number, start, self.pos);
    }

    fn malformed_number(&mut self, start: usize, label: &str) {
        let text = &self.src[start..self.pos];
        self.diags.push(
            Diagnostic::error(
                Span::new(start, self.pos),
                format!("malformed number `{text}`"),
            )
            .label(label)
            .help(NUMBER_HELP),
        );
        self.push(TokenKind::Error, start, self.pos);
    }

    /// A string runs to the closing quote on the same line, so that a missing quote cannot
    /// swallow the rest of the file.
    fn string(&mut self) {
        let start = self.pos;
        self.pos += 1;
        loop {
            if self.pos >= self.bytes.len() || self.bytes[self.pos] == b'\n' {
                let end = self.src[start..self.pos].trim_end_matches('\r').len() + start;
                self.diags.push(
                    Diagnostic::error(Span::new(start, end), "unterminated string")
                        .label("this string has no closing `\"` on its line")
                        .help("strings end on the line they start on; add the closing `\"`"),
                );
                return self.push(TokenKind::Error, start, end);
            }
            match self.bytes[self.pos] {
                b'"' => {
                    self.pos += 1;
                    return self.push(TokenKind::Str, start, self.pos);
                }
                b'\\' => match self.src[self.pos + 1..].chars().next() {
                    Some('"' | '\\') => self.pos += 2,
                    Some(c) if c != '\n' => {
                        let end = self.pos + 1 + c.len_utf8();
                        let shown: String = c.escape_debug().collect();
                        self.diags.push(
                            Diagnostic::error(
                                Span::new(self.pos, end),
                                format!("unknown escape `\\{shown}` in a string"),
                            )
                            .help("the only escapes are `\\\"` and `\\\\`"),
                        );
                        self.pos = end;
                    }
                    _ => self.pos += 1,
                },
                _ => {
                    let c = self.src[self.pos..].chars().next().unwrap_or(' ');
                    let end = self.pos + c.len_utf8();
                    // A control character (a lone carriage return, say) would end up in
                    // generated doc comments, where rustc refuses it; tabs are whitespace.
                    if (c.is_control() && c != '\t' && c != '\r')
                        || (c == '\r' && !self.src[end..].starts_with('\n'))
                    {
                        let shown: String = c.escape_debug().collect();
                        self.diags.push(
                            Diagnostic::error(
                                Span::new(self.pos, end),
                                format!("control character `{shown}` in a string"),
                            )
                            .help("strings hold printable text on one line; remove the character"),
                        );
                    }
                    self.pos = end;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use TokenKind::*;

    fn kinds(src: &str) -> Vec<TokenKind> {
        lex(src).0.into_iter().map(|t| t.kind).collect()
    }

    #[test]
    fn primes_ranges_and_arrows() {
        assert_eq!(kinds("v'@L"), [Ident, Prime, At, Ident, Eof]);
        assert_eq!(kinds("0 .. L"), [Number, DotDot, Ident, Eof]);
        assert_eq!(kinds("0..L"), [Number, DotDot, Ident, Eof]);
        assert_eq!(kinds("E -> E*x"), [Ident, Arrow, Ident, Star, Ident, Eof]);
        assert_eq!(kinds("link.v"), [Ident, Dot, Ident, Eof]);
    }

    #[test]
    fn continuation_lines() {
        assert_eq!(
            kinds("a +\n\n b\nc"),
            [Ident, Plus, Continuation, Ident, Newline, Ident, Eof]
        );
        assert_eq!(
            kinds("x then # c\n y"),
            [Ident, Ident, Continuation, Ident, Eof]
        );
        assert_eq!(kinds("\n\nx\n\n"), [Ident, Newline, Eof]);
    }

    #[test]
    fn numbers_keep_their_text() {
        let src = "7.1e10 1.0e-4 12 0.27";
        let (toks, diags) = lex(src);
        assert!(diags.is_empty());
        let texts: Vec<_> = toks
            .iter()
            .filter(|t| t.kind == Number)
            .map(|t| t.text(src))
            .collect();
        assert_eq!(texts, ["7.1e10", "1.0e-4", "12", "0.27"]);
    }

    #[test]
    fn malformed_literals_are_single_errors() {
        for bad in ["1.", "1.e5", "2e", "3e+", "12abc", "1.2.3", ".5", "7.1e10x"] {
            let (toks, diags) = lex(bad);
            assert_eq!(diags.len(), 1, "{bad}: {diags:?}");
            assert_eq!(toks[0].kind, Error, "{bad}");
            assert_eq!(toks[0].span, Span::new(0, bad.len()), "{bad}");
        }
    }

    #[test]
    fn strings() {
        let (toks, diags) = lex(r#""a \"b\" \\ c""#);
        assert!(diags.is_empty());
        assert_eq!(
            string_value(toks[0].text(r#""a \"b\" \\ c""#)),
            r#"a "b" \ c"#
        );
        let (toks, diags) = lex("\"open\nx");
        assert_eq!(diags.len(), 1);
        assert_eq!(toks[0].kind, Error);
        assert_eq!(toks[0].span, Span::new(0, 5));
    }

    #[test]
    fn stray_characters_are_grouped() {
        let (toks, diags) = lex("a ;;; b θ");
        assert_eq!(diags.len(), 2);
        assert_eq!(toks.iter().filter(|t| t.kind == Error).count(), 2);
    }
}
