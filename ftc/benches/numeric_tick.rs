//! One FTC tick of the three-tank (case B, six residuals) and the quadrotor with the
//! hand-written reverse maps and with the reverse maps solved numerically from f and h
//! (`NumericFlatSet`, Newton warm-started from the last tick), side by side. The measured levels
//! (positions) carry a slow sinusoid so that every tick's jets move and Newton iterates.

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed_ftc::analysis::{NumericFlatSet, StateSubset, jet_equations, jet_unknowns};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::quadrotor_flat::QuadrotorFlatSet;
use flatbed_ftc::models::three_tank::{AlphaSet, BetaSet, ThreeTank, ThreeTankParams};
use flatbed_ftc::{EstimatorTuning, IsolationRule, ReconfigMethod};
use flatbed_ftc::{
    Expect, FaultHypothesis, FaultSite, FlatPoint, FlatSet, FtcLayer, FtcSettings, Measured,
    ResidualSpec, SignatureTable,
};
use nalgebra::SVector;
use std::hint::black_box;

fn settings(cutoff_rad_s: f64, epsilon_s: f64) -> FtcSettings {
    FtcSettings {
        estimator: EstimatorTuning {
            cutoff_rad_s,
            epsilon_s,
        },
        decision_start_s: 1.0,
        isolation_window_s: 1.0,
        reconfiguration: ReconfigMethod::Off,
        blend_s: 0.0,
        isolation_rule: IsolationRule::Graded,
        decision: Default::default(),
        protection: Default::default(),
    }
}

fn table(specs: &[ResidualSpec], faults: usize) -> SignatureTable {
    SignatureTable {
        faults: (0..faults)
            .map(|k| FaultHypothesis {
                label: format!("F{k}"),
                site: FaultSite::Sensor(k),
            })
            .collect(),
        residuals: specs.iter().map(|s| s.name.clone()).collect(),
        cells: vec![vec![Expect::Either; specs.len()]; faults],
    }
}

fn three_tank(c: &mut Criterion) {
    const NW: usize = jet_unknowns(3, 2, 3);
    const NJ: usize = jet_equations(2, 3);
    let p = ThreeTankParams::default();
    let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
    let specs = vec![
        ResidualSpec::new("r1x_alpha", 0, Measured::State(1)),
        ResidualSpec::new("r1u_alpha", 0, Measured::Input(0)),
        ResidualSpec::new("r2u_alpha", 0, Measured::Input(1)),
        ResidualSpec::new("r1x_beta", 1, Measured::State(0)),
        ResidualSpec::new("r1u_beta", 1, Measured::Input(0)),
        ResidualSpec::new("r2u_beta", 1, Measured::Input(1)),
    ];
    let numeric = |outputs: [usize; 2], name| -> Box<dyn FlatSet<3, 2, 3>> {
        Box::new(
            NumericFlatSet::<_, _, 3, 2, 3, NW, NJ>::new(
                ThreeTank(p),
                StateSubset::<3, 2>::new(outputs).expect("states"),
                name,
                ["m", "m"],
                ss,
            )
            .and_then(|s| s.with_scale([0.5; 3], [1e-4; 2]))
            .expect("numeric set"),
        )
    };
    let mut group = c.benchmark_group("ftc_tick_three_tank_case_b_reverse_map");
    let variants: [(&str, Vec<Box<dyn FlatSet<3, 2, 3>>>); 2] = [
        (
            "hand-written",
            vec![Box::new(AlphaSet(p)), Box::new(BetaSet(p))],
        ),
        (
            "numeric",
            vec![numeric([0, 2], "alpha"), numeric([1, 2], "beta")],
        ),
    ];
    for (name, sets) in variants {
        let mut ftc = FtcLayer::<3, 2, 3, 5>::new(
            sets,
            specs.clone(),
            table(&specs, 3),
            vec![1e-2, 5e-6, 1e-5, 1e-2, 8e-6, 5e-6],
            settings(0.1, 2.0),
            0.1,
        )
        .expect("layer");
        ftc.reset(&ss.x, &ss.u);
        let mut t: f64 = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 0.1;
                let mut y = ss.x;
                y[0] += 1e-3 * (0.05 * t).sin();
                black_box(ftc.tick(t, black_box(&y), black_box(&ss.u)))
            })
        });
        assert_eq!(ftc.map_failures(), 0, "{name}: a map failed");
    }
    group.finish();
}

fn quadrotor(c: &mut Criterion) {
    const NW: usize = jet_unknowns(12, 4, 5);
    const NJ: usize = jet_equations(4, 5);
    let p = QuadrotorParams::default();
    let mut x = SVector::<f64, 12>::zeros();
    x[idx::Z] = 3.0;
    let u = SVector::<f64, 4>::new(p.mass_kg * p.g_m_s2, 0.0, 0.0, 0.0);
    let specs: Vec<ResidualSpec> = [
        ("r1x", Measured::State(idx::THETA)),
        ("r2x", Measured::State(idx::PHI)),
        ("r1u", Measured::Input(0)),
        ("r2u", Measured::Input(1)),
        ("r3u", Measured::Input(2)),
        ("r4u", Measured::Input(3)),
    ]
    .into_iter()
    .map(|(n, m)| ResidualSpec::new(n, 0, m))
    .collect();
    let numeric: Box<dyn FlatSet<12, 4, 5>> = Box::new(
        NumericFlatSet::<_, _, 12, 4, 5, NW, NJ>::new(
            Quadrotor(p),
            StateSubset::<12, 4>::new([idx::X, idx::Y, idx::Z, idx::PSI]).expect("states"),
            "alpha",
            ["m", "m", "m", "rad"],
            FlatPoint { x, u },
        )
        .expect("numeric set"),
    );
    let mut group = c.benchmark_group("ftc_tick_quadrotor_reverse_map");
    group.sample_size(20);
    let variants: [(&str, Box<dyn FlatSet<12, 4, 5>>); 2] = [
        ("hand-written", Box::new(QuadrotorFlatSet(p))),
        ("numeric", numeric),
    ];
    for (name, set) in variants {
        let mut ftc = FtcLayer::<12, 4, 5, 9>::new(
            vec![set],
            specs.clone(),
            table(&specs, 6),
            vec![1e-2, 1e-2, 0.7, 0.07, 1.6, 1.4],
            settings(10.0, 0.02),
            0.01,
        )
        .expect("layer");
        ftc.reset(&x, &u);
        let mut t: f64 = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 0.01;
                let mut y = x;
                y[idx::X] += 0.01 * (0.5 * t).sin();
                black_box(ftc.tick(t, black_box(&y), black_box(&u)))
            })
        });
        assert_eq!(ftc.map_failures(), 0, "{name}: a map failed");
    }
    group.finish();
}

criterion_group!(benches, three_tank, quadrotor);
criterion_main!(benches);
