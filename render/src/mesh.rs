//! Procedural triangle meshes in model units, uploaded once into one vertex/index buffer.

use glam::{Mat3, Mat4, Quat, Vec3};

/// One mesh vertex: position, normal, colour (linear RGB) and how much of the per-instance
/// colour replaces the vertex colour (`tint`, 0..=1).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MeshVertex {
    pub pos: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 3],
    pub tint: f32,
}

#[derive(Debug, Default, Clone)]
pub(crate) struct MeshData {
    pub vertices: Vec<MeshVertex>,
    pub indices: Vec<u32>,
}

/// Paint of a mesh part: a fixed linear colour, mixed with the instance colour by `tint`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Paint {
    pub color: [f32; 3],
    pub tint: f32,
}

/// White, fully tinted: the part takes the instance colour.
pub(crate) const INSTANCE: Paint = Paint {
    color: [1.0, 1.0, 1.0],
    tint: 1.0,
};

impl MeshData {
    fn push(&mut self, pos: Vec3, normal: Vec3, paint: Paint) -> u32 {
        let i = self.vertices.len() as u32;
        self.vertices.push(MeshVertex {
            pos: pos.to_array(),
            normal: normal.to_array(),
            color: paint.color,
            tint: paint.tint,
        });
        i
    }

    /// Appends `other` transformed by `m`.
    pub fn append(&mut self, other: &MeshData, m: Mat4) {
        let base = self.vertices.len() as u32;
        let nm = Mat3::from_mat4(m).inverse().transpose();
        for v in &other.vertices {
            let p = m.transform_point3(Vec3::from(v.pos));
            let n = (nm * Vec3::from(v.normal)).normalize_or(Vec3::Z);
            self.vertices.push(MeshVertex {
                pos: p.to_array(),
                normal: n.to_array(),
                ..*v
            });
        }
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Unit cube centred at the origin (side 1).
    pub fn cube(paint: Paint) -> Self {
        let mut m = Self::default();
        let faces = [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (-Vec3::X, Vec3::Z, Vec3::Y),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (-Vec3::Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (-Vec3::Z, Vec3::Y, Vec3::X),
        ];
        for (n, u, v) in faces {
            // u × v == n keeps the winding counter-clockwise seen from outside.
            let (u, v) = if u.cross(v).dot(n) > 0.0 {
                (u, v)
            } else {
                (v, u)
            };
            let c = 0.5 * n;
            let a = m.push(c - 0.5 * u - 0.5 * v, n, paint);
            let b = m.push(c + 0.5 * u - 0.5 * v, n, paint);
            let cc = m.push(c + 0.5 * u + 0.5 * v, n, paint);
            let d = m.push(c - 0.5 * u + 0.5 * v, n, paint);
            m.indices.extend([a, b, cc, a, cc, d]);
        }
        m
    }

    /// Cylinder of radius 1 around +z from z = 0 to z = 1, with caps.
    pub fn cylinder(segments: u32, paint: Paint) -> Self {
        let mut m = Self::default();
        let ring = |k: u32| {
            let a = k as f32 / segments as f32 * std::f32::consts::TAU;
            Vec3::new(a.cos(), a.sin(), 0.0)
        };
        for k in 0..segments {
            let (r0, r1) = (ring(k), ring(k + 1));
            let a = m.push(r0, r0, paint);
            let b = m.push(r1, r1, paint);
            let c = m.push(r1 + Vec3::Z, r1, paint);
            let d = m.push(r0 + Vec3::Z, r0, paint);
            m.indices.extend([a, b, c, a, c, d]);
        }
        for (z, n) in [(0.0, -Vec3::Z), (1.0, Vec3::Z)] {
            let centre = m.push(Vec3::new(0.0, 0.0, z), n, paint);
            for k in 0..segments {
                let a = m.push(ring(k) + Vec3::Z * z, n, paint);
                let b = m.push(ring(k + 1) + Vec3::Z * z, n, paint);
                if z > 0.5 {
                    m.indices.extend([centre, a, b]);
                } else {
                    m.indices.extend([centre, b, a]);
                }
            }
        }
        m
    }

    /// Sphere of radius 1 at the origin.
    pub fn sphere(rings: u32, segments: u32, paint: Paint) -> Self {
        let mut m = Self::default();
        for i in 0..=rings {
            let th = i as f32 / rings as f32 * std::f32::consts::PI;
            for k in 0..=segments {
                let ph = k as f32 / segments as f32 * std::f32::consts::TAU;
                let p = Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                m.push(p, p, paint);
            }
        }
        let w = segments + 1;
        for i in 0..rings {
            for k in 0..segments {
                let a = i * w + k;
                let b = a + w;
                m.indices.extend([a, b, b + 1, a, b + 1, a + 1]);
            }
        }
        m
    }

    /// Square of side 1 in the xy plane at z = 0, facing +z.
    pub fn plane(paint: Paint) -> Self {
        let mut m = Self::default();
        let a = m.push(Vec3::new(-0.5, -0.5, 0.0), Vec3::Z, paint);
        let b = m.push(Vec3::new(0.5, -0.5, 0.0), Vec3::Z, paint);
        let c = m.push(Vec3::new(0.5, 0.5, 0.0), Vec3::Z, paint);
        let d = m.push(Vec3::new(-0.5, 0.5, 0.0), Vec3::Z, paint);
        m.indices.extend([a, b, c, a, c, d]);
        m
    }

    /// An X-configuration quadrotor with arm length 1 (hub to rotor axis), body frame
    /// x forward, y left, z up. The body takes the instance colour; the front rotors
    /// are light and the rear ones darker so the heading can be read.
    pub fn quadrotor() -> Self {
        let dark = Paint {
            color: [0.03, 0.03, 0.035],
            tint: 0.0,
        };
        let arm = Paint {
            color: [0.09, 0.09, 0.1],
            tint: 0.15,
        };
        let front_rotor = Paint {
            color: [1.0, 1.0, 1.0],
            tint: 0.55,
        };
        let rear_rotor = Paint {
            color: [0.05, 0.05, 0.06],
            tint: 0.25,
        };
        let nose = Paint {
            color: [0.95, 0.95, 0.95],
            tint: 0.0,
        };
        let mut q = Self::default();
        let cube = |p| Self::cube(p);
        let cyl = |p| Self::cylinder(28, p);
        // Body: flat box with a top canopy.
        q.append(
            &cube(INSTANCE),
            Mat4::from_scale_rotation_translation(
                Vec3::new(0.5, 0.36, 0.16),
                Quat::IDENTITY,
                Vec3::new(0.0, 0.0, 0.0),
            ),
        );
        q.append(
            &Self::sphere(8, 16, INSTANCE),
            Mat4::from_scale_rotation_translation(
                Vec3::new(0.17, 0.12, 0.09),
                Quat::IDENTITY,
                Vec3::new(0.0, 0.0, 0.07),
            ),
        );
        // Nose marker (+x).
        q.append(
            &cube(nose),
            Mat4::from_scale_rotation_translation(
                Vec3::new(0.12, 0.12, 0.1),
                Quat::IDENTITY,
                Vec3::new(0.27, 0.0, 0.0),
            ),
        );
        for (i, ang) in [45.0f32, 135.0, -135.0, -45.0].into_iter().enumerate() {
            let a = ang.to_radians();
            let dir = Vec3::new(a.cos(), a.sin(), 0.0);
            let rot = Quat::from_rotation_z(a);
            q.append(
                &cube(arm),
                Mat4::from_scale_rotation_translation(Vec3::new(1.0, 0.07, 0.05), rot, dir * 0.5),
            );
            let tip = dir;
            q.append(
                &cyl(dark),
                Mat4::from_scale_rotation_translation(
                    Vec3::new(0.08, 0.08, 0.14),
                    Quat::IDENTITY,
                    tip - Vec3::Z * 0.04,
                ),
            );
            let rotor = if i == 0 || i == 3 {
                front_rotor
            } else {
                rear_rotor
            };
            q.append(
                &cyl(rotor),
                Mat4::from_scale_rotation_translation(
                    Vec3::new(0.4, 0.4, 0.02),
                    Quat::IDENTITY,
                    tip + Vec3::Z * 0.1,
                ),
            );
        }
        q
    }
}

/// A box from corner `lo` to corner `hi` (model units) painted `paint`, appended to `m`.
fn push_box(m: &mut MeshData, lo: Vec3, hi: Vec3, paint: Paint) {
    m.append(
        &MeshData::cube(paint),
        Mat4::from_scale_rotation_translation(hi - lo, Quat::IDENTITY, 0.5 * (lo + hi)),
    );
}

/// Cylinder of `radius` around +z from `z0` to `z1` at (x, y) (model units), appended to `m`.
fn push_cylinder(m: &mut MeshData, at: [f32; 2], radius: f32, z: [f32; 2], paint: Paint) {
    m.append(
        &MeshData::cylinder(28, paint),
        Mat4::from_scale_rotation_translation(
            Vec3::new(radius, radius, z[1] - z[0]),
            Quat::IDENTITY,
            Vec3::new(at[0], at[1], z[0]),
        ),
    );
}

/// Light paint: white, mostly replaced by the instance colour (a lighter shade of it).
const LIGHT: Paint = Paint {
    color: [1.0, 1.0, 1.0],
    tint: 0.55,
};
/// Dark paint: the instance colour far darkened.
const DARK: Paint = Paint {
    color: [0.05, 0.05, 0.06],
    tint: 0.25,
};
/// Untinted white: nose marks.
const WHITE: Paint = Paint {
    color: [0.95, 0.95, 0.95],
    tint: 0.0,
};

impl MeshData {
    /// A car body without its wheels, in units of the wheelbase: body frame x forward, y left,
    /// z up, origin on the ground under the middle of the rear axle (the front axle is at
    /// x = 1). Axle height [`CAR_WHEEL_RADIUS`], track 2·[`CAR_HALF_TRACK`]. The body takes
    /// the instance colour; dark windows all round; a white stripe on the bonnet and white
    /// headlights mark +x, red tail lights −x.
    pub fn car_body() -> Self {
        let glass = Paint {
            color: [0.10, 0.12, 0.16],
            tint: 0.0,
        };
        let red = Paint {
            color: [0.8, 0.05, 0.04],
            tint: 0.0,
        };
        let mut m = Self::default();
        let b = |x: [f32; 2], y: f32, z: [f32; 2]| {
            (Vec3::new(x[0], -y, z[0]), Vec3::new(x[1], y, z[1]))
        };
        for (x, y, z, paint) in [
            // Chassis, cabin, windows (a dark band slightly outside the cabin).
            ([-0.32, 1.34], CAR_HALF_TRACK, [0.12, 0.36], INSTANCE),
            ([0.0, 0.85], 0.29, [0.36, 0.56], INSTANCE),
            ([-0.006, 0.856], 0.296, [0.385, 0.53], glass),
            // Bonnet stripe and headlights (+x), tail lights (−x).
            ([0.9, 1.3], 0.06, [0.355, 0.368], WHITE),
        ] {
            let (lo, hi) = b(x, y, z);
            push_box(&mut m, lo, hi, paint);
        }
        for side in [-1.0f32, 1.0] {
            let y = |a: f32, c: f32| [side * a, side * c];
            for (x, paint) in [([1.33, 1.352], WHITE), ([-0.342, -0.31], red)] {
                let [y0, y1] = y(0.2, 0.31);
                push_box(
                    &mut m,
                    Vec3::new(x[0], y0.min(y1), 0.26),
                    Vec3::new(x[1], y0.max(y1), 0.32),
                    paint,
                );
            }
        }
        m
    }

    /// A wheel of radius 1 and width 1 turning about the y axis, centred at the origin: a
    /// dark tyre and a light hub showing on both faces.
    pub fn wheel() -> Self {
        let hub = Paint {
            color: [0.62, 0.64, 0.68],
            tint: 0.0,
        };
        let tyre = Paint {
            color: [0.03, 0.03, 0.035],
            tint: 0.0,
        };
        let mut m = Self::default();
        let axis_y = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
        for (r, w, paint) in [(1.0, 1.0, tyre), (0.55, 1.04, hub)] {
            m.append(
                &Self::cylinder(28, paint),
                Mat4::from_scale_rotation_translation(
                    Vec3::new(r, r, w),
                    axis_y,
                    Vec3::new(0.0, -0.5 * w, 0.0),
                ),
            );
        }
        m
    }

    /// A planar ducted fan in units of the distance between its two duct axes: body frame x
    /// out of the plane of motion, y along the wing, z along the thrust; origin at the
    /// centre of mass. A pod with a white nose at +x, a wing to two ducts at y = ±0.5 (the +y
    /// duct light, the −y duct dark, each with a dark fan disc on top) and a thrust vane
    /// below the pod; the pod and wing take the instance colour.
    pub fn ducted_fan() -> Self {
        let mut m = Self::default();
        m.append(
            &Self::sphere(10, 20, INSTANCE),
            Mat4::from_scale_rotation_translation(
                Vec3::new(0.15, 0.14, 0.16),
                Quat::IDENTITY,
                Vec3::ZERO,
            ),
        );
        push_box(
            &mut m,
            Vec3::new(-0.06, -0.5, -0.025),
            Vec3::new(0.06, 0.5, 0.025),
            INSTANCE,
        );
        push_box(
            &mut m,
            Vec3::new(0.1, -0.05, -0.05),
            Vec3::new(0.2, 0.05, 0.05),
            WHITE,
        );
        let vane = Paint {
            color: [0.2, 0.2, 0.22],
            tint: 0.1,
        };
        push_box(
            &mut m,
            Vec3::new(-0.015, -0.015, -0.3),
            Vec3::new(0.015, 0.015, -0.1),
            vane,
        );
        push_box(
            &mut m,
            Vec3::new(-0.06, -0.09, -0.4),
            Vec3::new(0.06, 0.09, -0.3),
            vane,
        );
        for (y, paint) in [(0.5, LIGHT), (-0.5, DARK)] {
            push_cylinder(&mut m, [0.0, y], FAN_DUCT_RADIUS, [-0.12, 0.14], paint);
            push_cylinder(&mut m, [0.0, y], 0.8 * FAN_DUCT_RADIUS, [0.14, 0.152], DARK);
        }
        m
    }
}

/// Wheel radius of [`MeshData::car_body`], in wheelbases.
pub(crate) const CAR_WHEEL_RADIUS: f32 = 0.15;
/// Wheel width of the car, in wheelbases.
pub(crate) const CAR_WHEEL_WIDTH: f32 = 0.1;
/// Half the track (distance between the wheel centres across the car), in wheelbases.
pub(crate) const CAR_HALF_TRACK: f32 = 0.34;
/// Duct radius of [`MeshData::ducted_fan`], in duct spacings.
const FAN_DUCT_RADIUS: f32 = 0.17;
