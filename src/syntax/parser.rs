//! Source text → spanned AST, through the pest grammar in `grammar/fgl.pest`.
//!
//! The pest parser is private to `syntax`: its pairs are turned into `ast` nodes here, and
//! its errors into `Diagnostic`s by `errors.rs`. Before pest sees the text, cheap checks
//! give clear errors for inputs that are not specs at all: empty or oversized files, binary
//! data, and absurdly deep nesting (which would otherwise exhaust the parser's stack).

use super::ast::*;
use super::errors::{brackets, first_error, internal, recover};
use crate::diag::{Diagnostic, Span};
use pest::iterators::Pair;
use pest::Parser;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/fgl.pest"]
struct FglParser;

/// Deepest nesting of `{`, `[` and `(` accepted. Real specs nest four deep (design, domain,
/// void, polygon vector of points); the limit only exists so that a hostile input cannot
/// exhaust the stack of the recursive-descent parser and of the passes after it.
pub const MAX_NESTING: usize = 32;

/// Largest spec accepted, in bytes. Real specs are a few kilobytes; the syntax tree takes
/// about 30 bytes of memory per byte of text, so this bounds the front end's memory at
/// about half a gigabyte (a 400 000-line file of keys, 9.5 MB, is well inside).
pub const MAX_SPEC_BYTES: usize = 16 << 20;

/// Parse a whole spec. On failure, the diagnostics say what was expected where.
pub fn parse(text: &str) -> Result<Spec, Vec<Diagnostic>> {
    precheck(text)?;
    // Error detail makes pest record the literal tokens it expected (`=`, `}`), which the
    // messages below name; it is only turned on to explain a failure, since recording
    // costs more than parsing.
    let mut pairs = match pest_parse(text, false) {
        Ok(p) => p,
        Err(_) => return Err(recover(text, first_error(text))),
    };
    let file = pairs.next().ok_or_else(|| vec![internal("no file pair")])?;
    let comments = file
        .clone()
        .into_inner()
        .flatten()
        .filter(|p| p.as_rule() == Rule::COMMENT)
        .map(|p| Comment {
            text: p.as_str().trim_end_matches('\r').to_string(),
            span: span_of(&p),
        })
        .collect();
    let design = children(file)
        .find(|p| p.as_rule() == Rule::design)
        .ok_or_else(|| vec![internal("no design pair")])?;
    Ok(Builder.design(design, comments))
}

/// Run pest with or without error detail. Pest keeps that switch in one process-wide flag
/// that each parse reads when it starts; the lock makes "set, then start" one step, so
/// parses on other threads cannot flip it in between.
pub(super) fn pest_parse(
    text: &str,
    detail: bool,
) -> Result<pest::iterators::Pairs<'_, Rule>, pest::error::Error<Rule>> {
    static DETAIL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = DETAIL.lock().unwrap_or_else(|e| e.into_inner());
    pest::set_error_detail(detail);
    FglParser::parse(Rule::file, text)
}

