//! The spanned syntax tree of one spec file: blocks, assignments and values exactly as
//! written, with byte spans into the source. Nothing here knows which blocks or keys exist
//! (that is `lower`'s job) and nothing here knows the IR.

use crate::diag::Span;

/// A whole spec file: one `design NAME { ... }` block, plus every comment of the file (the
/// formatter puts them back).
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    pub name: Ident,
    pub items: Vec<Item>,
    /// Span of the whole `design` block.
    pub span: Span,
    /// Byte offset of the design block's `{` and `}`.
    pub open_brace: usize,
    pub close_brace: usize,
    /// Every `#` comment of the file, in source order.
    pub comments: Vec<Comment>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A `# ...` comment; `text` includes the `#`, not the newline.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Comment {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Block(Block),
    Assign(Assign),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Block(b) => b.span,
            Item::Assign(a) => a.span,
        }
    }
}

/// `kind name? { items }`, e.g. `load tip { ... }` or `domain { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub kind: Ident,
    pub name: Option<Ident>,
    pub items: Vec<Item>,
    pub span: Span,
    /// Byte offset of the `{` and of the `}`.
    pub open_brace: usize,
    pub close_brace: usize,
}

/// `key = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Assign {
    pub key: Ident,
    pub value: Value,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub kind: ValueKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ValueKind {
    /// `20 mm`, `0.3`, `30 %`. `number` is the parsed value of `text` (it may be infinite
    /// when the text overflows an f64; `lower` reports that).
    Quantity {
        number: f64,
        text: String,
        unit: Option<Ident>,
    },
    /// `[a, b, c]`.
    Vector(Vec<Value>),
    /// `"name.stl"`, escapes resolved; `raw` is the text between the quotes as written.
    Str { value: String, raw: String },
    /// `face(x_min)`, `density(min = 20 %, max = 62 %)`.
    Call { name: Ident, args: Vec<Arg> },
    /// `+z`, `-x`.
    Direction { positive: bool, axis: char },
    /// A bare word: `all`, `bcc`, `x_min`.
    Word(String),
}

/// A call argument: `min = 20 %` or a positional `x_min`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Value,
    pub span: Span,
}

impl ValueKind {
    /// A short description of what kind of value this is, for messages
    /// ("expected a length, found a string").
    pub fn describe(&self) -> &'static str {
        match self {
            ValueKind::Quantity { unit: None, .. } => "a bare number",
            ValueKind::Quantity { .. } => "a quantity",
            ValueKind::Vector(_) => "a list `[...]`",
            ValueKind::Str { .. } => "a string",
            ValueKind::Call { .. } => "a call",
            ValueKind::Direction { .. } => "a direction",
            ValueKind::Word(_) => "a word",
        }
    }
}
