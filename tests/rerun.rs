//! A rerun into an existing output directory replaces it as a whole: a `flatbed run` killed
//! mid-way (SIGKILL, while its `<out>.partial` exists) or failing with an error leaves the
//! previous complete outputs byte for byte as they were, and the next run that completes
//! leaves no `.partial`, `.old` or `.tmp` behind.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn flatbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flatbed"))
}

fn three_tank() -> &'static str {
    flatbed::systems::builtin("three-tank")
        .expect("built in")
        .builtin_scenario()
}

/// A scratch directory removed on drop.
struct TestDir(PathBuf);

impl TestDir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("flatbed-rerun-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        Self(d)
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Every file under `dir` (relative path → bytes).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("under dir").to_path_buf();
                out.insert(rel, std::fs::read(&p).expect("readable file"));
            }
        }
    }
    out
}

/// Names under `dir` (recursively) that a finished run must not leave.
fn leftovers(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable dir").flatten() {
            let p = e.path();
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if name.ends_with(".partial") || name.ends_with(".old") || name.ends_with(".tmp") {
                found.push(p.clone());
            }
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    found
}

fn run_ok(scenario: &Path, out: &Path) {
    let o = flatbed()
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_killed_rerun_leaves_the_previous_outputs_intact_and_the_next_run_cleans_up() {
    let tmp = TestDir::new("kill");
    let scenario = tmp.0.join("tanks.toml");
    std::fs::write(&scenario, three_tank()).expect("write");
    let out = tmp.0.join("out");
    run_ok(&scenario, &out);
    let before = snapshot(&out);
    assert!(
        before.contains_key(Path::new("summary.json")) && before.len() > 4,
        "{:?}",
        before.keys()
    );

    // A long run reusing the design (no calibration first), killed while it writes.
    std::fs::copy(out.join("design.json"), tmp.0.join("design.json")).expect("copy design");
    let long = three_tank()
        .replacen("duration_s = 500.0", "duration_s = 40000.0", 1)
        .replacen(
            "margin = 1.25",
            "margin = 1.25\nthresholds = \"design.json\"",
            1,
        );
    let long_scenario = tmp.0.join("long.toml");
    std::fs::write(&long_scenario, long).expect("write");
    let mut child = flatbed()
        .arg("run")
        .arg(&long_scenario)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawns");
    let partial = tmp.0.join("out.partial");
    let t0 = Instant::now();
    while !partial.exists() {
        assert!(
            child.try_wait().expect("waits").is_none(),
            "the long run ended before its outputs were started"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no {} after 120 s",
            partial.display()
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        child.try_wait().expect("waits").is_none(),
        "the long run finished before it could be killed: lengthen it"
    );
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("reaped");
    assert!(!status.success());
    assert_eq!(
        snapshot(&out),
        before,
        "the killed run changed the previous outputs"
    );

    // The next run replaces them whole and removes the killed run's partial directory.
    run_ok(&scenario, &out);
    assert_eq!(leftovers(&tmp.0), Vec::<PathBuf>::new());
    let after = snapshot(&out);
    assert_eq!(
        after.keys().collect::<Vec<_>>(),
        before.keys().collect::<Vec<_>>(),
        "the same files again"
    );
    assert_eq!(
        after.get(Path::new("summary.json")),
        before.get(Path::new("summary.json"))
    );
}

#[test]
fn a_rerun_failing_with_an_error_leaves_the_previous_outputs_intact() {
    let tmp = TestDir::new("fail");
    let scenario = tmp.0.join("tanks.toml");
    std::fs::write(&scenario, three_tank()).expect("write");
    let out = tmp.0.join("out");
    run_ok(&scenario, &out);
    let before = snapshot(&out);
    // A design file that is not one.
    std::fs::write(
        tmp.0.join("bad.json"),
        "{\"system\": \"three-tank\", \"sets\": 3}",
    )
    .expect("write");
    let bad = three_tank().replacen(
        "margin = 1.25",
        "margin = 1.25\nthresholds = \"bad.json\"",
        1,
    );
    let bad_scenario = tmp.0.join("bad.toml");
    std::fs::write(&bad_scenario, bad).expect("write");
    let o = flatbed()
        .arg("run")
        .arg(&bad_scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("bad.json") && err.contains("sets"),
        "{err}"
    );
    assert_eq!(
        snapshot(&out),
        before,
        "the failed run changed the previous outputs"
    );
    assert_eq!(leftovers(&tmp.0), Vec::<PathBuf>::new());
}
