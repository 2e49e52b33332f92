//! The commands that analyse a system without running it: `systems`, `flatness`,
//! `isolability`.

use crate::systems::{self, Registry};
use anyhow::Result;

/// `flatbed flatness`: the numerical flatness search of a system, as a table.
pub(super) fn flatness(
    registry: &Registry,
    id: &str,
    samples: u64,
    max_order: u64,
) -> Result<bool> {
    let system = registry.get(id)?;
    let sc = systems::scenario_of(system)?;
    let settings = flatbed_ftc::FlatnessSettings {
        samples: usize::try_from(samples)?,
        max_order: usize::try_from(max_order)?,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let table = system.flatness(&sc, &settings)?;
    println!(
        "{id}: candidate flat outputs ({} states, {} inputs; {} candidates in {:.2} s)",
        system.info().states.len(),
        system.info().inputs.len(),
        table.rows.len(),
        t.elapsed().as_secs_f64()
    );
    let flat: Vec<&str> = table
        .rows
        .iter()
        .filter(|r| r.flat)
        .map(|r| r.label.as_str())
        .collect();
    let shown: Vec<&systems::FlatnessRow> = if table.rows.len() > 40 {
        // Large searches: the flat ones and a few rejected ones.
        let mut v: Vec<_> = table.rows.iter().filter(|r| r.flat).collect();
        v.extend(table.rows.iter().filter(|r| !r.flat).take(5));
        v
    } else {
        table.rows.iter().collect()
    };
    println!(
        "{:<40} {:<5} {:<5} {:>9} {:>9}",
        "candidate", "flat", "order", "holds", "singular"
    );
    for r in &shown {
        println!(
            "{:<40} {:<5} {:<5} {:>8.0}% {:>4}/{:<4}",
            r.label,
            if r.flat { "yes" } else { "no" },
            r.order.map_or("-".into(), |o| o.to_string()),
            100.0 * r.fraction,
            r.singular_samples,
            r.samples
        );
    }
    if shown.len() < table.rows.len() {
        println!(
            "… {} more candidates, none flat",
            table.rows.len() - shown.len()
        );
    }
    for set in &system.info().sets {
        println!(
            "set {} = {} [{}]",
            set.name,
            set.outputs,
            set.output_units.join(", ")
        );
    }
    println!(
        "flat: {}",
        if flat.is_empty() {
            "none".into()
        } else {
            flat.join(", ")
        }
    );
    Ok(true)
}

/// `flatbed isolability`: per combination of sets, the structural signature table and what it
/// can detect and isolate, and which faults it tells apart from the system's disturbances (and
/// which candidate sensor would); then the MSO analysis.
pub(super) fn isolability(registry: &Registry, id: &str, sets: &[String]) -> Result<bool> {
    let system = registry.get(id)?;
    let sc = systems::scenario_of(system)?;
    let names = system.info().set_names();
    let combos: Vec<Vec<String>> = if sets.is_empty() {
        let mut c: Vec<Vec<String>> = names.iter().map(|n| vec![n.clone()]).collect();
        if names.len() > 1 {
            c.push(names.clone());
        }
        c
    } else {
        sets.iter()
            .map(|s| s.split(',').map(|n| n.trim().to_string()).collect())
            .collect()
    };
    let study = system.isolability(&sc, &combos)?;
    for (i, case) in study.cases.iter().enumerate() {
        println!("{id}, sets {}:", case.sets.join(" + "));
        print!("{:<8}", "fault");
        for r in &case.table.residuals {
            print!("{r:>12}");
        }
        println!();
        for (f, row) in case.table.cells.iter().enumerate() {
            print!("{:<8}", case.table.faults[f].label);
            for e in row {
                print!("{:>12}", flatbed_ftc::SignatureTable::symbol(*e));
            }
            println!();
        }
        println!("{}", case.report);
        if let Some(d) = &case.disturbances {
            println!(
                "faults against disturbances (unknown inputs; {} operating points: the \
                 reference's probes and the fault onset):\n{d}",
                d.points
            );
        }
        if let Some(prev) = study.cases[..i]
            .iter()
            .find(|p| p.sets.iter().all(|s| case.sets.contains(s)))
        {
            println!(
                "adding {} to {}: {}",
                case.sets
                    .iter()
                    .filter(|s| !prev.sets.contains(s))
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(" + "),
                prev.sets.join(" + "),
                prev.report.diff(&case.report)
            );
        }
        println!();
    }
    println!(
        "structural analysis (every monitored sensor and actuator; {} MSO sets):\n{}",
        study.mso.msos.len(),
        study.mso
    );
    Ok(true)
}

/// `flatbed systems`: every system of the registry, described.
pub(super) fn list_systems(registry: &Registry) -> Result<bool> {
    for s in registry.iter() {
        print!("{}", systems::describe(s)?);
    }
    Ok(true)
}
