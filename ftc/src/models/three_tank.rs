//! The three-tank process (thesis eq. 3.36–3.43), valves Q10 and Q30 closed.
//!
//! ```text
//! S·ẋ1 = −Q13 + u1,   S·ẋ2 = −Q20 + Q32 + u2,   S·ẋ3 = Q13 − Q32
//! Q13 = az1·Sn·sgn(x1−x3)·√(2g|x1−x3|),  Q32 = az3·Sn·sgn(x3−x2)·√(2g|x3−x2|),
//! Q20 = az2·Sn·√(2g·x2)
//! ```
//! Levels x in m (from each tank's bottom), pump flows u in m³/s. Flows are signed, so the model is
//! defined when levels cross.
//!
//! Flat-output sets: z_α = (x1, x3) and z_β = (x2, x3). Their reverse maps are written from the
//! balance of tank 3 (Q32 = Q13 − S·ż3, resp. Q13 = Q32 + S·ż3), with signed flows; the
//! derivatives they need (ẋ2 in u2^α, ẋ1 in u1^β) come from automatic differentiation.

use crate::error::FlatError;
use crate::flat::{FlatOutputSet, FlatPoint, Model, Scalar, finite};
use crate::jet::Jet;
use nalgebra::{SVector, Vector2, Vector3};
use num_dual::Dual64;
use serde::{Deserialize, Serialize};

/// Physical parameters of the three-tank process. Defaults: the thesis' values (section 3.3.3)
/// and, for what the thesis does not give, the usual figures of the Amira DTS200 bench.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThreeTankParams {
    /// Cross-section of each tank S, m². Default 0.0154 (thesis).
    pub s_m2: f64,
    /// Cross-section of the connecting pipes Sn, m². Default 5e-5 (thesis).
    pub sn_m2: f64,
    /// Outflow coefficient of the pipe tank 1 → tank 3. Default 0.75 (thesis).
    pub az1: f64,
    /// Outflow coefficient of tank 2's outlet to the reservoir. Default 0.6: the thesis does not
    /// give it; 0.6 is the usual DTS200 figure.
    pub az2: f64,
    /// Outflow coefficient of the pipe tank 3 → tank 2. Default 0.76 (thesis).
    pub az3: f64,
    /// Gravitational acceleration, m/s². Default 9.81.
    pub g_m_s2: f64,
    /// Maximum flow of each pump, m³/s. Default 1e-4 (DTS200: about 100 ml/s).
    pub pump_max_m3_s: f64,
}

impl Default for ThreeTankParams {
    fn default() -> Self {
        Self {
            s_m2: 0.0154,
            sn_m2: 5e-5,
            az1: 0.75,
            az2: 0.6,
            az3: 0.76,
            g_m_s2: 9.81,
            pump_max_m3_s: 1e-4,
        }
    }
}

/// sgn(x)·√|x|, the signed root of Torricelli's law.
fn signed_sqrt<T: Scalar>(x: T) -> T {
    if x.re() >= 0.0 {
        x.sqrt()
    } else {
        -(-x).sqrt()
    }
}

impl ThreeTankParams {
    /// Signed flow through an orifice of coefficient `a` under head `dh` (m), m³/s.
    pub fn orifice_flow<T: Scalar>(&self, a: f64, dh: T) -> T {
        signed_sqrt(dh * (2.0 * self.g_m_s2)) * (a * self.sn_m2)
    }

    /// The head (m) that drives flow `q` (m³/s) through an orifice of coefficient `a`: the
    /// inverse of [`orifice_flow`](Self::orifice_flow).
    pub fn head_for_flow<T: Scalar>(&self, a: f64, q: T) -> T {
        let v = q / (a * self.sn_m2);
        v * v.abs() / (2.0 * self.g_m_s2)
    }

    /// Torricelli outflow of tank 2 to the reservoir, m³/s; zero for an empty tank.
    pub fn outflow_q20<T: Scalar>(&self, x2: T) -> T {
        if x2.re() <= 0.0 {
            x2 * 0.0
        } else {
            (x2 * (2.0 * self.g_m_s2)).sqrt() * (self.az2 * self.sn_m2)
        }
    }

    /// The steady state reached with levels x1 and x3 held: (x2, u1, u2), or an error when it does
    /// not exist (flows would need a negative level).
    pub fn steady_state_alpha(&self, x1: f64, x3: f64) -> Result<FlatPoint<3, 2>, FlatError> {
        AlphaSet(*self).reverse(&Jet::<2, 3>::from_row_slice(&[x1, 0.0, 0.0, x3, 0.0, 0.0]))
    }
}

