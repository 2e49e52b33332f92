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

mod calibration;
mod errors;
mod faults;
mod ftc;
mod ranges;

pub use calibration::{BoxProtocol, CalibrationProtocol, MAX_CALIBRATION_RUNS, check_protocol};
pub use errors::{FieldError, ScenarioError, typed};
pub use faults::FaultSection;
pub use ftc::{FlatCase, FtcSection, ReverseMap};
pub(crate) use ranges::with_range_prefix;
pub use ranges::{KeyRange, check_positive, check_range, check_ranges, documented_ranges};

use crate::toml_path::KeyPath;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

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

/// The system side of reading a scenario: whether the system its `plant` key names exists, and
/// that system's check of its part. Scenario files are parsed without looking a system up; the
/// systems layer implements this for a registry (every system it holds) and for one system.
pub trait SystemCheck {
    /// `Ok` when `id` names a system here, else the message (e.g. the systems known).
    fn knows(&self, id: &str) -> Result<(), String>;
    /// Checks the system's part of `sc`: its section, fault targets, fidelity, sets (`sc.plant`
    /// is one `knows` accepted).
    fn validate(&self, sc: &Scenario) -> Result<(), FieldError>;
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

    /// Parses and validates a scenario from TOML text; `origin` names the file in errors and
    /// `systems` (a registry, or one system) knows the system its `plant` key names and checks
    /// that system's part.
    pub fn from_toml(
        text: &str,
        origin: &str,
        systems: &dyn SystemCheck,
    ) -> Result<Self, ScenarioError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ScenarioError {
            file: origin.to_string(),
            key: None,
            line: e
                .span()
                .map(|s| crate::toml_path::line_of_offset(text, s.start)),
            message: e.message().to_string(),
        })?;
        Self::from_table(table, origin, Some(text), systems)
    }

    /// Builds and validates a scenario from a parsed TOML table (e.g. one a campaign changed by
    /// key path); `text`, when given, is where lines are looked up; `systems` as in
    /// [`from_toml`](Self::from_toml).
    pub fn from_table(
        mut table: toml::Table,
        origin: &str,
        text: Option<&str>,
        systems: &dyn SystemCheck,
    ) -> Result<Self, ScenarioError> {
        let locate = |e: FieldError| e.locate(origin, text);
        let plant = match table.get("plant") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(_) => return Err(locate(FieldError::new("plant", "must be a string"))),
            None => return Err(locate(FieldError::new("plant", "missing: name the system"))),
        };
        systems
            .knows(&plant)
            .map_err(|m| locate(FieldError::new("plant", m)))?;
        let key = section_key(&plant);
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
            if ranges::collecting_ranges() {
                // A limit set lower in the environment must not hide the system's ranges.
                let _ = systems.validate(&sc);
            }
            return Err(locate(e));
        }
        systems.validate(&sc).map_err(locate)?;
        Ok(sc)
    }

    /// Reads and parses a scenario file; `systems` as in [`from_toml`](Self::from_toml).
    pub fn load(path: &Path, systems: &dyn SystemCheck) -> anyhow::Result<Self> {
        let text = crate::limits::read_text(path, crate::limits::MAX_INPUT_BYTES)?;
        Ok(Self::from_toml(
            &text,
            &path.display().to_string(),
            systems,
        )?)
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

    /// A copy with the value at `path` replaced and everything validated again by `systems`
    /// (a registry, or the scenario's own system).
    pub fn with_value(
        &self,
        systems: &dyn SystemCheck,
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
        Self::from_table(t, &self.name, None, systems)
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
        if self.ftc.transfer == flatbed_ftc::Transfer::Conditioned && self.ftc.blend_s > 0.0 {
            return Err(FieldError::new(
                "ftc.transfer",
                format!(
                    "`conditioned` conditions the controller for the step of a hard switch; \
                     with `ftc.blend_s` = {} s there is no step to condition for (set one of \
                     them: `blend_s = 0`, or `transfer = \"hard\"`)",
                    self.ftc.blend_s
                ),
            ));
        }
        if self.ftc.protection != flatbed_ftc::Protection::Off
            && self.ftc.reconfiguration == flatbed_ftc::ReconfigMethod::Off
        {
            return Err(FieldError::new(
                "ftc.protection",
                "protects the suspects with the reconfiguration method's substitute; with \
                 `ftc.reconfiguration = \"off\"` there is none (set a method, or `protection = \
                 \"off\"`)",
            ));
        }
        check_protocol(&self.ftc.calibration).map_err(|e| e.under("ftc.calibration"))?;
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
        MAX_CALIBRATION_RUNS as f64,
        "points",
    ),
    KeyRange::closed(
        "ftc.calibration.held_out",
        0.0,
        MAX_CALIBRATION_RUNS as f64,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A system check that knows one system, `toy`, whose section needs a positive `gain`.
    struct Toy;

    impl SystemCheck for Toy {
        fn knows(&self, id: &str) -> Result<(), String> {
            if id == "toy" {
                Ok(())
            } else {
                Err(format!("no system `{id}`; known systems: toy"))
            }
        }

        fn validate(&self, sc: &Scenario) -> Result<(), FieldError> {
            match sc.system.get("gain").and_then(toml::Value::as_float) {
                Some(g) if g > 0.0 => Ok(()),
                _ => Err(FieldError::new("toy.gain", "must be a positive number")),
            }
        }
    }

    const TOY: &str = "name = \"toy-run\"\nplant = \"toy\"\nseed = 7\nduration_s = 10.0\n\
        dt_s = 0.1\n\n[toy]\ngain = 2.0\n\n[ftc]\n\
        estimator = { cutoff_rad_s = 1.0, epsilon_s = 0.1 }\n\
        decision_start_s = 1.0\nisolation_window_s = 2.0\n";

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(text, "toy.toml", &Toy)
    }

    #[test]
    fn a_scenario_keeps_the_system_section_as_written_and_fills_the_defaults() {
        let sc = parse(TOY).expect("a valid scenario");
        assert_eq!((sc.name.as_str(), sc.plant.as_str()), ("toy-run", "toy"));
        assert!(sc.fidelity.is_analytical());
        assert_eq!((sc.seed, sc.duration_s, sc.dt_s), (7, 10.0, 0.1));
        assert_eq!(sc.system.get("gain"), Some(&toml::Value::Float(2.0)));
        assert_eq!(sc.ftc.margin, 1.25);
        assert_eq!(
            sc.ftc.reconfiguration,
            flatbed_ftc::ReconfigMethod::FlatEstimate
        );
        assert!(sc.faults.is_empty() && sc.first_fault_onset_s().is_none());
    }

    #[test]
    fn a_scenario_reads_back_from_its_own_table() {
        let sc = parse(TOY).expect("a valid scenario");
        let again = Scenario::from_table(sc.to_table(), "again", None, &Toy).expect("valid");
        assert_eq!(again, sc);
        let text = parse(&sc.to_toml()).expect("its TOML text is valid too");
        assert_eq!(text, sc);
    }

    #[test]
    fn an_unknown_system_is_named_at_the_plant_key_and_its_line() {
        let e = parse(&TOY.replace("plant = \"toy\"", "plant = \"two-tank\""))
            .expect_err("no such system");
        assert_eq!(e.key.as_deref(), Some("plant"));
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("known systems: toy"), "{e}");
        assert!(
            e.to_string().starts_with("toy.toml: line 2: key `plant`"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_system_section_says_which_section() {
        let e = parse(&TOY.replace("[toy]\ngain = 2.0\n", "")).expect_err("no section");
        assert_eq!(e.key.as_deref(), Some("toy"));
        assert!(e.message.contains("needs a [toy] section"), "{e}");
    }

    #[test]
    fn the_systems_own_check_is_located_at_its_key() {
        let e = parse(&TOY.replace("gain = 2.0", "gain = -1.0")).expect_err("negative gain");
        assert_eq!(e.key.as_deref(), Some("toy.gain"));
        assert_eq!(e.line, Some(8));
    }

    #[test]
    fn common_keys_are_checked_against_each_other_and_unknown_keys_refused() {
        let e = parse(&TOY.replace("dt_s = 0.1", "dt_s = 20.0")).expect_err("dt > duration");
        assert_eq!(e.key.as_deref(), Some("dt_s"));
        assert_eq!(e.line, Some(5));
        let e = parse(&TOY.replace("decision_start_s = 1.0", "decision_start_s = 10.0"))
            .expect_err("deciding after the end");
        assert_eq!(e.key.as_deref(), Some("ftc.decision_start_s"));
        let e = parse(&TOY.replace("seed = 7", "seed = 7\nsede = 8")).expect_err("a typo");
        assert!(e.to_string().contains("sede"), "{e}");
        let e = parse(&TOY.replace("duration_s = 10.0", "duration_s = -1.0"))
            .expect_err("a negative duration");
        assert_eq!(e.key.as_deref(), Some("duration_s"));
    }

    #[test]
    fn with_value_changes_one_key_and_validates_again() {
        let sc = parse(TOY).expect("a valid scenario");
        let path = KeyPath::parse("toy.gain").expect("a key path");
        let changed = sc
            .with_value(&Toy, &path, toml::Value::Float(3.5))
            .expect("still valid");
        assert_eq!(changed.system.get("gain"), Some(&toml::Value::Float(3.5)));
        let e = sc
            .with_value(&Toy, &path, toml::Value::Float(0.0))
            .expect_err("checked again");
        assert_eq!(
            (e.file.as_str(), e.key.as_deref()),
            ("toy-run", Some("toy.gain"))
        );
    }
}
