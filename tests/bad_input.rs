//! Bad input never passes silently, never panics, never hangs (issue 11): each case the mutation
//! test of the old code found, on the current code. Scenario values outside their documented
//! ranges are errors naming the file, the key and its line; campaigns check every run's
//! scenario before the first run, naming the campaign's key; work and memory are limited with
//! documented, overridable limits; the fluid-column plant ends a run that overflows a tank like
//! the analytical plant does; deeper errors say which scenario and key they come from, in words.

use flatbed::campaign::Campaign;
use flatbed::record::NoRecorder;
use flatbed::scenario::{KeyRange, Scenario, ScenarioError};
use flatbed::summary::ExitStatus;
use flatbed::toml_path::KeyPath;
use flatbed_physics::PlantFailure;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn builtin(id: &str) -> &'static str {
    flatbed::systems::builtin(id)
        .expect("built in")
        .builtin_scenario()
}

/// `text` with `old` replaced by `new` (once); `old` must be there.
fn with(text: &str, old: &str, new: &str) -> String {
    assert!(text.contains(old), "`{old}` is not in the scenario");
    text.replacen(old, new, 1)
}

/// The error of a scenario that must be rejected at `key` (and on a line).
fn rejected(text: &str, key: &str) -> ScenarioError {
    match Scenario::from_toml(text, "bad.toml", &flatbed::systems::Registry::builtin()) {
        Ok(_) => panic!("accepted a scenario that is bad at `{key}`"),
        Err(e) => {
            assert_eq!(e.file, "bad.toml");
            assert_eq!(e.key.as_deref(), Some(key), "{e}");
            assert!(e.line.is_some(), "no line: {e}");
            e
        }
    }
}

fn flatbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flatbed"))
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A scratch directory removed on drop.
struct TestDir(PathBuf);

impl TestDir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("flatbed-bad-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        Self(d)
    }
    fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).expect("write");
        p
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

// 1. Actuator limits that are not an interval used to reach `f64::clamp` and panic.
#[test]
fn negative_or_nan_actuator_limits_are_scenario_errors_naming_the_key() {
    for v in ["-30.0", "nan", "inf"] {
        rejected(
            &with(
                builtin("quadrotor"),
                "angular_accel_max_rad_s2 = 30.0",
                &format!("angular_accel_max_rad_s2 = {v}"),
            ),
            "quadrotor.limits.angular_accel_max_rad_s2",
        );
        rejected(
            &with(
                builtin("three-tank"),
                "pump_max_m3_s = 1e-4",
                &format!("pump_max_m3_s = {v}"),
            ),
            "three_tank.model.pump_max_m3_s",
        );
    }
}

#[test]
fn a_campaign_calibrating_on_a_negative_pump_limit_is_rejected_before_any_run() {
    let text = r#"
name = "neg-pump"
[thresholds]
calibrate = "base"
[[plant]]
builtin = "three-tank"
sweep = { "three_tank.model.pump_max_m3_s" = [1e-4, -1e-4] }
"#;
    let e = format!(
        "{:#}",
        Campaign::from_toml(
            text,
            "neg.toml",
            None,
            &flatbed::systems::Registry::builtin()
        )
        .expect_err("rejected")
    );
    assert!(
        e.contains("neg.toml")
            && e.contains("line 7")
            && e.contains("plant[0].sweep.\"three_tank.model.pump_max_m3_s\"")
            && e.contains("pump_max_m3_s"),
        "{e}"
    );
}

