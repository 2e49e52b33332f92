//! Plants that integrate the analytical model ẋ = f(x, u) (RK4 with a fixed internal step).

use crate::failure::{PlantFailure, check_finite};
use crate::plant::Plant;
use flatbed_ftc::Model;
use nalgebra::SVector;

/// The analytical model as a plant: classical 4th-order Runge–Kutta with internal steps of at
/// most `max_step_s`.
#[derive(Debug, Clone)]
pub struct AnalyticalPlant<M, const NX: usize, const NU: usize> {
    model: M,
    x: SVector<f64, NX>,
    t_s: f64,
    max_step_s: f64,
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> AnalyticalPlant<M, NX, NU> {
    /// A plant at state `x0` at t = 0, integrating with internal steps of at most `max_step_s`.
    pub fn new(model: M, x0: SVector<f64, NX>, max_step_s: f64) -> Self {
        Self {
            model,
            x: x0,
            t_s: 0.0,
            max_step_s,
        }
    }

    /// The model being integrated.
    pub fn model(&self) -> &M {
        &self.model
    }

    fn f(&self, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> SVector<f64, NX> {
        let xa: [f64; NX] = (*x).into();
        let ua: [f64; NU] = (*u).into();
        SVector::from(self.model.f(&xa, &ua))
    }
}

impl<M: Model<NX, NU> + Send + Clone, const NX: usize, const NU: usize> Plant<NX, NU>
    for AnalyticalPlant<M, NX, NU>
{
    fn step(&mut self, u: &SVector<f64, NU>, dt_s: f64) -> Result<(), PlantFailure> {
        let n = (dt_s / self.max_step_s).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        for _ in 0..n {
            let x = self.x;
            let k1 = self.f(&x, u);
            let k2 = self.f(&(x + k1 * (h / 2.0)), u);
            let k3 = self.f(&(x + k2 * (h / 2.0)), u);
            let k4 = self.f(&(x + k3 * h), u);
            self.x = x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        self.t_s += dt_s;
        check_finite(&self.model.state_names(), self.x.as_slice(), self.t_s)
    }
    fn state(&self) -> SVector<f64, NX> {
        self.x
    }
    fn time_s(&self) -> f64 {
        self.t_s
    }
}
