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
use crate::systems::Variation;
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
    /// Checks that this design fits a system and the residuals a scenario needs; the error says
    /// what differs.
    pub fn check(&self, system: &str, specs: &[ResidualSpec]) -> Result<()> {
        if self.system != system {
            bail!(
                "the design is for system `{}`, the scenario runs `{system}`",
                self.system
            );
        }
        let want: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
        let have: Vec<&str> = self
            .residual_specs
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        if want != have || self.residual_specs != specs {
            bail!("the design has residuals {have:?}, the scenario needs {want:?}");
        }
        let th: Vec<&str> = self
            .thresholds
            .residuals
            .iter()
            .map(String::as_str)
            .collect();
        if th != want || self.thresholds.values.len() != want.len() {
            bail!("the design's thresholds are for residuals {th:?}, its residuals are {want:?}");
        }
        if let Some((name, v)) = th
            .iter()
            .zip(&self.thresholds.values)
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            bail!("threshold of `{name}` must be a positive finite number, got {v}");
        }
        if self.table.residuals != self.thresholds.residuals {
            bail!(
                "the signature table has columns {:?}, the residuals are {want:?}",
                self.table.residuals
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
