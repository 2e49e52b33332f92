//! [`inspect`]: a summary of an MCAP file (topics, schemas, counts, time range, metadata).

use super::error::LogError;
use mcap::records::Record;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};

/// One topic of an inspected file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/state/true`.
    pub topic: String,
    /// Message encoding, e.g. `json`.
    pub message_encoding: String,
    /// Schema name, e.g. `foxglove.FrameTransform` (empty without a schema).
    pub schema_name: String,
    /// Schema encoding, e.g. `jsonschema` (empty without a schema).
    pub schema_encoding: String,
    /// Number of messages on the topic.
    pub message_count: u64,
    /// Log time of the first message, ns (None without messages).
    pub first_log_time_ns: Option<u64>,
    /// Log time of the last message, ns (None without messages).
    pub last_log_time_ns: Option<u64>,
}

/// One metadata record of an inspected file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name, e.g. `scenario`.
    pub name: String,
    /// Key/value entries.
    pub entries: BTreeMap<String, String>,
}

/// What [`inspect`] found in an MCAP file. `Display` prints it for people.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InspectReport {
    /// The file inspected.
    pub path: PathBuf,
    /// Header profile (empty for flatbed logs).
    pub profile: String,
    /// Header library string.
    pub library: String,
    /// Schemas as (name, encoding), sorted, each once.
    pub schemas: BTreeSet<(String, String)>,
    /// Topics sorted by name, including topics without messages.
    pub topics: Vec<TopicInfo>,
    /// Total number of messages.
    pub message_count: u64,
    /// Log time of the earliest message, ns.
    pub start_time_ns: Option<u64>,
    /// Log time of the latest message, ns.
    pub end_time_ns: Option<u64>,
    /// Number of chunks.
    pub chunk_count: u64,
    /// Compression names used by the chunks (`zstd`, `lz4`, or empty for none).
    pub chunk_compressions: BTreeSet<String>,
    /// Metadata records in file order.
    pub metadata: Vec<MetadataRecord>,
}

impl InspectReport {
    /// The topic named `topic`, if present.
    pub fn topic(&self, topic: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.topic == topic)
    }
}

/// Reads the whole file at `path` and summarises it.
///
/// Walks every record (it does not trust the summary section alone), so it
/// also reports on files whose summary is missing.
pub fn inspect(path: &Path) -> Result<InspectReport, LogError> {
    let read_err = |source| LogError::Read {
        path: path.to_owned(),
        source,
    };
    // Only a regular file: a device such as /dev/zero would never end.
    if !std::fs::metadata(path).map_err(read_err)?.is_file() {
        return Err(read_err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        )));
    }
    let bytes = std::fs::read(path).map_err(read_err)?;
    let parse_err = |source| LogError::Parse {
        path: path.to_owned(),
        source,
    };

    let mut report = InspectReport {
        path: path.to_owned(),
        profile: String::new(),
        library: String::new(),
        schemas: BTreeSet::new(),
        topics: Vec::new(),
        message_count: 0,
        start_time_ns: None,
        end_time_ns: None,
        chunk_count: 0,
        chunk_compressions: BTreeSet::new(),
        metadata: Vec::new(),
    };

    for record in mcap::read::LinearReader::new(&bytes).map_err(parse_err)? {
        match record.map_err(parse_err)? {
            Record::Header(h) => {
                report.profile = h.profile;
                report.library = h.library;
            }
            Record::Chunk { header, .. } => {
                report.chunk_count += 1;
                report.chunk_compressions.insert(header.compression);
            }
            Record::Metadata(m) => report.metadata.push(MetadataRecord {
                name: m.name,
                entries: m.metadata,
            }),
            _ => {}
        }
    }

    let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
    let mut add_channel = |c: &mcap::Channel<'_>| {
        let (schema_name, schema_encoding) = match &c.schema {
            Some(s) => (s.name.clone(), s.encoding.clone()),
            None => (String::new(), String::new()),
        };
        topics.entry(c.topic.clone()).or_insert_with(|| TopicInfo {
            topic: c.topic.clone(),
            message_encoding: c.message_encoding.clone(),
            schema_name,
            schema_encoding,
            message_count: 0,
            first_log_time_ns: None,
            last_log_time_ns: None,
        });
    };
    if let Some(summary) = mcap::Summary::read(&bytes).map_err(parse_err)? {
        for c in summary.channels.values() {
            add_channel(c);
        }
    }
    let mut counts: BTreeMap<String, (u64, u64, u64)> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).map_err(parse_err)? {
        let m = message.map_err(parse_err)?;
        add_channel(&m.channel);
        let t = m.log_time;
        counts
            .entry(m.channel.topic.clone())
            .and_modify(|(n, first, last)| {
                *n += 1;
                *first = (*first).min(t);
                *last = (*last).max(t);
            })
            .or_insert((1, t, t));
    }
    for (topic, (n, first, last)) in counts {
        if let Some(info) = topics.get_mut(&topic) {
            info.message_count = n;
            info.first_log_time_ns = Some(first);
            info.last_log_time_ns = Some(last);
        }
        report.message_count += n;
        report.start_time_ns = Some(report.start_time_ns.map_or(first, |s| s.min(first)));
        report.end_time_ns = Some(report.end_time_ns.map_or(last, |e| e.max(last)));
    }
    report.schemas = topics
        .values()
        .filter(|t| !t.schema_name.is_empty())
        .map(|t| (t.schema_name.clone(), t.schema_encoding.clone()))
        .collect();
    report.topics = topics.into_values().collect();
    Ok(report)
}

