//! Limits on the work and memory one input can ask for, so that a mistyped number is a clear
//! error instead of a hang or an allocation failure. Each limit is a constant here, named in the
//! error it causes; the ones a user could mean to exceed can be raised with an environment
//! variable (`FLATBED_MAX_TICKS`, …), read when checked.

use anyhow::{Context, Result, bail};
use std::io::Read;
use std::path::Path;

/// Largest scenario name, characters (it names a directory and titles every chart).
pub const MAX_NAME_CHARS: usize = 200;

/// Largest input file (scenario, campaign, design), bytes.
pub const MAX_INPUT_BYTES: u64 = 4 << 20;

/// Default largest number of control ticks per run (`duration_s / dt_s`); a recorded tick costs
/// about 0.7 kB, so this bounds one run's records near 1.4 GB. Raise with `FLATBED_MAX_TICKS`.
pub const MAX_TICKS: u64 = 2_000_000;

/// Largest number of plant integration steps per control tick (`dt_s / plant_step_s`).
pub const MAX_SUBSTEPS: f64 = 10_000.0;

/// Default largest number of runs in one campaign. Raise with `FLATBED_MAX_RUNS`.
pub const MAX_RUNS: u64 = 10_000_000;

/// Default largest number of frames one `--frames` call writes. Raise with `FLATBED_MAX_FRAMES`.
pub const MAX_FRAMES: u64 = 100_000;

/// Largest worker thread count.
pub const MAX_JOBS: usize = 1024;

/// Largest number of noise seeds per calibration variation or campaign grid point.
pub const MAX_SEEDS: u64 = 100_000;

/// A limit, raised by the environment variable `var` when it holds a larger whole number.
pub fn limit(default: u64, var: &str) -> u64 {
    std::env::var(var)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .map_or(default, |v| v.max(default))
}

/// The tick limit in force.
pub fn max_ticks() -> u64 {
    limit(MAX_TICKS, "FLATBED_MAX_TICKS")
}

/// Reads a UTF-8 text file of at most `max_bytes`, refusing anything that is not a regular file
/// (a device such as `/dev/zero` would never end).
pub fn read_text(path: &Path, max_bytes: u64) -> Result<String> {
    let meta = std::fs::metadata(path).with_context(|| format!("reading {}", path.display()))?;
    if !meta.is_file() {
        bail!("{}: not a regular file", path.display());
    }
    if meta.len() > max_bytes {
        bail!(
            "{}: {} bytes is larger than the limit of {max_bytes} bytes for an input file",
            path.display(),
            meta.len()
        );
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .with_context(|| format!("opening {}", path.display()))?
        .take(max_bytes + 1)
        .read_to_string(&mut text)
        .with_context(|| format!("reading {} as UTF-8 text", path.display()))?;
    if text.len() as u64 > max_bytes {
        bail!("{}: larger than {max_bytes} bytes", path.display());
    }
    Ok(text)
}
