//! The key table: every key of every block, with its type (and so its dimension), its
//! default and its allowed range, in one place. Lowering reads keys through this table
//! ([`Lowerer::setting`], [`Lowerer::optional`], [`Lowerer::value`]), the key checks of
//! `keys.rs` ask it which keys a block has and where a stray key belongs, and the limits
//! that are fglc's own (not LANGUAGE.md's) are named constants here with their reasons.
//!
//! Invariants: a block's keys are listed in the order messages list them ("the keys of
//! `material` are ..."); the blocks in the order "`box` belongs in `void` or `solid`" names
//! them; a range is checked in the unit messages show (mm, N, MPa, degrees), after the value
//! is converted to internal units.

use super::keys::Keys;
use super::values::{Bound, Dim};
use super::Lowerer;
use crate::syntax::ast::Value;

/// The blocks a `design` holds.
pub const TOP_BLOCKS: &[&str] = &[
    "domain", "material", "support", "load", "case", "optimize", "lattice", "dfam", "analyze",
    "output",
];

/// Most optimizer iterations a spec may ask for; a bound so that a typo (`2000000`) cannot
/// make a run last days. top3d-style problems converge in tens to hundreds.
pub const MAX_ITERATIONS: u64 = 10_000;

/// The finest chord tolerance, relative to the voxel edge. Below it the tessellation of a
/// large lattice would not fit in memory; 1e-4 of a cell is far below any printer's
/// resolution.
pub const MIN_TOLERANCE_REL: f64 = 1e-4;

/// Largest filter radius, in voxels. The density filter's cost grows with the cube of the
/// radius; past 20 voxels it blurs any design into a blob anyway.
pub const MAX_FILTER_RADIUS_VOXELS: f64 = 20.0;

/// Largest magnitude of any length in a spec, mm (1000 km). The verifier's bounding-volume
/// hierarchy keeps boxes in f32 and sums their surface areas (squares of extents): past
/// about 1e19 mm that overflows and the build never ends (a 4e22 mm part did not finish
/// in two minutes; a 4e18 mm one built and verified). Polygon vertices are compared with
/// exact predicates whose products must not overflow either. 1e9 mm leaves ten orders of
/// magnitude to those limits and is far beyond any printer.
pub const MAX_LENGTH_MM: f64 = 1e9;

/// Smallest voxel edge, mm (a nanometre). The cap triangulation (spade) refuses non-zero
/// coordinates below 2^-142 and cut points carry round-off of about 1e-16 of the voxel,
/// so a voxel of 1e-25 mm fails to build (1e-20 mm still builds); a nanometre keeps
/// fourteen orders of magnitude from that and is far below any printer.
pub const MIN_VOXEL_MM: f64 = 1e-6;

/// Young's modulus range, MPa (1 Pa to 10 TPa; printed polymers and metals lie between
/// about 1 and 4e5 MPa). The multigrid preconditioner stores the stiffness stencil, which
/// scales with E × voxel, in f32, and void-like elements have 1e-9 E: E × voxel outside
/// about [1e-29, 1e36] MPa·mm under- or overflows f32 and the solver breaks down (E = 1e40
/// or 1e-40 MPa with 1 mm voxels does). With the voxel range, this range keeps
/// E × voxel within [1e-12, 1e16].
pub const MIN_YOUNGS_MODULUS_MPA: f64 = 1e-6;
/// See [`MIN_YOUNGS_MODULUS_MPA`].
pub const MAX_YOUNGS_MODULUS_MPA: f64 = 1e7;

/// Largest magnitude of a force component, N. The optimizer's compliance and its
/// sensitivities grow as force² / (E × voxel) and its solver's residuals as force²: with
/// E × voxel down to 1e-12 MPa·mm, 1e12 N keeps them below 1e40, far inside f64 (a force
/// of 1e160 N with E = 21 GPa breaks the solver down).
pub const MAX_FORCE_N: f64 = 1e12;

/// Smallest total force of a load, N (its largest component): below it, force² underflows
/// toward f64's smallest numbers for the stiffest designs the ranges allow.
pub const MIN_FORCE_N: f64 = 1e-9;

