//! [`McapLogger`]: one MCAP file per run, messages (JSON flat records, Foxglove SDK types in
//! protobuf) stamped with simulation time.

use super::error::LogError;
use super::schema::{
    FlatField, FlatSchemaProblem, JSON_MESSAGE_ENCODING, JSON_SCHEMA_ENCODING, flat_record_schema,
};
use foxglove::Encode;
use foxglove::messages::{Log, Timestamp, log::Level as LogLevel};
use mcap::records::{MessageHeader, Metadata};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Default topic of the `foxglove.Log` channel created by [`McapLogger::finish_with_status`].
pub const LOG_TOPIC: &str = "/log";
/// Topic of the exit status written by [`McapLogger::finish_with_status`].
pub const EXIT_STATUS_TOPIC: &str = "/exit_status";
/// Schema name of the exit status record.
pub const EXIT_STATUS_SCHEMA: &str = "flatbed.ExitStatus";
/// Profile written to the MCAP header (empty: no ROS profile).
pub const PROFILE: &str = "";

/// Handle of a channel added to an [`McapLogger`]; only valid for that logger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChannelId(usize);

impl ChannelId {
    /// Index of the channel in the order channels were added.
    pub fn index(self) -> usize {
        self.0
    }
}

/// Chunk compression of the MCAP file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ChunkCompression {
    /// zstd (the default): smallest files.
    #[default]
    Zstd,
    /// lz4: faster, larger.
    Lz4,
    /// No compression.
    None,
}

/// Options for [`McapLogger::create_with`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LoggerOptions {
    /// Chunk compression. Default: [`ChunkCompression::Zstd`].
    pub compression: ChunkCompression,
    /// Uncompressed chunk size in bytes before a chunk is closed. Default: 1 MiB.
    pub chunk_size: u64,
}

impl Default for LoggerOptions {
    fn default() -> Self {
        Self {
            compression: ChunkCompression::Zstd,
            chunk_size: 1024 * 1024,
        }
    }
}

/// How a run ended, written as the last message of the log on [`EXIT_STATUS_TOPIC`].
///
/// Flat, so Foxglove's Plot and Raw Messages panels show it directly.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ExitStatus {
    /// Short status name, e.g. `completed`, `diverged`, `crashed`.
    pub status: String,
    /// Whether the run ended as planned.
    pub success: bool,
    /// Simulation time at which the run ended, s.
    pub t: f64,
    /// Human-readable detail with the numbers, e.g. `|x| = 12.3 m > 10 m`.
    pub detail: String,
}

impl ExitStatus {
    /// The flat field list of the exit status record (matches the struct).
    pub fn fields() -> Vec<FlatField> {
        vec![
            FlatField::string(
                "status",
                "short status name, e.g. completed, diverged, crashed",
            ),
            FlatField::bool("success", "whether the run ended as planned"),
            FlatField::f64("t", "simulation time at which the run ended, s"),
            FlatField::string("detail", "human-readable detail with the numbers"),
        ]
    }
}

struct ChannelState {
    mcap_id: u16,
    topic: String,
    next_sequence: u32,
    last_log_time_ns: Option<u64>,
}

/// Writes one MCAP file of JSON flat records and Foxglove SDK messages, stamped with
/// **simulation time**.
///
/// The file is written to `<final name>.tmp` and renamed to its final name by
/// [`finish`](Self::finish), so a file with the final name is always complete.
/// Nothing reads the wall clock: the same messages give the same bytes.
///
/// Call `finish` (or [`finish_with_status`](Self::finish_with_status))
/// explicitly. A logger that is dropped unfinished leaves a `.tmp` file that
/// the MCAP writer tried to close, with any error lost.
pub struct McapLogger {
    writer: mcap::Writer<BufWriter<File>>,
    final_path: PathBuf,
    temp_path: PathBuf,
    channels: Vec<ChannelState>,
    topics: HashMap<String, ChannelId>,
    /// Reused JSON buffer, so logging does not allocate once warmed up.
    scratch: Vec<u8>,
    last_log_time_ns: u64,
}

