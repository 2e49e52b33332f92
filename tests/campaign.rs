//! Campaigns end to end: a grid runs to one row per run; a resumed or sharded campaign gives the
//! same rows as an uninterrupted one, row for row, also when the shards share one directory
//! concurrently or run from the generated sbatch scripts; a merge never passes off an
//! incomplete set as complete; the same campaign gives the same bits; a bad campaign file is an
//! error naming its key and line.

use flatbed::campaign::{self, Campaign, ExecOptions, Shard};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_flatbed");

/// 2 mismatch values × (fault-free + one fault) × 2 seeds = 8 runs.
const TINY: &str = r#"
name = "tiny"
seed = 7

[[plant]]
builtin = "three-tank"
mismatch = { az1 = [0.0, 0.1] }
noise_seeds = 2
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"#;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatbed-campaign-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

fn write_campaign(dir: &Path, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).expect("campaign dir");
    let p = dir.join("campaign.toml");
    std::fs::write(&p, text).expect("write campaign");
    p
}

fn flatbed(args: &[&str]) -> (bool, String, String) {
    flatbed_env(args, &[])
}

/// Runs flatbed with these scheduler variables set and every other one cleared (the test may
/// itself run inside a Slurm job).
fn flatbed_env(args: &[&str], vars: &[(&str, &str)]) -> (bool, String, String) {
    let out = scheduler_env(Command::new(BIN).args(args), vars)
        .output()
        .expect("run flatbed");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scheduler_env<'a>(cmd: &'a mut Command, vars: &[(&str, &str)]) -> &'a mut Command {
    for (k, _) in std::env::vars() {
        if k.starts_with("SLURM_") || k == "JOB_COMPLETION_INDEX" {
            cmd.env_remove(k);
        }
    }
    cmd.envs(vars.iter().copied())
}

/// Journal lines, sorted (a parallel run appends in completion order).
fn sorted_lines(p: &Path) -> Vec<String> {
    let mut v: Vec<String> = read(p).lines().map(str::to_string).collect();
    v.sort();
    v
}

fn utf8(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn run_cli(file: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "campaign",
        file.to_str().expect("utf-8 path"),
        "--out",
        out.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let (ok, stdout, stderr) = flatbed(&args);
    assert!(ok, "flatbed campaign failed: {stderr}");
    stdout
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("reading {}: {e}", p.display()))
}

