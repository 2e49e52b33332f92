//! Running one scenario end to end: thresholds (loaded or calibrated), the closed loop, the
//! summary. What `flatbed run` and campaigns call.

use crate::closed_loop::TimeSeries;
use crate::scenario::{PlantKind, Scenario};
use crate::summary::RunSummary;
use crate::{quadrotor, three_tank};
use anyhow::{Context, Result, bail};
use flatbed_ftc::ThresholdSet;
use std::path::Path;

/// Everything one run produced.
pub struct RunArtifacts {
    /// The summary (`summary.json`).
    pub summary: RunSummary,
    /// Per-tick records (`timeseries.csv`); empty when not recorded.
    pub series: TimeSeries,
    /// The thresholds used.
    pub thresholds: ThresholdSet,
}

/// The thresholds of a scenario: from its `ftc.thresholds` file (relative to the scenario's
/// directory) if given, else calibrated now with the thesis protocol.
pub fn thresholds_for(sc: &Scenario, scenario_path: Option<&Path>) -> Result<ThresholdSet> {
    if let Some(file) = &sc.ftc.thresholds {
        let base = scenario_path
            .and_then(Path::parent)
            .unwrap_or(Path::new("."));
        let path = base.join(file);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading thresholds {}", path.display()))?;
        let th: ThresholdSet = serde_json::from_str(&text)
            .with_context(|| format!("parsing thresholds {}", path.display()))?;
        return Ok(th);
    }
    calibrate(sc, 2)
}

/// Calibrates the thresholds of a scenario's plant and case (thesis 2.5.4) on the analytical
/// model, whatever the scenario's fidelity: the FTC layer is designed on that model, and the
/// higher-fidelity plants are where the thresholds are validated.
pub fn calibrate(sc: &Scenario, seeds: u64) -> Result<ThresholdSet> {
    let mut design = sc.clone();
    design.fidelity = crate::scenario::Fidelity::Analytical;
    match sc.plant {
        PlantKind::ThreeTank => three_tank::calibrate(&design, seeds),
        PlantKind::Quadrotor => quadrotor::calibrate(&design, seeds),
    }
}

/// Runs a scenario with the given thresholds.
pub fn run_with(sc: &Scenario, thresholds: ThresholdSet, record: bool) -> Result<RunArtifacts> {
    let onset = sc.first_fault_onset_s();
    match sc.plant {
        PlantKind::ThreeTank => {
            let table = three_tank::structural_table(sc, sc.ftc.case)?;
            if thresholds.values.len() != table.residuals.len() {
                bail!(
                    "thresholds have {} residuals, the scenario's case needs {}",
                    thresholds.values.len(),
                    table.residuals.len()
                );
            }
            let out = three_tank::simulate(sc, Some(&thresholds.values), &table, record)?;
            let summary = RunSummary::new(&sc.name, sc.seed, &out, onset, &["x1", "x2", "x3"]);
            Ok(RunArtifacts {
                summary,
                series: out.series,
                thresholds,
            })
        }
        PlantKind::Quadrotor => {
            // The empirical signature table is learned on the analytical model, like the thresholds.
            let mut design = sc.clone();
            design.fidelity = crate::scenario::Fidelity::Analytical;
            let table = quadrotor::empirical_table(&design, &thresholds, 1)?;
            let out = quadrotor::simulate(sc, Some(&thresholds.values), &table, record)?;
            let summary = RunSummary::new(&sc.name, sc.seed, &out, onset, &quadrotor::STATES);
            Ok(RunArtifacts {
                summary,
                series: out.series,
                thresholds,
            })
        }
    }
}