// 2. Every documented range is enforced: NaN, ±∞ and values just outside are errors at the
//    range's own key (or, for a value another key needs, a key on its path).
#[test]
fn every_documented_range_rejects_values_outside_it_at_its_key() {
    let mut checked = 0;
    for system in flatbed::systems::Registry::builtin_ref().iter() {
        let base: toml::Table = toml::from_str(system.builtin_scenario()).expect("parses");
        for (pattern, range) in system.ranges() {
            let concrete = pattern.replace("[*]", "[0]");
            let Some(path) = KeyPath::parse(&concrete) else {
                continue;
            };
            // An array of numbers: its first element.
            let path = match path.get(&base) {
                Some(toml::Value::Array(_)) => {
                    KeyPath::parse(&format!("{concrete}[0]")).expect("path")
                }
                _ => path,
            };
            if pattern.contains("[*]") && path.get(&base).is_none() {
                continue; // no such array entry in the built-in scenario
            }

            for v in outside(&range) {
                let mut t = base.clone();
                if path.set(&mut t, toml::Value::Float(v)).is_err() {
                    continue;
                }
                let text = toml::to_string(&t).expect("serialises");
                let e = match Scenario::from_toml(
                    &text,
                    "bad.toml",
                    &flatbed::systems::Registry::builtin(),
                ) {
                    Ok(_) => panic!(
                        "{}: accepted {path} = {v} outside {range}",
                        system.info().id
                    ),
                    Err(e) => e,
                };
                let key = e.key.clone().unwrap_or_default();
                let p = path.to_string();
                if e.message.starts_with("missing field") {
                    // A key of an optional table the built-in scenario leaves out (a decision
                    // rule's parameter) needs the rest of that table: the mutation test
                    // inserts whole tables.
                    continue;
                }
                assert!(
                    key == p
                        || p.starts_with(&key)
                        || key.starts_with(&pattern.replace("[*]", "[0]")),
                    "{}: {p} = {v} rejected at another key: {e}",
                    system.info().id
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 200, "only {checked} values checked");
}

/// NaN, ±∞ and a value just beyond each end of `r`.
fn outside(r: &KeyRange) -> Vec<f64> {
    let mut v = vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        r.max + r.max.abs().max(1.0),
    ];
    v.push(if r.min_open {
        r.min
    } else {
        r.min - r.min.abs().max(1e-3)
    });
    v
}

#[test]
fn nan_is_rejected_for_the_keys_the_old_mutation_test_found() {
    let tt = builtin("three-tank");
    for (old, new, key) in [
        (
            "decision_start_s = 30.0",
            "decision_start_s = nan",
            "ftc.decision_start_s",
        ),
        (
            "isolation_window_s = 30.0",
            "isolation_window_s = nan",
            "ftc.isolation_window_s",
        ),
        ("blend_s = 0.0", "blend_s = nan", "ftc.blend_s"),
        (
            "blend_s = 0.0",
            "blend_s = 5.0\ntransfer = \"conditioned\"",
            "ftc.transfer",
        ),
        ("blend_s = 0.0", "transfer = \"smooth\"", "ftc.transfer"),
        ("onset_s = 250.0", "onset_s = nan", "faults[0].onset_s"),
        (
            "onset_s = 250.0",
            "onset_s = 250.0\nramp_s = nan",
            "faults[0].ramp_s",
        ),
        (
            "flow_sigma_m3_s = 2e-7",
            "flow_sigma_m3_s = nan",
            "three_tank.noise.flow_sigma_m3_s",
        ),
        ("margin = 1.25", "margin = nan", "ftc.margin"),
        (
            "cutoff_rad_s = 0.1",
            "cutoff_rad_s = nan",
            "ftc.estimator.cutoff_rad_s",
        ),
        (
            "plant_step_s = 0.05",
            "plant_step_s = -0.05",
            "three_tank.plant_step_s",
        ),
    ] {
        rejected(&with(tt, old, new), key);
    }
    let q = builtin("quadrotor");
    for (old, new, key) in [
        (
            "theta_band_deg = [1.8, 4.6]",
            "theta_band_deg = [nan, 4.6]",
            "quadrotor.strategy.theta_band_deg[0]",
        ),
        (
            "phi_band_deg = [1.8, 3.9]",
            "phi_band_deg = [1.8, nan]",
            "quadrotor.strategy.phi_band_deg[1]",
        ),
        (
            "plant_step_s = 0.001",
            "plant_step_s = -0.001",
            "quadrotor.plant_step_s",
        ),
    ] {
        rejected(&with(q, old, new), key);
    }
}

#[test]
fn a_rotor_gain_outside_its_range_is_rejected_not_clamped() {
    // amplitude 1000: a gain of 1001 that the plant used to clamp to 1 without a word.
    let text = with(
        builtin("quadrotor"),
        "target = \"theta\"\nkind = \"additive\"\namplitude = 0.05236",
        "target = \"rotor1\"\nkind = \"multiplicative\"\namplitude = 1000.0",
    );
    let text = with(&text, "fidelity = \"analytical\"", "fidelity = \"rapier\"");
    let e = rejected(&text, "faults[0]");
    assert!(
        e.message.contains("[-1, 0]") && e.message.contains("multiplicative"),
        "{e}"
    );
    assert!(!e.message.contains("Some("), "no Rust debug text: {e}");
}

#[test]
fn an_invalid_speed_is_a_command_line_error() {
    for bad in ["nan", "0", "-2", "inf"] {
        let out = flatbed()
            .args(["render", ".", "--frames", "--speed", bad])
            .output()
            .expect("runs");
        assert!(!out.status.success());
        assert!(stderr(&out).contains("positive number"), "{}", stderr(&out));
    }
}

// 3. Campaigns check the scenarios they build.
#[test]
fn a_campaign_fault_is_range_checked_as_a_scenario_fault_is() {
    let text = "name = \"c\"\n[[plant]]\nbuiltin = \"three-tank\"\nfault_free = false\nfaults = [\n  { target = \"x1\", kind = \"additive\", amplitude = 0.08, onset_s = 10.0, ramp_s = 1e300 },\n]\n";
    let e = format!(
        "{:#}",
        Campaign::from_toml(text, "r.toml", None, &flatbed::systems::Registry::builtin())
            .expect_err("a ramp of 1e300 s is refused, as in a scenario")
    );
    assert!(
        e.contains("r.toml")
            && e.contains("line 6")
            && e.contains("plant[0].faults[0]")
            && e.contains("ramp_s"),
        "{e}"
    );
    // The same value in a scenario, for comparison: refused at `faults[0].ramp_s`.
    let sc = std::fs::read_to_string("assets/scenarios/three-tank.toml").expect("shipped");
    let bad = sc.replacen("onset_s = ", "ramp_s = 1e300\nonset_s = ", 1);
    let e = Scenario::from_toml(&bad, "s.toml", &flatbed::systems::Registry::builtin())
        .expect_err("refused");
    assert_eq!(e.key.as_deref(), Some("faults[0].ramp_s"), "{e}");
}

#[test]
fn a_crash_speed_of_zero_is_refused_at_its_key() {
    let sc = std::fs::read_to_string("assets/scenarios/quadrotor-rapier.toml").expect("shipped");
    let bad = sc.replacen(
        "[quadrotor.rapier]",
        "[quadrotor.rapier]\ncrash_speed_m_s = 0.0",
        1,
    );
    assert_ne!(
        bad, sc,
        "the shipped scenario has a [quadrotor.rapier] section"
    );
    let e = Scenario::from_toml(&bad, "c.toml", &flatbed::systems::Registry::builtin())
        .expect_err("every touch of the ground would be a crash");
    assert_eq!(
        e.key.as_deref(),
        Some("quadrotor.rapier.crash_speed_m_s"),
        "{e}"
    );
}

#[test]
fn a_campaign_fault_on_a_target_the_system_lacks_names_the_file_key_and_line() {
    let text = "name = \"c\"\n[[plant]]\nbuiltin = \"three-tank\"\nfault_free = false\nfaults = [\n  { target = \"rotor1\", kind = \"multiplicative\", amplitude = -0.3, onset_s = 10.0 },\n]\n";
    let e = format!(
        "{:#}",
        Campaign::from_toml(text, "c.toml", None, &flatbed::systems::Registry::builtin())
            .expect_err("rejected")
    );
    assert!(
        e.contains("c.toml")
            && e.contains("line 6")
            && e.contains("plant[0].faults[0].target")
            && e.contains("rotor1"),
        "{e}"
    );
}

#[test]
fn a_campaign_sweep_value_the_scenario_rejects_names_the_campaign_key() {
    let text = "[[plant]]\nbuiltin = \"three-tank\"\nsweep = { \"three_tank.noise.level_sigma_m\" = [5e-4, 2.0] }\n";
    let e = format!(
        "{:#}",
        Campaign::from_toml(text, "s.toml", None, &flatbed::systems::Registry::builtin())
            .expect_err("rejected")
    );
    assert!(
        e.contains("s.toml: line 3: key `plant[0].sweep.\"three_tank.noise.level_sigma_m\"`")
            && e.contains("[0, 1] m"),
        "{e}"
    );
}

// 4. Limits on work and memory.
#[test]
fn work_that_would_hang_is_refused_naming_the_key_and_the_limit() {
    let tt = builtin("three-tank");
    for (old, new, key) in [
        (
            "plant_step_s = 0.05",
            "plant_step_s = 0.0",
            "three_tank.plant_step_s",
        ),
        (
            "plant_step_s = 0.05",
            "plant_step_s = 1e-300",
            "three_tank.plant_step_s",
        ),
        ("duration_s = 500.0", "duration_s = 1e9", "duration_s"),
        ("dt_s = 0.1", "dt_s = 1e-7", "dt_s"),
    ] {
        let e = rejected(&with(tt, old, new), key);
        assert!(!e.message.is_empty());
    }
    let e = rejected(&with(tt, "dt_s = 0.1", "dt_s = 1e-5"), "dt_s");
    assert!(
        e.message.contains("FLATBED_MAX_TICKS") && e.message.contains("2000000"),
        "{e}"
    );
    let fluid = builtin("three-tank").replacen(
        "fidelity = \"analytical\"",
        "fidelity = \"fluid-column\"",
        1,
    );
    let e = rejected(
        &format!("{fluid}\n[three_tank.fluid_column]\nmax_step_s = 1e-6\n"),
        "three_tank.fluid_column.max_step_s",
    );
    assert!(e.message.contains("FLATBED_MAX_SUBSTEPS"), "{e}");
    // Short pipes make the water columns stiff: the plant would take 1e-10 s steps.
    rejected(
        &format!(
            "{fluid}\n[three_tank.fluid_column]\npipes = [{{ length_m = 1e-9 }}, {{}}, {{}}]\n"
        ),
        "three_tank.fluid_column.pipes",
    );
    let rapier = with(
        builtin("quadrotor"),
        "fidelity = \"analytical\"",
        "fidelity = \"rapier\"",
    );
    rejected(
        &format!("{rapier}\n[quadrotor.rapier]\nphysics_dt_s = 1e-6\n"),
        "quadrotor.rapier.physics_dt_s",
    );
    let glr = with(
        tt,
        "margin = 1.25",
        "margin = 1.25\ndecision = { rule = \"glr\", window_s = 1e9 }",
    );
    rejected(&glr, "ftc.decision.window_s");
}

#[test]
fn campaign_seed_counts_beyond_the_limit_are_refused_at_their_key() {
    for (line, key) in [
        ("noise_seeds = 1000000000", "plant[0].noise_seeds"),
        ("noise_seeds = 0", "plant[0].noise_seeds"),
    ] {
        let text = format!("[[plant]]\nbuiltin = \"three-tank\"\n{line}\n");
        let e = format!(
            "{:#}",
            Campaign::from_toml(
                &text,
                "n.toml",
                None,
                &flatbed::systems::Registry::builtin()
            )
            .expect_err("rejected")
        );
        assert!(
            e.contains("n.toml") && e.contains(key) && e.contains("line 3"),
            "{e}"
        );
    }
    let text = "[thresholds]\nseeds = 1000000000000\n[[plant]]\nbuiltin = \"three-tank\"\n";
    let e = format!(
        "{:#}",
        Campaign::from_toml(text, "n.toml", None, &flatbed::systems::Registry::builtin())
            .expect_err("rejected")
    );
    assert!(
        e.contains("line 2: key `thresholds.seeds`") && e.contains("FLATBED_MAX_SEEDS"),
        "{e}"
    );
}

#[test]
fn devices_and_endless_files_are_not_read() {
    let dir = TestDir::new("devices");
    let out = flatbed().args(["run", "/dev/zero"]).output().expect("runs");
    assert!(
        !out.status.success() && stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );
    let text = with(
        builtin("three-tank"),
        "margin = 1.25",
        "margin = 1.25\nthresholds = \"/dev/urandom\"",
    );
    let sc = dir.file("urandom.toml", &text);
    let out = flatbed()
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(dir.0.join("o"))
        .output()
        .expect("runs");
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("/dev/urandom") && err.contains("not a regular file"),
        "{err}"
    );
    let out = flatbed()
        .args(["campaign", "/dev/zero", "--out"])
        .arg(dir.0.join("c"))
        .output()
        .expect("runs");
    assert!(
        !out.status.success() && stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn command_line_counts_are_bounded() {
    let dir = TestDir::new("counts");
    let sc = dir.file("t.toml", builtin("three-tank"));
    for args in [
        vec!["thresholds", "SC", "--seeds", "1000000000000"],
        vec!["thresholds", "SC", "--seeds", "0"],
        vec!["campaign", "SC", "--out", "OUT", "--jobs", "100000"],
        vec!["campaign", "SC", "--out", "OUT", "--jobs", "0"],
    ] {
        let t0 = Instant::now();
        let out = flatbed()
            .args(args.iter().map(|a| match *a {
                "SC" => sc.to_string_lossy().into_owned(),
                "OUT" => dir.0.join("out").to_string_lossy().into_owned(),
                a => a.to_string(),
            }))
            .output()
            .expect("runs");
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "{args:?} took {:?}",
            t0.elapsed()
        );
        let err = stderr(&out);
        assert!(err.contains(args[args.len() - 1]), "{args:?}: {err}");
    }
}

#[test]
fn too_many_frames_are_refused_before_the_run_and_limits_follow_their_variables() {
    let dir = TestDir::new("frames");
    let sc = dir.file("t.toml", builtin("three-tank"));
    let t0 = Instant::now();
    let out = flatbed()
        .arg("run")
        .arg(&sc)
        .args(["--frames", "--speed", "1e-9", "--out"])
        .arg(dir.0.join("o"))
        .output()
        .expect("runs");
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("FLATBED_MAX_FRAMES"),
        "{err}"
    );
    assert!(
        !err.contains("making the FTC design"),
        "refused before the design: {err}"
    );
    assert!(t0.elapsed() < Duration::from_secs(10));
    // A lowered tick limit refuses the 5000-tick scenario; a malformed one is an error too.
    let out = flatbed()
        .arg("run")
        .arg(&sc)
        .env("FLATBED_MAX_TICKS", "1000")
        .output()
        .expect("runs");
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("key `dt_s`") && err.contains("the limit is 1000"),
        "{err}"
    );
    let out = flatbed()
        .arg("run")
        .arg(&sc)
        .env("FLATBED_MAX_TICKS", "lots")
        .output()
        .expect("runs");
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("FLATBED_MAX_TICKS = `lots`"),
        "{err}"
    );
}

