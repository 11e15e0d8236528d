//! The canonical layout of a spec, for `fglc fmt`.
//!
//! Layout rules: two-space indentation; one item per line; no separating commas; the `=`
//! of consecutive assignments in a block aligned (a run ends at a block or a blank line);
//! one space between a number and its unit (`20 mm`, `30 %`); lists and calls written
//! `[a, b]`, `f(x = a, b)`; a list whose line would pass [`MAX_WIDTH`] columns is broken
//! one element per line with a trailing comma; an empty block is `name {}`. Numbers and
//! strings keep the exact text the user wrote (`2.1e4` stays `2.1e4`).
//!
//! Comments are kept: a comment on its own line stays before the item that follows it; a
//! comment at the end of a line stays at the end of that line; a comment inside a value
//! that is laid out on one line moves to the line before the item (where it stays on the
//! next run, so the layout is a fixed point). Single blank lines between items are kept,
//! runs of them become one.
//!
//! Formatting works on the AST plus the source text (for comment positions and blank
//! lines); it is idempotent: `format(parse(format(x))) == format(x)`.

use super::ast::*;

/// Lines longer than this are broken where the layout can break them (lists).
pub(crate) const MAX_WIDTH: usize = 100;

/// The canonical text of a parsed spec. `src` is the text `spec` was parsed from.
pub fn format(spec: &Spec, src: &str) -> String {
    let mut f = Formatter {
        src,
        comments: &spec.comments,
        next: 0,
        out: String::new(),
        last_end: 0,
        just_opened: true,
    };
    f.leading(spec.span.start, "");
    f.blank_before(spec.span.start);
    f.leading(spec.open_brace, "");
    f.out.push_str(&format!("design {} {{", spec.name.name));
    f.trailing(spec.open_brace + 1);
    f.out.push('\n');
    f.last_end = spec.open_brace + 1;
    f.just_opened = true;
    f.items(&spec.items, "  ");
    f.leading(spec.close_brace, "  ");
    f.out.push_str("}\n");
    f.last_end = spec.close_brace + 1;
    f.just_opened = false;
    f.trailing_after_close(spec.close_brace + 1);
    f.leading(usize::MAX, "");
    f.out
}

struct Formatter<'a> {
    src: &'a str,
    comments: &'a [Comment],
    /// Index of the first comment not yet written.
    next: usize,
    out: String,
    /// Source offset of the end of the last thing written (for blank lines).
    last_end: usize,
    /// True right after a `{` line: no blank line there.
    just_opened: bool,
}

/// Does the source between two items contain a blank line?
fn has_blank_line(between: &str) -> bool {
    let parts: Vec<&str> = between.split('\n').collect();
    parts.len() > 2
        && parts[1..parts.len() - 1]
            .iter()
            .any(|l| l.trim().is_empty())
}

