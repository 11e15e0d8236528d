//! Syntax errors in words: a pest error turned into a `Diagnostic` that names what was
//! expected (`a value`, `` `}` ``), never a pest rule; help for the usual slips (a unit on
//! the next line, a stray `;`, a bad escape, a block left open, a typographic quote); and
//! recovery, which finds further independent errors by blanking the line of each.
//!
//! Invariant: every span points into the original text (recovery blanks lines with
//! spaces of the same byte length), and at most [`MAX_SYNTAX_ERRORS`] are reported.

use super::parser::{pest_parse, Rule};
use crate::diag::{Diagnostic, Span};

/// Most syntax errors reported for one file; past the first few, later ones are mostly
/// consequences of earlier ones.
pub const MAX_SYNTAX_ERRORS: usize = 10;

/// Find further, independent syntax errors after the first one: blank out the line of the
/// error (spaces of the same length, so every span still points into the original text)
/// and parse again. A line that opens or closes blocks is replaced by a placeholder with the
/// same net braces (`brace_skeleton`) so the lines after it keep their nesting; a line that
/// leaves a list or call open stops the search, as does a new error that does not lie on
/// a later line than the last.
pub(super) fn recover(text: &str, first: Diagnostic) -> Vec<Diagnostic> {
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
        if diags.last().is_some_and(|d| !line_local(d.code)) || at >= work.len() {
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
        match pest_parse(&work, true) {
            Ok(_) => break,
            Err(e) => {
                let d = parse_error(&work, &e);
                let next = d.labels.first().map_or(0, |l| l.span.start);
                if next <= end || !line_local(d.code) || next >= work.trim_end().len() {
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

/// Errors that blanking their line can get past, so that recovery goes on after them.
fn line_local(code: &str) -> bool {
    matches!(
        code,
        "fgl::syntax::unexpected" | "fgl::syntax::unit_on_next_line" | "fgl::syntax::bad_escape"
    )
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
    let mut chars = unquoted(line);
    for (_, c) in &mut chars {
        match c {
            '#' => break,
            '{' | '[' | '(' => depth += 1,
            '}' | ']' | ')' => depth -= 1,
            _ => {}
        }
        if depth < 0 {
            return false;
        }
    }
    depth == 0 && !chars.in_string
}

/// The characters of a line outside string literals (quotes and escapes resolved as the
/// grammar does), with their byte offsets; `in_string` says whether a string is open.
struct Unquoted<'a> {
    chars: std::str::CharIndices<'a>,
    in_string: bool,
    escaped: bool,
}

fn unquoted(line: &str) -> Unquoted<'_> {
    Unquoted {
        chars: line.char_indices(),
        in_string: false,
        escaped: false,
    }
}

impl Iterator for Unquoted<'_> {
    type Item = (usize, char);
    fn next(&mut self) -> Option<(usize, char)> {
        loop {
            let (i, c) = self.chars.next()?;
            if self.in_string {
                if self.escaped {
                    self.escaped = false;
                } else if c == '\\' {
                    self.escaped = true;
                } else if c == '"' {
                    self.in_string = false;
                }
            } else if c == '"' {
                self.in_string = true;
            } else {
                return Some((i, c));
            }
        }
    }
}

/// The first syntax error of a text that does not parse, explained with error detail on.
pub(super) fn first_error(text: &str) -> Diagnostic {
    match pest_parse(text, true) {
        Ok(_) => internal("the text parses on the second try"),
        Err(e) => parse_error(text, &e),
    }
}

pub(super) fn internal(what: &str) -> Diagnostic {
    Diagnostic::error(
        "fgl::syntax::internal",
        format!("internal parser error: {what}"),
    )
    .with_help("this is a bug in fglc; please report it with the spec file")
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
        if let Some(d) = string_error(text, pos) {
            return d;
        }
    }
    if let Some(d) = unit_on_next_line(text, pos) {
        return d;
    }
    let expected_text = join_or(&expected);
    let message = format!("unexpected {found_text}, expected {expected_text}");
    if found.is_none() {
        if let Some(d) = unclosed_at_end(text, &message) {
            return d;
        }
    }
    Diagnostic::error("fgl::syntax::unexpected", message)
        .with_label(Span::new(pos, end), format!("expected {expected_text}"))
        .with_help(syntax_help(text, pos, found.as_deref(), &expected))
}

/// A string that starts at `pos` and does not parse: an unknown escape in it, or no
/// closing quote on its line. `None` if neither (the error is elsewhere).
fn string_error(text: &str, pos: usize) -> Option<Diagnostic> {
    let body = pos + 1;
    let mut chars = text[body..].char_indices();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' => return None,
            '\n' => break,
            '\\' => match chars.next() {
                Some((_, '"' | '\\' | 'n')) => {}
                Some((j, e)) if e != '\n' && e != '\r' => {
                    let span = Span::new(body + i, body + j + e.len_utf8());
                    return Some(
                        Diagnostic::error(
                            "fgl::syntax::bad_escape",
                            format!("unknown escape `\\{e}` in a string"),
                        )
                        .with_label(span, "not an escape")
                        .with_help(
                            "a string knows the escapes `\\\"`, `\\\\` and `\\n`; write a backslash itself as `\\\\`",
                        ),
                    );
                }
                _ => break,
            },
            _ => {}
        }
    }
    let line_rest = text[body..].lines().next().unwrap_or("");
    Some(
        Diagnostic::error("fgl::syntax::unclosed_string", "this string is not closed")
            .with_label(
                Span::new(pos, body + line_rest.len()),
                "no closing `\"` on this line",
            )
            .with_help(
                "a string ends with `\"` on the same line; write a line break inside it as `\\n`",
            ),
    )
}

