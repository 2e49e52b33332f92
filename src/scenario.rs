//! Scenario files: one TOML file describes one run of one system (which system, plant fidelity,
//! seed, timing, the system's own section, FTC settings, injected faults). Parsing is strict and
//! happens once: unknown keys and bad values are [`ScenarioError`]s that name the file, the key
//! and its line.
//!
//! ```toml
//! name = "three-tank"
//! plant = "three-tank"          # a system id (`flatbed systems` lists them)
//! fidelity = "analytical"       # or one of the system's higher-fidelity plants
//! seed = 1
//! duration_s = 500.0
//! dt_s = 0.1
//! [three_tank]                  # the system's section: its id with `-` written `_`
//! # …model, trajectory, controller, noise: see the system's file under src/systems/
//! [ftc]
//! # …estimator, decision, isolation, reconfiguration
//! [[faults]]
//! target = "x1"                 # a state (sensor) or input (actuator) name, or a plant target
//! kind = "additive"
//! amplitude = 0.08
//! onset_s = 250.0
//! ```

use crate::calibration::CalibrationProtocol;
use crate::systems::{self, System};
use crate::toml_path::{KeyPath, line_of};
use flatbed_ftc::{DecisionRule, EstimatorTuning, FtcSettings, IsolationRule, ReconfigMethod};
use flatbed_physics::{FaultKind, FaultProfile, FaultShape};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// A scenario (or campaign) file that cannot be used, located as precisely as possible.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file (or `built-in …` for embedded text).
    pub file: String,
    /// The offending key path (`three_tank.noise.level_sigma_m`), when one is to blame.
    pub key: Option<String>,
    /// The 1-based line of that key in the file, when it is written there.
    pub line: Option<usize>,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ": line {l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// A problem found in one value, before it is located in a file: the key path (relative to
/// what was being checked) and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Key path of the value.
    pub key: KeyPath,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for FieldError {
    /// ``key `ftc.margin`: must be …`` (just the message when no key is to blame).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.0.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "key `{}`: {}", self.key, self.message)
        }
    }
}

impl FieldError {
    /// An error at key path `key` (dotted, e.g. `noise.level_sigma_m`).
    pub fn new(key: &str, message: impl Into<String>) -> Self {
        Self {
            key: KeyPath::parse(key).unwrap_or_default(),
            message: message.into(),
        }
    }

    /// The same error with `prefix` in front of its key.
    pub fn under(mut self, prefix: &str) -> Self {
        self.key = self.key.under(prefix);
        self
    }

    /// Locates the error in a file's text.
    pub fn locate(&self, file: &str, text: Option<&str>) -> ScenarioError {
        let key = (!self.key.0.is_empty()).then(|| self.key.to_string());
        ScenarioError {
            file: file.to_string(),
            line: text.and_then(|t| line_of(t, &self.key)),
            key,
            message: self.message.clone(),
        }
    }
}

/// Deserializes `value` as `T`, reporting the key path of the first failure.
/// A missing required key is reported at its own path (serde names only its table).
pub fn typed<T: DeserializeOwned>(value: toml::Value) -> Result<T, FieldError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let message = e.inner().message().to_string();
        let mut key = KeyPath::from(e.path());
        if let Some(field) = message
            .strip_prefix("missing field `")
            .and_then(|m| m.strip_suffix('`'))
        {
            key.0.push(crate::toml_path::Step::Key(field.to_string()));
        }
        FieldError { key, message }
    })
}

/// The documented range of one numeric key: the one place its bounds are written, read by the
/// check (through [`check_ranges`]), its error message and `flatbed systems`. Every number is
/// also required to be finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyRange {
    /// Key path relative to what is checked (`noise.level_sigma_m`); `[*]` stands for every
    /// element of an array (`faults[*].onset_s`), and a key whose value is an array of numbers
    /// applies to each element.
    pub key: &'static str,
    /// Lower bound.
    pub min: f64,
    /// Whether the lower bound itself is excluded (a quantity that must be positive).
    pub min_open: bool,
    /// Upper bound (inclusive).
    pub max: f64,
    /// Unit, for messages (`s`, `m^3/s`; empty when dimensionless).
    pub unit: &'static str,
}

