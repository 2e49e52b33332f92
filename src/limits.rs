//! Limits on the work and memory one input can ask for, so that a mistyped number is a clear
//! error instead of a hang or an allocation failure. Each limit is one [`Limit`] here, listed in
//! [`ALL`] (the README's "Limits" table lists the same, a test checks it), named in the error it
//! causes. The ones a user could mean to exceed are set by an environment variable
//! (`FLATBED_MAX_TICKS=5000000`, read when checked; a value that is not a whole number ≥ 1 is an
//! error, not ignored).

use anyhow::{Context, Result, bail};
use std::io::Read;
use std::path::Path;

/// One limit: a default, and the environment variable that replaces it, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// What is limited, for people and the README (`control ticks per run`).
    pub what: &'static str,
    /// The default value.
    pub default: u64,
    /// The environment variable that sets another value, if the limit can be changed.
    pub var: Option<&'static str>,
    /// What happens when the limit is exceeded, for the README (`scenario error at dt_s`).
    pub error: &'static str,
}

impl Limit {
    /// The value in force: the environment variable's, if set, else the default. A set variable
    /// that is not a whole number ≥ 1 is an error naming it.
    pub fn get(&self) -> Result<u64, String> {
        let Some(var) = self.var else {
            return Ok(self.default);
        };
        match std::env::var(var) {
            Err(std::env::VarError::NotPresent) => Ok(self.default),
            Err(std::env::VarError::NotUnicode(_)) => Err(format!("{var} is not valid text")),
            Ok(v) => match v.trim().parse::<u64>() {
                Ok(n) if n >= 1 => Ok(n),
                _ => Err(format!(
                    "{var} = `{v}` is not a whole number ≥ 1 (the {} limit, default {})",
                    self.what, self.default
                )),
            },
        }
    }

    /// How to raise it, for error messages: `set FLATBED_MAX_TICKS` or `a fixed limit`.
    pub fn how_to_raise(&self) -> String {
        self.var
            .map_or_else(|| "a fixed limit".to_string(), |v| format!("or set {v}"))
    }
}

/// Largest scenario name, characters (it names a directory and titles every chart).
pub const MAX_NAME_CHARS: usize = 200;

/// Largest input file (scenario, campaign, design), bytes.
pub const MAX_INPUT_BYTES: u64 = 4 << 20;

/// Default largest number of control ticks per run (`duration_s / dt_s`); a recorded tick costs
/// about 0.7 kB, so this bounds one run's records near 1.4 GB. Set with `FLATBED_MAX_TICKS`.
pub const MAX_TICKS: u64 = 2_000_000;

/// Default largest number of plant integration steps per control tick (`dt_s / plant_step_s`,
/// `dt_s / physics_dt_s`, `dt_s / fluid_column.max_step_s`). Set with `FLATBED_MAX_SUBSTEPS`.
pub const MAX_SUBSTEPS: f64 = 10_000.0;

/// Default largest number of plant integration steps per run (ticks × steps per tick): about
/// 200 s of a Rapier plant (≈ 10 µs a step). Set with `FLATBED_MAX_PLANT_STEPS`.
pub const MAX_PLANT_STEPS: u64 = 20_000_000;

/// Default largest number of runs in one campaign. Set with `FLATBED_MAX_RUNS`.
pub const MAX_RUNS: u64 = 10_000_000;

/// Default largest number of frames one `--frames` call writes. Set with `FLATBED_MAX_FRAMES`.
pub const MAX_FRAMES: u64 = 100_000;

/// Largest worker thread count (`campaign --jobs`).
pub const MAX_JOBS: usize = 1024;

/// Default largest number of noise seeds per calibration variation or campaign grid point. Set
/// with `FLATBED_MAX_SEEDS`.
pub const MAX_SEEDS: u64 = 100_000;

/// Largest GLR window, control samples (`ftc.decision.window_s / dt_s`): each tick costs one
/// pass over the window per residual.
pub const MAX_GLR_WINDOW: u64 = 100_000;

/// `MAX_TICKS` as a [`Limit`].
pub const TICKS: Limit = Limit {
    what: "control ticks per run (duration_s / dt_s)",
    default: MAX_TICKS,
    var: Some("FLATBED_MAX_TICKS"),
    error: "scenario error at `dt_s`",
};

/// `MAX_SUBSTEPS` as a [`Limit`].
pub const SUBSTEPS: Limit = Limit {
    what: "plant integration steps per control tick (dt_s / plant_step_s, physics_dt_s or \
           fluid_column.max_step_s)",
    default: MAX_SUBSTEPS as u64,
    var: Some("FLATBED_MAX_SUBSTEPS"),
    error: "scenario error at the step's key",
};

/// `MAX_PLANT_STEPS` as a [`Limit`].
pub const PLANT_STEPS: Limit = Limit {
    what: "plant integration steps per run (duration_s / the step)",
    default: MAX_PLANT_STEPS,
    var: Some("FLATBED_MAX_PLANT_STEPS"),
    error: "scenario error at the step's key",
};

