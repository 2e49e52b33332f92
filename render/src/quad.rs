//! The quadrotor scene: ground grid, vehicles, paths, markers.

use std::borrow::Cow;

use glam::{Mat4, Quat, Vec3};

use crate::camera::{Bounds, Camera, FRAMING_AZIMUTH_DEG, FRAMING_ELEVATION_DEG};
use crate::color::{Color, palette};
use crate::error::Result;
use crate::image::Image;
use crate::renderer::{
    DrawList, LineInstance, MarkerInstance, MeshInstance, MeshKind, RenderSize, Renderer,
};

/// One quadrotor to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Position of the body origin (centre of mass) in the world frame (m).
    pub position: Vec3,
    /// Attitude: rotation taking body-frame vectors (x forward, y left, z up) to world.
    pub world_from_body: Quat,
    /// Body colour. The front rotors are light, the rear ones dark, and a white nose
    /// marks +x of the body.
    pub color: Color,
    /// Hub-to-rotor-axis distance (m) of the drawn model (default 0.2 m). Set it larger
    /// than the physical arm to make small vehicles readable in a large scene.
    pub arm_length: f32,
}

impl Vehicle {
    /// A vehicle at `position` with attitude `world_from_body`, colour `color`, arm 0.2 m.
    pub fn new(position: Vec3, world_from_body: Quat, color: Color) -> Self {
        Self {
            position,
            world_from_body,
            color,
            arm_length: 0.2,
        }
    }

    fn world_from_model(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(
            Vec3::splat(self.arm_length),
            self.world_from_body.normalize(),
            self.position,
        )
    }
}

/// How a polyline is stroked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineStyle {
    /// Continuous line.
    Solid,
    /// Dashes of `dash` metres separated by `gap` metres, measured along the path in the
    /// world (so the pattern does not crawl when the camera moves).
    Dashed {
        /// Dash length (m).
        dash: f32,
        /// Gap length (m).
        gap: f32,
    },
}

/// A polyline in the world frame, drawn as a camera-facing ribbon of constant pixel width.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline<'a> {
    /// Points (m). Borrow a prefix (`&path[..k]`) to draw a growing path without copying.
    pub points: Cow<'a, [Vec3]>,
    /// Line colour (alpha < 1 blends).
    pub color: Color,
    /// Width on screen (px) (default 3 px, reads well at 1280×720).
    pub width_px: f32,
    /// Solid or dashed.
    pub style: LineStyle,
}

impl<'a> Polyline<'a> {
    /// A solid 3 px line through `points`.
    pub fn new(points: impl Into<Cow<'a, [Vec3]>>, color: Color) -> Self {
        Self {
            points: points.into(),
            color,
            width_px: 3.0,
            style: LineStyle::Solid,
        }
    }

    /// The reference-path look: mid grey, dashed (0.25 m dash, 0.15 m gap), 6 px: wider
    /// than a run, so drawn first (underneath) it still shows as a dashed halo on both
    /// sides where an actual path lies right on top of it.
    pub fn reference(points: impl Into<Cow<'a, [Vec3]>>) -> Self {
        Self {
            points: points.into(),
            color: Color::srgb(125, 128, 140),
            width_px: 6.0,
            style: LineStyle::Dashed {
                dash: 0.25,
                gap: 0.15,
            },
        }
    }

    /// The `i`-th run: solid 3 px line in [`palette`] colour `i`.
    pub fn run(points: impl Into<Cow<'a, [Vec3]>>, i: usize) -> Self {
        Self::new(points, palette(i))
    }

    /// This line with another width (px).
    pub fn with_width(mut self, width_px: f32) -> Self {
        self.width_px = width_px;
        self
    }

    /// This line with another style.
    pub fn with_style(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }
}

/// Marker outline shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerShape {
    /// Disc.
    Circle,
    /// Square standing on a corner.
    Diamond,
    /// Axis-aligned square.
    Square,
}

/// A screen-space marker (filled shape with a dark outline), drawn on top of everything,
/// e.g. where a fault started (◆) and where it was isolated (●).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Centre in the world frame (m).
    pub position: Vec3,
    /// Fill colour.
    pub color: Color,
    /// Diameter on screen (px) (default 18 px).
    pub size_px: f32,
    /// Shape.
    pub shape: MarkerShape,
}

