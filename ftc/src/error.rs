//! Errors of the FTC layer. A detected fault is data, not an error: these are the cases where a
//! computation has no meaningful answer.

use thiserror::Error;

/// Why a flat map could not be evaluated at a point.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum FlatError {
    /// A square root of a negative quantity was needed (e.g. a negative level in a Torricelli
    /// outflow), at the named quantity with its value.
    #[error("flat map undefined: {quantity} = {value} must not be negative")]
    NegativeRoot {
        /// Name of the quantity under the root.
        quantity: &'static str,
        /// Its value.
        value: f64,
    },
    /// The map is singular here (zero head between two tanks, zero thrust, …).
    #[error("flat map singular: {quantity} = {value}")]
    Singular {
        /// Name of the quantity that made the map singular.
        quantity: &'static str,
        /// Its value.
        value: f64,
    },
    /// A result was not finite.
    #[error("flat map produced a non-finite {quantity}")]
    NonFinite {
        /// Name of the non-finite output.
        quantity: &'static str,
    },
}

/// Errors raised while designing (not running) the FTC layer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// A trajectory's boundary-value system `M·a = b` is singular.
    #[error("trajectory boundary conditions are singular (duration {duration_s} s)")]
    SingularTrajectory {
        /// The planned duration, s.
        duration_s: f64,
    },
    /// A trajectory needs a positive duration.
    #[error("trajectory duration must be positive, got {duration_s} s")]
    BadDuration {
        /// The requested duration, s.
        duration_s: f64,
    },
    /// The Riccati iteration did not converge.
    #[error(
        "discrete Riccati equation did not converge after {iterations} iterations (change {change:e})"
    )]
    RiccatiDiverged {
        /// Iterations done.
        iterations: usize,
        /// Relative change at the last iteration.
        change: f64,
    },
    /// A matrix that must be inverted is singular.
    #[error("singular matrix in {context}")]
    Singular {
        /// Where it happened.
        context: &'static str,
    },
    /// A tuning value is out of range.
    #[error("invalid {name}: {value} ({why})")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is expected.
        why: &'static str,
    },
    /// The flat map failed at a design point (e.g. the planned reference is infeasible).
    #[error("flat map failed at t = {t_s} s: {source}")]
    Flat {
        /// Time of the failing point, s.
        t_s: f64,
        /// The underlying failure.
        source: FlatError,
    },
}
