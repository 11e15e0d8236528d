//! Diagnostics: the one error type every stage returns, and the source file it points into.
//!
//! A stage that can fail returns `Result<T, Vec<Diagnostic>>` so that every independent
//! problem of an input is reported in one run. Only `main.rs` renders diagnostics (miette's
//! graphical handler); stages never print.
//!
//! Invariant: [`render`] is the one way diagnostics reach a terminal, and what it writes
//! holds no control character that came from input: messages, labels, help and file
//! names have them escaped (`\u{1b}`), and the source excerpt has each one replaced by
//! `?` (so a hostile file name, string or mesh line cannot move the cursor, clear the
//! screen or retitle the window). Its cost is linear in the source per diagnostic: the
//! source is shared, not copied.

use std::borrow::Cow;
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
    /// A note attached to another diagnostic (e.g. "first defined here").
    Note,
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
    /// Notes shown after this diagnostic, each with its own excerpt: a place that belongs
    /// to the problem but is not where it is (the first of two definitions).
    pub related: Vec<Diagnostic>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
            related: Vec::new(),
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
    /// Attach a note: `message` at `span`. [`render`] shows it as a second label when it
    /// is near the first label (one excerpt), else after this diagnostic with its own.
    pub fn with_note(mut self, span: Span, message: impl Into<String>) -> Self {
        self.related.push(Diagnostic {
            severity: Severity::Note,
            ..Diagnostic::error(self.code, message).with_label(span, "")
        });
        self
    }
    /// The same diagnostic with every control character of its text escaped (see
    /// [`escape_controls`]), notes included.
    pub fn escaped(&self) -> Diagnostic {
        Diagnostic {
            code: self.code,
            severity: self.severity,
            message: escape_controls(&self.message).into_owned(),
            labels: self
                .labels
                .iter()
                .map(|l| Label {
                    span: l.span,
                    message: escape_controls(&l.message).into_owned(),
                })
                .collect(),
            help: self
                .help
                .as_deref()
                .map(|h| escape_controls(h).into_owned()),
            related: self.related.iter().map(Diagnostic::escaped).collect(),
        }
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
        if self.severity == Severity::Note {
            return None;
        }
        Some(Box::new(self.code))
    }
    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
            Severity::Note => miette::Severity::Advice,
        })
    }
    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn miette::Diagnostic> + 'a>> {
        if self.related.is_empty() {
            return None;
        }
        Some(Box::new(
            self.related.iter().map(|d| d as &dyn miette::Diagnostic),
        ))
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
        // The first label is the primary one: the excerpt's header gives its line and
        // column (stages list the place of the problem first, and sort by it).
        Some(Box::new(self.labels.iter().enumerate().map(|(i, l)| {
            let span = miette::SourceSpan::new(l.span.start.into(), l.span.len());
            let text = (!l.message.is_empty()).then(|| l.message.clone());
            if i == 0 {
                miette::LabeledSpan::new_primary_with_span(text, span)
            } else {
                miette::LabeledSpan::new_with_span(text, span)
            }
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
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(100)
        .with_show_related_as_nested(true);
    let mut out = String::new();
    // One shared copy of the (excerpt-safe) source for all diagnostics.
    let shown = source.map(|src| {
        (
            escape_controls(&src.name).into_owned(),
            Arc::<str>::from(excerpt_safe(&src.text)),
        )
    });
    for d in diagnostics {
        let mut d = d.escaped();
        if let Some(src) = source {
            fold_near_notes(&mut d, &src.text);
        }
        let report: miette::Report = match &shown {
            Some((name, text)) => miette::Report::new(d.clone()).with_source_code(
                NamedSource::new(name.clone(), Arc::clone(text)).with_language("fgl"),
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

/// Notes whose place is within [`NEAR_LINES`] lines of the diagnostic's first label become
/// labels of the diagnostic itself: miette shows both in one excerpt then, as rustc does
/// ("first defined here" right above "defined again here").
fn fold_near_notes(d: &mut Diagnostic, text: &str) {
    let line = |at: usize| {
        text.as_bytes()[..at.min(text.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    };
    let Some(main) = d.labels.first().map(|l| line(l.span.start)) else {
        return;
    };
    let mut kept = Vec::new();
    for note in std::mem::take(&mut d.related) {
        match note.labels.as_slice() {
            [l] if note.related.is_empty() && line(l.span.start).abs_diff(main) <= NEAR_LINES => {
                d.labels.push(Label {
                    span: l.span,
                    message: note.message.clone(),
                });
            }
            _ => kept.push(note),
        }
    }
    d.related = kept;
}

/// Two places this many lines apart or fewer share one excerpt (miette shows one line of
/// context around each label and joins excerpts that meet).
const NEAR_LINES: usize = 3;

/// Is `c` a character that changes how a terminal shows text rather than showing
/// itself: a C0 or C1 control, DEL, or a bidirectional override or isolate (which can
/// make a line display differently from what it holds)?
pub fn is_control(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// `s` with every control character (see [`is_control`]) written as an escape: `\n`,
/// `\t`, `\r`, or `\u{1b}`; borrowed when there is none.
pub fn escape_controls(s: &str) -> Cow<'_, str> {
    if !s.chars().any(is_control) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if is_control(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// The source as an excerpt may show it: line breaks (`\n`, `\r\n`) and tabs kept, every
/// other control character replaced by `?` bytes of the same length, so that every byte
/// span still points at the same place.
fn excerpt_safe(text: &str) -> Cow<'_, str> {
    let mut chars = text.char_indices().peekable();
    let mut out: Option<String> = None;
    while let Some((i, c)) = chars.next() {
        let keep = match c {
            '\n' | '\t' => true,
            '\r' => chars.peek().is_some_and(|&(_, n)| n == '\n'),
            c => !is_control(c),
        };
        if !keep {
            let o = out.get_or_insert_with(|| text[..i].to_string());
            o.push_str(&"?".repeat(c.len_utf8()));
        } else if let Some(o) = out.as_mut() {
            o.push(c);
        }
    }
    match out {
        Some(o) => Cow::Owned(o),
        None => Cow::Borrowed(text),
    }
}
