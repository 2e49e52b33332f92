//! Two-sided CUSUM for a change in mean of the standardised residual (Page 1954).
//!
//! ```text
//! s  = (r − μ₀)/σ₀
//! g⁺ ← max(0, g⁺ + s − κ),   g⁻ ← max(0, g⁻ − s − κ),   g⁺ = g⁻ = 0 at the first sample
//! statistic = max(g⁺, g⁻);   alarm when statistic > h
//! ```
//! κ is the drift in σ₀ units (half the smallest mean change, in σ₀, that the rule is meant to
//! detect). A persistent offset b (in σ₀) with |b| > κ makes the statistic grow by |b| − κ per
//! sample without bound, so a bias inside the fault-free box that exceeds κ makes h depend on
//! the run length; κ should cover the bias box (see the module doc of `decision`).

use crate::error::DesignError;
use serde::{Deserialize, Serialize};

/// The scenario's choice for the CUSUM rule (what is not tuned from data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CusumDesign {
    /// Drift κ, in units of the fault-free standard deviation σ₀ (half the smallest mean change
    /// to detect, in σ₀). Default 0.5 (a change of one σ₀).
    pub drift_sigma: f64,
}

impl Default for CusumDesign {
    fn default() -> Self {
        Self { drift_sigma: 0.5 }
    }
}

/// Tuned CUSUM parameters of one residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CusumParams {
    /// Fault-free mean μ₀, residual units (pooled over the calibration runs).
    pub mean: f64,
    /// Fault-free standard deviation σ₀, residual units (pooled over the calibration runs, so
    /// it includes the spread of the mismatch bias between runs).
    pub sigma: f64,
    /// Drift κ, in σ₀.
    pub drift_sigma: f64,
    /// Alarm level h on max(g⁺, g⁻), in σ₀·samples.
    pub h: f64,
}

impl CusumParams {
    pub(super) fn validate(&self) -> Result<(), DesignError> {
        super::check("CUSUM mean", self.mean, self.mean.is_finite())?;
        super::check(
            "CUSUM sigma",
            self.sigma,
            self.sigma.is_finite() && self.sigma > 0.0,
        )?;
        super::check(
            "CUSUM drift_sigma",
            self.drift_sigma,
            self.drift_sigma.is_finite() && self.drift_sigma >= 0.0,
        )?;
        super::check("CUSUM h", self.h, self.h > 0.0)
    }
}

/// The CUSUM's state.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Cusum {
    mean: f64,
    inv_sigma: f64,
    drift: f64,
    g_pos: f64,
    g_neg: f64,
}

impl Cusum {
    pub(super) fn new(p: &CusumParams) -> Self {
        Self {
            mean: p.mean,
            inv_sigma: 1.0 / p.sigma,
            drift: p.drift_sigma,
            g_pos: 0.0,
            g_neg: 0.0,
        }
    }

    /// Takes one residual sample; returns max(g⁺, g⁻).
    pub(super) fn update(&mut self, r: f64) -> f64 {
        let s = (r - self.mean) * self.inv_sigma;
        self.g_pos = (self.g_pos + s - self.drift).max(0.0);
        self.g_neg = (self.g_neg - s - self.drift).max(0.0);
        self.g_pos.max(self.g_neg)
    }

    /// +1 when the upward sum g⁺ leads (the residual rose above μ₀), −1 when g⁻ does.
    pub(super) fn direction(&self) -> f64 {
        if self.g_pos >= self.g_neg { 1.0 } else { -1.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> CusumParams {
        CusumParams {
            mean: 1.0,
            sigma: 2.0,
            drift_sigma: 0.5,
            h: 10.0,
        }
    }

    #[test]
    fn a_constant_offset_accumulates_its_excess_over_the_drift_on_its_side_only() {
        let mut c = Cusum::new(&params());
        // r = μ₀ + 1.5σ₀: s = 1.5, g⁺ grows by 1.0 per sample, g⁻ stays at 0.
        let mut stat = 0.0;
        for _ in 0..7 {
            stat = c.update(4.0);
        }
        assert!((stat - 7.0).abs() < 1e-12, "{stat}");
        assert_eq!(c.g_neg, 0.0);
        // The mirror image on the other side.
        let mut c = Cusum::new(&params());
        for _ in 0..7 {
            stat = c.update(-2.0);
        }
        assert!((stat - 7.0).abs() < 1e-12 && c.g_pos == 0.0, "{stat}");
    }

    #[test]
    fn an_offset_inside_the_drift_never_accumulates() {
        let mut c = Cusum::new(&params());
        for k in 0..1000 {
            // |s| = 0.4 < κ, alternating sides.
            let r = if k % 3 == 0 { 1.8 } else { 0.2 };
            assert_eq!(c.update(r), 0.0);
        }
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        for bad in [
            CusumParams {
                sigma: 0.0,
                ..params()
            },
            CusumParams {
                drift_sigma: -0.1,
                ..params()
            },
            CusumParams { h: 0.0, ..params() },
            CusumParams {
                mean: f64::NAN,
                ..params()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        assert!(params().validate().is_ok());
    }
}
