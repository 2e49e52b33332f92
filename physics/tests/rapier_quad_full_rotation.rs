//! The Rapier quadrotor is a rigid body: its thrust direction turns with the yaw. Driven open
//! loop (no feedback, extra effects off) along a reference whose yaw goes to 0.3 rad, the
//! feedforward of the full-rotation flat map (`QuadrotorFullFlatSet`) keeps it on the reference,
//! while the thesis map's feedforward (`QuadrotorFlatSet`, which neglects ψ in the translation)
//! lets it drift off by decimetres.

use flatbed_ftc::models::quadrotor::QuadrotorParams;
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::models::quadrotor_full::QuadrotorFullFlatSet;
use flatbed_ftc::{FlatOutputSet, FlatPoint, Polynomial};
use flatbed_physics::{Plant, RapierQuadParams, RapierQuadrotor};
use nalgebra::{SVector, Vector3};

const T0: f64 = 0.5;
const DURATION: f64 = 6.0;
/// Hover after the manoeuvre, s.
const AFTER: f64 = 1.0;

/// The largest position error ‖p_plant − p_ref‖ (m) and yaw error (rad) over the run, and the
/// position error at its end (m), of the ideal Rapier plant driven by `feedforward` (evaluated at
/// the middle of each physics step and held over it).
fn open_loop(
    p: &RapierQuadParams,
    reference: &dyn Fn(f64) -> FlatPoint<12, 4>,
    feedforward: &dyn Fn(f64) -> SVector<f64, 4>,
) -> (f64, f64, f64) {
    let dt = p.physics_dt_s;
    let mut plant = RapierQuadrotor::new(p.clone(), &reference(0.0).x).expect("valid params");
    let steps = ((T0 + DURATION + AFTER) / dt).round() as usize;
    let (mut pos, mut yaw, mut last) = (0.0_f64, 0.0_f64, 0.0);
    for k in 0..steps {
        let t = k as f64 * dt;
        plant
            .step(&feedforward(t + dt / 2.0), dt)
            .expect("no failure");
        let (x, want) = (plant.state(), reference((k + 1) as f64 * dt).x);
        last = (Vector3::new(x[0], x[1], x[2]) - Vector3::new(want[0], want[1], want[2])).norm();
        pos = pos.max(last);
        yaw = yaw.max((x[6] - want[6]).abs());
    }
    (pos, yaw, last)
}

#[test]
fn full_rotation_feedforward_keeps_the_rigid_body_on_a_yawing_reference() {
    let p = RapierQuadParams::ideal();
    let model = QuadrotorParams {
        mass_kg: p.mass_kg,
        g_m_s2: p.g_m_s2,
    };
    let (full, thesis) = (QuadrotorFullFlatSet(model), QuadrotorFlatSet(model));
    // x: 0 → 2 m, y: 0 → −1.5 m, z: 1 → 3 m, ψ: 0 → 0.3 rad; 9th order: starts and ends at rest
    // with zero snap, so the vehicle starts hovering.
    let plan = |from, to| Polynomial::rest_to_rest(T0, DURATION, from, to, 9).expect("plan");
    let polys = [
        plan(0.0, 2.0),
        plan(0.0, -1.5),
        plan(1.0, 3.0),
        plan(0.0, 0.3),
    ];
    let jet = |t: f64| jet_from_polynomials(&polys, t);
    let reference = |t: f64| full.reverse(&jet(t)).expect("regular reference");
    let ff_full = |t: f64| reference(t).u;
    let ff_thesis = |t: f64| thesis.reverse(&jet(t)).expect("regular reference").u;

    let (full_pos, full_yaw, full_end) = open_loop(&p, &reference, &ff_full);
    let (thesis_pos, thesis_yaw, thesis_end) = open_loop(&p, &reference, &ff_thesis);
    let factor = thesis_pos / full_pos;
    println!(
        "open loop over {:.1} s, ψ → 0.3 rad:\n  full-rotation map: max position error {full_pos:.4} m \
         (end {full_end:.4} m), max yaw error {full_yaw:.2e} rad\n  thesis map:        max position \
         error {thesis_pos:.4} m (end {thesis_end:.4} m), max yaw error {thesis_yaw:.2e} rad\n  \
         ratio {factor:.1}",
        T0 + DURATION + AFTER
    );
    // Measured (deterministic plant, 1 ms steps): full map 0.0020 m, thesis map 0.53 m, ratio ≈ 270.
    // What remains for the full map is the plant's own (f32, inputs held over each step; the yaw
    // error, ≈ 4e-4 rad, is the same for both maps); the tolerances leave a factor of 5.
    assert!(
        full_pos < 0.01,
        "full map: {full_pos:.4} m (tolerance 0.01 m)"
    );
    assert!(
        thesis_pos > 0.3,
        "thesis map: {thesis_pos:.4} m (expected > 0.3 m)"
    );
    assert!(factor > 50.0, "ratio {factor:.1} (expected > 50)");
}