/// The temporary name used while writing `path`: `path` with `.tmp` appended.
pub fn temp_path_for(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

impl McapLogger {
    /// Starts a log that will be named `path` once finished, with default options
    /// (zstd chunks).
    pub fn create(path: &Path) -> Result<Self, LogError> {
        Self::create_with(path, &LoggerOptions::default())
    }

    /// Starts a log that will be named `path` once finished.
    pub fn create_with(path: &Path, options: &LoggerOptions) -> Result<Self, LogError> {
        let temp_path = temp_path_for(path);
        let file = File::create(&temp_path).map_err(|source| LogError::Create {
            path: temp_path.clone(),
            source,
        })?;
        let compression = match options.compression {
            ChunkCompression::Zstd => Some(mcap::Compression::Zstd),
            ChunkCompression::Lz4 => Some(mcap::Compression::Lz4),
            ChunkCompression::None => None,
        };
        let writer = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(options.chunk_size))
            .profile(PROFILE)
            .library(format!(
                "flatbed {}; {}",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .create(BufWriter::new(file))
            .map_err(|source| LogError::Start {
                path: temp_path.clone(),
                source,
            })?;
        Ok(Self {
            writer,
            final_path: path.to_owned(),
            temp_path,
            channels: Vec::new(),
            topics: HashMap::new(),
            scratch: Vec::with_capacity(4096),
            last_log_time_ns: 0,
        })
    }

    /// The name the file gets once finished.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// The name the file is written under until finished.
    pub fn temp_path(&self) -> &Path {
        &self.temp_path
    }

    /// Adds a JSON channel on `topic` whose messages follow the JSON schema
    /// `schema_json` named `schema_name`. Schemas with the same name and text
    /// are stored once.
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_json: &str,
    ) -> Result<ChannelId, LogError> {
        if let Err(source) = serde_json::from_str::<serde::de::IgnoredAny>(schema_json) {
            return Err(LogError::SchemaJson {
                topic: topic.to_owned(),
                schema_name: schema_name.to_owned(),
                source,
            });
        }
        self.add_channel_with(
            topic,
            schema_name,
            JSON_SCHEMA_ENCODING,
            schema_json.as_bytes(),
            JSON_MESSAGE_ENCODING,
        )
    }

    /// Adds a channel for a message type of the Foxglove SDK (a well-known schema such as
    /// `foxglove.SceneUpdate`, protobuf-encoded), e.g.
    /// `add_encoded_channel::<FrameTransform>("/tf")`. The schema is the SDK's.
    pub fn add_encoded_channel<M: Encode>(&mut self, topic: &str) -> Result<ChannelId, LogError> {
        let schema = M::get_schema().ok_or_else(|| LogError::NoSchema {
            topic: topic.to_owned(),
        })?;
        self.add_channel_with(
            topic,
            &schema.name,
            &schema.encoding,
            &schema.data,
            &M::get_message_encoding(),
        )
    }

    fn add_channel_with(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema_data: &[u8],
        message_encoding: &str,
    ) -> Result<ChannelId, LogError> {
        if self.topics.contains_key(topic) {
            return Err(LogError::DuplicateTopic {
                path: self.temp_path.clone(),
                topic: topic.to_owned(),
            });
        }
        let schema_id = self
            .writer
            .add_schema(schema_name, schema_encoding, schema_data)
            .map_err(|source| LogError::Schema {
                path: self.temp_path.clone(),
                topic: topic.to_owned(),
                schema_name: schema_name.to_owned(),
                source,
            })?;
        let mcap_id = self
            .writer
            .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())
            .map_err(|source| LogError::Channel {
                path: self.temp_path.clone(),
                topic: topic.to_owned(),
                source,
            })?;
        let id = ChannelId(self.channels.len());
        self.channels.push(ChannelState {
            mcap_id,
            topic: topic.to_owned(),
            next_sequence: 0,
            last_log_time_ns: None,
        });
        self.topics.insert(topic.to_owned(), id);
        Ok(id)
    }

    /// Adds a channel of flat records: JSON objects with exactly `fields`
    /// (f64/i64/bool/string), which Foxglove's Plot panel can plot by name.
    pub fn add_flat_record_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        fields: &[FlatField],
    ) -> Result<ChannelId, LogError> {
        let schema = flat_record_schema(schema_name, fields).map_err(|p| match p {
            FlatSchemaProblem::EmptyName { index } => LogError::EmptyFieldName {
                topic: topic.to_owned(),
                schema_name: schema_name.to_owned(),
                index,
            },
            FlatSchemaProblem::DuplicateName(field) => LogError::DuplicateFieldName {
                topic: topic.to_owned(),
                schema_name: schema_name.to_owned(),
                field,
            },
        })?;
        self.add_json_channel(topic, schema_name, &schema.to_string())
    }

    /// The channel on `topic`, if one was added.
    pub fn channel(&self, topic: &str) -> Option<ChannelId> {
        self.topics.get(topic).copied()
    }

    /// Writes `message` as JSON on `channel` at simulation time `log_time_ns`
    /// (ns since the run start; also used as publish time). Sequence numbers
    /// count from 0 per channel. Log times on one channel must not decrease.
    pub fn log<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let sequence = self.check_time(channel, log_time_ns)?;
        self.scratch.clear();
        if let Err(source) = serde_json::to_writer(&mut self.scratch, message) {
            return Err(LogError::Serialize {
                topic: self.channels[channel.0].topic.clone(),
                sequence,
                log_time_ns,
                source,
            });
        }
        self.write_scratch(channel, log_time_ns)
    }

    /// Writes a message of a Foxglove SDK type (see
    /// [`add_encoded_channel`](Self::add_encoded_channel)) on `channel` at simulation time
    /// `log_time_ns`, as [`log`](Self::log) does for JSON.
    pub fn log_encoded<M: Encode>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        message: &M,
    ) -> Result<(), LogError> {
        let sequence = self.check_time(channel, log_time_ns)?;
        self.scratch.clear();
        if let Some(n) = message.encoded_len() {
            self.scratch.reserve(n);
        }
        if let Err(e) = message.encode(&mut self.scratch) {
            return Err(LogError::Encode {
                topic: self.channels[channel.0].topic.clone(),
                sequence,
                log_time_ns,
                message: e.to_string(),
            });
        }
        self.write_scratch(channel, log_time_ns)
    }

    /// The next sequence number of `channel`, if `log_time_ns` may be written there.
    fn check_time(&self, channel: ChannelId, log_time_ns: u64) -> Result<u32, LogError> {
        let Some(state) = self.channels.get(channel.0) else {
            return Err(LogError::UnknownChannel {
                path: self.temp_path.clone(),
                channel: channel.0,
                channel_count: self.channels.len(),
            });
        };
        if let Some(previous_ns) = state.last_log_time_ns
            && log_time_ns < previous_ns
        {
            return Err(LogError::TimeWentBackwards {
                topic: state.topic.clone(),
                previous_ns,
                log_time_ns,
            });
        }
        Ok(state.next_sequence)
    }

    /// Writes the encoded message in `scratch` on a channel [`check_time`](Self::check_time)
    /// accepted.
    fn write_scratch(&mut self, channel: ChannelId, log_time_ns: u64) -> Result<(), LogError> {
        let state = &mut self.channels[channel.0];
        let sequence = state.next_sequence;
        let header = MessageHeader {
            channel_id: state.mcap_id,
            sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, &self.scratch)
            .map_err(|source| LogError::Write {
                path: self.temp_path.clone(),
                topic: state.topic.clone(),
                sequence,
                log_time_ns,
                source,
            })?;
        state.next_sequence = sequence.wrapping_add(1);
        state.last_log_time_ns = Some(log_time_ns);
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        Ok(())
    }

    /// The latest log time written so far on any channel, ns (0 before any message).
    pub fn last_log_time_ns(&self) -> u64 {
        self.last_log_time_ns
    }

    /// Writes a metadata record `name` (e.g. `scenario`, `seed`, `thresholds`).
    pub fn add_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        let record = Metadata {
            name: name.to_owned(),
            metadata: entries,
        };
        self.writer
            .write_metadata(&record)
            .map_err(|source| LogError::Metadata {
                path: self.temp_path.clone(),
                name: name.to_owned(),
                source,
            })
    }

    /// Writes a `foxglove.Log` message on [`LOG_TOPIC`] (creating the channel
    /// on first use) with `name = "flatbed"`.
    pub fn log_text(
        &mut self,
        log_time_ns: u64,
        level: LogLevel,
        message: &str,
    ) -> Result<(), LogError> {
        let channel = match self.channel(LOG_TOPIC) {
            Some(c) => c,
            None => self.add_encoded_channel::<Log>(LOG_TOPIC)?,
        };
        let log = Log {
            timestamp: Some(timestamp(log_time_ns)),
            level: level as i32,
            message: message.to_owned(),
            name: "flatbed".to_owned(),
            file: String::new(),
            line: 0,
        };
        self.log_encoded(channel, log_time_ns, &log)
    }

    /// Ends the log with its exit status, then [`finish`](Self::finish)es it.
    ///
    /// If `status.success` is false, first writes a `foxglove.Log` ERROR
    /// message `"<status>: <detail>"` on [`LOG_TOPIC`]. Then writes `status` on
    /// [`EXIT_STATUS_TOPIC`], the last message of the file. Both are stamped
    /// with `max(status.t, latest log time)` so they come last in time too.
    pub fn finish_with_status(mut self, status: &ExitStatus) -> Result<PathBuf, LogError> {
        let t_ns = seconds_to_nanos(status.t).max(self.last_log_time_ns);
        if !status.success {
            let text = format!("{}: {}", status.status, status.detail);
            self.log_text(t_ns, LogLevel::Error, &text)?;
        }
        let channel = match self.channel(EXIT_STATUS_TOPIC) {
            Some(c) => c,
            None => self.add_flat_record_channel(
                EXIT_STATUS_TOPIC,
                EXIT_STATUS_SCHEMA,
                &ExitStatus::fields(),
            )?,
        };
        self.log(channel, t_ns, status)?;
        self.finish()
    }

    /// Finishes the MCAP file (summary, footer), flushes and syncs it, and
    /// renames it from the temporary to the final name, which it returns.
    pub fn finish(mut self) -> Result<PathBuf, LogError> {
        self.writer.finish().map_err(|source| LogError::Finish {
            path: self.temp_path.clone(),
            source,
        })?;
        let file = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|e| LogError::Flush {
                path: self.temp_path.clone(),
                source: e.into_error(),
            })?;
        file.sync_all().map_err(|source| LogError::Flush {
            path: self.temp_path.clone(),
            source,
        })?;
        drop(file);
        std::fs::rename(&self.temp_path, &self.final_path).map_err(|source| LogError::Rename {
            from: self.temp_path.clone(),
            to: self.final_path.clone(),
            source,
        })?;
        Ok(self.final_path)
    }
}

/// A Foxglove timestamp of `ns` nanoseconds of simulation time.
pub fn timestamp(ns: u64) -> Timestamp {
    // Seconds of simulation time fit u32 for any run the limits allow (136 years).
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// Simulation seconds to nanoseconds, rounded; negative or NaN gives 0, huge saturates.
pub fn seconds_to_nanos(t: f64) -> u64 {
    // `as` from f64 saturates and maps NaN to 0, which is what we want here.
    (t * 1e9).round() as u64
}
