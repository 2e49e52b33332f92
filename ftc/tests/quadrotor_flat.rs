//! Invariants of the quadrotor's flat map z = (x, y, z, ψ):
//!
//! - starting from the flat initial state and applying the flat feedforward u(t) (continuous,
//!   evaluated at the integrator's stage times), the model ẋ = f(x, u) follows the states the
//!   reverse map predicts along the whole manoeuvre, up to the integration error;
//! - the angular rates from automatic differentiation agree with finite differences of the
//!   angles along the trajectory;
//! - a 5th-order rest-to-rest polynomial leaves a jerk at the start, hence θ̇(t0) ≠ 0; a 7th-order
//!   one starts with θ̇(t0) = φ̇(t0) = 0.

use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::{FlatOutputSet, FlatPoint, Model, Polynomial};

const T0: f64 = 0.5;
const DURATION: f64 = 6.0;

/// x: 0 → 2 m, y: 0 → −1.5 m, z: 1 → 3 m, ψ: 0 → 0.3 rad over 6 s from t0 = 0.5 s.
fn plan(order: usize) -> [Polynomial; 4] {
    let p = |from, to| Polynomial::rest_to_rest(T0, DURATION, from, to, order).expect("plan");
    [p(0.0, 2.0), p(0.0, -1.5), p(1.0, 3.0), p(0.0, 0.3)]
}

fn flat_point(set: &QuadrotorFlatSet, polys: &[Polynomial; 4], t: f64) -> FlatPoint<12, 4> {
    set.reverse(&jet_from_polynomials(polys, t))
        .expect("the planned manoeuvre is regular")
}

