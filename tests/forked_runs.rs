//! A run and its twin without reconfiguration, forked in the tick of the first switch (what a
//! campaign comparing the two executes): each equals its own run from the start, to the bit,
//! on every plant; and a run that never switched is its own twin. Faulty runs forked from their
//! fault-free run at their onsets (what a campaign executes for the faults of one grid point
//! and seed): every fault profile is inert before its onset, so each fork, and its twin, equals
//! its run made from t = 0, to the bit, on every plant and for every profile.

use flatbed::design::capability::WarningKind;
use flatbed::record::NoRecorder;
use flatbed::scenario::{FaultSection, Scenario};
use flatbed::summary::RunSummary;
use flatbed_ftc::ReconfigMethod;
use flatbed_physics::{FaultKind, FaultProfile, FaultShape};
mod common;

use common::shipped;

fn json(s: &RunSummary) -> String {
    serde_json::to_string(s).expect("summary serialises")
}

fn without_reconfiguration(sc: &Scenario) -> Scenario {
    let mut off = sc.clone();
    off.ftc.reconfiguration = ReconfigMethod::Off;
    off
}

/// The shipped scenario's fault switches; the forked pair equals the two runs made apart.
fn fork_equals_the_runs_made_apart(name: &str) {
    let (sc, design) = shipped(name);
    let (with, off) = flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run_and_without_reconfiguration(&sc, &design)
        .expect("pair runs");
    let alone = flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run(&sc, &design, &mut NoRecorder)
        .expect("run");
    assert_eq!(
        json(&with),
        json(&alone),
        "{name}: the run beside its twin changed"
    );
    let reconfigured = with
        .reconfiguration
        .expect("the shipped fault is reconfigured");
    let off = off.expect("a run that switched has a twin");
    let fresh = flatbed::systems::builtin_of(&without_reconfiguration(&sc))
        .expect("built-in system")
        .run(&without_reconfiguration(&sc), &design, &mut NoRecorder)
        .expect("run");
    assert_eq!(
        json(&off),
        json(&fresh),
        "{name}: the fork is not the run without"
    );
    assert!(off.reconfiguration.is_none());
    let rms = |s: &RunSummary| s.tracking.iter().map(|t| t.rms_after_onset).sum::<f64>();
    assert_ne!(
        rms(&with),
        rms(&off),
        "{name}: the runs did not part after the switch at {} s",
        reconfigured.t_s
    );
}

#[test]
fn three_tank_analytical() {
    fork_equals_the_runs_made_apart("three-tank.toml");
}

#[test]
fn three_tank_fluid_column() {
    fork_equals_the_runs_made_apart("three-tank-fluid-column.toml");
}

#[test]
fn quadrotor_analytical() {
    fork_equals_the_runs_made_apart("quadrotor.toml");
}

#[test]
fn quadrotor_rapier() {
    fork_equals_the_runs_made_apart("quadrotor-rapier.toml");
}

#[test]
fn car() {
    fork_equals_the_runs_made_apart("car.toml");
}

#[test]
fn a_run_that_never_switched_is_the_run_without_reconfiguration() {
    let (mut sc, design) = shipped("three-tank.toml");
    // A pump fault: isolated, but there is no sensor signal to replace.
    sc.faults = vec![FaultSection::step("u1", FaultKind::Additive, 0.8e-5, 250.0)];
    let (with, off) = flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run_and_without_reconfiguration(&sc, &design)
        .expect("pair runs");
    assert!(with.detection_t_s.is_some(), "the pump fault is detected");
    assert!(with.reconfiguration.is_none());
    assert!(off.is_none(), "no switch, no fork");
    let fresh = flatbed::systems::builtin_of(&without_reconfiguration(&sc))
        .expect("built-in system")
        .run(&without_reconfiguration(&sc), &design, &mut NoRecorder)
        .expect("run");
    // The same run; only the one that asks for reconfiguration is warned that no set hides a
    // pump fault.
    assert_eq!(fresh.warnings, []);
    assert_eq!(
        with.warnings.iter().map(|w| w.kind).collect::<Vec<_>>(),
        [WarningKind::NotReconfigurable]
    );
    let unwarned = RunSummary {
        warnings: Vec::new(),
        ..with
    };
    assert_eq!(json(&unwarned), json(&fresh));
}