#[test]
fn the_readme_lists_every_limit_with_its_default_and_variable() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).expect("README");
    let section = readme.split("## Limits").nth(1).expect("a Limits section");
    for limit in flatbed::limits::ALL {
        let var = limit.var.unwrap_or("fixed");
        let rows: Vec<&str> = section
            .lines()
            .take_while(|l| !l.starts_with("## "))
            .filter(|l| l.starts_with('|') && l.contains(&format!("| {} |", limit.default)))
            .collect();
        assert!(
            rows.iter()
                .any(|r| r.trim_end().ends_with(&format!("| `{var}` |"))
                    || r.trim_end().ends_with(&format!("| {var} |"))),
            "no row with default {} naming `{var}` ({}): {rows:?}",
            limit.default,
            limit.what
        );
    }
}

// 5. Infinite values name their key (they once wrote `null` thresholds).
#[test]
fn infinite_margin_or_amplitude_names_the_key() {
    let tt = builtin("three-tank");
    rejected(&with(tt, "margin = 1.25", "margin = inf"), "ftc.margin");
    rejected(
        &with(tt, "amplitude = 0.08", "amplitude = inf"),
        "faults[0].amplitude",
    );
}

#[test]
fn a_decision_start_at_or_after_the_end_of_the_run_names_its_key() {
    // Found by the mutation harness: such runs failed while tuning, with no key.
    let q = builtin("quadrotor");
    let e = rejected(
        &with(q, "decision_start_s = 2.0", "decision_start_s = 80.0"),
        "ftc.decision_start_s",
    );
    assert!(e.message.contains("duration_s"), "{e}");
    let late = with(q, "decision_start_s = 2.0", "decision_start_s = 79.9");
    assert!(
        Scenario::from_toml(&late, "late.toml", &flatbed::systems::Registry::builtin()).is_ok()
    );
}

