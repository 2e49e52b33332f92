//! The planar ducted fan (thesis Example 1.2): states x, y (m, centre of mass in the vertical
//! plane, x horizontal, y up), θ (rad, fan axis from the vertical, positive tilting the thrust
//! towards −x) and their rates; inputs f1 (N, the force perpendicular to the fan axis, applied at
//! r below the centre of mass) and f2 (N, the thrust along the axis); one flat-output set
//! z_α = (x − ε_x·sin θ, y + ε_y·cos θ), ε = J/(m·r); the analytical plant (RK4). Everything the
//! testbed needs to know about the fan is in this file.
//!
//! # Equations and parameters (see [`flatbed_ftc::models::ducted_fan`])
//! The thesis prints the model in a first-order form (eq. 1.4, m_x·ẋ = …), which cannot be right
//! (forces give accelerations) and whose flat outputs and θ (eq. 1.5–1.7) are those of the
//! second-order PVTOL model of the Caltech ducted fan, used here:
//!
//! ```text
//! m_x·ẍ = f1·cos θ − f2·sin θ,   m_y·ÿ = f1·sin θ + f2·cos θ − m_g·g,   J·θ̈ = r·f1
//! ```
//! with the thesis' u1 = f1 and u2 = f2 − m_g·g. The sign of ε in z2 is + (the thesis prints −):
//! only with + does the f1 term cancel in z̈2, so that z is flat. Parameters: python-control's
//! `examples/pvtol.py` and Åström & Murray, *Feedback Systems* (m = 4 kg, J = 0.0475 kg·m²,
//! r = 0.25 m, g = 9.8 m/s²; their damping c = 0.05 N·s/m is left out: the system is flat only
//! without it), m_x = m_y = m_g = m. At hover z = (x, y + ε_y), ε_y ≈ 4.75 cm.
//!
//! # Reference and controller
//! Rest-to-rest polynomials of z between two hover points ([`FanTrajectory`], built-in: 1 m
//! sideways and 1 m up in 6 s, 7th order so the jerk and snap the map needs are continuous); the
//! reference is the set's reverse map along them. One LQR at hover at the final point with
//! integral action on x and y.
//!
//! # FDI
//! The one set reads x, y and θ, so by the thesis' rule it gives input residuals only: r1u (f1)
//! and r2u (f2). Every sensor fault on x, y or θ enters both through z, so the three sensor
//! faults share one signature: they are detected, not isolated from each other; the actuator
//! faults have one residual each and are isolated. No set without a sensor exists, so there is
//! no reconfiguration.
//!
//! Scenario section `[ducted_fan]` ([`DuctedFanConfig`]).

use super::check_weights;
use super::plans::{DesignStage, SignatureExperiment, ThesisPlan};
use super::{FidelityInfo, FlatSystem, MismatchKey, SystemBox, Typed, check_plant_step};
use crate::closed_loop::StateCheck;
use crate::design::DesignOptions;
use crate::scenario::{FaultSection, FieldError, KeyRange, Scenario, check_ranges};
use crate::scene::{Attitude, Body, Coord, SceneSpec};
use anyhow::{Result, anyhow, bail};
use flatbed_ftc::analysis::{Candidate, SetOutputs};
use flatbed_ftc::models::ducted_fan::{DuctedFan, DuctedFanFlatSet, DuctedFanParams, idx};
use flatbed_ftc::{FlatPoint, FlatSet, LqrController, LqrWeights, Polynomial, ReconfigMethod};
use flatbed_physics::{AnalyticalPlant, FaultKind, Plant, PlantFailure};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// The ducted fan's section of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DuctedFanConfig {
    /// Model parameters the FTC layer and controller are designed with.
    #[serde(default)]
    pub model: DuctedFanParams,
    /// Relative deviations of the simulated fan from the model. Default none.
    #[serde(default)]
    pub plant_mismatch: FanMismatch,
    /// The rest-to-rest move between two hover points.
    pub trajectory: FanTrajectory,
    /// LQR weights (states x, y, θ, ẋ, ẏ, θ̇; integrators on x, y; inputs f1, f2).
    pub controller: LqrWeights,
    /// Actuator limits.
    pub limits: FanLimits,
    /// Sensor and input noise.
    pub noise: FanNoise,
    /// Maximum internal RK4 step of the analytical plant, s. Default 0.001.
    #[serde(default = "default_fan_step")]
    pub plant_step_s: f64,
}

fn default_fan_step() -> f64 {
    0.001
}

/// Relative deviations of the simulated fan's parameters from the model's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct FanMismatch {
    /// Relative change of the masses m_x, m_y and m_g together (0.1: 10 % heavier).
    pub mass: f64,
    /// Relative change of the moment of inertia J.
    pub inertia: f64,
}

