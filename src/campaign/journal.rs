//! The run journal (one JSON row per finished run, appended as runs finish) and the campaign
//! manifest (`DIR/campaign.json`) that ties a directory to one campaign.
//!
//! Layout and concurrency rules: the campaign module's doc.

use super::exec::Shard;
use super::expand::FaultTruth;
use crate::output::write_atomic;
use crate::record::quality::ReconfigQuality;
use crate::record::summary::ExitStatus;
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::Isolation;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// File name of the journal in a campaign directory.
pub const JOURNAL: &str = "runs.jsonl";
/// File name of the manifest in a campaign directory.
pub const MANIFEST: &str = "campaign.json";
/// File name of the thresholds used, in a campaign directory.
pub const THRESHOLDS: &str = "thresholds.json";
/// Directory of the shard journals in a campaign directory.
pub const SHARDS: &str = "shards";

/// What a campaign directory holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Campaign name.
    pub name: String,
    /// Campaign hash (see [`super::Campaign::hash`]).
    pub hash: String,
    /// The campaign file, as given on the command line.
    pub source: String,
    /// Runs in the whole campaign (all shards).
    pub total_runs: usize,
    /// How fast the last unsharded invocation ran (absent until one finished; shards print
    /// theirs instead, the directory being shared).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throughput: Option<super::exec::Throughput>,
}

impl Manifest {
    /// Reads `DIR/campaign.json`.
    pub fn read(dir: &Path) -> Result<Self> {
        let p = dir.join(MANIFEST);
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))
    }

    /// Writes `DIR/campaign.json` (temporary name + rename).
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_atomic(
            &dir.join(MANIFEST),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )
    }

    /// Ties `dir` to this campaign for `writer` (a shard tag): writes the manifest if there is
    /// none (under its own temporary name, then a rename), then checks the one there is this
    /// campaign's (same hash).
    /// The first writer's manifest stays (shards may name the campaign file differently).
    pub fn claim(&self, dir: &Path, writer: &str) -> Result<()> {
        let bytes = serde_json::to_string_pretty(self)?;
        write_new(&dir.join(MANIFEST), bytes.as_bytes(), writer)?;
        let old = Self::read(dir)?;
        if old.hash != self.hash {
            bail!(
                "{} holds campaign `{}` (hash {}), not this one (hash {}); use another --out",
                dir.display(),
                old.name,
                old.hash,
                self.hash
            );
        }
        Ok(())
    }
}

/// The temporary name `writer` writes `path` under: `.NAME.WRITER.PID.tmp` in the same
/// directory, so concurrent writers (shards on several machines) never share one.
fn private_temp(path: &Path, writer: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{writer}.{}.tmp", std::process::id()))
}

/// Writes `bytes` to `path` through `writer`'s own temporary file and a rename, unless `path`
/// exists. Two writers racing both rename; the file is whole at every moment either way, and
/// callers check what is there afterwards.
fn write_new(path: &Path, bytes: &[u8], writer: &str) -> Result<()> {
    if path.exists() {
        return Ok(());
    }
    let tmp = private_temp(path, writer);
    write_atomic(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

/// Writes a file every shard of a campaign writes with the same content (the thresholds): if
/// absent, atomically under `writer`'s own temporary name; then checks it holds exactly `bytes`
/// (anything else is an error: another binary or other inputs made it).
pub fn write_shared(path: &Path, bytes: &[u8], writer: &str) -> Result<()> {
    write_new(path, bytes, writer)?;
    let old = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if old != bytes {
        bail!(
            "{} differs from what this process computes for the same campaign (written by \
             another version of flatbed, or the campaign's inputs changed); use another --out",
            path.display()
        );
    }
    Ok(())
}

/// How a campaign run ended, as the journal and `summary.csv` write it: `completed`,
/// `plant_failed:<kind>` (the plant failure's kind: `crashed`, `flipped`, `diverged`, …),
/// `reference_failed`, `error` (the run could not be set up or stopped with an error) or
/// `panic`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunExit {
    /// The run reached its duration.
    Completed,
    /// The plant could no longer be simulated; the failure's kind.
    PlantFailed(String),
    /// The reference could not be evaluated.
    ReferenceFailed,
    /// The run returned an error.
    Error,
    /// The run panicked.
    Panic,
}

impl RunExit {
    /// Whether the run reached its duration.
    pub fn is_completed(&self) -> bool {
        *self == Self::Completed
    }
}

impl From<&ExitStatus> for RunExit {
    fn from(e: &ExitStatus) -> Self {
        match e {
            ExitStatus::Completed => Self::Completed,
            ExitStatus::PlantFailed(f) => Self::PlantFailed(f.kind().to_string()),
            ExitStatus::ReferenceFailed { .. } => Self::ReferenceFailed,
        }
    }
}

impl fmt::Display for RunExit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Completed => f.write_str("completed"),
            Self::PlantFailed(kind) => write!(f, "plant_failed:{kind}"),
            Self::ReferenceFailed => f.write_str("reference_failed"),
            Self::Error => f.write_str("error"),
            Self::Panic => f.write_str("panic"),
        }
    }
}

