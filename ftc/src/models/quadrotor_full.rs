//! The quadrotor with the full rotation in its translation, and its flat-output set
//! z = (x, y, z, ψ).
//!
//! The thesis' model (eq. 3.29, [`Quadrotor`]) writes the
//! thrust direction as (−sin θ, cos θ·sin φ, cos θ·cos φ), which is right only at ψ = 0. A rigid
//! body, such as the Rapier plant in `flatbed-physics`, turns that direction with the yaw too. This
//! model uses the whole rotation, in the plant's convention
//! (`flatbed_physics::rapier_quad::euler`): world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ), so that
//!
//! ```text
//! m·p̈ = world_from_body·(0, 0, u1) − m·g·e_z,   p = (x, y, z), world frame z up
//!
//! m·ẍ = u1·(−cos ψ·sin θ − sin ψ·cos θ·sin φ)
//! m·ÿ = u1·(−sin ψ·sin θ + cos ψ·cos θ·sin φ)
//! m·z̈ = u1·cos θ·cos φ − m·g
//! ψ̈ = u2,   θ̈ = u3,   φ̈ = u4
//! ```
//! Same 12 states (x, y, z, ẋ, ẏ, ż, ψ, θ, φ, ψ̇, θ̇, φ̇), same 4 inputs (u1 thrust in N; u2..u4 =
//! ψ̈, θ̈, φ̈ in rad/s²) and same [`QuadrotorParams`] as the thesis' model; at ψ = 0 the two agree.
//!
//! # Flat map
//! With a = p̈ + g·e_z the specific force the thrust must produce (m/s²), turned into the frame
//! that yaws with the vehicle, b = Rz(−ψ)·a:
//!
//! ```text
//! b_x = cos ψ·a_x + sin ψ·a_y,   b_y = −sin ψ·a_x + cos ψ·a_y,   b_z = a_z = z̈ + g
//! u1 = m·‖a‖ = m·‖b‖                                   thrust, N (chosen ≥ 0)
//! θ  = atan2(−b_x, √(b_y² + b_z²))                      pitch, rad, in (−π/2, π/2)
//! φ  = atan2(b_y, b_z)                                  roll, rad, in (−π, π]
//! ```
//! since Rx(−φ)·Ry(−θ)·e_z = (−sin θ, cos θ·sin φ, cos θ·cos φ) = b/‖b‖. At ψ = 0, b = (ẍ, ÿ, z̈ + g)
//! and the map is [`QuadrotorFlatSet`](crate::models::quadrotor_flat::QuadrotorFlatSet)'s.
//! θ and φ are written once, generic over the scalar; θ̇, θ̈ = u3, φ̇ and φ̈ = u4 come from
//! evaluating them with second-order time jets of the accelerations and of ψ
//! (`Dual2_64::new(ẍ, x⁽³⁾, x⁽⁴⁾)`, `Dual2_64::new(ψ, ψ̇, ψ̈)`), so the map needs the outputs up to
//! their 4th derivative (K = 5) and, unlike the thesis' map, its rates depend on ψ̇ and ψ̈.
//!
//! Singular, as the thesis' map, at zero thrust (free fall: a = 0) and where cos θ = 0 (b_y = b_z = 0:
//! thrust along the yawed body's x axis, φ undetermined); both are [`FlatError::Singular`].

use crate::error::FlatError;
use crate::flat::{FlatOutputSet, FlatPoint, Model, Scalar, finite};
use crate::jet::Jet;
use crate::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use crate::models::quadrotor_flat::{MIN_COS_PITCH, MIN_THRUST_FRACTION, atan2_smooth};
use nalgebra::SVector;
use num_dual::Dual2_64;

/// The quadrotor model with the full rotation world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ) in its
/// translation (see the [module docs](self)): 12 states and 4 inputs, as
/// [`Quadrotor`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuadrotorFull(pub QuadrotorParams);

impl QuadrotorFull {
    /// The thrust direction in the world frame, world_from_body·e_z (unit vector), for yaw ψ,
    /// pitch θ and roll φ (rad).
    pub fn thrust_direction<T: Scalar>(psi: T, theta: T, phi: T) -> [T; 3] {
        let (sp, cp) = (psi.sin(), psi.cos());
        // Rx(−φ)·Ry(−θ)·e_z, then Rz(ψ).
        let d = [
            -theta.sin(),
            theta.cos() * phi.sin(),
            theta.cos() * phi.cos(),
        ];
        [cp * d[0] - sp * d[1], sp * d[0] + cp * d[1], d[2]]
    }
}

