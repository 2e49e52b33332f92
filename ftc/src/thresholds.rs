//! Detection thresholds (thesis 2.5.4): the worst case of each residual over fault-free runs with
//! parameter variations, after the start-up transient, times a safety margin.

use serde::{Deserialize, Serialize};

/// One threshold per residual, with how it was obtained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSet {
    /// Residual names, in order.
    pub residuals: Vec<String>,
    /// Threshold per residual, in the residual's units.
    pub values: Vec<f64>,
    /// Worst fault-free peak per residual before the margin.
    pub peaks: Vec<f64>,
    /// The margin factor applied (threshold = margin × peak).
    pub margin: f64,
    /// Names of the calibration runs (e.g. `"az1+10%"`).
    pub runs: Vec<String>,
}

impl ThresholdSet {
    /// Thresholds from per-run peak magnitudes: `peaks_per_run[run][residual]`. A residual
    /// that never moved gets the smallest positive threshold of the others (never zero).
    pub fn from_peaks(
        residuals: Vec<String>,
        runs: Vec<String>,
        peaks_per_run: &[Vec<f64>],
        margin: f64,
    ) -> Self {
        let n = residuals.len();
        let peaks: Vec<f64> = (0..n)
            .map(|i| peaks_per_run.iter().map(|r| r[i].abs()).fold(0.0, f64::max))
            .collect();
        let floor = peaks
            .iter()
            .copied()
            .filter(|p| *p > 0.0)
            .fold(f64::INFINITY, f64::min);
        let floor = if floor.is_finite() { floor } else { 1.0 };
        let values = peaks
            .iter()
            .map(|p| margin * if *p > 0.0 { *p } else { floor })
            .collect();
        Self {
            residuals,
            values,
            peaks,
            margin,
            runs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worst_case_times_margin() {
        let t = ThresholdSet::from_peaks(
            vec!["a".into(), "b".into()],
            vec!["r1".into(), "r2".into()],
            &[vec![1.0, -3.0], vec![-2.0, 0.5]],
            1.2,
        );
        assert_eq!(t.peaks, vec![2.0, 3.0]);
        assert!((t.values[0] - 2.4).abs() < 1e-12 && (t.values[1] - 3.6).abs() < 1e-12);
    }
}
