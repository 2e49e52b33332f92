//! Typed run records: a [`RunHeader`] that says what a run is (system, names, units, residual
//! specs, fault hypotheses with their sites, thresholds, injected faults, scene) and one [`Tick`]
//! per control sample. The closed loop hands them to a [`Recorder`]; the CSV table, the MCAP log
//! and the in-memory [`Records`] the pictures and reports read are recorders, so nothing
//! downstream parses names back out of strings.
//!
//! ```text
//! System ──► closed loop ──► RunHeader + Tick … ──► Recorder: Records | CsvRecorder | McapRecorder | Tee
//! ```

mod csv;
pub mod mcap;
mod mcap_scene;
mod memory;
pub mod quality;
pub mod summary;

pub use csv::{CsvRecorder, read_csv};
pub use mcap::McapRecorder;
pub use memory::{Events, Peaks, Records};

use crate::scenario::{FaultSection, Fidelity};
use crate::scene::SceneSpec;
use anyhow::Result;
use flatbed_ftc::{FaultHypothesis, Isolation, ResidualSpec};
use serde::{Deserialize, Serialize};
use summary::RunSummary;

pub use crate::system_info::{Signal, TargetSite};

/// One injected fault as the run saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InjectedFault {
    /// Where it acts.
    pub site: TargetSite,
    /// The label a correct isolation names (`"Fx1"`).
    pub label: String,
    /// The fault as written in the scenario.
    pub fault: FaultSection,
}

/// What a run is: everything needed to read its ticks without guessing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunHeader {
    /// System id (`"three-tank"`).
    pub system: String,
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Plant fidelity.
    pub fidelity: Fidelity,
    /// Control sample time, s.
    pub dt_s: f64,
    /// Planned duration, s.
    pub duration_s: f64,
    /// States, in model order.
    pub states: Vec<Signal>,
    /// Inputs, in model order.
    pub inputs: Vec<Signal>,
    /// Names of the flat-output sets used, in residual `set` index order.
    pub sets: Vec<String>,
    /// Residual specifications, in output order.
    pub residuals: Vec<ResidualSpec>,
    /// Unit of each raw residual (the measured quantity's).
    pub residual_units: Vec<String>,
    /// Fault hypotheses (signature table rows), with their sites.
    pub hypotheses: Vec<FaultHypothesis>,
    /// Threshold per residual, in the residual's units.
    pub thresholds: Vec<f64>,
    /// Decisions are taken from this time on, s.
    pub decision_start_s: f64,
    /// The injected faults.
    pub faults: Vec<InjectedFault>,
    /// How the system is drawn.
    pub scene: SceneSpec,
}

impl RunHeader {
    /// Index of a state by name.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// The earliest fault onset, s.
    pub fn first_fault_onset_s(&self) -> Option<f64> {
        self.faults
            .iter()
            .map(|f| f.fault.onset_s())
            .reduce(f64::min)
    }

    /// What an isolation mask over the hypotheses names (bit f: hypothesis f).
    pub fn isolation(&self, mask: u64) -> Isolation {
        Isolation::of(
            self.hypotheses
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, h)| h.label.as_str()),
        )
    }

    /// [`Self::isolation`] as written: `"Fx2"`, `"Fx1|Fx3"`, `"none"`.
    pub fn isolated_label(&self, mask: u64) -> String {
        self.isolation(mask).to_string()
    }

    /// Names of the residuals in a bit mask.
    pub fn residual_names(&self, mask: u64) -> Vec<String> {
        self.residuals
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .map(|(_, r)| r.name.clone())
            .collect()
    }
}

/// One control tick, borrowed from the loop (nothing is allocated to build it).
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// Time, s.
    pub t_s: f64,
    /// True state.
    pub x_true: &'a [f64],
    /// Measured state (noise and sensor faults).
    pub y: &'a [f64],
    /// State the controller was given (after reconfiguration).
    pub x_used: &'a [f64],
    /// Reference (flat feedforward) state.
    pub x_ref: &'a [f64],
    /// Commanded inputs.
    pub u_cmd: &'a [f64],
    /// Applied inputs (saturation, actuator faults).
    pub u_applied: &'a [f64],
    /// Feedforward inputs.
    pub u_ff: &'a [f64],
    /// Raw residuals, in their units.
    pub residuals: &'a [f64],
    /// Residuals divided by their thresholds.
    pub normalised: &'a [f64],
    /// Thresholds in force.
    pub thresholds: &'a [f64],
    /// Residuals firing at this tick (bit i: residual i).
    pub fired: u64,
    /// Isolation result so far (bit f: hypothesis f).
    pub isolated: u64,
    /// Whether a reconfiguration is in force.
    pub reconfigured: bool,
}

impl Tick<'_> {
    /// The tick's state and input vectors in column order: true state, measured state, state
    /// used by the controller, reference state (states' units), then commanded, applied and
    /// feedforward inputs (inputs' units). What every tabular writer lays out after `t_s`.
    pub fn vectors(&self) -> [&[f64]; 7] {
        [
            self.x_true,
            self.y,
            self.x_used,
            self.x_ref,
            self.u_cmd,
            self.u_applied,
            self.u_ff,
        ]
    }
}

/// Where a run's records go.
pub trait Recorder {
    /// Called once before the first tick.
    fn start(&mut self, header: &RunHeader) -> Result<()>;
    /// Called once per control tick.
    fn tick(&mut self, tick: &Tick<'_>) -> Result<()>;
    /// Called once at the end, also after a failure of the plant.
    fn finish(&mut self, summary: &RunSummary) -> Result<()>;
}

/// Records nothing (campaign runs, calibration).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoRecorder;

impl Recorder for NoRecorder {
    fn start(&mut self, _: &RunHeader) -> Result<()> {
        Ok(())
    }
    fn tick(&mut self, _: &Tick<'_>) -> Result<()> {
        Ok(())
    }
    fn finish(&mut self, _: &RunSummary) -> Result<()> {
        Ok(())
    }
}

/// Hands every record to each of several recorders, in order.
pub struct Tee<'a>(pub Vec<&'a mut dyn Recorder>);

impl Recorder for Tee<'_> {
    fn start(&mut self, header: &RunHeader) -> Result<()> {
        self.0.iter_mut().try_for_each(|r| r.start(header))
    }
    fn tick(&mut self, tick: &Tick<'_>) -> Result<()> {
        self.0.iter_mut().try_for_each(|r| r.tick(tick))
    }
    fn finish(&mut self, summary: &RunSummary) -> Result<()> {
        self.0.iter_mut().try_for_each(|r| r.finish(summary))
    }
}
