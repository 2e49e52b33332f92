//! `flatbed isolability` against the declared disturbances (unknown inputs), checked against the
//! physics: on the quadrotor a steady horizontal force tilts the vehicle as an attitude-sensor
//! bias shifts its measured tilt, so with today's sensors the wind force cannot be told apart
//! from the θ and φ sensor faults, and an accelerometer (which reads the force, not the tilt)
//! resolves it; on the three-tank a leak in tank 1 takes flow out of tank 1 exactly as a weak
//! pump 1 does (only a flow meter on the pump tells them apart), and with z_α = (x1, x3) a leak
//! in tank 3 upsets the estimate of x2 (from tank 3's balance) as a bias on x2's sensor does,
//! which z_β = (x2, x3) separates.

use flatbed::systems::{IsolabilityCase, System};
use flatbed_ftc::{DisturbanceReport, Expect};

fn case(id: &str, sets: &[&str]) -> IsolabilityCase {
    let s: &dyn System = flatbed::systems::builtin(id).expect("built-in system");
    let sc = flatbed::systems::scenario_of(s).expect("scenario");
    let combo = vec![sets.iter().map(|n| (*n).to_string()).collect()];
    s.isolability(&sc, &combo)
        .expect("isolability")
        .cases
        .remove(0)
}

fn report(case: &IsolabilityCase) -> &DisturbanceReport {
    case.disturbances.as_ref().expect("declared disturbances")
}

#[test]
fn the_quadrotor_wind_force_looks_like_an_attitude_sensor_bias_until_an_accelerometer_is_added() {
    let c = case("quadrotor", &["alpha"]);
    let r = report(&c);
    for (fault, force) in [("Fx5", "force_x"), ("Fx6", "force_y")] {
        let p = r.pair(fault, force).expect("pair");
        let v = &p.verdict;
        assert!(!v.structural, "{fault}/{force}: {v:?}");
        assert!(!v.told_apart(), "{fault}/{force}: {v:?}");
        // At hover (the fault onset) the two directions are parallel.
        assert!(v.steady.distinguishable_points < v.steady.points, "{v:?}");
        assert!(!v.dynamic.distinguishable, "{v:?}");
        assert_eq!(p.resolved_by, ["accelerometer"], "{fault}/{force}");
        let acc = &p.with_sensor[0];
        assert_eq!(acc.sensor, "accelerometer");
        assert!(acc.verdict.structural && acc.verdict.dynamic.distinguishable);
        assert!(
            acc.verdict.steady.min_angle_deg.is_some_and(|a| a > 1.0),
            "{acc:?}"
        );
    }
    // The force reaches the tilt residual the attitude fault reaches.
    let fx = r
        .disturbances
        .iter()
        .position(|d| d.name == "force_x")
        .expect("channel");
    let theta = &c.table.residuals[0];
    assert!(
        r.reached_by(fx).contains(&theta.as_str()),
        "{:?}",
        r.reached_by(fx)
    );
    // The report says it, in the text `flatbed isolability` prints.
    let text = r.to_string();
    assert!(
        text.contains("Fx5~force_x") && text.contains("accelerometer"),
        "{text}"
    );
}

#[test]
fn a_leak_in_tank_1_is_a_weak_pump_1_to_the_residuals_and_a_flow_meter_tells_them_apart() {
    for sets in [&["alpha"][..], &["beta"], &["alpha", "beta"]] {
        let c = case("three-tank", sets);
        let r = report(&c);
        let p = r.pair("Fu1", "leak_1").expect("pair");
        let v = &p.verdict;
        assert!(!v.structural && !v.told_apart(), "{sets:?}: {v:?}");
        // Exactly parallel at every point, for constant and varying signals alike.
        assert_eq!(v.steady.distinguishable_points, 0, "{sets:?}: {v:?}");
        assert_eq!(v.dynamic.distinguishable_points, 0, "{sets:?}: {v:?}");
        assert_eq!(p.resolved_by, ["pump1_flow"], "{sets:?}");
        // The same holds for an unmeasured outflow of tank 1.
        let q = r.pair("Fu1", "inflow_1").expect("pair");
        assert!(!q.verdict.told_apart(), "{sets:?}: {q:?}");
        // A bias on x1's sensor is another matter: every set reads x1 or estimates it, and
        // the leak leaves that estimate alone.
        let s = r.pair("Fx1", "leak_1").expect("pair");
        assert!(s.verdict.told_apart(), "{sets:?}: {s:?}");
    }
}

#[test]
fn a_leak_in_tank_3_hides_a_bias_on_x2_with_alpha_but_not_with_beta() {
    let alpha = case("three-tank", &["alpha"]);
    let p = report(&alpha).pair("Fx2", "leak_3").expect("pair");
    assert!(!p.verdict.structural && !p.verdict.told_apart(), "{p:?}");
    let beta = case("three-tank", &["beta"]);
    let p = report(&beta).pair("Fx2", "leak_3").expect("pair");
    assert!(p.verdict.structural && p.verdict.told_apart(), "{p:?}");
}

/// On the three-tank the probed fault patterns are the structural table's. (On the quadrotor
/// the probe also sees the x and y sensors reach the thrust residual through ẍ's and ÿ's small
/// share of ‖p̈ + g‖ along the manoeuvre, which the table's coarser dependence test leaves out.)
#[test]
fn fault_reach_on_the_sets_residuals_is_the_structural_signature_table() {
    for (id, sets) in [
        ("three-tank", &["alpha"][..]),
        ("three-tank", &["beta"]),
        ("three-tank", &["alpha", "beta"]),
    ] {
        let c = case(id, sets);
        let r = report(&c);
        for (f, label) in r.faults.iter().enumerate() {
            let row = c
                .table
                .faults
                .iter()
                .position(|h| &h.label == label)
                .expect("a row of the table");
            let cells = &c.table.cells[row];
            let probed: Vec<bool> = r.fault_reach[f][..cells.len()].to_vec();
            let table: Vec<bool> = cells.iter().map(|e| *e == Expect::Fires).collect();
            assert_eq!(probed, table, "{id} {sets:?}: {label}");
        }
    }
}
