//! The quadrotor UAV (thesis section 3.2): 12 states (position, velocity, Z-Y-X Euler angles ψ,
//! θ, φ and their rates), 4 virtual inputs (total thrust N; ψ̈, θ̈, φ̈ rad/s²), one flat-output set
//! z = (x, y, z, ψ); plants: the analytical model (RK4) and the Rapier rigid body driven by four
//! rotor forces (motor lag, drag, wind, rotor loss-of-effectiveness faults, a range sensor).
//! Isolation uses an empirical signature table learned on the design model (the structural one
//! cannot separate y from z faults: θ̂ reads ẍ, ÿ and z̈). Everything the testbed needs to know
//! about the quadrotor is in this module (its disturbance channels in `disturbances.rs`).
//!
//! Scenario section `[quadrotor]` ([`QuadrotorConfig`]).

mod disturbances;

use disturbances::QuadDisturbances;

use super::check_weights;
use super::plans::{
    DesignStage, ReconfigExperiment, ReconfigMetric, SignatureExperiment, StrategyExperiment,
    ThesisPlan,
};
use super::{FidelityInfo, FlatSystem, MismatchKey, PlantTarget, SystemBox, Typed};
use super::{check_plant_step, check_substeps};
use crate::closed_loop::StateCheck;
use crate::design::{DesignOptions, TableKind};
use crate::scenario::{FaultSection, FieldError, KeyRange, Scenario, check_range, check_ranges};
use crate::scene::{Attitude, Body, Coord, SceneSpec};
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::analysis::{
    Candidate, NumericFlatSet, Region, SetOutputs, StateSubset, jet_equations, jet_unknowns,
};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::quadrotor_flat::{QuadrotorFlatSet, jet_from_polynomials};
use flatbed_ftc::models::quadrotor_full::{QuadrotorFull, QuadrotorFullFlatSet};
use flatbed_ftc::{
    CandidateSensor, DisturbanceChannel, FlatSet, LqrController, LqrWeights, Polynomial,
    ReconfigMethod, StrategyBand, TimeSeries, UnknownInputs,
};
use flatbed_physics::{
    AnalyticalPlant, FaultKind, Plant, PlantFailure, RapierQuadParams, RapierQuadrotor, RotorLoss,
};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// The quadrotor's section of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadrotorConfig {
    /// Model parameters the FTC layer and controller are designed with.
    #[serde(default)]
    pub model: QuadrotorParams,
    /// The design model and its flat map: `"thesis"` (default; eq. 3.29, ψ neglected in the
    /// translation) or `"full-rotation"` (the thrust turned by the whole rotation, as in the
    /// Rapier plant; equal to the thesis' at ψ = 0). Used for the reference and the controller's
    /// feedforward, the FTC layer's flat-output set and the analytical plant.
    #[serde(default)]
    pub flat_map: QuadFlatMap,
    /// Relative deviation of the simulated vehicle's mass from the model's (0.1 = +10 %).
    #[serde(default)]
    pub mass_mismatch: f64,
    /// Reference manoeuvre of the flat outputs (x, y, z, ψ).
    pub trajectory: QuadTrajectory,
    /// LQR weights (12 states; integrators on x, y, z; inputs u1..u4).
    pub controller: LqrWeights,
    /// Actuator limits.
    pub limits: QuadLimits,
    /// Sensor noise.
    pub noise: QuadNoise,
    /// Strategy bands for θ and φ sensor faults (thesis Table 3.2), degrees.
    pub strategy: QuadStrategy,
    /// Maximum internal RK4 step of the analytical plant, s. Default 0.001.
    #[serde(default = "default_quad_step")]
    pub plant_step_s: f64,
    /// The Rapier plant's parameters (for `fidelity = "rapier"`); its mass is the model's with
    /// `mass_mismatch` applied. Its `flip_tilt_deg` also ends analytical runs.
    #[serde(default)]
    pub rapier: RapierQuadParams,
}

fn default_quad_step() -> f64 {
    0.001
}

