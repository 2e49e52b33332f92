//! Flat systems: models ẋ = f(x, u) and their flat-output sets z = h(x).
//!
//! A set is written once, as [`FlatOutputSet`]: the outputs `h` generic over the scalar (so
//! their Jacobian comes from automatic differentiation) and the reverse map from a jet of the
//! outputs to all states and inputs. The FTC layer holds sets as `Box<dyn FlatSet>`, the
//! object-safe view every [`FlatOutputSet`] gets for free.

use crate::error::FlatError;
use crate::forward::TimeSeries;
use crate::jet::Jet;
use nalgebra::{SMatrix, SVector};
use num_dual::{Dual64, DualNum};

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

impl<const NX: usize, const NU: usize> FlatPoint<NX, NU> {
    /// The point of states `x` and inputs `u`, in state and input order.
    pub fn new(x: [f64; NX], u: [f64; NU]) -> Self {
        Self {
            x: SVector::from(x),
            u: SVector::from(u),
        }
    }
}

/// One set of flat outputs z = h(x) of a model with `NX` states and `NU` inputs (a flat system
/// has as many flat outputs as inputs), with its reverse map from a jet of `K` entries per output
/// (values and `K − 1` derivatives) to every state and input.
pub trait FlatOutputSet<const NX: usize, const NU: usize, const K: usize>: Send + Sync {
    /// Short name of the set, used in residual names (`"alpha"`).
    fn name(&self) -> &'static str;
    /// Units of the outputs, for people (e.g. `["m", "m"]`).
    fn output_units(&self) -> [&'static str; NU];
    /// The outputs z = h(x) written out for people, in plain Unicode (e.g.
    /// `"(y − x·tan θ, θ)"`). Default: empty (the testbed then names the states they read).
    fn outputs(&self) -> &'static str {
        ""
    }
    /// The flat outputs z = h(x), in jet row order, generic over the scalar (not callable on a
    /// `dyn` set: use [`FlatSet::output`] there).
    fn h<T: Scalar>(&self, x: &[T; NX]) -> [T; NU]
    where
        Self: Sized;
    /// The reverse map: states and inputs from a jet of the flat outputs.
    fn reverse(&self, jet: &Jet<NU, K>) -> Result<FlatPoint<NX, NU>, FlatError>;
    /// The reverse map with a guess of the answer (the last tick's), for maps that solve for it
    /// iteratively. Default: [`reverse`](Self::reverse), which needs no guess.
    fn reverse_near(
        &self,
        jet: &Jet<NU, K>,
        _guess: &FlatPoint<NX, NU>,
    ) -> Result<FlatPoint<NX, NU>, FlatError> {
        self.reverse(jet)
    }
}

/// The object-safe view of a [`FlatOutputSet`] that the FTC layer and the signature tables hold
/// (`Box<dyn FlatSet<…>>`); implemented for every [`FlatOutputSet`]. It adds to the set's own
/// methods (name, units, reverse maps, callable on the box through the supertrait) the outputs
/// z = h(x) at `f64` and their Jacobian; it has no methods of the same names, so a type that
/// implements [`FlatOutputSet`] can be used with both traits in scope.
pub trait FlatSet<const NX: usize, const NU: usize, const K: usize>:
    FlatOutputSet<NX, NU, K>
{
    /// z = h(x).
    fn output(&self, x: &SVector<f64, NX>) -> SVector<f64, NU>;
    /// ∂h/∂x at `x`, by automatic differentiation (row: output, column: state).
    fn output_jacobian(&self, x: &SVector<f64, NX>) -> SMatrix<f64, NU, NX>;
    /// z = h(x(t)) for states given as functions of time, for the forward map
    /// ([`forward_jet`](crate::forward::forward_jet)).
    fn output_series(&self, x: &[TimeSeries; NX]) -> [TimeSeries; NU];
}

impl<S: FlatOutputSet<NX, NU, K>, const NX: usize, const NU: usize, const K: usize>
    FlatSet<NX, NU, K> for S
{
    fn output(&self, x: &SVector<f64, NX>) -> SVector<f64, NU> {
        SVector::from(self.h(&x.data.0[0]))
    }
    fn output_jacobian(&self, x: &SVector<f64, NX>) -> SMatrix<f64, NU, NX> {
        let mut jac = SMatrix::<f64, NU, NX>::zeros();
        for col in 0..NX {
            let xd: [Dual64; NX] =
                std::array::from_fn(|j| Dual64::new(x[j], if j == col { 1.0 } else { 0.0 }));
            for (row, z) in self.h(&xd).iter().enumerate() {
                jac[(row, col)] = z.eps;
            }
        }
        jac
    }
    fn output_series(&self, x: &[TimeSeries; NX]) -> [TimeSeries; NU] {
        self.h(x)
    }
}

