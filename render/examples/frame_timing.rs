//! Prints per-frame timings of scene variants (diagnostics): `cargo run --release -p flatbed-render --example frame_timing [W H]`.
//!
//! Wall time per stage, and the process's CPU time per frame (all threads, from
//! `/proc/self/stat` on Linux): on a loaded machine the CPU time is the steadier measure
//! of what a frame costs.

use std::time::Instant;

use flatbed_render::glam::{Quat, Vec3};
use flatbed_render::{
    Annotations, Grid, Image, LegendEntry, Polyline, RenderSize, Renderer, Vehicle, VehicleScene,
    palette,
};

/// CPU time (s) used so far by this process, all threads (0 where unknown).
fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|v| v.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}

fn time(label: &str, r: &mut Renderer, s: &VehicleScene<'_>) {
    let mut img = Image::default();
    r.render_vehicles_into(s, &mut img).expect("warm-up");
    let n = 60;
    let (mut draw, mut read, mut png) = (0.0, 0.0, 0.0);
    let cpu0 = cpu_s();
    for _ in 0..n {
        let t0 = Instant::now();
        r.draw_vehicles(s).expect("draw");
        let t1 = Instant::now();
        r.read_into(&mut img).expect("read");
        let t2 = Instant::now();
        let _ = img.encode_png().expect("png");
        let t3 = Instant::now();
        draw += (t1 - t0).as_secs_f64();
        read += (t2 - t1).as_secs_f64();
        png += (t3 - t2).as_secs_f64();
    }
    let cpu = cpu_s() - cpu0;
    let ms = |v: f64| v / f64::from(n) * 1e3;
    println!(
        "{label:>12}: draw {:6.2} ms  read {:5.2} ms  png {:5.2} ms  | CPU {:6.2} ms/frame",
        ms(draw),
        ms(read),
        ms(png),
        ms(cpu)
    );
}

fn main() {
    let a: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let size = if a.len() == 2 {
        RenderSize::new(a[0], a[1])
    } else {
        RenderSize::HD
    };
    let samples = std::env::var("SAMPLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let mut r = Renderer::with_samples(size, samples).expect("renderer");
    println!("{} at {}x{}", r.adapter_name(), size.width, size.height);
    let n: usize = std::env::var("POINTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let p: Vec<Vec<Vec3>> = (0..4)
        .map(|k| {
            (0..n)
                .map(|i| {
                    let t = i as f32 / (n - 1) as f32 * std::f32::consts::TAU;
                    Vec3::new(6.0 * t.sin(), 3.0 * (2.0 * t).sin() + 0.3 * k as f32, 1.5)
                })
                .collect()
        })
        .collect();
    let cam = VehicleScene {
        paths: vec![Polyline::new(&p[0][..], palette(0))],
        ..Default::default()
    }
    .resolved_camera(size);
    let nogrid = Grid {
        visible: false,
        ..Default::default()
    };
    let empty = VehicleScene {
        camera: Some(cam),
        grid: nogrid,
        ..Default::default()
    };
    time("empty", &mut r, &empty);
    let grid = VehicleScene {
        camera: Some(cam),
        ..Default::default()
    };
    time("grid", &mut r, &grid);
    let mut paths = VehicleScene {
        camera: Some(cam),
        grid: nogrid,
        ..Default::default()
    };
    for (k, q) in p.iter().enumerate() {
        paths.paths.push(Polyline::run(&q[..], k));
    }
    time("paths", &mut r, &paths);
    let mut veh = VehicleScene {
        camera: Some(cam),
        grid: nogrid,
        ..Default::default()
    };
    for k in 0..3 {
        let mut v = Vehicle::new(p[k + 1][100 * k], Quat::IDENTITY, palette(k));
        v.size = 0.45;
        veh.vehicles.push(v);
    }
    time("vehicles", &mut r, &veh);
    let mut full = paths.clone();
    full.grid = Grid::default();
    full.vehicles = veh.vehicles.clone();
    full.annotations.legend = full
        .paths
        .iter()
        .enumerate()
        .map(|(k, p)| LegendEntry::path(format!("run {k}"), p))
        .collect();
    time("full", &mut r, &full);
    // The same picture without legend and labels: the difference is the text overlay.
    let mut bare = full.clone();
    bare.annotations = Annotations {
        labels: false,
        ..Default::default()
    };
    time("full, no text", &mut r, &bare);
    let big_grid = VehicleScene {
        camera: Some(cam),
        grid: Grid {
            extent: Some(full.grid_extent()),
            ..Default::default()
        },
        ..Default::default()
    };
    time("grid (full)", &mut r, &big_grid);
    let ground_only = VehicleScene {
        camera: Some(cam),
        grid: Grid {
            extent: Some(full.grid_extent()),
            spacing: Some(1e3),
            ..Default::default()
        },
        ..Default::default()
    };
    time("ground only", &mut r, &ground_only);
}
