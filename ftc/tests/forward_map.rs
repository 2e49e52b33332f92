//! Invariants of the forward flat map (state, input and input derivatives → jet of the flat
//! outputs), for every built-in model and set:
//! - the reverse map of the forward jet gives back the state and the input (the two maps are
//!   inverse to each other), with the input at rest and with non-zero input derivatives;
//! - the jet's first derivative is ż = ∂h/∂x · f(x, u) (automatic differentiation of h alone,
//!   an independent path);
//! - the second derivative equals that of h(x(t)) along a simulated trajectory (RK4 forward and
//!   backward from x with u(t) = u + u̇·t, central differences);
//! - at a three-tank equilibrium (pump flows that hold the levels, Torricelli) every derivative
//!   is zero.

use flatbed_ftc::models::car::{Car, CarAlphaSet, CarBetaSet, CarParams};
use flatbed_ftc::models::ducted_fan::{DuctedFan, DuctedFanFlatSet, DuctedFanParams};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams};
use flatbed_ftc::models::quadrotor_flat::QuadrotorFlatSet;
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{FlatOutputSet, FlatSet, ForwardError, Jet, Model, forward_jet};
use nalgebra::SVector;

/// Relative difference of two numbers, against a floor of 1 in the quantity's unit.
fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// The state and input of `jet` by the reverse map, then the forward jet there with the given
/// input derivatives, then the reverse map of that: it must give back the same state and input.
/// Returns the state, input and forward jet.
fn round_trip<M: Model<NX, NU>, const NX: usize, const NU: usize, const K: usize>(
    model: &M,
    set: &dyn FlatSet<NX, NU, K>,
    jet: &Jet<NU, K>,
    input_derivatives: &[[f64; NU]],
) -> (SVector<f64, NX>, SVector<f64, NU>, Jet<NU, K>) {
    let p = set.reverse(jet).expect("the test jet is regular");
    let x: [f64; NX] = p.x.into();
    let u: [f64; NU] = p.u.into();
    let forward = forward_jet(model, set, &x, &u, input_derivatives).expect("forward map");
    let back = set.reverse(&forward).expect("the forward jet is regular");
    for (i, (after, before)) in back.x.iter().zip(&x).enumerate() {
        assert!(
            close(*after, *before, 1e-9),
            "{}: state {i}: {after} after the round trip, {before} before",
            set.name(),
        );
    }
    for (j, (after, before)) in back.u.iter().zip(&u).enumerate() {
        assert!(
            close(*after, *before, 1e-9),
            "{}: input {j}: {after} after the round trip, {before} before",
            set.name(),
        );
    }
    // ż = ∂h/∂x · f(x, u).
    let f = SVector::<f64, NX>::from(model.f(&x, &u));
    let zdot = set.output_jacobian(&p.x) * f;
    for i in 0..NU {
        assert!(
            close(forward[(i, 1)], zdot[i], 1e-12),
            "{}: ż_{i} = {} by the forward map, {} by ∂h/∂x·f",
            set.name(),
            forward[(i, 1)],
            zdot[i]
        );
    }
    (p.x, p.u, forward)
}

/// z̈ of the forward jet against central differences of h(x(t)) along RK4 simulations of
/// ẋ = f(x, u + u̇·t) forward and backward from x by `h_s` (s).
fn along_a_simulation<M: Model<NX, NU>, const NX: usize, const NU: usize, const K: usize>(
    model: &M,
    set: &dyn FlatSet<NX, NU, K>,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    udot: [f64; NU],
    forward: &Jet<NU, K>,
    h_s: f64,
) {
    let f = |t: f64, x: &SVector<f64, NX>| {
        let ut: [f64; NU] = std::array::from_fn(|j| u[j] + udot[j] * t);
        SVector::<f64, NX>::from(model.f(&(*x).into(), &ut))
    };
    let simulate = |dt: f64| {
        let steps = 100;
        let step = dt / steps as f64;
        let mut s = *x;
        for k in 0..steps {
            let t = k as f64 * step;
            let k1 = f(t, &s);
            let k2 = f(t + step / 2.0, &(s + k1 * (step / 2.0)));
            let k3 = f(t + step / 2.0, &(s + k2 * (step / 2.0)));
            let k4 = f(t + step, &(s + k3 * step));
            s += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (step / 6.0);
        }
        set.output(&s)
    };
    let (ahead, here, behind) = (simulate(h_s), set.output(x), simulate(-h_s));
    for i in 0..NU {
        let numeric = (ahead[i] - 2.0 * here[i] + behind[i]) / (h_s * h_s);
        let scale = forward[(i, 2)].abs().max(1e-6);
        assert!(
            (forward[(i, 2)] - numeric).abs() <= 1e-4 * scale,
            "{}: z̈_{i} = {} by the forward map, {numeric} along the simulation",
            set.name(),
            forward[(i, 2)]
        );
    }
}

