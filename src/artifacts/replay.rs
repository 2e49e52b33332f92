//! Reading a finished run back: from `timeseries.csv` + `summary.json`, or from `run.mcap`
//! alone (its flat topics, the `summary` metadata record and the `thresholds` record).

use super::mcap_run::{
    META_HEADER, META_SUMMARY, META_THRESHOLDS, TOPIC_DECISION, TOPIC_INPUTS, TOPIC_MEASUREMENTS,
    TOPIC_RECONFIGURATION, TOPIC_REFERENCE, TOPIC_RESIDUALS, TOPIC_STATE_TRUE, TOPIC_STATE_USED,
};
use super::{MCAP_FILE, RunData, SummaryView, TimeSeries};
use crate::record::RunHeader;
use anyhow::{Context, Result, bail};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// File name of the per-tick table in a run directory.
pub const CSV_FILE: &str = "timeseries.csv";
/// File name of the summary in a run directory.
pub const SUMMARY_FILE: &str = "summary.json";

impl RunData {
    /// Loads a run directory: `timeseries.csv` + `summary.json` if both exist, else
    /// `run.mcap`.
    pub fn load_dir(dir: &Path) -> Result<Self> {
        let (csv, summary) = (dir.join(CSV_FILE), dir.join(SUMMARY_FILE));
        if csv.is_file() && summary.is_file() {
            return Self::from_csv_files(&csv, &summary);
        }
        let mcap = dir.join(MCAP_FILE);
        if mcap.is_file() {
            return Self::from_mcap(&mcap);
        }
        bail!(
            "{} has neither {CSV_FILE} + {SUMMARY_FILE} nor {MCAP_FILE}; is it the --out \
             directory of a `flatbed run`?",
            dir.display()
        )
    }

    /// Reads `timeseries.csv` and `summary.json`.
    pub fn from_csv_files(csv: &Path, summary: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(csv).with_context(|| format!("reading {}", csv.display()))?;
        let series = parse_csv(&text).with_context(|| format!("parsing {}", csv.display()))?;
        let stext = std::fs::read_to_string(summary)
            .with_context(|| format!("reading {}", summary.display()))?;
        let summary_json: Value = serde_json::from_str(&stext)
            .with_context(|| format!("parsing {}", summary.display()))?;
        let header = header_of(&summary_json)
            .with_context(|| format!("reading the run header from {}", summary.display()))?;
        Ok(Self {
            header,
            series,
            summary: SummaryView::from_value(&summary_json)
                .with_context(|| format!("reading {}", summary.display()))?,
            summary_json,
        })
    }

    /// Rebuilds the series and summary from a `run.mcap` written by
    /// [`super::write_run_mcap`].
    pub fn from_mcap(path: &Path) -> Result<Self> {
        let bytes = crate::limits::read_bytes(path, u64::MAX)?;
        read_mcap(&bytes).with_context(|| format!("reading the run back from {}", path.display()))
    }
}

/// The run header stored in a summary (`summary.json`'s `header`).
fn header_of(summary: &Value) -> Result<RunHeader> {
    let h = summary
        .get("header")
        .context("the summary has no `header` (written by an older flatbed?)")?;
    serde_path_to_error::deserialize(h)
        .map_err(|e| anyhow::anyhow!("key `header.{}`: {}", e.path(), e.inner()))
}

/// Parses the CSV written by the CSV recorder (header, then one row of numbers per tick).
pub fn parse_csv(text: &str) -> Result<TimeSeries> {
    let mut lines = text.lines();
    let header = lines.next().context("empty file (no header line)")?;
    let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    if columns.iter().any(String::is_empty) {
        bail!("the header line has an empty column name");
    }
    let mut data = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let before = data.len();
        for (j, cell) in line.split(',').enumerate() {
            let v: f64 = cell.trim().parse().with_context(|| {
                format!(
                    "line {}: column `{}`: `{cell}` is not a number",
                    i + 2,
                    columns.get(j).map_or("?", String::as_str)
                )
            })?;
            data.push(v);
        }
        if data.len() - before != columns.len() {
            bail!(
                "line {} has {} values, the header has {} columns",
                i + 2,
                data.len() - before,
                columns.len()
            );
        }
    }
    Ok(TimeSeries { columns, data })
}

/// One topic read back: field names in schema order, then one JSON object per message.
struct TopicData {
    fields: Vec<String>,
    times_ns: Vec<u64>,
    messages: Vec<Map<String, Value>>,
}

fn schema_fields(schema: &[u8]) -> Vec<String> {
    serde_json::from_slice::<Value>(schema)
        .ok()
        .and_then(|v| v.get("required").and_then(Value::as_array).cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(|v| v.as_str().map(str::to_string))
        .collect()
}

fn number(v: Option<&Value>) -> f64 {
    match v {
        Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN),
        Some(Value::Bool(b)) => f64::from(u8::from(*b)),
        _ => f64::NAN,
    }
}

