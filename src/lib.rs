//! # flatbed
//!
//! The testbed around the FTC layer, as a library: flat systems described once
//! ([`systems::FlatSystem`], listed by [`systems::all`]), scenario files, the FTC design
//! ([`design::FtcDesign`]), the closed loop with typed records ([`record`]), run summaries, the
//! thesis' experiments, campaigns and the outputs people look at. The CLI (`flatbed`) is a thin
//! layer over it; a user's own system runs through the same calls (`examples/custom_system.rs`).
//!
//! ```no_run
//! use flatbed::design::DesignOptions;
//! use flatbed::record::Records;
//! use flatbed::systems;
//! # fn main() -> anyhow::Result<()> {
//! let system = systems::find("three-tank").expect("built in");
//! let sc = flatbed::scenario::builtin(system)?;
//! let design = system.design(&sc, &DesignOptions::default())?; // thesis threshold protocol
//! let mut records = Records::default();
//! let summary = system.run(&sc, &design, &mut records)?;
//! println!("{}: isolated {} after {} ticks", summary.exit, summary.isolated, records.rows());
//! # Ok(())
//! # }
//! ```

pub mod artifacts;
pub mod calibration;
pub mod campaign;
pub mod closed_loop;
pub mod design;
pub mod error_text;
pub mod experiments;
pub mod limits;
pub mod mcap_log;
pub mod output;
pub mod record;
pub mod run_dir;
pub mod runner;
pub mod scenario;
pub mod scene;
pub mod stepper;
pub mod summary;
pub mod systems;
pub mod toml_path;
