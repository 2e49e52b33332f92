//! The campaign file format (`assets/campaigns/*.toml`): one serde struct per section, strict
//! parsing (unknown keys are errors), defaults from `Default`, errors naming file, key and line.
//!
//! ```toml
//! name = "thresholds-under-mismatch"   # default: the file stem
//! seed = 2024                           # campaign seed; run seeds derive from it
//!
//! [thresholds]
//! calibrate = "base"                    # "base" (default), "training" or "file"
//! seeds = 2
//!
//! [runs]
//! compare_without_reconfiguration = true
//!
//! [[plant]]                             # one grid per base scenario (plant)
//! builtin = "three-tank"                # or: scenario = "../scenarios/three-tank.toml"
//! # Values set on the base scenario by key path before anything else (the design included),
//! # any TOML type: e.g. a block per decision rule or calibration protocol on the same runs.
//! set = { name = "tt-adaptive-box", "ftc.decision" = { rule = "adaptive", tau_s = 100.0 } }
//! fidelity = ["analytical"]
//! mismatch = { az1 = [-0.1, 0.0, 0.1], az3 = [-0.1, 0.0, 0.1] }
//! noise_seeds = 3                       # or an explicit list: [1, 2, 3]
//! fault_free = true
//!
//! [[plant.faults]]
//! target = "x1"
//! kind = "additive"
//! amplitude = [0.04, 0.08]              # a number or a list (an axis)
//! onset_s = 250.0                       # a number or a list (an axis)
//! ```

use crate::scenario::Fidelity;
use anyhow::{Context, Result, anyhow, bail};
use flatbed_physics::FaultKind;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

/// One campaign file.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CampaignFile {
    /// Campaign name, used in reports. Default: the file's stem.
    pub name: Option<String>,
    /// Campaign seed: each run's noise seed is `splitmix64(seed, run index)` unless a plant
    /// block lists its seeds explicitly. Default 0.
    pub seed: u64,
    /// How the detection thresholds are obtained. Default: calibrated once per plant on the
    /// base scenario with the analytical model (thesis 2.5.4).
    pub thresholds: ThresholdPolicy,
    /// What is run per grid point.
    pub runs: RunOptions,
    /// The grids, one per base scenario (`[[plant]]`). At least one.
    pub plant: Vec<PlantGrid>,
}

/// Where thresholds come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Calibration {
    /// Once per plant block, with `runner::calibrate` (the thesis protocol: az1, az3 ±10 %,
    /// fault-free) on the base scenario at analytical fidelity; validated on every run.
    #[default]
    Base,
    /// Per plant block and fidelity, from fault-free training runs at every mismatch point of
    /// the grid, on noise seeds apart from the validation runs' seeds.
    Training,
    /// From a thresholds JSON file (written by `flatbed thresholds`).
    File,
}

/// The `[thresholds]` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThresholdPolicy {
    /// `base`, `training` or `file`. Default `base`.
    pub calibrate: Calibration,
    /// `base`: noise realisations per calibration variation. Default 2.
    pub seeds: u64,
    /// `training`: fault-free training runs per (fidelity, mismatch) point. Default 2.
    pub training_seeds: u64,
    /// `file`: the thresholds JSON, relative to the campaign file. Applies to every plant block.
    pub file: Option<PathBuf>,
}

impl Default for ThresholdPolicy {
    fn default() -> Self {
        Self {
            calibrate: Calibration::Base,
            seeds: 2,
            training_seeds: 2,
            file: None,
        }
    }
}

/// The `[runs]` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunOptions {
    /// Run every faulty case a second time with reconfiguration `off` (same seed) to compare
    /// tracking errors. Default true.
    pub compare_without_reconfiguration: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            compare_without_reconfiguration: true,
        }
    }
}

