//! Campaign reports: `summary.csv` (one row per run, [`csv`]), `report.md` (the tables,
//! [`markdown`]), `metrics.json` (the per-design FDI metrics, [`comparison`]) and `charts/*.png`
//! (false-alarm rate, detection rate and delay against mismatch, [`charts`]). Every file is
//! written under a temporary name and renamed.

mod charts;
mod comparison;
mod csv;
mod markdown;

pub use comparison::comparison;
pub use csv::summary_csv;
pub use markdown::report_md;

use super::journal::{Manifest, RunRow};
use super::training::ThresholdEntry;
use crate::output::write_atomic;
use anyhow::Result;
use std::collections::BTreeSet;
use std::path::Path;

/// File name of the per-design FDI metrics ([`Comparison`] lines, JSON) in a campaign
/// directory.
pub const METRICS: &str = "metrics.json";

/// Writes `summary.csv`, `report.md`, `metrics.json` and `charts/*.png` of `rows` into `dir`.
/// Chart failures (e.g. no fonts) are reported on stderr and do not fail the campaign.
pub fn write(dir: &Path, m: &Manifest, ths: &[ThresholdEntry], rows: &[RunRow]) -> Result<()> {
    write_atomic(&dir.join("summary.csv"), summary_csv(rows).as_bytes())?;
    write_atomic(&dir.join("report.md"), report_md(m, ths, rows).as_bytes())?;
    write_atomic(
        &dir.join(METRICS),
        serde_json::to_string_pretty(&comparison(ths, rows))?.as_bytes(),
    )?;
    if let Err(e) = charts::write(dir, rows) {
        eprintln!("warning: campaign charts not written: {e:#}");
    }
    Ok(())
}

/// Every mismatch key in the rows, sorted.
fn mismatch_keys(rows: &[RunRow]) -> Vec<String> {
    let keys: BTreeSet<&String> = rows.iter().flat_map(|r| r.mismatch.keys()).collect();
    keys.into_iter().cloned().collect()
}

/// The amount of mismatch of a run: the largest |relative deviation| over its parameters.
pub fn amount(r: &RunRow) -> f64 {
    r.mismatch.values().fold(0.0, |a, v| a.max(v.abs()))
}

/// A float that orders and groups (mismatch values are few, exact grid values).
#[derive(Debug, Clone, Copy)]
struct Key(f64);
impl PartialEq for Key {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// Percentile by the nearest-rank method of sorted values (p in 0..=100).
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

fn fault_group(r: &RunRow) -> String {
    r.fault.as_ref().map_or_else(
        || "none".to_string(),
        |f| {
            let profile = if f.profile == "step" || f.profile == "ramp" {
                String::new()
            } else {
                format!(" {}", f.profile)
            };
            format!(
                "{} {}{profile} {} @ {} s",
                f.label,
                f.kind.map_or_else(String::new, |k| k.to_string()),
                f.amplitude
                    .map_or_else(|| "—".to_string(), |a| a.to_string()),
                f.onset_s
            )
        },
    )
}

fn rate(k: usize, n: usize) -> String {
    if n == 0 {
        "–".into()
    } else {
        format!("{:.1} %", 100.0 * k as f64 / n as f64)
    }
}

fn secs(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{x:.1}"))
}

fn sci(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{x:.3e}"))
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn point_name(r: &RunRow) -> String {
    if r.mismatch.is_empty() {
        return "nominal".into();
    }
    r.mismatch
        .iter()
        .map(|(k, v)| format!("{k} {v:+}"))
        .collect::<Vec<_>>()
        .join(", ")
}
