//! `report.md`: the campaign's tables.

use super::comparison::comparison_md;
use super::csv::QUALITY_COLUMNS;
use super::*;
use crate::record::quality::ReconfigQuality;
use std::collections::BTreeMap;
use std::fmt::Write;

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
            for (a, rs) in by_amount(&faulty, p, f, g) {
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
            for (a, rs) in by_amount(&faulty, p, f, g) {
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

/// The faulty rows of one plant, fidelity and fault group, by their amount of mismatch.
fn by_amount<'a>(
    faulty: &[&'a RunRow],
    plant: &str,
    fidelity: &str,
    group: &str,
) -> BTreeMap<Key, Vec<&'a RunRow>> {
    let mut by: BTreeMap<Key, Vec<&RunRow>> = BTreeMap::new();
    for r in faulty
        .iter()
        .filter(|r| r.plant == plant && r.fidelity == fidelity && fault_group(r) == group)
    {
        by.entry(Key(amount(r))).or_default().push(r);
    }
    by
}