/// The start of the line holding `pos`.
fn line_start(text: &str, pos: usize) -> usize {
    text[..pos].rfind('\n').map_or(0, |i| i + 1)
}

/// The start of the line after the one holding `at`, if there is one.
fn next_line(text: &str, at: usize) -> Option<usize> {
    text[at..]
        .find('\n')
        .map(|i| at + i + 1)
        .filter(|&n| n < text.len())
}

/// The line starting at `start`, without its line break.
fn line_at(text: &str, start: usize) -> &str {
    text[start..].lines().next().unwrap_or("")
}

/// The code of a line: up to a `#` comment that is not inside a string.
fn code_of(line: &str) -> &str {
    match unquoted(line).find(|&(_, c)| c == '#') {
        Some((i, _)) => &line[..i],
        None => line,
    }
}

/// The start of the last line before the line at `start` that holds code (not blank, not
/// only a comment).
fn previous_code_line(text: &str, start: usize) -> Option<usize> {
    let mut at = start;
    while at > 0 {
        let prev = line_start(text, at - 1);
        if !code_of(line_at(text, prev)).trim().is_empty() {
            return Some(prev);
        }
        at = prev;
    }
    None
}

/// `voxel = 1` with `mm` on the next line: the grammar reads a unit only on its number's
/// line, so the unit becomes the start of the next item and the parse fails there or on
/// the line after. Found by looking at the error's line and the code line before it for a
/// line that starts with a unit word (not followed by `=`, `{` or `(`, which would make it
/// a key or block) right after a line that ends with a number.
fn unit_on_next_line(text: &str, pos: usize) -> Option<Diagnostic> {
    let here = line_start(text, pos);
    let candidates = [Some(here), previous_code_line(text, here)];
    for start in candidates.into_iter().flatten() {
        let line = line_at(text, start);
        let indent = line.len() - line.trim_start().len();
        let rest = &line[indent..];
        let word_len = if rest.starts_with('%') {
            1
        } else {
            rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(rest.len())
        };
        let word = &rest[..word_len];
        if !UNIT_WORDS.contains(&word) {
            continue;
        }
        let after = rest[word_len..].trim_start_matches([' ', '\t']);
        if after.starts_with(['=', '{', '(']) {
            continue;
        }
        let Some(prev) = previous_code_line(text, start) else {
            continue;
        };
        let code = code_of(line_at(text, prev)).trim_end();
        let num_len = code
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-'))
            .count();
        let number = code[code.len() - num_len..].trim_start_matches('+');
        if !number.starts_with(|c: char| c.is_ascii_digit() || c == '-')
            || !number.ends_with(|c: char| c.is_ascii_digit())
        {
            continue;
        }
        let unit = Span::new(start + indent, start + indent + word_len);
        let num_at = prev + code.len() - number.len();
        return Some(
            Diagnostic::error(
                "fgl::syntax::unit_on_next_line",
                format!("the unit `{word}` is on the line after its number `{number}`"),
            )
            .with_label(unit, "a unit on a line of its own")
            .with_label(Span::new(num_at, num_at + number.len()), "its number")
            .with_help(format!(
                "a unit goes on the same line as its number: write `{number} {word}`"
            )),
        );
    }
    None
}

