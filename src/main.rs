//! `flatbed`: the command line of the flatness-based FTC testbed.

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use flatbed::design::DesignOptions;
use flatbed::experiments::{self, Reproduction};
use flatbed::output::{OutputDir, write_atomic};
use flatbed::record::{CsvRecorder, Records, Tee};
use flatbed::scenario::{Fidelity, Scenario};
use flatbed::{artifacts, runner, scenario, systems};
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
    pictures.check_frames(sc.duration_s)?;
    let out_dir = out.map_or_else(|| PathBuf::from("out").join(&sc.name), Path::to_path_buf);
    if sc.ftc.thresholds.is_none() {
        eprintln!("making the FTC design (no `ftc.thresholds` file given)…");
    }
    let design = runner::design_for(&sc, scenario)?;
    let dir = OutputDir::begin(&out_dir)?;
    let mut records = Records::default();
    let mut csv = CsvRecorder::new(&dir.path().join("timeseries.csv"));
    let summary = runner::run(&sc, &design, &mut Tee(vec![&mut records, &mut csv]))?;
    write_atomic(
        &dir.path().join("thresholds.json"),
        serde_json::to_string_pretty(&design.thresholds)?.as_bytes(),
    )?;
    design.save(&dir.path().join("design.json"))?;
    write_atomic(
        &dir.path().join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    artifacts::write_run_outputs(dir.path(), &sc, &summary, &records, &design, pictures)?;
    dir.commit()?;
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
    for (n, v) in design
        .thresholds
        .residuals
        .iter()
        .zip(&design.thresholds.values)
    {
        println!("{n:<12} {v:.4e}");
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

fn list_systems() -> Result<bool> {
    for s in systems::all() {
        print!("{}", systems::describe(s.as_ref())?);
    }
    Ok(true)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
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
        Command::Campaign(args) => flatbed::campaign::cli_campaign(args),
        Command::Merge(args) => flatbed::campaign::cli_merge(&args),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