/// Nanoseconds as seconds for display.
fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

fn fmt_range(f: &mut fmt::Formatter<'_>, first: Option<u64>, last: Option<u64>) -> fmt::Result {
    match (first, last) {
        (Some(a), Some(b)) => write!(f, "{:.3} s .. {:.3} s", secs(a), secs(b)),
        _ => write!(f, "-"),
    }
}

impl fmt::Display for InspectReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file:        {}", self.path.display())?;
        writeln!(f, "library:     {}", self.library)?;
        writeln!(f, "profile:     {:?}", self.profile)?;
        let compressions: Vec<&str> = self
            .chunk_compressions
            .iter()
            .map(|c| if c.is_empty() { "none" } else { c.as_str() })
            .collect();
        writeln!(
            f,
            "chunks:      {} ({})",
            self.chunk_count,
            compressions.join(", ")
        )?;
        writeln!(f, "messages:    {}", self.message_count)?;
        write!(f, "time range:  ")?;
        fmt_range(f, self.start_time_ns, self.end_time_ns)?;
        writeln!(f, " (log time, simulation s)")?;
        writeln!(f, "schemas:     {}", self.schemas.len())?;
        for (name, encoding) in &self.schemas {
            writeln!(f, "  {name} [{encoding}]")?;
        }
        writeln!(f, "topics:      {}", self.topics.len())?;
        let width = self.topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
        let schema_width = self
            .topics
            .iter()
            .map(|t| t.schema_name.len())
            .max()
            .unwrap_or(0);
        for t in &self.topics {
            write!(
                f,
                "  {:width$}  {:>8} msgs  {:schema_width$} ({})  ",
                t.topic, t.message_count, t.schema_name, t.message_encoding
            )?;
            fmt_range(f, t.first_log_time_ns, t.last_log_time_ns)?;
            writeln!(f)?;
        }
        writeln!(f, "metadata:    {}", self.metadata.len())?;
        for m in &self.metadata {
            writeln!(f, "  {}:", m.name)?;
            for (k, v) in &m.entries {
                let mut lines = v.lines();
                writeln!(f, "    {k} = {}", lines.next().unwrap_or(""))?;
                for line in lines {
                    writeln!(f, "      {line}")?;
                }
            }
        }
        Ok(())
    }
}
