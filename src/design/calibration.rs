//! Calibration protocols of the FTC design: which fault-free runs set the decision rule's alarm
//! levels (the thresholds of `fixed`, h of `cusum` and `glr`, c of `adaptive`), and which
//! held-out runs check them. One function ([`calibrate`]) runs either protocol.
//!
//! - `thesis` (the default; thesis 2.5.4): the system's named parameter variations
//!   ([`SystemInfo::calibration`](crate::systems::SystemInfo::calibration); three-tank: az1, az3
//!   ±10 % alone, all +10 %, all −10 %), [`DesignOptions::calibration_seeds`] noise seeds each
//!   (seeds `base + 1000 + i`). No held-out runs. With `fixed`, threshold = margin × worst peak,
//!   exactly as the thesis.
//! - `box`: the whole mismatch box [−range, range]^k over the system's k mismatch keys
//!   ([`SystemInfo::mismatch`](crate::systems::SystemInfo::mismatch)): its 2^k corners (every
//!   parameter off at once, in every combination of directions) and a Latin hypercube of
//!   `samples` points inside, `seeds` noise seeds each (seeds `base + 10000 + …`). Then
//!   `held_out` further Latin-hypercube points (another stream) on other noise seeds
//!   (`base + 20000 + …`), never used for tuning: the design's false-alarm rate on them, with
//!   its one-sided 95 % Clopper–Pearson upper bound, is stored in the design.
//!
//! ```toml
//! [ftc]
//! calibration = { protocol = "box", range = 0.2, corners = true, samples = 24, held_out = 24, seeds = 1 }
//! target_far = 0.01   # per-run false-alarm probability the alarm levels aim at
//! margin = 1.25       # factor on the tuned level (also the thesis' threshold margin)
//! ```
//!
//! Every calibration run records its raw residuals from `decision_start_s` on in columns
//! allocated once before the first tick ([`ResidualColumns`]); the rule is tuned on them by
//! [`flatbed_ftc::decision::tune`] and checked by [`flatbed_ftc::decision::evaluate`]. Runs are
//! independent and go in parallel (rayon); results are collected in plan order, so the design
//! does not depend on the thread count.
//!
//! What a rate from n runs can say: see [`flatbed_ftc::decision`]'s tuning docs. With fewer than
//! 1/p training runs the tuned level is margin × the worst run (at p = 0.01: below 100 runs), so
//! "meets the target on training runs" holds by construction; only the held-out rate says more.

