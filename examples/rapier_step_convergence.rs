//! The Rapier quadrotor's step by convergence: how far the closed loop's true trajectory moves
//! from a fine-step reference (16 solver substeps per 1 ms Rapier step) when the plant is
//! integrated more coarsely, and whether detection and isolation change. The reference is the
//! same plant: the mixer, the motor lag and the wind run once per Rapier step (1 ms) in every
//! setting, only the rigid body's integration is finer, so the error measured is the
//! integrator's.
//!
//! ```text
//! cargo run --release --example rapier_step_convergence [-- --seeds N]
//! ```
//!
//! 1. **Trajectories.** The shipped Rapier scenarios (`assets/scenarios/*rapier*.toml`: the
//!    manoeuvre and the +3° θ sensor bias at 50 s), the same without a fault, and with each rotor
//!    losing 30 % of its thrust at 50 s (rotors as hypotheses, as in
//!    `tests/quadrotor_reproduction.rs`). Same noise seeds in every setting, so the runs differ
//!    only by the plant's integration. Reported: the largest position error ‖p − p_ref‖ and the
//!    largest attitude error max(|Δψ|, |Δθ|, |Δφ|) over the whole run, against a tenth of the
//!    sensors' σ (position 2 mm, angles 1.7 mrad), and the detection and isolation.
//! 2. **FDI over `robust-fdi.toml`.** Its Rapier rows (the thesis' faults over the ±20 % mass box;
//!    `--seeds N` takes the first N noise seeds of 12), run in every setting with the campaign's
//!    design: detected and isolated as in the reference, row by row.
//!
//! The README's "Rapier step" section holds the table this prints and the setting chosen.

use anyhow::{Context, Result};
use flatbed::campaign::{self, Campaign, RunSpec};
use flatbed::record::Records;
use flatbed::scenario::{FaultSection, Scenario};
use flatbed::summary::RunSummary;
use flatbed::toml_path::KeyPath;
use flatbed_ftc::Isolation;
use flatbed_physics::FaultKind;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One plant step setting: solver substeps per Rapier step, and the Rapier step, s.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Setting {
    substeps: usize,
    physics_dt_s: f64,
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} substep(s) × {} ms",
            self.substeps,
            self.physics_dt_s * 1e3
        )
    }
}

/// The Rapier step of every shipped scenario, s (`quadrotor.rapier.physics_dt_s`).
const PHYSICS_DT_S: f64 = 1e-3;

const REFERENCE: Setting = Setting {
    substeps: 16,
    physics_dt_s: PHYSICS_DT_S,
};

/// The settings compared with the reference: 1, 2, 4 and 8 substeps at the shipped 1 ms step.
fn settings() -> Vec<Setting> {
    [1, 2, 4, 8]
        .map(|substeps| Setting {
            substeps,
            physics_dt_s: PHYSICS_DT_S,
        })
        .to_vec()
}

/// The scenario with the Rapier plant stepped at `s` (validated).
fn with_setting(sc: &Scenario, s: Setting) -> Result<Scenario> {
    let system = flatbed::systems::builtin_of(sc)?;
    let set = |sc: &Scenario, key: &str, v: toml::Value| -> Result<Scenario> {
        let path = KeyPath::parse(key).context("key path")?;
        Ok(sc.with_value(system, &path, v)?)
    };
    let sc = set(
        sc,
        "quadrotor.rapier.solver_substeps",
        toml::Value::Integer(s.substeps as i64),
    )?;
    set(
        &sc,
        "quadrotor.rapier.physics_dt_s",
        toml::Value::Float(s.physics_dt_s),
    )
}

/// Largest position error (m) and attitude error (rad) of the true states in `a` against the
/// reference `r`; infinite when their lengths differ (one run ended early).
fn errors(a: &Records, r: &Records) -> (f64, f64) {
    if a.rows() != r.rows() {
        return (f64::INFINITY, f64::INFINITY);
    }
    (0..a.rows()).fold((0.0, 0.0), |(p, q), i| {
        let d = |k: usize| a.true_at(i, k) - r.true_at(i, k);
        let dp = (d(0).powi(2) + d(1).powi(2) + d(2).powi(2)).sqrt();
        let da = (6..9).map(|k| d(k).abs()).fold(0.0, f64::max);
        (f64::max(p, dp), f64::max(q, da))
    })
}

fn fdi(s: &RunSummary) -> (bool, Isolation) {
    (s.detection_t_s.is_some(), s.isolated.clone())
}

struct Case {
    name: String,
    sc: Scenario,
    design: flatbed::design::FtcDesign,
}

