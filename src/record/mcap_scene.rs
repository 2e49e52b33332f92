//! The Foxglove 3D scene of a run (`/scene`, `/tf`), built tick by tick from the header's
//! [`SceneSpec`] and the true and reference states, with the Foxglove SDK's well-known types.
//!
//! Frames: `world` (x forward, y left, z up, metres) and, for vehicles, `base_link` (the
//! body), published on `/tf` as `world_from_body`. Vessels and the columns of the generic
//! view stand in a row along x on the plane z = 0.

use super::{RunHeader, Tick};
use crate::mcap_log::timestamp;
use crate::scene::{Attitude, Body, ColumnRange, Coord, SceneSpec, Vessels, monitored_states};
use flatbed_render::TankGeometry;
use flatbed_render::glam::{DQuat, DVec3};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform,
    KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneEntityDeletion,
    SceneUpdate, SpherePrimitive, TextPrimitive, Vector3, line_primitive, scene_entity_deletion,
};

/// Frame of the vehicle body.
pub const BODY_FRAME: &str = "base_link";
/// The fixed frame.
pub const WORLD_FRAME: &str = "world";

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}
const GREY: Color = rgba(0.55, 0.57, 0.6, 0.25);
const WATER: Color = rgba(0.15, 0.46, 0.86, 1.0);
const AMBER: Color = rgba(1.0, 0.7, 0.1, 1.0);
const RED: Color = rgba(0.86, 0.12, 0.16, 1.0);
const ORANGE: Color = rgba(1.0, 0.59, 0.08, 1.0);
const BLUE: Color = rgba(0.12, 0.47, 0.71, 1.0);
const DARK: Color = rgba(0.16, 0.16, 0.19, 1.0);

fn v3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn quat(q: DQuat) -> Quaternion {
    Quaternion {
        x: q.x,
        y: q.y,
        z: q.z,
        w: q.w,
    }
}

fn pose_q(p: DVec3, q: DQuat) -> Option<Pose> {
    Some(Pose {
        position: Some(v3(p.x, p.y, p.z)),
        orientation: Some(quat(q)),
    })
}

fn pose(x: f64, y: f64, z: f64) -> Option<Pose> {
    pose_q(DVec3::new(x, y, z), DQuat::IDENTITY)
}

