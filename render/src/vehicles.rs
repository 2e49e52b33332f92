//! The vehicle scene: ground grid (or a wall), vehicles of any shape, paths, markers.

use std::borrow::Cow;

use glam::{Mat4, Quat, Vec3, Vec3Swizzles};

use crate::annotations::{Annotations, Corner, Placed, nice_ceil, tick_text};
use crate::camera::{Bounds, Camera, FRAMING_AZIMUTH_DEG, FRAMING_ELEVATION_DEG};
use crate::color::{Color, palette};
use crate::error::Result;
use crate::image::Image;
use crate::mesh::{CAR_HALF_TRACK, CAR_WHEEL_RADIUS, CAR_WHEEL_WIDTH};
use crate::overlay::{Overlay, Rect};
use crate::renderer::{
    DrawList, Frame, LineInstance, MarkerInstance, MeshInstance, MeshKind, RenderSize, Renderer,
};

/// What a vehicle looks like. Every shape is drawn in its body frame (x forward, y left,
/// z up) scaled by [`Vehicle::size`], with a white mark at +x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VehicleShape {
    /// An X-configuration quadrotor; origin at the hub (centre of mass), `size` = arm length
    /// (hub to rotor axis). The front rotors are light, the rear ones dark, a white nose
    /// marks +x.
    Quadrotor,
    /// A car; origin on the ground under the middle of the rear axle, `size` = wheelbase
    /// (the front axle is at +x·size). Four wheels (the front pair steered), white
    /// headlights and a white stripe on the bonnet at +x, red tail lights at −x.
    Car {
        /// Angle of the front wheels from the body x axis, about body z (positive: turning
        /// left), rad.
        steering_rad: f32,
    },
    /// A planar ducted fan; origin at the centre of mass, `size` = distance between the two
    /// duct axes (along body y), thrust along body +z. A pod with a white nose at +x (out of
    /// the plane of motion when it moves in the body y–z plane), a wing to the two ducts
    /// (+y light, −y dark) and a thrust vane below the pod.
    DuctedFan,
}

impl VehicleShape {
    /// Centre and half extents of the box holding the model, body frame, in units of `size`.
    fn model_box(self) -> (Vec3, Vec3) {
        match self {
            Self::Quadrotor => (Vec3::ZERO, Vec3::new(1.1, 1.1, 0.3)),
            Self::Car { .. } => (Vec3::new(0.51, 0.0, 0.285), Vec3::new(0.85, 0.4, 0.285)),
            Self::DuctedFan => (Vec3::new(0.0, 0.0, -0.12), Vec3::new(0.2, 0.68, 0.28)),
        }
    }

    /// Radius of a ball around the model box centre that holds the model, in units of
    /// `size` (the quadrotor's 1.4 includes room for its rotor discs).
    fn reach(self) -> f32 {
        match self {
            Self::Quadrotor => 1.4,
            _ => self.model_box().1.length(),
        }
    }

    /// A drawn size (m, see [`Vehicle::size`]) that keeps this shape as legible among paths
    /// spanning `bounds` as a quadrotor of arm [`Vehicle::legible_arm_length`]: the same
    /// reach (model radius) in the world.
    pub fn legible_size(self, bounds: Bounds) -> f32 {
        Vehicle::legible_arm_length(bounds) * Self::Quadrotor.reach() / self.reach()
    }
}

/// One vehicle to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Position of the body origin in the world frame (m): the centre of mass of a quadrotor
    /// or ducted fan, the ground point under the middle of a car's rear axle.
    pub position: Vec3,
    /// Attitude: rotation taking body-frame vectors (x forward, y left, z up) to world.
    pub world_from_body: Quat,
    /// Body colour (the parts named in [`VehicleShape`] are lighter or darker shades).
    pub color: Color,
    /// What is drawn (default [`VehicleShape::Quadrotor`]).
    pub shape: VehicleShape,
    /// Reference length of the drawn model (m), as [`VehicleShape`] defines it per shape:
    /// arm length (default 0.2 m), wheelbase, duct spacing. Set it larger than the physical
    /// value to make small vehicles readable in a large scene
    /// ([`VehicleShape::legible_size`]).
    pub size: f32,
}

impl Vehicle {
    /// A quadrotor at `position` with attitude `world_from_body`, colour `color`, arm 0.2 m.
    pub fn new(position: Vec3, world_from_body: Quat, color: Color) -> Self {
        Self {
            position,
            world_from_body,
            color,
            shape: VehicleShape::Quadrotor,
            size: 0.2,
        }
    }

    /// This vehicle drawn as `shape` with reference length `size` (m).
    pub fn with_shape(mut self, shape: VehicleShape, size: f32) -> Self {
        self.shape = shape;
        self.size = size;
        self
    }

    /// A drawn arm length (m) that keeps a quadrotor legible among paths spanning `bounds`:
    /// 1/11 of the diagonal of `bounds`, at least 0.2 m (other shapes:
    /// [`VehicleShape::legible_size`]).
    pub fn legible_arm_length(bounds: Bounds) -> f32 {
        ((bounds.max - bounds.min).length() / 11.0).max(0.2)
    }

    fn world_from_model(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(
            Vec3::splat(self.size),
            self.world_from_body.normalize(),
            self.position,
        )
    }

    /// Centre of the drawn model in the world (m).
    pub fn centre(&self) -> Vec3 {
        self.world_from_model()
            .transform_point3(self.shape.model_box().0)
    }

    /// Radius of a ball around [`Vehicle::centre`] holding the drawn model (m).
    pub fn reach(&self) -> f32 {
        self.shape.reach() * self.size
    }

    /// Height of the top of the drawn model's box (m, world z).
    fn top(&self) -> f32 {
        let (c, h) = self.shape.model_box();
        let m = self.world_from_model();
        Bounds::new(c - h, c + h)
            .corners()
            .iter()
            .map(|p| m.transform_point3(*p).z)
            .fold(f32::MIN, f32::max)
    }

