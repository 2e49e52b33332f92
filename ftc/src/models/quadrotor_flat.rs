//! The quadrotor's flat-output set z_α = (x, y, z, ψ) and its reverse map.
//!
//! From the model (thesis eq. 3.29, z up)
//!
//! ```text
//! m·ẍ = −u1·sin θ,   m·ÿ = u1·cos θ·sin φ,   m·(z̈ + g) = u1·cos θ·cos φ,
//! ψ̈ = u2,   θ̈ = u3,   φ̈ = u4
//! ```
//!
//! squaring and adding the three translational equations, and dividing them, gives (derived here
//! from eq. 3.29; the printed eq. 3.30–3.31 are not used)
//!
//! ```text
//! u1 = m·√(ẍ² + ÿ² + (z̈ + g)²)                       thrust, N (chosen ≥ 0)
//! θ  = atan2(−ẍ, √(ÿ² + (z̈ + g)²))  = asin(−m·ẍ/u1)   pitch, rad, in (−π/2, π/2)
//! φ  = atan2(ÿ, z̈ + g)                                roll, rad, in (−π, π]
//! ```
//!
//! θ and φ are written once, generic over the scalar ([`QuadrotorFlatSet::pitch`],
//! [`QuadrotorFlatSet::roll`]); θ̇, θ̈ = u3, φ̇ and φ̈ = u4 come from evaluating them with
//! second-order time jets (`Dual2_64::new(ẍ, x⁽³⁾, x⁽⁴⁾)`), so the reverse map needs the flat
//! outputs up to their 4th derivative. u2 = ψ̈ is read from the jet.
//!
//! The map is singular at zero thrust (free fall, ẍ = ÿ = 0 and z̈ = −g: the attitude is then
//! undetermined) and where cos θ = 0 (thrust horizontal along x, ÿ = 0 and z̈ = −g with ẍ ≠ 0:
//! φ is undetermined). Both are reported as [`FlatError::Singular`]; near them the angular rates
//! and accelerations grow like 1/u1 resp. 1/cos θ.

use crate::error::FlatError;
use crate::flat::{FlatOutputSet, FlatPoint, Scalar, finite};
use crate::jet::Jet;
use crate::models::quadrotor::{QuadrotorParams, idx};
use crate::trajectory::Polynomial;
use nalgebra::SVector;
use num_dual::Dual2_64;

/// Thrust below this fraction of the weight m·g is treated as zero (free fall): the map is
/// singular there.
pub const MIN_THRUST_FRACTION: f64 = 1e-6;

/// |cos θ| below this is treated as zero: the roll angle is undetermined there.
pub const MIN_COS_PITCH: f64 = 1e-6;

/// The flat-output set z = (x, y, z, ψ) of the quadrotor: state indices [0, 1, 2, 6].
///
/// Jet rows: x, y, z (m) and ψ (rad); columns: the value and the time derivatives 1 to 4
/// (m/s^k resp. rad/s^k). The reverse map returns all 12 states and the 4 inputs in the order of
/// [`Quadrotor`](crate::models::quadrotor::Quadrotor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuadrotorFlatSet(pub QuadrotorParams);

/// atan2(y, x), written so that its derivatives (by AD) stay finite everywhere except at the
/// origin: atan(y/x) where |x| ≥ |y|, −atan(x/y) elsewhere, shifted to atan2's branch. Both have
/// the derivative (x·ẏ − y·ẋ)/(x² + y²). (`DualNum::atan2` divides by x, which fails at x = 0.)
/// Shared with the other models' flat maps.
pub(crate) fn atan2_smooth<T: Scalar>(y: T, x: T) -> T {
    let (yr, xr) = (y.re(), x.re());
    let branch = if xr.abs() >= yr.abs() {
        (y / x).atan()
    } else {
        -(x / y).atan()
    };
    branch + (yr.atan2(xr) - branch.re())
}