impl Marker {
    /// An 18 px marker.
    pub fn new(position: Vec3, shape: MarkerShape, color: Color) -> Self {
        Self {
            position,
            color,
            size_px: 18.0,
            shape,
        }
    }

    /// Default "fault started" marker: orange diamond.
    pub fn fault_onset(position: Vec3) -> Self {
        Self::new(position, MarkerShape::Diamond, Color::srgb(255, 150, 20))
    }

    /// Default "fault isolated" marker: red disc.
    pub fn fault_isolated(position: Vec3) -> Self {
        Self::new(position, MarkerShape::Circle, Color::srgb(220, 30, 40))
    }
}

/// The ground grid at z = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Draw the ground and grid at all (default true).
    pub visible: bool,
    /// Spacing of the thin lines (m) (default 1 m).
    pub spacing: f32,
    /// Every `major_every`-th line is drawn stronger (default 5, i.e. every 5 m).
    pub major_every: u32,
    /// Grid extent `(min, max)` in x and y (m); `None` covers the scene bounds plus a
    /// margin, rounded out to whole major cells.
    pub extent: Option<([f32; 2], [f32; 2])>,
    /// Ground colour.
    pub ground: Color,
    /// Thin line colour.
    pub minor: Color,
    /// Strong line colour.
    pub major: Color,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            visible: true,
            spacing: 1.0,
            major_every: 5,
            extent: None,
            ground: Color::srgb(222, 226, 231),
            minor: Color::srgb(178, 184, 193),
            major: Color::srgb(112, 120, 133),
        }
    }
}

/// Everything the quadrotor view shows. Plain data; the world frame is x forward, y left,
/// z up, in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadScene<'a> {
    /// Vehicles (any number).
    pub vehicles: Vec<Vehicle>,
    /// Polylines in draw order (later ones on top): reference, then the runs.
    pub paths: Vec<Polyline<'a>>,
    /// Markers, drawn on top of everything.
    pub markers: Vec<Marker>,
    /// Ground grid.
    pub grid: Grid,
    /// Explicit camera, or `None` to frame [`QuadScene::bounds`] with
    /// [`Camera::framing_aspect`].
    pub camera: Option<Camera>,
    /// Sky colour.
    pub background: Color,
    /// Direction towards the light (world), default from above-front-right.
    pub light_dir: Vec3,
    /// Ambient fraction 0..=1 of the lighting (default 0.35).
    pub ambient: f32,
}

impl Default for QuadScene<'_> {
    fn default() -> Self {
        Self {
            vehicles: Vec::new(),
            paths: Vec::new(),
            markers: Vec::new(),
            grid: Grid::default(),
            camera: None,
            background: Color::srgb(246, 247, 250),
            light_dir: Vec3::new(-0.35, -0.5, 1.0),
            ambient: 0.35,
        }
    }
}

