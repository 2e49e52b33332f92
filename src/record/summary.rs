//! The per-run summary (`summary.json`) and how a run ended ([`ExitStatus`]): exit status,
//! detection, isolation, reconfiguration, fault-size estimate, tracking errors. One `Display`
//! and one serde form per type; nothing compares rendered strings.

use crate::record::RunHeader;
use crate::record::quality::ReconfigQuality;
use crate::scenario::Fidelity;
use flatbed_ftc::{FaultEstimate, FlatError, Isolation, Reconfiguration, Strategy};
use flatbed_physics::PlantFailure;
use serde::ser::SerializeStruct;
use serde::{Deserialize, Serialize, Serializer};
use std::fmt;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum ExitStatus {
    /// The run reached its duration.
    Completed,
    /// The plant failed (diverged, crashed, flipped, level out of range, …).
    PlantFailed(PlantFailure),
    /// The reference could not be evaluated (an infeasible manoeuvre).
    ReferenceFailed {
        /// Time, s.
        t_s: f64,
        /// Why the flat map failed there.
        error: FlatError,
    },
}

impl ExitStatus {
    /// Whether the run reached its duration.
    pub fn is_completed(&self) -> bool {
        matches!(self, Self::Completed)
    }

    /// A short machine name: `completed`, the plant failure's kind (`crashed`, `flipped`, …),
    /// or `reference_failed`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::PlantFailed(f) => f.kind(),
            Self::ReferenceFailed { .. } => "reference_failed",
        }
    }

    /// The time the run ended at (for failures, the failure's time), s.
    pub fn t_s(&self) -> Option<f64> {
        match self {
            Self::Completed => None,
            Self::PlantFailed(f) => Some(f.t_s()),
            Self::ReferenceFailed { t_s, .. } => Some(*t_s),
        }
    }
}

impl fmt::Display for ExitStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Completed => f.write_str("completed"),
            Self::PlantFailed(failure) => write!(f, "{failure}"),
            Self::ReferenceFailed { error, .. } => write!(f, "reference failed: {error}"),
        }
    }
}

impl Serialize for ExitStatus {
    /// `{"status": "completed"}`, `{"status": "plant_failed", "failure": {…}}` or
    /// `{"status": "reference_failed", "t_s": …, "error": {"kind", "quantity", "value"}}`.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Completed => {
                let mut st = s.serialize_struct("ExitStatus", 1)?;
                st.serialize_field("status", "completed")?;
                st.end()
            }
            Self::PlantFailed(failure) => {
                let mut st = s.serialize_struct("ExitStatus", 2)?;
                st.serialize_field("status", "plant_failed")?;
                st.serialize_field("failure", failure)?;
                st.end()
            }
            Self::ReferenceFailed { t_s, error } => {
                let mut st = s.serialize_struct("ExitStatus", 3)?;
                st.serialize_field("status", "reference_failed")?;
                st.serialize_field("t_s", t_s)?;
                st.serialize_field("error", &FlatErrorRecord::from(*error))?;
                st.end()
            }
        }
    }
}

/// The serde form of a [`FlatError`]: its kind, the quantity and its value.
#[derive(Serialize)]
struct FlatErrorRecord {
    kind: &'static str,
    quantity: &'static str,
    value: Option<f64>,
    message: String,
}

impl From<FlatError> for FlatErrorRecord {
    fn from(e: FlatError) -> Self {
        let message = e.to_string();
        let (kind, quantity, value) = match e {
            FlatError::NegativeRoot { quantity, value } => ("negative_root", quantity, Some(value)),
            FlatError::Singular { quantity, value } => ("singular", quantity, Some(value)),
            FlatError::NonFinite { quantity } => ("non_finite", quantity, None),
            FlatError::NotConverged { residual, .. } => ("not_converged", "", Some(residual)),
        };
        Self {
            kind,
            quantity,
            value,
            message,
        }
    }
}

/// Tracking error of one state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tracking {
    /// State name.
    pub state: String,
    /// RMS of true − reference over the whole run, in the state's unit.
    pub rms: f64,
    /// RMS of true − reference after the fault onset (whole run if no fault).
    pub rms_after_onset: f64,
    /// |true − reference| at the end.
    pub final_abs_error: f64,
}

/// Accumulates tracking errors tick by tick (no stored series needed).
#[derive(Debug, Clone, Default)]
pub struct TrackingSums {
    sum_sq: Vec<f64>,
    sum_sq_after: Vec<f64>,
    last: Vec<f64>,
    n: usize,
    n_after: usize,
    /// Sum over ticks after the onset of ‖p − p_ref‖² over the position states.
    position_sq_after: f64,
}

impl TrackingSums {
    /// Sums for `n` tracked states.
    pub fn new(n: usize) -> Self {
        Self {
            sum_sq: vec![0.0; n],
            sum_sq_after: vec![0.0; n],
            last: vec![0.0; n],
            ..Default::default()
        }
    }

