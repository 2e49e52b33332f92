//! Executing a campaign: thresholds, parallel runs (rayon), the journal (resume), shards.

use super::expand::{Campaign, FaultTruth, RunSpec, splitmix64};
use super::journal::{self, Executions, Manifest, RunExit, RunRow};
use super::schedule::Schedule;
use super::spec::Calibration;
use crate::design::{DesignFile, DesignOptions, FtcDesign};
use crate::record::NoRecorder;
use crate::record::summary::{ExitStatus, RunSummary};
use crate::scenario::{Fidelity, Scenario};
use anyhow::{Context, Result, anyhow, bail};
use cpu_time::ProcessTime;
use flatbed_ftc::{Isolation, ReconfigMethod, ThresholdSet};
use flatbed_physics::FaultKind;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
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

/// The FTC design used for one plant block and fidelity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdEntry {
    /// Plant block index.
    pub block: usize,
    /// Base scenario name.
    pub plant: String,
    /// Fidelity of the runs that use this design.
    pub fidelity: Fidelity,
    /// How the thresholds were obtained (`base`, `training`, `file`).
    pub calibration: Calibration,
    /// The thresholds.
    pub set: ThresholdSet,
    /// The whole design (residuals, thresholds, signature table), made once on the block's
    /// nominal base scenario and shared by its runs.
    pub design: FtcDesign,
}

/// Seed of the `k`-th training run: a stream apart from the validation runs' seeds.
fn training_seed(campaign_seed: u64, k: u64) -> u64 {
    splitmix64(campaign_seed ^ 0x5452_4149_4e49_4e47 ^ splitmix64(k ^ 0xa5a5_a5a5))
}

/// The FTC design of every (plant block, fidelity) of a campaign, by its `[thresholds]` policy:
/// made once per block on the base scenario's nominal analytical model (no mismatch: the design
/// never sees the mismatch it is tested against), thresholds replaced by the file's or by
/// training runs' where the policy says so. Blocks with the same base scenario share one
/// design; distinct designs (and training) are made in parallel on the current rayon pool.
/// Deterministic: every shard and every thread count computes the same designs.
pub fn thresholds(c: &Campaign) -> Result<Vec<ThresholdEntry>> {
    let pol = &c.file.thresholds;
    // The first block with each distinct base scenario designs for every block that has it.
    let owner: Vec<usize> = (0..c.bases.len())
        .map(|b| (0..b).find(|&o| c.bases[o] == c.bases[b]).unwrap_or(b))
        .collect();
    let owners: Vec<usize> = (0..c.bases.len()).filter(|&b| owner[b] == b).collect();
    let designs: Vec<FtcDesign> = owners
        .par_iter()
        .map(|&b| nominal_design(c, b))
        .collect::<Result<_>>()?;
    let design_of = |b: usize| &designs[owners.iter().position(|&o| o == owner[b]).unwrap_or(0)];
    let slots: Vec<(usize, Fidelity)> = (0..c.bases.len())
        .flat_map(|b| c.fidelities(b).into_iter().map(move |f| (b, f)))
        .collect();
    slots
        .par_iter()
        .map(|(b, fidelity)| {
            let design = design_of(*b);
            let (design, calibration) = match pol.calibrate {
                Calibration::Training => (train(c, *b, fidelity, design)?, Calibration::Training),
                other => (design.clone(), other),
            };
            Ok(ThresholdEntry {
                block: *b,
                plant: c.bases[*b].name.clone(),
                fidelity: fidelity.clone(),
                calibration,
                set: design.thresholds.clone(),
                design,
            })
        })
        .collect()
}

/// The design of block `b` on its base scenario's nominal model (or from the policy's file).
fn nominal_design(c: &Campaign, b: usize) -> Result<FtcDesign> {
    let pol = &c.file.thresholds;
    let options = DesignOptions {
        calibration_seeds: pol.seeds.max(1),
        ..DesignOptions::default()
    };
    let base = &c.bases[b];
    let system = c.registry.system_of(base)?;
    match pol.calibrate {
        Calibration::File => {
            let rel = pol
                .file
                .as_ref()
                .ok_or_else(|| anyhow!("key `thresholds.file` missing"))?;
            let p = c.dir().join(rel);
            match DesignFile::load(&p).with_context(|| "key `thresholds.file`")? {
                DesignFile::Design(d) => {
                    d.check(system.info(), &system.residual_specs(base)?)
                        .with_context(|| format!("key `thresholds.file` ({})", p.display()))?;
                    Ok(d)
                }
                DesignFile::Thresholds(t) => system
                    .design_with_thresholds(base, t, &options)
                    .with_context(|| format!("key `thresholds.file` ({})", p.display())),
            }
        }
        Calibration::Base | Calibration::Training => system
            .design(base, &options)
            .with_context(|| format!("making the FTC design of `{}`", base.name)),
    }
}

