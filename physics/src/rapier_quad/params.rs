//! Parameters of the Rapier quadrotor: airframe, rotors, motors, drag, wind, limits.

use serde::{Deserialize, Serialize};

/// Physical parameters of the rigid-body quadrotor.
///
/// Source of the defaults: mass 0.52 kg and g = 9.81 m/s² as in the thesis' analytical model
/// (`QuadrotorParams`); inertia, thrust and drag factors in the style of the OS4 indoor quadrotor
/// figures commonly quoted from Bouabdallah & Siegwart (EPFL, 2005–2007): Ixx = Iyy ≈ 6.2e-3,
/// Izz ≈ 1.1e-2 kg·m², k = 3.13e-5 N·s², d = 7.5e-7 N·m·s²; the arm length 0.205 m, the motor
/// time constant and the speed limits are chosen to be coherent with these (hover at ≈ 202 rad/s,
/// maximum thrust ≈ 3.9 × weight), not taken from one published table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RapierQuadParams {
    /// Mass m, kg. Default 0.52 (thesis).
    pub mass_kg: f64,
    /// Principal moments of inertia (Ixx, Iyy, Izz) about the body axes through the centre of
    /// mass, kg·m². Default (6.2e-3, 6.2e-3, 1.1e-2).
    pub inertia_kg_m2: [f64; 3],
    /// Gravitational acceleration g, m/s² (world −z). Default 9.81.
    pub g_m_s2: f64,
    /// Distance l from the centre of mass to each rotor axis, m. Default 0.205.
    pub arm_length_m: f64,
    /// Thrust coefficient k: f = k·ω², N·s². Default 3.13e-5.
    pub thrust_coeff_n_s2: f64,
    /// Reaction (drag) torque coefficient d: τ = d·ω², N·m·s². Default 7.5e-7.
    pub drag_torque_coeff_n_m_s2: f64,
    /// Lowest rotor speed, rad/s. Default 0.
    pub rotor_speed_min_rad_s: f64,
    /// Highest rotor speed, rad/s. Default 400.
    pub rotor_speed_max_rad_s: f64,
    /// Whether the motors have first-order dynamics ω̇ = (ω_cmd − ω)/τ_m; when false (or
    /// τ_m = 0) the rotor speed follows its command at once. Default true.
    pub motor_lag: bool,
    /// Motor time constant τ_m, s. Default 0.03.
    pub motor_time_constant_s: f64,
    /// Half extents (x, y, z) of the frame's cuboid collider, m. Default (0.22, 0.22, 0.04).
    pub frame_half_extents_m: [f64; 3],
    /// Body drag (acts on the velocity relative to the air).
    pub drag: DragParams,
    /// Wind (only felt through [`drag`](Self::drag)).
    pub wind: WindParams,
    /// Rapier time step, s. Default 0.001 (1 kHz).
    pub physics_dt_s: f64,
    /// Solver substeps per Rapier step (`IntegrationParameters::num_solver_iterations`: each
    /// substep integrates the body over `physics_dt_s / solver_substeps`), at least 1. Default 4
    /// (Rapier's own default).
    pub solver_substeps: usize,
    /// Ground contact with a downward speed above this ends the run as a crash, m/s (positive:
    /// at 0 every touch of the ground would be a crash). Default 2.
    pub crash_speed_m_s: f64,
    /// Tilt of the body z axis from the world z axis beyond this ends the run as a flip, deg.
    /// Default 80.
    pub flip_tilt_deg: f64,
    /// Longest distance the downward range sensor sees, m. Default 40.
    pub range_max_m: f64,
    /// Whether the z measurement comes from the downward range sensor (its vertical projection)
    /// instead of the true height. Default false.
    pub height_from_range: bool,
}

