//! The outputs people look at after a run: `run.mcap` (Foxglove), `trajectory.png`,
//! `charts/*.png` and, on request, an image sequence `frames/frame_000001.png …`.
//!
//! Everything here works from recorded data only — a [`RunData`] (the per-tick
//! [`TimeSeries`] plus the fields of `summary.json` that pictures need) — so `flatbed render`
//! can redraw a finished run without simulating it again, from `timeseries.csv` +
//! `summary.json` or from `run.mcap` alone ([`replay`]).
//!
//! | file | written by | content |
//! |---|---|---|
//! | `run.mcap` | [`write_run_mcap`] | flat JSON topics per tick, `/log` events, `/scene`, `/tf` (quadrotor), metadata |
//! | `trajectory.png` | [`write_pictures`] | final 3D scene (needs a wgpu adapter; skipped with one line if there is none) |
//! | `charts/residuals.png` | [`write_pictures`] | normalised residuals with the ±1 band, onset and detection lines |
//! | `charts/states.png` | [`write_pictures`] | true, measured and used states against the reference |
//! | `charts/signature.png` | [`write_pictures`] | the run's fired pattern after the onset, with peaks |
//! | `frames/frame_NNNNNN.png` | [`write_frames`] | the 3D scene over time at `--fps`, for ffmpeg |
//!
//! Every file is written under a temporary name and renamed when complete.
//!
//! ```no_run
//! use flatbed::artifacts::{self, PictureArgs, RunData};
//! use flatbed::record::Records;
//! # fn main() -> anyhow::Result<()> {
//! let sc = flatbed::scenario::builtin(flatbed::systems::find("three-tank").expect("built in"))?;
//! let design = flatbed::runner::design_for(&sc, None)?;
//! let mut records = Records::default();
//! let summary = flatbed::runner::run(&sc, &design, &mut records)?;
//! let out = std::path::Path::new("out/three-tank");
//! std::fs::create_dir_all(out)?;
//! std::fs::write(out.join("summary.json"), serde_json::to_string(&summary)?)?;
//! artifacts::write_run_outputs(out, &sc, &summary, &records, &design, &PictureArgs::default())?;
//! let again = RunData::load_dir(out)?; // what `flatbed render` does (here from run.mcap)
//! assert_eq!(again.series.rows(), records.rows());
//! # Ok(())
//! # }
//! ```

mod mcap_run;
mod pictures;
pub mod replay;

pub use mcap_run::{exit_status_record, write_run_mcap};
pub use pictures::{
    PictureReport, frame_times, trajectory_renderer, write_charts, write_frames, write_pictures,
};

use crate::design::FtcDesign;
use crate::record::{Records, RunHeader};
use crate::scenario::Scenario;
use crate::scene::SceneSpec;
use crate::summary::RunSummary;
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::path::Path;
use std::time::Instant;

/// File name of the MCAP log in a run directory.
pub const MCAP_FILE: &str = "run.mcap";
/// File name of the 3D picture of the final state.
pub const TRAJECTORY_FILE: &str = "trajectory.png";
/// Directory of the charts.
pub const CHARTS_DIR: &str = "charts";
/// Directory of the frame sequence.
pub const FRAMES_DIR: &str = "frames";
/// What to install when no graphics adapter exists (Debian/Ubuntu packages).
pub const ADAPTER_HINT: &str = "mesa-vulkan-drivers libvulkan1";

/// Columns recorded per tick, as a row-major table with their names (the layout of
/// `timeseries.csv`, see [`Records`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    /// Column names.
    pub columns: Vec<String>,
    /// Row-major values.
    pub data: Vec<f64>,
}

impl TimeSeries {
    /// The table of some records.
    pub fn of(records: &Records) -> Self {
        Self {
            columns: records.columns(),
            data: records.iter_rows().flatten().copied().collect(),
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        if self.columns.is_empty() {
            0
        } else {
            self.data.len() / self.columns.len()
        }
    }

    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// One column's values.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        let n = self.columns.len();
        Some(self.data.chunks_exact(n).map(|r| r[i]).collect())
    }
}

/// How a recorded run is drawn, from its header's scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantView {
    /// Tanks with levels and pumps.
    ThreeTank,
    /// A vehicle in space.
    Quadrotor,
}

impl PlantView {
    /// The view of a header's scene, if it has one.
    pub fn of(header: &RunHeader) -> Result<Self> {
        match header.scene {
            SceneSpec::Tanks { .. } => Ok(Self::ThreeTank),
            SceneSpec::Vehicle { .. } => Ok(Self::Quadrotor),
            SceneSpec::None => bail!("system `{}` has no 3D scene", header.system),
        }
    }
}

