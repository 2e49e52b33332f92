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
