//! Robustness campaigns: a TOML file declares a grid (base scenario × fidelity × plant–model
//! mismatch × fault × noise seed), `flatbed campaign` runs it in parallel with a resumable
//! journal and deterministic seeds (common to the faults of one grid point and replicate, so
//! shards on many machines give the same numbers and faulty runs fork from their fault-free run
//! at their onsets),
//! `flatbed merge` joins shards, and the reports say how the thresholds hold up.
//!
//! ```no_run
//! use flatbed::campaign::{Campaign, ExecOptions, Shard};
//! use flatbed::systems::Registry;
//! let registry = Registry::builtin(); // or with a user's own systems: `.with(MySystem)`
//! let c = Campaign::load("assets/campaigns/thresholds-under-mismatch.toml".as_ref(), &registry)?;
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
//! # The campaign directory (one for the whole campaign, shared by every shard)
//!
//! ```text
//! DIR/campaign.json                 manifest: name, hash, source, total runs
//! DIR/thresholds.json               the thresholds every run used
//! DIR/runs.jsonl                    journal of an unsharded run (shard 0/1), or the merged one
//! DIR/shards/003-of-010.jsonl       journal of shard 3 of 10: written by that shard only
//! DIR/summary.csv, report.md, charts/   reports (an unsharded run, or `flatbed merge`)
//! DIR/campaign.sbatch, merge.sbatch, slurm/   with `--sbatch N`: the scripts and job logs
//! ```
//!
//! Shards of one campaign may run concurrently on many machines with the same `DIR` on a
//! shared file system. Each shard appends to its own journal only, named by its
//! [`Shard::tag`], and writes no reports (`flatbed merge DIR --out DIR` does). The manifest and
//! the thresholds are the same for every shard (deterministic): a shard writes each under a
//! temporary name of its own and renames it into place when absent, then checks what is there
//! (the manifest's campaign hash; the thresholds byte for byte), so no shard reads a
//! half-written file and no directory mixes thresholds. A rerun of a shard skips the runs in
//! its journal. Rows are keyed by run index, so `flatbed merge` takes any mix of shard
//! directories and shared directories of one campaign, and refuses an incomplete set.
//!
//! The shard comes from `--shard`, a Slurm array or a Kubernetes Indexed Job
//! ([`resolve_shard`]); `--sbatch N` writes the Slurm scripts ([`sbatch`]).

mod exec;
mod expand;
mod journal;
mod merge;
mod report;
mod rows;
pub mod sbatch;
mod schedule;
mod shard;
mod spec;
mod training;

pub use exec::{ExecOptions, ExecReport, Shard, Throughput, execute, run};
pub use expand::{Campaign, FaultTruth, RunSpec, apply_point, fnv1a64, noise_seed, splitmix64};
pub use journal::{Executions, JOURNAL, MANIFEST, Manifest, RunExit, RunRow, SHARDS, THRESHOLDS};
pub use merge::{MergeReport, merge};
pub use report::{amount, percentile, report_md, summary_csv};
pub use rows::{execute_group, execute_one, fork_groups};
pub use shard::{ShardError, ShardSource, resolve as resolve_shard};
pub use spec::{
    Calibration, CampaignFile, FaultAxis, NoiseSeeds, OneOrMany, PlantGrid, RunOptions,
    ThresholdPolicy,
};
pub use training::{ThresholdEntry, fmt_point, thresholds};

use crate::systems::Registry;
use std::path::PathBuf;

