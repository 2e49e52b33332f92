//! `flatbed campaign FILE --out DIR --sbatch N`: writes (never submits) two Slurm batch scripts,
//! `DIR/campaign.sbatch` (an N-task array: each task runs its shard into the shared `DIR`) and
//! `DIR/merge.sbatch` (the merge, submitted to run after every task succeeded), with resources
//! estimated from the campaign itself.
//!
//! Estimate (printed into the script): a few probe runs measured here — the first run of every
//! (plant block, fidelity, fault-free/faulty) group of the grid, one at a time — give each
//! group's cost per run; the calibration of the thresholds, which every shard repeats, is timed
//! too. A task's work is the calibration, plus the sum of its runs' group costs divided by its
//! CPUs, plus one slowest run (the last one may start late). The time limit is
//! [`SAFETY`] × that + [`SLACK_S`] (start-up, a slower or busier node), rounded up to a minute.
//! Memory: [`SAFETY`] × the peak resident memory measured here × CPUs per task, at least
//! [`MIN_MEM_MB`]. The merge: [`MERGE_S_PER_ROW`] and [`MERGE_BYTES_PER_ROW`] × runs, with the
//! same safety factor and slack. Edit the `#SBATCH` lines to taste: the scripts are plain text.

use super::expand::{Campaign, RunSpec};
use super::rows::execute_one;
use super::training::{ThresholdEntry, thresholds};
use crate::output::write_atomic;
use anyhow::{Context, Result, anyhow, bail};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// File name of the array script in the campaign directory.
pub const CAMPAIGN_SCRIPT: &str = "campaign.sbatch";
/// File name of the merge script in the campaign directory.
pub const MERGE_SCRIPT: &str = "merge.sbatch";
/// Directory of the jobs' stdout/stderr files in the campaign directory.
pub const LOGS: &str = "slurm";
/// Factor between the estimated and the requested time and memory.
pub const SAFETY: f64 = 3.0;
/// Added to every time limit, s.
pub const SLACK_S: f64 = 120.0;
/// Smallest memory request, MB.
pub const MIN_MEM_MB: u64 = 512;
/// Merge cost per journal row, s: `cargo run --release --example merge_rows` measured a median
/// of 56 µs/row wall (≈ 12 µs/row CPU) for 10⁵ rows on a loaded 2-core machine; rounded up.
pub const MERGE_S_PER_ROW: f64 = 1e-4;
/// Merge memory per journal row, bytes: all rows are held at once; the same example peaked at
/// 194 MB for 10⁵ rows (≈ 1.9 kB/row); rounded up.
pub const MERGE_BYTES_PER_ROW: f64 = 2048.0;

/// What the measurements say about one campaign's array.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Array tasks = shards.
    pub tasks: usize,
    /// Runs in the campaign.
    pub total_runs: usize,
    /// Runs of the largest shard.
    pub runs_per_task: usize,
    /// CPUs per task (`--cpus-per-task`, and the task's `--jobs`).
    pub cpus_per_task: usize,
    /// Calibration of the thresholds as measured here, s.
    pub calibration_s: f64,
    /// The costliest probe run, s.
    pub slowest_run_s: f64,
    /// The costliest shard's estimated work, s.
    pub task_estimate_s: f64,
    /// `--time` of the array tasks, s.
    pub time_limit_s: u64,
    /// `--mem` of the array tasks, MB.
    pub mem_mb: u64,
    /// `--time` of the merge, s.
    pub merge_time_limit_s: u64,
    /// `--mem` of the merge, MB.
    pub merge_mem_mb: u64,
}

/// The measured inputs of a [`Plan`].
#[derive(Debug, Clone, PartialEq)]
pub struct Costs {
    /// Calibration of the thresholds, s.
    pub calibration_s: f64,
    /// Cost of one run of each run (by index), s: its group's probe.
    pub run_s: Vec<f64>,
    /// Peak resident memory of the process that measured them, MB.
    pub peak_rss_mb: f64,
}