impl QuadScene<'_> {
    /// Bounds of everything in the scene (vehicles with their size, paths, markers),
    /// always including the ground level z = 0; a 2 m box at the origin if empty.
    pub fn bounds(&self) -> Bounds {
        let pts = self
            .paths
            .iter()
            .flat_map(|p| p.points.iter().copied())
            .chain(self.markers.iter().map(|m| m.position));
        let mut b = Bounds::from_points(pts);
        for v in &self.vehicles {
            let r = Vec3::splat(1.6 * v.arm_length);
            let vb = Bounds::new(v.position - r, v.position + r);
            b = Some(b.map_or(vb, |b| b.union(vb)));
        }
        let b = b.unwrap_or(Bounds::new(Vec3::splat(-1.0), Vec3::splat(1.0)));
        let b = b.including(Vec3::new(b.min.x, b.min.y, 0.0));
        b.including(Vec3::new(b.max.x, b.max.y, 0.0))
    }

    /// The camera used for an image of `size`: [`QuadScene::camera`] or the auto framing.
    ///
    /// The auto framing fits a sample of the path points, the markers and the vehicles
    /// (with their size and ground shadow), not the loose bounding box, centred in the
    /// picture with a margin. The view is from [`FRAMING_ELEVATION_DEG`] above; its azimuth
    /// is [`FRAMING_AZIMUTH_DEG`] unless the scene is clearly elongated on the ground,
    /// then the 3/4 view (60° off the long axis) nearest to it, so a straight flight is
    /// seen from the side at an angle, not along its length.
    pub fn resolved_camera(&self, size: RenderSize) -> Camera {
        if let Some(c) = self.camera {
            return c;
        }
        let mut pts: Vec<Vec3> = Vec::with_capacity(4096);
        for p in &self.paths {
            let step = (p.points.len() / 1000).max(1);
            pts.extend(p.points.iter().step_by(step).copied());
            pts.extend(p.points.last().copied());
        }
        pts.extend(self.markers.iter().map(|m| m.position));
        for v in &self.vehicles {
            let r = 1.4 * v.arm_length;
            for c in Bounds::new(v.position - Vec3::splat(r), v.position + Vec3::splat(r)).corners()
            {
                pts.push(c);
            }
            pts.push(Vec3::new(v.position.x, v.position.y, 0.0));
        }
        if pts.is_empty() {
            pts.extend(self.bounds().corners());
        }
        Camera::framing_points(
            &pts,
            size.aspect(),
            three_quarter_azimuth_deg(&pts),
            FRAMING_ELEVATION_DEG,
        )
    }

    /// Grid extent actually drawn: `(min, max)` in x and y (m).
    pub fn grid_extent(&self) -> ([f32; 2], [f32; 2]) {
        if let Some(e) = self.grid.extent {
            return e;
        }
        let b = self.bounds();
        let size = (b.max - b.min).truncate().max_element();
        let margin = (0.15 * size).max(1.0);
        let cell = self.grid.spacing * self.grid.major_every.max(1) as f32;
        let lo = |v: f32| ((v - margin) / cell).floor() * cell;
        let hi = |v: f32| ((v + margin) / cell).ceil() * cell;
        ([lo(b.min.x), lo(b.min.y)], [hi(b.max.x), hi(b.max.y)])
    }

    fn fill(&self, list: &mut DrawList, camera: &Camera, size: RenderSize) {
        list.clear = Some(self.background);
        let view_proj = camera.view_proj(size.aspect());
        if self.grid.visible {
            self.fill_grid(list, view_proj);
        }
        for v in &self.vehicles {
            list.opaque.push((
                MeshKind::Quadrotor,
                MeshInstance::new(v.world_from_model(), v.color, 0.0),
            ));
            // Soft shadow disc on the ground under the vehicle.
            if self.grid.visible && v.position.z > 0.0 {
                let r = 1.3 * v.arm_length;
                list.backdrop.push((
                    MeshKind::Cylinder,
                    MeshInstance::new(
                        Mat4::from_scale_rotation_translation(
                            Vec3::new(r, r, 1e-3),
                            Quat::IDENTITY,
                            Vec3::new(v.position.x, v.position.y, 0.0),
                        ),
                        // Blending works on sRGB-encoded values: 9 % matches the
                        // darkening of 18 % in linear light on the ground colour.
                        Color::linear(0.0, 0.0, 0.0).with_alpha(0.09),
                        1.0,
                    ),
                ));
            }
        }
        let half = glam::Vec2::new(size.width as f32, size.height as f32) * 0.5;
        // Screen position (px) of a point, or None if (nearly) behind the camera.
        let screen = |p: Vec3| {
            let c = view_proj * p.extend(1.0);
            (c.w > 1e-3).then(|| glam::Vec2::new(c.x, c.y) / c.w * half)
        };
        for p in &self.paths {
            let dash = match p.style {
                LineStyle::Solid => [0.0, 0.0],
                LineStyle::Dashed { dash, gap } => [dash.max(1e-4), gap.max(0.0)],
            };
            // Dense paths are simplified in screen space: a segment is extended over the
            // following points as long as every skipped point stays within SIMPLIFY_PX of
            // it (and it is at most MAX_SEGMENT_PX long), so the segment count follows
            // the curvature on screen, not the sample count. Arc length (for dashes) is
            // measured on all points.
            const SIMPLIFY_PX: f32 = 0.25;
            const MAX_SEGMENT_PX: f32 = 96.0;
            type Pt = (Vec3, f32, Option<glam::Vec2>);
            // Whether segment a→b (px) is short enough and passes within SIMPLIFY_PX of
            // every point in `inner`; false if either end is behind the camera.
            let fits = |a: Option<glam::Vec2>, b: Option<glam::Vec2>, inner: &[glam::Vec2]| {
                let (Some(u), Some(v)) = (a, b) else {
                    return false;
                };
                let d = v - u;
                let len2 = d.length_squared();
                len2 <= MAX_SEGMENT_PX * MAX_SEGMENT_PX
                    && inner.iter().all(|&q| {
                        let t = if len2 > 0.0 {
                            ((q - u).dot(d) / len2).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        (q - (u + t * d)).length_squared() <= SIMPLIFY_PX * SIMPLIFY_PX
                    })
            };
            let push = |list: &mut DrawList, a: Pt, b: Pt| {
                list.lines.push(LineInstance::new(
                    a.0, a.1, b.0, b.1, p.color, p.width_px, dash,
                ));
            };
            let mut inner = std::mem::take(&mut list.scratch_px);
            inner.clear();
            // Start of the segment being grown, its current end, and whether it has one.
            let mut run: Option<(Pt, Pt)> = None;
            let mut pending = false;
            let mut s = 0.0f32;
            for &b in p.points.iter() {
                if !b.is_finite() {
                    continue;
                }
                let Some((a, l)) = run else {
                    let first = (b, 0.0, screen(b));
                    run = Some((first, first));
                    continue;
                };
                s += (b - l.0).length();
                let b = (b, s, screen(b));
                if !pending {
                    // Nothing pending: a→b is the new run if it may grow at all.
                    if fits(a.2, b.2, &inner) {
                        run = Some((a, b));
                        pending = true;
                    } else {
                        push(list, a, b);
                        run = Some((b, b));
                    }
                    continue;
                }
                inner.push(l.2.unwrap_or_default());
                if fits(a.2, b.2, &inner) {
                    run = Some((a, b));
                } else {
                    // Close the run at the last point that fitted and restart there.
                    inner.clear();
                    push(list, a, l);
                    if fits(l.2, b.2, &inner) {
                        run = Some((l, b));
                    } else {
                        push(list, l, b);
                        run = Some((b, b));
                        pending = false;
                    }
                }
            }
            if let Some((a, l)) = run
                && pending
            {
                push(list, a, l);
            }
            list.scratch_px = inner;
        }
        for m in &self.markers {
            let shape = match m.shape {
                MarkerShape::Circle => 0.0,
                MarkerShape::Diamond => 1.0,
                MarkerShape::Square => 2.0,
            };
            list.markers
                .push(MarkerInstance::new(m.position, m.size_px, m.color, shape));
        }
    }

    fn fill_grid(&self, list: &mut DrawList, view_proj: Mat4) {
        let g = &self.grid;
        let ([x0, y0], [x1, y1]) = self.grid_extent();
        let centre = Vec3::new(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0);
        // The plane's two triangles share a diagonal. Where that crosses the near plane,
        // clipping can leave a crack of single pixels along it (visible at 1 sample), so
        // the plane is turned by 90° when the other diagonal stays further in front of
        // the camera (turning swaps which corners the shared edge joins).
        let depth = |x: f32, y: f32| (view_proj * Vec3::new(x, y, 0.0).extend(1.0)).w;
        let main_diag = depth(x0, y0).min(depth(x1, y1));
        let other_diag = depth(x1, y0).min(depth(x0, y1));
        let plane = if main_diag >= other_diag {
            Mat4::from_scale_rotation_translation(
                Vec3::new(x1 - x0, y1 - y0, 1.0),
                Quat::IDENTITY,
                centre,
            )
        } else {
            Mat4::from_scale_rotation_translation(
                Vec3::new(y1 - y0, x1 - x0, 1.0),
                Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
                centre,
            )
        };
        list.backdrop
            .push((MeshKind::Plane, MeshInstance::new(plane, g.ground, 1.0)));
        let step = g.spacing.max(1e-3);
        let major = g.major_every.max(1) as i64;
        let mut line = |a: Vec3, b: Vec3, k: i64| {
            let (c, w) = if k % major == 0 {
                (g.major, 2.0)
            } else {
                (g.minor, 1.2)
            };
            list.under_lines
                .push(LineInstance::new(a, 0.0, b, 0.0, c, w, [0.0, 0.0]));
        };
        let (i0, i1) = ((x0 / step).round() as i64, (x1 / step).round() as i64);
        for i in i0..=i1 {
            let x = i as f32 * step;
            line(Vec3::new(x, y0, 0.0), Vec3::new(x, y1, 0.0), i);
        }
        let (j0, j1) = ((y0 / step).round() as i64, (y1 / step).round() as i64);
        for j in j0..=j1 {
            let y = j as f32 * step;
            line(Vec3::new(x0, y, 0.0), Vec3::new(x1, y, 0.0), j);
        }
        // World axes at the origin (x red, y green), 1 m long, if the origin is on the grid.
        if (x0..=x1).contains(&0.0) && (y0..=y1).contains(&0.0) {
            let l = step.max(1.0);
            let z = Vec3::ZERO;
            list.under_lines.push(LineInstance::new(
                z,
                0.0,
                Vec3::X * l,
                0.0,
                Color::srgb(210, 50, 50),
                3.0,
                [0.0, 0.0],
            ));
            list.under_lines.push(LineInstance::new(
                z,
                0.0,
                Vec3::Y * l,
                0.0,
                Color::srgb(40, 160, 60),
                3.0,
                [0.0, 0.0],
            ));
        }
    }
}