/// Rest-to-rest move of the centre of mass between two hover points; the flat outputs' plan is
/// z1 = x and z2 = y + ε_y at both ends (θ = 0 at hover).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FanTrajectory {
    /// Start of the move, s.
    pub start_s: f64,
    /// Its duration, s.
    pub duration_s: f64,
    /// Polynomial order: 7 or 9 (the reverse map reads the 4th derivative, which a 5th-order
    /// rest-to-rest plan makes jump at both ends).
    pub order: usize,
    /// Initial and final x, m.
    pub x_m: [f64; 2],
    /// Initial and final height y, m.
    pub y_m: [f64; 2],
}

/// Actuator limits of the fan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FanLimits {
    /// Largest |f1|, N.
    pub side_force_max_n: f64,
    /// Largest thrust f2, N (the smallest is 0: the fan only pushes).
    pub thrust_max_n: f64,
}

/// White noise on the fan's measurements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FanNoise {
    /// Position sensors (x, y), m.
    pub position_sigma_m: f64,
    /// Angle sensor θ, rad.
    pub angle_sigma_rad: f64,
    /// Velocity sensors (ẋ, ẏ), m/s.
    pub velocity_sigma_m_s: f64,
    /// Angular rate sensor θ̇, rad/s.
    pub rate_sigma_rad_s: f64,
    /// Measured forces f1, f2, N.
    pub force_sigma_n: f64,
}

/// The planar ducted fan as a [`FlatSystem`]: 6 states, 2 inputs, jets up to the 4th derivative,
/// estimators with a 4th-order low-pass filter, integrators on x and y.
#[derive(Debug, Clone, Copy, Default)]
pub struct DuctedFanSystem;

/// The registry entry.
pub fn system() -> SystemBox {
    Typed::<DuctedFanSystem, 6, 2, 5, 9, 2>::boxed(DuctedFanSystem)
}

/// The fault of each experiment row, additive steps: +0.1 m on x or y, +0.1 rad (5.7°) on θ,
/// +0.5 N on f1 (a quarter of the built-in side-force limit's tenth), and a thrust loss of 20 % of
/// the weight on f2 (as the thesis sizes the quadrotor's thrust fault).
fn thesis_fault_at(cfg: &DuctedFanConfig, target: &str, onset_s: f64) -> Result<FaultSection> {
    let amplitude = match target {
        "x" | "y" => 0.1,
        "theta" => 0.1,
        "f1" => 0.5,
        "f2" => -0.2 * cfg.model.weight_n(),
        other => bail!("no thesis fault on `{other}`"),
    };
    Ok(FaultSection::step(
        target,
        FaultKind::Additive,
        amplitude,
        onset_s,
    ))
}

impl FlatSystem<6, 2, 5, 9, 2> for DuctedFanSystem {
    type Config = DuctedFanConfig;
    type Model = DuctedFan;

