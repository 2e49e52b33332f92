//! How a system is drawn, described once as plain data ([`SceneSpec`]) in the run header; the
//! wgpu pictures (`trajectory.png`, frames) and the Foxglove scene in `run.mcap` are both built
//! from it and the recorded states.

use flatbed_ftc::{FaultHypothesis, FaultSite};
use flatbed_render::glam::DQuat;
use flatbed_render::{PumpId, TankComponent, TankId};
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

impl Coord {
    /// The coordinate (m) in a state vector read through `state` (index → value).
    pub fn value(&self, state: impl Fn(usize) -> f64) -> f64 {
        match *self {
            Self::State(k) => state(k),
            Self::Fixed(v) => v,
        }
    }
}

/// How the drawn body's attitude follows the states (world frame: x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Attitude {
    /// Euler angles ψ, θ, φ from states, rad, in the thesis' quadrotor convention
    /// world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ): at ψ = 0 the body z axis (thrust) is
    /// (−sin θ, cos θ·sin φ, cos θ·cos φ).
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

impl Attitude {
    /// The states the attitude reads.
    pub fn states(&self) -> Vec<usize> {
        match *self {
            Self::EulerZyx { psi, theta, phi } => vec![psi, theta, phi],
            Self::Yaw(k) | Self::Roll(k) => vec![k],
        }
    }

    /// world_from_body (body x forward, y left, z up) in a state vector read through `state`
    /// (index → value, rad): Rz(ψ)·Rx(−φ)·Ry(−θ), Rz(ψ) or Rx(θ) (a positive roll turns the
    /// body z axis towards −y).
    pub fn world_from_body(&self, state: impl Fn(usize) -> f64) -> DQuat {
        match *self {
            Self::EulerZyx { psi, theta, phi } => {
                DQuat::from_rotation_z(state(psi))
                    * DQuat::from_rotation_x(-state(phi))
                    * DQuat::from_rotation_y(-state(theta))
            }
            Self::Yaw(k) => DQuat::from_rotation_z(state(k)),
            Self::Roll(k) => DQuat::from_rotation_x(state(k)),
        }
    }
}

/// The body a vehicle scene draws, and what its `size_m` measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Body {
    /// A quadrotor (four arms and rotors) whose position is its centre of mass; `size_m` is
    /// the distance between opposite rotor axes (twice the arm).
    Quadrotor,
    /// A car-like ground vehicle whose position is the middle of the rear axle on the
    /// ground; `size_m` is the wheelbase.
    Car,
    /// A planar ducted fan whose position is its centre of mass; `size_m` is the distance
    /// between its two duct axes (thrust along body z, the ducts along body y).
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
        /// Body size, m (scales the drawn model; what it measures depends on the [`Body`]).
        size_m: f64,
        /// Input holding the angle of the front wheels from the body x axis, about body z
        /// (positive: turning left), rad (a car's steering; drawn from the applied input), or
        /// `None`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        steering: Option<usize>,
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

impl SceneSpec {
    /// The parts of a tank scene that the hypotheses set in `mask` name (bit f: hypothesis f):
    /// the level sensor of an isolated sensor fault, the pump of an isolated actuator fault.
    /// Empty for other scenes and for plant targets.
    pub fn isolated_tank_parts(
        &self,
        hypotheses: &[FaultHypothesis],
        mask: u64,
    ) -> Vec<TankComponent> {
        let SceneSpec::Tanks { levels, pumps, .. } = self else {
            return Vec::new();
        };
        hypotheses
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .filter_map(|(_, h)| match h.site {
                FaultSite::Sensor(k) => levels
                    .iter()
                    .position(|&l| l == k)
                    .map(|i| TankComponent::LevelSensor(TankId::ALL[i])),
                FaultSite::Actuator(l) => pumps
                    .iter()
                    .position(|&p| p == l)
                    .map(|i| TankComponent::Pump([PumpId::P1, PumpId::P2][i])),
                FaultSite::Plant(_) => None,
            })
            .collect()
    }

