//! `flatbed reproduce`: the thesis experiments, with the signature tables in the thesis' layout
//! and the reconfiguration results.

use crate::closed_loop::ExitStatus;
use crate::scenario::{FaultSection, FaultTarget, Fidelity, FlatCase, Scenario};
use crate::{quadrotor, three_tank};
use anyhow::Result;
use flatbed_ftc::{ReconfigMethod, SignatureTable, Strategy};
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
    /// How each fault row's run ended (`completed`, or the plant failure).
    pub exit: Vec<String>,
    /// The signature table used for isolation (0, 1, · per cell): structural for the
    /// three-tank, empirical (learned on training seeds) for the quadrotor.
    pub structural: Vec<Vec<String>>,
    /// Plant fidelity.
    pub fidelity: String,
}

impl Experiment {
    /// An empty experiment with its rows (faults) and columns (residuals).
    fn new(
        id: String,
        residuals: Vec<String>,
        faults: Vec<String>,
        table: &SignatureTable,
        fidelity: Fidelity,
    ) -> Self {
        Self {
            id,
            residuals,
            faults,
            signatures: Vec::new(),
            peak_normalized: Vec::new(),
            false_alarm_before_onset: false,
            isolated: Vec::new(),
            detection_delay_s: Vec::new(),
            estimated_size: Vec::new(),
            exit: Vec::new(),
            structural: table
                .cells
                .iter()
                .map(|r| {
                    r.iter()
                        .map(|e| SignatureTable::symbol(*e).to_string())
                        .collect()
                })
                .collect(),
            fidelity: fidelity_name(fidelity).to_string(),
        }
    }

    /// Adds the row of one faulty run; `multiplicative` reports the size estimate as a fraction.
    fn push_run<const NX: usize, const NU: usize, const K: usize, const N: usize>(
        &mut self,
        out: &crate::closed_loop::LoopOutcome<NX, NU, K, N>,
        onset_s: f64,
        multiplicative: bool,
    ) {
        let n = self.residuals.len();
        self.signatures.push(
            (0..n)
                .map(|i| u8::from(out.fired_after_onset & (1 << i) != 0))
                .collect(),
        );
        self.peak_normalized.push(out.peak_after_onset.clone());
        self.false_alarm_before_onset |= out.fired_before_onset != 0;
        self.exit.push(exit_name(&out.exit));
        self.isolated
            .push(out.ftc.table().label(out.ftc.isolated()));
        self.detection_delay_s
            .push(out.ftc.detection_t_s().map(|t| t - onset_s));
        self.estimated_size.push(out.ftc.fault_estimate().map(|e| {
            if multiplicative {
                e.relative
            } else {
                e.additive
            }
        }));
    }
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
    /// The other reconfiguration method (quadrotor: both are run), if any.
    pub other_method: Option<String>,
    /// Its error, in `unit` (null when its run did not complete).
    pub other_error: Option<f64>,
    /// How the other method's run ended.
    pub other_exit: Option<String>,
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
    /// Quadrotor strategy choices from the estimated fault amplitude (empty for the tanks).
    pub strategy: Vec<StrategyResult>,
    /// Plant fidelity of the experiments.
    pub fidelity: String,
    /// Recorded trajectories of the reconfiguration comparisons, for charts (not in the JSON).
    #[serde(skip)]
    pub comparisons: Vec<Comparison>,
}

/// The trajectories of one reconfiguration comparison (thesis Figs. 3.10–3.13, 3.25–3.26,
/// 3.37–3.38): the reference and the true states without and with reconfiguration.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The reconfiguration id (`three-tank/case-a/additive/Fx2`).
    pub id: String,
    /// Time samples, s.
    pub time: Vec<f64>,
    /// The compared states.
    pub states: Vec<ComparedState>,
    /// Fault onset, s.
    pub onset_s: f64,
    /// Switch time of the reconfiguration, s.
    pub switch_t_s: Option<f64>,
}

/// One state of a [`Comparison`]: its reference and true values without and with.
#[derive(Debug, Clone)]
pub struct ComparedState {
    /// State name.
    pub name: String,
    /// Reference, per time sample.
    pub reference: Vec<f64>,
    /// True value without reconfiguration.
    pub without: Vec<f64>,
    /// True value with reconfiguration.
    pub with: Vec<f64>,
}

