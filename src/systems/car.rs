//! The non-holonomic car (thesis Example 1.3, eq. 1.10; sets of Examples 2.5/2.6): states x, y
//! (m, position of P, the middle of the rear axle, in the world ground plane) and heading θ (rad,
//! from the world x axis, counter-clockwise), inputs speed v (m/s) and steering angle φ (rad);
//! flat-output sets z_α = (x, y) and z_β = (y − x·tan θ, θ) (eq. 2.30); the analytical plant
//! (RK4). The model, both reverse maps and their singular sets are in
//! [`flatbed_ftc::models::car`]. Everything the testbed needs to know about the car is in this
//! file.
//!
//! # Reference
//! The thesis' Figs. 1.3/1.4 manoeuvre to x = y = 5 m, planned as in
//! [`CarPath::thesis`](flatbed_ftc::models::car::CarPath::thesis) but with configurable ends,
//! turn, speed and start time ([`CarTrajectory`]): the ends are those of the circular arc from
//! `from_m` to `to_m` whose heading turns by `turn_deg` symmetrically about the chord, driven at
//! `speed_m_s`; a quintic per coordinate joins them, and before `start_s` and after the planned
//! part the car drives the ends' circle with speed and steering held. The reference never stops
//! (both maps are singular at v = 0) and the reference is z_α's reverse map along the planned
//! jets (the planner gives jets, not one polynomial per output:
//! [`FlatSystem::reference_jets`]).
//!
//! z_β is regular only while the car turns (θ̇ ≠ 0) with cos θ ≠ 0. The built-in manoeuvre keeps
//! the heading in about (0.07, 1.15) rad over the whole 10 s run (start 3 s before the arc, which
//! ends at 10.26 s), so β's map does not fail in the decision window; a run whose heading reaches
//! ±π/2 keeps β's last estimate and counts the failures (`flat_map_failures` in the summary).
//! β's estimates degrade as cos θ falls (x = −ż1·cos²θ/θ̇ and z1 = y − x·tan θ amplify the noise
//! by about x/cos²θ): over 10 s its input residuals' thresholds are about 0.7 m/s and 0.4 rad, and
//! five times that if the run went on to 12 s (θ ≈ 1.26 rad).
//!
//! # Controller
//! One LQR with integral action on x and y, on the model linearised at the middle of the planned
//! arc (heading ≈ π/4 for the thesis manoeuvre). The error is taken in world coordinates, so the
//! gain is the design's only while the heading stays near the design heading: along the built-in
//! run the heading moves at most 0.72 rad from it (at t = 0), and the closed loop tracks with
//! noise and with ±10 % wheelbase mismatch (checked by the calibration runs, which must complete, and by
//! `tests/car_reproduction.rs`). A manoeuvre that turns much further needs a gain per heading,
//! which the generic loop's single LQR does not offer.
//!
//! # FDI
//! By the thesis' rule α gives r1x_alpha (θ − θ^α) and r1u_alpha, r2u_alpha (v, φ); β reads x, y
//! and θ and gives only r1u_beta, r2u_beta. The structural table derived from the maps (rows Fx1
//! = x, Fx2 = y, Fx3 = θ, Fu1 = v, Fu2 = φ; columns r1x_alpha, r1u_alpha, r2u_alpha, r1u_beta,
//! r2u_beta) is 11111, 11111, 10011, 01010, 00101: both sets read x and y, so the x and y sensor
//! faults have one signature (detected, not isolable from each other: `Fx1|Fx2`); θ, v and φ
//! faults are isolable. Adding β to α changes no ambiguity class (`flatbed isolability car`):
//! its residuals repeat α's input residuals, with larger thresholds.
//! A θ sensor fault is hidden from the controller with α's fault-free θ^α = atan2(ẏ, ẋ).
//!
//! Scenario section `[car]` ([`CarConfig`]).

