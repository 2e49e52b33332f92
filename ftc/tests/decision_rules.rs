//! Invariants of the decision rules and of their tuning from fault-free Monte Carlo runs, on
//! synthetic residuals: AR(1) noise (the residuals are low-pass filtered, so strongly
//! autocorrelated) plus a per-run bias (model mismatch).

mod noise;

use flatbed_ftc::ThresholdSet;
use flatbed_ftc::decision::{
    AdaptiveDesign, CusumDesign, CusumParams, DecisionParams, DecisionRule, Detector,
    FalseAlarmTarget, GlrDesign, GlrParams, evaluate, tune,
};
use noise::Noise;

/// A stationary AR(1) sequence x_k = φ·x_{k−1} + √(1 − φ²)·e_k (unit variance), started in its
/// stationary distribution.
struct Ar1 {
    phi: f64,
    x: f64,
}

impl Ar1 {
    fn new(phi: f64, noise: &mut Noise) -> Self {
        Self {
            phi,
            x: noise.normal(),
        }
    }

    fn next(&mut self, noise: &mut Noise) -> f64 {
        self.x = self.phi * self.x + (1.0 - self.phi * self.phi).sqrt() * noise.normal();
        self.x
    }
}

fn cusum(drift_sigma: f64, h: f64) -> Detector {
    Detector::new(
        &DecisionParams::Cusum(CusumParams {
            mean: 0.0,
            sigma: 1.0,
            drift_sigma,
            h,
        }),
        0.1,
    )
    .expect("valid CUSUM")
}

/// Siegmund's approximation of a one-sided CUSUM's average run length for iid N(μ, 1) data,
/// drift κ, level h: ARL ≈ (e^(−2Δb) + 2Δb − 1)/(2Δ²), Δ = μ − κ, b = h + 1.166.
fn siegmund_arl(mean: f64, drift: f64, h: f64) -> f64 {
    let d = mean - drift;
    let b = h + 1.166;
    ((-2.0 * d * b).exp() + 2.0 * d * b - 1.0) / (2.0 * d * d)
}

/// Mean number of samples until the CUSUM alarms on φ-AR(1) noise plus `step` (in σ) from the
/// first sample on, over `seeds` runs (capped at `cap` samples).
fn mean_run_length(phi: f64, step: f64, drift: f64, h: f64, seeds: u64, cap: usize) -> f64 {
    let mut total = 0usize;
    for seed in 0..seeds {
        let mut noise = Noise::new(seed);
        let mut ar = Ar1::new(phi, &mut noise);
        let mut d = cusum(drift, h);
        let n = (1..=cap)
            .find(|_| d.update(ar.next(&mut noise) + step) > 1.0)
            .unwrap_or(cap);
        total += n;
    }
    total as f64 / seeds as f64
}

#[test]
fn cusum_delay_after_a_step_matches_siegmund_on_white_noise_and_the_drift_rate_on_ar1() {
    // White noise, a 1σ step, κ = 0.5, h = 8: Siegmund's ARL₁ (16.3 samples).
    let white = mean_run_length(0.0, 1.0, 0.5, 8.0, 4000, 10_000);
    let expected = siegmund_arl(1.0, 0.5, 8.0);
    assert!(
        (white / expected - 1.0).abs() < 0.04,
        "white noise: {white} samples, Siegmund {expected}"
    );
    // AR(1), φ = 0.8 (correlation time 5 samples): the iid formula does not apply; the first-order
    // delay h/(δ − κ) does (the statistic drifts up at δ − κ per sample whatever the noise's
    // correlation, so delay/h → 1/(δ − κ) as h grows).
    for (step, h) in [(1.0, 40.0), (2.0, 40.0), (2.0, 120.0)] {
        let ar = mean_run_length(0.8, step, 0.5, h, 2000, 100_000);
        let first_order = h / (step - 0.5);
        assert!(
            (ar / first_order - 1.0).abs() < 0.10,
            "AR(1), step {step}σ, h {h}: {ar} samples, h/(δ − κ) = {first_order}"
        );
    }
}

