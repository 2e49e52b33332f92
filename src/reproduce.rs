//! `flatbed reproduce`: the thesis experiments, with the signature tables in the thesis' layout
//! and the reconfiguration results.

use crate::closed_loop::ExitStatus;
use crate::scenario::{FaultSection, FaultTarget, FlatCase, Scenario};
use crate::three_tank;
use anyhow::Result;
use flatbed_ftc::{ReconfigMethod, SignatureTable};
use flatbed_physics::FaultKind;
use serde::Serialize;
use std::fmt::Write;

/// One signature experiment: every fault of one case and kind.
#[derive(Debug, Clone, Serialize)]
pub struct Experiment {
    /// `three-tank/case-a/additive`, …
    pub id: String,
    /// Residual names (columns).
    pub residuals: Vec<String>,
    /// Fault labels (rows).
    pub faults: Vec<String>,
    /// 1 where the residual fired after the onset.
    pub signatures: Vec<Vec<u8>>,
    /// max |r|/threshold after the onset.
    pub peak_normalized: Vec<Vec<f64>>,
    /// Whether any residual fired before the onset in any of the runs.
    pub false_alarm_before_onset: bool,
    /// The isolation decision per fault row.
    pub isolated: Vec<String>,
    /// Detection delay per fault row, s (null: not detected).
    pub detection_delay_s: Vec<Option<f64>>,
    /// Estimated fault size per row (additive units, or fraction for multiplicative faults).
    pub estimated_size: Vec<Option<f64>>,
    /// The structural signature table used for isolation (0, 1, · per cell).
    pub structural: Vec<Vec<String>>,
    /// Plant fidelity.
    pub fidelity: String,
}

/// One reconfiguration comparison.
#[derive(Debug, Clone, Serialize)]
pub struct ReconfigResult {
    /// `three-tank/case-a/additive/Fx2`, …
    pub id: String,
    /// Final error without reconfiguration.
    pub error_without: f64,
    /// Final error with reconfiguration.
    pub error_with: f64,
    /// Unit of the errors.
    pub unit: String,
    /// What the errors measure.
    pub metric: String,
    /// Reconfiguration method used.
    pub method: String,
    /// Time of the switch, s.
    pub switch_t_s: Option<f64>,
}

/// The whole reproduction.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    /// Signature experiments.
    pub experiments: Vec<Experiment>,
    /// Reconfiguration comparisons.
    pub reconfiguration: Vec<ReconfigResult>,
    /// Thresholds per case, with their calibration runs.
    pub thresholds: Vec<(String, flatbed_ftc::ThresholdSet)>,
}

const FAULTS: [FaultTarget; 5] = [
    FaultTarget::X1,
    FaultTarget::X2,
    FaultTarget::X3,
    FaultTarget::U1,
    FaultTarget::U2,
];

/// The thesis' fault sizes (section 3.3.3): +8 cm on a level sensor, +0.8e-5 m³/s on a pump; 20 %
/// (multiplicative, here a 20 % loss) on either.
fn fault(target: FaultTarget, kind: FaultKind, onset_s: f64) -> FaultSection {
    let amplitude = match (kind, target) {
        (FaultKind::Multiplicative, _) => -0.2,
        (FaultKind::Additive, FaultTarget::U1 | FaultTarget::U2) => 0.8e-5,
        (FaultKind::Additive, _) => 0.08,
    };
    FaultSection {
        target,
        kind,
        amplitude,
        onset_s,
        ramp_s: 0.0,
    }
}

fn kind_name(k: FaultKind) -> &'static str {
    match k {
        FaultKind::Additive => "additive",
        FaultKind::Multiplicative => "multiplicative",
    }
}

