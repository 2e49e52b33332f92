//! What a design says it can and cannot do (`design.json` key `capabilities`), against the
//! thesis' three-tank tables and against runs: the thesis' faults are detectable and isolable
//! as Tables 3.4/3.5 say (case A: x1 and x3 share a signature), the pump-2 fault the thesis
//! finds "affected but not enough to exceed the threshold" in case A is below the smallest
//! detectable size there and above it in case B, a requested fault far below that size is
//! warned about, and the smallest detectable size is what a noise-free run detects (half of it
//! is not, twice it is).

use flatbed::design::capability::{FaultCapability, WarningKind};
use flatbed::design::{DesignOptions, FtcDesign};
use flatbed::record::NoRecorder;
use flatbed::record::summary::RunSummary;
use flatbed::scenario::{FaultSection, Scenario};
use flatbed::systems::{self, System};
use flatbed::toml_path::KeyPath;
use flatbed_ftc::ReconfigMethod;
use flatbed_physics::{FaultKind, FaultProfile};
use std::sync::OnceLock;

fn three_tank() -> &'static dyn System {
    systems::builtin("three-tank").expect("built in")
}

/// The shipped three-tank scenario with the sets `sets` (case A: alpha; case B: both).
fn scenario(sets: &[&str]) -> Scenario {
    let mut sc = systems::scenario_of(three_tank()).expect("built-in scenario parses");
    sc.ftc.case = None;
    sc.ftc.sets = Some(sets.iter().map(|s| (*s).to_string()).collect());
    sc
}

fn design(sets: &[&str]) -> FtcDesign {
    three_tank()
        .design(&scenario(sets), &DesignOptions::default())
        .expect("the design is made")
}

fn case_a() -> &'static FtcDesign {
    static D: OnceLock<FtcDesign> = OnceLock::new();
    D.get_or_init(|| design(&["alpha"]))
}

fn case_b() -> &'static FtcDesign {
    static D: OnceLock<FtcDesign> = OnceLock::new();
    D.get_or_init(|| design(&["alpha", "beta"]))
}

fn cap<'a>(d: &'a FtcDesign, label: &str) -> &'a FaultCapability {
    d.capabilities
        .as_ref()
        .expect("a new design has the table")
        .get(label)
        .unwrap_or_else(|| panic!("no row {label}"))
}

#[test]
fn case_b_detects_and_isolates_every_thesis_fault_table_3_5() {
    let d = case_b();
    for label in ["Fx1", "Fx2", "Fx3", "Fu1", "Fu2"] {
        let c = cap(d, label);
        assert!(c.detectable && c.isolable, "{label}: {c:?}");
        assert_eq!(c.ambiguity_class, [label]);
        assert!(c.smallest_detectable.is_some_and(|s| s > 0.0), "{c:?}");
        // Both sets read x3: no fault-free estimate of it.
        assert_eq!(c.estimable, label != "Fx3", "{label}: {:?}", c.why_not);
    }
    let x3 = cap(d, "Fx3");
    assert!(!x3.reconfigurable);
    assert!(
        x3.why_not
            .as_deref()
            .is_some_and(|w| w.contains("no set without x3")),
        "{:?}",
        x3.why_not
    );
    // x1 is hidden with z_β's estimate (the shipped scenario's switch); the pumps are not.
    let x1 = cap(d, "Fx1");
    assert!(x1.reconfigurable);
    assert_eq!(x1.substitute_set.as_deref(), Some("beta"));
    assert_eq!(x1.method, Some(ReconfigMethod::FlatEstimate));
    assert_eq!(x1.why_not, None);
    let u1 = cap(d, "Fu1");
    assert!(!u1.reconfigurable);
    assert!(
        u1.why_not
            .as_deref()
            .is_some_and(|w| w.contains("actuator")),
        "{:?}",
        u1.why_not
    );
}

#[test]
fn case_a_confuses_x1_and_x3_and_reconfigures_only_x2_table_3_4() {
    let d = case_a();
    for label in ["Fx1", "Fx3"] {
        let c = cap(d, label);
        assert!(c.detectable && !c.isolable, "{label}: {c:?}");
        assert_eq!(c.ambiguity_class, ["Fx1", "Fx3"]);
        assert!(!c.estimable && !c.reconfigurable);
        let why = c.why_not.as_deref().expect("a reason");
        assert!(
            why.contains("Fx1|Fx3") && why.contains("no set without"),
            "{why}"
        );
    }
    for label in ["Fx2", "Fu1"] {
        let c = cap(d, label);
        assert!(c.isolable && c.estimable, "{label}: {c:?}");
    }
    // Thesis 3.3.3.1: "the only signal that could be estimated is x2".
    assert!(cap(d, "Fx2").reconfigurable);
    assert!(!cap(d, "Fu1").reconfigurable);
}

