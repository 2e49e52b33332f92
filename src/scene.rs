//! How a system is drawn, described once as plain data ([`SceneSpec`]) in the run header; the
//! wgpu pictures (`trajectory.png`, frames) and the Foxglove scene in `run.mcap` are both built
//! from it and the recorded states.

use flatbed_ftc::{FaultHypothesis, FaultSite};
use flatbed_render::TankComponent;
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

/// A pump of a [`Vessels`] scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PumpSpec {
    /// Input holding its flow, m³/s.
    pub input: usize,
    /// The vessel it feeds (index into [`Vessels::levels`]).
    pub feeds: usize,
}

/// A row of vessels with water columns: neighbours joined by a pipe near the floor, the last
/// with the outlet, pumps lifting water from a reservoir into the vessels they feed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "VesselsFile")]
pub struct Vessels {
    /// States holding the vessels' levels (m above the floor), left to right. The vessels are
    /// numbered in the order of these states ("tank 1" reads the lowest state index).
    pub levels: Vec<usize>,
    /// The pumps.
    pub pumps: Vec<PumpSpec>,
    /// Vessel height, m.
    pub height_m: f64,
}

/// A [`Vessels`] scene as written in run headers, now or before any number of vessels.
#[derive(Deserialize)]
#[serde(untagged)]
enum VesselsFile {
    Row {
        levels: Vec<usize>,
        pumps: Vec<PumpSpec>,
        height_m: f64,
    },
    /// The three-tank process as headers wrote it before: the level states of tanks 1, 2, 3
    /// and the flow inputs of pumps 1, 2 (into tanks 1, 2); tank 3 sits in the middle.
    ThreeTank {
        levels: [usize; 3],
        pumps: [usize; 2],
        height_m: f64,
    },
}

impl From<VesselsFile> for Vessels {
    fn from(f: VesselsFile) -> Self {
        match f {
            VesselsFile::Row {
                levels,
                pumps,
                height_m,
            } => Self {
                levels,
                pumps,
                height_m,
            },
            VesselsFile::ThreeTank {
                levels: [l1, l2, l3],
                pumps: [p1, p2],
                height_m,
            } => Self::three_tank([l1, l2, l3], [p1, p2], height_m),
        }
    }
}

impl Vessels {
    /// Vessels whose levels (m) are the states `levels`, left to right, with pumps given as
    /// (flow input (m³/s), vessel it feeds (index into `levels`)), `height_m` tall.
    pub fn new(levels: Vec<usize>, pumps: &[(usize, usize)], height_m: f64) -> Self {
        Self {
            levels,
            pumps: pumps
                .iter()
                .map(|&(input, feeds)| PumpSpec { input, feeds })
                .collect(),
            height_m,
        }
    }

    /// The three-tank process: the level states of tanks 1, 2, 3 (m), the flow inputs of pumps
    /// 1 and 2 (m³/s, into tanks 1 and 2) and the tank height (m); left to right the tanks are
    /// 1, 3, 2.
    pub fn three_tank(levels: [usize; 3], pumps: [usize; 2], height_m: f64) -> Self {
        let [l1, l2, l3] = levels;
        Self::new(vec![l1, l3, l2], &[(pumps[0], 0), (pumps[1], 2)], height_m)
    }

    /// The vessels' numbers (1, 2, …), left to right: their places in the order of their
    /// level states.
    pub fn numbers(&self) -> Vec<usize> {
        self.levels
            .iter()
            .map(|&k| 1 + self.levels.iter().filter(|&&o| o < k).count())
            .collect()
    }

    /// The vessel (index into [`levels`](Self::levels)) a component belongs to (a pump: the
    /// vessel it feeds).
    pub fn vessel_of(&self, c: TankComponent) -> Option<usize> {
        match c {
            TankComponent::LevelSensor(i) | TankComponent::Tank(i) => Some(i),
            TankComponent::Pump(j) => self.pumps.get(j).map(|p| p.feeds),
        }
    }
}