/// Poisson's ratio range. The trilinear hexahedron stiffens without bound as ν → 0.5
/// (its bulk term grows as 1/(1 − 2ν)) and as ν → −1 (its shear term as 1/(1 + ν)), and
/// conjugate gradients slow to a halt: on top3d's 60×20×4 cantilever, 0.49 and −0.9
/// converge, 0.499 did not finish in five minutes on a busy machine, and 0.4999 and −0.99
/// failed.
/// Rubber-like elastomers near 0.5 need a mixed formulation fglc does not have.
pub const MIN_POISSON_RATIO: f64 = -0.9;
/// See [`MIN_POISSON_RATIO`].
pub const MAX_POISSON_RATIO: f64 = 0.49;

/// What a key's value is. Scalar types are read by the generic readers; the others by the
/// block's own code, which still takes the default and the example from the row.
#[derive(Clone, Copy, Debug)]
pub enum Ty {
    /// A physical quantity of this dimension.
    Quantity(Dim),
    /// A plain number.
    Number,
    /// A bare number in [0, 1] or a percentage.
    Fraction,
    /// A whole number.
    Integer,
    /// `[a, b, c]`, each of this dimension.
    Vec3(Dim),
    /// Anything else (a word, a selection, a call, a string), read by its block's code.
    Other,
}

impl Ty {
    /// The unit a range of this type is checked and shown in.
    fn shown_unit(self) -> &'static str {
        match self {
            Ty::Quantity(d) | Ty::Vec3(d) => match d {
                Dim::Length => "mm",
                Dim::Force => "N",
                Dim::Stress => "MPa",
                Dim::Angle => "deg",
            },
            _ => "",
        }
    }

    /// A value in internal units, in the unit its range is checked in.
    fn shown(self, x: f64) -> f64 {
        match self {
            Ty::Quantity(Dim::Angle) | Ty::Vec3(Dim::Angle) => x.to_degrees(),
            _ => x,
        }
    }
}

/// What an absent key means.
#[derive(Clone, Copy, Debug)]
pub enum Absent {
    /// The key must be given; the text is the example of the "missing key" help.
    Required(&'static str),
    /// Absent means "not set" (an optional limit, an optional file).
    Optional,
    /// This value, in internal units.
    Value(f64),
    /// `voxel · times / over` (so that `h / 100` is exactly that division).
    Voxels { times: f64, over: f64 },
    /// A value that the block's code computes (documented on the row's block).
    Computed,
}

/// A number a range ends at.
#[derive(Clone, Copy, Debug)]
pub enum Val {
    /// In the unit the range is shown in (see [`Ty::shown_unit`]).
    Abs(f64),
    /// A multiple of the voxel edge (mm).
    Voxels(f64),
}

/// One end of an allowed range.
#[derive(Clone, Copy, Debug)]
pub enum Limit {
    None,
    Open(Val),
    Closed(Val),
}

/// One row of the table.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    pub name: &'static str,
    pub ty: Ty,
    pub absent: Absent,
    pub min: Limit,
    pub max: Limit,
    /// Why the range is what it is, when it is fglc's own rather than LANGUAGE.md's (the
    /// help of a range error says it).
    pub why: Option<&'static str>,
}

impl Key {
    const fn why(self, why: &'static str) -> Key {
        Key {
            why: Some(why),
            ..self
        }
    }
}

const fn key(name: &'static str, ty: Ty, absent: Absent, min: Limit, max: Limit) -> Key {
    Key {
        name,
        ty,
        absent,
        min,
        max,
        why: None,
    }
}

const fn other(name: &'static str, absent: Absent) -> Key {
    key(name, Ty::Other, absent, Limit::None, Limit::None)
}

use Absent::{Optional, Required};
use Limit::{Closed, Open};
use Val::{Abs, Voxels};

const LENGTH: Ty = Ty::Quantity(Dim::Length);
const POSITIVE: Limit = Open(Abs(0.0));

