//! A user's own system (the two-tank cascade of `examples/custom_system.rs`, defined outside
//! the crate on the defaults of `FlatSystem`) runs through the same design, loop, detection,
//! isolation, reconfiguration and outputs as the built-in systems, and gets every command of the
//! `flatbed` command line through `flatbed::cli::main_with`: run, thresholds, flatness,
//! isolability, a sharded campaign and its merge.

#[allow(dead_code)] // the example's `main` is not called here
#[path = "../examples/custom_system.rs"]
mod custom_system;

use flatbed::prelude::*;
use flatbed::record::mcap::{TOPIC_SCENE, TOPIC_TF};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The example's program registry: the two-tank cascade alone.
fn registry() -> Registry {
    Registry::empty()
        .with_flat(custom_system::TwoTankSystem)
        .expect("the system builds")
}

/// A fresh directory under the system's temp dir, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("flatbed-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        Self(dir)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs one command of the user's command line.
fn command(args: &[&str]) -> ExitCode {
    let registry = registry();
    let mut all = vec!["two-tank"];
    all.extend_from_slice(args);
    flatbed::cli::main_with_args(&registry, all)
}

#[test]
fn a_system_defined_outside_the_crate_runs_end_to_end() {
    let dir = Scratch::new("custom");
    let out = dir.path().join("run");
    let registry = registry();
    let sc = registry.default_scenario().expect("its scenario");
    let system = registry.system_of(&sc).expect("registered");
    let pictures = flatbed::artifacts::PictureArgs::default();
    let design = || flatbed::runner::design_for(system, &sc, None);
    let mut nothing_else = flatbed::record::NoRecorder;
    let s = flatbed::runner::run_into_dir(
        system,
        &sc,
        out.as_path(),
        design,
        Some(&pictures),
        &mut nothing_else,
    )
    .expect("runs")
    .summary;
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(
        !s.false_alarm_before_onset,
        "{:?}",
        s.peak_normalized_before_onset
    );
    // The upper level's sensor fault (+5 cm) is isolated as itself, its size estimated from
    // the lower level's flat estimate of h1, and hidden from the controller.
    assert_eq!(s.isolated, "Fx1");
    let estimate = s.fault_estimate.expect("estimated").additive;
    assert!((estimate - 0.05).abs() < 0.005, "estimated {estimate} m");
    assert!(s.reconfiguration.is_some());
    assert_eq!(s.warnings, [], "the shipped fault is detectable and hidden");
    // Drawn as it declares: two vessels, the pump into the upper one.
    let header = flatbed::artifacts::replay::read_mcap(&out.join("run.mcap"))
        .expect("run.mcap")
        .header;
    assert_eq!(
        header.scene,
        SceneSpec::Tanks(Vessels::new(vec![0, 1], &[(0, 0)], 1.0))
    );
    // Exactly what `flatbed run` writes.
    for f in [
        "timeseries.csv",
        "summary.json",
        "design.json",
        "thresholds.json",
        "run.mcap",
        "charts/residuals.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}

/// The lower level's sensor: z = h2 is the only set and reads it, so its fault is detected and
/// isolated but neither estimated nor hidden; the design says so, and the run warns and keeps
/// the reason in `summary.json` beside its `fault_estimate: null`.
#[test]
fn the_lower_level_sensor_fault_says_why_it_is_neither_estimated_nor_hidden() {
    let dir = Scratch::new("custom-h2");
    let out = dir.path().join("run");
    let registry = registry();
    let mut sc = registry.default_scenario().expect("its scenario");
    sc.faults[0].target = "h2".to_string();
    let system = registry.system_of(&sc).expect("registered");
    let design = || flatbed::runner::design_for(system, &sc, None);
    let done = flatbed::runner::run_into_dir(
        system,
        &sc,
        out.as_path(),
        design,
        None,
        &mut flatbed::record::NoRecorder,
    )
    .expect("runs");
    let cap = done
        .design
        .capabilities
        .as_ref()
        .and_then(|c| c.get("Fx2"))
        .expect("a row for h2's sensor");
    assert_eq!(cap.target, "h2");
    assert!(cap.detectable && cap.isolable, "{cap:?}");
    assert!(!cap.estimable && !cap.reconfigurable, "{cap:?}");
    let why = cap.why_not.as_deref().expect("a reason");
    assert!(why.contains("no set without h2"), "{why}");
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(f)).expect(f)).expect("json")
    };
    let summary = read("summary.json");
    assert!(
        summary["fault_estimate"].is_null(),
        "{}",
        summary["fault_estimate"]
    );
    let warnings = summary["warnings"].as_array().expect("a warnings array");
    assert!(
        warnings.iter().any(|w| w["kind"] == "not-reconfigurable"
            && w["label"] == "Fx2"
            && w["message"]
                .as_str()
                .is_some_and(|m| m.contains("no set without h2"))),
        "{warnings:?}"
    );
    let rows = read("design.json")["capabilities"]["faults"].clone();
    let row = rows
        .as_array()
        .and_then(|r| r.iter().find(|f| f["label"] == "Fx2"))
        .expect("design.json has the row");
    assert_eq!(row["estimable"], false);
}

