//! The design's stability check of reconfiguration: every method a shipped scenario uses passes
//! it, the quadrotor's flat estimate of θ (it lags by the estimators' 0.4 s, beyond the attitude
//! loop's delay margin: the loop flips) is refused with the numbers, and `auto` picks the
//! measurement minus the estimated fault there.

use flatbed::scenario::Scenario;
use flatbed::systems::Registry;
use flatbed_ftc::ReconfigMethod;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios")
        .join(name);
    Scenario::load(&path, &Registry::builtin()).expect("shipped scenario loads")
}

#[test]
fn every_shipped_scenario_passes_its_own_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let mut checked = 0;
    for entry in std::fs::read_dir(dir).expect("assets/scenarios") {
        let name = entry.expect("entry").file_name();
        let sc = scenario(name.to_str().expect("UTF-8 name"));
        let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
        let check = system
            .reconfiguration_check(&sc)
            .unwrap_or_else(|e| panic!("{name:?}: {e:#}"));
        assert_eq!(check.method, sc.ftc.reconfiguration, "{name:?}");
        checked += 1;
    }
    assert!(checked >= 6, "{checked} scenarios");
}

#[test]
fn the_quadrotor_flat_estimate_of_theta_is_refused_and_auto_picks_the_other() {
    let mut sc = scenario("quadrotor.toml");
    let system = flatbed::systems::builtin_of(&sc).expect("built-in system");
    sc.ftc.reconfiguration = ReconfigMethod::FlatEstimate;
    let err = format!(
        "{:#}",
        system
            .reconfiguration_check(&sc)
            .expect_err("the flat estimate of θ is refused")
    );
    assert!(
        err.contains("ftc.reconfiguration") && err.contains("`theta`") && err.contains("0.400 s"),
        "{err}"
    );
    sc.ftc.reconfiguration = ReconfigMethod::Auto;
    let check = system.reconfiguration_check(&sc).expect("auto resolves");
    assert_eq!(check.method, ReconfigMethod::MeasurementMinusFault);
    let theta = check
        .sensors
        .iter()
        .find(|s| s.state == "theta")
        .expect("θ can be replaced");
    let margin = theta.delay_margin_s.expect("the attitude loop crosses");
    assert!(
        margin > 0.0 && margin < check.lag_s(ReconfigMethod::FlatEstimate),
        "margin {margin} s"
    );
    assert_eq!(theta.accepted, [ReconfigMethod::MeasurementMinusFault]);
}

/// The quadrotor's attitude loop is the same LQR loop whatever the mass it is designed for
/// (the Riccati design rescales the thrust channel), so the check's verdict and margin must
/// not move with it. (nalgebra's Schur iteration stalled on the sampled loop at 0.30, 0.40,
/// 0.55, 0.60 and 0.70 kg, and the check refused every method there.)
#[test]
fn the_quadrotor_check_does_not_flip_with_the_mass() {
    let base = scenario("quadrotor.toml");
    let system = flatbed::systems::builtin_of(&base).expect("built-in system");
    let theta_margin = |sc: &Scenario| {
        let check = system
            .reconfiguration_check(sc)
            .unwrap_or_else(|e| panic!("{e:#}"));
        let theta = check
            .sensors
            .iter()
            .find(|s| s.state == "theta")
            .expect("θ can be replaced")
            .clone();
        assert_eq!(theta.accepted, [ReconfigMethod::MeasurementMinusFault]);
        theta.delay_margin_s.expect("the attitude loop crosses")
    };
    let nominal = theta_margin(&base);
    for mass_kg in [0.30, 0.40, 0.45, 0.55, 0.60, 0.70] {
        let sc = flatbed::campaign::apply_point(system, &base, "quadrotor.model.mass_kg", mass_kg)
            .expect("mass override");
        let margin = theta_margin(&sc);
        assert!(
            (margin - nominal).abs() < 0.1 * nominal,
            "{mass_kg} kg: θ delay margin {margin} s vs {nominal} s at 0.52 kg"
        );
    }
}