impl Comparison {
    /// Picks `states` (true and reference columns) from the runs without and with.
    fn from_series(
        id: String,
        states: &[&str],
        without: &crate::closed_loop::TimeSeries,
        with: &crate::closed_loop::TimeSeries,
        onset_s: f64,
        switch_t_s: Option<f64>,
    ) -> Self {
        let col =
            |s: &crate::closed_loop::TimeSeries, name: &str| s.column(name).unwrap_or_default();
        Self {
            id,
            time: col(with, "t_s"),
            states: states
                .iter()
                .map(|n| ComparedState {
                    name: (*n).to_string(),
                    reference: col(with, &format!("ref_{n}")),
                    without: col(without, &format!("true_{n}")),
                    with: col(with, &format!("true_{n}")),
                })
                .collect(),
            onset_s,
            switch_t_s,
        }
    }
}

/// The name of a fidelity as written in files.
pub fn fidelity_name(f: Fidelity) -> &'static str {
    match f {
        Fidelity::Analytical => "analytical",
        Fidelity::Rapier => "rapier",
        Fidelity::FluidColumn => "fluid-column",
    }
}

/// One strategy decision of the quadrotor (thesis Table 3.2 with the amplitude estimated).
#[derive(Debug, Clone, Serialize)]
pub struct StrategyResult {
    /// Fault label (`"Fx5"`: θ sensor, `"Fx6"`: φ sensor).
    pub fault: String,
    /// Injected amplitude, degrees.
    pub amplitude_deg: f64,
    /// Estimated amplitude at the isolation decision, degrees (null if not isolated).
    pub estimated_deg: Option<f64>,
    /// Estimated − injected, degrees.
    pub estimate_error_deg: Option<f64>,
    /// Strategy chosen from the estimate (`passive`, `reconfigure`, `restructure`, or `none`).
    pub strategy: String,
    /// Strategy the injected amplitude's band calls for.
    pub expected: String,
    /// RMS of the true position error after the onset, m.
    pub position_rms_m: f64,
    /// How the run ended.
    pub exit: String,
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
/// Thresholds are calibrated on the analytical model (thesis protocol); the experiments run on
/// `fidelity`.
pub fn three_tank(base: &Scenario, fidelity: Fidelity) -> Result<Reproduction> {
    let onset = 250.0;
    let mut comparisons = Vec::new();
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
        sc.fidelity = Fidelity::Analytical;
        let th = three_tank::calibrate(&sc, 2)?;
        sc.fidelity = fidelity;
        let table = three_tank::structural_table(&sc, case)?;
        for kind in [FaultKind::Additive, FaultKind::Multiplicative] {
            let mut exp = Experiment::new(
                format!("three-tank/{case_name}/{}", kind_name(kind)),
                th.residuals.clone(),
                FAULTS.iter().map(|f| f.label().to_string()).collect(),
                &table,
                fidelity,
            );
            for target in FAULTS {
                let mut s = sc.clone();
                s.ftc.reconfiguration = ReconfigMethod::Off;
                s.faults = vec![fault(target, kind, onset)];
                let out = three_tank::simulate(&s, Some(&th.values), &table, false)?;
                exp.push_run(&out, onset, kind == FaultKind::Multiplicative);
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
            // Without, with the scenario's method, and with the other method.
            let other_method = match base.ftc.reconfiguration {
                ReconfigMethod::MeasurementMinusFault => ReconfigMethod::FlatEstimate,
                _ => ReconfigMethod::MeasurementMinusFault,
            };
            let mut runs = Vec::new();
            for method in [ReconfigMethod::Off, base.ftc.reconfiguration, other_method] {
                let mut s = sc.clone();
                s.ftc.reconfiguration = method;
                s.faults = vec![fault(target, kind, onset)];
                let out = three_tank::simulate(&s, Some(&th.values), &table, true)?;
                let tr = crate::summary::tracking(&out.series, &[tank], Some(onset));
                let err = tr.first().map_or(f64::NAN, |t| t.final_abs_error);
                runs.push((
                    err,
                    out.ftc.reconfiguration().map(|r| r.t_s),
                    exit_name(&out.exit),
                    out.series,
                ));
            }
            comparisons.push(Comparison::from_series(
                format!(
                    "three-tank/{case_name}/{}/{}",
                    kind_name(kind),
                    target.label()
                ),
                &[tank],
                &runs[0].3,
                &runs[1].3,
                onset,
                runs[1].1,
            ));
            reconfiguration.push(ReconfigResult {
                id: format!(
                    "three-tank/{case_name}/{}/{}",
                    kind_name(kind),
                    target.label()
                ),
                error_without: runs[0].0,
                error_with: runs[1].0,
                unit: "m".into(),
                metric: "final |true level - reference| of the faulty sensor's tank".into(),
                method: method_name(base.ftc.reconfiguration).into(),
                switch_t_s: runs[1].1,
                other_method: Some(method_name(other_method).into()),
                other_error: Some(runs[2].0),
                other_exit: Some(runs[2].2.clone()),
            });
        }
        thresholds.push((case_name.to_string(), th));
    }
    Ok(Reproduction {
        experiments,
        reconfiguration,
        thresholds,
        strategy: Vec::new(),
        fidelity: fidelity_name(fidelity).to_string(),
        comparisons,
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
                "  {:<32} without {:.4} {}  with {:.4} {} ({})",
                r.id, r.error_without, r.unit, r.error_with, r.unit, r.method
            );
            if let (Some(m), Some(x)) = (&r.other_method, &r.other_exit) {
                let other = r
                    .other_error
                    .map_or("—".to_string(), |e| format!("{e:.4} {}", r.unit));
                let _ = writeln!(s, "  {:<32} other method {m}: {other} ({x})", "");
            }
        }
        if !self.strategy.is_empty() {
            let _ = writeln!(s, "\nStrategy from the estimated amplitude:");
            for r in &self.strategy {
                let est = r
                    .estimated_deg
                    .map_or("—".to_string(), |e| format!("{e:.2}°"));
                let _ = writeln!(
                    s,
                    "  {} {:.1}°: estimated {est}, chose {}, band says {}, position RMS {:.3} m ({})",
                    r.fault, r.amplitude_deg, r.strategy, r.expected, r.position_rms_m, r.exit
                );
            }
        }
        s
    }
}

