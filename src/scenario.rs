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
pub fn typed<T: DeserializeOwned>(value: toml::Value) -> Result<T, FieldError> {
    serde_path_to_error::deserialize(value).map_err(|e| FieldError {
        key: KeyPath::from(e.path()),
        message: e.inner().message().to_string(),
    })
}

/// Checks that `v` is finite and inside `range` (inclusive), naming `key`.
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

/// Checks that `v` is finite and positive (> 0) and at most `max`, naming `key`.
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
    /// Isolation rule: `graded` (default) or `binary` (the thesis' fixed-threshold pattern).
    #[serde(default)]
    pub isolation_rule: IsolationRule,
    /// Decision rule of every residual: `{ rule = "fixed" }` (default: the thesis' fixed
    /// threshold), `{ rule = "cusum", drift_sigma = 0.5 }`, `{ rule = "glr", window_s = 60 }` or
    /// `{ rule = "adaptive", tau_s = 100 }`; the statistical rules are tuned by the design.
    #[serde(default, skip_serializing_if = "DecisionRule::is_fixed")]
    pub decision: DecisionRule,
    /// Threshold margin factor (threshold = margin × worst fault-free peak). Default 1.25.
    #[serde(default = "default_margin")]
    pub margin: f64,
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
                            "case {case:?} needs {n} flat-output sets; the system has {}",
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
                    if !available.contains(n) {
                        return Err(FieldError::new(
                            &format!("ftc.sets[{i}]"),
                            format!("no flat-output set `{n}`; the system has {available:?}"),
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
        sc.validate_common().map_err(locate)?;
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
        use crate::limits::MAX_NAME_CHARS;
        if self.name.is_empty()
            || self.name.chars().count() > MAX_NAME_CHARS
            || self.name.contains(['/', '\\'])
            || self.name.starts_with('.')
            || self.name.chars().any(char::is_control)
        {
            return Err(FieldError::new(
                "name",
                format!(
                    "must be 1 to {MAX_NAME_CHARS} characters without `/`, `\\`, control \
                     characters or a leading `.` (it names the output directory)"
                ),
            ));
        }
        check_positive("duration_s", self.duration_s, 1e7, "s")?;
        check_positive("dt_s", self.dt_s, 10.0, "s")?;
        if self.dt_s > self.duration_s {
            return Err(FieldError::new(
                "dt_s",
                format!(
                    "is longer than `duration_s` ({} s > {} s)",
                    self.dt_s, self.duration_s
                ),
            ));
        }
        let ticks = self.duration_s / self.dt_s;
        let max_ticks = crate::limits::max_ticks();
        if ticks > max_ticks as f64 {
            return Err(FieldError::new(
                "dt_s",
                format!(
                    "gives {ticks:.3e} control ticks over `duration_s`; the limit is {max_ticks} \
                     (raise `dt_s`, shorten the run, or set FLATBED_MAX_TICKS)"
                ),
            ));
        }
        let f = &self.ftc;
        check_positive(
            "ftc.estimator.cutoff_rad_s",
            f.estimator.cutoff_rad_s,
            1e6,
            "rad/s",
        )?;
        check_positive("ftc.estimator.epsilon_s", f.estimator.epsilon_s, 1e6, "s")?;
        check_range("ftc.decision_start_s", f.decision_start_s, 0.0..=1e7, "s")?;
        check_range(
            "ftc.isolation_window_s",
            f.isolation_window_s,
            0.0..=1e7,
            "s",
        )?;
        check_range("ftc.blend_s", f.blend_s, 0.0..=1e7, "s")?;
        check_range("ftc.margin", f.margin, 1.0..=1e6, "")?;
        for (i, fault) in self.faults.iter().enumerate() {
            let key = |k: &str| format!("faults[{i}].{k}");
            if let Some(a) = fault.amplitude()
                && a.abs() > 1e12
            {
                return Err(FieldError::new(
                    &key("amplitude"),
                    format!("must be of magnitude at most 1e12, got {a}"),
                ));
            }
            check_range(&key("onset_s"), fault.onset_s(), 0.0..=1e7, "s")?;
            if let FaultShape::Ramp { ramp_s, .. } = fault.profile.shape {
                check_range(&key("ramp_s"), ramp_s, 0.0..=1e7, "s")?;
            }
            if let FaultShape::Intermittent { period_s, .. } = fault.profile.shape {
                check_range(&key("period_s"), period_s, 1e-6..=1e7, "s")?;
            }
        }
        Ok(())
    }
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