/// Which quadrotor model (and flat map) a scenario designs with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum QuadFlatMap {
    /// The thesis' model (eq. 3.29): the thrust direction (−sin θ, cos θ·sin φ, cos θ·cos φ),
    /// right only at ψ = 0 ([`QuadrotorFlatSet`]).
    #[default]
    Thesis,
    /// The full rotation world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ) in the translation
    /// ([`QuadrotorFullFlatSet`]).
    FullRotation,
}

/// The chosen model's flat-output set z = (x, y, z, ψ).
fn flat_set(q: &QuadrotorConfig) -> Box<dyn FlatSet<12, 4, 5>> {
    match q.flat_map {
        QuadFlatMap::Thesis => Box::new(QuadrotorFlatSet(q.model)),
        QuadFlatMap::FullRotation => Box::new(QuadrotorFullFlatSet(q.model)),
    }
}

/// Rest-to-rest polynomial manoeuvre of x, y, z, ψ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadTrajectory {
    /// Start of the manoeuvre, s.
    pub start_s: f64,
    /// Its duration, s.
    pub duration_s: f64,
    /// Polynomial order: 5 (thesis), 7 (default) or 9.
    pub order: usize,
    /// Initial and final x, m.
    pub x_m: [f64; 2],
    /// Initial and final y, m.
    pub y_m: [f64; 2],
    /// Initial and final z (up), m.
    pub z_m: [f64; 2],
    /// Initial and final yaw ψ, rad.
    pub psi_rad: [f64; 2],
}

/// Actuator limits of the quadrotor's virtual inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadLimits {
    /// Maximum total thrust, N (minimum 0).
    pub thrust_max_n: f64,
    /// Maximum |ψ̈|, |θ̈|, |φ̈|, rad/s².
    pub angular_accel_max_rad_s2: f64,
}

/// White noise on the quadrotor's measurements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadNoise {
    /// Position sensors, m.
    pub position_sigma_m: f64,
    /// Velocity sensors, m/s.
    pub velocity_sigma_m_s: f64,
    /// Attitude sensors (ψ, θ, φ), rad.
    pub angle_sigma_rad: f64,
    /// Angular rate sensors, rad/s.
    pub rate_sigma_rad_s: f64,
}

/// Amplitude bands (deg) of θ and φ sensor faults: [passive below, restructure above].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadStrategy {
    /// θ band, degrees (thesis: 1.8, 4.6).
    pub theta_band_deg: [f64; 2],
    /// φ band, degrees (thesis: 1.8, 3.9).
    pub phi_band_deg: [f64; 2],
}

/// The quadrotor as a [`FlatSystem`]: 12 states, 4 inputs, jets up to the 4th derivative,
/// estimators with a 4th-order low-pass filter, integrators on x, y, z.
#[derive(Debug, Clone, Copy, Default)]
pub struct QuadrotorSystem;

/// The registry entry.
pub fn system() -> SystemBox {
    Typed::<QuadrotorSystem, 12, 4, 5, 9, 3>::boxed(QuadrotorSystem)
}

fn reference_polynomials(q: &QuadrotorConfig) -> Result<[Polynomial; 4]> {
    let t = &q.trajectory;
    let plan = |v: [f64; 2]| Polynomial::rest_to_rest(t.start_s, t.duration_s, v[0], v[1], t.order);
    Ok([plan(t.x_m)?, plan(t.y_m)?, plan(t.z_m)?, plan(t.psi_rad)?])
}

/// The largest |u_l| of the nominal (fault-free) reference over `duration_s` (N for the thrust
/// u1, rad/s² for u2..u4): the thesis sizes input faults as 20 % of it.
pub fn max_reference_input(q: &QuadrotorConfig, duration_s: f64, l: usize) -> Result<f64> {
    let polys = reference_polynomials(q)?;
    let set = flat_set(q);
    let n = 2000;
    let mut max: f64 = 0.0;
    for i in 0..=n {
        let t = duration_s * f64::from(i) / f64::from(n);
        let p = set
            .reverse(&jet_from_polynomials(&polys, t))
            .with_context(|| format!("reference infeasible at {t} s"))?;
        max = max.max(p.u[l].abs());
    }
    Ok(max)
}

