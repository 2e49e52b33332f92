//! A user's own system (the mass–spring–damper of `examples/custom_system.rs`, defined outside
//! the crate) runs through the same design, loop, detection, isolation, reconfiguration and
//! outputs as the built-in systems, and gets every command of the `flatbed` command line through
//! `flatbed::cli::main_with`: run, thresholds, flatness, isolability, a sharded campaign and its
//! merge.

#[allow(dead_code)] // the example's `main` is not called here
#[path = "../examples/custom_system.rs"]
mod custom_system;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    let registry = custom_system::registry().expect("the system builds");
    let mut all = vec!["mass-spring"];
    all.extend_from_slice(args);
    flatbed::cli::main_with_args(&registry, all)
}

#[test]
fn a_system_defined_outside_the_crate_runs_end_to_end() {
    let dir = Scratch::new("custom");
    let out = dir.path().join("run");
    let s = custom_system::run_example(&out).expect("runs");
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(
        !s.false_alarm_before_onset,
        "{:?}",
        s.peak_normalized_before_onset
    );
    // The velocity sensor's fault (+0.2 m/s, ramped over 4 s) is isolated as itself, its size
    // estimated from the position's flat estimate of v, and hidden from the controller.
    assert_eq!(s.isolated, "Fx2");
    let estimate = s.fault_estimate.expect("estimated").additive;
    assert!((estimate - 0.2).abs() < 0.02, "estimated {estimate} m/s");
    assert!(s.reconfiguration.is_some());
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

#[test]
fn a_user_system_gets_run_thresholds_and_the_analysis_commands() {
    let dir = Scratch::new("custom-cli");
    let out = dir.path().join("run");
    let out_s = out.to_str().expect("utf-8");
    assert_eq!(command(&["run", "--out", out_s]), ExitCode::SUCCESS);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["scenario"], "mass-spring");
    assert_eq!(summary["isolated"], "Fx2");

    let scenario = dir.path().join("mass-spring.toml");
    let system = custom_system::registry().expect("builds");
    let text = system
        .find("mass-spring")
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
    assert_eq!(d["system"], "mass-spring");

    assert_eq!(command(&["flatness", "mass-spring"]), ExitCode::SUCCESS);
    assert_eq!(command(&["isolability", "mass-spring"]), ExitCode::SUCCESS);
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
        "name = \"mass-spring-grid\"\nseed = 3\n\n[[plant]]\nbuiltin = \"mass-spring\"\n\
         mismatch = { mass = [-0.1, 0.1] }\nnoise_seeds = 2\nfault_free = true\nfaults = [\n  \
         { target = \"v\", kind = \"additive\", amplitude = 0.2, onset_s = 10.0 },\n  \
         { target = \"force\", kind = \"additive\", amplitude = 2.0, onset_s = 10.0 },\n]\n",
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