impl FromStr for RunExit {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "completed" => Self::Completed,
            "reference_failed" => Self::ReferenceFailed,
            "error" => Self::Error,
            "panic" => Self::Panic,
            _ => match s.strip_prefix("plant_failed:") {
                Some(kind) if !kind.is_empty() => Self::PlantFailed(kind.to_string()),
                _ => {
                    return Err(format!(
                        "`{s}` is no run exit (expected completed, plant_failed:<kind>, \
                         reference_failed, error or panic)"
                    ));
                }
            },
        })
    }
}

serde_plain::derive_serialize_from_display!(RunExit);
serde_plain::derive_deserialize_from_fromstr!(RunExit, "a run exit such as completed");

/// Which executions a campaign row combines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Executions {
    /// The run with the scenario's reconfiguration method only.
    #[serde(rename = "with")]
    With,
    /// That run and one with reconfiguration off, same seed.
    #[serde(rename = "with+off")]
    WithAndOff,
    /// A run with reconfiguration off only.
    #[serde(rename = "off")]
    Off,
}

serde_plain::derive_display_from_serialize!(Executions);

/// One finished run: a row of `summary.csv`. A run that failed is a row too (see `exit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRow {
    /// Campaign hash the row belongs to.
    pub campaign: String,
    /// Run index in the campaign.
    pub index: usize,
    /// Noise seed.
    pub seed: u64,
    /// Base scenario name (the plant block).
    pub plant: String,
    /// Plant fidelity (`analytical`, …).
    pub fidelity: String,
    /// Mismatch values: parameter → relative deviation of the plant from the model.
    pub mismatch: BTreeMap<String, f64>,
    /// Injected fault (none: a fault-free run).
    pub fault: Option<FaultTruth>,
    /// How the run ended.
    pub exit: RunExit,
    /// Details of a non-completed exit (empty otherwise).
    pub exit_detail: String,
    /// Faulty runs: a residual fired after the onset. Fault-free runs: anything fired.
    pub detected: bool,
    /// First firing, s.
    pub detection_t_s: Option<f64>,
    /// Detection delay after the onset, s (none when undetected or first fired before onset).
    pub detection_delay_s: Option<f64>,
    /// What the isolation named (written `"Fx1"`, `"Fx1|Fx3"`, `"none"`).
    pub isolated: Isolation,
    /// Whether the isolation names the true fault (`"none"` for fault-free runs).
    pub correct: bool,
    /// A residual fired before the onset (fault-free runs: at any time), after the start-up
    /// transient.
    pub false_alarm: bool,
    /// Reconfiguration switch time, s.
    pub reconfiguration_t_s: Option<f64>,
    /// Estimated fault size (additive units, or fraction for multiplicative faults).
    pub estimated_size: Option<f64>,
    /// Which executions the row combines.
    pub executions: Executions,
    /// Tracking error of the run with reconfiguration: RMS over time after the onset (whole run
    /// when fault-free) of the state error vector's RMS over states, in the states' units.
    pub rms_with: Option<f64>,
    /// The same for the run with reconfiguration off.
    pub rms_without: Option<f64>,
    /// Exit of the run without reconfiguration.
    pub exit_without: Option<RunExit>,
    /// How the run with reconfiguration hid its sensor fault (as `summary.json`'s
    /// `reconfiguration_quality`, without the fault-free twin's and the oracle's IAE, which
    /// only `flatbed run` computes); `null` for fault-free, actuator and plant faults, and in
    /// journals of earlier versions.
    #[serde(default)]
    pub reconfiguration_quality: Option<ReconfigQuality>,
}

/// Reads a journal: rows in file order. A last line without its newline (a run interrupted
/// while writing) is dropped; any other bad line is an error naming the line.
pub fn read(path: &Path) -> Result<Vec<RunRow>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let complete = text.rfind('\n').map_or("", |p| &text[..=p]);
    let mut rows = Vec::new();
    for (i, line) in complete.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: RunRow = serde_json::from_str(line)
            .with_context(|| format!("{}: line {}: bad journal row", path.display(), i + 1))?;
        rows.push(row);
    }
    Ok(rows)
}

/// Drops a trailing partial line, so appends start on a fresh line.
pub fn repair(path: &Path) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    if !text.is_empty() && !text.ends_with('\n') {
        let keep = text.rfind('\n').map_or("", |p| &text[..=p]);
        write_atomic(path, keep.as_bytes())?;
    }
    Ok(())
}

