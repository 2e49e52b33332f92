//! The car (thesis Examples 1.3, 2.5, 2.6) through the generic description: the thesis' rule
//! gives residuals r1x_alpha, r1u_alpha, r2u_alpha (z_α = (x, y) does not read θ) and r1u_beta,
//! r2u_beta (z_β = (y − x·tan θ, θ) reads every state). Invariants: fault-free runs raise no
//! alarm; every fault the structural table separates is isolated as itself, the x and y sensor
//! faults (one signature: both sets read x and y) as the ambiguity of the two; hiding a θ sensor
//! fault keeps the car on its path; after the estimators' start-up no flat map fails on the
//! built-in manoeuvre; the planned motion (Figs. 1.3/1.4) goes from (0, 0) to (5, 5) m and obeys
//! the model.

use flatbed::experiments::{self, Reproduction};
use flatbed::record::NoRecorder;
use flatbed::scenario::{Fidelity, Scenario};
use std::sync::OnceLock;

fn system() -> &'static dyn flatbed::systems::System {
    flatbed::systems::builtin("car").expect("built in")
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
fn residuals_follow_the_thesis_rule_and_the_structural_table_reads_the_maps() {
    let e = &reproduction().experiments[0];
    assert_eq!(e.id, "car/additive");
    assert_eq!(
        e.residuals,
        [
            "r1x_alpha",
            "r1u_alpha",
            "r2u_alpha",
            "r1u_beta",
            "r2u_beta"
        ]
    );
    assert_eq!(e.faults, ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"]);
    // x and y enter both sets' outputs, so every residual reads them; θ is read by r1x_alpha
    // (measured) and by β's outputs; each actuator by its own input residuals.
    let table: Vec<String> = e.structural.iter().map(|r| r.concat()).collect();
    assert_eq!(table, ["11111", "11111", "10011", "01010", "00101"]);
}

#[test]
fn nothing_fires_before_the_onset_and_each_fault_is_detected() {
    let e = &reproduction().experiments[0];
    assert!(!e.false_alarm_before_onset);
    for (f, label) in e.faults.iter().enumerate() {
        assert_eq!(e.exit[f], "completed", "{label}");
        assert!(e.detection_delay_s[f].is_some(), "{label} not detected");
    }
}

#[test]
fn isolable_faults_are_isolated_as_themselves_and_x_y_as_their_ambiguity() {
    let e = &reproduction().experiments[0];
    for (f, label) in e.faults.iter().enumerate() {
        let want = if f < 2 { "Fx1|Fx2" } else { label.as_str() };
        assert_eq!(
            e.isolated[f], want,
            "{label}: peaks {:?}",
            e.peak_normalized[f]
        );
    }
}

#[test]
fn hiding_the_heading_fault_keeps_the_car_on_its_path() {
    let rep = reproduction();
    assert_eq!(rep.reconfiguration.len(), 1);
    let r = &rep.reconfiguration[0];
    assert_eq!(r.id, "car/additive/Fx3");
    assert_eq!(r.unit, "m");
    assert!(r.switch_t_s.is_some(), "no switch");
    assert!(
        r.error_with.is_finite() && r.error_with * FACTOR < r.error_without,
        "final position error with {:.4} m, without {:.4} m",
        r.error_with,
        r.error_without
    );
    let other = r.other_error.expect("the other method completes");
    assert!(
        other * FACTOR_OTHER < r.error_without,
        "other method: {other:.4} m, without {:.4} m",
        r.error_without
    );
}

/// The final position error without reconfiguration over the one with measurement-minus-fault
/// (measured on the built-in scenario: 0.107 m / 0.010 m ≈ 10.7; asserted with margin).
const FACTOR: f64 = 4.0;

/// The same ratio for α's flat estimate of θ (measured: 0.107 m / 0.046 m ≈ 2.3).
const FACTOR_OTHER: f64 = 1.5;

#[test]
fn fault_free_runs_on_other_seeds_raise_no_alarm_and_track() {
    let sc = builtin();
    // The reproduction's design: the thesis protocol with 6 calibration seeds per variation.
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
        // The derivative estimators start at rest while the car drives, so a map may fail in
        // the first ticks (the estimated speed passes zero); none may fail after that: the
        // same seed stopped at the decision start counts as many failures.
        let mut start = s.clone();
        start.duration_s = sc.ftc.decision_start_s;
        let early = system()
            .run(&start, &design, &mut NoRecorder)
            .expect("runs");
        assert_eq!(
            out.flat_map_failures, early.flat_map_failures,
            "seed {seed}: a flat map failed after the start-up"
        );
        let pos = out
            .tracking
            .iter()
            .take(2)
            .map(|t| t.rms)
            .fold(0.0, f64::max);
        assert!(pos < 0.05, "seed {seed}: position RMS {pos:.4} m");
    }
}

#[test]
fn the_motion_plan_drives_from_the_origin_to_five_five_and_obeys_the_model() {
    // Figs. 1.3/1.4: the states and inputs from z_α's reverse map start at (0, 0), end at
    // x = y = 5 m, and satisfy ẋ = v·cos θ, ẏ = v·sin θ, θ̇ = v·tan φ / l between samples
    // (central differences at the midpoints, error O(Δt²)).
    let p = &reproduction().motion_plans[0];
    assert_eq!(p.id, "car/motion-plan");
    assert_eq!(p.names, ["x", "y", "theta", "v", "phi"]);
    let (first, last) = (&p.values[0], &p.values[p.values.len() - 1]);
    assert!(first[0].abs() < 1e-9 && first[1].abs() < 1e-9, "{first:?}");
    assert!(
        (last[0] - 5.0).abs() < 1e-9 && (last[1] - 5.0).abs() < 1e-9,
        "{last:?}"
    );
    let l = 2.5;
    for i in 0..p.values.len() - 1 {
        let (a, b) = (&p.values[i], &p.values[i + 1]);
        let dt = p.time_s[i + 1] - p.time_s[i];
        let m: Vec<f64> = a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect();
        let f = [m[3] * m[2].cos(), m[3] * m[2].sin(), m[3] * m[4].tan() / l];
        for k in 0..3 {
            let d = (b[k] - a[k]) / dt;
            assert!(
                (d - f[k]).abs() < 1e-3,
                "t {:.2} s, state {k}: {d} vs {}",
                p.time_s[i],
                f[k]
            );
        }
    }
}