impl KeyRange {
    /// `key` ∈ [min, max].
    pub const fn closed(key: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            key,
            min,
            min_open: false,
            max,
            unit,
        }
    }

    /// `key` ∈ (0, max]: a positive quantity.
    pub const fn positive(key: &'static str, max: f64, unit: &'static str) -> Self {
        Self {
            key,
            min: 0.0,
            min_open: true,
            max,
            unit,
        }
    }

    /// Whether `v` is finite and in the range.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && v <= self.max
            && if self.min_open {
                v > self.min
            } else {
                v >= self.min
            }
    }

    /// Checks `v`, naming `key` (the range's own key, or one element of it) in the error.
    pub fn check_as(&self, key: &str, v: f64) -> Result<(), FieldError> {
        if self.contains(v) {
            Ok(())
        } else if self.min_open && self.min == 0.0 {
            let unit = if self.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", self.unit)
            };
            Err(FieldError::new(
                key,
                format!(
                    "must be a positive number of at most {}{unit}, got {v}",
                    self.max
                ),
            ))
        } else {
            Err(FieldError::new(
                key,
                format!("must be a number in {self}, got {v}"),
            ))
        }
    }

    /// Checks `v` at the range's own key.
    pub fn check(&self, v: f64) -> Result<(), FieldError> {
        self.check_as(self.key, v)
    }
}

impl fmt::Display for KeyRange {
    /// `[0, 1e7] s`, `(0, 1e6] kg`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.min_open { '(' } else { '[' };
        write!(f, "{open}{}, {}]", Short(self.min), Short(self.max))?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// A bound as people write it: `1e7`, `0.05`, `1e-6`.
struct Short(f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1e-3..1e5).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Checks that `v` is finite and inside `range` (inclusive), naming `key`: for bounds that
/// depend on other values (a level under the tank's height); fixed ones are [`KeyRange`]s.
pub fn check_range(
    key: &str,
    v: f64,
    range: std::ops::RangeInclusive<f64>,
    unit: &str,
) -> Result<(), FieldError> {
    if v.is_finite() && range.contains(&v) {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!(
                "must be a number in [{}, {}] {unit}, got {v}",
                range.start(),
                range.end()
            ),
        ))
    }
}

/// Checks that `v` is finite and positive (> 0) and at most `max`, naming `key`: for bounds
/// that depend on other values (a step of at most `dt_s`); fixed ones are [`KeyRange`]s.
pub fn check_positive(key: &str, v: f64, max: f64, unit: &str) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(())
    } else {
        Err(FieldError::new(
            key,
            format!("must be a positive number of at most {max} {unit}, got {v}"),
        ))
    }
}

/// The key prefix in force and the ranges checked so far, while [`documented_ranges`] runs.
type Collected = (String, Vec<(String, KeyRange)>);

