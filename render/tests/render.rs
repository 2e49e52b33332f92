//! Real renders on whatever adapter exists (lavapipe in CI). Every test prints a message
//! and returns early when no adapter exists, instead of failing.

use flatbed_render::glam::{Quat, Vec3};
use flatbed_render::{
    Annotations, Color, Corner, Grid, Image, LegendEntry, Polyline, Pump, RenderError, RenderSize,
    Renderer, Tank, TankScene, Vehicle, VehicleScene, palette,
};

fn renderer(size: RenderSize) -> Option<Renderer> {
    match Renderer::new(size) {
        Ok(r) => Some(r),
        Err(e @ RenderError::NoAdapter { .. }) => {
            println!("SKIPPED: {e}");
            None
        }
        Err(e) => panic!("renderer creation failed: {e}"),
    }
}

fn close(a: [u8; 4], b: [u8; 4], tol: i32) -> bool {
    (0..3).all(|i| (i32::from(a[i]) - i32::from(b[i])).abs() <= tol)
}

/// Any pixel within `radius` px of (x, y) satisfying `pred`?
fn any_near(img: &Image, x: f32, y: f32, radius: i32, pred: impl Fn([u8; 4]) -> bool) -> bool {
    let (cx, cy) = (x.round() as i32, y.round() as i32);
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            if dx * dx + dy * dy > radius * radius {
                continue;
            }
            let (px, py) = (cx + dx, cy + dy);
            if px < 0 || py < 0 {
                continue;
            }
            if let Some(p) = img.pixel(px as u32, py as u32)
                && pred(p)
            {
                return true;
            }
        }
    }
    false
}

fn no_grid() -> Grid {
    Grid {
        visible: false,
        ..Default::default()
    }
}

#[test]
fn vehicle_colour_appears_at_its_projection_and_background_elsewhere() {
    let size = RenderSize::new(640, 480);
    let Some(mut r) = renderer(size) else { return };
    let pos = Vec3::new(2.0, -1.0, 1.5);
    let mut v = Vehicle::new(pos, Quat::from_rotation_z(0.3), Color::srgb(230, 0, 230));
    v.size = 0.3;
    let scene = VehicleScene {
        vehicles: vec![v],
        grid: no_grid(),
        // Frame a larger area so the vehicle is small and far from the corners.
        paths: vec![Polyline::new(
            vec![Vec3::new(-2.0, -3.0, 0.0), Vec3::new(6.0, 2.0, 3.0)],
            Color::srgba(0, 0, 0, 0),
        )],
        ..Default::default()
    };
    let img = r.render_vehicles(&scene).expect("render");
    assert_eq!((img.width, img.height), (640, 480));
    assert_eq!(img.rgba.len(), 640 * 480 * 4);
    let cam = scene.resolved_camera(size);
    let p = cam
        .project(pos, 640, 480)
        .expect("vehicle in front of camera");
    let is_body = |c: [u8; 4]| c[0] > 100 && c[2] > 100 && c[1] < 60;
    assert!(
        any_near(&img, p.x, p.y, 8, is_body),
        "no vehicle colour near {p}"
    );
    // Background far from the vehicle.
    let bg = scene.background.to_srgba8();
    let mut far = 0;
    for y in (0..480).step_by(16) {
        for x in (0..640).step_by(16) {
            let d = (glam_dist(x as f32, y as f32, p.x, p.y)) as i32;
            if d > 90 {
                far += 1;
                let px = img.pixel(x, y).expect("inside");
                assert!(
                    close(px, bg, 3),
                    "pixel ({x},{y}) = {px:?} is not background {bg:?}"
                );
                assert!(!is_body(px));
            }
        }
    }
    assert!(far > 500, "too few background samples checked: {far}");
}

fn glam_dist(ax: f32, ay: f32, bx: f32, by: f32) -> f32 {
    ((ax - bx).powi(2) + (ay - by).powi(2)).sqrt()
}