use crate::design::DesignOptions;
use crate::record::summary::{ExitStatus, RunSummary};
use crate::record::{Recorder, RunHeader, Tick};
use crate::scenario::Scenario;
use crate::scenario::SystemCheck;
pub use crate::scenario::{BoxProtocol, CalibrationProtocol, MAX_CALIBRATION_RUNS, check_protocol};
use crate::seeds::splitmix64;
use crate::system_info::{SystemInfo, Variation};
use anyhow::{Context, Result, bail};
use flatbed_ftc::ThresholdSet;
use flatbed_ftc::decision::{
    DecisionParams, DecisionRule, FalseAlarmTarget, FalseAlarms, evaluate, tune,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Confidence of the upper bounds on false-alarm rates the design reports.
pub const CONFIDENCE: f64 = 0.95;

/// The runs of a protocol for one scenario: fault-free copies of the nominal scenario.
#[derive(Debug, Clone)]
pub struct CalibrationPlan {
    /// Runs the rule is tuned on, each with its name (`az1+10% seed 1001`).
    pub training: Vec<(String, Scenario)>,
    /// Runs only the tuned design is checked on.
    pub held_out: Vec<(String, Scenario)>,
}

/// `n` points of a Latin hypercube in [0, 1)^k: in every dimension each of the n strata
/// [j/n, (j+1)/n) holds exactly one point, at a uniform position inside it; the strata are
/// paired across dimensions by independent random permutations. Deterministic in `seed`.
pub fn latin_hypercube(k: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut state = seed;
    let mut next = move || {
        state = splitmix64(state);
        state
    };
    // 53 random bits → [0, 1).
    let mut uniform = move || (next() >> 11) as f64 / (1u64 << 53) as f64;
    let mut points = vec![vec![0.0; k]; n];
    for d in 0..k {
        let mut perm: Vec<usize> = (0..n).collect();
        // Fisher–Yates.
        for i in (1..n).rev() {
            let j = ((uniform() * (i + 1) as f64) as usize).min(i);
            perm.swap(i, j);
        }
        for (p, stratum) in points.iter_mut().zip(perm) {
            p[d] = (stratum as f64 + uniform()) / n as f64;
        }
    }
    points
}

/// The runs `protocol` makes of `nominal` (fault-free; `nominal` is the design's scenario:
/// analytical, no mismatch) for the system `info` describes, each varied scenario checked again
/// by `check` (the system's own). `thesis_seeds` is the thesis protocol's seeds per variation.
pub fn plan(
    info: &SystemInfo,
    check: &dyn SystemCheck,
    nominal: &Scenario,
    protocol: &CalibrationProtocol,
    thesis_seeds: u64,
) -> Result<CalibrationPlan> {
    let fault_free = |v: &Variation, seed: u64| -> Result<(String, Scenario)> {
        let mut s = v.apply(check, nominal)?;
        s.faults.clear();
        s.seed = seed;
        Ok((format!("{} seed {seed}", v.name), s))
    };
    match protocol {
        CalibrationProtocol::Thesis => {
            if thesis_seeds == 0 {
                bail!("the threshold protocol needs at least one noise seed per variation");
            }
            let mut training = Vec::new();
            for v in &info.calibration {
                for i in 0..thesis_seeds {
                    training.push(fault_free(v, nominal.seed + 1000 + i)?);
                }
            }
            Ok(CalibrationPlan {
                training,
                held_out: Vec::new(),
            })
        }
        CalibrationProtocol::Box(b) => {
            let keys = &info.mismatch;
            if keys.is_empty() {
                bail!(
                    "system `{}` has no mismatch parameters: the box protocol has no box",
                    info.id
                );
            }
            let k = keys.len();
            if k > 16 {
                bail!("{k} mismatch parameters: 2^{k} corners are too many");
            }
            let at = |name: String, unit: &[f64]| -> Variation {
                let settings: Vec<(&str, f64)> = keys
                    .iter()
                    .zip(unit)
                    .map(|(m, u)| (m.path.as_str(), b.range * (2.0 * u - 1.0)))
                    .collect();
                Variation::new(&name, &settings)
            };
            let describe = |unit: &[f64]| -> String {
                keys.iter()
                    .zip(unit)
                    .map(|(m, u)| format!("{}{:+.4}", m.name, b.range * (2.0 * u - 1.0)))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let mut points: Vec<Vec<f64>> = Vec::new();
            if b.corners {
                for c in 0..(1usize << k) {
                    points.push((0..k).map(|d| ((c >> d) & 1) as f64).collect());
                }
            }
            let stream = splitmix64(nominal.seed ^ 0x4c48_535f_7472_6169);
            points.extend(latin_hypercube(k, b.samples, stream));
            let held = latin_hypercube(k, b.held_out, splitmix64(stream ^ 0x6865_6c64));
            let runs = (points.len() + held.len()) as u64 * b.seeds;
            if runs > MAX_CALIBRATION_RUNS as u64 {
                bail!(
                    "the box protocol asks for {runs} calibration runs; the limit is \
                     {MAX_CALIBRATION_RUNS}"
                );
            }
            let mut training = Vec::new();
            for (j, p) in points.iter().enumerate() {
                for i in 0..b.seeds {
                    let seed = nominal.seed + 10_000 + j as u64 * b.seeds + i;
                    training.push(fault_free(&at(describe(p), p), seed)?);
                }
            }
            let mut held_out = Vec::new();
            for (j, p) in held.iter().enumerate() {
                for i in 0..b.seeds {
                    let seed = nominal.seed + 20_000 + j as u64 * b.seeds + i;
                    held_out.push(fault_free(&at(describe(p), p), seed)?);
                }
            }
            Ok(CalibrationPlan { training, held_out })
        }
    }
}

/// A recorder that keeps every residual's raw samples from `decision_start_s` on, one column
/// per residual, allocated once in [`Recorder::start`] for the run's length: nothing is
/// allocated per tick.
#[derive(Debug, Default, Clone)]
pub struct ResidualColumns {
    decision_start_s: f64,
    /// `columns[residual][sample]`.
    pub columns: Vec<Vec<f64>>,
}

impl Recorder for ResidualColumns {
    fn start(&mut self, header: &RunHeader) -> Result<()> {
        self.decision_start_s = header.decision_start_s;
        let span = (header.duration_s - header.decision_start_s).max(0.0);
        let samples = (span / header.dt_s).ceil() as usize + 2;
        self.columns = header
            .residuals
            .iter()
            .map(|_| Vec::with_capacity(samples))
            .collect();
        Ok(())
    }
    fn tick(&mut self, tick: &Tick<'_>) -> Result<()> {
        if tick.t_s >= self.decision_start_s {
            for (c, r) in self.columns.iter_mut().zip(tick.residuals) {
                c.push(*r);
            }
        }
        Ok(())
    }
    fn finish(&mut self, _: &RunSummary) -> Result<()> {
        Ok(())
    }
}

/// What one fault-free calibration run gives.
#[derive(Debug, Clone)]
pub struct FaultFreeRun {
    /// How it ended.
    pub exit: ExitStatus,
    /// Each residual's largest |raw value| after the start-up transient.
    pub peak_raw: Vec<f64>,
    /// Each residual's raw samples after the start-up transient.
    pub columns: Vec<Vec<f64>>,
}

/// A false-alarm rate measured on runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FalseAlarmRate {
    /// Fault-free runs.
    pub runs: usize,
    /// Runs in which any residual alarmed.
    pub alarmed: usize,
    /// alarmed / runs.
    pub rate: f64,
    /// One-sided Clopper–Pearson upper bound on the per-run false-alarm probability at
    /// [`CONFIDENCE`].
    pub upper_bound: f64,
    /// Names of the runs that alarmed, with the residuals that did (`az1+0.2 … seed 20003:
    /// r1x_alpha`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alarmed_runs: Vec<String>,
}

impl FalseAlarmRate {
    fn of(f: &FalseAlarms, names: &[String], residuals: &[String]) -> Result<Self> {
        let alarmed_runs = f
            .by_run
            .iter()
            .zip(names)
            .filter(|(m, _)| **m != 0)
            .map(|(m, n)| {
                let which: Vec<&str> = residuals
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| m & (1 << i) != 0)
                    .map(|(_, r)| r.as_str())
                    .collect();
                format!("{n}: {}", which.join(", "))
            })
            .collect();
        Ok(Self {
            runs: f.runs(),
            alarmed: f.alarmed_runs(),
            rate: f.rate(),
            upper_bound: f.upper_bound(CONFIDENCE).context("false-alarm bound")?,
            alarmed_runs,
        })
    }
}

