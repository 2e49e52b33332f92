//! The `[ftc]` section of a scenario: the FTC layer's sets, estimator, decision and isolation
//! rules, reconfiguration, design protocol and design file.

use super::FieldError;
use super::calibration::CalibrationProtocol;
use flatbed_ftc::{
    DecisionRule, EstimatorTuning, FtcSettings, IsolationRule, ReconfigMethod, Transfer,
};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Which flat-output sets the FTC layer uses, thesis style (cases A and B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlatCase {
    /// The system's first set only (z_α): n residuals.
    A,
    /// Its first two sets (z_α and z_β): n + n residuals.
    B,
}

/// How the FTC layer evaluates its sets' reverse maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ReverseMap {
    /// The maps written by hand in the system's models.
    #[default]
    HandWritten,
    /// Solved numerically from ẋ = f(x, u) and z = h(x).
    Numeric,
}

impl ReverseMap {
    /// Whether this is the default.
    pub fn is_hand_written(&self) -> bool {
        *self == Self::HandWritten
    }
}

/// FTC layer settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtcSection {
    /// Flat-output sets used, thesis style: `a` (first set) or `b` (first two). Give either
    /// `case` or `sets`; without both, every set of the system is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub case: Option<FlatCase>,
    /// Flat-output sets used, by name (`["alpha", "beta"]`), in the system's order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sets: Option<Vec<String>>,
    /// Derivative estimator tuning.
    pub estimator: EstimatorTuning,
    /// Decisions only after this time (start-up transient), s.
    pub decision_start_s: f64,
    /// Time from the first firing to the isolation decision, s.
    pub isolation_window_s: f64,
    /// Reconfiguration method: `off`, `flat-estimate`, `measurement-minus-fault`.
    #[serde(default)]
    pub reconfiguration: ReconfigMethod,
    /// Blend time of the reconfiguration switch, s. Default 0 (the thesis' hard switch).
    #[serde(default)]
    pub blend_s: f64,
    /// How the controller takes a hard switch: `hard` (default: the thesis' switch, the
    /// command steps) or `conditioned` (its integrators re-initialised in the switch's tick so
    /// that the command is continuous; needs `blend_s = 0`); see [`Transfer`].
    #[serde(default, skip_serializing_if = "Transfer::is_hard")]
    pub transfer: Transfer,
    /// Isolation rule: `graded` (default), `binary` (the thesis' fixed-threshold pattern),
    /// `profile` (graded, ties broken by learned evidence profiles) or `nearest-profile` (the
    /// nearest learned profile among all hypotheses); see [`IsolationRule`].
    #[serde(default)]
    pub isolation_rule: IsolationRule,
    /// Decision rule of every residual: `{ rule = "fixed" }` (default: the thesis' fixed
    /// threshold), `{ rule = "cusum", drift_sigma = 0.5 }`, `{ rule = "glr", window_s = 60 }` or
    /// `{ rule = "adaptive", tau_s = 100 }`; the statistical rules are tuned by the design.
    #[serde(default, skip_serializing_if = "DecisionRule::is_fixed")]
    pub decision: DecisionRule,
    /// Threshold margin factor (threshold = margin × worst fault-free peak; for the statistical
    /// rules, alarm level = margin × the tuned quantile). Default 1.25.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Calibration protocol of the design: `{ protocol = "thesis" }` (default: thesis 2.5.4)
    /// or `{ protocol = "box", range = 0.2, corners = true, samples = 24, held_out = 24,
    /// seeds = 1 }` (the whole mismatch box; see `calibration` in the design layer).
    #[serde(default, skip_serializing_if = "CalibrationProtocol::is_thesis")]
    pub calibration: CalibrationProtocol,
    /// Per-run false-alarm probability the design's alarm levels aim at, in [0, 1). Default
    /// 0.01. Below 1/(training runs) it means "no training run alarms".
    #[serde(
        default = "default_target_far",
        skip_serializing_if = "is_default_target_far"
    )]
    pub target_far: f64,
    /// Fault hypotheses beyond the system's (signature table rows): inputs that are not
    /// monitored (`"u2"` → `Fu2`) or plant targets (`"rotor2"` → `Fr2`, learned rows only).
    /// Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_hypotheses: Vec<String>,
    /// Reverse maps of the FTC layer's sets: `hand-written` (default) or `numeric` (solved from
    /// f and h by Newton's method each tick, warm-started; where the system provides them).
    #[serde(default, skip_serializing_if = "ReverseMap::is_hand_written")]
    pub reverse_map: ReverseMap,
    /// FTC design file (JSON written by `flatbed thresholds`; a bare thresholds file of older
    /// versions is accepted too), relative to the scenario file. Without it, the design is made
    /// before the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thresholds: Option<PathBuf>,
}

fn default_margin() -> f64 {
    1.25
}

fn default_target_far() -> f64 {
    0.01
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_default_target_far(v: &f64) -> bool {
    *v == default_target_far()
}

impl FtcSection {
    /// The FTC layer's settings.
    pub fn settings(&self) -> FtcSettings {
        FtcSettings {
            estimator: self.estimator,
            decision_start_s: self.decision_start_s,
            isolation_window_s: self.isolation_window_s,
            reconfiguration: self.reconfiguration,
            blend_s: self.blend_s,
            isolation_rule: self.isolation_rule,
            decision: self.decision,
        }
    }

    /// The names of the sets used, given the system's sets in order.
    pub fn set_names(&self, available: &[String]) -> Result<Vec<String>, FieldError> {
        match (&self.case, &self.sets) {
            (Some(_), Some(_)) => Err(FieldError::new(
                "ftc.sets",
                "give `ftc.case` or `ftc.sets`, not both",
            )),
            (Some(case), None) => {
                let n = if *case == FlatCase::A { 1 } else { 2 };
                if available.len() < n {
                    return Err(FieldError::new(
                        "ftc.case",
                        format!(
                            "case `{}` needs {n} flat-output sets; the system has {}",
                            if *case == FlatCase::A { "a" } else { "b" },
                            available.len()
                        ),
                    ));
                }
                Ok(available[..n].to_vec())
            }
            (None, Some(names)) => {
                if names.is_empty() {
                    return Err(FieldError::new("ftc.sets", "must name at least one set"));
                }
                for (i, n) in names.iter().enumerate() {
                    if names[..i].contains(n) {
                        return Err(FieldError::new(
                            &format!("ftc.sets[{i}]"),
                            format!("names the set `{n}` twice"),
                        ));
                    }
                    if !available.contains(n) {
                        return Err(FieldError::new(
                            &format!("ftc.sets[{i}]"),
                            format!(
                                "no flat-output set `{n}`; the system has {}",
                                available.join(", ")
                            ),
                        ));
                    }
                }
                // Keep the system's order, so residual names and order do not depend on how
                // the list is written.
                Ok(available
                    .iter()
                    .filter(|a| names.contains(a))
                    .cloned()
                    .collect())
            }
            (None, None) => Ok(available.to_vec()),
        }
    }
}