impl QuadrotorFlatSet {
    /// Pitch θ (rad) that points the thrust along the required acceleration:
    /// θ = atan2(−ẍ, √(ÿ² + (z̈ + g)²)), from the accelerations ẍ, ÿ, z̈ (m/s²). Generic, so that
    /// its time derivatives follow from time jets of the accelerations.
    pub fn pitch<T: Scalar>(&self, ddx: T, ddy: T, ddz: T) -> T {
        let c = ddz + self.0.g_m_s2;
        atan2_smooth(-ddx, (ddy * ddy + c * c).sqrt())
    }

    /// Roll φ (rad): φ = atan2(ÿ, z̈ + g), from the accelerations ÿ, z̈ (m/s²). Generic, so that
    /// its time derivatives follow from time jets of the accelerations.
    pub fn roll<T: Scalar>(&self, ddy: T, ddz: T) -> T {
        atan2_smooth(ddy, ddz + self.0.g_m_s2)
    }

    /// Total thrust u1 = m·√(ẍ² + ÿ² + (z̈ + g)²), N, from the accelerations (m/s²).
    pub fn thrust<T: Scalar>(&self, ddx: T, ddy: T, ddz: T) -> T {
        let c = ddz + self.0.g_m_s2;
        (ddx * ddx + ddy * ddy + c * c).sqrt() * self.0.mass_kg
    }
}

/// The jet of the flat outputs (x, y, z, ψ) at time `t` (s) from one polynomial per output, in
/// jet row order: column k holds the k-th time derivative (m/s^k resp. rad/s^k), k = 0..=4.
pub fn jet_from_polynomials(polys: &[Polynomial; 4], t: f64) -> Jet<4, 5> {
    Jet::<4, 5>::from_fn(|i, k| polys[i].eval(t, k))
}

impl FlatOutputSet<12, 4, 5> for QuadrotorFlatSet {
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
        let u1 = finite("u1", self.thrust(jet[(0, 2)], jet[(1, 2)], jet[(2, 2)]))?;
        if u1 < MIN_THRUST_FRACTION * m * g {
            return Err(FlatError::Singular {
                quantity: "thrust",
                value: u1,
            });
        }
        let cos_theta = m * jet[(1, 2)].hypot(jet[(2, 2)] + g) / u1;
        if cos_theta < MIN_COS_PITCH {
            return Err(FlatError::Singular {
                quantity: "cos theta",
                value: cos_theta,
            });
        }
        // Second-order time jets of the accelerations: value, 1st and 2nd time derivative.
        let acc = |row: usize| Dual2_64::new(jet[(row, 2)], jet[(row, 3)], jet[(row, 4)]);
        let (ddx, ddy, ddz) = (acc(0), acc(1), acc(2));
        let theta = self.pitch(ddx, ddy, ddz);
        let phi = self.roll(ddy, ddz);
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
    use crate::flat::Model;
    use crate::models::quadrotor::Quadrotor;
    use num_dual::Dual64;

    fn set() -> QuadrotorFlatSet {
        QuadrotorFlatSet(QuadrotorParams::default())
    }

    /// A jet whose accelerations are (ẍ, ÿ, z̈), everything else zero but the position.
    fn jet_acc(ddx: f64, ddy: f64, ddz: f64) -> Jet<4, 5> {
        let mut j = Jet::<4, 5>::zeros();
        j[(0, 0)] = 1.0;
        j[(1, 0)] = -2.0;
        j[(2, 0)] = 3.0;
        j[(0, 2)] = ddx;
        j[(1, 2)] = ddy;
        j[(2, 2)] = ddz;
        j
    }

    #[test]
    fn hover_thrust_is_weight_and_attitude_level() {
        let q = set();
        let mut j = Jet::<4, 5>::zeros();
        j[(2, 0)] = 1.5;
        j[(3, 0)] = 0.7;
        let p = q.reverse(&j).expect("hover is regular");
        let (m, g) = (q.0.mass_kg, q.0.g_m_s2);
        assert!((p.u[0] - m * g).abs() < 1e-15 * m * g, "u1 = {}", p.u[0]);
        assert_eq!(p.x[idx::Z], 1.5);
        assert_eq!(p.x[idx::PSI], 0.7);
        for i in [idx::THETA, idx::PHI, idx::DTHETA, idx::DPHI] {
            assert_eq!(p.x[i], 0.0, "state {i}");
        }
        assert_eq!(
            p.u.fixed_rows::<3>(1).abs().max(),
            0.0,
            "u2..u4 = {:?}",
            p.u
        );
    }

