//! The non-holonomic car (thesis Example 1.3, eq. 1.10) and its two flat-output sets.
//!
//! ```text
//! ẋ = v·cos θ,   ẏ = v·sin θ,   θ̇ = (v/l)·tan φ
//! ```
//! States (x, y, θ): the position of P, the middle of the rear axle, in m, and the heading θ from
//! the world x axis, rad (counter-clockwise positive, world frame x, y in the ground plane).
//! Inputs (v, φ): the speed of P along the heading, m/s (negative when reversing), and the angle
//! of the front wheels from the car's axis, rad, in (−π/2, π/2). l is the wheelbase.
//!
//! # z_α = (x, y) (thesis eq. 1.11–1.13)
//! ```text
//! θ = atan2(ẏ, ẋ) + k·π,   v = (−1)^k·√(ẋ² + ẏ²),   θ̇ = (ẋ·ÿ − ẏ·ẍ)/(ẋ² + ẏ²),
//! φ = atan(l·θ̇/v)
//! ```
//! The path alone does not say which way the car faces: k even is forward travel, k odd
//! reversing. [`reverse`](FlatOutputSet::reverse) takes k = 0 (forward, θ ∈ (−π, π]);
//! [`reverse_near`](FlatOutputSet::reverse_near) takes the k whose θ is nearest the guess's, so
//! θ stays continuous past ±π and a reversing car stays reversing. (The direction can change
//! only through v = 0, where the map is singular anyway.) θ̇ comes from evaluating θ with
//! first-order time jets `Dual64::new(ẋ, ẍ)`. The map needs the outputs up to their 2nd
//! derivative.
//!
//! # z_β = (y − x·tan θ, θ) (thesis eq. 2.30)
//! Derived here from eq. 1.10: with z1 = y − x·tan θ and z2 = θ,
//!
//! ```text
//! ż1 = ẏ − ẋ·tan θ − x·θ̇/cos²θ = v·sin θ − v·cos θ·tan θ − x·θ̇/cos²θ = −x·θ̇/cos²θ
//! x = −ż1·cos²z2 / ż2,   y = z1 + x·tan z2,   θ = z2,
//! v = ẋ / cos z2,        φ = atan(l·ż2/v)
//! ```
//! ẋ is the time derivative of the expression for x, by AD (first-order time jets of ż1, z2 and
//! ż2), so v needs z̈1 and z̈2: the map needs the outputs up to their 2nd derivative too.
//!
//! Both sets therefore use jets of K = 3 columns (value, 1st, 2nd derivative).
//!
//! # Singular points ([`FlatError::Singular`])
//! - α: the car at rest, v = 0 (ẋ = ẏ = 0): the heading is undetermined ("speed").
//! - β: cos θ = 0 (heading along ±y: z1 itself is undefined, "cos theta"); θ̇ = 0 (driving
//!   straight, φ = 0, or standing: x cannot be told from ż1 = 0, "yaw rate"); v = 0 ("speed").
//!   So z_β is only usable while the car turns: a straight reference (such as x(t) = y(t)) is
//!   singular for β everywhere.
//!
//! # Reference
//! [`CarPath`] plans the thesis' Figs. 1.3/1.4 manoeuvre to x = y = 5 m with a non-zero speed at
//! both ends (a rest-to-rest plan would stop the car, v = 0, where both maps are singular).

use crate::error::{DesignError, FlatError};
use crate::flat::{FlatOutputSet, FlatPoint, Model, Scalar, finite};
use crate::jet::Jet;
use crate::models::quadrotor_flat::atan2_smooth;
use crate::trajectory::Polynomial;
use nalgebra::SVector;
use num_dual::{Dual2_64, Dual64};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// State and input indices of the car model.
pub mod idx {
    /// x position of P, the middle of the rear axle, m.
    pub const X: usize = 0;
    /// y position of P, m.
    pub const Y: usize = 1;
    /// Heading θ from the world x axis, rad.
    pub const THETA: usize = 2;
    /// Input index of the speed v, m/s.
    pub const V: usize = 0;
    /// Input index of the steering angle φ, rad.
    pub const PHI: usize = 1;
}

/// |v| below this (m/s) is treated as zero: the car is at rest and the maps are singular.
pub const MIN_SPEED_M_S: f64 = 1e-6;

/// |cos θ| below this is treated as zero: z_β's first output is undefined there.
pub const MIN_COS_HEADING: f64 = 1e-6;

