//! The planar ducted fan (thesis Example 1.2, PVTOL model) through the generic description:
//! its one flat-output set z_α = (x − ε_x·sin θ, y + ε_y·cos θ) reads x, y and θ, so the
//! thesis' rule gives the input residuals r1u (f1) and r2u (f2) only. Invariants: fault-free
//! runs raise no alarm; every fault is detected; the structural table separates the two
//! actuator faults and leaves the three sensor faults in one class, so the actuator faults are
//! isolated as themselves and no sensor fault is ever named as its own sensor (one set cannot);
//! the fan flies the whole move and hover in every run.

use flatbed::experiments::{self, Reproduction};
use flatbed::record::NoRecorder;
use flatbed::scenario::{Fidelity, Scenario};
use std::sync::OnceLock;

fn system() -> &'static dyn flatbed::systems::System {
    flatbed::systems::builtin("ducted-fan").expect("built in")
}

fn builtin() -> Scenario {
    flatbed::systems::scenario_of(system()).expect("built-in scenario parses")
}

fn reproduction() -> &'static Reproduction {
    static REP: OnceLock<Reproduction> = OnceLock::new();
    REP.get_or_init(|| {
        experiments::reproduce(system(), &builtin(), &Fidelity::analytical())
            .expect("reproduction runs")
    })
}

#[test]
fn one_set_gives_input_residuals_and_one_class_for_the_sensor_faults() {
    let e = &reproduction().experiments[0];
    assert_eq!(e.id, "ducted-fan/additive");
    assert_eq!(e.residuals, ["r1u", "r2u"]);
    assert_eq!(e.faults, ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"]);
    // x and θ enter z1, y and θ enter z2, and both inputs are read from both outputs' jets:
    // every sensor fault reaches both residuals; each actuator fault only its own.
    let table: Vec<String> = e.structural.iter().map(|r| r.concat()).collect();
    assert_eq!(table, ["11", "11", "11", "10", "01"]);
    assert!(reproduction().reconfiguration.is_empty());
}

#[test]
fn every_fault_is_detected_after_the_onset_and_nothing_before() {
    let e = &reproduction().experiments[0];
    assert!(!e.false_alarm_before_onset);
    for (f, label) in e.faults.iter().enumerate() {
        assert_eq!(e.exit[f], "completed", "{label}");
        assert!(
            e.detection_delay_s[f].is_some_and(|d| d >= 0.0),
            "{label} not detected: peaks {:?}",
            e.peak_normalized[f]
        );
    }
}

#[test]
fn actuator_faults_are_isolated_and_no_sensor_fault_is_named_as_its_sensor() {
    let e = &reproduction().experiments[0];
    for (f, label) in e.faults.iter().enumerate() {
        if label.starts_with("Fu") {
            assert_eq!(e.isolated[f], *label, "peaks {:?}", e.peak_normalized[f]);
        } else {
            assert_ne!(e.isolated[f], *label, "one set cannot name the sensor");
        }
    }
}

#[test]
fn fault_free_runs_on_other_seeds_raise_no_alarm_and_track() {
    let sc = builtin();
    let options = flatbed::design::DesignOptions {
        calibration_seeds: 6,
        training_seeds: 1,
    };
    let design = system().design(&sc, &options).expect("design");
    for seed in [7, 8, 9] {
        let mut s = sc.clone();
        s.seed = seed;
        s.faults.clear();
        let out = system().run(&s, &design, &mut NoRecorder).expect("runs");
        assert!(out.exit.is_completed(), "seed {seed}: {}", out.exit);
        assert_eq!(out.detection_t_s, None, "seed {seed}: false alarm");
        assert_eq!(out.flat_map_failures, 0, "seed {seed}: a flat map failed");
        let pos = out
            .tracking
            .iter()
            .take(2)
            .map(|t| t.rms)
            .fold(0.0, f64::max);
        assert!(pos < 0.05, "seed {seed}: position RMS {pos:.4} m");
    }
}
