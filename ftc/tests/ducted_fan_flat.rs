//! Invariants of the planar ducted fan's flat map z = (x − ε_x·sin θ, y + ε_y·cos θ):
//!
//! - from the flat initial state, the flat feedforward (f1, f2) drives the model ẋ = f(x, u)
//!   (RK4) along the states the map predicts, up to the integration error, with equal masses
//!   (python-control's values) and with the thesis' distinct m_x, m_y, m_g;
//! - the remaining mismatch is integration error: halving the step divides it by about 16;
//! - h of the map's states gives back the jet's values (round trip);
//! - the angular rate from automatic differentiation agrees with finite differences of θ.

mod common;

use common::simulate;
use flatbed_ftc::models::ducted_fan::{
    DuctedFan, DuctedFanFlatSet, DuctedFanParams, idx, jet_from_polynomials,
};
use flatbed_ftc::{FlatOutputSet, FlatPoint, Model, Polynomial};

const T0: f64 = 0.5;
const DURATION: f64 = 3.0;

/// z1: 0 → 4 m, z2: 1 → 2 m in 3 s, 9th order (rest to rest, zero snap at both ends).
fn plan() -> [Polynomial; 2] {
    let p = |from, to| Polynomial::rest_to_rest(T0, DURATION, from, to, 9).expect("plan");
    [p(0.0, 4.0), p(1.0, 2.0)]
}

/// Equal masses (python-control, default) and distinct ones as on the thesis' stand
/// (illustrative values).
fn param_sets() -> [(&'static str, DuctedFanParams); 2] {
    [
        ("m_x = m_y = m_g", DuctedFanParams::default()),
        (
            "m_x ≠ m_y ≠ m_g",
            DuctedFanParams {
                mass_x_kg: 4.5,
                mass_y_kg: 5.2,
                weight_mass_kg: 3.1,
                ..DuctedFanParams::default()
            },
        ),
    ]
}

fn point(set: &DuctedFanFlatSet, polys: &[Polynomial; 2], t: f64) -> FlatPoint<6, 2> {
    set.reverse(&jet_from_polynomials(polys, t))
        .expect("the planned manoeuvre is regular")
}

#[test]
fn flat_feedforward_reproduces_the_forward_simulation() {
    let polys = plan();
    for (what, p) in param_sets() {
        let set = DuctedFanFlatSet(p);
        let model = DuctedFan(p);
        let at = |t: f64| set.reverse(&jet_from_polynomials(&polys, t));
        let d = simulate(&model, &at, &[T0, T0 + DURATION], 3000); // dt = 1 ms
        println!("{what}: worst relative {:.2e}", d.worst_relative());
        d.print(&model.state_names());
        assert!(
            d.scale[idx::THETA] > 0.1,
            "the manoeuvre should tilt the fan"
        );
        // Reached ≈ 4e-12 relative at dt = 1 ms (integration error, see below); asserted with
        // margin.
        assert!(
            d.worst_relative() < 1e-9,
            "{what}: {:.2e}",
            d.worst_relative()
        );
    }
}

#[test]
fn rk4_error_shrinks_at_fourth_order() {
    let polys = plan();
    let p = DuctedFanParams::default();
    let set = DuctedFanFlatSet(p);
    let at = |t: f64| set.reverse(&jet_from_polynomials(&polys, t));
    let run = |steps| simulate(&DuctedFan(p), &at, &[T0, T0 + DURATION], steps);
    let (coarse, fine) = (run(300), run(600));
    for i in [idx::X, idx::Y, idx::THETA] {
        let ratio = coarse.err[i] / fine.err[i];
        println!(
            "state {i}: error {:.2e} at dt = 10 ms, {:.2e} at 5 ms, ratio {ratio:.2}",
            coarse.err[i], fine.err[i]
        );
        assert!(
            (14.0..18.0).contains(&ratio),
            "state {i}: ratio {ratio:.2} (want ≈ 16)"
        );
    }
}

#[test]
fn h_of_the_mapped_states_gives_back_the_jet() {
    let polys = plan();
    for (what, p) in param_sets() {
        let set = DuctedFanFlatSet(p);
        let mut worst: f64 = 0.0;
        for k in 0..=60 {
            let t = T0 + k as f64 * DURATION / 60.0;
            let j = jet_from_polynomials(&polys, t);
            let x: [f64; 6] = point(&set, &polys, t).x.into();
            let z = set.h(&x);
            worst = worst.max((z[0] - j[(0, 0)]).abs().max((z[1] - j[(1, 0)]).abs()));
        }
        println!("{what}: max |h(x) − z| = {worst:.2e} m");
        assert!(worst < 1e-14, "{what}: {worst:e}");
    }
}

#[test]
fn ad_rates_match_finite_differences_along_the_trajectory() {
    let polys = plan();
    let set = DuctedFanFlatSet::default();
    let h = 1e-4;
    let (mut worst, mut peak) = ([0.0_f64; 3], [0.0_f64; 3]);
    for k in 1..60 {
        let t = T0 + k as f64 * DURATION / 60.0;
        let (p, pp, pm) = (
            point(&set, &polys, t),
            point(&set, &polys, t + h),
            point(&set, &polys, t - h),
        );
        let fd = |i: usize| (pp.x[i] - pm.x[i]) / (2.0 * h);
        for (c, (pos, vel)) in [
            (idx::X, idx::VX),
            (idx::Y, idx::VY),
            (idx::THETA, idx::DTHETA),
        ]
        .into_iter()
        .enumerate()
        {
            worst[c] = worst[c].max((fd(pos) - p.x[vel]).abs());
            peak[c] = peak[c].max(p.x[vel].abs());
        }
    }
    for c in 0..3 {
        println!(
            "rate {c}: |FD − AD| = {:.2e} (peak {:.2e})",
            worst[c], peak[c]
        );
        assert!(peak[c] > 1e-2, "rate {c} is trivial");
        assert!(worst[c] < 1e-6 * peak[c], "rate {c}: {:.2e}", worst[c]);
    }
}
