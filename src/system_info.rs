//! What a system is, as data: its states and inputs with units, flat-output sets and what they
//! read, fidelities, monitored sensors and actuators, plant fault targets, mismatch keys,
//! calibration variations, disturbance channels and candidate sensors ([`SystemInfo`]); and what the generic testbed derives from it by the
//! thesis' rule: residual specifications ([`derive_residuals`]) and fault hypotheses
//! ([`derive_hypotheses`], [`scenario_hypotheses`]). Plain data, below the records and the
//! design, so that every layer can read it.

use crate::scenario::{Scenario, ScenarioError, SystemCheck};
use crate::toml_path::KeyPath;
use flatbed_ftc::{FaultHypothesis, FaultSite, Measured, ResidualSpec};
use serde::{Deserialize, Serialize};

/// A named signal with its unit, for people (`"x1"`, `"m"`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Signal {
    /// Name, as in files and logs.
    pub name: String,
    /// Unit (SI), for labels.
    pub unit: String,
}

/// Where an injected fault acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", content = "index", rename_all = "snake_case")]
pub enum TargetSite {
    /// The sensor of state `k`.
    Sensor(usize),
    /// The actuator of input `l`.
    Actuator(usize),
    /// Something inside a higher-fidelity plant (e.g. one rotor), numbered by the system.
    Plant(usize),
}

/// How the signature table was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TableKind {
    /// Derived from the flat maps (which signals each residual reads).
    Structural,
    /// Learned from fault injections in training runs on the design model.
    Empirical,
}
serde_plain::derive_display_from_serialize!(TableKind);

/// A named change of a scenario for the calibration protocol: values set at key paths (e.g.
/// `three_tank.plant_mismatch.az1 = 0.1`).
#[derive(Debug, Clone, PartialEq)]
pub struct Variation {
    /// Name (`"az1+10%"`), used in the thresholds' provenance.
    pub name: String,
    /// Key paths and the values set there.
    pub settings: Vec<(KeyPath, f64)>,
}

impl Variation {
    /// A variation from `(key path, value)` pairs; the paths must parse.
    pub fn new(name: &str, settings: &[(&str, f64)]) -> Self {
        Self {
            name: name.to_string(),
            settings: settings
                .iter()
                .filter_map(|(k, v)| KeyPath::parse(k).map(|p| (p, *v)))
                .collect(),
        }
    }

    /// The thesis' calibration protocol (section 2.5.4) on mismatch parameters: each at +10 %
    /// and at −10 % with the others at 0 (`mass+10%`, `mass-10%`, …), then, for more than one,
    /// all at +10 % and all at −10 % (`all+10%`, `all-10%`).
    pub fn thesis_protocol(keys: &[MismatchKey]) -> Vec<Self> {
        let at = |name: String, value: &dyn Fn(usize) -> f64| {
            let settings: Vec<(&str, f64)> = keys
                .iter()
                .enumerate()
                .map(|(j, m)| (m.path.as_str(), value(j)))
                .collect();
            Self::new(&name, &settings)
        };
        let mut all = Vec::new();
        for (i, m) in keys.iter().enumerate() {
            for (sign, v) in [("+", 0.1), ("-", -0.1)] {
                all.push(at(format!("{}{sign}10%", m.name), &|j| {
                    if j == i { v } else { 0.0 }
                }));
            }
        }
        if keys.len() > 1 {
            for (sign, v) in [("+", 0.1), ("-", -0.1)] {
                all.push(at(format!("all{sign}10%"), &|_| v));
            }
        }
        all
    }

    /// `sc` with this variation's values set (validated again by `systems`: a registry, or
    /// the scenario's own system).
    pub fn apply(
        &self,
        systems: &dyn SystemCheck,
        sc: &Scenario,
    ) -> Result<Scenario, ScenarioError> {
        let mut s = sc.clone();
        for (path, v) in &self.settings {
            s = s.with_value(systems, path, toml::Value::Float(*v))?;
        }
        Ok(s)
    }
}

/// A plant mismatch parameter campaigns sweep by short name (`az1`, `mass`): the relative
/// deviation of the simulated plant's parameter from the model's, at a key path.
#[derive(Debug, Clone, PartialEq)]
pub struct MismatchKey {
    /// Short name used in campaign files.
    pub name: &'static str,
    /// Key path: relative to the system's section where a system gives it
    /// (`plant_mismatch.az1`), in the whole scenario in [`SystemInfo::mismatch`]
    /// (`three_tank.plant_mismatch.az1`).
    pub path: String,
    /// What it changes, for people.
    pub about: &'static str,
}

impl MismatchKey {
    /// A mismatch parameter `name` at `path` (relative to the system's section).
    pub fn new(name: &'static str, path: &str, about: &'static str) -> Self {
        Self {
            name,
            path: path.to_string(),
            about,
        }
    }
}

