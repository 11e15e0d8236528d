//! Units: the physical dimensions a value can have, the units of each (LANGUAGE.md
//! "Units") with their conversion to the internal unit, and the units people write that
//! fglc does not take, so that `kg` where a force belongs is named as a mass rather than
//! taken for a typo of `kN`.

use super::suggest::did_you_mean;
use super::values::list;
use super::Lowerer;
use crate::diag::{Diagnostic, Span};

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
    /// The dimension's name in the plural, for lists ("`force` needs forces").
    pub fn plural(self) -> &'static str {
        match self {
            Dim::Length => "lengths",
            Dim::Force => "forces",
            Dim::Stress => "stresses",
            Dim::Angle => "angles",
        }
    }
    /// The unit of [`Dim::example`].
    pub fn example_unit(self) -> &'static str {
        match self {
            Dim::Length => "mm",
            Dim::Force => "N",
            Dim::Stress => "MPa",
            Dim::Angle => "deg",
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
    pub(super) fn units(self) -> Vec<&'static str> {
        UNITS.iter().filter(|u| u.1 == self).map(|u| u.0).collect()
    }
}

/// How a unit converts to the internal unit. Divisions are kept as divisions so that
/// `30 %` becomes exactly the double nearest 0.3 (30 × 0.01 would not be).
#[derive(Clone, Copy, Debug)]
pub(super) enum Conv {
    Mul(f64),
    Div(f64),
    /// Multiples of `domain.voxel`.
    Voxel,
}

pub(super) const UNITS: &[(&str, Dim, Conv)] = &[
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
pub(super) fn all_unit_names() -> Vec<&'static str> {
    let mut v: Vec<&str> = UNITS.iter().map(|u| u.0).collect();
    v.push("%");
    v
}

/// A unit fglc does not take: its name, what it measures, and — for a dimension fglc has —
/// that dimension with the conversion to a unit it takes.
type Foreign = (&'static str, &'static str, Option<(Dim, &'static str)>);

/// The units people write that fglc does not take.
const FOREIGN_UNITS: &[Foreign] = &[
    ("g", "mass", None),
    ("kg", "mass", None),
    ("mg", "mass", None),
    ("t", "mass", None),
    ("lb", "mass", None),
    ("lbs", "mass", None),
    ("oz", "mass", None),
    ("s", "time", None),
    ("ms", "time", None),
    ("min", "time", None),
    ("h", "time", None),
    ("Hz", "frequency", None),
    ("K", "temperature", None),
    ("degC", "temperature", None),
    ("J", "energy", None),
    ("W", "power", None),
    ("Nm", "moment", None),
    ("Nmm", "moment", None),
    ("nm", "length", Some((Dim::Length, "1 nm = 0.001 um"))),
    ("dm", "length", Some((Dim::Length, "1 dm = 10 cm"))),
    ("km", "length", Some((Dim::Length, "1 km = 1000 m"))),
    ("in", "length", Some((Dim::Length, "1 in = 25.4 mm"))),
    ("inch", "length", Some((Dim::Length, "1 in = 25.4 mm"))),
    ("ft", "length", Some((Dim::Length, "1 ft = 304.8 mm"))),
    ("MN", "force", Some((Dim::Force, "1 MN = 1000 kN"))),
    ("lbf", "force", Some((Dim::Force, "1 lbf = 4.448 N"))),
    ("kgf", "force", Some((Dim::Force, "1 kgf = 9.807 N"))),
    ("psi", "stress", Some((Dim::Stress, "1 psi = 6.895 kPa"))),
    ("ksi", "stress", Some((Dim::Stress, "1 ksi = 6.895 MPa"))),
    ("bar", "stress", Some((Dim::Stress, "1 bar = 100 kPa"))),
    ("degree", "angle", Some((Dim::Angle, "write `deg`"))),
    ("degrees", "angle", Some((Dim::Angle, "write `deg`"))),
    ("radian", "angle", Some((Dim::Angle, "write `rad`"))),
    ("radians", "angle", Some((Dim::Angle, "write `rad`"))),
];

impl Lowerer {
    /// A unit that is not one of fglc's, where `key` needs `dim` (or a fraction, `None`).
    pub(super) fn unknown_unit(&mut self, name: &str, span: Span, key: &str, dim: Option<Dim>) {
        if let Some(&(_, what, conv)) = FOREIGN_UNITS.iter().find(|u| u.0 == name) {
            self.foreign_unit(name, span, key, dim, what, conv);
            return;
        }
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

    fn foreign_unit(
        &mut self,
        name: &str,
        span: Span,
        key: &str,
        dim: Option<Dim>,
        what: &str,
        conv: Option<(Dim, &str)>,
    ) {
        let d = match (dim, conv) {
            // The right dimension in a unit fglc does not take: convert.
            (Some(want), Some((has, conv))) if want == has => Diagnostic::error(
                "fgl::lower::unknown_unit",
                format!("`{name}` is not one of fglc's units of {what}"),
            )
            .with_label(span, format!("a unit of {what} fglc does not take"))
            .with_help(format!("use {} ({conv})", list(&want.units()))),
            (Some(want), _) => {
                let weight = if what == "mass" && want == Dim::Force {
                    " (a mass of 1 kg weighs 9.81 N)"
                } else {
                    ""
                };
                Diagnostic::error(
                    "fgl::lower::wrong_unit",
                    format!(
                        "`{key}` needs {}, but `{name}` is a unit of {what}",
                        want.noun()
                    ),
                )
                .with_label(span, format!("a unit of {what}"))
                .with_help(format!(
                    "use {}, e.g. `{}`{weight}",
                    list(&want.units()),
                    want.example()
                ))
            }
            (None, _) => Diagnostic::error(
                "fgl::lower::wrong_unit",
                format!("`{key}` is a fraction, but `{name}` is a unit of {what}"),
            )
            .with_label(span, format!("a unit of {what}"))
            .with_help("write a number in [0, 1] or a percentage like `30 %`"),
        };
        self.err(d);
    }
}
