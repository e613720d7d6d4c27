//! Parsers of one text value for each kind of layer: what a CSV grid, a measurement file or a
//! command-line argument holds. They decide what a layer accepts; the readers say where the
//! text was.

use crate::{ClassId, ValueProblem};

/// Parses any number, `inf`/`-inf`/`nan` included (the caller decides what it accepts).
pub fn parse_number(text: &str) -> Result<f64, ValueProblem> {
    text.parse::<f64>().map_err(|_| ValueProblem::NotNumeric)
}

/// Parses a finite number (elevations in metres): the rules of [`finite_from_array`].
pub fn parse_finite(text: &str) -> Result<f64, ValueProblem> {
    finite_from_array(Number::Float(parse_number(text)?))
}

/// Parses a class id: a non-negative whole number. `3`, `3.0` and numpy's default
/// `3.000000000000000000e+00` are all class 3 (the rules of [`class_from_array`] for floats).
pub fn parse_class(text: &str) -> Result<ClassId, ValueProblem> {
    if let Ok(id) = text.parse::<u16>() {
        return Ok(ClassId(id));
    }
    class_from_array(Number::Float(parse_number(text)?))
}

/// One element of a binary array (`.npy`): numpy's float dtypes as `Float` (`f32` widened
/// exactly), its integer and bool dtypes as `Int` (bool as 0 or 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Number {
    /// A floating-point element.
    Float(f64),
    /// An integer element (any width, signed or not).
    Int(i128),
}

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Float(v) => write!(f, "{v:?}"),
            Self::Int(v) => write!(f, "{v}"),
        }
    }
}

/// The largest integer magnitude every `f64` holds exactly, 2⁵³.
const EXACT_INT: i128 = 1 << 53;

impl Number {
    /// The value as an `f64`, refusing integers beyond 2⁵³ (they would be rounded).
    pub fn to_f64(self) -> Result<f64, ValueProblem> {
        match self {
            Self::Float(v) => Ok(v),
            #[allow(clippy::cast_precision_loss, reason = "|v| <= 2^53 is exact in f64")]
            Self::Int(v) if v.abs() <= EXACT_INT => Ok(v as f64),
            Self::Int(_) => Err(ValueProblem::AboveMax(9_007_199_254_740_992.0)),
        }
    }
}

/// Any number, `inf` and NaN included, from an array element (the caller decides).
pub fn number_from_array(n: Number) -> Result<f64, ValueProblem> {
    n.to_f64()
}

/// A finite number from an array element (the rules of [`parse_finite`]).
pub fn finite_from_array(n: Number) -> Result<f64, ValueProblem> {
    let v = n.to_f64()?;
    if v.is_nan() {
        Err(ValueProblem::NaN)
    } else if v.is_infinite() {
        Err(ValueProblem::Infinite)
    } else {
        Ok(v)
    }
}

/// A class id from an array element: any integer dtype in 0–65535, or a float holding a whole
/// number in that range (the rules of [`parse_class`]).
pub fn class_from_array(n: Number) -> Result<ClassId, ValueProblem> {
    match n {
        Number::Int(v) if v < 0 => Err(ValueProblem::Negative),
        Number::Int(v) => u16::try_from(v).map(ClassId).map_err(|_| ValueProblem::TooLarge),
        Number::Float(v) if v.is_nan() => Err(ValueProblem::NaN),
        Number::Float(v) if v.is_infinite() => Err(ValueProblem::Infinite),
        Number::Float(v) if v < 0.0 => Err(ValueProblem::Negative),
        Number::Float(v) if v.fract() != 0.0 => Err(ValueProblem::NotInteger),
        Number::Float(v) if v > f64::from(ClassId::MAX.0) => Err(ValueProblem::TooLarge),
        // In 0..=65535 and whole, so the conversion is exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "range checked above")]
        Number::Float(v) => Ok(ClassId(v as u16)),
    }
}

/// A finite number or NaN (elevations from an array file, where NaN marks a missing height:
/// numpy's convention, and what a GeoTIFF's nodata pixels become here).
pub fn elevation_from_array(n: Number) -> Result<f64, ValueProblem> {
    let v = n.to_f64()?;
    if v.is_infinite() { Err(ValueProblem::Infinite) } else { Ok(v) }
}

/// What one grid layer accepts, from text (a CSV grid) and from a binary array element (a
/// `.npy` file, or the member [`ValueRule::member`] of a `.npz`).
#[derive(Debug, Clone, Copy)]
pub struct ValueRule<T> {
    /// The parser of one CSV value.
    pub text: fn(&str) -> Result<T, ValueProblem>,
    /// The check of one array element.
    pub array: fn(Number) -> Result<T, ValueProblem>,
    /// The layer's member name in a `.npz` file (without `.npy`).
    pub member: &'static str,
}

/// Class ids: whole numbers 0–65535 (member `classes`).
pub const CLASS_RULE: ValueRule<ClassId> = ValueRule { text: parse_class, array: class_from_array, member: "classes" };
/// Elevations in metres (member `elevation_m`): finite in CSV; finite or NaN (= nodata) in an
/// array file.
pub const ELEVATION_RULE: ValueRule<f64> =
    ValueRule { text: parse_finite, array: elevation_from_array, member: "elevation_m" };
