//! End-to-end tests of the `flatbed` binary: the JSON shape scripts depend on, strict scenario
//! parsing, and reproducibility.

use std::path::PathBuf;
use std::process::Command;

fn flatbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flatbed"))
}

/// Runs a prepared `flatbed` command and insists that it succeeded, showing its stderr if not.
fn succeed(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().expect("flatbed runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatbed-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn reproduce_json_is_one_object_with_the_documented_shape() {
    let out = succeed(flatbed().args(["reproduce", "three-tank", "--json"]));
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is exactly one JSON value");
    let exps = v["experiments"].as_array().expect("experiments array");
    let ids: Vec<&str> = exps.iter().map(|e| e["id"].as_str().expect("id")).collect();
    for id in [
        "three-tank/case-a/additive",
        "three-tank/case-a/multiplicative",
        "three-tank/case-b/additive",
        "three-tank/case-b/multiplicative",
    ] {
        assert!(ids.contains(&id), "missing {id}");
    }
    let a = &exps[0];
    assert_eq!(
        a["residuals"],
        serde_json::json!(["r1x_alpha", "r1u_alpha", "r2u_alpha"])
    );
    assert_eq!(
        a["faults"],
        serde_json::json!(["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"])
    );
    assert_eq!(a["signatures"].as_array().expect("rows").len(), 5);
    assert!(a["peak_normalized"][0][0].is_f64());
    assert!(a["false_alarm_before_onset"].is_boolean());
    assert_eq!(a["isolated"].as_array().expect("labels").len(), 5);
    let rc = v["reconfiguration"]
        .as_array()
        .expect("reconfiguration array");
    assert_eq!(rc.len(), 4);
    for r in rc {
        assert!(r["error_without"].is_f64() && r["error_with"].is_f64());
        assert_eq!(r["unit"], "m");
        assert!(r["metric"].is_string());
    }
}

#[test]
fn run_writes_summary_and_timeseries() {
    let dir = temp_dir("run");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenarios/three-tank.toml"
    );
    succeed(flatbed().args(["run", scenario, "--out"]).arg(&dir));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["exit"]["status"], "completed");
    assert_eq!(summary["isolated"], "Fx1");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).expect("csv");
    assert!(csv.starts_with("t_s,true_x1"));
    assert_eq!(csv.lines().count(), 1 + 5001, "header + one row per tick");
    assert!(!dir.join("summary.json.tmp").exists());
}

#[test]
fn run_without_a_scenario_runs_the_default_quadrotor_scenario() {
    let dir = temp_dir("default");
    succeed(flatbed().args(["run", "--out"]).arg(&dir));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["scenario"], "quadrotor");
    assert_eq!(summary["isolated"], "Fx5");
    assert_eq!(summary["strategy"], "reconfigure");
}

#[test]
fn unknown_keys_and_bad_values_name_the_file_key_and_line() {
    let dir = temp_dir("bad");
    let good = flatbed::systems::builtin("three-tank")
        .expect("built in")
        .builtin_scenario();
    let bad_key = good.replacen("dt_s = 0.1", "dt_s = 0.1\nspeed_of_light = 3e8", 1);
    let p = dir.join("bad-key.toml");
    std::fs::write(&p, bad_key).expect("write");
    let out = flatbed()
        .arg("run")
        .arg(&p)
        .arg("--out")
        .arg(dir.join("o"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad-key.toml") && err.contains("speed_of_light") && err.contains("line 10"),
        "{err}"
    );

    let bad_value = good.replacen("order = 5", "order = \"five\"", 1);
    let p = dir.join("bad-value.toml");
    std::fs::write(&p, bad_value).expect("write");
    let out = flatbed().arg("run").arg(&p).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("bad-value.toml") && err.contains("order"),
        "{err}"
    );

    let bad_range = good.replacen("order = 5", "order = 6", 1);
    let p = dir.join("bad-range.toml");
    std::fs::write(&p, bad_range).expect("write");
    let out = flatbed().arg("run").arg(&p).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("three_tank.trajectory.order"),
        "{err}"
    );
}

