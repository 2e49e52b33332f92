//! The FTC design of a scenario as one value ([`FtcDesign`]): residual specifications,
//! thresholds and the signature table, made once by [`System::design`] on the nominal
//! analytical model (no plant mismatch, no faults), saved and loaded as one JSON file, and checked
//! by system and residual names when loaded. Also the one threshold protocol (thesis 2.5.4) every
//! system uses: fault-free runs with named parameter variations, several noise seeds each; threshold
//! = margin × worst peak after the start-up transient.
//!
//! [`System::design`]: crate::systems::System::design

use crate::scenario::Scenario;
use crate::summary::ExitStatus;
use crate::systems::{SystemInfo, Variation};
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::{ResidualSpec, SignatureTable, ThresholdSet};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the signature table was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TableKind {
    /// Derived from the flat maps (which signals each residual reads).
    Structural,
    /// Learned from fault injections in training runs on the design model.
    Empirical,
}

/// Options of the design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DesignOptions {
    /// Noise realisations per calibration variation.
    pub calibration_seeds: u64,
    /// Noise realisations per fault when the table is learned.
    pub training_seeds: u64,
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            calibration_seeds: 2,
            training_seeds: 1,
        }
    }
}

/// An FTC design: what the FTC layer of a run needs besides the scenario's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtcDesign {
    /// System id.
    pub system: String,
    /// Flat-output sets used, in order.
    pub sets: Vec<String>,
    /// Residual specifications (names, sets, measured quantities).
    pub residual_specs: Vec<ResidualSpec>,
    /// Thresholds, with how they were calibrated.
    pub thresholds: ThresholdSet,
    /// The signature table used for isolation.
    pub table: SignatureTable,
    /// How the table was obtained.
    pub table_kind: TableKind,
}

impl FtcDesign {
    /// Checks that this design fits a system (its id and fault hypotheses, the rows of the
    /// signature table) and the residuals a scenario needs (names, sets and measured signals,
    /// the table's columns and the thresholds); the error says what differs, in words.
    pub fn check(&self, system: &SystemInfo, specs: &[ResidualSpec]) -> Result<()> {
        if self.system != system.id {
            bail!(
                "the design is for system `{}`, the scenario runs `{}`",
                self.system,
                system.id
            );
        }
        let names = |v: &mut dyn Iterator<Item = &str>| v.collect::<Vec<_>>().join(", ");
        let want = names(&mut specs.iter().map(|s| s.name.as_str()));
        let have = names(&mut self.residual_specs.iter().map(|s| s.name.as_str()));
        if want != have {
            bail!("the design has residuals {have}; the scenario needs {want}");
        }
        if self.residual_specs != specs {
            bail!(
                "the design's residuals {have} are computed from other sets or signals than \
                 the scenario's"
            );
        }
        let th = names(&mut self.thresholds.residuals.iter().map(String::as_str));
        if th != want || self.thresholds.values.len() != specs.len() {
            bail!(
                "the design's thresholds ({} values) are for residuals {th}; its residuals are \
                 {want}",
                self.thresholds.values.len()
            );
        }
        if let Some((name, v)) = self
            .thresholds
            .residuals
            .iter()
            .zip(&self.thresholds.values)
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            bail!("threshold of `{name}` must be a positive finite number, got {v}");
        }
        let t = &self.table;
        if t.residuals != self.thresholds.residuals {
            bail!(
                "the signature table has columns {}; the residuals are {want}",
                names(&mut t.residuals.iter().map(String::as_str))
            );
        }
        let hyps = crate::systems::derive_hypotheses(system);
        if t.faults != hyps {
            let labels = |h: &[flatbed_ftc::FaultHypothesis]| {
                h.iter()
                    .map(|h| h.label.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            bail!(
                "the signature table's rows are faults {}; `{}` has the fault hypotheses {} \
                 (their labels and sites must match)",
                labels(&t.faults),
                system.id,
                labels(&hyps)
            );
        }
        if t.cells.len() != hyps.len() {
            bail!(
                "the signature table has {} rows; it needs one per fault hypothesis ({})",
                t.cells.len(),
                hyps.len()
            );
        }
        if let Some((f, row)) = t
            .cells
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != specs.len())
        {
            bail!(
                "row {} of the signature table (fault {}) has {} cells; it needs one per \
                 residual ({})",
                f + 1,
                hyps[f].label,
                row.len(),
                specs.len()
            );
        }
        Ok(())
    }

    /// Saves the design as pretty JSON (through a temporary file).
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::output::write_atomic(path, serde_json::to_string_pretty(self)?.as_bytes())
    }
}

/// What a design file holds: a whole design, or (files of older versions) thresholds only.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignFile {
    /// A complete design.
    Design(FtcDesign),
    /// Thresholds only; the rest of the design is made from the scenario.
    Thresholds(ThresholdSet),
}

impl DesignFile {
    /// Reads a design file (or an older thresholds file).
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::limits::read_text(path, crate::limits::MAX_INPUT_BYTES)?;
        let json: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        if json.get("system").is_some() {
            let d: FtcDesign = serde_path_to_error::deserialize(&json)
                .map_err(|e| anyhow!("{}: key `{}`: {}", path.display(), e.path(), e.inner()))?;
            Ok(Self::Design(d))
        } else {
            let t: ThresholdSet = serde_path_to_error::deserialize(&json).map_err(|e| {
                anyhow!(
                    "{}: neither an FTC design nor a thresholds file: key `{}`: {}",
                    path.display(),
                    e.path(),
                    e.inner()
                )
            })?;
            Ok(Self::Thresholds(t))
        }
    }
}

/// The threshold protocol: for every variation and seed (seeds `base + 1000 + i`, apart from the
/// experiments' seeds), a fault-free copy of `nominal` with the variation applied is run by `run`,
/// which returns how it ended and each residual's largest |raw value| after the start-up
/// transient. Thresholds = margin × worst peak. A calibration run that does not complete is an
/// error naming the variation, its seed and how it ended.
pub fn calibrate(
    system: &dyn crate::systems::System,
    nominal: &Scenario,
    seeds: u64,
    variations: &[Variation],
    residuals: Vec<String>,
    run: impl Fn(&Scenario) -> Result<(ExitStatus, Vec<f64>)>,
) -> Result<ThresholdSet> {
    if seeds == 0 {
        bail!("the threshold protocol needs at least one noise seed per variation");
    }
    let mut runs = Vec::new();
    let mut peaks = Vec::new();
    for v in variations {
        for i in 0..seeds {
            let mut s = v.apply(system, nominal)?;
            s.faults.clear();
            s.seed = nominal.seed + 1000 + i;
            let (exit, peak) = run(&s)?;
            if !exit.is_completed() {
                bail!(
                    "calibration run {} (seed {}) did not complete: {exit}",
                    v.name,
                    s.seed
                );
            }
            runs.push(format!("{} seed {}", v.name, s.seed));
            peaks.push(peak);
        }
    }
    Ok(ThresholdSet::from_peaks(
        residuals,
        runs,
        &peaks,
        nominal.ftc.margin,
    ))
}
