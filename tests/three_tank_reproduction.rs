//! The thesis' three-tank results (section 3.3, Tables 3.4 and 3.5, Figs. 3.25–3.26 and
//! 3.37–3.38): signature tables, isolation, no false alarms, and reconfiguration that brings the
//! faulty sensor's tank back to its reference.

use flatbed::experiments::{self, Reproduction};
use flatbed::scenario::Fidelity;
use std::sync::OnceLock;

fn reproduction() -> &'static Reproduction {
    static REP: OnceLock<Reproduction> = OnceLock::new();
    REP.get_or_init(|| {
        let system = flatbed::systems::builtin("three-tank").expect("built in");
        let sc = flatbed::systems::scenario_of(system).expect("built-in scenario parses");
        experiments::reproduce(system, &sc, &Fidelity::analytical()).expect("reproduction runs")
    })
}

/// Expected cells: '1' must fire, '0' must not, '.' either (the thesis' footnoted entries and
/// closed-loop-only cells).
const CASE_A: [&str; 5] = ["111", "1..", "111", "010", "00."];
const CASE_B: [&str; 5] = ["1111..", "1..111", "111111", "010010", "00.001"];

fn check(id: &str, expected: &[&str; 5]) {
    let rep = reproduction();
    let e = rep
        .experiments
        .iter()
        .find(|e| e.id == id)
        .unwrap_or_else(|| panic!("experiment {id} missing"));
    assert_eq!(e.faults, ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"]);
    assert!(
        !e.false_alarm_before_onset,
        "{id}: a residual fired before the onset"
    );
    for (f, row) in expected.iter().enumerate() {
        for (r, want) in row.chars().enumerate() {
            let got = e.signatures[f][r];
            let ok = match want {
                '1' => got == 1,
                '0' => got == 0,
                _ => true,
            };
            assert!(
                ok,
                "{id}: {} × {} fired = {got}, thesis {want} (peak {:.2})",
                e.faults[f], e.residuals[r], e.peak_normalized[f][r]
            );
        }
    }
}

#[test]
fn case_a_signatures_match_table_3_4() {
    check("three-tank/case-a/additive", &CASE_A);
    check("three-tank/case-a/multiplicative", &CASE_A);
}

#[test]
fn case_b_signatures_match_table_3_5() {
    check("three-tank/case-b/additive", &CASE_B);
    check("three-tank/case-b/multiplicative", &CASE_B);
}

#[test]
fn isolation_names_the_faults_the_thesis_isolates() {
    for e in &reproduction().experiments {
        let iso = |f: &str| &e.isolated[e.faults.iter().position(|x| x == f).expect("fault row")];
        if e.id.contains("case-b") {
            for f in ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"] {
                assert_eq!(iso(f), f, "{}: {f} isolated as {}", e.id, iso(f));
            }
        } else {
            assert_eq!(iso("Fx2"), "Fx2", "{}", e.id);
            assert_eq!(iso("Fu1"), "Fu1", "{}", e.id);
            assert_eq!(iso("Fx1"), "Fx1|Fx3", "{}", e.id);
            assert_eq!(iso("Fx3"), "Fx1|Fx3", "{}", e.id);
        }
    }
}

#[test]
fn reconfiguration_brings_the_tank_back_to_its_reference() {
    let rep = reproduction();
    let ids: Vec<&str> = rep.reconfiguration.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "three-tank/case-a/additive/Fx2",
            "three-tank/case-a/multiplicative/Fx2",
            "three-tank/case-b/additive/Fx1",
            "three-tank/case-b/multiplicative/Fx1"
        ]
    );
    for r in &rep.reconfiguration {
        // Without: off by about the fault size; with: within a few millimetres.
        assert!(
            r.error_without > 0.05,
            "{}: without {:.4} m",
            r.id,
            r.error_without
        );
        assert!(r.error_with < 0.01, "{}: with {:.4} m", r.id, r.error_with);
        assert!(
            r.error_with <= r.error_without / 5.0,
            "{}: {:.4} vs {:.4}",
            r.id,
            r.error_with,
            r.error_without
        );
    }
}

#[test]
fn isolated_fault_sizes_are_estimated() {
    // Case B: each sensor with a fault-free flat estimate (x1 from z_β, x2 from z_α) and each
    // pump. x3 is a flat output of both sets: no fault-free estimate exists (thesis 3.3.3.2).
    let rep = reproduction();
    for (id, sensor, pump) in [
        ("three-tank/case-b/additive", 0.08, 0.8e-5),
        ("three-tank/case-b/multiplicative", -0.2, -0.2),
    ] {
        let e = rep
            .experiments
            .iter()
            .find(|e| e.id == id)
            .expect("experiment");
        let size = |f: usize| e.estimated_size[f].unwrap_or(f64::NAN);
        for f in [0, 1] {
            assert!(
                (size(f) - sensor).abs() < 0.1 * sensor.abs(),
                "{id} {}: estimated {:.4}",
                e.faults[f],
                size(f)
            );
        }
        assert!(
            e.estimated_size[2].is_none(),
            "{id}: x3 has no fault-free estimate"
        );
        for f in [3, 4] {
            assert!(
                (size(f) - pump).abs() < 0.1 * pump.abs(),
                "{id} {}: estimated {:.3e}",
                e.faults[f],
                size(f)
            );
        }
    }
}

