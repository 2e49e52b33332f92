//! A flat-output set's forward and reverse maps over plain slices: the view a trajectory
//! planner outside Rust (python-control's `flatsys.FlatSystem`) calls.
//!
//! The flag of a set is one row per flat output: the output and its time derivatives up to
//! order K − 1 (`flag[i][k]` = z_i⁽ᵏ⁾, in the output's unit per second^k), as
//! [`forward_jet`] computes it and the set's reverse map reads it.

use anyhow::{Result, bail};
use flatbed_ftc::{FlatSet, Jet, Model, forward_jet};

/// The maps of one flat-output set of a system, with the system's nominal model parameters.
/// States and inputs are in the system's order and units ([`SystemInfo`](super::SystemInfo)).
pub trait FlatMaps: Send + Sync {
    /// The set's name (`"alpha"`).
    fn set(&self) -> &'static str;
    /// The outputs written out for people (e.g. `"(x1, x3)"`).
    fn outputs(&self) -> &'static str;
    /// The outputs' units.
    fn output_units(&self) -> Vec<&'static str>;
    /// Number of states NX.
    fn states(&self) -> usize;
    /// Number of inputs NU (= flat outputs).
    fn inputs(&self) -> usize;
    /// Entries per output of the flag, K (the output and K − 1 derivatives).
    fn flag_len(&self) -> usize;
    /// The flag at state `x` and input `u` whose time derivatives are `input_derivatives` (u̇,
    /// ü, …, at most K − 2 of them; missing ones are zero: the input at rest).
    fn forward(
        &self,
        x: &[f64],
        u: &[f64],
        input_derivatives: &[Vec<f64>],
    ) -> Result<Vec<Vec<f64>>>;
    /// The state and input of a flag (NU rows of K entries).
    fn reverse(&self, flag: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>)>;
}

/// The maps of every set, in the system's order, each on a model made by `model`.
pub(crate) fn of_sets<M, const NX: usize, const NU: usize, const K: usize>(
    model: impl Fn() -> M,
    sets: Vec<Box<dyn FlatSet<NX, NU, K>>>,
) -> Vec<Box<dyn FlatMaps>>
where
    M: Model<NX, NU> + Send + Sync + 'static,
{
    sets.into_iter()
        .map(|set| {
            Box::new(SetMaps {
                model: model(),
                set,
            }) as Box<dyn FlatMaps>
        })
        .collect()
}

/// One set and the model its forward map differentiates along.
struct SetMaps<M, const NX: usize, const NU: usize, const K: usize> {
    model: M,
    set: Box<dyn FlatSet<NX, NU, K>>,
}

/// `values` as an array of `N`, or an error naming `what` and both lengths.
fn exactly<const N: usize>(what: &str, values: &[f64]) -> Result<[f64; N]> {
    match <[f64; N]>::try_from(values) {
        Ok(a) => Ok(a),
        Err(_) => bail!("{what} has {} entries, the system has {N}", values.len()),
    }
}

impl<M, const NX: usize, const NU: usize, const K: usize> FlatMaps for SetMaps<M, NX, NU, K>
where
    M: Model<NX, NU> + Send + Sync,
{
    fn set(&self) -> &'static str {
        self.set.name()
    }
    fn outputs(&self) -> &'static str {
        self.set.outputs()
    }
    fn output_units(&self) -> Vec<&'static str> {
        self.set.output_units().to_vec()
    }
    fn states(&self) -> usize {
        NX
    }
    fn inputs(&self) -> usize {
        NU
    }
    fn flag_len(&self) -> usize {
        K
    }
    fn forward(
        &self,
        x: &[f64],
        u: &[f64],
        input_derivatives: &[Vec<f64>],
    ) -> Result<Vec<Vec<f64>>> {
        let x = exactly::<NX>("the state x", x)?;
        let u = exactly::<NU>("the input u", u)?;
        let du = input_derivatives
            .iter()
            .enumerate()
            .map(|(k, d)| exactly::<NU>(&format!("input derivative {}", k + 1), d))
            .collect::<Result<Vec<_>>>()?;
        let jet = forward_jet(&self.model, self.set.as_ref(), &x, &u, &du)?;
        Ok((0..NU)
            .map(|i| (0..K).map(|k| jet[(i, k)]).collect())
            .collect())
    }
    fn reverse(&self, flag: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>)> {
        if flag.len() != NU {
            bail!(
                "the flag has {} rows, the set has {NU} flat outputs",
                flag.len()
            );
        }
        let mut jet = Jet::<NU, K>::zeros();
        for (i, row) in flag.iter().enumerate() {
            if row.len() != K {
                bail!(
                    "row {i} of the flag has {} entries, the set's flag has {K} (the output and \
                     {} derivatives)",
                    row.len(),
                    K - 1
                );
            }
            for (k, v) in row.iter().enumerate() {
                jet[(i, k)] = *v;
            }
        }
        let p = self.set.reverse(&jet)?;
        Ok((p.x.iter().copied().collect(), p.u.iter().copied().collect()))
    }
}