/// The values a column of the generic view ([`SceneSpec::Columns`]) is drawn against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnRange {
    lo: f64,
    hi: f64,
}

impl Default for ColumnRange {
    fn default() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
}

impl ColumnRange {
    /// The range of the finite values among `values`.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut r = Self::default();
        for v in values {
            r.include(v);
        }
        r
    }

    /// Widens the range to hold `v` (non-finite values are ignored).
    pub fn include(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    /// The drawn span (bottom, top of a column), in the values' unit: the values' range
    /// widened by a tenth of it on each side; around a single value ±10 % of it (at least
    /// ±1e-6); (0, 1) without values.
    pub fn span(&self) -> (f64, f64) {
        if self.lo > self.hi {
            return (0.0, 1.0);
        }
        let pad = if self.hi > self.lo {
            0.1 * (self.hi - self.lo)
        } else {
            (0.1 * self.lo.abs()).max(1e-6)
        };
        (self.lo - pad, self.hi + pad)
    }

    /// Where `v` sits in the [`span`](Self::span), 0 (bottom) to 1 (top), clamped; NaN for a
    /// non-finite value.
    pub fn fraction(&self, v: f64) -> f64 {
        if !v.is_finite() {
            return f64::NAN;
        }
        let (lo, hi) = self.span();
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    }
}

/// The states the generic view draws as columns (and `states.png` charts): those whose
/// sensors the fault `hypotheses` name, in state order; every one of the `n_states` when none
/// does.
pub fn monitored_states(hypotheses: &[FaultHypothesis], n_states: usize) -> Vec<usize> {
    let mut monitored: Vec<usize> = hypotheses
        .iter()
        .filter_map(|f| match f.site {
            FaultSite::Sensor(k) if k < n_states => Some(k),
            _ => None,
        })
        .collect();
    monitored.sort_unstable();
    monitored.dedup();
    if monitored.is_empty() {
        return (0..n_states).collect();
    }
    monitored
}

/// The scene of a system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SceneSpec {
    /// No body of its own (the default; headers before it wrote `none`): each
    /// [monitored state](monitored_states) drawn as a column filled to the true value's place
    /// in the [range](ColumnRange) its true and reference values span (over the whole run in
    /// the pictures, so far in the Foxglove scene), with the reference as a ring.
    #[default]
    #[serde(alias = "none")]
    Columns,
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
    /// Vessels with water columns, pipes and pumps (the three-tank process, a cascade, …).
    Tanks(Vessels),
}

impl SceneSpec {
    /// The parts that the hypotheses set in `mask` name (bit f: hypothesis f), in a run
    /// with `n_states` states: in a vessels scene the level sensor of an isolated sensor
    /// fault and the pump of an isolated actuator fault; in the columns view the column of an
    /// isolated sensor fault's state ([`TankComponent::Tank`], index in
    /// [`monitored_states`]). Empty for vehicles and for plant targets.
    pub fn isolated_parts(
        &self,
        hypotheses: &[FaultHypothesis],
        n_states: usize,
        mask: u64,
    ) -> Vec<TankComponent> {
        let columns = match self {
            Self::Columns => monitored_states(hypotheses, n_states),
            Self::Vehicle { .. } => return Vec::new(),
            Self::Tanks(_) => Vec::new(),
        };
        hypotheses
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .filter_map(|(_, h)| match (self, h.site) {
                (Self::Tanks(v), FaultSite::Sensor(k)) => v
                    .levels
                    .iter()
                    .position(|&l| l == k)
                    .map(TankComponent::LevelSensor),
                (Self::Tanks(v), FaultSite::Actuator(l)) => v
                    .pumps
                    .iter()
                    .position(|p| p.input == l)
                    .map(TankComponent::Pump),
                (Self::Columns, FaultSite::Sensor(k)) => columns
                    .iter()
                    .position(|&c| c == k)
                    .map(TankComponent::Tank),
                _ => None,
            })
            .collect()
    }

