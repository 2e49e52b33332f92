//! Flat systems: models ẋ = f(x, u) and their flat-output sets.

use crate::error::FlatError;
use crate::jet::Jet;
use nalgebra::SVector;
use num_dual::DualNum;

/// A scalar that the models can be evaluated with: `f64`, or a dual number when derivatives
/// are wanted (automatic differentiation with `num-dual`).
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// A continuous-time model ẋ = f(x, u) with `NX` states and `NU` inputs, written once,
/// generic over the scalar, so that Jacobians come from automatic differentiation.
pub trait Model<const NX: usize, const NU: usize> {
    /// State names, in state order (e.g. `"x1"`), as used in files and logs.
    fn state_names(&self) -> [&'static str; NX];
    /// Input names, in input order.
    fn input_names(&self) -> [&'static str; NU];
    /// Units of the states, for people (e.g. `"m"`).
    fn state_units(&self) -> [&'static str; NX];
    /// Units of the inputs, for people.
    fn input_units(&self) -> [&'static str; NU];
    /// The state derivative ẋ = f(x, u).
    fn f<T: Scalar>(&self, x: &[T; NX], u: &[T; NU]) -> [T; NX];
}

/// The states and inputs that a flat map computes from a jet of flat outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatPoint<const NX: usize, const NU: usize> {
    /// States x = φₓ(z, ż, …).
    pub x: SVector<f64, NX>,
    /// Inputs u = φᵤ(z, ż, …).
    pub u: SVector<f64, NU>,
}

/// One set of flat outputs of a model with `NX` states and `NU` inputs (a flat system has as many
/// flat outputs as inputs). The flat outputs are measured states, named by their indices; the
/// reverse map takes a jet with `K` entries per output (values and `K − 1` derivatives).
pub trait FlatOutputSet<const NX: usize, const NU: usize, const K: usize>: Send + Sync {
    /// Short name of the set, used in residual names (`"alpha"`).
    fn name(&self) -> &'static str;
    /// The state indices that are this set's flat outputs, in jet row order.
    fn outputs(&self) -> [usize; NU];
    /// The reverse map: states and inputs from a jet of the flat outputs.
    fn reverse(&self, jet: &Jet<NU, K>) -> Result<FlatPoint<NX, NU>, FlatError>;
}

/// Checks that a value computed by a flat map is finite.
pub(crate) fn finite(quantity: &'static str, v: f64) -> Result<f64, FlatError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(FlatError::NonFinite { quantity })
    }
}
