//! `summary.csv`: one row per run, by index.

use super::mismatch_keys;
use crate::campaign::journal::RunRow;
use crate::record::quality::ReconfigQuality;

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
pub(super) type QualityField = fn(&ReconfigQuality) -> Option<f64>;

/// The reconfiguration quality's columns of `summary.csv` (named as in `summary.json`'s
/// `reconfiguration_quality`, in the watched state's unit unless named otherwise); empty for a
/// run without it.
pub(super) const QUALITY_COLUMNS: [(&str, QualityField); 8] = [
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
