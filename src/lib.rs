//! # flatbed
//!
//! The testbed around the FTC layer, as a library: flat systems described once
//! ([`systems::FlatSystem`], listed by a [`systems::Registry`]), scenario files, the FTC design
//! ([`design::FtcDesign`]), the closed loop with typed records ([`record`]), run summaries, the
//! thesis' experiments, campaigns and the outputs people look at. The CLI (`flatbed`) is a thin
//! layer over it ([`cli::main_with`]); a user's own system runs through the same calls and
//! commands (`examples/custom_system.rs`).
//!
//! ```no_run
//! use flatbed::design::DesignOptions;
//! use flatbed::record::Records;
//! use flatbed::systems;
//! # fn main() -> anyhow::Result<()> {
//! let system = systems::builtin("three-tank").expect("built in");
//! let sc = systems::scenario_of(system)?;
//! let design = system.design(&sc, &DesignOptions::default())?; // thesis threshold protocol
//! let mut records = Records::default();
//! let summary = system.run(&sc, &design, &mut records)?;
//! println!("{}: isolated {} after {} ticks", summary.exit, summary.isolated, records.rows());
//! # Ok(())
//! # }
//! ```

pub mod artifacts;
pub mod campaign;
pub mod cli;
pub mod closed_loop;
pub mod design;
pub mod error_text;
pub mod experiments;
pub mod limits;
pub mod mcap_log;
pub mod output;
pub mod prelude;
pub mod record;
pub mod runner;
pub mod scenario;
pub mod scene;
pub mod seeds;
pub mod stepper;
pub mod system_info;
pub mod systems;
pub mod toml_path;

pub use design::calibration;
/// The FTC layer (models, flat sets, residuals, decision, isolation, reconfiguration).
pub use flatbed_ftc as ftc;
/// The plants (analytical, Rapier, fluid columns), sensor and actuator chains, faults.
pub use flatbed_physics as physics;
pub use nalgebra;
pub use num_dual;
pub use record::summary;