/// Checks rows belong to `hash` and returns them sorted by index, one per index (the first
/// seen); two different rows for one index are an error.
pub fn dedup(rows: Vec<RunRow>, hash: &str, origin: &Path) -> Result<Vec<RunRow>> {
    let mut by_index: BTreeMap<usize, RunRow> = BTreeMap::new();
    for r in rows {
        if r.campaign != hash {
            bail!(
                "{}: run {} belongs to campaign {}, not {hash}",
                origin.display(),
                r.index,
                r.campaign
            );
        }
        if let Some(prev) = by_index.get(&r.index) {
            if *prev != r {
                bail!(
                    "{}: two different results for run {} (non-deterministic run?)",
                    origin.display(),
                    r.index
                );
            }
            continue;
        }
        by_index.insert(r.index, r);
    }
    Ok(by_index.into_values().collect())
}

/// The journal path of a campaign directory (of an unsharded run, or merged).
pub fn path(dir: &Path) -> PathBuf {
    dir.join(JOURNAL)
}

/// The journal `shard` appends to in `dir`: [`path`] for the whole campaign (shard 0/1),
/// `DIR/shards/<tag>.jsonl` otherwise. Creates its directory.
pub fn shard_path(dir: &Path, shard: Shard) -> Result<PathBuf> {
    if shard.count == 1 {
        return Ok(path(dir));
    }
    let d = dir.join(SHARDS);
    std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
    Ok(d.join(format!("{}.jsonl", shard.tag())))
}

/// Every journal in a campaign directory: `DIR/runs.jsonl` (shard `None`) if present, then
/// `DIR/shards/*.jsonl` by name. Another `.jsonl` file in `DIR/shards/` is an error naming it.
pub fn journals(dir: &Path) -> Result<Vec<(PathBuf, Option<Shard>)>> {
    let mut out = Vec::new();
    if path(dir).exists() {
        out.push((path(dir), None));
    }
    let d = dir.join(SHARDS);
    let entries = match std::fs::read_dir(&d) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e).with_context(|| format!("listing {}", d.display())),
    };
    let mut shards = Vec::new();
    for e in entries {
        let p = e
            .with_context(|| format!("listing {}", d.display()))?
            .path();
        let Some(stem) = p
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix(".jsonl"))
        else {
            continue;
        };
        let shard = Shard::from_tag(stem).ok_or_else(|| {
            anyhow!(
                "{}: not a shard journal (expected a name like 003-of-010.jsonl)",
                p.display()
            )
        })?;
        shards.push((p, Some(shard)));
    }
    shards.sort_by(|a, b| a.0.cmp(&b.0));
    out.extend(shards);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(x: f64) -> RunRow {
        RunRow {
            campaign: "h".into(),
            index: 3,
            seed: u64::MAX,
            plant: "three-tank".into(),
            fidelity: "analytical".into(),
            mismatch: [("az1".to_string(), x)].into(),
            fault: None,
            exit: RunExit::Completed,
            exit_detail: String::new(),
            detected: true,
            detection_t_s: Some(x * 1e3),
            detection_delay_s: Some(x / 7.0),
            isolated: Isolation::of(["Fx1"]),
            correct: true,
            false_alarm: false,
            reconfiguration_t_s: None,
            estimated_size: Some(-x),
            executions: Executions::With,
            rms_with: Some(x * 1e-9),
            rms_without: Some(x),
            exit_without: None,
            reconfiguration_quality: None,
        }
    }

    /// Without serde_json's `float_roundtrip` these come back one ulp off (measured: ~15 % of
    /// random doubles do), and a merged journal would differ from its shards.
    #[test]
    fn journal_rows_round_trip_floats_bit_for_bit() {
        let mut xs = vec![
            204.708_820_493_698_74,
            1.134_503_420_571_545_5e-6,
            0.1 + 0.2,
        ];
        let mut z = 1u64;
        for _ in 0..2000 {
            z = super::super::expand::splitmix64(z);
            // Any double whose multiples in `row` stay finite.
            let x = f64::from_bits(z);
            if x.is_finite() && x.abs() < 1e300 {
                xs.push(x);
            }
            xs.push((z >> 11) as f64 / (1u64 << 53) as f64 * 300.0);
        }
        for x in xs {
            let r = row(x);
            let line = serde_json::to_string(&r).expect("serialise");
            let back: RunRow = serde_json::from_str(&line).expect("parse");
            assert_eq!(
                back.rms_without.map(f64::to_bits),
                Some(x.to_bits()),
                "{line}"
            );
            assert_eq!(back, r, "{line}");
            assert_eq!(serde_json::to_string(&back).expect("again"), line);
        }
    }
}
