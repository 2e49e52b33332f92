//! `flatbed merge`: joins every journal of one campaign — shard directories of their own, or one
//! directory the shards shared (layout in the journal module) — into one directory with its
//! reports, and refuses an incomplete set by default, naming the runs that are missing.
//!
//! The merged reports equal those of an unsharded run byte for byte: rows are keyed by run
//! index and sorted, and floats round-trip exactly through the journal (serde_json's
//! `float_roundtrip`).

use super::exec::Shard;
use super::expand::{Campaign, FaultTruth, RunSpec};
use super::journal::{self, Manifest, RunRow};
use super::training::{ThresholdEntry, fmt_point};
use crate::output::write_atomic;
use crate::systems::Registry;
use anyhow::{Context, Result, bail};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// How many missing runs an incomplete-merge error describes one by one.
const LISTED_RUNS: usize = 10;
/// How many index ranges it prints before eliding the rest.
const LISTED_RANGES: usize = 20;

/// What `flatbed merge` did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeReport {
    /// Runs in the campaign.
    pub total: usize,
    /// Distinct runs found across the directories.
    pub rows: usize,
    /// Rows seen more than once (deduplicated).
    pub duplicates: usize,
    /// Journal files read.
    pub journals: usize,
    /// Run indices without a row (empty unless `allow_incomplete`).
    pub missing: Vec<usize>,
}

/// The journals found in the input directories, with the shards they belong to.
struct Found {
    rows: Vec<RunRow>,
    journals: usize,
    /// Shard count → indices of the shards of that count with a journal.
    shards: BTreeMap<usize, BTreeSet<usize>>,
}

fn gather(dirs: &[PathBuf], manifest: &Manifest) -> Result<Found> {
    let mut found = Found {
        rows: Vec::new(),
        journals: 0,
        shards: BTreeMap::new(),
    };
    for d in dirs {
        let m = Manifest::read(d)?;
        if m.hash != manifest.hash {
            bail!(
                "{} is campaign `{}` (hash {}), {} is `{}` (hash {}): not shards of one campaign",
                d.display(),
                m.name,
                m.hash,
                dirs[0].display(),
                manifest.name,
                manifest.hash
            );
        }
        for (p, shard) in journal::journals(d)? {
            found.rows.extend(journal::read(&p)?);
            found.journals += 1;
            if let Some(s) = shard {
                found.shards.entry(s.count).or_default().insert(s.index);
            }
        }
    }
    Ok(found)
}

/// The thresholds of the directories: every `thresholds.json` present must be the same file.
fn thresholds(dirs: &[PathBuf]) -> Result<Vec<ThresholdEntry>> {
    let mut first: Option<(PathBuf, Vec<u8>)> = None;
    for d in dirs {
        let p = d.join(journal::THRESHOLDS);
        let bytes = match std::fs::read(&p) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e).with_context(|| format!("reading {}", p.display())),
        };
        match &first {
            Some((q, b)) if *b != bytes => bail!(
                "{} and {} differ: the shards ran with different thresholds",
                q.display(),
                p.display()
            ),
            Some(_) => {}
            None => first = Some((p, bytes)),
        }
    }
    match first {
        Some((p, b)) => {
            serde_json::from_slice(&b).with_context(|| format!("parsing {}", p.display()))
        }
        None => Ok(Vec::new()),
    }
}

