//! Sensor and actuator chains: white noise, saturation and injected faults between the true
//! world and what the vehicle's computer sees or commands.

use crate::faults::FaultProfile;
use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Seeded Gaussian white noise, reproducible across platforms (ChaCha8).
#[derive(Debug, Clone)]
pub struct WhiteNoise {
    rng: ChaCha8Rng,
    unit: Normal<f64>,
}

impl WhiteNoise {
    /// A generator from a seed; distinct `stream`s from one seed are independent.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        // A standard normal distribution always exists.
        let unit = Normal::new(0.0, 1.0).unwrap_or_else(|_| unreachable!("N(0, 1) is valid"));
        Self { rng, unit }
    }

    /// One sample of N(0, σ²).
    pub fn sample(&mut self, sigma: f64) -> f64 {
        if sigma == 0.0 {
            0.0
        } else {
            sigma * self.unit.sample(&mut self.rng)
        }
    }
}

/// What a chain remembers per channel for its faults: the last value it output (what a
/// stuck-at fault holds) and the deviation its fault caused at the last call.
#[derive(Debug, Clone)]
struct FaultMemory<const N: usize> {
    last: [Option<f64>; N],
    effect: [f64; N],
}

impl<const N: usize> FaultMemory<N> {
    fn new() -> Self {
        Self {
            last: [None; N],
            effect: [0.0; N],
        }
    }

    /// Channel `i`'s output for its fault-free value `nominal` at `t_s`.
    fn pass(&mut self, fault: Option<&FaultProfile>, i: usize, nominal: f64, t_s: f64) -> f64 {
        let (out, effect) = match fault {
            None => (nominal, 0.0),
            Some(f) => {
                let v = f.value_at(t_s);
                // Nothing output yet: a fault stuck from the first call holds this value.
                let held = self.last[i].unwrap_or(nominal);
                (v.apply(nominal, held), v.effect(nominal, held))
            }
        };
        self.last[i] = Some(out);
        self.effect[i] = effect;
        out
    }
}

/// Measures an `N`-vector: adds white noise of standard deviation `sigma[i]` to channel i, then
/// applies at most one fault per channel.
///
/// Every call draws one noise sample per channel in channel order, whatever the faults do (a
/// stuck channel too), so faults never shift the noise realisation. A stuck-at fault holds the
/// channel's last output before its onset, noise included.
#[derive(Debug, Clone)]
pub struct SensorChain<const N: usize> {
    /// Noise standard deviation per channel, in the channel's units.
    pub sigma: [f64; N],
    /// Injected fault per channel.
    pub faults: [Option<FaultProfile>; N],
    noise: WhiteNoise,
    memory: FaultMemory<N>,
}

impl<const N: usize> SensorChain<N> {
    /// A chain with noise `sigma` seeded by `(seed, stream)` and no faults.
    pub fn new(sigma: [f64; N], seed: u64, stream: u64) -> Self {
        Self {
            sigma,
            faults: [None; N],
            noise: WhiteNoise::new(seed, stream),
            memory: FaultMemory::new(),
        }
    }

    /// The measurement of `truth` at time `t_s` (s). Does not allocate.
    pub fn measure(&mut self, truth: &SVector<f64, N>, t_s: f64) -> SVector<f64, N> {
        SVector::from_fn(|i, _| {
            let noisy = truth[i] + self.noise.sample(self.sigma[i]);
            self.memory.pass(self.faults[i].as_ref(), i, noisy, t_s)
        })
    }

    /// Per channel, the deviation the fault caused at the last [`measure`](Self::measure):
    /// measurement − (truth + noise), in the channel's units; 0 without a fault. The fault truth
    /// of any profile, a stuck-at's held value included.
    pub fn fault_effect(&self) -> &[f64; N] {
        &self.memory.effect
    }
}

