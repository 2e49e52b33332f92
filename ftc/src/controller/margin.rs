//! The delay margin of the loop through one sensor: how much lag the signal the controller is
//! given for one state may carry before the closed loop (linearised plant + LQR with its
//! integrators, sampled) loses stability.
//!
//! The loop is broken where the controller reads state k: with v in place of x_k in the state
//! it is given, the sampled loop from v to the plant's x_k is
//! ```text
//! s⁺ = A·s + B·v,  x_k = C·s,   s = (x, ξ)
//! A = [Φ − Γ·Kx·P   −Γ·Ki]    B = [−Γ·Kx·e_k]    P = I − e_k·e_kᵀ
//!     [dt·S·P        I   ]        [dt·S·e_k  ]
//! ```
//! (Φ, Γ the zero-order-hold plant, S the integrated states' rows), closed by v = x_k. A lag τ
//! on v, v = e^(−sτ)·x_k, first destabilises the loop at a frequency ω where |G(e^(jω·dt))| = 1
//! and ω·τ equals the phase of G there (mod 2π): the delay margin is the least such τ over the
//! crossings, infinite when |G| never reaches 1. A loop that is unstable without lag has none.

use super::LqrController;
use crate::flat::Model;
use crate::lqr::{discretise, linearise, spectral_radius};
use nalgebra::{Complex, DMatrix, DVector, SVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Frequency grid points per decade of the sweep for crossings.
const POINTS_PER_DECADE: f64 = 400.0;
/// The sweep starts this many decades below the Nyquist frequency.
const DECADES: f64 = 8.0;

/// The delay margin of one sensor's loop at one operating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DelayMargin {
    /// The largest lag the signal may carry with the loop stable, s (`None`: any lag; `Some(0)`:
    /// the loop is unstable without lag).
    pub margin_s: Option<f64>,
    /// The gain-crossover frequency that sets the margin, rad/s (`None` without crossing).
    pub crossover_rad_s: Option<f64>,
}

impl DelayMargin {
    /// Whether a lag of `lag_s` (s) leaves the loop stable.
    pub fn tolerates(&self, lag_s: f64) -> bool {
        self.margin_s.is_none_or(|m| lag_s < m)
    }
}

impl<const NX: usize, const NU: usize, const NI: usize> LqrController<NX, NU, NI> {
    /// The delay margin of the loop through the controller's reading of state `k` (index
    /// < NX), with the plant `model` linearised at the operating point (x0, u0) (model units)
    /// and sampled at the controller's sample time; the integrators and the other states' readings
    /// are in the loop, saturation is not.
    pub fn delay_margin<M: Model<NX, NU>>(
        &self,
        model: &M,
        x0: &SVector<f64, NX>,
        u0: &SVector<f64, NU>,
        k: usize,
    ) -> DelayMargin {
        let (a, b) = loop_through(self, model, x0, u0, k);
        let n = NX + NI;
        let mut closed = a.clone();
        for i in 0..n {
            closed[(i, k)] += b[i];
        }
        let rho = spectral_radius(&closed);
        if rho.is_nan() || rho >= 1.0 {
            return DelayMargin {
                margin_s: Some(0.0),
                crossover_rad_s: None,
            };
        }
        let dt = self.dt_s;
        let gain = |w: f64| response(&a, &b, k, w * dt);
        let nyquist = std::f64::consts::PI / dt;
        let points = (DECADES * POINTS_PER_DECADE) as usize;
        let at = |i: usize| nyquist * 10f64.powf(-DECADES * (1.0 - i as f64 / points as f64));
        let mut margin: Option<(f64, f64)> = None;
        let mut prev = (at(0), gain(at(0)).norm() - 1.0);
        for i in 1..=points {
            let w = at(i);
            let g = gain(w).norm() - 1.0;
            if g.signum() != prev.1.signum() && g.is_finite() && prev.1.is_finite() {
                let (mut lo, mut hi) = (prev.0, w);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if (gain(mid).norm() - 1.0).signum() == prev.1.signum() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let wc = 0.5 * (lo + hi);
                let tau = gain(wc).arg().rem_euclid(TAU) / wc;
                if margin.is_none_or(|(m, _)| tau < m) {
                    margin = Some((tau, wc));
                }
            }
            prev = (w, g);
        }
        DelayMargin {
            margin_s: margin.map(|m| m.0),
            crossover_rad_s: margin.map(|m| m.1),
        }
    }
}

