//! The quadrotor after the thesis' change of inputs (eq. 3.28–3.29):
//!
//! ```text
//! m·ẍ = −u1·sin θ,   m·ÿ = u1·cos θ·sin φ,   m·z̈ = u1·cos θ·cos φ − m·g,
//! ψ̈ = u2,   θ̈ = u3,   φ̈ = u4
//! ```
//! States (x, y, z, ẋ, ẏ, ż, ψ, θ, φ, ψ̇, θ̇, φ̇) in m, m/s, rad, rad/s; inputs u1 (total thrust,
//! N) and the angular accelerations u2 = ψ̈, u3 = θ̈, u4 = φ̈ (rad/s²). World frame z up.
//!
//! Angle convention (what the model implies at ψ = 0): the thrust direction in the world is
//! (−sin θ, cos θ·sin φ, cos θ·cos φ), i.e. world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ): a positive
//! pitch θ tilts the thrust towards −x, a positive roll φ towards +y. The model neglects ψ's
//! effect on the translation, as the thesis does.

use crate::flat::{Model, Scalar};
use serde::{Deserialize, Serialize};

/// State indices of the quadrotor model.
pub mod idx {
    /// x position, m.
    pub const X: usize = 0;
    /// y position, m.
    pub const Y: usize = 1;
    /// z position (up), m.
    pub const Z: usize = 2;
    /// ẋ, m/s.
    pub const VX: usize = 3;
    /// ẏ, m/s.
    pub const VY: usize = 4;
    /// ż, m/s.
    pub const VZ: usize = 5;
    /// Yaw ψ, rad.
    pub const PSI: usize = 6;
    /// Pitch θ, rad.
    pub const THETA: usize = 7;
    /// Roll φ, rad.
    pub const PHI: usize = 8;
    /// ψ̇, rad/s.
    pub const DPSI: usize = 9;
    /// θ̇, rad/s.
    pub const DTHETA: usize = 10;
    /// φ̇, rad/s.
    pub const DPHI: usize = 11;
}

/// Parameters of the analytical quadrotor model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadrotorParams {
    /// Mass m, kg. Default 0.52 (thesis).
    pub mass_kg: f64,
    /// Gravitational acceleration g, m/s². Default 9.81.
    pub g_m_s2: f64,
}

impl Default for QuadrotorParams {
    fn default() -> Self {
        Self {
            mass_kg: 0.52,
            g_m_s2: 9.81,
        }
    }
}

/// The quadrotor model as a [`Model`] with 12 states and 4 inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Quadrotor(pub QuadrotorParams);

impl Model<12, 4> for Quadrotor {
    fn state_names(&self) -> [&'static str; 12] {
        [
            "x", "y", "z", "vx", "vy", "vz", "psi", "theta", "phi", "dpsi", "dtheta", "dphi",
        ]
    }
    fn input_names(&self) -> [&'static str; 4] {
        ["u1", "u2", "u3", "u4"]
    }
    fn state_units(&self) -> [&'static str; 12] {
        [
            "m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad", "rad/s", "rad/s", "rad/s",
        ]
    }
    fn input_units(&self) -> [&'static str; 4] {
        ["N", "rad/s^2", "rad/s^2", "rad/s^2"]
    }
    fn f<T: Scalar>(&self, x: &[T; 12], u: &[T; 4]) -> [T; 12] {
        let QuadrotorParams {
            mass_kg: m,
            g_m_s2: g,
        } = self.0;
        let (th, ph) = (x[idx::THETA], x[idx::PHI]);
        let a = u[0] / m;
        [
            x[idx::VX],
            x[idx::VY],
            x[idx::VZ],
            -a * th.sin(),
            a * th.cos() * ph.sin(),
            a * th.cos() * ph.cos() - g,
            x[idx::DPSI],
            x[idx::DTHETA],
            x[idx::DPHI],
            u[1],
            u[2],
            u[3],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_thrust_equals_weight() {
        let q = Quadrotor::default();
        let mut x = [0.0; 12];
        x[idx::Z] = 1.0;
        let dx: [f64; 12] = q.f(&x, &[0.52 * 9.81, 0.0, 0.0, 0.0]);
        assert!(dx.iter().all(|d: &f64| d.abs() < 1e-15), "{dx:?}");
    }
}
