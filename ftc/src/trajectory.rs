//! Polynomial trajectories from boundary conditions (thesis appendix A): f(t) = Σ aᵢ·tⁱ with the
//! coefficients from `M·a = b`, evaluated with analytic derivatives.

use crate::error::DesignError;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A polynomial between `t0` and `t0 + duration`, held at its end values outside (derivatives
/// zero before the start and after the end). Internally in normalised time τ = (t − t0)/T, which
/// keeps `M` well conditioned for long manoeuvres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polynomial {
    /// Start time, s.
    pub t0_s: f64,
    /// Duration T, s.
    pub duration_s: f64,
    /// Coefficients in τ, lowest degree first.
    coeffs: Vec<f64>,
}

impl Polynomial {
    /// Plans a polynomial of the lowest degree that meets the boundary conditions: `start[k]` and
    /// `end[k]` are the k-th derivatives at `t0` and `t0 + duration` (units of the signal per s^k).
    /// With `n` conditions at each end the degree is `2n − 1` (n = 3: the 5th-order rest-to-rest
    /// polynomial; n = 4: 7th order, zero jerk at both ends; n = 5: 9th order).
    pub fn plan(
        t0_s: f64,
        duration_s: f64,
        start: &[f64],
        end: &[f64],
    ) -> Result<Self, DesignError> {
        if !duration_s.is_finite() || duration_s <= 0.0 {
            return Err(DesignError::BadDuration { duration_s });
        }
        let n = start.len() + end.len();
        let mut m = DMatrix::<f64>::zeros(n, n);
        let mut b = DVector::<f64>::zeros(n);
        // Row for the k-th derivative at τ: Σ_i i!/(i−k)!·τ^(i−k)·a_i, scaled by T^k for time.
        let mut row = 0;
        for (tau, conds) in [(0.0, start), (1.0, end)] {
            for (k, &value) in conds.iter().enumerate() {
                for i in k..n {
                    m[(row, i)] = falling(i, k) * powi(tau, i - k);
                }
                b[row] = value * duration_s.powi(k as i32);
                row += 1;
            }
        }
        let coeffs = m
            .lu()
            .solve(&b)
            .ok_or(DesignError::SingularTrajectory { duration_s })?;
        Ok(Self {
            t0_s,
            duration_s,
            coeffs: coeffs.iter().copied().collect(),
        })
    }

    /// Rest-to-rest from `from` to `to` with `order` = 5, 7 or 9 (odd, ≥ 3): all derivatives up to
    /// (order − 1)/2 vanish at both ends.
    pub fn rest_to_rest(
        t0_s: f64,
        duration_s: f64,
        from: f64,
        to: f64,
        order: usize,
    ) -> Result<Self, DesignError> {
        if order < 3 || order.is_multiple_of(2) {
            return Err(DesignError::InvalidParameter {
                name: "polynomial order",
                value: order as f64,
                why: "must be odd and at least 3",
            });
        }
        let n = order.div_ceil(2);
        let mut start = vec![0.0; n];
        let mut end = vec![0.0; n];
        start[0] = from;
        end[0] = to;
        Self::plan(t0_s, duration_s, &start, &end)
    }

    /// The polynomial's degree.
    pub fn degree(&self) -> usize {
        self.coeffs.len().saturating_sub(1)
    }

    /// The `k`-th time derivative at `t` (k = 0: the value).
    pub fn eval(&self, t: f64, k: usize) -> f64 {
        let tau = (t - self.t0_s) / self.duration_s;
        if !(0.0..=1.0).contains(&tau) {
            if k > 0 {
                return 0.0;
            }
            return self.eval_tau(tau.clamp(0.0, 1.0), 0);
        }
        self.eval_tau(tau, k) / self.duration_s.powi(k as i32)
    }

    /// Fills `out[k]` with the k-th derivative at `t` for k = 0..out.len().
    pub fn eval_jet(&self, t: f64, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.eval(t, k);
        }
    }

    fn eval_tau(&self, tau: f64, k: usize) -> f64 {
        // Horner on the k-th derivative's coefficients.
        let mut acc = 0.0;
        for i in (k..self.coeffs.len()).rev() {
            acc = acc * tau + self.coeffs[i] * falling(i, k);
        }
        acc
    }
}

/// i·(i−1)·…·(i−k+1).
fn falling(i: usize, k: usize) -> f64 {
    ((i + 1 - k)..=i).map(|v| v as f64).product()
}

fn powi(x: f64, n: usize) -> f64 {
    x.powi(n as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_to_rest_meets_its_boundary_conditions() {
        for order in [5, 7, 9] {
            let p = Polynomial::rest_to_rest(10.0, 200.0, 0.3, 0.5, order).expect("plan");
            assert_eq!(p.degree(), order);
            assert!((p.eval(10.0, 0) - 0.3).abs() < 1e-12);
            assert!((p.eval(210.0, 0) - 0.5).abs() < 1e-12);
            for k in 1..=(order - 1) / 2 {
                assert!(p.eval(10.0, k).abs() < 1e-12, "order {order} k {k}");
                assert!(p.eval(210.0, k).abs() < 1e-12, "order {order} k {k}");
            }
            // Held outside the interval.
            assert!((p.eval(0.0, 0) - 0.3).abs() < 1e-12);
            assert!((p.eval(1e4, 0) - 0.5).abs() < 1e-12);
            assert_eq!(p.eval(1e4, 1), 0.0);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let p = Polynomial::plan(1.0, 3.0, &[0.0, 1.0, 0.0], &[2.0, 0.0, -1.0]).expect("plan");
        let h = 1e-5;
        for &t in &[1.3, 2.0, 3.7] {
            for k in 0..4 {
                let fd = (p.eval(t + h, k) - p.eval(t - h, k)) / (2.0 * h);
                assert!((fd - p.eval(t, k + 1)).abs() < 1e-6, "t {t} k {k}");
            }
        }
        assert!((p.eval(1.0, 1) - 1.0).abs() < 1e-12);
        assert!((p.eval(4.0, 2) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_requests_are_errors() {
        assert!(Polynomial::plan(0.0, 0.0, &[0.0], &[1.0]).is_err());
        assert!(Polynomial::rest_to_rest(0.0, 1.0, 0.0, 1.0, 4).is_err());
    }
}
