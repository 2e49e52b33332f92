//! Where the sharded campaign scheme stops scaling: the cost of `flatbed merge` and the size of
//! the journal per run, on synthetic rows (no simulation).
//!
//! ```sh
//! cargo run --release --example merge_rows -- [ROWS=100000] [SHARDS=100] [REPEATS=5]
//! ```
//!
//! Writes ROWS synthetic journal rows (realistic shape: two mismatch keys, half of them faulty
//! with every optional number set) into SHARDS shard journals of one shared campaign directory,
//! then times `merge` (read, deduplicate, check completeness, write the merged journal,
//! `summary.csv`, `report.md` and the charts) REPEATS times and prints the median, the journal
//! bytes per row and the peak resident memory.

use flatbed::campaign::{self, Executions, FaultTruth, Manifest, RunExit, RunRow, Shard};
use flatbed_ftc::Isolation;
use flatbed_physics::FaultKind;
use std::collections::BTreeMap;
use std::time::Instant;

fn row(i: usize, hash: &str) -> RunRow {
    let z = campaign::splitmix64(i as u64);
    let u = |k: u64| (campaign::splitmix64(z ^ k) >> 11) as f64 / (1u64 << 53) as f64;
    let faulty = i % 2 == 1;
    let mismatch: BTreeMap<String, f64> = [
        ("az1".to_string(), [-0.2, -0.1, 0.0, 0.1, 0.2][i % 5]),
        ("az3".to_string(), [-0.2, -0.1, 0.0, 0.1, 0.2][i / 5 % 5]),
    ]
    .into();
    RunRow {
        campaign: hash.to_string(),
        index: i,
        seed: z,
        plant: "three-tank".into(),
        fidelity: if i.is_multiple_of(3) {
            "fluid-column"
        } else {
            "analytical"
        }
        .into(),
        mismatch,
        fault: faulty.then(|| FaultTruth {
            target: "x1".into(),
            label: "Fx1".into(),
            profile: "step".into(),
            kind: Some(FaultKind::Additive),
            amplitude: Some(0.08),
            onset_s: 250.0,
            ramp_s: 0.0,
        }),
        exit: RunExit::Completed,
        exit_detail: String::new(),
        detected: u(1) < 0.9,
        detection_t_s: Some(250.0 + 40.0 * u(2)),
        detection_delay_s: faulty.then(|| 40.0 * u(2)),
        isolated: if faulty {
            Isolation::of(["Fx1"])
        } else {
            Isolation::none()
        },
        correct: u(3) < 0.8,
        false_alarm: u(4) < 0.1,
        reconfiguration_t_s: faulty.then(|| 260.0 + 30.0 * u(5)),
        estimated_size: faulty.then(|| 0.08 * (1.0 + 0.01 * u(6))),
        executions: if faulty {
            Executions::WithAndOff
        } else {
            Executions::With
        },
        rms_with: Some(0.003 * u(7)),
        rms_without: faulty.then(|| 0.08 * u(8)),
        exit_without: faulty.then_some(RunExit::Completed),
        reconfiguration_quality: None,
    }
}

fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

fn main() -> anyhow::Result<()> {
    let arg = |i: usize, default: usize| {
        std::env::args()
            .nth(i)
            .and_then(|a| a.parse().ok())
            .unwrap_or(default)
    };
    let (rows, shards, repeats) = (arg(1, 100_000), arg(2, 100), arg(3, 5).max(1));
    let dir = std::env::temp_dir().join(format!("flatbed-merge-rows-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let hash = "0123456789abcdef";
    let manifest = Manifest {
        name: "synthetic".into(),
        hash: hash.into(),
        source: "synthetic".into(),
        total_runs: rows,
        throughput: None,
    };
    std::fs::create_dir_all(dir.join(campaign::SHARDS))?;
    manifest.write(&dir)?;
    std::fs::write(dir.join(campaign::THRESHOLDS), "[]")?;
    let mut bytes = 0usize;
    for s in 0..shards {
        let shard = Shard {
            index: s,
            count: shards,
        };
        let mut text = String::new();
        for i in (s..rows).step_by(shards) {
            text.push_str(&serde_json::to_string(&row(i, hash))?);
            text.push('\n');
        }
        bytes += text.len();
        std::fs::write(
            dir.join(campaign::SHARDS)
                .join(format!("{}.jsonl", shard.tag())),
            text,
        )?;
    }
    let out = dir.join("merged");
    let mut times = Vec::new();
    for _ in 0..repeats {
        let t = Instant::now();
        let r = campaign::merge(
            std::slice::from_ref(&dir),
            &out,
            false,
            &flatbed::systems::Registry::builtin(),
        )?;
        times.push(t.elapsed().as_secs_f64());
        assert_eq!(r.rows, rows);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    println!(
        "{rows} rows in {shards} shard journals: {} bytes/row ({:.1} MB); merge median {:.3} s \
         of {repeats} ({:.2} µs/row; min {:.3} s, max {:.3} s); peak memory {:.0} MB",
        bytes / rows.max(1),
        bytes as f64 / 1e6,
        median,
        median / rows.max(1) as f64 * 1e6,
        times[0],
        times[times.len() - 1],
        peak_rss_mb().unwrap_or(f64::NAN)
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