impl Model<12, 4> for QuadrotorFull {
    fn state_names(&self) -> [&'static str; 12] {
        Quadrotor(self.0).state_names()
    }
    fn input_names(&self) -> [&'static str; 4] {
        Quadrotor(self.0).input_names()
    }
    fn state_units(&self) -> [&'static str; 12] {
        Quadrotor(self.0).state_units()
    }
    fn input_units(&self) -> [&'static str; 4] {
        Quadrotor(self.0).input_units()
    }
    fn f<T: Scalar>(&self, x: &[T; 12], u: &[T; 4]) -> [T; 12] {
        let QuadrotorParams {
            mass_kg: m,
            g_m_s2: g,
        } = self.0;
        let d = Self::thrust_direction(x[idx::PSI], x[idx::THETA], x[idx::PHI]);
        let a = u[0] / m;
        [
            x[idx::VX],
            x[idx::VY],
            x[idx::VZ],
            a * d[0],
            a * d[1],
            a * d[2] - g,
            x[idx::DPSI],
            x[idx::DTHETA],
            x[idx::DPHI],
            u[1],
            u[2],
            u[3],
        ]
    }
}

/// The flat-output set z = (x, y, z, ψ) of [`QuadrotorFull`]: state indices [0, 1, 2, 6].
///
/// Jet rows: x, y, z (m) and ψ (rad); columns: the value and the time derivatives 1 to 4
/// (m/s^k resp. rad/s^k), as for
/// [`QuadrotorFlatSet`](crate::models::quadrotor_flat::QuadrotorFlatSet), whose
/// [`jet_from_polynomials`](crate::models::quadrotor_flat::jet_from_polynomials) builds them. The
/// reverse map returns all 12 states and the 4 inputs in the model's order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuadrotorFullFlatSet(pub QuadrotorParams);

impl QuadrotorFullFlatSet {
    /// The specific force b = Rz(−ψ)·(ẍ, ÿ, z̈ + g) (m/s²) in the frame that yaws with the vehicle,
    /// from the accelerations ẍ, ÿ, z̈ (m/s²) and the yaw ψ (rad). Generic, so that its time
    /// derivatives follow from time jets.
    pub fn yawed_specific_force<T: Scalar>(&self, ddx: T, ddy: T, ddz: T, psi: T) -> [T; 3] {
        let (sp, cp) = (psi.sin(), psi.cos());
        [
            cp * ddx + sp * ddy,
            cp * ddy - sp * ddx,
            ddz + self.0.g_m_s2,
        ]
    }

    /// Pitch θ = atan2(−b_x, √(b_y² + b_z²)) (rad) from the yawed specific force `b` (m/s²).
    pub fn pitch<T: Scalar>(b: &[T; 3]) -> T {
        atan2_smooth(-b[0], (b[1] * b[1] + b[2] * b[2]).sqrt())
    }

    /// Roll φ = atan2(b_y, b_z) (rad) from the yawed specific force `b` (m/s²).
    pub fn roll<T: Scalar>(b: &[T; 3]) -> T {
        atan2_smooth(b[1], b[2])
    }
}

