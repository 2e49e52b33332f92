//! The FTC design of a scenario as one value ([`FtcDesign`]): residual specifications,
//! thresholds, the tuned decision rule and the signature table, made once by
//! [`System::design`] on the nominal analytical model (no plant mismatch, no faults), saved and loaded as one JSON file, and checked
//! by system, residual names and decision rule when loaded. The calibration protocols (the
//! thesis' 2.5.4, threshold = margin × worst fault-free peak; and the whole mismatch box) are in
//! [`calibration`].
//!
//! [`System::design`]: crate::systems::System::design

pub mod calibration;
pub mod capability;
pub mod stability;

use crate::scenario::Scenario;
use crate::system_info::SystemInfo;
use anyhow::{Context, Result, anyhow, bail};
pub use calibration::{CalibrationReport, DecisionDesign};
use capability::{Capabilities, FaultWarning};
use flatbed_ftc::decision::{DecisionParams, DecisionRule};
use flatbed_ftc::{ReconfigMethod, ResidualSpec, SignatureTable, ThresholdSet};
use serde::{Deserialize, Serialize};
use stability::ReconfigurationCheck;
use std::borrow::Cow;
use std::path::Path;

/// Checks that every threshold of `t` is a positive finite number, naming the residual.
pub fn check_threshold_values(t: &ThresholdSet) -> Result<()> {
    match t
        .residuals
        .iter()
        .zip(&t.values)
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        Some((name, v)) => bail!("threshold of `{name}` must be a positive finite number, got {v}"),
        None => Ok(()),
    }
}

pub use crate::system_info::TableKind;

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
    /// For a learned table, or a structural one with `ftc.isolation_rule = "profile"` or
    /// `"nearest-profile"`: per row and residual, the mean over the training runs of the
    /// signed log evidence ±ln(max(peak evidence between detection and isolation, 1))
    /// (`flatbed_ftc::signed_log_evidence`). Absent otherwise. Its file key is
    /// `signed_profiles`: files whose unsigned `profiles`
    /// predate the signed rule are refused by name rather than misread.
    #[serde(
        default,
        rename = "signed_profiles",
        skip_serializing_if = "Option::is_none"
    )]
    pub profiles: Option<Vec<Vec<f64>>>,
    /// The same learned at the other sign of each sensor and actuator hypothesis' training
    /// fault (a plant fault's row is its own profile: it has one direction), for an isolation
    /// rule that reads profiles. File key
    /// `signed_profiles_opposite`; absent in older files, where the profiles' mirror images
    /// stand in (see `flatbed_ftc::SignatureTable::isolate_profile`).
    #[serde(
        default,
        rename = "signed_profiles_opposite",
        skip_serializing_if = "Option::is_none"
    )]
    pub opposite_profiles: Option<Vec<Vec<f64>>>,
    /// The decision rule and its tuned per-residual parameters, for a rule other than the
    /// thesis' `fixed` (whose parameters are the thresholds). Absent for `fixed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision: Option<DecisionDesign>,
    /// How the thresholds or decision parameters were calibrated, with the false-alarm rates
    /// on the training runs and, for the box protocol, on held-out runs. Absent in files of
    /// older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationReport>,
    /// The stability check of the reconfigurations the design allows (delay margins against
    /// each method's lag; [`stability`]). Absent in files of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reconfiguration_check: Option<ReconfigurationCheck>,
    /// Per fault hypothesis: detectable, isolable, estimable, reconfigurable and the smallest
    /// detectable size ([`capability`]). Absent in files of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub capabilities: Option<Capabilities>,
}

/// A design's learned isolation profiles (see [`FtcDesign::profiles`]).
#[derive(Debug, Clone, Copy)]
pub struct IsolationProfiles<'a> {
    /// Per hypothesis and residual, at the sign of the training fault.
    pub learned: &'a [Vec<f64>],
    /// The same at the other sign (`None`: mirror images stand in).
    pub opposite: Option<&'a [Vec<f64>]>,
}