// `domain`
/// Required without a `body` (`domain.rs` reports it); with one, the body's box rounded up.
pub const SIZE: Key = key(
    "size",
    Ty::Vec3(Dim::Length),
    Absent::Computed,
    POSITIVE,
    Limit::None,
);
pub const VOXEL: Key = key(
    "voxel",
    LENGTH,
    Required("1 mm"),
    Closed(Abs(MIN_VOXEL_MM)),
    Limit::None,
)
.why("smaller voxels underflow the exact cut geometry");

/// Default: the body's bounding-box minimum, else the zero point.
pub const ORIGIN: Key = key(
    "origin",
    Ty::Vec3(Dim::Length),
    Absent::Computed,
    Limit::None,
    Limit::None,
);
/// A mesh file, read by the driver (`driver::spec`), relative to the spec's folder.
pub const BODY: Key = other("body", Optional);

// `void` and `solid` regions (each holds one shape; `domain.rs` checks which)
pub const BOX: Key = other("box", Optional);
pub const POLYGON: Key = other("polygon", Optional);
pub const Z: Key = other("z", Optional);
pub const CYLINDER: Key = other("cylinder", Optional);
/// A mesh file, as `domain.body`.
pub const REGION_MESH: Key = other("mesh", Optional);

// `material`
pub const YOUNGS_MODULUS: Key = key(
    "youngs_modulus",
    Ty::Quantity(Dim::Stress),
    Required("21 GPa"),
    Closed(Abs(MIN_YOUNGS_MODULUS_MPA)),
    Closed(Abs(MAX_YOUNGS_MODULUS_MPA)),
)
.why("the solver's single-precision preconditioner cannot hold stiffer or softer elements");
pub const POISSON_RATIO: Key = key(
    "poisson_ratio",
    Ty::Number,
    Required("0.3"),
    Closed(Abs(MIN_POISSON_RATIO)),
    Closed(Abs(MAX_POISSON_RATIO)),
)
.why("closer to 0.5 or -1 the voxel elements lock and the solver does not converge");

// `support NAME`
pub const SUPPORT_ON: Key = other("on", Required("face(x_min)"));
pub const FIX: Key = other("fix", Required("all"));

// `load NAME`
pub const LOAD_ON: Key = other("on", Required("edge(x_max, y_min)"));
pub const FORCE: Key = key(
    "force",
    Ty::Vec3(Dim::Force),
    Required("[0 N, -10 N, 0 N]"),
    Limit::None,
    Limit::None,
);
/// The name of the load's case (`case.rs`); absent: the case `default`.
pub const LOAD_CASE: Key = other("case", Optional);

// `case NAME`
pub const CASE_WEIGHT: Key = key(
    "weight",
    Ty::Number,
    Absent::Value(1.0),
    POSITIVE,
    Limit::None,
);

// `optimize`
pub const TARGET_DENSITY: Key = key(
    "volume_fraction",
    Ty::Fraction,
    Required("30 %"),
    POSITIVE,
    Closed(Abs(1.0)),
);
pub const PENALTY: Key = key(
    "penalty",
    Ty::Number,
    Absent::Value(3.0),
    Closed(Abs(1.0)),
    Limit::None,
);
pub const FILTER_RADIUS: Key = key(
    "filter_radius",
    LENGTH,
    Absent::Voxels {
        times: 1.5,
        over: 1.0,
    },
    POSITIVE,
    Closed(Voxels(MAX_FILTER_RADIUS_VOXELS)),
);
pub const MAX_ITERATIONS_KEY: Key = key(
    "max_iterations",
    Ty::Integer,
    Absent::Value(200.0),
    Closed(Abs(1.0)),
    Closed(Abs(MAX_ITERATIONS as f64)),
);
pub const OPTIMIZE_TOLERANCE: Key = key(
    "tolerance",
    Ty::Number,
    Absent::Value(0.01),
    POSITIVE,
    Limit::None,
);
pub const MOVE_LIMIT: Key = key(
    "move_limit",
    Ty::Number,
    Absent::Value(0.2),
    POSITIVE,
    Closed(Abs(1.0)),
);