#[test]
fn tiny_campaign_writes_one_row_per_run() {
    let d = scratch("tiny");
    let f = write_campaign(&d, TINY);
    let out = d.join("out");
    let stdout = run_cli(&f, &out, &["--jobs", "2"]);
    assert!(stdout.contains("8 runs"), "{stdout}");
    let csv = read(&out.join("summary.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 8, "{csv}");
    assert!(lines[0].starts_with("index,seed,plant,fidelity,mismatch_az1,fault_target"));
    for (i, l) in lines[1..].iter().enumerate() {
        assert!(l.starts_with(&format!("{i},")), "row {i} out of order: {l}");
    }
    // Faulty rows ran with and without reconfiguration; fault-free rows once.
    assert_eq!(csv.matches(",with+off,").count(), 4, "{csv}");
    assert_eq!(read(&out.join("runs.jsonl")).lines().count(), 8);
    let md = read(&out.join("report.md"));
    for heading in [
        "## False alarms on fault-free runs",
        "## Detection and isolation per fault",
        "## Isolation confusion matrix",
        "## Tracking error with and without reconfiguration",
    ] {
        assert!(md.contains(heading), "report.md lacks {heading}");
    }
    assert!(md.contains("Runs in this report: 8 of 8"), "{md}");
    assert!(out.join("charts/false_alarm_rate.png").exists());
    assert!(out.join("charts/detection_delay.png").exists());
    // The throughput of the invocation: printed and in campaign.json.
    assert!(
        stdout.contains("runs/s") && stdout.contains("CPU-s per run"),
        "{stdout}"
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&read(&out.join("campaign.json"))).expect("campaign.json is JSON");
    let t = &manifest["throughput"];
    assert_eq!(t["runs"], 8, "{manifest}");
    assert_eq!(t["threads"], 2, "{manifest}");
    for key in ["runs_per_s", "cpu_s_per_run", "busy_fraction"] {
        let v = t[key].as_f64().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v > 0.0, "{key} = {v} in {manifest}");
    }
}

#[test]
fn resumed_campaign_skips_finished_runs_and_matches_an_uninterrupted_one() {
    let d = scratch("resume");
    let f = write_campaign(&d, TINY);
    let full = d.join("full");
    run_cli(&f, &full, &[]);

    // An interrupted campaign: 5 rows finished, a 6th half written.
    let part = d.join("part");
    std::fs::create_dir_all(&part).expect("dir");
    std::fs::copy(full.join("campaign.json"), part.join("campaign.json")).expect("copy");
    let journal = read(&full.join("runs.jsonl"));
    let lines: Vec<&str> = journal.lines().collect();
    let mut kept = lines[..5].join("\n");
    kept.push('\n');
    kept.extend(lines[5].chars().take(40));
    std::fs::write(part.join("runs.jsonl"), kept).expect("write");

    let c = Campaign::load(&f, &flatbed::systems::Registry::builtin()).expect("campaign");
    let opts = ExecOptions {
        out: part.clone(),
        jobs: Some(2),
        shard: Shard::default(),
        progress: false,
        source: f.display().to_string(),
    };
    let rep = campaign::run(&c, &opts).expect("resume");
    assert_eq!((rep.skipped, rep.executed, rep.rows), (5, 3, 8));
    assert_eq!(
        read(&part.join("summary.csv")),
        read(&full.join("summary.csv"))
    );
    // Once complete, a rerun executes nothing.
    let again = campaign::run(&c, &opts).expect("rerun");
    assert_eq!((again.skipped, again.executed), (8, 0));
    assert_eq!(read(&part.join("runs.jsonl")).lines().count(), 8);
}

#[test]
fn two_shards_merged_equal_the_unsharded_campaign() {
    let d = scratch("shards");
    let f = write_campaign(&d, TINY);
    let full = d.join("full");
    run_cli(&f, &full, &["--jobs", "1"]);
    let (s0, s1, merged) = (d.join("s0"), d.join("s1"), d.join("merged"));
    let o0 = run_cli(&f, &s0, &["--shard", "0/2"]);
    run_cli(&f, &s1, &["--shard", "1/2"]);
    assert!(o0.contains("has 4"), "{o0}");
    // A shard writes only its own journal, named by its tag, and no reports.
    assert_eq!(read(&s0.join("shards/000-of-002.jsonl")).lines().count(), 4);
    assert!(!s0.join("runs.jsonl").exists() && !s0.join("summary.csv").exists());
    let (ok, stdout, stderr) = flatbed(&[
        "merge",
        s0.to_str().expect("utf-8"),
        s1.to_str().expect("utf-8"),
        s0.to_str().expect("utf-8"), // a directory twice: duplicates are dropped
        "--out",
        merged.to_str().expect("utf-8"),
    ]);
    assert!(ok, "merge failed: {stderr}");
    assert!(
        stdout.contains("8 of 8 runs (4 duplicates dropped)"),
        "{stdout}"
    );
    assert_eq!(
        read(&merged.join("summary.csv")),
        read(&full.join("summary.csv"))
    );
    assert_eq!(
        read(&merged.join("report.md")),
        read(&full.join("report.md"))
    );

    // Shards of another campaign do not merge.
    let other = write_campaign(&d.join("other-dir"), &TINY.replace("seed = 7", "seed = 8"));
    let od = d.join("other");
    run_cli(&other, &od, &["--shard", "1/2"]);
    let (ok, _, stderr) = flatbed(&[
        "merge",
        s0.to_str().expect("utf-8"),
        od.to_str().expect("utf-8"),
        "--out",
        d.join("bad").to_str().expect("utf-8"),
    ]);
    assert!(!ok);
    assert!(stderr.contains("not shards of one campaign"), "{stderr}");
}

#[test]
fn same_campaign_gives_identical_summaries_whatever_the_thread_count() {
    let d = scratch("determinism");
    let f = write_campaign(&d, TINY);
    let (a, b) = (d.join("a"), d.join("b"));
    run_cli(&f, &a, &["--jobs", "1"]);
    run_cli(&f, &b, &["--jobs", "2"]);
    assert_eq!(read(&a.join("summary.csv")), read(&b.join("summary.csv")));
    assert_eq!(read(&a.join("report.md")), read(&b.join("report.md")));
}

#[test]
fn the_faults_of_one_point_and_replicate_share_their_noise_seed() {
    let c = Campaign::from_toml(TINY, "tiny", None, &flatbed::systems::Registry::builtin())
        .expect("campaign");
    assert_eq!(c.runs.len(), 8);
    for r in &c.runs {
        let point = u64::from(r.mismatch[0].1 != 0.0);
        assert_eq!(
            r.seed,
            campaign::noise_seed(7, 0, point, r.replicate as u64)
        );
    }
    let distinct: std::collections::BTreeSet<u64> = c.runs.iter().map(|r| r.seed).collect();
    assert_eq!(distinct.len(), 4, "one seed per point and replicate");
    let explicit = TINY.replace("noise_seeds = 2", "noise_seeds = [11, 12]");
    let c = Campaign::from_toml(
        &explicit,
        "tiny",
        None,
        &flatbed::systems::Registry::builtin(),
    )
    .expect("campaign");
    let seeds: Vec<u64> = c.runs.iter().map(|r| r.seed).collect();
    assert_eq!(seeds, [11, 12, 11, 12, 11, 12, 11, 12]);
}

/// The grid point's faulty runs forked from its fault-free run at their onsets (what a campaign
/// executes) give the rows of the runs made alone from t = 0, bit for bit, also for the runs
/// without reconfiguration.
#[test]
fn rows_forked_at_the_onset_equal_the_rows_of_runs_made_alone() {
    let text = TINY.replace(
        "faults = [{ target = \"x1\", kind = \"additive\", amplitude = 0.08, onset_s = 250.0 }]",
        "faults = [{ target = \"x1\", kind = \"additive\", amplitude = 0.08, onset_s = [150.0, 250.0] }, \
         { target = \"u1\", kind = \"multiplicative\", amplitude = -0.2, onset_s = 250.0 }]\n\
         [runs]\ncompare_without_reconfiguration = true",
    );
    let c = Campaign::from_toml(&text, "tiny", None, &flatbed::systems::Registry::builtin())
        .expect("campaign");
    assert_eq!(c.runs.len(), 16);
    let ths = campaign::thresholds(&c).expect("thresholds");
    let groups = campaign::fork_groups(&c.runs);
    assert_eq!(groups.len(), 4, "one group per point and replicate");
    let json = |r: &campaign::RunRow| serde_json::to_string(r).expect("row serialises");
    for g in &groups {
        let members: Vec<&campaign::RunSpec> = g.iter().map(|&i| &c.runs[i]).collect();
        let forked = campaign::execute_group(&c, &ths[0].design, &members);
        for (row, run) in forked.iter().zip(&members) {
            let alone = campaign::execute_one(&c, &ths[0].design, run);
            assert_eq!(json(row), json(&alone), "run {}", run.index);
        }
        assert!(forked.iter().any(|r| r.detected && r.fault.is_some()));
    }
}

#[test]
fn a_journal_in_the_directory_from_another_campaign_is_refused() {
    let d = scratch("foreign");
    let f = write_campaign(&d, TINY);
    let out = d.join("out");
    run_cli(&f, &out, &["--shard", "0/4"]);
    let g = write_campaign(
        &d.join("g"),
        &TINY.replace("az1 = [0.0, 0.1]", "az1 = [0.0]"),
    );
    let (ok, _, stderr) = flatbed(&[
        "campaign",
        g.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(!ok);
    assert!(stderr.contains("use another --out"), "{stderr}");
}

#[test]
fn bad_campaign_files_name_the_key_and_the_line() {
    let d = scratch("bad");
    let cases: [(&str, &[&str]); 4] = [
        // A typo in a key: toml's error names it, with line and column.
        (
            "name = \"x\"\n[[plant]]\nbuiltin = \"three-tank\"\nnosie_seeds = 2\n",
            &["nosie_seeds", "line 4"],
        ),
        // A mismatch parameter the plant does not have.
        (
            "[[plant]]\nbuiltin = \"three-tank\"\n\nmismatch = { az1 = [0.1], bz7 = [0.1] }\n",
            &["plant[0].mismatch.bz7", "line 4", "az1, az2, az3"],
        ),
        // An unknown fidelity.
        (
            "[[plant]]\nbuiltin = \"three-tank\"\nfidelity = [\"analytical\", \"cfd\"]\n",
            &["cfd", "line 3", "analytical"],
        ),
        // A fault on a signal that does not exist.
        (
            "[[plant]]\nbuiltin = \"three-tank\"\nfaults = [\n  { target = \"x9\", kind = \"additive\", amplitude = 0.1, onset_s = 1.0 },\n]\n",
            &["x9", "line 4"],
        ),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let f = write_campaign(&d.join(i.to_string()), text);
        let (ok, _, stderr) = flatbed(&[
            "campaign",
            f.to_str().expect("utf-8"),
            "--out",
            d.join("out").to_str().expect("utf-8"),
        ]);
        assert!(!ok, "case {i} should fail");
        assert!(
            stderr.contains("campaign.toml"),
            "case {i}: no file name in {stderr}"
        );
        for n in *needles {
            assert!(stderr.contains(n), "case {i}: `{n}` missing from {stderr}");
        }
    }
}

#[test]
fn every_shipped_campaign_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/campaigns");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("assets/campaigns") {
        let p = e.expect("entry").path();
        if p.extension().is_some_and(|x| x == "toml") {
            let c = Campaign::load(&p, &flatbed::systems::Registry::builtin())
                .unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
            assert!(!c.runs.is_empty(), "{} has no runs", p.display());
            n += 1;
        }
    }
    assert!(n >= 1);
}

#[test]
fn a_base_scenario_file_and_training_thresholds_work() {
    let d = scratch("training");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/three-tank.toml");
    let text = format!(
        "[thresholds]\ncalibrate = \"training\"\ntraining_seeds = 1\n\n[[plant]]\nscenario = {:?}\nmismatch = {{ az3 = [-0.15, 0.15] }}\n",
        base.display().to_string()
    );
    let f = write_campaign(&d, &text);
    let c = Campaign::load(&f, &flatbed::systems::Registry::builtin()).expect("campaign");
    let ths = campaign::thresholds(&c).expect("training");
    assert_eq!(ths.len(), 1);
    assert_eq!(
        ths[0].set.runs.len(),
        2,
        "one training run per mismatch point"
    );
    // Trained on the grid's own mismatch, the fault-free validation runs raise no alarm.
    let out = d.join("out");
    run_cli(&f, &out, &[]);
    let csv = read(&out.join("summary.csv"));
    assert_eq!(csv.lines().count(), 3);
    let head: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let fa = head
        .iter()
        .position(|h| *h == "false_alarm")
        .expect("column");
    for l in csv.lines().skip(1) {
        assert_eq!(l.split(',').nth(fa), Some("false"), "{l}");
    }
}

#[test]
fn shards_sharing_one_directory_concurrently_merge_to_the_unsharded_campaign() {
    let d = scratch("shared");
    let f = write_campaign(&d, TINY);
    let full = d.join("full");
    run_cli(&f, &full, &["--jobs", "2"]);
    // Three Slurm array tasks at once, one --out.
    let shared = d.join("shared");
    let tasks: Vec<_> = (0..3)
        .map(|i| {
            let id = i.to_string();
            scheduler_env(
                Command::new(BIN).args([
                    "campaign",
                    utf8(&f),
                    "--out",
                    utf8(&shared),
                    "--jobs",
                    "1",
                ]),
                &[
                    ("SLURM_ARRAY_TASK_ID", id.as_str()),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                    ("SLURM_ARRAY_TASK_MIN", "0"),
                    ("SLURM_ARRAY_TASK_MAX", "2"),
                ],
            )
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn shard")
        })
        .collect();
    for (i, t) in tasks.into_iter().enumerate() {
        let o = t.wait_with_output().expect("shard");
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "shard {i}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            stdout.contains(&format!(
                "shard {i}/3 from Slurm array (SLURM_ARRAY_TASK_ID={i}"
            )),
            "{stdout}"
        );
    }
    // Only shard-tagged journals besides the shared manifest and thresholds; no temporary files.
    let mut names: Vec<String> = std::fs::read_dir(&shared)
        .expect("dir")
        .chain(std::fs::read_dir(shared.join("shards")).expect("shards"))
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "000-of-003.jsonl",
            "001-of-003.jsonl",
            "002-of-003.jsonl",
            "campaign.json",
            "shards",
            "thresholds.json"
        ]
    );
    assert_eq!(
        read(&shared.join("thresholds.json")),
        read(&full.join("thresholds.json"))
    );

    // A rerun of a shard skips its finished runs.
    let (ok, stdout, stderr) = flatbed(&[
        "campaign",
        utf8(&f),
        "--out",
        utf8(&shared),
        "--shard",
        "1/3",
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("has 3: 3 already done, 0 run now"),
        "{stdout}"
    );

    // Merged into the shared directory itself, and elsewhere: the unsharded reports, byte for
    // byte, and the unsharded journal's rows, bit for bit (floats round-trip).
    for out in [shared.clone(), d.join("merged")] {
        let (ok, stdout, stderr) = flatbed(&["merge", utf8(&shared), "--out", utf8(&out)]);
        assert!(ok, "merge failed: {stderr}");
        assert!(stdout.contains("8 of 8 runs"), "{stdout}");
        for file in ["summary.csv", "report.md", "thresholds.json"] {
            assert_eq!(read(&out.join(file)), read(&full.join(file)), "{file}");
        }
        assert_eq!(
            sorted_lines(&out.join("runs.jsonl")),
            sorted_lines(&full.join("runs.jsonl"))
        );
    }
}

