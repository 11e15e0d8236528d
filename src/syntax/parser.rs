//! Source text → spanned AST, through the pest grammar in `grammar/fgl.pest`.
//!
//! The pest parser is private to this file: its pairs are turned into `ast` nodes here, and
//! its errors into `Diagnostic`s whose wording uses words (`a value`, `` `}` ``), never pest
//! rule names. Before pest sees the text, three cheap checks give clear errors for inputs
//! that are not specs at all: empty files, binary data, and absurdly deep nesting (which
//! would otherwise exhaust the parser's stack).

use super::ast::*;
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

/// Parse a whole spec. On failure, the diagnostics say what was expected where.
pub fn parse(text: &str) -> Result<Spec, Vec<Diagnostic>> {
    precheck(text)?;
    // Error detail makes pest record the literal tokens it expected (`=`, `}`), which the
    // messages below name.
    pest::set_error_detail(true);
    let mut pairs = match FglParser::parse(Rule::file, text) {
        Ok(p) => p,
        Err(e) => return Err(recover(text, parse_error(text, &e))),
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

/// Most syntax errors reported for one file; past the first few, later ones are mostly
/// consequences of earlier ones.
pub const MAX_SYNTAX_ERRORS: usize = 10;

/// Find further, independent syntax errors after the first one: blank out the line of the
/// error (spaces of the same length, so every span still points into the original text)
/// and parse again. A line that opens or closes blocks is replaced by a placeholder with the
/// same net braces (`brace_skeleton`) so the lines after it keep their nesting; a line that
/// leaves a list or call open stops the search, as does a new error that does not lie on
/// a later line than the last.
fn recover(text: &str, first: Diagnostic) -> Vec<Diagnostic> {
    let mut diags = vec![first];
    let mut work = text.to_string();
    while diags.len() < MAX_SYNTAX_ERRORS {
        let Some(at) = diags
            .last()
            .and_then(|d| d.labels.first())
            .map(|l| l.span.start)
        else {
            break;
        };
        if diags
            .last()
            .is_some_and(|d| d.code != "fgl::syntax::unexpected")
            || at >= work.len()
        {
            break;
        }
        let start = work[..at].rfind('\n').map_or(0, |i| i + 1);
        let end = work[at..].find('\n').map_or(work.len(), |i| at + i);
        let line = &work[start..end];
        // Multi-byte characters become several spaces, so byte offsets stay put.
        let mut blank: String = line
            .chars()
            .map(|c| {
                if c == '\t' {
                    "\t".into()
                } else {
                    " ".repeat(c.len_utf8())
                }
            })
            .collect();
        if !balanced(line) {
            // A line that opens or closes blocks keeps its net braces as a placeholder
            // (`} x {`), so the lines after it still sit at the same nesting depth.
            let Some(skeleton) = brace_skeleton(line).filter(|k| k.len() <= blank.len()) else {
                break;
            };
            blank.replace_range(..skeleton.len(), &skeleton);
        }
        work.replace_range(start..end, &blank);
        match FglParser::parse(Rule::file, &work) {
            Ok(_) => break,
            Err(e) => {
                let d = parse_error(&work, &e);
                let next = d.labels.first().map_or(0, |l| l.span.start);
                if next <= end
                    || d.code != "fgl::syntax::unexpected"
                    || next >= work.trim_end().len()
                {
                    // Not on a later line, or the end of the file: a consequence of the
                    // blanking rather than an error of its own.
                    break;
                }
                diags.push(d);
            }
        }
    }
    diags
}

/// The braces a line leaves open or closes once its matched pairs are removed, as a
/// placeholder that parses: `}` for each block it closes, `x {` for each it opens. None if
/// the line leaves a `[` or `(` unmatched (no placeholder keeps a value's shape).
fn brace_skeleton(line: &str) -> Option<String> {
    let mut closes = 0usize;
    let mut open: Vec<char> = Vec::new();
    for (_, c) in brackets(line) {
        match c {
            '{' | '[' | '(' => open.push(c),
            _ => {
                let want = match c {
                    '}' => '{',
                    ']' => '[',
                    _ => '(',
                };
                match open.last() {
                    Some(&o) if o == want => {
                        open.pop();
                    }
                    None if c == '}' => closes += 1,
                    _ => return None,
                }
            }
        }
    }
    if open.iter().any(|&o| o != '{') {
        return None;
    }
    Some(format!(
        "{}{}",
        "} ".repeat(closes),
        "x { ".repeat(open.len())
    ))
}

/// Does `line` open and close as many brackets as it closes (outside strings/comments)?
fn balanced(line: &str) -> bool {
    let mut depth = 0i64;
    let mut in_string = false;
    let mut escaped = false;
    for c in line.chars() {
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        match c {
            '#' => break,
            '"' => in_string = true,
            '{' | '[' | '(' => depth += 1,
            '}' | ']' | ')' => depth -= 1,
            _ => {}
        }
        if depth < 0 {
            return false;
        }
    }
    depth == 0 && !in_string
}

fn internal(what: &str) -> Diagnostic {
    Diagnostic::error(
        "fgl::syntax::internal",
        format!("internal parser error: {what}"),
    )
    .with_help("this is a bug in fglc; please report it with the spec file")
}

/// Checks that need no grammar: empty input, binary data, nesting depth.
fn precheck(text: &str) -> Result<(), Vec<Diagnostic>> {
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

/// Words that are units, for the hint about a unit on the wrong line. (Only a hint: which
/// units exist and what they mean is `lower`'s business.)
const UNIT_WORDS: &[&str] = &[
    "um", "mm", "cm", "m", "voxel", "N", "kN", "Pa", "kPa", "MPa", "GPa", "deg", "rad", "%",
];

/// Literal tokens named in "expected ..." messages.
const PUNCTUATION: &[&str] = &["=", "{", "}", "[", "]", "(", ")", ",", "design"];

/// The words users see for grammar rules.
fn rule_words(r: &Rule) -> &'static str {
    match r {
        Rule::file | Rule::EOI => "end of file",
        Rule::design | Rule::kw_design => "`design`",
        Rule::items | Rule::block | Rule::assign => "a key `name = value` or a block",
        Rule::open_brace => "`{`",
        Rule::close_brace => "`}`",
        Rule::value | Rule::arg | Rule::named_arg => "a value",
        Rule::quantity | Rule::number => "a number",
        Rule::unit => "a unit",
        Rule::vector => "a list `[...]`",
        Rule::call => "a call like `face(x_min)`",
        Rule::direction => "a direction like `+z`",
        Rule::ident => "a name",
        Rule::string | Rule::string_inner => "a string",
        Rule::item => "a key `name = value` or a block",
        Rule::WHITESPACE | Rule::COMMENT | Rule::inline_space => "white space",
        Rule::ident_start_digit | Rule::ident_char => "a letter or digit",
    }
}

fn parse_error(text: &str, e: &pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    }
    .min(text.len());
    let mut expected: Vec<String> = Vec::new();
    let mut push = |s: String| {
        if !expected.contains(&s) {
            expected.push(s);
        }
    };
    if let ErrorVariant::ParsingError { positives, .. } = &e.variant {
        for r in positives {
            if !matches!(r, Rule::WHITESPACE | Rule::COMMENT) {
                push(rule_words(r).to_string());
            }
        }
    }
    if let Some(attempts) = e.parse_attempts() {
        if attempts.max_position == pos {
            // The token type is not nameable outside pest; its Display is the literal
            // for exact tokens, `a..b` for ranges and a marker for built-in rules.
            for t in attempts.expected_tokens() {
                let token = t.to_string();
                // Only punctuation and the keyword are worth naming; the characters that
                // start numbers, names and strings are already covered by rule words.
                if PUNCTUATION.contains(&token.as_str()) {
                    push(format!("`{token}`"));
                }
            }
        }
    }
    // `[` and `(` start values; naming them beside "a value" adds nothing.
    if expected.iter().any(|e| e == "a value") {
        expected.retain(|e| e != "`[`" && e != "`(`");
    }
    if let ErrorVariant::CustomError { message } = &e.variant {
        // Pest's own limits (call or stack limit) end up here.
        return Diagnostic::error(
            "fgl::syntax::limit",
            format!("the parser gave up: {message}"),
        )
        .with_label(Span::new(pos, pos), "here")
        .with_help("simplify the spec; real specs are small and shallow");
    }
    let found = found_at(text, pos);
    let found_text = match &found {
        None => "end of file".to_string(),
        // An invisible or look-alike character (a no-break space pasted from a web page,
        // a typographic quote) is named by its code point.
        Some(s) if !s.is_ascii() && s.chars().count() == 1 => {
            let c = s.chars().next().unwrap_or(' ');
            format!("the character U+{:04X} `{s}`", c as u32)
        }
        Some(s) => format!("`{s}`"),
    };
    let end = pos + found.as_ref().map_or(0, |s| s.len());
    if found.as_deref() == Some("\"") {
        let line_rest = text[pos + 1..].lines().next().unwrap_or("");
        if !line_rest.contains('"') {
            return Diagnostic::error("fgl::syntax::unclosed_string", "this string is not closed")
                .with_label(Span::new(pos, pos + 1 + line_rest.len()), "no closing `\"` on this line")
                .with_help("a string ends with `\"` on the same line; write a line break inside it as `\\n`");
        }
    }
    let expected_text = join_or(&expected);
    let mut d = Diagnostic::error(
        "fgl::syntax::unexpected",
        format!("unexpected {found_text}, expected {expected_text}"),
    )
    .with_label(Span::new(pos, end), format!("expected {expected_text}"));
    if found.is_none() {
        if let Some((at, c)) = unclosed_opener(text) {
            d = d.with_label(Span::new(at, at + 1), format!("this `{c}` is never closed"));
        }
    }
    d.with_help(syntax_help(text, pos, found.as_deref(), &expected))
}

/// The token at `pos` as the user sees it: a word, a number, or one character.
fn found_at(text: &str, pos: usize) -> Option<String> {
    let rest = &text[pos..];
    let mut chars = rest.chars();
    let c = chars.next()?;
    if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
        let word: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.')
            .collect();
        return Some(word);
    }
    Some(c.to_string())
}

