//! The three-tank process (thesis section 3.3): levels x1, x2, x3 (m) of three tanks in a row,
//! pumps u1, u2 (m³/s) into tanks 1 and 2; flat-output sets z_α = (x1, x3) and z_β = (x2, x3);
//! plants: the analytical model (RK4) and the fluid-column plant (water columns in the pipes, pump
//! lag, overflow). Everything the testbed needs to know about it is in this file.
//!
//! Scenario section `[three_tank]` ([`ThreeTankConfig`]): `model` (the design parameters),
//! `plant_mismatch` (relative deviations of the plant's flow coefficients), `trajectory` (the
//! rest-to-rest move of x1 and x3), `controller` (LQR weights), `noise`, `plant_step_s`,
//! `fluid_column` (the higher-fidelity plant's own parameters).

use super::plans::{
    DesignStage, ReconfigExperiment, ReconfigMetric, SignatureExperiment, ThesisPlan,
};
use super::{
    FidelityInfo, FlatSystem, MismatchKey, SystemBox, Typed, Variation, check_plant_step,
    check_substeps, check_weights,
};
use crate::closed_loop::StateCheck;
use crate::design::DesignOptions;
use crate::scenario::{
    FaultSection, FieldError, FlatCase, KeyRange, Scenario, check_range, check_ranges,
};
use crate::scene::{SceneSpec, Vessels};
use anyhow::{Context, Result, bail};
use flatbed_ftc::analysis::{
    Candidate, NumericFlatSet, Region, SetOutputs, StateSubset, jet_equations, jet_unknowns,
};
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{
    CandidateSensor, DisturbanceChannel, FlatSet, Jet, LqrController, LqrWeights, Polynomial,
    ReconfigMethod, TimeSeries, UnknownInputs,
};
use flatbed_physics::{
    AnalyticalPlant, FaultKind, FluidColumnTanks, FluidTanksParams, Plant, PlantFailure,
};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// The three-tank's section of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreeTankConfig {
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
    /// coefficients are the model's with `plant_mismatch` applied. Its `tank_height_m` is also
    /// the height the analytical plant's levels must stay under.
    #[serde(default)]
    pub fluid_column: FluidTanksParams,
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

/// The three-tank process as a [`FlatSystem`]: 3 states, 2 inputs, jets up to the 2nd
/// derivative, estimators with a 2nd-order low-pass filter, integrators on x1 and x2.
#[derive(Debug, Clone, Copy, Default)]
pub struct ThreeTankSystem;

/// The registry entry.
pub fn system() -> SystemBox {
    Typed::<ThreeTankSystem, 3, 2, 3, 5, 2>::boxed(ThreeTankSystem)
}

/// The thesis' fault sizes (section 3.3.3): +8 cm on a level sensor, +0.8e-5 m³/s on a pump; a
/// 20 % loss (multiplicative) on either.
fn thesis_size(target: &str, kind: FaultKind) -> f64 {
    match (kind, target) {
        (FaultKind::Multiplicative, _) => -0.2,
        (FaultKind::Additive, "u1" | "u2") => 0.8e-5,
        (FaultKind::Additive, _) => 0.08,
    }
}

fn fault(target: &str, kind: FaultKind, onset_s: f64) -> FaultSection {
    FaultSection::step(target, kind, thesis_size(target, kind), onset_s)
}

impl FlatSystem<3, 2, 3, 5, 2> for ThreeTankSystem {
    type Config = ThreeTankConfig;
    type Model = ThreeTank;

