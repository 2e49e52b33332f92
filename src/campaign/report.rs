//! Campaign reports: `summary.csv` (one row per run), `report.md` (the tables) and
//! `charts/*.png` (false-alarm rate, detection rate and delay against mismatch). Every file is
//! written under a temporary name and renamed.

use super::exec::ThresholdEntry;
use super::journal::{Manifest, RunRow};
use crate::output::write_atomic;
use crate::record::quality::ReconfigQuality;
use anyhow::{Context, Result};
use flatbed_render::{
    Heatmap, HeatmapPanel, Panel, Series, StateChart, heatmap, palette, state_chart,
};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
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
    if let Err(e) = charts(dir, rows) {
        eprintln!("warning: campaign charts not written: {e:#}");
    }
    Ok(())
}

/// Every mismatch key in the rows, sorted.
fn mismatch_keys(rows: &[RunRow]) -> Vec<String> {
    let keys: BTreeSet<&String> = rows.iter().flat_map(|r| r.mismatch.keys()).collect();
    keys.into_iter().cloned().collect()
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| x.to_string())
}

/// The `summary.csv` text: a header and one row per run, by index.
pub fn summary_csv(rows: &[RunRow]) -> String {
    let keys = mismatch_keys(rows);
    let mut head: Vec<String> = ["index", "seed", "plant", "fidelity"]
        .map(String::from)
        .to_vec();
    head.extend(keys.iter().map(|k| format!("mismatch_{k}")));
    head.extend(
        [
            "fault_target",
            "fault_label",
            "fault_kind",
            "fault_amplitude",
            "fault_onset_s",
            "detected",
            "detection_t_s",
            "detection_delay_s",
            "isolated",
            "correct",
            "false_alarm",
            "reconfiguration_t_s",
            "estimated_size",
            "executions",
            "rms_with",
            "rms_without",
            "exit",
            "exit_without",
            "exit_detail",
        ]
        .map(String::from),
    );
    head.extend(QUALITY_COLUMNS.map(|(name, _)| name.to_string()));
    let mut s = head.join(",");
    s.push('\n');
    for r in rows {
        let mut f: Vec<String> = vec![
            r.index.to_string(),
            r.seed.to_string(),
            csv_field(&r.plant),
            csv_field(&r.fidelity),
        ];
        f.extend(keys.iter().map(|k| opt(r.mismatch.get(k).copied())));
        match &r.fault {
            Some(ft) => f.extend([
                ft.target.clone(),
                ft.label.clone(),
                ft.kind.map_or_else(String::new, |k| k.to_string()),
                ft.amplitude.map_or_else(String::new, |a| a.to_string()),
                ft.onset_s.to_string(),
            ]),
            None => f.extend(["none", "none", "", "", ""].map(String::from)),
        }
        f.extend([
            r.detected.to_string(),
            opt(r.detection_t_s),
            opt(r.detection_delay_s),
            csv_field(&r.isolated.to_string()),
            r.correct.to_string(),
            r.false_alarm.to_string(),
            opt(r.reconfiguration_t_s),
            opt(r.estimated_size),
            r.executions.to_string(),
            opt(r.rms_with),
            opt(r.rms_without),
            csv_field(&r.exit.to_string()),
            csv_field(
                &r.exit_without
                    .as_ref()
                    .map_or_else(String::new, |e| e.to_string()),
            ),
            csv_field(&r.exit_detail),
        ]);
        f.extend(
            QUALITY_COLUMNS
                .map(|(_, value)| opt(r.reconfiguration_quality.as_ref().and_then(value))),
        );
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

/// One measure read from a run's reconfiguration quality.
type QualityField = fn(&ReconfigQuality) -> Option<f64>;

/// The reconfiguration quality's columns of `summary.csv` (named as in `summary.json`'s
/// `reconfiguration_quality`, in the watched state's unit unless named otherwise); empty for a
/// run without it.
const QUALITY_COLUMNS: [(&str, QualityField); 8] = [
    ("peak_deviation_before_switch", |q| {
        Some(q.peak_deviation_before_switch)
    }),
    ("control_jump_fraction_at_switch", |q| {
        q.control_jump_fraction_at_switch
    }),
    ("peak_above_reference_after_switch", |q| {
        q.peak_above_reference_after_switch
    }),
    ("peak_below_reference_after_switch", |q| {
        q.peak_below_reference_after_switch
    }),
    ("substitute_deviation_rms", |q| q.substitute_deviation_rms),
    ("settling_time_s", |q| q.settling_time_s),
    ("saturated_fraction_after_onset", |q| {
        Some(q.saturated_fraction_after_onset)
    }),
    ("iae_after_onset", |q| Some(q.iae_after_onset)),
];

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

/// The `report.md` text.
pub fn report_md(m: &Manifest, ths: &[ThresholdEntry], rows: &[RunRow]) -> String {
    let mut s = String::new();
    let failed: Vec<&RunRow> = rows.iter().filter(|r| !r.exit.is_completed()).collect();
    let _ = writeln!(s, "# Campaign `{}`\n", m.name);
    let _ = writeln!(
        s,
        "Campaign file `{}`, hash `{}`. Runs in this report: {} of {}{}; {} did not complete.\n",
        m.source,
        m.hash,
        rows.len(),
        m.total_runs,
        if rows.len() < m.total_runs {
            " (partial: a shard or an unfinished campaign)"
        } else {
            ""
        },
        failed.len()
    );
    let _ = writeln!(
        s,
        "Amount of mismatch ‖δ‖∞ = the largest |relative deviation| of the plant's parameters \
         from the model's in a run. Delays in seconds after the fault onset; percentiles by \
         nearest rank. Tracking error: RMS after the onset of the state error (RMS over \
         states), in the states' units.\n"
    );

    // Thresholds.
    let _ = writeln!(s, "## Thresholds\n");
    for t in ths {
        let _ = writeln!(
            s,
            "- block {} `{}` / {} ({:?}, margin {} × worst of {} fault-free runs): {}",
            t.block,
            t.plant,
            t.fidelity,
            t.calibration,
            t.set.margin,
            t.set.runs.len(),
            t.set
                .residuals
                .iter()
                .zip(&t.set.values)
                .map(|(n, v)| format!("{n} {v:.3e}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let groups: BTreeSet<(String, String)> = rows
        .iter()
        .map(|r| (r.plant.clone(), r.fidelity.clone()))
        .collect();

    comparison_md(&mut s, &comparison(ths, rows));

    // False alarms.
    let _ = writeln!(s, "\n## False alarms on fault-free runs\n");
    let _ = writeln!(s, "### Against the amount of mismatch\n");
    let _ = writeln!(
        s,
        "| plant | fidelity | ‖δ‖∞ | runs | false alarms | rate | isolated something |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|");
    for (p, f) in &groups {
        let mut by: BTreeMap<Key, (usize, usize, usize)> = BTreeMap::new();
        for r in rows
            .iter()
            .filter(|r| &r.plant == p && &r.fidelity == f && r.fault.is_none())
        {
            let e = by.entry(Key(amount(r))).or_default();
            e.0 += 1;
            e.1 += usize::from(r.false_alarm);
            e.2 += usize::from(!r.isolated.is_none());
        }
        for (a, (n, fa, iso)) in by {
            let _ = writeln!(
                s,
                "| {p} | {f} | {} | {n} | {fa} | {} | {iso} |",
                a.0,
                rate(fa, n)
            );
        }
    }
    let _ = writeln!(s, "\n### Per mismatch point\n");
    let _ = writeln!(
        s,
        "| plant | fidelity | mismatch | runs | false alarms | rate |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|");
    for (p, f) in &groups {
        let mut by: BTreeMap<String, (usize, usize)> = BTreeMap::new();
        let mut order: Vec<String> = Vec::new();
        for r in rows
            .iter()
            .filter(|r| &r.plant == p && &r.fidelity == f && r.fault.is_none())
        {
            let k = point_name(r);
            if !by.contains_key(&k) {
                order.push(k.clone());
            }
            let e = by.entry(k).or_default();
            e.0 += 1;
            e.1 += usize::from(r.false_alarm);
        }
        for k in order {
            let (n, fa) = by[&k];
            let _ = writeln!(s, "| {p} | {f} | {k} | {n} | {fa} | {} |", rate(fa, n));
        }
    }

    // Detection.
    let _ = writeln!(s, "\n## Detection and isolation per fault\n");
    let _ = writeln!(
        s,
        "| plant | fidelity | fault | ‖δ‖∞ | runs | detected | rate | median delay | p95 delay \
         | correctly isolated | false alarm before onset |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let faulty: Vec<&RunRow> = rows.iter().filter(|r| r.fault.is_some()).collect();
    let mut fault_groups: Vec<String> = Vec::new();
    for r in &faulty {
        let g = fault_group(r);
        if !fault_groups.contains(&g) {
            fault_groups.push(g);
        }
    }
    for (p, f) in &groups {
        for g in &fault_groups {
            let mut by: BTreeMap<Key, Vec<&RunRow>> = BTreeMap::new();
            for r in faulty
                .iter()
                .filter(|r| &r.plant == p && &r.fidelity == f && &fault_group(r) == g)
            {
                by.entry(Key(amount(r))).or_default().push(r);
            }
            for (a, rs) in by {
                let n = rs.len();
                let det = rs.iter().filter(|r| r.detected).count();
                let mut d: Vec<f64> = rs.iter().filter_map(|r| r.detection_delay_s).collect();
                d.sort_by(f64::total_cmp);
                let ok = rs.iter().filter(|r| r.correct).count();
                let fa = rs.iter().filter(|r| r.false_alarm).count();
                let _ = writeln!(
                    s,
                    "| {p} | {f} | {g} | {} | {n} | {det} | {} | {} | {} | {} | {} |",
                    a.0,
                    rate(det, n),
                    secs(percentile(&d, 50.0)),
                    secs(percentile(&d, 95.0)),
                    rate(ok, n),
                    rate(fa, n),
                );
            }
        }
    }

    // Confusion matrices.
    let _ = writeln!(
        s,
        "\n## Isolation confusion matrix (true fault × isolated label)\n"
    );
    for (p, f) in &groups {
        let sel: Vec<&RunRow> = rows
            .iter()
            .filter(|r| &r.plant == p && &r.fidelity == f)
            .collect();
        let amounts: BTreeSet<Key> = sel.iter().map(|r| Key(amount(r))).collect();
        let mut levels: Vec<Option<Key>> = vec![None];
        if amounts.len() > 1 {
            levels.extend(amounts.iter().copied().map(Some));
        }
        for lvl in levels {
            let sub: Vec<&&RunRow> = sel
                .iter()
                .filter(|r| lvl.is_none_or(|k| Key(amount(r)) == k))
                .collect();
            let truth: BTreeSet<String> = sub
                .iter()
                .map(|r| r.fault.as_ref().map_or("none".into(), |f| f.label.clone()))
                .collect();
            let iso: BTreeSet<String> = sub.iter().map(|r| r.isolated.to_string()).collect();
            let _ = writeln!(
                s,
                "**{p} / {f}, {}** (runs: {})\n",
                lvl.map_or("all mismatch".to_string(), |k| format!("‖δ‖∞ = {}", k.0)),
                sub.len()
            );
            let _ = writeln!(
                s,
                "| true \\ isolated | {} |",
                iso.iter().cloned().collect::<Vec<_>>().join(" | ")
            );
            let _ = writeln!(s, "|---|{}", "---:|".repeat(iso.len()));
            for t in &truth {
                let cells: Vec<String> = iso
                    .iter()
                    .map(|i| {
                        sub.iter()
                            .filter(|r| {
                                r.isolated == i.as_str()
                                    && r.fault.as_ref().map_or("none", |f| f.label.as_str()) == t
                            })
                            .count()
                            .to_string()
                    })
                    .collect();
                let _ = writeln!(s, "| {t} | {} |", cells.join(" | "));
            }
            let _ = writeln!(s);
        }
    }

    // Tracking.
    let _ = writeln!(s, "## Tracking error with and without reconfiguration\n");
    let _ = writeln!(
        s,
        "| plant | fidelity | fault | ‖δ‖∞ | runs | mean RMS with | mean RMS without | with / \
         without | reconfigured |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|");
    for (p, f) in &groups {
        for g in &fault_groups {
            let mut by: BTreeMap<Key, Vec<&RunRow>> = BTreeMap::new();
            for r in faulty
                .iter()
                .filter(|r| &r.plant == p && &r.fidelity == f && &fault_group(r) == g)
            {
                by.entry(Key(amount(r))).or_default().push(r);
            }
            for (a, rs) in by {
                let w: Vec<f64> = rs.iter().filter_map(|r| r.rms_with).collect();
                let wo: Vec<f64> = rs.iter().filter_map(|r| r.rms_without).collect();
                let (mw, mwo) = (mean(&w), mean(&wo));
                let ratio = mw.zip(mwo).map(|(a, b)| a / b);
                let rec = rs
                    .iter()
                    .filter(|r| r.reconfiguration_t_s.is_some())
                    .count();
                let _ = writeln!(
                    s,
                    "| {p} | {f} | {g} | {} | {} | {} | {} | {} | {} |",
                    a.0,
                    rs.len(),
                    sci(mw),
                    sci(mwo),
                    ratio.map_or("–".into(), |x| format!("{x:.3}")),
                    rate(rec, rs.len())
                );
            }
        }
    }

    quality_md(&mut s, &groups, &fault_groups, &faulty);

    // Failures.
    let _ = writeln!(s, "\n## Runs that did not complete\n");
    if failed.is_empty() {
        let _ = writeln!(s, "None.");
    } else {
        let _ = writeln!(s, "| index | fault | mismatch | exit | detail |");
        let _ = writeln!(s, "|---:|---|---|---|---|");
        for r in failed.iter().take(50) {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                r.index,
                fault_group(r),
                point_name(r),
                r.exit,
                r.exit_detail.replace('|', "\\|")
            );
        }
        if failed.len() > 50 {
            let _ = writeln!(s, "\n… and {} more (see summary.csv).", failed.len() - 50);
        }
    }
    let _ = writeln!(
        s,
        "\nCharts: `charts/false_alarm_rate.png`, `charts/detection_rate.png`, \
         `charts/detection_delay.png` (each against the signed mismatch of each parameter, \
         marginal over the other parameters)."
    );
    s
}

/// Writes the reconfiguration-quality table: per plant, fidelity and fault, over the runs
/// whose summary has a reconfiguration quality (sensor faults), the median and worst of each
/// measure. Blocks that differ only by their `ftc.*` settings (a method, a transfer, a blend
/// length) are rows of their own, on the same noise when their `noise_seeds` are the same list.
fn quality_md(
    s: &mut String,
    groups: &BTreeSet<(String, String)>,
    fault_groups: &[String],
    faulty: &[&RunRow],
) {
    let _ = writeln!(s, "\n## Reconfiguration quality (sensor faults)\n");
    let _ = writeln!(
        s,
        "The watched state is the faulted sensor's, deviations x_true − x_ref in its unit \
         (`summary.json`'s `reconfiguration_quality`; median / worst over the runs).\n"
    );
    let _ = writeln!(
        s,
        "| plant | fidelity | fault | state | runs | switched | peak deviation before switch \
         | control jump at switch, % of range | above reference after switch | below reference \
         after switch | settling time, s | saturated after onset | IAE after onset, unit·s |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    let sorted = |v: Vec<f64>| {
        let mut v: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let median_worst = |v: &[f64], worst: Option<f64>, fmt: &dyn Fn(f64) -> String| match (
        percentile(v, 50.0),
        worst,
    ) {
        (Some(m), Some(w)) => format!("{} / {}", fmt(m), fmt(w)),
        _ => "–".into(),
    };
    let mut any = false;
    for (p, f) in groups {
        for g in fault_groups {
            let qs: Vec<&ReconfigQuality> = faulty
                .iter()
                .filter(|r| &r.plant == p && &r.fidelity == f && &fault_group(r) == g)
                .filter_map(|r| r.reconfiguration_quality.as_ref())
                .collect();
            let Some(first) = qs.first() else {
                continue;
            };
            any = true;
            let col = |name: &str| {
                let get = QUALITY_COLUMNS
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|c| c.1)
                    .expect("a column of QUALITY_COLUMNS");
                sorted(qs.iter().filter_map(|q| get(q)).collect())
            };
            let num = |x: f64| format!("{x:.4}");
            let pct = |x: f64| format!("{:.1} %", 100.0 * x);
            let dev = col("peak_deviation_before_switch");
            let jump = col("control_jump_fraction_at_switch");
            let above = col("peak_above_reference_after_switch");
            let below = col("peak_below_reference_after_switch");
            let settle = col("settling_time_s");
            let sat = col("saturated_fraction_after_onset");
            let iae = col("iae_after_onset");
            let switched = qs.iter().filter(|q| q.switch_t_s.is_some()).count();
            let _ = writeln!(
                s,
                "| {p} | {f} | {g} | {} | {} | {switched} | {} | {} | {} | {} | {} | {} | {} |",
                first.state,
                qs.len(),
                median_worst(&dev, dev.last().copied(), &num),
                median_worst(&jump, jump.last().copied(), &pct),
                median_worst(&above, above.last().copied(), &num),
                median_worst(&below, below.first().copied(), &num),
                median_worst(&settle, settle.last().copied(), &|x| format!("{x:.1}")),
                median_worst(&sat, sat.last().copied(), &pct),
                median_worst(&iae, iae.last().copied(), &num),
            );
        }
    }
    if !any {
        let _ = writeln!(
            s,
            "\nNo run with a sensor fault and a reconfiguration quality."
        );
    }
}

/// One line of the comparison of the blocks: a base scenario (blocks of one name) at one
/// fidelity, with the FDI metrics of its design's decision rule.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Base scenario name (distinct per block when the campaign names them).
    pub plant: String,
    /// Fidelity.
    pub fidelity: String,
    /// The design's decision rule, as written in scenarios.
    pub rule: String,
    /// The design's calibration protocol.
    pub protocol: String,
    /// The design's own false-alarm rate on its held-out calibration runs (box protocol).
    pub design_held_out: Option<crate::design::calibration::FalseAlarmRate>,
    /// Fault-free runs and those that alarmed.
    pub fault_free: (usize, usize),
    /// Faulty runs, those detected, those isolated as the injected fault.
    pub faulty: (usize, usize, usize),
    /// Median detection delay of the detected faulty runs, s.
    pub median_delay_s: Option<f64>,
    /// 90th percentile (nearest rank) of the detection delay of the detected faulty runs, s.
    pub p90_delay_s: Option<f64>,
    /// Largest detection delay of the detected faulty runs, s.
    pub max_delay_s: Option<f64>,
    /// Median over the faulty runs of the RMS tracking error of the run with reconfiguration
    /// (the system's tracked states, over the whole run; the fault acts from its onset), in
    /// the tracked states' units.
    pub median_rms_faulty: Option<f64>,
    /// Isolation confusion matrix: (true fault label, isolated label) → faulty runs. The
    /// isolated label is the table's (`Fx2`, `Fx1|Fx3`, `none`). (`report.md` draws it per
    /// plant and fidelity in its own section.)
    pub confusion: BTreeMap<String, BTreeMap<String, usize>>,
}

/// The comparison lines of a campaign, in block order then fidelity order of the designs.
pub fn comparison(ths: &[ThresholdEntry], rows: &[RunRow]) -> Vec<Comparison> {
    let mut seen = BTreeSet::new();
    ths.iter()
        // Blocks that share a base name (e.g. fault-free and faulty grids of one design) are
        // one line.
        .filter(|t| seen.insert((t.plant.clone(), t.fidelity.to_string())))
        .map(|t| {
            let f = t.fidelity.to_string();
            let sel: Vec<&RunRow> = rows
                .iter()
                .filter(|r| r.plant == t.plant && r.fidelity == f)
                .collect();
            let free: Vec<&&RunRow> = sel.iter().filter(|r| r.fault.is_none()).collect();
            let faulty: Vec<&&RunRow> = sel.iter().filter(|r| r.fault.is_some()).collect();
            let mut d: Vec<f64> = faulty
                .iter()
                .filter(|r| r.detected)
                .filter_map(|r| r.detection_delay_s)
                .collect();
            d.sort_by(f64::total_cmp);
            let mut rms: Vec<f64> = faulty.iter().filter_map(|r| r.rms_with).collect();
            rms.sort_by(f64::total_cmp);
            let mut confusion: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
            for r in &faulty {
                if let Some(truth) = &r.fault {
                    *confusion
                        .entry(truth.label.clone())
                        .or_default()
                        .entry(r.isolated.to_string())
                        .or_default() += 1;
                }
            }
            let cal = t.design.calibration.as_ref();
            let rule = cal.map_or(flatbed_ftc::DecisionRule::Fixed, |c| c.rule);
            Comparison {
                plant: t.plant.clone(),
                fidelity: f,
                rule: rule_name(&rule),
                protocol: cal.map_or_else(|| "thesis".into(), |c| protocol_name(&c.protocol)),
                design_held_out: cal.and_then(|c| c.held_out.clone()),
                fault_free: (free.len(), free.iter().filter(|r| r.false_alarm).count()),
                faulty: (
                    faulty.len(),
                    faulty.iter().filter(|r| r.detected).count(),
                    faulty.iter().filter(|r| r.correct).count(),
                ),
                median_delay_s: percentile(&d, 50.0),
                p90_delay_s: percentile(&d, 90.0),
                max_delay_s: d.last().copied(),
                median_rms_faulty: percentile(&rms, 50.0),
                confusion,
            }
        })
        .collect()
}

fn rule_name(r: &flatbed_ftc::DecisionRule) -> String {
    use flatbed_ftc::DecisionRule as R;
    match r {
        R::Fixed => "fixed".into(),
        R::Cusum(d) => format!("cusum κ={}σ", d.drift_sigma),
        R::Glr(d) => format!("glr W={} s", d.window_s),
        R::Adaptive(d) => format!("adaptive τ={} s", d.tau_s),
    }
}

fn protocol_name(p: &crate::design::calibration::CalibrationProtocol) -> String {
    match p {
        crate::design::calibration::CalibrationProtocol::Thesis => "thesis".into(),
        crate::design::calibration::CalibrationProtocol::Box(b) => format!(
            "box ±{}{} + {} LHS ×{}",
            b.range,
            if b.corners { " corners" } else { "" },
            b.samples,
            b.seeds
        ),
    }
}

/// Clopper–Pearson upper bound at [`crate::design::calibration::CONFIDENCE`], as a percentage.
fn bound(k: usize, n: usize) -> String {
    flatbed_ftc::decision::clopper_pearson_upper(k, n, crate::design::calibration::CONFIDENCE)
        .map_or_else(|_| "–".into(), |b| format!("{:.1} %", 100.0 * b))
}

/// A success rate k/n with its one-sided Clopper–Pearson lower bound at
/// [`crate::design::calibration::CONFIDENCE`]: `"100.0 % (≥ 99.3 %)"`; `"–"` without runs.
fn rate_with_lower_bound(k: usize, n: usize) -> String {
    if n == 0 {
        return "–".into();
    }
    let misses = n.saturating_sub(k);
    match flatbed_ftc::decision::clopper_pearson_upper(
        misses,
        n,
        crate::design::calibration::CONFIDENCE,
    ) {
        Ok(upper) => format!("{} (≥ {:.1} %)", rate(k, n), 100.0 * (1.0 - upper)),
        Err(_) => rate(k, n),
    }
}

/// Writes the comparison table.
fn comparison_md(s: &mut String, lines: &[Comparison]) {
    let _ = writeln!(s, "\n## Comparison of the designs\n");
    let _ = writeln!(
        s,
        "Per block (base scenario) and fidelity, every run of its grid: false alarms on \
         fault-free runs with the one-sided {:.0} % Clopper–Pearson upper bound; detection and \
         correct isolation over the faulty runs with their lower bounds; the design's own rate \
         on its held-out calibration runs (box protocol).\n",
        100.0 * crate::design::calibration::CONFIDENCE
    );
    let _ = writeln!(
        s,
        "| plant | fidelity | rule | protocol | held-out (design) | fault-free runs | false \
         alarms | rate | upper bound | faulty runs | detected | isolated correctly | delay \
         median / p90 / max | median RMS tracking after onset (faulty runs) |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for c in lines {
        let (n, fa) = c.fault_free;
        let (m, det, iso) = c.faulty;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {n} | {fa} | {} | {} | {m} | {} | {} | {} / {} / {} | {} |",
            c.plant,
            c.fidelity,
            c.rule,
            c.protocol,
            c.design_held_out.as_ref().map_or_else(
                || "–".into(),
                |h| format!(
                    "{}/{} (≤ {:.1} %)",
                    h.alarmed,
                    h.runs,
                    100.0 * h.upper_bound
                )
            ),
            rate(fa, n),
            if n == 0 { "–".into() } else { bound(fa, n) },
            rate_with_lower_bound(det, m),
            rate_with_lower_bound(iso, m),
            secs(c.median_delay_s),
            secs(c.p90_delay_s),
            secs(c.max_delay_s),
            sci(c.median_rms_faulty),
        );
    }
}

/// One chart: a panel per (plant, fidelity) or per mismatch key, x = signed mismatch value.
fn charts(dir: &Path, rows: &[RunRow]) -> Result<()> {
    let keys = mismatch_keys(rows);
    if keys.is_empty() {
        return Ok(());
    }
    let xs: BTreeSet<Key> = rows
        .iter()
        .flat_map(|r| r.mismatch.values().map(|v| Key(*v)))
        .collect();
    let xs: Vec<f64> = xs.into_iter().map(|k| k.0).collect();
    let cdir = dir.join("charts");
    std::fs::create_dir_all(&cdir)?;
    // A series: statistic over the rows selected, marginal per key value.
    let series_of = |sel: &dyn Fn(&RunRow) -> bool,
                     key: &str,
                     stat: &dyn Fn(&[&RunRow]) -> Option<f64>|
     -> Vec<f64> {
        xs.iter()
            .map(|x| {
                let rs: Vec<&RunRow> = rows
                    .iter()
                    .filter(|r| sel(r) && r.mismatch.get(key) == Some(x))
                    .collect();
                if rs.is_empty() {
                    f64::NAN
                } else {
                    stat(&rs).unwrap_or(f64::NAN)
                }
            })
            .collect()
    };
    let fa_rate = |rs: &[&RunRow]| {
        Some(100.0 * rs.iter().filter(|r| r.false_alarm).count() as f64 / rs.len() as f64)
    };
    let det_rate = |rs: &[&RunRow]| {
        Some(100.0 * rs.iter().filter(|r| r.detected).count() as f64 / rs.len() as f64)
    };
    let median_delay = |rs: &[&RunRow]| {
        let mut d: Vec<f64> = rs.iter().filter_map(|r| r.detection_delay_s).collect();
        d.sort_by(f64::total_cmp);
        percentile(&d, 50.0)
    };
    let mut labels: Vec<String> = Vec::new();
    for r in rows.iter().filter(|r| r.fault.is_some()) {
        let l = r.fault.as_ref().map_or(String::new(), |f| f.label.clone());
        if !labels.contains(&l) {
            labels.push(l);
        }
    }
    let size = (1000, 300 * keys.len() as u32 + 80);
    // False-alarm rate: one panel per key, a series per (plant, fidelity).
    let groups: BTreeSet<(String, String)> = rows
        .iter()
        .map(|r| (r.plant.clone(), r.fidelity.clone()))
        .collect();
    let panels: Vec<Panel> = keys
        .iter()
        .map(|k| Panel {
            title: format!("fault-free runs, by {k} (marginal)"),
            y_label: "false alarms [%]".into(),
            series: groups
                .iter()
                .enumerate()
                .map(|(i, (p, f))| {
                    let sel = |r: &RunRow| r.fault.is_none() && &r.plant == p && &r.fidelity == f;
                    Series::new(
                        format!("{p} / {f}"),
                        series_of(&sel, k, &fa_rate),
                        palette(i),
                    )
                })
                .collect(),
        })
        .collect();
    draw(
        &cdir,
        "false_alarm_rate.png",
        "False-alarm rate against plant–model mismatch",
        &xs,
        panels,
        size,
    )?;
    for (i, a) in keys.iter().enumerate() {
        for b in &keys[i + 1..] {
            grid_heatmaps(&cdir, rows, a, b)?;
        }
    }
    if labels.is_empty() {
        return Ok(());
    }
    for (file, title, y, stat) in [
        (
            "detection_rate.png",
            "Detection rate against plant–model mismatch",
            "detected [%]",
            &det_rate as &dyn Fn(&[&RunRow]) -> Option<f64>,
        ),
        (
            "detection_delay.png",
            "Median detection delay against plant–model mismatch",
            "delay [s]",
            &median_delay,
        ),
    ] {
        let panels: Vec<Panel> = keys
            .iter()
            .map(|k| Panel {
                title: format!("faulty runs, by {k} (marginal)"),
                y_label: y.into(),
                series: labels
                    .iter()
                    .enumerate()
                    .map(|(i, l)| {
                        let sel = |r: &RunRow| r.fault.as_ref().is_some_and(|f| &f.label == l);
                        Series::new(l.clone(), series_of(&sel, k, stat), palette(i))
                    })
                    .collect(),
            })
            .collect();
        draw(&cdir, file, title, &xs, panels, size)?;
    }
    Ok(())
}

/// The two-parameter grid over mismatch keys `a` (columns) and `b` (rows) as heatmaps, one panel
/// per (plant, fidelity) whose runs vary both: the false-alarm rate of fault-free runs
/// (`false_alarm_heatmap_A_B.png`) and the detection rate of faulty runs
/// (`detection_heatmap_A_B.png`), in % per cell. Written only when some group varies both.
fn grid_heatmaps(cdir: &Path, rows: &[RunRow], a: &str, b: &str) -> Result<()> {
    let values = |k: &str| -> Vec<f64> {
        let set: BTreeSet<Key> = rows
            .iter()
            .filter_map(|r| r.mismatch.get(k).map(|v| Key(*v)))
            .collect();
        set.into_iter().map(|k| k.0).collect()
    };
    let (xa, yb) = (values(a), values(b));
    let groups: BTreeSet<(String, String)> = rows
        .iter()
        .filter(|r| r.mismatch.contains_key(a) && r.mismatch.contains_key(b))
        .map(|r| (r.plant.clone(), r.fidelity.clone()))
        .collect();
    if groups.is_empty() || xa.len() < 2 || yb.len() < 2 {
        return Ok(());
    }
    let label = |v: &f64| format!("{v:+.2}");
    for (file, title, faulty, stat) in [
        (
            format!("false_alarm_heatmap_{a}_{b}.png"),
            format!("False alarms of fault-free runs [%] over the {a} × {b} grid"),
            false,
            (|r: &RunRow| r.false_alarm) as fn(&RunRow) -> bool,
        ),
        (
            format!("detection_heatmap_{a}_{b}.png"),
            format!("Detection rate of faulty runs [%] over the {a} × {b} grid"),
            true,
            |r: &RunRow| r.detected,
        ),
    ] {
        let panels: Vec<HeatmapPanel> = groups
            .iter()
            .filter_map(|(p, f)| {
                let sel =
                    |r: &&RunRow| r.fault.is_some() == faulty && &r.plant == p && &r.fidelity == f;
                let values: Vec<Vec<f64>> = yb
                    .iter()
                    .map(|y| {
                        xa.iter()
                            .map(|x| {
                                let cell: Vec<&RunRow> = rows
                                    .iter()
                                    .filter(sel)
                                    .filter(|r| {
                                        r.mismatch.get(a) == Some(x) && r.mismatch.get(b) == Some(y)
                                    })
                                    .collect();
                                if cell.is_empty() {
                                    f64::NAN
                                } else {
                                    100.0 * cell.iter().filter(|r| stat(r)).count() as f64
                                        / cell.len() as f64
                                }
                            })
                            .collect()
                    })
                    .collect();
                values
                    .iter()
                    .flatten()
                    .any(|v| v.is_finite())
                    .then(|| HeatmapPanel {
                        title: format!("{p} / {f}"),
                        values,
                    })
            })
            .collect();
        if panels.is_empty() {
            continue;
        }
        let size = (
            560 * panels.len() as u32 + 40,
            120 + 60 * yb.len() as u32 + 40,
        );
        let map = Heatmap {
            title,
            x_name: a.to_string(),
            xs: xa.iter().map(label).collect(),
            y_name: b.to_string(),
            ys: yb.iter().map(label).collect(),
            panels,
            max: 100.0,
        };
        let img = heatmap(&map, size).with_context(|| file.to_string())?;
        let png = img.encode_png().with_context(|| file.to_string())?;
        write_atomic(&cdir.join(&file), &png)?;
    }
    Ok(())
}

fn draw(
    cdir: &Path,
    file: &str,
    title: &str,
    xs: &[f64],
    panels: Vec<Panel>,
    size: (u32, u32),
) -> Result<()> {
    let mut c = StateChart::new(title, xs, panels);
    c.time_label = "relative mismatch δ [-]".into();
    let img = state_chart(&c, size).with_context(|| file.to_string())?;
    let png = img.encode_png().with_context(|| file.to_string())?;
    write_atomic(&cdir.join(file), &png)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn success_rates_carry_their_lower_bound() {
        // No miss in n runs: the bound is 0.05^(1/n).
        assert_eq!(rate_with_lower_bound(300, 300), "100.0 % (≥ 99.0 %)");
        assert_eq!(rate_with_lower_bound(405, 405), "100.0 % (≥ 99.3 %)");
        // One miss in ten: P(X ≤ 1 | 10, 0.394) = 0.05.
        assert_eq!(rate_with_lower_bound(9, 10), "90.0 % (≥ 60.6 %)");
        assert_eq!(rate_with_lower_bound(0, 0), "–");
    }
}