/// The box protocol tunes on the box's 2³ corners and its Latin-hypercube points and reports
/// the false-alarm rate on held-out runs it never tuned on; the design file keeps both rates.
/// The thesis protocol has no held-out runs.
#[test]
fn box_calibration_reports_a_held_out_false_alarm_rate_in_the_design_file() {
    use flatbed::calibration::{BoxProtocol, CalibrationProtocol};
    let system = flatbed::systems::builtin("three-tank").expect("built in");
    let mut sc = flatbed::systems::scenario_of(system).expect("built-in scenario parses");
    let thesis = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("thesis design");
    let c = thesis.calibration.as_ref().expect("calibration report");
    assert!(c.held_out.is_none());
    sc.ftc.decision =
        flatbed_ftc::DecisionRule::Adaptive(flatbed_ftc::decision::AdaptiveDesign { tau_s: 100.0 });
    sc.ftc.calibration = CalibrationProtocol::Box(BoxProtocol {
        range: 0.2,
        corners: true,
        samples: 6,
        held_out: 5,
        seeds: 1,
    });
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("box design");
    let c = design.calibration.as_ref().expect("calibration report");
    assert_eq!(c.training.runs, 8 + 6);
    let h = c.held_out.as_ref().expect("held-out runs");
    assert_eq!(h.runs, 5);
    for r in [&c.training, h] {
        assert!(r.alarmed <= r.runs);
        assert!(r.upper_bound >= r.rate && r.upper_bound <= 1.0, "{r}");
    }
    assert!(
        design.decision.is_some(),
        "the adaptive rule's tuned parameters"
    );
    let path = std::env::temp_dir().join(format!("flatbed-box-design-{}.json", std::process::id()));
    design.save(&path).expect("save");
    match flatbed::design::DesignFile::load(&path).expect("load") {
        flatbed::design::DesignFile::Design(d) => assert_eq!(d.calibration, design.calibration),
        flatbed::design::DesignFile::Thresholds(_) => panic!("a whole design was saved"),
    }
    let _ = std::fs::remove_file(&path);
}

/// At a corner of the ±20 % box where az3 is off opposite to az1, the loop's reaction to an
/// x1 bias pushes β's r1u just past its adaptive band: the graded match names Fx3, whose row
/// expects that residual at full strength; the nearest learned profile (the shipped
/// fluid-column scenario's rule) names Fx1. The design keeps the structural table and learns
/// the profiles beside it.
#[test]
fn the_nearest_profile_isolates_x1_where_the_graded_match_names_x3() {
    use flatbed::record::NoRecorder;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios/three-tank-fluid-column.toml");
    let mut sc = flatbed::scenario::Scenario::load(&path, &flatbed::systems::Registry::builtin())
        .expect("shipped scenario");
    assert_eq!(
        sc.ftc.isolation_rule,
        flatbed_ftc::IsolationRule::NearestProfile
    );
    let system = flatbed::systems::builtin_of(&sc).expect("system");
    for (key, v) in [("az1", 0.2), ("az2", 0.2), ("az3", -0.2)] {
        sc = flatbed::campaign::apply_point(system, &sc, key, v).expect("mismatch");
    }
    sc.fidelity = Fidelity::analytical();
    let nearest = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        Some(&path),
    )
    .expect("design");
    let structural = nearest.table.clone();
    assert!(nearest.profiles.is_some(), "profiles learned for the rule");
    let s = flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run(&sc, &nearest, &mut NoRecorder)
        .expect("run");
    assert_eq!(s.isolated, "Fx1");
    let mut graded = sc.clone();
    graded.ftc.isolation_rule = flatbed_ftc::IsolationRule::Graded;
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&graded).expect("built-in system"),
        &graded,
        Some(&path),
    )
    .expect("design");
    assert_eq!(design.table, structural, "the same structural table");
    assert!(design.profiles.is_none());
    let s = flatbed::systems::builtin_of(&graded)
        .expect("built-in system")
        .run(&graded, &design, &mut NoRecorder)
        .expect("run");
    assert_eq!(s.isolated, "Fx3");
    // The evidence both rules matched: r1u_β just past its band, r2u_β inside it.
    let evidence = |name: &str| {
        let i = s
            .residuals
            .iter()
            .position(|r| r == name)
            .expect("residual");
        s.isolation_evidence[i].abs()
    };
    assert!(
        (1.0..3.0).contains(&evidence("r1u_beta")),
        "{:?}",
        s.isolation_evidence
    );
    assert!(evidence("r2u_beta") < 1.0, "{:?}", s.isolation_evidence);
    assert!(evidence("r1x_alpha") > 3.0 && evidence("r1u_alpha") > 3.0);
}