fn cases(root: &Path) -> Result<Vec<Case>> {
    let mut shipped: Vec<PathBuf> = std::fs::read_dir(root.join("assets/scenarios"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().contains("rapier"))
        .collect();
    shipped.sort();
    let mut out = Vec::new();
    for path in shipped {
        let sc = Scenario::load(&path, &flatbed::systems::Registry::builtin())?;
        let design = flatbed::runner::design_for(
            flatbed::systems::builtin_of(&sc).expect("built-in system"),
            &sc,
            Some(&path),
        )?;
        let stem = path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        let mut free = sc.clone();
        free.faults.clear();
        out.push(Case {
            name: format!("{stem}, fault-free"),
            sc: free,
            design: design.clone(),
        });
        out.push(Case {
            name: format!("{stem}, shipped fault"),
            sc: sc.clone(),
            design,
        });
        let mut rotors = sc.clone();
        rotors.ftc.extra_hypotheses = ["rotor1", "rotor2", "rotor3", "rotor4"]
            .map(String::from)
            .to_vec();
        let design = flatbed::runner::design_for(
            flatbed::systems::builtin_of(&rotors).expect("built-in system"),
            &rotors,
            None,
        )?;
        for rotor in 1..=4 {
            let mut run = rotors.clone();
            run.faults = vec![FaultSection::step(
                &format!("rotor{rotor}"),
                FaultKind::Multiplicative,
                -0.3,
                50.0,
            )];
            out.push(Case {
                name: format!("{stem}, rotor {rotor} −30 %"),
                sc: run,
                design: design.clone(),
            });
        }
    }
    Ok(out)
}

fn main() -> Result<()> {
    let seeds: usize = match std::env::args().skip_while(|a| a != "--seeds").nth(1) {
        Some(n) => n.parse().context("--seeds N")?,
        None => 12,
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let all: Vec<Setting> = std::iter::once(REFERENCE).chain(settings()).collect();

    // 1. Trajectories.
    let cases = cases(root)?;
    let jobs: Vec<(usize, usize)> = (0..cases.len())
        .flat_map(|c| (0..all.len()).map(move |s| (c, s)))
        .collect();
    let runs: Vec<(Records, RunSummary, f64)> = jobs
        .par_iter()
        .map(|&(c, s)| {
            let case = &cases[c];
            let sc = with_setting(&case.sc, all[s])?;
            let mut rec = Records::default();
            let t0 = Instant::now();
            let summary = flatbed::systems::builtin_of(&sc)
                .expect("built-in system")
                .run(&sc, &case.design, &mut rec)?;
            Ok((rec, summary, t0.elapsed().as_secs_f64()))
        })
        .collect::<Result<_>>()?;
    let at = |c: usize, s: usize| &runs[c * all.len() + s];
    println!("## Trajectories (largest error over the run against {REFERENCE})\n");
    println!("| setting | case | position error, mm | attitude error, mrad | detected, isolated |");
    println!("|---|---|---:|---:|---|");
    let mut worst = vec![(0.0_f64, 0.0_f64, true); all.len()];
    let mut cost = vec![0.0; all.len()];
    for (c, case) in cases.iter().enumerate() {
        let (r, rs, _) = at(c, 0);
        for s in 0..all.len() {
            let (x, xs, secs) = at(c, s);
            let (dp, da) = errors(x, r);
            let same = fdi(xs) == fdi(rs);
            worst[s] = (worst[s].0.max(dp), worst[s].1.max(da), worst[s].2 && same);
            cost[s] += secs;
            let (det, iso) = fdi(xs);
            println!(
                "| {} | {} | {:.4} | {:.4} | {}, {}{} |",
                all[s],
                case.name,
                dp * 1e3,
                da * 1e3,
                if det { "yes" } else { "no" },
                iso,
                if same { "" } else { " (≠ reference)" }
            );
        }
    }

    // 2. FDI over robust-fdi.toml's Rapier rows.
    let file = root.join("assets/campaigns/robust-fdi.toml");
    let mut camp = Campaign::load(&file, &flatbed::systems::Registry::builtin())?;
    camp.file.runs.compare_without_reconfiguration = false;
    let ths = campaign::thresholds(&camp)?;
    let rows: Vec<RunSpec> = camp
        .runs
        .iter()
        .filter(|r| r.fidelity.as_str() == "rapier" && r.replicate < seeds)
        .cloned()
        .collect();
    let mut outcomes: Vec<Vec<(bool, Isolation)>> = Vec::new();
    for &s in &all {
        let mut c = camp.clone();
        for b in 0..c.bases.len() {
            if c.bases[b].plant == "quadrotor" {
                c.bases[b] = with_setting(&c.bases[b], s)?;
            }
        }
        let o: Vec<(bool, Isolation)> = rows
            .par_iter()
            .map(|r| {
                let t = ths
                    .iter()
                    .find(|t| t.block == r.block && t.fidelity == r.fidelity)
                    .context("design of the run")?;
                let row = campaign::execute_one(&c, &t.design, r);
                Ok((row.detected, row.isolated))
            })
            .collect::<Result<_>>()?;
        outcomes.push(o);
    }

    println!(
        "\n## Summary ({} trajectory cases; {} Rapier rows of robust-fdi.toml, {seeds} seed(s) per point)\n",
        cases.len(),
        rows.len()
    );
    println!(
        "| setting | CPU per run vs reference | position error, mm (σ/10 = 0.2) | attitude error, \
         mrad (σ/10 = 0.17) | trajectory FDI = reference | robust-fdi rows = reference | \
         detected | isolated correctly |"
    );
    println!("|---|---:|---:|---:|---|---:|---:|---:|");
    for (s, setting) in all.iter().enumerate() {
        let same = outcomes[s]
            .iter()
            .zip(&outcomes[0])
            .filter(|(a, b)| a == b)
            .count();
        let detected = outcomes[s].iter().filter(|o| o.0).count();
        let correct = outcomes[s]
            .iter()
            .zip(&rows)
            .filter(|(o, r)| {
                let label = r
                    .fault
                    .as_ref()
                    .and_then(|f| {
                        camp.registry
                            .system_of(&camp.bases[r.block])
                            .ok()
                            .map(|sys| (sys, f))
                    })
                    .map(|(sys, f)| campaign::FaultTruth::of(sys, f, &r.fidelity).label);
                label.is_some_and(|l| o.1.is_exactly(&l))
            })
            .count();
        println!(
            "| {setting} | {:.2} | {:.4} | {:.4} | {} | {same}/{} | {detected}/{} | {correct}/{} |",
            cost[s] / cost[0],
            worst[s].0 * 1e3,
            worst[s].1 * 1e3,
            if worst[s].2 { "yes" } else { "no" },
            rows.len(),
            rows.len(),
            rows.len()
        );
    }
    Ok(())
}
