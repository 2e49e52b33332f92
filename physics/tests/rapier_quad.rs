//! The Rapier quadrotor against the analytical model and against hand-calculated physics:
//! with extra effects off it tracks the analytical model; hover thrust = weight holds the height;
//! the mixer produces the commanded angular accelerations; motor lag delays the vertical response
//! by the first-order amount; crashes and flips end the run with typed failures; the range sensor
//! reads the height; equal inputs give equal bits.

use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams};
use flatbed_physics::rapier_quad::{DragParams, WindParams};
use flatbed_physics::{
    AnalyticalPlant, Plant, PlantFailure, RapierQuadParams, RapierQuadrotor, RotorLoss,
};
use nalgebra::{SVector, Vector4};

const DT: f64 = 0.01;

fn hover_state(z: f64) -> SVector<f64, 12> {
    let mut x = SVector::<f64, 12>::zeros();
    x[2] = z;
    x
}

fn weight(p: &RapierQuadParams) -> f64 {
    p.hover_thrust_n()
}

/// Angular acceleration doublet pair that returns the angle and its rate to zero: +a, −a, −a, +a,
/// each for `d` seconds starting at `t0`.
fn doublet(t: f64, t0: f64, d: f64, a: f64) -> f64 {
    let s = (t - t0) / d;
    if s < 0.0 {
        0.0
    } else if s < 1.0 {
        a
    } else if s < 3.0 {
        -a
    } else if s < 4.0 {
        a
    } else {
        0.0
    }
}

#[test]
fn ideal_plant_tracks_the_analytical_model() {
    let p = RapierQuadParams::ideal();
    let w = weight(&p);
    let x0 = hover_state(1.0);
    let mut rq = RapierQuadrotor::new(p, &x0).expect("valid params");
    let mut an = AnalyticalPlant::new(Quadrotor(QuadrotorParams::default()), x0, 1e-3);
    let (mut max_pos, mut max_ang) = (0.0_f64, 0.0_f64);
    for k in 0..400 {
        // Slightly early sampling times avoid round-off at the pulse edges.
        let t = k as f64 * DT + 1e-9;
        let u1 = if t < 1.0 { 1.03 * w } else { w };
        let u = SVector::<f64, 4>::new(
            u1,
            0.0,
            doublet(t, 0.5, 0.25, 0.8),
            doublet(t, 1.0, 0.2, -1.0),
        );
        rq.step(&u, DT).expect("no failure");
        an.step(&u, DT).expect("no failure");
        let (a, b) = (rq.state(), an.state());
        max_pos = max_pos.max((a.fixed_rows::<3>(0) - b.fixed_rows::<3>(0)).norm());
        max_ang = max_ang.max((a.fixed_rows::<3>(6) - b.fixed_rows::<3>(6)).amax());
    }
    let (a, b) = (rq.state(), an.state());
    println!("4 s open loop: max |Δposition| = {max_pos:.3e} m, max |Δangle| = {max_ang:.3e} rad");
    println!(
        "final rapier {:.5?}\nfinal analytical {:.5?}",
        a.as_slice(),
        b.as_slice()
    );
    // The manoeuvre moves the vehicle by decimetres; it must still end level and be tracked.
    assert!(
        b[0].abs() > 0.05 && b[1].abs() > 0.05,
        "the manoeuvre should move x and y: {b}"
    );
    assert!(
        max_pos < 0.01,
        "position differs by {max_pos:.4} m (tolerance 0.01 m)"
    );
    assert!(
        max_ang < 1e-3,
        "angles differ by {max_ang:.2e} rad (tolerance 1e-3 rad)"
    );
}

#[test]
fn hover_thrust_equal_to_weight_holds_the_height() {
    // Default parameters (motor lag on; the rotors start at hover speed).
    let p = RapierQuadParams::default();
    let u = SVector::<f64, 4>::new(weight(&p), 0.0, 0.0, 0.0);
    let mut rq = RapierQuadrotor::hovering(p, 1.0).expect("valid params");
    for _ in 0..1000 {
        rq.step(&u, DT).expect("no failure");
    }
    let x = rq.state();
    let drift = (x.fixed_rows::<3>(0) - hover_state(1.0).fixed_rows::<3>(0)).norm();
    println!(
        "hover 10 s: drift {drift:.3e} m, state {:.3?}",
        x.as_slice()
    );
    assert!(
        drift < 0.01,
        "hover drift {drift:.4} m over 10 s (tolerance 0.01 m)"
    );
    assert!((rq.time_s() - 10.0).abs() < 1e-9);
}