/// `MAX_RUNS` as a [`Limit`].
pub const RUNS: Limit = Limit {
    what: "runs in one campaign",
    default: MAX_RUNS,
    var: Some("FLATBED_MAX_RUNS"),
    error: "campaign error before any run",
};

/// `MAX_SEEDS` as a [`Limit`].
pub const SEEDS: Limit = Limit {
    what: "noise seeds per campaign grid point or calibration variation (noise_seeds, \
           thresholds.seeds, thresholds.training_seeds)",
    default: MAX_SEEDS,
    var: Some("FLATBED_MAX_SEEDS"),
    error: "campaign error at the key",
};

/// `MAX_FRAMES` as a [`Limit`].
pub const FRAMES: Limit = Limit {
    what: "frames written by one --frames call (duration × fps / speed)",
    default: MAX_FRAMES,
    var: Some("FLATBED_MAX_FRAMES"),
    error: "command error before the run",
};

/// `MAX_GLR_WINDOW` as a [`Limit`].
pub const GLR_WINDOW: Limit = Limit {
    what: "GLR window, control samples (ftc.decision.window_s / dt_s)",
    default: MAX_GLR_WINDOW,
    var: Some("FLATBED_MAX_GLR_WINDOW"),
    error: "scenario error at `ftc.decision.window_s`",
};

/// `MAX_INPUT_BYTES` as a [`Limit`].
pub const INPUT_BYTES: Limit = Limit {
    what: "bytes of a scenario, campaign or design file",
    default: MAX_INPUT_BYTES,
    var: None,
    error: "error naming the file",
};

/// `MAX_NAME_CHARS` as a [`Limit`].
pub const NAME_CHARS: Limit = Limit {
    what: "characters of a scenario name",
    default: MAX_NAME_CHARS as u64,
    var: None,
    error: "scenario error at `name`",
};

/// `MAX_JOBS` as a [`Limit`].
pub const JOBS: Limit = Limit {
    what: "worker threads (campaign --jobs)",
    default: MAX_JOBS as u64,
    var: None,
    error: "command-line error",
};

/// Every limit, in the order of the README's table.
pub const ALL: [Limit; 10] = [
    TICKS,
    SUBSTEPS,
    PLANT_STEPS,
    GLR_WINDOW,
    RUNS,
    SEEDS,
    FRAMES,
    JOBS,
    INPUT_BYTES,
    NAME_CHARS,
];

/// The tick limit in force (see [`TICKS`]).
pub fn max_ticks() -> Result<u64, String> {
    TICKS.get()
}

/// Checks that `count` (a number of things, possibly huge or not finite) is within `limit`,
/// else says by how much in words, with `what_to_change`.
pub fn within(limit: &Limit, count: f64, what_to_change: &str) -> Result<(), String> {
    let max = limit.get()?;
    if count.is_finite() && count <= max as f64 {
        Ok(())
    } else {
        Err(format!(
            "gives {count:.3e} {}; the limit is {max} ({what_to_change}, {})",
            limit.what,
            limit.how_to_raise()
        ))
    }
}

/// Opens a regular file of at most `max_bytes` for reading, refusing anything else (a device
/// such as `/dev/zero` would never end, a directory cannot be read).
fn open_regular(path: &Path, max_bytes: u64) -> Result<std::io::Take<std::fs::File>> {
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
    Ok(std::fs::File::open(path)
        .with_context(|| format!("opening {}", path.display()))?
        .take(max_bytes.saturating_add(1)))
}

/// Reads a UTF-8 text file of at most `max_bytes`, refusing anything that is not a regular file
/// (a device such as `/dev/zero` would never end).
pub fn read_text(path: &Path, max_bytes: u64) -> Result<String> {
    let mut text = String::new();
    open_regular(path, max_bytes)?
        .read_to_string(&mut text)
        .with_context(|| format!("reading {} as UTF-8 text", path.display()))?;
    if text.len() as u64 > max_bytes {
        bail!("{}: larger than {max_bytes} bytes", path.display());
    }
    Ok(text)
}

/// Reads a regular file of at most `max_bytes` as bytes (an MCAP log), like [`read_text`].
pub fn read_bytes(path: &Path, max_bytes: u64) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    open_regular(path, max_bytes)?
        .read_to_end(&mut bytes)
        .with_context(|| format!("reading {}", path.display()))?;
    if bytes.len() as u64 > max_bytes {
        bail!("{}: larger than {max_bytes} bytes", path.display());
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_beyond_a_limit_or_not_finite_are_refused_naming_the_override() {
        assert!(within(&JOBS, 10.0, "fewer jobs").is_ok());
        for bad in [2048.0, f64::INFINITY, f64::NAN] {
            let e = within(&JOBS, bad, "fewer jobs").expect_err("over the limit");
            assert!(e.contains("1024") && e.contains("fixed"), "{e}");
        }
        let e = within(&TICKS, 1e12, "raise dt_s").expect_err("over");
        assert!(
            e.contains("FLATBED_MAX_TICKS") && e.contains("raise dt_s"),
            "{e}"
        );
    }
}