impl std::fmt::Display for FalseAlarmRate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}/{} runs ({:.1} %, ≤ {:.1} % at {:.0} % confidence)",
            self.alarmed,
            self.runs,
            100.0 * self.rate,
            100.0 * self.upper_bound,
            100.0 * CONFIDENCE
        )
    }
}

/// How a design was calibrated, and the false-alarm rates it showed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationReport {
    /// The protocol.
    pub protocol: CalibrationProtocol,
    /// The decision rule tuned.
    pub rule: DecisionRule,
    /// The per-run false-alarm target and margin.
    pub target: FalseAlarmTarget,
    /// On the runs that set the levels.
    pub training: FalseAlarmRate,
    /// On the held-out runs (box protocol).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out: Option<FalseAlarmRate>,
}

/// The decision stage of a design with a statistical rule: the rule and each residual's tuned
/// parameters, in residual order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecisionDesign {
    /// The rule (with its design choices), as the scenario writes it.
    pub rule: DecisionRule,
    /// Tuned parameters, one per residual.
    pub params: Vec<DecisionParams>,
}

/// What [`calibrate`] makes.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// Thresholds: for `fixed` the decision's; for the other rules margin × worst training
    /// peak, which only scales the normalised residuals people look at.
    pub thresholds: ThresholdSet,
    /// The tuned rule (`None` for `fixed`: the thresholds are its parameters).
    pub decision: Option<DecisionDesign>,
    /// How it was made and how it did.
    pub report: CalibrationReport,
}

