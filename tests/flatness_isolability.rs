//! `flatbed flatness` and `flatbed isolability` on the built-in systems, and the FTC loop on
//! reverse maps solved numerically from f and h: the expected flat outputs are found and a
//! non-flat choice rejected; case A's ambiguity and case B's full isolability agree with the
//! thesis and with the structural (MSO) analysis; the three-tank's thesis tables come out the
//! same on the numeric maps; the car's two sets and the ducted fan's one set are found flat and a
//! state subset of each rejected; the car's x/y and the fan's sensor faults stay ambiguous under
//! flatness residuals while the MSO analysis could separate them.

use flatbed::experiments;
use flatbed::scenario::{Fidelity, ReverseMap};
use flatbed::systems::System;
use flatbed_ftc::FlatnessSettings;

fn system(id: &str) -> &'static dyn System {
    flatbed::systems::builtin(id).expect("built-in system")
}

#[test]
fn the_three_tank_has_flat_outputs_x1_x3_and_x2_x3_but_not_x1_x2() {
    let s = system("three-tank");
    let t = s
        .flatness(
            &flatbed::systems::scenario_of(s).expect("scenario"),
            &FlatnessSettings::default(),
        )
        .expect("search");
    for flat in ["(x1, x3)", "(x2, x3)", "alpha", "beta"] {
        let r = t.row(flat).expect("row");
        assert!(r.flat && r.order == Some(2), "{flat}: {r:?}");
    }
    let r = t.row("(x1, x2)").expect("row");
    assert!(!r.flat && r.singular_samples > 0, "{r:?}");
}

#[test]
fn the_quadrotor_has_exactly_one_flat_state_subset() {
    let s = system("quadrotor");
    let settings = FlatnessSettings {
        max_order: 4,
        samples: 4,
        ..FlatnessSettings::default()
    };
    let t = s
        .flatness(
            &flatbed::systems::scenario_of(s).expect("scenario"),
            &settings,
        )
        .expect("search");
    let flat: Vec<&str> = t
        .rows
        .iter()
        .filter(|r| r.flat && r.label.starts_with('('))
        .map(|r| r.label.as_str())
        .collect();
    assert_eq!(flat, ["(x, y, z, psi)"]);
    assert_eq!(t.row("(x, y, z, psi)").and_then(|r| r.order), Some(4));
    assert!(t.row("(x, y, z, theta)").is_some_and(|r| !r.flat));
}

