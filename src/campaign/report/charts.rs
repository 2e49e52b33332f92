//! `charts/*.png`: rates and delays against mismatch, and heatmaps over pairs of keys.

use super::*;
use anyhow::Context;
use flatbed_render::{
    Heatmap, HeatmapPanel, Panel, Series, StateChart, heatmap, palette, state_chart,
};

/// One chart: a panel per (plant, fidelity) or per mismatch key, x = signed mismatch value.
pub(super) fn write(dir: &Path, rows: &[RunRow]) -> Result<()> {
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