/// Runs the three-tank reproduction from a base scenario (the built-in one by default).
pub fn three_tank(base: &Scenario) -> Result<Reproduction> {
    let onset = 250.0;
    let mut experiments = Vec::new();
    let mut reconfiguration = Vec::new();
    let mut thresholds = Vec::new();
    for case in [FlatCase::A, FlatCase::B] {
        let mut sc = base.clone();
        sc.ftc.case = case;
        let case_name = if case == FlatCase::A {
            "case-a"
        } else {
            "case-b"
        };
        let th = three_tank::calibrate(&sc, 2)?;
        let table = three_tank::structural_table(&sc, case)?;
        for kind in [FaultKind::Additive, FaultKind::Multiplicative] {
            let mut exp = Experiment {
                id: format!("three-tank/{case_name}/{}", kind_name(kind)),
                residuals: th.residuals.clone(),
                faults: FAULTS.iter().map(|f| f.label().to_string()).collect(),
                signatures: Vec::new(),
                peak_normalized: Vec::new(),
                false_alarm_before_onset: false,
                isolated: Vec::new(),
                detection_delay_s: Vec::new(),
                estimated_size: Vec::new(),
                structural: table
                    .cells
                    .iter()
                    .map(|r| {
                        r.iter()
                            .map(|e| SignatureTable::symbol(*e).to_string())
                            .collect()
                    })
                    .collect(),
                fidelity: format!("{:?}", sc.fidelity).to_lowercase(),
            };
            for target in FAULTS {
                let mut s = sc.clone();
                s.ftc.reconfiguration = ReconfigMethod::Off;
                s.faults = vec![fault(target, kind, onset)];
                let out = three_tank::simulate(&s, Some(&th.values), &table, false)?;
                let n = th.values.len();
                exp.signatures.push(
                    (0..n)
                        .map(|i| u8::from(out.fired_after_onset & (1 << i) != 0))
                        .collect(),
                );
                exp.peak_normalized.push(out.peak_after_onset.clone());
                exp.false_alarm_before_onset |=
                    out.fired_before_onset != 0 || out.exit != ExitStatus::Completed;
                exp.isolated.push(out.ftc.table().label(out.ftc.isolated()));
                exp.detection_delay_s
                    .push(out.ftc.detection_t_s().map(|t| t - onset));
                exp.estimated_size
                    .push(out.ftc.fault_estimate().map(|e| match kind {
                        FaultKind::Additive => e.additive,
                        FaultKind::Multiplicative => e.relative,
                    }));
            }
            experiments.push(exp);
            // Reconfiguration: the sensor whose fault-free flat estimate exists in this case.
            let target = if case == FlatCase::A {
                FaultTarget::X2
            } else {
                FaultTarget::X1
            };
            let tank = if target == FaultTarget::X2 {
                "x2"
            } else {
                "x1"
            };
            let mut errs = [0.0; 2];
            let mut switch = None;
            for (i, method) in [ReconfigMethod::Off, base.ftc.reconfiguration]
                .into_iter()
                .enumerate()
            {
                let mut s = sc.clone();
                s.ftc.reconfiguration = method;
                s.faults = vec![fault(target, kind, onset)];
                let out = three_tank::simulate(&s, Some(&th.values), &table, true)?;
                let tr = crate::summary::tracking(&out.series, &[tank], Some(onset));
                errs[i] = tr.first().map_or(f64::NAN, |t| t.final_abs_error);
                if i == 1 {
                    switch = out.ftc.reconfiguration().map(|r| r.t_s);
                }
            }
            reconfiguration.push(ReconfigResult {
                id: format!(
                    "three-tank/{case_name}/{}/{}",
                    kind_name(kind),
                    target.label()
                ),
                error_without: errs[0],
                error_with: errs[1],
                unit: "m".into(),
                metric: "final |true level - reference| of the faulty sensor's tank".into(),
                method: format!("{:?}", base.ftc.reconfiguration),
                switch_t_s: switch,
            });
        }
        thresholds.push((case_name.to_string(), th));
    }
    Ok(Reproduction {
        experiments,
        reconfiguration,
        thresholds,
    })
}

impl Reproduction {
    /// The tables in the thesis' layout, for people.
    pub fn render_text(&self) -> String {
        let mut s = String::new();
        for (case, th) in &self.thresholds {
            let _ = writeln!(
                s,
                "Thresholds {case} (margin {} × worst of {} fault-free runs):",
                th.margin,
                th.runs.len()
            );
            for (n, v) in th.residuals.iter().zip(&th.values) {
                let _ = writeln!(s, "  {n:<10} {v:.3e}");
            }
        }
        for e in &self.experiments {
            let _ = writeln!(
                s,
                "\n{} — signatures (peak |r|/threshold after onset), isolated",
                e.id
            );
            let _ = write!(s, "{:<6}", "fault");
            for r in &e.residuals {
                let _ = write!(s, "{r:>16}");
            }
            let _ = writeln!(s, "   isolated");
            for (i, f) in e.faults.iter().enumerate() {
                let _ = write!(s, "{f:<6}");
                for (b, p) in e.signatures[i].iter().zip(&e.peak_normalized[i]) {
                    let _ = write!(s, "{:>16}", format!("{b} ({p:.2})"));
                }
                let _ = writeln!(s, "   {}", e.isolated[i]);
            }
            let _ = writeln!(
                s,
                "false alarm before onset: {}",
                e.false_alarm_before_onset
            );
        }
        let _ = writeln!(
            s,
            "\nReconfiguration ({}):",
            self.reconfiguration
                .first()
                .map_or("", |r| r.metric.as_str())
        );
        for r in &self.reconfiguration {
            let _ = writeln!(
                s,
                "  {:<40} without {:.4} {}  with {:.4} {}",
                r.id, r.error_without, r.unit, r.error_with, r.unit
            );
        }
        s
    }
}