fn point(p: DVec3) -> Point3 {
    Point3 {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

/// A vehicle scene resolved against the state vector.
#[derive(Debug, Clone, Copy)]
struct VehicleSpec {
    body: Body,
    position: [Coord; 3],
    attitude: Attitude,
    size_m: f64,
    /// The input holding a car's steering angle, rad.
    steering: Option<usize>,
}

impl VehicleSpec {
    fn position(&self, x: &[f64]) -> DVec3 {
        let [a, b, c] = self.position.map(|c| c.value(|k| x[k]));
        DVec3::new(a, b, c)
    }

    fn attitude(&self, x: &[f64]) -> DQuat {
        self.attitude.world_from_body(|k| x[k])
    }
}

/// Height of a column of the generic view in the Foxglove scene, m.
const COLUMN_HEIGHT_M: f64 = 1.0;

/// The scene's kind with its numbers.
#[derive(Debug, Clone)]
enum Kind {
    Tanks(Vessels),
    /// The generic view: the states drawn and the range of each one's true and reference
    /// values so far.
    Columns {
        states: Vec<usize>,
        ranges: Vec<ColumnRange>,
    },
    Vehicle(VehicleSpec),
}

/// Builds `/scene` and `/tf` messages from the ticks of a run.
pub struct SceneBuilder {
    kind: Kind,
    header: RunHeader,
    /// Path points are kept at most this often, ticks.
    path_stride: usize,
    ticks: usize,
    /// The latest tick's true state, reference state, time and isolation mask.
    x: Vec<f64>,
    x_ref: Vec<f64>,
    t_s: f64,
    isolated: u64,
    /// The latest applied steering angle, rad (0 without steering).
    steering_rad: f64,
    ref_path: Vec<Point3>,
    run_path: Vec<Point3>,
    onset_s: Option<f64>,
    onset_at: Option<DVec3>,
    isolation_at: Option<DVec3>,
}

impl SceneBuilder {
    /// The builder of a run's scene.
    pub fn new(header: &RunHeader, path_stride: usize) -> Self {
        let kind = match header.scene {
            SceneSpec::Columns => {
                let states = monitored_states(&header.hypotheses, header.states.len());
                let ranges = vec![ColumnRange::default(); states.len()];
                Kind::Columns { states, ranges }
            }
            SceneSpec::Tanks(ref v) => Kind::Tanks(v.clone()),
            SceneSpec::Vehicle {
                body,
                position,
                attitude,
                size_m,
                steering,
            } => Kind::Vehicle(VehicleSpec {
                body,
                position,
                attitude,
                size_m,
                steering,
            }),
        };
        Self {
            kind,
            header: header.clone(),
            path_stride: path_stride.max(1),
            ticks: 0,
            x: Vec::new(),
            x_ref: Vec::new(),
            t_s: 0.0,
            isolated: 0,
            steering_rad: 0.0,
            ref_path: Vec::new(),
            run_path: Vec::new(),
            onset_s: header.first_fault_onset_s(),
            onset_at: None,
            isolation_at: None,
        }
    }

    /// Whether the scene has a moving body (and so a `/tf` transform).
    pub fn has_body(&self) -> bool {
        matches!(self.kind, Kind::Vehicle(_))
    }

    /// Takes in one tick.
    pub fn observe(&mut self, tick: &Tick<'_>) {
        self.x.clear();
        self.x.extend_from_slice(tick.x_true);
        self.x_ref.clear();
        self.x_ref.extend_from_slice(tick.x_ref);
        self.t_s = tick.t_s;
        self.isolated = tick.isolated;
        if let Kind::Columns { states, ranges } = &mut self.kind {
            for (&k, r) in states.iter().zip(ranges) {
                r.include(tick.x_true[k]);
                r.include(tick.x_ref[k]);
            }
        }
        if let Kind::Vehicle(v) = self.kind {
            self.steering_rad = v
                .steering
                .and_then(|u| tick.u_applied.get(u).copied())
                .unwrap_or(0.0);
            let here = v.position(&self.x);
            if self.onset_at.is_none() && self.onset_s.is_some_and(|t| tick.t_s >= t) {
                self.onset_at = Some(here);
            }
            if self.isolation_at.is_none() && tick.isolated != 0 {
                self.isolation_at = Some(here);
            }
            if self.ticks.is_multiple_of(self.path_stride) {
                self.ref_path.push(point(v.position(&self.x_ref)));
                self.run_path.push(point(here));
            }
        }
        self.ticks += 1;
    }

    /// The `world_from_body` transform of the latest tick (vehicles only).
    pub fn transform(&self, t_ns: u64) -> Option<FrameTransform> {
        let Kind::Vehicle(v) = &self.kind else {
            return None;
        };
        let p = v.position(&self.x);
        Some(FrameTransform {
            timestamp: Some(timestamp(t_ns)),
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: BODY_FRAME.into(),
            translation: Some(v3(p.x, p.y, p.z)),
            rotation: Some(quat(v.attitude(&self.x))),
        })
    }

    /// The scene of the latest tick: every entity replaced.
    pub fn update(&self, t_ns: u64) -> SceneUpdate {
        let entities = match &self.kind {
            Kind::Tanks(v) => self.tanks(v, t_ns),
            Kind::Columns { states, ranges } => self.columns(states, ranges, t_ns),
            Kind::Vehicle(v) => self.vehicle(*v, t_ns),
        };
        SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: Some(timestamp(t_ns)),
                r#type: scene_entity_deletion::Type::All as i32,
                id: String::new(),
            }],
            entities,
        }
    }

    fn entity(id: &str, frame: &str, t_ns: u64) -> SceneEntity {
        SceneEntity {
            timestamp: Some(timestamp(t_ns)),
            frame_id: frame.into(),
            id: id.into(),
            lifetime: Some(Duration::new(0, 0)),
            frame_locked: frame != WORLD_FRAME,
            ..Default::default()
        }
    }

    /// The vessels or columns (row indices, through `vessel`) whose parts the latest
    /// isolation names.
    fn faulty(
        &self,
        vessel: impl Fn(flatbed_render::TankComponent) -> Option<usize>,
    ) -> Vec<usize> {
        self.header
            .scene
            .isolated_parts(
                &self.header.hypotheses,
                self.header.states.len(),
                self.isolated,
            )
            .into_iter()
            .filter_map(vessel)
            .collect()
    }

    fn tanks(&self, v: &Vessels, t_ns: u64) -> Vec<SceneEntity> {
        let faulty = self.faulty(|c| v.vessel_of(c));
        let n = v.levels.len();
        v.levels
            .iter()
            .zip(v.numbers())
            .enumerate()
            .map(|(i, (&k, number))| {
                let level = self.x[k].clamp(0.0, v.height_m);
                let text = format!("T{number} {} = {level:.3} m", self.header.states[k].name);
                let mut e = vessel(
                    Self::entity(&format!("tank{number}"), WORLD_FRAME, t_ns),
                    [i, n],
                    [level, v.height_m],
                    self.x_ref[k],
                    faulty.contains(&i),
                    text,
                );
                e.metadata = vec![KeyValuePair {
                    key: "level_m".into(),
                    value: format!("{level:.4}"),
                }];
                e
            })
            .collect()
    }

    fn columns(&self, states: &[usize], ranges: &[ColumnRange], t_ns: u64) -> Vec<SceneEntity> {
        let faulty = self.faulty(|c| match c {
            flatbed_render::TankComponent::Tank(i) => Some(i),
            _ => None,
        });
        let n = states.len();
        states
            .iter()
            .zip(ranges)
            .enumerate()
            .map(|(i, (&k, r))| {
                let s = &self.header.states[k];
                let value = self.x[k];
                let text = format!("{} = {value:.3} {}", s.name, s.unit);
                let mut e = vessel(
                    Self::entity(&format!("state_{}", s.name), WORLD_FRAME, t_ns),
                    [i, n],
                    [r.fraction(value) * COLUMN_HEIGHT_M, COLUMN_HEIGHT_M],
                    r.fraction(self.x_ref[k]) * COLUMN_HEIGHT_M,
                    faulty.contains(&i),
                    text,
                );
                let (lo, hi) = r.span();
                e.metadata = vec![
                    KeyValuePair {
                        key: "value".into(),
                        value: format!("{value:.6}"),
                    },
                    KeyValuePair {
                        key: "range".into(),
                        value: format!("{lo:.6} .. {hi:.6} {}", s.unit),
                    },
                ];
                e
            })
            .collect()
    }

    fn vehicle(&self, v: VehicleSpec, t_ns: u64) -> Vec<SceneEntity> {
        let line = |points: Vec<Point3>, color: Color, thickness: f64| LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: pose(0.0, 0.0, 0.0),
            thickness,
            scale_invariant: true,
            points,
            color: Some(color),
            colors: Vec::new(),
            indices: Vec::new(),
        };
        let mut actual = self.run_path.clone();
        actual.push(point(v.position(&self.x)));
        let mut paths = Self::entity("paths", WORLD_FRAME, t_ns);
        paths.lines = vec![
            line(self.ref_path.clone(), Color { a: 0.8, ..DARK }, 2.0),
            line(actual, BLUE, 3.0),
        ];
        let mut events = Self::entity("events", WORLD_FRAME, t_ns);
        let marker = 0.15_f64.max(0.3 * v.size_m);
        for (at, color) in [(self.onset_at, ORANGE), (self.isolation_at, RED)] {
            if let Some(p) = at {
                events.spheres.push(SpherePrimitive {
                    pose: pose(p.x, p.y, p.z),
                    size: Some(v3(marker, marker, marker)),
                    color: Some(color),
                });
            }
        }
        let mut vehicle = Self::entity("vehicle", BODY_FRAME, t_ns);
        match v.body {
            Body::Quadrotor => quadrotor(&mut vehicle),
            Body::Car => car(&mut vehicle, v.size_m, self.steering_rad),
            Body::DuctedFan => ducted_fan(&mut vehicle, v.size_m),
        }
        vec![paths, events, vehicle]
    }
}

