//! The fluid-column three-tank plant against the analytical model and hand-calculated physics:
//! with extra effects off it reproduces the analytical model; matched pumps hold the Torricelli
//! steady state; water columns start at the rate g·A·Δh/L and overshoot the level equalisation
//! (U-tube oscillation) that the algebraic flows approach monotonically; overflow and running dry
//! end the run with a typed failure by default, and are counted when clipping is asked for;
//! leaks and clogs are counted; equal inputs give equal bits.

use flatbed_ftc::models::three_tank::{ThreeTank, ThreeTankParams};
use flatbed_physics::fluid_tanks::{AtLimits, Pipe, VesselShape};
use flatbed_physics::{AnalyticalPlant, FluidColumnTanks, FluidTanksParams, Plant, PlantFailure};
use nalgebra::{Vector2, Vector3};

fn quantity(plant: &FluidColumnTanks, name: &str) -> f64 {
    plant
        .report()
        .quantities
        .iter()
        .find(|(n, _)| n == name)
        .map_or(f64::NAN, |(_, v)| *v)
}

#[test]
fn ideal_plant_reproduces_the_analytical_model() {
    let tp = ThreeTankParams::default();
    let x0 = Vector3::new(0.3, 0.1, 0.2);
    let u = Vector2::new(6e-5, 3e-5);
    let mut fl = FluidColumnTanks::new(FluidTanksParams::ideal(tp), &x0, &u).expect("valid params");
    let mut an = AnalyticalPlant::new(ThreeTank(tp), x0, 0.01);
    let mut max_diff = 0.0_f64;
    for _ in 0..200 {
        fl.step(&u, 1.0).expect("no failure");
        an.step(&u, 1.0).expect("no failure");
        max_diff = max_diff.max((fl.state() - an.state()).amax());
    }
    println!(
        "200 s, constant pumps: max |Δlevel| = {max_diff:.3e} m; final {:.5?} vs {:.5?}",
        fl.state(),
        an.state()
    );
    assert!((fl.state() - x0).amax() > 0.05, "the levels should move");
    assert!(
        max_diff < 1e-3,
        "levels differ by {max_diff:.2e} m (tolerance 1 mm)"
    );
}

#[test]
fn matched_pumps_hold_the_steady_state_with_every_effect_on() {
    let params = FluidTanksParams::default();
    let ss = params.tank.steady_state_alpha(0.5, 0.4).expect("feasible");
    let mut fl = FluidColumnTanks::new(params, &ss.x, &ss.u).expect("valid params");
    for _ in 0..1000 {
        fl.step(&ss.u, 1.0).expect("no failure");
    }
    let drift = (fl.state() - ss.x).amax();
    println!(
        "1000 s at the steady state {:.5?}: drift {drift:.3e} m",
        ss.x
    );
    assert!(drift < 1e-3, "drift {drift:.2e} m (tolerance 1 mm)");
}

/// Tanks 1 and 3 as a U-tube (pipe 3→2 blocked), the column at rest when the valve opens.
fn u_tube(pipe_inertia: bool) -> FluidColumnTanks {
    let mut params = FluidTanksParams {
        pipe_inertia,
        pump_lag: false,
        ..FluidTanksParams::default()
    };
    params.tank.pump_max_m3_s = 1e-4;
    let mut fl = FluidColumnTanks::new(params, &Vector3::new(0.5, 0.0, 0.1), &Vector2::zeros())
        .expect("valid params");
    fl.set_clog_factor(Pipe::P32, 0.0);
    fl.set_column_flows_m3_s([0.0; 3]);
    fl
}

#[test]
fn water_column_accelerates_at_g_a_dh_over_l() {
    let mut fl = u_tube(true);
    let pipe = fl.params().pipes[0];
    let g = fl.params().tank.g_m_s2;
    fl.step(&Vector2::zeros(), 0.02).expect("no failure");
    let q = fl.flows_m3_s()[0];
    let expect = g * pipe.area_m2 / pipe.length_m * 0.4 * 0.02;
    println!(
        "column after 20 ms: Q13 = {q:.4e} m³/s, frictionless start g·A·Δh·t/L = {expect:.4e} m³/s"
    );
    assert!(
        q > 0.0 && q < expect && q > 0.97 * expect,
        "Q13 = {q}, expected just below {expect}"
    );
    // The algebraic flow is there at once.
    let alg = u_tube(false).flows_m3_s()[0];
    let q_alg = ThreeTankParams::default().orifice_flow(0.75, 0.4);
    assert!((alg - q_alg).abs() < 1e-15);
}

