//! The one error type of the MCAP logging layer.

use std::path::PathBuf;

/// Everything that can go wrong while writing or inspecting an MCAP log.
///
/// Every variant names the file, and the topic or record where one applies.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The temporary output file could not be created.
    #[error("cannot create log file {path}: {source}")]
    Create {
        /// The temporary file being created.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP writer could not start (header write failed).
    #[error("cannot start MCAP writer on {path}: {source}")]
    Start {
        /// The temporary file.
        path: PathBuf,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// A schema could not be added.
    #[error("cannot add schema {schema_name} for topic {topic} to {path}: {source}")]
    Schema {
        /// The temporary file.
        path: PathBuf,
        /// The topic the schema was added for.
        topic: String,
        /// Name of the schema.
        schema_name: String,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// The schema text given for a topic is not valid JSON.
    #[error("schema {schema_name} for topic {topic} is not valid JSON: {source}")]
    SchemaJson {
        /// The topic.
        topic: String,
        /// Name of the schema.
        schema_name: String,
        /// The JSON parse error.
        source: serde_json::Error,
    },
    /// A flat record's field list has an empty name (field `index`).
    #[error("flat record schema {schema_name} for topic {topic}: field {index} has an empty name")]
    EmptyFieldName {
        /// The topic.
        topic: String,
        /// Name of the schema.
        schema_name: String,
        /// Position of the offending field.
        index: usize,
    },
    /// A flat record's field list names one field twice.
    #[error("flat record schema {schema_name} for topic {topic}: field {field} appears twice")]
    DuplicateFieldName {
        /// The topic.
        topic: String,
        /// Name of the schema.
        schema_name: String,
        /// The repeated field name.
        field: String,
    },
    /// A channel could not be added.
    #[error("cannot add channel {topic} to {path}: {source}")]
    Channel {
        /// The temporary file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// A topic was added twice.
    #[error("topic {topic} already has a channel in {path}")]
    DuplicateTopic {
        /// The temporary file.
        path: PathBuf,
        /// The topic.
        topic: String,
    },
    /// A channel id did not come from this logger.
    #[error("channel id {channel} is unknown to the logger of {path} ({channel_count} channels)")]
    UnknownChannel {
        /// The temporary file.
        path: PathBuf,
        /// The offending id.
        channel: usize,
        /// How many channels the logger has.
        channel_count: usize,
    },
    /// A Foxglove SDK type has no schema.
    #[error("the message type of topic {topic} has no schema")]
    NoSchema {
        /// The topic.
        topic: String,
    },
    /// A Foxglove SDK message could not be encoded.
    #[error("cannot encode message {sequence} on {topic} at t = {log_time_ns} ns: {message}")]
    Encode {
        /// The topic.
        topic: String,
        /// Sequence number the message would have had.
        sequence: u32,
        /// Its log time, ns.
        log_time_ns: u64,
        /// The encoder's error.
        message: String,
    },
    /// A message could not be serialised to JSON.
    #[error("cannot serialise message {sequence} on {topic} at t = {log_time_ns} ns: {source}")]
    Serialize {
        /// The topic.
        topic: String,
        /// Sequence number the message would have had.
        sequence: u32,
        /// Log time of the message, ns of simulation time.
        log_time_ns: u64,
        /// The JSON error.
        source: serde_json::Error,
    },
    /// A message's log time is earlier than the previous message's on the same topic.
    #[error("log time went backwards on {topic}: {log_time_ns} ns after {previous_ns} ns")]
    TimeWentBackwards {
        /// The topic.
        topic: String,
        /// Log time of the previous message, ns.
        previous_ns: u64,
        /// Log time of the rejected message, ns.
        log_time_ns: u64,
    },
    /// A message could not be written.
    #[error(
        "cannot write message {sequence} on {topic} at t = {log_time_ns} ns to {path}: {source}"
    )]
    Write {
        /// The temporary file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Sequence number of the message.
        sequence: u32,
        /// Log time of the message, ns.
        log_time_ns: u64,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// A metadata record could not be written.
    #[error("cannot write metadata record {name} to {path}: {source}")]
    Metadata {
        /// The temporary file.
        path: PathBuf,
        /// Name of the metadata record.
        name: String,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// The MCAP writer failed to write the summary and footer.
    #[error("cannot finish MCAP file {path}: {source}")]
    Finish {
        /// The temporary file.
        path: PathBuf,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// Flushing or syncing the finished file failed.
    #[error("cannot flush {path}: {source}")]
    Flush {
        /// The temporary file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Renaming the finished temporary file to its final name failed.
    #[error("cannot rename {from} to {to}: {source}")]
    Rename {
        /// The temporary file.
        from: PathBuf,
        /// The final file name.
        to: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An MCAP file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An MCAP file could not be parsed.
    #[error("cannot parse MCAP file {path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The MCAP error.
        source: mcap::McapError,
    },
}