/// `flatbed merge`: joins the journals of `dirs` (each a campaign directory of one campaign: a
/// shard's own, or one shared by many shards) into `out`: the journal, manifest, thresholds and
/// reports. Missing runs are an error listing them, unless `allow_incomplete`. The campaign's
/// systems are looked up in `registry`.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    allow_incomplete: bool,
    registry: &Registry,
) -> Result<MergeReport> {
    let Some(first) = dirs.first() else {
        bail!("merge needs at least one campaign directory");
    };
    let manifest = Manifest::read(first)?;
    let found = gather(dirs, &manifest)?;
    let seen = found.rows.len();
    let rows = journal::dedup(found.rows, &manifest.hash, out)?;
    let have: BTreeSet<usize> = rows.iter().map(|r| r.index).collect();
    let missing: Vec<usize> = (0..manifest.total_runs)
        .filter(|i| !have.contains(i))
        .collect();
    if !missing.is_empty() && !allow_incomplete {
        bail!(
            "{}",
            incomplete(dirs, &manifest, &found.shards, &missing, registry)
        );
    }
    let ths = thresholds(dirs)?;
    if out.join(journal::MANIFEST).exists() {
        let old = Manifest::read(out)?;
        if old.hash != manifest.hash {
            bail!(
                "{} holds campaign `{}` (hash {}), not `{}` (hash {}); use another --out",
                out.display(),
                old.name,
                old.hash,
                manifest.name,
                manifest.hash
            );
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut text = String::new();
    for r in &rows {
        text.push_str(&serde_json::to_string(r)?);
        text.push('\n');
    }
    write_atomic(&journal::path(out), text.as_bytes())?;
    manifest.write(out)?;
    write_atomic(
        &out.join(journal::THRESHOLDS),
        serde_json::to_string_pretty(&ths)?.as_bytes(),
    )?;
    super::report::write(out, &manifest, &ths, &rows)?;
    Ok(MergeReport {
        total: manifest.total_runs,
        rows: rows.len(),
        duplicates: seen - rows.len(),
        journals: found.journals,
        missing,
    })
}

/// Sorted indices as maximal runs of consecutive values, `lo-hi` (or `lo`) each.
fn spans(sorted: &[usize]) -> Vec<String> {
    let mut spans: Vec<(usize, usize)> = Vec::new();
    for &i in sorted {
        match spans.last_mut() {
            Some((_, hi)) if *hi + 1 == i => *hi = i,
            _ => spans.push((i, i)),
        }
    }
    spans
        .into_iter()
        .map(|(lo, hi)| {
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}-{hi}")
            }
        })
        .collect()
}

/// `0-3, 7, 9-12`: the first [`LISTED_RANGES`] spans of sorted indices.
fn ranges(sorted: &[usize]) -> String {
    let all = spans(sorted);
    let mut s = all
        .iter()
        .take(LISTED_RANGES)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if all.len() > LISTED_RANGES {
        let _ = write!(s, ", … ({} more ranges)", all.len() - LISTED_RANGES);
    }
    s
}

/// What a run is, for people: plant, fidelity, mismatch, fault and seed.
fn describe(c: &Campaign, r: &RunSpec) -> String {
    let system = c.registry.system_of(&c.bases[r.block]).ok();
    let fault = r
        .fault
        .as_ref()
        .zip(system)
        .map(|(f, s)| FaultTruth::of(s, f, &r.fidelity))
        .map_or_else(
            || "fault-free".to_string(),
            |f| {
                let profile = if f.profile == "step" || f.profile == "ramp" {
                    String::new()
                } else {
                    format!(" {}", f.profile)
                };
                format!(
                    "{}{profile} {} {} at {} s",
                    f.label,
                    f.kind.map(|k| k.to_string()).unwrap_or_default(),
                    f.amplitude.map_or_else(String::new, |a| a.to_string()),
                    f.onset_s
                )
            },
        );
    format!(
        "{}#{}: {} {}, {}, {fault}, seed {}",
        c.name,
        r.index,
        c.bases[r.block].name,
        r.fidelity,
        fmt_point(&r.mismatch),
        r.seed
    )
}

