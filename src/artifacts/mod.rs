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
//! use flatbed::scenario::{Scenario, THREE_TANK_TOML};
//! # fn main() -> anyhow::Result<()> {
//! let sc = Scenario::from_toml(THREE_TANK_TOML, "built-in")?;
//! let th = flatbed::runner::thresholds_for(&sc, None)?;
//! let art = flatbed::runner::run_with(&sc, th, true)?;
//! let out = std::path::Path::new("out/three-tank");
//! artifacts::write_run_outputs(out, &sc, &art, &PictureArgs::default())?;
//! let again = RunData::load_dir(out)?; // what `flatbed render` does
//! assert_eq!(again.series.rows(), art.series.rows());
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

use crate::closed_loop::TimeSeries;
use crate::runner::RunArtifacts;
use crate::scenario::Scenario;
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

/// Which plant a recorded series comes from, detected by its columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantView {
    /// Three-tank process: states `x1, x2, x3` (levels, m), inputs `u1, u2` (m³/s).
    ThreeTank,
    /// Quadrotor: states `x, y, z, vx, vy, vz, psi, theta, phi, dpsi, dtheta, dphi`
    /// (m, m/s, rad, rad/s; world z up), inputs `u1..u4`.
    Quadrotor,
}

impl PlantView {
    /// Detects the plant from the column names (`true_x1` → tanks, `true_psi` → quadrotor).
    pub fn detect(series: &TimeSeries) -> Result<Self> {
        let has = |c: &str| series.column_index(c).is_some();
        if has("true_psi") && has("true_x") && has("true_z") {
            Ok(Self::Quadrotor)
        } else if has("true_x1") && has("true_x3") {
            Ok(Self::ThreeTank)
        } else {
            bail!(
                "cannot tell the plant from the recorded columns (expected `true_x1` for the \
                 three-tank process or `true_psi` for the quadrotor; have {} columns)",
                series.columns.len()
            )
        }
    }

    /// Unit of a state, for descriptions and chart labels.
    pub fn state_unit(self, state: &str) -> &'static str {
        match self {
            Self::ThreeTank => "m",
            Self::Quadrotor => match state {
                "x" | "y" | "z" => "m",
                "vx" | "vy" | "vz" => "m/s",
                "psi" | "theta" | "phi" => "rad",
                "dpsi" | "dtheta" | "dphi" => "rad/s",
                _ => "",
            },
        }
    }

    /// Unit of an input.
    pub fn input_unit(self) -> &'static str {
        match self {
            Self::ThreeTank => "m³/s",
            Self::Quadrotor => "N or N·m (per the plant's input definition)",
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

/// One finished run as recorded: the per-tick series and the summary fields.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// Per-tick records (columns as in `timeseries.csv`).
    pub series: TimeSeries,
    /// The summary fields the outputs use.
    pub summary: SummaryView,
    /// The whole summary as JSON (stored in `run.mcap` as the `summary` metadata record).
    pub summary_json: serde_json::Value,
}

impl RunData {
    /// The plant the series comes from.
    pub fn plant(&self) -> Result<PlantView> {
        PlantView::detect(&self.series)
    }

    /// Names of the columns `<prefix><name>`, in column order, with the prefix removed.
    pub fn names_with_prefix(&self, prefix: &str) -> Vec<String> {
        self.series
            .columns
            .iter()
            .filter_map(|c| c.strip_prefix(prefix).map(str::to_string))
            .collect()
    }

    /// State names (from the `true_*` columns).
    pub fn states(&self) -> Vec<String> {
        self.names_with_prefix("true_")
    }

    /// Input names (from the `cmd_*` columns).
    pub fn inputs(&self) -> Vec<String> {
        self.names_with_prefix("cmd_")
    }