/// The largest thrust of the nominal (fault-free) reference over `duration_s`, N: the thesis
/// sizes the thrust fault as 20 % of it. (The thrust m·‖p̈ + g·e_z‖ is the same for both flat
/// maps.)
pub fn max_reference_thrust(q: &QuadrotorConfig, duration_s: f64) -> Result<f64> {
    max_reference_input(q, duration_s, 0)
}

/// The rotor loss that trains a rotor's signature row ([`rotor_loss_equivalent`]): 20 %, the
/// thesis' size of multiplicative actuator faults (the shipped check uses 30 %).
pub const TRAINING_ROTOR_LOSS: f64 = -0.2;

/// A loss `loss` (−0.2: 20 %) of rotor `rotor` (0-based) of the rigid body, as additive steps on
/// the model's virtual inputs at hover (where the thesis' faults start): each rotor then makes
/// f = m·g/4 (the nominal mixer at zero torque), so the loss removes Δf = loss·m·g/4 along
/// that rotor's column of the mixer geometry: (Δu1, Δτ) = wrench(Δf·e_i), and the angular
/// accelerations change by Δη̈ = (I·Wη)⁻¹·Δτ (the torque enters η̈ only through I⁻¹ and Wη⁻¹;
/// gyroscopic and Ẇη terms do not depend on it), with Wη at θ = φ = 0. Returns Δu = (Δu1 N,
/// Δψ̈, Δθ̈, Δφ̈ rad/s²).
pub fn rotor_loss_equivalent(q: &QuadrotorConfig, rotor: usize, loss: f64) -> Result<[f64; 4]> {
    use nalgebra::{Matrix3, Vector3, Vector4};
    if rotor >= 4 {
        bail!("rotor index {rotor}: the quadrotor has rotors 0 to 3");
    }
    let params = RapierQuadParams {
        mass_kg: q.model.mass_kg,
        g_m_s2: q.model.g_m_s2,
        ..q.rapier.clone()
    };
    let mixer = flatbed_physics::rapier_quad::Mixer::new(&params);
    let hover = mixer.rotor_thrusts(q.model.mass_kg * q.model.g_m_s2, &Vector3::zeros());
    let mut df = Vector4::zeros();
    df[rotor] = loss * hover[rotor];
    let (du1, dtau) = mixer.wrench(&df);
    // Columns: body torque of a unit ψ̈, θ̈, φ̈ at rest, level (I·Wη at θ = φ = 0).
    let cols: Vec<Vector3<f64>> = (0..3)
        .map(|j| {
            let mut e = Vector3::zeros();
            e[j] = 1.0;
            mixer.body_torque(0.0, 0.0, &Vector3::zeros(), &e)
        })
        .collect();
    let m = Matrix3::from_columns(&cols);
    let deta = m
        .lu()
        .solve(&dtau)
        .ok_or_else(|| anyhow!("the inertia matrix is singular"))?;
    Ok([du1, deta[0], deta[1], deta[2]])
}

/// The thesis' fault of each row (section 3.2.3): +1 m on x, y, z; +1° on ψ; `angle_deg` on θ
/// and φ; +20 % of the nominal reference's maximum on u1 (and, the faults the thesis leaves out
/// as hidden by the noise, on u2..u4); onset `onset_s`.
fn thesis_fault_at(
    q: &QuadrotorConfig,
    sc: &Scenario,
    target: &str,
    angle_deg: f64,
    onset_s: f64,
) -> Result<FaultSection> {
    let amplitude = match target {
        "x" | "y" | "z" => 1.0,
        "psi" => 1f64.to_radians(),
        "theta" | "phi" => angle_deg.to_radians(),
        "u1" => 0.2 * max_reference_thrust(q, sc.duration_s)?,
        "u2" | "u3" | "u4" => {
            let l = usize::from(target.as_bytes()[1] - b'1');
            let max = max_reference_input(q, sc.duration_s, l)?;
            if max <= 0.0 {
                bail!("the reference never moves `{target}`: 20 % of its maximum is no fault");
            }
            0.2 * max
        }
        other => bail!("no thesis fault on `{other}`"),
    };
    Ok(FaultSection::step(
        target,
        FaultKind::Additive,
        amplitude,
        onset_s,
    ))
}