/// The error text of an incomplete merge: how many runs are missing, which shard journals are
/// absent, the missing indices as ranges, the first few runs described (from the campaign file
/// named in the manifest, when it can be read here), and what to do.
fn incomplete(
    dirs: &[PathBuf],
    m: &Manifest,
    shards: &BTreeMap<usize, BTreeSet<usize>>,
    missing: &[usize],
    registry: &Registry,
) -> String {
    let where_ = dirs
        .iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let mut s = format!(
        "campaign `{}` (hash {}) is incomplete in {where_}: {} of {} runs have no row",
        m.name,
        m.hash,
        missing.len(),
        m.total_runs
    );
    let shard_of = |i: usize| {
        shards
            .keys()
            .map(|&n| {
                Shard {
                    index: i % n,
                    count: n,
                }
                .tag()
            })
            .collect::<Vec<_>>()
            .join(" or ")
    };
    for (&n, present) in shards {
        let absent: Vec<usize> = (0..n).filter(|i| !present.contains(i)).collect();
        if !absent.is_empty() {
            let tags: Vec<String> = absent
                .iter()
                .take(LISTED_RUNS)
                .map(|&index| Shard { index, count: n }.tag())
                .collect();
            let more = absent.len().saturating_sub(LISTED_RUNS);
            let _ = write!(
                s,
                "\n  {} of {n} shard journals absent: {}{}",
                absent.len(),
                tags.join(", "),
                if more > 0 {
                    format!(", … and {more} more")
                } else {
                    String::new()
                }
            );
        }
    }
    let _ = write!(s, "\n  missing run indices: {}", ranges(missing));
    let campaign = Campaign::load(Path::new(&m.source), registry)
        .ok()
        .filter(|c| c.hash == m.hash && c.runs.len() == m.total_runs);
    for &i in missing.iter().take(LISTED_RUNS) {
        let what = campaign
            .as_ref()
            .map_or_else(|| format!("run {i}"), |c| describe(c, &c.runs[i]));
        let shard = if shards.is_empty() {
            String::new()
        } else {
            format!(" (shard {})", shard_of(i))
        };
        let _ = write!(s, "\n    {what}{shard}");
    }
    if missing.len() > LISTED_RUNS {
        let _ = write!(s, "\n    … and {} more", missing.len() - LISTED_RUNS);
    }
    if campaign.is_none() {
        let _ = write!(
            s,
            "\n  (campaign file `{}` not readable here, or changed: runs not described)",
            m.source
        );
    }
    if let Some((&n, _)) = shards.iter().next().filter(|_| shards.len() == 1) {
        let todo: Vec<usize> = missing
            .iter()
            .map(|i| i % n)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let _ = write!(
            s,
            "\n  rerun shards {} of {n} (Slurm: `sbatch --array={} campaign.sbatch`; or \
             `flatbed campaign … --shard I/{n}`)",
            ranges(&todo),
            spans(&todo).join(",")
        );
    }
    s.push_str("\n  or merge what there is with --allow-incomplete");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_incomplete_set_lists_absent_shards_and_truncates_the_runs_with_a_count() {
        let m = Manifest {
            name: "big".into(),
            hash: "h".into(),
            source: "/nowhere/big.toml".into(),
            total_runs: 100,
            throughput: None,
        };
        let shards = BTreeMap::from([(4, BTreeSet::from([0, 1]))]);
        let missing: Vec<usize> = (0..100).filter(|i| i % 4 >= 2).collect();
        let s = incomplete(
            &[PathBuf::from("/scratch/big")],
            &m,
            &shards,
            &missing,
            &Registry::builtin(),
        );
        for needle in [
            "in /scratch/big: 50 of 100 runs have no row",
            "2 of 4 shard journals absent: 002-of-004, 003-of-004",
            "missing run indices: 2-3, 6-7,",
            "(5 more ranges)",
            "\n    run 2 (shard 002-of-004)",
            "\n    run 19 (shard 003-of-004)",
            "… and 40 more",
            "`/nowhere/big.toml` not readable here",
            "`sbatch --array=2-3 campaign.sbatch`",
        ] {
            assert!(s.contains(needle), "`{needle}` missing from:\n{s}");
        }
        assert!(
            !s.contains("run 22 "),
            "only the first {LISTED_RUNS} runs are described"
        );
    }

    #[test]
    fn ranges_compress_runs_of_indices_and_elide_the_tail() {
        assert_eq!(ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3, 7, 9-10");
        assert_eq!(ranges(&[5]), "5");
        let every_other: Vec<usize> = (0..100).step_by(2).collect();
        let r = ranges(&every_other);
        assert!(r.starts_with("0, 2, 4"), "{r}");
        assert!(r.ends_with("… (30 more ranges)"), "{r}");
    }
}
