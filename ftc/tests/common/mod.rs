//! Helpers shared by the flat-map integration tests: RK4 along a flat feedforward and the
//! per-state comparison with the map's states.

use flatbed_ftc::{FlatError, FlatPoint, Model};

/// One classical RK4 step of ẋ = f(x, u(t)) from `t` to `t + dt` (s).
pub fn rk4_step<const NX: usize, const NU: usize>(
    model: &impl Model<NX, NU>,
    u_at: &dyn Fn(f64) -> [f64; NU],
    x: [f64; NX],
    t: f64,
    dt: f64,
) -> [f64; NX] {
    let add = |a: [f64; NX], b: [f64; NX], s: f64| -> [f64; NX] {
        std::array::from_fn(|i| a[i] + s * b[i])
    };
    let k1 = model.f(&x, &u_at(t));
    let k2 = model.f(&add(x, k1, dt / 2.0), &u_at(t + dt / 2.0));
    let k3 = model.f(&add(x, k2, dt / 2.0), &u_at(t + dt / 2.0));
    let k4 = model.f(&add(x, k3, dt), &u_at(t + dt));
    std::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// How far a simulation departed from the flat states: per state, the largest |x_sim − x_flat|
/// and the largest |x_flat| (the state's scale).
#[derive(Debug, Clone, Copy)]
pub struct Departure<const NX: usize> {
    /// Largest absolute error per state.
    pub err: [f64; NX],
    /// Largest |x_flat| per state.
    pub scale: [f64; NX],
}

impl<const NX: usize> Departure<NX> {
    /// The worst error relative to its state's scale.
    pub fn worst_relative(&self) -> f64 {
        (0..NX)
            .map(|i| self.err[i] / self.scale[i].max(1e-300))
            .fold(0.0, f64::max)
    }

    /// Prints one line per state.
    pub fn print(&self, names: &[&str; NX]) {
        for (i, name) in names.iter().enumerate() {
            println!(
                "  {:>7}: abs {:.2e}, peak {:.3e}, rel {:.2e}",
                name,
                self.err[i],
                self.scale[i],
                self.err[i] / self.scale[i].max(1e-300)
            );
        }
    }
}

/// Simulates ẋ = f(x, u) with RK4 from the flat state at `knots[0]` through each interval
/// between consecutive `knots` (s) in `steps` equal steps (so that a reference that is only
/// piecewise smooth is never straddled by a step), with u(t) from `point` at the stage times, and
/// compares the state with the flat state after every step.
pub fn simulate<const NX: usize, const NU: usize>(
    model: &impl Model<NX, NU>,
    point: &dyn Fn(f64) -> Result<FlatPoint<NX, NU>, FlatError>,
    knots: &[f64],
    steps: usize,
) -> Departure<NX> {
    let u_at = |t: f64| -> [f64; NU] { point(t).expect("the reference is regular").u.into() };
    let mut x: [f64; NX] = point(knots[0]).expect("regular start").x.into();
    let mut d = Departure {
        err: [0.0; NX],
        scale: [0.0; NX],
    };
    for w in knots.windows(2) {
        // Step k runs from t_k to t_{k+1}, each computed once, so consecutive steps share their
        // end points exactly and the last lands on the knot.
        let t_at = |k: usize| w[0] + (w[1] - w[0]) * k as f64 / steps as f64;
        for k in 0..steps {
            let (t, t_next) = (t_at(k), t_at(k + 1));
            x = rk4_step(model, &u_at, x, t, t_next - t);
            let want = point(t_next).expect("regular").x;
            for i in 0..NX {
                d.err[i] = d.err[i].max((x[i] - want[i]).abs());
                d.scale[i] = d.scale[i].max(want[i].abs());
            }
        }
    }
    d
}