impl Default for RapierQuadParams {
    fn default() -> Self {
        Self {
            mass_kg: 0.52,
            inertia_kg_m2: [6.2e-3, 6.2e-3, 1.1e-2],
            g_m_s2: 9.81,
            arm_length_m: 0.205,
            thrust_coeff_n_s2: 3.13e-5,
            drag_torque_coeff_n_m_s2: 7.5e-7,
            rotor_speed_min_rad_s: 0.0,
            rotor_speed_max_rad_s: 400.0,
            motor_lag: true,
            motor_time_constant_s: 0.03,
            frame_half_extents_m: [0.22, 0.22, 0.04],
            drag: DragParams::default(),
            wind: WindParams::default(),
            physics_dt_s: 1e-3,
            solver_substeps: 4,
            crash_speed_m_s: 2.0,
            flip_tilt_deg: 80.0,
            range_max_m: 40.0,
            height_from_range: false,
        }
    }
}

impl RapierQuadParams {
    /// Checks every parameter is one the plant can simulate: positive mass, inertia, geometry and
    /// coefficients, a rotor speed range, a physics step of at least 1 µs, at least one solver
    /// substep.
    pub fn validate(&self) -> Result<(), crate::InvalidParam> {
        super::plant::validate(self)
    }

    /// The parameters with every extra effect off (no motor lag, no drag, no wind): the plant
    /// then matches the analytical model up to integration error.
    pub fn ideal() -> Self {
        Self {
            motor_lag: false,
            drag: DragParams {
                enabled: false,
                ..DragParams::default()
            },
            wind: WindParams {
                enabled: false,
                ..WindParams::default()
            },
            ..Self::default()
        }
    }

    /// Thrust of all four rotors at equal speed that balances the weight, N.
    pub fn hover_thrust_n(&self) -> f64 {
        self.mass_kg * self.g_m_s2
    }

    /// Rotor speed at hover, rad/s.
    pub fn hover_rotor_speed_rad_s(&self) -> f64 {
        (self.hover_thrust_n() / (4.0 * self.thrust_coeff_n_s2)).sqrt()
    }

    /// The effective motor time constant, s (0 when the lag is switched off).
    pub fn effective_motor_time_constant_s(&self) -> f64 {
        if self.motor_lag {
            self.motor_time_constant_s.max(0.0)
        } else {
            0.0
        }
    }
}

/// Aerodynamic drag on the body: F = −c_lin ⊙ v_air − c_quad·|v_air|·v_air (world frame),
/// with v_air = v − v_wind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DragParams {
    /// Whether drag acts. Default false.
    pub enabled: bool,
    /// Linear drag coefficients per world axis (x, y, z), N·s/m. Default (0.1, 0.1, 0.15).
    pub linear_n_s_m: [f64; 3],
    /// Quadratic drag coefficient, N·s²/m². Default 0.02.
    pub quadratic_n_s2_m2: f64,
}

impl Default for DragParams {
    fn default() -> Self {
        Self {
            enabled: false,
            linear_n_s_m: [0.1, 0.1, 0.15],
            quadratic_n_s2_m2: 0.02,
        }
    }
}

/// Wind: a constant part plus gusts, each world axis an independent first-order Gauss–Markov
/// process ġ = −g/T + σ·√(2/T)·w (stationary standard deviation σ, started from a draw of
/// that distribution), seeded (ChaCha8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindParams {
    /// Whether wind blows. Default false.
    pub enabled: bool,
    /// Constant wind velocity (x, y, z) in the world frame, m/s. Default (0, 0, 0).
    pub mean_m_s: [f64; 3],
    /// Gust standard deviation σ per axis, m/s. Default 0.5.
    pub gust_std_m_s: f64,
    /// Gust correlation time T, s. Default 2.
    pub gust_time_constant_s: f64,
    /// Seed of the gust generator. Default 1.
    pub seed: u64,
}

impl Default for WindParams {
    fn default() -> Self {
        Self {
            enabled: false,
            mean_m_s: [0.0; 3],
            gust_std_m_s: 0.5,
            gust_time_constant_s: 2.0,
            seed: 1,
        }
    }
}