#[test]
fn merge_refuses_an_incomplete_shard_set_and_names_the_missing_runs() {
    let d = scratch("incomplete");
    let f = write_campaign(&d, TINY);
    let shared = d.join("shared");
    run_cli(&f, &shared, &["--shard", "0/3"]);
    run_cli(&f, &shared, &["--shard", "2/3"]);
    // Shard 1 of 3 (runs 1, 4, 7) never ran; shard 2 (runs 2, 5) lost run 5.
    let j2 = shared.join("shards/002-of-003.jsonl");
    let kept: String = read(&j2)
        .lines()
        .filter(|l| l.contains("\"index\":2,"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(kept.lines().count(), 1);
    std::fs::write(&j2, kept).expect("truncate");
    let merged = d.join("merged");
    let (ok, _, stderr) = flatbed(&["merge", utf8(&shared), "--out", utf8(&merged)]);
    assert!(!ok, "an incomplete merge must fail");
    for needle in [
        "4 of 8 runs have no row",
        "1 of 3 shard journals absent: 001-of-003",
        "missing run indices: 1, 4-5, 7",
        "tiny#1: three-tank analytical",
        "(shard 001-of-003)",
        "tiny#5: three-tank analytical, az1=+0.100, fault-free, seed",
        "tiny#7: three-tank analytical, az1=+0.100, Fx1 additive 0.08 at 250 s, seed",
        "--array=1-2",
        "--allow-incomplete",
    ] {
        assert!(stderr.contains(needle), "`{needle}` missing from {stderr}");
    }
    assert!(!merged.join("summary.csv").exists(), "nothing written");

    let (ok, _, stderr) = flatbed(&[
        "merge",
        utf8(&shared),
        "--out",
        utf8(&merged),
        "--allow-incomplete",
    ]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("4 runs missing"), "{stderr}");
    assert!(read(&merged.join("report.md")).contains("Runs in this report: 4 of 8 (partial"));

    // Rerunning the missing shards completes the set.
    run_cli(&f, &shared, &["--shard", "1/3"]);
    let o = run_cli(&f, &shared, &["--shard", "2/3"]);
    assert!(o.contains("1 already done, 1 run now"), "{o}");
    let (ok, stdout, stderr) = flatbed(&["merge", utf8(&shared), "--out", utf8(&merged)]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("8 of 8 runs"), "{stdout}");
}

#[test]
fn the_shard_comes_from_the_scheduler_environment_or_a_clear_error() {
    let d = scratch("env");
    let f = write_campaign(&d, TINY);
    let out = d.join("out");
    let args = ["campaign", utf8(&f), "--out", utf8(&out)];
    let (ok, _, stderr) = flatbed_env(&args, &[("JOB_COMPLETION_INDEX", "1")]);
    assert!(!ok);
    assert!(
        stderr.contains("JOB_COMPLETION_INDEX=1") && stderr.contains("--shard-count"),
        "{stderr}"
    );
    let (ok, _, stderr) = flatbed_env(
        &args,
        &[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ],
    );
    assert!(!ok);
    assert!(
        stderr.contains("index 7") && stderr.contains("SLURM_ARRAY_TASK_COUNT=4"),
        "{stderr}"
    );
    let (ok, _, stderr) = flatbed_env(&args, &[("SLURM_ARRAY_TASK_ID", "one")]);
    assert!(!ok);
    assert!(stderr.contains("SLURM_ARRAY_TASK_ID=`one`"), "{stderr}");
    // Kubernetes Indexed Job: pod 3 of 4 runs indices 3 and 7.
    let mut k8s = args.to_vec();
    k8s.extend(["--shard-count", "4"]);
    let (ok, stdout, stderr) = flatbed_env(&k8s, &[("JOB_COMPLETION_INDEX", "3")]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("shard 3/4 from Kubernetes Indexed Job (JOB_COMPLETION_INDEX=3"),
        "{stdout}"
    );
    let rows = read(&out.join("shards/003-of-004.jsonl"));
    let idx: Vec<&str> = rows
        .lines()
        .map(|l| {
            l.split("\"index\":")
                .nth(1)
                .and_then(|t| t.split(',').next())
                .expect("index")
        })
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(idx, ["3", "7"]);
    // An explicit --shard wins over the environment.
    let mut explicit = args.to_vec();
    explicit.extend(["--shard", "0/4"]);
    let (ok, stdout, _) = flatbed_env(
        &explicit,
        &[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ],
    );
    assert!(ok);
    assert!(stdout.contains("shard 0/4 from --shard"), "{stdout}");
}

/// The generated scripts run as they are (bash reads `#SBATCH` lines as comments), so without
/// Slurm they are exercised by setting the array variables by hand: the merged reports equal
/// the unsharded ones. (`tests/slurm.rs` submits them to a real Slurm.)
#[test]
fn sbatch_scripts_run_by_hand_merge_to_the_unsharded_campaign() {
    let d = scratch("sbatch");
    let f = write_campaign(&d, TINY);
    let full = d.join("full");
    run_cli(&f, &full, &[]);
    let out = d.join("cluster");
    let stdout = run_cli(&f, &out, &["--sbatch", "3"]);
    let submit = format!(
        "jid=$(sbatch --parsable {0}/campaign.sbatch) && sbatch --dependency=afterok:${{jid%%;*}} {0}/merge.sbatch",
        out.display()
    );
    assert!(stdout.contains(&submit), "{stdout}");
    let script = read(&out.join("campaign.sbatch"));
    assert!(script.contains("#SBATCH --array=0-2"), "{script}");
    assert!(
        script.contains("#SBATCH --job-name=flatbed-tiny"),
        "{script}"
    );
    assert!(
        script.contains(&format!(
            "{BIN} campaign {} --out {} --shard-count 3",
            f.display(),
            out.display()
        )),
        "{script}"
    );
    assert!(
        out.join("slurm").is_dir(),
        "the log directory exists before the jobs start"
    );
    assert!(!out.join("campaign.json").exists(), "--sbatch runs nothing");
    for i in 0..3 {
        let id = i.to_string();
        let o = scheduler_env(
            Command::new("bash").arg(out.join("campaign.sbatch")),
            &[
                ("SLURM_ARRAY_TASK_ID", id.as_str()),
                ("SLURM_CPUS_PER_TASK", "1"),
            ],
        )
        .output()
        .expect("bash");
        assert!(
            o.status.success(),
            "task {i}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let o = Command::new("bash")
        .arg(out.join("merge.sbatch"))
        .output()
        .expect("bash");
    assert!(
        o.status.success(),
        "merge: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    for file in ["summary.csv", "report.md"] {
        assert_eq!(read(&out.join(file)), read(&full.join(file)), "{file}");
    }
    // More tasks than runs is refused.
    let (ok, _, stderr) = flatbed(&["campaign", utf8(&f), "--out", utf8(&out), "--sbatch", "9"]);
    assert!(!ok && stderr.contains("only 8 runs"), "{stderr}");
}

/// Two blocks that differ only in their decision rule and calibration protocol run the same
/// grid: one line each in `metrics.json`, over the same runs, whose confusion matrix accounts
/// for every faulty run; the box design carries its held-out false-alarm rate.
#[test]
fn blocks_differing_only_in_the_rule_compare_on_the_same_runs() {
    let d = scratch("rules");
    let f = write_campaign(
        &d,
        r#"
name = "rules"
seed = 3

[[plant]]
builtin = "three-tank"
set = { name = "tt fixed" }
mismatch = { az1 = [-0.2, 0.2] }
noise_seeds = [1]
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]

[[plant]]
builtin = "three-tank"
set = { name = "tt adaptive", "ftc.decision" = { rule = "adaptive", tau_s = 100.0 }, "ftc.calibration" = { protocol = "box", range = 0.2, samples = 4, held_out = 4 } }
mismatch = { az1 = [-0.2, 0.2] }
noise_seeds = [1]
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"#,
    );
    let out = d.join("out");
    run_cli(&f, &out, &["--jobs", "2"]);
    let m: serde_json::Value =
        serde_json::from_str(&read(&out.join("metrics.json"))).expect("metrics.json");
    let lines = m.as_array().expect("an array of lines");
    assert_eq!(lines.len(), 2, "{m:#}");
    assert_eq!(lines[0]["plant"], "tt fixed");
    assert_eq!(lines[1]["plant"], "tt adaptive");
    for l in lines {
        assert_eq!(l["fault_free"][0], 2, "{l:#}");
        assert_eq!(l["faulty"][0], 2, "{l:#}");
        let counted: u64 = l["confusion"]["Fx1"]
            .as_object()
            .expect("the Fx1 row")
            .values()
            .map(|v| v.as_u64().expect("a count"))
            .sum();
        assert_eq!(counted, 2, "{l:#}");
        assert!(l["faulty"][1].as_u64() <= l["faulty"][0].as_u64());
    }
    assert!(lines[0]["design_held_out"].is_null());
    assert_eq!(lines[1]["design_held_out"]["runs"], 4, "{:#}", lines[1]);
    let md = read(&out.join("report.md"));
    assert!(md.contains("## Comparison of the designs"), "{md}");
    assert!(
        md.contains("| tt adaptive | analytical | adaptive τ=100 s | box ±0.2"),
        "{md}"
    );
}

#[test]
fn a_two_parameter_grid_is_drawn_as_heatmaps_of_false_alarms_and_detections() {
    let d = scratch("heatmap");
    let f = write_campaign(
        &d,
        r#"
name = "grid"
seed = 5

[[plant]]
builtin = "three-tank"
mismatch = { az1 = [-0.1, 0.1], az3 = [-0.1, 0.1] }
noise_seeds = 1
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"#,
    );
    let out = d.join("out");
    run_cli(&f, &out, &["--jobs", "2"]);
    for chart in [
        "false_alarm_heatmap_az1_az3.png",
        "detection_heatmap_az1_az3.png",
        "false_alarm_rate.png",
    ] {
        let p = out.join("charts").join(chart);
        let bytes = std::fs::read(&p).unwrap_or_default();
        assert!(
            bytes.starts_with(b"\x89PNG"),
            "{} is not a PNG",
            p.display()
        );
    }
}