/// |θ̇| below this (rad/s) is treated as zero: z_β cannot give x back there.
pub const MIN_YAW_RATE_RAD_S: f64 = 1e-9;

/// Parameters of the car.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CarParams {
    /// Wheelbase l, the distance from the rear axle to the front axle, m. Default 2.5: a choice
    /// (the thesis gives no value; a passenger car's wheelbase is about 2.4–3 m, python-control's
    /// kinematic car example uses 3 m).
    pub wheelbase_m: f64,
}

impl Default for CarParams {
    fn default() -> Self {
        Self { wheelbase_m: 2.5 }
    }
}

/// The car model (eq. 1.10) as a [`Model`] with 3 states and 2 inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Car(pub CarParams);

impl Model<3, 2> for Car {
    fn state_names(&self) -> [&'static str; 3] {
        ["x", "y", "theta"]
    }
    fn input_names(&self) -> [&'static str; 2] {
        ["v", "phi"]
    }
    fn state_units(&self) -> [&'static str; 3] {
        ["m", "m", "rad"]
    }
    fn input_units(&self) -> [&'static str; 2] {
        ["m/s", "rad"]
    }
    fn f<T: Scalar>(&self, x: &[T; 3], u: &[T; 2]) -> [T; 3] {
        let v = u[idx::V];
        let th = x[idx::THETA];
        [
            v * th.cos(),
            v * th.sin(),
            v * u[idx::PHI].tan() / self.0.wheelbase_m,
        ]
    }
}

/// The flat-output set z_α = (x, y) of the car: jet rows x, y (m), columns the value, the 1st
/// (m/s) and the 2nd (m/s²) time derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CarAlphaSet(pub CarParams);

impl CarAlphaSet {
    /// The heading θ = atan2(ẏ, ẋ) (rad) of forward travel with velocity (ẋ, ẏ) (m/s). Generic,
    /// so that θ̇ follows from time jets of the velocity.
    pub fn heading<T: Scalar>(dx: T, dy: T) -> T {
        atan2_smooth(dy, dx)
    }

    /// The flat point on branch `k` (θ = atan2(ẏ, ẋ) + k·π, k odd: reversing).
    fn point(&self, jet: &Jet<2, 3>, k: f64) -> Result<FlatPoint<3, 2>, FlatError> {
        let speed = finite("v", jet[(0, 1)].hypot(jet[(1, 1)]))?;
        if speed < MIN_SPEED_M_S {
            return Err(FlatError::Singular {
                quantity: "speed",
                value: speed,
            });
        }
        let vel = |row: usize| Dual64::new(jet[(row, 1)], jet[(row, 2)]);
        let theta = Self::heading(vel(0), vel(1));
        let v = if (k.rem_euclid(2.0)) == 0.0 {
            speed
        } else {
            -speed
        };
        let phi = (self.0.wheelbase_m * theta.eps / v).atan();
        Ok(FlatPoint {
            x: SVector::from([
                finite("x", jet[(0, 0)])?,
                finite("y", jet[(1, 0)])?,
                finite("theta", theta.re + k * PI)?,
            ]),
            u: SVector::from([v, finite("phi", phi)?]),
        })
    }
}

impl FlatOutputSet<3, 2, 3> for CarAlphaSet {
    fn name(&self) -> &'static str {
        "alpha"
    }
    fn outputs(&self) -> &'static str {
        "(x, y)"
    }

    fn output_units(&self) -> [&'static str; 2] {
        ["m", "m"]
    }

    fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
        [x[idx::X], x[idx::Y]]
    }

    /// Forward travel: v > 0, θ ∈ (−π, π].
    fn reverse(&self, jet: &Jet<2, 3>) -> Result<FlatPoint<3, 2>, FlatError> {
        self.point(jet, 0.0)
    }

    /// The branch θ = atan2(ẏ, ẋ) + k·π nearest the guess's heading (k odd: reversing, v < 0).
    fn reverse_near(
        &self,
        jet: &Jet<2, 3>,
        guess: &FlatPoint<3, 2>,
    ) -> Result<FlatPoint<3, 2>, FlatError> {
        let forward = jet[(1, 1)].atan2(jet[(0, 1)]);
        let k = ((guess.x[idx::THETA] - forward) / PI).round();
        if !k.is_finite() {
            return self.point(jet, 0.0);
        }
        self.point(jet, k)
    }
}

/// The flat-output set z_β = (y − x·tan θ, θ) of the car (thesis eq. 2.30): jet rows z1 (m) and
/// z2 (rad), columns the value and the 1st and 2nd time derivative (m/s^k resp. rad/s^k).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CarBetaSet(pub CarParams);

