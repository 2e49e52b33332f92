//! `flatbed`: the command line of the flatness-based FTC testbed.

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use flatbed::design::DesignOptions;
use flatbed::experiments::{self, Reproduction};
use flatbed::record::NoRecorder;
use flatbed::scenario::{Fidelity, Scenario};
use flatbed::{artifacts, run_dir, runner, scenario, systems};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flatbed",
    version,
    about = "Headless testbed for flatness-based active fault-tolerant control"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs one scenario (default: the built-in quadrotor scenario) and writes its outputs.
    Run {
        /// Scenario file (TOML). Without it, the built-in default scenario runs.
        scenario: Option<PathBuf>,
        /// Output directory. Default: out/<scenario name>.
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        pictures: artifacts::PictureArgs,
    },
    /// Redraws trajectory.png and charts/*.png of a finished run (from timeseries.csv +
    /// summary.json, or from run.mcap alone) without simulating again.
    Render {
        /// The run's output directory.
        dir: PathBuf,
        #[command(flatten)]
        pictures: artifacts::PictureArgs,
    },
    /// Prints the topics, schemas, message counts, time range and metadata of an MCAP file.
    Inspect {
        /// The MCAP file (e.g. out/three-tank/run.mcap).
        file: PathBuf,
    },
    /// Makes the FTC design of a scenario (thresholds by the thesis protocol, signature table)
    /// and saves it as JSON; a scenario then uses it with `ftc.thresholds = "FILE"`.
    Thresholds {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output file. Default: <scenario>.thresholds.json beside the scenario.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Noise realisations per parameter variation.
        #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=1000))]
        seeds: u64,
    },
    /// Runs the thesis experiments and prints the signature tables and reconfiguration results.
    Reproduce {
        /// A system id (`flatbed systems` lists them), or `all`.
        system: String,
        /// Print exactly one JSON object on stdout instead of tables.
        #[arg(long)]
        json: bool,
        /// Plant fidelity of the experiments (designs are always made on the analytical model).
        /// With `all`, any fidelity but `analytical` means each system's higher-fidelity plant.
        #[arg(long, default_value = "analytical")]
        fidelity: String,
        /// Also draw each experiment's signature table and each reconfiguration comparison as a
        /// chart into this directory.
        #[arg(long)]
        charts: Option<PathBuf>,
    },
    /// Lists the built-in systems with their flat-output sets, residuals and fault hypotheses.
    Systems,
    /// Tests candidate flat outputs of a system numerically: every subset of as many states as
    /// inputs, then the system's own sets (rank of the jet map at sampled operating points).
    Flatness {
        /// A system id (`flatbed systems` lists them).
        system: String,
        /// Sample points per order.
        #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u64).range(1..=10000))]
        samples: u64,
        /// Highest jet order tried.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=6))]
        max_order: u64,
    },
    /// Prints what combinations of flat-output sets can detect and isolate (structural
    /// signature tables, ambiguity classes), how adding a set changes that, and the structural
    /// (MSO) analysis of the model as a cross-check.
    Isolability {
        /// A system id.
        system: String,
        /// A combination of sets, comma-separated (`alpha,beta`); repeat for several. Default:
        /// each set alone, then all of them.
        #[arg(long)]
        sets: Vec<String>,
    },
    /// Runs a campaign grid in parallel (resumable: finished runs in DIR are skipped); the
    /// shard from --shard, a Slurm array or a Kubernetes Indexed Job; or writes Slurm scripts.
    Campaign(flatbed::campaign::CampaignArgs),
    /// Joins the journals of campaign shards into one directory and writes its reports;
    /// refuses an incomplete set unless --allow-incomplete.
    Merge(flatbed::campaign::MergeArgs),
}

fn load_scenario(path: Option<&Path>) -> Result<Scenario> {
    match path {
        Some(p) => Scenario::load(p),
        None => Ok(scenario::default_scenario()?),
    }
}

