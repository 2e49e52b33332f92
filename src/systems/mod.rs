//! Systems: everything that differs between the flat systems the testbed runs, one file each,
//! behind one description ([`FlatSystem`], typed by its state/input/jet sizes), seen by the rest
//! of the testbed through the object-safe [`System`]. The [`registry`](all) lists them; nothing
//! outside a system's file matches on which system it is.
//!
//! A system gives: its model and flat-output sets (z = h(x) and reverse maps), the reference and
//! the controller, its plants per fidelity, sensors and noise, which sensors and actuators are
//! monitored (the fault hypotheses), the calibration protocol's parameter variations, the
//! mismatch parameters campaigns sweep by short name, the scene, and the thesis experiments.
//! Residual specifications and fault hypotheses are derived from the sets by the thesis' rule
//! ([`derive_residuals`], [`derive_hypotheses`]).
//!
//! A user's own system (in their own crate) implements [`FlatSystem`] and runs through the same
//! loop, design, outputs and campaigns: see `examples/custom_system.rs`.

mod typed;

pub mod car;
pub mod ducted_fan;
pub mod quadrotor;
pub mod three_tank;

pub use typed::{
    FlatSystem, PlannedJets, SystemBox, Typed, jets_along_reference, polynomial_jet, reference_fn,
    region_around_reference,
};

use crate::design::{DesignOptions, FtcDesign, TableKind};
use crate::record::{Recorder, Signal, TargetSite};
use crate::scenario::{FaultSection, FieldError, KeyRange, Scenario, check_ranges};
use crate::summary::RunSummary;
use crate::toml_path::KeyPath;
use anyhow::Result;
use flatbed_ftc::{FaultHypothesis, FaultSite, LqrWeights, Measured, ResidualSpec};
use serde::Serialize;
use std::sync::OnceLock;

/// The system `flatbed run` uses without a scenario file.
pub const DEFAULT_SYSTEM: &str = "quadrotor";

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

    /// `sc` with this variation's values set (validated again against `system`).
    pub fn apply(&self, system: &dyn System, sc: &Scenario) -> Result<Scenario> {
        let mut s = sc.clone();
        for (path, v) in &self.settings {
            s = s.with_value(system, path, toml::Value::Float(*v))?;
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
    /// Key path in the scenario (`three_tank.plant_mismatch.az1`).
    pub path: &'static str,
    /// What it changes, for people.
    pub about: &'static str,
}

/// A fidelity a system can simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct FidelityInfo {
    /// Name (`analytical`, `rapier`, …).
    pub name: &'static str,
    /// What it adds to the model, for people.
    pub about: &'static str,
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
    /// Which states its outputs read (∂h/∂x ≠ 0 somewhere).
    pub reads: Vec<bool>,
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

/// One candidate of a flatness search, as a row for people and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatnessRow {
    /// The candidate (`(x1, x3)`, or a set's name).
    pub label: String,
    /// Whether it is flat (at some order up to the search's maximum).
    pub flat: bool,
    /// The smallest order r (outputs up to z⁽ʳ⁾) at which it is flat.
    pub order: Option<usize>,
    /// Fraction of the sampled points where the rank condition holds at the deciding order.
    pub fraction: f64,
    /// Sampled points where it fails at the deciding order (singular samples).
    pub singular_samples: usize,
    /// Sampled points at the deciding order.
    pub samples: usize,
}

/// A system's flatness search: every subset of NU states, then its own candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatnessTable {
    /// One row per candidate.
    pub rows: Vec<FlatnessRow>,
    /// The table as printed (with the conditioning of each decision).
    pub text: String,
}

impl FlatnessTable {
    /// The row of a candidate.
    pub fn row(&self, label: &str) -> Option<&FlatnessRow> {
        self.rows.iter().find(|r| r.label == label)
    }
}

/// What one combination of flat-output sets can detect and isolate.
#[derive(Debug, Clone, PartialEq)]
pub struct IsolabilityCase {
    /// The sets, in the system's order.
    pub sets: Vec<String>,
    /// Their structural signature table.
    pub table: flatbed_ftc::SignatureTable,
    /// Detectable, isolable, ambiguity classes.
    pub report: flatbed_ftc::IsolabilityReport,
}

/// A system's isolability study: per combination of sets, and the structural (MSO) analysis of
/// the model with every monitored sensor and actuator as a cross-check.
#[derive(Debug, Clone, PartialEq)]
pub struct IsolabilityStudy {
    /// One case per requested combination, in order.
    pub cases: Vec<IsolabilityCase>,
    /// Minimal structurally overdetermined sets and the isolability they give.
    pub mso: flatbed_ftc::analysis::StructuralAnalysis,
}

