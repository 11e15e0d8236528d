//! Typed reading of AST values: numbers, quantities with units, fractions, integers, words,
//! strings, vectors. Every reader converts to the IR's internal units (mm, N, MPa, rad,
//! fractions in [0, 1]) and reports a wrong type, a missing or wrong unit, or a non-finite
//! number as a diagnostic with a span on the value; it returns `None` then, so lowering
//! goes on and finds the file's other errors too.

use super::suggest::did_you_mean;
use super::Lowerer;
use crate::diag::{Diagnostic, Span};
use crate::syntax::ast::{Value, ValueKind};

/// Physical dimensions a value can have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    Length,
    Force,
    Stress,
    Angle,
}

impl Dim {
    pub fn noun(self) -> &'static str {
        match self {
            Dim::Length => "a length",
            Dim::Force => "a force",
            Dim::Stress => "a stress",
            Dim::Angle => "an angle",
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Dim::Length => "length",
            Dim::Force => "force",
            Dim::Stress => "stress",
            Dim::Angle => "angle",
        }
    }
    /// An example value for messages.
    pub fn example(self) -> &'static str {
        match self {
            Dim::Length => "20 mm",
            Dim::Force => "10 N",
            Dim::Stress => "21 GPa",
            Dim::Angle => "45 deg",
        }
    }
    fn units(self) -> Vec<&'static str> {
        UNITS.iter().filter(|u| u.1 == self).map(|u| u.0).collect()
    }
}

/// How a unit converts to the internal unit. Divisions are kept as divisions so that
/// `30 %` becomes exactly the double nearest 0.3 (30 × 0.01 would not be).
#[derive(Clone, Copy, Debug)]
enum Conv {
    Mul(f64),
    Div(f64),
    /// Multiples of `domain.voxel`.
    Voxel,
}

const UNITS: &[(&str, Dim, Conv)] = &[
    ("um", Dim::Length, Conv::Div(1000.0)),
    ("mm", Dim::Length, Conv::Mul(1.0)),
    ("cm", Dim::Length, Conv::Mul(10.0)),
    ("m", Dim::Length, Conv::Mul(1000.0)),
    ("voxel", Dim::Length, Conv::Voxel),
    ("N", Dim::Force, Conv::Mul(1.0)),
    ("kN", Dim::Force, Conv::Mul(1000.0)),
    ("Pa", Dim::Stress, Conv::Div(1.0e6)),
    ("kPa", Dim::Stress, Conv::Div(1000.0)),
    ("MPa", Dim::Stress, Conv::Mul(1.0)),
    ("GPa", Dim::Stress, Conv::Mul(1000.0)),
    ("deg", Dim::Angle, Conv::Mul(std::f64::consts::PI / 180.0)),
    ("rad", Dim::Angle, Conv::Mul(1.0)),
];

/// Every unit name, for "did you mean" and the fraction's `%`.
fn all_unit_names() -> Vec<&'static str> {
    let mut v: Vec<&str> = UNITS.iter().map(|u| u.0).collect();
    v.push("%");
    v
}

/// A bound of an allowed range.
#[derive(Clone, Copy, Debug)]
pub enum Bound {
    Open(f64),
    Closed(f64),
    None,
}

