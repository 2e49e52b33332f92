use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};

/// An axis-aligned box in world coordinates (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Bounds {
    /// The box spanning two corners (in any order).
    pub fn new(a: Vec3, b: Vec3) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    /// The smallest box holding all `points`, or `None` if there are none (non-finite
    /// points are skipped).
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Option<Self> {
        let mut it = points.into_iter().filter(|p| p.is_finite());
        let first = it.next()?;
        Some(it.fold(Self::new(first, first), |b, p| b.including(p)))
    }

    /// This box grown to hold `p`.
    pub fn including(self, p: Vec3) -> Self {
        Self {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The union of two boxes.
    pub fn union(self, other: Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// This box grown by `margin` metres on every side.
    pub fn expanded(self, margin: f32) -> Self {
        Self {
            min: self.min - Vec3::splat(margin),
            max: self.max + Vec3::splat(margin),
        }
    }

    /// Centre of the box.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
}

/// How the camera projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Perspective with the given vertical field of view (deg).
    Perspective {
        /// Vertical field of view (deg).
        vfov_deg: f32,
    },
    /// Orthographic; `height` is the visible world height (m) at any depth.
    Orthographic {
        /// Visible height (m).
        height: f32,
    },
}

/// A look-at camera in the world frame (x forward, y left, z up, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Camera position (m).
    pub eye: Vec3,
    /// The point looked at (m); it appears at the image centre.
    pub target: Vec3,
    /// World direction that appears up in the image (usually +z).
    pub up: Vec3,
    /// Projection kind.
    pub projection: Projection,
    /// Near clip distance (m).
    pub near: f32,
    /// Far clip distance (m).
    pub far: f32,
}

/// Default azimuth of [`Camera::framing`]: the camera sits behind and to the right of the
/// scene (seen from above, at −x and −y), so +x runs to the right and away, +y to the left
/// and away.
pub const FRAMING_AZIMUTH_DEG: f32 = -125.0;
/// Default elevation of [`Camera::framing`] above the horizon (deg).
pub const FRAMING_ELEVATION_DEG: f32 = 30.0;
const FRAMING_VFOV_DEG: f32 = 40.0;

impl Camera {
    /// A pleasant 3/4 view of `bounds` for a 16:9 image (see [`Camera::framing_aspect`]).
    pub fn framing(bounds: Bounds) -> Self {
        Self::framing_aspect(bounds, 16.0 / 9.0)
    }

    /// A 3/4 view from azimuth [`FRAMING_AZIMUTH_DEG`] and elevation
    /// [`FRAMING_ELEVATION_DEG`], z up, placed just far enough that all eight corners of
    /// `bounds` fit an image of `aspect` = width / height with a small margin.
    pub fn framing_aspect(bounds: Bounds, aspect: f32) -> Self {
        Self::framing_from(bounds, aspect, FRAMING_AZIMUTH_DEG, FRAMING_ELEVATION_DEG)
    }

    /// Like [`Camera::framing_aspect`] but from a chosen azimuth (from +x towards +y) and
    /// elevation, both in degrees.
    pub fn framing_from(bounds: Bounds, aspect: f32, azimuth_deg: f32, elevation_deg: f32) -> Self {
        Self::framing_points(&bounds.corners(), aspect, azimuth_deg, elevation_deg)
    }