/// A fidelity a system can simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct FidelityInfo {
    /// Name (`analytical`, `rapier`, …).
    pub name: &'static str,
    /// What it adds to the model, for people.
    pub about: &'static str,
}

impl FidelityInfo {
    /// The analytical plant: the model itself, integrated by RK4.
    pub const ANALYTICAL: Self = Self {
        name: "analytical",
        about: "the model, RK4",
    };
}

/// A fault target inside a higher-fidelity plant (e.g. one rotor of the Rapier quadrotor).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantTarget {
    /// Name used in scenario files (`rotor1`).
    pub name: &'static str,
    /// Label of the fault (`Fr1`).
    pub label: &'static str,
    /// The fidelity that has it.
    pub fidelity: &'static str,
    /// The one fault kind it accepts.
    pub kind: flatbed_physics::FaultKind,
    /// The amplitudes it accepts, inclusive.
    pub amplitude: (f64, f64),
    /// What the fault does, for people.
    pub about: &'static str,
}

/// One flat-output set as the testbed sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct SetInfo {
    /// Name (`alpha`).
    pub name: String,
    /// Units of its outputs.
    pub output_units: Vec<String>,
    /// Its outputs written out for people (`(y − x·tan θ, θ)`): the set's own text, else the
    /// states its outputs read.
    pub outputs: String,
    /// Which states its outputs read (∂h/∂x ≠ 0 somewhere).
    pub reads: Vec<bool>,
}

impl SetInfo {
    /// The names of the states its outputs read, in model order (`states`: the system's).
    pub fn states_read<'a>(&self, states: &'a [Signal]) -> Vec<&'a str> {
        states
            .iter()
            .zip(&self.reads)
            .filter(|(_, r)| **r)
            .map(|(x, _)| x.name.as_str())
            .collect()
    }
}

/// What a system is: its names and the data the generic testbed derives the rest from.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemInfo {
    /// Id used as `plant = "…"` in scenario files (`three-tank`).
    pub id: &'static str,
    /// Title, for people.
    pub title: &'static str,
    /// States, in model order.
    pub states: Vec<Signal>,
    /// Inputs, in model order.
    pub inputs: Vec<Signal>,
    /// Flat-output sets, in order (the first one plans the reference).
    pub sets: Vec<SetInfo>,
    /// Fidelities, the analytical model first.
    pub fidelities: Vec<FidelityInfo>,
    /// The fidelity `reproduce all --fidelity <not analytical>` uses for this system.
    pub high_fidelity: Option<&'static str>,
    /// States whose sensors are monitored (a fault hypothesis each), in label order.
    pub monitored_states: Vec<usize>,
    /// Inputs whose actuators are monitored, in label order.
    pub monitored_inputs: Vec<usize>,
    /// Fault targets inside higher-fidelity plants.
    pub plant_targets: Vec<PlantTarget>,
    /// Mismatch parameters by short name.
    pub mismatch: Vec<MismatchKey>,
    /// The calibration protocol's variations.
    pub calibration: Vec<Variation>,
    /// How the signature table is obtained.
    pub table: TableKind,
    /// Disturbance channels: unknown inputs of the plant, with units and frames (empty: none
    /// declared).
    pub disturbances: Vec<flatbed_ftc::DisturbanceChannel>,
    /// Sensors the system could add, which the isolability analysis tries against the
    /// disturbances.
    pub candidate_sensors: Vec<flatbed_ftc::CandidateSensor>,
}

impl SystemInfo {
    /// The names of the sets, in order.
    pub fn set_names(&self) -> Vec<String> {
        self.sets.iter().map(|s| s.name.clone()).collect()
    }

    /// Where a fault target acts and the label a correct isolation names, or why it is not a
    /// target of this system at `fidelity`.
    pub fn target(&self, name: &str, fidelity: &str) -> Result<(TargetSite, String), String> {
        if let Some(i) = self
            .monitored_states
            .iter()
            .position(|&k| self.states[k].name == name)
        {
            return Ok((
                TargetSite::Sensor(self.monitored_states[i]),
                format!("Fx{}", i + 1),
            ));
        }
        if let Some(l) = self.inputs.iter().position(|s| s.name == name) {
            return Ok((TargetSite::Actuator(l), format!("Fu{}", l + 1)));
        }
        if let Some((i, p)) = self
            .plant_targets
            .iter()
            .enumerate()
            .find(|(_, p)| p.name == name)
        {
            if p.fidelity != fidelity {
                return Err(format!(
                    "`{name}` is a target of the `{}` plant; this scenario's fidelity is \
                     `{fidelity}`",
                    p.fidelity
                ));
            }
            return Ok((TargetSite::Plant(i), p.label.to_string()));
        }
        let mut names: Vec<&str> = self
            .monitored_states
            .iter()
            .map(|&k| self.states[k].name.as_str())
            .chain(self.inputs.iter().map(|s| s.name.as_str()))
            .collect();
        names.extend(self.plant_targets.iter().map(|p| p.name));
        Err(format!(
            "`{name}` is not a fault target of system `{}`; targets: {}",
            self.id,
            names.join(", ")
        ))
    }

