//! The quadrotor's disturbance channels (forces and torques as unknown inputs) and its candidate
//! sensor (an accelerometer), for `flatbed isolability`.

use super::*;

/// The quadrotor's disturbance channels and candidate sensor.
///
/// Channels: a force F = (F_x, F_y, F_z) on the vehicle, N, in the world frame (wind, a
/// tether), entering m·p̈ beside the thrust; and a torque τ = (τ_x, τ_y, τ_z), N·m, in the body
/// frame (a gust's moment, an offset centre of mass), entering the angular accelerations as
/// Δη̈ = (I·W_η)⁻¹·τ with the Rapier vehicle's inertia I at level attitude (W_η at θ = φ = 0, as
/// [`rotor_loss_equivalent`] maps torques; the model's inputs are η̈, it has no inertia of its
/// own).
///
/// Candidate sensor: an accelerometer at the centre of mass, reading the specific force in the
/// body frame, f_b = R₀ᵀ·(p̈ + g·e_z) (= (u1·R₀·e_z + F)/m expressed in the body), m/s², with
/// R₀ = Rx(−φ)·Ry(−θ) the model's attitude with ψ neglected, as in its translation (eq. 3.29).
/// Its residual turns the flat estimate's p̈ (which the outputs' jet gives, wind included) by
/// the measured attitude: a steady force leaves it at zero, an attitude-sensor bias does not.
pub(super) struct QuadDisturbances {
    /// Mass m, kg.
    mass_kg: f64,
    /// Gravitational acceleration g, m/s².
    g_m_s2: f64,
    /// (ψ̈, θ̈, φ̈) per unit body torque (τ_x, τ_y, τ_z), rad/s² per N·m.
    eta_per_torque: nalgebra::Matrix3<f64>,
}

impl QuadDisturbances {
    pub(super) fn new(cfg: &QuadrotorConfig) -> Self {
        let params = RapierQuadParams {
            mass_kg: cfg.model.mass_kg,
            g_m_s2: cfg.model.g_m_s2,
            ..cfg.rapier.clone()
        };
        let mixer = flatbed_physics::rapier_quad::Mixer::new(&params);
        let zero = nalgebra::Vector3::zeros();
        // Columns: the body torque of a unit ψ̈, θ̈, φ̈ at rest, level.
        let torque_per_eta = nalgebra::Matrix3::from_columns(
            &[0, 1, 2].map(|j| mixer.body_torque(0.0, 0.0, &zero, &nalgebra::Vector3::ith(j, 1.0))),
        );
        // The validated inertia is positive, so the matrix is invertible; a singular one
        // leaves the torque channels without effect rather than failing the description.
        let eta_per_torque = torque_per_eta
            .try_inverse()
            .unwrap_or_else(nalgebra::Matrix3::zeros);
        Self {
            mass_kg: cfg.model.mass_kg,
            g_m_s2: cfg.model.g_m_s2,
            eta_per_torque,
        }
    }
}

impl UnknownInputs<12, 4> for QuadDisturbances {
    fn channels(&self) -> Vec<DisturbanceChannel> {
        let channel =
            |name: &str, unit: &str, frame: &str, about: &str, scale: f64| DisturbanceChannel {
                name: name.to_string(),
                unit: unit.to_string(),
                frame: frame.to_string(),
                about: about.to_string(),
                scale,
            };
        vec![
            channel(
                "force_x",
                "N",
                "world",
                "horizontal force (wind) along x",
                0.1,
            ),
            channel(
                "force_y",
                "N",
                "world",
                "horizontal force (wind) along y",
                0.1,
            ),
            channel(
                "force_z",
                "N",
                "world",
                "vertical force (updraft, payload)",
                0.1,
            ),
            channel(
                "torque_x",
                "N·m",
                "body",
                "torque about the body x axis",
                0.01,
            ),
            channel(
                "torque_y",
                "N·m",
                "body",
                "torque about the body y axis",
                0.01,
            ),
            channel(
                "torque_z",
                "N·m",
                "body",
                "torque about the body z axis",
                0.01,
            ),
        ]
    }

    fn rate(
        &self,
        x: &[TimeSeries; 12],
        _u: &[TimeSeries; 4],
        d: &[TimeSeries],
    ) -> [TimeSeries; 12] {
        let zero = x[0] * 0.0;
        let mut r = [zero; 12];
        for (axis, v) in [idx::VX, idx::VY, idx::VZ].into_iter().enumerate() {
            r[v] = d[axis] / self.mass_kg;
        }
        for (row, a) in [idx::DPSI, idx::DTHETA, idx::DPHI].into_iter().enumerate() {
            r[a] = (0..3).fold(zero, |acc, j| {
                acc + d[3 + j] * self.eta_per_torque[(row, j)]
            });
        }
        r
    }

    fn candidate_sensors(&self) -> Vec<CandidateSensor> {
        vec![CandidateSensor {
            name: "accelerometer".to_string(),
            outputs: vec!["ax".into(), "ay".into(), "az".into()],
            units: vec!["m/s^2".into(); 3],
            about: "specific force at the centre of mass, body frame".to_string(),
        }]
    }

    fn measure(&self, _sensor: usize, x: &[f64; 12], x_dot: &[f64; 12], _u: &[f64; 4]) -> Vec<f64> {
        use nalgebra::{Rotation3, Vector3};
        // R₀ᵀ = Ry(θ)·Rx(φ).
        let body_from_world = Rotation3::from_axis_angle(&Vector3::y_axis(), x[idx::THETA])
            * Rotation3::from_axis_angle(&Vector3::x_axis(), x[idx::PHI]);
        let g = Vector3::new(0.0, 0.0, self.g_m_s2);
        let p_ddot = Vector3::new(x_dot[idx::VX], x_dot[idx::VY], x_dot[idx::VZ]);
        let f = body_from_world * (p_ddot + g);
        vec![f.x, f.y, f.z]
    }
}
