//! The vessels scene (the three-tank DTS200 and any row of vessels): vessels, water columns,
//! pipes between neighbours, pumps, sensors; without the plumbing, bare columns.

use glam::{Mat4, Quat, Vec2, Vec3};

use crate::annotations::{Annotations, Corner, INK, Placed, nice_ceil, tick_text};
use crate::camera::{Camera, Projection};
use crate::color::Color;
use crate::error::Result;
use crate::image::Image;
use crate::overlay::{Overlay, Rect};
use crate::renderer::{DrawList, Frame, MeshInstance, MeshKind, RenderSize, Renderer};

/// One vessel of a [`TankScene`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tank {
    /// Name written above it (`"tank 1"`).
    pub name: String,
    /// Water level above the floor (m); clamped to 0..=height when drawn, NaN draws none.
    pub level: f64,
    /// Reference level (m), drawn as a thin ring of [`TankScene::reference_color`], or `None`.
    pub reference: Option<f64>,
    /// Text beside the water surface (`"0.445 m"`), or empty for none.
    pub value: String,
    /// Text under the vessel (e.g. what its bottom and top stand for), or empty for none.
    pub caption: String,
}

impl Tank {
    /// A vessel named `name` with water at `level_m` (m), no reference, and the level written
    /// beside the surface in metres.
    pub fn new(name: impl Into<String>, level_m: f64) -> Self {
        Self {
            name: name.into(),
            level: level_m,
            reference: None,
            value: format!("{level_m:.3} m"),
            caption: String::new(),
        }
    }

    /// The same vessel with a reference level (m).
    pub fn with_reference(self, reference_m: f64) -> Self {
        Self {
            reference: Some(reference_m),
            ..self
        }
    }
}

/// A pump of a [`TankScene`]: it lifts water from the reservoir into one vessel, from the
/// vessel's outer side (left of the first vessel, right of the others).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Pump {
    /// The vessel it feeds (index into [`TankScene::tanks`]).
    pub feeds: usize,
}

/// A component that can be highlighted (e.g. after fault isolation); indices into
/// [`TankScene::tanks`] and [`TankScene::pumps`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TankComponent {
    /// The level sensor of a vessel.
    LevelSensor(usize),
    /// A pump.
    Pump(usize),
    /// A vessel itself (e.g. a leak).
    Tank(usize),
}

/// Tank dimensions. Defaults are the DTS200: height 0.62 m, cross-section 0.0154 m²
/// (a cylinder of radius ≈ 0.070 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankGeometry {
    /// Inner height of each tank (m) (default 0.62).
    pub height: f64,
    /// Inner cross-section of each tank (m²) (default 0.0154).
    pub cross_section: f64,
    /// Distance between neighbouring tank axes (m) (default 0.36).
    pub spacing: f64,
}

impl Default for TankGeometry {
    fn default() -> Self {
        Self {
            height: 0.62,
            cross_section: 0.0154,
            spacing: 0.36,
        }
    }
}

impl TankGeometry {
    /// Radius of the cylinder with the given cross-section (m).
    pub fn radius(&self) -> f64 {
        (self.cross_section / std::f64::consts::PI).sqrt()
    }

    /// Centre of the floor of vessel `i` of `n` in a row centred on x = 0, in the scene frame
    /// (m) (x to the right, y into the image, z up; floors at z = 0).
    pub fn floor_center(&self, i: usize, n: usize) -> Vec3 {
        let slot = i as f32 - 0.5 * (n.max(1) - 1) as f32;
        Vec3::new(slot * self.spacing as f32, 0.0, 0.0)
    }
}

/// Everything the vessels view shows. Plain data, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct TankScene {
    /// The vessels, left to right; neighbours are joined by a pipe near the floor and the
    /// last one has the outlet.
    pub tanks: Vec<Tank>,
    /// The pumps.
    pub pumps: Vec<Pump>,
    /// Whether the reservoir, pipes, outlet, pumps and level sensors are drawn (default true);
    /// without them the vessels are bare columns on a plinth.
    pub plumbing: bool,
    /// Title of the scale left of the vessels (default `"level [m]"`).
    pub scale_label: String,
    /// Components drawn in [`TankScene::highlight_color`] with a halo (e.g. the isolated
    /// fault).
    pub highlight: Vec<TankComponent>,
    /// Dimensions.
    pub geometry: TankGeometry,
    /// Explicit camera, or `None` for the default orthographic front view
    /// ([`TankScene::resolved_camera`]), in which a water column's height in pixels is
    /// exactly proportional to its level.
    pub camera: Option<Camera>,
    /// Background colour.
    pub background: Color,
    /// Water colour.
    pub water: Color,
    /// Colour of the reference rings (default amber).
    pub reference_color: Color,
    /// Colour of highlighted components (default red).
    pub highlight_color: Color,
    /// Legend, tank names, level values (m) and a level scale, drawn over the picture
    /// (default: labels, no legend). The default camera leaves room for them.
    pub annotations: Annotations,
}