/// The arguments of `flatbed campaign`.
#[derive(Debug, Clone, clap::Args)]
pub struct CampaignArgs {
    /// Campaign file (TOML), e.g. assets/campaigns/thresholds-under-mismatch.toml.
    pub file: PathBuf,
    /// Output directory (journal, summary.csv, report.md, charts). Shards of one campaign may
    /// share it, also concurrently over a shared file system.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads, 1 to 1024. Default: one per core.
    #[arg(long, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Run only the indices ≡ I (mod N), e.g. `--shard 0/4`. Default: from SLURM_ARRAY_TASK_ID
    /// (a Slurm array) or JOB_COMPLETION_INDEX (a Kubernetes Indexed Job), else the whole
    /// campaign.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// The shard count N when the index comes from the environment: required with
    /// JOB_COMPLETION_INDEX (the Job's completions); with SLURM_ARRAY_TASK_ID it makes the task
    /// id the shard index.
    #[arg(long, value_name = "N")]
    pub shard_count: Option<usize>,
    /// Write Slurm scripts for an N-task array into DIR (campaign.sbatch, merge.sbatch) and
    /// print how to submit them, instead of running. Each task gets --jobs CPUs (default 1).
    /// Measures the calibration and a few runs here for the time and memory requests.
    #[arg(long, value_name = "N", conflicts_with_all = ["shard", "shard_count"])]
    pub sbatch: Option<usize>,
}

/// Parses `--jobs`: a whole number of worker threads in 1 ..= [`crate::limits::MAX_JOBS`].
pub fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=crate::limits::MAX_JOBS).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is not a number of worker threads in 1..={}",
            crate::limits::MAX_JOBS
        )),
    }
}

/// `flatbed campaign`: runs (this shard of) a campaign and prints what was done, or with
/// `--sbatch` writes the Slurm scripts. Runs that did not complete are rows of the report, not
/// errors.
pub fn cli_campaign(args: CampaignArgs, registry: &Registry) -> anyhow::Result<bool> {
    let c = Campaign::load(&args.file, registry)?;
    if let Some(tasks) = args.sbatch {
        eprintln!("measuring the calibration and a probe run per group of the grid…");
        let w = sbatch::write(&c, &args.file, &args.out, tasks, args.jobs.unwrap_or(1))?;
        let p = &w.plan;
        println!(
            "wrote {} ({} tasks of at most {} runs, {} CPU(s), {} MB, time limit {} min for an \
             estimated {:.1} min) and {}",
            w.campaign_script.display(),
            p.tasks,
            p.runs_per_task,
            p.cpus_per_task,
            p.mem_mb,
            p.time_limit_s / 60,
            p.task_estimate_s / 60.0,
            w.merge_script.display()
        );
        println!("submit both (the merge runs once every task succeeded):");
        println!("  {}", w.submit);
        return Ok(true);
    }
    let (shard, source) = resolve_shard(args.shard, args.shard_count, &shard::process_env())?;
    println!("shard {}/{} from {source}", shard.index, shard.count);
    let opts = ExecOptions {
        out: args.out,
        jobs: args.jobs,
        shard,
        progress: true,
        source: args.file.display().to_string(),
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
        journal::shard_path(&opts.out, shard)?.display(),
        r.failed
    );
    println!("throughput: {}", r.throughput);
    if shard.count > 1 {
        println!(
            "reports: `flatbed merge {} --out DIR` once every shard has finished",
            opts.out.display()
        );
    }
    Ok(true)
}

/// The arguments of `flatbed merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Campaign directories of one campaign: shards' own directories, or one directory the
    /// shards shared.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory (may be an input directory).
    #[arg(long)]
    pub out: PathBuf,
    /// Merge even when runs are missing (a warning then, and a partial report).
    #[arg(long)]
    pub allow_incomplete: bool,
}

/// `flatbed merge DIR... --out DIR [--allow-incomplete]`.
pub fn cli_merge(args: &MergeArgs, registry: &Registry) -> anyhow::Result<bool> {
    let r = merge(&args.dirs, &args.out, args.allow_incomplete, registry)?;
    println!(
        "merged {} journals in {} directories: {} of {} runs ({} duplicates dropped) into {}",
        r.journals,
        args.dirs.len(),
        r.rows,
        r.total,
        r.duplicates,
        args.out.display()
    );
    if !r.missing.is_empty() {
        eprintln!(
            "warning: {} runs missing (--allow-incomplete): the report is partial",
            r.missing.len()
        );
    }
    Ok(true)
}