// 8. A name cannot leave the output directory.
#[test]
fn names_that_would_escape_the_output_directory_are_rejected() {
    let tt = builtin("three-tank");
    for bad in ["../../escape", "a/b", ".hidden", ""] {
        rejected(
            &with(tt, "name = \"three-tank\"", &format!("name = \"{bad}\"")),
            "name",
        );
    }
    let t0 = Instant::now();
    let long = "n".repeat(1 << 20);
    let e = rejected(
        &with(tt, "name = \"three-tank\"", &format!("name = \"{long}\"")),
        "name",
    );
    assert!(e.message.contains("200"), "{e}");
    assert!(
        t0.elapsed() < Duration::from_secs(2),
        "a 1 MB name took {:?}",
        t0.elapsed()
    );
    let e = format!(
        "{:#}",
        Campaign::from_toml(
            "name = \"../../escape\"\n[[plant]]\nbuiltin = \"three-tank\"\n",
            "e.toml",
            None,
            &flatbed::systems::Registry::builtin()
        )
        .expect_err("rejected")
    );
    assert!(e.contains("e.toml: line 1: key `name`"), "{e}");
}

/// A short quadrotor scenario's design with `isolation_rule`, saved as `quad.design.json` in
/// `dir`.
fn quadrotor_design_file(dir: &TestDir, isolation_rule: &str) -> PathBuf {
    let q = with(
        builtin("quadrotor"),
        "duration_s = 80.0",
        "duration_s = 8.0",
    );
    let q = with(
        &q,
        "isolation_rule = \"graded\"",
        &format!("isolation_rule = \"{isolation_rule}\""),
    );
    let q =
        Scenario::from_toml(&q, "q.toml", &flatbed::systems::Registry::builtin()).expect("valid");
    let design = flatbed::systems::builtin_of(&q)
        .expect("system")
        .design(
            &q,
            &flatbed::design::DesignOptions {
                calibration_seeds: 1,
                training_seeds: 1,
            },
        )
        .expect("design");
    let file = dir.0.join("quad.design.json");
    design.save(&file).expect("saved");
    file
}