    /// Residual names: from the summary, else from the `<name>_norm` columns.
    pub fn residuals(&self) -> Vec<String> {
        if !self.summary.residuals.is_empty() {
            return self.summary.residuals.clone();
        }
        self.series
            .columns
            .iter()
            .filter_map(|c| c.strip_suffix("_norm").map(str::to_string))
            .collect()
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
    /// Simulated seconds per video second (with --frames). Default: 1, or for runs longer
    /// than 30 s whatever makes the video 30 s long.
    #[arg(long)]
    pub speed: Option<f64>,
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
    art: &RunArtifacts,
    pictures: &PictureArgs,
) -> Result<PictureReport> {
    let summary_json = serde_json::to_value(&art.summary).context("serialising the summary")?;
    let data = RunData {
        series: art.series.clone(),
        summary: SummaryView::from_value(&summary_json)?,
        summary_json,
    };
    let exit = exit_status_record(&art.summary.exit, art.summary.t_end_s);
    write_run_mcap(&out_dir.join(MCAP_FILE), &data, sc, &art.thresholds, &exit)?;
    write_pictures(out_dir, &data, pictures, false)
}

/// `flatbed render DIR`: redraws the pictures of a finished run from its recorded data.
/// Returns whether everything requested was written.
pub fn render_dir(dir: &Path, pictures: &PictureArgs) -> Result<bool> {
    let start = Instant::now();
    let data = RunData::load_dir(dir)?;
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
    use crate::scenario::THREE_TANK_TOML;

    /// A synthetic quadrotor run (the quadrotor system is not wired into the runner yet):
    /// a climbing circle at 100 Hz, a fault at 2 s, isolated at 3 s.
    fn quad_run() -> Result<RunData> {
        let states = [
            "x", "y", "z", "vx", "vy", "vz", "psi", "theta", "phi", "dpsi", "dtheta", "dphi",
        ];
        let mut columns = vec!["t_s".to_string()];
        for p in ["true_", "meas_", "used_", "ref_"] {
            columns.extend(states.iter().map(|s| format!("{p}{s}")));
        }
        for p in ["cmd_", "applied_", "ff_"] {
            columns.extend((1..=4).map(|i| format!("{p}u{i}")));
        }
        for r in ["r1", "r2"] {
            columns.extend([r.to_string(), format!("{r}_norm"), format!("{r}_threshold")]);
        }
        columns.extend(["fired_mask", "isolated_mask", "reconfigured"].map(String::from));
        let mut data = Vec::new();
        for k in 0..=500 {
            let t = k as f64 * 0.01;
            let w = 0.5 * t;
            let x = [
                3.0 * w.cos(),
                3.0 * w.sin(),
                1.0 + 0.2 * t,
                -1.5 * w.sin(),
                1.5 * w.cos(),
                0.2,
                w,
                0.1,
                -0.05,
                0.5,
                0.0,
                0.0,
            ];
            data.push(t);
            for _ in 0..4 {
                data.extend(x);
            }
            data.extend([5.0; 12]);
            let r = if t >= 2.0 { 2.0 } else { 0.1 };
            data.extend([r * 0.3, r, 0.3, 0.01, 0.1, 0.1]);
            let fired = if t >= 2.5 { 1.0 } else { 0.0 };
            let iso = if t >= 3.0 { 8.0 } else { 0.0 };
            data.extend([fired, iso, if t >= 3.0 { 1.0 } else { 0.0 }]);
        }
        let summary_json = serde_json::json!({
            "scenario": "quad-test", "seed": 7, "exit": {"status": "completed"},
            "t_end_s": 5.0, "residuals": ["r1", "r2"], "thresholds": [0.3, 0.1],
            "fault_onset_s": 2.0, "detection_t_s": 2.5, "isolation_t_s": 3.0,
            "isolated": "Fu1", "fired_after_onset": ["r1"],
            "peak_normalized_after_onset": [2.0, 0.1],
            "peak_normalized_before_onset": [0.1, 0.1],
        });
        Ok(RunData {
            series: TimeSeries { columns, data },
            summary: SummaryView::from_value(&summary_json)?,
            summary_json,
        })
    }

    fn scratch(name: &str) -> Result<std::path::PathBuf> {
        let dir = std::env::temp_dir().join(format!("flatbed-art-{}-{name}", std::process::id()));
        if dir.exists() {
            std::fs::remove_dir_all(&dir)?;
        }
        std::fs::create_dir_all(&dir)?;
        Ok(dir)
    }

    #[test]
    fn plants_are_told_apart_by_their_columns() -> Result<()> {
        assert_eq!(quad_run()?.plant()?, PlantView::Quadrotor);
        let tanks = TimeSeries {
            columns: vec!["t_s".into(), "true_x1".into(), "true_x3".into()],
            data: vec![],
        };
        assert_eq!(PlantView::detect(&tanks)?, PlantView::ThreeTank);
        assert!(PlantView::detect(&TimeSeries::default()).is_err());
        Ok(())
    }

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
    fn a_quadrotor_run_round_trips_through_its_mcap_and_draws() -> Result<()> {
        let dir = scratch("quad")?;
        let run = quad_run()?;
        let sc = Scenario::from_toml(THREE_TANK_TOML, "built-in")?;
        let th = flatbed_ftc::ThresholdSet {
            residuals: vec!["r1".into(), "r2".into()],
            values: vec![0.3, 0.1],
            peaks: vec![0.24, 0.08],
            margin: 1.25,
            runs: vec![],
        };
        let exit = crate::mcap_log::ExitStatus {
            status: "completed".into(),
            success: true,
            t: 5.0,
            detail: String::new(),
        };
        let path = write_run_mcap(&dir.join(MCAP_FILE), &run, &sc, &th, &exit)?;
        let report = crate::mcap_log::inspect(&path)?;
        let count = |t: &str| report.topic(t).map_or(0, |i| i.message_count);
        assert_eq!(count("/state/true"), 501);
        assert_eq!(count("/tf"), 501, "100 Hz ticks give one transform each");
        assert_eq!(count("/scene"), 21, "4 Hz over 5 s, plus the last tick");

        let back = RunData::from_mcap(&path)?;
        assert_eq!(back.series.columns, run.series.columns);
        for (a, b) in back.series.data.iter().zip(&run.series.data) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} vs {b}");
        }

        let args = PictureArgs {
            frames: true,
            fps: 4,
            size: FrameSize {
                width: 320,
                height: 180,
            },
            speed: None,
        };
        let pics = write_pictures(&dir, &back, &args, false)?;
        assert_eq!(pics.charts.len(), 3);
        if pics.skipped_3d.is_none() {
            assert!(dir.join(TRAJECTORY_FILE).is_file());
            assert_eq!(pics.frames, 21, "5 s at 4 frames/s, both ends");
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }
}