#[test]
fn case_a_leaves_fx1_fx3_ambiguous_and_case_b_isolates_every_fault_as_the_mso_analysis_does() {
    let s = system("three-tank");
    let sc = flatbed::systems::scenario_of(s).expect("scenario");
    let combos = vec![
        vec!["alpha".to_string()],
        vec!["alpha".into(), "beta".into()],
    ];
    let study = s.isolability(&sc, &combos).expect("study");
    let (a, b) = (&study.cases[0].report, &study.cases[1].report);
    assert_eq!(a.ambiguities(), ["Fx1|Fx3"]);
    assert_eq!(a.isolable_faults(), ["Fx2", "Fu1", "Fu2"]);
    assert!(b.ambiguities().is_empty());
    assert_eq!(b.isolable_faults(), ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"]);
    // Three level sensors and both pump flows measured: every fault isolable structurally.
    assert!(
        study.mso.report.isolable.iter().all(|i| *i),
        "{}",
        study.mso
    );
    assert_eq!(study.mso.report.faults, b.faults);
}

#[test]
fn the_thesis_tables_come_out_the_same_on_numeric_reverse_maps() {
    let s = system("three-tank");
    let hand = flatbed::systems::scenario_of(s).expect("scenario");
    let mut numeric = hand.clone();
    numeric.ftc.reverse_map = ReverseMap::Numeric;
    let a = experiments::reproduce(s, &hand, &Fidelity::analytical()).expect("hand-written");
    let b = experiments::reproduce(s, &numeric, &Fidelity::analytical()).expect("numeric");
    for (x, y) in a.experiments.iter().zip(&b.experiments) {
        assert_eq!(x.signatures, y.signatures, "{}", x.id);
        assert_eq!(x.isolated, y.isolated, "{}", x.id);
        assert_eq!(x.structural, y.structural, "{}", x.id);
        // The peaks agree too, except after a −20 % fault on x1 or x3: the faulty reading then
        // crosses the next level (x1 < x3, x3 < x2), where the maps are singular (the derivative
        // of √|Δh| is unbounded); the closed form evaluates through, Newton's iteration there
        // stalls and the layer keeps its last estimate for those ticks. Signatures and
        // isolations are the same either way.
        for (f, (pr, qr)) in x.peak_normalized.iter().zip(&y.peak_normalized).enumerate() {
            let crosses =
                x.id.ends_with("multiplicative") && ["Fx1", "Fx3"].contains(&x.faults[f].as_str());
            for (r, (p, q)) in pr.iter().zip(qr).enumerate() {
                assert!(
                    crosses || (p - q).abs() <= 1e-6 * p.abs().max(1.0),
                    "{} {} {}: {p} vs {q}",
                    x.id,
                    x.faults[f],
                    x.residuals[r]
                );
            }
        }
    }
    for ((_, x), (_, y)) in a.thresholds.iter().zip(&b.thresholds) {
        for (p, q) in x.values.iter().zip(&y.values) {
            assert!((p - q).abs() <= 1e-6 * p.abs(), "threshold {p} vs {q}");
        }
    }
}

#[test]
fn the_car_has_flat_outputs_x_y_and_beta_but_not_x_theta() {
    let s = system("car");
    let t = s
        .flatness(
            &flatbed::systems::scenario_of(s).expect("scenario"),
            &FlatnessSettings::default(),
        )
        .expect("search");
    for flat in ["(x, y)", "beta"] {
        let r = t.row(flat).expect("row");
        assert!(r.flat && r.order == Some(2), "{flat}: {r:?}");
    }
    let r = t.row("(x, theta)").expect("row");
    assert!(!r.flat && r.singular_samples > 0, "{r:?}");
}

#[test]
fn the_ducted_fan_is_flat_in_its_set_and_not_in_its_position() {
    let s = system("ducted-fan");
    let t = s
        .flatness(
            &flatbed::systems::scenario_of(s).expect("scenario"),
            &FlatnessSettings::default(),
        )
        .expect("search");
    let r = t.row("alpha").expect("row");
    assert!(r.flat && r.order == Some(4), "{r:?}");
    // The centre of mass itself is not flat (θ̈ = r·f1/J cannot be reached from (x, y)); no
    // state pair is.
    let r = t.row("(x, y)").expect("row");
    assert!(!r.flat && r.singular_samples > 0, "{r:?}");
    assert!(
        t.rows.iter().filter(|r| r.flat).all(|r| r.label == "alpha"),
        "{t:?}"
    );
}

#[test]
fn the_car_leaves_x_and_y_ambiguous_with_either_set_combination() {
    let s = system("car");
    let sc = flatbed::systems::scenario_of(s).expect("scenario");
    let combos = vec![
        vec!["alpha".to_string()],
        vec!["alpha".into(), "beta".into()],
    ];
    let study = s.isolability(&sc, &combos).expect("study");
    for case in &study.cases {
        assert_eq!(case.report.ambiguities(), ["Fx1|Fx2"]);
        assert_eq!(case.report.isolable_faults(), ["Fx3", "Fu1", "Fu2"]);
    }
    assert!(
        study.mso.report.isolable.iter().all(|i| *i),
        "{}",
        study.mso
    );
}

#[test]
fn the_ducted_fans_one_set_isolates_the_actuators_only() {
    let s = system("ducted-fan");
    let sc = flatbed::systems::scenario_of(s).expect("scenario");
    let study = s
        .isolability(&sc, &[vec!["alpha".to_string()]])
        .expect("study");
    let r = &study.cases[0].report;
    assert_eq!(r.ambiguities(), ["Fx1|Fx2|Fx3"]);
    assert_eq!(r.isolable_faults(), ["Fu1", "Fu2"]);
    assert!(
        study.mso.report.isolable.iter().all(|i| *i),
        "{}",
        study.mso
    );
}