fn read_mcap(bytes: &[u8]) -> Result<RunData> {
    let mut topics: BTreeMap<String, TopicData> = BTreeMap::new();
    for message in mcap::MessageStream::new(bytes)? {
        let m = message?;
        let topic = m.channel.topic.clone();
        let entry = topics.entry(topic.clone()).or_insert_with(|| TopicData {
            fields: m
                .channel
                .schema
                .as_ref()
                .map(|s| schema_fields(&s.data))
                .unwrap_or_default(),
            times_ns: Vec::new(),
            messages: Vec::new(),
        });
        if !FLAT_TOPICS.contains(&topic.as_str()) {
            continue;
        }
        let obj: Map<String, Value> = serde_json::from_slice(&m.data).with_context(|| {
            format!(
                "message {} on {topic} is not a JSON object",
                entry.messages.len()
            )
        })?;
        entry.times_ns.push(m.log_time);
        entry.messages.push(obj);
    }

    let mut summary_json: Option<Value> = None;
    let mut header: Option<RunHeader> = None;
    let mut thresholds: BTreeMap<String, f64> = BTreeMap::new();
    for record in mcap::read::LinearReader::new(bytes)? {
        if let mcap::records::Record::Metadata(md) = record? {
            if md.name == META_SUMMARY {
                let text = md
                    .metadata
                    .get("json")
                    .context("metadata record `summary` has no `json` entry")?;
                summary_json = Some(
                    serde_json::from_str(text).context("parsing the `summary` metadata record")?,
                );
            } else if md.name == META_HEADER {
                let text = md
                    .metadata
                    .get("json")
                    .context("metadata record `header` has no `json` entry")?;
                header = Some(
                    serde_json::from_str(text).context("parsing the `header` metadata record")?,
                );
            } else if md.name == META_THRESHOLDS {
                for (k, v) in &md.metadata {
                    if let Ok(x) = v.parse() {
                        thresholds.insert(k.clone(), x);
                    }
                }
            }
        }
    }
    let summary_json =
        summary_json.context("no `summary` metadata record (not written by flatbed run?)")?;
    let summary = SummaryView::from_value(&summary_json)?;

    let get = |t: &str| -> Result<&TopicData> {
        topics
            .get(t)
            .with_context(|| format!("topic {t} is missing"))
    };
    let truth = get(TOPIC_STATE_TRUE)?;
    let rows = truth.messages.len();
    for t in FLAT_TOPICS {
        let n = get(t)?.messages.len();
        if n != rows {
            bail!("topic {t} has {n} messages, {TOPIC_STATE_TRUE} has {rows}");
        }
    }
    let states = truth.fields.clone();
    let inputs: Vec<String> = get(TOPIC_INPUTS)?
        .fields
        .iter()
        .filter_map(|f| f.strip_prefix("cmd_").map(str::to_string))
        .collect();
    let residuals = summary.residuals.clone();

    // (column name, topic, field, constant): the same column order as the closed loop's.
    let mut plan: Vec<(String, &str, String)> = Vec::new();
    for (prefix, topic) in [
        ("true_", TOPIC_STATE_TRUE),
        ("meas_", TOPIC_MEASUREMENTS),
        ("used_", TOPIC_STATE_USED),
        ("ref_", TOPIC_REFERENCE),
    ] {
        for s in &states {
            plan.push((format!("{prefix}{s}"), topic, s.clone()));
        }
    }
    for prefix in ["cmd_", "applied_", "ff_"] {
        for u in &inputs {
            let name = format!("{prefix}{u}");
            plan.push((name.clone(), TOPIC_INPUTS, name));
        }
    }
    let mut columns = vec!["t_s".to_string()];
    columns.extend(plan.iter().map(|(c, _, _)| c.clone()));
    for r in &residuals {
        columns.extend([r.clone(), format!("{r}_norm"), format!("{r}_threshold")]);
    }
    columns.extend(["fired_mask", "isolated_mask", "reconfigured"].map(String::from));

    let residual_topic = get(TOPIC_RESIDUALS)?;
    let decision = get(TOPIC_DECISION)?;
    let reconf = get(TOPIC_RECONFIGURATION)?;
    let mut data = Vec::with_capacity(rows * columns.len());
    for k in 0..rows {
        data.push(truth.times_ns[k] as f64 * 1e-9);
        for (_, topic, field) in &plan {
            data.push(number(topics[*topic].messages[k].get(field)));
        }
        let rm = &residual_topic.messages[k];
        for (i, r) in residuals.iter().enumerate() {
            let th = thresholds
                .get(r)
                .copied()
                .or_else(|| summary.thresholds.get(i).copied())
                .unwrap_or(f64::NAN);
            data.extend([number(rm.get(&format!("{r}_raw"))), number(rm.get(r)), th]);
        }
        data.extend([
            number(decision.messages[k].get("fired_mask")),
            number(decision.messages[k].get("isolated_mask")),
            number(reconf.messages[k].get("active")),
        ]);
    }
    let header = match header {
        Some(h) => h,
        None => header_of(&summary_json)?,
    };
    Ok(RunData {
        header,
        series: TimeSeries { columns, data },
        summary,
        summary_json,
    })
}

/// The per-tick flat topics read back into the series.
const FLAT_TOPICS: [&str; 8] = [
    TOPIC_STATE_TRUE,
    TOPIC_MEASUREMENTS,
    TOPIC_STATE_USED,
    TOPIC_REFERENCE,
    TOPIC_INPUTS,
    TOPIC_RESIDUALS,
    TOPIC_DECISION,
    TOPIC_RECONFIGURATION,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_including_non_finite_values() -> Result<()> {
        let ts = TimeSeries {
            columns: vec!["t_s".into(), "a".into()],
            data: vec![0.0, 1.5, 0.1, f64::NAN, 0.2, f64::INFINITY],
        };
        let back = parse_csv("t_s,a\n0,1.5\n0.1,NaN\n0.2,inf\n")?;
        assert_eq!(back.columns, ts.columns);
        assert_eq!(back.rows(), 3);
        assert_eq!(back.data[1], 1.5);
        assert!(back.data[3].is_nan());
        assert_eq!(back.data[5], f64::INFINITY);
        Ok(())
    }

    #[test]
    fn csv_with_a_short_row_is_rejected_with_its_line() {
        let err = parse_csv("t_s,a\n0,1\n0.1\n")
            .err()
            .map(|e| format!("{e:#}"));
        assert!(err.is_some_and(|e| e.contains("line 3")));
    }
}