/// A design whose thresholds come from fault-free training runs at every mismatch point of block
/// `b`: margin × worst raw peak after the start-up transient. The runs use thresholds far above
/// anything the residuals reach (10⁶ × the design's), so nothing fires and the loop is the
/// fault-free one.
fn train(c: &Campaign, b: usize, fidelity: &Fidelity, design: &FtcDesign) -> Result<FtcDesign> {
    const FAR: f64 = 1e6;
    let base = &c.bases[b];
    let system = c.registry.system_of(base)?;
    let mut big = design.clone();
    big.thresholds.values.iter_mut().for_each(|v| *v *= FAR);
    let mut names = Vec::new();
    let mut peaks = Vec::new();
    let mut k = 0u64;
    for point in c.mismatch_points(b) {
        for _ in 0..c.file.thresholds.training_seeds {
            let mut sc = base.clone();
            for (key, v) in &point {
                sc = super::expand::apply_point(system, &sc, key, *v)?;
            }
            sc.fidelity = fidelity.clone();
            sc.faults.clear();
            sc.seed = training_seed(c.file.seed, k + 1_000_000 * b as u64);
            k += 1;
            let label = format!("{} {fidelity} seed {}", fmt_point(&point), sc.seed);
            let s = system
                .run(&sc, &big, &mut NoRecorder)
                .with_context(|| format!("training run {label}"))?;
            if !s.exit.is_completed() {
                bail!("training run {label} did not complete: {}", s.exit);
            }
            peaks.push(s.peak_raw.clone());
            names.push(label);
        }
    }
    let mut trained = design.clone();
    trained.thresholds = ThresholdSet::from_peaks(
        design.thresholds.residuals.clone(),
        names,
        &peaks,
        base.ftc.margin,
    );
    Ok(trained)
}

/// `az1=+0.10 az3=-0.10` (`nominal` for no mismatch).
pub fn fmt_point(point: &[(String, f64)]) -> String {
    if point.is_empty() {
        return "nominal".into();
    }
    point
        .iter()
        .map(|(k, v)| format!("{k}={v:+.3}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The journal's exit and its detail (empty for a completed run).
fn exit_of(e: &ExitStatus) -> (RunExit, String) {
    let detail = if e.is_completed() {
        String::new()
    } else {
        e.to_string()
    };
    (RunExit::from(e), detail)
}

/// RMS over states of the per-state RMS tracking error after the onset.
fn tracking_rms(s: &RunSummary) -> Option<f64> {
    if s.tracking.is_empty() {
        return None;
    }
    let m = s
        .tracking
        .iter()
        .map(|t| t.rms_after_onset * t.rms_after_onset)
        .sum::<f64>()
        / s.tracking.len() as f64;
    Some(m.sqrt())
}

/// Runs one scenario (unrecorded), turning errors and panics into an exit status.
fn guarded(
    c: &Campaign,
    sc: &Scenario,
    design: &FtcDesign,
) -> Result<RunSummary, (RunExit, String)> {
    guard(|| c.registry.system_of(sc)?.run(sc, design, &mut NoRecorder))
}

/// Calls `f`, turning its errors and panics into an exit status.
fn guard<T>(f: impl FnOnce() -> Result<T>) -> Result<T, (RunExit, String)> {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    match r {
        Ok(Ok(s)) => Ok(s),
        Ok(Err(e)) => Err((RunExit::Error, format!("{e:#}"))),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_string()))
                .unwrap_or_else(|| "panic".into());
            Err((RunExit::Panic, msg))
        }
    }
}

/// Whether a run with reconfiguration `method` executes a second time with reconfiguration off
/// (a faulty run of a campaign that compares the two).
fn runs_without_reconfiguration(c: &Campaign, method: ReconfigMethod, faulty: bool) -> bool {
    method != ReconfigMethod::Off && faulty && c.file.runs.compare_without_reconfiguration
}