    /// A view from `azimuth_deg` / `elevation_deg` that fits all `points` (e.g. path
    /// samples) into an image of `aspect` = width / height, centred on their picture.
    /// Falls back to a view of the unit box if `points` is empty.
    pub fn framing_points(
        points: &[Vec3],
        aspect: f32,
        azimuth_deg: f32,
        elevation_deg: f32,
    ) -> Self {
        let fallback = Bounds::new(Vec3::splat(-1.0), Vec3::splat(1.0));
        let bounds = Bounds::from_points(points.iter().copied()).unwrap_or(fallback);
        let fallback_corners = fallback.corners();
        let points: &[Vec3] = if points.iter().any(|p| p.is_finite()) {
            points
        } else {
            &fallback_corners
        };
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        let back = Vec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
        let forward = -back;
        let right = forward.cross(Vec3::Z).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let tan_v = (0.5 * FRAMING_VFOV_DEG.to_radians()).tan() * 0.9;
        let tan_h = tan_v * aspect.max(0.1);
        let radius = (0.5 * (bounds.max - bounds.min).length()).max(0.5);
        let mut target = bounds.center();
        let mut d;
        // Distance d so that every point p (relative to the target) satisfies
        // |p·right| ≤ tan_h (d − p·back) and |p·up| ≤ tan_v (d − p·back).
        let fit = |target: Vec3| {
            let mut d = 0.2 * radius;
            for p in points.iter().filter(|p| p.is_finite()) {
                let rel = *p - target;
                let depth = rel.dot(back);
                d = d.max(rel.dot(right).abs() / tan_h + depth);
                d = d.max(rel.dot(up).abs() / tan_v + depth);
            }
            d
        };
        // Shifting the camera sideways moves near points further across the picture than
        // far ones, so centring takes a few rounds when the scene is deep.
        for _ in 0..8 {
            d = fit(target);
            // Re-centre on the picture of the points.
            let (mut lo, mut hi) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
            for p in points.iter().filter(|p| p.is_finite()) {
                let rel = *p - target;
                let z = (d - rel.dot(back)).max(1e-3);
                let s = glam::Vec2::new(rel.dot(right), rel.dot(up)) / z;
                lo = lo.min(s);
                hi = hi.max(s);
            }
            let c = 0.5 * (lo + hi);
            target += (right * c.x + up * c.y) * d;
            if c.length() < 1e-4 {
                break; // centred to 0.01 % of the view
            }
        }
        d = fit(target);
        let near = (d - 2.0 * radius).max(d * 0.02).max(0.01);
        Self {
            eye: target + back * d,
            target,
            up: Vec3::Z,
            projection: Projection::Perspective {
                vfov_deg: FRAMING_VFOV_DEG,
            },
            near,
            far: d + 4.0 * radius + 10.0,
        }
    }

    /// World → clip matrix for an image of `aspect` = width / height (wgpu conventions:
    /// NDC y up, depth 0..1).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let view = glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up);
        let proj = match self.projection {
            Projection::Perspective { vfov_deg } => glam::camera::rh::proj::directx::perspective(
                vfov_deg.to_radians(),
                aspect,
                self.near,
                self.far,
            ),
            Projection::Orthographic { height } => {
                let (h, w) = (0.5 * height, 0.5 * height * aspect);
                glam::camera::rh::proj::directx::orthographic(-w, w, -h, h, self.near, self.far)
            }
        };
        proj * view
    }

    /// Pixel position (x right, y down, origin at the top-left corner) of world point `p`
    /// in a `width`×`height` image, or `None` if it is behind the camera.
    pub fn project(&self, p: Vec3, width: u32, height: u32) -> Option<Vec2> {
        let (w, h) = (width as f32, height as f32);
        let c = self.view_proj(w / h) * p.extend(1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let ndc = c.xy() / c.w;
        Some(Vec2::new((ndc.x + 1.0) * 0.5 * w, (1.0 - ndc.y) * 0.5 * h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_puts_all_corners_inside_the_image() {
        let b = Bounds::new(Vec3::new(-3.0, -1.0, 0.0), Vec3::new(12.0, 4.0, 3.0));
        let cam = Camera::framing_aspect(b, 1280.0 / 720.0);
        for c in b.corners() {
            let p = cam.project(c, 1280, 720).expect("in front");
            assert!(
                p.x >= 0.0 && p.x <= 1280.0 && p.y >= 0.0 && p.y <= 720.0,
                "{c} -> {p}"
            );
        }
        // Centred: the corners' picture touches both sides symmetrically.
        let xs: Vec<f32> = b
            .corners()
            .iter()
            .map(|c| cam.project(*c, 1280, 720).expect("front").x)
            .collect();
        let (lo, hi) = xs
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), x| (l.min(*x), h.max(*x)));
        assert!(((lo + hi) * 0.5 - 640.0).abs() < 20.0, "{lo} {hi}");
    }

    #[test]
    fn z_up_appears_up() {
        let b = Bounds::new(Vec3::ZERO, Vec3::splat(2.0));
        let cam = Camera::framing(b);
        let lo = cam
            .project(Vec3::new(1.0, 1.0, 0.0), 640, 480)
            .expect("front");
        let hi = cam
            .project(Vec3::new(1.0, 1.0, 2.0), 640, 480)
            .expect("front");
        assert!(hi.y < lo.y);
    }
}
