//! Typed reading of AST values: numbers, quantities with units, fractions, integers, words,
//! strings, vectors. Every reader converts to the IR's internal units (mm, N, MPa, rad,
//! fractions in [0, 1]) and reports a wrong type, a missing or wrong unit, or a non-finite
//! number as a diagnostic with a span on the value; it returns `None` then, so lowering
//! goes on and finds the file's other errors too.

use super::suggest::did_you_mean;
use super::table::{MAX_FORCE_N, MAX_LENGTH_MM};
pub use super::units::Dim;
use super::units::{Conv, UNITS};
use super::Lowerer;
use crate::diag::{Diagnostic, Span};
use crate::syntax::ast::{Value, ValueKind};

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
                self.unknown_unit(&unit.name, unit.span, key, Some(dim));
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
        let value = self.finite(value, text, v.span)?;
        self.within_magnitude(value, v, key, dim)
    }

    /// The largest magnitudes of a length and a force anywhere in a spec (see
    /// [`MAX_LENGTH_MM`] and [`MAX_FORCE_N`] for why).
    fn within_magnitude(&mut self, x: f64, v: &Value, key: &str, dim: Dim) -> Option<f64> {
        let (limit, why) = match dim {
            Dim::Length => (
                MAX_LENGTH_MM,
                "fglc's geometry is exact only for parts up to that size",
            ),
            Dim::Force => (
                MAX_FORCE_N,
                "larger forces overflow the optimizer's compliance",
            ),
            Dim::Stress | Dim::Angle => return Some(x),
        };
        if x.abs() <= limit {
            return Some(x);
        }
        let unit = dim.example_unit();
        self.err(
            Diagnostic::error(
                "fgl::lower::out_of_range",
                format!(
                    "`{key}` is larger than any {} fglc takes ({} {unit})",
                    dim.name(),
                    num(limit)
                ),
            )
            .with_label(v.span, format!("{} {unit}", num(x)))
            .with_help(format!("use a value within ±{} {unit}: {why}", num(limit))),
        );
        None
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
                    // `30` reads as a percentage; `1.3` does not (it would be 1.3 %, a
                    // thirtieth of what it looks like).
                    if (2.0..=100.0).contains(&x) {
                        d = d.with_help(format!("did you mean `{text} %`?"));
                    } else if x > 1.0 {
                        d = d.with_help(
                            "a fraction is at most 1 (100 %): write a number in [0, 1] like `0.3`, or a percentage like `30 %`",
                        );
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
                    self.unknown_unit(&u.name, u.span, key, None);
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
        self.in_range_why(x, v, key, (lo, hi), unit, None)
    }

    /// [`Lowerer::in_range`], with the reason for the range (said in the help) if it is
    /// fglc's own.
    pub(super) fn in_range_why(
        &mut self,
        x: f64,
        v: &Value,
        key: &str,
        (lo, hi): (Bound, Bound),
        unit: &str,
        why: Option<&str>,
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
            .with_help(match why {
                Some(why) => format!("change `{key}` to a value {want}: {why}"),
                None => format!("change `{key}` to a value {want}"),
            }),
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
        if self.bare_list(v, dim, key) {
            return None;
        }
        let e = dim.example();
        let example = format!("[{e}, {e}, {e}]");
        let xs =
            self.merging(|s| s.vector(v, key, 3, &example, |s, item| s.quantity(item, dim, key)))?;
        Some([xs[0], xs[1], xs[2]])
    }

    /// A list (of lists) of two or more numbers that all lack their unit, where
    /// quantities of `dim` belong: reported once for the list (`[0, -10, 0]` is one
    /// mistake), with the list as it should be written.
    pub(super) fn bare_list(&mut self, v: &Value, dim: Dim, key: &str) -> bool {
        fn bare(v: &Value, leaves: &mut usize) -> bool {
            match &v.kind {
                ValueKind::Quantity { unit: None, .. } => {
                    *leaves += 1;
                    true
                }
                ValueKind::Vector(items) => {
                    !items.is_empty() && items.iter().all(|i| bare(i, leaves))
                }
                _ => false,
            }
        }
        let mut leaves = 0;
        if !matches!(v.kind, ValueKind::Vector(_)) || !bare(v, &mut leaves) || leaves < 2 {
            return false;
        }
        let unit = dim.example_unit();
        self.err(
            Diagnostic::error(
                "fgl::lower::missing_unit",
                format!(
                    "`{key}` needs {}, but these numbers have no unit",
                    dim.plural()
                ),
            )
            .with_label(v.span, "bare numbers have no unit")
            .with_help(format!(
                "add a unit to each number, e.g. `{}`",
                with_unit(v, unit)
            )),
        );
        true
    }

    /// Run `f`, then merge the diagnostics it reported that say the same thing (same
    /// code, message and help) into the first of them, with all their labels: three
    /// components with the same unknown unit are one mistake, reported once.
    pub(super) fn merging<T>(&mut self, f: impl FnOnce(&mut Self) -> T) -> T {
        let outer = std::mem::take(&mut self.diags);
        let out = f(self);
        let inner = std::mem::replace(&mut self.diags, outer);
        let mut merged: Vec<Diagnostic> = Vec::with_capacity(inner.len());
        for d in inner {
            let same = merged
                .iter_mut()
                .find(|m| m.code == d.code && m.message == d.message && m.help == d.help);
            match same {
                Some(m) => m.labels.extend(d.labels),
                None => merged.push(d),
            }
        }
        for d in merged {
            self.err(d);
        }
        out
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

/// A list of bare numbers written with `unit` after each, for help text; long lists are
/// cut after their first three items.
fn with_unit(v: &Value, unit: &str) -> String {
    match &v.kind {
        ValueKind::Quantity { text, .. } => format!("{text} {unit}"),
        ValueKind::Vector(items) => {
            let mut parts: Vec<String> = items.iter().take(3).map(|i| with_unit(i, unit)).collect();
            if items.len() > 3 {
                parts.push("...".into());
            }
            format!("[{}]", parts.join(", "))
        }
        _ => String::new(),
    }
}

/// `` `a`, `b` or `c` ``: a choice among the items.
pub fn list(items: &[&str]) -> String {
    joined(items, "or")
}

/// `` `a`, `b` and `c` ``: all of the items ("the keys of `material` are ...").
pub fn list_all(items: &[&str]) -> String {
    joined(items, "and")
}

fn joined(items: &[&str], last: &str) -> String {
    let q: Vec<String> = items.iter().map(|s| format!("`{s}`")).collect();
    match q.len() {
        0 => String::new(),
        1 => q[0].clone(),
        n => format!("{} {last} {}", q[..n - 1].join(", "), q[n - 1]),
    }
}

fn bound_num(b: Bound) -> String {
    match b {
        Bound::Open(x) | Bound::Closed(x) => num(x),
        Bound::None => "∞".into(),
    }
}

/// A number for messages: as short as it can be while exact enough. A value with at most
/// 6 significant digits reads as it is (`0.15`, `20.4`, `1e-9`); one with more is rounded
/// to 6 (`3.33333`), or to as many more as it takes (at most 12) not to look rounder than
/// it is (`20.0000001` voxels must not read `20`). Magnitudes from a million up and below
/// 1e-4 are written with an exponent (`1e9`, `1e-6`).
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let x = if x == 0.0 { 0.0 } else { x };
    let round = |p: usize| -> f64 { format!("{x:.*e}", p - 1).parse().unwrap_or(x) };
    let digits = |r: f64| -> usize {
        let m = format!("{r:e}");
        let mantissa = m.split('e').next().unwrap_or("");
        mantissa.chars().filter(|c| c.is_ascii_digit()).count()
    };
    let shown = if digits(x) <= 6 {
        x
    } else {
        (6..=12)
            .map(round)
            .find(|&r| digits(r) >= 6)
            .unwrap_or_else(|| round(12))
    };
    let a = shown.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{shown:e}")
    } else {
        format!("{shown}")
    }
}
