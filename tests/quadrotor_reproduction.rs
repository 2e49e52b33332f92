//! The thesis' quadrotor results (section 3.2.3, Tables 3.2–3.3, Figs. 3.10–3.13) on the
//! analytical model, and the same FTC layer on the Rapier rigid-body plant.

use flatbed::experiments::{self, Reproduction};
use flatbed::record::NoRecorder;
use flatbed::scenario::{Fidelity, Scenario};
use flatbed::toml_path::KeyPath;
use std::sync::OnceLock;

fn reproduction() -> &'static Reproduction {
    static REP: OnceLock<Reproduction> = OnceLock::new();
    REP.get_or_init(|| {
        let system = flatbed::systems::builtin("quadrotor").expect("built in");
        let sc = flatbed::systems::scenario_of(system).expect("built-in scenario parses");
        experiments::reproduce(system, &sc, &Fidelity::analytical()).expect("reproduction runs")
    })
}

/// Table 3.3; '.' marks the footnoted cells (F_x5·r1u, F_x6·r1u) and the cells only a
/// closed-loop transient can produce (F_x5·r3u, F_x6·r4u).
const TABLE_3_3: [&str; 7] = [
    "101010", "011001", "111011", "000100", "10.0.0", "01.00.", "001000",
];

#[test]
fn signatures_match_table_3_3_and_nothing_fires_before_onset() {
    let e = &reproduction().experiments[0];
    assert_eq!(e.id, "quadrotor/additive");
    assert_eq!(e.residuals, ["r1x", "r2x", "r1u", "r2u", "r3u", "r4u"]);
    assert_eq!(e.faults, ["Fx1", "Fx2", "Fx3", "Fx4", "Fx5", "Fx6", "Fu1"]);
    assert!(!e.false_alarm_before_onset);
    for (f, row) in TABLE_3_3.iter().enumerate() {
        for (r, want) in row.chars().enumerate() {
            let got = e.signatures[f][r];
            let ok = match want {
                '1' => got == 1,
                '0' => got == 0,
                _ => true,
            };
            assert!(
                ok,
                "{} × {}: fired {got}, thesis {want} (peak {:.2})",
                e.faults[f], e.residuals[r], e.peak_normalized[f][r]
            );
        }
    }
}

#[test]
fn every_fault_is_isolated_as_itself() {
    let e = &reproduction().experiments[0];
    for (f, label) in e.faults.iter().enumerate() {
        assert_eq!(&e.isolated[f], label);
    }
}

#[test]
fn reconfiguration_halves_the_position_error_with_a_stable_method() {
    let rep = reproduction();
    let ids: Vec<&str> = rep.reconfiguration.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["quadrotor/additive/Fx5", "quadrotor/additive/Fx6"]);
    for r in &rep.reconfiguration {
        assert!(
            r.error_with.is_finite() && r.error_with <= 0.5 * r.error_without,
            "{}: {:.4} vs {:.4}",
            r.id,
            r.error_with,
            r.error_without
        );
        assert!(
            r.other_method.is_some() && r.other_exit.is_some(),
            "{}: both methods reported",
            r.id
        );
    }
}

#[test]
fn strategy_from_the_estimated_amplitude_matches_the_band() {
    let rep = reproduction();
    assert_eq!(rep.strategy.len(), 6);
    for s in &rep.strategy {
        assert_eq!(
            s.strategy, s.expected,
            "{} at {}°: estimated {:?}",
            s.fault, s.amplitude_deg, s.estimated_deg
        );
        let err = s.estimate_error_deg.expect("isolated, so estimated");
        assert!(
            err.abs() < 0.3,
            "{} at {}°: estimate off by {err:.2}°",
            s.fault,
            s.amplitude_deg
        );
        assert_eq!(s.exit, "completed");
    }
    // Passive handling of a sub-1.8° fault keeps the error small.
    for s in rep.strategy.iter().filter(|s| s.amplitude_deg < 1.8) {
        assert!(
            s.position_rms_m < 0.03,
            "{}: {:.3} m",
            s.fault,
            s.position_rms_m
        );
    }
}

#[test]
fn analytical_thresholds_hold_on_the_rapier_plant() {
    // Thresholds and signatures fitted on the analytical model; the θ fault run on the rigid body.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenarios/quadrotor-rapier.toml"
    );
    let sc = Scenario::load(
        std::path::Path::new(path),
        &flatbed::systems::Registry::builtin(),
    )
    .expect("scenario");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("design");
    let s = &flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run(&sc, &design, &mut NoRecorder)
        .expect("run");
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(
        !s.false_alarm_before_onset,
        "peaks before onset {:?}",
        s.peak_normalized_before_onset
    );
    assert_eq!(s.isolated, "Fx5");
    assert!(s.reconfiguration.is_some());
}

