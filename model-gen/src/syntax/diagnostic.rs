//! Diagnostics shared by every engine stage: an error (or warning) with a primary span,
//! optional label and help, and secondary notes, rendered in the rustc style so that a
//! modeller sees `file:line:col`, the offending line and a caret under the text.
//!
//! Rendering never panics: spans past the end of the source or inside a UTF-8 character are
//! clamped, so a stage with a slightly wrong span still produces a readable message.

use crate::syntax::ast::Span;
use std::fmt;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Severity {
    Error,
    Warning,
    Note,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Note => "note",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    /// The text the message is about; the caret goes under it.
    pub span: Span,
    /// Short text printed after the carets.
    pub label: Option<String>,
    /// `= help: ...` line: what to write instead.
    pub help: Option<String>,
    /// Secondary locations, each rendered as its own `note:` snippet (e.g. the unclosed
    /// parenthesis, or the earlier definition of a duplicate name).
    pub notes: Vec<(Span, String)>,
}

impl Diagnostic {
    pub fn new(severity: Severity, span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            severity,
            message: message.into(),
            span,
            label: None,
            help: None,
            notes: Vec::new(),
        }
    }

    pub fn error(span: Span, message: impl Into<String>) -> Self {
        Self::new(Severity::Error, span, message)
    }

    pub fn warning(span: Span, message: impl Into<String>) -> Self {
        Self::new(Severity::Warning, span, message)
    }

    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    pub fn note(mut self, span: Span, text: impl Into<String>) -> Self {
        self.notes.push((span, text.into()));
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// Renders the diagnostic, e.g.
    ///
    /// ```text
    /// error: unknown statement `paramter`
    ///   --> specs/flexible_arm.kane:14:1
    ///    |
    /// 14 | paramter E = 7.1e10 order -10
    ///    | ^^^^^^^^ expected a statement keyword
    ///    = help: did you mean `parameter`?
    /// ```
    pub fn render(&self, file_name: &str, source: &str) -> String {
        let main_line = line_col(source, self.span.start).0;
        let max_line = self
            .notes
            .iter()
            .map(|(s, _)| line_col(source, s.start).0)
            .fold(main_line, usize::max);
        let pad = source_diagnostics::gutter(max_line);

        let mut out = format!("{}: {}\n", self.severity.as_str(), self.message);
        snippet(
            &mut out,
            &pad,
            file_name,
            source,
            self.span,
            self.label.as_deref(),
        );
        if let Some(help) = &self.help {
            out.push_str(&format!("{pad} = help: {help}\n"));
        }
        for (span, text) in &self.notes {
            out.push_str(&format!("note: {text}\n"));
            snippet(&mut out, &pad, file_name, source, *span, None);
        }
        out
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.severity.as_str(), self.message)
    }
}

impl std::error::Error for Diagnostic {}

/// Reads a spec file as UTF-8 (invalid bytes are a located error).
pub use source_diagnostics::read_source;

/// Renders several diagnostics separated by blank lines.
pub fn render_all(diagnostics: &[Diagnostic], file_name: &str, source: &str) -> String {
    diagnostics
        .iter()
        .map(|d| d.render(file_name, source))
        .collect::<Vec<_>>()
        .join("\n")
}

pub use source_diagnostics::{line_col, suggest};

/// The shared snippet (`--> file:line:col`, the line, the carets) of a span of `source`.
fn snippet(
    out: &mut String,
    pad: &str,
    file_name: &str,
    source: &str,
    span: Span,
    label: Option<&str>,
) {
    let at = source_diagnostics::Location::from_span(file_name, source, span.start..span.end);
    source_diagnostics::snippet(out, pad, &at, label);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_matches_the_documented_layout() {
        let src = "model m\nparamter E = 7.1e10 order -10\n";
        let d = Diagnostic::error(Span::new(8, 16), "unknown statement `paramter`")
            .label("expected a statement keyword")
            .help("did you mean `parameter`?");
        let expected = "error: unknown statement `paramter`\n \
                        --> x.kane:2:1\n  |\n2 | paramter E = 7.1e10 order -10\n  \
                        | ^^^^^^^^ expected a statement keyword\n  = help: did you mean `parameter`?\n";
        assert_eq!(d.render("x.kane", src), expected);
    }

    #[test]
    fn render_notes_and_degenerate_spans() {
        let src = "let a = (b\n";
        let d = Diagnostic::error(Span::new(10, 10), "expected `)`")
            .note(Span::new(8, 9), "opened here");
        let out = d.render("f", src);
        assert!(out.contains("--> f:1:11\n"), "{out}");
        assert!(out.contains("  |           ^\n"), "{out}");
        assert!(out.contains("note: opened here\n --> f:1:9\n"), "{out}");
        // Spans out of range or reversed do not panic.
        let weird = Diagnostic::error(Span::new(50, 3), "x").render("f", src);
        assert!(weird.contains("f:2:1"), "{weird}");
        assert!(Diagnostic::error(Span::new(0, 0), "x")
            .render("f", "")
            .contains("f:1:1"));
    }
}
