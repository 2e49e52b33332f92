//! `flatbed`: the command line of the flatness-based FTC testbed.

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use flatbed::output::write_atomic;
use flatbed::scenario::{Fidelity, QUADROTOR_TOML, Scenario, THREE_TANK_TOML};
use flatbed::{artifacts, reproduce, runner};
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
    /// Calibrates the detection thresholds of a scenario (thesis 2.5.4) and saves them as JSON.
    Thresholds {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output file. Default: <scenario>.thresholds.json beside the scenario.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Noise realisations per parameter variation.
        #[arg(long, default_value_t = 2)]
        seeds: u64,
    },
    /// Runs the thesis experiments and prints the signature tables and reconfiguration results.
    Reproduce {
        /// Which system.
        system: System,
        /// Print exactly one JSON object on stdout instead of tables.
        #[arg(long)]
        json: bool,
        /// Plant fidelity of the experiments (thresholds are calibrated on the analytical model).
        /// Default: analytical; with `all`, rapier applies to the quadrotor and fluid-column to
        /// the tanks.
        #[arg(long, value_enum, default_value_t = FidelityArg::Analytical)]
        fidelity: FidelityArg,
        /// Also draw each experiment's signature table as a coloured matrix into this directory.
        #[arg(long)]
        charts: Option<PathBuf>,
    },
    /// Runs a campaign grid in parallel (resumable: finished runs in DIR are skipped).
    Campaign {
        /// Campaign file (TOML), e.g. assets/campaigns/thresholds-under-mismatch.toml.
        file: PathBuf,
        /// Output directory (journal, summary.csv, report.md, charts).
        #[arg(long)]
        out: PathBuf,
        /// Worker threads. Default: one per core.
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the indices ≡ I (mod N), e.g. `--shard 0/4`.
        #[arg(long, default_value = "0/1")]
        shard: flatbed::campaign::Shard,
    },
    /// Joins the journals of campaign shards into one directory and writes its reports.
    Merge {
        /// Shard output directories of one campaign.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum System {
    /// The three-tank process (thesis 3.3).
    ThreeTank,
    /// The quadrotor UAV (thesis 3.2).
    Quadrotor,
    /// Both.
    All,
}

#[derive(Clone, Copy, ValueEnum)]
enum FidelityArg {
    /// The analytical models.
    Analytical,
    /// The Rapier rigid-body quadrotor (quadrotor only).
    Rapier,
    /// The fluid-column three-tank (three-tank only).
    FluidColumn,
}

fn load_scenario(path: Option<&Path>) -> Result<Scenario> {
    match path {
        Some(p) => Scenario::load(p),
        None => Scenario::from_toml(QUADROTOR_TOML, "built-in assets/scenarios/quadrotor.toml"),
    }
}

fn run(
    scenario: Option<&Path>,
    out: Option<&Path>,
    pictures: &artifacts::PictureArgs,
) -> Result<bool> {
    let sc = load_scenario(scenario)?;
    let out_dir = out.map_or_else(|| PathBuf::from("out").join(&sc.name), Path::to_path_buf);
    if sc.ftc.thresholds.is_none() {
        eprintln!("calibrating thresholds (no `ftc.thresholds` file given)…");
    }
    let th = runner::thresholds_for(&sc, scenario)?;
    let art = runner::run_with(&sc, th, true)?;
    let (summary, csv, th) = (&art.summary, art.series.to_csv(), &art.thresholds);
    write_atomic(
        &out_dir.join("thresholds.json"),
        serde_json::to_string_pretty(&th)?.as_bytes(),
    )?;
    write_atomic(&out_dir.join("timeseries.csv"), csv.as_bytes())?;
    write_atomic(
        &out_dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    artifacts::write_run_outputs(&out_dir, &sc, &art, pictures)?;
    println!(
        "{}: {} at t = {:.1} s; detected {}, isolated {}, reconfigured {}",
        sc.name,
        match &summary.exit {
            flatbed::closed_loop::ExitStatus::Completed => "completed".to_string(),
            other => format!("{other:?}"),
        },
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
    Ok(summary.exit == flatbed::closed_loop::ExitStatus::Completed)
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
        } => (|| {
            let sc = Scenario::load(&scenario)?;
            let th = runner::calibrate(&sc, seeds)?;
            let path = out.unwrap_or_else(|| scenario.with_extension("thresholds.json"));
            write_atomic(&path, serde_json::to_string_pretty(&th)?.as_bytes())?;
            for (n, v) in th.residuals.iter().zip(&th.values) {
                println!("{n:<12} {v:.4e}");
            }
            println!("saved {}", path.display());
            Ok(true)
        })(),
        Command::Reproduce {
            system,
            json,
            fidelity,
            charts,
        } => (|| {
            let tanks = || {
                Scenario::from_toml(THREE_TANK_TOML, "built-in assets/scenarios/three-tank.toml")
            };
            let quad =
                || Scenario::from_toml(QUADROTOR_TOML, "built-in assets/scenarios/quadrotor.toml");
            let (f_tank, f_quad) = match fidelity {
                FidelityArg::Analytical => (Fidelity::Analytical, Fidelity::Analytical),
                FidelityArg::Rapier => (Fidelity::Analytical, Fidelity::Rapier),
                FidelityArg::FluidColumn => (Fidelity::FluidColumn, Fidelity::Analytical),
            };
            let check = |ok: bool, what: &str| {
                if ok {
                    Ok(())
                } else {
                    Err(anyhow::anyhow!(
                        "--fidelity {what} does not apply to this system"
                    ))
                }
            };
            let rep = match system {
                System::ThreeTank => {
                    check(!matches!(fidelity, FidelityArg::Rapier), "rapier")?;
                    reproduce::three_tank(&tanks()?, f_tank)?
                }
                System::Quadrotor => {
                    check(
                        !matches!(fidelity, FidelityArg::FluidColumn),
                        "fluid-column",
                    )?;
                    reproduce::quadrotor(&quad()?, f_quad)?
                }
                System::All => {
                    let (ft, fq) = match fidelity {
                        FidelityArg::Analytical => (Fidelity::Analytical, Fidelity::Analytical),
                        _ => (Fidelity::FluidColumn, Fidelity::Rapier),
                    };
                    reproduce::three_tank(&tanks()?, ft)?.join(reproduce::quadrotor(&quad()?, fq)?)
                }
            };
            if let Some(dir) = &charts {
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
        })(),
        Command::Campaign {
            file,
            out,
            jobs,
            shard,
        } => flatbed::campaign::cli_campaign(&file, out, jobs, shard),
        Command::Merge { dirs, out } => flatbed::campaign::cli_merge(&dirs, &out),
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