/// One `[[plant]]` block: a base scenario and the axes varied around it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantGrid {
    /// A system id whose built-in scenario is the base (`"three-tank"`; exclusive with
    /// `scenario`; `flatbed systems` lists them).
    pub builtin: Option<String>,
    /// Base scenario file, relative to the campaign file (exclusive with `builtin`).
    pub scenario: Option<PathBuf>,
    /// Values of any TOML type put at key paths of the base scenario before the design is made
    /// and the grid expanded (`"ftc.decision" = { rule = "cusum" }`, `"quadrotor.flat_map" =
    /// "full-rotation"`, `name = "…"`): blocks that differ only here run the same grid (same
    /// seeds when `noise_seeds` is a list) with different FTC designs. Give blocks of one
    /// system different `name`s, so that the reports keep them apart. Default: none.
    pub set: BTreeMap<toml::Spanned<String>, toml::Value>,
    /// Fidelity axis. Default: the base scenario's fidelity.
    pub fidelity: Vec<Fidelity>,
    /// Mismatch axes: plant parameter → relative deviations of the plant from the model
    /// (0.1 = +10 %). Keys are the system's mismatch parameters (three-tank: az1, az2, az3;
    /// quadrotor: mass). Default: none (the base scenario's mismatch).
    pub mismatch: BTreeMap<toml::Spanned<String>, Vec<f64>>,
    /// Sweep axes over any numeric scenario value by key path → values
    /// (`"quadrotor.rapier.motor_time_constant_s" = [0.01, 0.03]`). Default: none.
    pub sweep: BTreeMap<toml::Spanned<String>, Vec<f64>>,
    /// Noise seeds: a count of replicates (seeds derived from the campaign seed and the run
    /// index) or an explicit list of seeds. Default 1.
    pub noise_seeds: NoiseSeeds,
    /// Include fault-free runs (false-alarm statistics). Default true.
    pub fault_free: bool,
    /// Fault axes; each expands over its amplitudes and onsets.
    pub faults: Vec<FaultAxis>,
}

impl Default for PlantGrid {
    fn default() -> Self {
        Self {
            builtin: None,
            scenario: None,
            set: BTreeMap::new(),
            fidelity: Vec::new(),
            mismatch: BTreeMap::new(),
            sweep: BTreeMap::new(),
            noise_seeds: NoiseSeeds::Count(1),
            fault_free: true,
            faults: Vec::new(),
        }
    }
}

/// One `[[plant.faults]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultAxis {
    /// Faulty signal: a state (sensor, `"x2"`), an input (actuator, `"u1"`) or a plant target.
    pub target: String,
    /// `additive` or `multiplicative` (not for `stuck-at`).
    #[serde(default)]
    pub kind: Option<FaultKind>,
    /// Size(s): signal units (additive) or fraction (multiplicative, −0.2 = 20 % loss); a
    /// drift's cap; none for `stuck-at`.
    #[serde(default)]
    pub amplitude: Option<OneOrMany>,
    /// Onset time(s), s.
    pub onset_s: OneOrMany,
    /// Time profile: `step`, `ramp`, `drift`, `stuck-at`, `intermittent` (keys as in a
    /// scenario's `[[faults]]`). Default: a ramp if `ramp_s` ≠ 0, else a step.
    #[serde(default)]
    pub profile: Option<String>,
    /// Ramp duration, s.
    #[serde(default)]
    pub ramp_s: Option<f64>,
    /// Drift rate (signal units or fraction per second).
    #[serde(default)]
    pub rate_per_s: Option<f64>,
    /// Intermittent fault: period, s.
    #[serde(default)]
    pub period_s: Option<f64>,
    /// Intermittent fault: fraction of each period it is on.
    #[serde(default)]
    pub duty: Option<f64>,
    /// Intermittent fault: seed of the on/off pattern.
    #[serde(default)]
    pub pattern_seed: Option<u64>,
}

impl PlantGrid {
    /// The base scenario with this block's `set` values (validated again); errors name the
    /// key and its line in the campaign text.
    pub fn apply_set(
        &self,
        sc: crate::scenario::Scenario,
        block: usize,
        origin: &str,
        text: &str,
        registry: &crate::systems::Registry,
    ) -> Result<crate::scenario::Scenario> {
        let mut sc = sc;
        for (k, v) in &self.set {
            let (line, _) = line_col(text, k.span().start);
            let at = || {
                format!(
                    "{origin}: line {line}: key `plant[{block}].set.\"{}\"`",
                    k.get_ref()
                )
            };
            let path = crate::toml_path::KeyPath::parse(k.get_ref())
                .ok_or_else(|| anyhow!("{}: not a key path", at()))?;
            sc = sc
                .with_value(registry, &path, v.clone())
                .map_err(|e| anyhow!("{}: {}", at(), e.message))?;
        }
        Ok(sc)
    }
}

