//! A parameter set that cannot describe a plant, found once when the plant is built.

use thiserror::Error;

/// A parameter outside the range its plant can simulate.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("parameter {name} = {value} is invalid: must be {requirement}")]
pub struct InvalidParam {
    /// The parameter's field name.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy, in words.
    pub requirement: &'static str,
}

/// Checks `value > 0` (and finite).
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), InvalidParam> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidParam {
            name,
            value,
            requirement: "finite and > 0",
        })
    }
}

/// Checks `value >= 0` (and finite).
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<(), InvalidParam> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidParam {
            name,
            value,
            requirement: "finite and >= 0",
        })
    }
}

/// Checks `value >= min` (and finite).
pub(crate) fn at_least(name: &'static str, value: f64, min: f64) -> Result<(), InvalidParam> {
    if value.is_finite() && value >= min {
        Ok(())
    } else {
        Err(InvalidParam {
            name,
            value,
            requirement: "finite and at least its documented minimum",
        })
    }
}