/// The shipped fault with every time profile, on its own signal and on the first input, at the
/// shipped onset and 5 ms after it (between two ticks).
fn profiles_of(sc: &Scenario) -> Vec<FaultSection> {
    let f = &sc.faults[0];
    let on = f.onset_s();
    let a = f.amplitude().expect("the shipped fault has an amplitude");
    let kind = FaultKind::Additive;
    let with = |target: &str, onset_s: f64, shape: FaultShape| FaultSection {
        target: target.to_string(),
        profile: FaultProfile { onset_s, shape },
    };
    let target = f.target.as_str();
    let system = flatbed::systems::builtin_of(sc).expect("system");
    let input = system.info().inputs[0].name.as_str();
    vec![
        f.clone(),
        with(
            target,
            on + 0.005,
            FaultShape::Ramp {
                kind,
                amplitude: a,
                ramp_s: 5.0,
            },
        ),
        with(
            target,
            on,
            FaultShape::Drift {
                kind,
                rate_per_s: a / 4.0,
                cap: Some(a),
            },
        ),
        with(target, on, FaultShape::StuckAt),
        with(
            target,
            on,
            FaultShape::Intermittent {
                kind,
                amplitude: a,
                period_s: 4.0,
                duty: 0.5,
                pattern_seed: 3,
            },
        ),
        with(
            input,
            on + 0.005,
            FaultShape::Step {
                kind: FaultKind::Multiplicative,
                amplitude: -0.2,
            },
        ),
    ]
}

/// Every profile of the shipped fault forked from the fault-free run at its onset equals the
/// run (and its twin without reconfiguration) made from t = 0; so does the fault-free run.
fn forks_at_the_onset_equal_the_runs_made_from_the_start(name: &str) {
    let (sc, design) = shipped(name);
    let system = flatbed::systems::builtin_of(&sc).expect("system");
    let mut free = sc.clone();
    free.faults.clear();
    let faulty: Vec<(Scenario, bool)> = profiles_of(&sc)
        .into_iter()
        .enumerate()
        .map(|(i, f)| {
            let mut run = sc.clone();
            run.name = format!("{}#{i}", sc.name);
            run.faults = vec![f];
            system.validate(&run).expect("valid fault");
            (run, i % 2 == 0)
        })
        .collect();
    let (alone_free, rows) = system
        .run_forked_at_onsets(&free, true, &faulty, &design)
        .expect("forked runs");
    let fresh_free = flatbed::systems::builtin_of(&free)
        .expect("built-in system")
        .run(&free, &design, &mut NoRecorder)
        .expect("run");
    assert_eq!(
        json(&alone_free.expect("kept")),
        json(&fresh_free),
        "{name}: the fault-free run changed"
    );
    let mut parted = 0;
    for ((run, without), row) in faulty.iter().zip(rows) {
        let (with, off) = row.expect("a sensor or actuator fault after t = 0 is forked");
        let (fresh, fresh_off) = if *without {
            flatbed::systems::builtin_of(run)
                .expect("built-in system")
                .run_and_without_reconfiguration(run, &design)
                .expect("pair runs")
        } else {
            (
                flatbed::systems::builtin_of(run)
                    .expect("built-in system")
                    .run(run, &design, &mut NoRecorder)
                    .expect("run"),
                None,
            )
        };
        assert_eq!(
            json(&with),
            json(&fresh),
            "{}: {:?}",
            run.name,
            run.faults[0]
        );
        assert_eq!(
            off.as_ref().map(json),
            fresh_off.as_ref().map(json),
            "{}: the twin without reconfiguration",
            run.name
        );
        parted += usize::from(json(&with) != json(&fresh_free));
    }
    assert_eq!(parted, faulty.len(), "{name}: every fault changes its run");
}

#[test]
fn onset_forks_three_tank_analytical() {
    forks_at_the_onset_equal_the_runs_made_from_the_start("three-tank.toml");
}

#[test]
fn onset_forks_three_tank_fluid_column() {
    forks_at_the_onset_equal_the_runs_made_from_the_start("three-tank-fluid-column.toml");
}

#[test]
fn onset_forks_quadrotor_analytical() {
    forks_at_the_onset_equal_the_runs_made_from_the_start("quadrotor.toml");
}

#[test]
fn onset_forks_quadrotor_rapier() {
    forks_at_the_onset_equal_the_runs_made_from_the_start("quadrotor-rapier.toml");
}

#[test]
fn onset_forks_car() {
    forks_at_the_onset_equal_the_runs_made_from_the_start("car.toml");
}

/// A plant fault (a rotor's loss) lives in the plant, not in the chains: it is not forked.
#[test]
fn a_plant_fault_is_not_forked() {
    let (sc, design) = shipped("quadrotor-rapier.toml");
    let mut free = sc.clone();
    free.faults.clear();
    let mut rotor = sc.clone();
    rotor.faults = vec![FaultSection::step(
        "rotor1",
        FaultKind::Multiplicative,
        -0.3,
        50.0,
    )];
    let (none, rows) = flatbed::systems::builtin_of(&sc)
        .expect("system")
        .run_forked_at_onsets(&free, false, &[(rotor, false)], &design)
        .expect("runs");
    assert!(none.is_none());
    assert!(rows[0].is_none(), "run on its own");
}