impl CarBetaSet {
    /// x = −ż1·cos²z2/ż2 (m), from ż1 (m/s), z2 (rad) and ż2 (rad/s). Generic, so that ẋ follows
    /// from time jets of the arguments.
    pub fn position_x<T: Scalar>(dz1: T, z2: T, dz2: T) -> T {
        let c = z2.cos();
        -dz1 * c * c / dz2
    }
}

impl FlatOutputSet<3, 2, 3> for CarBetaSet {
    fn name(&self) -> &'static str {
        "beta"
    }
    fn outputs(&self) -> &'static str {
        "(y − x·tan θ, θ)"
    }

    fn output_units(&self) -> [&'static str; 2] {
        ["m", "rad"]
    }

    fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
        [x[idx::Y] - x[idx::X] * x[idx::THETA].tan(), x[idx::THETA]]
    }

    fn reverse(&self, jet: &Jet<2, 3>) -> Result<FlatPoint<3, 2>, FlatError> {
        let (z1, z2, dz2) = (jet[(0, 0)], finite("theta", jet[(1, 0)])?, jet[(1, 1)]);
        let cos = z2.cos();
        if cos.abs() < MIN_COS_HEADING {
            return Err(FlatError::Singular {
                quantity: "cos theta",
                value: cos,
            });
        }
        if dz2.abs() < MIN_YAW_RATE_RAD_S {
            return Err(FlatError::Singular {
                quantity: "yaw rate",
                value: dz2,
            });
        }
        // First-order time jets: value and time derivative.
        let x = Self::position_x(
            Dual64::new(jet[(0, 1)], jet[(0, 2)]),
            Dual64::new(z2, dz2),
            Dual64::new(dz2, jet[(1, 2)]),
        );
        let v = finite("v", x.eps / cos)?;
        if v.abs() < MIN_SPEED_M_S {
            return Err(FlatError::Singular {
                quantity: "speed",
                value: v,
            });
        }
        let phi = (self.0.wheelbase_m * dz2 / v).atan();
        Ok(FlatPoint {
            x: SVector::from([finite("x", x.re)?, finite("y", z1 + x.re * z2.tan())?, z2]),
            u: SVector::from([v, finite("phi", phi)?]),
        })
    }
}

/// One end of a planned car manoeuvre: pose, speed and steering, with no tangential
/// acceleration (v̇ = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarBoundary {
    /// x of P, m.
    pub x_m: f64,
    /// y of P, m.
    pub y_m: f64,
    /// Heading θ, rad.
    pub heading_rad: f64,
    /// Speed v, m/s; not zero (the maps are singular at rest), negative when reversing.
    pub speed_m_s: f64,
    /// Steering angle φ, rad, in (−π/2, π/2); not zero if z_β is to be regular there.
    pub steering_rad: f64,
}

impl CarBoundary {
    /// Yaw rate θ̇ = v·tan φ / l, rad/s.
    fn yaw_rate(&self, p: &CarParams) -> f64 {
        self.speed_m_s * self.steering_rad.tan() / p.wheelbase_m
    }

    /// (x, y) and their time derivatives 0..=3 at `tau` seconds from this boundary (negative:
    /// before it), driving with this boundary's speed and steering held (a circle, or a line at
    /// zero steering): the motion that joins a plan at this end without a jump in acceleration.
    fn held_motion(&self, p: &CarParams, tau: f64) -> [[f64; 4]; 2] {
        let (v, w) = (self.speed_m_s, self.yaw_rate(p));
        let half = 0.5 * w * tau;
        // ∫₀^τ (cos, sin)(θ0 + w·s) ds = τ·sinc(w·τ/2)·(cos, sin)(θ0 + w·τ/2).
        let sinc = if half.abs() < 1e-6 {
            1.0 - half * half / 6.0
        } else {
            half.sin() / half
        };
        let (sm, cm) = (self.heading_rad + half).sin_cos();
        let (s, c) = (self.heading_rad + w * tau).sin_cos();
        [
            [
                self.x_m + v * tau * sinc * cm,
                v * c,
                -v * w * s,
                -v * w * w * c,
            ],
            [
                self.y_m + v * tau * sinc * sm,
                v * s,
                v * w * c,
                -v * w * w * s,
            ],
        ]
    }
}