impl Formatter<'_> {
    fn slice(&self, a: usize, b: usize) -> &str {
        let b = b.min(self.src.len());
        let a = a.min(b);
        self.src.get(a..b).unwrap_or("")
    }

    /// Write one blank line if the source has one between the last thing and `pos`.
    fn blank_before(&mut self, pos: usize) {
        if !self.just_opened
            && !self.out.is_empty()
            && has_blank_line(self.slice(self.last_end, pos))
        {
            self.out.push('\n');
        }
        self.just_opened = false;
    }

    /// Write every comment that starts before `pos` on its own line.
    fn leading(&mut self, pos: usize, indent: &str) {
        while let Some(c) = self.comments.get(self.next) {
            if c.span.start >= pos {
                break;
            }
            self.blank_before(c.span.start);
            self.out.push_str(indent);
            self.out.push_str(c.text.trim_end());
            self.out.push('\n');
            self.last_end = c.span.end;
            self.next += 1;
        }
    }

    /// Append the comment that follows `pos` on the same line (after only white space and
    /// commas), if any.
    fn trailing(&mut self, pos: usize) {
        if let Some(c) = self.comments.get(self.next) {
            if c.span.start >= pos
                && self
                    .slice(pos, c.span.start)
                    .chars()
                    .all(|ch| ch == ' ' || ch == '\t' || ch == ',' || ch == '\r')
            {
                self.out.push_str("  ");
                self.out.push_str(c.text.trim_end());
                self.last_end = c.span.end;
                self.next += 1;
            }
        }
    }

    /// A comment on the line of the design's closing brace goes after it.
    fn trailing_after_close(&mut self, pos: usize) {
        if self.out.ends_with('\n') {
            self.out.pop();
            self.trailing(pos);
            self.out.push('\n');
        }
    }

    fn items(&mut self, items: &[Item], indent: &str) {
        let pads = align(items, self.src);
        for (item, pad) in items.iter().zip(pads) {
            let span = item.span();
            self.leading(span.start, indent);
            self.blank_before(span.start);
            match item {
                Item::Assign(a) => {
                    // Comments inside the value move before the item.
                    self.leading(span.end, indent);
                    let key = format!("{indent}{:pad$} = ", a.key.name, pad = pad);
                    let value = value_text(&a.value, key.chars().count(), indent);
                    self.out.push_str(&key);
                    self.out.push_str(&value);
                    self.last_end = span.end;
                    self.trailing(span.end);
                    self.out.push('\n');
                }
                Item::Block(b) => self.block(b, indent),
            }
        }
    }

    fn block(&mut self, b: &Block, indent: &str) {
        // Comments between the block's kind and its `{` move before it.
        self.leading(b.open_brace, indent);
        self.out.push_str(indent);
        self.out.push_str(&b.kind.name);
        if let Some(n) = &b.name {
            self.out.push(' ');
            self.out.push_str(&n.name);
        }
        let inner_has_comment = self
            .comments
            .get(self.next)
            .is_some_and(|c| c.span.start < b.close_brace);
        if b.items.is_empty() && !inner_has_comment {
            self.out.push_str(" {}");
            self.last_end = b.close_brace + 1;
            self.trailing(b.close_brace + 1);
            self.out.push('\n');
            return;
        }
        self.out.push_str(" {");
        self.trailing(b.open_brace + 1);
        self.out.push('\n');
        self.last_end = b.open_brace + 1;
        self.just_opened = true;
        let inner = format!("{indent}  ");
        self.items(&b.items, &inner);
        self.leading(b.close_brace, &inner);
        self.just_opened = false;
        self.out.push_str(indent);
        self.out.push('}');
        self.last_end = b.close_brace + 1;
        self.trailing(b.close_brace + 1);
        self.out.push('\n');
    }
}

/// The key width each item pads to: the longest key of its run of assignments.
fn align(items: &[Item], src: &str) -> Vec<usize> {
    let mut pads = vec![0; items.len()];
    let mut start = 0;
    while start < items.len() {
        let mut end = start;
        if matches!(items[start], Item::Assign(_)) {
            while end + 1 < items.len()
                && matches!(items[end + 1], Item::Assign(_))
                && !has_blank_line(
                    src.get(items[end].span().end..items[end + 1].span().start)
                        .unwrap_or(""),
                )
            {
                end += 1;
            }
            let width = items[start..=end]
                .iter()
                .map(|i| match i {
                    Item::Assign(a) => a.key.name.chars().count(),
                    Item::Block(_) => 0,
                })
                .max()
                .unwrap_or(0);
            for p in &mut pads[start..=end] {
                *p = width;
            }
        }
        start = end + 1;
    }
    pads
}

/// A value laid out after `col` columns of its line; lists too wide for one line are
/// broken one element per line.
fn value_text(v: &Value, col: usize, indent: &str) -> String {
    let one = one_line(v);
    match &v.kind {
        ValueKind::Vector(items) if col + one.chars().count() > MAX_WIDTH && !items.is_empty() => {
            let mut s = String::from("[\n");
            for item in items {
                s.push_str(indent);
                s.push_str("  ");
                s.push_str(&one_line(item));
                s.push_str(",\n");
            }
            s.push_str(indent);
            s.push(']');
            s
        }
        _ => one,
    }
}

/// A value on one line.
pub(crate) fn one_line(v: &Value) -> String {
    match &v.kind {
        ValueKind::Quantity { text, unit, .. } => match unit {
            Some(u) => format!("{text} {}", u.name),
            None => text.clone(),
        },
        ValueKind::Vector(items) => {
            let parts: Vec<String> = items.iter().map(one_line).collect();
            format!("[{}]", parts.join(", "))
        }
        ValueKind::Str { raw, .. } => format!("\"{raw}\""),
        ValueKind::Call { name, args } => {
            let parts: Vec<String> = args
                .iter()
                .map(|a| match &a.name {
                    Some(n) => format!("{} = {}", n.name, one_line(&a.value)),
                    None => one_line(&a.value),
                })
                .collect();
            format!("{}({})", name.name, parts.join(", "))
        }
        ValueKind::Direction { positive, axis } => {
            format!("{}{axis}", if *positive { '+' } else { '-' })
        }
        ValueKind::Word(w) => w.clone(),
    }
}