// 9. A design file is checked by system and residual names.
#[test]
fn a_quadrotor_design_for_a_three_tank_scenario_is_rejected_naming_the_file_and_key() {
    let dir = TestDir::new("design");
    let file = quadrotor_design_file(&dir, "graded");
    let name = file.file_name().and_then(|n| n.to_str()).expect("name");
    let text = with(
        builtin("three-tank"),
        "margin = 1.25",
        &format!("margin = 1.25\nthresholds = \"{name}\""),
    );
    let path = dir.file("tanks.toml", &text);
    let sc = Scenario::load(&path, &flatbed::systems::Registry::builtin()).expect("valid scenario");
    let e = format!(
        "{:#}",
        flatbed::runner::design_for(
            flatbed::systems::builtin_of(&sc).expect("built-in system"),
            &sc,
            Some(&path)
        )
        .expect_err("rejected")
    );
    assert!(
        e.contains("quad.design.json") && e.contains("ftc.thresholds") && e.contains("quadrotor"),
        "{e}"
    );
}

// 9. A design file with the unsigned isolation profiles of an older flatbed is refused by key,
//    not read as signed profiles.
#[test]
fn a_design_with_unsigned_profiles_of_an_older_version_is_refused_by_key() {
    let dir = TestDir::new("design-profiles");
    let file = quadrotor_design_file(&dir, "graded");
    let text = std::fs::read_to_string(&file).expect("read");
    assert!(
        text.contains("\"signed_profiles\""),
        "learned table without profiles"
    );
    assert!(flatbed::design::DesignFile::load(&file).is_ok());
    let old = dir.file(
        "old.design.json",
        &text.replace("\"signed_profiles\"", "\"profiles\""),
    );
    let e = format!(
        "{:#}",
        flatbed::design::DesignFile::load(&old).expect_err("refused")
    );
    assert!(
        e.contains("old.design.json") && e.contains("key `profiles`") && e.contains("older"),
        "{e}"
    );
}

