//! `flatbed reproduce`: the thesis' experiments, described by each system as data
//! ([`ThesisPlan`]) and run by one driver ([`reproduce`]); the signature tables in the thesis'
//! layout, the reconfiguration comparisons and the strategy choices, as text (`text.rs`), JSON and
//! charts (`charts.rs`).

use crate::record::Records;
use crate::record::summary::RunSummary;
use crate::scenario::{FaultSection, Fidelity, Scenario};
use crate::systems::System;
pub use crate::systems::plans::{
    DesignStage, MotionPlan, ReconfigExperiment, ReconfigMetric, SignatureExperiment,
    StrategyExperiment, ThesisPlan,
};
use anyhow::{Context, Result};
use flatbed_ftc::{Isolation, ReconfigMethod, SignatureTable, Strategy};
use rayon::prelude::*;
use serde::Serialize;

mod charts;
mod text;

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
    pub isolated: Vec<Isolation>,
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
        fidelity: &Fidelity,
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
            fidelity: fidelity.to_string(),
        }
    }

    /// Adds the row of one faulty run; `relative` reports the size estimate as a fraction.
    fn push_run(&mut self, out: &RunSummary, onset_s: f64, relative: bool) {
        let n = self.residuals.len();
        self.signatures.push(
            (0..n)
                .map(|i| u8::from(out.fired_after_onset_mask & (1 << i) != 0))
                .collect(),
        );
        self.peak_normalized
            .push(out.peak_normalized_after_onset.clone());
        self.false_alarm_before_onset |= out.false_alarm_before_onset;
        self.exit.push(out.exit.to_string());
        self.isolated.push(out.isolated.clone());
        self.detection_delay_s
            .push(out.detection_t_s.map(|t| t - onset_s));
        self.estimated_size.push(
            out.fault_estimate
                .map(|e| if relative { e.relative } else { e.additive }),
        );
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
    /// Planned motions of the systems whose thesis shows one (car: Figs. 1.3/1.4); left out of
    /// the JSON when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub motion_plans: Vec<MotionPlan>,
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
    /// Drawn as errors (true − reference) rather than values.
    pub as_error: bool,
}

/// One state of a [`Comparison`]: its reference and true values without and with.
#[derive(Debug, Clone)]
pub struct ComparedState {
    /// State name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// Reference, per time sample.
    pub reference: Vec<f64>,
    /// True value without reconfiguration.
    pub without: Vec<f64>,
    /// True value with reconfiguration.
    pub with: Vec<f64>,
}

