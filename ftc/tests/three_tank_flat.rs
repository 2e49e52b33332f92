//! Invariant: the flat maps of z_α reproduce a forward simulation of the three-tank model driven
//! by the flat feedforward, starting from the flat initial state; z_β's maps, fed the simulated
//! x2 and x3, give back the same x1 and inputs.

use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{FlatOutputSet, Jet, Model, Polynomial};

fn jet(polys: &[Polynomial; 2], t: f64) -> Jet<2, 3> {
    Jet::<2, 3>::from_fn(|r, c| polys[r].eval(t, c))
}

#[test]
fn alpha_feedforward_reproduces_the_simulation() {
    let p = ThreeTankParams::default();
    let alpha = AlphaSet(p);
    let model = ThreeTank(p);
    // A 7th-order move (continuous inputs: u needs ẍ3, which must be continuous).
    let polys = [
        Polynomial::rest_to_rest(10.0, 200.0, 0.35, 0.45, 7).expect("plan"),
        Polynomial::rest_to_rest(10.0, 200.0, 0.30, 0.40, 7).expect("plan"),
    ];
    let u_at = |t: f64| alpha.reverse(&jet(&polys, t)).expect("feasible").u;
    let mut x = alpha.reverse(&jet(&polys, 0.0)).expect("feasible").x;
    let dt = 0.05;
    let mut worst: f64 = 0.0;
    let f = |x: &nalgebra::Vector3<f64>, u: &nalgebra::Vector2<f64>| -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from(model.f(&[x[0], x[1], x[2]], &[u[0], u[1]]))
    };
    for k in 0..5000 {
        let t = k as f64 * dt;
        let k1 = f(&x, &u_at(t));
        let k2 = f(&(x + k1 * (dt / 2.0)), &u_at(t + dt / 2.0));
        let k3 = f(&(x + k2 * (dt / 2.0)), &u_at(t + dt / 2.0));
        let k4 = f(&(x + k3 * dt), &u_at(t + dt));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        let flat = alpha.reverse(&jet(&polys, t + dt)).expect("feasible");
        for i in 0..3 {
            worst = worst.max(((x[i] - flat.x[i]) / flat.x[i]).abs());
        }
    }
    assert!(worst < 1e-9, "worst relative state error {worst:e}");
}

#[test]
fn beta_maps_agree_with_alpha_along_the_trajectory() {
    let p = ThreeTankParams::default();
    let (alpha, beta) = (AlphaSet(p), BetaSet(p));
    let polys = [
        Polynomial::rest_to_rest(0.0, 200.0, 0.35, 0.45, 7).expect("plan"),
        Polynomial::rest_to_rest(0.0, 200.0, 0.30, 0.40, 7).expect("plan"),
    ];
    let h = 1e-2;
    for i in 1..20 {
        let t = 10.0 * i as f64;
        let pa = alpha.reverse(&jet(&polys, t)).expect("α");
        let x2 = |s: f64| alpha.reverse(&jet(&polys, s)).expect("α").x[1];
        let (xp, xm) = (x2(t + h), x2(t - h));
        let j3 = jet(&polys, t);
        let jb = Jet::<2, 3>::from_row_slice(&[
            pa.x[1],
            (xp - xm) / (2.0 * h),
            (xp - 2.0 * pa.x[1] + xm) / (h * h),
            j3[(1, 0)],
            j3[(1, 1)],
            j3[(1, 2)],
        ]);
        let pb = beta.reverse(&jb).expect("β");
        assert!(
            (pb.x[0] - pa.x[0]).abs() < 1e-9,
            "x1 at {t}: {} vs {}",
            pb.x[0],
            pa.x[0]
        );
        // ẋ2 and ẍ2 come from central differences (h = 10 ms): inputs agree to their accuracy.
        assert!(
            (pb.u[0] - pa.u[0]).abs() < 1e-6 * pa.u[0].abs(),
            "u1 at {t}"
        );
        assert!(
            (pb.u[1] - pa.u[1]).abs() < 1e-6 * pa.u[1].abs(),
            "u2 at {t}: {} vs {}",
            pb.u[1],
            pa.u[1]
        );
    }
}
