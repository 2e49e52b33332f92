//! The commands that run scenarios: `run`, `thresholds`, `reproduce`.

use crate::design::DesignOptions;
use crate::experiments::{self, Reproduction};
use crate::scenario::{Fidelity, Scenario};
use crate::systems::{self, Registry, System};
use crate::{artifacts, runner};
use anyhow::{Result, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

fn load_scenario(registry: &Registry, path: Option<&Path>) -> Result<Scenario> {
    match path {
        Some(p) => registry.load(p),
        None => Ok(registry.default_scenario()?),
    }
}

/// `flatbed run`: one run into its output directory, and a few lines for people.
pub(super) fn run(
    registry: &Registry,
    scenario: Option<&Path>,
    out: Option<&Path>,
    pictures: Option<&artifacts::PictureArgs>,
) -> Result<bool> {
    let sc = load_scenario(registry, scenario)?;
    let system = registry.system_of(&sc)?;
    // Refused before the design's work (run_into_dir checks it again).
    if let Some(p) = pictures {
        p.check_frames(sc.duration_s)?;
    }
    let out_dir = out.map_or_else(|| PathBuf::from("out").join(&sc.name), Path::to_path_buf);
    if sc.ftc.thresholds.is_none() {
        eprintln!("making the FTC design (no `ftc.thresholds` file given)…");
    }
    let done = runner::run_into_dir(
        system,
        &sc,
        &out_dir,
        || {
            let design = runner::design_for(system, &sc, scenario)?;
            for w in design.fault_warnings(system.info(), &sc) {
                eprintln!("warning: {w}");
            }
            Ok(design)
        },
        pictures,
        &mut crate::record::NoRecorder,
    )?;
    if let Some(line) = done
        .pictures
        .as_ref()
        .zip(pictures)
        .and_then(|(p, args)| p.frames_line(&out_dir, args.fps))
    {
        eprintln!("{line}");
    }
    let summary = &done.summary;
    println!(
        "{}: {} at t = {:.1} s; detected {}, isolated {}, reconfigured {}",
        sc.name,
        summary.exit,
        summary.t_end_s,
        summary
            .detection_t_s
            .map_or("never".to_string(), |t| format!("at {t:.1} s")),
        summary.isolated,
        summary
            .reconfiguration
            .map_or("no".to_string(), |r| format!("at {:.1} s", r.t_s)),
    );
    for t in &summary.tracking {
        println!(
            "  {}: RMS tracking error {:.4}, final |error| {:.4}",
            t.state, t.rms, t.final_abs_error
        );
    }
    println!("outputs in {}", out_dir.display());
    Ok(summary.exit.is_completed())
}

/// `flatbed thresholds`: makes and saves a scenario's FTC design.
pub(super) fn thresholds(
    registry: &Registry,
    scenario: &Path,
    out: Option<PathBuf>,
    seeds: u64,
) -> Result<bool> {
    let sc = registry.load(scenario)?;
    let options = DesignOptions {
        calibration_seeds: seeds,
        ..DesignOptions::default()
    };
    let design = registry.system_of(&sc)?.design(&sc, &options)?;
    let path = out.unwrap_or_else(|| scenario.with_extension("thresholds.json"));
    design.save(&path)?;
    let params = design.decision_params();
    for (i, (n, v)) in design
        .thresholds
        .residuals
        .iter()
        .zip(&design.thresholds.values)
        .enumerate()
    {
        match params.and_then(|p| p.get(i)) {
            Some(p) => println!("{n:<12} {v:.4e}  {}", serde_json::to_string(p)?),
            None => println!("{n:<12} {v:.4e}"),
        }
    }
    if let Some(c) = &design.calibration {
        println!(
            "rule {}, protocol {}, target {} per run (margin {})",
            serde_json::to_string(&c.rule)?,
            serde_json::to_string(&c.protocol)?,
            c.target.per_run,
            c.target.margin
        );
        println!("false alarms on the training runs: {}", c.training);
        for r in &c.training.alarmed_runs {
            println!("  alarmed: {r}");
        }
        match &c.held_out {
            Some(h) => {
                println!("false alarms on held-out runs:    {h}");
                for r in &h.alarmed_runs {
                    println!("  alarmed: {r}");
                }
            }
            None => println!("no held-out runs (the thesis protocol)"),
        }
    }
    if let Some(c) = &design.reconfiguration_check {
        print!("{}", c.report());
    }
    if let Some(c) = &design.capabilities {
        print!("{}", c.report());
    }
    for w in design.fault_warnings(registry.system_of(&sc)?.info(), &sc) {
        eprintln!("warning: {w}");
    }
    println!("saved {}", path.display());
    Ok(true)
}

/// `flatbed reproduce`: the thesis experiments of one system, or of every system that has
/// them (`all`).
pub(super) fn reproduce(
    registry: &Registry,
    system: &str,
    json: bool,
    fidelity: &str,
    charts: Option<&Path>,
) -> Result<bool> {
    let chosen: Vec<&dyn System> = if system == "all" {
        registry.iter().collect()
    } else {
        match registry.find(system) {
            Some(s) => vec![s],
            None => {
                bail!(
                    "no system `{system}`; known: {}, all",
                    registry.ids().join(", ")
                );
            }
        }
    };
    // The systems in parallel (each reproduction is deterministic), joined in registry order.
    let reps = chosen
        .par_iter()
        .map(|&s| {
            let f = if fidelity == Fidelity::ANALYTICAL {
                Fidelity::analytical()
            } else if system == "all" {
                s.info()
                    .high_fidelity
                    .map_or_else(Fidelity::analytical, Fidelity::named)
            } else if s.info().has_fidelity(fidelity) {
                Fidelity::named(fidelity)
            } else {
                bail!("--fidelity {fidelity} does not apply to {}", s.info().id);
            };
            let base = systems::scenario_of(s)?;
            experiments::reproduce(s, &base, &f)
        })
        .collect::<Result<Vec<_>>>()?;
    let rep = reps.into_iter().reduce(Reproduction::join);
    let Some(rep) = rep else {
        bail!("no system to reproduce");
    };
    if let Some(dir) = charts {
        for f in rep.write_signature_charts(dir)? {
            eprintln!("wrote {}", f.display());
        }
    }
    if json {
        println!("{}", serde_json::to_string(&rep)?);
    } else {
        print!("{}", rep.render_text());
    }
    Ok(true)
}