// 9. A design file whose opposite-sign profiles do not fit its table is rejected by key.
#[test]
fn a_design_whose_opposite_profiles_do_not_fit_its_table_is_rejected_by_key() {
    let dir = TestDir::new("design-opposite");
    let file = quadrotor_design_file(&dir, "profile");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("read")).expect("json");
    let rows = json["signed_profiles_opposite"]
        .as_array_mut()
        .expect("a learned table has opposite-sign profiles");
    rows.pop();
    let edited = dir.file("opposite.design.json", &json.to_string());
    let system = flatbed::systems::builtin("quadrotor").expect("built in");
    let sc = flatbed::systems::scenario_of(system).expect("built-in scenario");
    let specs = system.residual_specs(&sc).expect("specs");
    let flatbed::design::DesignFile::Design(d) =
        flatbed::design::DesignFile::load(&edited).expect("loads")
    else {
        panic!("a whole design was saved");
    };
    let e = format!(
        "{:#}",
        d.check(system.info(), &specs).expect_err("rejected")
    );
    assert!(
        e.contains("key `signed_profiles_opposite`") && e.contains("rows"),
        "{e}"
    );
}

// 9. A design file of the right system whose table or residuals do not fit it (edited by hand,
//    or from another version) is rejected in words; a fault site outside the system used to
//    panic in the run.
#[test]
fn a_design_whose_table_or_residuals_do_not_fit_the_system_is_rejected() {
    let dir = TestDir::new("design-table");
    let text = with(
        builtin("three-tank"),
        "duration_s = 500.0",
        "duration_s = 300.0",
    );
    let sc = Scenario::from_toml(&text, "t.toml", &flatbed::systems::Registry::builtin())
        .expect("valid");
    let design = flatbed::systems::builtin_of(&sc)
        .expect("system")
        .design(
            &sc,
            &flatbed::design::DesignOptions {
                calibration_seeds: 1,
                training_seeds: 1,
            },
        )
        .expect("design");
    let json = serde_json::to_value(&design).expect("json");
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit, &str); 5] = [
        (
            "a short row",
            |d| {
                d["table"]["cells"][0]
                    .as_array_mut()
                    .expect("row")
                    .truncate(2);
            },
            "row 1 of the signature table (fault Fx1) has 2 cells",
        ),
        (
            "missing rows",
            |d| {
                d["table"]["cells"]
                    .as_array_mut()
                    .expect("rows")
                    .truncate(2);
            },
            "the signature table has 2 rows",
        ),
        (
            "a sensor the system lacks",
            |d| d["table"]["faults"][0]["site"] = serde_json::json!({ "sensor": 99 }),
            "fault hypotheses Fx1, Fx2, Fx3, Fu1, Fu2",
        ),
        (
            "a residual of another set",
            |d| d["residual_specs"][0]["set"] = serde_json::json!(1),
            "computed from other sets or signals",
        ),
        (
            "a threshold fewer",
            |d| {
                d["thresholds"]["values"]
                    .as_array_mut()
                    .expect("values")
                    .pop();
            },
            "thresholds (5 values)",
        ),
    ];
    for (what, edit, expected) in edits {
        let mut d = json.clone();
        edit(&mut d);
        let file = dir.file("edited.json", &d.to_string());
        let scenario = dir.file(
            "t.toml",
            &with(
                &text,
                "margin = 1.25",
                "margin = 1.25\nthresholds = \"edited.json\"",
            ),
        );
        let sc = Scenario::load(&scenario, &flatbed::systems::Registry::builtin())
            .expect("valid scenario");
        let e = format!(
            "{:#}",
            flatbed::runner::design_for(
                flatbed::systems::builtin_of(&sc).expect("built-in system"),
                &sc,
                Some(&scenario)
            )
            .expect_err(what)
        );
        assert!(
            e.contains(&file.display().to_string())
                && e.contains("ftc.thresholds")
                && e.contains(expected),
            "{what}: {e}"
        );
        assert!(
            !e.contains("[\"") && !e.contains("Some("),
            "{what}: words, not Debug: {e}"
        );
    }
}

