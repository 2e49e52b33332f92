//! The planar ducted fan (thesis Example 1.2) and its flat-output set.
//!
//! The thesis prints the model as a first-order system (eq. 1.4, "m_x·ẋ = …"), which cannot be
//! right: forces give accelerations, and its flat outputs (eq. 1.5–1.6) and θ (eq. 1.7) are those
//! of the second-order PVTOL-type model of the Caltech ducted fan (Martin, Devasia & Paden 1996;
//! van Nieuwstadt & Murray 1998; Åström & Murray, *Feedback Systems*, 2nd ed., "vectored thrust
//! aircraft"; python-control `examples/pvtol.py`). That model is used here, with the thesis'
//! separate inertial masses m_x, m_y and weight m_g·g (the fan sits on a stand with a
//! counterweight, so the mass that is accelerated and the weight differ):
//!
//! ```text
//! m_x·ẍ = f1·cos θ − f2·sin θ
//! m_y·ÿ = f1·sin θ + f2·cos θ − m_g·g
//! J·θ̈  = r·f1
//! ```
//! States (x, y, θ, ẋ, ẏ, θ̇): the centre of mass in the vertical plane (x horizontal, y up), m,
//! the angle θ of the fan axis from the vertical, rad (positive tilts the thrust towards −x), and
//! their rates. Inputs: f1, the force perpendicular to the fan axis applied at distance r below
//! the centre of mass, N, and f2, the force along the axis (thrust), N. Signs as in
//! python-control's `pvtol.py`. The thesis' input u2 is the thrust minus the weight,
//! f2 = u2 + m_g·g; its u1 is f1.
//!
//! # Flat outputs (one set, z_α)
//! With ε_x = J/(m_x·r) and ε_y = J/(m_y·r),
//!
//! ```text
//! z1 = x − ε_x·sin θ,   z2 = y + ε_y·cos θ
//! ```
//! (the thesis prints z2 = y − J/(m_y·r)·cos θ, eq. 1.6; with its own eq. 1.4 the sign must be +:
//! only then does the f1 term cancel in z̈2). Differentiating twice and using the model,
//!
//! ```text
//! m_x·z̈1 = −sin θ·F,   m_y·z̈2 + m_g·g = cos θ·F,   F = f2 − J·θ̇²/r
//! θ = atan2(−m_x·z̈1, m_y·z̈2 + m_g·g)      (the thesis' eq. 1.7 is tan θ = …)
//! x = z1 + ε_x·sin θ,   y = z2 − ε_y·cos θ
//! f1 = J·θ̈/r,   f2 = F + J·θ̇²/r,   F = √((m_x·z̈1)² + (m_y·z̈2 + m_g·g)²)
//! ```
//! choosing the branch F > 0 (the fan pushes along its axis). θ is written once, generic over the
//! scalar; θ̇ and θ̈ come from second-order time jets of z̈ (`Dual2_64::new(z̈1, z1⁽³⁾, z1⁽⁴⁾)`) and
//! ẋ, ẏ from first-order time jets of (z, θ), so the map needs the outputs up to their 4th
//! derivative: K = 5.
//!
//! The map is singular where F = 0 (z̈1 = 0 and m_y·z̈2 = −m_g·g: the flat output point falls
//! freely and θ is undetermined), reported as [`FlatError::Singular`] ("thrust").
//!
//! The fan has one flat-output set here: no second set is given in the thesis and none was
//! derived.

use crate::error::FlatError;
use crate::flat::{FlatOutputSet, FlatPoint, Model, Scalar, finite};
use crate::jet::Jet;
use crate::models::quadrotor_flat::atan2_smooth;
use crate::trajectory::Polynomial;
use nalgebra::SVector;
use num_dual::{Dual2_64, Dual64};
use serde::{Deserialize, Serialize};