thread_local! {
    /// While [`documented_ranges`] runs: the key prefix in force and the ranges checked so far.
    static COLLECTED: std::cell::RefCell<Option<Collected>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` with `prefix` (a system's section key) in front of the keys of the ranges
/// [`check_ranges`] applies inside it, for [`documented_ranges`].
pub(crate) fn with_range_prefix<T>(prefix: &str, f: impl FnOnce() -> T) -> T {
    let old = COLLECTED.with(|c| {
        c.borrow_mut()
            .as_mut()
            .map(|(p, _)| std::mem::replace(p, prefix.to_string()))
    });
    let out = f();
    if let Some(old) = old {
        COLLECTED.with(|c| {
            if let Some((p, _)) = c.borrow_mut().as_mut() {
                *p = old;
            }
        });
    }
    out
}

/// Whether [`documented_ranges`] is collecting on this thread.
fn collecting_ranges() -> bool {
    COLLECTED.with(|c| c.borrow().is_some())
}

/// The ranges [`check_ranges`] applied while `f` ran, with full key paths: what a check
/// documents is exactly what it checks. [`System::ranges`] runs a system's built-in scenario
/// through validation this way.
pub fn documented_ranges(f: impl FnOnce()) -> Vec<(String, KeyRange)> {
    COLLECTED.with(|c| *c.borrow_mut() = Some((String::new(), Vec::new())));
    f();
    let mut all = COLLECTED
        .with(|c| c.borrow_mut().take())
        .map(|(_, v)| v)
        .unwrap_or_default();
    // A table checked twice (as written, then typed with its defaults) is listed once.
    let mut seen = std::collections::HashSet::new();
    all.retain(|(k, _)| seen.insert(k.clone()));
    all
}

/// Checks every range of `ranges` on the serialized form of `value` (a typed section, so
/// defaults are checked too): each number at a range's key must be finite and inside it; keys
/// that are absent (optional values) are skipped. Errors name the key (with the element's
/// index for arrays).
pub fn check_ranges<T: Serialize>(ranges: &[KeyRange], value: &T) -> Result<(), FieldError> {
    COLLECTED.with(|c| {
        if let Some((prefix, seen)) = c.borrow_mut().as_mut() {
            for r in ranges {
                let key = if prefix.is_empty() {
                    r.key.to_string()
                } else {
                    format!("{prefix}.{}", r.key)
                };
                seen.push((key, *r));
            }
        }
    });
    let value = toml::Value::try_from(value)
        .map_err(|e| FieldError::new("", format!("cannot be checked: {e}")))?;
    for r in ranges {
        let mut found = Vec::new();
        visit(&value, r.key, String::new(), &mut found);
        for (key, v) in found {
            match v {
                toml::Value::Float(x) => r.check_as(&key, *x)?,
                toml::Value::Integer(i) => r.check_as(&key, *i as f64)?,
                toml::Value::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        let x = item.as_float().or(item.as_integer().map(|i| i as f64));
                        r.check_as(&format!("{key}[{i}]"), x.unwrap_or(f64::NAN))?;
                    }
                }
                other => {
                    return Err(FieldError::new(
                        &key,
                        format!("must be a number, got a {}", other.type_str()),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The values at `pattern` (dotted keys, `[*]` for every element) under `v`, with their paths.
fn visit<'a>(
    v: &'a toml::Value,
    pattern: &str,
    path: String,
    out: &mut Vec<(String, &'a toml::Value)>,
) {
    let (head, rest) = match pattern.split_once('.') {
        Some((h, r)) => (h, Some(r)),
        None => (pattern, None),
    };
    let (key, every) = match head.strip_suffix("[*]") {
        Some(k) => (k, true),
        None => (head, false),
    };
    let Some(child) = v.as_table().and_then(|t| t.get(key)) else {
        return;
    };
    let here = if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    };
    let mut next = |value: &'a toml::Value, at: String| match rest {
        Some(r) => visit(value, r, at, out),
        None => out.push((at, value)),
    };
    if every {
        for (i, item) in child.as_array().into_iter().flatten().enumerate() {
            next(item, format!("{here}[{i}]"));
        }
    } else {
        next(child, here);
    }
}

/// The plant a scenario simulates: `analytical` (the model the FTC layer is designed on) or one
/// of the system's higher-fidelity plants (e.g. `rapier`, `fluid-column`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Fidelity(pub String);

impl Fidelity {
    /// The analytical model's name.
    pub const ANALYTICAL: &'static str = "analytical";

    /// The analytical model.
    pub fn analytical() -> Self {
        Self(Self::ANALYTICAL.to_string())
    }

    /// A fidelity by name.
    pub fn named(name: &str) -> Self {
        Self(name.to_string())
    }

    /// Whether this is the analytical model.
    pub fn is_analytical(&self) -> bool {
        self.0 == Self::ANALYTICAL
    }

    /// The name, as written in files.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl Default for Fidelity {
    fn default() -> Self {
        Self::analytical()
    }
}

impl fmt::Display for Fidelity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// One scenario, validated against its system.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Human-readable name (also the default output directory name).
    pub name: String,
    /// The system's id (key `plant`).
    pub plant: String,
    /// Plant fidelity. Default `analytical`.
    pub fidelity: Fidelity,
    /// Seed of every random stream of the run (sensor noise, intermittent faults).
    pub seed: u64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Control and FTC sample time, s.
    pub dt_s: f64,
    /// The system's own section (`[three_tank]`, …), as written; the system reads it into its
    /// typed configuration (see its file under `src/systems/`).
    pub system: toml::Table,
    /// FTC layer settings.
    pub ftc: FtcSection,
    /// Injected faults (one at a time in the thesis' experiments; several are allowed).
    pub faults: Vec<FaultSection>,
}

/// Which flat-output sets the FTC layer uses, thesis style (cases A and B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlatCase {
    /// The system's first set only (z_α): n residuals.
    A,
    /// Its first two sets (z_α and z_β): n + n residuals.
    B,
}

/// How the FTC layer evaluates its sets' reverse maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ReverseMap {
    /// The maps written by hand in the system's models.
    #[default]
    HandWritten,
    /// Solved numerically from ẋ = f(x, u) and z = h(x).
    Numeric,
}

impl ReverseMap {
    /// Whether this is the default.
    pub fn is_hand_written(&self) -> bool {
        *self == Self::HandWritten
    }
}

/// FTC layer settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtcSection {
    /// Flat-output sets used, thesis style: `a` (first set) or `b` (first two). Give either
    /// `case` or `sets`; without both, every set of the system is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub case: Option<FlatCase>,
    /// Flat-output sets used, by name (`["alpha", "beta"]`), in the system's order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sets: Option<Vec<String>>,
    /// Derivative estimator tuning.
    pub estimator: EstimatorTuning,
    /// Decisions only after this time (start-up transient), s.
    pub decision_start_s: f64,
    /// Time from the first firing to the isolation decision, s.
    pub isolation_window_s: f64,
    /// Reconfiguration method: `off`, `flat-estimate`, `measurement-minus-fault`.
    #[serde(default)]
    pub reconfiguration: ReconfigMethod,
    /// Blend time of the reconfiguration switch, s. Default 0 (the thesis' hard switch).
    #[serde(default)]
    pub blend_s: f64,
    /// Isolation rule: `graded` (default), `binary` (the thesis' fixed-threshold pattern),
    /// `profile` (graded, ties broken by learned evidence profiles) or `nearest-profile` (the
    /// nearest learned profile among all hypotheses); see [`IsolationRule`].
    #[serde(default)]
    pub isolation_rule: IsolationRule,
    /// Decision rule of every residual: `{ rule = "fixed" }` (default: the thesis' fixed
    /// threshold), `{ rule = "cusum", drift_sigma = 0.5 }`, `{ rule = "glr", window_s = 60 }` or
    /// `{ rule = "adaptive", tau_s = 100 }`; the statistical rules are tuned by the design.
    #[serde(default, skip_serializing_if = "DecisionRule::is_fixed")]
    pub decision: DecisionRule,
    /// Threshold margin factor (threshold = margin × worst fault-free peak; for the statistical
    /// rules, alarm level = margin × the tuned quantile). Default 1.25.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Calibration protocol of the design: `{ protocol = "thesis" }` (default: thesis 2.5.4)
    /// or `{ protocol = "box", range = 0.2, corners = true, samples = 24, held_out = 24,
    /// seeds = 1 }` (the whole mismatch box; see [`crate::calibration`]).
    #[serde(default, skip_serializing_if = "CalibrationProtocol::is_thesis")]
    pub calibration: CalibrationProtocol,
    /// Per-run false-alarm probability the design's alarm levels aim at, in [0, 1). Default
    /// 0.01. Below 1/(training runs) it means "no training run alarms".
    #[serde(
        default = "default_target_far",
        skip_serializing_if = "is_default_target_far"
    )]
    pub target_far: f64,
    /// Fault hypotheses beyond the system's (signature table rows): inputs that are not
    /// monitored (`"u2"` → `Fu2`) or plant targets (`"rotor2"` → `Fr2`, learned rows only).
    /// Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_hypotheses: Vec<String>,
    /// Reverse maps of the FTC layer's sets: `hand-written` (default) or `numeric` (solved from
    /// f and h by Newton's method each tick, warm-started; where the system provides them).
    #[serde(default, skip_serializing_if = "ReverseMap::is_hand_written")]
    pub reverse_map: ReverseMap,
    /// FTC design file (JSON written by `flatbed thresholds`; a bare thresholds file of older
    /// versions is accepted too), relative to the scenario file. Without it, the design is made
    /// before the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thresholds: Option<PathBuf>,
}

