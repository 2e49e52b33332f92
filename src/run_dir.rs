//! A run's output directory, as `flatbed run` writes it: `timeseries.csv` and `run.mcap`
//! during the run, then `thresholds.json`, `design.json`, `summary.json` and (on request) the
//! pictures, all staged in `<dir>.partial` and moved over the previous outputs when complete
//! ([`OutputDir`]). The CLI and the Python package call the same function.
//!
//! ```no_run
//! use flatbed::artifacts::PictureArgs;
//! use flatbed::record::NoRecorder;
//! # fn main() -> anyhow::Result<()> {
//! let sc = flatbed::scenario::default_scenario()?;
//! let out = std::path::Path::new("out/quadrotor");
//! let done = flatbed::run_dir::write_run(
//!     &sc,
//!     out,
//!     || flatbed::runner::design_for(&sc, None),
//!     Some(&PictureArgs::default()),
//!     &mut NoRecorder,
//! )?;
//! println!("{}: isolated {}", sc.name, done.summary.isolated);
//! # Ok(())
//! # }
//! ```

use crate::artifacts::{self, PictureArgs, PictureReport};
use crate::design::FtcDesign;
use crate::output::{OutputDir, write_atomic};
use crate::record::{CsvRecorder, McapRecorder, Recorder, Records, Tee};
use crate::scenario::Scenario;
use crate::summary::RunSummary;
use anyhow::Result;
use std::path::Path;

/// What [`write_run`] made.
#[derive(Debug, Clone)]
pub struct RunFiles {
    /// The run's summary (as written to `summary.json`).
    pub summary: RunSummary,
    /// The design it ran with (as written to `design.json`).
    pub design: FtcDesign,
    /// The pictures written, if any were asked for.
    pub pictures: Option<PictureReport>,
}

/// Runs `sc` and writes its outputs into `out_dir`, replacing an earlier run's outputs only
/// when everything is written. `design` is called after the directory was accepted (a
/// directory that must not be replaced is refused before the design's work); `extra` gets the
/// header and every tick besides the CSV and MCAP recorders; with `pictures`, the charts,
/// `trajectory.png` (when a graphics adapter exists) and the frames it asks for are drawn.
pub fn write_run(
    sc: &Scenario,
    out_dir: &Path,
    design: impl FnOnce() -> Result<FtcDesign>,
    pictures: Option<&PictureArgs>,
    extra: &mut dyn Recorder,
) -> Result<RunFiles> {
    if let Some(p) = pictures {
        p.check_frames(sc.duration_s)?;
    }
    let dir = OutputDir::begin(out_dir)?;
    let design = design()?;
    let mut records = Records::default();
    let mut csv = CsvRecorder::new(&dir.path().join("timeseries.csv"));
    let mut mcap = McapRecorder::new(&dir.path().join(artifacts::MCAP_FILE), sc);
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut csv, &mut mcap, extra];
    if pictures.is_some() {
        recorders.push(&mut records);
    }
    let summary = crate::runner::run(sc, &design, &mut Tee(recorders))?;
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
    Ok(RunFiles {
        summary,
        design,
        pictures,
    })
}
