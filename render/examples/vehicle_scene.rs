//! Renders a few quadrotor scenes to PNG: `cargo run -p flatbed-render --example vehicle_scene [OUT_DIR]`.

use std::path::PathBuf;

use flatbed_render::glam::{Quat, Vec3};
use flatbed_render::{
    Bounds, Color, LegendEntry, Marker, Polyline, RenderSize, Renderer, Vehicle, VehicleScene,
    palette,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    // SAMPLES=4 for 4× MSAA (default: the renderer's default).
    let renderer = match std::env::var("SAMPLES").ok().and_then(|v| v.parse().ok()) {
        Some(n) => Renderer::with_samples(RenderSize::HD, n),
        None => Renderer::new(RenderSize::HD),
    };
    let mut renderer = match renderer {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    println!("adapter: {}", renderer.adapter_name());

    // A figure-eight reference at 1.5 m and three runs that drift off it differently.
    let n = 2000;
    let reference: Vec<Vec3> = (0..n)
        .map(|i| {
            let t = i as f32 / (n - 1) as f32 * std::f32::consts::TAU;
            Vec3::new(6.0 * t.sin(), 3.0 * (2.0 * t).sin(), 1.5 + 0.5 * t.sin())
        })
        .collect();
    let runs: Vec<Vec<Vec3>> = (0..3)
        .map(|k| {
            reference
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let s = i as f32 / n as f32;
                    let drift = if s > 0.4 {
                        (s - 0.4) * (k as f32) * 4.0
                    } else {
                        0.0
                    };
                    *p + Vec3::new(-0.8 * drift, 0.3 * drift, 0.5 * drift)
                        + Vec3::splat(0.03 * k as f32)
                })
                .collect()
        })
        .collect();
    let k_fault = (0.4 * n as f32) as usize;
    let k_iso = (0.47 * n as f32) as usize;
    let upto = n * 3 / 4;
    let mut scene = VehicleScene::default();
    scene.paths.push(Polyline::reference(&reference[..]));
    for (k, run) in runs.iter().enumerate() {
        scene.paths.push(Polyline::run(&run[..upto], k));
        let p = run[upto - 1];
        let dir = (run[upto] - run[upto - 2]).normalize_or(Vec3::X);
        let yaw = dir.y.atan2(dir.x);
        let att = Quat::from_rotation_z(yaw) * Quat::from_rotation_y(0.25);
        let mut v = Vehicle::new(p, att, palette(k));
        v.size = 0.45;
        scene.vehicles.push(v);
    }
    scene.markers.push(Marker::fault_onset(runs[1][k_fault]));
    scene.markers.push(Marker::fault_isolated(runs[1][k_iso]));
    scene.markers.push(Marker::fault_onset(runs[2][k_fault]));
    scene.markers.push(Marker::fault_isolated(runs[2][k_iso]));
    scene.annotations.legend = vec![
        LegendEntry::path("reference", &scene.paths[0]),
        LegendEntry::path("run 1", &scene.paths[1]),
        LegendEntry::path("run 2", &scene.paths[2]),
        LegendEntry::path("run 3", &scene.paths[3]),
        LegendEntry::marker("fault onset", &scene.markers[0]),
        LegendEntry::marker("fault isolated", &scene.markers[1]),
    ];
    let t0 = std::time::Instant::now();
    let img = renderer.render_vehicles(&scene)?;
    img.write_png(out.join("vehicle_scene.png"))?;
    println!(
        "vehicle_scene.png in {:.1} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );

    // Close-up of one vehicle with an explicit camera.
    let mut close = VehicleScene {
        vehicles: vec![Vehicle::new(
            Vec3::new(0.0, 0.0, 1.0),
            Quat::from_rotation_z(0.5) * Quat::from_rotation_x(0.2),
            Color::srgb(31, 119, 180),
        )],
        ..Default::default()
    };
    close.camera = Some(flatbed_render::Camera::framing_aspect(
        flatbed_render::Bounds::new(Vec3::new(-0.4, -0.4, 0.7), Vec3::new(0.4, 0.4, 1.2)),
        RenderSize::HD.aspect(),
    ));
    renderer
        .render_vehicles(&close)?
        .write_png(out.join("quad_closeup.png"))?;
    // The default scenario's shape: a straight flight (0,0,1) → (4,3,3) that the actual
    // path follows closely, then a hover where a fault starts and is isolated. Checks the
    // auto framing, that the reference stays visible under the path, and that markers at
    // the vehicle leave it legible.
    let short_ref: Vec<Vec3> = (0..=200)
        .map(|i| Vec3::new(0.0, 0.0, 1.0).lerp(Vec3::new(4.0, 3.0, 3.0), i as f32 / 200.0))
        .collect();
    let short_run: Vec<Vec3> = short_ref
        .iter()
        .enumerate()
        .map(|(i, p)| *p + Vec3::new(0.0, 0.0, 0.02 * (i as f32 * 0.05).sin()))
        .collect();
    let mut v = Vehicle::new(short_run[200], Quat::from_rotation_z(0.3), palette(0));
    v.size = Vehicle::legible_arm_length(Bounds::new(short_ref[0], short_ref[200]));
    let mut short = VehicleScene {
        vehicles: vec![v],
        paths: vec![
            Polyline::reference(&short_ref[..]),
            Polyline::run(&short_run[..], 0),
        ],
        markers: vec![
            Marker::fault_onset(short_run[200]),
            Marker::fault_isolated(short_run[200]),
        ],
        ..Default::default()
    };
    short.annotations.legend = vec![
        LegendEntry::path("reference", &short.paths[0]),
        LegendEntry::path("actual", &short.paths[1]),
        LegendEntry::marker("fault onset (t = 50.0 s)", &short.markers[0]),
        LegendEntry::marker("isolated Fx5 (t = 50.5 s)", &short.markers[1]),
    ];
    renderer
        .render_vehicles(&short)?
        .write_png(out.join("quad_short.png"))?;
    println!("wrote {}", out.display());
    Ok(())
}