/// One control period from a state with nonzero angles and rates: the measured η̈ (from the
/// change of η̇) equals the command, so the mixer inverts the rigid-body dynamics in this
/// convention (including the Ẇη·η̇ and Ω × IΩ terms).
#[test]
fn mixer_produces_the_commanded_angular_accelerations() {
    let p = RapierQuadParams::ideal();
    let w = weight(&p);
    let mut x0 = hover_state(2.0);
    (x0[6], x0[7], x0[8]) = (0.3, 0.2, -0.15);
    (x0[9], x0[10], x0[11]) = (0.4, -0.3, 0.5);
    let cases = [
        [0.0, 1.5, 0.0],
        [0.0, 0.0, -1.5],
        [1.0, 0.0, 0.0],
        [0.6, -0.8, 1.2],
        [0.0, 0.0, 0.0],
    ];
    for c in cases {
        let mut rq = RapierQuadrotor::new(p.clone(), &x0).expect("valid params");
        let before = rq.state();
        rq.step(&SVector::<f64, 4>::new(w, c[0], c[1], c[2]), DT)
            .expect("no failure");
        let after = rq.state();
        let measured = (after.fixed_rows::<3>(9) - before.fixed_rows::<3>(9)) / DT;
        let err = (0..3)
            .map(|i| (measured[i] - c[i]).abs())
            .fold(0.0, f64::max);
        println!(
            "command (ψ̈, θ̈, φ̈) = {c:?}: measured {:.4?}, max error {err:.2e} rad/s²",
            measured.as_slice()
        );
        assert!(
            err < 0.02,
            "commanded {c:?}, got {measured} (tolerance 0.02 rad/s²)"
        );
    }
}

#[test]
fn motor_lag_delays_the_vertical_response_by_the_first_order_amount() {
    let lagged = RapierQuadParams {
        motor_lag: true,
        ..RapierQuadParams::ideal()
    };
    let tau = lagged.motor_time_constant_s;
    let w = weight(&lagged);
    let x0 = hover_state(1.0);
    let mut rq = RapierQuadrotor::new(lagged, &x0).expect("valid params");
    let mut an = AnalyticalPlant::new(Quadrotor(QuadrotorParams::default()), x0, 1e-3);
    let u = SVector::<f64, 4>::new(1.2 * w, 0.0, 0.0, 0.0);
    let t = 0.5;
    for _ in 0..50 {
        rq.step(&u, DT).expect("no failure");
        an.step(&u, DT).expect("no failure");
    }
    let deficit = an.state()[2] - rq.state()[2];
    // A first-order lag of the extra acceleration Δa: z deficit = Δa·(τ·t − τ²·(1 − e^(−t/τ))).
    let da = 0.2 * 9.81;
    let expect = da * (tau * t - tau * tau * (1.0 - (-t / tau).exp()));
    println!(
        "thrust step: z lags the analytical one by {deficit:.4} m at t = {t} s (first order: {expect:.4} m)"
    );
    assert!(deficit > 0.0, "z must lag behind the analytical response");
    assert!(
        (deficit - expect).abs() < 0.15 * expect,
        "deficit {deficit:.4} m vs {expect:.4} m (tolerance 15 %)"
    );
    let w_now = rq.rotor_speeds_rad_s()[0];
    let w_target = (1.2 * w / 4.0 / rq.params().thrust_coeff_n_s2).sqrt();
    assert!(
        (w_now - w_target).abs() < 0.01 * w_target,
        "rotor speed {w_now} should have settled near {w_target}"
    );
}

#[test]
fn falling_without_thrust_crashes_with_the_impact_speed() {
    let p = RapierQuadParams::ideal();
    let hz = p.frame_half_extents_m[2];
    let g = p.g_m_s2;
    let mut rq = RapierQuadrotor::hovering(p, 1.0).expect("valid params");
    let zero = SVector::<f64, 4>::zeros();
    let mut result = Ok(());
    for _ in 0..200 {
        result = rq.step(&zero, DT);
        if result.is_err() {
            break;
        }
    }
    let expect = (2.0 * g * (1.0 - hz)).sqrt();
    match result {
        Err(PlantFailure::Crashed { t_s, speed_m_s }) => {
            println!("crash at t = {t_s:.3} s, {speed_m_s:.3} m/s (free fall: {expect:.3} m/s)");
            assert!(
                (speed_m_s - expect).abs() < 0.1,
                "impact {speed_m_s} vs {expect}"
            );
            // The failure is sticky.
            assert!(matches!(
                rq.step(&zero, DT),
                Err(PlantFailure::Crashed { .. })
            ));
        }
        other => panic!("expected a crash, got {other:?}"),
    }
}