/// A planned car manoeuvre: one quintic polynomial per position coordinate between two
/// [`CarBoundary`]s (position, velocity and acceleration matched at both ends), and before the
/// start and after the end the motion with the boundary's speed and steering held, so that the
/// reference never stops (both maps are singular at v = 0) and its acceleration is continuous
/// (so are the inputs v and φ; their rates jump at the two junctions).
///
/// z_α is regular along the whole reference as long as the plan's speed does not pass through
/// zero; z_β in addition needs θ̇ ≠ 0 and cos θ ≠ 0, so on a held circle it becomes singular
/// when the heading reaches ±π/2.
#[derive(Debug, Clone, PartialEq)]
pub struct CarPath {
    params: CarParams,
    start: CarBoundary,
    end: CarBoundary,
    polys: [Polynomial; 2],
}

impl CarPath {
    /// Plans from `start` at `t0_s` to `end` at `t0_s + duration_s` (s). Both speeds must be
    /// non-zero and of one sign (the car cannot change direction without stopping).
    pub fn plan(
        params: CarParams,
        t0_s: f64,
        duration_s: f64,
        start: CarBoundary,
        end: CarBoundary,
    ) -> Result<Self, DesignError> {
        for b in [&start, &end] {
            if b.speed_m_s.is_nan() || b.speed_m_s.abs() < MIN_SPEED_M_S {
                return Err(DesignError::InvalidParameter {
                    name: "boundary speed",
                    value: b.speed_m_s,
                    why: "must not be zero: the flat maps are singular at rest",
                });
            }
            if b.steering_rad.is_nan() || b.steering_rad.abs() >= PI / 2.0 {
                return Err(DesignError::InvalidParameter {
                    name: "boundary steering",
                    value: b.steering_rad,
                    why: "must be in (−π/2, π/2)",
                });
            }
        }
        if start.speed_m_s.signum() != end.speed_m_s.signum() {
            return Err(DesignError::InvalidParameter {
                name: "end speed",
                value: end.speed_m_s,
                why: "must have the start speed's sign: changing direction needs a stop",
            });
        }
        let (a, b) = (
            start.held_motion(&params, 0.0),
            end.held_motion(&params, 0.0),
        );
        let poly = |i: usize| Polynomial::plan(t0_s, duration_s, &a[i][..3], &b[i][..3]);
        Ok(Self {
            params,
            start,
            end,
            polys: [poly(0)?, poly(1)?],
        })
    }

    /// The thesis' Figs. 1.3/1.4 manoeuvre, with speed at both ends: from (0, 0) at t = 0 to
    /// x = y = 5 m. The thesis plans a polynomial per coordinate to 5 m and does not print its
    /// boundary conditions; here (a choice) the end data are those of the circular arc through
    /// both points whose heading turns from π/8 to 3π/8 (symmetric about the 45° chord, radius
    /// R = 5√2 / (2·sin(π/8)) ≈ 9.24 m), driven at 1 m/s, so the steering is atan(l/R) at both
    /// ends, the duration is the arc length R·π/4 / (1 m/s) ≈ 7.26 s, and the quintic in between
    /// stays close to the arc: θ̇ > 0 and |θ| < π/2 throughout, so both sets are regular.
    pub fn thesis(params: CarParams) -> Result<Self, DesignError> {
        const TARGET_M: f64 = 5.0;
        const SPEED_M_S: f64 = 1.0;
        let turn = PI / 4.0;
        let chord = TARGET_M * std::f64::consts::SQRT_2;
        let radius = chord / (2.0 * (turn / 2.0).sin());
        let steering = (params.wheelbase_m / radius).atan();
        let at = |x_m, heading_rad| CarBoundary {
            x_m,
            y_m: x_m,
            heading_rad,
            speed_m_s: SPEED_M_S,
            steering_rad: steering,
        };
        let duration = radius * turn / SPEED_M_S;
        Self::plan(
            params,
            0.0,
            duration,
            at(0.0, PI / 8.0),
            at(TARGET_M, 3.0 * PI / 8.0),
        )
    }

    /// Start time, s.
    pub fn t0_s(&self) -> f64 {
        self.polys[0].t0_s
    }

    /// End time of the planned part, s.
    pub fn t_end_s(&self) -> f64 {
        self.polys[0].t0_s + self.polys[0].duration_s
    }

    /// (x, y) and their time derivatives 0..=3 at `t` (s): rows x, y; column k in m/s^k.
    pub fn position_jet(&self, t: f64) -> [[f64; 4]; 2] {
        if t < self.t0_s() {
            self.start.held_motion(&self.params, t - self.t0_s())
        } else if t > self.t_end_s() {
            self.end.held_motion(&self.params, t - self.t_end_s())
        } else {
            std::array::from_fn(|i| std::array::from_fn(|k| self.polys[i].eval(t, k)))
        }
    }

