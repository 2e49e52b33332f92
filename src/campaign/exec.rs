//! Executing a campaign: parallel runs (rayon) of its rows ([`super::rows`]) with the designs of
//! [`super::training`], the journal (resume), shards.

use super::expand::{Campaign, RunSpec};
use super::journal::{self, Manifest, RunRow};
use super::rows::{execute_group, fork_groups, runs_without_reconfiguration};
use super::schedule::Schedule;
use super::training::{ThresholdEntry, thresholds};
use anyhow::{Context, Result, anyhow, bail};
use cpu_time::ProcessTime;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// `--shard I/N`: this process runs the indices ≡ I (mod N).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, in 0..N.
    pub index: usize,
    /// N ≥ 1.
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Self { index: 0, count: 1 }
    }
}

impl Shard {
    /// Whether run `i` belongs to this shard.
    pub fn contains(self, i: usize) -> bool {
        i % self.count == self.index
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("`{i}` is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{n}` is not a number"))?;
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: need 0 ≤ I < N"));
        }
        Ok(Self { index, count })
    }
}

/// The design entry of a run.
fn entry_for<'a>(ths: &'a [ThresholdEntry], run: &RunSpec) -> Result<&'a ThresholdEntry> {
    ths.iter()
        .find(|t| t.block == run.block && t.fidelity == run.fidelity)
        .ok_or_else(|| anyhow!("no design for run {}", run.index))
}

/// Runs `runs` on a pool of `jobs` threads (`None`: one per core), calling `on_row` as each
/// finishes (from worker threads, in completion order). Workers pull the groups of runs of one
/// grid point and noise seed ([`fork_groups`], executed by [`execute_group`]: faulty runs forked
/// at their onsets) one at a time from a longest-first schedule (`campaign::schedule`: costs
/// learned per block, fidelity and executions while the campaign runs), so both ends of the
/// campaign keep every thread busy. Rows are the same for any grouping: a shard or a resumed
/// campaign groups the runs it has.
pub fn execute(
    c: &Campaign,
    ths: &[ThresholdEntry],
    runs: &[RunSpec],
    jobs: Option<usize>,
    on_row: &(dyn Fn(RunRow) + Sync),
) -> Result<()> {
    execute_on(c, ths, runs, &thread_pool(jobs)?, on_row)
}

/// [`execute`] on a given pool.
fn execute_on(
    c: &Campaign,
    ths: &[ThresholdEntry],
    runs: &[RunSpec],
    pool: &rayon::ThreadPool,
    on_row: &(dyn Fn(RunRow) + Sync),
) -> Result<()> {
    let designs: Vec<&ThresholdEntry> = runs
        .iter()
        .map(|r| entry_for(ths, r))
        .collect::<Result<_>>()?;
    let groups = fork_groups(runs);
    // The base's method: a guess for the schedule (a sweep may change the run's).
    let executions = |r: &RunSpec| {
        let method = c.bases[r.block].ftc.reconfiguration;
        1 + usize::from(runs_without_reconfiguration(c, method, r.fault.is_some()))
    };
    let schedule = Schedule::new(
        groups.len(),
        |g| {
            let r = &runs[groups[g][0]];
            let e: Vec<usize> = groups[g].iter().map(|&i| executions(&runs[i])).collect();
            (r.block, r.fidelity.clone(), e)
        },
        |g| {
            let r = &runs[groups[g][0]];
            let base = &c.bases[r.block];
            let e: usize = groups[g].iter().map(|&i| executions(&runs[i])).sum();
            (base.duration_s / base.dt_s) * e as f64
        },
    );
    pool.scope(|scope| {
        for _ in 0..pool.current_num_threads() {
            scope.spawn(|_| {
                while let Some(g) = schedule.next() {
                    let members: Vec<&RunSpec> = groups[g].iter().map(|&i| &runs[i]).collect();
                    let started = Instant::now();
                    let rows = execute_group(c, &designs[groups[g][0]].design, &members);
                    schedule.finished(g, started.elapsed());
                    for row in rows {
                        on_row(row);
                    }
                }
            });
        }
    });
    Ok(())
}

/// A pool of `jobs` threads (`None`: one per core).
fn thread_pool(jobs: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .context("building the thread pool")
}

/// Options of `flatbed campaign`.
#[derive(Debug, Clone)]
pub struct ExecOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads (`None`: one per core).
    pub jobs: Option<usize>,
    /// Which shard to run.
    pub shard: Shard,
    /// Draw a progress bar on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// The campaign file as given (recorded in the manifest).
    pub source: String,
}

/// How fast one `flatbed campaign` invocation ran (also in `campaign.json` of an unsharded
/// campaign, under `throughput`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Throughput {
    /// Worker threads.
    pub threads: usize,
    /// Runs executed by this invocation.
    pub runs: usize,
    /// Wall time of the FTC designs (and training runs), s.
    pub design_wall_s: f64,
    /// Wall time of the runs, s.
    pub runs_wall_s: f64,
    /// Runs per second of wall time of the runs.
    pub runs_per_s: f64,
    /// CPU time of the process over the designs and the runs (all threads, user + system), s.
    pub cpu_s: f64,
    /// CPU time of the runs per run, s.
    pub cpu_s_per_run: f64,
    /// CPU time of the runs ÷ (their wall time × threads): 1 when every thread was busy
    /// throughout.
    pub busy_fraction: f64,
}

