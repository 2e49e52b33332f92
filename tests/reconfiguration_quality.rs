//! The reconfiguration quality of `summary.json` (`reconfiguration_quality`): the run beside its
//! fault-free twin and its oracle is the run made alone, to the bit; the twin's numbers are
//! those of the fault-free run made apart and recorded; and the quality's sums are those of
//! the run's own recorded series. A conditioned switch (`ftc.transfer = "conditioned"`) keeps
//! the command continuous where the hard one steps it.

use flatbed::record::{NoRecorder, Records};
use flatbed::summary::RunSummary;
mod common;

use common::shipped;

fn without_references(s: &RunSummary) -> String {
    let mut s = s.clone();
    if let Some(q) = s.reconfiguration_quality.as_mut() {
        q.iae_fault_free = None;
        q.iae_from_fault_free = None;
        q.iae_oracle = None;
        q.peak_deviation_oracle = None;
    }
    serde_json::to_string(&s).expect("summary serialises")
}

/// Σ |a_k − b_k|·dt over the rows at or after `onset_s`.
fn iae(t: &[f64], a: &[f64], b: &[f64], onset_s: f64, dt_s: f64) -> f64 {
    let gaps = t
        .iter()
        .zip(a.iter().zip(b))
        .filter(|(t, _)| **t >= onset_s);
    gaps.map(|(_, (a, b))| (a - b).abs() * dt_s).sum()
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
        "{what}: {a} against {b}"
    );
}

fn quality_matches_the_recorded_runs(name: &str) {
    let (sc, design) = shipped(name);
    let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
    let mut records = Records::default();
    let with = system
        .run_with_references(&sc, &design, &mut records)
        .expect("run with references");
    let alone = system.run(&sc, &design, &mut NoRecorder).expect("run");
    assert_eq!(
        without_references(&with),
        without_references(&alone),
        "{name}: the run beside its references changed"
    );
    let q = with
        .reconfiguration_quality
        .expect("a sensor fault is watched");
    let k = with
        .header
        .states
        .iter()
        .position(|s| s.name == q.state)
        .expect("the watched state is a state");
    let onset = with.fault_onset_s.expect("faulty");
    let dt = sc.dt_s;
    let t = records.t();
    let run_iae = iae(&t, &records.true_state(k), &records.reference(k), onset, dt);
    close(q.iae_after_onset, run_iae, "IAE of the run");
    assert_eq!(
        q.switch_t_s,
        with.reconfiguration.map(|r| r.t_s),
        "{name}: the switch is the reconfiguration's"
    );

    let mut free_sc = sc.clone();
    free_sc.faults.clear();
    let mut free = Records::default();
    system
        .run(&free_sc, &design, &mut free)
        .expect("fault-free run");
    let n = t.len();
    let free_t = &free.t()[..n];
    let free_x = &free.true_state(k)[..n];
    let free_iae = iae(free_t, free_x, &free.reference(k)[..n], onset, dt);
    close(q.iae_fault_free.expect("twin"), free_iae, "IAE of the twin");
    let gap = iae(&t, &records.true_state(k), free_x, onset, dt);
    close(
        q.iae_from_fault_free.expect("twin"),
        gap,
        "IAE from the twin",
    );
    let oracle = q.iae_oracle.expect("the shipped method has an oracle");
    assert!(
        oracle < q.iae_after_onset,
        "{name}: the oracle (switched at the onset) tracks worse ({oracle}) than the run ({})",
        q.iae_after_onset
    );
}

#[test]
fn three_tank_quality_matches_its_recorded_run_and_fault_free_twin() {
    quality_matches_the_recorded_runs("three-tank.toml");
}

#[test]
fn quadrotor_quality_matches_its_recorded_run_and_fault_free_twin() {
    quality_matches_the_recorded_runs("quadrotor.toml");
}

#[test]
fn a_conditioned_switch_keeps_the_command_where_the_hard_one_steps_it() {
    let (sc, design) = shipped("three-tank.toml");
    let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
    let jump = |transfer| {
        let mut s = sc.clone();
        s.ftc.transfer = transfer;
        let out = system.run(&s, &design, &mut NoRecorder).expect("run");
        let q = out.reconfiguration_quality.expect("watched");
        q.control_jump_fraction_at_switch.expect("switched")
    };
    let hard = jump(flatbed_ftc::Transfer::Hard);
    let conditioned = jump(flatbed_ftc::Transfer::Conditioned);
    assert!(
        hard > 0.1,
        "the hard switch steps the pump by {hard} of its range"
    );
    assert!(
        conditioned < 1e-9,
        "conditioned: a step of {conditioned} of the range"
    );
}
