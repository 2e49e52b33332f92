//! Invariants of the decision stage inside the FTC layer (three-tank, case B residuals): the
//! default `fixed` rule is the thesis' |r/T| > 1 bit for bit, the statistical rules in the
//! layer behave exactly as the offline detectors that were tuned on the layer's residuals, and
//! the settings' TOML stays backward compatible.

mod noise;

use flatbed_ftc::decision::{
    AdaptiveDesign, AdaptiveParams, CusumDesign, CusumParams, DecisionParams, DecisionRule,
    Detector, FalseAlarmTarget, GlrDesign, GlrParams, tune,
};
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTankParams};
use flatbed_ftc::{
    EstimatorTuning, FaultHypothesis, FaultSite, FlatSet, FtcLayer, FtcSettings, IsolationRule,
    Measured, ReconfigMethod, ResidualSpec, SignatureTable,
};
use nalgebra::SVector;
use noise::Noise;

const DT: f64 = 0.1;
const START: f64 = 30.0;

fn settings(decision: DecisionRule) -> FtcSettings {
    FtcSettings {
        estimator: EstimatorTuning {
            cutoff_rad_s: 0.5,
            epsilon_s: 1.0,
        },
        decision_start_s: START,
        isolation_window_s: 20.0,
        reconfiguration: ReconfigMethod::FlatEstimate,
        blend_s: 0.0,
        isolation_rule: IsolationRule::Graded,
        decision,
        protection: Default::default(),
    }
}

fn layer(decision: DecisionRule, thresholds: Vec<f64>) -> FtcLayer<3, 2, 3, 5> {
    let p = ThreeTankParams::default();
    let sets: Vec<Box<dyn FlatSet<3, 2, 3>>> = vec![Box::new(AlphaSet(p)), Box::new(BetaSet(p))];
    let specs = vec![
        ResidualSpec::new("r1x_alpha", 0, Measured::State(1)),
        ResidualSpec::new("r1u_alpha", 0, Measured::Input(0)),
        ResidualSpec::new("r2u_alpha", 0, Measured::Input(1)),
        ResidualSpec::new("r1x_beta", 1, Measured::State(0)),
    ];
    let faults: Vec<FaultHypothesis> = (0..3)
        .map(|k| FaultHypothesis {
            label: format!("Fx{}", k + 1),
            site: FaultSite::Sensor(k),
        })
        .collect();
    let jets = [flatbed_ftc::Jet::<2, 3>::from_row_slice(&[
        0.45, 1e-4, 1e-7, 0.40, 1e-4, 1e-7,
    ])];
    let table = SignatureTable::structural(
        &[&AlphaSet(p) as &dyn FlatSet<3, 2, 3>, &BetaSet(p)],
        &specs,
        &faults,
        &[jets.to_vec(), jets.to_vec()],
    )
    .expect("table");
    let mut ftc =
        FtcLayer::new(sets, specs, table, thresholds, settings(decision), DT).expect("layer");
    let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
    ftc.reset(&ss.x, &ss.u);
    ftc
}

/// Noisy measurements of the steady state: level sensors σ = 0.5 mm, flows σ = 2e-7 m³/s,
/// with a +`fault_m` offset on the level sensor of tank 1 from `onset_s` on.
fn measurements(
    ticks: usize,
    fault_m: f64,
    onset_s: f64,
) -> Vec<(f64, SVector<f64, 3>, SVector<f64, 2>)> {
    let ss = ThreeTankParams::default()
        .steady_state_alpha(0.45, 0.40)
        .expect("steady state");
    let mut noise = Noise::new(42);
    (1..=ticks)
        .map(|k| {
            let t = k as f64 * DT;
            let mut y = ss.x.map(|x| x + 5e-4 * noise.normal());
            if t >= onset_s {
                y[0] += fault_m;
            }
            let u = ss.u.map(|u| u + 2e-7 * noise.normal());
            (t, y, u)
        })
        .collect()
}

/// The fault-free residuals after the start, `[residual][sample]` (thresholds ∞: nothing
/// fires), as the lead's calibration collects them.
fn fault_free_residuals() -> Vec<Vec<f64>> {
    let mut ftc = layer(DecisionRule::Fixed, vec![f64::INFINITY; 4]);
    let mut traces = vec![Vec::new(); 4];
    for (t, y, u) in measurements(3000, 0.0, f64::INFINITY) {
        ftc.tick(t, &y, &u);
        if t >= START {
            for (trace, r) in traces.iter_mut().zip(ftc.residuals()) {
                trace.push(*r);
            }
        }
    }
    traces
}

/// The fault-free peaks |r| after the start.
fn fault_free_peaks() -> Vec<f64> {
    fault_free_residuals()
        .iter()
        .map(|r| r.iter().fold(0.0, |m: f64, x| m.max(x.abs())))
        .collect()
}