#[test]
fn a_user_system_gets_run_thresholds_and_the_analysis_commands() {
    let dir = Scratch::new("custom-cli");
    let out = dir.path().join("run");
    let out_s = out.to_str().expect("utf-8");
    assert_eq!(command(&["run", "--out", out_s]), ExitCode::SUCCESS);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["scenario"], "two-tank");
    assert_eq!(summary["isolated"], "Fx1");

    let scenario = dir.path().join("two-tank.toml");
    let system = registry();
    let text = system
        .find("two-tank")
        .expect("registered")
        .builtin_scenario();
    std::fs::write(&scenario, text).expect("write scenario");
    let design = dir.path().join("design.json");
    assert_eq!(
        command(&[
            "thresholds",
            scenario.to_str().expect("utf-8"),
            "--out",
            design.to_str().expect("utf-8")
        ]),
        ExitCode::SUCCESS
    );
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&design).expect("design")).expect("json");
    assert_eq!(d["system"], "two-tank");

    assert_eq!(command(&["flatness", "two-tank"]), ExitCode::SUCCESS);
    assert_eq!(command(&["isolability", "two-tank"]), ExitCode::SUCCESS);
    assert_eq!(command(&["systems"]), ExitCode::SUCCESS);
    // A built-in system is not in this program's registry.
    assert_eq!(command(&["flatness", "three-tank"]), ExitCode::FAILURE);
}

#[test]
fn a_user_system_gets_a_sharded_campaign_whose_merge_equals_the_unsharded_one() {
    let dir = Scratch::new("custom-campaign");
    let campaign = dir.path().join("grid.toml");
    std::fs::write(
        &campaign,
        "name = \"two-tank-grid\"\nseed = 3\n\n[[plant]]\nbuiltin = \"two-tank\"\n\
         mismatch = { area = [-0.1, 0.1] }\nnoise_seeds = 2\nfault_free = true\nfaults = [\n  \
         { target = \"h1\", kind = \"additive\", amplitude = 0.05, onset_s = 250.0 },\n  \
         { target = \"q\", kind = \"additive\", amplitude = 1e-5, onset_s = 250.0 },\n]\n",
    )
    .expect("write campaign");
    let file = campaign.to_str().expect("utf-8");
    let whole = dir.path().join("whole");
    let shared = dir.path().join("shards");
    let merged = dir.path().join("merged");
    let (whole_s, shared_s, merged_s) = (
        whole.to_str().expect("utf-8"),
        shared.to_str().expect("utf-8"),
        merged.to_str().expect("utf-8"),
    );
    assert_eq!(
        command(&["campaign", file, "--out", whole_s, "--jobs", "2"]),
        ExitCode::SUCCESS
    );
    for shard in ["0/2", "1/2"] {
        assert_eq!(
            command(&[
                "campaign", file, "--out", shared_s, "--shard", shard, "--jobs", "1"
            ]),
            ExitCode::SUCCESS
        );
    }
    assert_eq!(
        command(&["merge", shared_s, "--out", merged_s]),
        ExitCode::SUCCESS
    );
    let rows = |d: &Path| std::fs::read_to_string(d.join("summary.csv")).expect("summary.csv");
    let unsharded = rows(&whole);
    assert_eq!(unsharded, rows(&merged));
    // 2 mismatch points × 2 seeds × (fault-free + 2 faults).
    assert_eq!(unsharded.lines().count(), 1 + 12, "{unsharded}");
    assert!(merged.join("report.md").is_file());
}

