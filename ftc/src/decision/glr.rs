//! Window-limited GLR for a change in mean of unknown size and sign (Willsky & Jones 1976; Lai
//! 1995) on the standardised residual s = (r − μ₀)/σ₀:
//!
//! ```text
//! statistic_k = max over j = k−W+1 … k of (Σ_{i=j..k} sᵢ)² / (2(k − j + 1))
//! ```
//! For iid unit-variance s this is the log-likelihood ratio of "the mean changed to the
//! maximum-likelihood value at the maximum-likelihood time j" against "no change", with the
//! change time restricted to the last W samples (fewer at the start). Alarm when it exceeds h.
//!
//! The window is a ring buffer allocated once; each update sums the window backwards from the
//! newest sample (O(W) per sample, no running prefix sums that would lose digits over a long
//! run). At W = 600 (60 s at 0.1 s) that is the costliest rule by far; see the tick benchmark.

use crate::error::DesignError;
use serde::{Deserialize, Serialize};

/// The scenario's choice for the GLR rule (what is not tuned from data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlrDesign {
    /// Window length, s (rounded to a whole number of control samples, at least one). Several
    /// estimator delays, so that a fault's residual has settled inside the window.
    pub window_s: f64,
}

/// Tuned GLR parameters of one residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlrParams {
    /// Fault-free mean μ₀, residual units (pooled over the calibration runs).
    pub mean: f64,
    /// Fault-free standard deviation σ₀, residual units (pooled over the calibration runs, so
    /// it includes the spread of the mismatch bias between runs).
    pub sigma: f64,
    /// Window length, s.
    pub window_s: f64,
    /// Alarm level h on the statistic (dimensionless, a log-likelihood ratio for iid s).
    pub h: f64,
}

impl GlrParams {
    pub(super) fn validate(&self) -> Result<(), DesignError> {
        super::check("GLR mean", self.mean, self.mean.is_finite())?;
        super::check(
            "GLR sigma",
            self.sigma,
            self.sigma.is_finite() && self.sigma > 0.0,
        )?;
        super::check(
            "GLR window_s",
            self.window_s,
            self.window_s.is_finite() && self.window_s > 0.0,
        )?;
        super::check("GLR h", self.h, self.h > 0.0)
    }
}

/// The number of samples of a window of `window_s` at sample time `dt_s` (at least one).
pub(super) fn window_samples(window_s: f64, dt_s: f64) -> usize {
    // Float-to-int `as` saturates; the window was validated finite and positive.
    ((window_s / dt_s).round() as usize).max(1)
}

/// The GLR's state: the last W standardised samples.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Glr {
    mean: f64,
    inv_sigma: f64,
    /// Ring buffer of s; `head` is the slot the next sample goes to.
    window: Vec<f64>,
    head: usize,
    filled: usize,
    /// 1/(2n) for n = 1 … W (a multiplication per change time instead of a division).
    inv_two_n: Vec<f64>,
    /// Sign of the window sum that gave the latest statistic (+1: the mean rose).
    direction: f64,
}

impl Glr {
    pub(super) fn new(p: &GlrParams, dt_s: f64) -> Self {
        let w = window_samples(p.window_s, dt_s);
        Self {
            mean: p.mean,
            inv_sigma: 1.0 / p.sigma,
            window: vec![0.0; w],
            head: 0,
            filled: 0,
            inv_two_n: (1..=w).map(|n| 1.0 / (2.0 * n as f64)).collect(),
            direction: 1.0,
        }
    }

    /// Takes one residual sample; returns the statistic over the window.
    pub(super) fn update(&mut self, r: f64) -> f64 {
        let w = self.window.len();
        self.window[self.head] = (r - self.mean) * self.inv_sigma;
        self.head = (self.head + 1) % w;
        self.filled = (self.filled + 1).min(w);
        // Newest first: slots head−1 … 0, then w−1 … head; before the window is full the
        // first part holds exactly the samples taken so far and the second is unused.
        let (recent, earlier) = self.window.split_at(self.head);
        let earlier = &earlier[earlier.len() - (self.filled - recent.len())..];
        let mut sum = 0.0;
        let mut best = 0.0f64;
        let mut best_sum = 0.0f64;
        for (s, inv) in recent
            .iter()
            .rev()
            .chain(earlier.iter().rev())
            .zip(&self.inv_two_n)
        {
            sum += s;
            let stat = sum * sum * inv;
            if stat > best {
                best = stat;
                best_sum = sum;
            }
        }
        self.direction = if best_sum < 0.0 { -1.0 } else { 1.0 };
        best
    }

    /// Sign of the change of mean behind the latest statistic (+1: up).
    pub(super) fn direction(&self) -> f64 {
        self.direction
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_rounds_to_whole_samples_and_keeps_at_least_one() {
        assert_eq!(window_samples(30.0, 0.1), 300);
        assert_eq!(window_samples(0.004, 0.01), 1);
        assert_eq!(window_samples(0.016, 0.01), 2);
    }

    #[test]
    fn a_step_inside_the_window_is_located_and_sized() {
        // 5 samples at 0 then 4 at 3σ: the best change time is the step, statistic 4·9/2.
        let p = GlrParams {
            mean: 0.0,
            sigma: 1.0,
            window_s: 1.0,
            h: 1.0,
        };
        let mut g = Glr::new(&p, 0.1);
        let mut stat = 0.0;
        for k in 0..9 {
            stat = g.update(if k < 5 { 0.0 } else { 3.0 });
        }
        assert!((stat - 18.0).abs() < 1e-12, "{stat}");
    }
}