impl FlatOutputSet<12, 4, 5> for QuadrotorFullFlatSet {
    fn name(&self) -> &'static str {
        "alpha"
    }
    fn outputs(&self) -> &'static str {
        "(x, y, z, ψ)"
    }

    fn output_units(&self) -> [&'static str; 4] {
        ["m", "m", "m", "rad"]
    }

    fn h<T: Scalar>(&self, x: &[T; 12]) -> [T; 4] {
        [x[idx::X], x[idx::Y], x[idx::Z], x[idx::PSI]]
    }

    fn reverse(&self, jet: &Jet<4, 5>) -> Result<FlatPoint<12, 4>, FlatError> {
        let QuadrotorParams {
            mass_kg: m,
            g_m_s2: g,
        } = self.0;
        let b0 = self.yawed_specific_force(jet[(0, 2)], jet[(1, 2)], jet[(2, 2)], jet[(3, 0)]);
        let norm = (b0[0] * b0[0] + b0[1] * b0[1] + b0[2] * b0[2]).sqrt();
        let u1 = finite("u1", m * norm)?;
        if u1 < MIN_THRUST_FRACTION * m * g {
            return Err(FlatError::Singular {
                quantity: "thrust",
                value: u1,
            });
        }
        let cos_theta = m * b0[1].hypot(b0[2]) / u1;
        if cos_theta < MIN_COS_PITCH {
            return Err(FlatError::Singular {
                quantity: "cos theta",
                value: cos_theta,
            });
        }
        // Second-order time jets: value, 1st and 2nd time derivative.
        let acc = |row: usize| Dual2_64::new(jet[(row, 2)], jet[(row, 3)], jet[(row, 4)]);
        let psi = Dual2_64::new(jet[(3, 0)], jet[(3, 1)], jet[(3, 2)]);
        let b = self.yawed_specific_force(acc(0), acc(1), acc(2), psi);
        let theta = Self::pitch(&b);
        let phi = Self::roll(&b);
        let x = SVector::<f64, 12>::from([
            finite("x", jet[(0, 0)])?,
            finite("y", jet[(1, 0)])?,
            finite("z", jet[(2, 0)])?,
            finite("vx", jet[(0, 1)])?,
            finite("vy", jet[(1, 1)])?,
            finite("vz", jet[(2, 1)])?,
            finite("psi", jet[(3, 0)])?,
            finite("theta", theta.re)?,
            finite("phi", phi.re)?,
            finite("dpsi", jet[(3, 1)])?,
            finite("dtheta", theta.v1)?,
            finite("dphi", phi.v1)?,
        ]);
        let u = SVector::<f64, 4>::from([
            u1,
            finite("u2", jet[(3, 2)])?,
            finite("u3", theta.v2)?,
            finite("u4", phi.v2)?,
        ]);
        Ok(FlatPoint { x, u })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::quadrotor_flat::QuadrotorFlatSet;

    /// A jet with the given rows (value and four derivatives per output).
    fn jet(rows: [[f64; 5]; 4]) -> Jet<4, 5> {
        Jet::<4, 5>::from_fn(|i, k| rows[i][k])
    }

    #[test]
    fn at_zero_yaw_the_model_is_the_thesis_model() {
        let p = QuadrotorParams::default();
        let x = [
            0.1, -0.2, 1.0, 0.3, -0.4, 0.5, 0.0, 0.35, -0.6, 0.2, -0.1, 0.4,
        ];
        let u = [6.0, 0.3, -0.2, 0.1];
        let full: [f64; 12] = QuadrotorFull(p).f(&x, &u);
        let thesis: [f64; 12] = Quadrotor(p).f(&x, &u);
        for (a, b) in full.iter().zip(thesis) {
            assert!((a - b).abs() <= 1e-15 * b.abs(), "{full:?} vs {thesis:?}");
        }
    }

    #[test]
    fn thrust_direction_turns_with_the_yaw() {
        // A pure pitch θ tilts the thrust towards −x of the yawed frame: at ψ = π/2 that is −y.
        let d = QuadrotorFull::thrust_direction(std::f64::consts::FRAC_PI_2, 0.3, 0.0);
        assert!(d[0].abs() < 1e-16, "{d:?}");
        assert!((d[1] + 0.3f64.sin()).abs() < 1e-16, "{d:?}");
        assert!((d[2] - 0.3f64.cos()).abs() < 1e-16, "{d:?}");
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!((n - 1.0).abs() < 1e-15);
    }

    #[test]
    fn model_reproduces_the_jet_at_the_flat_point() {
        let q = QuadrotorFullFlatSet::default();
        let j = jet([
            [1.0, 0.2, 1.3, -0.7, 2.0],
            [-2.0, 0.1, -4.0, 0.3, -1.1],
            [3.0, -0.4, -2.5, 1.2, 0.5],
            [0.9, 0.05, -0.2, 0.1, 0.3],
        ]);
        let p = q.reverse(&j).expect("regular");
        let dx = QuadrotorFull(q.0).f(&p.x.into(), &p.u.into());
        for (k, row) in [(idx::VX, 0), (idx::VY, 1), (idx::VZ, 2)] {
            assert!(
                (dx[k] - j[(row, 2)]).abs() < 1e-14,
                "acc row {row}: {} vs {}",
                dx[k],
                j[(row, 2)]
            );
        }
        assert_eq!(dx[idx::DPSI], j[(3, 2)]);
        // The thesis map's attitude at the same jet does not give these accelerations at ψ = 0.9.
        let t = QuadrotorFlatSet(q.0).reverse(&j).expect("regular");
        let dt = QuadrotorFull(q.0).f(&t.x.into(), &t.u.into());
        assert!((dt[idx::VX] - j[(0, 2)]).abs() > 0.5, "{}", dt[idx::VX]);
    }

    #[test]
    fn free_fall_and_horizontal_thrust_are_singular_not_nan() {
        let q = QuadrotorFullFlatSet::default();
        let g = q.0.g_m_s2;
        let mut rows = [[0.0; 5]; 4];
        rows[2][2] = -g;
        rows[3] = [0.4, 0.2, 0.1, 0.0, 0.0];
        let e = q.reverse(&jet(rows));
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
        // Horizontal acceleration along the yawed x axis, z̈ = −g: cos θ = 0.
        let psi = 0.4f64;
        rows[0][2] = 3.0 * psi.cos();
        rows[1][2] = 3.0 * psi.sin();
        let e = q.reverse(&jet(rows));
        assert!(
            matches!(
                e,
                Err(FlatError::Singular {
                    quantity: "cos theta",
                    ..
                })
            ),
            "{e:?}"
        );
        rows[0][3] = f64::NAN;
        rows[2][2] = 0.0;
        let e = q.reverse(&jet(rows));
        assert!(matches!(e, Err(FlatError::NonFinite { .. })), "{e:?}");
    }
}
