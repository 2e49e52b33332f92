//! A user's own system in one file, with every `flatbed` command: a two-tank cascade. Levels
//! h1, h2 (m), a pump q (m³/s) into the upper tank, which drains into the lower one:
//! S·ḣ1 = q − a1·√(2g·h1), S·ḣ2 = a1·√(2g·h1) − a2·√(2g·h2). Flat with z = h2: the upper
//! tank's outflow w = S·ż + a2·√(2g·z) gives h1 = w²/(2g·a1²) and q = S·w·ẇ/(g·a1²) + w.
//! Run it: `cargo run --release --example custom_system -- run` (or `flatness two-tank`, …).

use flatbed::prelude::*;
use std::process::ExitCode;

const G: f64 = 9.81;

/// The model ẋ = f(x, u), x = (h1, h2), u = (q), with its physical parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwoTank {
    /// Cross-section S of each tank, m².
    pub s_m2: f64,
    /// Effective outlet area a1 of the upper tank, m².
    pub a1_m2: f64,
    /// Effective outlet area a2 of the lower tank, m².
    pub a2_m2: f64,
    /// Largest pump flow, m³/s.
    pub pump_max_m3_s: f64,
}

impl Model<2, 1> for TwoTank {
    fn state_names(&self) -> [&'static str; 2] {
        ["h1", "h2"]
    }
    fn input_names(&self) -> [&'static str; 1] {
        ["q"]
    }
    fn state_units(&self) -> [&'static str; 2] {
        ["m", "m"]
    }
    fn input_units(&self) -> [&'static str; 1] {
        ["m^3/s"]
    }
    fn f<T: Scalar>(&self, x: &[T; 2], u: &[T; 1]) -> [T; 2] {
        let out1 = (x[0] * 2.0 * G).sqrt() * self.a1_m2;
        let out2 = (x[1] * 2.0 * G).sqrt() * self.a2_m2;
        [(u[0] - out1) / self.s_m2, (out1 - out2) / self.s_m2]
    }
}

/// Its flat output z = h2.
impl FlatOutputSet<2, 1, 3> for TwoTank {
    fn name(&self) -> &'static str {
        "alpha"
    }
    fn output_units(&self) -> [&'static str; 1] {
        ["m"]
    }
    fn h<T: Scalar>(&self, x: &[T; 2]) -> [T; 1] {
        [x[1]]
    }
    fn reverse(&self, jet: &Jet<1, 3>) -> Result<FlatPoint<2, 1>, FlatError> {
        let z = FlatError::positive("h2", jet[(0, 0)])?;
        let (dz, ddz) = (jet[(0, 1)], jet[(0, 2)]);
        let w = self.s_m2 * dz + self.a2_m2 * (2.0 * G * z).sqrt();
        let dw = self.s_m2 * ddz + self.a2_m2 * (2.0 * G).sqrt() * dz / (2.0 * z.sqrt());
        let k = 2.0 * G * self.a1_m2 * self.a1_m2;
        let (h1, q) = (w * w / k, 2.0 * self.s_m2 * w * dw / k + w);
        Ok(FlatPoint::new([h1, z], [q]))
    }
}

/// The system's section `[two_tank]` of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Design parameters.
    pub model: TwoTank,
    /// Relative deviation of the plant's tank section from the model's. Default 0.
    #[serde(default)]
    pub area_mismatch: f64,
    /// Start and duration of the rest-to-rest move of h2, s.
    pub move_s: [f64; 2],
    /// Levels of h2 before and after the move, m.
    pub level_m: [f64; 2],
    /// LQR weights (states h1, h2; integrator on h2; input q).
    pub controller: LqrWeights,
    /// Noise σ of each level sensor, m.
    pub noise_m: f64,
}

/// The two-tank cascade as a testbed system: 2 states, 1 input, jets up to z̈ (K = 3),
/// estimators with a 2nd-order low-pass (N = 5), one integrator.
pub struct TwoTankSystem;

impl FlatSystem<2, 1, 3, 5, 1> for TwoTankSystem {
    type Config = Config;
    type Model = TwoTank;
    fn id(&self) -> &'static str {
        "two-tank"
    }
    fn builtin_scenario(&self) -> &'static str {
        include_str!("custom_system.toml")
    }
    fn model(&self, cfg: &Config) -> TwoTank {
        cfg.model
    }
    fn value_ranges(&self) -> Vec<KeyRange> {
        vec![
            KeyRange::positive("model.s_m2", 10.0, "m^2"),
            KeyRange::positive("model.a1_m2", 1.0, "m^2"),
            KeyRange::positive("model.a2_m2", 1.0, "m^2"),
            KeyRange::positive("model.pump_max_m3_s", 1.0, "m^3/s"),
            KeyRange::closed("area_mismatch", -0.5, 1.0, "(relative)"),
            KeyRange::closed("move_s", 0.0, 1e6, "s"),
            KeyRange::closed("level_m", 0.01, 1.0, "m"),
            KeyRange::closed("noise_m", 0.0, 0.1, "m"),
        ]
    }
    fn flat_sets(&self, cfg: &Config) -> Vec<Box<dyn FlatSet<2, 1, 3>>> {
        vec![Box::new(cfg.model)]
    }
    fn reference_polynomials(&self, cfg: &Config) -> Result<[Polynomial; 1]> {
        let ([t0, d], [a, b]) = (cfg.move_s, cfg.level_m);
        Ok([Polynomial::rest_to_rest(t0, d, a, b, 5)?])
    }
    fn lqr_weights<'a>(&self, cfg: &'a Config) -> Option<&'a LqrWeights> {
        Some(&cfg.controller)
    }
    fn input_limits(&self, cfg: &Config) -> ([f64; 1], [f64; 1]) {
        ([0.0], [cfg.model.pump_max_m3_s])
    }
    fn sensor_noise(&self, cfg: &Config) -> [f64; 2] {
        [cfg.noise_m; 2]
    }
    fn plant_model(&self, cfg: &Config) -> TwoTank {
        let s_m2 = cfg.model.s_m2 * (1.0 + cfg.area_mismatch);
        TwoTank { s_m2, ..cfg.model }
    }
    fn mismatch(&self) -> Vec<MismatchKey> {
        vec![MismatchKey::new("area", "area_mismatch", "tank section")]
    }
    fn fault_sizes(&self, _cfg: &Config) -> Option<([f64; 2], [f64; 1])> {
        Some(([0.05, 0.05], [1e-5]))
    }
    fn scene(&self, _cfg: &Config) -> SceneSpec {
        SceneSpec::Tanks(Vessels::new(vec![0, 1], &[(0, 0)], 1.0))
    }
}

/// Every `flatbed` command for this system (`Registry::builtin().with_flat(…)` would add it
/// beside the built-in systems).
fn main() -> ExitCode {
    main_with(Registry::empty().with_flat(TwoTankSystem))
}