impl FtcDesign {
    /// The learned isolation profiles, if the design has them.
    pub fn isolation_profiles(&self) -> Option<IsolationProfiles<'_>> {
        self.profiles.as_deref().map(|learned| IsolationProfiles {
            learned,
            opposite: self.opposite_profiles.as_deref(),
        })
    }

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
        check_threshold_values(&self.thresholds)?;
        let t = &self.table;
        if t.residuals != self.thresholds.residuals {
            bail!(
                "the signature table has columns {}; the residuals are {want}",
                names(&mut t.residuals.iter().map(String::as_str))
            );
        }
        // The system's own hypotheses, then any extra ones a scenario asked for
        // (`ftc.extra_hypotheses`: unmonitored inputs, plant targets) at sites the system has.
        let own = crate::system_info::derive_hypotheses(system);
        let site_exists = |h: &flatbed_ftc::FaultHypothesis| match h.site {
            flatbed_ftc::FaultSite::Sensor(k) => k < system.states.len(),
            flatbed_ftc::FaultSite::Actuator(l) => l < system.inputs.len(),
            flatbed_ftc::FaultSite::Plant(i) => i < system.plant_targets.len(),
        };
        let extended = t.faults.len() > own.len()
            && t.faults[..own.len()] == own[..]
            && t.faults[own.len()..].iter().all(site_exists);
        let hyps = if extended { &t.faults } else { &own };
        if &t.faults != hyps {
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
                labels(hyps)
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
        for (key, rows) in [
            ("signed_profiles", &self.profiles),
            ("signed_profiles_opposite", &self.opposite_profiles),
        ] {
            if let Some(p) = rows
                && (p.len() != self.table.faults.len()
                    || p.iter().any(|row| row.len() != specs.len()))
            {
                bail!(
                    "key `{key}`: the isolation profiles have {} rows, the signature table {}, \
                     each needs {} values",
                    p.len(),
                    self.table.faults.len(),
                    specs.len()
                );
            }
        }
        if self.opposite_profiles.is_some() && self.profiles.is_none() {
            bail!("key `signed_profiles_opposite` without `signed_profiles`");
        }
        Ok(())
    }

    /// [`check`](Self::check), and that the design's decision stage is for `rule` (the
    /// scenario's `ftc.decision`): tuned parameters for every residual, for this rule and its
    /// design choices, or none for `fixed`.
    pub fn check_for(
        &self,
        system: &SystemInfo,
        specs: &[ResidualSpec],
        rule: &DecisionRule,
    ) -> Result<()> {
        self.check(system, specs)?;
        match (&self.decision, rule) {
            (None, DecisionRule::Fixed) => Ok(()),
            (None, rule) => bail!(
                "the design has no tuned parameters for the decision rule {rule:?} the scenario \
                 uses (it is a `fixed`-threshold design): make the design again (`flatbed \
                 thresholds`)"
            ),
            (Some(d), rule) if &d.rule != rule => bail!(
                "the design's decision parameters are for rule {:?}, the scenario uses {rule:?}: \
                 make the design again (`flatbed thresholds`)",
                d.rule
            ),
            (Some(d), _) => {
                if d.params.len() != specs.len() {
                    bail!(
                        "the design has decision parameters for {} residuals, the scenario has {}",
                        d.params.len(),
                        specs.len()
                    );
                }
                if let Some(i) = d.params.iter().position(|p| &p.rule() != rule) {
                    bail!(
                        "the decision parameters of `{}` are for rule {:?}, the design's rule is \
                         {rule:?}",
                        specs[i].name,
                        d.params[i].rule()
                    );
                }
                Ok(())
            }
        }
    }

    /// The method a scenario asks for, as the design's stability check resolves it: `auto`
    /// becomes the best accepted method, a method the check refuses is an error with the
    /// numbers ([`ReconfigurationCheck::resolve`]). A design without the check (older files)
    /// keeps explicit methods and cannot resolve `auto`.
    pub fn reconfiguration_for(&self, sc: &Scenario) -> Result<ReconfigMethod> {
        let asked = sc.ftc.reconfiguration;
        match &self.reconfiguration_check {
            Some(c) => c.resolve(asked),
            None if asked == ReconfigMethod::Auto => bail!(
                "key `ftc.reconfiguration`: `auto` needs the design's stability check, which \
                 this design (of an older flatbed) lacks: make the design again (`flatbed \
                 thresholds`)"
            ),
            None => Ok(asked),
        }
    }

    /// The scenario a run of this design makes: with `ftc.reconfiguration = "auto"` resolved
    /// to the method the check picks; any other as it is (a run is not refused: the design
    /// is, and the thesis' switch runs when named).
    pub fn scenario_for_run<'a>(&self, sc: &'a Scenario) -> Result<Cow<'a, Scenario>> {
        if sc.ftc.reconfiguration != ReconfigMethod::Auto {
            return Ok(Cow::Borrowed(sc));
        }
        let mut s = sc.clone();
        s.ftc.reconfiguration = self.reconfiguration_for(sc)?;
        Ok(Cow::Owned(s))
    }

    /// The warnings for the faults a scenario requests ([`Capabilities::warnings`]), with the
    /// scenario's reconfiguration method as this design resolves it (an `auto` it cannot
    /// resolve counts as asked for). None for a design without the capability table (older
    /// files).
    pub fn fault_warnings(&self, system: &SystemInfo, sc: &Scenario) -> Vec<FaultWarning> {
        let method = self
            .reconfiguration_for(sc)
            .unwrap_or(sc.ftc.reconfiguration);
        self.capabilities
            .as_ref()
            .map_or_else(Vec::new, |c| c.warnings(system, sc, method))
    }

    /// The tuned decision parameters, if the rule is not `fixed`.
    pub fn decision_params(&self) -> Option<&[DecisionParams]> {
        self.decision.as_ref().map(|d| d.params.as_slice())
    }

    /// Saves the design as pretty JSON (through a temporary file).
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::output::write_atomic(path, serde_json::to_string_pretty(self)?.as_bytes())
    }
}

/// What a design file holds: a whole design, or (files of older versions) thresholds only.
// Read once per run or campaign block: the size of the larger variant costs nothing here.
#[allow(clippy::large_enum_variant)]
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
            if json.get("profiles").is_some() {
                bail!(
                    "{}: key `profiles`: unsigned isolation profiles of an older flatbed, which \
                     the signed profile rule would misread; make the design again with \
                     `flatbed thresholds`",
                    path.display()
                );
            }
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
