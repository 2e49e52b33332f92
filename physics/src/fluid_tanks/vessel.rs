//! A tank vessel as a parry3d shape, and its level ↔ volume relation.
//!
//! The relation is tabulated once: the horizontal cross-section A(h) comes from the parry shape
//! (the volume, from parry's mass properties at unit density, of the unit-height prism of the
//! section), and V(h) = ∫₀ʰ A dh by the trapezoidal rule in f64. Between table entries the
//! relation is linear, which is exact for prismatic vessels (cylinder, box) and second-order
//! accurate for a vessel whose section varies with height.

use super::params::VesselShape;
use crate::invalid_param::{InvalidParam, positive};
use parry3d::math::{Real, Vector};
use parry3d::shape::{Cuboid, Cylinder, Shape, SharedShape};

/// One vessel: its full parry shape (axis along the shape's local y, as parry builds cylinders)
/// and its level ↔ volume table.
#[derive(Clone)]
pub struct Vessel {
    shape: SharedShape,
    height_m: f64,
    /// volume_m3[i] is the volume below level i·height/n.
    volume_m3: Vec<f64>,
    /// Level step of the table, height/n, m.
    dh_m: f64,
    /// Table intervals per m³ of a constant-section vessel, n/capacity, 1/m³ (the start of the
    /// level search).
    guess_per_m3: f64,
}

impl std::fmt::Debug for Vessel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Vessel")
            .field("height_m", &self.height_m)
            .field("capacity_m3", &self.capacity_m3())
            .finish_non_exhaustive()
    }
}

/// Horizontal cross-section of the vessel at `level_m`, m²: the volume (parry) of the unit-height
/// prism of that section. The shapes here are prismatic, so the level does not matter; a shape
/// whose section varies would build the prism of its section at `level_m` here.
fn section_m2(shape: &VesselShape, _level_m: f64) -> f64 {
    let mp = match *shape {
        VesselShape::Cylinder { radius_m } => {
            Cylinder::new(0.5, radius_m as Real).mass_properties(1.0)
        }
        VesselShape::Cuboid { length_m, width_m } => Cuboid::new(Vector::new(
            0.5 * length_m as Real,
            0.5,
            0.5 * width_m as Real,
        ))
        .mass_properties(1.0),
    };
    f64::from(mp.mass())
}

impl Vessel {
    /// The vessel of `shape` and height `height_m`, its table with `intervals` intervals.
    pub fn new(shape: &VesselShape, height_m: f64, intervals: usize) -> Result<Self, InvalidParam> {
        positive("tank_height_m", height_m)?;
        positive("volume_table_intervals", intervals as f64)?;
        let half = (0.5 * height_m) as Real;
        let full = match *shape {
            VesselShape::Cylinder { radius_m } => {
                positive("vessel.radius_m", radius_m)?;
                SharedShape::cylinder(half, radius_m as Real)
            }
            VesselShape::Cuboid { length_m, width_m } => {
                positive("vessel.length_m", length_m)?;
                positive("vessel.width_m", width_m)?;
                SharedShape::cuboid(0.5 * length_m as Real, half, 0.5 * width_m as Real)
            }
        };
        // Trapezoidal integration of the section (in f64, so the table is smooth).
        let dh = height_m / intervals as f64;
        let mut volume_m3 = Vec::with_capacity(intervals + 1);
        let mut v = 0.0;
        let mut a_prev = section_m2(shape, 0.0);
        volume_m3.push(0.0);
        for i in 1..=intervals {
            let a = section_m2(shape, dh * i as f64);
            v += 0.5 * (a_prev + a) * dh;
            volume_m3.push(v);
            a_prev = a;
        }
        let capacity = v;
        Ok(Self {
            shape: full,
            height_m,
            volume_m3,
            dh_m: height_m / intervals as f64,
            guess_per_m3: if capacity > 0.0 {
                intervals as f64 / capacity
            } else {
                0.0
            },
        })
    }

    /// The full vessel as a parry shape (local y axis vertical, centred at mid-height).
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }

    /// Height, m.
    pub fn height_m(&self) -> f64 {
        self.height_m
    }

    /// Volume when full, m³.
    pub fn capacity_m3(&self) -> f64 {
        self.volume_m3.last().copied().unwrap_or(0.0)
    }

    fn dh(&self) -> f64 {
        self.dh_m
    }

    /// Volume below `level_m` (clipped to [0, height]), m³.
    pub fn volume_m3(&self, level_m: f64) -> f64 {
        let n = self.volume_m3.len() - 1;
        let s = (level_m.clamp(0.0, self.height_m) / self.dh()).max(0.0);
        let i = (s.floor() as usize).min(n.saturating_sub(1));
        let frac = s - i as f64;
        self.volume_m3[i] + frac * (self.volume_m3[i + 1] - self.volume_m3[i])
    }

    /// Level of `volume_m3` (clipped to [0, capacity]), m.
    pub fn level_m(&self, volume_m3: f64) -> f64 {
        let v = volume_m3.clamp(0.0, self.capacity_m3());
        let j = self.first_above(v).clamp(1, self.volume_m3.len() - 1);
        let (v0, v1) = (self.volume_m3[j - 1], self.volume_m3[j]);
        let frac = if v1 > v0 { (v - v0) / (v1 - v0) } else { 0.0 };
        (j - 1) as f64 * self.dh() + frac * self.dh()
    }

    /// Index of the first table entry above `v` (`partition_point(|t| t <= v)` of the increasing
    /// table), found by a walk from the entry a constant section would give: exact for any
    /// shape, and one or two steps for the prisms the plant is called with at every RK4 stage
    /// (a binary search there was a third of a fluid-column campaign's time).
    fn first_above(&self, v: f64) -> usize {
        let t = &self.volume_m3;
        let n = t.len();
        let mut j = ((v * self.guess_per_m3) as usize).min(n);
        while j > 0 && t[j - 1] > v {
            j -= 1;
        }
        while j < n && t[j] <= v {
            j += 1;
        }
        j
    }

    /// Horizontal cross-section at `level_m`, m² (the slope of the table there).
    pub fn cross_section_m2(&self, level_m: f64) -> f64 {
        let n = self.volume_m3.len() - 1;
        let i = ((level_m.clamp(0.0, self.height_m) / self.dh()).floor() as usize).min(n - 1);
        (self.volume_m3[i + 1] - self.volume_m3[i]) / self.dh()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_cylinder_has_the_thesis_section_and_round_trips() {
        let v = Vessel::new(&VesselShape::default(), 0.62, 1000).expect("valid");
        let s = v.cross_section_m2(0.3);
        assert!((s - 0.0154).abs() < 1e-8, "S = {s}");
        for h in [0.0, 1e-4, 0.123456, 0.3, 0.61999, 0.62] {
            let back = v.level_m(v.volume_m3(h));
            assert!((back - h).abs() < 1e-9, "{h} -> {back}");
        }
        assert_eq!(v.level_m(1.0), 0.62);
        for k in 0..=2000 {
            let vol = v.capacity_m3() * (k as f64 / 2000.0) * 1.0000001;
            let expect = v.volume_m3.partition_point(|&t| t <= vol);
            assert_eq!(v.first_above(vol), expect, "volume {vol}");
        }
        assert_eq!(v.level_m(-1.0), 0.0);
        let c = Vessel::new(
            &VesselShape::Cuboid {
                length_m: 0.1,
                width_m: 0.2,
            },
            0.5,
            10,
        )
        .expect("valid");
        assert!(
            (c.capacity_m3() - 0.01).abs() < 1e-9 && (c.cross_section_m2(0.2) - 0.02).abs() < 1e-8
        );
    }
}