/// Checks that need no grammar: empty input, binary data, nesting depth.
fn precheck(text: &str) -> Result<(), Vec<Diagnostic>> {
    if text.len() > MAX_SPEC_BYTES {
        return Err(vec![Diagnostic::error(
            "fgl::syntax::too_large",
            format!(
                "the spec is {} bytes long; fglc reads specs of at most {MAX_SPEC_BYTES} bytes (16 MiB)",
                text.len()
            ),
        )
        .with_label(Span::new(0, 0), "this file")
        .with_help("a spec is a few kilobytes of text; check that this is the right file")]);
    }
    let mut only_blank = true;
    for line in text.lines() {
        let t = line.trim();
        if !t.is_empty() && !t.starts_with('#') {
            only_blank = false;
            break;
        }
    }
    if only_blank {
        return Err(vec![Diagnostic::error(
            "fgl::syntax::empty_file",
            "the spec is empty",
        )
        .with_label(Span::new(0, text.len()), "no design here")
        .with_help("a spec is one block: `design NAME { domain { ... } material { ... } lattice { ... } }`")]);
    }
    if let Some((at, c)) = text
        .char_indices()
        .find(|&(_, c)| !c.is_control() && crate::diag::is_control(c))
    {
        return Err(vec![Diagnostic::error(
            "fgl::syntax::direction_control",
            format!(
                "the file contains the invisible text-direction control U+{:04X}, which makes the text look different from what fglc reads",
                c as u32
            ),
        )
        .with_label(Span::new(at, at + c.len_utf8()), "here")
        .with_help("remove it; a spec needs no direction controls, not even in strings or comments")]);
    }
    if let Some((at, c)) = text
        .char_indices()
        .find(|&(_, c)| c.is_control() && !matches!(c, '\n' | '\r' | '\t'))
    {
        return Err(vec![Diagnostic::error(
            "fgl::syntax::binary",
            format!(
                "the file contains the control character U+{:04X}; this looks like binary data, not a spec",
                c as u32
            ),
        )
        .with_label(Span::new(at, at + c.len_utf8()), "here")
        .with_help("a spec is UTF-8 text; check that this is the right file")]);
    }
    // Nesting depth, ignoring brackets inside comments and strings.
    let mut depth = 0usize;
    for (i, c) in brackets(text) {
        match c {
            '{' | '[' | '(' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(vec![Diagnostic::error(
                        "fgl::syntax::too_deep",
                        format!("brackets are nested more than {MAX_NESTING} deep"),
                    )
                    .with_label(Span::new(i, i + 1), "this one is too deep")
                    .with_help(
                        "a spec nests blocks and lists only a few levels deep; check for unclosed brackets",
                    )]);
                }
            }
            _ => depth = depth.saturating_sub(1),
        }
    }
    Ok(())
}

fn span_of(p: &Pair<'_, Rule>) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.end())
}

/// The children of a pair without comments (they were collected separately).
fn children<'i>(p: Pair<'i, Rule>) -> impl Iterator<Item = Pair<'i, Rule>> {
    p.into_inner().filter(|c| c.as_rule() != Rule::COMMENT)
}

/// Turns pairs into AST nodes. The grammar guarantees the shape of every pair, so this
/// cannot fail; where a child is absent anyway, an empty placeholder is used rather than a
/// panic.
struct Builder;

impl Builder {
    fn design(&self, p: Pair<'_, Rule>, comments: Vec<Comment>) -> Spec {
        let span = span_of(&p);
        let mut name = None;
        let mut items = Vec::new();
        let mut open_brace = span.start;
        let mut close_brace = span.end.saturating_sub(1);
        for c in children(p) {
            match c.as_rule() {
                Rule::ident => name = Some(ident(&c)),
                Rule::items => items = self.items(c),
                Rule::open_brace => open_brace = c.as_span().start(),
                Rule::close_brace => close_brace = c.as_span().start(),
                _ => {}
            }
        }
        Spec {
            name: name.unwrap_or(Ident {
                name: String::new(),
                span,
            }),
            items,
            span,
            open_brace,
            close_brace,
            comments,
        }
    }

    fn items(&self, p: Pair<'_, Rule>) -> Vec<Item> {
        let mut out = Vec::new();
        for c in children(p) {
            match c.as_rule() {
                Rule::block => out.push(Item::Block(self.block(c))),
                Rule::assign => out.push(Item::Assign(self.assign(c))),
                _ => {}
            }
        }
        out
    }

    fn block(&self, p: Pair<'_, Rule>) -> Block {
        let span = span_of(&p);
        let mut idents = Vec::new();
        let mut items = Vec::new();
        let mut open_brace = span.start;
        let mut close_brace = span.end.saturating_sub(1);
        for c in children(p) {
            match c.as_rule() {
                Rule::ident => idents.push(ident(&c)),
                Rule::items => items = self.items(c),
                Rule::open_brace => open_brace = c.as_span().start(),
                Rule::close_brace => close_brace = c.as_span().start(),
                _ => {}
            }
        }
        let mut idents = idents.into_iter();
        let kind = idents.next().unwrap_or(Ident {
            name: String::new(),
            span,
        });
        Block {
            kind,
            name: idents.next(),
            items,
            span,
            open_brace,
            close_brace,
        }
    }