impl<const NX: usize, const NU: usize, const NI: usize> LqrController<NX, NU, NI> {
    /// The spectral radius of the sampled closed loop when the controller is given, for state
    /// `k`, that state through `sections` first-order low-pass sections ωc/(s + ωc) in series
    /// (`cutoff_rad_s`, rad/s; each sampled for a held input), the plant `model` linearised at
    /// (x0, u0) (model units): below 1 the loop is stable with that substitute. Unlike a delay
    /// against the delay margin it counts the filter's attenuation as well as its lag.
    pub fn spectral_radius_through_filter<M: Model<NX, NU>>(
        &self,
        model: &M,
        x0: &SVector<f64, NX>,
        u0: &SVector<f64, NU>,
        k: usize,
        cutoff_rad_s: f64,
        sections: usize,
    ) -> f64 {
        let (a, b) = loop_through(self, model, x0, u0, k);
        let n = NX + NI;
        let mut closed = DMatrix::<f64>::zeros(n + sections, n + sections);
        closed.view_mut((0, 0), (n, n)).copy_from(&a);
        let read = if sections == 0 { k } else { n + sections - 1 };
        for i in 0..n {
            closed[(i, read)] += b[i];
        }
        let pole = (-cutoff_rad_s * self.dt_s).exp();
        for j in 0..sections {
            let input = if j == 0 { k } else { n + j - 1 };
            closed[(n + j, n + j)] = pole;
            closed[(n + j, input)] += 1.0 - pole;
        }
        spectral_radius(&closed)
    }
}

/// The loop broken at the reading of state `k`: (A, B) of the module's text (C = e_kᵀ).
fn loop_through<M: Model<NX, NU>, const NX: usize, const NU: usize, const NI: usize>(
    c: &LqrController<NX, NU, NI>,
    model: &M,
    x0: &SVector<f64, NX>,
    u0: &SVector<f64, NU>,
    k: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    let (a, b) = linearise(model, x0, u0);
    let (phi, gamma) = discretise(
        &DMatrix::from_column_slice(NX, NX, a.as_slice()),
        &DMatrix::from_column_slice(NX, NU, b.as_slice()),
        c.dt_s,
    );
    let kx = DMatrix::from_column_slice(NU, NX, c.k_x.as_slice());
    let ki = DMatrix::from_column_slice(NU, NI, c.k_i.as_slice());
    let mut kx_p = kx.clone();
    kx_p.column_mut(k).fill(0.0);
    let n = NX + NI;
    let mut aa = DMatrix::<f64>::zeros(n, n);
    aa.view_mut((0, 0), (NX, NX))
        .copy_from(&(&phi - &gamma * &kx_p));
    aa.view_mut((0, NX), (NX, NI)).copy_from(&(-&gamma * &ki));
    let mut bb = DVector::<f64>::zeros(n);
    bb.rows_mut(0, NX).copy_from(&(-&gamma * kx.column(k)));
    for (i, &s) in c.integrated.iter().enumerate() {
        aa[(NX + i, NX + i)] = 1.0;
        if s == k {
            bb[NX + i] = c.dt_s;
        } else {
            aa[(NX + i, s)] = c.dt_s;
        }
    }
    (aa, bb)
}

/// G(e^(jθ)) = e_kᵀ·(e^(jθ)·I − A)⁻¹·B, θ = ω·dt.
fn response(a: &DMatrix<f64>, b: &DVector<f64>, k: usize, theta: f64) -> Complex<f64> {
    let n = a.nrows();
    let z = Complex::from_polar(1.0, theta);
    let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        let d = if i == j { z } else { Complex::new(0.0, 0.0) };
        d - Complex::new(a[(i, j)], 0.0)
    });
    let rhs = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(b[i], 0.0));
    m.lu()
        .solve(&rhs)
        .map_or(Complex::new(f64::INFINITY, 0.0), |s| s[k])
}

#[cfg(test)]
mod tests {
    use crate::controller::LqrController;
    use crate::flat::Model;
    use nalgebra::SVector;

    /// ẋ = u: one integrator, no integral action.
    struct Integrator;
    impl Model<1, 1> for Integrator {
        fn state_names(&self) -> [&'static str; 1] {
            ["x"]
        }
        fn input_names(&self) -> [&'static str; 1] {
            ["u"]
        }
        fn state_units(&self) -> [&'static str; 1] {
            ["m"]
        }
        fn input_units(&self) -> [&'static str; 1] {
            ["m/s"]
        }
        fn f<T: crate::flat::Scalar>(&self, _x: &[T; 1], u: &[T; 1]) -> [T; 1] {
            [u[0]]
        }
    }

    #[test]
    fn an_integrator_under_proportional_feedback_has_the_textbook_margin() {
        // Loop gain K/s crosses at ω = K with phase −90°: τ = (π/2)/K, less half a sample
        // for the hold.
        let (dt, kp) = (1e-3, 2.0);
        let mut c = LqrController::<1, 1, 0>::design(
            &Integrator,
            &SVector::zeros(),
            &SVector::zeros(),
            [],
            &crate::controller::LqrWeights {
                q_state: vec![1.0],
                q_integral: vec![],
                r_input: vec![1.0],
            },
            SVector::from([-1e9]),
            SVector::from([1e9]),
            dt,
        )
        .expect("design");
        c.k_x = SVector::<f64, 1>::from([kp]).transpose();
        let m = c.delay_margin(&Integrator, &SVector::zeros(), &SVector::zeros(), 0);
        let tau = m.margin_s.expect("crosses");
        let expected = std::f64::consts::FRAC_PI_2 / kp - dt / 2.0;
        assert!(
            (tau - expected).abs() < 0.01 * expected,
            "{tau} against {expected}"
        );
        assert!(m.tolerates(0.5 * tau) && !m.tolerates(1.1 * tau));
    }
}