impl Default for TankScene {
    fn default() -> Self {
        Self {
            tanks: Vec::new(),
            pumps: Vec::new(),
            plumbing: true,
            scale_label: "level [m]".into(),
            highlight: Vec::new(),
            geometry: TankGeometry::default(),
            camera: None,
            background: Color::srgb(246, 247, 250),
            water: Color::srgb(38, 118, 220),
            reference_color: Color::srgb(245, 150, 0),
            highlight_color: Color::linear(0.85, 0.02, 0.02),
            annotations: Annotations::default(),
        }
    }
}

impl TankScene {
    /// The three-tank process (DTS200) with the levels of tanks 1, 2, 3 (m): tank 3 sits
    /// between tanks 1 and 2, so left to right the vessels are **T1, T3, T2**
    /// ([`TankScene::tanks`] indices 0, 1, 2); pump 0 feeds tank 1, pump 1 tank 2.
    pub fn three_tank(levels_m: [f64; 3]) -> Self {
        let [h1, h2, h3] = levels_m;
        Self {
            tanks: vec![
                Tank::new("tank 1", h1),
                Tank::new("tank 3", h3),
                Tank::new("tank 2", h2),
            ],
            pumps: vec![Pump { feeds: 0 }, Pump { feeds: 2 }],
            ..Default::default()
        }
    }

    /// Centre of the floor of vessel `i` (index into [`TankScene::tanks`]), m.
    pub fn floor_center(&self, i: usize) -> Vec3 {
        self.geometry.floor_center(i, self.tanks.len())
    }

    /// Half the distance between the outer vessels' axes, m.
    fn half_span(&self) -> f32 {
        0.5 * (self.tanks.len().max(1) - 1) as f32 * self.geometry.spacing as f32
    }

    /// Default camera: orthographic, looking along +y at the front of the plant, z up; with
    /// labels on, it leaves room for the tank names above, the level scale on the left and
    /// the legend at the top right.
    pub fn resolved_camera(&self, size: RenderSize) -> Camera {
        if let Some(c) = self.camera {
            return c;
        }
        let g = &self.geometry;
        let h = g.height as f32;
        let labels = self.annotations.labels || !self.annotations.legend.is_empty();
        let (z_lo, z_hi) = (-0.2f32, h + if labels { 0.27 } else { 0.13 });
        let x_half = self.half_span() + if labels { 0.58 } else { 0.33 };
        let height = ((z_hi - z_lo) * 1.06).max(2.0 * x_half * 1.04 / size.aspect());
        let target = Vec3::new(0.0, 0.0, 0.5 * (z_lo + z_hi));
        Camera {
            eye: target - Vec3::Y * 5.0,
            target,
            up: Vec3::Z,
            projection: Projection::Orthographic { height },
            near: 0.5,
            far: 10.0,
        }
    }

