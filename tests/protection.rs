//! `ftc.protection`: the interval between detection and isolation protected, measured on the
//! shipped scenarios (three-tank case B, +8 cm on the x1 sensor; quadrotor, 3° θ bias) against
//! the thesis' unprotected interval (`off`, the default), from `summary.json`'s
//! `reconfiguration_quality`.

use flatbed::record::NoRecorder;
use flatbed::scenario::Scenario;
use flatbed::summary::RunSummary;
use flatbed_ftc::{Protection, Transfer};
mod common;

use common::shipped;

fn run(sc: &Scenario, design: &flatbed::design::FtcDesign, protection: Protection) -> RunSummary {
    let mut s = sc.clone();
    s.ftc.protection = protection;
    let system = flatbed::systems::builtin_of(&s).expect("built-in system");
    system.run(&s, design, &mut NoRecorder).expect("run")
}

#[test]
fn the_default_is_the_thesis_unprotected_interval() {
    let (sc, design) = shipped("three-tank.toml");
    assert_eq!(sc.ftc.protection, Protection::Off);
    let default = run(&sc, &design, sc.ftc.protection);
    let q = default.reconfiguration_quality.expect("watched");
    // The thesis' run: the controller follows the biased sensor for the isolation window.
    assert!(
        q.peak_deviation_before_switch > 0.05,
        "{}",
        q.peak_deviation_before_switch
    );
}

#[test]
fn protection_keeps_the_three_tank_level_within_half_a_centimetre_through_the_switch() {
    let (mut sc, design) = shipped("three-tank.toml");
    sc.ftc.transfer = Transfer::Conditioned;
    let off = run(&sc, &design, Protection::Off);
    let on = run(&sc, &design, Protection::Substitute);
    assert_eq!(
        (on.detection_t_s, on.isolation_t_s, &on.isolated),
        (off.detection_t_s, off.isolation_t_s, &off.isolated),
        "the same decisions"
    );
    let (qoff, q) = (
        off.reconfiguration_quality.expect("watched"),
        on.reconfiguration_quality.expect("watched"),
    );
    assert_eq!(q.switch_t_s, qoff.switch_t_s);
    // Measured: 5.45 cm unprotected, 0.42 cm protected (the 1.8 s before the detection).
    assert!(qoff.peak_deviation_before_switch > 0.05);
    assert!(
        q.peak_deviation_before_switch < 0.005,
        "onset → switch: {} m",
        q.peak_deviation_before_switch
    );
    // Measured: +0.33 / −0.22 cm after the switch (unprotected +1.22 / −5.73 cm).
    let above = q.peak_above_reference_after_switch.expect("switched");
    let below = q.peak_below_reference_after_switch.expect("switched");
    assert!(above < 0.005 && below > -0.005, "after: {above} / {below}");
    assert!(qoff.peak_below_reference_after_switch.expect("switched") < -0.05);
    // The switch takes over the protection's substitute: conditioned, no jump at all.
    assert!(q.control_jump_fraction_at_switch.expect("switched") < 1e-9);
    // Saturated only in the 1.8 s before the detection (0.7 % of the ticks; unprotected 12.8 %).
    assert!(
        q.saturated_fraction_after_onset < 0.01,
        "{}",
        q.saturated_fraction_after_onset
    );
    assert!(qoff.saturated_fraction_after_onset > 0.1);
}

#[test]
fn protection_keeps_the_quadrotor_within_a_centimetre_rms_after_a_tilt_sensor_bias() {
    let (sc, design) = shipped("quadrotor.toml");
    let off = run(&sc, &design, Protection::Off);
    let on = run(&sc, &design, Protection::Substitute);
    assert!(on.exit.is_completed() && off.exit.is_completed(), "no flip");
    // Measured: 1.08 cm unprotected, 0.77 cm protected.
    let rms = |s: &RunSummary| s.position_rms_after_onset_m.expect("a position");
    let (rms_off, rms_on) = (rms(&off), rms(&on));
    assert!(rms_off > 0.01, "{rms_off}");
    assert!(rms_on < 0.009, "{rms_on}");
}

#[test]
fn a_protected_run_forks_its_twin_without_reconfiguration_at_the_detection() {
    let (mut sc, design) = shipped("three-tank.toml");
    sc.ftc.protection = Protection::Substitute;
    let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
    let (with, off) = system
        .run_and_without_reconfiguration(&sc, &design)
        .expect("pair runs");
    let json = |s: &RunSummary| serde_json::to_string(s).expect("summary serialises");
    let alone = system.run(&sc, &design, &mut NoRecorder).expect("run");
    assert_eq!(json(&with), json(&alone), "the run beside its twin changed");
    // Without a method nothing is protected: the twin is the thesis' run without
    // reconfiguration, which follows the biased sensor from the detection on.
    let mut without = sc.clone();
    without.ftc.reconfiguration = flatbed_ftc::ReconfigMethod::Off;
    let fresh = system.run(&without, &design, &mut NoRecorder).expect("run");
    let off = off.expect("a protected run has a twin");
    assert_eq!(json(&off), json(&fresh), "the fork is not the run without");
    let peak = |s: &RunSummary| {
        s.reconfiguration_quality
            .as_ref()
            .expect("watched")
            .peak_deviation_before_switch
    };
    assert!(
        peak(&off) > 10.0 * peak(&with),
        "{} {}",
        peak(&off),
        peak(&with)
    );
}