/// State and input indices of the ducted fan model.
pub mod idx {
    /// x, horizontal position of the centre of mass, m.
    pub const X: usize = 0;
    /// y, height of the centre of mass, m.
    pub const Y: usize = 1;
    /// θ, angle of the fan axis from the vertical, rad.
    pub const THETA: usize = 2;
    /// ẋ, m/s.
    pub const VX: usize = 3;
    /// ẏ, m/s.
    pub const VY: usize = 4;
    /// θ̇, rad/s.
    pub const DTHETA: usize = 5;
    /// Input index of f1, the force perpendicular to the fan axis, N.
    pub const F1: usize = 0;
    /// Input index of f2, the force along the fan axis, N.
    pub const F2: usize = 1;
}

/// F = f2 − J·θ̇²/r below this fraction of the weight m_g·g is treated as zero: the map is
/// singular there.
pub const MIN_AXIAL_FORCE_FRACTION: f64 = 1e-6;

/// Parameters of the planar ducted fan. Defaults: the Caltech ducted fan's figures as used in
/// python-control's `examples/pvtol.py` and Åström & Murray's *Feedback Systems* (m = 4 kg,
/// J = 0.0475 kg·m², r = 0.25 m, g = 9.8 m/s²; their damping c = 0.05 N·s/m is left out: the
/// system is flat only without it), with m_x = m_y = m_g = m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DuctedFanParams {
    /// Inertial mass m_x for horizontal motion, kg. Default 4.
    pub mass_x_kg: f64,
    /// Inertial mass m_y for vertical motion, kg. Default 4.
    pub mass_y_kg: f64,
    /// Mass m_g whose weight m_g·g acts downwards, kg. Default 4.
    pub weight_mass_kg: f64,
    /// Moment of inertia J about the pitch axis through the centre of mass, kg·m². Default 0.0475.
    pub inertia_kg_m2: f64,
    /// Distance r from the centre of mass to where f1 acts, m. Default 0.25.
    pub arm_m: f64,
    /// Gravitational acceleration g, m/s². Default 9.8.
    pub g_m_s2: f64,
}

impl Default for DuctedFanParams {
    fn default() -> Self {
        Self {
            mass_x_kg: 4.0,
            mass_y_kg: 4.0,
            weight_mass_kg: 4.0,
            inertia_kg_m2: 0.0475,
            arm_m: 0.25,
            g_m_s2: 9.8,
        }
    }
}

impl DuctedFanParams {
    /// ε_x = J/(m_x·r) and ε_y = J/(m_y·r), m: the distances from the centre of mass, along the
    /// fan axis, of the points whose positions are the flat outputs.
    pub fn output_offsets_m(&self) -> [f64; 2] {
        let jr = self.inertia_kg_m2 / self.arm_m;
        [jr / self.mass_x_kg, jr / self.mass_y_kg]
    }

    /// The weight m_g·g, N.
    pub fn weight_n(&self) -> f64 {
        self.weight_mass_kg * self.g_m_s2
    }
}

/// The planar ducted fan as a [`Model`] with 6 states and 2 inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DuctedFan(pub DuctedFanParams);

impl Model<6, 2> for DuctedFan {
    fn state_names(&self) -> [&'static str; 6] {
        ["x", "y", "theta", "vx", "vy", "dtheta"]
    }
    fn input_names(&self) -> [&'static str; 2] {
        ["f1", "f2"]
    }
    fn state_units(&self) -> [&'static str; 6] {
        ["m", "m", "rad", "m/s", "m/s", "rad/s"]
    }
    fn input_units(&self) -> [&'static str; 2] {
        ["N", "N"]
    }
    fn f<T: Scalar>(&self, x: &[T; 6], u: &[T; 2]) -> [T; 6] {
        let p = &self.0;
        let (s, c) = (x[idx::THETA].sin(), x[idx::THETA].cos());
        let (f1, f2) = (u[idx::F1], u[idx::F2]);
        [
            x[idx::VX],
            x[idx::VY],
            x[idx::DTHETA],
            (f1 * c - f2 * s) / p.mass_x_kg,
            (f1 * s + f2 * c - p.weight_n()) / p.mass_y_kg,
            f1 * (p.arm_m / p.inertia_kg_m2),
        ]
    }
}

