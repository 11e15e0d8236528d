//! Diagnostics: the one error type every stage returns, and the source file it points into.
//!
//! A stage that can fail returns `Result<T, Vec<Diagnostic>>` so that every independent
//! problem of an input is reported in one run. Only `main.rs` renders diagnostics (miette's
//! graphical handler); stages never print.

use std::fmt;
use std::sync::Arc;

/// A byte range `[start, end)` into the source text of a spec.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
    pub fn len(self) -> usize {
        self.end.saturating_sub(self.start)
    }
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// A message attached to a span of the source.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// A user-facing problem. `code` is namespaced (`fgl::lower::unknown_key`); every user
/// error carries help text where a fix is known.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub labels: Vec<Label>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
        }
    }
    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message)
        }
    }
    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Diagnostic {}

impl miette::Diagnostic for Diagnostic {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.code))
    }
    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }
    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h.as_str()) as Box<dyn fmt::Display + 'a>)
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        if self.labels.is_empty() {
            return None;
        }
        Some(Box::new(self.labels.iter().map(|l| {
            miette::LabeledSpan::new(Some(l.message.clone()), l.span.start, l.span.len())
        })))
    }
}

/// A named source text (a spec file) that diagnostics point into.
#[derive(Clone, Debug)]
pub struct SourceFile {
    pub name: String,
    pub text: Arc<str>,
}

impl SourceFile {
    pub fn new(name: impl Into<String>, text: impl Into<Arc<str>>) -> Self {
        SourceFile {
            name: name.into(),
            text: text.into(),
        }
    }
}

/// Diagnostics together with the source they refer to (if any), ready for rendering.
#[derive(Clone, Debug)]
pub struct Failure {
    pub diagnostics: Vec<Diagnostic>,
    pub source: Option<SourceFile>,
    /// Process exit status to use (2 for input errors per LANGUAGE.md §2).
    pub exit: u8,
}

impl Failure {
    /// An input error (exit 2) with no source text, e.g. an unreadable file.
    pub fn input(diag: Diagnostic) -> Self {
        Failure {
            diagnostics: vec![diag],
            source: None,
            exit: 2,
        }
    }
    /// Input errors (exit 2) pointing into `source`.
    pub fn in_source(diagnostics: Vec<Diagnostic>, source: SourceFile) -> Self {
        Failure {
            diagnostics,
            source: Some(source),
            exit: 2,
        }
    }
}

/// Render diagnostics as text with miette's graphical handler. `color = false` gives the
/// fixed-width, colourless form that snapshot tests use.
pub fn render(diagnostics: &[Diagnostic], source: Option<&SourceFile>, color: bool) -> String {
    use miette::{GraphicalReportHandler, GraphicalTheme, NamedSource};
    let theme = if color {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme).with_width(100);
    let mut out = String::new();
    for d in diagnostics {
        let report: miette::Report = match source {
            Some(src) => miette::Report::new(d.clone()).with_source_code(
                NamedSource::new(src.name.clone(), src.text.to_string()).with_language("fgl"),
            ),
            None => miette::Report::new(d.clone()),
        };
        // Rendering into a String cannot fail except on a formatter bug; fall back to the
        // bare message rather than panicking.
        if handler.render_report(&mut out, report.as_ref()).is_err() {
            out.push_str(&d.message);
            out.push('\n');
        }
    }
    out
}