    /// Appends the model's meshes (opaque, lit) to `list`.
    fn push_meshes(&self, list: &mut DrawList) {
        let m = self.world_from_model();
        let inst = |m: Mat4| MeshInstance::new(m, self.color, 0.0);
        match self.shape {
            VehicleShape::Quadrotor => list.opaque.push((MeshKind::Quadrotor, inst(m))),
            VehicleShape::DuctedFan => list.opaque.push((MeshKind::DuctedFan, inst(m))),
            VehicleShape::Car { steering_rad } => {
                list.opaque.push((MeshKind::CarBody, inst(m)));
                let wheel = Vec3::new(CAR_WHEEL_RADIUS, CAR_WHEEL_WIDTH, CAR_WHEEL_RADIUS);
                for (x, steer) in [(0.0, 0.0), (1.0, steering_rad)] {
                    for y in [-CAR_HALF_TRACK, CAR_HALF_TRACK] {
                        let at = Mat4::from_scale_rotation_translation(
                            wheel,
                            Quat::from_rotation_z(steer),
                            Vec3::new(x, y, CAR_WHEEL_RADIUS),
                        );
                        list.opaque.push((MeshKind::Wheel, inst(m * at)));
                    }
                }
            }
        }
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

    /// Default "fault started" marker: orange diamond, 28 px, so a fault isolated where it
    /// started shows both (the smaller disc inside the diamond).
    pub fn fault_onset(position: Vec3) -> Self {
        Self {
            size_px: 28.0,
            ..Self::new(position, MarkerShape::Diamond, Color::srgb(255, 150, 20))
        }
    }

    /// Default "fault isolated" marker: red disc, 14 px.
    pub fn fault_isolated(position: Vec3) -> Self {
        Self {
            size_px: 14.0,
            ..Self::new(position, MarkerShape::Circle, Color::srgb(220, 30, 40))
        }
    }
}

/// The plane the grid lies in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GridPlane {
    /// The ground z = 0, with x and y labelled along its two edges nearer the camera and a
    /// z scale standing at a side corner; vehicles above it get a shadow and a drop line.
    Ground,
    /// The vertical plane x = `x` (m), from the ground (z = 0) up, with y labelled along its
    /// bottom edge and z along its left edge (as seen); no ground is drawn. For vehicles
    /// moving in that plane: the auto camera looks at it from +x, a little from the side
    /// and above ([`WALL_AZIMUTH_DEG`], [`WALL_ELEVATION_DEG`]).
    Wall {
        /// x of the plane (m).
        x: f32,
    },
}

impl GridPlane {
    /// A direction towards the light (world) that lights what the auto camera sees of this
    /// plane's scenes from the front, above and one side: from above-front-right of the
    /// ground view ([`VehicleScene`]'s default), from +x, −y and above for a wall.
    pub fn light_dir(self) -> Vec3 {
        match self {
            Self::Ground => Vec3::new(-0.35, -0.5, 1.0),
            Self::Wall { .. } => Vec3::new(0.6, -0.5, 0.9),
        }
    }
}

/// Azimuth (deg, from +x towards +y) of the auto camera looking at a [`GridPlane::Wall`].
pub const WALL_AZIMUTH_DEG: f32 = -15.0;
/// Elevation (deg above the horizon) of the auto camera looking at a [`GridPlane::Wall`].
pub const WALL_ELEVATION_DEG: f32 = 10.0;

/// The grid: on the ground at z = 0 (default) or on a vertical wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Draw the ground (or wall) and grid at all (default true).
    pub visible: bool,
    /// The plane of the grid (default [`GridPlane::Ground`]).
    pub plane: GridPlane,
    /// Spacing of the thin lines (m), or `None` (default) for 1, 2 or 5 × 10ⁿ m giving
    /// about eight cells across the scene.
    pub spacing: Option<f32>,
    /// Every `major_every`-th line is drawn stronger, or `None` (default) for lines at
    /// round values: every 5th line for spacings of 1 and 2 × 10ⁿ m, every 2nd for 5 × 10ⁿ.
    pub major_every: Option<u32>,
    /// Extent and spacing, or `None` to derive them from the scene bounds (see
    /// [`VehicleScene::grid_extent`]); set it (with [`VehicleScene::camera`]) to keep the grid
    /// still over a frame sequence.
    pub extent: Option<GridExtent>,
    /// Ground (or wall) colour.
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
            plane: GridPlane::Ground,
            spacing: None,
            major_every: None,
            extent: None,
            ground: Color::srgb(222, 226, 231),
            minor: Color::srgb(178, 184, 193),
            major: Color::srgb(112, 120, 133),
        }
    }
}

/// The grid as drawn: plane, rectangle, line spacing and the height of the z scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridExtent {
    /// The plane of the rectangle.
    pub plane: GridPlane,
    /// Smallest in-plane coordinates of the rectangle (m): x and y on the ground, y and z on
    /// a wall.
    pub min: [f32; 2],
    /// Largest in-plane coordinates of the rectangle (m), as `min`.
    pub max: [f32; 2],
    /// Spacing of the thin lines (m).
    pub spacing: f32,
    /// Every `major_every`-th line (counted from 0 m) is strong.
    pub major_every: u32,
    /// Top of the vertical z scale drawn with the labels on the ground (m); on a wall its
    /// top edge, `max[1]`.
    pub z_top: f32,
}

impl GridExtent {
    /// World point of in-plane coordinates (u, v): (x, y) on the ground, (y, z) on a wall.
    fn at(&self, u: f32, v: f32) -> Vec3 {
        match self.plane {
            GridPlane::Ground => Vec3::new(u, v, 0.0),
            GridPlane::Wall { x } => Vec3::new(x, u, v),
        }
    }

    fn centre(&self) -> Vec3 {
        self.at(
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        )
    }

    /// The four corners.
    fn corners(&self) -> [Vec3; 4] {
        let ([u0, v0], [u1, v1]) = (self.min, self.max);
        [
            self.at(u0, v0),
            self.at(u1, v0),
            self.at(u0, v1),
            self.at(u1, v1),
        ]
    }

    /// Size (m): the longer side of the rectangle.
    fn size(&self) -> f32 {
        (self.max[0] - self.min[0]).max(self.max[1] - self.min[1])
    }
}

