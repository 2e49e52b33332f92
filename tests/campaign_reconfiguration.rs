//! Campaigns compare reconfiguration methods on the same runs: blocks that differ only in
//! their `ftc.*` settings and share a noise-seed list run the same noise, so everything before
//! the switch is equal bit for bit and the differences after it are the methods'. The journal
//! and `summary.csv` carry each run's reconfiguration quality and `report.md` tables it.

use flatbed::campaign::{self, Campaign, ExecOptions, RunRow, Shard};
use std::path::PathBuf;

/// The three-tank's thesis switch to the flat estimate (case B, +8 cm on the x1 sensor) with a
/// hard and a conditioned transfer, on one noise seed.
const METHODS: &str = r#"
name = "methods"
seed = 3

[[plant]]
builtin = "three-tank"
set = { name = "hard", "ftc.transfer" = "hard" }
noise_seeds = [5]
fault_free = false
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]

[[plant]]
builtin = "three-tank"
set = { name = "conditioned", "ftc.transfer" = "conditioned" }
noise_seeds = [5]
fault_free = false
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"#;

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatbed-campaign-methods-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

#[test]
fn methods_compared_on_the_same_runs_differ_only_after_the_switch() {
    let c = Campaign::from_toml(
        METHODS,
        "methods.toml",
        None,
        &flatbed::systems::Registry::builtin(),
    )
    .expect("campaign");
    let out = scratch();
    let opts = ExecOptions {
        out: out.clone(),
        jobs: Some(2),
        shard: Shard::default(),
        progress: false,
        source: "methods.toml".into(),
    };
    campaign::run(&c, &opts).expect("campaign runs");
    let journal = std::fs::read_to_string(out.join(campaign::JOURNAL)).expect("journal");
    let rows: Vec<RunRow> = journal
        .lines()
        .map(|l| serde_json::from_str(l).expect("a journal row"))
        .collect();
    let by = |name: &str| {
        rows.iter()
            .find(|r| r.plant == name)
            .unwrap_or_else(|| panic!("a row of block {name}"))
    };
    let (hard, cond) = (by("hard"), by("conditioned"));
    assert_eq!(hard.seed, cond.seed);
    let (qh, qc) = (
        hard.reconfiguration_quality
            .as_ref()
            .expect("hard: quality"),
        cond.reconfiguration_quality
            .as_ref()
            .expect("conditioned: quality"),
    );
    // Same noise, same design: detection, isolation and the switch happen at the same tick, and
    // the transient before it is the same bits.
    assert_eq!(hard.detection_t_s, cond.detection_t_s);
    assert_eq!(hard.isolated, "Fx1");
    assert_eq!(cond.isolated, "Fx1");
    assert!(qh.switch_t_s.is_some());
    assert_eq!(qh.switch_t_s, qc.switch_t_s);
    assert_eq!(
        qh.peak_deviation_before_switch.to_bits(),
        qc.peak_deviation_before_switch.to_bits()
    );
    // After it the methods differ: the hard switch steps the pump command (most of its range,
    // measured 98 %), the conditioned transfer keeps it continuous.
    let (jh, jc) = (
        qh.control_jump_fraction_at_switch.expect("hard: jump"),
        qc.control_jump_fraction_at_switch
            .expect("conditioned: jump"),
    );
    assert!(
        jh > 0.5 && jc < 0.1,
        "jump at the switch: hard {jh}, conditioned {jc}"
    );
    // The CSV has the quality's columns, the report its table with a row per method.
    let csv = std::fs::read_to_string(out.join("summary.csv")).expect("summary.csv");
    let head: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = head
        .iter()
        .position(|h| *h == "control_jump_fraction_at_switch")
        .expect("the jump's column");
    for line in csv.lines().skip(1) {
        let v: f64 = line
            .split(',')
            .nth(col)
            .expect("cell")
            .parse()
            .expect("a number");
        assert!(v == jh || v == jc, "{line}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    let section = md
        .split("## Reconfiguration quality (sensor faults)")
        .nth(1)
        .expect("the quality section");
    for block in ["| hard | analytical |", "| conditioned | analytical |"] {
        assert!(section.contains(block), "{block} in {section}");
    }
}