    /// Checks that every state and input the scene reads exists in a run with `states` states
    /// and `inputs` inputs (a header loaded from a file may not match), naming the first that
    /// does not.
    pub fn check_indices(&self, states: usize, inputs: usize) -> Result<(), String> {
        let (xs, us): (Vec<usize>, Vec<usize>) = match self {
            Self::None => (Vec::new(), Vec::new()),
            Self::Vehicle {
                position,
                attitude,
                steering,
                ..
            } => {
                let mut xs: Vec<usize> = position
                    .iter()
                    .filter_map(|c| match c {
                        Coord::State(k) => Some(*k),
                        Coord::Fixed(_) => None,
                    })
                    .collect();
                xs.extend(attitude.states());
                (xs, steering.iter().copied().collect())
            }
            Self::Tanks { levels, pumps, .. } => (levels.to_vec(), pumps.to_vec()),
        };
        if let Some(k) = xs.iter().find(|&&k| k >= states) {
            return Err(format!(
                "the scene reads state {k}, but the run has {states} states"
            ));
        }
        if let Some(k) = us.iter().find(|&&k| k >= inputs) {
            return Err(format!(
                "the scene reads input {k}, but the run has {inputs} inputs"
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_isolation_names_the_level_sensor_or_pump_of_its_hypotheses_and_nothing_else() {
        let hyp = |label: &str, site| FaultHypothesis {
            label: label.into(),
            site,
        };
        // Tank 3's level is state 2, pump 2 is input 1.
        let scene = SceneSpec::Tanks {
            levels: [0, 1, 2],
            pumps: [0, 1],
            height_m: 0.62,
        };
        let hyps = [
            hyp("Fx3", FaultSite::Sensor(2)),
            hyp("Fu2", FaultSite::Actuator(1)),
            hyp("Fr1", FaultSite::Plant(0)),
        ];
        assert_eq!(
            scene.isolated_tank_parts(&hyps, 0b111),
            [
                TankComponent::LevelSensor(TankId::T3),
                TankComponent::Pump(PumpId::P2)
            ]
        );
        assert!(scene.isolated_tank_parts(&hyps, 0).is_empty());
        assert!(SceneSpec::None.isolated_tank_parts(&hyps, 0b11).is_empty());
        // A pump is highlighted in Foxglove as the tank it feeds.
        assert_eq!(TankComponent::Pump(PumpId::P2).tank(), TankId::T2);
    }

    #[test]
    fn a_roll_tilts_the_body_z_axis_towards_minus_y_and_a_yaw_turns_x_towards_y() {
        let a = 0.3f64;
        let z = Attitude::Roll(0).world_from_body(|_| a) * flatbed_render::glam::DVec3::Z;
        assert!((z - flatbed_render::glam::DVec3::new(0.0, -a.sin(), a.cos())).length() < 1e-12);
        let x = Attitude::Yaw(0).world_from_body(|_| a) * flatbed_render::glam::DVec3::X;
        assert!((x - flatbed_render::glam::DVec3::new(a.cos(), a.sin(), 0.0)).length() < 1e-12);
        // The quadrotor convention: thrust (−sin θ, cos θ·sin φ, cos θ·cos φ) at ψ = 0.
        let (theta, phi) = (0.2f64, -0.4f64);
        let e = Attitude::EulerZyx {
            psi: 0,
            theta: 1,
            phi: 2,
        };
        let z = e.world_from_body(|k| [0.0, theta, phi][k]) * flatbed_render::glam::DVec3::Z;
        let want = flatbed_render::glam::DVec3::new(
            -theta.sin(),
            theta.cos() * phi.sin(),
            theta.cos() * phi.cos(),
        );
        assert!((z - want).length() < 1e-12, "{z} vs {want}");
    }

    #[test]
    fn indices_beyond_the_run_are_named() {
        let s = SceneSpec::Vehicle {
            body: Body::Car,
            position: [Coord::State(0), Coord::State(1), Coord::Fixed(0.0)],
            attitude: Attitude::Yaw(2),
            size_m: 2.5,
            steering: Some(1),
        };
        assert_eq!(s.check_indices(3, 2), Ok(()));
        assert!(
            s.check_indices(2, 2)
                .expect_err("state 2 is out of range")
                .contains("state 2")
        );
        assert!(
            s.check_indices(3, 1)
                .expect_err("input 1 is out of range")
                .contains("input 1")
        );
    }
}