    /// Checks that every state and input the scene reads exists in a run with `states` states
    /// and `inputs` inputs (a header loaded from a file may not match), naming the first that
    /// does not.
    pub fn check_indices(&self, states: usize, inputs: usize) -> Result<(), String> {
        let (xs, us): (Vec<usize>, Vec<usize>) = match self {
            Self::Columns => (Vec::new(), Vec::new()),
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
            Self::Tanks(v) => {
                if let Some(p) = v.pumps.iter().find(|p| p.feeds >= v.levels.len()) {
                    return Err(format!(
                        "a pump feeds vessel {}, but the scene has {} vessels",
                        p.feeds,
                        v.levels.len()
                    ));
                }
                (v.levels.clone(), v.pumps.iter().map(|p| p.input).collect())
            }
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
    fn an_isolation_names_the_level_sensor_pump_or_column_of_its_hypotheses_and_nothing_else() {
        let hyp = |label: &str, site| FaultHypothesis {
            label: label.into(),
            site,
        };
        // Tank 3's level is state 2 (the middle vessel), pump 2 is input 1.
        let scene = SceneSpec::Tanks(Vessels::three_tank([0, 1, 2], [0, 1], 0.62));
        let hyps = [
            hyp("Fx3", FaultSite::Sensor(2)),
            hyp("Fu2", FaultSite::Actuator(1)),
            hyp("Fr1", FaultSite::Plant(0)),
        ];
        assert_eq!(
            scene.isolated_parts(&hyps, 3, 0b111),
            [TankComponent::LevelSensor(1), TankComponent::Pump(1)]
        );
        assert!(scene.isolated_parts(&hyps, 3, 0).is_empty());
        // A pump is highlighted in Foxglove as the tank it feeds: tank 2, the right one.
        let SceneSpec::Tanks(v) = &scene else {
            unreachable!()
        };
        assert_eq!(v.vessel_of(TankComponent::Pump(1)), Some(2));
        assert_eq!(v.numbers(), [1, 3, 2]);
        // The columns view draws the monitored state 2 alone, and highlights it.
        assert_eq!(monitored_states(&hyps, 3), [2]);
        assert_eq!(
            SceneSpec::Columns.isolated_parts(&hyps, 3, 0b011),
            [TankComponent::Tank(0)]
        );
    }

    #[test]
    fn headers_written_before_any_number_of_vessels_load_as_the_same_three_tank_row() {
        let old = r#"{"kind":"tanks","levels":[0,1,2],"pumps":[0,1],"height_m":0.62}"#;
        let scene: SceneSpec = serde_json::from_str(old).expect("old header loads");
        let want = SceneSpec::Tanks(Vessels::three_tank([0, 1, 2], [0, 1], 0.62));
        assert_eq!(scene, want);
        let json = serde_json::to_string(&want).expect("serialises");
        assert_eq!(
            json,
            r#"{"kind":"tanks","levels":[0,2,1],"pumps":[{"input":0,"feeds":0},{"input":1,"feeds":2}],"height_m":0.62}"#
        );
        assert_eq!(
            serde_json::from_str::<SceneSpec>(&json).expect("loads"),
            want
        );
        let none: SceneSpec = serde_json::from_str(r#"{"kind":"none"}"#).expect("old none");
        assert_eq!(none, SceneSpec::Columns);
    }

    #[test]
    fn a_column_range_spans_its_values_with_a_margin() {
        let r = ColumnRange::of([1.0, 3.0, f64::NAN]);
        assert_eq!(r.span(), (0.8, 3.2));
        assert!((r.fraction(2.0) - 0.5).abs() < 1e-12);
        assert_eq!(r.fraction(10.0), 1.0);
        assert!(r.fraction(f64::INFINITY).is_nan());
        assert_eq!(ColumnRange::of([2.0]).span(), (1.8, 2.2));
        assert_eq!(ColumnRange::default().span(), (0.0, 1.0));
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