    #[test]
    fn model_reproduces_the_jet_at_the_flat_point() {
        // ẋ = f(x, u) at the flat point must give back the jet's accelerations and u2..u4.
        let q = set();
        let model = Quadrotor(q.0);
        let mut j = jet_acc(1.3, -4.0, -2.5);
        j.set_row(
            0,
            &nalgebra::RowSVector::<f64, 5>::from([1.0, 0.2, 1.3, -0.7, 2.0]),
        );
        j.set_row(
            1,
            &nalgebra::RowSVector::<f64, 5>::from([-2.0, 0.1, -4.0, 0.3, -1.1]),
        );
        j.set_row(
            2,
            &nalgebra::RowSVector::<f64, 5>::from([3.0, -0.4, -2.5, 1.2, 0.5]),
        );
        j.set_row(
            3,
            &nalgebra::RowSVector::<f64, 5>::from([0.3, 0.05, -0.2, 0.0, 0.0]),
        );
        let p = q.reverse(&j).expect("regular");
        let dx = model.f(&p.x.into(), &p.u.into());
        for (k, row) in [(idx::VX, 0), (idx::VY, 1), (idx::VZ, 2)] {
            assert!(
                (dx[k] - j[(row, 2)]).abs() < 1e-14,
                "acc row {row}: {} vs {}",
                dx[k],
                j[(row, 2)]
            );
        }
        assert_eq!(dx[idx::DPSI], j[(3, 2)]);
        assert!(p.u[0] > 0.0);
    }

    #[test]
    fn free_fall_is_singular_not_nan() {
        let q = set();
        let g = q.0.g_m_s2;
        let e = q.reverse(&jet_acc(0.0, 0.0, -g));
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
        // Also with non-zero jerk and snap: still an error.
        let mut j = jet_acc(0.0, 0.0, -g);
        j[(0, 3)] = 1.0;
        j[(1, 4)] = -2.0;
        let e = q.reverse(&j);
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
        // Thrust horizontal along x: cos θ = 0, roll undetermined.
        let e = q.reverse(&jet_acc(3.0, 0.0, -g));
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
        // Non-finite input: an error, not NaN.
        let e = q.reverse(&jet_acc(f64::NAN, 0.0, 0.0));
        assert!(matches!(e, Err(FlatError::NonFinite { .. })), "{e:?}");
        let mut j = jet_acc(0.1, 0.0, 0.0);
        j[(0, 4)] = f64::INFINITY;
        let e = q.reverse(&j);
        assert!(matches!(e, Err(FlatError::NonFinite { .. })), "{e:?}");
    }

    #[test]
    fn signs_follow_the_model() {
        let q = set();
        let p = q.reverse(&jet_acc(1.0, 0.0, 0.0)).expect("ok");
        assert!(p.x[idx::THETA] < 0.0 && p.x[idx::PHI] == 0.0, "{:?}", p.x);
        let n = q.reverse(&jet_acc(-1.0, 0.0, 0.0)).expect("ok");
        assert_eq!(n.x[idx::THETA], -p.x[idx::THETA]);
        assert_eq!(n.u[0], p.u[0]);
        let p = q.reverse(&jet_acc(0.0, 1.0, 0.0)).expect("ok");
        assert!(p.x[idx::PHI] > 0.0 && p.x[idx::THETA] == 0.0, "{:?}", p.x);
        let n = q.reverse(&jet_acc(0.0, -1.0, 0.0)).expect("ok");
        assert_eq!(n.x[idx::PHI], -p.x[idx::PHI]);
        // Accelerating down faster than g: the vehicle flies upside down (|φ| > π/2).
        let p = q.reverse(&jet_acc(0.0, 0.5, -15.0)).expect("ok");
        assert!(p.x[idx::PHI] > std::f64::consts::FRAC_PI_2, "{:?}", p.x);
        // Pitch is asin(−m·ẍ/u1).
        let p = q.reverse(&jet_acc(2.0, -3.0, 1.0)).expect("ok");
        let asin = (-q.0.mass_kg * 2.0 / p.u[0]).asin();
        assert!((p.x[idx::THETA] - asin).abs() < 1e-15);
    }