/// Checks the model plant's integration step `step_s` (s) at `key`: positive, at most the
/// control sample time `dt_s`, and within the work limits of [`check_substeps`].
pub fn check_plant_step(key: &str, sc: &Scenario, step_s: f64) -> Result<(), FieldError> {
    crate::scenario::check_positive(key, step_s, sc.dt_s, "s (at most dt_s)")?;
    check_substeps(key, sc, step_s)
}

/// Checks a plant's integration step `step_s` (s) at `key` against the work limits: at most
/// [`SUBSTEPS`](crate::limits::SUBSTEPS) steps per control tick (`dt_s / step_s`) and
/// [`PLANT_STEPS`](crate::limits::PLANT_STEPS) per run (`duration_s / step_s`). For a system's
/// [`FlatSystem::check`] of every step key it has.
pub fn check_substeps(key: &str, sc: &Scenario, step_s: f64) -> Result<(), FieldError> {
    crate::limits::within(
        &crate::limits::SUBSTEPS,
        sc.dt_s / step_s,
        &format!("lengthen `{key}` or shorten `dt_s`"),
    )
    .and_then(|()| {
        crate::limits::within(
            &crate::limits::PLANT_STEPS,
            sc.duration_s / step_s,
            &format!("lengthen `{key}` or shorten `duration_s`"),
        )
    })
    .map_err(|m| FieldError::new(key, m))
}

/// The ranges of LQR weights (each element): Q's entries non-negative, R's positive.
const WEIGHT_RANGES: [KeyRange; 3] = [
    KeyRange::closed("controller.q_state", 0.0, 1e15, ""),
    KeyRange::closed("controller.q_integral", 0.0, 1e15, ""),
    KeyRange::positive("controller.r_input", 1e15, ""),
];

/// Checks LQR weights: `[states, integrators, inputs]` entries, each in its
/// [`WEIGHT_RANGES`] range.
pub(crate) fn check_weights(w: &LqrWeights, sizes: [usize; 3]) -> Result<(), FieldError> {
    for ((key, v), n) in [
        ("controller.q_state", &w.q_state),
        ("controller.q_integral", &w.q_integral),
        ("controller.r_input", &w.r_input),
    ]
    .into_iter()
    .zip(sizes)
    {
        if v.len() != n {
            return Err(FieldError::new(
                key,
                format!("needs {n} entries, got {}", v.len()),
            ));
        }
    }
    /// The weights where the ranges' keys find them.
    #[derive(Serialize)]
    struct Section<'a> {
        controller: &'a LqrWeights,
    }
    check_ranges(&WEIGHT_RANGES, &Section { controller: w })
}

/// A flat system as the rest of the testbed sees it (object-safe; implemented for every
/// [`FlatSystem`] by [`Typed`]).
pub trait System: Send + Sync {
    /// What the system is.
    fn info(&self) -> &SystemInfo;
    /// Its built-in scenario (TOML text; also shipped as `assets/scenarios/<id>.toml`).
    fn builtin_scenario(&self) -> &'static str;
    /// Checks the system's part of a scenario: its section, fault targets, fidelity, sets.
    fn validate(&self, sc: &Scenario) -> Result<(), FieldError>;
    /// The documented range of every numeric key its scenarios' validation checks by table
    /// (full key paths, the common keys included): exactly the [`KeyRange`]s
    /// [`check_ranges`] applies. Bounds that depend on other
    /// values (a level under the tank height) are checked beside these and not listed.
    fn ranges(&self) -> Vec<(String, KeyRange)>;
    /// The residual specifications of a scenario (from its chosen sets).
    fn residual_specs(&self, sc: &Scenario) -> Result<Vec<ResidualSpec>>;
    /// Makes the FTC design of a scenario on its nominal analytical model.
    fn design(&self, sc: &Scenario, options: &DesignOptions) -> Result<FtcDesign>;
    /// Completes a thresholds-only design file with the scenario's table (no calibration).
    fn design_with_thresholds(
        &self,
        sc: &Scenario,
        thresholds: flatbed_ftc::ThresholdSet,
        options: &DesignOptions,
    ) -> Result<FtcDesign>;
    /// Runs a scenario with a design, handing its records to `recorder`.
    fn run(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
        recorder: &mut dyn Recorder,
    ) -> Result<RunSummary>;
    /// Runs a scenario with a design (unrecorded) and beside it the same run with
    /// reconfiguration off, forked at the first switch; the second summary is `None` when the
    /// run never switched (it is then also the run without reconfiguration).
    fn run_and_without_reconfiguration(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
    ) -> Result<(RunSummary, Option<RunSummary>)>;
    /// The closed loop of a scenario with a design, to be stepped one tick at a time from
    /// outside (see [`crate::stepper`]).
    fn stepper(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
    ) -> Result<Box<dyn crate::stepper::Stepper>>;
    /// The thesis' experiments on this system, if it has any.
    fn thesis(&self, base: &Scenario) -> Result<Option<crate::experiments::ThesisPlan>>;
    /// The planned motion the thesis shows for this system (car: Figs. 1.3/1.4), if any.
    fn motion_plan(&self, base: &Scenario) -> Result<Option<crate::experiments::MotionPlan>>;
    /// The fault the thesis injects on `target` (for a training run or an experiment).
    fn thesis_fault(&self, sc: &Scenario, target: &str, onset_s: f64) -> Result<FaultSection>;
    /// Tests every subset of NU states and the system's own candidates for flatness, sampling
    /// its operating region.
    fn flatness(
        &self,
        sc: &Scenario,
        settings: &flatbed_ftc::FlatnessSettings,
    ) -> Result<FlatnessTable>;
    /// The structural signature table and isolability of each combination of sets, and the MSO
    /// analysis of the model.
    fn isolability(&self, sc: &Scenario, combinations: &[Vec<String>]) -> Result<IsolabilityStudy>;
}

