//! Systems: everything that differs between the flat systems the testbed runs, one file each,
//! behind one description ([`FlatSystem`], typed by its state/input/jet sizes), seen by the rest
//! of the testbed through the object-safe [`System`]. A [`Registry`] lists them; nothing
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

mod flat_maps;
mod flat_system;
pub mod plans;
mod reference;
mod registry;
mod report_json;
mod typed;

pub mod car;
pub mod ducted_fan;
pub mod quadrotor;
pub mod three_tank;

pub use crate::system_info::{
    FidelityInfo, MismatchKey, PlantTarget, SetInfo, SystemInfo, Variation, derive_hypotheses,
    derive_residuals, hypothesis_target, scenario_hypotheses,
};
pub use flat_maps::FlatMaps;
pub use flat_system::FlatSystem;
pub use reference::{
    PlannedJets, jets_along_reference, polynomial_jet, polynomial_window, probe_times_over,
    reference_fn, region_around_reference,
};
pub use registry::Registry;
pub use typed::{SystemBox, Typed};

use crate::design::{DesignOptions, FtcDesign};
use crate::record::summary::RunSummary;
use crate::record::{Recorder, Signal};
use crate::scenario::{
    FaultSection, FieldError, KeyRange, Scenario, ScenarioError, SystemCheck, check_ranges,
};
use anyhow::{Context, Result};
use flatbed_ftc::{FaultSite, LqrWeights, Measured, ResidualSpec};
use serde::Serialize;

/// What [`System::run_forked_at_onsets`] gives: the fault-free run's summary (when kept), and
/// per faulty scenario its summary and its twin's, or `None` to run it on its own.
pub type ForkedSummaries = (
    Option<RunSummary>,
    Vec<Option<(RunSummary, Option<RunSummary>)>>,
);

/// The system `flatbed run` uses without a scenario file.
pub const DEFAULT_SYSTEM: &str = "quadrotor";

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
    /// Each fault against each declared disturbance, and what candidate sensors change (`None`:
    /// the system declares no disturbance).
    pub disturbances: Option<flatbed_ftc::DisturbanceReport>,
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
pub const WEIGHT_RANGES: [KeyRange; 3] = [
    KeyRange::closed("controller.q_state", 0.0, 1e15, ""),
    KeyRange::closed("controller.q_integral", 0.0, 1e15, ""),
    KeyRange::positive("controller.r_input", 1e15, ""),
];