/// Deterministic probe states for structure detection (which states an output reads): values
/// spread over (0.2, 0.95) with no two equal, so that products and differences of states are
/// non-zero.
fn probe_states<const NX: usize>() -> [SVector<f64, NX>; 3] {
    std::array::from_fn(|p| {
        SVector::from_fn(|j, _| {
            let v = 0.2 + 0.75 * ((0.618_033_988_75 * (j as f64 + 1.0) + 0.29 * p as f64) % 1.0);
            v + 1e-3 * j as f64
        })
    })
}

/// Which states each output of `set` reads: `reads[r][k]` when ∂h_r/∂x_k is non-zero (or not a
/// number) at any of `points`, or at the built-in probe states when `points` is empty.
pub fn output_reads<const NX: usize, const NU: usize, const K: usize>(
    set: &dyn FlatSet<NX, NU, K>,
    points: &[SVector<f64, NX>],
) -> [[bool; NX]; NU] {
    let probes = probe_states::<NX>();
    let points = if points.is_empty() {
        &probes[..]
    } else {
        points
    };
    let mut reads = [[false; NX]; NU];
    for x in points {
        let jac = set.output_jacobian(x);
        for (r, row) in reads.iter_mut().enumerate() {
            for (k, read) in row.iter_mut().enumerate() {
                let d = jac[(r, k)];
                *read |= d != 0.0 || d.is_nan();
            }
        }
    }
    reads
}

/// For each output of `set`, the state it is identically equal to (h_r(x) = x_k), if any:
/// checked at the built-in probe states (value and gradient). The FTC layer then reuses that
/// state's derivative estimator instead of running a second, identical one.
pub fn plain_state_outputs<const NX: usize, const NU: usize, const K: usize>(
    set: &dyn FlatSet<NX, NU, K>,
) -> [Option<usize>; NU] {
    let probes = probe_states::<NX>();
    std::array::from_fn(|r| {
        (0..NX).find(|&k| {
            probes.iter().all(|x| {
                let jac = set.output_jacobian(x);
                set.output(x)[r] == x[k] && (0..NX).all(|j| jac[(r, j)] == f64::from(j == k))
            })
        })
    })
}

/// Checks that a value computed by a flat map is finite.
pub(crate) fn finite(quantity: &'static str, v: f64) -> Result<f64, FlatError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(FlatError::NonFinite { quantity })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar car-like set z = (y − x·tan θ, θ) over states (x, y, θ): not plain states.
    struct Skewed;
    impl FlatOutputSet<3, 2, 1> for Skewed {
        fn name(&self) -> &'static str {
            "skewed"
        }
        fn output_units(&self) -> [&'static str; 2] {
            ["m", "rad"]
        }
        fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
            [x[1] - x[0] * x[2].tan(), x[2]]
        }
        fn reverse(&self, _jet: &Jet<2, 1>) -> Result<FlatPoint<3, 2>, FlatError> {
            Err(FlatError::NonFinite { quantity: "unused" })
        }
    }

    #[test]
    fn jacobian_of_h_matches_the_analytic_derivative() {
        let x = SVector::<f64, 3>::new(0.7, -0.2, 0.3);
        let jac = FlatSet::output_jacobian(&Skewed, &x);
        let tan = 0.3f64.tan();
        let expected = [[-tan, 1.0, -0.7 * (1.0 + tan * tan)], [0.0, 0.0, 1.0]];
        for (r, row) in expected.iter().enumerate() {
            for (k, e) in row.iter().enumerate() {
                assert!((jac[(r, k)] - e).abs() < 1e-14, "{r},{k}: {}", jac[(r, k)]);
            }
        }
    }

    #[test]
    fn structure_is_read_from_h() {
        let reads = output_reads(&Skewed, &[]);
        assert_eq!(reads, [[true, true, true], [false, false, true]]);
        // At θ = 0 the first output does not read x.
        let at_zero = output_reads(&Skewed, &[SVector::<f64, 3>::new(0.7, 0.1, 0.0)]);
        assert_eq!(at_zero[0], [false, true, true]);
        assert_eq!(plain_state_outputs(&Skewed), [None, Some(2)]);
    }

    #[test]
    fn both_traits_in_scope_call_one_reverse_on_a_set_and_its_box() {
        // With `FlatOutputSet` and `FlatSet` both imported (as here), `reverse` and `name` on a
        // set and on its box are one method each (no E0034).
        let jet = Jet::<2, 1>::zeros();
        assert!(Skewed.reverse(&jet).is_err());
        let boxed: Box<dyn FlatSet<3, 2, 1>> = Box::new(Skewed);
        assert!(
            boxed
                .reverse_near(&jet, &FlatPoint::new([0.0; 3], [0.0; 2]))
                .is_err()
        );
        assert_eq!(boxed.name(), Skewed.name());
        assert_eq!(boxed.output(&SVector::from([0.7, 0.1, 0.0]))[0], 0.1);
    }
}
