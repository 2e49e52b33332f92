//! Every scenario shipped in `assets/scenarios` parses and validates.

#[test]
fn every_shipped_scenario_loads() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).expect("assets/scenarios") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            flatbed::scenario::Scenario::load(&path, &flatbed::systems::Registry::builtin())
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 4, "found {n} scenarios");
}

#[test]
fn fluid_column_plant_keeps_the_analytical_thresholds_and_isolations() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenarios/three-tank-fluid-column.toml"
    );
    let sc = flatbed::scenario::Scenario::load(
        std::path::Path::new(path),
        &flatbed::systems::Registry::builtin(),
    )
    .expect("scenario");
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )
    .expect("design");
    let s = &flatbed::systems::builtin_of(&sc)
        .expect("built-in system")
        .run(&sc, &design, &mut flatbed::record::NoRecorder)
        .expect("run");
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(
        !s.false_alarm_before_onset,
        "peaks before onset {:?}",
        s.peak_normalized_before_onset
    );
    assert_eq!(s.isolated, "Fx1");
    let x1 = s.tracking.iter().find(|t| t.state == "x1").expect("x1");
    assert!(
        x1.final_abs_error < 0.02,
        "x1 final error {:.4} m",
        x1.final_abs_error
    );
}