// 11. Both three-tank fidelities end an overfilling run with a typed failure of tank 1.
#[test]
fn an_overfilled_tank_ends_the_run_on_both_fidelities() {
    // A −30 cm sensor fault without reconfiguration drives tank 1 over its rim.
    let overfill = |fidelity: &str| {
        let t = with(
            builtin("three-tank"),
            "amplitude = 0.08",
            "amplitude = -0.3",
        );
        let t = with(
            &t,
            "reconfiguration = \"flat-estimate\"",
            "reconfiguration = \"off\"",
        );
        let t = with(&t, "duration_s = 500.0", "duration_s = 1500.0");
        let t = with(
            &t,
            "fidelity = \"analytical\"",
            &format!("fidelity = \"{fidelity}\""),
        );
        Scenario::from_toml(&t, fidelity, &flatbed::systems::Registry::builtin()).expect("valid")
    };
    let analytical = overfill("analytical");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&analytical).expect("built-in system"),
        &analytical,
        None,
    )
    .expect("design");
    let end = |sc: &Scenario| {
        flatbed::systems::builtin_of(sc)
            .expect("built-in system")
            .run(sc, &design, &mut NoRecorder)
            .expect("runs")
            .exit
    };
    let a = end(&analytical);
    let f = end(&overfill("fluid-column"));
    let (ta, tf) = match (&a, &f) {
        (
            ExitStatus::PlantFailed(PlantFailure::LevelOutOfRange {
                tank: 1,
                t_s: ta,
                level_m,
            }),
            ExitStatus::PlantFailed(PlantFailure::Overflowed {
                tank: 1,
                t_s: tf,
                volume_m3,
                capacity_m3,
            }),
        ) => {
            assert!(*level_m > 0.62 && volume_m3 > capacity_m3);
            (*ta, *tf)
        }
        other => panic!("expected tank 1 to overflow on both plants, got {other:?}"),
    };
    assert!(
        !f.is_completed() && f.to_string().contains("tank 1 overflowed"),
        "{f}"
    );
    // The fluid plant's inertia and pump lag shift the moment a little, not the outcome.
    assert!(
        (ta - tf).abs() < 60.0,
        "analytical at {ta} s, fluid-column at {tf} s"
    );
}