fn default_margin() -> f64 {
    1.25
}

fn default_target_far() -> f64 {
    0.01
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_default_target_far(v: &f64) -> bool {
    *v == default_target_far()
}

impl FtcSection {
    /// The FTC layer's settings.
    pub fn settings(&self) -> FtcSettings {
        FtcSettings {
            estimator: self.estimator,
            decision_start_s: self.decision_start_s,
            isolation_window_s: self.isolation_window_s,
            reconfiguration: self.reconfiguration,
            blend_s: self.blend_s,
            isolation_rule: self.isolation_rule,
            decision: self.decision,
        }
    }

    /// The names of the sets used, given the system's sets in order.
    pub fn set_names(&self, available: &[String]) -> Result<Vec<String>, FieldError> {
        match (&self.case, &self.sets) {
            (Some(_), Some(_)) => Err(FieldError::new(
                "ftc.sets",
                "give `ftc.case` or `ftc.sets`, not both",
            )),
            (Some(case), None) => {
                let n = if *case == FlatCase::A { 1 } else { 2 };
                if available.len() < n {
                    return Err(FieldError::new(
                        "ftc.case",
                        format!(
                            "case `{}` needs {n} flat-output sets; the system has {}",
                            if *case == FlatCase::A { "a" } else { "b" },
                            available.len()
                        ),
                    ));
                }
                Ok(available[..n].to_vec())
            }
            (None, Some(names)) => {
                if names.is_empty() {
                    return Err(FieldError::new("ftc.sets", "must name at least one set"));
                }
                for (i, n) in names.iter().enumerate() {
                    if names[..i].contains(n) {
                        return Err(FieldError::new(
                            &format!("ftc.sets[{i}]"),
                            format!("names the set `{n}` twice"),
                        ));
                    }
                    if !available.contains(n) {
                        return Err(FieldError::new(
                            &format!("ftc.sets[{i}]"),
                            format!(
                                "no flat-output set `{n}`; the system has {}",
                                available.join(", ")
                            ),
                        ));
                    }
                }
                // Keep the system's order, so residual names and order do not depend on how
                // the list is written.
                Ok(available
                    .iter()
                    .filter(|a| names.contains(a))
                    .cloned()
                    .collect())
            }
            (None, None) => Ok(available.to_vec()),
        }
    }
}

/// One injected fault: the signal it acts on and its time profile (step, ramp, drift, stuck-at,
/// intermittent; keys as in [`FaultProfile`]):
///
/// ```toml
/// [[faults]]
/// target = "x2"          # a state (sensor), an input (actuator) or a plant target (`rotor1`)
/// kind = "additive"      # or "multiplicative" (not for stuck-at)
/// amplitude = 0.08       # signal units, or a fraction (−0.2: a 20 % loss)
/// onset_s = 250.0
/// ramp_s = 0.0           # optional: a ramp; or `profile = "drift" | "stuck-at" | "intermittent"`
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSection {
    /// The faulty signal: a state name (its sensor, e.g. `"x2"`), an input name (its actuator,
    /// `"u1"`), or a plant-level target of a higher-fidelity plant (`"rotor1"`).
    pub target: String,
    /// Onset and time profile.
    #[serde(flatten)]
    pub profile: FaultProfile,
}

impl FaultSection {
    /// A step of `amplitude` (signal units, or a fraction if multiplicative) on `target` at
    /// `onset_s` (s).
    pub fn step(target: &str, kind: FaultKind, amplitude: f64, onset_s: f64) -> Self {
        Self {
            target: target.to_string(),
            profile: FaultProfile::step_or_ramp(kind, amplitude, onset_s, 0.0),
        }
    }

    /// The same fault at the other sign (see [`FaultProfile::opposite`]).
    pub fn opposite(&self) -> Self {
        Self {
            target: self.target.clone(),
            profile: self.profile.opposite(),
        }
    }

    /// Onset, s.
    pub fn onset_s(&self) -> f64 {
        self.profile.onset_s
    }

    /// Additive or multiplicative (`None` for stuck-at).
    pub fn kind(&self) -> Option<FaultKind> {
        self.profile.kind()
    }

    /// The size the fault reaches: a step's, ramp's or intermittent fault's amplitude, a
    /// drift's cap; `None` for an uncapped drift or stuck-at.
    pub fn amplitude(&self) -> Option<f64> {
        match self.profile.shape {
            FaultShape::Step { amplitude, .. }
            | FaultShape::Ramp { amplitude, .. }
            | FaultShape::Intermittent { amplitude, .. } => Some(amplitude),
            FaultShape::Drift { cap, .. } => cap,
            FaultShape::StuckAt => None,
        }
    }

    /// The profile's name as written in files (`step`, `ramp`, `drift`, `stuck-at`,
    /// `intermittent`).
    pub fn profile_name(&self) -> &'static str {
        match self.profile.shape {
            FaultShape::Step { .. } => "step",
            FaultShape::Ramp { .. } => "ramp",
            FaultShape::Drift { .. } => "drift",
            FaultShape::StuckAt => "stuck-at",
            FaultShape::Intermittent { .. } => "intermittent",
        }
    }
}

