//! Residuals (parity equations, thesis eq. 2.31–2.34): a measured state or input minus the same
//! quantity computed by one flat-output set from the measured flat outputs' derivative estimates.

use serde::{Deserialize, Serialize};

/// The measured quantity that a residual compares with its flat estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measured {
    /// State `k` (a sensor).
    State(usize),
    /// Input `l` (the commanded value the FTC layer knows).
    Input(usize),
}

/// One residual: `measured − flat estimate of it by set `set``.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResidualSpec {
    /// Name, as in the thesis (`"r1x_alpha"`).
    pub name: String,
    /// Index of the flat-output set that computes the estimate.
    pub set: usize,
    /// What is measured.
    pub measured: Measured,
}

impl ResidualSpec {
    /// The residual `name` of `measured` against its estimate from set number `set`.
    pub fn new(name: &str, set: usize, measured: Measured) -> Self {
        Self {
            name: name.to_string(),
            set,
            measured,
        }
    }
}

/// A fault the isolation stage can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultSite {
    /// The sensor of state `k`.
    Sensor(usize),
    /// The actuator of input `l`.
    Actuator(usize),
    /// Something inside the plant that is neither a sensor nor an actuator of the model (e.g.
    /// rotor `i` of a rigid-body quadrotor whose model's inputs are thrust and torques), numbered
    /// by the system. No flat map reads it, so its signature can only be learned; no fault size
    /// is estimated and nothing is reconfigured for it.
    Plant(usize),
}

/// A named fault hypothesis (`"Fx2"` for the sensor of state 2).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaultHypothesis {
    /// Label used in tables (`"Fx1"`, `"Fu2"`).
    pub label: String,
    /// What is faulty.
    pub site: FaultSite,
}