    /// The mismatch parameter of a short name.
    pub fn mismatch_key(&self, name: &str) -> Option<&MismatchKey> {
        self.mismatch.iter().find(|m| m.name == name)
    }

    /// Whether `name` is one of this system's fidelities.
    pub fn has_fidelity(&self, name: &str) -> bool {
        self.fidelities.iter().any(|f| f.name == name)
    }
}

/// The residuals of the chosen sets, by the thesis' rule (eq. 2.31–2.34): for each set, one
/// residual per monitored state its outputs do not read (`r<i>x`) and one per input (`r<l>u`);
/// names carry the set's name (`r1x_alpha`) when the system has more than one set.
pub fn derive_residuals(info: &SystemInfo, chosen: &[String]) -> Vec<ResidualSpec> {
    let suffix = |name: &str| {
        if info.sets.len() > 1 {
            format!("_{name}")
        } else {
            String::new()
        }
    };
    let mut specs = Vec::new();
    for (s, name) in chosen.iter().enumerate() {
        let Some(set) = info.sets.iter().find(|x| &x.name == name) else {
            continue;
        };
        let sfx = suffix(name);
        let unread = info.monitored_states.iter().filter(|&&k| !set.reads[k]);
        for (i, &k) in unread.enumerate() {
            specs.push(ResidualSpec {
                name: format!("r{}x{sfx}", i + 1),
                set: s,
                measured: Measured::State(k),
            });
        }
        for l in 0..info.inputs.len() {
            specs.push(ResidualSpec {
                name: format!("r{}u{sfx}", l + 1),
                set: s,
                measured: Measured::Input(l),
            });
        }
    }
    specs
}

/// The fault hypotheses (signature table rows): `Fx<i>` for the i-th monitored sensor, `Fu<l>`
/// for each monitored actuator.
pub fn derive_hypotheses(info: &SystemInfo) -> Vec<FaultHypothesis> {
    let sensors = info
        .monitored_states
        .iter()
        .enumerate()
        .map(|(i, &k)| FaultHypothesis {
            label: format!("Fx{}", i + 1),
            site: FaultSite::Sensor(k),
        });
    let actuators = info.monitored_inputs.iter().map(|&l| FaultHypothesis {
        label: format!("Fu{}", l + 1),
        site: FaultSite::Actuator(l),
    });
    sensors.chain(actuators).collect()
}

/// The fault hypotheses of a scenario: the system's ([`derive_hypotheses`]) followed by the
/// scenario's `ftc.extra_hypotheses`, in the order written: an input that is not monitored
/// (`Fu<l>`, e.g. the quadrotor's `u2`) or a plant target (its label, e.g. `Fr2`). The error
/// says which name cannot be a further row and why.
pub fn scenario_hypotheses(
    info: &SystemInfo,
    extra: &[String],
) -> Result<Vec<FaultHypothesis>, String> {
    let mut hyps = derive_hypotheses(info);
    for name in extra {
        let h = if let Some(l) = info.inputs.iter().position(|s| &s.name == name) {
            FaultHypothesis {
                label: format!("Fu{}", l + 1),
                site: FaultSite::Actuator(l),
            }
        } else if let Some(i) = info.plant_targets.iter().position(|p| p.name == name) {
            if info.table != TableKind::Empirical {
                return Err(format!(
                    "`{name}` is a plant target: no flat map reads it, so its row must be \
                     learned, and system `{}` has a structural signature table",
                    info.id
                ));
            }
            FaultHypothesis {
                label: info.plant_targets[i].label.to_string(),
                site: FaultSite::Plant(i),
            }
        } else if info.states.iter().any(|s| &s.name == name) {
            return Err(format!(
                "`{name}` is a state: every monitored sensor is a hypothesis already, others \
                 have no residual of their own"
            ));
        } else {
            let mut names: Vec<&str> = info.inputs.iter().map(|s| s.name.as_str()).collect();
            names.extend(info.plant_targets.iter().map(|p| p.name));
            return Err(format!(
                "`{name}` is neither an input nor a plant target of system `{}` (candidates: {})",
                info.id,
                names.join(", ")
            ));
        };
        if hyps.iter().any(|x| x.site == h.site) {
            return Err(format!("`{name}` ({}) is a hypothesis already", h.label));
        }
        hyps.push(h);
    }
    Ok(hyps)
}

/// The fault target (scenario name) a hypothesis stands for: the state's or input's name, or
/// the plant target's.
pub fn hypothesis_target(info: &SystemInfo, h: &FaultHypothesis) -> String {
    match h.site {
        FaultSite::Sensor(k) => info.states[k].name.clone(),
        FaultSite::Actuator(l) => info.inputs[l].name.clone(),
        FaultSite::Plant(i) => info.plant_targets[i].name.to_string(),
    }
}