// 11. Deeper errors say where they come from, in words.
#[test]
fn a_controller_that_cannot_be_designed_names_the_scenario_key() {
    let text = with(
        builtin("three-tank"),
        "r_input = [2.5e9, 2.5e9]",
        "r_input = [1e-300, 1e-300]",
    );
    let e = rejected(&text, "three_tank.controller");
    assert!(e.message.contains("designing the LQR"), "{e}");
    assert!(
        !e.message.contains("RiccatiDiverged") && !e.message.contains("Singular {"),
        "{e}"
    );
}

#[test]
fn a_calibration_run_that_fails_reports_the_failure_in_words() {
    // The final level 1 mm under the rim: the calibration's az1 −10 % overfills tank 1.
    let text = with(
        builtin("three-tank"),
        "x1_m = [0.35, 0.45]",
        "x1_m = [0.35, 0.619]",
    );
    let sc = Scenario::from_toml(&text, "rim.toml", &flatbed::systems::Registry::builtin())
        .expect("valid");
    let e = format!(
        "{:#}",
        flatbed::runner::design_for(
            flatbed::systems::builtin_of(&sc).expect("built-in system"),
            &sc,
            None
        )
        .expect_err("calibration fails")
    );
    assert!(e.contains("did not complete") && e.contains("tank"), "{e}");
    assert!(
        !e.contains("LevelOutOfRange") && !e.contains("{"),
        "Display, not Debug: {e}"
    );
}

#[test]
fn run_errors_of_a_valid_scenario_name_it() {
    // A thresholds file that does not exist: the error names the file and the key.
    let dir = TestDir::new("missing");
    let text = with(
        builtin("three-tank"),
        "margin = 1.25",
        "margin = 1.25\nthresholds = \"nope.json\"",
    );
    let path = dir.file("m.toml", &text);
    let sc =
        Scenario::load(Path::new(&path), &flatbed::systems::Registry::builtin()).expect("valid");
    let e = format!(
        "{:#}",
        flatbed::runner::design_for(
            flatbed::systems::builtin_of(&sc).expect("built-in system"),
            &sc,
            Some(&path)
        )
        .expect_err("missing file")
    );
    assert!(
        e.contains("nope.json") && e.contains("key `ftc.thresholds`") && e.contains("three-tank"),
        "{e}"
    );
}

// 2. Every number a shipped scenario writes has a documented range, or a bound that depends on
//    other values and is checked beside the ranges: none is taken unchecked.
#[test]
fn every_number_of_the_shipped_scenarios_has_a_documented_range() {
    /// Numbers checked without a fixed range: a seed (any whole number ≥ 0), the polynomial
    /// order (5, 7 or 9), levels (0 up to the tank height).
    const DEPENDENT: [&str; 4] = [
        "seed",
        "trajectory.order",
        "three_tank.trajectory.x1_m[*]",
        "three_tank.trajectory.x3_m[*]",
    ];
    fn numbers(v: &toml::Value, path: String, out: &mut Vec<String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, c) in t {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    numbers(c, p, out);
                }
            }
            toml::Value::Array(a) => {
                for (i, c) in a.iter().enumerate() {
                    numbers(c, format!("{path}[{i}]"), out);
                }
            }
            toml::Value::Float(_) | toml::Value::Integer(_) => out.push(path),
            _ => {}
        }
    }
    /// `faults[0].onset_s` → `faults[*].onset_s`.
    fn generic(p: &str) -> String {
        let mut g = String::new();
        let mut chars = p.chars().peekable();
        while let Some(c) = chars.next() {
            g.push(c);
            if c == '[' {
                while chars.peek().is_some_and(char::is_ascii_digit) {
                    chars.next();
                }
                g.push('*');
            }
        }
        g
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("assets") {
        let path = entry.expect("entry").path();
        let sc = Scenario::load(&path, &flatbed::systems::Registry::builtin())
            .expect("a shipped scenario is valid");
        let ranges = flatbed::systems::builtin_of(&sc).expect("system").ranges();
        let mut found = Vec::new();
        numbers(
            &toml::Value::Table(sc.to_table()),
            String::new(),
            &mut found,
        );
        for p in found {
            let g = generic(&p);
            let ranged = ranges.iter().any(|(k, _)| {
                *k == g
                    || g.strip_suffix("[*]") == Some(k.as_str())
                    || g.starts_with(&format!("{k}["))
            });
            let dependent = DEPENDENT
                .iter()
                .any(|d| g == *d || g.ends_with(&format!(".{d}")));
            assert!(
                ranged || dependent,
                "{}: `{p}` has no documented range",
                path.display()
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} numbers");
}