/// Azimuth (deg) of the auto framing for `points`: [`FRAMING_AZIMUTH_DEG`], or for points
/// elongated on the ground (principal axes more than 1.5:1) the direction 60° off the long
/// axis nearest to it.
fn three_quarter_azimuth_deg(points: &[Vec3]) -> f32 {
    let pts = points.iter().filter(|p| p.is_finite());
    let n = pts.clone().count();
    if n < 2 {
        return FRAMING_AZIMUTH_DEG;
    }
    let mean = pts.clone().fold(glam::Vec2::ZERO, |m, p| m + p.truncate()) / n as f32;
    let (mut sxx, mut syy, mut sxy) = (0.0f32, 0.0f32, 0.0f32);
    for p in pts {
        let d = p.truncate() - mean;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    // Eigenvalues of the 2×2 covariance; the long axis angle.
    let tr = 0.5 * (sxx + syy);
    let disc = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let (l1, l2) = (tr + disc, (tr - disc).max(0.0));
    if l1 <= 1e-9 || l1 < 1.5f32.powi(2) * l2 {
        return FRAMING_AZIMUTH_DEG;
    }
    let axis = (0.5 * (2.0 * sxy).atan2(sxx - syy)).to_degrees();
    let wrap = |a: f32| (a + 180.0).rem_euclid(360.0) - 180.0;
    [60.0f32, -60.0, 120.0, -120.0]
        .into_iter()
        .map(|off| wrap(axis + off))
        .min_by(|a, b| {
            let da = wrap(a - FRAMING_AZIMUTH_DEG).abs();
            let db = wrap(b - FRAMING_AZIMUTH_DEG).abs();
            da.total_cmp(&db)
        })
        .unwrap_or(FRAMING_AZIMUTH_DEG)
}

impl Renderer {
    /// Draws `scene` and waits for the GPU, without reading the image back
    /// (see [`Renderer::read_into`]). Useful to time rendering alone.
    pub fn draw_quad(&mut self, scene: &QuadScene<'_>) -> Result<()> {
        let mut list = self.take_list();
        let cam = scene.resolved_camera(self.size());
        scene.fill(&mut list, &cam, self.size());
        self.draw_list(list, &cam, scene.light_dir, scene.ambient)
    }

    /// Renders `scene` into a new [`Image`].
    pub fn render_quad(&mut self, scene: &QuadScene<'_>) -> Result<Image> {
        let mut img = Image::default();
        self.render_quad_into(scene, &mut img)?;
        Ok(img)
    }

    /// Renders `scene` into `image`, reusing its allocation (for many frames).
    pub fn render_quad_into(&mut self, scene: &QuadScene<'_>, image: &mut Image) -> Result<()> {
        self.draw_quad(scene)?;
        self.read_into(image)
    }
}
