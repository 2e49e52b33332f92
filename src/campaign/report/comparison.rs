//! The per-design FDI metrics (`metrics.json` and the report's comparison table).

use super::*;
use std::collections::BTreeMap;
use std::fmt::Write;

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
pub(super) fn rate_with_lower_bound(k: usize, n: usize) -> String {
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
pub(super) fn comparison_md(s: &mut String, lines: &[Comparison]) {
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
