//! A user's own flat system, defined in one file outside the crate and run through the same
//! testbed as the built-in ones: scenario parsing and validation, the FTC design (thesis
//! threshold protocol, structural signature table), the closed loop with its records, detection,
//! isolation, fault-size estimation, reconfiguration, and the outputs (CSV, summary, charts).
//!
//! The system: a mass–spring–damper, m·p̈ = F − k·p − c·ṗ, states (p, v) in m and m/s, input F
//! in N. It is flat with z = p: v = ż and F = m·z̈ + c·ż + k·z, so its one flat-output set needs
//! jets up to the 2nd derivative. Sensors of p and v are monitored, and the actuator F; the
//! generic rule then gives the residuals r1x = v − ż̂ and r1u = F − F̂, whose signatures separate
//! all three faults (Fx1 moves both, Fx2 only r1x, Fu1 only r1u).
//!
//! Its `main` is the whole `flatbed` command line for this system (`flatbed::cli::main_with`):
//! `cargo run --release --example custom_system -- run` runs its scenario into
//! `out/mass-spring/`; `-- flatness mass-spring`, `-- isolability mass-spring`,
//! `-- thresholds FILE`, `-- campaign FILE --out DIR` (shards, Slurm, merge) work as for the
//! built-in systems.

use anyhow::{Result, bail};
use flatbed::closed_loop::StateCheck;
use flatbed::experiments::ThesisPlan;
use flatbed::scenario::{FaultSection, FieldError, Scenario, check_positive, check_range};
use flatbed::scene::SceneSpec;
use flatbed::summary::RunSummary;
use flatbed::systems::{FidelityInfo, FlatSystem, MismatchKey, Registry, Typed, Variation};
use flatbed_ftc::{
    FlatError, FlatOutputSet, FlatPoint, FlatSet, Jet, LqrController, LqrWeights, Model,
    Polynomial, Scalar,
};
use flatbed_physics::{AnalyticalPlant, FaultKind, Plant, PlantFailure};
use nalgebra::{SVector, Vector1, Vector2};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::ExitCode;

/// Physical parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Mass m, kg.
    pub mass_kg: f64,
    /// Spring stiffness k, N/m.
    pub stiffness_n_m: f64,
    /// Damping c, N·s/m.
    pub damping_n_s_m: f64,
}

/// The model ẋ = f(x, u): x = (p, v), u = (F).
#[derive(Debug, Clone, Copy)]
pub struct MassSpring(pub Params);

impl Model<2, 1> for MassSpring {
    fn state_names(&self) -> [&'static str; 2] {
        ["p", "v"]
    }
    fn input_names(&self) -> [&'static str; 1] {
        ["force"]
    }
    fn state_units(&self) -> [&'static str; 2] {
        ["m", "m/s"]
    }
    fn input_units(&self) -> [&'static str; 1] {
        ["N"]
    }
    fn f<T: Scalar>(&self, x: &[T; 2], u: &[T; 1]) -> [T; 2] {
        let p = &self.0;
        [
            x[1],
            (u[0] - x[0] * p.stiffness_n_m - x[1] * p.damping_n_s_m) / p.mass_kg,
        ]
    }
}

/// The flat-output set z = p.
#[derive(Debug, Clone, Copy)]
pub struct Position(pub Params);

impl FlatOutputSet<2, 1, 3> for Position {
    fn name(&self) -> &'static str {
        "alpha"
    }
    fn output_units(&self) -> [&'static str; 1] {
        ["m"]
    }
    fn h<T: Scalar>(&self, x: &[T; 2]) -> [T; 1] {
        [x[0]]
    }
    fn reverse(&self, jet: &Jet<1, 3>) -> Result<FlatPoint<2, 1>, FlatError> {
        let p = &self.0;
        let (z, dz, ddz) = (jet[(0, 0)], jet[(0, 1)], jet[(0, 2)]);
        let force = p.mass_kg * ddz + p.damping_n_s_m * dz + p.stiffness_n_m * z;
        if !force.is_finite() {
            return Err(FlatError::NonFinite { quantity: "force" });
        }
        Ok(FlatPoint {
            x: Vector2::new(z, dz),
            u: Vector1::new(force),
        })
    }
}

