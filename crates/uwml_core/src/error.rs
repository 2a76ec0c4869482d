//! The one parameter-error type of the core.
//!
//! Every `validate()` of the core (controller gains, leg parameters, underwater models, drive
//! train) reports the first offending field as a [`ParamError`]: the field, the joint for
//! per-joint fields, the unit, the allowed range in words and the rejected value.

use core::fmt;

/// A parameter that failed validation: which field (and joint), its unit and what is allowed.
///
/// Displayed as `field[joint j] = value [unit]: must be allowed` (the joint part only for
/// per-joint fields); an `allowed` that is an interval (`"[0, 5]"`, `"(0, 1]"`) reads
/// `must be in [0, 5]`. Values are printed with `{}`, switching to the exponent form `{:e}`
/// (still exact) when `{}` would print more than a few dozen digits (`1e300`, `1e-300`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// Field name as in the Python API or the parameter file (e.g. `"lambda1"`,
    /// `"hydro.cd"`, `"links[1].mass"`).
    pub field: &'static str,
    /// Joint 1–3 for per-joint fields, `None` for scalars.
    pub joint: Option<u8>,
    /// Unit of the field (e.g. `"1/s"`; `"1"` for dimensionless).
    pub unit: &'static str,
    /// The allowed range in words (e.g. `"finite and > 0"`, `"[0, 5]"`).
    pub allowed: &'static str,
    /// The rejected value (for matrices, the offending element or quantity).
    pub value: f64,
}

impl ParamError {
    /// A scalar field's error.
    pub const fn new(
        field: &'static str,
        unit: &'static str,
        allowed: &'static str,
        value: f64,
    ) -> Self {
        ParamError {
            field,
            joint: None,
            unit,
            allowed,
            value,
        }
    }

    /// The same error attributed to joint `joint` (1–3).
    pub const fn at_joint(self, joint: u8) -> Self {
        ParamError {
            joint: Some(joint),
            ..self
        }
    }
}

/// `v` with `{}` when that is short, else with `{:e}` (both print the shortest digits that read
/// back to the same `f64`; `{}` never uses an exponent, so 1e300 would be 301 digits).
///
/// Public so other crates print values in parameter messages the same way.
pub struct ShortF64(pub f64);

impl fmt::Display for ShortF64 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if self.0.is_finite() && a != 0.0 && !(1e-6..1e16).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.joint {
            Some(j) => write!(f, "{}[joint {}]", self.field, j)?,
            None => write!(f, "{}", self.field)?,
        }
        let interval = self.allowed.starts_with('[') || self.allowed.starts_with('(');
        write!(
            f,
            " = {} [{}]: must be {}{}",
            ShortF64(self.value),
            self.unit,
            if interval { "in " } else { "" },
            self.allowed
        )
    }
}

impl core::error::Error for ParamError {}

/// Check `lo ≤ value ≤ hi` (finite); the error names the field, unit and range.
pub fn check_range(
    field: &'static str,
    unit: &'static str,
    allowed: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
) -> Result<(), ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError::new(field, unit, allowed, value))
    }
}

/// Check `lo < value ≤ hi` (finite); for quantities that must be strictly positive.
pub fn check_pos(
    field: &'static str,
    unit: &'static str,
    allowed: &'static str,
    value: f64,
    hi: f64,
) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(ParamError::new(field, unit, allowed, value))
    }
}