impl Comparison {
    /// Picks the true and reference values of `states` from the runs without and with.
    fn from_records(
        id: String,
        states: &[usize],
        without: &Records,
        with: &Records,
        onset_s: f64,
        switch_t_s: Option<f64>,
        as_error: bool,
    ) -> Self {
        Self {
            id,
            time: with.t(),
            states: states
                .iter()
                .map(|&k| ComparedState {
                    name: with.header.states[k].name.clone(),
                    unit: with.header.states[k].unit.clone(),
                    reference: with.reference(k),
                    without: without.true_state(k),
                    with: with.true_state(k),
                })
                .collect(),
            onset_s,
            switch_t_s,
            as_error,
        }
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

impl Reproduction {
    /// Joins two reproductions (for `reproduce all`).
    pub fn join(mut self, other: Reproduction) -> Self {
        self.experiments.extend(other.experiments);
        self.reconfiguration.extend(other.reconfiguration);
        self.thresholds.extend(other.thresholds);
        self.strategy.extend(other.strategy);
        self.motion_plans.extend(other.motion_plans);
        self.comparisons.extend(other.comparisons);
        self
    }
}

/// Runs a system's thesis experiments from a base scenario: per design stage, the design on the
/// analytical model (thesis protocol), then every experiment on `fidelity`. A system without
/// thesis experiments gives an empty reproduction.
pub fn reproduce(
    system: &dyn System,
    base: &Scenario,
    fidelity: &Fidelity,
) -> Result<Reproduction> {
    let mut rep = Reproduction {
        experiments: Vec::new(),
        reconfiguration: Vec::new(),
        thresholds: Vec::new(),
        strategy: Vec::new(),
        fidelity: fidelity.to_string(),
        motion_plans: system.motion_plan(base)?.into_iter().collect(),
        comparisons: Vec::new(),
    };
    let Some(plan) = system.thesis(base)? else {
        return Ok(rep);
    };
    for stage in &plan.designs {
        let design = system.design(&stage.scenario, &stage.options)?;
        let mut sc = stage.scenario.clone();
        sc.fidelity = fidelity.clone();
        // Every run of the stage at once: the signature rows and the strategy rows (unrecorded)
        // as forks of their fault-free run at the onset, beside the recorded reconfiguration
        // runs. Each run is deterministic on its own, so the results are those of running them
        // one after the other, in the same order.
        let signature_faults: Vec<FaultSection> = stage
            .signature
            .iter()
            .flat_map(|e| e.rows.iter().cloned())
            .collect();
        let strategy_faults: Vec<FaultSection> =
            stage.strategy.iter().map(|e| e.fault.clone()).collect();
        let methods = [ReconfigMethod::Off, stage.preferred, stage.other];
        let recorded: Vec<(&FaultSection, ReconfigMethod)> = stage
            .reconfiguration
            .iter()
            .flat_map(|e| methods.map(|m| (&e.fault, m)))
            .collect();
        let ((signature_runs, strategy_runs), recorded_runs) = rayon::join(
            || {
                rayon::join(
                    || forked_rows(system, &sc, &design, ReconfigMethod::Off, &signature_faults),
                    || {
                        forked_rows(
                            system,
                            &sc,
                            &design,
                            stage.scenario.ftc.reconfiguration,
                            &strategy_faults,
                        )
                    },
                )
            },
            || {
                recorded
                    .par_iter()
                    .map(|&(fault, method)| {
                        let mut s = sc.clone();
                        s.ftc.reconfiguration = method;
                        s.faults = vec![fault.clone()];
                        let mut records = Records::default();
                        let summary = system.run(&s, &design, &mut records)?;
                        Ok((summary, records))
                    })
                    .collect::<Result<Vec<_>>>()
            },
        );
        let mut signature_runs = signature_runs?.into_iter();
        let strategy_runs = strategy_runs?;
        let mut recorded_runs = recorded_runs?.into_iter();
        for exp in &stage.signature {
            let labels = exp
                .rows
                .iter()
                .map(|f| {
                    system
                        .info()
                        .target(&f.target, fidelity.as_str())
                        .map(|t| t.1)
                })
                .collect::<Result<Vec<_>, String>>()
                .map_err(anyhow::Error::msg)?;
            let mut e = Experiment::new(
                exp.id.clone(),
                design.thresholds.residuals.clone(),
                labels,
                &design.table,
                fidelity,
            );
            for (fault, out) in exp
                .rows
                .iter()
                .zip(signature_runs.by_ref().take(exp.rows.len()))
            {
                e.push_run(&out, fault.onset_s(), exp.relative_size);
            }
            rep.experiments.push(e);
        }
        for exp in &stage.reconfiguration {
            let mut runs = Vec::new();
            for (m, (out, records)) in methods.into_iter().zip(recorded_runs.by_ref().take(3)) {
                let value = match exp.metric {
                    ReconfigMetric::FinalAbsError { state } => out
                        .tracking
                        .get(state)
                        .map_or(f64::NAN, |t| t.final_abs_error),
                    ReconfigMetric::PositionRms => {
                        out.position_rms_after_onset_m.unwrap_or(f64::NAN)
                    }
                    ReconfigMetric::FinalDistance { states } => states
                        .iter()
                        .map(|&k| {
                            out.tracking
                                .get(k)
                                .map_or(f64::NAN, |t| t.final_abs_error.powi(2))
                        })
                        .sum::<f64>()
                        .sqrt(),
                };
                let error = out.exit.is_completed().then_some(value);
                runs.push((m, error, out, records));
            }
            let chosen = if runs[1].1.is_some() { 1 } else { 2 };
            let other = 3 - chosen;
            let switch = |i: usize| runs[i].2.reconfiguration.map(|r| r.t_s);
            rep.comparisons.push(Comparison::from_records(
                exp.id.clone(),
                &exp.compared,
                &runs[0].3,
                &runs[chosen].3,
                exp.fault.onset_s(),
                switch(chosen),
                exp.as_error,
            ));
            let (unit, metric) = match exp.metric {
                ReconfigMetric::FinalAbsError { state } => (
                    system.info().states[state].unit.clone(),
                    "final |true level - reference| of the faulty sensor's tank".to_string(),
                ),
                ReconfigMetric::PositionRms => (
                    "m".to_string(),
                    "RMS of the true position error after onset".to_string(),
                ),
                ReconfigMetric::FinalDistance { states } => (
                    states
                        .first()
                        .map_or_else(String::new, |&k| system.info().states[k].unit.clone()),
                    "final distance between the true and the reference position".to_string(),
                ),
            };
            rep.reconfiguration.push(ReconfigResult {
                id: exp.id.clone(),
                error_without: runs[0].1.unwrap_or(f64::INFINITY),
                error_with: runs[chosen].1.unwrap_or(f64::INFINITY),
                unit,
                metric,
                method: runs[chosen].0.to_string(),
                switch_t_s: switch(chosen),
                other_method: Some(runs[other].0.to_string()),
                other_error: runs[other].1,
                other_exit: Some(runs[other].2.exit.to_string()),
            });
        }
        for (exp, out) in stage.strategy.iter().zip(strategy_runs) {
            let est = out.fault_estimate.map(|e| e.additive.to_degrees());
            let deg = exp.amplitude_deg;
            let expected = if deg < exp.band_deg[0] {
                "passive"
            } else if deg > exp.band_deg[1] {
                "restructure"
            } else {
                "reconfigure"
            };
            rep.strategy.push(StrategyResult {
                fault: exp.label.clone(),
                amplitude_deg: deg,
                estimated_deg: est,
                estimate_error_deg: est.map(|e| e - deg),
                strategy: match out.strategy {
                    Some(Strategy::Passive) => "passive",
                    Some(Strategy::Reconfigure) => "reconfigure",
                    Some(Strategy::Restructure) => "restructure",
                    None => "none",
                }
                .into(),
                expected: expected.into(),
                position_rms_m: out.position_rms_after_onset_m.unwrap_or(f64::NAN),
                exit: out.exit.to_string(),
            });
        }
        rep.thresholds.push((stage.name.clone(), design.thresholds));
    }
    Ok(rep)
}

/// Runs `sc` with reconfiguration `method` once per fault of `faults` (one fault each),
/// unrecorded, as forks of the fault-free run at their onsets
/// ([`System::run_forked_at_onsets`]); a row that cannot be forked runs on its own. The
/// summaries are those of the runs made one by one from t = 0, bit for bit, in the order of
/// `faults`.
fn forked_rows(
    system: &dyn System,
    sc: &Scenario,
    design: &crate::design::FtcDesign,
    method: ReconfigMethod,
    faults: &[FaultSection],
) -> Result<Vec<RunSummary>> {
    if faults.is_empty() {
        return Ok(Vec::new());
    }
    let mut trunk = sc.clone();
    trunk.ftc.reconfiguration = method;
    trunk.faults.clear();
    let rows: Vec<(Scenario, bool)> = faults
        .iter()
        .map(|f| {
            let mut s = trunk.clone();
            s.faults = vec![f.clone()];
            (s, false)
        })
        .collect();
    let (_, forked) = system.run_forked_at_onsets(&trunk, false, &rows, design)?;
    rows.iter()
        .zip(forked)
        .map(|((s, _), f)| match f {
            Some((summary, _)) => Ok(summary),
            None => system.run(s, design, &mut crate::record::NoRecorder),
        })
        .collect()
}
