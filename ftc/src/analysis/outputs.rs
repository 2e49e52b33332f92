//! Candidate outputs z = h(x): what the flatness test and the numeric flat map differentiate.

use crate::error::AnalysisError;
use crate::flat::{FlatOutputSet, Scalar};
use std::marker::PhantomData;

/// Candidate outputs z = h(x) of a model with `NX` states: `NZ` functions of the state only,
/// written once, generic over the scalar, so that their time derivatives along ẋ = f(x, u) come
/// from automatic differentiation. (Flat outputs may in general also read u and its derivatives;
/// the analysis here covers the state-only outputs the thesis uses.)
pub trait Outputs<const NX: usize, const NZ: usize> {
    /// A label for tables, e.g. `"(x1, x3)"`; `state_names` are the model's, in state order.
    fn label(&self, state_names: &[&'static str; NX]) -> String;
    /// z = h(x), in the units of the outputs.
    fn h<T: Scalar>(&self, x: &[T; NX]) -> [T; NZ];
}

/// Outputs that are a subset of the states, z = (x_{i₁}, …, x_{i_NZ}), in the given order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateSubset<const NX: usize, const NZ: usize> {
    indices: [usize; NZ],
}

impl<const NX: usize, const NZ: usize> StateSubset<NX, NZ> {
    /// The outputs z_r = x_(indices(r)); each index must be below `NX` and appear once.
    pub fn new(indices: [usize; NZ]) -> Result<Self, AnalysisError> {
        for (r, &i) in indices.iter().enumerate() {
            if i >= NX || indices[..r].contains(&i) {
                return Err(AnalysisError::BadIndex {
                    what: "states",
                    index: i,
                    count: NX,
                });
            }
        }
        Ok(Self { indices })
    }

    /// The state indices, in output order.
    pub fn indices(&self) -> [usize; NZ] {
        self.indices
    }
}

impl<const NX: usize, const NZ: usize> Outputs<NX, NZ> for StateSubset<NX, NZ> {
    fn label(&self, state_names: &[&'static str; NX]) -> String {
        let names: Vec<&str> = self.indices.iter().map(|&i| state_names[i]).collect();
        format!("({})", names.join(", "))
    }
    fn h<T: Scalar>(&self, x: &[T; NX]) -> [T; NZ] {
        std::array::from_fn(|r| x[self.indices[r]])
    }
}

/// The outputs z = h(x) of a hand-written [`FlatOutputSet`] with jets of `K` entries, as
/// [`Outputs`]: lets the analysis test a set's h and compare a numeric map with its reverse map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetOutputs<S, const K: usize> {
    set: S,
    jet: PhantomData<[(); K]>,
}

impl<S, const K: usize> SetOutputs<S, K> {
    /// Wraps `set`.
    pub fn new(set: S) -> Self {
        Self {
            set,
            jet: PhantomData,
        }
    }
}

impl<S: FlatOutputSet<NX, NU, K>, const NX: usize, const NU: usize, const K: usize> Outputs<NX, NU>
    for SetOutputs<S, K>
{
    fn label(&self, _state_names: &[&'static str; NX]) -> String {
        self.set.name().to_string()
    }
    fn h<T: Scalar>(&self, x: &[T; NX]) -> [T; NU] {
        self.set.h(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsets_reject_bad_indices_and_read_their_states() {
        assert!(StateSubset::<3, 2>::new([0, 3]).is_err());
        assert!(StateSubset::<3, 2>::new([1, 1]).is_err());
        let s = StateSubset::<3, 2>::new([2, 0]).expect("valid");
        assert_eq!(s.h(&[1.0, 2.0, 3.0]), [3.0, 1.0]);
        assert_eq!(s.label(&["a", "b", "c"]), "(c, a)");
    }
}