/// The fields of `summary.json` the outputs use. Unknown fields are ignored and missing
/// ones default, so summaries of newer or older versions still load.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct SummaryView {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Exit status as serialised (`{"status": "completed"}`, …).
    pub exit: serde_json::Value,
    /// Time reached, s.
    pub t_end_s: f64,
    /// Residual names.
    pub residuals: Vec<String>,
    /// Threshold per residual, residual units.
    pub thresholds: Vec<f64>,
    /// Earliest injected fault onset, s.
    pub fault_onset_s: Option<f64>,
    /// First firing, s.
    pub detection_t_s: Option<f64>,
    /// Isolation decision time, s.
    pub isolation_t_s: Option<f64>,
    /// Isolated fault label (`"Fx2"`, `"Fx1|Fx3"`, `"none"`).
    pub isolated: String,
    /// Residuals that fired after the onset.
    pub fired_after_onset: Vec<String>,
    /// max |r|/threshold before the onset.
    pub peak_normalized_before_onset: Vec<f64>,
    /// max |r|/threshold after the onset.
    pub peak_normalized_after_onset: Vec<f64>,
    /// Reconfiguration in force at the end, as serialised.
    pub reconfiguration: Option<serde_json::Value>,
}

impl SummaryView {
    /// The view of a summary as JSON.
    pub fn from_value(json: &serde_json::Value) -> Result<Self> {
        Self::deserialize(json).context("reading the run summary")
    }

    /// The exit status name (`completed`, `plant_failed`, …).
    pub fn exit_name(&self) -> &str {
        self.exit
            .get("status")
            .and_then(|s| s.as_str())
            .unwrap_or("unknown")
    }
}

/// One finished run as recorded: its header, the per-tick table and the summary fields.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// What the run is.
    pub header: RunHeader,
    /// Per-tick records (columns as in `timeseries.csv`).
    pub series: TimeSeries,
    /// The summary fields the outputs use.
    pub summary: SummaryView,
    /// The whole summary as JSON (stored in `run.mcap` as the `summary` metadata record).
    pub summary_json: serde_json::Value,
}

impl RunData {
    /// The data of a run that just ended.
    pub fn of_run(summary: &RunSummary, records: &Records) -> Result<Self> {
        let summary_json = serde_json::to_value(summary).context("serialising the summary")?;
        Ok(Self {
            header: records.header.clone(),
            series: TimeSeries::of(records),
            summary: SummaryView::from_value(&summary_json)?,
            summary_json,
        })
    }

    /// The typed records (header and ticks).
    pub fn records(&self) -> Result<Records> {
        let r = Records::new(self.header.clone());
        if self.series.columns != r.columns() {
            bail!("the recorded columns do not match the run's header");
        }
        Records::from_rows(self.header.clone(), self.series.data.clone())
    }

    /// How the run is drawn.
    pub fn plant(&self) -> Result<PlantView> {
        PlantView::of(&self.header)
    }

    /// State names.
    pub fn states(&self) -> Vec<String> {
        self.header.states.iter().map(|s| s.name.clone()).collect()
    }

    /// Input names.
    pub fn inputs(&self) -> Vec<String> {
        self.header.inputs.iter().map(|s| s.name.clone()).collect()
    }

    /// Residual names.
    pub fn residuals(&self) -> Vec<String> {
        self.header
            .residuals
            .iter()
            .map(|r| r.name.clone())
            .collect()
    }

    /// Unit of a state, for labels.
    pub fn state_unit(&self, state: &str) -> String {
        self.header
            .states
            .iter()
            .find(|s| s.name == state)
            .map(|s| s.unit.clone())
            .unwrap_or_default()
    }

    /// A column, or an error naming it.
    pub fn column(&self, name: &str) -> Result<Vec<f64>> {
        self.series
            .column(name)
            .with_context(|| format!("the recorded series has no column `{name}`"))
    }
}

/// Options of the picture outputs, shared by `flatbed run` and `flatbed render`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct PictureArgs {
    /// Also write the 3D scene over time as DIR/frames/frame_000001.png … (for ffmpeg).
    #[arg(long)]
    pub frames: bool,
    /// Frames per second of video time (with --frames).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=240))]
    pub fps: u32,
    /// Image size of trajectory.png and the frames, WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: FrameSize,
    /// Simulated seconds per video second (with --frames), a positive number. Default: 1, or
    /// for runs longer than 30 s whatever makes the video 30 s long. The frames (run duration ×
    /// fps / speed) must stay within FLATBED_MAX_FRAMES (default 100000).
    #[arg(long, value_parser = parse_speed, allow_negative_numbers = true)]
    pub speed: Option<f64>,
}