impl Lowerer {
    /// A plain number (no unit), finite.
    pub(super) fn number(&mut self, v: &Value, key: &str) -> Option<f64> {
        match &v.kind {
            ValueKind::Quantity {
                number,
                text,
                unit: None,
            } => self.finite(*number, text, v.span),
            ValueKind::Quantity {
                unit: Some(u),
                text,
                ..
            } => {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::unexpected_unit",
                        format!("`{key}` is a plain number and takes no unit"),
                    )
                    .with_label(u.span, format!("remove the unit `{}`", u.name))
                    .with_help(format!("write `{key} = {text}`")),
                );
                None
            }
            other => {
                self.wrong_type(v.span, key, "a number", other.describe(), "3");
                None
            }
        }
    }

    pub(super) fn finite(&mut self, x: f64, text: &str, span: Span) -> Option<f64> {
        if x.is_finite() {
            Some(x)
        } else {
            self.err(
                Diagnostic::error(
                    "fgl::lower::number_too_large",
                    format!("the number `{text}` is too large to represent"),
                )
                .with_label(span, "not a finite number")
                .with_help(
                    "numbers must be within about ±1.8e308; use a unit that keeps the number small",
                ),
            );
            None
        }
    }

    pub(super) fn wrong_type(
        &mut self,
        span: Span,
        key: &str,
        want: &str,
        found: &str,
        example: &str,
    ) {
        self.err(
            Diagnostic::error(
                "fgl::lower::wrong_type",
                format!("`{key}` needs {want}, found {found}"),
            )
            .with_label(span, format!("expected {want}"))
            .with_help(format!("for example `{key} = {example}`")),
        );
    }

    /// A quantity of dimension `dim`, converted to internal units.
    pub(super) fn quantity(&mut self, v: &Value, dim: Dim, key: &str) -> Option<f64> {
        let (number, text, unit) = match &v.kind {
            ValueKind::Quantity { number, text, unit } => (*number, text, unit),
            other => {
                self.wrong_type(v.span, key, dim.noun(), other.describe(), dim.example());
                return None;
            }
        };
        let Some(unit) = unit else {
            self.err(
                Diagnostic::error(
                    "fgl::lower::missing_unit",
                    format!("`{key}` needs {}, e.g. `{}`", dim.noun(), dim.example()),
                )
                .with_label(v.span, "a bare number has no unit")
                .with_help(format!(
                    "add a unit: {}",
                    dim.units()
                        .iter()
                        .filter(|u| !(self.in_domain && **u == "voxel"))
                        .map(|u| format!("`{text} {u}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            );
            return None;
        };
        let x = self.finite(number, text, v.span)?;
        let Some(&(_, udim, conv)) = UNITS.iter().find(|u| u.0 == unit.name) else {
            if unit.name == "%" {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::wrong_unit",
                        format!("`{key}` needs {}, not a percentage", dim.noun()),
                    )
                    .with_label(unit.span, "`%` is for fractions")
                    .with_help(format!("use one of {}", list(&dim.units()))),
                );
            } else {
                self.unknown_unit(&unit.name, unit.span, Some(dim));
            }
            return None;
        };
        if udim != dim {
            self.err(
                Diagnostic::error(
                    "fgl::lower::wrong_unit",
                    format!(
                        "`{key}` needs {}, but `{}` is a unit of {}",
                        dim.noun(),
                        unit.name,
                        udim.name()
                    ),
                )
                .with_label(unit.span, format!("a unit of {}", udim.name()))
                .with_help(format!(
                    "use one of {}, e.g. `{}`",
                    list(&dim.units()),
                    dim.example()
                )),
            );
            return None;
        }
        let value = match conv {
            Conv::Mul(f) => x * f,
            Conv::Div(f) => x / f,
            Conv::Voxel => {
                if self.in_domain {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::voxel_in_domain",
                            "the `voxel` unit cannot be used inside `domain`",
                        )
                        .with_label(
                            unit.span,
                            "the voxel size is defined here, in terms of other units",
                        )
                        .with_help("write domain lengths in `um`, `mm`, `cm` or `m`"),
                    );
                    return None;
                }
                // Without a valid voxel size the domain already has an error; saying more
                // here would only repeat it.
                x * self.voxel?
            }
        };
        self.finite(value, text, v.span)
    }

    pub(super) fn unknown_unit(&mut self, name: &str, span: Span, dim: Option<Dim>) {
        let candidates = match dim {
            Some(d) => d.units(),
            None => all_unit_names(),
        };
        let help = match did_you_mean(name, &candidates)
            .or_else(|| did_you_mean(name, &all_unit_names()))
        {
            Some(s) => format!("did you mean `{s}`?"),
            None => format!(
                "the units are: length {}; force {}; stress {}; angle {}; fraction `%`",
                list(&Dim::Length.units()),
                list(&Dim::Force.units()),
                list(&Dim::Stress.units()),
                list(&Dim::Angle.units())
            ),
        };
        self.err(
            Diagnostic::error("fgl::lower::unknown_unit", format!("unknown unit `{name}`"))
                .with_label(span, "not a unit fglc knows")
                .with_help(help),
        );
    }

    /// A fraction: a bare number in [0, 1] or a percentage.
    pub(super) fn fraction(&mut self, v: &Value, key: &str) -> Option<f64> {
        let (number, text, unit) = match &v.kind {
            ValueKind::Quantity { number, text, unit } => (*number, text, unit),
            other => {
                self.wrong_type(v.span, key, "a fraction", other.describe(), "30 %");
                return None;
            }
        };
        let x = self.finite(number, text, v.span)?;
        match unit {
            None => {
                if !(0.0..=1.0).contains(&x) {
                    let mut d = Diagnostic::error(
                        "fgl::lower::out_of_range",
                        format!("`{key}` is a fraction in [0, 1], found {text}"),
                    )
                    .with_label(v.span, "outside [0, 1]");
                    if x > 1.0 && x <= 100.0 {
                        d = d.with_help(format!("did you mean `{text} %`?"));
                    } else {
                        d = d.with_help("write a number in [0, 1] or a percentage like `30 %`");
                    }
                    self.err(d);
                    return None;
                }
                Some(x)
            }
            Some(u) if u.name == "%" => {
                let f = x / 100.0;
                if !(0.0..=1.0).contains(&f) {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::out_of_range",
                            format!("`{key}` is a fraction in [0 %, 100 %], found {text} %"),
                        )
                        .with_label(v.span, "outside [0 %, 100 %]")
                        .with_help("a fraction is between 0 % and 100 %"),
                    );
                    return None;
                }
                Some(f)
            }
            Some(u) => {
                if UNITS.iter().any(|d| d.0 == u.name) {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::wrong_unit",
                            format!("`{key}` is a fraction, not a physical quantity"),
                        )
                        .with_label(u.span, "remove this unit")
                        .with_help(format!(
                            "write a number in [0, 1] or a percentage like `{text} %`"
                        )),
                    );
                } else {
                    self.unknown_unit(&u.name, u.span, None);
                }
                None
            }
        }
    }

    /// A whole number in `[lo, hi]`.
    pub(super) fn integer(&mut self, v: &Value, key: &str, lo: u64, hi: u64) -> Option<usize> {
        let x = self.number(v, key)?;
        if x.fract() != 0.0 {
            self.err(
                Diagnostic::error(
                    "fgl::lower::not_integer",
                    format!("`{key}` must be a whole number"),
                )
                .with_label(v.span, "has a fractional part")
                .with_help(format!(
                    "for example `{key} = {}`",
                    x.round().max(lo as f64)
                )),
            );
            return None;
        }
        if x < lo as f64 || x > hi as f64 {
            self.err(
                Diagnostic::error(
                    "fgl::lower::out_of_range",
                    format!("`{key}` must be between {lo} and {hi}, found {x}"),
                )
                .with_label(v.span, "out of range")
                .with_help(format!("use a whole number from {lo} to {hi}")),
            );
            return None;
        }
        Some(x as usize)
    }

    /// Check `x` (already in internal units) against a range; `shown` is the value as the
    /// user wrote it, `unit` the internal unit for the message.
    pub(super) fn in_range(
        &mut self,
        x: f64,
        v: &Value,
        key: &str,
        lo: Bound,
        hi: Bound,
        unit: &str,
    ) -> Option<f64> {
        let ok_lo = match lo {
            Bound::Open(a) => x > a,
            Bound::Closed(a) => x >= a,
            Bound::None => true,
        };
        let ok_hi = match hi {
            Bound::Open(b) => x < b,
            Bound::Closed(b) => x <= b,
            Bound::None => true,
        };
        if ok_lo && ok_hi {
            return Some(x);
        }
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let want = match (lo, hi) {
            (Bound::Open(a), Bound::None) => format!("greater than {}{u}", num(a)),
            (Bound::Closed(a), Bound::None) => format!("at least {}{u}", num(a)),
            (Bound::None, Bound::Open(b)) => format!("less than {}{u}", num(b)),
            (Bound::None, Bound::Closed(b)) => format!("at most {}{u}", num(b)),
            (a, b) => format!(
                "in {}{}, {}{}{u}",
                if matches!(a, Bound::Open(_)) {
                    "("
                } else {
                    "["
                },
                bound_num(a),
                bound_num(b),
                if matches!(b, Bound::Open(_)) {
                    ")"
                } else {
                    "]"
                },
            ),
        };
        let found = if unit.is_empty() {
            num(x)
        } else {
            format!("{}{u}", num(x))
        };
        self.err(
            Diagnostic::error(
                "fgl::lower::out_of_range",
                format!("`{key}` must be {want}, found {found}"),
            )
            .with_label(v.span, format!("must be {want}"))
            .with_help(format!("change `{key}` to a value {want}")),
        );
        None
    }

    /// A list of exactly `n` values, each read by `f`.
    pub(super) fn vector<T>(
        &mut self,
        v: &Value,
        key: &str,
        n: usize,
        example: &str,
        mut f: impl FnMut(&mut Self, &Value) -> Option<T>,
    ) -> Option<Vec<T>> {
        let ValueKind::Vector(items) = &v.kind else {
            self.wrong_type(
                v.span,
                key,
                &format!("a list of {n} values"),
                v.kind.describe(),
                example,
            );
            return None;
        };
        if items.len() != n {
            self.err(
                Diagnostic::error(
                    "fgl::lower::wrong_length",
                    format!("`{key}` needs {n} values, found {}", items.len()),
                )
                .with_label(v.span, format!("{} values here", items.len()))
                .with_help(format!("for example `{key} = {example}`")),
            );
            return None;
        }
        let mut out = Vec::with_capacity(n);
        let mut ok = true;
        for item in items {
            match f(self, item) {
                Some(x) => out.push(x),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    /// Three quantities `[a, b, c]` of one dimension.
    pub(super) fn vec3(&mut self, v: &Value, dim: Dim, key: &str) -> Option<[f64; 3]> {
        let e = dim.example();
        let example = format!("[{e}, {e}, {e}]");
        let xs = self.vector(v, key, 3, &example, |s, item| s.quantity(item, dim, key))?;
        Some([xs[0], xs[1], xs[2]])
    }

    /// A bare word out of `allowed`.
    pub(super) fn word<'v>(
        &mut self,
        v: &'v Value,
        key: &str,
        allowed: &[&str],
    ) -> Option<&'v str> {
        let ValueKind::Word(w) = &v.kind else {
            self.wrong_type(
                v.span,
                key,
                &format!("one of {}", list(allowed)),
                v.kind.describe(),
                allowed[0],
            );
            return None;
        };
        if allowed.contains(&w.as_str()) {
            return Some(w.as_str());
        }
        let help = match did_you_mean(w, allowed) {
            Some(s) => format!("did you mean `{s}`? (`{key}` is one of {})", list(allowed)),
            None => format!("`{key}` is one of {}", list(allowed)),
        };
        self.err(
            Diagnostic::error(
                "fgl::lower::unknown_value",
                format!("`{w}` is not a valid `{key}`"),
            )
            .with_label(v.span, "not one of the allowed words")
            .with_help(help),
        );
        None
    }

    /// A string.
    pub(super) fn string<'v>(&mut self, v: &'v Value, key: &str, example: &str) -> Option<&'v str> {
        match &v.kind {
            ValueKind::Str { value, .. } => Some(value.as_str()),
            other => {
                self.wrong_type(v.span, key, "a string in quotes", other.describe(), example);
                None
            }
        }
    }
}

/// `` `a`, `b` or `c` ``.
pub fn list(items: &[&str]) -> String {
    let q: Vec<String> = items.iter().map(|s| format!("`{s}`")).collect();
    match q.len() {
        0 => String::new(),
        1 => q[0].clone(),
        n => format!("{} or {}", q[..n - 1].join(", "), q[n - 1]),
    }
}

fn bound_num(b: Bound) -> String {
    match b {
        Bound::Open(x) | Bound::Closed(x) => num(x),
        Bound::None => "∞".into(),
    }
}

/// A number for messages and the IR text: at most 12 significant digits, no trailing
/// zeros, so `0.1 + 0.2` reads `0.3` and exact values read exactly.
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    let r = if rounded == 0.0 { 0.0 } else { rounded };
    format!("{r}")
}