    fn assign(&self, p: Pair<'_, Rule>) -> Assign {
        let span = span_of(&p);
        let mut key = None;
        let mut value = None;
        for c in children(p) {
            match c.as_rule() {
                Rule::ident => key = Some(ident(&c)),
                Rule::value => value = Some(self.value(c)),
                _ => {}
            }
        }
        Assign {
            key: key.unwrap_or(Ident {
                name: String::new(),
                span,
            }),
            value: value.unwrap_or(Value {
                kind: ValueKind::Word(String::new()),
                span,
            }),
            span,
        }
    }

    fn value(&self, p: Pair<'_, Rule>) -> Value {
        let span = span_of(&p);
        let inner = match children(p).next() {
            Some(i) => i,
            None => {
                return Value {
                    kind: ValueKind::Word(String::new()),
                    span,
                }
            }
        };
        let kind = match inner.as_rule() {
            Rule::quantity => {
                let mut text = String::new();
                let mut unit = None;
                for c in children(inner) {
                    match c.as_rule() {
                        Rule::number => text = c.as_str().to_string(),
                        Rule::unit => unit = Some(ident(&c)),
                        _ => {}
                    }
                }
                // The grammar only admits decimal literals, which always parse; an
                // overflowing one parses to infinity and `lower` says so.
                let number = text.parse::<f64>().unwrap_or(f64::NAN);
                ValueKind::Quantity { number, text, unit }
            }
            Rule::vector => ValueKind::Vector(
                children(inner)
                    .filter(|c| c.as_rule() == Rule::value)
                    .map(|c| self.value(c))
                    .collect(),
            ),
            Rule::string => {
                let raw = children(inner)
                    .next()
                    .map(|c| c.as_str().to_string())
                    .unwrap_or_default();
                ValueKind::Str {
                    value: unescape(&raw),
                    raw,
                }
            }
            Rule::call => {
                let mut name = None;
                let mut args = Vec::new();
                for c in children(inner) {
                    match c.as_rule() {
                        Rule::ident => name = Some(ident(&c)),
                        Rule::arg => args.push(self.arg(c)),
                        _ => {}
                    }
                }
                ValueKind::Call {
                    name: name.unwrap_or(Ident {
                        name: String::new(),
                        span,
                    }),
                    args,
                }
            }
            Rule::direction => {
                let s = inner.as_str();
                ValueKind::Direction {
                    positive: s.starts_with('+'),
                    axis: s.chars().nth(1).unwrap_or('z'),
                }
            }
            Rule::ident => ValueKind::Word(inner.as_str().to_string()),
            _ => ValueKind::Word(String::new()),
        };
        Value { kind, span }
    }

    fn arg(&self, p: Pair<'_, Rule>) -> Arg {
        let span = span_of(&p);
        let inner = children(p).next();
        match inner {
            Some(c) if c.as_rule() == Rule::named_arg => {
                let mut name = None;
                let mut value = None;
                for cc in children(c) {
                    match cc.as_rule() {
                        Rule::ident => name = Some(ident(&cc)),
                        Rule::value => value = Some(self.value(cc)),
                        _ => {}
                    }
                }
                Arg {
                    name,
                    value: value.unwrap_or(Value {
                        kind: ValueKind::Word(String::new()),
                        span,
                    }),
                    span,
                }
            }
            Some(c) => Arg {
                name: None,
                value: self.value(c),
                span,
            },
            None => Arg {
                name: None,
                value: Value {
                    kind: ValueKind::Word(String::new()),
                    span,
                },
                span,
            },
        }
    }
}

fn ident(p: &Pair<'_, Rule>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span_of(p),
    }
}

/// Resolve the three escapes of LANGUAGE.md: `\"`, `\\`, `\n`.
fn unescape(raw: &str) -> String {
    let mut out = String::with_capacity(raw.len());
    let mut chars = raw.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => out.push('\n'),
                Some(other) => out.push(other),
                None => {}
            }
        } else {
            out.push(c);
        }
    }
    out
}