#[test]
fn a_gentle_touchdown_is_not_a_crash() {
    let p = RapierQuadParams::ideal();
    let hz = p.frame_half_extents_m[2];
    let mut rq = RapierQuadrotor::hovering(p, hz + 0.05).expect("valid params");
    for _ in 0..100 {
        rq.step(&SVector::<f64, 4>::zeros(), DT)
            .expect("a 1 m/s landing is not a crash");
    }
    let z = rq.state()[2];
    println!(
        "resting at z = {z:.4} m (half height {hz} m), on ground: {}",
        rq.on_ground()
    );
    assert!(rq.on_ground() && (z - hz).abs() < 0.005, "z = {z}");
}

#[test]
fn a_large_pitch_acceleration_flips_the_vehicle() {
    let p = RapierQuadParams::ideal();
    let limit = p.flip_tilt_deg.to_radians();
    let w = weight(&p);
    let mut rq = RapierQuadrotor::hovering(p, 5.0).expect("valid params");
    let u = SVector::<f64, 4>::new(w, 0.0, 10.0, 0.0);
    let mut result = Ok(());
    for _ in 0..200 {
        result = rq.step(&u, DT);
        if result.is_err() {
            break;
        }
    }
    match result {
        Err(PlantFailure::Flipped { t_s, tilt_rad }) => {
            println!("flip at t = {t_s:.3} s, tilt {:.2}°", tilt_rad.to_degrees());
            assert!(
                tilt_rad > limit && tilt_rad < limit + 0.05,
                "tilt {tilt_rad}"
            );
        }
        other => panic!("expected a flip, got {other:?}"),
    }
}

#[test]
fn range_sensor_reads_the_height() {
    let p = RapierQuadParams::default();
    let u = SVector::<f64, 4>::new(weight(&p), 0.0, 0.0, 0.0);
    let mut rq = RapierQuadrotor::hovering(p.clone(), 1.0).expect("valid params");
    let before = rq
        .range_to_ground_m()
        .expect("ground in range before the first step");
    for _ in 0..100 {
        rq.step(&u, DT).expect("no failure");
    }
    let r = rq.range_to_ground_m().expect("ground in range");
    let z = rq.state()[2];
    println!("hover: range {r:.5} m (before stepping {before:.5} m), z = {z:.5} m");
    assert!(
        (r - 1.0).abs() < 0.01 && (before - 1.0).abs() < 0.01,
        "range {r}, {before}"
    );
    // Tilted by 20°: the slant range is longer; its vertical projection is the height.
    let mut x0 = hover_state(1.5);
    x0[7] = 20f64.to_radians();
    let tilted = RapierQuadrotor::new(p, &x0).expect("valid params");
    let slant = tilted.range_to_ground_m().expect("ground in range");
    let h = tilted.range_height_m().expect("ground in range");
    println!("tilted 20°: slant {slant:.5} m, vertical {h:.5} m");
    assert!((slant - 1.5 / 20f64.to_radians().cos()).abs() < 0.01 && (h - 1.5).abs() < 0.01);
}

#[test]
fn a_weak_rotor_two_pitches_the_vehicle_down_and_yaws_it() {
    let p = RapierQuadParams::ideal();
    let w = weight(&p);
    let mut rq = RapierQuadrotor::hovering(p, 2.0).expect("valid params");
    let u = SVector::<f64, 4>::new(w, 0.0, 0.0, 0.0);
    rq.step(&u, 0.1).expect("no failure");
    rq.set_rotor_effectiveness(1, 0.7);
    rq.step(&u, 0.1).expect("no failure");
    let x = rq.state();
    println!(
        "rotor 2 at 70 %: θ = {:.4} rad, ψ = {:.5} rad, z = {:.4} m",
        x[7], x[6], x[2]
    );
    // Rotor 2 (at +x) produces +θ̈, and spins clockwise (+ψ̈ reaction).
    assert!(x[7] < -0.01 && x[6] < 0.0 && x[2] < 2.0, "{x}");
    assert_eq!(rq.rotor_effectiveness(), [1.0, 0.7, 1.0, 1.0]);
}