use super::check_weights;
use super::plans::{
    DesignStage, ReconfigExperiment, ReconfigMetric, SignatureExperiment, ThesisPlan,
};
use super::{
    FidelityInfo, FlatSystem, MismatchKey, PlannedJets, SystemBox, Typed, check_plant_step,
};
use crate::closed_loop::StateCheck;
use crate::design::DesignOptions;
use crate::scenario::{FaultSection, FieldError, KeyRange, Scenario, check_positive, check_ranges};
use crate::scene::{Attitude, Body, Coord, SceneSpec};
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::analysis::{Candidate, SetOutputs};
use flatbed_ftc::models::car::{
    Car, CarAlphaSet, CarBetaSet, CarBoundary, CarParams, CarPath, idx,
};
use flatbed_ftc::{
    FlatError, FlatOutputSet, FlatPoint, FlatSet, Jet, LqrController, LqrWeights, ReconfigMethod,
    Scalar,
};
use flatbed_physics::{AnalyticalPlant, FaultKind, Plant};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The car's section of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarConfig {
    /// Model parameters the FTC layer and controller are designed with.
    #[serde(default)]
    pub model: CarParams,
    /// Relative deviations of the simulated car from the model. Default none.
    #[serde(default)]
    pub plant_mismatch: CarMismatch,
    /// The planned manoeuvre of z_α = (x, y).
    pub trajectory: CarTrajectory,
    /// LQR weights (states x, y, θ; integrators on x, y; inputs v, φ).
    pub controller: LqrWeights,
    /// Actuator limits.
    pub limits: CarLimits,
    /// Sensor and input noise.
    pub noise: CarNoise,
    /// Maximum internal RK4 step of the analytical plant, s. Default 0.01.
    #[serde(default = "default_car_step")]
    pub plant_step_s: f64,
}

fn default_car_step() -> f64 {
    0.01
}

/// Relative deviations of the simulated car's parameters from the model's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CarMismatch {
    /// Relative change of the wheelbase l (0.1: the plant's is 10 % longer).
    pub wheelbase: f64,
}

/// The planned manoeuvre: a circular arc's end conditions joined by one quintic per coordinate
/// (see the [module docs](self)), world frame, forward travel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarTrajectory {
    /// Time the car passes `from_m` (start of the planned part), s; before it the car drives the
    /// start's circle.
    pub start_s: f64,
    /// Start position (x, y) of P, m. Thesis: (0, 0).
    pub from_m: [f64; 2],
    /// End position (x, y) of P, m. Thesis: (5, 5).
    pub to_m: [f64; 2],
    /// Heading change over the arc, degrees (positive: a left turn), at most 180 in magnitude
    /// and not 0 (z_β is singular when driving straight). Built-in: 45 (heading π/8 → 3π/8).
    pub turn_deg: f64,
    /// Speed along the arc and at both ends, m/s (forward: positive). Built-in: 1.
    pub speed_m_s: f64,
}

impl CarTrajectory {
    /// The planned path for the model `params`: `from_m` at `start_s` with heading χ − turn/2 to
    /// `to_m` with heading χ + turn/2 (χ the chord's direction), radius R = chord/(2·sin|turn/2|),
    /// steering ±atan(l/R), duration R·|turn|/speed.
    pub fn path(&self, params: CarParams) -> Result<CarPath> {
        let turn = self.turn_deg.to_radians();
        let (dx, dy) = (self.to_m[0] - self.from_m[0], self.to_m[1] - self.from_m[1]);
        let chord = dx.hypot(dy);
        let chi = dy.atan2(dx);
        let radius = chord / (2.0 * (turn / 2.0).abs().sin());
        let steering = (params.wheelbase_m / radius).atan() * turn.signum();
        let at = |p: [f64; 2], heading_rad: f64| CarBoundary {
            x_m: p[0],
            y_m: p[1],
            heading_rad,
            speed_m_s: self.speed_m_s,
            steering_rad: steering,
        };
        let duration = radius * turn.abs() / self.speed_m_s;
        Ok(CarPath::plan(
            params,
            self.start_s,
            duration,
            at(self.from_m, chi - turn / 2.0),
            at(self.to_m, chi + turn / 2.0),
        )?)
    }
}