/// The three-tank model as a [`Model`]: states (x1, x2, x3) in m, inputs (u1, u2) in m³/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThreeTank(pub ThreeTankParams);

impl Model<3, 2> for ThreeTank {
    fn state_names(&self) -> [&'static str; 3] {
        ["x1", "x2", "x3"]
    }
    fn input_names(&self) -> [&'static str; 2] {
        ["u1", "u2"]
    }
    fn state_units(&self) -> [&'static str; 3] {
        ["m", "m", "m"]
    }
    fn input_units(&self) -> [&'static str; 2] {
        ["m^3/s", "m^3/s"]
    }
    fn f<T: Scalar>(&self, x: &[T; 3], u: &[T; 2]) -> [T; 3] {
        let p = &self.0;
        let q13 = p.orifice_flow(p.az1, x[0] - x[2]);
        let q32 = p.orifice_flow(p.az3, x[2] - x[1]);
        let q20 = p.outflow_q20(x[1]);
        let s = p.s_m2;
        [(u[0] - q13) / s, (u[1] - q20 + q32) / s, (q13 - q32) / s]
    }
}

/// Rejects a head so small that the derivative of √|Δh| blows up.
fn nonzero_head(quantity: &'static str, dh: f64) -> Result<(), FlatError> {
    if dh.abs() < 1e-9 {
        Err(FlatError::Singular {
            quantity,
            value: dh,
        })
    } else {
        Ok(())
    }
}

/// z_α = (x1, x3) (thesis eq. 3.38–3.40). Jet rows: x1, x3; columns: value, 1st, 2nd derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AlphaSet(pub ThreeTankParams);

impl AlphaSet {
    /// x2 from (x1, x3, ẋ3), generic so that its time derivative follows by AD.
    fn x2<T: Scalar>(&self, z1: T, z3: T, dz3: T) -> T {
        let p = &self.0;
        let q32 = p.orifice_flow(p.az1, z1 - z3) - dz3 * p.s_m2;
        z3 - p.head_for_flow(p.az3, q32)
    }
}

impl FlatOutputSet<3, 2, 3> for AlphaSet {
    fn name(&self) -> &'static str {
        "alpha"
    }
    fn outputs(&self) -> &'static str {
        "(x1, x3)"
    }
    fn output_units(&self) -> [&'static str; 2] {
        ["m", "m"]
    }
    fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
        [x[0], x[2]]
    }
    fn reverse(&self, jet: &Jet<2, 3>) -> Result<FlatPoint<3, 2>, FlatError> {
        let p = &self.0;
        let (z1, dz1) = (jet[(0, 0)], jet[(0, 1)]);
        let (z3, dz3, ddz3) = (jet[(1, 0)], jet[(1, 1)], jet[(1, 2)]);
        nonzero_head("x1 - x3", z1 - z3)?;
        // Time jets: value and first derivative of each argument.
        let x2 = self.x2(
            Dual64::new(z1, dz1),
            Dual64::new(z3, dz3),
            Dual64::new(dz3, ddz3),
        );
        let (x2v, dx2) = (finite("x2", x2.re)?, finite("dx2/dt", x2.eps)?);
        if x2v < 0.0 {
            return Err(FlatError::NegativeRoot {
                quantity: "x2",
                value: x2v,
            });
        }
        nonzero_head("x3 - x2", z3 - x2v)?;
        let q13 = p.orifice_flow(p.az1, z1 - z3);
        let q32 = p.orifice_flow(p.az3, z3 - x2v);
        let u1 = p.s_m2 * dz1 + q13;
        let u2 = p.s_m2 * dx2 - q32 + p.outflow_q20(x2v);
        Ok(FlatPoint {
            x: Vector3::new(z1, x2v, z3),
            u: Vector2::new(finite("u1", u1)?, finite("u2", u2)?),
        })
    }
}

/// z_β = (x2, x3) (thesis eq. 3.41–3.43). Jet rows: x2, x3; columns: value, 1st, 2nd derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BetaSet(pub ThreeTankParams);

impl BetaSet {
    /// x1 from (x2, x3, ẋ3), generic so that its time derivative follows by AD.
    fn x1<T: Scalar>(&self, z2: T, z3: T, dz3: T) -> T {
        let p = &self.0;
        let q13 = p.orifice_flow(p.az3, z3 - z2) + dz3 * p.s_m2;
        z3 + p.head_for_flow(p.az1, q13)
    }
}