fn exit_name(e: &ExitStatus) -> String {
    match e {
        ExitStatus::Completed => "completed".into(),
        ExitStatus::PlantFailed { failure } => failure.to_string(),
        ExitStatus::ReferenceFailed { reason, .. } => format!("reference failed: {reason}"),
    }
}

fn method_name(m: ReconfigMethod) -> &'static str {
    match m {
        ReconfigMethod::Off => "off",
        ReconfigMethod::FlatEstimate => "flat-estimate",
        ReconfigMethod::MeasurementMinusFault => "measurement-minus-fault",
    }
}

/// Runs the quadrotor reproduction (thesis 3.2.3) from a base scenario: thresholds with the
/// mass ±10 % on the analytical model, the empirical signature table from training seeds, then
/// every thesis fault on `fidelity`; reconfiguration after θ and φ faults with both methods; the
/// strategy chosen from the estimated amplitude at 1°, 3° and 6°.
pub fn quadrotor(base: &Scenario, fidelity: Fidelity) -> Result<Reproduction> {
    let onset = 50.0;
    let mut design = base.clone();
    design.fidelity = Fidelity::Analytical;
    design.faults.clear();
    let th = quadrotor::calibrate(&design, 2)?;
    let table = quadrotor::empirical_table(&design, &th, 2)?;
    let mut sc = base.clone();
    sc.fidelity = fidelity;
    let mut exp = Experiment::new(
        "quadrotor/additive".into(),
        th.residuals.clone(),
        quadrotor::fault_hypotheses()
            .into_iter()
            .map(|f| f.label)
            .collect(),
        &table,
        fidelity,
    );
    for target in quadrotor::FAULT_TARGETS {
        let mut s = sc.clone();
        s.ftc.reconfiguration = ReconfigMethod::Off;
        s.faults = vec![quadrotor::thesis_fault(&sc, target, 3.0, onset)?];
        let out = quadrotor::simulate(&s, Some(&th.values), &table, false)?;
        exp.push_run(&out, onset, false);
    }
    let mut reconfiguration = Vec::new();
    let mut comparisons = Vec::new();
    for target in [FaultTarget::Theta, FaultTarget::Phi] {
        let mut errors = Vec::new();
        for method in [
            ReconfigMethod::Off,
            ReconfigMethod::MeasurementMinusFault,
            ReconfigMethod::FlatEstimate,
        ] {
            let mut s = sc.clone();
            s.ftc.reconfiguration = method;
            s.faults = vec![quadrotor::thesis_fault(&sc, target, 3.0, onset)?];
            let out = quadrotor::simulate(&s, Some(&th.values), &table, true)?;
            let completed = out.exit == ExitStatus::Completed;
            let err = quadrotor::position_rms_after(&out, onset);
            let switch = out.ftc.reconfiguration().map(|r| r.t_s);
            errors.push((
                method,
                if completed { Some(err) } else { None },
                exit_name(&out.exit),
                switch,
                out.series,
            ));
        }
        // Use the base scenario's method when it kept the loop stable, else the other one.
        let preferred = if base.ftc.reconfiguration == ReconfigMethod::FlatEstimate {
            2
        } else {
            1
        };
        let chosen = if errors[preferred].1.is_some() {
            preferred
        } else {
            3 - preferred
        };
        let other = 3 - chosen;
        comparisons.push(Comparison::from_series(
            format!("quadrotor/additive/{}", target.label()),
            &["x", "y", "z"],
            &errors[0].4,
            &errors[chosen].4,
            onset,
            errors[chosen].3,
        ));
        reconfiguration.push(ReconfigResult {
            id: format!("quadrotor/additive/{}", target.label()),
            error_without: errors[0].1.unwrap_or(f64::INFINITY),
            error_with: errors[chosen].1.unwrap_or(f64::INFINITY),
            unit: "m".into(),
            metric: "RMS of the true position error after onset".into(),
            method: method_name(errors[chosen].0).into(),
            switch_t_s: errors[chosen].3,
            other_method: Some(method_name(errors[other].0).into()),
            other_error: errors[other].1,
            other_exit: Some(errors[other].2.clone()),
        });
    }
    let mut strategy = Vec::new();
    for target in [FaultTarget::Theta, FaultTarget::Phi] {
        let q = sc
            .quadrotor
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("no [quadrotor] section"))?;
        let band = if target == FaultTarget::Theta {
            q.strategy.theta_band_deg
        } else {
            q.strategy.phi_band_deg
        };
        for deg in [1.0, 3.0, 6.0] {
            let mut s = sc.clone();
            s.faults = vec![quadrotor::thesis_fault(&sc, target, deg, onset)?];
            let out = quadrotor::simulate(&s, Some(&th.values), &table, true)?;
            let est = out.ftc.fault_estimate().map(|e| e.additive.to_degrees());
            let expected = if deg < band[0] {
                "passive"
            } else if deg > band[1] {
                "restructure"
            } else {
                "reconfigure"
            };
            strategy.push(StrategyResult {
                fault: target.label().into(),
                amplitude_deg: deg,
                estimated_deg: est,
                estimate_error_deg: est.map(|e| e - deg),
                strategy: match out.ftc.strategy() {
                    Some(Strategy::Passive) => "passive",
                    Some(Strategy::Reconfigure) => "reconfigure",
                    Some(Strategy::Restructure) => "restructure",
                    None => "none",
                }
                .into(),
                expected: expected.into(),
                position_rms_m: quadrotor::position_rms_after(&out, onset),
                exit: exit_name(&out.exit),
            });
        }
    }
    Ok(Reproduction {
        experiments: vec![exp],
        reconfiguration,
        thresholds: vec![("quadrotor".into(), th)],
        strategy,
        fidelity: fidelity_name(fidelity).to_string(),
        comparisons,
    })
}