#[test]
fn same_seed_same_bits_and_another_seed_differs() {
    let system = flatbed::systems::builtin("three-tank").expect("built in");
    let sc = flatbed::systems::scenario_of(system).expect("parses");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("design");
    let run = |sc: &flatbed::scenario::Scenario| {
        let mut r = flatbed::record::Records::default();
        flatbed::systems::builtin_of(sc)
            .expect("built-in system")
            .run(sc, &design, &mut r)
            .expect("run");
        r.iter_rows()
            .flatten()
            .map(|v| v.to_bits())
            .collect::<Vec<u64>>()
    };
    assert_eq!(run(&sc), run(&sc));
    let mut other = sc.clone();
    other.seed += 1;
    assert_ne!(run(&sc), run(&other));
}

#[test]
fn reproduce_draws_the_signature_tables() {
    let dir = temp_dir("sig");
    succeed(
        flatbed()
            .args(["reproduce", "three-tank", "--charts"])
            .arg(&dir),
    );
    for case in ["case-a", "case-b"] {
        for kind in ["additive", "multiplicative"] {
            let png = std::fs::read(dir.join(format!("three-tank_{case}_{kind}.png")))
                .expect("chart written");
            // PNG signature, then the IHDR width (big-endian) at bytes 16..20.
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
            assert_eq!(
                u32::from_be_bytes([png[16], png[17], png[18], png[19]]),
                1280
            );
        }
    }
}

#[test]
fn reproduce_quadrotor_json_carries_methods_and_strategy() {
    let out = succeed(flatbed().args(["reproduce", "quadrotor", "--json"]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON value");
    assert_eq!(v["fidelity"], "analytical");
    let e = &v["experiments"][0];
    assert_eq!(e["id"], "quadrotor/additive");
    assert_eq!(
        e["residuals"],
        serde_json::json!(["r1x", "r2x", "r1u", "r2u", "r3u", "r4u"])
    );
    assert_eq!(
        e["faults"],
        serde_json::json!(["Fx1", "Fx2", "Fx3", "Fx4", "Fx5", "Fx6", "Fu1"])
    );
    let ids: Vec<&str> = v["reconfiguration"]
        .as_array()
        .expect("array")
        .iter()
        .map(|r| r["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, ["quadrotor/additive/Fx5", "quadrotor/additive/Fx6"]);
    for r in v["reconfiguration"].as_array().expect("array") {
        assert!(
            r["method"].is_string() && r["other_method"].is_string() && r["other_exit"].is_string()
        );
    }
    let strategy = v["strategy"].as_array().expect("strategy array");
    assert_eq!(strategy.len(), 6);
    for s in strategy {
        assert!(
            s["estimated_deg"].is_f64() && s["strategy"].is_string() && s["amplitude_deg"].is_f64()
        );
    }
}

#[test]
fn saved_thresholds_are_reused_by_a_scenario() {
    let dir = temp_dir("thresholds");
    let scenario = dir.join("tanks.toml");
    std::fs::write(
        &scenario,
        flatbed::systems::builtin("three-tank")
            .expect("built in")
            .builtin_scenario(),
    )
    .expect("write");
    succeed(
        flatbed()
            .arg("thresholds")
            .arg(&scenario)
            .args(["--seeds", "1"]),
    );
    let saved = dir.join("tanks.thresholds.json");
    let design: flatbed::design::FtcDesign =
        serde_json::from_slice(&std::fs::read(&saved).expect("saved")).expect("parses");
    assert_eq!(design.system, "three-tank");
    let th = design.thresholds;
    assert_eq!(th.values.len(), 6);
    // A scenario naming the file runs without calibrating and reports those thresholds.
    let with_file = flatbed::systems::builtin("three-tank")
        .expect("built in")
        .builtin_scenario()
        .replacen(
            "margin = 1.25",
            "margin = 1.25\nthresholds = \"tanks.thresholds.json\"",
            1,
        );
    let reuse = dir.join("reuse.toml");
    std::fs::write(&reuse, with_file).expect("write");
    let out = succeed(
        flatbed()
            .arg("run")
            .arg(&reuse)
            .arg("--out")
            .arg(dir.join("o")),
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("making the FTC design"));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("o/summary.json")).expect("summary"))
            .expect("json");
    let used: Vec<f64> = summary["thresholds"]
        .as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    assert_eq!(used, th.values);
}
