//! # flatbed
//!
//! The testbed around the FTC layer: scenario files, the closed loop, run summaries, the
//! thesis reproduction. The CLI (`flatbed`) is a thin layer over this library.
//!
//! ```no_run
//! use flatbed::scenario::{Scenario, THREE_TANK_TOML};
//! let sc = Scenario::from_toml(THREE_TANK_TOML, "built-in three-tank").unwrap();
//! let th = flatbed::three_tank::calibrate(&sc, 1).unwrap();
//! let table = flatbed::three_tank::structural_table(&sc, sc.ftc.case).unwrap();
//! let out = flatbed::three_tank::simulate(&sc, Some(&th.values), &table, true).unwrap();
//! println!("isolated: {}", out.ftc.table().label(out.ftc.isolated()));
//! ```

pub mod artifacts;
pub mod calibration;
pub mod campaign;
pub mod closed_loop;
pub mod mcap_log;
pub mod output;
pub mod quadrotor;
pub mod reproduce;
pub mod runner;
pub mod scenario;
pub mod summary;
pub mod three_tank;