#[test]
fn reference_and_actual_paths_are_drawn_along_their_projection() {
    let size = RenderSize::new(800, 600);
    let Some(mut r) = renderer(size) else { return };
    let reference: Vec<Vec3> = (0..400)
        .map(|i| {
            let t = i as f32 / 399.0 * std::f32::consts::TAU;
            Vec3::new(4.0 * t.cos(), 4.0 * t.sin(), 1.0)
        })
        .collect();
    let actual: Vec<Vec3> = reference.iter().map(|p| *p * 0.6 + Vec3::Z * 0.8).collect();
    let ref_color = Color::srgb(0, 0, 255);
    let act_color = Color::srgb(255, 0, 0);
    let scene = VehicleScene {
        paths: vec![
            Polyline::new(&reference[..], ref_color).with_width(4.0),
            Polyline::new(&actual[..], act_color).with_width(4.0),
        ],
        grid: no_grid(),
        ..Default::default()
    };
    let img = r.render_vehicles(&scene).expect("render");
    let cam = scene.resolved_camera(size);
    for (pts, col) in [(&reference, ref_color), (&actual, act_color)] {
        let want = col.to_srgba8();
        let mut hits = 0;
        for p in pts.iter().step_by(20) {
            let s = cam.project(*p, size.width, size.height).expect("in front");
            assert!(
                s.x > 0.0 && s.x < 800.0 && s.y > 0.0 && s.y < 600.0,
                "{p} off screen"
            );
            if any_near(&img, s.x, s.y, 2, |c| close(c, want, 40)) {
                hits += 1;
            }
        }
        // The two rings cross in the picture; allow a couple of samples hidden by the other.
        assert!(
            hits >= 18,
            "only {hits}/20 samples of {want:?} found on the path"
        );
    }
    // Halfway between the rings (in the world) there is only background.
    let bg = scene.background.to_srgba8();
    for p in reference.iter().step_by(40) {
        let mid = *p * 0.8 + Vec3::Z * 0.9;
        let s = cam.project(mid, size.width, size.height).expect("in front");
        let px = img.pixel(s.x as u32, s.y as u32).expect("inside");
        assert!(close(px, bg, 3), "{px:?} at {s} should be background");
    }
}

fn full_scene(points: &[Vec<Vec3>]) -> VehicleScene<'_> {
    let mut scene = VehicleScene::default();
    scene.paths.push(Polyline::reference(&points[0][..]));
    for (k, run) in points[1..].iter().enumerate() {
        scene.paths.push(Polyline::run(&run[..], k));
        let mut v = Vehicle::new(
            run[run.len() - 1],
            Quat::from_rotation_z(0.2 * k as f32),
            palette(k),
        );
        v.size = 0.4;
        scene.vehicles.push(v);
    }
    scene
        .markers
        .push(flatbed_render::Marker::fault_onset(points[1][100]));
    scene
}

fn test_paths() -> Vec<Vec<Vec3>> {
    (0..4)
        .map(|k| {
            (0..500)
                .map(|i| {
                    let t = i as f32 / 100.0;
                    Vec3::new(
                        t * 2.0,
                        (t + k as f32 * 0.4).sin() * 2.0,
                        1.0 + 0.2 * k as f32,
                    )
                })
                .collect()
        })
        .collect()
}

#[test]
fn two_renders_of_the_same_scene_agree_within_tolerance() {
    let size = RenderSize::new(640, 360);
    let Some(mut r) = renderer(size) else { return };
    let paths = test_paths();
    let scene = full_scene(&paths);
    let a = r.render_vehicles(&scene).expect("first");
    let b = r.render_vehicles(&scene).expect("second");
    let mut r2 = renderer(size).expect("second renderer");
    let c = r2.render_vehicles(&scene).expect("third");
    for other in [&b, &c] {
        let diff: u64 = a
            .rgba
            .iter()
            .zip(&other.rgba)
            .map(|(x, y)| u64::from(x.abs_diff(*y)))
            .sum();
        let mean = diff as f64 / a.rgba.len() as f64;
        assert!(mean < 0.5, "mean abs difference {mean}");
    }
    // And the scene is not blank: plenty of non-background pixels.
    let bg = scene.background.to_srgba8();
    let non_bg = a
        .rgba
        .chunks_exact(4)
        .filter(|p| !close([p[0], p[1], p[2], p[3]], bg, 4))
        .count();
    // (The ground covers the scene's footprint, about a fifth of this picture.)
    assert!(
        non_bg > 640 * 360 / 6,
        "only {non_bg} non-background pixels"
    );
}

