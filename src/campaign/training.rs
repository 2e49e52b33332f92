//! The designs and thresholds of a campaign: one per plant block and fidelity, trained where
//! the `[thresholds]` policy says so.

use super::expand::{Campaign, splitmix64};
use super::spec::Calibration;
use crate::design::{DesignFile, DesignOptions, FtcDesign};
use crate::record::NoRecorder;
use crate::scenario::Fidelity;
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::ThresholdSet;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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