/// Actuator limits of the car.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarLimits {
    /// Largest speed, m/s (the smallest is 0: forward travel only).
    pub speed_max_m_s: f64,
    /// Largest |φ|, rad (below π/2).
    pub steering_max_rad: f64,
}

/// White noise on the car's measurements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarNoise {
    /// Position sensors (x, y), m.
    pub position_sigma_m: f64,
    /// Heading sensor, rad.
    pub heading_sigma_rad: f64,
    /// Measured speed, m/s.
    pub speed_sigma_m_s: f64,
    /// Measured steering angle, rad.
    pub steering_sigma_rad: f64,
}

/// The car as a [`FlatSystem`]: 3 states, 2 inputs, jets up to the 2nd derivative, estimators
/// with a 2nd-order low-pass filter, integrators on x and y.
#[derive(Debug, Clone, Copy, Default)]
pub struct CarSystem;

/// The registry entry.
pub fn system() -> SystemBox {
    Typed::<CarSystem, 3, 2, 3, 5, 2>::boxed(CarSystem)
}

/// The fault of each experiment row, additive steps: +0.5 m on x or y (a position fix jumping by
/// half a metre, 250 σ of the built-in position noise), +0.1 rad (5.7°) on θ (a compass bias),
/// +0.2 m/s on v (20 % of the cruise speed: a miscalibrated speed loop), +0.15 rad (8.6°) on φ
/// (a misaligned steering linkage; r2u_alpha's threshold is about 0.1 rad, set by the noise of
/// θ̇^α, which needs second derivatives of the measured position).
fn thesis_fault_at(target: &str, onset_s: f64) -> Result<FaultSection> {
    let amplitude = match target {
        "x" | "y" => 0.5,
        "theta" => 0.1,
        "v" => 0.2,
        "phi" => 0.15,
        other => bail!("no thesis fault on `{other}`"),
    };
    Ok(FaultSection::step(
        target,
        FaultKind::Additive,
        amplitude,
        onset_s,
    ))
}

impl FlatSystem<3, 2, 3, 5, 2> for CarSystem {
    type Config = CarConfig;
    type Model = Car;