#[test]
fn frames_with_a_growing_path_reuse_the_image_and_change() {
    let size = RenderSize::new(320, 240);
    let Some(mut r) = renderer(size) else { return };
    let paths = test_paths();
    let mut img = Image::default();
    let mut last: Option<Vec<u8>> = None;
    for k in [50, 200, 499] {
        let camera = VehicleScene {
            paths: vec![Polyline::new(&paths[1][..], Color::BLACK)],
            ..Default::default()
        }
        .resolved_camera(size);
        let mut scene = VehicleScene {
            camera: Some(camera),
            ..Default::default()
        };
        scene
            .paths
            .push(Polyline::run(&paths[1][..k], 0).with_width(5.0));
        scene
            .vehicles
            .push(Vehicle::new(paths[1][k - 1], Quat::IDENTITY, palette(1)));
        r.render_vehicles_into(&scene, &mut img).expect("frame");
        assert_eq!(img.rgba.len(), 320 * 240 * 4);
        if let Some(prev) = &last {
            let changed = prev
                .iter()
                .zip(&img.rgba)
                .filter(|(a, b)| a.abs_diff(**b) > 30)
                .count();
            assert!(changed > 100, "frame did not change ({changed} bytes)");
        }
        last = Some(img.rgba.clone());
    }
}

/// Whether a pixel is water-blue.
fn is_water(p: [u8; 4]) -> bool {
    i32::from(p[2]) > i32::from(p[0]) + 60 && i32::from(p[2]) > i32::from(p[1]) + 30
}

/// Length in pixels of the longest vertical run of water-blue pixels in column `x`.
fn water_run(img: &Image, x: u32) -> u32 {
    let (mut best, mut run) = (0, 0);
    for y in 0..img.height {
        let blue = is_water(img.pixel(x, y).expect("inside"));
        run = if blue { run + 1 } else { 0 };
        best = best.max(run);
    }
    best
}

/// The water column of each vessel of `scene` in `img`, px, left to right, sampled left of
/// the axis so the level-sensor rod (behind, right of the axis) is avoided.
fn water_columns_px<const N: usize>(img: &Image, scene: &TankScene, size: RenderSize) -> [u32; N] {
    let cam = scene.resolved_camera(size);
    std::array::from_fn(|i| {
        let c = scene.floor_center(i) - Vec3::X * 0.3 * scene.geometry.radius() as f32;
        let s = cam.project(c, size.width, size.height).expect("in front");
        water_run(img, s.x as u32)
    })
}

#[test]
fn tank_water_column_height_in_pixels_is_proportional_to_level() {
    let size = RenderSize::HD;
    let Some(mut r) = renderer(size) else { return };
    let scene = TankScene::three_tank([0.2, 0.4, 0.3]);
    let img = r.render_tanks(&scene).expect("render");
    let cam = scene.resolved_camera(size);
    // Left to right: tanks 1, 3, 2.
    let [h1, h3, h2] = water_columns_px(&img, &scene, size).map(|p| p as f64);
    let px = [h1, h2, h3];
    assert!(h1 > 50.0, "water column of tank 1 only {h1} px");
    let r21 = h2 / h1;
    let r31 = h3 / h1;
    assert!(
        (r21 - 2.0).abs() < 0.06,
        "T2/T1 pixel ratio {r21} (px {px:?})"
    );
    assert!(
        (r31 - 1.5).abs() < 0.05,
        "T3/T1 pixel ratio {r31} (px {px:?})"
    );
    // Absolute scale: pixels per metre from the orthographic camera.
    if let flatbed_render::Projection::Orthographic { height } = cam.projection {
        let want = 0.4 / f64::from(height) * 720.0;
        assert!((h2 - want).abs() < 0.03 * want, "{h2} px, expected {want}");
    }
}