#[test]
fn three_tank_forward_and_reverse_are_inverse() {
    let p = ThreeTankParams::default();
    let model = ThreeTank(p);
    // Levels, rates and accelerations of a move (m, m/s, m/s²).
    let jet = Jet::<2, 3>::from_row_slice(&[0.5, 2e-4, -1e-6, 0.4, -1e-4, 2e-6]);
    for set in [
        &AlphaSet(p) as &dyn FlatSet<3, 2, 3>,
        &BetaSet(p) as &dyn FlatSet<3, 2, 3>,
    ] {
        round_trip(&model, set, &jet, &[]);
        let (x, u, forward) = round_trip(&model, set, &jet, &[[1e-6, -2e-6]]);
        along_a_simulation(&model, set, &x, &u, [1e-6, -2e-6], &forward, 0.1);
    }
}

#[test]
fn three_tank_equilibrium_has_no_derivatives() {
    let p = ThreeTankParams::default();
    let model = ThreeTank(p);
    let alpha = AlphaSet(p);
    let rest = alpha
        .reverse(&Jet::<2, 3>::from_row_slice(&[
            0.5, 0.0, 0.0, 0.4, 0.0, 0.0,
        ]))
        .expect("regular");
    let x: [f64; 3] = rest.x.into();
    let u: [f64; 2] = rest.u.into();
    // The pump flows hold the levels: ẋ = 0 (Torricelli outflows balance the pumps).
    for dx in model.f(&x, &u) {
        assert!(dx.abs() < 1e-15, "not an equilibrium: ẋ = {dx}");
    }
    let jet = forward_jet(&model, &alpha, &x, &u, &[]).expect("forward");
    for i in 0..2 {
        for k in 1..3 {
            assert!(jet[(i, k)].abs() < 1e-15, "z_{i}^({k}) = {}", jet[(i, k)]);
        }
    }
}

#[test]
fn quadrotor_forward_and_reverse_are_inverse() {
    let p = QuadrotorParams::default();
    let model = Quadrotor(p);
    let set = QuadrotorFlatSet(p);
    // x, y, z (m and derivatives up to the fourth) and ψ (rad, up to the second; the map
    // reads no more of it) of a manoeuvre near hover.
    let jet = Jet::<4, 5>::from_row_slice(&[
        0.3, 0.2, 0.5, -0.4, 0.3, //
        -0.1, 0.1, -0.3, 0.2, 0.1, //
        1.0, 0.05, 0.2, -0.1, 0.05, //
        0.1, 0.02, -0.01, 0.0, 0.0,
    ]);
    round_trip(&model, &set, &jet, &[]);
    let udot = [0.1, 0.01, -0.02, 0.005];
    let (x, u, forward) = round_trip(&model, &set, &jet, &[udot, [-0.05, 0.0, 0.01, 0.0]]);
    along_a_simulation(&model, &set, &x, &u, udot, &forward, 1e-3);
}

#[test]
fn car_and_ducted_fan_forward_and_reverse_are_inverse() {
    let p = CarParams::default();
    let car = Car(p);
    let jet = Jet::<2, 3>::from_row_slice(&[1.0, 2.0, 0.3, 0.5, 0.4, -0.1]);
    for set in [
        &CarAlphaSet(p) as &dyn FlatSet<3, 2, 3>,
        &CarBetaSet(p) as &dyn FlatSet<3, 2, 3>,
    ] {
        round_trip(&car, set, &jet, &[]);
        round_trip(&car, set, &jet, &[[0.2, -0.1]]);
    }
    let q = DuctedFanParams::default();
    let fan = DuctedFan(q);
    let set = DuctedFanFlatSet(q);
    let jet =
        Jet::<2, 5>::from_row_slice(&[0.5, 0.2, 0.1, -0.05, 0.02, 1.0, -0.1, 0.05, 0.01, 0.0]);
    round_trip(&fan, &set, &jet, &[]);
    round_trip(&fan, &set, &jet, &[[0.1, -0.2], [0.01, 0.0], [0.0, 0.0]]);
}

#[test]
fn too_many_input_derivatives_are_refused() {
    let p = ThreeTankParams::default();
    let e = forward_jet(
        &ThreeTank(p),
        &AlphaSet(p),
        &[0.5, 0.45, 0.4],
        &[1e-5, 1e-5],
        &[[0.0; 2]; 2],
    );
    assert_eq!(
        e,
        Err(ForwardError::TooManyInputDerivatives {
            given: 2,
            entries: 3,
            max: 1
        })
    );
}