#[test]
fn a_scheduled_rotor_loss_starts_at_its_onset_as_if_set_by_hand() {
    let p = RapierQuadParams::ideal();
    let u = SVector::<f64, 4>::new(weight(&p), 0.0, 0.0, 0.0);
    let mut by_hand = RapierQuadrotor::hovering(p.clone(), 2.0).expect("valid params");
    let mut scheduled = by_hand.clone();
    scheduled.schedule_rotor_loss(RotorLoss {
        rotor: 1,
        // Between the tenth step's start (≈ 0.09 s) and the eleventh's (≈ 0.1 s, which ten
        // sums of 0.01 s reach only to within round-off).
        onset_s: 0.095,
        effectiveness: 0.7,
    });
    for k in 0..20 {
        if k == 10 {
            assert_eq!(
                scheduled.rotor_effectiveness(),
                [1.0; 4],
                "not before the onset"
            );
            by_hand.set_rotor_effectiveness(1, 0.7);
        }
        by_hand.step(&u, 0.01).expect("no failure");
        scheduled.step(&u, 0.01).expect("no failure");
    }
    assert_eq!(scheduled.rotor_effectiveness(), [1.0, 0.7, 1.0, 1.0]);
    assert_eq!(
        scheduled.state(),
        by_hand.state(),
        "the same run, bit for bit"
    );
    assert!(scheduled.state()[7] < -1e-3, "and the loss pitched it down");
}

#[test]
fn wind_through_drag_pushes_the_vehicle_downwind() {
    let p = RapierQuadParams {
        drag: DragParams {
            enabled: true,
            ..DragParams::default()
        },
        wind: WindParams {
            enabled: true,
            mean_m_s: [2.0, 0.0, 0.0],
            gust_std_m_s: 0.0,
            ..WindParams::default()
        },
        ..RapierQuadParams::ideal()
    };
    let c = p.drag.linear_n_s_m[0] * 2.0 + p.drag.quadratic_n_s2_m2 * 4.0;
    let m = p.mass_kg;
    let u = SVector::<f64, 4>::new(weight(&p), 0.0, 0.0, 0.0);
    let mut rq = RapierQuadrotor::hovering(p, 2.0).expect("valid params");
    rq.step(&u, 0.1).expect("no failure");
    let ax = rq.state()[3] / 0.1;
    println!(
        "2 m/s wind: initial acceleration {ax:.4} m/s² (drag/m = {:.4})",
        c / m
    );
    assert!((ax - c / m).abs() < 0.05 * c / m);
}

/// States of a 3 s run with drag, gusts, motor lag and a rotor fault at 1 s (open loop, so it
/// may end in a flip), and how it ended.
fn run_with_everything_on() -> (Vec<SVector<f64, 12>>, Result<(), PlantFailure>) {
    let p = RapierQuadParams {
        drag: DragParams {
            enabled: true,
            ..DragParams::default()
        },
        wind: WindParams {
            enabled: true,
            mean_m_s: [1.0, -0.5, 0.0],
            seed: 7,
            ..WindParams::default()
        },
        ..RapierQuadParams::default()
    };
    let w = weight(&p);
    let mut rq = RapierQuadrotor::hovering(p, 1.0).expect("valid params");
    let mut out = Vec::new();
    for k in 0..300 {
        if k == 100 {
            rq.set_rotor_effectiveness(2, 0.8);
        }
        let t = k as f64 * DT;
        let u = Vector4::new(
            1.01 * w,
            0.1,
            doublet(t, 0.5, 0.2, 0.5),
            doublet(t, 0.3, 0.2, -0.5),
        );
        let r = rq.step(&u, DT);
        out.push(rq.state());
        if r.is_err() {
            return (out, r);
        }
    }
    (out, Ok(()))
}

#[test]
fn same_inputs_give_bit_identical_states() {
    let ((a, ra), (b, rb)) = (run_with_everything_on(), run_with_everything_on());
    println!("{} control steps, ended with {ra:?}", a.len());
    assert_eq!(a.len(), b.len());
    assert_eq!(ra, rb);
    for (xa, xb) in a.iter().zip(&b) {
        for (va, vb) in xa.iter().zip(xb.iter()) {
            assert_eq!(va.to_bits(), vb.to_bits());
        }
    }
}
