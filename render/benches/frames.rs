//! Frames per second of the full quadrotor scene (grid, 3 vehicles, reference + 3 paths of
//! 2000 points, markers): render only, and render + read-back + PNG encode (in memory).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use flatbed_render::glam::{Quat, Vec3};
use flatbed_render::{Image, Marker, Polyline, QuadScene, RenderSize, Renderer, Vehicle, palette};

fn paths() -> Vec<Vec<Vec3>> {
    let n = 2000;
    (0..4)
        .map(|k| {
            (0..n)
                .map(|i| {
                    let t = i as f32 / (n - 1) as f32 * std::f32::consts::TAU;
                    let d = 0.3 * k as f32 * (t / 6.0);
                    Vec3::new(
                        6.0 * t.sin() - d,
                        3.0 * (2.0 * t).sin() + d,
                        1.5 + 0.5 * t.sin() + d,
                    )
                })
                .collect()
        })
        .collect()
}

fn scene(p: &[Vec<Vec3>]) -> QuadScene<'_> {
    let mut s = QuadScene::default();
    s.paths.push(Polyline::reference(&p[0][..]));
    for (k, run) in p[1..].iter().enumerate() {
        s.paths.push(Polyline::run(&run[..], k));
        let mut v = Vehicle::new(
            run[run.len() - 1],
            Quat::from_rotation_z(k as f32),
            palette(k),
        );
        v.arm_length = 0.45;
        s.vehicles.push(v);
        s.markers.push(Marker::fault_onset(run[800]));
        s.markers.push(Marker::fault_isolated(run[900]));
    }
    s
}

fn frames(c: &mut Criterion) {
    let p = paths();
    let s = scene(&p);
    for (size, samples) in [
        (RenderSize::new(640, 480), 4),
        (RenderSize::HD, 4),
        (RenderSize::new(640, 480), 1),
        (RenderSize::HD, 1),
    ] {
        let mut r = match Renderer::with_samples(size, samples) {
            Ok(r) => r,
            Err(e) => {
                println!("SKIPPED frames bench: {e}");
                return;
            }
        };
        let name = format!("{}x{}_msaa{samples}", size.width, size.height);
        let mut g = c.benchmark_group(format!("quad_scene_{name}"));
        g.throughput(Throughput::Elements(1));
        g.sample_size(20);
        g.warm_up_time(std::time::Duration::from_secs(1));
        g.measurement_time(std::time::Duration::from_secs(4));
        g.bench_function("render_only", |b| {
            b.iter(|| r.draw_quad(&s).expect("draw"));
        });
        let mut img = Image::default();
        g.bench_function("render_readback_png", |b| {
            b.iter(|| {
                r.render_quad_into(&s, &mut img).expect("render");
                img.encode_png().expect("png")
            });
        });
        g.finish();
    }
}

criterion_group!(benches, frames);
criterion_main!(benches);
