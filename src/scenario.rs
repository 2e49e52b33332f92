//! Scenario files: one TOML file describes one run (plant, fidelity, parameters, trajectory,
//! controller, noise, FTC settings, faults, seed, timing). Parsing is strict: unknown keys and
//! bad values are errors that name the file, the key and the line.

use anyhow::{Context, Result, bail};
use flatbed_ftc::models::three_tank::ThreeTankParams;
use flatbed_ftc::{EstimatorTuning, LqrWeights, ReconfigMethod};
use flatbed_physics::FaultKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which process a scenario simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// The three-tank process (thesis section 3.3).
    ThreeTank,
    /// The quadrotor UAV (thesis section 3.2).
    Quadrotor,
}

/// How closely the simulated plant follows reality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Fidelity {
    /// The analytical model the FTC layer is designed on.
    #[default]
    Analytical,
    /// The quadrotor as a Rapier rigid body driven by four rotor forces.
    Rapier,
    /// The three-tank with water columns in the pipes, overflow and running dry.
    FluidColumn,
}

/// One scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name.
    pub name: String,
    /// The process.
    pub plant: PlantKind,
    /// Plant fidelity. Default `analytical`.
    #[serde(default)]
    pub fidelity: Fidelity,
    /// Seed of every random stream of the run (sensor noise).
    pub seed: u64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Control and FTC sample time, s.
    pub dt_s: f64,
    /// Three-tank settings (for `plant = "three-tank"`).
    pub three_tank: Option<ThreeTankSection>,
    /// Quadrotor settings (for `plant = "quadrotor"`).
    pub quadrotor: Option<QuadrotorSection>,
    /// FTC layer settings.
    pub ftc: FtcSection,
    /// Injected faults (one at a time in the thesis' experiments; several are allowed).
    #[serde(default)]
    pub faults: Vec<FaultSection>,
}

/// The three-tank part of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreeTankSection {
    /// Model parameters the FTC layer and controller are designed with.
    #[serde(default)]
    pub model: ThreeTankParams,
    /// Relative deviation of the simulated plant's flow coefficients from the model
    /// (e.g. `az1 = 0.1`: the plant's az1 is 10 % larger). Default none.
    #[serde(default)]
    pub plant_mismatch: FlowMismatch,
    /// Reference manoeuvre of the flat outputs z_α = (x1, x3).
    pub trajectory: TankTrajectory,
    /// LQR weights (states x1, x2, x3; integrators on x1, x2; inputs u1, u2).
    pub controller: LqrWeights,
    /// Sensor noise.
    pub noise: TankNoise,
    /// Maximum internal RK4 step of the analytical plant, s. Default 0.05.
    #[serde(default = "default_tank_step")]
    pub plant_step_s: f64,
    /// The fluid-column plant's own parameters (for `fidelity = "fluid-column"`); its flow
    /// coefficients are the model's with `plant_mismatch` applied.
    #[serde(default)]
    pub fluid_column: flatbed_physics::FluidTanksParams,
}

/// The quadrotor part of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadrotorSection {
    /// Model parameters the FTC layer and controller are designed with.
    #[serde(default)]
    pub model: flatbed_ftc::models::quadrotor::QuadrotorParams,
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
    /// `mass_mismatch` applied.
    #[serde(default)]
    pub rapier: flatbed_physics::RapierQuadParams,
}

fn default_quad_step() -> f64 {
    0.001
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

fn default_tank_step() -> f64 {
    0.05
}

/// Relative deviations of the plant's flow coefficients from the model's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct FlowMismatch {
    /// Relative change of az1 (0.1 = +10 %).
    pub az1: f64,
    /// Relative change of az2.
    pub az2: f64,
    /// Relative change of az3.
    pub az3: f64,
}

/// Rest-to-rest polynomial manoeuvre of x1 and x3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankTrajectory {
    /// Start of the manoeuvre, s.
    pub start_s: f64,
    /// Its duration, s.
    pub duration_s: f64,
    /// Polynomial order: 5 (thesis), 7 or 9.
    pub order: usize,
    /// Initial and final level of tank 1, m.
    pub x1_m: [f64; 2],
    /// Initial and final level of tank 3, m.
    pub x3_m: [f64; 2],
}

/// White noise on the three-tank's measurements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankNoise {
    /// Standard deviation of each level sensor, m.
    pub level_sigma_m: f64,
    /// Standard deviation of each measured pump flow, m³/s.
    pub flow_sigma_m3_s: f64,
}

/// Which flat-output sets the FTC layer uses (thesis cases A and B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlatCase {
    /// One set of flat outputs (z_α): n residuals.
    A,
    /// Two sets (z_α and z_β): n + n residuals.
    B,
}

