//! An adaptive band: the residual's slow mean m is followed by an exponential moving average
//! until the residual alarms, and the alarm is on the departure from it:
//!
//! ```text
//! d_k = r_k − m_{k−1}                          (m₀ = r₀ at the first sample, so d₀ = 0)
//! statistic_k = |d_k| / scale;                 alarm when statistic_k > c
//! m_k = m_{k−1} + max(1/(k+1), dt/τ)·d_k       while not frozen
//! ```
//! For the first τ/dt samples m is the running mean of the samples so far (gain 1/(k+1)), then
//! the exponential average: started from one sample, the band's centre would carry that
//! sample's noise for about τ, and the first departures after `decision_start_s` would be
//! measured from it (the start-up false alarms of the first shipped design).
//! `scale` is the fault-free spread of d: its root mean square pooled over every sample of the
//! calibration runs, for the same τ. A bias that varies slowly compared with τ is absorbed by m
//! (it leaves a lag error of about τ × its rate of change in d), so the rule does not need the
//! bias box in its statistics; a step (or anything faster than τ) appears in d in full.
//!
//! m is frozen at the first alarm (and, in the FTC layer, at the layer's detection) so that a
//! slowly growing fault cannot be tracked away while it is being isolated. The price: a fault
//! that grows more slowly than the band can follow is never seen.

use crate::error::DesignError;
use serde::{Deserialize, Serialize};

/// The scenario's choice for the adaptive rule (what is not tuned from data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveDesign {
    /// Time constant τ of the moving average, s (at least the control sample time). Long
    /// compared with the estimator delay (a fault's residual rises over that delay and must
    /// not be absorbed), short compared with the time over which the mismatch bias changes.
    pub tau_s: f64,
}

/// Tuned adaptive-band parameters of one residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveParams {
    /// Time constant τ of the moving average, s.
    pub tau_s: f64,
    /// Fault-free root-mean-square of d = r − m, residual units.
    pub scale: f64,
    /// Alarm level c on |d|/scale (dimensionless).
    pub c: f64,
}

impl AdaptiveParams {
    pub(super) fn validate(&self, dt_s: f64) -> Result<(), DesignError> {
        super::check(
            "adaptive tau_s (at least the sample time)",
            self.tau_s,
            self.tau_s.is_finite() && self.tau_s >= dt_s,
        )?;
        super::check(
            "adaptive scale",
            self.scale,
            self.scale.is_finite() && self.scale > 0.0,
        )?;
        super::check("adaptive c", self.c, self.c > 0.0)
    }
}

/// The adaptive band's state.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Adaptive {
    gain: f64,
    /// Samples in the mean so far (counted up to 1/gain).
    samples: f64,
    inv_scale: f64,
    /// The followed mean m; `None` before the first sample.
    mean: Option<f64>,
    frozen: bool,
    /// Sign of the latest deviation r − m (+1: above the band's centre).
    direction: f64,
}

impl Adaptive {
    pub(super) fn new(p: &AdaptiveParams, dt_s: f64) -> Self {
        Self {
            gain: dt_s / p.tau_s,
            samples: 0.0,
            inv_scale: 1.0 / p.scale,
            mean: None,
            frozen: false,
            direction: 1.0,
        }
    }

    /// Takes one residual sample and the alarm level c; returns |d|/scale. Freezes m when the
    /// statistic exceeds c.
    pub(super) fn update(&mut self, r: f64, c: f64) -> f64 {
        let m = *self.mean.get_or_insert(r);
        let d = r - m;
        self.direction = if d < 0.0 { -1.0 } else { 1.0 };
        let statistic = d.abs() * self.inv_scale;
        if statistic / c > 1.0 {
            self.frozen = true;
        }
        if !self.frozen {
            self.samples = (self.samples + 1.0).min(1.0 / self.gain);
            self.mean = Some(m + (1.0 / self.samples).max(self.gain) * d);
        }
        statistic
    }

    /// Sign of the latest deviation from the band's centre (+1: above).
    pub(super) fn direction(&self) -> f64 {
        self.direction
    }

    /// Holds m from now on.
    pub(super) fn freeze(&mut self) {
        self.frozen = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band() -> Adaptive {
        Adaptive::new(
            &AdaptiveParams {
                tau_s: 1.0,
                scale: 0.5,
                c: 4.0,
            },
            0.1,
        )
    }

    #[test]
    fn the_mean_is_the_running_mean_for_tau_over_dt_samples_then_moves_a_tenth_of_the_way() {
        let mut a = band();
        assert_eq!(a.update(3.0, 4.0), 0.0);
        // d = 1, statistic 2, m ← mean(3, 4).
        assert!((a.update(4.0, 4.0) - 2.0).abs() < 1e-12);
        assert!((a.mean.unwrap_or(f64::NAN) - 3.5).abs() < 1e-12);
        // Ten samples (τ/dt) in all: m is their mean.
        let rest = [2.0, 5.0, 3.0, 4.0, 3.5, 2.5, 3.0, 4.0];
        for r in rest {
            a.update(r, 4.0);
        }
        let mean = (3.0 + 4.0 + rest.iter().sum::<f64>()) / 10.0;
        assert!((a.mean.unwrap_or(f64::NAN) - mean).abs() < 1e-12);
        // From then on the exponential average with gain dt/τ = 0.1.
        a.update(mean + 1.0, 4.0);
        assert!((a.mean.unwrap_or(f64::NAN) - (mean + 0.1)).abs() < 1e-12);
    }

    #[test]
    fn an_alarm_freezes_the_mean_for_good() {
        let mut a = band();
        a.update(0.0, 4.0);
        // d = 3, statistic 6 > c: m must stay at 0 through this and every later sample.
        for _ in 0..100 {
            assert!((a.update(3.0, 4.0) - 6.0).abs() < 1e-12);
        }
        assert_eq!(a.mean, Some(0.0));
    }

    #[test]
    fn an_external_freeze_holds_the_mean() {
        let mut a = band();
        a.update(1.0, 4.0);
        a.freeze();
        for _ in 0..10 {
            a.update(1.5, 4.0);
        }
        assert_eq!(a.mean, Some(1.0));
    }
}