#[test]
fn autocorrelation_shortens_the_fault_free_run_length_far_below_the_iid_formula() {
    // Two-sided, κ = 0.5, h = 8: for iid noise the mean time to a false alarm is half the
    // one-sided Siegmund ARL₀ (≈ 9600 samples) ...
    let iid_formula = siegmund_arl(0.0, 0.5, 8.0) / 2.0;
    let white = mean_run_length(0.0, 0.0, 0.5, 8.0, 600, 1_000_000);
    assert!(
        (white / iid_formula - 1.0).abs() < 0.15,
        "white noise: {white} samples, formula {iid_formula}"
    );
    // ... but AR(1) noise with the same variance (φ = 0.8) alarms within a hundred samples: a
    // level set from the iid formula would false-alarm in every run. Hence tuning from runs.
    let ar = mean_run_length(0.8, 0.0, 0.5, 8.0, 600, 1_000_000);
    assert!(
        ar < iid_formula / 50.0,
        "AR(1): {ar} samples vs iid formula {iid_formula}"
    );
}

#[test]
fn glr_statistic_equals_the_brute_force_maximum_over_the_window() {
    let (mean, sigma, dt) = (0.3, 2.0, 0.1);
    let window = 17; // 1.7 s at 0.1 s
    let mut d = Detector::new(
        &DecisionParams::Glr(GlrParams {
            mean,
            sigma,
            window_s: window as f64 * dt,
            h: 1.0,
        }),
        dt,
    )
    .expect("valid GLR");
    let mut noise = Noise::new(7);
    let mut r = Vec::new();
    for k in 0..120 {
        // White noise with a change in mean at sample 60.
        r.push(mean + sigma * (noise.normal() + if k >= 60 { 1.5 } else { 0.0 }));
        let stat = d.update(r[k]);
        let first = (k + 1).saturating_sub(window);
        let brute = (first..=k)
            .map(|j| {
                let sum: f64 = r[j..=k].iter().map(|x| (x - mean) / sigma).sum();
                sum * sum / (2.0 * (k - j + 1) as f64)
            })
            .fold(0.0, f64::max);
        assert!(
            (stat - brute).abs() <= 1e-12 * brute.max(1.0),
            "sample {k}: {stat} vs {brute}"
        );
        assert_eq!(d.evidence(), stat, "h = 1: the evidence is the statistic");
    }
}

/// Fault-free Monte Carlo runs, `runs[run][residual][sample]`: residual i is gainᵢ·b + AR(1)
/// noise with σ = 1, b the run's mismatch bias drawn uniformly in ±`bias_box` (shared by the
/// residuals, as one parameter corner moves all of them).
fn monte_carlo(runs: usize, samples: usize, bias_box: f64, seed: u64) -> Vec<Vec<Vec<f64>>> {
    let gains = [1.0, -0.5, 0.2];
    let mut noise = Noise::new(seed);
    (0..runs)
        .map(|_| {
            let b = bias_box * (2.0 * noise.uniform() - 1.0);
            gains
                .iter()
                .map(|g| {
                    let mut ar = Ar1::new(0.95, &mut noise);
                    (0..samples).map(|_| g * b + ar.next(&mut noise)).collect()
                })
                .collect()
        })
        .collect()
}

fn rules() -> [DecisionRule; 4] {
    [
        DecisionRule::Fixed,
        DecisionRule::Cusum(CusumDesign { drift_sigma: 1.0 }),
        DecisionRule::Glr(GlrDesign { window_s: 3.0 }),
        DecisionRule::Adaptive(AdaptiveDesign { tau_s: 20.0 }),
    ]
}

const DT: f64 = 0.1;

/// No false alarm on the training runs, with the thesis' margin.
const NO_ALARM: FalseAlarmTarget = FalseAlarmTarget {
    per_run: 0.0,
    margin: 1.25,
};

