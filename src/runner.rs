//! Running one scenario end to end: its FTC design (loaded from `ftc.thresholds` or made now)
//! and, with [`run_into_dir`], the closed loop with every recorder and the files `flatbed run`
//! writes. A single run without files is [`System::run`] itself.

use crate::artifacts::{self, PictureArgs, PictureReport};
use crate::design::{DesignFile, DesignOptions, FtcDesign};
use crate::output::{OutputDir, write_atomic};
use crate::record::summary::RunSummary;
use crate::record::{CsvRecorder, McapRecorder, Recorder, Records, Tee};
use crate::scenario::Scenario;
use crate::systems::System;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The FTC design of a scenario of `system`: from its `ftc.thresholds` file (relative to the
/// scenario's directory) if given — a whole design, checked against the scenario's system and
/// residuals, or thresholds only, completed with the scenario's table — else made now on the
/// nominal analytical model.
pub fn design_for(
    system: &dyn System,
    sc: &Scenario,
    scenario_path: Option<&Path>,
) -> Result<FtcDesign> {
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
                .and_then(|()| d.reconfiguration_for(sc).map(drop))
                .with_context(|| format!("{} (key `ftc.thresholds`)", path.display()))?;
            Ok(d)
        }
        DesignFile::Thresholds(t) => system
            .design_with_thresholds(sc, t, &options)
            .with_context(|| format!("{} (key `ftc.thresholds`)", path.display())),
    }
}

/// The file `flatbed run` writes the run's MCAP log to, inside its output directory.
pub const MCAP_FILE: &str = artifacts::MCAP_FILE;

/// What [`run_into_dir`] did.
#[derive(Debug)]
pub struct RunInDir {
    /// The run's summary (as written to `summary.json`).
    pub summary: RunSummary,
    /// The design it ran with (as written to `design.json`).
    pub design: FtcDesign,
    /// The pictures written, when asked for.
    pub pictures: Option<PictureReport>,
    /// The output directory.
    pub dir: PathBuf,
}

/// Runs a scenario of `system` into the directory `out` and writes exactly what `flatbed run`
/// writes: `timeseries.csv` and `run.mcap` during the run, then `thresholds.json`,
/// `design.json`, `summary.json` and, with `pictures`, `trajectory.png` and `charts/` (and
/// `frames/` when asked). `design` is called once the directory is accepted (a directory that
/// must not be replaced is refused before the design's work), e.g. `|| design_for(system, sc,
/// path)`; `extra` gets the header and every tick besides the CSV and MCAP recorders.
/// Everything is staged in `<out>.partial` and moves over `out` as a whole when complete: a
/// failed run leaves the old outputs.
pub fn run_into_dir(
    system: &dyn System,
    sc: &Scenario,
    out: &Path,
    design: impl FnOnce() -> Result<FtcDesign>,
    pictures: Option<&PictureArgs>,
    extra: &mut dyn Recorder,
) -> Result<RunInDir> {
    if let Some(p) = pictures {
        p.check_frames(sc.duration_s)?;
    }
    let dir = OutputDir::begin(out)?;
    let design = design()?;
    let mut records = Records::default();
    let mut csv = CsvRecorder::new(&dir.path().join("timeseries.csv"));
    let mut mcap = McapRecorder::new(&dir.path().join(MCAP_FILE), sc);
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut csv, &mut mcap, extra];
    if pictures.is_some() {
        recorders.push(&mut records);
    }
    let summary = system.run_with_references(sc, &design, &mut Tee(recorders))?;
    write_atomic(
        &dir.path().join("thresholds.json"),
        serde_json::to_string_pretty(&design.thresholds)?.as_bytes(),
    )?;
    design.save(&dir.path().join("design.json"))?;
    write_atomic(
        &dir.path().join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    let pictures = match pictures {
        Some(p) => Some(artifacts::write_pictures(dir.path(), &records, p, false)?),
        None => None,
    };
    dir.commit()?;
    Ok(RunInDir {
        summary,
        design,
        pictures,
        dir: out.to_path_buf(),
    })
}
