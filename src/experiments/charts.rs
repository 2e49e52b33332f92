//! The reproduction's charts: signature matrices, planned motions, reconfiguration
//! comparisons.

use super::*;

impl Reproduction {
    /// Writes one signature matrix per experiment (fired pattern, isolated label per row, peaks)
    /// to `dir/<id with / replaced by _>.png`; returns the files written.
    pub fn write_signature_charts(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
        use flatbed_render::{Signature, SignatureTable as Chart, signature_table};
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating directory {}", dir.display()))?;
        let mut files = Vec::new();
        for e in &self.experiments {
            let chart = Chart {
                title: format!(
                    "{} ({}): fired after onset; peak |r|/threshold",
                    e.id, e.fidelity
                ),
                faults: e
                    .faults
                    .iter()
                    .zip(&e.isolated)
                    .map(|(f, i)| format!("{f} → {i}"))
                    .collect(),
                residuals: e.residuals.clone(),
                cells: e
                    .signatures
                    .iter()
                    .map(|r| {
                        r.iter()
                            .map(|&b| {
                                if b == 1 {
                                    Signature::One
                                } else {
                                    Signature::Zero
                                }
                            })
                            .collect()
                    })
                    .collect(),
                peaks: Some(e.peak_normalized.clone()),
            };
            let rows = u32::try_from(e.faults.len()).unwrap_or(8);
            let image = signature_table(&chart, (1280, 160 + 70 * rows))
                .map_err(|err| anyhow::anyhow!("{}: {err}", e.id))?;
            let path = dir.join(format!("{}.png", e.id.replace('/', "_")));
            image
                .write_png(&path)
                .map_err(|err| anyhow::anyhow!("{}: {err}", path.display()))?;
            files.push(path);
        }
        files.extend(self.write_comparison_charts(dir)?);
        files.extend(self.write_motion_plan_charts(dir)?);
        Ok(files)
    }

    /// Writes one chart per reconfiguration comparison: one panel per compared state, with the
    /// reference and the true state without and with reconfiguration (tanks: levels; quadrotor:
    /// position errors true − reference, whose centimetres would vanish on a metre scale).
    fn write_comparison_charts(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
        use flatbed_render::{Color, Panel, Series, StateChart, state_chart};
        let mut files = Vec::new();
        for c in &self.comparisons {
            let as_error = c.as_error;
            let minus =
                |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, r)| x - r).collect::<Vec<f64>>();
            let panels = c
                .states
                .iter()
                .map(
                    |ComparedState {
                         name,
                         unit,
                         reference,
                         without,
                         with,
                     }| {
                        let (r, wo, w, label) = if as_error {
                            (
                                vec![0.0; reference.len()],
                                minus(without, reference),
                                minus(with, reference),
                                format!("{name} − ref ({unit})"),
                            )
                        } else {
                            (
                                reference.clone(),
                                without.clone(),
                                with.clone(),
                                format!("{name} ({unit})"),
                            )
                        };
                        Panel {
                            title: name.clone(),
                            y_label: label,
                            series: vec![
                                Series::reference("reference", r),
                                Series::new(
                                    "without reconfiguration",
                                    wo,
                                    Color::srgb(214, 39, 40),
                                ),
                                Series::new("with reconfiguration", w, Color::srgb(31, 119, 180)),
                            ],
                        }
                    },
                )
                .collect();
            let switch = c
                .switch_t_s
                .map_or("no switch".to_string(), |t| format!("switch at {t:.1} s"));
            let mut chart = StateChart::new(
                format!("{}: without and with reconfiguration ({switch})", c.id),
                &c.time,
                panels,
            );
            chart.fault_onset = Some(c.onset_s);
            let rows = u32::try_from(c.states.len()).unwrap_or(3);
            let image =
                state_chart(&chart, (1280, 120 + 260 * rows)).with_context(|| c.id.to_string())?;
            let path = dir.join(format!("{}.png", c.id.replace('/', "_")));
            image
                .write_png(&path)
                .with_context(|| path.display().to_string())?;
            files.push(path);
        }
        Ok(files)
    }
}

impl Reproduction {
    /// Writes one chart per planned motion (thesis Figs. 1.3/1.4): one panel per state and
    /// input over time.
    fn write_motion_plan_charts(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
        use flatbed_render::{Panel, Series, StateChart, state_chart};
        let mut files = Vec::new();
        for p in &self.motion_plans {
            let panels = p
                .names
                .iter()
                .zip(&p.units)
                .enumerate()
                .map(|(k, (n, u))| Panel {
                    title: n.clone(),
                    y_label: format!("{n} ({u})"),
                    series: vec![Series::reference(
                        "planned",
                        p.values.iter().map(|v| v[k]).collect(),
                    )],
                })
                .collect();
            let chart = StateChart::new(format!("{}: {}", p.id, p.about), &p.time_s, panels);
            let rows = u32::try_from(p.names.len()).unwrap_or(5);
            let image =
                state_chart(&chart, (1280, 120 + 200 * rows)).with_context(|| p.id.to_string())?;
            let path = dir.join(format!("{}.png", p.id.replace('/', "_")));
            image
                .write_png(&path)
                .with_context(|| path.display().to_string())?;
            files.push(path);
        }
        Ok(files)
    }
}
