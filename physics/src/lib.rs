//! # flatbed-physics
//!
//! The simulated world of flatbed: plants at two fidelities (the analytical models of
//! `flatbed-ftc`, integrated with RK4, and higher-fidelity plants beneath them), sensor and
//! actuator chains with seeded white noise, saturation and injected faults (step, ramp, drift,
//! stuck-at, intermittent; see [`faults`]), and the typed ways a simulation can fail. Every plant
//! exposes its state in the analytical model's coordinates.
//!
//! Frames and units: SI; the world frame has z up.
//!
//! ```
//! use flatbed_ftc::models::three_tank::{ThreeTank, ThreeTankParams};
//! use flatbed_physics::{AnalyticalPlant, Plant};
//!
//! let p = ThreeTankParams::default();
//! let ss = p.steady_state_alpha(0.5, 0.4).unwrap();
//! let mut plant = AnalyticalPlant::new(ThreeTank(p), ss.x, 0.1);
//! for _ in 0..100 {
//!     plant.step(&ss.u, 1.0).unwrap();
//! }
//! // Matched pumps hold the levels (Torricelli steady state).
//! assert!((plant.state() - ss.x).amax() < 1e-9);
//! ```

pub mod analytical;
pub mod failure;
pub mod faults;
pub mod fluid_tanks;
pub mod invalid_param;
pub mod io_chain;
pub mod plant;
pub mod rapier_quad;

pub use analytical::AnalyticalPlant;
pub use failure::PlantFailure;
pub use faults::{FaultKind, FaultProfile, FaultProfileError, FaultShape, FaultValue};
pub use fluid_tanks::{FluidColumnTanks, FluidTanksParams};
pub use invalid_param::InvalidParam;
pub use io_chain::{ActuatorChain, SensorChain, WhiteNoise};
pub use plant::{Plant, PlantReport};
pub use rapier_quad::{RapierQuadParams, RapierQuadrotor, RotorLoss};
