//! How a system is drawn, described once as plain data ([`SceneSpec`]) in the run header; the
//! wgpu pictures (`trajectory.png`, frames) and the Foxglove scene in `run.mcap` are both built
//! from it and the recorded states.

use flatbed_render::glam::DQuat;
use serde::{Deserialize, Serialize};

/// Where a coordinate of the drawn body comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coord {
    /// State `k`, in metres.
    State(usize),
    /// A constant, m.
    Fixed(f64),
}

/// How the drawn body's attitude follows the states (world frame: x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Attitude {
    /// Z-Y-X Euler angles from states (ψ about z, then θ about y, then φ about x), rad.
    EulerZyx {
        /// Yaw state.
        psi: usize,
        /// Pitch state.
        theta: usize,
        /// Roll state.
        phi: usize,
    },
    /// A heading about the world z axis from a state (a car on the ground), rad.
    Yaw(usize),
    /// A tilt about the world x axis from a state, positive towards −y (a vehicle moving in the
    /// vertical y–z plane of the picture, e.g. the planar ducted fan), rad.
    Roll(usize),
}

/// The body a vehicle scene draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Body {
    /// A quadrotor (four arms and rotors).
    Quadrotor,
    /// A car-like ground vehicle.
    Car,
    /// A planar ducted fan.
    DuctedFan,
}

/// The scene of a system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SceneSpec {
    /// Nothing to draw in 3D (charts only).
    #[default]
    None,
    /// A vehicle moving in space: its paths (reference and actual) and the body at the end.
    Vehicle {
        /// What to draw.
        body: Body,
        /// World x, y, z of the body.
        position: [Coord; 3],
        /// How its attitude follows the states.
        attitude: Attitude,
        /// Body size, m (scales the drawn model).
        size_m: f64,
    },
    /// The three-tank process: vessels with water columns, pipes and pumps.
    Tanks {
        /// States holding the levels of tanks 1, 2, 3, m.
        levels: [usize; 3],
        /// Inputs holding the pump flows of pumps 1, 2, m³/s.
        pumps: [usize; 2],
        /// Tank height, m.
        height_m: f64,
    },
}

/// `world_from_body` of Z-Y-X Euler angles as the quadrotor model defines them (rad):
/// Rz(ψ)·Rx(−φ)·Ry(−θ) in the world frame (x forward, y left, z up).
pub fn world_from_body(psi: f64, theta: f64, phi: f64) -> DQuat {
    DQuat::from_rotation_z(psi) * DQuat::from_rotation_x(-phi) * DQuat::from_rotation_y(-theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_attitude_is_identity_and_yaw_turns_about_world_z() {
        let q = world_from_body(0.0, 0.0, 0.0);
        assert!((q.w - 1.0).abs() < 1e-15);
        let q = world_from_body(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let nose = q * flatbed_render::glam::DVec3::X;
        assert!((nose - flatbed_render::glam::DVec3::Y).length() < 1e-12);
    }
}