/// The generic top-level keys of a scenario file (everything but the system's section).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Common {
    name: String,
    plant: String,
    #[serde(default)]
    fidelity: Fidelity,
    seed: u64,
    duration_s: f64,
    dt_s: f64,
    ftc: FtcSection,
    #[serde(default)]
    faults: Vec<FaultSection>,
}

/// The key of a system's section in scenario files: its id with `-` written `_`.
pub fn section_key(system_id: &str) -> String {
    system_id.replace('-', "_")
}

impl Scenario {
    /// The earliest fault onset, s, if any fault is injected.
    pub fn first_fault_onset_s(&self) -> Option<f64> {
        self.faults
            .iter()
            .map(FaultSection::onset_s)
            .reduce(f64::min)
    }

    /// The scenario's system.
    pub fn system(&self) -> Result<&'static dyn System, ScenarioError> {
        systems::find(&self.plant).ok_or_else(|| ScenarioError {
            file: self.name.clone(),
            key: Some("plant".into()),
            line: None,
            message: unknown_system(&self.plant),
        })
    }

    /// Parses and validates a scenario of a built-in system from TOML text; `origin` names the
    /// file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_with(text, origin, None)
    }

    /// Parses and validates a scenario from TOML text, for `system` (a user's own system) or,
    /// with `None`, for the built-in system its `plant` key names.
    pub fn from_toml_with(
        text: &str,
        origin: &str,
        system: Option<&dyn System>,
    ) -> Result<Self, ScenarioError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ScenarioError {
            file: origin.to_string(),
            key: None,
            line: e
                .span()
                .map(|s| crate::toml_path::line_of_offset(text, s.start)),
            message: e.message().to_string(),
        })?;
        Self::from_table(table, origin, Some(text), system)
    }

    /// Builds and validates a scenario from a parsed TOML table (e.g. one a campaign changed by
    /// key path); `text`, when given, is where lines are looked up; `system` as in
    /// [`from_toml_with`](Self::from_toml_with).
    pub fn from_table(
        mut table: toml::Table,
        origin: &str,
        text: Option<&str>,
        system: Option<&dyn System>,
    ) -> Result<Self, ScenarioError> {
        let locate = |e: FieldError| e.locate(origin, text);
        let plant = match table.get("plant") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(_) => return Err(locate(FieldError::new("plant", "must be a string"))),
            None => return Err(locate(FieldError::new("plant", "missing: name the system"))),
        };
        let system = match system {
            Some(s) if s.info().id == plant => s,
            Some(s) => {
                return Err(locate(FieldError::new(
                    "plant",
                    format!("this scenario is for `{plant}`, expected `{}`", s.info().id),
                )));
            }
            None => systems::find(&plant)
                .ok_or_else(|| locate(FieldError::new("plant", unknown_system(&plant))))?,
        };
        let key = section_key(system.info().id);
        let section = match table.remove(&key) {
            Some(toml::Value::Table(t)) => t,
            Some(_) => return Err(locate(FieldError::new(&key, "must be a table"))),
            None => {
                return Err(locate(FieldError::new(
                    &key,
                    format!("missing: plant = \"{plant}\" needs a [{key}] section"),
                )));
            }
        };
        // The numbers as written first, so that a value the types reject for its range (a
        // fault's NaN amplitude) is named at its own key.
        check_ranges(&COMMON_RANGES, &table).map_err(locate)?;
        let common: Common = typed(toml::Value::Table(table)).map_err(locate)?;
        let sc = Self {
            name: common.name,
            plant: common.plant,
            fidelity: common.fidelity,
            seed: common.seed,
            duration_s: common.duration_s,
            dt_s: common.dt_s,
            system: section,
            ftc: common.ftc,
            faults: common.faults,
        };
        if let Err(e) = sc.validate_common() {
            if collecting_ranges() {
                // A limit set lower in the environment must not hide the system's ranges.
                let _ = system.validate(&sc);
            }
            return Err(locate(e));
        }
        system.validate(&sc).map_err(locate)?;
        Ok(sc)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = crate::limits::read_text(path, crate::limits::MAX_INPUT_BYTES)?;
        Ok(Self::from_toml(&text, &path.display().to_string())?)
    }

    /// The scenario as one TOML table (the inverse of [`from_table`](Self::from_table)).
    pub fn to_table(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("name".into(), self.name.clone().into());
        t.insert("plant".into(), self.plant.clone().into());
        t.insert("fidelity".into(), self.fidelity.0.clone().into());
        t.insert(
            "seed".into(),
            toml::Value::Integer(i64::try_from(self.seed).unwrap_or(i64::MAX)),
        );
        t.insert("duration_s".into(), self.duration_s.into());
        t.insert("dt_s".into(), self.dt_s.into());
        t.insert(section_key(&self.plant), self.system.clone().into());
        if let Ok(v) = toml::Value::try_from(&self.ftc) {
            t.insert("ftc".into(), v);
        }
        if let Ok(v) = toml::Value::try_from(&self.faults) {
            t.insert("faults".into(), v);
        }
        t
    }

    /// The scenario as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_table()).unwrap_or_default()
    }

    /// A copy with the value at `path` replaced and everything validated again against
    /// `system` (the scenario's own).
    pub fn with_value(
        &self,
        system: &dyn System,
        path: &KeyPath,
        value: toml::Value,
    ) -> Result<Self, ScenarioError> {
        let mut t = self.to_table();
        path.set(&mut t, value).map_err(|message| ScenarioError {
            file: self.name.clone(),
            key: Some(path.to_string()),
            line: None,
            message,
        })?;
        Self::from_table(t, &self.name, None, Some(system))
    }

    /// Checks the keys every scenario has.
    fn validate_common(&self) -> Result<(), FieldError> {
        check_name("name", &self.name)?;
        check_ranges(&COMMON_RANGES, &self.to_table())?;
        if self.dt_s > self.duration_s {
            return Err(FieldError::new(
                "dt_s",
                format!(
                    "is longer than `duration_s` ({} s > {} s)",
                    self.dt_s, self.duration_s
                ),
            ));
        }
        if self.ftc.decision_start_s >= self.duration_s {
            return Err(FieldError::new(
                "ftc.decision_start_s",
                format!(
                    "is not before the end of the run ({} s ≥ duration_s = {} s): no residual \
                     sample would be decided on, and no threshold or alarm level could be tuned",
                    self.ftc.decision_start_s, self.duration_s
                ),
            ));
        }
        crate::limits::within(
            &crate::limits::TICKS,
            self.duration_s / self.dt_s,
            "raise `dt_s` or shorten `duration_s`",
        )
        .map_err(|m| FieldError::new("dt_s", m))?;
        crate::calibration::check_protocol(&self.ftc.calibration)
            .map_err(|e| e.under("ftc.calibration"))?;
        match self.ftc.decision {
            flatbed_ftc::DecisionRule::Glr(g) => {
                check_positive(
                    "ftc.decision.window_s",
                    g.window_s,
                    self.duration_s,
                    "s (at most duration_s)",
                )?;
                crate::limits::within(
                    &crate::limits::GLR_WINDOW,
                    g.window_s / self.dt_s,
                    "shorten `ftc.decision.window_s`",
                )
                .map_err(|m| FieldError::new("ftc.decision.window_s", m))?;
            }
            flatbed_ftc::DecisionRule::Adaptive(a) => check_range(
                "ftc.decision.tau_s",
                a.tau_s,
                self.dt_s..=1e7,
                "s (at least dt_s)",
            )?,
            flatbed_ftc::DecisionRule::Fixed | flatbed_ftc::DecisionRule::Cusum(_) => {}
        }
        Ok(())
    }
}