#[test]
fn tuned_levels_keep_the_training_false_alarm_rate_within_the_target() {
    let runs = monte_carlo(200, 800, 1.5, 11);
    for rule in rules() {
        for (p, margin) in [(0.05, 1.0), (0.05, 1.25), (0.02, 1.0), (0.0, 1.0)] {
            let params =
                tune(&rule, &runs, FalseAlarmTarget { per_run: p, margin }, DT).expect("tuned");
            assert!(params.iter().all(|q| q.rule() == rule));
            let fa = evaluate(&params, &runs, DT).expect("evaluated");
            let allowed = (p * runs.len() as f64).floor() as usize;
            assert!(
                fa.alarmed_runs() <= allowed,
                "{rule:?} p {p} margin {margin}: {} of {} runs alarmed",
                fa.alarmed_runs(),
                fa.runs()
            );
            if allowed > 0 && margin == 1.0 {
                // Not the worst run: the quantile lets some runs through (each residual's
                // worst run exceeds the level of the next rank).
                assert!(
                    fa.alarmed_runs() > 0,
                    "{rule:?} p {p}: level is the maximum"
                );
            }
        }
    }
}

#[test]
fn fixed_rule_tuned_for_no_false_alarm_is_the_thesis_threshold() {
    let runs = monte_carlo(40, 500, 1.5, 3);
    let params = tune(&DecisionRule::Fixed, &runs, NO_ALARM, DT).expect("tuned");
    let peaks: Vec<Vec<f64>> = runs
        .iter()
        .map(|run| {
            run.iter()
                .map(|r| r.iter().fold(0.0, |m: f64, x| m.max(x.abs())))
                .collect()
        })
        .collect();
    let thesis = ThresholdSet::from_peaks(
        vec!["a".into(), "b".into(), "c".into()],
        (0..runs.len()).map(|i| i.to_string()).collect(),
        &peaks,
        1.25,
    );
    for (p, t) in params.iter().zip(&thesis.values) {
        assert_eq!(*p, DecisionParams::Fixed { threshold: *t });
    }
}

#[test]
fn held_out_evaluation_counts_exactly_the_runs_that_alarm() {
    let training = monte_carlo(60, 600, 1.5, 5);
    for rule in rules() {
        let target = FalseAlarmTarget {
            per_run: 0.0,
            margin: 1.0,
        };
        let params = tune(&rule, &training, target, DT).expect("tuned");
        // Held out: every training run as it was (none alarms at the worst-run level), and
        // every fifth one again with a large step on residual (copy index mod 3) from its middle
        // on, which must alarm that residual and no other.
        let mut held_out = training.clone();
        let mut expected = vec![0u64; training.len()];
        for (n, run) in training.iter().enumerate().step_by(5) {
            let mut stepped = run.clone();
            let i = n % 3;
            // 100σ: far beyond the bias box (±1.5σ) and the noise.
            for x in &mut stepped[i][300..] {
                *x += 100.0;
            }
            held_out.push(stepped);
            expected.push(1 << i);
        }
        let fa = evaluate(&params, &held_out, DT).expect("evaluated");
        assert_eq!(fa.by_run, expected, "{rule:?}");
        let steps = expected.iter().filter(|m| **m != 0).count();
        assert_eq!(fa.alarmed_runs(), steps);
        assert_eq!(fa.runs(), training.len() + steps);
        for i in 0..3 {
            let by_i = expected.iter().filter(|m| **m & (1 << i) != 0).count();
            assert_eq!(fa.alarmed_by_residual(i), by_i);
        }
        assert!((fa.rate() - steps as f64 / fa.runs() as f64).abs() < 1e-15);
        let bound = fa.upper_bound(0.95).expect("bound");
        assert!(bound > fa.rate() && bound < 1.0);
    }
}