fn syntax_help(text: &str, pos: usize, found: Option<&str>, expected: &[String]) -> String {
    let before = text[..pos].trim_end();
    if let Some(c) = found
        .and_then(|f| f.chars().next())
        .filter(|c| !c.is_ascii())
    {
        if c.is_whitespace() {
            return "this is a non-ASCII space; replace it with an ordinary space".into();
        }
        if matches!(c, '“' | '”' | '„' | '«' | '»') {
            return "strings use straight double quotes: `\"name.stl\"`".into();
        }
        if !c.is_alphanumeric() {
            return "FGL is written in ASCII outside strings and comments; replace this character"
                .into();
        }
    }
    if found.is_none() {
        return "the file ends early; is a `}` or `]` missing?".into();
    }
    if let Some(f) = found {
        if f.starts_with('.') && f[1..].starts_with(|c: char| c.is_ascii_digit()) {
            return format!("numbers need a digit before the point: write `0{f}`, not `{f}`");
        }
        if f.starts_with(|c: char| c.is_ascii_digit()) && f.matches('.').count() > 1 {
            return "a number has at most one decimal point, e.g. `0.25`".into();
        }
        if before.ends_with(|c: char| c.is_ascii_digit())
            && f.starts_with(|c: char| c.is_alphabetic())
        {
            return "a unit goes on the same line as its number, e.g. `20 mm`".into();
        }
    }
    // `voxel = 1` with the unit on the next line: the unit reads as the next key.
    let last_word: String = before
        .chars()
        .rev()
        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '%')
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    if UNIT_WORDS.contains(&last_word.as_str())
        && before[..before.len() - last_word.len()]
            .trim_end()
            .ends_with(|c: char| c.is_ascii_digit())
    {
        return format!(
            "a unit goes on the same line as its number: move `{last_word}` up to the end of the line before"
        );
    }
    if expected.iter().any(|e| e == "`=`") {
        return "a key is written `name = value`, a block `name { ... }` or `kind name { ... }`"
            .into();
    }
    if expected.iter().any(|e| e == "a value") {
        return "a value is a number with a unit (`20 mm`), a list (`[1 mm, 2 mm, 3 mm]`), a string (`\"part.stl\"`), a call (`face(x_min)`), a direction (`+z`) or a word (`bcc`)".into();
    }
    if !text.trim_start().starts_with("design") {
        return "a spec starts with `design NAME {`".into();
    }
    "check the line for a missing or extra bracket, comma or quote".into()
}