// `lattice`
pub const CELL: Key = other("cell", Required("bcc"));
pub const GRADING: Key = other("grading", Required("density(min = 20 %, max = 62 %)"));
pub const SIDES: Key = key(
    "sides",
    Ty::Integer,
    Absent::Value(8.0),
    Closed(Abs(crate::ir::MIN_SIDES as f64)),
    Closed(Abs(crate::ir::MAX_SIDES as f64)),
);
/// The default is [`crate::ir::printing_tolerance`] of the voxel.
pub const LATTICE_TOLERANCE: Key = key(
    "tolerance",
    LENGTH,
    Absent::Computed,
    Closed(Voxels(MIN_TOLERANCE_REL)),
    Limit::None,
);
pub const TRIM: Key = other("trim", Absent::Computed);
/// Default one voxel; a whole number of voxels (`cell_size.rs`).
pub const CELL_SIZE: Key = key("cell_size", LENGTH, Absent::Computed, POSITIVE, Limit::None);
/// The wall inside every trimmed surface; thinner than the tolerance it would not exist.
pub const SKIN: Key = key("skin", LENGTH, Optional, POSITIVE, Limit::None);

// `dfam`
pub const MIN_STRUT_DIAMETER: Key = key(
    "min_strut_diameter",
    LENGTH,
    Optional,
    POSITIVE,
    Limit::None,
);
pub const MAX_STRUT_DIAMETER: Key = key(
    "max_strut_diameter",
    LENGTH,
    Optional,
    POSITIVE,
    Limit::None,
);
pub const SELF_SUPPORTING_ANGLE: Key = key(
    "self_supporting_angle",
    Ty::Quantity(Dim::Angle),
    Optional,
    Closed(Abs(0.0)),
    Closed(Abs(90.0)),
);
pub const BUILD_DIRECTION: Key = other("build_direction", Optional);
pub const MIN_PORE: Key = key("min_pore", LENGTH, Optional, POSITIVE, Limit::None);
pub const DRAINABLE: Key = other("drainable", Optional);
pub const BUILD_VOLUME: Key = key(
    "build_volume",
    Ty::Vec3(Dim::Length),
    Optional,
    POSITIVE,
    Limit::None,
);

// `analyze`
pub const COMPARE: Key = other("compare", Optional);
pub const RESOLUTION: Key = key(
    "resolution",
    LENGTH,
    Absent::Voxels {
        times: 1.0,
        over: 10.0,
    },
    POSITIVE,
    Closed(Voxels(1.0)),
);

// `output`
pub const MESH: Key = other("mesh", Optional);
pub const REPORT: Key = other("report", Optional);
pub const PREVIEW: Key = other("preview", Optional);
pub const SKELETON: Key = other("skeleton", Optional);
pub const DENSITY: Key = other("density", Optional);

const REGION: &[Key] = &[BOX, CYLINDER, POLYGON, Z, REGION_MESH];

/// Every block that holds keys, with its keys in message order.
pub const TABLE: &[(&str, &[Key])] = &[
    ("domain", &[SIZE, VOXEL, ORIGIN, BODY]),
    ("void", REGION),
    ("solid", REGION),
    ("material", &[YOUNGS_MODULUS, POISSON_RATIO]),
    ("support", &[SUPPORT_ON, FIX]),
    ("load", &[LOAD_ON, FORCE, LOAD_CASE]),
    ("case", &[CASE_WEIGHT]),
    (
        "optimize",
        &[
            TARGET_DENSITY,
            PENALTY,
            FILTER_RADIUS,
            MAX_ITERATIONS_KEY,
            OPTIMIZE_TOLERANCE,
            MOVE_LIMIT,
        ],
    ),
    (
        "lattice",
        &[
            CELL,
            GRADING,
            SIDES,
            LATTICE_TOLERANCE,
            TRIM,
            CELL_SIZE,
            SKIN,
        ],
    ),
    (
        "dfam",
        &[
            MIN_STRUT_DIAMETER,
            MAX_STRUT_DIAMETER,
            SELF_SUPPORTING_ANGLE,
            BUILD_DIRECTION,
            MIN_PORE,
            BUILD_VOLUME,
            DRAINABLE,
        ],
    ),
    ("analyze", &[COMPARE, RESOLUTION]),
    ("output", &[MESH, REPORT, PREVIEW, SKELETON, DENSITY]),
];