impl Reproduction {
    /// Joins two reproductions (for `reproduce all`).
    pub fn join(mut self, other: Reproduction) -> Self {
        self.experiments.extend(other.experiments);
        self.reconfiguration.extend(other.reconfiguration);
        self.thresholds.extend(other.thresholds);
        self.strategy.extend(other.strategy);
        self.comparisons.extend(other.comparisons);
        self
    }
}

impl Reproduction {
    /// Writes one signature matrix per experiment (fired pattern, isolated label per row, peaks)
    /// to `dir/<id with / replaced by _>.png`; returns the files written.
    pub fn write_signature_charts(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
        use flatbed_render::{Signature, SignatureTable as Chart, signature_table};
        std::fs::create_dir_all(dir)?;
        let mut files = Vec::new();
        for e in &self.experiments {
            let chart = Chart {
                title: format!(
                    "{} ({}): fired after onset; peak |r|/threshold",
                    e.id, e.fidelity
                ),
                faults: e
                    .faults
                    .iter()
                    .zip(&e.isolated)
                    .map(|(f, i)| format!("{f} → {i}"))
                    .collect(),
                residuals: e.residuals.clone(),
                cells: e
                    .signatures
                    .iter()
                    .map(|r| {
                        r.iter()
                            .map(|&b| {
                                if b == 1 {
                                    Signature::One
                                } else {
                                    Signature::Zero
                                }
                            })
                            .collect()
                    })
                    .collect(),
                peaks: Some(e.peak_normalized.clone()),
            };
            let rows = u32::try_from(e.faults.len()).unwrap_or(8);
            let image = signature_table(&chart, (1280, 160 + 70 * rows))
                .map_err(|err| anyhow::anyhow!("{}: {err}", e.id))?;
            let path = dir.join(format!("{}.png", e.id.replace('/', "_")));
            image
                .write_png(&path)
                .map_err(|err| anyhow::anyhow!("{}: {err}", path.display()))?;
            files.push(path);
        }
        files.extend(self.write_comparison_charts(dir)?);
        Ok(files)
    }