/// Minutes, rounded up, in seconds.
fn whole_minutes(s: f64) -> u64 {
    (s.max(0.0) / 60.0).ceil() as u64 * 60
}

/// The plan of an array of `tasks` shards with `cpus` CPUs each, from measured costs.
pub fn plan(tasks: usize, cpus: usize, costs: &Costs) -> Result<Plan> {
    let total = costs.run_s.len();
    if tasks == 0 || cpus == 0 {
        bail!("--sbatch {tasks} with {cpus} CPUs per task: need at least one of each");
    }
    if tasks > total {
        bail!("--sbatch {tasks}: the campaign has only {total} runs (at most one task per run)");
    }
    let mut work = vec![0.0; tasks];
    for (i, c) in costs.run_s.iter().enumerate() {
        work[i % tasks] += c;
    }
    let slowest = costs.run_s.iter().copied().fold(0.0, f64::max);
    let busiest = work.iter().copied().fold(0.0, f64::max);
    let estimate = costs.calibration_s + busiest / cpus as f64 + slowest;
    let mem = (SAFETY * costs.peak_rss_mb * cpus as f64).ceil() as u64;
    let merge_s = total as f64 * MERGE_S_PER_ROW;
    let merge_mb = (SAFETY * (costs.peak_rss_mb + total as f64 * MERGE_BYTES_PER_ROW / 1e6)).ceil();
    Ok(Plan {
        tasks,
        total_runs: total,
        runs_per_task: total.div_ceil(tasks),
        cpus_per_task: cpus,
        calibration_s: costs.calibration_s,
        slowest_run_s: slowest,
        task_estimate_s: estimate,
        time_limit_s: whole_minutes(SAFETY * estimate + SLACK_S),
        mem_mb: mem.max(MIN_MEM_MB),
        merge_time_limit_s: whole_minutes(SAFETY * merge_s + SLACK_S),
        merge_mem_mb: (merge_mb as u64).max(MIN_MEM_MB),
    })
}

/// Peak resident memory of this process, MB (`VmHWM` of /proc/self/status; `None` elsewhere).
fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Measures a campaign here: the calibration, and one probe run per (plant block, fidelity,
/// faulty) group, whose time stands for every run of the group.
pub fn measure(c: &Campaign) -> Result<Costs> {
    let t0 = Instant::now();
    let ths: Vec<ThresholdEntry> = thresholds(c)?;
    let calibration_s = t0.elapsed().as_secs_f64();
    type Group = (usize, crate::scenario::Fidelity, bool);
    let group = |r: &RunSpec| -> Group { (r.block, r.fidelity.clone(), r.fault.is_some()) };
    let mut probe: Vec<(Group, f64)> = Vec::new();
    for r in &c.runs {
        let g = group(r);
        if probe.iter().any(|(h, _)| *h == g) {
            continue;
        }
        let th = ths
            .iter()
            .find(|t| t.block == r.block && t.fidelity == r.fidelity)
            .ok_or_else(|| anyhow!("no thresholds for run {}", r.index))?;
        let t = Instant::now();
        std::hint::black_box(execute_one(c, &th.design, r));
        probe.push((g, t.elapsed().as_secs_f64()));
    }
    let cost = |r: &RunSpec| {
        probe
            .iter()
            .find(|(h, _)| *h == group(r))
            .map_or(0.0, |(_, s)| *s)
    };
    let run_s = c.runs.iter().map(cost).collect();
    Ok(Costs {
        calibration_s,
        run_s,
        peak_rss_mb: peak_rss_mb().unwrap_or(MIN_MEM_MB as f64),
    })
}

/// `D-HH:MM:SS`, Slurm's time format.
fn slurm_time(s: u64) -> String {
    let (d, h, m, sec) = (s / 86_400, s / 3600 % 24, s / 60 % 60, s % 60);
    format!("{d}-{h:02}:{m:02}:{sec:02}")
}

/// A word for a shell command line: as is when it holds only safe characters, else quoted.
fn sh_quote(s: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "/._+-=:,@".contains(c);
    if !s.is_empty() && s.chars().all(safe) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// A path that goes into an `#SBATCH` line, where Slurm neither unquotes nor leaves `%` alone.
fn directive_path(p: &Path) -> Result<String> {
    let s = p
        .to_str()
        .ok_or_else(|| anyhow!("{}: not UTF-8", p.display()))?;
    if s.chars().any(|c| c.is_whitespace() || "%'\"\\".contains(c)) {
        bail!(
            "{s}: an #SBATCH --output path cannot hold spaces, quotes, backslashes or `%`; choose \
             another --out"
        );
    }
    Ok(s.to_string())
}

/// The job name Slurm shows: `flatbed-<campaign name>` in letters, digits, `.`, `_`, `-`.
fn job_name(campaign: &str) -> String {
    let clean: String = campaign
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("flatbed-{clean}")
}

/// Absolute paths the scripts use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Paths {
    /// The `flatbed` binary.
    pub exe: PathBuf,
    /// The campaign file.
    pub file: PathBuf,
    /// The shared campaign directory.
    pub out: PathBuf,
}

/// The shell command that submits both scripts, the merge depending on the whole array
/// (`--parsable` prints `jobid[;cluster]`).
pub fn submit_command(out: &Path) -> String {
    let q = |n: &str| sh_quote(&out.join(n).display().to_string());
    format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:${{jid%%;*}} {}",
        q(CAMPAIGN_SCRIPT),
        q(MERGE_SCRIPT)
    )
}