    /// Adds one tick: `errors[i]` = true − reference of tracked state i; `position` the indices
    /// (into `errors`) of the position states.
    pub fn add(
        &mut self,
        errors: impl Iterator<Item = f64>,
        after_onset: bool,
        position: &[usize],
    ) {
        for (i, e) in errors.enumerate() {
            self.sum_sq[i] += e * e;
            if after_onset {
                self.sum_sq_after[i] += e * e;
            }
            self.last[i] = e;
        }
        self.n += 1;
        if after_onset {
            self.n_after += 1;
            self.position_sq_after += position.iter().map(|&i| self.last[i].powi(2)).sum::<f64>();
        }
    }

    /// The tracking errors, one per tracked state name.
    pub fn tracking(&self, names: &[String], has_onset: bool) -> Vec<Tracking> {
        let rms = |s: f64, n: usize| if n == 0 { 0.0 } else { (s / n as f64).sqrt() };
        names
            .iter()
            .enumerate()
            .map(|(i, name)| Tracking {
                state: name.clone(),
                rms: rms(self.sum_sq[i], self.n),
                rms_after_onset: if has_onset {
                    rms(self.sum_sq_after[i], self.n_after)
                } else {
                    rms(self.sum_sq[i], self.n)
                },
                final_abs_error: self.last[i].abs(),
            })
            .collect()
    }

    /// RMS of the position error ‖p − p_ref‖ after the onset, m (`None` without ticks after it).
    pub fn position_rms_after(&self) -> Option<f64> {
        (self.n_after > 0).then(|| (self.position_sq_after / self.n_after as f64).sqrt())
    }
}

/// Summary of one run (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// System id.
    pub system: String,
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
    /// What the isolation named (written `"Fx2"`, `"Fx1|Fx3"`, `"none"`).
    pub isolated: Isolation,
    /// Isolation result as a bit mask over the header's hypotheses.
    pub isolated_mask: u64,
    /// Per residual, the evidence the isolation rule matched: the peak evidence (> 1: past the
    /// decision rule's band) between detection and isolation, with the sign of the residual's
    /// change (`FtcLayer::signed_peaks_since_detection`; all 0 without a detection).
    pub isolation_evidence: Vec<f64>,
    /// Residuals that fired after the onset.
    pub fired_after_onset: Vec<String>,
    /// The same as a bit mask over the residuals.
    pub fired_after_onset_mask: u64,
    /// Whether any residual fired before the onset (after the start-up transient).
    pub false_alarm_before_onset: bool,
    /// max |r|/threshold before the onset.
    pub peak_normalized_before_onset: Vec<f64>,
    /// max |r|/threshold after the onset.
    pub peak_normalized_after_onset: Vec<f64>,
    /// max |r| (raw, residual units) after the start-up transient.
    #[serde(skip)]
    pub peak_raw: Vec<f64>,
    /// The reconfiguration in force at the end, if any.
    pub reconfiguration: Option<Reconfiguration>,
    /// Fault size estimate at the end, if a single fault was isolated.
    pub fault_estimate: Option<FaultEstimate>,
    /// Tracking errors per tracked state.
    pub tracking: Vec<Tracking>,
    /// RMS of the position error after the onset, m (vehicles with position states).
    pub position_rms_after_onset_m: Option<f64>,
    /// Number of ticks where a flat map could not be evaluated.
    pub flat_map_failures: u64,
    /// Strategy chosen for an isolated sensor fault (passive, reconfigure, restructure).
    pub strategy: Option<Strategy>,
    /// Fidelity-specific facts reported by the plant (name with unit, value).
    pub plant_report: Vec<(String, f64)>,
    /// How the run hid the fault of its first faulted sensor (`None` without a sensor fault);
    /// see [`crate::record::quality`].
    pub reconfiguration_quality: Option<ReconfigQuality>,
    /// The design's warnings about the requested faults: not detectable, below the smallest
    /// detectable size, or not reconfigurable while reconfiguration is asked for
    /// ([`FtcDesign::fault_warnings`](crate::design::FtcDesign::fault_warnings)). Absent when
    /// there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<FaultWarning>,
    /// What the run is (names, units, residuals, hypotheses, faults, scene).
    pub header: RunHeader,
}

/// The kind of a [`FaultWarning`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WarningKind {
    /// No residual fires for the fault.
    Undetectable,
    /// Its size is below the smallest the thresholds detect in steady state.
    BelowSmallestDetectable,
    /// Reconfiguration is asked for, and no set can hide the fault.
    NotReconfigurable,
}

/// A warning about a requested fault, from the design's capability table
/// (`crate::design::capability`): before the run (`flatbed run` prints it) and in
/// `summary.json` after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultWarning {
    /// The fault's target, as written in the scenario.
    pub target: String,
    /// The hypothesis that names it.
    pub label: String,
    /// What is wrong.
    pub kind: WarningKind,
    /// The same for people, with the numbers.
    pub message: String,
}

impl fmt::Display for FaultWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}