    fn id(&self) -> &'static str {
        "car"
    }

    fn title(&self) -> &'static str {
        "Non-holonomic car (thesis Ex. 1.3, 2.5, 2.6): position and heading; speed and steering"
    }

    fn builtin_scenario(&self) -> &'static str {
        include_str!("../../assets/scenarios/car.toml")
    }

    fn model(&self, cfg: &CarConfig) -> Car {
        Car(cfg.model)
    }

    fn check(&self, cfg: &CarConfig, sc: &Scenario) -> Result<(), FieldError> {
        check_ranges(&RANGES, cfg)?;
        let t = &cfg.trajectory;
        if (t.to_m[0] - t.from_m[0]).hypot(t.to_m[1] - t.from_m[1]) < 1e-3 {
            return Err(FieldError::new(
                "trajectory.to_m",
                "must be at least 1 mm from `from_m` (the arc needs a chord)",
            ));
        }
        if !(t.turn_deg.is_finite() && t.turn_deg != 0.0 && t.turn_deg.abs() <= 180.0) {
            return Err(FieldError::new(
                "trajectory.turn_deg",
                format!(
                    "must be a non-zero number of degrees in [-180, 180] (z_beta is singular \
                     when driving straight), got {}",
                    t.turn_deg
                ),
            ));
        }
        let l = &cfg.limits;
        check_positive(
            "trajectory.speed_m_s",
            t.speed_m_s,
            l.speed_max_m_s,
            "m/s (at most limits.speed_max_m_s)",
        )?;
        let path = t
            .path(cfg.model)
            .map_err(|e| FieldError::new("trajectory", format!("cannot be planned: {e}")))?;
        let (steering, heading) = reference_extremes(&path, cfg, sc.duration_s)
            .map_err(|e| FieldError::new("trajectory", e.to_string()))?;
        if heading >= PI - 1e-3 {
            return Err(FieldError::new(
                "trajectory",
                format!(
                    "takes the heading to |theta| = {heading:.4} rad within the run; it must stay                      inside (-pi, pi) (theta^alpha is atan2's principal value)"
                ),
            ));
        }
        if steering > l.steering_max_rad {
            return Err(FieldError::new(
                "limits.steering_max_rad",
                format!(
                    "is below the reference's largest steering angle {steering:.4} rad over the run"
                ),
            ));
        }
        check_weights(&cfg.controller, [3, 2, 2])?;
        check_plant_step("plant_step_s", sc, cfg.plant_step_s)?;
        Ok(())
    }

    fn flat_sets(&self, cfg: &CarConfig) -> Vec<Box<dyn FlatSet<3, 2, 3>>> {
        vec![
            Box::new(ForwardAlpha(CarAlphaSet(cfg.model))),
            Box::new(CarBetaSet(cfg.model)),
        ]
    }

    fn reference_jets(&self, cfg: &CarConfig) -> Result<PlannedJets<2, 3>> {
        let path = cfg.trajectory.path(cfg.model)?;
        Ok(Box::new(move |t| path.alpha_jet(t)))
    }

    /// The planned part of the manoeuvre (Figs. 1.3/1.4: x, y, θ, v, φ from z_α's reverse map),
    /// every 0.1 s from the arc's start to its end at `to_m`.
    fn motion_plan_times(&self, cfg: &CarConfig) -> Option<(String, Vec<f64>)> {
        let path = cfg.trajectory.path(cfg.model).ok()?;
        let (t0, t1) = (path.t0_s(), path.t_end_s());
        let t = &cfg.trajectory;
        let n = ((t1 - t0) / 0.1).ceil().clamp(1.0, 1e5) as usize;
        Some((
            format!(
                "motion planning by z_alpha = (x, y) from ({}, {}) m to ({}, {}) m, turning {}° at \
                 {} m/s (thesis Figs. 1.3/1.4)",
                t.from_m[0], t.from_m[1], t.to_m[0], t.to_m[1], t.turn_deg, t.speed_m_s
            ),
            (0..=n)
                .map(|i| t0 + (t1 - t0) * i as f64 / n as f64)
                .collect(),
        ))
    }

    /// z_β as a candidate for the flatness search (z_α is the state subset (x, y)).
    fn candidates(&self, cfg: &CarConfig) -> Vec<Box<dyn Candidate<Car, 3, 2>>> {
        vec![Box::new(SetOutputs::<_, 3>::new(CarBetaSet(cfg.model)))]
    }

    fn probe_times(&self, cfg: &CarConfig) -> Vec<f64> {
        let (t0, t1) = cfg
            .trajectory
            .path(cfg.model)
            .map_or((0.0, 0.0), |p| (p.t0_s(), p.t_end_s()));
        (0..=10)
            .map(|i| t0 + (t1 - t0) * (0.05 + 0.09 * f64::from(i)))
            .collect()
    }

    /// Exact jets of both sets along the planned path ([`CarPath::alpha_jet`],
    /// [`CarPath::beta_jet`]).
    fn probe_jets(&self, cfg: &CarConfig) -> Result<Vec<Vec<Jet<2, 3>>>> {
        let path = cfg.trajectory.path(cfg.model)?;
        let times = self.probe_times(cfg);
        Ok(vec![
            times.iter().map(|&t| path.alpha_jet(t)).collect(),
            times.iter().map(|&t| path.beta_jet(t)).collect(),
        ])
    }

    /// LQR on the model linearised at the middle of the planned arc, integrators on x and y.
    fn controller(&self, cfg: &CarConfig, dt_s: f64) -> Result<LqrController<3, 2, 2>> {
        let path = cfg.trajectory.path(cfg.model)?;
        let mid = operating_point(&path, cfg)?;
        let (u_min, u_max) = self.input_limits(cfg);
        Ok(LqrController::<3, 2, 2>::design(
            &Car(cfg.model),
            &mid.x,
            &mid.u,
            [idx::X, idx::Y],
            &cfg.controller,
            SVector::from(u_min),
            SVector::from(u_max),
            dt_s,
        )?)
    }

    fn input_limits(&self, cfg: &CarConfig) -> ([f64; 2], [f64; 2]) {
        let l = &cfg.limits;
        (
            [0.0, -l.steering_max_rad],
            [l.speed_max_m_s, l.steering_max_rad],
        )
    }

    fn sensor_noise(&self, cfg: &CarConfig) -> [f64; 3] {
        let n = &cfg.noise;
        [n.position_sigma_m, n.position_sigma_m, n.heading_sigma_rad]
    }

    fn input_noise(&self, cfg: &CarConfig) -> [f64; 2] {
        [cfg.noise.speed_sigma_m_s, cfg.noise.steering_sigma_rad]
    }

    fn fidelities(&self) -> Vec<FidelityInfo> {
        vec![FidelityInfo {
            name: "analytical",
            about: "the thesis model (eq. 1.10), RK4",
        }]
    }

    fn plant(
        &self,
        cfg: &CarConfig,
        fidelity: &str,
        start: &FlatPoint<3, 2>,
        _plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<3, 2>>> {
        let params = CarParams {
            wheelbase_m: cfg.model.wheelbase_m * (1.0 + cfg.plant_mismatch.wheelbase),
        };
        match fidelity {
            "analytical" => Ok(Box::new(AnalyticalPlant::new(
                Car(params),
                start.x,
                cfg.plant_step_s,
            ))),
            other => bail!("the car has no `{other}` plant"),
        }
    }

    /// The car on an unbounded plane has no state limit (non-finite states end the run in the
    /// plant).
    fn state_check(&self, _cfg: &CarConfig) -> StateCheck<3> {
        Box::new(|_x: &SVector<f64, 3>, _t_s: f64| Ok(()))
    }

    fn monitored_states(&self) -> Vec<usize> {
        vec![idx::X, idx::Y, idx::THETA]
    }

    fn monitored_inputs(&self) -> Vec<usize> {
        vec![idx::V, idx::PHI]
    }

    fn mismatch(&self) -> Vec<MismatchKey> {
        vec![MismatchKey {
            name: "wheelbase",
            path: "plant_mismatch.wheelbase".to_string(),
            about: "relative change of the simulated car's wheelbase",
        }]
    }

    fn position_states(&self) -> Vec<usize> {
        vec![idx::X, idx::Y]
    }

    /// A car on the ground (z = 0), heading θ about the world z axis.
    fn scene(&self, cfg: &CarConfig) -> SceneSpec {
        SceneSpec::Vehicle {
            body: Body::Car,
            position: [
                Coord::State(idx::X),
                Coord::State(idx::Y),
                Coord::Fixed(0.0),
            ],
            attitude: Attitude::Yaw(idx::THETA),
            size_m: cfg.model.wheelbase_m,
            steering: Some(idx::PHI),
        }
    }

    fn thesis_fault(
        &self,
        _cfg: &CarConfig,
        _sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection> {
        thesis_fault_at(target, onset_s)
    }

    /// Additive faults on every monitored sensor and actuator (one signature table, sets α and
    /// β), and the θ sensor fault without and with reconfiguration by both methods, compared by
    /// the final position error; its chart draws x, y and θ with their reference (the planned
    /// motion of Fig. 1.3). The onset is the scenario's fault onset (built-in: 6 s, mid-arc).
    fn thesis(&self, _cfg: &CarConfig, base: &Scenario) -> Result<Option<ThesisPlan>> {
        let onset = base.first_fault_onset_s().ok_or_else(|| {
            anyhow!(
                "{}: the car's experiments take the onset of its fault",
                base.name
            )
        })?;
        let rows = ["x", "y", "theta", "v", "phi"]
            .iter()
            .map(|t| thesis_fault_at(t, onset))
            .collect::<Result<Vec<_>>>()?;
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
                name: "car".into(),
                scenario: base.clone(),
                options: DesignOptions {
                    calibration_seeds: 6,
                    training_seeds: 1,
                },
                signature: vec![SignatureExperiment {
                    id: "car/additive".into(),
                    rows,
                    relative_size: false,
                }],
                reconfiguration: vec![ReconfigExperiment {
                    id: "car/additive/Fx3".into(),
                    fault: thesis_fault_at("theta", onset)?,
                    metric: ReconfigMetric::FinalDistance {
                        states: &[idx::X, idx::Y],
                    },
                    compared: vec![idx::X, idx::Y, idx::THETA],
                    as_error: false,
                }],
                strategy: Vec::new(),
                preferred,
                other,
            }],
        }))
    }
}