/// Everything the vehicle view shows (paths, markers and bodies of any [`VehicleShape`]). Plain data; the world frame is x forward, y left,
/// z up, in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleScene<'a> {
    /// Vehicles (any number).
    pub vehicles: Vec<Vehicle>,
    /// Polylines in draw order (later ones on top): reference, then the runs.
    pub paths: Vec<Polyline<'a>>,
    /// Markers, drawn on top of everything.
    pub markers: Vec<Marker>,
    /// Ground grid.
    pub grid: Grid,
    /// Explicit camera, or `None` to frame [`VehicleScene::bounds`] with
    /// [`Camera::framing_aspect`].
    pub camera: Option<Camera>,
    /// Sky colour.
    pub background: Color,
    /// Direction towards the light (world), default from above-front-right of the ground
    /// view ([`GridPlane::light_dir`] gives one for each plane).
    pub light_dir: Vec3,
    /// Ambient fraction 0..=1 of the lighting (default 0.35).
    pub ambient: f32,
    /// Legend and axis labels (metres), drawn over the picture (default: labels, no
    /// legend).
    pub annotations: Annotations,
}

impl Default for VehicleScene<'_> {
    fn default() -> Self {
        Self {
            vehicles: Vec::new(),
            paths: Vec::new(),
            markers: Vec::new(),
            grid: Grid::default(),
            camera: None,
            background: Color::srgb(246, 247, 250),
            light_dir: GridPlane::Ground.light_dir(),
            ambient: 0.35,
            annotations: Annotations::default(),
        }
    }
}