impl FlatOutputSet<3, 2, 3> for BetaSet {
    fn name(&self) -> &'static str {
        "beta"
    }
    fn outputs(&self) -> &'static str {
        "(x2, x3)"
    }
    fn output_units(&self) -> [&'static str; 2] {
        ["m", "m"]
    }
    fn h<T: Scalar>(&self, x: &[T; 3]) -> [T; 2] {
        [x[1], x[2]]
    }
    fn reverse(&self, jet: &Jet<2, 3>) -> Result<FlatPoint<3, 2>, FlatError> {
        let p = &self.0;
        let (z2, dz2) = (jet[(0, 0)], jet[(0, 1)]);
        let (z3, dz3, ddz3) = (jet[(1, 0)], jet[(1, 1)], jet[(1, 2)]);
        nonzero_head("x3 - x2", z3 - z2)?;
        if z2 < 0.0 {
            return Err(FlatError::NegativeRoot {
                quantity: "x2",
                value: z2,
            });
        }
        let x1 = self.x1(
            Dual64::new(z2, dz2),
            Dual64::new(z3, dz3),
            Dual64::new(dz3, ddz3),
        );
        let (x1v, dx1) = (finite("x1", x1.re)?, finite("dx1/dt", x1.eps)?);
        nonzero_head("x1 - x3", x1v - z3)?;
        let q13 = p.orifice_flow(p.az1, x1v - z3);
        let q32 = p.orifice_flow(p.az3, z3 - z2);
        let u1 = p.s_m2 * dx1 + q13;
        let u2 = p.s_m2 * dz2 - q32 + p.outflow_q20(z2);
        Ok(FlatPoint {
            x: SVector::from([x1v, z2, z3]),
            u: Vector2::new(finite("u1", u1)?, finite("u2", u2)?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_state_satisfies_torricelli_balances() {
        let p = ThreeTankParams::default();
        let pt = p.steady_state_alpha(0.5, 0.4).expect("feasible");
        let (x, u) = (pt.x, pt.u);
        // ẋ = 0 at the flat steady state.
        let dx = ThreeTank(p).f(&[x[0], x[1], x[2]], &[u[0], u[1]]);
        for d in dx {
            assert!(d.abs() < 1e-15, "{dx:?}");
        }
        // Torricelli: pump 1 feeds Q13, and Q20 = u2 + Q32 with Q32 = Q13.
        let q13 = p.orifice_flow(p.az1, x[0] - x[2]);
        assert!((u[0] - q13).abs() < 1e-15);
        assert!((p.outflow_q20(x[1]) - u[1] - q13).abs() < 1e-15);
    }

    #[test]
    fn alpha_and_beta_agree_on_a_consistent_jet() {
        let p = ThreeTankParams::default();
        let a = AlphaSet(p);
        let b = BetaSet(p);
        let pa = a
            .reverse(&Jet::<2, 3>::from_row_slice(&[
                0.45, 1e-4, 0.0, 0.35, 2e-4, 1e-6,
            ]))
            .expect("ok");
        // β needs (x2, x3) and their derivatives: take ẋ2 from the model at α's point.
        let dx = ThreeTank(p).f(&[pa.x[0], pa.x[1], pa.x[2]], &[pa.u[0], pa.u[1]]);
        // ẍ3 is the same jet entry; ẍ2 is not needed by β's maps beyond ẋ2.
        let pb = b
            .reverse(&Jet::<2, 3>::from_row_slice(&[
                pa.x[1], dx[1], 0.0, 0.35, 2e-4, 1e-6,
            ]))
            .expect("ok");
        assert!((pb.x[0] - 0.45).abs() < 1e-12, "{:?}", pb.x);
        assert!((pb.u[1] - pa.u[1]).abs() < 1e-12);
        // u1 needs ẋ1 = 1e-4 which β computes from the jet through AD.
        assert!(
            (pb.u[0] - pa.u[0]).abs() < 1e-9 * pa.u[0].abs().max(1e-5),
            "{} vs {}",
            pb.u[0],
            pa.u[0]
        );
    }

    #[test]
    fn undefined_points_are_errors_not_nan() {
        let a = AlphaSet(ThreeTankParams::default());
        // Equal heads: the derivative of the root is unbounded.
        let e = a.reverse(&Jet::<2, 3>::from_row_slice(&[
            0.3, 0.0, 0.0, 0.3, 0.0, 0.0,
        ]));
        assert!(matches!(e, Err(FlatError::Singular { .. })), "{e:?}");
        // Tank 3 filling much faster than tank 1 can feed: x2 would be negative.
        let e = a.reverse(&Jet::<2, 3>::from_row_slice(&[
            0.31, 0.0, 0.0, 0.3, -0.05, 0.0,
        ]));
        assert!(e.is_err(), "{e:?}");
    }
}