impl PictureArgs {
    /// Checks that `--frames` for a run of `t_end_s` seconds writes at most
    /// [`crate::limits::FRAMES`] frames: t_end·fps/speed + 1, or with the default speed at most
    /// 30 s of video. Without `--frames` there is nothing to check.
    pub fn check_frames(&self, t_end_s: f64) -> Result<()> {
        if !self.frames {
            return Ok(());
        }
        let video_s = match self.speed {
            Some(speed) => t_end_s / speed,
            None => t_end_s.min(30.0),
        };
        let frames = video_s * f64::from(self.fps) + 1.0;
        crate::limits::within(
            &crate::limits::FRAMES,
            frames,
            "raise --speed or lower --fps",
        )
        .map_err(|m| anyhow::anyhow!("--frames for {t_end_s} s at --fps {}: {m}", self.fps))
    }
}

/// Parses `--speed`: a finite number > 0 (simulated seconds per video second).
pub fn parse_speed(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!(
            "`{s}` is not a positive number of simulated seconds per video second"
        )),
    }
}

impl Default for PictureArgs {
    fn default() -> Self {
        Self {
            frames: false,
            fps: 30,
            size: FrameSize {
                width: 1280,
                height: 720,
            },
            speed: None,
        }
    }
}

/// An image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameSize {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
}

impl std::fmt::Display for FrameSize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// Parses `WIDTHxHEIGHT` (e.g. `1280x720`), each side 16 ..= 8192 px.
pub fn parse_size(s: &str) -> Result<FrameSize, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT such as 1280x720, got `{s}`"))?;
    let side = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("{what} `{v}` in `{s}` is not a whole number"))?;
        if !(16..=8192).contains(&n) {
            return Err(format!("{what} {n} px in `{s}` must be 16 ..= 8192"));
        }
        Ok(n)
    };
    Ok(FrameSize {
        width: side(w, "width")?,
        height: side(h, "height")?,
    })
}

/// Writes `run.mcap`, `trajectory.png`, the charts and (with `--frames`) the frames of a
/// finished run into `out_dir`, printing one line per skipped or slow step on stderr.
pub fn write_run_outputs(
    out_dir: &Path,
    sc: &Scenario,
    summary: &RunSummary,
    records: &Records,
    design: &FtcDesign,
    pictures: &PictureArgs,
) -> Result<PictureReport> {
    pictures.check_frames(summary.t_end_s)?;
    let data = RunData::of_run(summary, records)?;
    let exit = exit_status_record(&summary.exit, summary.t_end_s);
    write_run_mcap(
        &out_dir.join(MCAP_FILE),
        &data,
        sc,
        &design.thresholds,
        &exit,
    )?;
    write_pictures(out_dir, &data, pictures, false)
}

/// `flatbed render DIR`: redraws the pictures of a finished run from its recorded data.
/// Returns whether everything requested was written.
pub fn render_dir(dir: &Path, pictures: &PictureArgs) -> Result<bool> {
    let start = Instant::now();
    let data = RunData::load_dir(dir)?;
    pictures.check_frames(data.summary.t_end_s)?;
    let report = write_pictures(dir, &data, pictures, true)?;
    println!(
        "rendered {} chart(s){}{} into {} in {:.1} s",
        report.charts.len(),
        if report.trajectory.is_some() {
            " and trajectory.png"
        } else {
            ""
        },
        if report.frames > 0 {
            format!(", {} frame(s)", report.frames)
        } else {
            String::new()
        },
        dir.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(true)
}

/// `flatbed inspect FILE.mcap`: prints the report of [`crate::mcap_log::inspect`].
pub fn inspect_file(path: &Path) -> Result<bool> {
    let report = crate::mcap_log::inspect(path)?;
    print!("{report}");
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_name_the_value() {
        assert_eq!(
            parse_size("640x360"),
            Ok(FrameSize {
                width: 640,
                height: 360
            })
        );
        assert!(parse_size("640").is_err_and(|e| e.contains("`640`")));
        assert!(parse_size("0x360").is_err());
    }

    #[test]
    fn speeds_must_be_positive_numbers_and_frames_stay_within_the_limit() {
        assert_eq!(parse_speed("2.5"), Ok(2.5));
        for bad in ["0", "-1", "nan", "inf", "fast"] {
            assert!(parse_speed(bad).is_err_and(|e| e.contains(bad)), "{bad}");
        }
        let args = |speed| PictureArgs {
            frames: true,
            speed,
            ..PictureArgs::default()
        };
        // 500 s at 30 fps and 1e-9 s per video second once asked for 1.5e13 frames.
        let e = args(Some(1e-9))
            .check_frames(500.0)
            .expect_err("too many frames");
        assert!(e.to_string().contains("FLATBED_MAX_FRAMES"), "{e}");
        assert!(args(Some(1.0)).check_frames(500.0).is_ok());
        assert!(
            args(None).check_frames(1e7).is_ok(),
            "the default speed makes 30 s of video"
        );
    }
}