impl VehicleScene<'_> {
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
            let r = Vec3::splat(1.6 / 1.4 * v.reach());
            let vb = Bounds::new(v.centre() - r, v.centre() + r);
            b = Some(b.map_or(vb, |b| b.union(vb)));
        }
        let b = b.unwrap_or(Bounds::new(Vec3::splat(-1.0), Vec3::splat(1.0)));
        let b = b.including(Vec3::new(b.min.x, b.min.y, 0.0));
        b.including(Vec3::new(b.max.x, b.max.y, 0.0))
    }

    /// Whether the ground (not a wall) is drawn.
    fn ground_visible(&self) -> bool {
        self.grid.visible && self.grid.plane == GridPlane::Ground
    }

    /// The camera used for an image of `size`: [`VehicleScene::camera`] or the auto framing.
    ///
    /// The auto framing fits a sample of the path points, the markers and the vehicles
    /// (with their size and ground shadow), not the loose bounding box, centred in the
    /// picture with a margin. The view is from [`FRAMING_ELEVATION_DEG`] above; its azimuth
    /// is [`FRAMING_AZIMUTH_DEG`] unless the scene is clearly elongated on the ground,
    /// then the 3/4 view (60° off the long axis) nearest to it, so a straight flight is
    /// seen from the side at an angle, not along its length. A scene on a
    /// [`GridPlane::Wall`] is seen from [`WALL_AZIMUTH_DEG`] and [`WALL_ELEVATION_DEG`].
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
            let (c, r) = (v.centre(), v.reach());
            pts.extend(Bounds::new(c - Vec3::splat(r), c + Vec3::splat(r)).corners());
            if self.grid.plane == GridPlane::Ground {
                pts.push(Vec3::new(c.x, c.y, 0.0));
            }
        }
        if pts.is_empty() {
            pts.extend(self.bounds().corners());
        }
        let (azimuth, elevation) = match self.grid.plane {
            GridPlane::Ground => (three_quarter_azimuth_deg(&pts), FRAMING_ELEVATION_DEG),
            GridPlane::Wall { .. } => (WALL_AZIMUTH_DEG, WALL_ELEVATION_DEG),
        };
        let fit = |pts: &[Vec3]| Camera::framing_points(pts, size.aspect(), azimuth, elevation);
        if !(self.grid.visible && self.annotations.labels) {
            return fit(&pts);
        }
        let e = self.grid_extent();
        let room = 0.06 * e.size();
        if let GridPlane::Wall { .. } = e.plane {
            // Room below the bottom edge (y labels) and beside both side edges (z labels).
            for p in e.corners() {
                pts.push(p);
                pts.push(p - Vec3::Z * room);
                pts.push(p + Vec3::Y * room);
                pts.push(p - Vec3::Y * room);
            }
            return fit(&pts);
        }
        // The labelled ground, with room for the labels outside the edges facing the
        // camera, then (once the camera tells which corner carries it) the z scale.
        let (az, el) = (azimuth.to_radians(), elevation.to_radians());
        let back = Vec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
        let c = e.centre();
        for p in e.corners() {
            // Room across each edge facing the camera (those carry the labels).
            let (dx, dy) = (p.x - c.x, p.y - c.y);
            if (dx < 0.0) == (back.x < 0.0) {
                pts.push(p + Vec3::X * room * dx.signum());
            }
            if (dy < 0.0) == (back.y < 0.0) {
                pts.push(p + Vec3::Y * room * dy.signum());
            }
            pts.push(p);
        }
        let first = fit(&pts);
        let ax = AxesLayout::new(self, &first, size);
        pts.push(ax.z_corner + Vec3::Z * e.z_top + ax.z_out * room);
        pts.push(ax.z_corner + Vec3::Z * (e.z_top + 0.5 * room));
        fit(&pts)
    }

    /// The corner the legend goes to in an image of `size`:
    /// [`Annotations::legend_corner`], or the corner whose legend box would cover the
    /// fewest path samples, markers, vehicles and scale labels (ties: top right, top
    /// left, bottom right, bottom left). Fix it over a frame sequence as the camera.
    pub fn resolved_legend_corner(&self, size: RenderSize) -> Corner {
        match self.annotations.legend_corner {
            Some(c) => c,
            None => self.emptiest_corner(&self.resolved_camera(size), size),
        }
    }

    /// The corner for the legend seen through `camera` (see
    /// [`VehicleScene::resolved_legend_corner`]).
    fn emptiest_corner(&self, camera: &Camera, size: RenderSize) -> Corner {
        let (w, h) = (size.width, size.height);
        let project = |p: Vec3| camera.project(p, w, h);
        // Weighted screen positions of what the legend should not hide.
        let mut pts: Vec<(glam::Vec2, f32)> = Vec::with_capacity(2048);
        for p in &self.paths {
            let step = (p.points.len() / 400).max(1);
            pts.extend(
                p.points
                    .iter()
                    .step_by(step)
                    .filter_map(|q| project(*q))
                    .map(|s| (s, 1.0)),
            );
        }
        pts.extend(
            self.markers
                .iter()
                .filter_map(|m| project(m.position))
                .map(|s| (s, 20.0)),
        );
        for v in &self.vehicles {
            for d in [Vec3::ZERO, Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z] {
                if let Some(s) = project(v.centre() + d * (1.3 / 1.4) * v.reach()) {
                    pts.push((s, 10.0));
                }
            }
        }
        if self.ground_visible() && self.annotations.labels {
            let ax = AxesLayout::new(self, camera, size);
            for k in 0..=4 {
                let z = ax.extent.z_top * k as f32 / 4.0;
                if let Some(s) = project(ax.z_corner + Vec3::Z * z) {
                    pts.push((s, 10.0));
                }
            }
        }
        let em = self.annotations.em(h);
        let cost = |c: Corner| {
            let r = self.annotations.legend_rect(c, em, w, h).grown(12.0);
            pts.iter()
                .filter(|(s, _)| s.cmpge(r.min).all() && s.cmple(r.max).all())
                .map(|(_, k)| k)
                .sum::<f32>()
        };
        Corner::ALL
            .into_iter()
            .map(|c| (c, cost(c)))
            .fold((Corner::TopRight, f32::MAX), |best, (c, k)| {
                if k < best.1 { (c, k) } else { best }
            })
            .0
    }

    /// The grid as drawn: [`Grid::extent`], or the scene bounds plus a 4 % margin, with
    /// lines at multiples of [`Grid::spacing`] (auto: 1, 2 or 5 × 10ⁿ m, about eight cells
    /// across) and a z scale reaching just above the highest path point or vehicle. A wall
    /// spans the bounds in y and from the ground (or the lowest point, if below it) to just
    /// above the highest point.
    pub fn grid_extent(&self) -> GridExtent {
        if let Some(e) = self.grid.extent {
            return e;
        }
        let b = self.bounds();
        let (lo, hi) = match self.grid.plane {
            GridPlane::Ground => (b.min.truncate(), b.max.truncate()),
            GridPlane::Wall { .. } => (b.min.yz(), b.max.yz()),
        };
        let size = (hi - lo).max_element().max(0.1);
        let spacing = self
            .grid
            .spacing
            .filter(|s| s.is_finite() && *s > 0.0)
            .unwrap_or_else(|| nice_ceil(size / 8.0));
        let major_every = self.grid.major_every.unwrap_or_else(|| {
            let mantissa = spacing / 10f32.powf(spacing.log10().floor());
            if (mantissa - 5.0).abs() < 0.5 { 2 } else { 5 }
        });
        let margin = 0.04 * size;
        // Highest point of the content: paths, markers, vehicle tops.
        let z_max = self
            .paths
            .iter()
            .flat_map(|p| p.points.iter())
            .chain(self.markers.iter().map(|m| &m.position))
            .map(|p| p.z)
            .chain(self.vehicles.iter().map(Vehicle::top))
            .filter(|z| z.is_finite())
            .fold(0.0f32, f32::max);
        let z_top = (z_max + margin).max(spacing);
        let (min, max) = match self.grid.plane {
            GridPlane::Ground => (
                [b.min.x - margin, b.min.y - margin],
                [b.max.x + margin, b.max.y + margin],
            ),
            GridPlane::Wall { .. } => {
                let z0 = if b.min.z < 0.0 { b.min.z - margin } else { 0.0 };
                ([b.min.y - margin, z0], [b.max.y + margin, z_top])
            }
        };
        GridExtent {
            plane: self.grid.plane,
            min,
            max,
            spacing,
            major_every: major_every.max(1),
            z_top,
        }
    }

    fn fill(&self, list: &mut DrawList, camera: &Camera, size: RenderSize) {
        list.clear = Some(self.background);
        let view_proj = camera.view_proj(size.aspect());
        let axes = (self.grid.visible && self.annotations.labels).then(|| {
            let e = self.grid_extent();
            match e.plane {
                GridPlane::Ground => Axes::Ground(AxesLayout::new(self, camera, size)),
                GridPlane::Wall { .. } => Axes::Wall(WallAxes::new(e, camera, size)),
            }
        });
        if self.grid.visible {
            self.fill_grid(list, view_proj, axes.as_ref());
        }
        self.annotate(&mut list.labels, camera, size, axes.as_ref());
        for v in &self.vehicles {
            v.push_meshes(list);
            let ground = self.ground_visible() && v.position.z > 0.0;
            // A thin drop line from the vehicle to its shadow shows its height.
            if ground {
                let foot = Vec3::new(v.position.x, v.position.y, 0.0);
                list.lines.push(LineInstance::new(
                    foot,
                    0.0,
                    v.position,
                    0.0,
                    Color::srgba(90, 96, 108, 150),
                    1.5,
                    [0.0, 0.0],
                ));
            }
            // Soft shadow disc on the ground under the vehicle.
            if ground {
                let r = (1.3 / 1.4) * v.reach();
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
            //
            // Two bounds keep this linear in the sample count where a vehicle hovers
            // (thousands of samples on a few pixels): points within DUPLICATE_PX of the
            // last kept one are skipped (so drawn within SIMPLIFY_PX + DUPLICATE_PX), and
            // a segment is closed after MAX_INNER skipped points.
            const SIMPLIFY_PX: f32 = 0.25;
            const DUPLICATE_PX: f32 = 0.05;
            const MAX_INNER: usize = 64;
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
            let mut prev = Vec3::ZERO;
            for &b in p.points.iter() {
                if !b.is_finite() {
                    continue;
                }
                let Some((a, l)) = run else {
                    let first = (b, 0.0, screen(b));
                    run = Some((first, first));
                    prev = b;
                    continue;
                };
                s += (b - prev).length();
                prev = b;
                let b = (b, s, screen(b));
                if let (Some(q), Some(r)) = (l.2, b.2)
                    && (r - q).length_squared() < DUPLICATE_PX * DUPLICATE_PX
                {
                    continue;
                }
                let (a, l) = if pending && inner.len() >= MAX_INNER {
                    inner.clear();
                    push(list, a, l);
                    pending = false;
                    (l, l)
                } else {
                    (a, l)
                };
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

    fn fill_grid(&self, list: &mut DrawList, view_proj: Mat4, axes: Option<&Axes>) {
        let g = &self.grid;
        let e = self.grid_extent();
        let ([x0, y0], [x1, y1]) = (e.min, e.max);
        let centre = e.centre();
        // The plane's two triangles share a diagonal. Where that crosses the near plane,
        // clipping can leave a crack of single pixels along it (visible at 1 sample), so
        // the plane is turned by 90° when the other diagonal stays further in front of
        // the camera (turning swaps which corners the shared edge joins).
        let depth = |u: f32, v: f32| (view_proj * e.at(u, v).extend(1.0)).w;
        let main_diag = depth(x0, y0).min(depth(x1, y1));
        let other_diag = depth(x1, y0).min(depth(x0, y1));
        // The plane mesh lies in the model's x–y plane; on a wall, model x, y, z are world
        // y, z, x.
        let to_plane = match e.plane {
            GridPlane::Ground => Quat::IDENTITY,
            GridPlane::Wall { .. } => {
                Quat::from_mat3(&glam::Mat3::from_cols(Vec3::Y, Vec3::Z, Vec3::X))
            }
        };
        let plane = if main_diag >= other_diag {
            Mat4::from_scale_rotation_translation(
                Vec3::new(x1 - x0, y1 - y0, 1.0),
                to_plane,
                centre,
            )
        } else {
            Mat4::from_scale_rotation_translation(
                Vec3::new(y1 - y0, x1 - x0, 1.0),
                to_plane * Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
                centre,
            )
        };
        list.backdrop
            .push((MeshKind::Plane, MeshInstance::new(plane, g.ground, 1.0)));
        let step = e.spacing.max(1e-3);
        let major = i64::from(e.major_every.max(1));
        let mut line = |a: Vec3, b: Vec3, k: i64| {
            let (c, w) = if k % major == 0 {
                (g.major, 2.0)
            } else {
                (g.minor, 1.2)
            };
            list.under_lines
                .push(LineInstance::new(a, 0.0, b, 0.0, c, w, [0.0, 0.0]));
        };
        // Lines at the multiples of the spacing inside the rectangle, then its outline.
        let inner = |lo: f32, hi: f32| {
            let eps = 0.05 * step;
            ((lo + eps) / step).ceil() as i64..=((hi - eps) / step).floor() as i64
        };
        for i in inner(x0, x1) {
            let u = i as f32 * step;
            line(e.at(u, y0), e.at(u, y1), i);
        }
        for j in inner(y0, y1) {
            let v = j as f32 * step;
            line(e.at(x0, v), e.at(x1, v), j);
        }
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
        for w in corners.windows(2) {
            line(e.at(w[0].0, w[0].1), e.at(w[1].0, w[1].1), 0);
        }
        // World axes at the origin (x red, y green, z blue; those in the plane), 1 m long,
        // if the origin is on the grid.
        if (x0..=x1).contains(&0.0) && (y0..=y1).contains(&0.0) {
            let l = step.max(1.0);
            let o = e.at(0.0, 0.0);
            let red = Color::srgb(210, 50, 50);
            let green = Color::srgb(40, 160, 60);
            let blue = Color::srgb(40, 90, 200);
            let pair = match e.plane {
                GridPlane::Ground => [(Vec3::X, red), (Vec3::Y, green)],
                GridPlane::Wall { .. } => [(Vec3::Y, green), (Vec3::Z, blue)],
            };
            for (d, c) in pair {
                list.under_lines.push(LineInstance::new(
                    o,
                    0.0,
                    o + d * l,
                    0.0,
                    c,
                    3.0,
                    [0.0, 0.0],
                ));
            }
        }
        // The z scale (ground): a vertical line at a side corner with a tick at every line
        // spacing.
        if let Some(Axes::Ground(ax)) = axes {
            let top = ax.z_corner + Vec3::Z * e.z_top;
            let w = 2.0;
            list.under_lines.push(LineInstance::new(
                ax.z_corner,
                0.0,
                top,
                0.0,
                g.major,
                w,
                [0.0, 0.0],
            ));
            let n = (e.z_top / step + 1e-3).floor() as i64;
            for k in 1..=n {
                let p = ax.z_corner + Vec3::Z * (k as f32 * step);
                let len = if k % major == 0 {
                    Z_TICK_MAJOR
                } else {
                    0.6 * Z_TICK_MAJOR
                } * step;
                list.under_lines.push(LineInstance::new(
                    p,
                    0.0,
                    p + ax.z_out * len,
                    0.0,
                    g.major,
                    w,
                    [0.0, 0.0],
                ));
            }
        }
    }

    /// Records the legend and the axis labels into `o`.
    fn annotate(&self, o: &mut Overlay, camera: &Camera, size: RenderSize, axes: Option<&Axes>) {
        let a = &self.annotations;
        let em = a.em(size.height);
        let mut placed = Placed::default();
        if !a.legend.is_empty() {
            let corner = a
                .legend_corner
                .unwrap_or_else(|| self.emptiest_corner(camera, size));
            let r = a.legend_rect(corner, em, size.width, size.height);
            a.draw_legend(o, r, em);
            placed.reserve(r);
        }
        match axes {
            Some(Axes::Ground(ax)) => ax.label(o, camera, size, em, &mut placed),
            Some(Axes::Wall(ax)) => ax.label(o, camera, size, em, &mut placed),
            None => {}
        }
    }
}

/// Length of the major ticks of the z scale, in line spacings.
const Z_TICK_MAJOR: f32 = 0.3;

/// Where the scale labels go, for the grid's plane.
#[derive(Debug, Clone, Copy)]
enum Axes {
    Ground(AxesLayout),
    Wall(WallAxes),
}

/// Where the scale labels of a wall grid go, for one camera: y values below its bottom
/// edge, z values beside its side edge on the left of the picture.
#[derive(Debug, Clone, Copy)]
struct WallAxes {
    extent: GridExtent,
    /// y of the edge carrying the z labels, and the outward y direction (±1).
    z_edge_y: f32,
    z_out: f32,
}

impl WallAxes {
    fn new(extent: GridExtent, camera: &Camera, size: RenderSize) -> Self {
        let ([y0, z0], [y1, _]) = (extent.min, extent.max);
        let screen_x = |y: f32| {
            camera
                .project(extent.at(y, z0), size.width, size.height)
                .map_or(f32::MAX, |s| s.x)
        };
        let (z_edge_y, z_out) = if screen_x(y0) <= screen_x(y1) {
            (y0, -1.0)
        } else {
            (y1, 1.0)
        };
        Self {
            extent,
            z_edge_y,
            z_out,
        }
    }

    /// Writes the tick labels and axis titles (metres) into `o`.
    fn label(
        &self,
        o: &mut Overlay,
        camera: &Camera,
        size: RenderSize,
        em: f32,
        placed: &mut Placed,
    ) {
        let e = &self.extent;
        let room = 0.05 * e.size();
        let y_ticks = |v: f32| e.at(v, e.min[1]);
        let z_ticks = |v: f32| e.at(self.z_edge_y, v);
        let axes = [
            Axis {
                title: "y [m]",
                range: [e.min[0], e.max[0]],
                step: e.spacing,
                at: &y_ticks,
                out: -Vec3::Z * room,
                title_at_end: false,
            },
            Axis {
                title: "z [m]",
                range: [e.min[1], e.max[1]],
                step: e.spacing,
                at: &z_ticks,
                out: Vec3::Y * self.z_out * room,
                title_at_end: true,
            },
        ];
        for axis in axes {
            axis.label(o, camera, size, em, placed);
        }
    }
}

/// Where the scale labels of the ground grid go, for one camera: along the two ground
/// edges nearer the camera (x values along a y edge, y values along an x edge), and a z
/// scale standing at the side corner on the left of the picture.
#[derive(Debug, Clone, Copy)]
struct AxesLayout {
    extent: GridExtent,
    /// y of the edge carrying the x labels, and the outward y direction (±1).
    x_edge_y: f32,
    x_out: f32,
    /// x of the edge carrying the y labels, and the outward x direction (±1).
    y_edge_x: f32,
    y_out: f32,
    /// Foot of the z scale, and the horizontal outward direction of its ticks.
    z_corner: Vec3,
    z_out: Vec3,
}

impl AxesLayout {
    fn new(scene: &VehicleScene<'_>, camera: &Camera, size: RenderSize) -> Self {
        let e = scene.grid_extent();
        let c = e.centre();
        let ([x0, y0], [x1, y1]) = (e.min, e.max);
        let (x_near, x_far) = if camera.eye.x < c.x {
            (x0, x1)
        } else {
            (x1, x0)
        };
        let (y_near, y_far) = if camera.eye.y < c.y {
            (y0, y1)
        } else {
            (y1, y0)
        };
        let screen_x = |p: Vec3| {
            camera
                .project(p, size.width, size.height)
                .map_or(f32::MAX, |s| s.x)
        };
        let a = Vec3::new(x_near, y_far, 0.0);
        let b = Vec3::new(x_far, y_near, 0.0);
        let z_corner = if screen_x(a) <= screen_x(b) { a } else { b };
        let z_out = (z_corner - c)
            .truncate()
            .normalize_or(glam::Vec2::X)
            .extend(0.0);
        Self {
            extent: e,
            x_edge_y: y_near,
            x_out: (y_near - c.y).signum(),
            y_edge_x: x_near,
            y_out: (x_near - c.x).signum(),
            z_corner,
            z_out,
        }
    }

    /// Writes the tick labels and axis titles (metres) into `o`.
    fn label(
        &self,
        o: &mut Overlay,
        camera: &Camera,
        size: RenderSize,
        em: f32,
        placed: &mut Placed,
    ) {
        let e = &self.extent;
        let step = e.spacing;
        let room = 0.05 * e.size();
        let x_ticks = |v: f32| Vec3::new(v, self.x_edge_y, 0.0);
        let y_ticks = |v: f32| Vec3::new(self.y_edge_x, v, 0.0);
        let x_out = Vec3::Y * self.x_out * room;
        let y_out = Vec3::X * self.y_out * room;
        // z labels start beyond the longest tick.
        let z_ticks = |v: f32| self.z_corner + Vec3::Z * v + self.z_out * (Z_TICK_MAJOR * step);
        let z_out = self.z_out * room;
        let axes = [
            Axis {
                title: "x [m]",
                range: [e.min[0], e.max[0]],
                step,
                at: &x_ticks,
                out: x_out,
                title_at_end: false,
            },
            Axis {
                title: "y [m]",
                range: [e.min[1], e.max[1]],
                step,
                at: &y_ticks,
                out: y_out,
                title_at_end: false,
            },
            // z from one step up: 0 is the ground, labelled by the x and y edges.
            Axis {
                title: "z [m]",
                range: [step, e.z_top],
                step,
                at: &z_ticks,
                out: z_out,
                title_at_end: true,
            },
        ];
        for axis in axes {
            axis.label(o, camera, size, em, placed);
        }
    }
}

/// One labelled axis of the quadrotor view.
struct Axis<'a> {
    title: &'a str,
    /// Labelled range (m).
    range: [f32; 2],
    /// Line spacing (m): labels go at multiples of it × 1, 2, 5, 10, …
    step: f32,
    /// World point of the axis at a value (m).
    at: &'a dyn Fn(f32) -> Vec3,
    /// World direction in which labels are set off the axis; its length is the tick length.
    out: Vec3,
    /// Title past the end of the axis (z) instead of beyond the middle labels (x, y).
    title_at_end: bool,
}

impl Axis<'_> {
    /// Writes numbers at multiples of the smallest of `step` × 1, 2, 5, 10, … whose
    /// labels do not collide, each set off the axis in the screen direction of `out`, and
    /// the title.
    fn label(
        &self,
        o: &mut Overlay,
        camera: &Camera,
        size: RenderSize,
        em: f32,
        placed: &mut Placed,
    ) {
        let (w, h) = (size.width, size.height);
        let [lo, hi] = self.range;
        let project = |p: Vec3| camera.project(p, w, h);
        let gap = 0.35 * em;
        let out = self.out;
        // Centre of a box `bx` set off the axis point `p` (world) towards `out`.
        let beside = |p: Vec3, bx: glam::Vec2, extra: f32| -> Option<glam::Vec2> {
            let s = project(p)?;
            let d = (project(p + out)? - s).normalize_or(glam::Vec2::Y);
            let support = 0.5 * (d.x.abs() * bx.x + d.y.abs() * bx.y);
            Some(s + d * (gap + extra + support))
        };
        let text_box = |t: &str| crate::text::measure(t, em).size();
        let mut label_step = self.step;
        let mut labels: Vec<(String, glam::Vec2)> = Vec::new();
        for _ in 0..12 {
            labels.clear();
            let k0 = (lo / label_step - 1e-3).ceil() as i64;
            let k1 = (hi / label_step + 1e-3).floor() as i64;
            for k in k0..=k1 {
                let v = k as f32 * label_step;
                let t = tick_text(v, label_step);
                if let Some(c) = beside((self.at)(v), text_box(&t), 0.0) {
                    labels.push((t, c));
                }
            }
            let rects: Vec<Rect> = labels
                .iter()
                .map(|(t, c)| {
                    Rect::anchored(*c, text_box(t), glam::Vec2::splat(0.5)).grown(0.3 * em)
                })
                .collect();
            if rects.windows(2).all(|r| !r[0].overlaps(&r[1])) {
                break;
            }
            label_step = nice_ceil(label_step * 1.01);
        }
        let mut widest = glam::Vec2::ZERO;
        for (t, c) in &labels {
            if placed.label(o, t, em, *c, glam::Vec2::splat(0.5), (w, h)) {
                widest = widest.max(text_box(t));
            }
        }
        let tb = text_box(self.title);
        let spots = if self.title_at_end {
            let top = project((self.at)(hi));
            [
                top.map(|s| s - glam::Vec2::new(0.0, gap + 1.2 * tb.y)),
                None,
            ]
        } else {
            [
                beside((self.at)(0.5 * (lo + hi)), tb, widest.max_element() + gap),
                beside((self.at)(hi + 0.6 * label_step), tb, 0.0),
            ]
        };
        for c in spots.into_iter().flatten() {
            if placed.label(o, self.title, em, c, glam::Vec2::splat(0.5), (w, h)) {
                break;
            }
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
    pub fn draw_vehicles(&mut self, scene: &VehicleScene<'_>) -> Result<()> {
        let frame = self.vehicle_frame(scene);
        self.draw_frame(frame)
    }

    /// The draw list, labels and camera of `scene`.
    pub(crate) fn vehicle_frame(&mut self, scene: &VehicleScene<'_>) -> Frame {
        let mut list = self.take_list();
        let camera = scene.resolved_camera(self.size());
        scene.fill(&mut list, &camera, self.size());
        Frame {
            list,
            camera,
            light_dir: scene.light_dir,
            ambient: scene.ambient,
        }
    }

    /// Renders `scene` into a new [`Image`].
    pub fn render_vehicles(&mut self, scene: &VehicleScene<'_>) -> Result<Image> {
        let mut img = Image::default();
        self.render_vehicles_into(scene, &mut img)?;
        Ok(img)
    }

    /// Renders `scene` into `image`, reusing its allocation (for many frames).
    pub fn render_vehicles_into(
        &mut self,
        scene: &VehicleScene<'_>,
        image: &mut Image,
    ) -> Result<()> {
        self.draw_vehicles(scene)?;
        self.read_into(image)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::annotations::LegendEntry;

    /// A straight climb (0,0,1) → (4,3,3) ending in a hover, like the default scenario.
    fn climb() -> Vec<Vec3> {
        (0..=300)
            .map(|i| {
                Vec3::new(0.0, 0.0, 1.0).lerp(Vec3::new(4.0, 3.0, 3.0), (i as f32 / 200.0).min(1.0))
            })
            .collect()
    }

    #[test]
    fn auto_framing_keeps_the_labelled_grid_and_z_scale_in_the_picture() {
        let path = climb();
        let size = RenderSize::HD;
        let mut v = Vehicle::new(path[300], Quat::IDENTITY, palette(0));
        v.size = Vehicle::legible_arm_length(Bounds::new(path[0], path[300]));
        let scene = VehicleScene {
            vehicles: vec![v],
            paths: vec![Polyline::reference(&path[..])],
            ..Default::default()
        };
        let cam = scene.resolved_camera(size);
        let e = scene.grid_extent();
        let ax = AxesLayout::new(&scene, &cam, size);
        let mut pts = e.corners().to_vec();
        pts.push(ax.z_corner + Vec3::Z * e.z_top);
        pts.extend([path[0], path[300]]);
        for p in pts {
            let s = cam.project(p, size.width, size.height).expect("in front");
            assert!(
                s.x > 10.0 && s.x < 1270.0 && s.y > 10.0 && s.y < 710.0,
                "{p} at {s} is not inside the picture"
            );
        }
        // The ground hugs the path: every side within 10 % of the scene of its bounds.
        let b = scene.bounds();
        let slack = 0.1 * (b.max - b.min).truncate().max_element();
        assert!(
            e.min[0] > b.min.x - slack && e.max[0] < b.max.x + slack,
            "{e:?}"
        );
        assert!(
            e.min[1] > b.min.y - slack && e.max[1] < b.max.y + slack,
            "{e:?}"
        );
        assert!(e.z_top >= 3.0 && e.z_top < 3.5, "z scale to {}", e.z_top);
    }

    #[test]
    fn a_wall_scene_is_seen_from_plus_x_with_its_labelled_wall_and_path_in_the_picture() {
        // A planar move in the y–z plane x = 0, (y, z) = (0, 1) → (1, 2), like the ducted fan.
        let path: Vec<Vec3> = (0..=100)
            .map(|i| Vec3::new(0.0, i as f32 / 100.0, 1.0 + i as f32 / 100.0))
            .collect();
        let size = RenderSize::HD;
        let fan = Vehicle::new(path[100], Quat::IDENTITY, palette(0))
            .with_shape(VehicleShape::DuctedFan, 0.5);
        let mut scene = VehicleScene {
            vehicles: vec![fan],
            paths: vec![Polyline::reference(&path[..])],
            ..Default::default()
        };
        scene.grid.plane = GridPlane::Wall { x: 0.0 };
        let cam = scene.resolved_camera(size);
        assert!(
            cam.eye.x > 1.0,
            "camera at {} is not on the +x side",
            cam.eye
        );
        let e = scene.grid_extent();
        assert_eq!(e.plane, GridPlane::Wall { x: 0.0 });
        // The wall stands on the ground and holds the path and the vehicle.
        assert_eq!(e.min[1], 0.0);
        assert!(e.min[0] < 0.0 && e.max[0] > 1.3 && e.max[1] > 2.1, "{e:?}");
        let px = |p: Vec3| cam.project(p, size.width, size.height).expect("in front");
        for p in e.corners().into_iter().chain([path[0], path[100]]) {
            let s = px(p);
            assert!(
                s.x > 10.0 && s.x < 1270.0 && s.y > 10.0 && s.y < 710.0,
                "{p} at {s} is not inside the picture"
            );
        }
        // +y to the right, +z up.
        assert!(px(path[100]).x > px(path[0]).x + 100.0);
        assert!(px(path[100]).y < px(path[0]).y - 100.0);
        // The z labels go on the edge at the left of the picture.
        let ax = WallAxes::new(e, &cam, size);
        assert_eq!((ax.z_edge_y, ax.z_out), (e.min[0], -1.0));
    }

    #[test]
    fn shapes_get_the_quadrotor_reach_when_sized_legibly() {
        let b = Bounds::new(Vec3::ZERO, Vec3::new(5.0, 5.0, 1.0));
        let quad_reach = 1.4 * Vehicle::legible_arm_length(b);
        for shape in [
            VehicleShape::Quadrotor,
            VehicleShape::Car { steering_rad: 0.0 },
            VehicleShape::DuctedFan,
        ] {
            let v = Vehicle::new(Vec3::ZERO, Quat::IDENTITY, palette(0))
                .with_shape(shape, shape.legible_size(b));
            assert!(
                (v.reach() - quad_reach).abs() < 1e-5,
                "{shape:?}: {}",
                v.reach()
            );
        }
        // A car's model sits on the ground ahead of its rear axle.
        let car = Vehicle::new(Vec3::ZERO, Quat::IDENTITY, palette(0))
            .with_shape(VehicleShape::Car { steering_rad: 0.0 }, 2.0);
        assert!(car.centre().x > 0.9 && car.centre().z > 0.0 && car.top() > 1.0);
    }

    #[test]
    fn a_long_hover_is_drawn_with_few_segments_within_tolerance() {
        // The climb, then 6000 samples hovering with ±1 mm of deterministic jitter.
        let mut path = climb();
        let end = path[300];
        path.extend((0..6000).map(|i| {
            let j = |k: u32| (((i * 7919 + k * 104_729) % 2001) as f32 / 1000.0 - 1.0) * 1e-3;
            end + Vec3::new(j(1), j(2), j(3))
        }));
        let size = RenderSize::HD;
        let scene = VehicleScene {
            paths: vec![Polyline::new(&path[..], Color::BLACK)],
            grid: Grid {
                visible: false,
                ..Default::default()
            },
            ..Default::default()
        };
        let cam = scene.resolved_camera(size);
        let mut list = DrawList::default();
        scene.fill(&mut list, &cam, size);
        let n = list.lines.len();
        assert!(
            n < path.len() / 8,
            "{n} segments for {} samples",
            path.len()
        );
        // Every sample lies within the tolerances of the drawn segments on screen.
        let px = |p: [f32; 4]| cam.project(Vec3::new(p[0], p[1], p[2]), 1280, 720);
        let segs: Vec<(glam::Vec2, glam::Vec2)> = list
            .lines
            .iter()
            .filter_map(|l| Some((px(l.p0())?, px(l.p1())?)))
            .collect();
        for q in path.iter().filter_map(|p| cam.project(*p, 1280, 720)) {
            let d = segs
                .iter()
                .map(|(u, v)| {
                    let e = *v - *u;
                    let t = ((q - *u).dot(e) / e.length_squared().max(1e-12)).clamp(0.0, 1.0);
                    (q - (*u + t * e)).length()
                })
                .fold(f32::MAX, f32::min);
            assert!(d < 0.35, "sample at {q} is {d} px from the drawn path");
        }
    }

    #[test]
    fn legend_goes_to_a_corner_away_from_the_vehicle() {
        let path = climb();
        let size = RenderSize::HD;
        let mut scene = VehicleScene {
            vehicles: vec![Vehicle::new(path[300], Quat::IDENTITY, palette(0))],
            paths: vec![Polyline::reference(&path[..])],
            ..Default::default()
        };
        scene.annotations.legend = vec![LegendEntry::path("reference", &scene.paths[0])];
        let corner = scene.resolved_legend_corner(size);
        let cam = scene.resolved_camera(size);
        let v = cam
            .project(path[300], size.width, size.height)
            .expect("front");
        let em = scene.annotations.em(size.height);
        let r = scene
            .annotations
            .legend_rect(corner, em, size.width, size.height);
        assert!(
            !(v.cmpge(r.min).all() && v.cmple(r.max).all()),
            "legend {r:?} in {corner:?} covers the vehicle at {v}"
        );
        // An explicit corner is kept.
        scene.annotations.legend_corner = Some(Corner::BottomLeft);
        assert_eq!(scene.resolved_legend_corner(size), Corner::BottomLeft);
    }
}