#[test]
fn fixed_rule_fires_detects_and_grades_exactly_as_the_thesis_formula() {
    // Residual 0 at 0.7 × its noise peak (noise alone crosses it now and then), the others
    // above theirs, then a 1 cm fault on x1.
    let peaks = fault_free_peaks();
    let thresholds: Vec<f64> = peaks
        .iter()
        .enumerate()
        .map(|(i, p)| if i == 0 { 0.7 * p } else { 1.3 * p })
        .collect();
    let mut ftc = layer(DecisionRule::default(), thresholds);
    let (mut latched, mut detection, mut old_peaks) = (0u64, None, [0.0f64; 4]);
    let (mut quiet_ticks, mut firing_ticks) = (0, 0);
    for (t, y, u) in measurements(3000, 0.01, 200.0) {
        ftc.tick(t, &y, &u);
        // The thesis' rule, written out.
        let deciding = t >= START;
        let fired = ftc
            .normalised()
            .iter()
            .enumerate()
            .filter(|(_, n)| deciding && n.abs() > 1.0)
            .fold(0u64, |m, (i, _)| m | (1 << i));
        latched |= fired;
        if detection.is_none() && fired != 0 {
            detection = Some(t);
        }
        if detection.is_some() && ftc.isolation_t_s().is_none_or(|ti| ti == t) {
            for (p, n) in old_peaks.iter_mut().zip(ftc.normalised()) {
                *p = p.max(n.abs());
            }
        }
        assert_eq!(ftc.fired_now(), fired, "t = {t}");
        assert_eq!(ftc.fired_latched(), latched, "t = {t}");
        assert_eq!(ftc.detection_t_s(), detection, "t = {t}");
        assert_eq!(ftc.peaks_since_detection(), &old_peaks[..], "t = {t}");
        if deciding {
            let abs: Vec<f64> = ftc.normalised().iter().map(|n| n.abs()).collect();
            assert_eq!(ftc.evidence(), &abs[..], "t = {t}: evidence is |r/T|");
            if fired == 0 {
                quiet_ticks += 1;
            } else {
                firing_ticks += 1;
            }
        }
    }
    assert!(
        quiet_ticks > 0 && firing_ticks > 0,
        "{quiet_ticks} {firing_ticks}"
    );
    assert!(
        detection.is_some_and(|t| t < 200.0),
        "noise detection on residual 0"
    );
    assert_eq!(ftc.isolated(), ftc.table().isolate_graded(&old_peaks));
}

/// Hand-set parameters of realistic size (σ₀ ≈ peak/3).
fn hand_params(rule: DecisionRule, peaks: &[f64]) -> Vec<DecisionParams> {
    peaks
        .iter()
        .map(|&p| match rule {
            DecisionRule::Fixed => DecisionParams::Fixed { threshold: 1.2 * p },
            DecisionRule::Cusum(d) => DecisionParams::Cusum(CusumParams {
                mean: 0.0,
                sigma: p / 3.0,
                drift_sigma: d.drift_sigma,
                h: 40.0,
            }),
            DecisionRule::Glr(d) => DecisionParams::Glr(GlrParams {
                mean: 0.0,
                sigma: p / 3.0,
                window_s: d.window_s,
                h: 30.0,
            }),
            DecisionRule::Adaptive(d) => DecisionParams::Adaptive(AdaptiveParams {
                tau_s: d.tau_s,
                scale: p / 3.0,
                c: 4.0,
            }),
        })
        .collect()
}

fn all_rules() -> [DecisionRule; 4] {
    [
        DecisionRule::Fixed,
        DecisionRule::Cusum(CusumDesign::default()),
        DecisionRule::Glr(GlrDesign { window_s: 10.0 }),
        DecisionRule::Adaptive(AdaptiveDesign { tau_s: 50.0 }),
    ]
}

#[test]
fn every_rule_in_the_layer_is_the_offline_detector_fed_the_layers_residuals() {
    // The calibration workflow: tune on the layer's fault-free residuals, then run the same
    // noise with a fault from 200 s on (identical residuals before it: no alarm may come first).
    let training = vec![fault_free_residuals()];
    let target = FalseAlarmTarget {
        per_run: 0.0,
        margin: 1.2,
    };
    for rule in all_rules() {
        let params = tune(&rule, &training, target, DT).expect("tuned");
        let mut ftc = layer(rule, vec![1.0; 4]);
        ftc.set_decision_params(&params)
            .expect("params for the rule");
        let mut offline: Vec<Detector> = params
            .iter()
            .map(|p| Detector::new(p, DT).expect("valid"))
            .collect();
        let mut compared = 0;
        for (t, y, u) in measurements(3000, 0.01, 200.0) {
            ftc.tick(t, &y, &u);
            if t < START {
                assert!(
                    ftc.evidence().iter().all(|e| *e == 0.0),
                    "{rule:?} before the start"
                );
                continue;
            }
            for (i, d) in offline.iter_mut().enumerate() {
                let e = d.update(ftc.residuals()[i]);
                assert_eq!(ftc.evidence()[i], e, "{rule:?}, residual {i}, t = {t}");
            }
            compared += 1;
            // After the detection the layer freezes every adaptive band; the offline ones only
            // freeze at their own alarm.
            if ftc.detection_t_s().is_some() {
                break;
            }
        }
        let detected = ftc.detection_t_s().expect("the fault is detected");
        assert!(
            detected >= 200.0 && compared > 1700,
            "{rule:?}: detected at {detected}"
        );
    }
}