/// The flat-output set z = (x − ε_x·sin θ, y + ε_y·cos θ) of the ducted fan (see the
/// [module docs](self)). Jet rows z1, z2 (m); columns the value and the time derivatives 1 to 4
/// (m/s^k).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DuctedFanFlatSet(pub DuctedFanParams);

impl DuctedFanFlatSet {
    /// θ = atan2(−m_x·z̈1, m_y·z̈2 + m_g·g) (rad), from the outputs' accelerations (m/s²). Generic,
    /// so that θ̇ and θ̈ follow from time jets of the accelerations.
    pub fn angle<T: Scalar>(&self, ddz1: T, ddz2: T) -> T {
        let p = &self.0;
        atan2_smooth(-ddz1 * p.mass_x_kg, ddz2 * p.mass_y_kg + p.weight_n())
    }

    /// The centre of mass (x, y) = (z1 + ε_x·sin θ, z2 − ε_y·cos θ) (m), from the outputs (m) and
    /// θ (rad). Generic, so that (ẋ, ẏ) follow from time jets.
    pub fn centre_of_mass<T: Scalar>(&self, z1: T, z2: T, theta: T) -> [T; 2] {
        let [ex, ey] = self.0.output_offsets_m();
        [z1 + theta.sin() * ex, z2 - theta.cos() * ey]
    }
}

/// The jet of the flat outputs (z1, z2) at time `t` (s) from one polynomial per output: column k
/// holds the k-th time derivative (m/s^k), k = 0..=4.
pub fn jet_from_polynomials(polys: &[Polynomial; 2], t: f64) -> Jet<2, 5> {
    Jet::<2, 5>::from_fn(|i, k| polys[i].eval(t, k))
}

