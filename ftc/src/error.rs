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
    /// An iterative flat map (Newton on the jet equations) did not converge.
    #[error(
        "flat map did not converge after {iterations} Newton iterations (scaled residual {residual:e})"
    )]
    NotConverged {
        /// Newton iterations done (Jacobian evaluations).
        iterations: usize,
        /// Scaled residual at the last iterate: each jet equation's residual divided by its
        /// scale Σⱼ |∂Fᵢ/∂wⱼ|·scaleⱼ (taken at the map's nominal point), so dimensionless; the
        /// largest over the equations.
        residual: f64,
    },
}

impl FlatError {
    /// `value` when it is positive; else the error naming `quantity`:
    /// [`NonFinite`](Self::NonFinite), [`Singular`](Self::Singular) at zero,
    /// [`NegativeRoot`](Self::NegativeRoot) below. For a quantity a flat map takes the root of
    /// and divides by (a level in a Torricelli outflow).
    pub fn positive(quantity: &'static str, value: f64) -> Result<f64, Self> {
        if value > 0.0 && value.is_finite() {
            Ok(value)
        } else if !value.is_finite() {
            Err(Self::NonFinite { quantity })
        } else if value == 0.0 {
            Err(Self::Singular { quantity, value })
        } else {
            Err(Self::NegativeRoot { quantity, value })
        }
    }
}

/// Errors of the forward flat map ([`forward_jet`](crate::forward::forward_jet)).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ForwardError {
    /// The jet is longer than the time series the forward map carries.
    #[error("jets of {entries} entries per output are longer than the forward map's {max}")]
    JetTooLong {
        /// Entries per output K of the set's jets.
        entries: usize,
        /// Longest jet the forward map computes.
        max: usize,
    },
    /// More input derivatives were given than the jet reads.
    #[error(
        "{given} input derivatives given; a jet of {entries} entries reads at most {max} (u̇ … u⁽ᴷ⁻²⁾)"
    )]
    TooManyInputDerivatives {
        /// Input derivatives given.
        given: usize,
        /// Entries per output K of the set's jets.
        entries: usize,
        /// Input derivatives the jet reads, K − 2.
        max: usize,
    },
    /// A jet entry was not finite (the model or the outputs are undefined there).
    #[error(transparent)]
    Flat(#[from] FlatError),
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
    /// An input's saturation limits are not an interval: not finite, or min > max.
    #[error("input {input} limits [{min}, {max}] must be finite with min ≤ max")]
    InputLimits {
        /// Input index, 0-based.
        input: usize,
        /// Lower limit, input units.
        min: f64,
        /// Upper limit, input units.
        max: f64,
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

/// Why an analysis (flatness test, candidate search, numeric flat map, structural analysis)
/// could not be set up. A candidate that turns out not to be flat is a result, not an error.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    /// Flat outputs must be as many as the inputs.
    #[error("{outputs} candidate outputs for {inputs} inputs: a flat output has one per input")]
    OutputCount {
        /// Number of candidate outputs.
        outputs: usize,
        /// Number of model inputs.
        inputs: usize,
    },
    /// The jet order r is outside what the jet map supports.
    #[error("jet order {order} outside 1..={max}")]
    Order {
        /// Requested order.
        order: usize,
        /// Highest supported order.
        max: usize,
    },
    /// A problem is larger than a fixed-size buffer allows.
    #[error("{what} is {size}, at most {max} supported")]
    TooLarge {
        /// What is too large.
        what: &'static str,
        /// Its size.
        size: usize,
        /// The limit.
        max: usize,
    },
    /// A box of the operating region is empty or not finite.
    #[error("region bound of {quantity}[{index}] is [{min}, {max}]: must be finite with min ≤ max")]
    BadRegion {
        /// `"x"`, `"u"` or `"u rate"`.
        quantity: &'static str,
        /// Component index.
        index: usize,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A state or input index is out of range or repeated.
    #[error("index {index} invalid for {count} {what} (out of range or repeated)")]
    BadIndex {
        /// `"states"` or `"inputs"`.
        what: &'static str,
        /// The offending index.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// A const-generic size does not match the sizes it is derived from.
    #[error("{name} is {got}, expected {expected}")]
    Dimension {
        /// Which size (e.g. `"NW = NX + NU·(K − 1)"`).
        name: &'static str,
        /// What it must be.
        expected: usize,
        /// What it is.
        got: usize,
    },
    /// A setting is out of range.
    #[error("invalid {name}: {value} ({why})")]
    BadSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is expected.
        why: &'static str,
    },
    /// A flat map failed at an operating point of the disturbance analysis.
    #[error("operating point {point}: {source}")]
    FlatAt {
        /// Index of the operating point.
        point: usize,
        /// What the flat map said.
        source: FlatError,
    },
    /// The forward map failed at an operating point of the disturbance analysis.
    #[error("operating point {point}: {source}")]
    ForwardAt {
        /// Index of the operating point.
        point: usize,
        /// What the forward map said.
        source: ForwardError,
    },
}

#[cfg(test)]
mod tests {
    use super::FlatError;

    #[test]
    fn only_positive_finite_quantities_pass_and_the_rest_are_named_by_kind() {
        assert_eq!(FlatError::positive("h", 0.25), Ok(0.25));
        assert!(matches!(
            FlatError::positive("h", 0.0),
            Err(FlatError::Singular { quantity: "h", .. })
        ));
        assert!(matches!(
            FlatError::positive("h", -1e-9),
            Err(FlatError::NegativeRoot { quantity: "h", .. })
        ));
        for v in [f64::NAN, f64::INFINITY] {
            assert_eq!(
                FlatError::positive("h", v),
                Err(FlatError::NonFinite { quantity: "h" })
            );
        }
    }
}