/// Thesis footnote 4 of Table 3.4: the pump-2 fault moves r2u^α, "but the amplitude is not
/// enough to exceed the threshold"; with z_β (Table 3.5) r2u^β crosses its own.
#[test]
fn the_pump_2_fault_is_below_the_smallest_size_in_case_a_only() {
    let fu2 = three_tank()
        .thesis_fault(&scenario(&["alpha"]), "u2", 250.0)
        .expect("thesis fault");
    let size = fu2.amplitude().expect("a step").abs();
    let a = cap(case_a(), "Fu2").smallest_detectable.expect("case A");
    let b = cap(case_b(), "Fu2").smallest_detectable.expect("case B");
    assert!(
        a > size,
        "case A: smallest {a:e} m^3/s, thesis fault {size:e}"
    );
    assert!(
        b < size,
        "case B: smallest {b:e} m^3/s, thesis fault {size:e}"
    );
    let mut sc = scenario(&["alpha"]);
    sc.faults = vec![fu2];
    let warnings = case_a().fault_warnings(three_tank().info(), &sc);
    assert!(
        warnings
            .iter()
            .any(|w| w.kind == WarningKind::BelowSmallestDetectable && w.label == "Fu2"),
        "{warnings:?}"
    );
}

#[test]
fn a_fault_far_below_the_smallest_size_is_warned_about_and_the_shipped_one_is_not() {
    let d = case_b();
    let system = three_tank();
    let shipped = scenario(&["alpha", "beta"]);
    assert_eq!(d.fault_warnings(system.info(), &shipped), []);
    let smallest = cap(d, "Fx1").smallest_detectable.expect("detectable");
    let mut sc = shipped.clone();
    sc.faults = vec![FaultSection::step(
        "x1",
        FaultKind::Additive,
        smallest / 100.0,
        250.0,
    )];
    let warnings = d.fault_warnings(system.info(), &sc);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(warnings[0].kind, WarningKind::BelowSmallestDetectable);
    assert!(warnings[0].message.contains("`x1`"), "{}", warnings[0]);
    // The run carries it into its summary.
    let summary = system.run(&sc, d, &mut NoRecorder).expect("runs");
    assert_eq!(summary.warnings, warnings);
}

/// A noise-free run of a slow ramp on x1's sensor to `factor` × the smallest detectable size,
/// with the case-B design (thresholds calibrated with noise).
fn noise_free_run(factor: f64) -> (RunSummary, f64) {
    let d = case_b();
    let system = three_tank();
    let mut sc = scenario(&["alpha", "beta"]);
    for key in [
        "three_tank.noise.level_sigma_m",
        "three_tank.noise.flow_sigma_m3_s",
    ] {
        let path = KeyPath::parse(key).expect("key path");
        sc = sc
            .with_value(system, &path, toml::Value::Float(0.0))
            .expect("noise off");
    }
    sc.ftc.reconfiguration = ReconfigMethod::Off;
    let c = cap(d, "Fx1");
    let size = factor * c.smallest_detectable.expect("detectable");
    sc.faults = vec![FaultSection {
        target: "x1".to_string(),
        profile: FaultProfile::step_or_ramp(FaultKind::Additive, size, 250.0, 50.0),
    }];
    (system.run(&sc, d, &mut NoRecorder).expect("runs"), size)
}

#[test]
fn the_smallest_detectable_size_is_what_a_noise_free_run_detects() {
    let (half, size) = noise_free_run(0.5);
    let peak = half
        .peak_normalized_after_onset
        .iter()
        .fold(0.0_f64, |a, b| a.max(*b));
    assert_eq!(half.detection_t_s, None, "{size} m detected: peak {peak}");
    assert!(
        peak < 1.0 && peak > 0.3,
        "{size} m: peak |r|/threshold {peak}"
    );
    let (twice, size) = noise_free_run(2.0);
    assert!(
        twice.detection_t_s.is_some(),
        "{size} m not detected: {:?}",
        twice.peak_normalized_after_onset
    );
    assert!(!twice.false_alarm_before_onset);
}