#[test]
fn pipe_inertia_overshoots_the_level_equalisation() {
    let (mut inert, mut alg) = (u_tube(true), u_tube(false));
    let (mut min_dh_inert, mut min_dh_alg, mut min_q_inert) = (f64::MAX, f64::MAX, f64::MAX);
    let mut q_excess = 0.0_f64;
    for _ in 0..6000 {
        inert.step(&Vector2::zeros(), 0.05).expect("no failure");
        alg.step(&Vector2::zeros(), 0.05).expect("no failure");
        let (xi, xa) = (inert.state(), alg.state());
        min_dh_inert = min_dh_inert.min(xi[0] - xi[2]);
        min_dh_alg = min_dh_alg.min(xa[0] - xa[2]);
        let qi = inert.flows_m3_s()[0];
        min_q_inert = min_q_inert.min(qi);
        // Flow beyond what the present head sustains: the column's momentum.
        let q_static = ThreeTankParams::default().orifice_flow(0.75, xi[0] - xi[2]);
        q_excess = q_excess.max(qi - q_static);
    }
    println!(
        "U-tube over 300 s: min(h1 − h3) = {min_dh_inert:.3e} m with inertia, {min_dh_alg:.3e} m algebraic; \
         min Q13 = {min_q_inert:.3e} m³/s; max flow above the quasi-static one {q_excess:.3e} m³/s"
    );
    assert!(
        min_dh_alg > -1e-9,
        "the algebraic flows must not overshoot: {min_dh_alg}"
    );
    assert!(
        min_dh_inert < -1e-4,
        "the water column should carry the levels past equal: {min_dh_inert}"
    );
    assert!(min_q_inert < 0.0, "the flow should reverse");
    assert!(q_excess > 1e-6);
    // Both conserve water: tank 2 and the outlet are cut off.
    let vol = |p: &FluidColumnTanks| p.volumes_m3().iter().sum::<f64>();
    assert!(
        (vol(&inert) - vol(&alg)).abs() < 1e-9,
        "{} vs {}",
        vol(&inert),
        vol(&alg)
    );
}

/// The ideal plant (every extra effect off) that spills and clips instead of failing.
fn clipping(tp: ThreeTankParams) -> FluidTanksParams {
    FluidTanksParams {
        at_limits: AtLimits::Clip,
        ..FluidTanksParams::ideal(tp)
    }
}

#[test]
fn overflow_ends_the_run_when_the_water_passes_the_rim() {
    let tp = ThreeTankParams::default();
    let mut fl = FluidColumnTanks::new(
        FluidTanksParams::ideal(tp),
        &Vector3::new(0.6, 0.0, 0.0),
        &Vector2::zeros(),
    )
    .expect("valid params");
    fl.set_clog_factor(Pipe::P13, 0.0);
    let u = Vector2::new(tp.pump_max_m3_s, 0.0);
    // 2 cm of a 0.0154 m² tank at 1e-4 m³/s: full after 3.08 s.
    let t_full = 0.02 * tp.s_m2 / tp.pump_max_m3_s;
    let failure = (0..10).find_map(|_| fl.step(&u, 1.0).err());
    match failure {
        Some(PlantFailure::Overflowed {
            tank: 1,
            volume_m3,
            capacity_m3,
            t_s,
        }) => {
            assert!(volume_m3 > capacity_m3, "{volume_m3} ≤ {capacity_m3}");
            assert!(
                t_s >= t_full && t_s < t_full + 0.01,
                "overflow at {t_s} s, full at {t_full} s"
            );
        }
        other => panic!("expected tank 1 to overflow, got {other:?}"),
    }
    assert_eq!(
        fl.step(&u, 1.0).err().map(|f| f.kind()),
        Some("overflowed"),
        "the failure is returned again"
    );
}