#[test]
fn an_adaptive_band_lets_a_slow_ramp_through_but_not_a_step() {
    // Training: AR(1) noise with biases in ±2σ; 50 runs and p = 1 %: the worst run sets c.
    let training = monte_carlo(50, 3000, 2.0, 21);
    let target = FalseAlarmTarget {
        per_run: 0.01,
        margin: 1.25,
    };
    let tau_s = 10.0;
    let adaptive = tune(
        &DecisionRule::Adaptive(AdaptiveDesign { tau_s }),
        &training,
        target,
        DT,
    )
    .expect("tuned");
    let fixed = tune(&DecisionRule::Fixed, &training, target, DT).expect("tuned");
    let DecisionParams::Adaptive(a) = adaptive[0] else {
        panic!("adaptive parameters expected");
    };
    let band = a.c * a.scale;
    // The band is linear in r: on a ramp of ρ per sample its departure settles at ρ·τ/dt. With
    // ρ·τ/dt = 15 % of the band, inside the 25 % margin over the worst training noise, no run may
    // alarm, although the ramp ends 4.5 bands (far beyond the fixed threshold) from where it
    // started. A step of 2 bands must alarm at its first sample.
    let rho = 0.15 * band * DT / tau_s;
    let step = 2.0 * band;
    for run in &training {
        let r = &run[0];
        let ramp: Vec<f64> = r
            .iter()
            .enumerate()
            .map(|(k, x)| x + rho * k as f64)
            .collect();
        let mut d = Detector::new(&adaptive[0], DT).expect("valid");
        assert!(ramp.iter().all(|&x| d.update(x) <= 1.0), "ramp alarmed");
        let mut f = Detector::new(&fixed[0], DT).expect("valid");
        assert!(
            ramp.iter().any(|&x| f.update(x) > 1.0),
            "fixed missed the ramp"
        );
        let mut d = Detector::new(&adaptive[0], DT).expect("valid");
        let first = r
            .iter()
            .enumerate()
            .position(|(k, x)| d.update(x + if k >= 1500 { step } else { 0.0 }) > 1.0);
        assert_eq!(first, Some(1500), "step");
    }
}

#[test]
fn tuning_rejects_what_it_cannot_guarantee() {
    let runs = monte_carlo(10, 50, 1.0, 1);
    let rule = DecisionRule::Cusum(CusumDesign::default());
    let t = |per_run, margin| FalseAlarmTarget { per_run, margin };
    assert!(
        tune(&rule, &runs, t(0.01, 0.9), DT).is_err(),
        "margin below 1"
    );
    assert!(tune(&rule, &runs, t(1.0, 1.2), DT).is_err(), "p = 1");
    assert!(tune(&rule, &[], t(0.01, 1.2), DT).is_err(), "no runs");
    let mut ragged = runs.clone();
    ragged[3].pop();
    assert!(
        tune(&rule, &ragged, t(0.01, 1.2), DT).is_err(),
        "ragged runs"
    );
    let flat = vec![vec![vec![0.5; 50]]; 4];
    assert!(tune(&rule, &flat, t(0.01, 1.2), DT).is_err(), "σ₀ = 0");
    let params = tune(&rule, &runs, t(0.01, 1.2), DT).expect("tuned");
    assert!(
        evaluate(&params[..2], &runs, DT).is_err(),
        "one parameter set per residual"
    );
}

#[test]
fn every_rule_signs_its_evidence_by_the_direction_of_the_change() {
    // Fault-free noise tunes each rule, then a step of ±20σ: the signed evidence of the step's
    // alarm has the step's sign and the evidence's magnitude.
    let runs = monte_carlo(40, 400, 0.5, 5);
    for rule in rules() {
        let params = tune(&rule, &runs, NO_ALARM, DT).expect("tuned");
        for step in [20.0, -20.0] {
            let mut d = Detector::new(&params[0], DT).expect("detector");
            let mut noise = Noise::new(17);
            let mut ar = Ar1::new(0.9, &mut noise);
            for _ in 0..200 {
                d.update(0.3 * ar.next(&mut noise));
            }
            let mut alarmed = false;
            for _ in 0..400 {
                d.update(step + 0.3 * ar.next(&mut noise));
                if d.evidence() > 1.0 {
                    alarmed = true;
                    break;
                }
            }
            assert!(alarmed, "{rule:?}: a {step}σ step did not alarm");
            assert_eq!(
                d.signed_evidence(),
                d.evidence().copysign(step),
                "{rule:?} step {step}"
            );
        }
    }
}
