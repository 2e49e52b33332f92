//! The outputs people look at after a run: `trajectory.png`, `charts/*.png` and, on request,
//! an image sequence `frames/frame_000001.png …`, drawn from a run's typed [`Records`](crate::record::Records); and
//! reading a run back ([`replay`]) from `timeseries.csv` + `summary.json` or from `run.mcap`
//! alone, so `flatbed render` can redraw a finished run without simulating it again.
//!
//! | file | written by | content |
//! |---|---|---|
//! | `run.mcap` | [`crate::record::McapRecorder`], during the run | flat JSON topics per tick, `/log` events, `/scene`, `/tf` (vehicles), metadata |
//! | `trajectory.png` | [`write_pictures`] | final 3D scene (needs a wgpu adapter; skipped with one line if there is none) |
//! | `charts/residuals.png` | [`write_pictures`] | normalised residuals with the ±1 band, onset and detection lines |
//! | `charts/states.png` | [`write_pictures`] | true, measured and used states against the reference |
//! | `charts/signature.png` | [`write_pictures`] | the run's fired pattern after the onset, with peaks |
//! | `frames/frame_NNNNNN.png` | [`write_frames`] | the 3D scene over time at `--fps`, for ffmpeg |
//!
//! Every file is written under a temporary name and renamed when complete.
//!
//! ```no_run
//! use flatbed::artifacts::{self, PictureArgs, replay};
//! use flatbed::record::{McapRecorder, Records, Tee};
//! # fn main() -> anyhow::Result<()> {
//! let system = flatbed::systems::builtin("three-tank").expect("built in");
//! let sc = flatbed::systems::scenario_of(system)?;
//! let design = flatbed::runner::design_for(system, &sc, None)?;
//! let out = std::path::Path::new("out/three-tank");
//! let mut records = Records::default();
//! let mut mcap = McapRecorder::new(&out.join(artifacts::MCAP_FILE), &sc);
//! system.run(&sc, &design, &mut Tee(vec![&mut records, &mut mcap]))?;
//! artifacts::write_pictures(out, &records, &PictureArgs::default(), false)?;
//! // What `flatbed render` does without the table: the same records from run.mcap alone.
//! let again = replay::read_mcap(&out.join(artifacts::MCAP_FILE))?;
//! assert_eq!(again.rows(), records.rows());
//! # Ok(())
//! # }
//! ```

mod pictures;
pub mod replay;

pub use pictures::{
    PictureReport, frame_times, trajectory_renderer, write_charts, write_frames, write_pictures,
};

use crate::output::StagedEntries;
use anyhow::Result;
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

/// `flatbed render DIR`: redraws the pictures of a finished run from its recorded data.
/// Returns whether everything requested was written.
///
/// The pictures are drawn into `DIR/.render.partial` and moved over the old ones only when all
/// are written, each top-level entry (`trajectory.png`, `charts/`, `frames/`) replacing its
/// namesake whole: a render that fails (no adapter for `--frames`, a full disk) leaves the old
/// pictures as they were.
pub fn render_dir(dir: &Path, pictures: &PictureArgs) -> Result<bool> {
    let start = Instant::now();
    let records = replay::load_dir(dir)?;
    pictures.check_frames(records.t_end_s())?;
    let staged = StagedEntries::begin(dir, RENDER_STAGING_DIR)?;
    let report = write_pictures(staged.path(), &records, pictures, true)?;
    staged.commit()?;
    if let Some(line) = report.frames_line(dir, pictures.fps) {
        eprintln!("{line}");
    }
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

/// Where `flatbed render DIR` draws before it moves the pictures into `DIR`.
const RENDER_STAGING_DIR: &str = ".render.partial";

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
