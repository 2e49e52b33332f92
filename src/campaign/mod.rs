//! Robustness campaigns: a TOML file declares a grid (base scenario × fidelity × plant–model
//! mismatch × fault × noise seed), `flatbed campaign` runs it in parallel with a resumable
//! journal and deterministic per-run seeds (so shards on many machines give the same numbers),
//! `flatbed merge` joins shards, and the reports say how the thresholds hold up.
//!
//! ```no_run
//! use flatbed::campaign::{Campaign, ExecOptions, Shard};
//! let c = Campaign::load("assets/campaigns/thresholds-under-mismatch.toml".as_ref())?;
//! let opts = ExecOptions {
//!     out: "out/campaign".into(),
//!     jobs: Some(2),
//!     shard: Shard::default(),
//!     progress: true,
//!     source: "assets/campaigns/thresholds-under-mismatch.toml".into(),
//! };
//! let rep = flatbed::campaign::run(&c, &opts)?;
//! println!("{} runs, {} executed now", rep.total, rep.executed);
//! # Ok::<(), anyhow::Error>(())
//! ```
//!
//! Files in the output directory: `campaign.json` (manifest: name, hash, total runs),
//! `runs.jsonl` (journal, one row per finished run), `thresholds.json`, `summary.csv`,
//! `report.md`, `charts/*.png`.

mod exec;
mod expand;
mod journal;
mod report;
mod spec;

pub use exec::{
    ExecOptions, ExecReport, MergeReport, Shard, ThresholdEntry, execute, execute_one, fmt_point,
    merge, run, thresholds,
};
pub use expand::{Campaign, FaultTruth, RunSpec, apply_point, fnv1a64, run_seed, splitmix64};
pub use journal::{JOURNAL, MANIFEST, Manifest, RunRow, THRESHOLDS};
pub use report::{amount, percentile, report_md, summary_csv};
pub use spec::{
    Calibration, CampaignFile, FaultAxis, NoiseSeeds, OneOrMany, PlantGrid, RunOptions,
    ThresholdPolicy,
};

/// `flatbed campaign FILE --out DIR [--jobs N] [--shard I/N]`: runs and prints what was done.
/// Runs that did not complete are rows of the report, not errors.
pub fn cli_campaign(
    file: &std::path::Path,
    out: std::path::PathBuf,
    jobs: Option<usize>,
    shard: Shard,
) -> anyhow::Result<bool> {
    let c = Campaign::load(file)?;
    let opts = ExecOptions {
        out,
        jobs,
        shard,
        progress: true,
        source: file.display().to_string(),
    };
    let t0 = std::time::Instant::now();
    let r = run(&c, &opts)?;
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "campaign `{}` (hash {}): {} runs; shard {}/{} has {}: {} already done, {} run now in \
         {dt:.1} s; {} rows in {}, {} did not complete",
        c.name,
        c.hash,
        r.total,
        shard.index,
        shard.count,
        r.in_shard,
        r.skipped,
        r.executed,
        r.rows,
        opts.out.display(),
        r.failed
    );
    Ok(true)
}

/// `flatbed merge DIR... --out DIR`.
pub fn cli_merge(dirs: &[std::path::PathBuf], out: &std::path::Path) -> anyhow::Result<bool> {
    let r = merge(dirs, out)?;
    println!(
        "merged {} directories: {} of {} runs ({} duplicates dropped) into {}",
        dirs.len(),
        r.rows,
        r.total,
        r.duplicates,
        out.display()
    );
    if r.rows < r.total {
        eprintln!("warning: {} runs missing", r.total - r.rows);
    }
    Ok(true)
}