impl FaultAxis {
    /// The scenario fault of one onset and amplitude of this axis (checked like a scenario's).
    pub fn fault(
        &self,
        onset_s: f64,
        amplitude: Option<f64>,
    ) -> Result<crate::scenario::FaultSection> {
        let mut t = toml::Table::new();
        t.insert("target".into(), self.target.clone().into());
        t.insert("onset_s".into(), onset_s.into());
        if let Some(k) = self.kind {
            t.insert("kind".into(), toml::Value::try_from(k)?);
        }
        if let Some(a) = amplitude {
            t.insert("amplitude".into(), a.into());
        }
        if let Some(p) = &self.profile {
            t.insert("profile".into(), p.clone().into());
        }
        for (k, v) in [
            ("ramp_s", self.ramp_s),
            ("rate_per_s", self.rate_per_s),
            ("period_s", self.period_s),
            ("duty", self.duty),
        ] {
            if let Some(v) = v {
                t.insert(k.into(), v.into());
            }
        }
        if let Some(s) = self.pattern_seed {
            t.insert(
                "pattern_seed".into(),
                toml::Value::Integer(
                    i64::try_from(s).map_err(|_| anyhow!("pattern_seed too large"))?,
                ),
            );
        }
        let fault: crate::scenario::FaultSection = crate::scenario::typed(toml::Value::Table(t))?;
        check_as_scenario_fault(&fault)?;
        Ok(fault)
    }

    /// The amplitude axis (one `None` entry when the fault has no amplitude).
    pub fn amplitudes(&self) -> Vec<Option<f64>> {
        match &self.amplitude {
            Some(a) => a.0.iter().copied().map(Some).collect(),
            None => vec![None],
        }
    }
}

/// Checks a campaign's fault against the ranges a scenario's `[[faults]]` are checked against
/// (`faults[*].ramp_s` …), so that a value a scenario refuses is refused in a campaign too; the
/// error names the fault's own key (`ramp_s`).
fn check_as_scenario_fault(fault: &crate::scenario::FaultSection) -> Result<()> {
    /// One fault where the ranges' `faults[*]` keys find it.
    #[derive(serde::Serialize)]
    struct Faults<'a> {
        faults: [&'a crate::scenario::FaultSection; 1],
    }
    let fault_ranges: Vec<crate::scenario::KeyRange> = crate::scenario::COMMON_RANGES
        .iter()
        .filter(|r| r.key.starts_with("faults[*]."))
        .copied()
        .collect();
    crate::scenario::check_ranges(&fault_ranges, &Faults { faults: [fault] }).map_err(|e| {
        let key = e.key.to_string();
        let own = key.strip_prefix("faults[0].").unwrap_or(&key);
        anyhow!("`{own}` {}", e.message)
    })
}

/// Noise seeds of a plant block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NoiseSeeds {
    /// This many replicates, seeds derived from the campaign seed and the run index.
    Count(u64),
    /// These seeds, used as the scenarios' seeds as they are.
    List(Vec<u64>),
}

impl NoiseSeeds {
    /// Number of replicates.
    pub fn len(&self) -> usize {
        match self {
            Self::Count(n) => *n as usize,
            Self::List(v) => v.len(),
        }
    }

