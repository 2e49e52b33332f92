//! Frames per second of the full quadrotor scene (grid with metre labels, 3 vehicles,
//! reference + 3 paths of 2000 points, 6 markers, a legend):
//!
//! * `render_only`: draw and wait for the GPU;
//! * `render_readback_png`: one frame after the other on this thread: draw, read back,
//!   labels, PNG encoding (in memory, picture settings);
//! * `png_picture`, `png_frame`: PNG encoding alone, with the settings of pictures and of
//!   frame sequences;
//! * `sequence`: what `flatbed run --frames` does: [`FrameWriter`] with one encoder thread
//!   per core, writing 30 frames as PNG files into a temporary directory (read-back of
//!   frame k overlapping the rendering of k + 1, labels and encoding on the encoders).
//!   Criterion's throughput line is then frames per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use flatbed_render::glam::{Quat, Vec3};
use flatbed_render::{
    Image, LegendEntry, Marker, Polyline, RenderSize, Renderer, Vehicle, VehicleScene, palette,
};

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

fn scene(p: &[Vec<Vec3>]) -> VehicleScene<'_> {
    let mut s = VehicleScene::default();
    s.paths.push(Polyline::reference(&p[0][..]));
    for (k, run) in p[1..].iter().enumerate() {
        s.paths.push(Polyline::run(&run[..], k));
        let mut v = Vehicle::new(
            run[run.len() - 1],
            Quat::from_rotation_z(k as f32),
            palette(k),
        );
        v.size = 0.45;
        s.vehicles.push(v);
        s.markers.push(Marker::fault_onset(run[800]));
        s.markers.push(Marker::fault_isolated(run[900]));
    }
    let mut legend: Vec<LegendEntry> = ["reference", "run 1", "run 2", "run 3"]
        .iter()
        .zip(&s.paths)
        .map(|(l, p)| LegendEntry::path(*l, p))
        .collect();
    legend.push(LegendEntry::marker("fault onset", &s.markers[0]));
    legend.push(LegendEntry::marker("fault isolated", &s.markers[1]));
    s.annotations.legend = legend;
    s
}

fn frames(c: &mut Criterion) {
    let p = paths();
    let s = scene(&p);
    let encoders = std::thread::available_parallelism().map_or(2, |n| n.get());
    let dir = std::env::temp_dir().join(format!("flatbed-frames-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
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
        let mut g = c.benchmark_group(format!("vehicle_scene_{name}"));
        g.throughput(Throughput::Elements(1));
        g.sample_size(20);
        g.warm_up_time(std::time::Duration::from_secs(1));
        g.measurement_time(std::time::Duration::from_secs(4));
        g.bench_function("render_only", |b| {
            b.iter(|| r.draw_vehicles(&s).expect("draw"));
        });
        let mut img = Image::default();
        g.bench_function("render_readback_png", |b| {
            b.iter(|| {
                r.render_vehicles_into(&s, &mut img).expect("render");
                img.encode_png().expect("png")
            });
        });
        // The PNG stage alone, picture and frame settings.
        g.bench_function("png_picture", |b| b.iter(|| img.encode_png().expect("png")));
        g.bench_function("png_frame", |b| {
            b.iter(|| img.encode_png_frame().expect("png"))
        });
        // Frame sequences are rendered at 1 sample, with the camera, grid and legend
        // corner fixed for the whole sequence (as `flatbed run --frames` does).
        if samples == 1 {
            let mut s = s.clone();
            s.camera = Some(s.resolved_camera(size));
            s.grid.extent = Some(s.grid_extent());
            s.annotations.legend_corner = Some(s.resolved_legend_corner(size));
            let n = 30;
            g.throughput(Throughput::Elements(n));
            g.sample_size(10);
            g.measurement_time(std::time::Duration::from_secs(8));
            g.bench_function("sequence", |b| {
                b.iter(|| {
                    let mut w = r.frame_writer(encoders);
                    for k in 0..n {
                        w.push_vehicles(&s, dir.join(format!("frame_{k:06}.png")))
                            .expect("frame");
                    }
                    w.finish().expect("written")
                });
            });
        }
        g.finish();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, frames);
criterion_main!(benches);