/// FTC layer settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtcSection {
    /// Flat-output sets used.
    pub case: FlatCase,
    /// Derivative estimator tuning.
    pub estimator: EstimatorTuning,
    /// Decisions only after this time (start-up transient), s.
    pub decision_start_s: f64,
    /// Time from the first firing to the isolation decision, s.
    pub isolation_window_s: f64,
    /// Reconfiguration method: `off`, `flat-estimate`, `measurement-minus-fault`.
    #[serde(default)]
    pub reconfiguration: ReconfigMethod,
    /// Blend time of the reconfiguration switch, s. Default 0 (the thesis' hard switch).
    #[serde(default)]
    pub blend_s: f64,
    /// Isolation rule: `graded` (default) or `binary` (the thesis' fixed-threshold pattern).
    #[serde(default)]
    pub isolation_rule: flatbed_ftc::IsolationRule,
    /// Threshold margin factor (threshold = margin × worst fault-free peak). Default 1.25.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Thresholds file (JSON written by `flatbed thresholds`), relative to the scenario file.
    /// Without it, thresholds are calibrated before the run.
    #[serde(default)]
    pub thresholds: Option<PathBuf>,
}

fn default_margin() -> f64 {
    1.25
}

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    /// The faulty signal: a state name (sensor, e.g. `"x2"`) or an input name (actuator, `"u1"`).
    pub target: FaultTarget,
    /// Additive or multiplicative.
    pub kind: FaultKind,
    /// Size: signal units (additive) or fraction (multiplicative, −0.2 = 20 % loss).
    pub amplitude: f64,
    /// Onset time, s.
    pub onset_s: f64,
    /// Ramp duration, s. Default 0 (a step).
    #[serde(default)]
    pub ramp_s: f64,
}

/// The named signal a fault acts on: a state's sensor or an input's actuator of the scenario's
/// plant (three-tank: x1, x2, x3, u1, u2; quadrotor: x, y, z, psi, theta, phi, u1..u4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultTarget {
    /// Quadrotor x position sensor.
    X,
    /// Quadrotor y position sensor.
    Y,
    /// Quadrotor z (height) sensor.
    Z,
    /// Quadrotor yaw sensor.
    Psi,
    /// Quadrotor pitch sensor.
    Theta,
    /// Quadrotor roll sensor.
    Phi,
    /// Quadrotor input u3 (θ̈).
    U3,
    /// Quadrotor input u4 (φ̈).
    U4,
    /// Rotor 1 of the Rapier quadrotor (multiplicative: loss of effectiveness of its thrust).
    Rotor1,
    /// Rotor 2 of the Rapier quadrotor.
    Rotor2,
    /// Rotor 3 of the Rapier quadrotor.
    Rotor3,
    /// Rotor 4 of the Rapier quadrotor.
    Rotor4,
    /// Level sensor of tank 1.
    X1,
    /// Level sensor of tank 2.
    X2,
    /// Level sensor of tank 3.
    X3,
    /// Pump 1 (three-tank) or total thrust (quadrotor).
    U1,
    /// Pump 2 (three-tank) or ψ̈ (quadrotor).
    U2,
}

impl FaultTarget {
    /// The thesis' label of a fault on this target (`"Fx2"`).
    pub fn label(self) -> &'static str {
        match self {
            Self::X1 | Self::X => "Fx1",
            Self::X2 | Self::Y => "Fx2",
            Self::X3 | Self::Z => "Fx3",
            Self::Psi => "Fx4",
            Self::Theta => "Fx5",
            Self::Phi => "Fx6",
            Self::U1 => "Fu1",
            Self::U2 => "Fu2",
            Self::U3 => "Fu3",
            Self::U4 => "Fu4",
            Self::Rotor1 => "Fr1",
            Self::Rotor2 => "Fr2",
            Self::Rotor3 => "Fr3",
            Self::Rotor4 => "Fr4",
        }
    }

    /// The rotor (0-based) a rotor-level fault acts on, if this is one.
    pub fn rotor(self) -> Option<usize> {
        match self {
            Self::Rotor1 => Some(0),
            Self::Rotor2 => Some(1),
            Self::Rotor3 => Some(2),
            Self::Rotor4 => Some(3),
            _ => None,
        }
    }

    /// The state or input this target names on `plant`, or `None` if it has no such signal
    /// (rotor-level faults act inside the Rapier plant, not on a model signal).
    pub fn site(self, plant: PlantKind) -> Option<flatbed_ftc::FaultSite> {
        use flatbed_ftc::FaultSite::{Actuator, Sensor};
        use flatbed_ftc::models::quadrotor::idx;
        match (plant, self) {
            (PlantKind::ThreeTank, Self::X1) => Some(Sensor(0)),
            (PlantKind::ThreeTank, Self::X2) => Some(Sensor(1)),
            (PlantKind::ThreeTank, Self::X3) => Some(Sensor(2)),
            (PlantKind::ThreeTank, Self::U1) => Some(Actuator(0)),
            (PlantKind::ThreeTank, Self::U2) => Some(Actuator(1)),
            (PlantKind::Quadrotor, Self::X) => Some(Sensor(idx::X)),
            (PlantKind::Quadrotor, Self::Y) => Some(Sensor(idx::Y)),
            (PlantKind::Quadrotor, Self::Z) => Some(Sensor(idx::Z)),
            (PlantKind::Quadrotor, Self::Psi) => Some(Sensor(idx::PSI)),
            (PlantKind::Quadrotor, Self::Theta) => Some(Sensor(idx::THETA)),
            (PlantKind::Quadrotor, Self::Phi) => Some(Sensor(idx::PHI)),
            (PlantKind::Quadrotor, Self::U1) => Some(Actuator(0)),
            (PlantKind::Quadrotor, Self::U2) => Some(Actuator(1)),
            (PlantKind::Quadrotor, Self::U3) => Some(Actuator(2)),
            (PlantKind::Quadrotor, Self::U4) => Some(Actuator(3)),
            _ => None,
        }
    }
}