impl FlatOutputSet<6, 2, 5> for DuctedFanFlatSet {
    fn name(&self) -> &'static str {
        "alpha"
    }
    fn outputs(&self) -> &'static str {
        "(x − ε_x·sin θ, y + ε_y·cos θ)"
    }

    fn output_units(&self) -> [&'static str; 2] {
        ["m", "m"]
    }

    fn h<T: Scalar>(&self, x: &[T; 6]) -> [T; 2] {
        let [ex, ey] = self.0.output_offsets_m();
        let th = x[idx::THETA];
        [x[idx::X] - th.sin() * ex, x[idx::Y] + th.cos() * ey]
    }

    fn reverse(&self, jet: &Jet<2, 5>) -> Result<FlatPoint<6, 2>, FlatError> {
        let p = &self.0;
        let axial = finite(
            "f2",
            (jet[(0, 2)] * p.mass_x_kg).hypot(jet[(1, 2)] * p.mass_y_kg + p.weight_n()),
        )?;
        if axial < MIN_AXIAL_FORCE_FRACTION * p.weight_n() {
            return Err(FlatError::Singular {
                quantity: "thrust",
                value: axial,
            });
        }
        // Second-order time jets of the accelerations: value, 1st and 2nd time derivative.
        let acc = |row: usize| Dual2_64::new(jet[(row, 2)], jet[(row, 3)], jet[(row, 4)]);
        let theta = self.angle(acc(0), acc(1));
        // First-order time jets of the outputs and of θ give the velocities.
        let z = |row: usize| Dual64::new(jet[(row, 0)], jet[(row, 1)]);
        let [x, y] = self.centre_of_mass(z(0), z(1), Dual64::new(theta.re, theta.v1));
        let jr = p.inertia_kg_m2 / p.arm_m;
        Ok(FlatPoint {
            x: SVector::from([
                finite("x", x.re)?,
                finite("y", y.re)?,
                finite("theta", theta.re)?,
                finite("vx", x.eps)?,
                finite("vy", y.eps)?,
                finite("dtheta", theta.v1)?,
            ]),
            u: SVector::from([
                finite("f1", jr * theta.v2)?,
                finite("f2", axial + jr * theta.v1 * theta.v1)?,
            ]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jet(rows: [[f64; 5]; 2]) -> Jet<2, 5> {
        Jet::<2, 5>::from_fn(|i, k| rows[i][k])
    }

    /// Distinct masses as on the thesis' stand (values are illustrative).
    fn stand() -> DuctedFanParams {
        DuctedFanParams {
            mass_x_kg: 4.5,
            mass_y_kg: 5.2,
            weight_mass_kg: 3.1,
            ..DuctedFanParams::default()
        }
    }

    #[test]
    fn hover_thrust_is_weight_and_the_fan_upright() {
        for p in [DuctedFanParams::default(), stand()] {
            let q = DuctedFanFlatSet(p);
            let pt = q.reverse(&jet([[0.3, 0.0, 0.0, 0.0, 0.0], [1.2, 0.0, 0.0, 0.0, 0.0]]));
            let pt = pt.expect("hover is regular");
            assert_eq!(pt.x[idx::THETA], 0.0);
            assert_eq!(pt.u[idx::F1], 0.0);
            assert!((pt.u[idx::F2] - p.weight_n()).abs() < 1e-14, "{:?}", pt.u);
            let ey = p.output_offsets_m()[1];
            assert!((pt.x[idx::Y] - (1.2 - ey)).abs() < 1e-15);
        }
    }

    #[test]
    fn model_reproduces_the_outputs_acceleration_at_the_flat_point() {
        // z̈ from the model at the flat point (by AD of h along ẋ = f) equals the jet's z̈.
        for p in [DuctedFanParams::default(), stand()] {
            let q = DuctedFanFlatSet(p);
            let j = jet([[0.4, -0.3, 2.0, 1.5, -3.0], [1.0, 0.7, -1.2, 0.4, 2.2]]);
            let pt = q.reverse(&j).expect("regular");
            let model = DuctedFan(p);
            let x: [f64; 6] = pt.x.into();
            let dx = model.f(&x, &pt.u.into());
            // h reads positions and θ only, whose second derivatives are the velocity rows of
            // f: a second-order time jet of the state along the motion gives ż and z̈.
            let ddx: [f64; 6] = std::array::from_fn(|i| if i < 3 { dx[i + 3] } else { 0.0 });
            let along: [Dual2_64; 6] = std::array::from_fn(|i| Dual2_64::new(x[i], dx[i], ddx[i]));
            let z = q.h(&along);
            for r in 0..2 {
                assert!((z[r].v1 - j[(r, 1)]).abs() < 1e-13, "ż{r}: {}", z[r].v1);
                assert!((z[r].v2 - j[(r, 2)]).abs() < 1e-13, "z̈{r}: {}", z[r].v2);
            }
        }
    }

    #[test]
    fn zero_thrust_is_singular_not_nan() {
        let q = DuctedFanFlatSet::default();
        let g = q.0.g_m_s2;
        let e = q.reverse(&jet([[0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, -g, 0.0, 2.0]]));
        assert!(
            matches!(
                e,
                Err(FlatError::Singular {
                    quantity: "thrust",
                    ..
                })
            ),
            "{e:?}"
        );
        let s = DuctedFanFlatSet(stand());
        let g_eff = -stand().weight_n() / stand().mass_y_kg;
        let e = s.reverse(&jet([[0.0; 5], [0.0, 0.0, g_eff, 0.0, 0.0]]));
        assert!(matches!(e, Err(FlatError::Singular { .. })), "{e:?}");
        let e = q.reverse(&jet([[0.0, 0.0, 0.0, f64::NAN, 0.0], [0.0; 5]]));
        assert!(matches!(e, Err(FlatError::NonFinite { .. })), "{e:?}");
    }

    #[test]
    fn positive_angle_tilts_the_thrust_towards_minus_x() {
        let q = DuctedFanFlatSet::default();
        let pt = q
            .reverse(&jet([[0.0, 0.0, -1.0, 0.0, 0.0], [0.0; 5]]))
            .expect("regular");
        assert!(pt.x[idx::THETA] > 0.0, "{:?}", pt.x);
        let dx = DuctedFan(q.0).f(&pt.x.into(), &pt.u.into());
        assert!(dx[idx::VX] < 0.0);
    }
}