    /// Whether there are no replicates.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<'de> Deserialize<'de> for NoiseSeeds {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = NoiseSeeds;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a count of seeds or an array of seeds (non-negative integers)")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<NoiseSeeds, E> {
                u64::try_from(v)
                    .map(NoiseSeeds::Count)
                    .map_err(|_| E::custom(format!("a seed count must not be negative, got {v}")))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<NoiseSeeds, E> {
                Ok(NoiseSeeds::Count(v))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<NoiseSeeds, A::Error> {
                let mut v = Vec::new();
                while let Some(s) = a.next_element::<u64>()? {
                    v.push(s);
                }
                Ok(NoiseSeeds::List(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// A number or an array of numbers (one axis).
#[derive(Debug, Clone, PartialEq)]
pub struct OneOrMany(pub Vec<f64>);

impl<'de> Deserialize<'de> for OneOrMany {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = OneOrMany;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or an array of numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<OneOrMany, E> {
                Ok(OneOrMany(vec![v]))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<OneOrMany, E> {
                Ok(OneOrMany(vec![v as f64]))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<OneOrMany, E> {
                Ok(OneOrMany(vec![v as f64]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<OneOrMany, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(OneOrMany(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// 1-based line and column of a byte offset in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
}

impl CampaignFile {
    /// Parses campaign TOML; `origin` names the file in errors (toml's messages carry the key,
    /// the line and the column).
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        let c: CampaignFile = toml::from_str(text).with_context(|| origin.to_string())?;
        c.validate(text).with_context(|| origin.to_string())?;
        Ok(c)
    }

    /// Checks what the types cannot: at least one plant block, one base per block, a name that
    /// can title a report, seed counts within [`crate::limits::SEEDS`], finite values, non-empty
    /// axes. Errors name the key and, where it is written, its line.
    fn validate(&self, text: &str) -> Result<()> {
        // `line N: key `k`` for a key path, the line when the file writes it.
        let at = |key: &str| {
            let line = crate::toml_path::KeyPath::parse(key)
                .and_then(|k| crate::toml_path::line_of(text, &k))
                .map_or_else(String::new, |l| format!("line {l}: "));
            format!("{line}key `{key}`")
        };
        let at_span = |key: String, span: std::ops::Range<usize>| {
            let (line, _) = line_col(text, span.start);
            format!("line {line}: key `{key}`")
        };
        let seeds_limit = crate::limits::SEEDS.get().map_err(|m| anyhow!(m))?;
        if let Some(name) = &self.name {
            crate::scenario::check_name("name", name)
                .map_err(|e| anyhow!("{}: {}", at("name"), e.message))?;
        }
        if self.plant.is_empty() {
            bail!("key `plant`: no `[[plant]]` block: a campaign needs at least one base scenario");
        }
        let t = &self.thresholds;
        if t.calibrate == Calibration::File && t.file.is_none() {
            bail!(
                "{} is required with `thresholds.calibrate = \"file\"`",
                at("thresholds.file")
            );
        }
        for (key, n, used) in [
            (
                "thresholds.seeds",
                t.seeds,
                t.calibrate == Calibration::Base,
            ),
            (
                "thresholds.training_seeds",
                t.training_seeds,
                t.calibrate == Calibration::Training,
            ),
        ] {
            if used && n == 0 {
                bail!("{} must be at least 1", at(key));
            }
            if n > seeds_limit {
                bail!(
                    "{}: {n} seeds is more than the limit of {seeds_limit} ({})",
                    at(key),
                    crate::limits::SEEDS.how_to_raise()
                );
            }
        }
        for (i, p) in self.plant.iter().enumerate() {
            let block = format!("plant[{i}]");
            match (&p.builtin, &p.scenario) {
                (None, None) => bail!(
                    "{}: needs `builtin = \"three-tank\"` or `scenario = \"FILE\"`",
                    at(&block)
                ),
                (Some(_), Some(_)) => bail!(
                    "{}: has both `builtin` and `scenario`; give one",
                    at(&block)
                ),
                _ => {}
            }
            let seeds_key = format!("{block}.noise_seeds");
            if p.noise_seeds.is_empty() {
                bail!("{} must give at least one seed", at(&seeds_key));
            }
            if p.noise_seeds.len() as u64 > seeds_limit {
                bail!(
                    "{}: {} seeds is more than the limit of {seeds_limit} ({})",
                    at(&seeds_key),
                    p.noise_seeds.len(),
                    crate::limits::SEEDS.how_to_raise()
                );
            }
            if !p.fault_free && p.faults.is_empty() {
                bail!(
                    "{}: has no runs: `fault_free = false` and no `faults`",
                    at(&block)
                );
            }
            for (k, vals) in &p.sweep {
                let key = format!("{block}.sweep.\"{}\"", k.get_ref());
                if vals.is_empty() || vals.iter().any(|v| !v.is_finite()) {
                    bail!("{} needs finite values", at_span(key, k.span()));
                }
                if crate::toml_path::KeyPath::parse(k.get_ref()).is_none() {
                    bail!(
                        "{} is not a key path such as `quadrotor.rapier.drag.quadratic_n_s2_m2`",
                        at_span(key, k.span())
                    );
                }
            }
            for k in p.set.keys() {
                if crate::toml_path::KeyPath::parse(k.get_ref()).is_none() {
                    let key = format!("{block}.set.\"{}\"", k.get_ref());
                    bail!(
                        "{} is not a key path such as `ftc.decision`",
                        at_span(key, k.span())
                    );
                }
            }
            for (k, vals) in &p.mismatch {
                let key = format!("{block}.mismatch.{}", k.get_ref());
                if vals.is_empty() {
                    bail!("{} has no values", at_span(key, k.span()));
                }
                if let Some(v) = vals.iter().find(|v| !v.is_finite() || **v <= -1.0) {
                    bail!(
                        "{}: {v} is not a relative deviation greater than −1",
                        at_span(key, k.span())
                    );
                }
            }
            for (j, f) in p.faults.iter().enumerate() {
                let fk = format!("{block}.faults[{j}]");
                if f.amplitude
                    .as_ref()
                    .is_some_and(|a| a.0.is_empty() || a.0.iter().any(|a| !a.is_finite()))
                {
                    bail!("{} needs finite values", at(&format!("{fk}.amplitude")));
                }
                if f.onset_s.0.is_empty() || f.onset_s.0.iter().any(|o| !o.is_finite() || *o < 0.0)
                {
                    bail!(
                        "{} needs finite, non-negative times in seconds",
                        at(&format!("{fk}.onset_s"))
                    );
                }
                for o in &f.onset_s.0 {
                    for a in f.amplitudes() {
                        if let Err(e) = f.fault(*o, a) {
                            bail!("{}: {e:#}", at(&fk));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