#[test]
fn flatbed_new_writes_a_crate_made_of_the_example_and_refuses_to_overwrite() {
    let dir = Scratch::new("custom-new");
    let krate = dir.path().join("my-tanks");
    let krate_s = krate.to_str().expect("utf-8");
    assert_eq!(command(&["new", "my-tanks", krate_s]), ExitCode::SUCCESS);
    let read = |rel: &str| {
        std::fs::read_to_string(krate.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
    };
    // The program is the example with the system's id and scenario renamed.
    let main = read("src/main.rs");
    let example = include_str!("../examples/custom_system.rs");
    assert_eq!(main.lines().count(), example.lines().count());
    assert!(main.contains("\"my-tanks\"") && !main.contains("\"two-tank\""));
    assert!(main.contains("include_str!(\"../scenario.toml\")"));
    let scenario: toml::Table = toml::from_str(&read("scenario.toml")).expect("scenario parses");
    assert_eq!(scenario["plant"].as_str(), Some("my-tanks"));
    assert!(scenario.contains_key("my_tanks"), "{scenario:?}");
    let campaign: toml::Table = toml::from_str(&read("campaign.toml")).expect("campaign parses");
    assert_eq!(campaign["plant"][0]["builtin"].as_str(), Some("my-tanks"));
    // It depends on this flatbed by path and starts from its lock file.
    let manifest: toml::Table = toml::from_str(&read("Cargo.toml")).expect("manifest parses");
    let here = Path::new(env!("CARGO_MANIFEST_DIR"))
        .canonicalize()
        .expect("flatbed source");
    assert_eq!(
        manifest["dependencies"]["flatbed"]["path"].as_str(),
        here.to_str()
    );
    assert_eq!(
        read("Cargo.lock"),
        std::fs::read_to_string(here.join("Cargo.lock")).expect("flatbed's lock")
    );
    for rel in ["tests/commands.rs", "README.md", ".gitignore"] {
        assert!(!read(rel).is_empty(), "{rel} empty");
    }
    // A second time into the same (now full) directory, or with a bad name: an error, and the
    // files are kept.
    assert_eq!(command(&["new", "my-tanks", krate_s]), ExitCode::FAILURE);
    let other = dir.path().join("other");
    assert_eq!(
        command(&["new", "My Tanks", other.to_str().expect("utf-8")]),
        ExitCode::FAILURE
    );
    assert!(!other.exists());
    assert_eq!(read("src/main.rs"), main);
}

/// The example's cascade without its `scene`: drawn by the `FlatSystem` default.
struct Undrawn;

impl FlatSystem<2, 1, 3, 5, 1> for Undrawn {
    type Config = custom_system::Config;
    type Model = custom_system::TwoTank;
    fn id(&self) -> &'static str {
        custom_system::TwoTankSystem.id()
    }
    fn builtin_scenario(&self) -> &'static str {
        custom_system::TwoTankSystem.builtin_scenario()
    }
    fn model(&self, cfg: &Self::Config) -> Self::Model {
        custom_system::TwoTankSystem.model(cfg)
    }
    fn flat_sets(&self, cfg: &Self::Config) -> Vec<Box<dyn FlatSet<2, 1, 3>>> {
        custom_system::TwoTankSystem.flat_sets(cfg)
    }
    fn reference_polynomials(&self, cfg: &Self::Config) -> Result<[Polynomial; 1]> {
        custom_system::TwoTankSystem.reference_polynomials(cfg)
    }
    fn lqr_weights<'a>(&self, cfg: &'a Self::Config) -> Option<&'a LqrWeights> {
        custom_system::TwoTankSystem.lqr_weights(cfg)
    }
    fn input_limits(&self, cfg: &Self::Config) -> ([f64; 1], [f64; 1]) {
        custom_system::TwoTankSystem.input_limits(cfg)
    }
    fn sensor_noise(&self, cfg: &Self::Config) -> [f64; 2] {
        custom_system::TwoTankSystem.sensor_noise(cfg)
    }
    fn fault_sizes(&self, cfg: &Self::Config) -> Option<([f64; 2], [f64; 1])> {
        custom_system::TwoTankSystem.fault_sizes(cfg)
    }
    fn plant_model(&self, cfg: &Self::Config) -> Self::Model {
        custom_system::TwoTankSystem.plant_model(cfg)
    }
    fn mismatch(&self) -> Vec<MismatchKey> {
        custom_system::TwoTankSystem.mismatch()
    }
}

#[test]
fn a_system_that_declares_no_scene_gets_a_picture_and_a_foxglove_scene_of_its_states() {
    let dir = Scratch::new("custom-columns");
    let out = dir.path().join("run");
    let registry = Registry::empty().with_flat(Undrawn).expect("builds");
    let sc = registry.default_scenario().expect("its scenario");
    let system = registry.system_of(&sc).expect("registered");
    let pictures = flatbed::artifacts::PictureArgs::default();
    let run = flatbed::runner::run_into_dir(
        system,
        &sc,
        out.as_path(),
        || flatbed::runner::design_for(system, &sc, None),
        Some(&pictures),
        &mut flatbed::record::NoRecorder,
    )
    .expect("runs");
    let mcap = out.join("run.mcap");
    let header = flatbed::artifacts::replay::read_mcap(&mcap)
        .expect("run.mcap")
        .header;
    assert_eq!(header.scene, SceneSpec::Columns);
    let report = flatbed::mcap_log::inspect(&mcap).expect("inspect");
    let count = |t: &str| report.topic(t).map_or(0, |i| i.message_count);
    assert!(count(TOPIC_SCENE) > 0, "no {TOPIC_SCENE}");
    assert_eq!(count(TOPIC_TF), 0, "columns do not move");
    match run.pictures.and_then(|p| p.skipped_3d) {
        Some(why) if why.contains("no graphics adapter") => {
            eprintln!("skipping trajectory.png: {why}");
        }
        Some(why) => panic!("trajectory.png skipped: {why}"),
        None => assert!(
            out.join("trajectory.png").is_file(),
            "trajectory.png missing"
        ),
    }
}