/// The two scripts' text: (`campaign.sbatch`, `merge.sbatch`).
pub fn scripts(c: &Campaign, plan: &Plan, p: &Paths) -> Result<(String, String)> {
    let logs = directive_path(&p.out.join(LOGS))?;
    let q = |p: &Path| sh_quote(&p.display().to_string());
    let name = job_name(&c.name);
    let mut a = String::new();
    let _ = writeln!(a, "#!/bin/bash");
    let _ = writeln!(
        a,
        "# Campaign `{}` (hash {}): {} runs as {} array tasks (shards) of at most {} runs, all \
         writing\n# the shared directory {}. Written by `flatbed campaign --sbatch {}`; submit \
         with the merge:\n#   {}\n# Rerun failed or missing shards with e.g. `sbatch \
         --array=3,7 {}` (a finished shard's runs are skipped).",
        c.name,
        c.hash,
        plan.total_runs,
        plan.tasks,
        plan.runs_per_task,
        p.out.display(),
        plan.tasks,
        submit_command(&p.out),
        p.out.join(CAMPAIGN_SCRIPT).display(),
    );
    let _ = writeln!(
        a,
        "# Estimate measured here: calibration {:.1} s, slowest run {:.2} s, costliest task \
         {:.1} s on {} CPU(s);\n# --time = {SAFETY} × estimate + {SLACK_S} s, --mem = {SAFETY} × \
         peak memory × CPUs (at least {MIN_MEM_MB} MB).",
        plan.calibration_s, plan.slowest_run_s, plan.task_estimate_s, plan.cpus_per_task
    );
    let _ = writeln!(a, "#SBATCH --job-name={name}");
    let _ = writeln!(a, "#SBATCH --array=0-{}", plan.tasks - 1);
    let _ = writeln!(a, "#SBATCH --ntasks=1");
    let _ = writeln!(a, "#SBATCH --cpus-per-task={}", plan.cpus_per_task);
    let _ = writeln!(a, "#SBATCH --mem={}M", plan.mem_mb);
    let _ = writeln!(a, "#SBATCH --time={}", slurm_time(plan.time_limit_s));
    let _ = writeln!(a, "#SBATCH --output={logs}/campaign-%A_%a.out");
    let _ = writeln!(a, "set -euo pipefail");
    let _ = writeln!(
        a,
        "# The shard is SLURM_ARRAY_TASK_ID of {} (--shard-count pins the count, so a partial\n\
         # --array rerun still runs the right shards).",
        plan.tasks
    );
    let _ = writeln!(
        a,
        "exec {} campaign {} --out {} --shard-count {} --jobs \"${{SLURM_CPUS_PER_TASK:-{}}}\"",
        q(&p.exe),
        q(&p.file),
        q(&p.out),
        plan.tasks,
        plan.cpus_per_task
    );

    let mut m = String::new();
    let _ = writeln!(m, "#!/bin/bash");
    let _ = writeln!(
        m,
        "# Merges the {} shards of campaign `{}` in {} into its summary.csv, report.md and \
         charts;\n# submit after the array: {}",
        plan.tasks,
        c.name,
        p.out.display(),
        submit_command(&p.out)
    );
    let _ = writeln!(m, "#SBATCH --job-name={name}-merge");
    let _ = writeln!(m, "#SBATCH --ntasks=1");
    let _ = writeln!(m, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(m, "#SBATCH --mem={}M", plan.merge_mem_mb);
    let _ = writeln!(m, "#SBATCH --time={}", slurm_time(plan.merge_time_limit_s));
    let _ = writeln!(m, "#SBATCH --output={logs}/merge-%j.out");
    let _ = writeln!(m, "set -euo pipefail");
    let _ = writeln!(
        m,
        "exec {} merge {} --out {}",
        q(&p.exe),
        q(&p.out),
        q(&p.out)
    );
    Ok((a, m))
}

/// What [`write()`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The plan the scripts follow.
    pub plan: Plan,
    /// `DIR/campaign.sbatch`.
    pub campaign_script: PathBuf,
    /// `DIR/merge.sbatch`.
    pub merge_script: PathBuf,
    /// The command that submits both.
    pub submit: String,
}