    fn id(&self) -> &'static str {
        "ducted-fan"
    }

    fn title(&self) -> &'static str {
        "Planar ducted fan (thesis Ex. 1.2, PVTOL model): position and angle in a vertical plane; side force and thrust"
    }

    fn builtin_scenario(&self) -> &'static str {
        include_str!("../../assets/scenarios/ducted-fan.toml")
    }

    fn model(&self, cfg: &DuctedFanConfig) -> DuctedFan {
        DuctedFan(cfg.model)
    }

    fn check(&self, cfg: &DuctedFanConfig, sc: &Scenario) -> Result<(), FieldError> {
        check_ranges(&RANGES, cfg)?;
        let m = &cfg.model;
        let t = &cfg.trajectory;
        if ![7, 9].contains(&t.order) {
            return Err(FieldError::new(
                "trajectory.order",
                format!(
                    "must be 7 or 9 (the map reads the 4th derivative), got {}",
                    t.order
                ),
            ));
        }
        let l = &cfg.limits;
        if !(l.thrust_max_n.is_finite() && l.thrust_max_n > m.weight_n() && l.thrust_max_n <= 1e6) {
            return Err(FieldError::new(
                "limits.thrust_max_n",
                format!(
                    "must exceed the weight m_g·g = {:.3} N (and be at most 1e6), got {}",
                    m.weight_n(),
                    l.thrust_max_n
                ),
            ));
        }
        check_weights(&cfg.controller, [6, 2, 2])?;
        check_plant_step("plant_step_s", sc, cfg.plant_step_s)?;
        Ok(())
    }

    fn flat_sets(&self, cfg: &DuctedFanConfig) -> Vec<Box<dyn FlatSet<6, 2, 5>>> {
        vec![Box::new(DuctedFanFlatSet(cfg.model))]
    }

    /// z1 from `x_m[0]` to `x_m[1]` and z2 from `y_m[0] + ε_y` to `y_m[1] + ε_y`, rest to rest.
    fn reference_polynomials(&self, cfg: &DuctedFanConfig) -> Result<[Polynomial; 2]> {
        let t = &cfg.trajectory;
        let ey = cfg.model.output_offsets_m()[1];
        let plan =
            |a: f64, b: f64| Polynomial::rest_to_rest(t.start_s, t.duration_s, a, b, t.order);
        Ok([
            plan(t.x_m[0], t.x_m[1])?,
            plan(t.y_m[0] + ey, t.y_m[1] + ey)?,
        ])
    }

    /// The set z_α (not a subset of the states) as a candidate for the flatness search.
    fn candidates(&self, cfg: &DuctedFanConfig) -> Vec<Box<dyn Candidate<DuctedFan, 6, 2>>> {
        vec![Box::new(SetOutputs::<_, 5>::new(DuctedFanFlatSet(
            cfg.model,
        )))]
    }

    fn probe_times(&self, cfg: &DuctedFanConfig) -> Vec<f64> {
        let t = &cfg.trajectory;
        (0..=10)
            .map(|i| t.start_s + t.duration_s * (0.05 + 0.09 * f64::from(i)))
            .collect()
    }

    /// LQR at hover at the final point, integral action on x and y.
    fn controller(&self, cfg: &DuctedFanConfig, dt_s: f64) -> Result<LqrController<6, 2, 2>> {
        let t = &cfg.trajectory;
        let mut hover = SVector::<f64, 6>::zeros();
        hover[idx::X] = t.x_m[1];
        hover[idx::Y] = t.y_m[1];
        let u_hover = SVector::<f64, 2>::new(0.0, cfg.model.weight_n());
        let (u_min, u_max) = self.input_limits(cfg);
        Ok(LqrController::<6, 2, 2>::design(
            &DuctedFan(cfg.model),
            &hover,
            &u_hover,
            [idx::X, idx::Y],
            &cfg.controller,
            SVector::from(u_min),
            SVector::from(u_max),
            dt_s,
        )?)
    }

    fn input_limits(&self, cfg: &DuctedFanConfig) -> ([f64; 2], [f64; 2]) {
        let l = &cfg.limits;
        (
            [-l.side_force_max_n, 0.0],
            [l.side_force_max_n, l.thrust_max_n],
        )
    }

    fn sensor_noise(&self, cfg: &DuctedFanConfig) -> [f64; 6] {
        let n = &cfg.noise;
        let (p, a, v, r) = (
            n.position_sigma_m,
            n.angle_sigma_rad,
            n.velocity_sigma_m_s,
            n.rate_sigma_rad_s,
        );
        [p, p, a, v, v, r]
    }

    fn input_noise(&self, cfg: &DuctedFanConfig) -> [f64; 2] {
        [cfg.noise.force_sigma_n; 2]
    }

    fn fidelities(&self) -> Vec<FidelityInfo> {
        vec![FidelityInfo {
            name: "analytical",
            about: "the PVTOL model of the thesis' ducted fan (second order, no damping), RK4",
        }]
    }

    fn plant(
        &self,
        cfg: &DuctedFanConfig,
        fidelity: &str,
        start: &FlatPoint<6, 2>,
        _plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<6, 2>>> {
        let (m, mm) = (cfg.model, cfg.plant_mismatch);
        let params = DuctedFanParams {
            mass_x_kg: m.mass_x_kg * (1.0 + mm.mass),
            mass_y_kg: m.mass_y_kg * (1.0 + mm.mass),
            weight_mass_kg: m.weight_mass_kg * (1.0 + mm.mass),
            inertia_kg_m2: m.inertia_kg_m2 * (1.0 + mm.inertia),
            ..m
        };
        match fidelity {
            "analytical" => Ok(Box::new(AnalyticalPlant::new(
                DuctedFan(params),
                start.x,
                cfg.plant_step_s,
            ))),
            other => bail!("the ducted fan has no `{other}` plant"),
        }
    }

    /// The centre of mass must stay above the ground (y ≥ 0) and the fan upright (|θ| < π/2:
    /// beyond it the thrust pulls down).
    fn state_check(&self, _cfg: &DuctedFanConfig) -> StateCheck<6> {
        Box::new(|x: &SVector<f64, 6>, t_s: f64| {
            if x[idx::Y] < 0.0 {
                return Err(PlantFailure::Crashed {
                    t_s,
                    speed_m_s: x[idx::VY].abs(),
                });
            }
            if x[idx::THETA].abs() >= FRAC_PI_2 {
                return Err(PlantFailure::Flipped {
                    t_s,
                    tilt_rad: x[idx::THETA].abs(),
                });
            }
            Ok(())
        })
    }

    fn monitored_states(&self) -> Vec<usize> {
        vec![idx::X, idx::Y, idx::THETA]
    }

    fn monitored_inputs(&self) -> Vec<usize> {
        vec![idx::F1, idx::F2]
    }

    fn mismatch(&self) -> Vec<MismatchKey> {
        vec![
            MismatchKey {
                name: "mass",
                path: "plant_mismatch.mass".to_string(),
                about: "relative change of the simulated fan's masses m_x, m_y, m_g",
            },
            MismatchKey {
                name: "inertia",
                path: "plant_mismatch.inertia".to_string(),
                about: "relative change of the simulated fan's moment of inertia J",
            },
        ]
    }

    fn position_states(&self) -> Vec<usize> {
        vec![idx::X, idx::Y]
    }

    /// Drawn in the world's vertical y–z plane: world (0, x, y), tilted by θ about the world x
    /// axis (positive towards world −y, which is the fan's −x).
    fn scene(&self, _cfg: &DuctedFanConfig) -> SceneSpec {
        SceneSpec::Vehicle {
            body: Body::DuctedFan,
            position: [
                Coord::Fixed(0.0),
                Coord::State(idx::X),
                Coord::State(idx::Y),
            ],
            attitude: Attitude::Roll(idx::THETA),
            size_m: 0.5,
            steering: None,
        }
    }

    fn thesis_fault(
        &self,
        cfg: &DuctedFanConfig,
        _sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection> {
        thesis_fault_at(cfg, target, onset_s)
    }

    /// One signature table: an additive fault on every monitored sensor and actuator, at the
    /// scenario's fault onset (built-in: 12 s, hovering at the end point). No reconfiguration:
    /// the one set reads every monitored sensor.
    fn thesis(&self, cfg: &DuctedFanConfig, base: &Scenario) -> Result<Option<ThesisPlan>> {
        let onset = base.first_fault_onset_s().ok_or_else(|| {
            anyhow!(
                "{}: the ducted fan's experiments take the onset of its fault",
                base.name
            )
        })?;
        let rows = ["x", "y", "theta", "f1", "f2"]
            .iter()
            .map(|t| thesis_fault_at(cfg, t, onset))
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(ThesisPlan {
            designs: vec![DesignStage {
                name: "ducted-fan".into(),
                scenario: base.clone(),
                options: DesignOptions {
                    calibration_seeds: 6,
                    training_seeds: 1,
                },
                signature: vec![SignatureExperiment {
                    id: "ducted-fan/additive".into(),
                    rows,
                    relative_size: false,
                }],
                reconfiguration: Vec::new(),
                strategy: Vec::new(),
                preferred: ReconfigMethod::Off,
                other: ReconfigMethod::Off,
            }],
        }))
    }
}