/// Runs the protocol of `nominal`'s `ftc.calibration` with `run` (a fault-free run of a
/// scenario with nothing firing) and tunes `nominal`'s `ftc.decision` for `ftc.target_far` and
/// `ftc.margin`. A calibration run that does not complete is an error naming the run.
pub fn calibrate(
    info: &SystemInfo,
    check: &dyn SystemCheck,
    nominal: &Scenario,
    options: &DesignOptions,
    residuals: Vec<String>,
    run: impl Fn(&Scenario) -> Result<FaultFreeRun> + Sync,
) -> Result<Calibrated> {
    let ftc = &nominal.ftc;
    let plan = plan(
        info,
        check,
        nominal,
        &ftc.calibration,
        options.calibration_seeds,
    )?;
    let go = |runs: &[(String, Scenario)]| -> Result<Vec<FaultFreeRun>> {
        runs.par_iter()
            .map(|(name, s)| {
                let r = run(s)?;
                if !r.exit.is_completed() {
                    bail!("calibration run {name} did not complete: {}", r.exit);
                }
                Ok(r)
            })
            .collect()
    };
    let training = go(&plan.training)?;
    let held_out = go(&plan.held_out)?;
    let names: Vec<String> = plan.training.iter().map(|(n, _)| n.clone()).collect();
    let peaks: Vec<Vec<f64>> = training.iter().map(|r| r.peak_raw.clone()).collect();
    let mut thresholds = ThresholdSet::from_peaks(residuals, names, &peaks, ftc.margin);
    let target = FalseAlarmTarget {
        per_run: ftc.target_far,
        margin: ftc.margin,
    };
    let columns = |runs: Vec<FaultFreeRun>| -> Vec<Vec<Vec<f64>>> {
        runs.into_iter().map(|r| r.columns).collect()
    };
    let (train_cols, held_cols) = (columns(training), columns(held_out));
    let rule = ftc.decision;
    let params = match rule {
        DecisionRule::Fixed => {
            // The thesis' threshold whenever no training run may alarm (⌊p·n⌋ = 0); with
            // enough runs for the target to allow some, the tuned quantile.
            if (ftc.target_far * train_cols.len() as f64).floor() >= 1.0 {
                let tuned = tune(&rule, &train_cols, target, nominal.dt_s)
                    .context("tuning the fixed thresholds")?;
                for (v, p) in thresholds.values.iter_mut().zip(&tuned) {
                    if let DecisionParams::Fixed { threshold } = p {
                        *v = *threshold;
                    }
                }
            }
            thresholds
                .values
                .iter()
                .map(|&threshold| DecisionParams::Fixed { threshold })
                .collect()
        }
        _ => tune(&rule, &train_cols, target, nominal.dt_s).context("tuning the decision rule")?,
    };
    let rate = |cols: &[Vec<Vec<f64>>], runs: &[(String, Scenario)]| -> Result<FalseAlarmRate> {
        let f = evaluate(&params, cols, nominal.dt_s).context("evaluating the decision rule")?;
        let names: Vec<String> = runs.iter().map(|(n, _)| n.clone()).collect();
        FalseAlarmRate::of(&f, &names, &thresholds.residuals)
    };
    let report = CalibrationReport {
        protocol: ftc.calibration,
        rule,
        target,
        training: rate(&train_cols, &plan.training)?,
        held_out: if held_cols.is_empty() {
            None
        } else {
            Some(rate(&held_cols, &plan.held_out)?)
        },
    };
    let decision = (!rule.is_fixed()).then_some(DecisionDesign { rule, params });
    Ok(Calibrated {
        thresholds,
        decision,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_latin_hypercube_has_one_point_in_every_stratum_of_every_dimension() {
        let (k, n) = (3, 24);
        let pts = latin_hypercube(k, n, 7);
        assert_eq!(pts.len(), n);
        for d in 0..k {
            let mut strata: Vec<usize> = pts.iter().map(|p| (p[d] * n as f64) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "dimension {d}");
        }
        assert_eq!(pts, latin_hypercube(k, n, 7), "same seed, same points");
        assert_ne!(pts, latin_hypercube(k, n, 8));
    }

    #[test]
    fn the_protocol_reads_strictly_and_defaults_to_the_thesis() {
        #[derive(Deserialize)]
        struct W {
            #[serde(default)]
            c: CalibrationProtocol,
        }
        let w: W = toml::from_str("").expect("empty");
        assert_eq!(w.c, CalibrationProtocol::Thesis);
        let w: W = toml::from_str("c = { protocol = \"box\", range = 0.1 }").expect("box");
        assert_eq!(
            w.c,
            CalibrationProtocol::Box(BoxProtocol {
                range: 0.1,
                ..BoxProtocol::default()
            })
        );
        assert!(toml::from_str::<W>("c = { protocol = \"thesis\", range = 0.1 }").is_err());
        assert!(toml::from_str::<W>("c = { protocol = \"box\", rnage = 0.1 }").is_err());
        assert!(
            check_protocol(&CalibrationProtocol::Box(BoxProtocol {
                corners: false,
                samples: 0,
                ..BoxProtocol::default()
            }))
            .is_err()
        );
    }
}