/// Measures the campaign, then writes both scripts into `out` (and creates `out/slurm/` for the
/// jobs' logs: Slurm does not create it). `file` and `out` are made absolute; the binary is
/// this process's.
pub fn write(c: &Campaign, file: &Path, out: &Path, tasks: usize, cpus: usize) -> Result<Written> {
    if tasks == 0 {
        bail!("--sbatch 0: need at least one array task");
    }
    let abs = |p: &Path| {
        std::path::absolute(p).with_context(|| format!("making {} absolute", p.display()))
    };
    let paths = Paths {
        exe: std::env::current_exe().context("locating the flatbed binary")?,
        file: abs(file)?,
        out: abs(out)?,
    };
    if paths.out.join(super::journal::MANIFEST).exists() {
        let m = super::journal::Manifest::read(&paths.out)?;
        if m.hash != c.hash {
            bail!(
                "{} holds campaign `{}` (hash {}), not this one (hash {}); use another --out",
                paths.out.display(),
                m.name,
                m.hash,
                c.hash
            );
        }
    }
    let costs = measure(c)?;
    let plan = plan(tasks, cpus, &costs)?;
    let (a, m) = scripts(c, &plan, &paths)?;
    let logs = paths.out.join(LOGS);
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let (sa, sm) = (
        paths.out.join(CAMPAIGN_SCRIPT),
        paths.out.join(MERGE_SCRIPT),
    );
    write_atomic(&sa, a.as_bytes())?;
    write_atomic(&sm, m.as_bytes())?;
    Ok(Written {
        plan,
        campaign_script: sa,
        merge_script: sm,
        submit: submit_command(&paths.out),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = r#"
name = "tiny grid"
seed = 7
[[plant]]
builtin = "three-tank"
mismatch = { az1 = [0.0, 0.1] }
noise_seeds = 2
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"#;

    fn costs(run_s: Vec<f64>) -> Costs {
        Costs {
            calibration_s: 10.0,
            run_s,
            peak_rss_mb: 100.0,
        }
    }

    #[test]
    fn the_time_limit_covers_the_costliest_shard_with_margin() {
        // Runs 0, 2, 4 cost 1 s; 1, 3, 5 cost 5 s: shard 1 of 2 is the costly one.
        let c = costs(vec![1.0, 5.0, 1.0, 5.0, 1.0, 5.0]);
        let p = plan(2, 1, &c).expect("plan");
        assert_eq!(p.runs_per_task, 3);
        assert_eq!(p.task_estimate_s, 10.0 + 15.0 + 5.0);
        assert_eq!(p.time_limit_s, whole_minutes(SAFETY * 30.0 + SLACK_S));
        assert!(p.time_limit_s as f64 >= SAFETY * p.task_estimate_s);
        // Two CPUs halve the runs' share, not the calibration.
        let p2 = plan(2, 2, &c).expect("plan");
        assert_eq!(p2.task_estimate_s, 10.0 + 7.5 + 5.0);
        assert_eq!(p2.mem_mb, 600);
        assert_eq!(plan(1, 1, &c).expect("plan").mem_mb, MIN_MEM_MB);
        assert!(plan(7, 1, &c).is_err(), "more tasks than runs");
        assert!(plan(0, 1, &c).is_err());
    }

    #[test]
    fn slurm_times_and_quoting() {
        assert_eq!(slurm_time(3 * 86_400 + 3600 + 120 + 5), "3-01:02:05");
        assert_eq!(slurm_time(600), "0-00:10:00");
        assert_eq!(sh_quote("/a/b-c_d.toml"), "/a/b-c_d.toml");
        assert_eq!(sh_quote("/a b/it's"), r"'/a b/it'\''s'");
        assert_eq!(job_name("tiny grid/1"), "flatbed-tiny_grid_1");
        assert!(directive_path(Path::new("/x/my dir")).is_err());
        assert!(directive_path(Path::new("/x/100%")).is_err());
    }

    #[test]
    fn scripts_run_the_shard_from_the_array_and_merge_the_shared_dir() {
        let c = Campaign::from_toml(TINY, "tiny", None, &crate::systems::Registry::builtin())
            .expect("campaign");
        let p = plan(3, 2, &costs(vec![1.0; c.runs.len()])).expect("plan");
        let paths = Paths {
            exe: "/opt/flatbed/bin/flatbed".into(),
            file: "/home/u/c.toml".into(),
            out: "/scratch/u/out".into(),
        };
        let (a, m) = scripts(&c, &p, &paths).expect("scripts");
        for line in [
            "#SBATCH --job-name=flatbed-tiny_grid",
            "#SBATCH --array=0-2",
            "#SBATCH --cpus-per-task=2",
            "#SBATCH --output=/scratch/u/out/slurm/campaign-%A_%a.out",
            "exec /opt/flatbed/bin/flatbed campaign /home/u/c.toml --out /scratch/u/out \
             --shard-count 3 --jobs \"${SLURM_CPUS_PER_TASK:-2}\"",
        ] {
            assert!(
                a.lines().any(|l| l == line),
                "campaign.sbatch lacks `{line}`:\n{a}"
            );
        }
        assert!(a.contains(&format!("#SBATCH --time={}", slurm_time(p.time_limit_s))));
        assert!(a.contains(&format!("#SBATCH --mem={}M", p.mem_mb)));
        assert!(
            m.lines()
                .any(|l| l
                    == "exec /opt/flatbed/bin/flatbed merge /scratch/u/out --out /scratch/u/out"),
            "{m}"
        );
        assert!(m.contains("#SBATCH --job-name=flatbed-tiny_grid-merge"));
        assert_eq!(
            submit_command(&paths.out),
            "jid=$(sbatch --parsable /scratch/u/out/campaign.sbatch) && \
             sbatch --dependency=afterok:${jid%%;*} /scratch/u/out/merge.sbatch"
        );
    }
}
