//! One simulated second of the Rapier quadrotor: 1 kHz physics, a 100 Hz hover-hold command
//! (the plant alone, no FTC loop). Per physics step = time / 1000; real-time factor = 1 s / time.

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed_physics::{Plant, RapierQuadParams, RapierQuadrotor};
use nalgebra::SVector;
use std::hint::black_box;

fn one_second(params: &RapierQuadParams) -> SVector<f64, 12> {
    let mut rq = RapierQuadrotor::hovering(params.clone(), 1.0).expect("valid params");
    let w = params.hover_thrust_n();
    for _ in 0..100 {
        // Hover hold: thrust corrected for the height error, attitude held level.
        let x = rq.state();
        let u1 = w + 2.0 * (1.0 - x[2]) - 1.5 * x[5];
        let u = SVector::<f64, 4>::new(
            u1,
            -2.0 * x[9],
            -20.0 * x[7] - 8.0 * x[10],
            -20.0 * x[8] - 8.0 * x[11],
        );
        if rq.step(&u, 0.01).is_err() {
            break;
        }
    }
    rq.state()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("rapier_quad");
    g.sample_size(30);
    let ideal = RapierQuadParams::ideal();
    g.bench_function("1 s, 1 kHz physics, 100 Hz hover hold, ideal", |b| {
        b.iter(|| black_box(one_second(&ideal)))
    });
    let full = RapierQuadParams {
        drag: flatbed_physics::rapier_quad::DragParams {
            enabled: true,
            ..Default::default()
        },
        wind: flatbed_physics::rapier_quad::WindParams {
            enabled: true,
            mean_m_s: [1.0, 0.0, 0.0],
            ..Default::default()
        },
        ..RapierQuadParams::default()
    };
    g.bench_function(
        "1 s, 1 kHz physics, 100 Hz hover hold, lag+drag+wind",
        |b| b.iter(|| black_box(one_second(&full))),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