/// Every built-in system, in the order `flatbed systems` lists them.
pub fn all() -> &'static [SystemBox] {
    static ALL: OnceLock<Vec<SystemBox>> = OnceLock::new();
    ALL.get_or_init(|| {
        vec![
            three_tank::system(),
            quadrotor::system(),
            car::system(),
            ducted_fan::system(),
        ]
    })
}

/// A built-in system by id.
pub fn find(id: &str) -> Option<&'static dyn System> {
    all().iter().find(|s| s.info().id == id).map(|s| s.as_ref())
}

/// A system's description for people (`flatbed systems`): states and inputs with units, sets
/// and what they read, fidelities, residuals and fault hypotheses of its built-in scenario,
/// plant targets, mismatch parameters and the calibration protocol.
pub fn describe(system: &dyn System) -> Result<String> {
    use std::fmt::Write;
    let info = system.info();
    let sc = crate::scenario::builtin(system)?;
    let mut s = String::new();
    let list = |v: &[Signal]| {
        v.iter()
            .map(|x| format!("{} [{}]", x.name, x.unit))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(s, "{} — {}", info.id, info.title);
    let _ = writeln!(s, "  states:  {}", list(&info.states));
    let _ = writeln!(s, "  inputs:  {}", list(&info.inputs));
    for set in &info.sets {
        let reads: Vec<&str> = info
            .states
            .iter()
            .zip(&set.reads)
            .filter(|(_, r)| **r)
            .map(|(x, _)| x.name.as_str())
            .collect();
        let _ = writeln!(
            s,
            "  set {}: outputs in [{}], read {}",
            set.name,
            set.output_units.join(", "),
            reads.join(", ")
        );
    }
    let fid: Vec<String> = info
        .fidelities
        .iter()
        .map(|f| format!("{} ({})", f.name, f.about))
        .collect();
    let _ = writeln!(s, "  fidelities: {}", fid.join("; "));
    let specs = system.residual_specs(&sc)?;
    let sets = sc
        .ftc
        .set_names(&info.set_names())
        .map_err(|e| anyhow::anyhow!("{}: {e}", sc.name))?;
    let res: Vec<String> = specs
        .iter()
        .map(|r| {
            let q = match r.measured {
                Measured::State(k) => info.states[k].name.clone(),
                Measured::Input(l) => info.inputs[l].name.clone(),
            };
            format!("{} = {q} − {q}^{}", r.name, sets[r.set])
        })
        .collect();
    let _ = writeln!(
        s,
        "  residuals (built-in scenario, sets {}): {}",
        sets.join("+"),
        res.join(", ")
    );
    let hyps: Vec<String> = derive_hypotheses(info)
        .iter()
        .map(|h| match h.site {
            FaultSite::Sensor(k) => format!("{} = sensor {}", h.label, info.states[k].name),
            FaultSite::Actuator(l) => format!("{} = actuator {}", h.label, info.inputs[l].name),
            FaultSite::Plant(i) => format!("{} = plant {}", h.label, info.plant_targets[i].name),
        })
        .collect();
    let table = match info.table {
        TableKind::Structural => "structural",
        TableKind::Empirical => "empirical",
    };
    let _ = writeln!(s, "  fault hypotheses ({table} table): {}", hyps.join(", "));
    for p in &info.plant_targets {
        let _ = writeln!(
            s,
            "  plant target {} ({}, {}): {}",
            p.name, p.label, p.fidelity, p.about
        );
    }
    let mm: Vec<String> = info
        .mismatch
        .iter()
        .map(|m| format!("{} = {}", m.name, m.path))
        .collect();
    let _ = writeln!(s, "  mismatch keys: {}", mm.join(", "));
    let cal: Vec<&str> = info.calibration.iter().map(|v| v.name.as_str()).collect();
    let _ = writeln!(s, "  calibration variations: {}", cal.join(", "));
    let _ = writeln!(s, "  value ranges (every number must also be finite):");
    for (key, range) in system.ranges() {
        let _ = writeln!(s, "    {key} ∈ {range}");
    }
    Ok(s)
}