/// z_α = (x, y) on the forward branch with θ = atan2(ẏ, ẋ) in (−π, π] at every tick.
///
/// [`CarAlphaSet`]'s `reverse_near` follows the branch of the last estimate (θ continuous past
/// ±π, a reversing car stays reversing). The FTC layer starts its derivative estimators at rest,
/// so on a car that already drives at t = 0 the first velocity estimates point anywhere, and the
/// branch followed through that start-up transient ends π (reversing) or 2π off in some noise
/// realisations: a permanent r1x_alpha of π or 2π. The car here drives forward only
/// (`limits`: v ≥ 0) and its configuration keeps the heading inside (−π, π) over the run, so
/// the principal forward branch is the right one at every tick.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ForwardAlpha(CarAlphaSet);

impl FlatOutputSet<3, 2, 3> for ForwardAlpha {
    fn name(&self) -> &'static str {
        FlatOutputSet::name(&self.0)
    }

    fn output_units(&self) -> [&'static str; 2] {
        FlatOutputSet::output_units(&self.0)
    }

    fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
        self.0.h(x)
    }

    fn reverse(&self, jet: &Jet<2, 3>) -> Result<FlatPoint<3, 2>, FlatError> {
        FlatOutputSet::reverse(&self.0, jet)
    }
}