/// A run's row before it ran, and what it runs: its scenario, its reconfiguration method and
/// whether its run without reconfiguration is compared too (`None`: its scenario failed, the row
/// says why).
struct Prepared {
    row: RunRow,
    truth: Option<FaultTruth>,
    run: Option<(Scenario, ReconfigMethod, bool)>,
}

/// The row of `run` before it ran.
fn prepare(c: &Campaign, run: &RunSpec) -> Prepared {
    let system = c.registry.system_of(&c.bases[run.block]).ok();
    let truth = run
        .fault
        .as_ref()
        .zip(system)
        .map(|(f, s)| FaultTruth::of(s, f, &run.fidelity));
    let mut row = RunRow {
        campaign: c.hash.clone(),
        index: run.index,
        seed: run.seed,
        plant: c.bases[run.block].name.clone(),
        fidelity: run.fidelity.to_string(),
        mismatch: run.mismatch.iter().cloned().collect(),
        fault: truth.clone(),
        exit: RunExit::Error,
        exit_detail: String::new(),
        detected: false,
        detection_t_s: None,
        detection_delay_s: None,
        isolated: Isolation::none(),
        correct: false,
        false_alarm: false,
        reconfiguration_t_s: None,
        estimated_size: None,
        executions: Executions::With,
        rms_with: None,
        rms_without: None,
        exit_without: None,
        reconfiguration_quality: None,
    };
    let sc = match c.scenario(run) {
        Ok(sc) => sc,
        Err(e) => {
            row.exit = RunExit::Error;
            row.exit_detail = format!("{e:#}");
            return Prepared {
                row,
                truth,
                run: None,
            };
        }
    };
    let method = sc.ftc.reconfiguration;
    let with_off = runs_without_reconfiguration(c, method, truth.is_some());
    row.executions = match (method, with_off) {
        (ReconfigMethod::Off, _) => Executions::Off,
        (_, true) => Executions::WithAndOff,
        (_, false) => Executions::With,
    };
    Prepared {
        row,
        truth,
        run: Some((sc, method, with_off)),
    }
}

/// What a row's execution gave: its summary and, when its run without reconfiguration was
/// forked and parted from it, that run's summary; or the exit and detail of an error or panic.
type Executed = Result<(RunSummary, Option<RunSummary>), (RunExit, String)>;

/// Runs a scenario on its own from t = 0, with its run without reconfiguration forked from it
/// at its first switch when `with_off`.
fn execute_alone(c: &Campaign, sc: &Scenario, design: &FtcDesign, with_off: bool) -> Executed {
    if with_off {
        guard(|| {
            c.registry
                .system_of(sc)?
                .run_and_without_reconfiguration(sc, design)
        })
    } else {
        guarded(c, sc, design).map(|s| (s, None))
    }
}

/// Fills a prepared row from its execution.
fn fill(c: &Campaign, p: Prepared, design: &FtcDesign, runs: Executed) -> RunRow {
    let Prepared {
        mut row,
        truth,
        run,
    } = p;
    let Some((sc, method, with_off)) = run else {
        return row;
    };
    match runs {
        Ok((s, off)) => {
            (row.exit, row.exit_detail) = exit_of(&s.exit);
            row.detection_t_s = s.detection_t_s;
            row.isolated = s.isolated.clone();
            row.false_alarm = s.false_alarm_before_onset;
            row.reconfiguration_t_s = s.reconfiguration.map(|r| r.t_s);
            row.reconfiguration_quality = s.reconfiguration_quality.clone();
            match &truth {
                Some(f) => {
                    row.detected = !s.fired_after_onset.is_empty();
                    row.detection_delay_s = s.detection_delay_s.filter(|d| *d >= 0.0);
                    row.correct = s.isolated.is_exactly(&f.label);
                    row.estimated_size = s.fault_estimate.map(|e| match f.kind {
                        Some(FaultKind::Multiplicative) => e.relative,
                        _ => e.additive,
                    });
                }
                None => {
                    row.detected = s.detection_t_s.is_some();
                    row.correct = s.isolated.is_none();
                }
            }
            let rms = tracking_rms(&s);
            if method == ReconfigMethod::Off {
                row.rms_without = rms;
            } else {
                row.rms_with = rms;
            }
            if with_off {
                // A run that never switched is also the run without reconfiguration (the
                // method acts only through the switch).
                (row.exit_without, row.rms_without) = match off {
                    Some(o) => (Some(RunExit::from(&o.exit)), tracking_rms(&o)),
                    None => (Some(row.exit.clone()), rms),
                };
            }
        }
        Err((exit, detail)) => {
            row.exit = exit;
            row.exit_detail = detail;
            if with_off {
                // Nothing to fork from: the run without reconfiguration on its own.
                let mut off = sc.clone();
                off.ftc.reconfiguration = ReconfigMethod::Off;
                match guarded(c, &off, design) {
                    Ok(s) => {
                        row.rms_without = tracking_rms(&s);
                        row.exit_without = Some(RunExit::from(&s.exit));
                    }
                    Err((exit, _)) => row.exit_without = Some(exit),
                }
            }
        }
    }
    row
}

