//! Invariants of the car's flat maps, z_α = (x, y) and z_β = (y − x·tan θ, θ), along the thesis'
//! manoeuvre to x = y = 5 m (Figs. 1.3/1.4, planned with speed at both ends, held steering
//! before and after):
//!
//! - from the flat initial state, either set's feedforward (v, φ) drives the model ẋ = f(x, u)
//!   (RK4) along the states the map predicts, up to the integration error;
//! - the two sets give the same states and inputs on consistent jets;
//! - h of the map's states gives back the jet's values (round trip);
//! - the plan is regular for both sets (v, θ̇ and cos θ away from zero) and reaches its target.

mod common;

use common::simulate;
use flatbed_ftc::models::car::{Car, CarAlphaSet, CarBetaSet, CarParams, CarPath, idx};
use flatbed_ftc::{FlatOutputSet, Model};
use std::f64::consts::PI;

fn path() -> CarPath {
    CarPath::thesis(CarParams::default()).expect("plan")
}

#[test]
fn alpha_feedforward_reproduces_the_forward_simulation() {
    let (p, path) = (CarParams::default(), path());
    let alpha = CarAlphaSet(p);
    let point = |t: f64| alpha.reverse(&path.alpha_jet(t));
    // 1 s of held steering before the plan, the plan, 3 s after: ≈ 1 ms steps.
    let (t0, t1) = (path.t0_s(), path.t_end_s());
    let d = simulate(&Car(p), &point, &[t0 - 1.0, t0, t1, t1 + 3.0], 1000);
    let d_plan = simulate(&Car(p), &point, &[t0, t1], 7000);
    for (what, d) in [("with extensions", d), ("plan only", d_plan)] {
        println!("α {what}: worst relative {:.2e}", d.worst_relative());
        d.print(&Car(p).state_names());
        // Reached ≈ 3e-14 relative; asserted with margin.
        assert!(
            d.worst_relative() < 1e-9,
            "{what}: {:.2e}",
            d.worst_relative()
        );
    }
}

#[test]
fn beta_feedforward_reproduces_the_forward_simulation() {
    let (p, path) = (CarParams::default(), path());
    let beta = CarBetaSet(p);
    let point = |t: f64| beta.reverse(&path.beta_jet(t));
    let (t0, t1) = (path.t0_s(), path.t_end_s());
    // After the plan the held circle reaches θ = π/2 (β singular) after ≈ 3.6 s: stop at 1 s.
    let d = simulate(&Car(p), &point, &[t0 - 1.0, t0, t1, t1 + 1.0], 1000);
    println!("β: worst relative {:.2e}", d.worst_relative());
    d.print(&Car(p).state_names());
    // Reached ≈ 1e-14 relative; asserted with margin.
    assert!(d.worst_relative() < 1e-9, "{:.2e}", d.worst_relative());
}

#[test]
fn alpha_and_beta_give_the_same_states_and_inputs() {
    let (p, path) = (CarParams::default(), path());
    let (alpha, beta) = (CarAlphaSet(p), CarBetaSet(p));
    let (t0, t1) = (path.t0_s(), path.t_end_s());
    let (mut dx, mut du) = ([0.0_f64; 3], [0.0_f64; 2]);
    for k in 0..=200 {
        let t = t0 - 1.0 + k as f64 * (t1 - t0 + 2.0) / 200.0;
        let a = alpha.reverse(&path.alpha_jet(t)).expect("α regular");
        let b = beta.reverse(&path.beta_jet(t)).expect("β regular");
        for (i, e) in dx.iter_mut().enumerate() {
            *e = e.max((a.x[i] - b.x[i]).abs());
        }
        for (i, e) in du.iter_mut().enumerate() {
            *e = e.max((a.u[i] - b.u[i]).abs());
        }
    }
    println!("max |α − β|: states {dx:?}, inputs {du:?}");
    // Reached ≈ 1e-14 (β divides by θ̇ ≈ 0.1 rad/s); asserted with margin.
    assert!(dx.iter().chain(&du).all(|e| *e < 1e-11), "{dx:?} {du:?}");
}

#[test]
fn h_of_the_mapped_states_gives_back_the_jet() {
    let (p, path) = (CarParams::default(), path());
    let (alpha, beta) = (CarAlphaSet(p), CarBetaSet(p));
    let mut worst: f64 = 0.0;
    for k in 0..=100 {
        let t = path.t0_s() + k as f64 * (path.t_end_s() - path.t0_s()) / 100.0;
        let (ja, jb) = (path.alpha_jet(t), path.beta_jet(t));
        let xa: [f64; 3] = alpha.reverse(&ja).expect("α").x.into();
        let xb: [f64; 3] = beta.reverse(&jb).expect("β").x.into();
        let (za, zb) = (alpha.h(&xa), beta.h(&xb));
        assert_eq!(za, [ja[(0, 0)], ja[(1, 0)]]);
        assert_eq!(zb[1], jb[(1, 0)]);
        worst = worst.max((zb[0] - jb[(0, 0)]).abs());
        // And the β jet's values are h_β of the α states.
        let zab = beta.h(&xa);
        worst = worst.max((zab[0] - jb[(0, 0)]).abs().max((zab[1] - jb[(1, 0)]).abs()));
    }
    println!("round trip: max |h_β(x) − z1| = {worst:.2e} m");
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn thesis_manoeuvre_reaches_the_target_and_is_regular_for_both_sets() {
    let (p, path) = (CarParams::default(), path());
    let alpha = CarAlphaSet(p);
    let end = alpha
        .reverse(&path.alpha_jet(path.t_end_s()))
        .expect("regular");
    assert!((end.x[idx::X] - 5.0).abs() < 1e-12 && (end.x[idx::Y] - 5.0).abs() < 1e-12);
    assert!(
        (end.x[idx::THETA] - 3.0 * PI / 8.0).abs() < 1e-12,
        "{:?}",
        end.x
    );
    let start = alpha
        .reverse(&path.alpha_jet(path.t0_s()))
        .expect("regular");
    assert_eq!((start.x[idx::X], start.x[idx::Y]), (0.0, 0.0));
    let (mut v_min, mut v_max, mut w_min, mut c_min) = (f64::MAX, 0.0_f64, f64::MAX, f64::MAX);
    for k in 0..=1000 {
        let t = path.t0_s() + k as f64 * (path.t_end_s() - path.t0_s()) / 1000.0;
        let pt = alpha.reverse(&path.alpha_jet(t)).expect("regular");
        let v = pt.u[idx::V];
        let w = Car(p).f(&pt.x.into(), &pt.u.into())[idx::THETA];
        v_min = v_min.min(v);
        v_max = v_max.max(v);
        w_min = w_min.min(w);
        c_min = c_min.min(pt.x[idx::THETA].cos());
    }
    println!(
        "thesis manoeuvre over {:.3} s: v in [{v_min:.4}, {v_max:.4}] m/s, min θ̇ {w_min:.4} rad/s, \
         min cos θ {c_min:.3}",
        path.t_end_s() - path.t0_s()
    );
    assert!(
        v_min > 0.9 && v_max < 1.1,
        "speed stays near the planned 1 m/s"
    );
    assert!(w_min > 0.05, "θ̇ stays away from zero (β regular)");
    assert!(c_min > 0.3, "cos θ stays away from zero (β regular)");
}