/// One classical RK4 step of ẋ = f(x, u(t)) with u taken from the reverse map at the stage times.
fn rk4_step(
    model: &Quadrotor,
    u_at: &dyn Fn(f64) -> [f64; 4],
    x: [f64; 12],
    t: f64,
    dt: f64,
) -> [f64; 12] {
    let add = |a: [f64; 12], b: [f64; 12], s: f64| -> [f64; 12] {
        std::array::from_fn(|i| a[i] + s * b[i])
    };
    let k1 = model.f(&x, &u_at(t));
    let k2 = model.f(&add(x, k1, dt / 2.0), &u_at(t + dt / 2.0));
    let k3 = model.f(&add(x, k2, dt / 2.0), &u_at(t + dt / 2.0));
    let k4 = model.f(&add(x, k3, dt), &u_at(t + dt));
    std::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Simulates the manoeuvre with RK4 at `steps` steps over [t0, t0 + T] from the flat initial
/// state and returns, per state, the largest |x_sim − x_flat| over the run and the largest
/// |x_flat| (the state's scale).
fn simulate(order: usize, steps: usize) -> ([f64; 12], [f64; 12]) {
    let params = QuadrotorParams::default();
    let set = QuadrotorFlatSet(params);
    let model = Quadrotor(params);
    let polys = plan(order);
    let dt = DURATION / steps as f64;
    let t_end = T0 + DURATION;
    // Stage times are clamped to the manoeuvre so the last stage does not round past its end.
    let u_at = |t: f64| -> [f64; 4] { flat_point(&set, &polys, t.min(t_end)).u.into() };
    let mut x: [f64; 12] = flat_point(&set, &polys, T0).x.into();
    let mut err = [0.0_f64; 12];
    let mut scale = [0.0_f64; 12];
    for k in 1..=steps {
        let t = T0 + (k - 1) as f64 * dt;
        x = rk4_step(&model, &u_at, x, t, dt);
        let want = flat_point(&set, &polys, (T0 + k as f64 * dt).min(t_end)).x;
        for i in 0..12 {
            err[i] = err[i].max((x[i] - want[i]).abs());
            scale[i] = scale[i].max(want[i].abs());
        }
    }
    (err, scale)
}

#[test]
fn flat_feedforward_reproduces_the_forward_simulation() {
    let names = Quadrotor::default().state_names();
    for order in [5, 7, 9] {
        let (err, scale) = simulate(order, 6000); // dt = 1 ms
        let rel: Vec<f64> = (0..12).map(|i| err[i] / scale[i].max(1e-300)).collect();
        let worst = rel.iter().copied().fold(0.0, f64::max);
        let abs = err.iter().copied().fold(0.0, f64::max);
        println!(
            "order {order}: max |x_sim − x_flat| = {abs:.2e}, worst relative to the state's peak = {worst:.2e}"
        );
        for i in 0..12 {
            println!(
                "  {:>6}: abs {:.2e}, peak {:.3e}, rel {:.2e}",
                names[i], err[i], scale[i], rel[i]
            );
        }
        // Reached at dt = 1 ms: ≈ 3e-14 (5th order), 1e-13 (7th), 6e-13 (9th) relative; asserted
        // with margin.
        assert!(
            worst < 1e-11,
            "order {order}: simulation departs from the flat states by {worst:.2e} (relative \
             to each state's peak; asserted < 1e-11)"
        );
    }
}

#[test]
fn rk4_error_shrinks_at_fourth_order() {
    // The residual mismatch is integration error, not a modelling error: halving dt divides it
    // by about 16.
    let (coarse, _) = simulate(9, 600);
    let (fine, _) = simulate(9, 1200);
    for i in [idx::X, idx::Y, idx::Z, idx::THETA, idx::PHI] {
        let ratio = coarse[i] / fine[i];
        println!(
            "state {i}: error {:.2e} at dt = 10 ms, {:.2e} at 5 ms, ratio {ratio:.2}",
            coarse[i], fine[i]
        );
        assert!(
            (14.0..18.0).contains(&ratio),
            "state {i}: error ratio {ratio:.2} (want ≈ 16)"
        );
    }
}

#[test]
fn jerk_at_the_start_needs_an_initial_pitch_rate() {
    let set = QuadrotorFlatSet(QuadrotorParams::default());
    // 5th order: zero velocity and acceleration at t0, but non-zero jerk ⇒ θ̇(t0), φ̇(t0) ≠ 0.
    let p5 = flat_point(&set, &plan(5), T0);
    assert!(p5.x[idx::THETA].abs() < 1e-15 && p5.x[idx::PHI].abs() < 1e-15);
    assert!(p5.x[idx::DTHETA] < -1e-3, "θ̇(t0) = {}", p5.x[idx::DTHETA]);
    assert!(p5.x[idx::DPHI] < -1e-3, "φ̇(t0) = {}", p5.x[idx::DPHI]);
    // 7th and 9th order: zero jerk at t0 ⇒ the vehicle starts at rest.
    for order in [7, 9] {
        let p = flat_point(&set, &plan(order), T0);
        for i in [
            idx::THETA,
            idx::PHI,
            idx::DTHETA,
            idx::DPHI,
            idx::VX,
            idx::VY,
            idx::VZ,
        ] {
            assert!(
                p.x[i].abs() < 1e-12,
                "order {order}: state {i} = {}",
                p.x[i]
            );
        }
        let g = QuadrotorParams::default();
        assert!(
            (p.u[0] - g.mass_kg * g.g_m_s2).abs() < 1e-12,
            "u1 = {}",
            p.u[0]
        );
        if order == 9 {
            // Zero snap too: the angular accelerations start at zero.
            assert!(p.u[2].abs() < 1e-10 && p.u[3].abs() < 1e-10, "{:?}", p.u);
        }
    }
}

#[test]
fn ad_rates_match_finite_differences_along_the_trajectory() {
    let set = QuadrotorFlatSet(QuadrotorParams::default());
    for order in [5, 7, 9] {
        let polys = plan(order);
        let h = 1e-4;
        let mut peak = [0.0_f64; 4];
        let mut worst = [0.0_f64; 4];
        for k in 1..60 {
            let t = T0 + k as f64 * DURATION / 60.0;
            let p = flat_point(&set, &polys, t);
            let pp = flat_point(&set, &polys, t + h);
            let pm = flat_point(&set, &polys, t - h);
            let fd = |i: usize, a: &[f64], b: &[f64]| (a[i] - b[i]) / (2.0 * h);
            let checks = [
                (
                    fd(idx::THETA, pp.x.as_slice(), pm.x.as_slice()),
                    p.x[idx::DTHETA],
                ),
                (
                    fd(idx::PHI, pp.x.as_slice(), pm.x.as_slice()),
                    p.x[idx::DPHI],
                ),
                (fd(idx::DTHETA, pp.x.as_slice(), pm.x.as_slice()), p.u[2]),
                (fd(idx::DPHI, pp.x.as_slice(), pm.x.as_slice()), p.u[3]),
            ];
            for (c, (fd, ad)) in checks.into_iter().enumerate() {
                worst[c] = worst[c].max((fd - ad).abs());
                peak[c] = peak[c].max(ad.abs());
            }
        }
        for c in 0..4 {
            let rel = worst[c] / peak[c];
            println!(
                "order {order}: check {c}: |FD − AD| = {:.2e} (peak {:.2e}, rel {rel:.2e})",
                worst[c], peak[c]
            );
            assert!(peak[c] > 1e-4, "order {order}: check {c} is trivial");
            assert!(
                rel < 1e-6,
                "order {order}: check {c}: FD and AD differ by {rel:.2e} relative"
            );
        }
    }
}

#[test]
fn manoeuvre_ends_hovering_at_the_target() {
    let set = QuadrotorFlatSet(QuadrotorParams::default());
    let p = flat_point(&set, &plan(7), T0 + DURATION + 1.0);
    let want = [2.0, -1.5, 3.0, 0.3];
    for (i, w) in [idx::X, idx::Y, idx::Z, idx::PSI].into_iter().zip(want) {
        assert!((p.x[i] - w).abs() < 1e-12, "state {i} = {}", p.x[i]);
    }
    assert_eq!(p.x[idx::THETA], 0.0);
    assert_eq!(p.x[idx::PHI], 0.0);
}
