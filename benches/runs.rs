//! Whole runs: `reproduce three-tank`, `reproduce quadrotor`, and one closed-loop second of the
//! Rapier quadrotor (1 kHz physics, FTC and control at 100 Hz), from which the real-time factor
//! follows (1 s / median).

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed::scenario::{Fidelity, QUADROTOR_TOML, Scenario, THREE_TANK_TOML};
use std::hint::black_box;

fn reproductions(c: &mut Criterion) {
    let tanks = Scenario::from_toml(THREE_TANK_TOML, "built-in").expect("scenario");
    let quad = Scenario::from_toml(QUADROTOR_TOML, "built-in").expect("scenario");
    let mut g = c.benchmark_group("reproduce");
    g.sample_size(10);
    g.bench_function("three_tank", |b| {
        b.iter(|| {
            black_box(flatbed::reproduce::three_tank(&tanks, Fidelity::Analytical).expect("runs"))
        })
    });
    g.bench_function("quadrotor", |b| {
        b.iter(|| {
            black_box(flatbed::reproduce::quadrotor(&quad, Fidelity::Analytical).expect("runs"))
        })
    });
    g.finish();
}

fn rapier_second(c: &mut Criterion) {
    let mut sc = Scenario::from_toml(QUADROTOR_TOML, "built-in").expect("scenario");
    sc.fidelity = Fidelity::Rapier;
    sc.duration_s = 1.0;
    sc.faults.clear();
    let th = flatbed::runner::calibrate(&sc, 1).expect("thresholds");
    let table = flatbed::quadrotor::structural_table(&sc).expect("table");
    let mut g = c.benchmark_group("closed_loop_second");
    g.sample_size(20);
    g.bench_function("rapier_quadrotor", |b| {
        b.iter(|| {
            black_box(
                flatbed::quadrotor::simulate(&sc, Some(&th.values), &table, false).expect("runs"),
            )
        })
    });
    sc.fidelity = Fidelity::Analytical;
    g.bench_function("analytical_quadrotor", |b| {
        b.iter(|| {
            black_box(
                flatbed::quadrotor::simulate(&sc, Some(&th.values), &table, false).expect("runs"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, reproductions, rapier_second);
criterion_main!(benches);
