//! How robust are the signature tables? Runs the thesis reproduction of one system with several
//! noise seeds and prints, per cell, how often the residual fired and its smallest and largest
//! peak |r|/threshold after the onset.
//!
//! Run: `cargo run --release --example signatures_over_seeds -- quadrotor 5`
//! (or `three-tank`; the number is how many seeds).

use anyhow::{Context, Result, bail};
use flatbed::experiments;
use flatbed::scenario::Fidelity;

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "quadrotor".into());
    let seeds: u64 = args.next().map_or(Ok(5), |s| s.parse())?;
    let system = flatbed::systems::builtin(&id).with_context(|| format!("unknown system {id}"))?;
    let base = flatbed::systems::scenario_of(system)?;
    let mut reps = Vec::new();
    for seed in 0..seeds {
        let mut sc = base.clone();
        sc.seed = base.seed + seed;
        reps.push(experiments::reproduce(
            system,
            &sc,
            &Fidelity::analytical(),
        )?);
    }
    if reps.first().is_none_or(|r| r.experiments.is_empty()) {
        bail!("system {id} has no thesis experiments");
    }
    for (e, exp) in reps[0].experiments.iter().enumerate() {
        println!("{} over {seeds} seeds: fired/seeds (min–max peak)", exp.id);
        for (f, fault) in exp.faults.iter().enumerate() {
            print!("{fault:<5}");
            for r in 0..exp.residuals.len() {
                let fired: usize = reps
                    .iter()
                    .map(|rep| usize::from(rep.experiments[e].signatures[f][r]))
                    .sum();
                let peaks = reps
                    .iter()
                    .map(|rep| rep.experiments[e].peak_normalized[f][r]);
                let (lo, hi) = peaks.fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
                    (lo.min(p), hi.max(p))
                });
                print!("  {}: {fired}/{seeds} ({lo:.2}–{hi:.2})", exp.residuals[r]);
            }
            let isolated: Vec<String> = reps
                .iter()
                .map(|rep| rep.experiments[e].isolated[f].to_string())
                .collect();
            println!("  isolated {isolated:?}");
        }
        let alarms = reps
            .iter()
            .filter(|rep| rep.experiments[e].false_alarm_before_onset)
            .count();
        println!("false alarms before onset: {alarms}/{seeds}\n");
    }
    Ok(())
}