/// Vessel `i` of `n` in a row along x (the render crate's spacing and radius) into entity
/// `e`: water to `fill_m` in a grey (red when `faulty`) cylinder `height_m` tall, an amber
/// ring at `reference_m` (m, none when not finite) and `text` above.
fn vessel(
    mut e: SceneEntity,
    [i, n]: [usize; 2],
    [fill_m, height_m]: [f64; 2],
    reference_m: f64,
    faulty: bool,
    text: String,
) -> SceneEntity {
    let g = TankGeometry::default();
    let d = 2.0 * g.radius();
    let c = g.floor_center(i, n);
    let (cx, cy) = (f64::from(c.x), f64::from(c.y));
    let fill_m = if fill_m.is_finite() { fill_m } else { 0.0 };
    e.cylinders = vec![
        cylinder(
            DVec3::new(cx, cy, fill_m / 2.0),
            DQuat::IDENTITY,
            v3(d * 0.98, d * 0.98, fill_m.max(1e-4)),
            WATER,
        ),
        cylinder(
            DVec3::new(cx, cy, height_m / 2.0),
            DQuat::IDENTITY,
            v3(d, d, height_m),
            if faulty {
                Color { a: 0.45, ..RED }
            } else {
                GREY
            },
        ),
    ];
    if reference_m.is_finite() {
        e.cylinders.push(cylinder(
            DVec3::new(cx, cy, reference_m),
            DQuat::IDENTITY,
            v3(d * 1.15, d * 1.15, 0.004),
            AMBER,
        ));
    }
    e.texts = vec![TextPrimitive {
        pose: pose(cx, cy, height_m + 0.06),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(if faulty { RED } else { DARK }),
        text,
    }];
    e
}

