//! The command line, as a library call: [`main_with`] parses the arguments and runs every
//! command (`run`, `render`, `inspect`, `thresholds`, `reproduce`, `systems`, `flatness`,
//! `isolability`, `campaign`, `merge`) on the systems of a [`Registry`]; `new` writes a crate
//! for a system of one's own. The `flatbed` binary is
//! `main_with(Registry::builtin())`; a user's own crate gets the same commands for its systems:
//!
//! ```no_run
//! use flatbed::systems::Registry;
//! fn main() -> std::process::ExitCode {
//!     // `.with_flat(MySystem)?` for each of the user's systems (a `FlatSystem`).
//!     flatbed::cli::main_with(Registry::builtin())
//! }
//! ```

mod analysis;
mod new;
mod runs;

use crate::artifacts;
use crate::error_text::error_text;
use crate::systems::Registry;
use clap::{Parser, Subcommand};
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
        /// Writes no pictures (no trajectory.png, charts/ or frames; `flatbed render DIR`
        /// draws them later from the run's files).
        #[arg(long, conflicts_with = "frames")]
        no_pictures: bool,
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
    /// Lists the systems with their flat-output sets, residuals and fault hypotheses.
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
        /// Print exactly one JSON object on stdout instead of the table (every candidate; the
        /// shape of the Python package's `flatbed.flatness`).
        #[arg(long)]
        json: bool,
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
        /// Print exactly one JSON object on stdout instead of the tables (the shape of the
        /// Python package's `flatbed.isolability`).
        #[arg(long)]
        json: bool,
    },
    /// Runs a campaign grid in parallel (resumable: finished runs in DIR are skipped); the
    /// shard from --shard, a Slurm array or a Kubernetes Indexed Job; or writes Slurm scripts.
    Campaign(crate::campaign::CampaignArgs),
    /// Joins the journals of campaign shards into one directory and writes its reports;
    /// refuses an incomplete set unless --allow-incomplete.
    Merge(crate::campaign::MergeArgs),
    /// Writes a new crate for a system of your own (model, flat map, system description,
    /// scenario, campaign, test, README) that builds at once and runs every command.
    New {
        /// The crate's name, also the system's id (`my-tanks`): lowercase letters, digits and
        /// `-`, starting with a letter.
        name: String,
        /// Where to write it (absent or empty). Default: ./NAME.
        dir: Option<PathBuf>,
        /// The flatbed source the crate depends on (by path). Default: the one this program
        /// was built from.
        #[arg(long)]
        flatbed_path: Option<PathBuf>,
    },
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

/// Parses the process' arguments and runs the command on the systems of `registry`; returns
/// the exit code (0 done, 2 a run that did not complete, 1 an error, printed once with its
/// causes). A closed standard output (`flatbed systems | head -1`) ends the command quietly.
/// Call it first thing in `main`, before any thread is started: it also gives Mesa's Vulkan
/// driver a private `XDG_RUNTIME_DIR` when the environment has none.
pub fn main_with(registry: impl IntoRegistry) -> ExitCode {
    // Parsing first: clap exits the process on --help or a usage error, which would skip the
    // removal of the directory. Both run before any thread is started.
    let cli = Cli::parse();
    let _runtime_dir = RuntimeDir::ensure();
    match registry.into_registry() {
        Ok(registry) => execute_quietly(&registry, cli.command),
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// What [`main_with`] runs the commands on: a [`Registry`], or the result of making one
/// (`Registry::builtin().with_flat(MySystem)`), whose error is reported as a command's.
pub trait IntoRegistry {
    /// The registry, or why there is none.
    fn into_registry(self) -> anyhow::Result<Registry>;
}

impl IntoRegistry for Registry {
    fn into_registry(self) -> anyhow::Result<Registry> {
        Ok(self)
    }
}

impl IntoRegistry for anyhow::Result<Registry> {
    fn into_registry(self) -> anyhow::Result<Registry> {
        self
    }
}

/// [`main_with`] on the arguments `args` (the program name first, as `std::env::args_os`
/// gives them) instead of the process' own, for tests and programs that run several commands;
/// it leaves the environment as it is. A usage error or `--help` is printed and returns its
/// exit code instead of ending the process.
pub fn main_with_args<I, T>(registry: &Registry, args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    match Cli::try_parse_from(args) {
        Ok(cli) => execute_quietly(registry, cli.command),
        Err(e) => {
            let _ = e.print();
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2))
        }
    }
}

fn execute_quietly(registry: &Registry, command: Command) -> ExitCode {
    match quiet_on_closed_stdout(|| execute(registry, command)) {
        None | Some(Ok(true)) => ExitCode::SUCCESS,
        Some(Ok(false)) => ExitCode::from(2),
        Some(Err(e)) => {
            eprintln!("error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// Runs `f`; `None` when it stopped because standard output was closed (the standard
/// library's print macros panic then: that panic is caught here and not printed).
fn quiet_on_closed_stdout<T>(f: impl FnOnce() -> T) -> Option<T> {
    static QUIET_HOOK: std::sync::Once = std::sync::Once::new();
    QUIET_HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !is_closed_stdout(info.payload()) {
                previous(info);
            }
        }));
    });
    let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    match out {
        Ok(v) => Some(v),
        Err(payload) if is_closed_stdout(payload.as_ref()) => None,
        Err(payload) => std::panic::resume_unwind(payload),
    }
}

/// Whether a panic's payload is the print macros' "failed printing to stdout: Broken pipe".
fn is_closed_stdout(payload: &(dyn std::any::Any + Send)) -> bool {
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    text.starts_with("failed printing to stdout") && text.contains("Broken pipe")
}

fn execute(registry: &Registry, command: Command) -> anyhow::Result<bool> {
    match command {
        Command::Run {
            scenario,
            out,
            no_pictures,
            pictures,
        } => runs::run(
            registry,
            scenario.as_deref(),
            out.as_deref(),
            (!no_pictures).then_some(&pictures),
        ),
        Command::Render { dir, pictures } => artifacts::render_dir(&dir, &pictures),
        Command::Inspect { file } => artifacts::inspect_file(&file),
        Command::Thresholds {
            scenario,
            out,
            seeds,
        } => runs::thresholds(registry, &scenario, out, seeds),
        Command::Reproduce {
            system,
            json,
            fidelity,
            charts,
        } => runs::reproduce(registry, &system, json, &fidelity, charts.as_deref()),
        Command::Systems => analysis::list_systems(registry),
        Command::Flatness {
            system,
            samples,
            max_order,
            json,
        } => analysis::flatness(registry, &system, samples, max_order, json),
        Command::Isolability { system, sets, json } => {
            analysis::isolability(registry, &system, &sets, json)
        }
        Command::Campaign(args) => crate::campaign::cli_campaign(args, registry),
        Command::Merge(args) => crate::campaign::cli_merge(&args, registry),
        Command::New {
            name,
            dir,
            flatbed_path,
        } => new::new_crate(&name, dir.as_deref(), flatbed_path.as_deref()).map(|()| true),
    }
}