/// The width of a line's indentation.
fn indent_of(text: &str, at: usize) -> usize {
    let line = line_at(text, line_start(text, at));
    line.len() - line.trim_start().len()
}

/// The end of a file inside an open block: which `{` lacks its `}`. By bracket count it is
/// the innermost one still open at the end (often the design's own); but a block whose
/// `}` is missing takes the `}` of the block around it, and that `}` sits less indented
/// than the block's own line. The first `{` so matched is the one left open, and its
/// block most likely ends before the first later line indented no deeper than it.
fn unclosed_at_end(text: &str, message: &str) -> Option<Diagnostic> {
    let (innermost, c) = unclosed_opener(text)?;
    let mut stack = Vec::new();
    let mut suspect = None;
    for (i, c) in brackets(text) {
        if matches!(c, '{' | '[' | '(') {
            stack.push((i, c));
            continue;
        }
        let Some((open, oc)) = stack.pop() else {
            continue;
        };
        let alone = text[line_start(text, i)..i].trim().is_empty();
        if suspect.is_none()
            && oc == '{'
            && c == '}'
            && alone
            && indent_of(text, i) < indent_of(text, open)
        {
            suspect = Some(open);
        }
    }
    let Some(open) = suspect else {
        return Some(
            Diagnostic::error("fgl::syntax::unexpected", message)
                .with_label(
                    Span::new(innermost, innermost + 1),
                    format!("this `{c}` is never closed"),
                )
                .with_help("the file ends early; is a `}` or `]` missing?"),
        );
    };
    let start = line_start(text, open);
    let header = code_of(&text[start..open]).trim().to_string();
    let depth = indent_of(text, open);
    let mut d = Diagnostic::error("fgl::syntax::unexpected", message)
        .with_label(Span::new(open, open + 1), "this `{` is never closed");
    let mut next = next_line(text, start);
    while let Some(at) = next {
        next = next_line(text, at);
        let line = line_at(text, at);
        let code = code_of(line);
        if !code.trim().is_empty()
            && indent_of(text, at) <= depth
            && !code.trim_start().starts_with('}')
        {
            let first = at + (line.len() - line.trim_start().len());
            let word = line.split_whitespace().next().unwrap_or("");
            let line_no = text[..at].matches('\n').count() + 1;
            return Some(
                d.with_label(Span::new(first, first + word.len()), "the block probably ends before this line")
                    .with_help(format!(
                        "add the `}}` that closes `{header}`; by the indentation it belongs before line {line_no}"
                    )),
            );
        }
    }
    d = d.with_help(format!("add the `}}` that closes `{header}`"));
    Some(d)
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
    if found == Some(";") {
        return "FGL does not end items with `;`: remove it (items are separated by white space or a comma)".into();
    }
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
    let first_code = text
        .trim_start_matches('\u{FEFF}')
        .lines()
        .map(|l| code_of(l).trim())
        .find(|l| !l.is_empty())
        .unwrap_or("");
    if !first_code.starts_with("design") {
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
pub(super) fn brackets(text: &str) -> impl Iterator<Item = (usize, char)> + '_ {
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
