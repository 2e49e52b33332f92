//! flatbed: a headless, physics-backed testbed for flatness-based active
//! fault-tolerant control (FTC) of a quadrotor and a three-tank process.
//!
//! Modules:
//! * [`mcap_log`]: MCAP logging of a run (Foxglove-readable JSON messages,
//!   simulation-time stamps, metadata, `inspect`).

pub mod mcap_log;