#[test]
fn a_draining_tank_ends_the_run_when_it_runs_dry() {
    let tp = ThreeTankParams::default();
    let mut fl = FluidColumnTanks::new(
        FluidTanksParams::ideal(tp),
        &Vector3::new(0.0, 0.05, 0.0),
        &Vector2::zeros(),
    )
    .expect("valid params");
    fl.set_clog_factor(Pipe::P32, 0.0);
    let t_empty = tp.s_m2 / (tp.az2 * tp.sn_m2) * (2.0 * 0.05 / tp.g_m_s2).sqrt();
    let failure = (0..200).find_map(|_| fl.step(&Vector2::zeros(), 1.0).err());
    match failure {
        Some(PlantFailure::RanDry {
            tank: 2,
            deficit_m3,
            t_s,
        }) => {
            assert!(deficit_m3 > 0.0);
            assert!(
                (t_s - t_empty).abs() < 0.5,
                "dry at {t_s} s, Torricelli {t_empty} s"
            );
        }
        other => panic!("expected tank 2 to run dry (tanks 1 and 3 rest empty), got {other:?}"),
    }
}

#[test]
fn overflow_is_counted_and_the_level_stays_at_the_rim() {
    let tp = ThreeTankParams::default();
    let mut fl = FluidColumnTanks::new(
        clipping(tp),
        &Vector3::new(0.6, 0.0, 0.0),
        &Vector2::zeros(),
    )
    .expect("valid params");
    fl.set_clog_factor(Pipe::P13, 0.0);
    let u = Vector2::new(tp.pump_max_m3_s, 0.0);
    for _ in 0..100 {
        fl.step(&u, 1.0).expect("no failure");
    }
    let expect = 100.0 * tp.pump_max_m3_s - 0.02 * tp.s_m2;
    let got = quantity(&fl, "overflow_volume_m3");
    println!(
        "100 s at full pump into a closed tank 2 cm below its rim: overflow {got:.6e} m³ (expected {expect:.6e})"
    );
    assert!((got - expect).abs() < 1e-8 && (fl.state()[0] - 0.62).abs() < 1e-12);
}

#[test]
fn a_draining_tank_runs_dry_in_the_torricelli_time() {
    let tp = ThreeTankParams::default();
    let h0 = 0.05;
    let mut fl =
        FluidColumnTanks::new(clipping(tp), &Vector3::new(0.0, h0, 0.0), &Vector2::zeros())
            .expect("valid params");
    fl.set_clog_factor(Pipe::P32, 0.0);
    for _ in 0..200 {
        fl.step(&Vector2::zeros(), 1.0).expect("no failure");
        assert!(fl.state().min() >= 0.0);
    }
    // S·ḣ = −a·Sn·√(2g·h) empties in t = S/(a·Sn)·√(2·h0/g).
    let t_empty = tp.s_m2 / (tp.az2 * tp.sn_m2) * (2.0 * h0 / tp.g_m_s2).sqrt();
    let dry2 = quantity(&fl, "dry_time_tank2_s");
    println!(
        "tank 2 from {h0} m: dry for {dry2:.2} s of 200 s (Torricelli: empty at {t_empty:.2} s); deficit {:.2e} m³",
        quantity(&fl, "dry_deficit_volume_m3")
    );
    assert!((dry2 - (200.0 - t_empty)).abs() < 0.5, "{dry2}");
    assert!(
        (quantity(&fl, "dry_time_s") - 200.0).abs() < 1e-6,
        "tanks 1 and 3 are empty throughout"
    );
    assert!(quantity(&fl, "dry_deficit_volume_m3") < 1e-9);
}