    /// Writes one chart per reconfiguration comparison: one panel per compared state, with the
    /// reference and the true state without and with reconfiguration (tanks: levels; quadrotor:
    /// position errors true − reference, whose centimetres would vanish on a metre scale).
    fn write_comparison_charts(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
        use flatbed_render::{Color, Panel, Series, StateChart, state_chart};
        let mut files = Vec::new();
        for c in &self.comparisons {
            let as_error = c.id.starts_with("quadrotor");
            let minus =
                |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, r)| x - r).collect::<Vec<f64>>();
            let panels = c
                .states
                .iter()
                .map(
                    |ComparedState {
                         name,
                         reference,
                         without,
                         with,
                     }| {
                        let (r, wo, w, label) = if as_error {
                            (
                                vec![0.0; reference.len()],
                                minus(without, reference),
                                minus(with, reference),
                                format!("{name} − ref (m)"),
                            )
                        } else {
                            (
                                reference.clone(),
                                without.clone(),
                                with.clone(),
                                format!("{name} (m)"),
                            )
                        };
                        Panel {
                            title: name.clone(),
                            y_label: label,
                            series: vec![
                                Series::reference("reference", r),
                                Series::new(
                                    "without reconfiguration",
                                    wo,
                                    Color::srgb(214, 39, 40),
                                ),
                                Series::new("with reconfiguration", w, Color::srgb(31, 119, 180)),
                            ],
                        }
                    },
                )
                .collect();
            let switch = c
                .switch_t_s
                .map_or("no switch".to_string(), |t| format!("switch at {t:.1} s"));
            let mut chart = StateChart::new(
                format!("{}: without and with reconfiguration ({switch})", c.id),
                &c.time,
                panels,
            );
            chart.fault_onset = Some(c.onset_s);
            let rows = u32::try_from(c.states.len()).unwrap_or(3);
            let image = state_chart(&chart, (1280, 120 + 260 * rows))
                .map_err(|e| anyhow::anyhow!("{}: {e}", c.id))?;
            let path = dir.join(format!("{}.png", c.id.replace('/', "_")));
            image
                .write_png(&path)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            files.push(path);
        }
        Ok(files)
    }
}
