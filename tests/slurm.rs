//! A campaign on a real Slurm: a single-node cluster (munged, slurmctld, slurmd on this host,
//! configured in a temporary directory) runs the scripts `flatbed campaign --sbatch 3` writes,
//! submitted with the exact command it prints — a 3-task array whose tasks share one output
//! directory, and the merge as a job depending on the array — and the merged `summary.csv` and
//! `report.md` equal a local unsharded run's byte for byte. The daemons are stopped whatever
//! happens (a guard's `Drop`). Where Slurm is not installed, or not as root, the test says
//! `SKIPPED` and why.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_flatbed");

/// 2 mismatch values × (fault-free + one fault) × 1 seed = 4 runs, a few seconds in all.
const CAMPAIGN: &str = r#"
name = "slurm-smoke"
seed = 11

[[plant]]
builtin = "three-tank"
mismatch = { az1 = [0.0, 0.1] }
noise_seeds = 1
faults = [{ target = "x2", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"#;

/// How long the cluster may take to come up, and the jobs to finish.
const UP_WITHIN: Duration = Duration::from_secs(60);
const DONE_WITHIN: Duration = Duration::from_secs(600);

/// A program on PATH or in the sbin directories (not on a non-root PATH everywhere).
fn find(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/local/sbin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

fn output(cmd: &mut Command) -> (bool, String, String) {
    match cmd.output() {
        Ok(o) => (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        ),
        Err(e) => (false, String::new(), e.to_string()),
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("reading {}: {e}", p.display()))
}

/// The last lines of a log, for failure messages.
fn tail(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    format!(
        "--- {} ---\n{}",
        p.display(),
        lines[lines.len().saturating_sub(15)..].join("\n")
    )
}

/// A free TCP port (bound once and released).
fn free_port() -> u16 {
    std::net::TcpListener::bind("0.0.0.0:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// The daemons of a one-node cluster, and the jobs submitted to it; all stopped on drop.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    bins: Bins,
    daemons: Vec<(&'static str, Child)>,
    jobs: Vec<String>,
}

/// The programs the test runs itself (`sbatch` is run by the printed submit command).
#[derive(Clone)]
struct Bins {
    munged: PathBuf,
    slurmctld: PathBuf,
    slurmd: PathBuf,
    squeue: PathBuf,
    sinfo: PathBuf,
    scancel: PathBuf,
}

impl Cluster {
    fn cmd(&self, program: &Path) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        for (k, _) in std::env::vars() {
            if k.starts_with("SLURM_") && k != "SLURM_CONF" {
                c.env_remove(k);
            }
        }
        c
    }

    fn spawn(&mut self, name: &'static str, program: &Path, args: &[&str]) {
        let log = std::fs::File::create(self.dir.join(format!("{name}.out"))).expect("log file");
        let err = log.try_clone().expect("log file");
        let child = self
            .cmd(program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        self.daemons.push((name, child));
    }

    fn logs(&self) -> String {
        let mut s = String::new();
        for name in [
            "munged.log",
            "slurmctld.log",
            "slurmd.log",
            "slurmctld.out",
            "slurmd.out",
        ] {
            s.push_str(&tail(&self.dir.join(name)));
            s.push('\n');
        }
        s
    }

    /// Writes the configuration and starts munged, slurmctld and slurmd; returns once `sinfo`
    /// shows the node idle.
    fn start(bins: Bins, dir: &Path) -> Self {
        use std::os::unix::fs::PermissionsExt;
        std::fs::create_dir_all(dir).expect("cluster dir");
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700)).expect("chmod");
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).expect("dir");
        }
        // A munge key of our own (munged wants it owned by its user, mode 0600).
        let key = dir.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut bytes))
            .expect("random key");
        std::fs::write(&key, &bytes).expect("write key");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).expect("chmod");

        // The short host name (`hostname -s`): what slurmd looks for in the NodeName lines.
        let full = read(Path::new("/proc/sys/kernel/hostname"));
        let host = full
            .trim()
            .split('.')
            .next()
            .unwrap_or_default()
            .to_string();
        assert!(!host.is_empty(), "no host name");
        let cpus = std::thread::available_parallelism().map_or(1, usize::from);
        let meminfo = read(Path::new("/proc/meminfo"));
        let total_kb: u64 = meminfo
            .lines()
            .find_map(|l| l.strip_prefix("MemTotal:"))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .expect("MemTotal in /proc/meminfo");
        let real_mb = total_kb / 1024 * 9 / 10;
        let socket = dir.join("munge.socket");
        let d = dir.display();
        let conf_text = format!(
            "ClusterName=flatbedtest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={ctld}\n\
             SlurmdPort={slurmd}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             AuthInfo=socket={socket}\n\
             CredType=cred/munge\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core_Memory\n\
             SchedulerType=sched/backfill\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             JobCompType=jobcomp/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             StateSaveLocation={d}/state\n\
             SlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\n\
             SlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/slurmctld.log\n\
             SlurmdLogFile={d}/slurmd.log\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={real_mb} State=UNKNOWN\n\
             PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            ctld = free_port(),
            slurmd = free_port(),
            socket = socket.display(),
        );
        let conf = dir.join("slurm.conf");
        std::fs::write(&conf, conf_text).expect("slurm.conf");
        let mut c = Self {
            dir: dir.to_path_buf(),
            conf: conf.clone(),
            bins: bins.clone(),
            daemons: Vec::new(),
            jobs: Vec::new(),
        };
        let arg = |flag: &str, p: &Path| format!("{flag}={}", p.display());
        c.spawn(
            "munged",
            &bins.munged,
            &[
                "--foreground",
                "--force",
                &arg("--socket", &socket),
                &arg("--key-file", &key),
                &arg("--log-file", &dir.join("munged.log")),
                &arg("--pid-file", &dir.join("munged.pid")),
                &arg("--seed-file", &dir.join("munged.seed")),
            ],
        );
        let t0 = Instant::now();
        while !socket.exists() {
            assert!(
                t0.elapsed() < UP_WITHIN,
                "munged did not start\n{}",
                c.logs()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        let conf_s = conf.display().to_string();
        c.spawn("slurmctld", &bins.slurmctld, &["-D", "-f", &conf_s]);
        c.spawn("slurmd", &bins.slurmd, &["-D", "-f", &conf_s]);
        loop {
            let (_, state, _) = output(c.cmd(&bins.sinfo).args(["-h", "-o", "%t"]));
            if state.trim() == "idle" {
                break;
            }
            let exited = c
                .daemons
                .iter_mut()
                .find_map(|(name, child)| child.try_wait().ok().flatten().map(|st| (*name, st)));
            if let Some((name, st)) = exited {
                panic!("{name} exited ({st})\n{}", c.logs());
            }
            assert!(
                t0.elapsed() < UP_WITHIN,
                "the node is not idle after {UP_WITHIN:?} (sinfo: `{}`)\n{}",
                state.trim(),
                c.logs()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
        c
    }

    /// Whether any of our jobs is still pending or running; panics on a dependency that can
    /// never be satisfied (a failed task).
    fn busy(&self) -> bool {
        let ids = self.jobs.join(",");
        let (ok, out, err) = output(
            self.cmd(&self.bins.squeue)
                .args(["-h", "-j", &ids, "-o", "%i %T %r"]),
        );
        if !ok {
            // Finished jobs age out of squeue ("Invalid job id").
            assert!(err.contains("Invalid job id"), "squeue failed: {err}");
            return false;
        }
        assert!(
            !out.contains("DependencyNeverSatisfied"),
            "a task failed, the merge can never run:\n{out}"
        );
        out.lines().any(|l| {
            ["PENDING", "RUNNING", "COMPLETING", "CONFIGURING"]
                .iter()
                .any(|s| l.contains(s))
        })
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if !self.jobs.is_empty() {
            let _ = self.cmd(&self.bins.scancel).args(&self.jobs).output();
        }
        // Politely first (slurmd ends its job steps), then for good.
        for (_, child) in self.daemons.iter().rev() {
            let _ = Command::new("bash")
                .args(["-c", &format!("kill -TERM {}", child.id())])
                .output();
        }
        let t0 = Instant::now();
        for (name, child) in self.daemons.iter_mut().rev() {
            while matches!(child.try_wait(), Ok(None)) && t0.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(50));
            }
            if matches!(child.try_wait(), Ok(None)) {
                eprintln!("{name} ignored SIGTERM; killing it");
                let _ = child.kill();
                let _ = child.wait();
            }
        }
        if std::thread::panicking() {
            eprintln!("slurm test: cluster files kept in {}", self.dir.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// The programs, or the names of those missing.
fn bins() -> Result<Bins, String> {
    let missing: Vec<&str> = [
        "munged",
        "slurmctld",
        "slurmd",
        "sbatch",
        "squeue",
        "sinfo",
        "scancel",
    ]
    .into_iter()
    .filter(|n| find(n).is_none())
    .collect();
    if !missing.is_empty() {
        return Err(missing.join(", "));
    }
    let get = |n: &str| find(n).unwrap_or_default();
    Ok(Bins {
        munged: get("munged"),
        slurmctld: get("slurmctld"),
        slurmd: get("slurmd"),
        squeue: get("squeue"),
        sinfo: get("sinfo"),
        scancel: get("scancel"),
    })
}

/// A line on the test's real stderr: libtest captures `println!`/`eprintln!` of a passing
/// test, and a skip must never look like a silent pass.
fn say(msg: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{msg}");
}

#[test]
fn a_campaign_as_a_slurm_array_with_a_dependent_merge_equals_the_local_run() {
    let bins = match bins() {
        Ok(b) => b,
        Err(missing) => {
            say(&format!(
                "SKIPPED: slurm not installed (apt-get install slurm-wlm munge); missing: {missing}"
            ));
            return;
        }
    };
    let (_, uid, _) = output(Command::new("id").arg("-u"));
    if uid.trim() != "0" {
        say(&format!(
            "SKIPPED: the single-node Slurm test runs its daemons as root (uid {})",
            uid.trim()
        ));
        return;
    }
    let t_start = Instant::now();
    let root = std::env::temp_dir().join(format!("flatbed-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let mut cluster = Cluster::start(bins, &root.join("cluster"));
    let t_up = t_start.elapsed();

    let file = root.join("slurm-smoke.toml");
    std::fs::write(&file, CAMPAIGN).expect("campaign file");
    let local = root.join("local");
    let shared = root.join("shared");
    let run = |args: &[&str]| {
        let (ok, out, err) = output(cluster.cmd(Path::new(BIN)).args(args));
        assert!(ok, "flatbed {args:?} failed: {err}");
        out
    };
    let f = file.to_str().expect("utf-8");
    run(&["campaign", f, "--out", local.to_str().expect("utf-8")]);
    let printed = run(&[
        "campaign",
        f,
        "--out",
        shared.to_str().expect("utf-8"),
        "--sbatch",
        "3",
    ]);
    let submit = printed
        .lines()
        .skip_while(|l| !l.starts_with("submit both"))
        .nth(1)
        .expect("the submit command")
        .trim()
        .to_string();
    assert!(submit.starts_with("jid=$(sbatch --parsable "), "{printed}");

    // The exact printed command, then the array's id for the bookkeeping.
    let (ok, out, err) = output(
        cluster
            .cmd(Path::new("bash"))
            .args(["-c", &format!("{submit} && echo \"array ${{jid%%;*}}\"")]),
    );
    assert!(ok, "submitting failed: {err}\n{out}\n{}", cluster.logs());
    let merge_id = out
        .lines()
        .find_map(|l| l.strip_prefix("Submitted batch job "))
        .expect("the merge's job id")
        .trim()
        .to_string();
    let array_id = out
        .lines()
        .find_map(|l| l.strip_prefix("array "))
        .expect("the array's job id")
        .trim()
        .to_string();
    cluster.jobs = vec![array_id.clone(), merge_id.clone()];

    let t_submit = Instant::now();
    let merged = shared.join("summary.csv");
    while cluster.busy() || !merged.exists() {
        assert!(
            t_submit.elapsed() < DONE_WITHIN,
            "jobs not done after {DONE_WITHIN:?}\n{}\n{}",
            tail(&shared.join(format!("slurm/merge-{merge_id}.out"))),
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    let t_jobs = t_submit.elapsed();

    for i in 0..3 {
        let log = read(&shared.join(format!("slurm/campaign-{array_id}_{i}.out")));
        assert!(
            log.contains(&format!(
                "shard {i}/3 from Slurm array (SLURM_ARRAY_TASK_ID={i}"
            )),
            "{log}"
        );
        assert!(shared.join(format!("shards/00{i}-of-003.jsonl")).exists());
    }
    let merge_log = read(&shared.join(format!("slurm/merge-{merge_id}.out")));
    assert!(merge_log.contains("4 of 4 runs"), "{merge_log}");
    for file in ["summary.csv", "report.md"] {
        assert_eq!(
            read(&shared.join(file)),
            read(&local.join(file)),
            "{file}: the Slurm run differs from the local one"
        );
    }
    drop(cluster);
    say(&format!(
        "slurm test: cluster up in {:.1} s, array + merge done in {:.1} s, {:.1} s in all",
        t_up.as_secs_f64(),
        t_jobs.as_secs_f64(),
        t_start.elapsed().as_secs_f64()
    ));
    let _ = std::fs::remove_dir_all(&root);
}