/// The ranges of the keys every scenario has (a fault's keys apply to the profiles that use
/// them; a drift's `amplitude` is its cap). Decision-rule windows and time constants depend on
/// `dt_s` and `duration_s` and are checked beside these.
pub const COMMON_RANGES: [KeyRange; 22] = [
    KeyRange::positive("duration_s", 1e7, "s"),
    KeyRange::positive("dt_s", 10.0, "s"),
    KeyRange::positive("ftc.estimator.cutoff_rad_s", 1e6, "rad/s"),
    KeyRange::positive("ftc.estimator.epsilon_s", 1e6, "s"),
    KeyRange::closed("ftc.decision_start_s", 0.0, 1e7, "s"),
    KeyRange::closed("ftc.isolation_window_s", 0.0, 1e7, "s"),
    KeyRange::closed("ftc.blend_s", 0.0, 1e7, "s"),
    KeyRange::closed("ftc.margin", 1.0, 1e6, ""),
    KeyRange::closed("ftc.target_far", 0.0, 0.999_999, "(probability per run)"),
    KeyRange::closed("ftc.calibration.range", 1e-6, 0.99, "(relative)"),
    KeyRange::closed(
        "ftc.calibration.samples",
        0.0,
        crate::calibration::MAX_CALIBRATION_RUNS as f64,
        "points",
    ),
    KeyRange::closed(
        "ftc.calibration.held_out",
        0.0,
        crate::calibration::MAX_CALIBRATION_RUNS as f64,
        "points",
    ),
    KeyRange::closed(
        "ftc.calibration.seeds",
        1.0,
        crate::limits::MAX_SEEDS as f64,
        "noise seeds per point",
    ),
    KeyRange::closed("ftc.decision.drift_sigma", 0.0, 100.0, "(in σ₀)"),
    KeyRange::positive("ftc.decision.window_s", 1e7, "s"),
    KeyRange::positive("ftc.decision.tau_s", 1e7, "s"),
    KeyRange::closed("faults[*].onset_s", 0.0, 1e7, "s"),
    KeyRange::closed(
        "faults[*].amplitude",
        -1e12,
        1e12,
        "(signal units or relative)",
    ),
    KeyRange::positive("faults[*].ramp_s", 1e7, "s"),
    KeyRange::closed(
        "faults[*].rate_per_s",
        -1e12,
        1e12,
        "(signal units or relative, per s)",
    ),
    KeyRange::closed("faults[*].period_s", 1e-6, 1e7, "s"),
    KeyRange::positive("faults[*].duty", 1.0, ""),
];

