//! Whole runs: `reproduce three-tank`, `reproduce quadrotor`, and one closed-loop second of the
//! Rapier quadrotor (1 kHz physics, FTC and control at 100 Hz), from which the real-time factor
//! follows (1 s / median).
//!
//! The one-second scenario is validated as a file's would be, so a benchmark whose scenario
//! the checks refuse fails at once (CI runs every benchmark once, `cargo bench -- --test`).

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed::design::DesignOptions;
use flatbed::experiments;
use flatbed::record::NoRecorder;
use flatbed::scenario::Fidelity;
use std::hint::black_box;

fn reproductions(c: &mut Criterion) {
    let mut g = c.benchmark_group("reproduce");
    g.sample_size(10);
    for id in ["three-tank", "quadrotor"] {
        let system = flatbed::systems::builtin(id).expect("built-in system");
        let base = flatbed::systems::scenario_of(system).expect("scenario");
        g.bench_function(id.replace('-', "_"), |b| {
            b.iter(|| {
                black_box(
                    experiments::reproduce(system, &base, &Fidelity::analytical()).expect("runs"),
                )
            })
        });
    }
    g.finish();
}

fn rapier_second(c: &mut Criterion) {
    let system = flatbed::systems::builtin("quadrotor").expect("built-in system");
    let mut sc = flatbed::systems::scenario_of(system).expect("scenario");
    sc.duration_s = 1.0;
    // Decisions start inside the second (the shipped 2 s would be past its end).
    sc.ftc.decision_start_s = 0.5;
    sc.faults.clear();
    system
        .validate(&sc)
        .expect("the one-second scenario is valid");
    let design = system
        .design(&sc, &DesignOptions::default())
        .expect("design");
    let mut g = c.benchmark_group("closed_loop_second");
    g.sample_size(20);
    for fidelity in ["rapier", "analytical"] {
        sc.fidelity = Fidelity::named(fidelity);
        system
            .validate(&sc)
            .expect("the one-second scenario is valid");
        g.bench_function(format!("{fidelity}_quadrotor"), |b| {
            b.iter(|| black_box(system.run(&sc, &design, &mut NoRecorder).expect("runs")))
        });
    }
    g.finish();
}

criterion_group!(benches, reproductions, rapier_second);
criterion_main!(benches);