    #[test]
    fn smooth_atan2_matches_atan2_and_its_derivative_in_every_quadrant() {
        for k in 0..32 {
            let a = k as f64 * std::f64::consts::TAU / 32.0 + 0.01;
            let (y, x) = (2.0 * a.sin(), 2.0 * a.cos());
            let (dy, dx) = (0.3, -0.7);
            let r = atan2_smooth(Dual64::new(y, dy), Dual64::new(x, dx));
            assert!((r.re - y.atan2(x)).abs() < 1e-15, "angle {a}");
            let d = (x * dy - y * dx) / (x * x + y * y);
            assert!((r.eps - d).abs() < 1e-15, "angle {a}: {} vs {d}", r.eps);
        }
        // Exactly on the axes, where DualNum::atan2 would divide by zero.
        let r = atan2_smooth(Dual64::new(1.0, 0.0), Dual64::new(0.0, 1.0));
        assert_eq!(r.re, std::f64::consts::FRAC_PI_2);
        assert!((r.eps + 1.0).abs() < 1e-15);
    }

    /// Jet at time t of outputs given as Taylor polynomials Σ c_k·t^k/k! (k = 0..=6).
    fn taylor_jet(c: &[[f64; 7]; 4], t: f64) -> Jet<4, 5> {
        Jet::<4, 5>::from_fn(|i, d| {
            let mut acc = 0.0;
            let mut fact = 1.0;
            for (n, &ck) in c[i].iter().enumerate().skip(d) {
                if n > d {
                    fact *= (n - d) as f64;
                }
                acc += ck * t.powi((n - d) as i32) / fact;
            }
            acc
        })
    }

    #[test]
    fn ad_rates_match_finite_differences_through_large_angles() {
        // z̈ + g passes through zero (φ through π/2) while ẍ is large.
        let q = set();
        let g = q.0.g_m_s2;
        let c = [
            [0.0, 0.0, 4.0, -3.0, 2.0, 1.0, -0.5],
            [0.0, 0.0, 2.0, 1.0, -1.0, 0.5, 0.2],
            [0.0, 0.0, -g + 1.0, -2.0, 0.5, -0.3, 0.1],
            [0.0, 0.1, 0.2, 0.0, 0.0, 0.0, 0.0],
        ];
        let h = 1e-5;
        let mut crossed = false;
        for k in 0..=20 {
            let t = k as f64 * 0.05;
            let p = q.reverse(&taylor_jet(&c, t)).expect("regular");
            let pp = q.reverse(&taylor_jet(&c, t + h)).expect("regular");
            let pm = q.reverse(&taylor_jet(&c, t - h)).expect("regular");
            crossed |= p.x[idx::PHI] > std::f64::consts::FRAC_PI_2;
            for (a, da, dda) in [(idx::THETA, idx::DTHETA, 2), (idx::PHI, idx::DPHI, 3)] {
                let fd1 = (pp.x[a] - pm.x[a]) / (2.0 * h);
                let fd2 = (pp.x[da] - pm.x[da]) / (2.0 * h);
                assert!(
                    (fd1 - p.x[da]).abs() < 1e-7 * (1.0 + p.x[da].abs()),
                    "t {t}: {fd1} vs {}",
                    p.x[da]
                );
                assert!(
                    (fd2 - p.u[dda]).abs() < 1e-6 * (1.0 + p.u[dda].abs()),
                    "t {t}: {fd2} vs {}",
                    p.u[dda]
                );
            }
        }
        assert!(crossed, "the test should take φ past π/2");
    }
}
