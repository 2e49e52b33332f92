//! A run and its twin without reconfiguration, forked in the tick of the first switch (what a
//! campaign comparing the two executes): each equals its own run from the start, to the bit,
//! on every plant; and a run that never switched is its own twin.

use flatbed::record::NoRecorder;
use flatbed::scenario::{FaultSection, Scenario};
use flatbed::summary::RunSummary;
use flatbed_ftc::ReconfigMethod;
use flatbed_physics::FaultKind;
use std::path::Path;

fn shipped(name: &str) -> (Scenario, flatbed::design::FtcDesign) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios")
        .join(name);
    let sc = Scenario::load(&path, &flatbed::systems::Registry::builtin())
        .expect("shipped scenario loads");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        Some(&path),
    )
    .expect("design");
    (sc, design)
}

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
    assert_eq!(json(&with), json(&fresh));
}
