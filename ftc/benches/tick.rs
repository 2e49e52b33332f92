//! One FTC tick (estimators, flat maps of every set, residuals, decision, isolation,
//! reconfiguration) for the three-tank (case B: two sets, six residuals) and the quadrotor, with
//! each decision rule, measured side by side in one run.

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed_ftc::decision::{
    AdaptiveDesign, AdaptiveParams, CusumDesign, CusumParams, GlrDesign, GlrParams,
};
use flatbed_ftc::models::quadrotor::{QuadrotorParams, idx};
use flatbed_ftc::models::quadrotor_flat::QuadrotorFlatSet;
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTankParams};
use flatbed_ftc::{
    DecisionParams, DecisionRule, DerivativeEstimator, EstimatorTuning, FaultHypothesis, FaultSite,
    FlatSet, FtcLayer, FtcSettings, IsolationRule, Measured, ReconfigMethod, ResidualSpec,
    SignatureTable,
};
use nalgebra::SVector;
use std::hint::black_box;

fn settings(cutoff: f64, eps: f64, decision: DecisionRule) -> FtcSettings {
    FtcSettings {
        estimator: EstimatorTuning {
            cutoff_rad_s: cutoff,
            epsilon_s: eps,
        },
        decision_start_s: 1.0,
        isolation_window_s: 1.0,
        reconfiguration: ReconfigMethod::FlatEstimate,
        blend_s: 0.0,
        isolation_rule: IsolationRule::Graded,
        decision,
        protection: Default::default(),
    }
}

/// Each rule with parameters of the size of the thresholds; the GLR window is three estimator
/// delays (`delay_s`, s) and the adaptive time constant ten.
fn rules(
    thresholds: &[f64],
    delay_s: f64,
) -> Vec<(&'static str, DecisionRule, Vec<DecisionParams>)> {
    let cusum = CusumDesign::default();
    let glr = GlrDesign {
        window_s: 3.0 * delay_s,
    };
    let adaptive = AdaptiveDesign {
        tau_s: 10.0 * delay_s,
    };
    let each = |f: &dyn Fn(f64) -> DecisionParams| thresholds.iter().map(|&t| f(t)).collect();
    vec![
        (
            "fixed",
            DecisionRule::Fixed,
            each(&|t| DecisionParams::Fixed { threshold: t }),
        ),
        (
            "cusum",
            DecisionRule::Cusum(cusum),
            each(&|t| {
                DecisionParams::Cusum(CusumParams {
                    mean: 0.0,
                    sigma: t / 3.0,
                    drift_sigma: cusum.drift_sigma,
                    h: 20.0,
                })
            }),
        ),
        (
            "glr",
            DecisionRule::Glr(glr),
            each(&|t| {
                DecisionParams::Glr(GlrParams {
                    mean: 0.0,
                    sigma: t / 3.0,
                    window_s: glr.window_s,
                    h: 20.0,
                })
            }),
        ),
        (
            "adaptive",
            DecisionRule::Adaptive(adaptive),
            each(&|t| {
                DecisionParams::Adaptive(AdaptiveParams {
                    tau_s: adaptive.tau_s,
                    scale: t / 3.0,
                    c: 4.0,
                })
            }),
        ),
    ]
}

