//! The per-run summary (`summary.json`): exit status, detection, isolation, reconfiguration,
//! fault-size estimate and tracking errors.

use crate::closed_loop::{ExitStatus, LoopOutcome, TimeSeries};
use crate::scenario::Fidelity;
use flatbed_ftc::{FaultEstimate, Reconfiguration};
use serde::Serialize;

/// Tracking error of one state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tracking {
    /// State name.
    pub state: String,
    /// RMS of true − reference over the whole run.
    pub rms: f64,
    /// RMS of true − reference after the fault onset (whole run if no fault).
    pub rms_after_onset: f64,
    /// |true − reference| at the end.
    pub final_abs_error: f64,
}

/// Summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Plant fidelity.
    pub fidelity: Fidelity,
    /// Seed.
    pub seed: u64,
    /// How the run ended.
    pub exit: ExitStatus,
    /// Time reached, s.
    pub t_end_s: f64,
    /// Residual names.
    pub residuals: Vec<String>,
    /// Threshold per residual.
    pub thresholds: Vec<f64>,
    /// Earliest injected fault onset, s.
    pub fault_onset_s: Option<f64>,
    /// First firing, s.
    pub detection_t_s: Option<f64>,
    /// Detection delay after the onset, s.
    pub detection_delay_s: Option<f64>,
    /// Isolation decision time, s.
    pub isolation_t_s: Option<f64>,
    /// Isolated fault label (`"Fx2"`, `"Fx1|Fx3"`, `"none"`).
    pub isolated: String,
    /// Residuals that fired after the onset.
    pub fired_after_onset: Vec<String>,
    /// Whether any residual fired before the onset (after the start-up transient).
    pub false_alarm_before_onset: bool,
    /// max |r|/threshold before the onset.
    pub peak_normalized_before_onset: Vec<f64>,
    /// max |r|/threshold after the onset.
    pub peak_normalized_after_onset: Vec<f64>,
    /// The reconfiguration in force at the end, if any.
    pub reconfiguration: Option<Reconfiguration>,
    /// Fault size estimate at the end, if a single fault was isolated.
    pub fault_estimate: Option<FaultEstimate>,
    /// Tracking errors per state.
    pub tracking: Vec<Tracking>,
    /// Number of ticks where a flat map could not be evaluated.
    pub flat_map_failures: u64,
    /// Strategy chosen for an isolated sensor fault (passive, reconfigure, restructure).
    pub strategy: Option<flatbed_ftc::Strategy>,
    /// Fidelity-specific facts reported by the plant (name with unit, value).
    pub plant_report: Vec<(String, f64)>,
}

fn mask_names(mask: u64, names: &[String]) -> Vec<String> {
    names
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .map(|(_, n)| n.clone())
        .collect()
}

/// Tracking errors from the recorded series (`true_X` and `ref_X` columns).
pub fn tracking(series: &TimeSeries, states: &[&str], onset_s: Option<f64>) -> Vec<Tracking> {
    let Some(t) = series.column("t_s") else {
        return Vec::new();
    };
    states
        .iter()
        .filter_map(|s| {
            let tr = series.column(&format!("true_{s}"))?;
            let rf = series.column(&format!("ref_{s}"))?;
            let err: Vec<f64> = tr.iter().zip(&rf).map(|(a, b)| a - b).collect();
            let rms = |sel: &dyn Fn(f64) -> bool| {
                let v: Vec<f64> = err
                    .iter()
                    .zip(&t)
                    .filter(|(_, tt)| sel(**tt))
                    .map(|(e, _)| e * e)
                    .collect();
                if v.is_empty() {
                    0.0
                } else {
                    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
                }
            };
            let on = onset_s.unwrap_or(f64::NEG_INFINITY);
            Some(Tracking {
                state: (*s).to_string(),
                rms: rms(&|_| true),
                rms_after_onset: rms(&|tt| tt >= on),
                final_abs_error: err.last().copied().unwrap_or(0.0).abs(),
            })
        })
        .collect()
}

impl RunSummary {
    /// Builds the summary of a finished run.
    pub fn new<const NX: usize, const NU: usize, const K: usize, const N: usize>(
        scenario: &str,
        seed: u64,
        out: &LoopOutcome<NX, NU, K, N>,
        fault_onset_s: Option<f64>,
        states: &[&str],
    ) -> Self {
        let names: Vec<String> = out.ftc.specs().iter().map(|s| s.name.clone()).collect();
        let detection = out.ftc.detection_t_s();
        Self {
            scenario: scenario.to_string(),
            fidelity: out.fidelity,
            seed,
            exit: out.exit.clone(),
            t_end_s: out.t_end_s,
            thresholds: out.ftc.thresholds().to_vec(),
            fault_onset_s,
            detection_t_s: detection,
            detection_delay_s: detection.zip(fault_onset_s).map(|(d, o)| d - o),
            isolation_t_s: out.ftc.isolation_t_s(),
            isolated: out.ftc.table().label(out.ftc.isolated()),
            fired_after_onset: mask_names(out.fired_after_onset, &names),
            false_alarm_before_onset: out.fired_before_onset != 0,
            peak_normalized_before_onset: out.peak_before_onset.clone(),
            peak_normalized_after_onset: out.peak_after_onset.clone(),
            reconfiguration: out.ftc.reconfiguration(),
            fault_estimate: out.ftc.fault_estimate(),
            tracking: tracking(&out.series, states, fault_onset_s),
            flat_map_failures: out.ftc.map_failures(),
            strategy: out.ftc.strategy(),
            plant_report: out.plant_report.quantities.clone(),
            residuals: names,
        }
    }
}