/// The reference point at the middle of the planned arc (the LQR's operating point).
fn operating_point(path: &CarPath, cfg: &CarConfig) -> Result<FlatPoint<3, 2>> {
    let t = 0.5 * (path.t0_s() + path.t_end_s());
    FlatOutputSet::reverse(&CarAlphaSet(cfg.model), &path.alpha_jet(t))
        .with_context(|| format!("the reference is infeasible at t = {t} s"))
}

/// The largest |φ| and |θ| (rad) of the reference over [0, duration_s], sampled every 10 ms,
/// or why the reference is infeasible there.
fn reference_extremes(path: &CarPath, cfg: &CarConfig, duration_s: f64) -> Result<(f64, f64)> {
    let alpha = CarAlphaSet(cfg.model);
    let n = (duration_s / 0.01).ceil().clamp(1.0, 1e6) as usize;
    let (mut steering, mut heading): (f64, f64) = (0.0, 0.0);
    for i in 0..=n {
        let t = duration_s * i as f64 / n as f64;
        let p = FlatOutputSet::reverse(&alpha, &path.alpha_jet(t))
            .with_context(|| format!("the reference is infeasible at t = {t:.2} s"))?;
        steering = steering.max(p.u[idx::PHI].abs());
        heading = heading.max(p.x[idx::THETA].abs());
    }
    Ok((steering, heading))
}