/// Checks a name that becomes a directory name (a scenario's; a campaign's, which names its
/// runs' scenarios): 1 to [`MAX_NAME_CHARS`](crate::limits::MAX_NAME_CHARS) characters without
/// `/`, `\`, control characters or a leading `.`, so it cannot point outside its parent.
pub fn check_name(key: &str, name: &str) -> Result<(), FieldError> {
    let max = crate::limits::MAX_NAME_CHARS;
    if name.is_empty()
        || name.chars().nth(max).is_some()
        || name.contains(['/', '\\'])
        || name.starts_with('.')
        || name.chars().any(char::is_control)
    {
        return Err(FieldError::new(
            key,
            format!(
                "must be 1 to {max} characters without `/`, `\\`, control characters or a \
                 leading `.` (it names an output directory), got {} characters",
                name.chars().count()
            ),
        ));
    }
    Ok(())
}

fn unknown_system(id: &str) -> String {
    let known: Vec<&str> = systems::all().iter().map(|s| s.info().id).collect();
    format!("no system `{id}`; known systems: {}", known.join(", "))
}

/// The built-in default scenario (quadrotor, θ sensor fault in the reconfiguration band).
pub fn default_scenario() -> Result<Scenario, ScenarioError> {
    let id = systems::DEFAULT_SYSTEM;
    let system = systems::find(id).ok_or_else(|| ScenarioError {
        file: "built-in".into(),
        key: None,
        line: None,
        message: unknown_system(id),
    })?;
    builtin(system)
}

/// A system's built-in scenario (`assets/scenarios/<id>.toml`).
pub fn builtin(system: &dyn System) -> Result<Scenario, ScenarioError> {
    let origin = format!("built-in assets/scenarios/{}.toml", system.info().id);
    Scenario::from_toml_with(system.builtin_scenario(), &origin, Some(system))
}