#[test]
fn a_leak_drains_at_its_torricelli_rate() {
    let params = FluidTanksParams::default();
    let ss = params.tank.steady_state_alpha(0.5, 0.4).expect("feasible");
    let g = params.tank.g_m_s2;
    let mut fl = FluidColumnTanks::new(params, &ss.x, &ss.u).expect("valid params");
    fl.set_leak_area_m2(2, 1e-5);
    fl.step(&ss.u, 1.0).expect("no failure");
    let leaked = quantity(&fl, "leaked_volume_m3");
    let expect = 1e-5 * (2.0 * g * 0.4).sqrt();
    println!("leak of 1e-5 m² in tank 3 at 0.4 m: {leaked:.4e} m³ in 1 s (expected {expect:.4e})");
    assert!((leaked - expect).abs() < 0.01 * expect);
    for _ in 0..300 {
        fl.step(&ss.u, 1.0).expect("no failure");
    }
    let x = fl.state();
    println!("after 300 s: {x:.4?} (steady {:.4?})", ss.x);
    assert!(
        x[2] < ss.x[2] - 0.01 && x[0] < ss.x[0],
        "the leak should lower tanks 3 and 1"
    );
}

#[test]
fn a_box_vessel_of_the_same_section_behaves_like_the_cylinder() {
    let tp = ThreeTankParams::default();
    let side = tp.s_m2.sqrt();
    let boxed = FluidTanksParams {
        vessel: VesselShape::Cuboid {
            length_m: side,
            width_m: side,
        },
        ..FluidTanksParams::ideal(tp)
    };
    let x0 = Vector3::new(0.4, 0.2, 0.3);
    let u = Vector2::new(5e-5, 1e-5);
    let mut a = FluidColumnTanks::new(boxed, &x0, &u).expect("valid params");
    let mut b = FluidColumnTanks::new(FluidTanksParams::ideal(tp), &x0, &u).expect("valid params");
    for _ in 0..100 {
        a.step(&u, 1.0).expect("no failure");
        b.step(&u, 1.0).expect("no failure");
    }
    let d = (a.state() - b.state()).amax();
    println!("box vs cylinder of equal section: {d:.2e} m after 100 s");
    assert!(d < 1e-6 && (a.cross_section_m2(0.3) - tp.s_m2).abs() < 1e-8);
}

#[test]
fn non_finite_initial_levels_are_rejected() {
    let r = FluidColumnTanks::new(
        FluidTanksParams::default(),
        &Vector3::new(f64::NAN, 0.1, 0.1),
        &Vector2::zeros(),
    );
    assert!(r.is_err_and(|e| e.name.starts_with("x0")));
}

fn run_everything_on() -> Vec<Vector3<f64>> {
    let params = FluidTanksParams::default();
    let mut fl = FluidColumnTanks::new(params, &Vector3::new(0.3, 0.1, 0.2), &Vector2::zeros())
        .expect("valid");
    let mut out = Vec::new();
    for k in 0..300 {
        if k == 100 {
            fl.set_leak_area_m2(0, 5e-6);
            fl.set_clog_factor(Pipe::P32, 0.6);
        }
        let u = Vector2::new(8e-5 + 2e-5 * (k as f64 * 0.05).sin(), 3e-5);
        fl.step(&u, 1.0).expect("no failure");
        out.push(fl.state());
    }
    out
}

#[test]
fn same_inputs_give_bit_identical_levels() {
    let (a, b) = (run_everything_on(), run_everything_on());
    for (xa, xb) in a.iter().zip(&b) {
        for (va, vb) in xa.iter().zip(xb.iter()) {
            assert_eq!(va.to_bits(), vb.to_bits());
        }
    }
}

#[test]
fn params_load_from_json_with_defaults_and_reject_unknown_fields() {
    let p: FluidTanksParams = serde_json::from_str(
        r#"{"tank_height_m": 0.7, "vessel": {"cuboid": {"length_m": 0.1, "width_m": 0.15}}}"#,
    )
    .expect("valid json");
    assert_eq!(p.tank_height_m, 0.7);
    assert_eq!(p.pipes, FluidTanksParams::default().pipes);
    assert!(serde_json::from_str::<FluidTanksParams>(r#"{"tank_heigth_m": 0.7}"#).is_err());
    let q: flatbed_physics::RapierQuadParams =
        serde_json::from_str(r#"{"mass_kg": 0.6, "drag": {"enabled": true}}"#).expect("valid json");
    assert!(q.drag.enabled && q.mass_kg == 0.6 && q.arm_length_m == 0.205);
    assert!(serde_json::from_str::<flatbed_physics::RapierQuadParams>(r#"{"mass": 0.6}"#).is_err());
}
