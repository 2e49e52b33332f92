//! The Rapier quadrotor's default integration is converged: through the shipped manoeuvre
//! (climb, translation and yaw, then hover) and the loss of 30 % of a rotor's thrust (the case
//! of the study with the largest errors) in the closed loop, its true trajectory stays within
//! a tenth of the sensors' noise σ (position and attitude) of the same plant integrated with
//! 16 solver substeps per Rapier step — the same mixer, motor lag and Rapier step, on the same
//! noise, so only the rigid body's integration differs. The whole study, over the shipped
//! scenarios and the robust-FDI rows, is `examples/rapier_step_convergence.rs`.

use anyhow::Result;
use flatbed::record::{Recorder, RunHeader, Tick};
use flatbed::scenario::{FaultSection, Scenario};
use flatbed::summary::RunSummary;
use flatbed_ftc::ReconfigMethod;
use flatbed_physics::{FaultKind, RapierQuadParams};
use std::path::Path;

/// Keeps the true state of every tick.
#[derive(Default)]
struct TrueStates(Vec<[f64; 12]>);

impl Recorder for TrueStates {
    fn start(&mut self, _: &RunHeader) -> Result<()> {
        Ok(())
    }
    fn tick(&mut self, tick: &Tick<'_>) -> Result<()> {
        let mut x = [0.0; 12];
        x.copy_from_slice(&tick.x_true[..12]);
        self.0.push(x);
        Ok(())
    }
    fn finish(&mut self, _: &RunSummary) -> Result<()> {
        Ok(())
    }
}

fn sigma(sc: &Scenario, key: &str) -> f64 {
    sc.system
        .get("noise")
        .and_then(|n| n.get(key))
        .and_then(toml::Value::as_float)
        .unwrap_or_else(|| panic!("quadrotor.noise.{key} in the shipped scenario"))
}

#[test]
fn default_substeps_stay_within_a_tenth_of_the_noise_of_sixteen() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/quadrotor-rapier.toml");
    let registry = flatbed::systems::Registry::builtin();
    let mut sc = Scenario::load(&path, &registry).expect("shipped scenario loads");
    // Without reconfiguration, so that the FTC layer cannot act on the loop; to the end of the
    // manoeuvre (5–35 s), rotor 1 losing 30 % at 36 s and 4 s of recovery. The thesis
    // protocol keeps the design cheap (the alarm levels do not act on this loop).
    sc.faults = vec![FaultSection::step(
        "rotor1",
        FaultKind::Multiplicative,
        -0.3,
        36.0,
    )];
    sc.ftc.reconfiguration = ReconfigMethod::Off;
    sc.ftc.calibration = Default::default();
    sc.duration_s = 40.0;
    let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
    let design = flatbed::runner::design_for(system, &sc, None).expect("design");
    let run = |substeps: usize| {
        let mut s = sc.clone();
        let rapier = s
            .system
            .entry("rapier")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        rapier
            .as_table_mut()
            .expect("quadrotor.rapier is a table")
            .insert(
                "solver_substeps".into(),
                toml::Value::Integer(substeps as i64),
            );
        system.validate(&s).expect("valid scenario");
        let mut rec = TrueStates::default();
        let summary = system.run(&s, &design, &mut rec).expect("run");
        assert!(
            summary.exit.is_completed(),
            "{substeps} substeps: {}",
            summary.exit
        );
        rec.0
    };
    let default = run(RapierQuadParams::default().solver_substeps);
    let fine = run(16);
    assert_eq!(default.len(), fine.len());
    let (mut dp, mut da) = (0.0_f64, 0.0_f64);
    for (x, r) in default.iter().zip(&fine) {
        dp = dp.max(((x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2) + (x[2] - r[2]).powi(2)).sqrt());
        da = (6..9).fold(da, |m, i| m.max((x[i] - r[i]).abs()));
    }
    let (sp, sa) = (
        sigma(&sc, "position_sigma_m"),
        sigma(&sc, "angle_sigma_rad"),
    );
    assert!(
        dp < sp / 10.0 && da < sa / 10.0,
        "largest errors against 16 substeps: position {:.4} mm (σ/10 = {:.4}), attitude {:.4} mrad \
         (σ/10 = {:.4})",
        dp * 1e3,
        sp * 1e2,
        da * 1e3,
        sa * 1e2
    );
    // The reference is a different integration, not the same run: the bound is not met by
    // comparing a run with itself.
    assert!(
        dp > 0.0 && da > 0.0,
        "the two settings gave the same trajectory"
    );
}