#[test]
fn every_vessel_of_a_row_of_two_or_four_is_filled_to_its_own_level() {
    let size = RenderSize::new(640, 360);
    let Some(mut r) = renderer(size) else { return };
    for levels in [&[0.15, 0.45][..], &[0.1, 0.5, 0.3, 0.2]] {
        let n = levels.len();
        let scene = TankScene {
            tanks: (0..n)
                .map(|i| Tank::new(format!("tank {}", i + 1), levels[i]))
                .collect(),
            pumps: vec![Pump { feeds: 0 }, Pump { feeds: n - 1 }],
            ..Default::default()
        };
        let img = r.render_tanks(&scene).expect("render");
        let cam = scene.resolved_camera(size);
        for (i, &level) in levels.iter().enumerate() {
            // Left of the axis, clear of the level-sensor rod.
            let foot = scene.floor_center(i) - Vec3::X * 0.3 * scene.geometry.radius() as f32;
            let at = |z: f32| {
                let p = cam
                    .project(foot + Vec3::Z * z, size.width, size.height)
                    .expect("in front");
                (p.x as u32, p.y as u32)
            };
            let water = |(x, y): (u32, u32)| is_water(img.pixel(x, y).expect("inside"));
            let (x, surface) = at(level as f32);
            let (_, floor) = at(0.0);
            assert!(
                water((x, surface + 3)) && water((x, floor - 3)),
                "{n} vessels: vessel {i} has no water below its level {level} m"
            );
            assert!(
                !water((x, surface - 3)),
                "{n} vessels: vessel {i} has water above its level {level} m"
            );
        }
    }
}

#[test]
fn highlighted_sensor_is_red() {
    let size = RenderSize::new(640, 360);
    let Some(mut r) = renderer(size) else { return };
    let mut scene = TankScene::three_tank([0.3; 3]);
    let cam = scene.resolved_camera(size);
    // Tank 3, the middle vessel.
    let head = scene.floor_center(1) + Vec3::Z * (scene.geometry.height as f32 + 0.03);
    let s = cam.project(head, size.width, size.height).expect("front");
    let red = |c: [u8; 4]| c[0] > 150 && c[1] < 80 && c[2] < 80;
    let plain = r.render_tanks(&scene).expect("render");
    assert!(!any_near(&plain, s.x, s.y, 3, red));
    scene.highlight = vec![flatbed_render::TankComponent::LevelSensor(1)];
    let hi = r.render_tanks(&scene).expect("render");
    assert!(any_near(&hi, s.x, s.y, 3, red));
}

/// Label ink: the annotations' text colour (sRGB 34, 38, 46), allowing for anti-aliasing.
fn is_ink(c: [u8; 4]) -> bool {
    close(c, [34, 38, 46, 255], 30)
}

fn count(img: &Image, x0: u32, y0: u32, x1: u32, y1: u32, pred: impl Fn([u8; 4]) -> bool) -> usize {
    (y0..y1.min(img.height))
        .flat_map(|y| (x0..x1.min(img.width)).map(move |x| (x, y)))
        .filter(|&(x, y)| img.pixel(x, y).is_some_and(&pred))
        .count()
}

#[test]
fn legend_box_and_metre_labels_are_drawn_and_absent_without_annotations() {
    let size = RenderSize::new(960, 540);
    let Some(mut r) = renderer(size) else { return };
    let paths = test_paths();
    let mut scene = full_scene(&paths);
    scene.annotations.legend = vec![
        LegendEntry::path("reference", &scene.paths[0]),
        LegendEntry::path("run", &scene.paths[1]),
        LegendEntry::marker("fault onset", &scene.markers[0]),
    ];
    // Same camera and grid for both pictures; only the annotations differ.
    scene.camera = Some(scene.resolved_camera(size));
    scene.grid.extent = Some(scene.grid_extent());
    let corner = scene.resolved_legend_corner(size);
    let with = r.render_vehicles(&scene).expect("render");
    let mut plain_scene = scene.clone();
    plain_scene.annotations = Annotations {
        labels: false,
        ..Default::default()
    };
    let plain = r.render_vehicles(&plain_scene).expect("render");

    // The legend: a white box with text ink in the chosen corner (3 rows of 11 px text
    // fill at least 100×60 px next to the 10 px margin).
    let (w, h) = (size.width, size.height);
    let (bw, bh) = (100, 60);
    let (x0, y0) = match corner {
        Corner::TopLeft => (10, 10),
        Corner::TopRight => (w - 10 - bw, 10),
        Corner::BottomLeft => (10, h - 10 - bh),
        Corner::BottomRight => (w - 10 - bw, h - 10 - bh),
    };
    let area =
        |img: &Image, pred: &dyn Fn([u8; 4]) -> bool| count(img, x0, y0, x0 + bw, y0 + bh, pred);
    let ink = area(&with, &is_ink);
    assert!(
        ink > 100,
        "only {ink} ink pixels in the {corner:?} legend area"
    );
    assert_eq!(
        area(&plain, &is_ink),
        0,
        "ink in the legend area without a legend"
    );
    let white = area(&with, &|c| close(c, [255, 255, 255, 255], 8));
    assert!(
        white > bw as usize * bh as usize / 2,
        "legend box background missing ({white} px)"
    );

    // Metre labels along the x edge of the grid nearer the camera: ink near most ticks.
    let cam = scene.camera.expect("camera");
    let e = scene.grid_extent();
    let y_edge = if cam.eye.y < 0.5 * (e.min[1] + e.max[1]) {
        e.min[1]
    } else {
        e.max[1]
    };
    let ticks: Vec<f32> = (e.min[0].ceil() as i32..=e.max[0].floor() as i32)
        .map(|v| v as f32)
        .collect();
    let near_ink = |img: &Image, v: f32| {
        let s = cam
            .project(Vec3::new(v, y_edge, 0.0), w, h)
            .expect("in front");
        any_near(img, s.x, s.y, 40, is_ink)
    };
    let labelled = ticks.iter().filter(|v| near_ink(&with, **v)).count();
    let unlabelled = ticks.iter().filter(|v| near_ink(&plain, **v)).count();
    assert!(
        labelled * 2 >= ticks.len() && labelled >= 3,
        "ink near {labelled} of {} x ticks",
        ticks.len()
    );
    assert_eq!(unlabelled, 0, "ink near x ticks without labels");
}