    fn fill(&self, list: &mut DrawList) {
        let g = &self.geometry;
        let h = g.height as f32;
        let r = g.radius() as f32;
        let s = g.spacing as f32;
        let lit = |m: Mat4, c: Color| MeshInstance::new(m, c, 0.0);
        let cyl = |centre_bottom: Vec3, radius: f32, len: f32, rot: Quat| {
            Mat4::from_scale_rotation_translation(
                Vec3::new(radius, radius, len),
                rot,
                centre_bottom,
            )
        };
        let boxm = |centre: Vec3, size: Vec3| {
            Mat4::from_scale_rotation_translation(size, Quat::IDENTITY, centre)
        };
        let is_hi = |c: TankComponent| self.highlight.contains(&c);
        let halo = |m: Mat4, list: &mut DrawList| {
            list.translucent.push((
                MeshKind::Sphere,
                MeshInstance::new(m, self.highlight_color.with_alpha(0.22), 1.0),
            ));
        };
        list.clear = Some(self.background);
        let steel = Color::srgb(150, 156, 166);
        let dark = Color::srgb(60, 64, 72);
        let along_x = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let pipe_r = 0.011;
        let pipe_z = 0.035;

        let span = self.half_span();
        let n = self.tanks.len();

        if self.plumbing {
            // Reservoir under the plant, with some water.
            let res_w = 2.0 * span + 0.5;
            list.opaque.push((
                MeshKind::Cube,
                lit(
                    boxm(Vec3::new(0.0, 0.0, -0.175), Vec3::new(res_w, 0.2, 0.03)),
                    dark,
                ),
            ));
            list.opaque.push((
                MeshKind::Cube,
                lit(
                    boxm(
                        Vec3::new(0.0, 0.0, -0.12),
                        Vec3::new(res_w - 0.02, 0.18, 0.08),
                    ),
                    self.water.with_alpha(1.0),
                ),
            ));
            list.translucent.push((
                MeshKind::Cube,
                lit(
                    boxm(Vec3::new(0.0, 0.0, -0.11), Vec3::new(res_w, 0.2, 0.1)),
                    Color::srgba(200, 214, 232, 60),
                ),
            ));
        }
        // Plinth the tanks stand on.
        list.opaque.push((
            MeshKind::Cube,
            lit(
                boxm(
                    Vec3::new(0.0, 0.0, -0.03),
                    Vec3::new(2.0 * span + 0.26, 0.2, 0.02),
                ),
                dark,
            ),
        ));

        for (i, tank) in self.tanks.iter().enumerate() {
            let base = self.floor_center(i);
            let level = if tank.level.is_finite() {
                tank.level.clamp(0.0, g.height)
            } else {
                0.0
            } as f32;
            let tank_hi = is_hi(TankComponent::Tank(i));
            // Water column.
            if level > 0.0 {
                list.opaque.push((
                    MeshKind::Cylinder,
                    lit(
                        cyl(base, 0.985 * r, level, Quat::IDENTITY),
                        self.water.with_alpha(1.0),
                    ),
                ));
            }
            // Vessel: translucent wall, opaque rims top and bottom.
            let glass = if tank_hi {
                self.highlight_color.with_alpha(0.3)
            } else {
                Color::srgba(205, 218, 236, 70)
            };
            list.translucent.push((
                MeshKind::Cylinder,
                lit(cyl(base, 1.03 * r, h, Quat::IDENTITY), glass),
            ));
            let rim = if tank_hi { self.highlight_color } else { dark };
            list.opaque.push((
                MeshKind::Cylinder,
                lit(
                    cyl(base - Vec3::Z * 0.012, 1.1 * r, 0.012, Quat::IDENTITY),
                    rim,
                ),
            ));
            list.opaque.push((
                MeshKind::Cylinder,
                lit(cyl(base + Vec3::Z * h, 1.1 * r, 0.01, Quat::IDENTITY), rim),
            ));
            // Reference ring.
            if let Some(rf) = tank.reference.filter(|v| v.is_finite()) {
                let z = rf.clamp(0.0, g.height) as f32;
                list.opaque.push((
                    MeshKind::Cylinder,
                    MeshInstance::new(
                        cyl(
                            base + Vec3::Z * (z - 0.003),
                            1.16 * r,
                            0.006,
                            Quat::IDENTITY,
                        ),
                        self.reference_color,
                        0.5,
                    ),
                ));
            }
            if !self.plumbing {
                continue;
            }
            // Level sensor: head on the lid, probe rod behind the water's front.
            let sensor_hi = is_hi(TankComponent::LevelSensor(i));
            let head = base + Vec3::new(0.0, 0.0, h + 0.03);
            let sensor_color = if sensor_hi {
                self.highlight_color
            } else {
                Color::srgb(70, 80, 100)
            };
            list.opaque.push((
                MeshKind::Cube,
                MeshInstance::new(
                    boxm(head, Vec3::new(0.05, 0.05, 0.04)),
                    sensor_color,
                    if sensor_hi { 0.35 } else { 0.0 },
                ),
            ));
            list.opaque.push((
                MeshKind::Cylinder,
                lit(
                    cyl(
                        base + Vec3::new(0.0, 0.45 * r, 0.04),
                        0.005,
                        h - 0.03,
                        Quat::IDENTITY,
                    ),
                    sensor_color,
                ),
            ));
            if sensor_hi {
                halo(
                    Mat4::from_scale_rotation_translation(Vec3::splat(0.06), Quat::IDENTITY, head),
                    list,
                );
            }
        }
        if !self.plumbing || n == 0 {
            return;
        }

        // Pipes between neighbours near the floor, each with a valve (a small dark disc), and
        // the outlet of the last vessel.
        let pipe =
            |from: f32, to: f32, z: f32| cyl(Vec3::new(from, 0.0, z), pipe_r, to - from, along_x);
        let valve = |x: f32| {
            lit(
                cyl(Vec3::new(x - 0.012, 0.0, pipe_z), 0.022, 0.024, along_x),
                dark,
            )
        };
        for i in 1..n {
            let (a, b) = (self.floor_center(i - 1).x, self.floor_center(i).x);
            list.opaque
                .push((MeshKind::Cylinder, lit(pipe(a + r, b - r, pipe_z), steel)));
            list.opaque.push((MeshKind::Cylinder, valve(0.5 * (a + b))));
        }
        let last = self.floor_center(n - 1).x;
        let out_x = last + r + 0.12;
        list.opaque.push((
            MeshKind::Cylinder,
            lit(pipe(last + r, out_x, pipe_z), steel),
        ));
        list.opaque.push((
            MeshKind::Cylinder,
            lit(
                cyl(
                    Vec3::new(out_x, 0.0, -0.09),
                    pipe_r,
                    pipe_z + 0.09 + pipe_r,
                    Quat::IDENTITY,
                ),
                steel,
            ),
        ));
        list.opaque
            .push((MeshKind::Cylinder, valve(last + r + 0.06)));

        // Pumps: from the reservoir up, over, and down into the vessel they feed; outside
        // the row for the outer vessels, in the gap to the right neighbour for inner ones.
        for (j, pump) in self.pumps.iter().enumerate() {
            if pump.feeds >= n {
                continue;
            }
            let hi = is_hi(TankComponent::Pump(j));
            let x_tank = self.floor_center(pump.feeds).x;
            let (side, x_pump) = match pump.feeds {
                0 => (-1.0f32, x_tank - (r + 0.13)),
                f if f + 1 == n => (1.0, x_tank + r + 0.13),
                _ => (1.0, x_tank + 0.5 * s),
            };
            let z_pump = 0.09;
            let pump_color = if hi {
                self.highlight_color
            } else {
                Color::srgb(46, 140, 90)
            };
            // Pump body: a short horizontal drum with a motor block.
            list.opaque.push((
                MeshKind::Cylinder,
                MeshInstance::new(
                    cyl(Vec3::new(x_pump - 0.045, 0.0, z_pump), 0.045, 0.09, along_x),
                    pump_color,
                    if hi { 0.35 } else { 0.0 },
                ),
            ));
            list.opaque.push((
                MeshKind::Cube,
                lit(
                    boxm(
                        Vec3::new(x_pump + side * 0.065, 0.0, z_pump),
                        Vec3::new(0.04, 0.06, 0.06),
                    ),
                    dark,
                ),
            ));
            // Suction from the reservoir, riser, top run, drop into the tank.
            let top = h + 0.08;
            list.opaque.push((
                MeshKind::Cylinder,
                lit(
                    cyl(
                        Vec3::new(x_pump, 0.0, -0.1),
                        pipe_r,
                        z_pump - 0.045 + 0.1,
                        Quat::IDENTITY,
                    ),
                    steel,
                ),
            ));
            list.opaque.push((
                MeshKind::Cylinder,
                lit(
                    cyl(
                        Vec3::new(x_pump, 0.0, z_pump + 0.04),
                        pipe_r,
                        top - z_pump - 0.04,
                        Quat::IDENTITY,
                    ),
                    steel,
                ),
            ));
            let x_drop = x_tank + side * 0.6 * r;
            let (a, b) = if side < 0.0 {
                (x_pump, x_drop)
            } else {
                (x_drop, x_pump)
            };
            list.opaque.push((
                MeshKind::Cylinder,
                lit(
                    cyl(
                        Vec3::new(a - pipe_r, 0.0, top),
                        pipe_r,
                        b - a + 2.0 * pipe_r,
                        along_x,
                    ),
                    steel,
                ),
            ));
            list.opaque.push((
                MeshKind::Cylinder,
                lit(
                    cyl(
                        Vec3::new(x_drop, 0.0, h - 0.05),
                        pipe_r,
                        top - h + 0.05,
                        Quat::IDENTITY,
                    ),
                    steel,
                ),
            ));
            if hi {
                halo(
                    Mat4::from_scale_rotation_translation(
                        Vec3::new(0.1, 0.07, 0.08),
                        Quat::IDENTITY,
                        Vec3::new(x_pump + side * 0.01, 0.0, z_pump),
                    ),
                    list,
                );
            }
        }
    }
}