fn rapier_scenario(edit: impl Fn(Scenario) -> Scenario) -> flatbed::summary::RunSummary {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenarios/quadrotor-rapier.toml"
    );
    let sc = edit(
        Scenario::load(
            std::path::Path::new(path),
            &flatbed::systems::Registry::builtin(),
        )
        .expect("scenario"),
    );
    let system = flatbed::systems::builtin_of(&sc).expect("system");
    system.validate(&sc).expect("valid scenario");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("design");
    flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run(&sc, &design, &mut NoRecorder)
        .expect("run")
}

#[test]
fn the_range_sensor_can_measure_the_height() {
    let s = rapier_scenario(|sc| {
        let system = flatbed::systems::builtin_of(&sc).expect("system");
        let path = KeyPath::parse("quadrotor.rapier.height_from_range").expect("path");
        sc.with_value(system, &path, toml::Value::Boolean(true))
            .expect("valid")
    });
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(
        !s.false_alarm_before_onset,
        "peaks before onset {:?}",
        s.peak_normalized_before_onset
    );
    assert_eq!(s.isolated, "Fx5");
}

#[test]
fn a_rotor_losing_30_percent_is_detected_on_the_rigid_body() {
    let s = rapier_scenario(|mut sc| {
        sc.faults = vec![flatbed::scenario::FaultSection::step(
            "rotor2",
            flatbed_physics::FaultKind::Multiplicative,
            -0.3,
            50.0,
        )];
        sc
    });
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(!s.false_alarm_before_onset);
    let delay = s.detection_delay_s.expect("detected");
    assert!((0.0..1.0).contains(&delay), "detection delay {delay} s");
}

/// With the full-rotation flat map (the shipped Rapier scenario's), the rigid body's x and y
/// sensor faults are isolated as themselves although the reference ends at ψ = 0.3 rad, where
/// the thesis map's neglect of the yaw mixes x and y.
#[test]
fn x_and_y_sensor_faults_on_the_rigid_body_isolate_as_themselves_with_the_full_rotation_map() {
    for (target, label) in [("x", "Fx1"), ("y", "Fx2")] {
        let s = rapier_scenario(|mut sc| {
            let system = flatbed::systems::builtin_of(&sc).expect("system");
            let path = KeyPath::parse("quadrotor.flat_map").expect("path");
            sc = sc
                .with_value(system, &path, toml::Value::String("full-rotation".into()))
                .expect("valid");
            sc.faults = vec![flatbed::scenario::FaultSection::step(
                target,
                flatbed_physics::FaultKind::Additive,
                1.0,
                50.0,
            )];
            sc
        });
        assert!(s.exit.is_completed(), "{}", s.exit);
        assert!(!s.false_alarm_before_onset, "{target}");
        assert_eq!(s.isolated, label, "{target} fault");
    }
}

/// A rotor loss has rows of its own (learned from its equivalent steps on thrust and torques):
/// a 30 % loss is isolated as that rotor, no longer as a sensor or thrust fault, and opposite
/// rotors (same thrust and yaw signature, opposite tilt) are told apart by the signs of their
/// learned evidence profiles.
#[test]
fn a_rotor_loss_is_isolated_as_that_rotor_when_the_rotors_are_hypotheses() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenarios/quadrotor-rapier.toml"
    );
    let mut sc = Scenario::load(
        std::path::Path::new(path),
        &flatbed::systems::Registry::builtin(),
    )
    .expect("scenario");
    sc.ftc.extra_hypotheses = ["rotor1", "rotor2", "rotor3", "rotor4"]
        .map(String::from)
        .to_vec();
    flatbed::systems::builtin_of(&sc)
        .expect("system")
        .validate(&sc)
        .expect("valid");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("design");
    for rotor in 1..=4 {
        let mut run = sc.clone();
        run.faults = vec![flatbed::scenario::FaultSection::step(
            &format!("rotor{rotor}"),
            flatbed_physics::FaultKind::Multiplicative,
            -0.3,
            50.0,
        )];
        let s = flatbed::systems::builtin_of(&run)
            .expect("built-in system")
            .run(&run, &design, &mut NoRecorder)
            .expect("run");
        assert!(s.exit.is_completed(), "{}", s.exit);
        assert!(!s.false_alarm_before_onset, "rotor {rotor}");
        assert_eq!(s.isolated, format!("Fr{rotor}"), "rotor {rotor}");
    }
}
