//! Running one scenario end to end: its FTC design (loaded from `ftc.thresholds` or made now),
//! the closed loop with the requested recorders, the summary. What `flatbed run` and the
//! campaigns call.

use crate::design::{DesignFile, DesignOptions, FtcDesign};
use crate::record::Recorder;
use crate::scenario::Scenario;
use crate::summary::RunSummary;
use anyhow::{Context, Result};
use std::path::Path;

/// The FTC design of a scenario: from its `ftc.thresholds` file (relative to the scenario's
/// directory) if given — a whole design, checked against the scenario's system and residuals,
/// or thresholds only, completed with the scenario's table — else made now on the nominal
/// analytical model.
pub fn design_for(sc: &Scenario, scenario_path: Option<&Path>) -> Result<FtcDesign> {
    let system = sc.system()?;
    let options = DesignOptions::default();
    let Some(file) = &sc.ftc.thresholds else {
        return system.design(sc, &options);
    };
    let base = scenario_path
        .and_then(Path::parent)
        .unwrap_or(Path::new("."));
    let path = base.join(file);
    let specs = system.residual_specs(sc)?;
    let loaded = DesignFile::load(&path)
        .with_context(|| format!("{}: key `ftc.thresholds`: the FTC design file", sc.name))?;
    match loaded {
        DesignFile::Design(d) => {
            d.check(system.info(), &specs)
                .with_context(|| format!("{} (key `ftc.thresholds`)", path.display()))?;
            Ok(d)
        }
        DesignFile::Thresholds(t) => system
            .design_with_thresholds(sc, t, &options)
            .with_context(|| format!("{} (key `ftc.thresholds`)", path.display())),
    }
}

/// Runs a scenario with a design, handing its records to `recorder`.
pub fn run(sc: &Scenario, design: &FtcDesign, recorder: &mut dyn Recorder) -> Result<RunSummary> {
    sc.system()?.run(sc, design, recorder)
}

/// Runs a scenario with a design (unrecorded) and the same run with reconfiguration off,
/// forked at its first switch; the second summary is `None` when the run never switched, as it
/// is then also the run without reconfiguration.
pub fn run_and_without_reconfiguration(
    sc: &Scenario,
    design: &FtcDesign,
) -> Result<(RunSummary, Option<RunSummary>)> {
    sc.system()?.run_and_without_reconfiguration(sc, design)
}