    fn id(&self) -> &'static str {
        "three-tank"
    }

    fn title(&self) -> &'static str {
        "Three-tank process (thesis §3.3): levels x1..x3, pumps u1, u2"
    }

    fn builtin_scenario(&self) -> &'static str {
        include_str!("../../assets/scenarios/three-tank.toml")
    }

    fn model(&self, cfg: &ThreeTankConfig) -> ThreeTank {
        ThreeTank(cfg.model)
    }

    fn check(&self, cfg: &ThreeTankConfig, sc: &Scenario) -> Result<(), FieldError> {
        check_ranges(&RANGES, cfg)?;
        let tr = &cfg.trajectory;
        if ![5, 7, 9].contains(&tr.order) {
            return Err(FieldError::new(
                "trajectory.order",
                format!("must be 5, 7 or 9, got {}", tr.order),
            ));
        }
        let h = cfg.fluid_column.tank_height_m;
        for (k, v) in [("trajectory.x1_m", tr.x1_m), ("trajectory.x3_m", tr.x3_m)] {
            for (i, l) in v.iter().enumerate() {
                check_range(
                    &format!("{k}[{i}]"),
                    *l,
                    0.0..=h,
                    "m (up to fluid_column.tank_height_m)",
                )?;
            }
        }
        check_weights(&cfg.controller, [3, 2, 2])?;
        check_plant_step("plant_step_s", sc, cfg.plant_step_s)?;
        if sc.fidelity.as_str() == "fluid-column" {
            check_substeps("fluid_column.max_step_s", sc, cfg.fluid_column.max_step_s)?;
            // Short, wide pipes or small orifices shorten the plant's step further.
            let stiff = fluid_params(cfg).stiffest_step_s();
            check_substeps("fluid_column.pipes", sc, stiff).map_err(|e| FieldError {
                message: format!(
                    "the water columns need steps of {stiff:.3e} s (lengthen the pipes or \
                     narrow them): {}",
                    e.message
                ),
                ..e
            })?;
        }
        if sc
            .system
            .get("fluid_column")
            .and_then(|f| f.get("tank"))
            .is_some()
        {
            return Err(FieldError::new(
                "fluid_column.tank",
                "is taken from `model` (with `plant_mismatch` applied); remove it",
            ));
        }
        if let Err(e) = fluid_params(cfg).validate() {
            return Err(FieldError::new(
                &format!("fluid_column.{}", e.name),
                e.to_string(),
            ));
        }
        Ok(())
    }

    fn flat_sets(&self, cfg: &ThreeTankConfig) -> Vec<Box<dyn FlatSet<3, 2, 3>>> {
        vec![Box::new(AlphaSet(cfg.model)), Box::new(BetaSet(cfg.model))]
    }

    fn reference_polynomials(&self, cfg: &ThreeTankConfig) -> Result<[Polynomial; 2]> {
        let tr = &cfg.trajectory;
        let p1 =
            Polynomial::rest_to_rest(tr.start_s, tr.duration_s, tr.x1_m[0], tr.x1_m[1], tr.order)?;
        let p3 =
            Polynomial::rest_to_rest(tr.start_s, tr.duration_s, tr.x3_m[0], tr.x3_m[1], tr.order)?;
        Ok([p1, p3])
    }

    fn probe_times(&self, cfg: &ThreeTankConfig) -> Vec<f64> {
        let tr = &cfg.trajectory;
        (0..=10)
            .map(|i| tr.start_s + tr.duration_s * (0.05 + 0.09 * f64::from(i)))
            .collect()
    }

    /// α's jets come from the reference; β's (x2, x3) take x2's derivatives by central
    /// differences of α's map along time and x3's exactly from the reference.
    fn probe_jets(&self, cfg: &ThreeTankConfig) -> Result<Vec<Vec<Jet<2, 3>>>> {
        let polys = self.reference_polynomials(cfg)?;
        let alpha = AlphaSet(cfg.model);
        let jet = |t: f64| Jet::<2, 3>::from_fn(|r, c| polys[r].eval(t, c));
        let x2 = |t: f64| {
            flatbed_ftc::FlatOutputSet::reverse(&alpha, &jet(t))
                .map(|p| p.x[1])
                .with_context(|| format!("reference infeasible at t = {t} s"))
        };
        let (mut ja, mut jb) = (Vec::new(), Vec::new());
        for t in self.probe_times(cfg) {
            let a = jet(t);
            let h = 1e-2;
            let (x, xp, xm) = (x2(t)?, x2(t + h)?, x2(t - h)?);
            jb.push(Jet::<2, 3>::from_row_slice(&[
                x,
                (xp - xm) / (2.0 * h),
                (xp - 2.0 * x + xm) / (h * h),
                a[(1, 0)],
                a[(1, 1)],
                a[(1, 2)],
            ]));
            ja.push(a);
        }
        Ok(vec![ja, jb])
    }

    /// LQR at the end of the manoeuvre (its steady state), integrators on x1 and x2.
    fn controller(&self, cfg: &ThreeTankConfig, dt_s: f64) -> Result<LqrController<3, 2, 2>> {
        let m = cfg.model;
        let tr = &cfg.trajectory;
        let end = m
            .steady_state_alpha(tr.x1_m[1], tr.x3_m[1])
            .context("final levels infeasible")?;
        let (u_min, u_max) = self.input_limits(cfg);
        Ok(LqrController::<3, 2, 2>::design(
            &ThreeTank(m),
            &end.x,
            &end.u,
            [0, 1],
            &cfg.controller,
            SVector::from(u_min),
            SVector::from(u_max),
            dt_s,
        )?)
    }

    fn input_limits(&self, cfg: &ThreeTankConfig) -> ([f64; 2], [f64; 2]) {
        ([0.0; 2], [cfg.model.pump_max_m3_s; 2])
    }

    fn sensor_noise(&self, cfg: &ThreeTankConfig) -> [f64; 3] {
        [cfg.noise.level_sigma_m; 3]
    }

    fn input_noise(&self, cfg: &ThreeTankConfig) -> [f64; 2] {
        [cfg.noise.flow_sigma_m3_s; 2]
    }

    fn fidelities(&self) -> Vec<FidelityInfo> {
        vec![
            FidelityInfo {
                name: "analytical",
                about: "the thesis model, RK4",
            },
            FidelityInfo {
                name: "fluid-column",
                about: "water columns with inertia in the pipes, pump lag, overflow and running dry",
            },
        ]
    }

    fn high_fidelity(&self) -> Option<&'static str> {
        Some("fluid-column")
    }

    fn plant(
        &self,
        cfg: &ThreeTankConfig,
        fidelity: &str,
        start: &flatbed_ftc::FlatPoint<3, 2>,
        _plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<3, 2>>> {
        match fidelity {
            "analytical" => Ok(Box::new(AnalyticalPlant::new(
                ThreeTank(plant_params(cfg)),
                start.x,
                cfg.plant_step_s,
            ))),
            "fluid-column" => Ok(Box::new(FluidColumnTanks::new(
                fluid_params(cfg),
                &start.x,
                &start.u,
            )?)),
            other => bail!("three-tank has no `{other}` plant"),
        }
    }

    fn state_check(&self, cfg: &ThreeTankConfig) -> StateCheck<3> {
        let height = cfg.fluid_column.tank_height_m;
        Box::new(move |x: &SVector<f64, 3>, t_s: f64| {
            for (i, &l) in x.iter().enumerate() {
                if !(0.0..=height).contains(&l) {
                    return Err(PlantFailure::LevelOutOfRange {
                        tank: i + 1,
                        level_m: l,
                        t_s,
                    });
                }
            }
            Ok(())
        })
    }

    fn monitored_states(&self) -> Vec<usize> {
        vec![0, 1, 2]
    }

    fn monitored_inputs(&self) -> Vec<usize> {
        vec![0, 1]
    }

    fn mismatch(&self) -> Vec<MismatchKey> {
        vec![
            MismatchKey {
                name: "az1",
                path: "plant_mismatch.az1".to_string(),
                about: "relative change of the plant's outflow coefficient tank 1 → 3",
            },
            MismatchKey {
                name: "az2",
                path: "plant_mismatch.az2".to_string(),
                about: "relative change of the plant's outflow coefficient of tank 2",
            },
            MismatchKey {
                name: "az3",
                path: "plant_mismatch.az3".to_string(),
                about: "relative change of the plant's outflow coefficient tank 3 → 2",
            },
        ]
    }

    /// Thesis 2.5.4: az1 and az3 each ±10 % alone, then both +10 % and both −10 %.
    fn calibration(&self) -> Vec<Variation> {
        let a1 = "plant_mismatch.az1";
        let a3 = "plant_mismatch.az3";
        vec![
            Variation::new("az1+10%", &[(a1, 0.1), (a3, 0.0)]),
            Variation::new("az1-10%", &[(a1, -0.1), (a3, 0.0)]),
            Variation::new("az3+10%", &[(a1, 0.0), (a3, 0.1)]),
            Variation::new("az3-10%", &[(a1, 0.0), (a3, -0.1)]),
            Variation::new("all+10%", &[(a1, 0.1), (a3, 0.1)]),
            Variation::new("all-10%", &[(a1, -0.1), (a3, -0.1)]),
        ]
    }

    fn scene(&self, cfg: &ThreeTankConfig) -> SceneSpec {
        SceneSpec::Tanks(Vessels::three_tank(
            [0, 1, 2],
            [0, 1],
            cfg.fluid_column.tank_height_m,
        ))
    }

    fn thesis_fault(
        &self,
        _cfg: &ThreeTankConfig,
        _sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection> {
        Ok(fault(target, FaultKind::Additive, onset_s))
    }

    /// Tables 3.4/3.5 (cases A and B, additive and multiplicative faults on every sensor and
    /// pump, onset 250 s) and the reconfiguration of Figs. 3.37/3.38: the sensor whose fault-free
    /// flat estimate exists (x2 in case A, x1 in case B), without and with both methods.
    fn thesis(&self, _cfg: &ThreeTankConfig, base: &Scenario) -> Result<Option<ThesisPlan>> {
        let onset = 250.0;
        let targets = ["x1", "x2", "x3", "u1", "u2"];
        let mut designs = Vec::new();
        for (case, name, reconf) in [(FlatCase::A, "case-a", "x2"), (FlatCase::B, "case-b", "x1")] {
            let mut sc = base.clone();
            sc.ftc.case = Some(case);
            sc.ftc.sets = None;
            let mut signature = Vec::new();
            let mut reconfiguration = Vec::new();
            for kind in [FaultKind::Additive, FaultKind::Multiplicative] {
                signature.push(SignatureExperiment {
                    id: format!("three-tank/{name}/{kind}"),
                    rows: targets.iter().map(|t| fault(t, kind, onset)).collect(),
                    relative_size: kind == FaultKind::Multiplicative,
                });
                let label = if reconf == "x2" { "Fx2" } else { "Fx1" };
                reconfiguration.push(ReconfigExperiment {
                    id: format!("three-tank/{name}/{kind}/{label}"),
                    fault: fault(reconf, kind, onset),
                    metric: ReconfigMetric::FinalAbsError {
                        state: if reconf == "x2" { 1 } else { 0 },
                    },
                    compared: vec![if reconf == "x2" { 1 } else { 0 }],
                    as_error: false,
                });
            }
            designs.push(DesignStage {
                name: name.to_string(),
                scenario: sc,
                options: DesignOptions {
                    calibration_seeds: 2,
                    training_seeds: 1,
                },
                signature,
                reconfiguration,
                strategy: Vec::new(),
                preferred: base.ftc.reconfiguration,
                other: match base.ftc.reconfiguration {
                    ReconfigMethod::MeasurementMinusFault => ReconfigMethod::FlatEstimate,
                    _ => ReconfigMethod::MeasurementMinusFault,
                },
            });
        }
        Ok(Some(ThesisPlan { designs }))
    }

    /// Levels ordered x1 > x3 > x2 > 0 around the manoeuvre (one regime of the signed roots),
    /// pump flows inside their range, slow input derivatives.
    fn operating_region(&self, cfg: &ThreeTankConfig) -> Result<Region<3, 2>> {
        let tr = &cfg.trajectory;
        let lo = |v: [f64; 2]| v[0].min(v[1]);
        let hi = |v: [f64; 2]| v[0].max(v[1]);
        let x3_hi = hi(tr.x3_m);
        let x2_hi = cfg
            .model
            .steady_state_alpha(tr.x1_m[1], tr.x3_m[1])
            .map_or(0.5 * x3_hi, |p| p.x[1]);
        let q = cfg.model.pump_max_m3_s;
        Ok(Region {
            x_min: [hi(tr.x3_m) + 0.02, 0.25 * x2_hi, lo(tr.x3_m) - 0.02],
            x_max: [hi(tr.x1_m) + 0.1, x2_hi * 1.5, x3_hi],
            u_min: [0.1 * q; 2],
            u_max: [q; 2],
            u_rate_max: [0.01 * q; 2],
        })
    }

    /// Unmeasured inflows and leaks of each tank, with flow meters on the pumps as candidate
    /// sensors (`TankDisturbances`).
    fn unknown_inputs(&self, cfg: &ThreeTankConfig) -> Option<Box<dyn UnknownInputs<3, 2>>> {
        Some(Box::new(TankDisturbances(cfg.model)))
    }

    fn candidates(&self, cfg: &ThreeTankConfig) -> Vec<Box<dyn Candidate<ThreeTank, 3, 2>>> {
        vec![
            Box::new(SetOutputs::<_, 3>::new(AlphaSet(cfg.model))),
            Box::new(SetOutputs::<_, 3>::new(BetaSet(cfg.model))),
        ]
    }

    /// α and β with reverse maps solved from f and h (scales: levels 0.5 m, flows 1e-4 m³/s).
    fn numeric_sets(&self, cfg: &ThreeTankConfig) -> Result<Vec<Box<dyn FlatSet<3, 2, 3>>>> {
        const NW: usize = jet_unknowns(3, 2, 3);
        const NJ: usize = jet_equations(2, 3);
        let tr = &cfg.trajectory;
        let nominal = cfg
            .model
            .steady_state_alpha(tr.x1_m[1], tr.x3_m[1])
            .context("final levels infeasible")?;
        let mut sets: Vec<Box<dyn FlatSet<3, 2, 3>>> = Vec::new();
        for (name, outputs) in [("alpha", [0, 2]), ("beta", [1, 2])] {
            let set = NumericFlatSet::<_, _, 3, 2, 3, NW, NJ>::new(
                ThreeTank(cfg.model),
                StateSubset::<3, 2>::new(outputs)?,
                name,
                ["m", "m"],
                nominal,
            )?
            .with_scale([0.5; 3], [1e-4; 2])?;
            sets.push(Box::new(set));
        }
        Ok(sets)
    }
}

/// The simulated plant's parameters: the model's, with `plant_mismatch` applied.
fn plant_params(cfg: &ThreeTankConfig) -> ThreeTankParams {
    let model = cfg.model;
    let mm = cfg.plant_mismatch;
    ThreeTankParams {
        az1: model.az1 * (1.0 + mm.az1),
        az2: model.az2 * (1.0 + mm.az2),
        az3: model.az3 * (1.0 + mm.az3),
        ..model
    }
}

/// The fluid-column plant's parameters: its own, with the flow coefficients of
/// [`plant_params`].
fn fluid_params(cfg: &ThreeTankConfig) -> FluidTanksParams {
    FluidTanksParams {
        tank: plant_params(cfg),
        ..cfg.fluid_column.clone()
    }
}

/// The documented ranges of the three-tank's section (keys relative to `[three_tank]`); the
/// trajectory's levels must also lie in [0, `fluid_column.tank_height_m`], `plant_step_s` in
/// (0, `dt_s`], and the integration steps per tick within [`crate::limits::SUBSTEPS`].
pub const RANGES: [KeyRange; 24] = [
    KeyRange::positive("model.s_m2", 1e6, "m^2"),
    KeyRange::positive("model.sn_m2", 1e6, "m^2"),
    KeyRange::positive("model.az1", 1e6, ""),
    KeyRange::positive("model.az2", 1e6, ""),
    KeyRange::positive("model.az3", 1e6, ""),
    KeyRange::positive("model.g_m_s2", 1e6, "m/s^2"),
    KeyRange::positive("model.pump_max_m3_s", 1e6, "m^3/s"),
    KeyRange::closed("plant_mismatch.az1", -0.99, 10.0, "(relative)"),
    KeyRange::closed("plant_mismatch.az2", -0.99, 10.0, "(relative)"),
    KeyRange::closed("plant_mismatch.az3", -0.99, 10.0, "(relative)"),
    KeyRange::closed("trajectory.start_s", 0.0, 1e7, "s"),
    KeyRange::positive("trajectory.duration_s", 1e7, "s"),
    KeyRange::closed("noise.level_sigma_m", 0.0, 1.0, "m"),
    KeyRange::closed("noise.flow_sigma_m3_s", 0.0, 1.0, "m^3/s"),
    KeyRange::positive("plant_step_s", 10.0, "s"),
    KeyRange::positive("fluid_column.tank_height_m", 100.0, "m"),
    KeyRange::positive("fluid_column.vessel.cylinder.radius_m", 100.0, "m"),
    KeyRange::positive("fluid_column.vessel.cuboid.length_m", 100.0, "m"),
    KeyRange::positive("fluid_column.vessel.cuboid.width_m", 100.0, "m"),
    KeyRange::closed("fluid_column.pipes[*].length_m", 0.0, 100.0, "m"),
    KeyRange::positive("fluid_column.pipes[*].area_m2", 1.0, "m^2"),
    KeyRange::positive("fluid_column.pump_time_constant_s", 1e4, "s"),
    KeyRange::closed("fluid_column.max_step_s", 1e-6, 10.0, "s"),
    KeyRange::closed("fluid_column.volume_table_intervals", 10.0, 1e6, ""),
];

/// The three-tank's disturbance channels and candidate sensors.
///
/// Channels, per tank i: an unmeasured inflow q_i (m³/s; negative: an outflow), and a leak at
/// the tank's bottom, an orifice of effective area a_i (m², discharge coefficient included)
/// draining a_i·√(2·g·x_i): S·ẋ_i gains q_i − a_i·√(2·g·x_i).
///
/// Candidate sensors: a flow meter on each pump's outlet, reading the flow the pump delivers
/// (its input as the plant receives it); its residual is that flow against the command, which
/// a leak leaves alone and a pump fault does not.
struct TankDisturbances(ThreeTankParams);

impl UnknownInputs<3, 2> for TankDisturbances {
    fn channels(&self) -> Vec<DisturbanceChannel> {
        let inflows = (1..=3).map(|i| DisturbanceChannel {
            name: format!("inflow_{i}"),
            unit: "m^3/s".to_string(),
            frame: String::new(),
            about: format!("unmeasured inflow into tank {i}"),
            scale: 1e-5,
        });
        let leaks = (1..=3).map(|i| DisturbanceChannel {
            name: format!("leak_{i}"),
            unit: "m^2".to_string(),
            frame: String::new(),
            about: format!("leak of tank {i}: orifice area draining a·√(2·g·x{i})"),
            scale: 1e-6,
        });
        inflows.chain(leaks).collect()
    }

    fn rate(&self, x: &[TimeSeries; 3], _u: &[TimeSeries; 2], d: &[TimeSeries]) -> [TimeSeries; 3] {
        tank_rates(&self.0, x, d)
    }

    fn candidate_sensors(&self) -> Vec<CandidateSensor> {
        (1..=2)
            .map(|l| CandidateSensor {
                name: format!("pump{l}_flow"),
                outputs: vec![format!("q{l}")],
                units: vec!["m^3/s".to_string()],
                about: format!("flow meter on pump {l}'s outlet"),
            })
            .collect()
    }

    fn measure(&self, sensor: usize, _x: &[f64; 3], _x_dot: &[f64; 3], u: &[f64; 2]) -> Vec<f64> {
        vec![u[sensor]]
    }
}

/// S·ẋ_i's change from the inflows `d[0..3]` and leak areas `d[3..6]` at levels `x`, divided by
/// S: (q_i − a_i·√(2·g·x_i))/S, m/s (an empty tank does not leak).
fn tank_rates<T: flatbed_ftc::flat::Scalar>(p: &ThreeTankParams, x: &[T; 3], d: &[T]) -> [T; 3] {
    std::array::from_fn(|i| {
        let head = x[i] * (2.0 * p.g_m_s2);
        let drain = if head.re() > 0.0 {
            d[3 + i] * head.sqrt()
        } else {
            head * 0.0
        };
        (d[i] - drain) / p.s_m2
    })
}