/// Executes one run of the grid (for a faulty case when comparing with reconfiguration off,
/// with the run without reconfiguration forked from it at its first switch) and makes its row.
/// Never fails: a failed run is a row with its exit status.
pub fn execute_one(c: &Campaign, design: &FtcDesign, run: &RunSpec) -> RunRow {
    let p = prepare(c, run);
    let runs = match &p.run {
        Some((sc, _, with_off)) => execute_alone(c, sc, design, *with_off),
        None => return p.row,
    };
    fill(c, p, design, runs)
}

/// Executes runs of one mismatch point and noise seed ([`fork_groups`]) and makes their rows,
/// in the order given: the faulty runs are forked from their fault-free run at their onsets
/// (`System::run_forked_at_onsets`), so they share everything before them; a run that cannot be
/// forked, or every run of a group whose shared execution fails, runs on its own. The rows are
/// those [`execute_one`] makes, bit for bit. Never fails.
pub fn execute_group(c: &Campaign, design: &FtcDesign, runs: &[&RunSpec]) -> Vec<RunRow> {
    let prepared: Vec<Prepared> = runs.iter().map(|r| prepare(c, r)).collect();
    let faulty: Vec<usize> = (0..prepared.len())
        .filter(|&i| prepared[i].truth.is_some() && prepared[i].run.is_some())
        .collect();
    let free = (0..prepared.len()).find(|&i| prepared[i].truth.is_none());
    let mut executed: Vec<Option<Executed>> = (0..prepared.len()).map(|_| None).collect();
    if !faulty.is_empty()
        && let Some(system) = c.registry.system_of(&c.bases[runs[0].block]).ok()
    {
        let trunk = match free.and_then(|i| prepared[i].run.as_ref()) {
            Some((sc, ..)) => Some(sc.clone()),
            None => prepared[faulty[0]].run.as_ref().map(|(sc, ..)| {
                let mut sc = sc.clone();
                sc.faults.clear();
                sc
            }),
        };
        let keep = free.is_some_and(|i| prepared[i].run.is_some());
        let rows: Vec<(Scenario, bool)> = faulty
            .iter()
            .filter_map(|&i| prepared[i].run.as_ref())
            .map(|(sc, _, with_off)| (sc.clone(), *with_off))
            .collect();
        if let Some(trunk) = trunk
            && let Ok((free_summary, forked)) =
                guard(|| system.run_forked_at_onsets(&trunk, keep, &rows, design))
        {
            if let (Some(i), Some(s)) = (free, free_summary) {
                executed[i] = Some(Ok((s, None)));
            }
            for (&i, pair) in faulty.iter().zip(forked) {
                executed[i] = pair.map(Ok);
            }
        }
    }
    prepared
        .into_iter()
        .zip(executed)
        .map(|(p, e)| match (e, &p.run) {
            (Some(e), _) => fill(c, p, design, e),
            (None, Some((sc, _, with_off))) => {
                let e = execute_alone(c, sc, design, *with_off);
                fill(c, p, design, e)
            }
            (None, None) => p.row,
        })
        .collect()
}

/// The runs of `runs` that share everything but their faults — the same plant block, fidelity,
/// grid point and noise seed — as groups of positions in `runs`, in order of their first run
/// (each group in index order). With common noise across faults
/// ([`noise_seed`](super::expand::noise_seed)), a grid point's faulty runs and its fault-free
/// run form one group.
pub fn fork_groups(runs: &[RunSpec]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut by_key = std::collections::HashMap::new();
    for (i, r) in runs.iter().enumerate() {
        let point: Vec<(&str, u64)> = r
            .mismatch
            .iter()
            .map(|(k, v)| (k.as_str(), v.to_bits()))
            .collect();
        let key = (r.block, r.fidelity.as_str(), point, r.seed);
        let g = *by_key.entry(key).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(i);
    }
    groups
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
