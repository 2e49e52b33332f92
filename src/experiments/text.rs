//! The reproduction as text, in the thesis' layout.

use super::*;
use std::fmt::Write;

impl Reproduction {
    /// The tables in the thesis' layout, for people.
    pub fn render_text(&self) -> String {
        let mut s = String::new();
        for (case, th) in &self.thresholds {
            let _ = writeln!(
                s,
                "Thresholds {case} (margin {} × worst of {} fault-free runs):",
                th.margin,
                th.runs.len()
            );
            for (n, v) in th.residuals.iter().zip(&th.values) {
                let _ = writeln!(s, "  {n:<10} {v:.3e}");
            }
        }
        for e in &self.experiments {
            let _ = writeln!(
                s,
                "\n{} — signatures (peak |r|/threshold after onset), isolated",
                e.id
            );
            let _ = write!(s, "{:<6}", "fault");
            for r in &e.residuals {
                let _ = write!(s, "{r:>16}");
            }
            let _ = writeln!(s, "   isolated");
            for (i, f) in e.faults.iter().enumerate() {
                let _ = write!(s, "{f:<6}");
                for (b, p) in e.signatures[i].iter().zip(&e.peak_normalized[i]) {
                    let _ = write!(s, "{:>16}", format!("{b} ({p:.2})"));
                }
                let _ = writeln!(s, "   {}", e.isolated[i]);
            }
            let _ = writeln!(
                s,
                "false alarm before onset: {}",
                e.false_alarm_before_onset
            );
            render_isolation_table(&mut s, e);
        }
        for p in &self.motion_plans {
            render_motion_plan(&mut s, p);
        }
        if !self.reconfiguration.is_empty() {
            let _ = writeln!(
                s,
                "\nReconfiguration ({}):",
                self.reconfiguration
                    .first()
                    .map_or("", |r| r.metric.as_str())
            );
        }
        for r in &self.reconfiguration {
            let _ = writeln!(
                s,
                "  {:<32} without {:.4} {}  with {:.4} {} ({})",
                r.id, r.error_without, r.unit, r.error_with, r.unit, r.method
            );
            if let (Some(m), Some(x)) = (&r.other_method, &r.other_exit) {
                let other = r
                    .other_error
                    .map_or("—".to_string(), |e| format!("{e:.4} {}", r.unit));
                let _ = writeln!(s, "  {:<32} other method {m}: {other} ({x})", "");
            }
        }
        if !self.strategy.is_empty() {
            let _ = writeln!(s, "\nStrategy from the estimated amplitude:");
            for r in &self.strategy {
                let est = r
                    .estimated_deg
                    .map_or("—".to_string(), |e| format!("{e:.2}°"));
                let _ = writeln!(
                    s,
                    "  {} {:.1}°: estimated {est}, chose {}, band says {}, position RMS {:.3} m ({})",
                    r.fault, r.amplitude_deg, r.strategy, r.expected, r.position_rms_m, r.exit
                );
            }
        }
        s
    }
}

/// The signature table the isolation uses and what it can tell apart: faults with equal rows
/// form one ambiguity class (isolated as `Fa|Fb`), an all-zero row is not detectable.
fn render_isolation_table(s: &mut String, e: &Experiment) {
    let _ = writeln!(
        s,
        "signature table used for isolation (1: the residual reads the fault):"
    );
    let _ = write!(s, "{:<6}", "fault");
    for r in &e.residuals {
        let _ = write!(s, "{r:>16}");
    }
    let _ = writeln!(s);
    for (f, row) in e.faults.iter().zip(&e.structural) {
        let _ = write!(s, "{f:<6}");
        for c in row {
            let _ = write!(s, "{c:>16}");
        }
        let _ = writeln!(s);
    }
    let mut classes: Vec<(Vec<String>, &Vec<String>)> = Vec::new();
    for (f, row) in e.faults.iter().zip(&e.structural) {
        match classes.iter_mut().find(|(_, r)| *r == row) {
            Some((members, _)) => members.push(f.clone()),
            None => classes.push((vec![f.clone()], row)),
        }
    }
    let hidden: Vec<&str> = classes
        .iter()
        .filter(|(_, r)| r.iter().all(|c| c == "0"))
        .flat_map(|(m, _)| m.iter().map(String::as_str))
        .collect();
    let ambiguous: Vec<String> = classes
        .iter()
        .filter(|(m, r)| m.len() > 1 && !r.iter().all(|c| c == "0"))
        .map(|(m, _)| m.join("|"))
        .collect();
    let isolable: Vec<&str> = classes
        .iter()
        .filter(|(m, r)| m.len() == 1 && !r.iter().all(|c| c == "0"))
        .map(|(m, _)| m[0].as_str())
        .collect();
    let list = |v: &[&str]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(s, "isolable by the table: {}", list(&isolable));
    let _ = writeln!(
        s,
        "not isolable from each other (equal rows): {}",
        if ambiguous.is_empty() {
            "none".to_string()
        } else {
            ambiguous.join("; ")
        }
    );
    if !hidden.is_empty() {
        let _ = writeln!(s, "not detectable by the table: {}", hidden.join(", "));
    }
}

/// The planned motion as a table, about one row per second of plan.
fn render_motion_plan(s: &mut String, p: &MotionPlan) {
    let _ = writeln!(s, "\n{} — {}", p.id, p.about);
    let _ = write!(s, "{:>8}", "t (s)");
    for (n, u) in p.names.iter().zip(&p.units) {
        let _ = write!(s, "{:>14}", format!("{n} ({u})"));
    }
    let _ = writeln!(s);
    let every = (p.time_s.len() / 12).max(1);
    let last = p.time_s.len().saturating_sub(1);
    for (i, (t, v)) in p.time_s.iter().zip(&p.values).enumerate() {
        if i % every != 0 && i != last {
            continue;
        }
        let _ = write!(s, "{t:>8.2}");
        for x in v {
            let _ = write!(s, "{x:>14.4}");
        }
        let _ = writeln!(s);
    }
}