#[test]
fn tank_names_are_written_above_the_tanks() {
    let size = RenderSize::new(960, 540);
    let Some(mut r) = renderer(size) else { return };
    let scene = TankScene::three_tank([0.2, 0.4, 0.3]);
    let cam = scene.resolved_camera(size);
    let with = r.render_tanks(&scene).expect("render");
    let plain = r
        .render_tanks(&TankScene {
            camera: Some(cam),
            annotations: Annotations {
                labels: false,
                ..Default::default()
            },
            ..scene.clone()
        })
        .expect("render");
    for t in 0..scene.tanks.len() {
        let top = scene.floor_center(t) + Vec3::Z * (scene.geometry.height as f32 + 0.15);
        let s = cam.project(top, size.width, size.height).expect("front");
        assert!(any_near(&with, s.x, s.y, 12, is_ink), "no name above {t:?}");
        assert!(
            !any_near(&plain, s.x, s.y, 12, is_ink),
            "ink above {t:?} without labels"
        );
    }
}

fn decode_png(path: &std::path::Path) -> Image {
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).expect("open frame"),
    ));
    let mut reader = dec.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("png data");
    buf.truncate(info.buffer_size());
    Image {
        width: info.width,
        height: info.height,
        rgba: buf,
    }
}

#[test]
fn frame_writer_files_match_single_renders_labels_included() {
    let size = RenderSize::new(320, 240);
    let Some(mut r) = renderer(size) else { return };
    let paths = test_paths();
    let dir = std::env::temp_dir().join(format!("flatbed-render-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let scenes: Vec<VehicleScene<'_>> = [60, 180, 300, 420, 499]
        .iter()
        .map(|&k| {
            let mut s = VehicleScene::default();
            s.paths.push(Polyline::reference(&paths[0][..]));
            s.paths.push(Polyline::run(&paths[1][..k], 0));
            s.vehicles
                .push(Vehicle::new(paths[1][k - 1], Quat::IDENTITY, palette(0)));
            s.annotations.legend = vec![LegendEntry::path("run", &s.paths[1])];
            s
        })
        .collect();
    let mut w = r.frame_writer(2);
    for (j, s) in scenes.iter().enumerate() {
        w.push_vehicles(s, dir.join(format!("f{j}.png")))
            .expect("push");
    }
    assert_eq!(w.finish().expect("finish"), scenes.len());
    for (j, s) in scenes.iter().enumerate() {
        let file = decode_png(&dir.join(format!("f{j}.png")));
        let single = r.render_vehicles(s).expect("render");
        assert_eq!((file.width, file.height), (320, 240));
        let diff: u64 = file
            .rgba
            .iter()
            .zip(&single.rgba)
            .map(|(a, b)| u64::from(a.abs_diff(*b)))
            .sum();
        let mean = diff as f64 / single.rgba.len() as f64;
        assert!(mean < 0.5, "frame {j}: mean abs difference {mean}");
    }
    let names: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(
        names.len(),
        scenes.len(),
        "only the frames remain: {names:?}"
    );
    // A frame that cannot be written is reported by `finish`, naming the file.
    let mut w = r.frame_writer(1);
    let bad = dir.join("missing").join("f.png");
    w.push_vehicles(&scenes[0], &bad).expect("push");
    let err = w.finish().expect_err("unwritable frame");
    assert!(err.to_string().contains("missing"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Screen position of body point `body` (model units, scaled by the vehicle's size).
fn body_px(cam: &flatbed_render::Camera, v: &Vehicle, body: Vec3, size: RenderSize) -> GlamVec2 {
    cam.project(
        v.position + v.world_from_body * (body * v.size),
        size.width,
        size.height,
    )
    .expect("in front of the camera")
}

type GlamVec2 = flatbed_render::glam::Vec2;

/// Pixels that differ by more than `tol` in some channel, as (x, y).
fn changed(a: &Image, b: &Image, tol: u8) -> Vec<(u32, u32)> {
    (0..a.height)
        .flat_map(|y| (0..a.width).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (p, q) = (a.pixel(x, y).expect("in"), b.pixel(x, y).expect("in"));
            (0..3).any(|i| p[i].abs_diff(q[i]) > tol)
        })
        .collect()
}

#[test]
fn car_body_appears_at_its_projection_and_only_the_front_wheels_turn_with_the_steering() {
    use flatbed_render::VehicleShape;
    let size = RenderSize::new(640, 480);
    let Some(mut r) = renderer(size) else { return };
    let magenta = Color::srgb(230, 0, 230);
    let car = |steering_rad: f32| {
        Vehicle::new(
            Vec3::new(1.0, 2.0, 0.0),
            Quat::from_rotation_z(0.4),
            magenta,
        )
        .with_shape(VehicleShape::Car { steering_rad }, 2.5)
    };
    let scene = |v: Vehicle| VehicleScene {
        vehicles: vec![v],
        grid: no_grid(),
        paths: vec![Polyline::new(
            vec![Vec3::new(-4.0, -3.0, 0.0), Vec3::new(8.0, 7.0, 0.0)],
            Color::srgba(0, 0, 0, 0),
        )],
        ..Default::default()
    };
    let straight = scene(car(0.0));
    let cam = straight.resolved_camera(size);
    let img = r.render_vehicles(&straight).expect("render");
    let v = car(0.0);
    let is_body = |c: [u8; 4]| c[0] > 90 && c[2] > 90 && c[1] < 60;
    // The bonnet (ahead of the cabin, on top of the chassis) and the cabin roof.
    for p in [Vec3::new(1.1, 0.2, 0.36), Vec3::new(0.4, 0.0, 0.56)] {
        let s = body_px(&cam, &v, p, size);
        assert!(any_near(&img, s.x, s.y, 3, is_body), "no car body at {s}");
    }
    // Nothing drawn far from the car.
    let far = body_px(&cam, &v, Vec3::new(-2.0, 0.0, 0.0), size);
    assert!(
        !any_near(&img, far.x, far.y, 6, is_body),
        "body colour at {far}"
    );
    // The tyres of the two wheels on the camera's side (the car's right, −y): dark pixels
    // within a wheel radius of their outer faces.
    let tyre = |c: [u8; 4]| c.iter().take(3).all(|&k| k < 80);
    let wheel_px = |x: f32| {
        let c = body_px(&cam, &v, Vec3::new(x, -0.39, 0.15), size);
        let top = body_px(&cam, &v, Vec3::new(x, -0.39, 0.3), size);
        (c, (top - c).length())
    };
    for x in [0.0, 1.0] {
        let (c, radius) = wheel_px(x);
        assert!(radius > 8.0, "wheel only {radius} px in radius");
        assert!(
            any_near(&img, c.x, c.y, radius as i32, tyre),
            "no tyre near {c} (wheel at x = {x} wheelbases)"
        );
    }
    // Steering moves pixels at the front wheels only.
    let steered = r
        .render_vehicles(&VehicleScene {
            camera: Some(cam),
            ..scene(car(0.5))
        })
        .expect("render");
    let moved = changed(&img, &steered, 40);
    assert!(moved.len() > 30, "only {} pixels changed", moved.len());
    let (front, radius) = wheel_px(1.0);
    let (rear, _) = wheel_px(0.0);
    let front_left = body_px(&cam, &v, Vec3::new(1.0, 0.39, 0.15), size);
    for &(x, y) in &moved {
        let p = GlamVec2::new(x as f32, y as f32);
        let d = (p - front).length().min((p - front_left).length());
        assert!(
            d < 2.5 * radius,
            "pixel ({x}, {y}) changed {d} px from the front wheels"
        );
        assert!(
            (p - rear).length() > radius,
            "rear wheel changed at ({x}, {y})"
        );
    }
}

#[test]
fn ducted_fan_on_a_wall_shows_its_pod_and_both_ducts_and_tilts_with_its_roll() {
    use flatbed_render::{GridPlane, VehicleShape};
    let size = RenderSize::new(640, 480);
    let Some(mut r) = renderer(size) else { return };
    let magenta = Color::srgb(230, 0, 230);
    let fan = |roll: f32| {
        Vehicle::new(
            Vec3::new(0.0, 1.0, 2.0),
            Quat::from_rotation_x(roll),
            magenta,
        )
        .with_shape(VehicleShape::DuctedFan, 0.5)
    };
    let path: Vec<Vec3> = (0..=100)
        .map(|i| Vec3::new(0.0, i as f32 / 100.0, 1.0 + i as f32 / 100.0))
        .collect();
    let scene = |v: Vehicle| {
        let mut s = VehicleScene {
            vehicles: vec![v],
            paths: vec![Polyline::new(&path[..], Color::srgb(0, 200, 0))],
            ..Default::default()
        };
        s.grid.plane = GridPlane::Wall { x: 0.0 };
        s.light_dir = s.grid.plane.light_dir();
        s
    };
    let level = scene(fan(0.0));
    let cam = level.resolved_camera(size);
    // Seen from +x: +y runs to the right, +z up.
    let o = cam.project(Vec3::ZERO, 640, 480).expect("front");
    let y1 = cam.project(Vec3::Y, 640, 480).expect("front");
    let z1 = cam.project(Vec3::Z, 640, 480).expect("front");
    assert!(y1.x > o.x + 50.0 && z1.y < o.y - 50.0, "{o} {y1} {z1}");
    let img = r.render_vehicles(&level).expect("render");
    let v = fan(0.0);
    let is_pod = |c: [u8; 4]| c[0] > 90 && c[2] > 90 && c[1] < 60;
    // The light duct (+y): the body colour mixed with white; the dark one (−y): darkened.
    let is_light = |c: [u8; 4]| c[0] > 170 && c[2] > 170 && c[1] > 70 && c[1] + 40 < c[0];
    let is_dark = |c: [u8; 4]| c[0] < 150 && c[1] < 60 && c[0] > c[1] + 20;
    let check = |img: &Image, v: &Vehicle, what: &str| {
        let pod = body_px(&cam, v, Vec3::new(0.0, 0.0, -0.1), size);
        assert!(
            any_near(img, pod.x, pod.y, 2, is_pod),
            "{what}: no pod at {pod}"
        );
        let light = body_px(&cam, v, Vec3::new(0.17, 0.5, 0.0), size);
        assert!(
            any_near(img, light.x, light.y, 2, is_light),
            "{what}: no light duct at {light}"
        );
        let dark = body_px(&cam, v, Vec3::new(0.17, -0.5, 0.0), size);
        assert!(
            any_near(img, dark.x, dark.y, 2, is_dark),
            "{what}: no dark duct at {dark}"
        );
        assert!(light.x > dark.x, "{what}: the +y duct is not on the right");
    };
    check(&img, &v, "level");
    // Rolled by 0.6 rad the ducts move (the +y duct down, towards −y... up on the right
    // side turned): found at their new projections, and the picture changes.
    let tilted = fan(0.6);
    let img2 = r
        .render_vehicles(&VehicleScene {
            camera: Some(cam),
            ..scene(tilted)
        })
        .expect("render");
    check(&img2, &tilted, "rolled");
    let moved = changed(&img, &img2, 40).len();
    assert!(moved > 200, "only {moved} pixels changed with the roll");
    // The light duct rose: a positive roll tilts the thrust towards −y, lifting the +y duct.
    let before = body_px(&cam, &v, Vec3::new(0.0, 0.5, 0.0), size);
    let after = body_px(&cam, &tilted, Vec3::new(0.0, 0.5, 0.0), size);
    assert!(after.y < before.y - 5.0, "{before} → {after}");
}