fn three_tank(c: &mut Criterion) {
    let p = ThreeTankParams::default();
    let specs = vec![
        ResidualSpec::new("r1x_alpha", 0, Measured::State(1)),
        ResidualSpec::new("r1u_alpha", 0, Measured::Input(0)),
        ResidualSpec::new("r2u_alpha", 0, Measured::Input(1)),
        ResidualSpec::new("r1x_beta", 1, Measured::State(0)),
        ResidualSpec::new("r1u_beta", 1, Measured::Input(0)),
        ResidualSpec::new("r2u_beta", 1, Measured::Input(1)),
    ];
    let faults: Vec<FaultHypothesis> = (0..3)
        .map(|k| FaultHypothesis {
            label: format!("Fx{}", k + 1),
            site: FaultSite::Sensor(k),
        })
        .chain((0..2).map(|l| FaultHypothesis {
            label: format!("Fu{}", l + 1),
            site: FaultSite::Actuator(l),
        }))
        .collect();
    let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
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
    let thresholds = vec![1e-2, 5e-6, 1e-5, 1e-2, 8e-6, 5e-6];
    let tuning = settings(0.1, 2.0, DecisionRule::Fixed).estimator;
    let delay_s = DerivativeEstimator::<3, 5>::new(tuning, 0.1)
        .expect("estimator")
        .delay_s();
    let mut group = c.benchmark_group("ftc_tick_three_tank_case_b");
    for (name, rule, params) in rules(&thresholds, delay_s) {
        let sets: Vec<Box<dyn FlatSet<3, 2, 3>>> =
            vec![Box::new(AlphaSet(p)), Box::new(BetaSet(p))];
        let mut ftc = FtcLayer::<3, 2, 3, 5>::new(
            sets,
            specs.clone(),
            table.clone(),
            thresholds.clone(),
            settings(0.1, 2.0, rule),
            0.1,
        )
        .expect("layer");
        ftc.set_decision_params(&params).expect("parameters");
        ftc.reset(&ss.x, &ss.u);
        let mut t = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 0.1;
                black_box(ftc.tick(t, black_box(&ss.x), black_box(&ss.u)))
            })
        });
    }
    group.finish();
}

fn quadrotor(c: &mut Criterion) {
    let p = QuadrotorParams::default();
    let specs = vec![
        ResidualSpec::new("r1x", 0, Measured::State(idx::THETA)),
        ResidualSpec::new("r2x", 0, Measured::State(idx::PHI)),
        ResidualSpec::new("r1u", 0, Measured::Input(0)),
        ResidualSpec::new("r2u", 0, Measured::Input(1)),
        ResidualSpec::new("r3u", 0, Measured::Input(2)),
        ResidualSpec::new("r4u", 0, Measured::Input(3)),
    ];
    let faults: Vec<FaultHypothesis> = [idx::X, idx::Y, idx::Z, idx::PSI, idx::THETA, idx::PHI]
        .iter()
        .enumerate()
        .map(|(i, &k)| FaultHypothesis {
            label: format!("Fx{}", i + 1),
            site: FaultSite::Sensor(k),
        })
        .collect();
    let table = SignatureTable {
        residuals: specs.iter().map(|s| s.name.clone()).collect(),
        cells: vec![vec![flatbed_ftc::Expect::Either; 6]; faults.len()],
        faults,
    };
    let thresholds = vec![1e-2, 1e-2, 0.7, 0.07, 1.6, 1.4];
    let mut x = SVector::<f64, 12>::zeros();
    x[idx::Z] = 1.0;
    let u = SVector::<f64, 4>::new(p.mass_kg * p.g_m_s2, 0.0, 0.0, 0.0);
    let tuning = settings(10.0, 0.02, DecisionRule::Fixed).estimator;
    let delay_s = DerivativeEstimator::<5, 9>::new(tuning, 0.01)
        .expect("estimator")
        .delay_s();
    let mut group = c.benchmark_group("ftc_tick_quadrotor");
    for (name, rule, params) in rules(&thresholds, delay_s) {
        let sets: Vec<Box<dyn FlatSet<12, 4, 5>>> = vec![Box::new(QuadrotorFlatSet(p))];
        let mut ftc = FtcLayer::<12, 4, 5, 9>::new(
            sets,
            specs.clone(),
            table.clone(),
            thresholds.clone(),
            settings(10.0, 0.02, rule),
            0.01,
        )
        .expect("layer");
        ftc.set_decision_params(&params).expect("parameters");
        ftc.reset(&x, &u);
        let mut t = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 0.01;
                black_box(ftc.tick(t, black_box(&x), black_box(&u)))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, three_tank, quadrotor);
criterion_main!(benches);