impl TankScene {
    /// x of the level scale (m), left of the first vessel's pump.
    fn scale_x(&self) -> f32 {
        -self.half_span() - 0.46
    }

    /// Records the legend, tank names, level values and the level scale into `o`.
    fn annotate(&self, o: &mut Overlay, camera: &Camera, size: RenderSize) {
        let a = &self.annotations;
        let (w, h) = (size.width, size.height);
        let em = a.em(h);
        let mut placed = Placed::default();
        if !a.legend.is_empty() {
            let r = a.legend_rect(a.legend_corner.unwrap_or(Corner::TopRight), em, w, h);
            a.draw_legend(o, r, em);
            placed.reserve(r);
        }
        if !a.labels {
            return;
        }
        let Some(px) = camera.project(Vec3::ZERO, w, h) else {
            return;
        };
        let at = |p: Vec3| camera.project(p, w, h).unwrap_or(px);
        let g = &self.geometry;
        let (height, r) = (g.height as f32, g.radius() as f32);
        let centre = Vec2::splat(0.5);
        for (i, tank) in self.tanks.iter().enumerate() {
            let base = self.floor_center(i);
            placed.label(
                o,
                &tank.name,
                em,
                at(base + Vec3::Z * (height + 0.15)),
                centre,
                (w, h),
            );
            if !tank.caption.is_empty() {
                let p = at(base - Vec3::Z * 0.1);
                placed.label(o, &tank.caption, em, p, centre, (w, h));
            }
            if tank.level.is_finite() && !tank.value.is_empty() {
                let z = tank.level.clamp(0.0, g.height) as f32;
                let text = &tank.value;
                // Beside the tank wall at the water surface, on a light box over the pipes.
                let p = at(base + Vec3::new(1.2 * r, 0.0, z)) + Vec2::new(3.0, 0.0);
                let anchor = Vec2::new(0.0, 0.5);
                let bx = Rect::anchored(p, crate::text::measure(text, em).size(), anchor);
                if placed.fits(&bx, 0.25 * em, w, h) {
                    o.fill(bx.grown(2.0), [246, 247, 250, 210]);
                    placed.label(o, text, em, p, anchor, (w, h));
                }
            }
        }
        // Level scale: a ruler from the floors (z = 0) to the tank top, every 0.1 m.
        let x = self.scale_x();
        let (foot, top) = (at(Vec3::new(x, 0.0, 0.0)), at(Vec3::new(x, 0.0, height)));
        o.line(foot, top, 1.5, INK, [0.0, 0.0]);
        let step = nice_ceil(height / 6.0);
        let n = (height / step + 1e-3).floor() as i32;
        for k in 0..=n {
            let z = k as f32 * step;
            let p = at(Vec3::new(x, 0.0, z));
            o.line(p, p - Vec2::new(6.0, 0.0), 1.5, INK, [0.0, 0.0]);
            let t = tick_text(z, step);
            placed.label(
                o,
                &t,
                em,
                p - Vec2::new(9.0, 0.0),
                Vec2::new(1.0, 0.5),
                (w, h),
            );
        }
        // The title above the ruler, clear of a tick label at its top.
        let top_tick = at(Vec3::new(x, 0.0, n as f32 * step));
        let lift = if top_tick.y - top.y < 0.5 * em {
            2.0
        } else {
            1.2
        };
        placed.label(
            o,
            &self.scale_label,
            em,
            top - Vec2::new(0.0, lift * em),
            centre,
            (w, h),
        );
    }
}

impl Renderer {
    /// Draws the vessels `scene` and waits for the GPU, without reading it back.
    pub fn draw_tanks(&mut self, scene: &TankScene) -> Result<()> {
        let frame = self.tank_frame(scene);
        self.draw_frame(frame)
    }

    /// The draw list, labels and camera of `scene`.
    pub(crate) fn tank_frame(&mut self, scene: &TankScene) -> Frame {
        let mut list = self.take_list();
        scene.fill(&mut list);
        let camera = scene.resolved_camera(self.size());
        scene.annotate(&mut list.labels, &camera, self.size());
        Frame {
            list,
            camera,
            light_dir: Vec3::new(-0.45, -1.0, 0.7),
            ambient: 0.4,
        }
    }

    /// Renders the vessels `scene` into a new [`Image`].
    pub fn render_tanks(&mut self, scene: &TankScene) -> Result<Image> {
        let mut img = Image::default();
        self.render_tanks_into(scene, &mut img)?;
        Ok(img)
    }

    /// Renders the vessels `scene` into `image`, reusing its allocation.
    pub fn render_tanks_into(&mut self, scene: &TankScene, image: &mut Image) -> Result<()> {
        self.draw_tanks(scene)?;
        self.read_into(image)
    }
}