/// The documented ranges of the car's section (keys relative to `[car]`); the reference speed
/// must also be at most `limits.speed_max_m_s`, the planned steering within
/// `limits.steering_max_rad`, `plant_step_s` in (0, `dt_s`] and the integration steps per tick
/// within [`crate::limits::SUBSTEPS`].
pub const RANGES: [KeyRange; 14] = [
    KeyRange::positive("model.wheelbase_m", 100.0, "m"),
    KeyRange::closed("plant_mismatch.wheelbase", -0.9, 10.0, "(relative)"),
    KeyRange::closed("trajectory.start_s", 0.0, 1e7, "s"),
    KeyRange::closed("trajectory.from_m", -1e6, 1e6, "m"),
    KeyRange::closed("trajectory.to_m", -1e6, 1e6, "m"),
    KeyRange::closed("trajectory.turn_deg", -180.0, 180.0, "deg (not 0)"),
    KeyRange::positive("trajectory.speed_m_s", 1e3, "m/s"),
    KeyRange::positive("limits.speed_max_m_s", 1e3, "m/s"),
    KeyRange::positive("limits.steering_max_rad", PI / 2.0 - 1e-3, "rad"),
    KeyRange::closed("noise.position_sigma_m", 0.0, 100.0, "m"),
    KeyRange::closed("noise.heading_sigma_rad", 0.0, 1.0, "rad"),
    KeyRange::closed("noise.speed_sigma_m_s", 0.0, 100.0, "m/s"),
    KeyRange::closed("noise.steering_sigma_rad", 0.0, 1.0, "rad"),
    KeyRange::positive("plant_step_s", 10.0, "s"),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis_trajectory(start_s: f64) -> CarTrajectory {
        CarTrajectory {
            start_s,
            from_m: [0.0, 0.0],
            to_m: [5.0, 5.0],
            turn_deg: 45.0,
            speed_m_s: 1.0,
        }
    }

    #[test]
    fn the_configured_arc_is_the_thesis_path() {
        let p = CarParams::default();
        let mine = thesis_trajectory(0.0).path(p).expect("plans");
        let thesis = CarPath::thesis(p).expect("plans");
        assert!((mine.t_end_s() - thesis.t_end_s()).abs() < 1e-12);
        for i in 0..=40 {
            let t = -2.0 + 0.3 * f64::from(i);
            let (a, b) = (mine.position_jet(t), thesis.position_jet(t));
            for r in 0..2 {
                for k in 0..4 {
                    assert!(
                        (a[r][k] - b[r][k]).abs() < 1e-9,
                        "t {t}, row {r}, order {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_builtin_run_keeps_beta_regular_and_near_the_design_heading() {
        // Heading within (0, π/2) with margin, and the yaw rate away from zero, over the whole
        // built-in run: β's map is regular everywhere the FTC layer decides.
        let sc = crate::systems::scenario_of(crate::systems::builtin("car").expect("registered"))
            .expect("built-in scenario");
        let cfg: CarConfig =
            crate::scenario::typed(toml::Value::Table(sc.system.clone())).expect("section");
        let path = cfg.trajectory.path(cfg.model).expect("plans");
        let design = operating_point(&path, &cfg).expect("regular").x[idx::THETA];
        let beta = CarBetaSet(cfg.model);
        for i in 0..=1200 {
            let t = sc.duration_s * f64::from(i) / 1200.0;
            let p = FlatOutputSet::reverse(&CarAlphaSet(cfg.model), &path.alpha_jet(t))
                .expect("α regular");
            let th = p.x[idx::THETA];
            assert!(th > 0.05 && th < 1.3, "t {t}: θ {th}");
            assert!(
                (th - design).abs() < 0.75,
                "t {t}: θ {th} vs design {design}"
            );
            let q = FlatOutputSet::reverse(&beta, &path.beta_jet(t)).expect("β regular");
            assert!(
                (q.x - p.x).norm() < 1e-9 && (q.u - p.u).norm() < 1e-9,
                "t {t}"
            );
        }
    }
}