impl FlatSystem<12, 4, 5, 9, 3> for QuadrotorSystem {
    type Config = QuadrotorConfig;
    type Model = Quadrotor;

    fn id(&self) -> &'static str {
        "quadrotor"
    }

    fn title(&self) -> &'static str {
        "Quadrotor UAV (thesis §3.2): position, Euler angles and rates; thrust and angular accelerations"
    }

    fn builtin_scenario(&self) -> &'static str {
        include_str!("../../../assets/scenarios/quadrotor.toml")
    }

    fn model(&self, cfg: &QuadrotorConfig) -> Quadrotor {
        Quadrotor(cfg.model)
    }

    /// The section's documented ranges (the table below, listed by `flatbed systems`), then
    /// what depends on other values: thrust above the weight, each strategy band's upper bound
    /// at least its lower one, `plant_step_s` at most `dt_s`, the integration steps per tick,
    /// and no `rapier.mass_kg` (the Rapier mass is the model's with `mass_mismatch`).
    fn check(&self, cfg: &QuadrotorConfig, sc: &Scenario) -> Result<(), FieldError> {
        /// The quadrotor's ranges (keys relative to `[quadrotor]`).
        const RANGES: [KeyRange; 37] = [
            KeyRange::positive("model.mass_kg", 1e6, "kg"),
            KeyRange::positive("model.g_m_s2", 1e3, "m/s^2"),
            KeyRange::closed("mass_mismatch", -0.99, 10.0, "(relative)"),
            KeyRange::closed("trajectory.start_s", 0.0, 1e7, "s"),
            KeyRange::positive("trajectory.duration_s", 1e7, "s"),
            KeyRange::closed("trajectory.x_m", -1e6, 1e6, "m"),
            KeyRange::closed("trajectory.y_m", -1e6, 1e6, "m"),
            KeyRange::positive("trajectory.z_m", 1e6, "m (above the ground)"),
            KeyRange::closed("trajectory.psi_rad", -1e6, 1e6, "rad"),
            KeyRange::positive("limits.thrust_max_n", 1e9, "N"),
            KeyRange::positive("limits.angular_accel_max_rad_s2", 1e6, "rad/s^2"),
            KeyRange::closed("noise.position_sigma_m", 0.0, 100.0, "m"),
            KeyRange::closed("noise.velocity_sigma_m_s", 0.0, 100.0, "m/s"),
            KeyRange::closed("noise.angle_sigma_rad", 0.0, 1.0, "rad"),
            KeyRange::closed("noise.rate_sigma_rad_s", 0.0, 100.0, "rad/s"),
            KeyRange::closed("strategy.theta_band_deg", 0.0, 90.0, "deg"),
            KeyRange::closed("strategy.phi_band_deg", 0.0, 90.0, "deg"),
            KeyRange::positive("plant_step_s", 10.0, "s"),
            KeyRange::positive("rapier.inertia_kg_m2", 1e6, "kg·m^2"),
            KeyRange::closed("rapier.g_m_s2", 0.0, 1e3, "m/s^2"),
            KeyRange::positive("rapier.arm_length_m", 100.0, "m"),
            KeyRange::positive("rapier.thrust_coeff_n_s2", 1e3, "N·s^2"),
            KeyRange::positive("rapier.drag_torque_coeff_n_m_s2", 1e3, "N·m·s^2"),
            KeyRange::closed("rapier.rotor_speed_min_rad_s", 0.0, 1e6, "rad/s"),
            KeyRange::positive("rapier.rotor_speed_max_rad_s", 1e6, "rad/s"),
            KeyRange::closed("rapier.motor_time_constant_s", 0.0, 1e3, "s"),
            KeyRange::positive("rapier.frame_half_extents_m", 100.0, "m"),
            KeyRange::closed("rapier.physics_dt_s", 1e-6, 10.0, "s"),
            KeyRange::closed("rapier.solver_substeps", 1.0, 64.0, ""),
            KeyRange::positive("rapier.crash_speed_m_s", 1e3, "m/s"),
            KeyRange::positive("rapier.flip_tilt_deg", 180.0, "deg"),
            KeyRange::positive("rapier.range_max_m", 1e6, "m"),
            KeyRange::closed("rapier.drag.linear_n_s_m", 0.0, 1e6, "N·s/m"),
            KeyRange::closed("rapier.drag.quadratic_n_s2_m2", 0.0, 1e6, "N·s^2/m^2"),
            KeyRange::closed("rapier.wind.mean_m_s", -1e3, 1e3, "m/s"),
            KeyRange::closed("rapier.wind.gust_std_m_s", 0.0, 1e3, "m/s"),
            KeyRange::positive("rapier.wind.gust_time_constant_s", 1e6, "s"),
        ];
        check_ranges(&RANGES, cfg)?;
        let t = &cfg.trajectory;
        if ![5, 7, 9].contains(&t.order) {
            return Err(FieldError::new(
                "trajectory.order",
                format!("must be 5, 7 or 9, got {}", t.order),
            ));
        }
        let weight = cfg.model.mass_kg * cfg.model.g_m_s2;
        if cfg.limits.thrust_max_n <= weight {
            return Err(FieldError::new(
                "limits.thrust_max_n",
                format!(
                    "must exceed the weight m·g = {weight:.3} N, got {}",
                    cfg.limits.thrust_max_n
                ),
            ));
        }
        for (k, b) in [
            ("strategy.theta_band_deg", cfg.strategy.theta_band_deg),
            ("strategy.phi_band_deg", cfg.strategy.phi_band_deg),
        ] {
            check_range(
                &format!("{k}[1]"),
                b[1],
                b[0]..=90.0,
                "deg (at least the passive bound)",
            )?;
        }
        check_weights(&cfg.controller, [12, 3, 4])?;
        check_plant_step("plant_step_s", sc, cfg.plant_step_s)?;
        if sc.fidelity.as_str() == "rapier" {
            check_substeps("rapier.physics_dt_s", sc, cfg.rapier.physics_dt_s)?;
        }
        if sc
            .system
            .get("rapier")
            .and_then(|r| r.get("mass_kg"))
            .is_some()
        {
            return Err(FieldError::new(
                "rapier.mass_kg",
                "is taken from `model.mass_kg` (with `mass_mismatch` applied); remove it",
            ));
        }
        if let Err(e) = cfg.rapier.validate() {
            return Err(FieldError::new(
                &format!("rapier.{}", e.name),
                e.to_string(),
            ));
        }
        Ok(())
    }

    fn flat_sets(&self, cfg: &QuadrotorConfig) -> Vec<Box<dyn FlatSet<12, 4, 5>>> {
        vec![flat_set(cfg)]
    }

    fn reference_polynomials(&self, cfg: &QuadrotorConfig) -> Result<[Polynomial; 4]> {
        reference_polynomials(cfg)
    }

    fn probe_times(&self, cfg: &QuadrotorConfig) -> Vec<f64> {
        let t = &cfg.trajectory;
        (0..=10)
            .map(|i| t.start_s + t.duration_s * (0.05 + 0.09 * f64::from(i)))
            .collect()
    }

    /// LQR at hover at the final height, integral action on the position. (Linearised at ψ = 0,
    /// where both models and their Jacobians agree.)
    fn controller(&self, cfg: &QuadrotorConfig, dt_s: f64) -> Result<LqrController<12, 4, 3>> {
        let model = cfg.model;
        let mut hover = SVector::<f64, 12>::zeros();
        hover[idx::Z] = cfg.trajectory.z_m[1];
        let u_hover = SVector::<f64, 4>::new(model.mass_kg * model.g_m_s2, 0.0, 0.0, 0.0);
        let (u_min, u_max) = self.input_limits(cfg);
        Ok(LqrController::<12, 4, 3>::design(
            &Quadrotor(model),
            &hover,
            &u_hover,
            [idx::X, idx::Y, idx::Z],
            &cfg.controller,
            SVector::from(u_min),
            SVector::from(u_max),
            dt_s,
        )?)
    }

    fn input_limits(&self, cfg: &QuadrotorConfig) -> ([f64; 4], [f64; 4]) {
        let a = cfg.limits.angular_accel_max_rad_s2;
        ([0.0, -a, -a, -a], [cfg.limits.thrust_max_n, a, a, a])
    }

    fn sensor_noise(&self, cfg: &QuadrotorConfig) -> [f64; 12] {
        let n = &cfg.noise;
        let (p, v, a, r) = (
            n.position_sigma_m,
            n.velocity_sigma_m_s,
            n.angle_sigma_rad,
            n.rate_sigma_rad_s,
        );
        [p, p, p, v, v, v, a, a, a, r, r, r]
    }

    /// The FTC layer knows the commanded inputs exactly.
    fn input_noise(&self, _cfg: &QuadrotorConfig) -> [f64; 4] {
        [0.0; 4]
    }

    fn fidelities(&self) -> Vec<FidelityInfo> {
        vec![
            FidelityInfo {
                name: "analytical",
                about: "the design model (`flat_map`: the thesis', ψ neglected in the \
                        translation, or the full rotation), RK4",
            },
            FidelityInfo {
                name: "rapier",
                about: "a Rapier rigid body driven by four rotor forces: full rotation, motor \
                        lag, drag, wind gusts, rotor faults, a range sensor",
            },
        ]
    }

    fn high_fidelity(&self) -> Option<&'static str> {
        Some("rapier")
    }

    fn plant(
        &self,
        cfg: &QuadrotorConfig,
        fidelity: &str,
        start: &flatbed_ftc::FlatPoint<12, 4>,
        plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<12, 4>>> {
        let plant_model = QuadrotorParams {
            mass_kg: cfg.model.mass_kg * (1.0 + cfg.mass_mismatch),
            ..cfg.model
        };
        match (fidelity, cfg.flat_map) {
            ("analytical", QuadFlatMap::Thesis) => Ok(Box::new(AnalyticalPlant::new(
                Quadrotor(plant_model),
                start.x,
                cfg.plant_step_s,
            ))),
            ("analytical", QuadFlatMap::FullRotation) => Ok(Box::new(AnalyticalPlant::new(
                QuadrotorFull(plant_model),
                start.x,
                cfg.plant_step_s,
            ))),
            ("rapier", _) => {
                let params = RapierQuadParams {
                    mass_kg: plant_model.mass_kg,
                    ..cfg.rapier.clone()
                };
                let mut quad = RapierQuadrotor::new(params, &start.x)?;
                for (rotor, f) in plant_faults {
                    quad.schedule_rotor_loss(RotorLoss {
                        rotor: *rotor,
                        onset_s: f.onset_s(),
                        effectiveness: 1.0 + f.amplitude().unwrap_or(0.0),
                    });
                }
                Ok(Box::new(quad))
            }
            (other, _) => bail!("quadrotor has no `{other}` plant"),
        }
    }

    fn state_check(&self, cfg: &QuadrotorConfig) -> StateCheck<12> {
        let max_tilt = cfg.rapier.flip_tilt_deg.to_radians();
        Box::new(move |x: &SVector<f64, 12>, t_s: f64| {
            if x[idx::Z] < 0.0 {
                return Err(PlantFailure::Crashed {
                    t_s,
                    speed_m_s: x[idx::VZ].abs(),
                });
            }
            let tilt = (x[idx::THETA].cos() * x[idx::PHI].cos())
                .clamp(-1.0, 1.0)
                .acos();
            if tilt > max_tilt {
                return Err(PlantFailure::Flipped {
                    t_s,
                    tilt_rad: tilt,
                });
            }
            Ok(())
        })
    }

    fn monitored_states(&self) -> Vec<usize> {
        vec![idx::X, idx::Y, idx::Z, idx::PSI, idx::THETA, idx::PHI]
    }

    fn monitored_inputs(&self) -> Vec<usize> {
        vec![0]
    }

    fn plant_targets(&self) -> Vec<PlantTarget> {
        ["rotor1", "rotor2", "rotor3", "rotor4"]
            .into_iter()
            .zip(["Fr1", "Fr2", "Fr3", "Fr4"])
            .map(|(name, label)| PlantTarget {
                name,
                label,
                fidelity: "rapier",
                kind: FaultKind::Multiplicative,
                amplitude: (-1.0, 0.0),
                about: "loss of the rotor's thrust and reaction torque (−0.3: 30 % loss)",
            })
            .collect()
    }

    fn mismatch(&self) -> Vec<MismatchKey> {
        vec![MismatchKey {
            name: "mass",
            path: "mass_mismatch".to_string(),
            about: "relative change of the vehicle's mass",
        }]
    }

    fn table_kind(&self) -> TableKind {
        TableKind::Empirical
    }

    fn strategy_bands(&self, cfg: &QuadrotorConfig) -> Vec<StrategyBand> {
        let band = |state, b: [f64; 2]| StrategyBand {
            state,
            passive_below: b[0].to_radians(),
            restructure_above: b[1].to_radians(),
        };
        vec![
            band(idx::THETA, cfg.strategy.theta_band_deg),
            band(idx::PHI, cfg.strategy.phi_band_deg),
        ]
    }

    fn position_states(&self) -> Vec<usize> {
        vec![idx::X, idx::Y, idx::Z]
    }

    fn scene(&self, _cfg: &QuadrotorConfig) -> SceneSpec {
        SceneSpec::Vehicle {
            body: Body::Quadrotor,
            position: [
                Coord::State(idx::X),
                Coord::State(idx::Y),
                Coord::State(idx::Z),
            ],
            attitude: Attitude::EulerZyx {
                psi: idx::PSI,
                theta: idx::THETA,
                phi: idx::PHI,
            },
            size_m: 0.5,
            steering: None,
        }
    }

    fn thesis_fault(
        &self,
        cfg: &QuadrotorConfig,
        sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection> {
        thesis_fault_at(cfg, sc, target, 3.0, onset_s)
    }

    /// A rotor target trains its row with [`TRAINING_ROTOR_LOSS`] as its equivalent steps on
    /// the virtual inputs ([`rotor_loss_equivalent`]): the design model has no rotors.
    fn training_faults(
        &self,
        cfg: &QuadrotorConfig,
        sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<Vec<FaultSection>> {
        let Some(rotor) = ["rotor1", "rotor2", "rotor3", "rotor4"]
            .iter()
            .position(|r| *r == target)
        else {
            return Ok(vec![thesis_fault_at(cfg, sc, target, 3.0, onset_s)?]);
        };
        let du = rotor_loss_equivalent(cfg, rotor, TRAINING_ROTOR_LOSS)?;
        Ok(["u1", "u2", "u3", "u4"]
            .iter()
            .zip(du)
            .filter(|(_, d)| d.abs() > 1e-12)
            .map(|(u, d)| FaultSection::step(u, FaultKind::Additive, d, onset_s))
            .collect())
    }

    /// Table 3.3 (every thesis fault, onset 50 s), the reconfiguration after θ and φ faults
    /// (Figs. 3.12/3.13) with both methods, and the strategy of Table 3.2 chosen from the
    /// estimated amplitude at 1°, 3° and 6°.
    fn thesis(&self, cfg: &QuadrotorConfig, base: &Scenario) -> Result<Option<ThesisPlan>> {
        let onset = 50.0;
        let targets = ["x", "y", "z", "psi", "theta", "phi", "u1"];
        let rows = targets
            .iter()
            .map(|t| thesis_fault_at(cfg, base, t, 3.0, onset))
            .collect::<Result<Vec<_>>>()?;
        let mut reconfiguration = Vec::new();
        for (target, label) in [("theta", "Fx5"), ("phi", "Fx6")] {
            reconfiguration.push(ReconfigExperiment {
                id: format!("quadrotor/additive/{label}"),
                fault: thesis_fault_at(cfg, base, target, 3.0, onset)?,
                metric: ReconfigMetric::PositionRms,
                compared: vec![idx::X, idx::Y, idx::Z],
                as_error: true,
            });
        }
        let mut strategy = Vec::new();
        for (target, label, band) in [
            ("theta", "Fx5", cfg.strategy.theta_band_deg),
            ("phi", "Fx6", cfg.strategy.phi_band_deg),
        ] {
            for deg in [1.0, 3.0, 6.0] {
                strategy.push(StrategyExperiment {
                    label: label.to_string(),
                    fault: thesis_fault_at(cfg, base, target, deg, onset)?,
                    amplitude_deg: deg,
                    band_deg: band,
                });
            }
        }
        let (preferred, other) = match base.ftc.reconfiguration {
            ReconfigMethod::FlatEstimate => (
                ReconfigMethod::FlatEstimate,
                ReconfigMethod::MeasurementMinusFault,
            ),
            _ => (
                ReconfigMethod::MeasurementMinusFault,
                ReconfigMethod::FlatEstimate,
            ),
        };
        Ok(Some(ThesisPlan {
            designs: vec![DesignStage {
                name: "quadrotor".into(),
                scenario: base.clone(),
                options: DesignOptions {
                    calibration_seeds: 2,
                    training_seeds: 2,
                },
                signature: vec![SignatureExperiment {
                    id: "quadrotor/additive".into(),
                    rows,
                    relative_size: false,
                }],
                reconfiguration,
                strategy,
                preferred,
                other,
            }],
        }))
    }

    /// Positions within the manoeuvre's reach, moderate velocities and tilts, thrust between a
    /// fifth and twice the weight, moderate angular accelerations.
    fn operating_region(&self, cfg: &QuadrotorConfig) -> Result<Region<12, 4>> {
        let t = &cfg.trajectory;
        let span = |v: [f64; 2]| (v[0].min(v[1]) - 1.0, v[0].max(v[1]) + 1.0);
        let (x0, x1) = span(t.x_m);
        let (y0, y1) = span(t.y_m);
        let (z0, z1) = span(t.z_m);
        let (p0, p1) = span(t.psi_rad);
        let w = cfg.model.mass_kg * cfg.model.g_m_s2;
        Ok(Region {
            x_min: [
                x0,
                y0,
                z0.max(0.1),
                -2.0,
                -2.0,
                -2.0,
                p0,
                -0.5,
                -0.5,
                -1.0,
                -1.0,
                -1.0,
            ],
            x_max: [x1, y1, z1, 2.0, 2.0, 2.0, p1, 0.5, 0.5, 1.0, 1.0, 1.0],
            u_min: [0.2 * w, -2.0, -2.0, -2.0],
            u_max: [2.0 * w, 2.0, 2.0, 2.0],
            u_rate_max: [1.0; 4],
        })
    }

    /// A force on the translational dynamics (world frame) and a torque (body frame), with an
    /// accelerometer as the candidate sensor.
    fn unknown_inputs(&self, cfg: &QuadrotorConfig) -> Option<Box<dyn UnknownInputs<12, 4>>> {
        Some(Box::new(QuadDisturbances::new(cfg)))
    }

    fn candidates(&self, cfg: &QuadrotorConfig) -> Vec<Box<dyn Candidate<Quadrotor, 12, 4>>> {
        vec![Box::new(SetOutputs::<_, 5>::new(QuadrotorFlatSet(
            cfg.model,
        )))]
    }

    /// z = (x, y, z, ψ) with its reverse map solved from f and h, started at hover at the final
    /// height.
    fn numeric_sets(&self, cfg: &QuadrotorConfig) -> Result<Vec<Box<dyn FlatSet<12, 4, 5>>>> {
        const NW: usize = jet_unknowns(12, 4, 5);
        const NJ: usize = jet_equations(4, 5);
        let mut x = SVector::<f64, 12>::zeros();
        x[idx::Z] = cfg.trajectory.z_m[1];
        let nominal = flatbed_ftc::FlatPoint {
            x,
            u: SVector::<f64, 4>::new(cfg.model.mass_kg * cfg.model.g_m_s2, 0.0, 0.0, 0.0),
        };
        let set = NumericFlatSet::<_, _, 12, 4, 5, NW, NJ>::new(
            Quadrotor(cfg.model),
            StateSubset::<12, 4>::new([idx::X, idx::Y, idx::Z, idx::PSI])?,
            "alpha",
            ["m", "m", "m", "rad"],
            nominal,
        )?;
        Ok(vec![Box::new(set)])
    }
}
