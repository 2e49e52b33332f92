//! The plant role: something that advances a true state under actuator commands.

use crate::failure::PlantFailure;
use dyn_clone::DynClone;
use nalgebra::SVector;
use serde::Serialize;

/// A simulated process with `NX` states and `NU` inputs, expressed in the coordinates of the
/// analytical model the FTC layer is designed on (so every fidelity exposes the same state).
/// A plant is `Clone` (also boxed), so a run can be forked at any tick and both copies go on
/// exactly as the original would.
pub trait Plant<const NX: usize, const NU: usize>: Send + DynClone {
    /// Advances the plant by `dt_s` seconds with the actuator values `u` (already through the
    /// actuator chain: saturated, faults applied), in the model's input units.
    fn step(&mut self, u: &SVector<f64, NU>, dt_s: f64) -> Result<(), PlantFailure>;
    /// The true state, in the analytical model's coordinates and units.
    fn state(&self) -> SVector<f64, NX>;
    /// What the vehicle's sensors see before noise and faults: the true state by default; a
    /// plant with its own sensors (e.g. a range finder for the height) substitutes their
    /// readings.
    fn sensed_state(&self) -> SVector<f64, NX> {
        self.state()
    }
    /// Simulation time, s.
    fn time_s(&self) -> f64;
    /// Effects of this fidelity worth reporting in a run summary (e.g. overflowed volume).
    fn report(&self) -> PlantReport {
        PlantReport::default()
    }
}

impl<const NX: usize, const NU: usize> Clone for Box<dyn Plant<NX, NU>> {
    fn clone(&self) -> Self {
        dyn_clone::clone_box(&**self)
    }
}

/// Extra, fidelity-specific facts about a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PlantReport {
    /// Named quantities with their units in the name (e.g. `"overflow_volume_m3"`).
    pub quantities: Vec<(String, f64)>,
}
