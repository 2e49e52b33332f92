//! The thesis' experiments as data, described by each system ([`System::thesis`](super::System::thesis),
//! [`System::motion_plan`](super::System::motion_plan)) and run by the driver in
//! `experiments` (`flatbed reproduce`).

use crate::design::DesignOptions;
use crate::scenario::{FaultSection, Scenario};
use flatbed_ftc::ReconfigMethod;
use serde::Serialize;

/// The thesis' experiments of one system: one stage per FTC design (e.g. cases A and B).
#[derive(Debug, Clone)]
pub struct ThesisPlan {
    /// The stages, in output order.
    pub designs: Vec<DesignStage>,
}

/// The experiments run with one FTC design.
#[derive(Debug, Clone)]
pub struct DesignStage {
    /// Name of the design in the thresholds list (`case-a`, `quadrotor`).
    pub name: String,
    /// The scenario the design is made on and the experiments start from.
    pub scenario: Scenario,
    /// Design options (noise seeds of the calibration and of the table training).
    pub options: DesignOptions,
    /// Signature experiments.
    pub signature: Vec<SignatureExperiment>,
    /// Reconfiguration comparisons.
    pub reconfiguration: Vec<ReconfigExperiment>,
    /// Strategy choices.
    pub strategy: Vec<StrategyExperiment>,
    /// Reconfiguration method reported as "with" when its run completes.
    pub preferred: ReconfigMethod,
    /// The other method, run too (and reported as "with" if the preferred one fails).
    pub other: ReconfigMethod,
}

/// One signature table: every fault row injected alone, reconfiguration off.
#[derive(Debug, Clone)]
pub struct SignatureExperiment {
    /// `three-tank/case-a/additive`, …
    pub id: String,
    /// One fault per row.
    pub rows: Vec<FaultSection>,
    /// Report the size estimate as a fraction (multiplicative faults).
    pub relative_size: bool,
}

/// What a reconfiguration comparison measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReconfigMetric {
    /// Final |true − reference| of one state.
    FinalAbsError {
        /// The state.
        state: usize,
    },
    /// RMS of the position error after the onset.
    PositionRms,
    /// Final distance between the true and the reference point of `states` (a vehicle's
    /// position: √Σ final (true − reference)²), in the first state's unit.
    FinalDistance {
        /// The position states.
        states: &'static [usize],
    },
}

/// One reconfiguration comparison: the fault without reconfiguration and with both methods.
#[derive(Debug, Clone)]
pub struct ReconfigExperiment {
    /// `three-tank/case-a/additive/Fx2`, …
    pub id: String,
    /// The fault.
    pub fault: FaultSection,
    /// What is compared.
    pub metric: ReconfigMetric,
    /// States drawn in the comparison chart.
    pub compared: Vec<usize>,
    /// Draw them as errors (true − reference) rather than values.
    pub as_error: bool,
}

/// One strategy choice from the estimated amplitude (thesis Table 3.2).
#[derive(Debug, Clone)]
pub struct StrategyExperiment {
    /// Fault label (`Fx5`).
    pub label: String,
    /// The fault.
    pub fault: FaultSection,
    /// Its amplitude, degrees.
    pub amplitude_deg: f64,
    /// The band [passive below, restructure above], degrees.
    pub band_deg: [f64; 2],
}

/// A planned motion (thesis Figs. 1.3/1.4): the reference's states and inputs, from the first
/// flat-output set's reverse map along the planned flat outputs, sampled in time.
#[derive(Debug, Clone, Serialize)]
pub struct MotionPlan {
    /// `car/motion-plan`.
    pub id: String,
    /// What was planned, for people.
    pub about: String,
    /// The states' then the inputs' names.
    pub names: Vec<String>,
    /// Their units.
    pub units: Vec<String>,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Per sample, the states then the inputs, in `units`.
    pub values: Vec<Vec<f64>>,
}