/// The innermost bracket that is still open at the end of `text` (outside comments and
/// strings), for "this `{` is never closed".
fn unclosed_opener(text: &str) -> Option<(usize, char)> {
    let mut stack = Vec::new();
    for (i, c) in brackets(text) {
        if matches!(c, '{' | '[' | '(') {
            stack.push((i, c));
        } else {
            stack.pop();
        }
    }
    stack.pop()
}

/// The brackets of `text` with their byte offsets, skipping `#` comments and `"` strings
/// (a string ends at its closing quote or at the end of the line, as the grammar has it).
fn brackets(text: &str) -> impl Iterator<Item = (usize, char)> + '_ {
    let mut in_comment = false;
    let mut in_string = false;
    let mut escaped = false;
    text.char_indices().filter(move |&(_, c)| {
        if in_comment {
            in_comment = c != '\n';
            return false;
        }
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' || c == '\n' {
                in_string = false;
            }
            return false;
        }
        match c {
            '#' => in_comment = true,
            '"' => in_string = true,
            '{' | '[' | '(' | '}' | ']' | ')' => return true,
            _ => {}
        }
        false
    })
}

fn join_or(items: &[String]) -> String {
    match items.len() {
        0 => "something else".into(),
        1 => items[0].clone(),
        n => format!("{} or {}", items[..n - 1].join(", "), items[n - 1]),
    }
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
