//! A user's own system (the mass–spring–damper of `examples/custom_system.rs`, defined outside
//! the crate) runs through the same design, loop, detection, isolation, reconfiguration and
//! outputs as the built-in systems.

#[allow(dead_code)] // the example's `main` is not called here
#[path = "../examples/custom_system.rs"]
mod custom_system;

#[test]
fn a_system_defined_outside_the_crate_runs_end_to_end() {
    let dir = std::env::temp_dir().join(format!("flatbed-custom-{}", std::process::id()));
    let s = custom_system::run_example(&dir).expect("runs");
    assert!(s.exit.is_completed(), "{}", s.exit);
    assert!(
        !s.false_alarm_before_onset,
        "{:?}",
        s.peak_normalized_before_onset
    );
    // The velocity sensor's fault (+0.2 m/s, ramped over 4 s) is isolated as itself, its size
    // estimated from the position's flat estimate of v, and hidden from the controller.
    assert_eq!(s.isolated, "Fx2");
    let estimate = s.fault_estimate.expect("estimated").additive;
    assert!((estimate - 0.2).abs() < 0.02, "estimated {estimate} m/s");
    assert!(s.reconfiguration.is_some());
    for f in [
        "timeseries.csv",
        "summary.json",
        "design.json",
        "charts/residuals.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    std::fs::remove_dir_all(&dir).expect("clean up");
}
