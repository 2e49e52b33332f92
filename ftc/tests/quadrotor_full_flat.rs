//! Invariants of the full-rotation quadrotor's flat map z = (x, y, z, ψ):
//!
//! - from the flat initial state, the flat feedforward drives `QuadrotorFull` (RK4) along the
//!   states the map predicts, up to the integration error, also with a large yaw;
//! - along a reference with ψ ≡ 0 it is the thesis' map (`QuadrotorFlatSet`);
//! - with ψ → 0.3 rad the thesis' map's feedforward does not: the full model then leaves the
//!   reference by decimetres (the reason for this map);
//! - h of the map's states gives back the jet's values.

mod common;

use common::simulate;
use flatbed_ftc::models::quadrotor::QuadrotorParams;
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::models::quadrotor_full::{QuadrotorFull, QuadrotorFullFlatSet};
use flatbed_ftc::{FlatOutputSet, Model, Polynomial};

const T0: f64 = 0.5;
const DURATION: f64 = 6.0;

/// x: 0 → 2 m, y: 0 → −1.5 m, z: 1 → 3 m, ψ: 0 → `psi_end` rad over 6 s from t0 = 0.5 s.
fn plan(order: usize, psi_end: f64) -> [Polynomial; 4] {
    let p = |from, to| Polynomial::rest_to_rest(T0, DURATION, from, to, order).expect("plan");
    [p(0.0, 2.0), p(0.0, -1.5), p(1.0, 3.0), p(0.0, psi_end)]
}

#[test]
fn flat_feedforward_reproduces_the_forward_simulation() {
    let params = QuadrotorParams::default();
    let (set, model) = (QuadrotorFullFlatSet(params), QuadrotorFull(params));
    for (order, psi_end) in [(5, 0.3), (7, 0.3), (9, 0.3), (9, 2.5)] {
        let polys = plan(order, psi_end);
        let at = |t: f64| set.reverse(&jet_from_polynomials(&polys, t));
        let d = simulate(&model, &at, &[T0, T0 + DURATION], 6000); // dt = 1 ms
        println!(
            "order {order}, ψ → {psi_end}: worst relative {:.2e}",
            d.worst_relative()
        );
        d.print(&model.state_names());
        // Reached at dt = 1 ms: ≈ 2e-14 (5th order) to 6e-13 (9th) relative; asserted with
        // margin.
        assert!(
            d.worst_relative() < 1e-9,
            "order {order}, ψ → {psi_end}: {:.2e}",
            d.worst_relative()
        );
    }
}

#[test]
fn without_yaw_it_is_the_thesis_map() {
    let params = QuadrotorParams::default();
    let (full, thesis) = (QuadrotorFullFlatSet(params), QuadrotorFlatSet(params));
    let mut worst: f64 = 0.0;
    for order in [5, 7, 9] {
        let polys = plan(order, 0.0);
        for k in 0..=120 {
            let t = T0 - 0.1 + k as f64 * (DURATION + 0.2) / 120.0;
            let j = jet_from_polynomials(&polys, t);
            let (a, b) = (
                full.reverse(&j).expect("regular"),
                thesis.reverse(&j).expect("regular"),
            );
            worst = worst.max((a.x - b.x).amax()).max((a.u - b.u).amax());
        }
    }
    println!("ψ ≡ 0: max |full − thesis| = {worst:.2e}");
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn with_yaw_the_thesis_feedforward_leaves_the_reference() {
    let params = QuadrotorParams::default();
    let (full, thesis) = (QuadrotorFullFlatSet(params), QuadrotorFlatSet(params));
    let model = QuadrotorFull(params);
    let polys = plan(9, 0.3);
    // The full model driven by the thesis map's inputs, compared with the full map's states.
    let mut x: [f64; 12] = full
        .reverse(&jet_from_polynomials(&polys, T0))
        .expect("regular")
        .x
        .into();
    let u_at = |t: f64| -> [f64; 4] {
        thesis
            .reverse(&jet_from_polynomials(&polys, t))
            .expect("regular")
            .u
            .into()
    };
    let (steps, mut worst) = (6000, 0.0_f64);
    let dt = DURATION / steps as f64;
    for k in 0..steps {
        let t = T0 + k as f64 * dt;
        x = common::rk4_step(&model, &u_at, x, t, dt);
        let want = full
            .reverse(&jet_from_polynomials(&polys, t + dt))
            .expect("regular")
            .x;
        worst = worst.max((x[0] - want[0]).hypot(x[1] - want[1]));
    }
    println!(
        "thesis feedforward on the full model, ψ → 0.3 rad: max horizontal error {worst:.3} m"
    );
    assert!(worst > 0.1, "{worst}");
}

#[test]
fn h_of_the_mapped_states_gives_back_the_jet() {
    let set = QuadrotorFullFlatSet::default();
    let polys = plan(7, 0.3);
    for k in 0..=60 {
        let t = T0 + k as f64 * DURATION / 60.0;
        let j = jet_from_polynomials(&polys, t);
        let x: [f64; 12] = set.reverse(&j).expect("regular").x.into();
        assert_eq!(set.h(&x), [j[(0, 0)], j[(1, 0)], j[(2, 0)], j[(3, 0)]]);
    }
}
