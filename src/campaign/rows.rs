//! One campaign row: a run (or its fork group) executed, errors and panics turned into its exit,
//! and its journal row filled from the summaries.

use super::expand::{Campaign, FaultTruth, RunSpec};
use super::journal::{Executions, RunExit, RunRow};
use crate::design::FtcDesign;
use crate::record::NoRecorder;
use crate::record::summary::{ExitStatus, RunSummary};
use crate::scenario::Scenario;
use anyhow::Result;
use flatbed_ftc::{Isolation, ReconfigMethod};
use flatbed_physics::FaultKind;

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
pub(super) fn runs_without_reconfiguration(
    c: &Campaign,
    method: ReconfigMethod,
    faulty: bool,
) -> bool {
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
