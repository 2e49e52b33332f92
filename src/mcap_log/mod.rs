//! MCAP logging of a flatbed run, readable by Foxglove.
//!
//! One [`McapLogger`] per run writes into zstd-compressed chunks. Every message is stamped
//! with **simulation time** in nanoseconds since the run start (log time = publish time,
//! sequence numbers per channel); no wall clock is read, so the same run gives the same bytes.
//!
//! * Foxglove well-known messages (`FrameTransform`, `SceneUpdate`, `Log`, …) are the
//!   Foxglove SDK's types (`foxglove::messages`), protobuf-encoded with the SDK's schemas; add
//!   their channels with [`McapLogger::add_encoded_channel`] and write them with
//!   [`McapLogger::log_encoded`].
//! * Flat records (named f64/i64/bool/string fields, plottable in Foxglove's Plot panel) are
//!   JSON with a JSON schema from [`schema`]: [`McapLogger::add_flat_record_channel`] and any
//!   `Serialize` struct or map with exactly those fields.
//! * Metadata records (scenario, seed, version, thresholds) use [`McapLogger::add_metadata`].
//! * The file is written as `<name>.tmp` and renamed by [`McapLogger::finish`];
//!   [`McapLogger::finish_with_status`] first logs the exit status (and an ERROR log line if
//!   the run failed).
//! * [`inspect`] summarises a file; its report implements `Display`.
//!
//! Frames and units: world frame z up, metres, quaternions (x, y, z, w).
//!
//! ```
//! use flatbed::mcap_log::{ExitStatus, FlatField, McapLogger, inspect, timestamp};
//! use foxglove::messages::{FrameTransform, Quaternion, Vector3};
//! use std::collections::BTreeMap;
//!
//! # fn main() -> Result<(), flatbed::mcap_log::LogError> {
//! let path = std::env::temp_dir().join(format!("flatbed-doc-{}.mcap", std::process::id()));
//! let mut log = McapLogger::create(&path)?;
//! let tf = log.add_encoded_channel::<FrameTransform>("/tf")?;
//! let state = log.add_flat_record_channel(
//!     "/state/true",
//!     "flatbed.QuadState",
//!     &[FlatField::f64("z", "altitude, m, world frame (z up)")],
//! )?;
//! log.add_metadata("run", BTreeMap::from([("seed".to_owned(), "42".to_owned())]))?;
//! for k in 0..10u64 {
//!     let t_ns = k * 10_000_000; // 100 Hz
//!     let z = 0.1 * k as f64;
//!     log.log(state, t_ns, &BTreeMap::from([("z", z)]))?;
//!     log.log_encoded(tf, t_ns, &FrameTransform {
//!         timestamp: Some(timestamp(t_ns)),
//!         parent_frame_id: "world".into(),
//!         child_frame_id: "base_link".into(),
//!         translation: Some(Vector3 { x: 0.0, y: 0.0, z }),
//!         rotation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
//!     })?;
//! }
//! let exit = ExitStatus { status: "completed".into(), success: true, t: 0.09, detail: String::new() };
//! let path = log.finish_with_status(&exit)?;
//! let report = inspect(&path)?;
//! assert_eq!(report.topic("/tf").map(|t| t.message_count), Some(10));
//! assert_eq!(report.topic("/tf").map(|t| t.message_encoding.as_str()), Some("protobuf"));
//! println!("{report}");
//! # std::fs::remove_file(&path).ok();
//! # Ok(())
//! # }
//! ```

mod error;
mod inspect;
mod logger;
pub mod schema;

pub use ::foxglove::messages::log::Level as LogLevel;
pub use error::LogError;
pub use inspect::{InspectReport, MetadataRecord, TopicInfo, inspect};
pub use logger::{
    ChannelId, ChunkCompression, EXIT_STATUS_SCHEMA, EXIT_STATUS_TOPIC, ExitStatus, LOG_TOPIC,
    LoggerOptions, McapLogger, PROFILE, seconds_to_nanos, temp_path_for, timestamp,
};
pub use schema::{FieldKind, FlatField, flat_record_schema};