impl FtcSection {
    /// The FTC layer's settings.
    pub fn settings(&self) -> flatbed_ftc::FtcSettings {
        flatbed_ftc::FtcSettings {
            estimator: self.estimator,
            decision_start_s: self.decision_start_s,
            isolation_window_s: self.isolation_window_s,
            reconfiguration: self.reconfiguration,
            blend_s: self.blend_s,
            isolation_rule: self.isolation_rule,
            decision: Default::default(),
        }
    }
}

impl Scenario {
    /// The earliest fault onset, s, if any fault is injected.
    pub fn first_fault_onset_s(&self) -> Option<f64> {
        self.faults.iter().map(|f| f.onset_s).reduce(f64::min)
    }

    /// Parses a scenario from TOML text; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        let s: Scenario = toml::from_str(text).map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
        s.validate()
            .with_context(|| format!("{origin}: invalid scenario"))?;
        Ok(s)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading scenario {}", path.display()))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Checks values that the types cannot: positive times, a section for the plant.
    pub fn validate(&self) -> Result<()> {
        for (key, v) in [("duration_s", self.duration_s), ("dt_s", self.dt_s)] {
            if !v.is_finite() || v <= 0.0 {
                bail!("key `{key}` must be a positive number of seconds, got {v}");
            }
        }
        if self.dt_s > self.duration_s {
            bail!(
                "key `dt_s` ({}) is longer than `duration_s` ({})",
                self.dt_s,
                self.duration_s
            );
        }
        if self.ftc.margin.is_nan() || self.ftc.margin < 1.0 {
            bail!(
                "key `ftc.margin` must be at least 1, got {}",
                self.ftc.margin
            );
        }
        for (i, f) in self.faults.iter().enumerate() {
            if f.target.rotor().is_some() {
                if self.fidelity != Fidelity::Rapier || f.kind != FaultKind::Multiplicative {
                    bail!(
                        "key `faults[{i}]`: rotor faults are multiplicative and need fidelity = \"rapier\""
                    );
                }
                continue;
            }
            if f.target.site(self.plant).is_none() {
                bail!(
                    "key `faults[{i}].target`: {:?} is not a signal of plant {:?}",
                    f.target,
                    self.plant
                );
            }
        }
        match (self.plant, self.fidelity) {
            (PlantKind::ThreeTank, Fidelity::Rapier) => {
                bail!("key `fidelity`: \"rapier\" is a quadrotor plant")
            }
            (PlantKind::Quadrotor, Fidelity::FluidColumn) => {
                bail!("key `fidelity`: \"fluid-column\" is a three-tank plant")
            }
            _ => {}
        }
        match self.plant {
            PlantKind::Quadrotor => {
                let Some(q) = &self.quadrotor else {
                    bail!("plant = \"quadrotor\" needs a [quadrotor] section")
                };
                if ![5, 7, 9].contains(&q.trajectory.order) {
                    bail!(
                        "key `quadrotor.trajectory.order` must be 5, 7 or 9, got {}",
                        q.trajectory.order
                    );
                }
                if q.limits.thrust_max_n.is_nan()
                    || q.limits.thrust_max_n <= q.model.mass_kg * q.model.g_m_s2
                {
                    bail!("key `quadrotor.limits.thrust_max_n` must exceed the weight m·g");
                }
            }
            PlantKind::ThreeTank => {
                let Some(tt) = &self.three_tank else {
                    bail!("plant = \"three-tank\" needs a [three_tank] section")
                };
                if ![5, 7, 9].contains(&tt.trajectory.order) {
                    bail!(
                        "key `three_tank.trajectory.order` must be 5, 7 or 9, got {}",
                        tt.trajectory.order
                    );
                }
                if tt.noise.level_sigma_m < 0.0 || tt.noise.flow_sigma_m3_s < 0.0 {
                    bail!("keys `three_tank.noise.*` must not be negative");
                }
            }
        }
        Ok(())
    }
}

/// The built-in three-tank scenario, also shipped as `assets/scenarios/three-tank.toml`.
pub const THREE_TANK_TOML: &str = include_str!("../assets/scenarios/three-tank.toml");
/// The built-in default scenario (quadrotor, θ sensor fault in the reconfiguration band),
/// also shipped as `assets/scenarios/quadrotor.toml`.
pub const QUADROTOR_TOML: &str = include_str!("../assets/scenarios/quadrotor.toml");