fn run(
    scenario: Option<&Path>,
    out: Option<&Path>,
    pictures: &artifacts::PictureArgs,
) -> Result<bool> {
    let sc = load_scenario(scenario)?;
    let out_dir = out.map_or_else(|| PathBuf::from("out").join(&sc.name), Path::to_path_buf);
    let design = || {
        if sc.ftc.thresholds.is_none() {
            eprintln!("making the FTC design (no `ftc.thresholds` file given)…");
        }
        runner::design_for(&sc, scenario)
    };
    let done = run_dir::write_run(&sc, &out_dir, design, Some(pictures), &mut NoRecorder)?;
    let summary = done.summary;
    if let Some(line) = done
        .pictures
        .and_then(|report| report.frames_line(&out_dir, pictures.fps))
    {
        eprintln!("{line}");
    }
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

fn thresholds(scenario: &Path, out: Option<PathBuf>, seeds: u64) -> Result<bool> {
    let sc = Scenario::load(scenario)?;
    let options = DesignOptions {
        calibration_seeds: seeds,
        ..DesignOptions::default()
    };
    let design = sc.system()?.design(&sc, &options)?;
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
    println!("saved {}", path.display());
    Ok(true)
}

fn reproduce(system: &str, json: bool, fidelity: &str, charts: Option<&Path>) -> Result<bool> {
    let chosen: Vec<&'static dyn systems::System> = if system == "all" {
        systems::all().iter().map(AsRef::as_ref).collect()
    } else {
        match systems::find(system) {
            Some(s) => vec![s],
            None => {
                let ids: Vec<&str> = systems::all().iter().map(|s| s.info().id).collect();
                bail!("no system `{system}`; known: {}, all", ids.join(", "));
            }
        }
    };
    let mut rep: Option<Reproduction> = None;
    for s in chosen {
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
        let base = scenario::builtin(s)?;
        let r = experiments::reproduce(s, &base, &f)?;
        rep = Some(match rep {
            None => r,
            Some(acc) => acc.join(r),
        });
    }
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

fn system_by_id(id: &str) -> Result<&'static dyn systems::System> {
    systems::find(id).ok_or_else(|| {
        let ids: Vec<&str> = systems::all().iter().map(|s| s.info().id).collect();
        anyhow::anyhow!("no system `{id}`; known: {}", ids.join(", "))
    })
}

fn flatness(id: &str, samples: u64, max_order: u64) -> Result<bool> {
    let system = system_by_id(id)?;
    let sc = scenario::builtin(system)?;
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
    let shown: Vec<&flatbed::systems::FlatnessRow> = if table.rows.len() > 40 {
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

fn isolability(id: &str, sets: &[String]) -> Result<bool> {
    let system = system_by_id(id)?;
    let sc = scenario::builtin(system)?;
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

fn list_systems() -> Result<bool> {
    for s in systems::all() {
        print!("{}", systems::describe(s.as_ref())?);
    }
    Ok(true)
}

/// A private `XDG_RUNTIME_DIR` for this process, removed again on drop.
///
/// Mesa's Vulkan loader and drivers print "error: XDG_RUNTIME_DIR is invalid or not set" when
/// the variable is missing (containers, CI, cron); they only need it to name a directory.
struct RuntimeDir(Option<PathBuf>);

impl RuntimeDir {
    /// Creates `<temp>/flatbed-runtime-<pid>` (mode 0700) and points `XDG_RUNTIME_DIR` at it,
    /// unless the variable already names a directory. Must run while the process has a
    /// single thread.
    fn ensure() -> Self {
        let valid = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).is_dir());
        if valid {
            return Self(None);
        }
        let dir = std::env::temp_dir().join(format!("flatbed-runtime-{}", std::process::id()));
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        // An existing directory of that name (another user's, or stale) is not ours to use.
        if builder.create(&dir).is_err() {
            return Self(None);
        }
        #[allow(unsafe_code)]
        // SAFETY: called first thing in `main`, before any thread exists, so nothing can read
        // the environment concurrently.
        unsafe {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
        Self(Some(dir))
    }
}

impl Drop for RuntimeDir {
    fn drop(&mut self) {
        if let Some(dir) = &self.0 {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

fn main() -> ExitCode {
    // Parsing first: clap exits the process on --help or a usage error, which would skip the
    // removal of the directory. Both run before any thread is started.
    let cli = Cli::parse();
    let _runtime_dir = RuntimeDir::ensure();
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            pictures,
        } => run(scenario.as_deref(), out.as_deref(), &pictures),
        Command::Render { dir, pictures } => artifacts::render_dir(&dir, &pictures),
        Command::Inspect { file } => artifacts::inspect_file(&file),
        Command::Thresholds {
            scenario,
            out,
            seeds,
        } => thresholds(&scenario, out, seeds),
        Command::Reproduce {
            system,
            json,
            fidelity,
            charts,
        } => reproduce(&system, json, &fidelity, charts.as_deref()),
        Command::Systems => list_systems(),
        Command::Flatness {
            system,
            samples,
            max_order,
        } => flatness(&system, samples, max_order),
        Command::Isolability { system, sets } => isolability(&system, &sets),
        Command::Campaign(args) => flatbed::campaign::cli_campaign(args),
        Command::Merge(args) => flatbed::campaign::cli_merge(&args),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("error: {}", flatbed::error_text::error_text(&e));
            ExitCode::FAILURE
        }
    }
}