/// Checks LQR weights at `controller` (relative to a system's section): `[states, integrators,
/// inputs]` entries (`NX`, `NI`, `NU`), each in its [`WEIGHT_RANGES`] range. A system whose
/// [`FlatSystem::lqr_weights`] gives them has them checked so by the scenario's validation.
pub fn check_weights(w: &LqrWeights, sizes: [usize; 3]) -> Result<(), FieldError> {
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
/// [`FlatSystem`] by [`Typed`]). As a [`SystemCheck`] it knows its own id and checks its part
/// of a scenario (section, fault targets, fidelity, sets).
pub trait System: SystemCheck + Send + Sync {
    /// What the system is.
    fn info(&self) -> &SystemInfo;
    /// Its built-in scenario (TOML text; also shipped as `assets/scenarios/<id>.toml`).
    fn builtin_scenario(&self) -> &'static str;
    /// The documented range of every numeric key its scenarios' validation checks by table
    /// (full key paths, the common keys included): exactly the [`KeyRange`]s
    /// [`check_ranges`] applies. Bounds that depend on other
    /// values (a level under the tank height) are checked beside these and not listed.
    fn ranges(&self) -> Vec<(String, KeyRange)>;
    /// The residual specifications of a scenario (from its chosen sets).
    fn residual_specs(&self, sc: &Scenario) -> Result<Vec<ResidualSpec>>;
    /// Makes the FTC design of a scenario on its nominal analytical model.
    fn design(&self, sc: &Scenario, options: &DesignOptions) -> Result<FtcDesign>;
    /// The stability check of the reconfigurations a scenario's design allows (every sensor a
    /// set stands in for: the loop's delay margin against each method's lag), with the
    /// scenario's `ftc.reconfiguration` resolved; an error with the numbers when the check
    /// refuses it. Part of [`design`](Self::design).
    fn reconfiguration_check(
        &self,
        sc: &Scenario,
    ) -> Result<crate::design::stability::ReconfigurationCheck>;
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
    /// Runs a scenario as [`run`](Self::run) does (the same summary and records) and beside
    /// it its fault-free twin and an oracle switched at the onset, whose numbers complete the
    /// summary's `reconfiguration_quality` (`closed_loop::run_with_references`).
    fn run_with_references(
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
    /// Runs faulty scenarios that differ from `fault_free` only in their faults and names (one
    /// mismatch point and noise seed) as forks of the fault-free run at their onsets
    /// (`closed_loop::run_forked_at_onsets`, unrecorded); each flag asks for the run's twin
    /// without reconfiguration, as [`run_and_without_reconfiguration`](Self::run_and_without_reconfiguration)
    /// gives it. The fault-free summary comes first when `keep_fault_free`. A row is `None`
    /// when it cannot be forked (a plant fault, an onset at t ≤ 0, a switch before its onset):
    /// run it on its own. Each summary equals its run made from t = 0, bit for bit.
    fn run_forked_at_onsets(
        &self,
        fault_free: &Scenario,
        keep_fault_free: bool,
        faulty: &[(Scenario, bool)],
        design: &FtcDesign,
    ) -> Result<ForkedSummaries>;
    /// The closed loop of a scenario with a design, to be stepped one tick at a time from
    /// outside (see [`crate::stepper`]).
    fn stepper(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
    ) -> Result<Box<dyn crate::stepper::Stepper>>;
    /// The thesis' experiments on this system, if it has any.
    fn thesis(&self, base: &Scenario) -> Result<Option<plans::ThesisPlan>>;
    /// The planned motion the thesis shows for this system (car: Figs. 1.3/1.4), if any.
    fn motion_plan(&self, base: &Scenario) -> Result<Option<plans::MotionPlan>>;
    /// The fault the thesis injects on `target` (for a training run or an experiment).
    fn thesis_fault(&self, sc: &Scenario, target: &str, onset_s: f64) -> Result<FaultSection>;
    /// Tests every subset of NU states and the system's own candidates for flatness, sampling
    /// its operating region.
    fn flatness(
        &self,
        sc: &Scenario,
        settings: &flatbed_ftc::FlatnessSettings,
    ) -> Result<FlatnessTable>;
    /// The forward and reverse maps of every flat-output set (analytical reverse maps), in the
    /// system's set order, with the scenario's nominal model parameters.
    fn flat_maps(&self, sc: &Scenario) -> Result<Vec<Box<dyn FlatMaps>>>;
    /// The structural signature table and isolability of each combination of sets, and the MSO
    /// analysis of the model.
    fn isolability(&self, sc: &Scenario, combinations: &[Vec<String>]) -> Result<IsolabilityStudy>;
}

/// The built-in system a scenario is for (as [`Registry::builtin`] resolves it): for tests,
/// benchmarks and examples about the built-ins; the library's drivers take a registry.
pub fn builtin_of(sc: &Scenario) -> Result<&'static dyn System, ScenarioError> {
    Registry::builtin_ref().system_of(sc)
}

/// A built-in system by id (as [`Registry::builtin`] finds it).
pub fn builtin(id: &str) -> Option<&'static dyn System> {
    Registry::builtin_ref().find(id)
}

/// A system's built-in scenario (its [`System::builtin_scenario`] text, parsed and checked by the
/// system itself).
pub fn scenario_of(system: &dyn System) -> Result<Scenario, ScenarioError> {
    let origin = format!("built-in assets/scenarios/{}.toml", system.info().id);
    Scenario::from_toml(system.builtin_scenario(), &origin, system)
}

/// A system's description for people (`flatbed systems`): states and inputs with units, sets
/// and what they read, fidelities, residuals and fault hypotheses of its built-in scenario,
/// plant targets, disturbance channels and candidate sensors, mismatch parameters and the
/// calibration protocol.
pub fn describe(system: &dyn System) -> Result<String> {
    use std::fmt::Write;
    let info = system.info();
    let sc = scenario_of(system)?;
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
        let reads = set.states_read(&info.states);
        let _ = writeln!(
            s,
            "  set {} = {}: outputs in [{}], read {}",
            set.name,
            set.outputs,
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
        .with_context(|| sc.name.to_string())?;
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
    let _ = writeln!(
        s,
        "  fault hypotheses ({} table): {}",
        info.table,
        hyps.join(", ")
    );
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
    for d in &info.disturbances {
        let frame = if d.frame.is_empty() {
            String::new()
        } else {
            format!(", {} frame", d.frame)
        };
        let _ = writeln!(
            s,
            "  disturbance {} [{}{frame}]: {}",
            d.name, d.unit, d.about
        );
    }
    for c in &info.candidate_sensors {
        let outs: Vec<String> = c
            .outputs
            .iter()
            .zip(&c.units)
            .map(|(o, u)| format!("{o} [{u}]"))
            .collect();
        let _ = writeln!(
            s,
            "  candidate sensor {}: {} ({})",
            c.name,
            c.about,
            outs.join(", ")
        );
    }
    let cal: Vec<&str> = info.calibration.iter().map(|v| v.name.as_str()).collect();
    let _ = writeln!(s, "  calibration variations: {}", cal.join(", "));
    let _ = writeln!(s, "  value ranges (every number must also be finite):");
    for (key, range) in system.ranges() {
        let _ = writeln!(s, "    {key} ∈ {range}");
    }
    Ok(s)
}