#[test]
fn statistical_rules_fire_nothing_until_tuned_and_take_only_their_own_parameters() {
    let peaks = fault_free_peaks();
    let cusum = DecisionRule::Cusum(CusumDesign::default());
    let mut ftc = layer(cusum, vec![1e-9; 4]);
    for (t, y, u) in measurements(2500, 0.05, 200.0) {
        ftc.tick(t, &y, &u);
        assert_eq!(ftc.fired_now(), 0, "untuned CUSUM fired at {t}");
    }
    let glr = hand_params(DecisionRule::Glr(GlrDesign { window_s: 10.0 }), &peaks);
    assert!(
        ftc.set_decision_params(&glr).is_err(),
        "GLR parameters for a CUSUM layer"
    );
    let other_drift = hand_params(
        DecisionRule::Cusum(CusumDesign { drift_sigma: 1.0 }),
        &peaks,
    );
    assert!(
        ftc.set_decision_params(&other_drift).is_err(),
        "another drift"
    );
    let own = hand_params(cusum, &peaks);
    assert!(
        ftc.set_decision_params(&own[..3]).is_err(),
        "one per residual"
    );
    ftc.set_decision_params(&own).expect("own parameters");
    assert_eq!(
        ftc.thresholds(),
        &[1e-9; 4],
        "thresholds only scale the charts"
    );

    // Fixed: the parameters are the layer's thresholds.
    let mut fixed = layer(DecisionRule::Fixed, vec![1.0; 4]);
    let params = hand_params(DecisionRule::Fixed, &peaks);
    fixed
        .set_decision_params(&params)
        .expect("fixed parameters");
    let expected: Vec<f64> = peaks.iter().map(|p| 1.2 * p).collect();
    assert_eq!(fixed.thresholds(), &expected[..]);
}

#[test]
fn settings_without_a_decision_keep_the_thesis_rule_and_the_others_parse_strictly() {
    let base = r#"
        estimator = { cutoff_rad_s = 0.1, epsilon_s = 2.0 }
        decision_start_s = 30.0
        isolation_window_s = 30.0
        reconfiguration = "flat-estimate"
        blend_s = 0.0
    "#;
    let parse = |extra: &str| toml::from_str::<FtcSettings>(&format!("{base}\n{extra}"));
    let old = parse("").expect("a file from before the decision rules");
    assert_eq!(old.decision, DecisionRule::Fixed);
    assert_eq!(
        parse(r#"decision = { rule = "cusum" }"#)
            .expect("cusum")
            .decision,
        DecisionRule::Cusum(CusumDesign { drift_sigma: 0.5 })
    );
    assert_eq!(
        parse("[decision]\nrule = \"glr\"\nwindow_s = 60.0")
            .expect("glr")
            .decision,
        DecisionRule::Glr(GlrDesign { window_s: 60.0 })
    );
    assert_eq!(
        parse(r#"decision = { rule = "adaptive", tau_s = 100.0 }"#)
            .expect("adaptive")
            .decision,
        DecisionRule::Adaptive(AdaptiveDesign { tau_s: 100.0 })
    );
    for bad in [
        r#"decision = { rule = "cusum", drift = 0.5 }"#,
        r#"decision = { rule = "glr" }"#,
        r#"decision = { rule = "fixed", threshold = 1.0 }"#,
        r#"decision = { rule = "sprt" }"#,
    ] {
        assert!(parse(bad).is_err(), "accepted {bad}");
    }
    // Rules and tuned parameters survive a round trip; saved parameters are read as strictly.
    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct Saved {
        rules: Vec<DecisionRule>,
        params: Vec<DecisionParams>,
    }
    let saved = Saved {
        rules: all_rules().to_vec(),
        params: all_rules()
            .iter()
            .flat_map(|r| hand_params(*r, &[0.25]))
            .collect(),
    };
    let text = toml::to_string(&saved).expect("serialised");
    assert_eq!(toml::from_str::<Saved>(&text).expect("parsed"), saved);
    let extra = "rules = []\n[[params]]\nrule = \"fixed\"\nthreshold = 1.0\nmargin = 1.25";
    assert!(toml::from_str::<Saved>(extra).is_err(), "accepted {extra}");
}