impl std::fmt::Display for Throughput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.1} runs/s, {:.4} CPU-s per run on {} thread(s) ({:.0} % busy); design {:.1} s, \
             runs {:.1} s, CPU {:.1} s",
            self.runs_per_s,
            self.cpu_s_per_run,
            self.threads,
            100.0 * self.busy_fraction,
            self.design_wall_s,
            self.runs_wall_s,
            self.cpu_s
        )
    }
}

/// What a `flatbed campaign` invocation did.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecReport {
    /// Runs in the whole campaign.
    pub total: usize,
    /// Runs in this shard.
    pub in_shard: usize,
    /// Runs of this shard already in the journal (skipped).
    pub skipped: usize,
    /// Runs executed now.
    pub executed: usize,
    /// Rows (of the journal, after this invocation) whose exit is not `completed`.
    pub failed: usize,
    /// Rows in the journal after this invocation.
    pub rows: usize,
    /// Runs/s and CPU-s per run of this invocation.
    pub throughput: Throughput,
}

/// `flatbed campaign`: runs this shard's runs that are not yet in its journal, appending each
/// finished row, then (whole campaign only) writes the reports of all rows in the journal.
pub fn run(c: &Campaign, opts: &ExecOptions) -> Result<ExecReport> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let manifest = Manifest {
        name: c.name.clone(),
        hash: c.hash.clone(),
        source: opts.source.clone(),
        total_runs: c.runs.len(),
        throughput: None,
    };
    // DIR may be shared by every shard (see the journal module for the layout).
    let writer = opts.shard.tag();
    manifest.claim(dir, &writer)?;
    let jpath = journal::shard_path(dir, opts.shard)?;
    journal::repair(&jpath)?;
    let done: BTreeSet<usize> = journal::dedup(journal::read(&jpath)?, &c.hash, &jpath)?
        .iter()
        .map(|r| r.index)
        .collect();
    let mine: Vec<RunSpec> = c
        .runs
        .iter()
        .filter(|r| opts.shard.contains(r.index))
        .cloned()
        .collect();
    let todo: Vec<RunSpec> = mine
        .iter()
        .filter(|r| !done.contains(&r.index))
        .cloned()
        .collect();
    let pool = thread_pool(opts.jobs)?;
    let cpu0 = ProcessTime::now();
    let wall0 = Instant::now();
    let ths = pool.install(|| thresholds(c))?;
    let design_wall_s = wall0.elapsed().as_secs_f64();
    let cpu_design_s = cpu0.elapsed().as_secs_f64();
    journal::write_shared(
        &dir.join(journal::THRESHOLDS),
        serde_json::to_string_pretty(&ths)?.as_bytes(),
        &writer,
    )?;

    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&jpath)
        .with_context(|| format!("opening {}", jpath.display()))?;
    let writer = Mutex::new(file);
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    let executed = AtomicUsize::new(0);
    let bar = if opts.progress {
        ProgressBar::with_draw_target(Some(todo.len() as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs, {per_sec}, ETA {eta}",
        )
        .context("progress bar template")?
        .progress_chars("=> "),
    );
    let on_row = |row: RunRow| {
        let line = match serde_json::to_string(&row) {
            Ok(l) => l + "\n",
            Err(e) => {
                record_error(&write_error, format!("serialising run {}: {e}", row.index));
                return;
            }
        };
        // One write per row on an append-only file: a finished run is on disk at once.
        if let Ok(mut f) = writer.lock()
            && let Err(e) = f.write_all(line.as_bytes())
        {
            record_error(&write_error, format!("writing {}: {e}", jpath.display()));
        }
        executed.fetch_add(1, Ordering::Relaxed);
        bar.inc(1);
    };
    let wall1 = Instant::now();
    execute_on(c, &ths, &todo, &pool, &on_row)?;
    let runs_wall_s = wall1.elapsed().as_secs_f64();
    let cpu_s = cpu0.elapsed().as_secs_f64();
    let runs = executed.load(Ordering::Relaxed);
    let threads = pool.current_num_threads();
    let throughput = Throughput {
        threads,
        runs,
        design_wall_s,
        runs_wall_s,
        runs_per_s: runs as f64 / runs_wall_s.max(1e-9),
        cpu_s,
        cpu_s_per_run: (cpu_s - cpu_design_s) / runs.max(1) as f64,
        busy_fraction: (cpu_s - cpu_design_s) / (runs_wall_s.max(1e-9) * threads as f64),
    };
    bar.finish_and_clear();
    if let Some(e) = write_error.lock().ok().and_then(|mut g| g.take()) {
        bail!("{e}");
    }
    let rows = journal::dedup(journal::read(&jpath)?, &c.hash, &jpath)?;
    // A shard writes no reports: they would clash in a shared DIR; `flatbed merge` writes them.
    if opts.shard.count == 1 {
        super::report::write(dir, &manifest, &ths, &rows)?;
        Manifest {
            throughput: Some(throughput.clone()),
            ..manifest
        }
        .write(dir)?;
    }
    Ok(ExecReport {
        total: c.runs.len(),
        in_shard: mine.len(),
        skipped: mine.len() - todo.len(),
        executed: executed.load(Ordering::Relaxed),
        failed: rows.iter().filter(|r| !r.exit.is_completed()).count(),
        rows: rows.len(),
        throughput,
    })
}

fn record_error(slot: &Mutex<Option<String>>, msg: String) {
    if let Ok(mut g) = slot.lock() {
        g.get_or_insert(msg);
    }
}