/// Turns commands into actuator values: saturates each channel to `[min[i], max[i]]`, then
/// applies at most one fault per channel (a faulty pump delivers what it delivers, even beyond
/// its nominal range). A stuck-at fault holds the value last applied before its onset.
#[derive(Debug, Clone)]
pub struct ActuatorChain<const N: usize> {
    /// Lower limit per channel, in the channel's units.
    pub min: [f64; N],
    /// Upper limit per channel, in the channel's units.
    pub max: [f64; N],
    /// Injected fault per channel.
    pub faults: [Option<FaultProfile>; N],
    memory: FaultMemory<N>,
}

impl<const N: usize> ActuatorChain<N> {
    /// A chain with limits and no faults.
    pub fn new(min: [f64; N], max: [f64; N]) -> Self {
        Self {
            min,
            max,
            faults: [None; N],
            memory: FaultMemory::new(),
        }
    }

    /// Saturates a command to the limits (what a healthy actuator can do). Never panics: a NaN
    /// command stays NaN (the plant reports the divergence), and limits that are not an
    /// interval give one of the limits.
    pub fn saturate(&self, u: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::from_fn(|i, _| flatbed_ftc::controller::saturate(u[i], self.min[i], self.max[i]))
    }

    /// The value the plant receives for command `u` at `t_s` (s). Mutable because a stuck-at
    /// fault remembers the last applied value. Does not allocate.
    pub fn apply(&mut self, u: &SVector<f64, N>, t_s: f64) -> SVector<f64, N> {
        let s = self.saturate(u);
        SVector::from_fn(|i, _| self.memory.pass(self.faults[i].as_ref(), i, s[i], t_s))
    }

    /// Per channel, the deviation the fault caused at the last [`apply`](Self::apply): applied −
    /// saturated command, in the channel's units; 0 without a fault.
    pub fn fault_effect(&self) -> &[f64; N] {
        &self.memory.effect
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_noise_and_streams_differ() {
        let mut a = WhiteNoise::new(7, 0);
        let mut b = WhiteNoise::new(7, 0);
        let mut c = WhiteNoise::new(7, 1);
        let va: Vec<f64> = (0..5).map(|_| a.sample(1.0)).collect();
        let vb: Vec<f64> = (0..5).map(|_| b.sample(1.0)).collect();
        let vc: Vec<f64> = (0..5).map(|_| c.sample(1.0)).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
    }

    #[test]
    fn noise_has_the_requested_spread() {
        let mut n = WhiteNoise::new(1, 0);
        let k = 100_000;
        let var: f64 = (0..k).map(|_| n.sample(0.5).powi(2)).sum::<f64>() / k as f64;
        assert!((var.sqrt() - 0.5).abs() < 0.01, "{}", var.sqrt());
    }

    #[test]
    fn actuators_saturate_before_faults() {
        let mut a = ActuatorChain::<2>::new([0.0, 0.0], [1.0, 1.0]);
        let u = SVector::<f64, 2>::new(1.5, -0.2);
        assert_eq!(a.apply(&u, 0.0), SVector::<f64, 2>::new(1.0, 0.0));
        a.faults[0] = Some(crate::faults::FaultProfile::step_or_ramp(
            crate::faults::FaultKind::Multiplicative,
            -0.2,
            0.0,
            0.0,
        ));
        assert!((a.apply(&u, 1.0)[0] - 0.8).abs() < 1e-15);
    }

    #[test]
    fn saturation_never_panics_on_nan_or_reversed_limits() {
        // `f64::clamp` panics on these; the fields are public, so they can be set so.
        let a = ActuatorChain::<2>::new([0.0, f64::NAN], [-1.0, 1.0]);
        let s = a.saturate(&SVector::<f64, 2>::new(0.5, f64::NAN));
        assert!(s[0] == 0.0 || s[0] == -1.0, "{s}");
        assert!(s[1].is_nan(), "a NaN command is passed on, not hidden: {s}");
    }
}