/// The system's section `[mass_spring]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Design parameters.
    pub model: Params,
    /// Relative deviation of the plant's mass from the model's.
    #[serde(default)]
    pub mass_mismatch: f64,
    /// Rest-to-rest move of p: start s, duration s, from and to m.
    pub move_m: [f64; 2],
    /// Start and duration of the move, s.
    pub move_s: [f64; 2],
    /// LQR weights (states p, v; integrator on p; input F).
    pub controller: LqrWeights,
    /// Largest |F|, N.
    pub force_max_n: f64,
    /// Sensor noise σ of p (m) and v (m/s).
    pub noise: [f64; 2],
}

/// The mass–spring–damper as a testbed system.
pub struct MassSpringSystem;

const SCENARIO: &str = r#"
name = "mass-spring"
plant = "mass-spring"
seed = 3
duration_s = 40.0
dt_s = 0.01

[mass_spring]
model = { mass_kg = 1.0, stiffness_n_m = 4.0, damping_n_s_m = 0.8 }
move_m = [0.0, 0.5]
move_s = [2.0, 8.0]
controller = { q_state = [400.0, 10.0], q_integral = [100.0], r_input = [0.01] }
force_max_n = 50.0
noise = [5e-4, 5e-3]

[ftc]
estimator = { cutoff_rad_s = 10.0, epsilon_s = 0.02 }
decision_start_s = 1.0
isolation_window_s = 0.5
reconfiguration = "measurement-minus-fault"

[[faults]]
target = "v"
kind = "additive"
amplitude = 0.2
onset_s = 20.0
ramp_s = 4.0
"#;

impl FlatSystem<2, 1, 3, 5, 1> for MassSpringSystem {
    type Config = Config;
    type Model = MassSpring;

