//! Reading a finished run back as typed [`Records`]: from `timeseries.csv` with the header in
//! `summary.json`, or from `run.mcap` alone (its `header` metadata record and per-tick topics,
//! read by the header's names; nothing is guessed from column or field names).

use super::MCAP_FILE;
use crate::record::mcap::{
    META_HEADER, TOPIC_DECISION, TOPIC_INPUTS, TOPIC_MEASUREMENTS, TOPIC_RECONFIGURATION,
    TOPIC_REFERENCE, TOPIC_RESIDUALS, TOPIC_STATE_TRUE, TOPIC_STATE_USED,
};
use crate::record::{Records, RunHeader, read_csv};
use anyhow::{Context, Result, bail};
use serde_json::{Map, Value};
use std::path::Path;

/// File name of the per-tick table in a run directory.
pub const CSV_FILE: &str = "timeseries.csv";
/// File name of the summary in a run directory.
pub const SUMMARY_FILE: &str = "summary.json";

/// Loads a run directory: `timeseries.csv` + `summary.json` if both exist, else `run.mcap`.
pub fn load_dir(dir: &Path) -> Result<Records> {
    let (csv, summary) = (dir.join(CSV_FILE), dir.join(SUMMARY_FILE));
    if csv.is_file() && summary.is_file() {
        return read_csv(&csv, header_from_summary(&summary)?);
    }
    let mcap = dir.join(MCAP_FILE);
    if mcap.is_file() {
        return read_mcap(&mcap);
    }
    bail!(
        "{} has neither {CSV_FILE} + {SUMMARY_FILE} nor {MCAP_FILE}; is it the --out \
         directory of a `flatbed run`?",
        dir.display()
    )
}

/// The run header stored in `summary.json` (its `header` key).
pub fn header_from_summary(path: &Path) -> Result<RunHeader> {
    let text = crate::limits::read_text(path, u64::MAX)?;
    let summary: Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let h = summary.get("header").with_context(|| {
        format!(
            "{}: the summary has no `header` (written by an older flatbed?)",
            path.display()
        )
    })?;
    serde_path_to_error::deserialize(h).map_err(|e| {
        anyhow::anyhow!(
            "{}: key `header.{}`: {}",
            path.display(),
            e.path(),
            e.inner()
        )
    })
}

/// Rebuilds the records of a run from its `run.mcap` (written by
/// [`crate::record::McapRecorder`]).
pub fn read_mcap(path: &Path) -> Result<Records> {
    let bytes = crate::limits::read_bytes(path, u64::MAX)?;
    records_of_mcap(&bytes).with_context(|| format!("reading the run back from {}", path.display()))
}

/// The per-tick topics read back into the records, in row order.
const TICK_TOPICS: [&str; 8] = [
    TOPIC_STATE_TRUE,
    TOPIC_MEASUREMENTS,
    TOPIC_STATE_USED,
    TOPIC_REFERENCE,
    TOPIC_INPUTS,
    TOPIC_RESIDUALS,
    TOPIC_DECISION,
    TOPIC_RECONFIGURATION,
];

/// One topic's messages: log time and the JSON object.
type Messages = Vec<(u64, Map<String, Value>)>;

fn records_of_mcap(bytes: &[u8]) -> Result<Records> {
    let mut header: Option<RunHeader> = None;
    for record in mcap::read::LinearReader::new(bytes)? {
        if let mcap::records::Record::Metadata(md) = record?
            && md.name == META_HEADER
        {
            let text = md
                .metadata
                .get("json")
                .context("metadata record `header` has no `json` entry")?;
            header = Some(
                serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(text))
                    .map_err(|e| {
                        anyhow::anyhow!(
                            "metadata record `header`: key `{}`: {}",
                            e.path(),
                            e.inner()
                        )
                    })?,
            );
        }
    }
    let header = header.context("no `header` metadata record (not written by `flatbed run`?)")?;

    let mut topics: Vec<Messages> = vec![Vec::new(); TICK_TOPICS.len()];
    for message in mcap::MessageStream::new(bytes)? {
        let m = message?;
        let Some(i) = TICK_TOPICS.iter().position(|t| *t == m.channel.topic) else {
            continue;
        };
        let obj: Map<String, Value> = serde_json::from_slice(&m.data).with_context(|| {
            format!(
                "message {} on {} is not a JSON object",
                topics[i].len(),
                TICK_TOPICS[i]
            )
        })?;
        topics[i].push((m.log_time, obj));
    }
    let rows = topics[0].len();
    for (t, msgs) in TICK_TOPICS.iter().zip(&topics) {
        if msgs.len() != rows {
            bail!(
                "topic {t} has {} messages, {TOPIC_STATE_TRUE} has {rows}",
                msgs.len()
            );
        }
    }

    let field = |topic: usize, k: usize, name: &str| -> Result<f64> {
        match topics[topic][k].1.get(name) {
            Some(Value::Number(n)) => n.as_f64().with_context(|| {
                format!("{} message {k}: field `{name}` = {n}", TICK_TOPICS[topic])
            }),
            Some(Value::Bool(b)) => Ok(f64::from(u8::from(*b))),
            // Non-finite values are written as null.
            Some(Value::Null) => Ok(f64::NAN),
            Some(other) => bail!(
                "{} message {k}: field `{name}` is {other}, not a number",
                TICK_TOPICS[topic]
            ),
            None => bail!("{} message {k} has no field `{name}`", TICK_TOPICS[topic]),
        }
    };
    let mut records = Records::new(header);
    let h = &records.header;
    let mut data = Vec::with_capacity(rows * records.width());
    for (k, &(log_ns, _)) in topics[0].iter().enumerate() {
        // The loop's tick times are k·dt; the log time (whole ns) must agree.
        let t = k as f64 * h.dt_s;
        if log_ns.abs_diff(crate::mcap_log::seconds_to_nanos(t)) > 1 {
            bail!(
                "{TOPIC_STATE_TRUE} message {k} is logged at {log_ns} ns, tick {k} of dt = {} s is \
                 at {t} s",
                h.dt_s
            );
        }
        data.push(t);
        for topic in 0..4 {
            for s in &h.states {
                data.push(field(topic, k, &s.name)?);
            }
        }
        for prefix in ["cmd_", "applied_", "ff_"] {
            for u in &h.inputs {
                data.push(field(4, k, &format!("{prefix}{}", u.name))?);
            }
        }
        for r in &h.residuals {
            let r = &r.name;
            data.extend([
                field(5, k, &format!("{r}_raw"))?,
                field(5, k, r)?,
                field(5, k, &format!("{r}_threshold_raw"))?,
            ]);
        }
        data.extend([
            field(6, k, "fired_mask")?,
            field(6, k, "isolated_mask")?,
            field(7, k, "active")?,
        ]);
    }
    records = Records::from_rows(records.header, data)?;
    Ok(records)
}
