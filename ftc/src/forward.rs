//! The forward flat map: the jet of the flat outputs (z, ż, …, z⁽ᴷ⁻¹⁾) at a state, an input
//! and the input's time derivatives, along ẋ = f(x, u).
//!
//! The reverse map of a [`FlatSet`] goes from a jet to (x, u); this goes back.
//! Together they are the pair a trajectory planner such as python-control's `flatsys` needs.
//!
//! Time is carried by [`TimeSeries`]: six nested dual numbers whose infinitesimals all stand
//! for t, so a scalar holds a function's value and its first six time derivatives at t = 0
//! exactly (no truncation error, no finite differences). The state's derivatives are found one
//! order at a time: with x(t) known to order k − 1, f(x(t), u(t)) is known to order k − 1, and
//! its coefficient of order k − 1 is x⁽ᵏ⁾.

use crate::error::ForwardError;
use crate::flat::{FlatSet, Model, finite};
use crate::jet::Jet;
use num_dual::Dual;

/// A scalar that carries a function of time and its first [`TIME_ORDER`] derivatives at t = 0:
/// six nested dual numbers, every infinitesimal standing for t.
pub type TimeSeries = Dual<Dual<Dual<Dual<Dual<Dual<f64>>>>>>;

/// Highest time derivative a [`TimeSeries`] carries.
pub const TIME_ORDER: usize = 6;

/// Functions of time as nested dual numbers: built from derivatives at t = 0 and read back.
trait Derivatives: Sized {
    /// The function whose k-th derivative at t = 0 is `d[k]` (0 beyond the slice).
    fn from_derivatives(d: &[f64]) -> Self;
    /// Its k-th derivative at t = 0 (k ≤ the nesting depth).
    fn derivative(&self, k: usize) -> f64;
}

impl Derivatives for f64 {
    fn from_derivatives(d: &[f64]) -> Self {
        d.first().copied().unwrap_or(0.0)
    }
    fn derivative(&self, k: usize) -> f64 {
        if k == 0 { *self } else { 0.0 }
    }
}

impl<T: Derivatives + num_dual::DualNum<Primitive = f64>> Derivatives for Dual<T> {
    // p(t) at t = ε + t' is p(t') + ε·p′(t'): the value part is p, the ε part p′ (the
    // derivatives shifted by one).
    fn from_derivatives(d: &[f64]) -> Self {
        let shifted = d.get(1..).unwrap_or(&[]);
        Dual::new(T::from_derivatives(d), T::from_derivatives(shifted))
    }
    fn derivative(&self, k: usize) -> f64 {
        if k == 0 {
            self.re.derivative(0)
        } else {
            self.eps.derivative(k - 1)
        }
    }
}

/// The jet of `set`'s outputs along `model` at state `x` and input `u`, whose time derivatives
/// are `input_derivatives[0]` = u̇, `[1]` = ü, … (missing ones are zero: the input at rest).
/// Row i of the result is z_i and its derivatives up to z_i⁽ᴷ⁻¹⁾, in the outputs' units per
/// second^k.
///
/// Errors when K − 1 exceeds [`TIME_ORDER`], when more input derivatives are given than the
/// jet reads (K − 2), or when an entry is not finite.
pub fn forward_jet<M, const NX: usize, const NU: usize, const K: usize>(
    model: &M,
    set: &dyn FlatSet<NX, NU, K>,
    x: &[f64; NX],
    u: &[f64; NU],
    input_derivatives: &[[f64; NU]],
) -> Result<Jet<NU, K>, ForwardError>
where
    M: Model<NX, NU>,
{
    perturbed_jet(
        model,
        set,
        x,
        u,
        input_derivatives,
        &JetPerturbation::default(),
    )
}

/// An added rate of the state, Δẋ(t) from the state and input as functions of time (e.g. an
/// unknown input g(x, u)·d(t), with d built by [`time_series`]).
pub type AddedRate<'a, const NX: usize, const NU: usize> =
    &'a dyn Fn(&[TimeSeries; NX], &[TimeSeries; NU]) -> [TimeSeries; NX];

/// What changes the jet of [`perturbed_jet`] from the model's own: a rate added to ẋ (an
/// unknown input), and an offset of one state as the outputs read it (a sensor fault).
#[derive(Clone, Copy, Default)]
pub struct JetPerturbation<'a, const NX: usize, const NU: usize> {
    /// Added to ẋ = f(x, u) along the whole jet.
    pub rate: Option<AddedRate<'a, NX, NU>>,
    /// `(k, d)`: the outputs read state k plus an offset whose derivatives at t = 0 are `d`
    /// (`d[0]` its value, in the state's unit; missing ones zero).
    pub offset: Option<(usize, &'a [f64])>,
}

/// The function of time whose derivatives at t = 0 are `derivatives` (`[0]` its value; missing
/// ones, up to [`TIME_ORDER`], are zero), as a [`TimeSeries`].
pub fn time_series(derivatives: &[f64]) -> TimeSeries {
    TimeSeries::from_derivatives(derivatives)
}

/// The value at t = 0 of a function of time.
pub fn series_value(s: &TimeSeries) -> f64 {
    s.derivative(0)
}

/// [`forward_jet`] along ẋ = f(x, u) + Δẋ with the outputs reading the states plus an offset,
/// as `perturbation` says: the jet a set's reverse map is given when an unknown input acts on
/// the plant or a sensor is faulty. Same errors as [`forward_jet`].
pub fn perturbed_jet<M, const NX: usize, const NU: usize, const K: usize>(
    model: &M,
    set: &dyn FlatSet<NX, NU, K>,
    x: &[f64; NX],
    u: &[f64; NU],
    input_derivatives: &[[f64; NU]],
    perturbation: &JetPerturbation<'_, NX, NU>,
) -> Result<Jet<NU, K>, ForwardError>
where
    M: Model<NX, NU>,
{
    if K > TIME_ORDER + 1 {
        return Err(ForwardError::JetTooLong {
            entries: K,
            max: TIME_ORDER + 1,
        });
    }
    let max = K.saturating_sub(2);
    if input_derivatives.len() > max {
        return Err(ForwardError::TooManyInputDerivatives {
            given: input_derivatives.len(),
            entries: K,
            max,
        });
    }
    let us: [TimeSeries; NU] = std::array::from_fn(|j| {
        let mut d = vec![u[j]];
        d.extend(input_derivatives.iter().map(|du| du[j]));
        TimeSeries::from_derivatives(&d)
    });
    let mut xd: [Vec<f64>; NX] = std::array::from_fn(|i| vec![x[i]]);
    for k in 1..K {
        let xs: [TimeSeries; NX] = std::array::from_fn(|i| TimeSeries::from_derivatives(&xd[i]));
        let mut dx = model.f(&xs, &us);
        if let Some(rate) = perturbation.rate {
            for (d, r) in dx.iter_mut().zip(rate(&xs, &us)) {
                *d += r;
            }
        }
        for (d, f) in xd.iter_mut().zip(&dx) {
            d.push(f.derivative(k - 1));
        }
    }
    let mut xs: [TimeSeries; NX] = std::array::from_fn(|i| TimeSeries::from_derivatives(&xd[i]));
    if let Some((k, d)) = perturbation.offset
        && let Some(xk) = xs.get_mut(k)
    {
        *xk += TimeSeries::from_derivatives(d);
    }
    let z = set.output_series(&xs);
    let mut jet = Jet::<NU, K>::zeros();
    for (i, zi) in z.iter().enumerate() {
        for k in 0..K {
            jet[(i, k)] = finite("flat-output derivative", zi.derivative(k))?;
        }
    }
    Ok(jet)
}