fn cube(p: DVec3, q: DQuat, size: Vector3, color: Color) -> CubePrimitive {
    CubePrimitive {
        pose: pose_q(p, q),
        size: Some(size),
        color: Some(color),
    }
}

fn cylinder(p: DVec3, q: DQuat, size: Vector3, color: Color) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: pose_q(p, q),
        size: Some(size),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(color),
    }
}

/// An arrow along body x (the heading), `length` m long.
fn heading(length: f64) -> ArrowPrimitive {
    ArrowPrimitive {
        pose: pose(0.0, 0.0, 0.0),
        shaft_length: length,
        shaft_diameter: 0.075 * length,
        head_length: 0.3 * length,
        head_diameter: 0.2 * length,
        color: Some(ORANGE),
    }
}

/// A hub and two crossed arms (0.45 m) and the heading arrow.
fn quadrotor(e: &mut SceneEntity) {
    let arm = |yaw: f64| {
        cube(
            DVec3::ZERO,
            DQuat::from_rotation_z(yaw),
            v3(0.45, 0.03, 0.02),
            DARK,
        )
    };
    e.cubes = vec![
        cube(DVec3::ZERO, DQuat::IDENTITY, v3(0.12, 0.12, 0.05), BLUE),
        arm(std::f64::consts::FRAC_PI_4),
        arm(-std::f64::consts::FRAC_PI_4),
    ];
    e.arrows = vec![heading(0.2)];
}

/// A car of wheelbase `l` m: the body (1.4 l × 0.6 l × 0.25 l) on four wheels (radius
/// 0.18 l, axes along body y; the front pair turned by `steering_rad` about body z), rear axle
/// at the body origin (the kinematic car's reference point), and the heading arrow.
fn car(e: &mut SceneEntity, l: f64, steering_rad: f64) {
    let r = 0.18 * l;
    let track = 0.6 * l;
    e.cubes = vec![cube(
        DVec3::new(0.5 * l, 0.0, r + 0.125 * l),
        DQuat::IDENTITY,
        v3(1.4 * l, track, 0.25 * l),
        BLUE,
    )];
    let axle = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let steered = DQuat::from_rotation_z(steering_rad) * axle;
    e.cylinders = [(0.0, 1.0), (0.0, -1.0), (l, 1.0), (l, -1.0)]
        .iter()
        .map(|&(x, side)| {
            cylinder(
                DVec3::new(x, side * 0.5 * (track + 0.12 * l), r),
                if x > 0.0 { steered } else { axle },
                v3(2.0 * r, 2.0 * r, 0.12 * l),
                DARK,
            )
        })
        .collect();
    e.arrows = vec![heading(0.8 * l)];
}

/// A planar ducted fan of span `s` m: a wing along body y and two ducts (axes along body z,
/// the thrust direction) at its ends, and an arrow along the thrust.
fn ducted_fan(e: &mut SceneEntity, s: f64) {
    e.cubes = vec![cube(
        DVec3::ZERO,
        DQuat::IDENTITY,
        v3(0.2 * s, s, 0.08 * s),
        BLUE,
    )];
    e.cylinders = [1.0, -1.0]
        .iter()
        .map(|&side| {
            cylinder(
                DVec3::new(0.0, side * 0.5 * s, 0.0),
                DQuat::IDENTITY,
                v3(0.35 * s, 0.35 * s, 0.25 * s),
                DARK,
            )
        })
        .collect();
    let mut thrust = heading(0.5 * s);
    // The arrow points along +x; turn it to body +z.
    thrust.pose = pose_q(
        DVec3::ZERO,
        DQuat::from_rotation_y(-std::f64::consts::FRAC_PI_2),
    );
    e.arrows = vec![thrust];
}