    /// The jet of z_α = (x, y) at `t` (s), for [`CarAlphaSet`].
    pub fn alpha_jet(&self, t: f64) -> Jet<2, 3> {
        let p = self.position_jet(t);
        Jet::<2, 3>::from_fn(|i, k| p[i][k])
    }

    /// The jet of z_β = (y − x·tan θ, θ) at `t` (s), for [`CarBetaSet`]: z_β = h_β(x, y, θ) with
    /// θ the heading of the path (reversed when the plan's speed is negative), evaluated with
    /// second-order time jets (`Dual2_64::new(x, ẋ, ẍ)`, θ from `Dual2_64::new(ẋ, ẍ, x⁽³⁾)`).
    /// θ is atan2's, in (−π, π] (plus π when reversing): a path whose heading passes ±π needs the
    /// multiple of 2π the run uses added to z2 (z1 does not change).
    pub fn beta_jet(&self, t: f64) -> Jet<2, 3> {
        let p = self.position_jet(t);
        let d = |i: usize, k: usize| Dual2_64::new(p[i][k], p[i][k + 1], p[i][k + 2]);
        let mut theta = CarAlphaSet::heading(d(0, 1), d(1, 1));
        if self.start.speed_m_s < 0.0 {
            theta += PI;
        }
        let z = CarBetaSet(self.params).h(&[d(0, 0), d(1, 0), theta]);
        Jet::<2, 3>::from_fn(|i, k| [z[i].re, z[i].v1, z[i].v2][k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jet(rows: [[f64; 3]; 2]) -> Jet<2, 3> {
        Jet::<2, 3>::from_fn(|i, k| rows[i][k])
    }

    #[test]
    fn alpha_map_gives_back_the_jet_through_the_model() {
        // ẋ = f(x, u) at the flat point must give the jet's velocity; θ̇ = v·tan φ / l must be
        // the derivative of atan2(ẏ, ẋ).
        let a = CarAlphaSet::default();
        let j = jet([[1.0, 0.8, -0.3], [2.0, -0.5, 0.4]]);
        for p in [
            a.reverse(&j).expect("regular"),
            a.reverse_near(
                &j,
                &FlatPoint {
                    x: SVector::from([0.0, 0.0, 2.6]),
                    u: SVector::zeros(),
                },
            )
            .expect("regular"),
        ] {
            let dx = Car(a.0).f(&p.x.into(), &p.u.into());
            assert!(
                (dx[0] - 0.8).abs() < 1e-15 && (dx[1] + 0.5).abs() < 1e-15,
                "{dx:?}"
            );
            let want = (0.8 * 0.4 - (-0.5) * (-0.3)) / (0.8f64 * 0.8 + 0.5 * 0.5);
            assert!((dx[2] - want).abs() < 1e-15, "{} vs {want}", dx[2]);
        }
    }

    #[test]
    fn reverse_near_keeps_the_direction_of_travel_and_unwraps_the_heading() {
        let a = CarAlphaSet::default();
        // Moving along −x: forward heading π, v > 0.
        let j = jet([[0.0, -1.0, 0.0], [0.0, -1e-3, 0.0]]);
        let fwd = a.reverse(&j).expect("regular");
        assert!(fwd.u[idx::V] > 0.0 && fwd.x[idx::THETA] < -3.0, "{fwd:?}");
        // Last tick's heading just below +π: stay continuous (θ ≈ π + 0.001, not −π + 0.001).
        let guess = FlatPoint {
            x: SVector::from([0.0, 0.0, 3.1]),
            u: SVector::from([1.0, 0.0]),
        };
        let near = a.reverse_near(&j, &guess).expect("regular");
        assert!((near.x[idx::THETA] - (fwd.x[idx::THETA] + 2.0 * PI)).abs() < 1e-15);
        assert_eq!(near.u, fwd.u);
        // Last tick's heading along +x while moving along −x: reversing, v < 0, φ flips sign.
        let guess = FlatPoint {
            x: SVector::from([0.0, 0.0, 0.1]),
            u: SVector::from([-1.0, 0.0]),
        };
        let j = jet([[0.0, -1.0, 0.0], [0.0, 0.0, 0.2]]);
        let back = a.reverse_near(&j, &guess).expect("regular");
        let fwd = a.reverse(&j).expect("regular");
        assert!(back.x[idx::THETA].abs() < 1e-15, "{back:?}");
        assert_eq!(back.u[idx::V], -1.0);
        assert_eq!(back.u[idx::PHI], -fwd.u[idx::PHI]);
        let dx = Car(a.0).f(&back.x.into(), &back.u.into());
        assert!((dx[0] + 1.0).abs() < 1e-15 && dx[1].abs() < 1e-15, "{dx:?}");
    }

    #[test]
    fn at_rest_and_on_beta_singular_sets_errors_are_typed() {
        let (a, b) = (CarAlphaSet::default(), CarBetaSet::default());
        let e = a.reverse(&jet([[1.0, 0.0, 0.3], [2.0, 0.0, -0.1]]));
        assert!(
            matches!(
                e,
                Err(FlatError::Singular {
                    quantity: "speed",
                    ..
                })
            ),
            "{e:?}"
        );
        // β: straight driving (ż2 = 0), heading along y (cos θ = 0), and ẋ = 0 with ż2 ≠ 0:
        // at z2 = 0, ẋ = −z̈1 + ż1·z̈2 = 0 here.
        let cases = [
            (jet([[1.0, 0.5, 0.1], [0.3, 0.0, 0.0]]), "yaw rate"),
            (jet([[1.0, 0.5, 0.1], [PI / 2.0, 0.2, 0.0]]), "cos theta"),
            (jet([[1.0, -2.0, 0.0], [0.0, 1.0, 0.0]]), "speed"),
        ];
        for (j, q) in cases {
            let e = b.reverse(&j);
            assert!(
                matches!(e, Err(FlatError::Singular { quantity, .. }) if quantity == q),
                "{q}: {e:?}"
            );
        }
        let e = b.reverse(&jet([[1.0, f64::NAN, 0.1], [0.3, 0.2, 0.0]]));
        assert!(matches!(e, Err(FlatError::NonFinite { .. })), "{e:?}");
        let e = a.reverse(&jet([[1.0, 1.0, f64::INFINITY], [0.0, 0.0, 0.0]]));
        assert!(matches!(e, Err(FlatError::NonFinite { .. })), "{e:?}");
    }

    #[test]
    fn planning_rejects_a_stop_or_a_change_of_direction() {
        let p = CarParams::default();
        let b = |speed_m_s| CarBoundary {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
            speed_m_s,
            steering_rad: 0.1,
        };
        for (s, e) in [(0.0, 1.0), (1.0, -1.0), (f64::NAN, 1.0)] {
            let r = CarPath::plan(p, 0.0, 5.0, b(s), b(e));
            assert!(
                matches!(r, Err(DesignError::InvalidParameter { .. })),
                "{s} → {e}: {r:?}"
            );
        }
    }

    #[test]
    fn held_motion_is_the_model_with_held_inputs() {
        // The extension before/after a plan is the car driving with (v, φ) held: its velocity
        // is f(x, u) and its position the integral, also at zero steering (a line).
        let p = CarParams::default();
        for steering_rad in [0.3, 0.0, -0.2] {
            let b = CarBoundary {
                x_m: 1.0,
                y_m: -2.0,
                heading_rad: 0.7,
                speed_m_s: 1.5,
                steering_rad,
            };
            let w = b.yaw_rate(&p);
            for tau in [-2.0, -0.5, 0.0, 1e-7, 3.0] {
                let m = b.held_motion(&p, tau);
                let theta = b.heading_rad + w * tau;
                let dx = Car(p).f(&[m[0][0], m[1][0], theta], &[1.5, steering_rad]);
                assert!((m[0][1] - dx[0]).abs() < 1e-15 && (m[1][1] - dx[1]).abs() < 1e-15);
                // Position by the closed form of ∫ v·(cos, sin)(θ0 + w·s) ds.
                let (x, y) = if w == 0.0 {
                    (
                        1.0 + 1.5 * tau * 0.7f64.cos(),
                        -2.0 + 1.5 * tau * 0.7f64.sin(),
                    )
                } else {
                    (
                        1.0 + 1.5 / w * (theta.sin() - 0.7f64.sin()),
                        -2.0 - 1.5 / w * (theta.cos() - 0.7f64.cos()),
                    )
                };
                assert!(
                    (m[0][0] - x).abs() < 1e-9 && (m[1][0] - y).abs() < 1e-9,
                    "φ {steering_rad}, τ {tau}: {m:?} vs ({x}, {y})"
                );
            }
        }
    }
}