/// The names of the keys of block `kind`, in message order (none for an unknown block).
pub fn key_names(kind: &str) -> Vec<&'static str> {
    TABLE
        .iter()
        .find(|(k, _)| *k == kind)
        .map_or(Vec::new(), |(_, keys)| {
            keys.iter().map(|k| k.name).collect()
        })
}

/// The blocks that have a key `name`, in table order.
pub fn blocks_with(name: &str) -> impl Iterator<Item = &'static str> + '_ {
    TABLE
        .iter()
        .filter(move |(_, keys)| keys.iter().any(|k| k.name == name))
        .map(|(b, _)| *b)
}

impl Lowerer {
    /// `x` (internal units) checked against `key`'s range; `v` is the value it came from.
    /// `None` after reporting, or quietly when a voxel-relative bound has no valid voxel
    /// (the domain already reported that).
    pub(super) fn within(&mut self, key: &Key, x: f64, v: &Value) -> Option<f64> {
        let lo = self.bound(key.min)?;
        let hi = self.bound(key.max)?;
        let unit = key.ty.shown_unit();
        self.in_range_why(key.ty.shown(x), v, key.name, (lo, hi), unit, key.why)
            .map(|_| x)
    }

    fn bound(&self, limit: Limit) -> Option<Bound> {
        let val = |v: Val| match v {
            Val::Abs(x) => Some(x),
            Val::Voxels(k) => self.voxel.map(|h| k * h),
        };
        Some(match limit {
            Limit::None => Bound::None,
            Limit::Open(v) => Bound::Open(val(v)?),
            Limit::Closed(v) => Bound::Closed(val(v)?),
        })
    }

    /// A scalar value read by its row's type and checked against its range.
    pub(super) fn scalar(&mut self, key: &Key, v: &Value) -> Option<f64> {
        let x = match key.ty {
            Ty::Quantity(dim) => self.quantity(v, dim, key.name)?,
            Ty::Number => self.number(v, key.name)?,
            Ty::Fraction => self.fraction(v, key.name)?,
            Ty::Integer => {
                let (Some(Bound::Closed(lo)), Some(Bound::Closed(hi))) =
                    (self.bound(key.min), self.bound(key.max))
                else {
                    return None;
                };
                return self
                    .integer(v, key.name, lo as u64, hi as u64)
                    .map(|n| n as f64);
            }
            Ty::Vec3(_) | Ty::Other => return None,
        };
        self.within(key, x, v)
    }

    /// The value of a key that has a default or is required: the value given (read and
    /// checked), the default, or `None` after reporting (a missing required key, a bad
    /// value). A voxel-relative default is `None` without a valid voxel.
    pub(super) fn setting(&mut self, keys: &Keys<'_>, key: &Key) -> Option<f64> {
        match keys.get(key.name) {
            Some(v) => self.scalar(key, v),
            None => match key.absent {
                Absent::Required(example) => {
                    self.missing_key(keys, key.name, example);
                    None
                }
                Absent::Value(x) => Some(x),
                Absent::Voxels { times, over } => self.voxel.map(|h| h * times / over),
                Absent::Optional | Absent::Computed => None,
            },
        }
    }

    /// An optional scalar key: `Ok(None)` when absent, `Err(())` after reporting.
    pub(super) fn optional(&mut self, keys: &Keys<'_>, key: &Key) -> Result<Option<f64>, ()> {
        match keys.get(key.name) {
            None => Ok(None),
            Some(v) => self.scalar(key, v).map(Some).ok_or(()),
        }
    }

    /// The value of a non-scalar key, reporting it if required and missing.
    pub(super) fn value<'a>(&mut self, keys: &Keys<'a>, key: &Key) -> Option<&'a Value> {
        let v = keys.get(key.name);
        if let (None, Absent::Required(example)) = (v, key.absent) {
            self.missing_key(keys, key.name, example);
        }
        v
    }
}