    fn id(&self) -> &'static str {
        "mass-spring"
    }
    fn title(&self) -> &'static str {
        "Mass–spring–damper (a user's example system)"
    }
    fn builtin_scenario(&self) -> &'static str {
        SCENARIO
    }
    fn model(&self, cfg: &Config) -> MassSpring {
        MassSpring(cfg.model)
    }
    fn check(&self, cfg: &Config, _sc: &Scenario) -> Result<(), FieldError> {
        check_positive("model.mass_kg", cfg.model.mass_kg, 1e6, "kg")?;
        check_range(
            "model.stiffness_n_m",
            cfg.model.stiffness_n_m,
            0.0..=1e9,
            "N/m",
        )?;
        check_range(
            "model.damping_n_s_m",
            cfg.model.damping_n_s_m,
            0.0..=1e9,
            "N s/m",
        )?;
        check_range("mass_mismatch", cfg.mass_mismatch, -0.9..=10.0, "")?;
        check_positive("move_s[1]", cfg.move_s[1], 1e6, "s")?;
        check_positive("force_max_n", cfg.force_max_n, 1e9, "N")?;
        for (i, s) in cfg.noise.iter().enumerate() {
            check_range(&format!("noise[{i}]"), *s, 0.0..=1e3, "")?;
        }
        Ok(())
    }
    fn flat_sets(&self, cfg: &Config) -> Vec<Box<dyn FlatSet<2, 1, 3>>> {
        vec![Box::new(Position(cfg.model))]
    }
    fn reference_polynomials(&self, cfg: &Config) -> Result<[Polynomial; 1]> {
        let [t0, d] = cfg.move_s;
        let [a, b] = cfg.move_m;
        Ok([Polynomial::rest_to_rest(t0, d, a, b, 5)?])
    }
    fn probe_times(&self, cfg: &Config) -> Vec<f64> {
        (0..=10)
            .map(|i| cfg.move_s[0] + cfg.move_s[1] * (0.05 + 0.09 * f64::from(i)))
            .collect()
    }
    fn controller(&self, cfg: &Config, dt_s: f64) -> Result<LqrController<2, 1, 1>> {
        let end = SVector::<f64, 2>::new(cfg.move_m[1], 0.0);
        let u_end = SVector::<f64, 1>::new(cfg.model.stiffness_n_m * cfg.move_m[1]);
        let (lo, hi) = self.input_limits(cfg);
        Ok(LqrController::design(
            &MassSpring(cfg.model),
            &end,
            &u_end,
            [0],
            &cfg.controller,
            SVector::from(lo),
            SVector::from(hi),
            dt_s,
        )?)
    }
    fn input_limits(&self, cfg: &Config) -> ([f64; 1], [f64; 1]) {
        ([-cfg.force_max_n], [cfg.force_max_n])
    }
    fn sensor_noise(&self, cfg: &Config) -> [f64; 2] {
        cfg.noise
    }
    fn input_noise(&self, _cfg: &Config) -> [f64; 1] {
        [0.0]
    }
    fn fidelities(&self) -> Vec<FidelityInfo> {
        vec![FidelityInfo {
            name: "analytical",
            about: "the model, RK4",
        }]
    }
    fn plant(
        &self,
        cfg: &Config,
        fidelity: &str,
        start: &FlatPoint<2, 1>,
        _plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<2, 1>>> {
        if fidelity != "analytical" {
            bail!("mass-spring has no `{fidelity}` plant");
        }
        let plant = Params {
            mass_kg: cfg.model.mass_kg * (1.0 + cfg.mass_mismatch),
            ..cfg.model
        };
        Ok(Box::new(AnalyticalPlant::new(
            MassSpring(plant),
            start.x,
            1e-3,
        )))
    }
    fn state_check(&self, _cfg: &Config) -> StateCheck<2> {
        Box::new(|x: &SVector<f64, 2>, t_s: f64| {
            if x[0].abs() > 100.0 || !x[0].is_finite() {
                return Err(PlantFailure::Diverged {
                    signal: "p".into(),
                    value: x[0],
                    t_s,
                });
            }
            Ok(())
        })
    }
    fn monitored_states(&self) -> Vec<usize> {
        vec![0, 1]
    }
    fn monitored_inputs(&self) -> Vec<usize> {
        vec![0]
    }
    fn mismatch(&self) -> Vec<MismatchKey> {
        vec![MismatchKey {
            name: "mass",
            path: "mass_spring.mass_mismatch",
            about: "relative change of the moving mass",
        }]
    }
    fn calibration(&self) -> Vec<Variation> {
        vec![
            Variation::new("mass+10%", &[("mass_spring.mass_mismatch", 0.1)]),
            Variation::new("mass-10%", &[("mass_spring.mass_mismatch", -0.1)]),
        ]
    }
    fn scene(&self, _cfg: &Config) -> SceneSpec {
        SceneSpec::None
    }
    fn thesis_fault(
        &self,
        _cfg: &Config,
        _sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection> {
        let amplitude = match target {
            "p" => 0.05,
            "v" => 0.2,
            "force" => 2.0,
            other => bail!("no fault on `{other}`"),
        };
        Ok(FaultSection::step(
            target,
            FaultKind::Additive,
            amplitude,
            onset_s,
        ))
    }
    fn thesis(&self, _cfg: &Config, _base: &Scenario) -> Result<Option<ThesisPlan>> {
        Ok(None)
    }
}

/// The systems this program knows: the mass–spring–damper alone (so that `run` without a file
/// runs its scenario; `Registry::builtin().with(…)` would add it beside the built-ins).
pub fn registry() -> Result<Registry> {
    Ok(Registry::empty().with(Typed::new(MassSpringSystem)?))
}

/// Runs the example's scenario end to end into `out` (what `flatbed run` writes: summary,
/// timeseries, design, thresholds, MCAP log, charts) and returns the run's summary.
pub fn run_example(out: &Path) -> Result<RunSummary> {
    let registry = registry()?;
    let sc = registry.default_scenario()?;
    let system = registry.system_of(&sc)?;
    let pictures = flatbed::artifacts::PictureArgs::default();
    let design = || flatbed::runner::design_for(system, &sc, None);
    let mut nothing_else = flatbed::record::NoRecorder;
    let done = flatbed::runner::run_into_dir(
        system,
        &sc,
        out,
        design,
        Some(&pictures),
        &mut nothing_else,
    )?;
    Ok(done.summary)
}

/// Every `flatbed` command for this system: `run`, `thresholds FILE`, `flatness mass-spring`,
/// `isolability mass-spring`, `campaign FILE --out DIR`, `merge`, …
fn main() -> ExitCode {
    match registry() {
        Ok(registry) => flatbed::cli::main_with(registry),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