/// The documented ranges of the ducted fan's section (keys relative to `[ducted_fan]`); the
/// reference heights must also be positive, `limits.thrust_max_n` above the weight,
/// `plant_step_s` in (0, `dt_s`] and the integration steps per tick within
/// [`crate::limits::SUBSTEPS`].
pub const RANGES: [KeyRange; 20] = [
    KeyRange::positive("model.mass_x_kg", 1e4, "kg"),
    KeyRange::positive("model.mass_y_kg", 1e4, "kg"),
    KeyRange::positive("model.weight_mass_kg", 1e4, "kg"),
    KeyRange::positive("model.inertia_kg_m2", 1e4, "kg m^2"),
    KeyRange::positive("model.arm_m", 1e4, "m"),
    KeyRange::positive("model.g_m_s2", 1e4, "m/s^2"),
    KeyRange::closed("plant_mismatch.mass", -0.9, 10.0, "(relative)"),
    KeyRange::closed("plant_mismatch.inertia", -0.9, 10.0, "(relative)"),
    KeyRange::closed("trajectory.start_s", 0.0, 1e7, "s"),
    KeyRange::positive("trajectory.duration_s", 1e7, "s"),
    KeyRange::closed("trajectory.x_m", -1e4, 1e4, "m"),
    KeyRange::positive("trajectory.y_m", 1e4, "m (above the ground)"),
    KeyRange::positive("limits.side_force_max_n", 1e6, "N"),
    KeyRange::positive("limits.thrust_max_n", 1e6, "N (above the weight)"),
    KeyRange::closed("noise.position_sigma_m", 0.0, 10.0, "m"),
    KeyRange::closed("noise.angle_sigma_rad", 0.0, 1.0, "rad"),
    KeyRange::closed("noise.velocity_sigma_m_s", 0.0, 10.0, "m/s"),
    KeyRange::closed("noise.rate_sigma_rad_s", 0.0, 10.0, "rad/s"),
    KeyRange::closed("noise.force_sigma_n", 0.0, 1e3, "N"),
    KeyRange::positive("plant_step_s", 10.0, "s"),
];
