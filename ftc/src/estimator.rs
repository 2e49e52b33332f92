//! Derivative estimation (thesis 2.5.5): a low-pass filter followed by a high-gain observer,
//! discretised exactly for a first-order-hold input (the samples joined by straight lines).
//!
//! Why not a zero-order hold: a fast observer (ε of a few samples) fed a staircase rings inside
//! each hold interval, and the sampled derivative estimates carry a bias proportional to the
//! signal's slope (for ε = 5·dt and a slope of 1.7 units/s, a second-derivative bias of 0.11
//! units/s²). With straight lines between samples, ramps are reproduced exactly; after
//! [`DerivativeEstimator::update`] with the sample taken at t_k, the estimates refer to t_k.
//!
//! The filter is `m` first-order sections ωc/(s + ωc) in series. The observer of order `K` is
//! ```text
//! ẋ̂ᵢ = x̂ᵢ₊₁ + (ζᵢ/εⁱ)·(y − x̂₁),  i = 1…K−1;   ẋ̂_K = (ζ_K/ε^K)·(y − x̂₁)
//! ```
//! with ζᵢ = C(K, i), so that sᴷ + ζ₁sᴷ⁻¹ + … + ζ_K = (s + 1)ᴷ is Hurwitz; x̂ᵢ estimates the
//! (i−1)-th derivative of the filtered signal. (The thesis prints B̂ with a minus sign; the
//! observer only converges with the sign used here.)
//!
//! Delay and noise: the observer tracks polynomials of degree < K without error, so its value
//! estimate has no low-frequency delay; the filter delays everything by m/ωc. The measured side of
//! every residual passes through an identical estimator, so both sides of a residual carry the
//! same delay. [`DerivativeEstimator::noise_gain`] gives the stationary standard deviation of each
//! estimate per unit of white measurement noise, from the discrete Lyapunov equation; the
//! trade-off (lower ωc: less noise, more delay) is tabulated in the crate README section of the
//! project README.

use crate::error::DesignError;
use nalgebra::{DMatrix, SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Tuning of one derivative estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorTuning {
    /// Low-pass cut-off ωc, rad/s.
    pub cutoff_rad_s: f64,
    /// High-gain observer parameter ε, s (small: fast observer).
    pub epsilon_s: f64,
}

/// A low-pass filter of order `N − K` followed by a high-gain observer of order `K`, as one
/// discrete linear system with `N` states. Estimates: `K` values, the filtered signal and its
/// first `K − 1` derivatives. Allocation-free per update.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeEstimator<const K: usize, const N: usize> {
    ad: SMatrix<f64, N, N>,
    /// Input matrix of the previous sample.
    b_prev: SVector<f64, N>,
    /// Input matrix of the current sample.
    b_now: SVector<f64, N>,
    state: SVector<f64, N>,
    y_prev: f64,
    lpf_order: usize,
    tuning: EstimatorTuning,
    dt_s: f64,
}

impl<const K: usize, const N: usize> DerivativeEstimator<K, N> {
    /// Designs the estimator for sample time `dt_s` (s).
    pub fn new(tuning: EstimatorTuning, dt_s: f64) -> Result<Self, DesignError> {
        if N < K || K == 0 {
            return Err(DesignError::InvalidParameter {
                name: "estimator dimension",
                value: N as f64,
                why: "must be at least the observer order K",
            });
        }
        for (name, v) in [
            ("cutoff_rad_s", tuning.cutoff_rad_s),
            ("epsilon_s", tuning.epsilon_s),
            ("dt_s", dt_s),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err(DesignError::InvalidParameter {
                    name,
                    value: v,
                    why: "must be positive",
                });
            }
        }
        let m = N - K;
        let (wc, eps) = (tuning.cutoff_rad_s, tuning.epsilon_s);
        // Continuous system, augmented with the input u and its slope: between samples
        // u(τ) = y_prev + (y − y_prev)·τ/dt.
        let mut aug = DMatrix::<f64>::zeros(N + 2, N + 2);
        let input = N; // column of the interpolated input
        let slope = N + 1;
        aug[(input, slope)] = 1.0;
        for i in 0..m {
            aug[(i, i)] = -wc;
            aug[(i, if i == 0 { input } else { i - 1 })] = wc;
        }
        let feed = if m == 0 { input } else { m - 1 };
        for i in 0..K {
            let gain = binomial(K, i + 1) / eps.powi(i as i32 + 1);
            let row = m + i;
            aug[(row, feed)] += gain;
            aug[(row, m)] -= gain;
            if i + 1 < K {
                aug[(row, row + 1)] += 1.0;
            }
        }
        // Balance before the matrix exponential: observer state i is scaled by εⁱ, which makes
        // every entry of the scaled matrix of order 1/ε (unbalanced, the Padé step loses digits).
        let scale = DMatrix::<f64>::from_fn(N + 2, N + 2, |i, j| {
            if i != j {
                0.0
            } else if i >= m && i < N {
                eps.powi((i - m) as i32)
            } else {
                1.0
            }
        });
        let inv_scale =
            DMatrix::<f64>::from_fn(
                N + 2,
                N + 2,
                |i, j| if i == j { 1.0 / scale[(i, i)] } else { 0.0 },
            );
        let phi = &inv_scale * (&scale * aug * &inv_scale * dt_s).exp() * &scale;
        let ad = SMatrix::<f64, N, N>::from_fn(|i, j| phi[(i, j)]);
        // x⁺ = Φ·x + Γu·y_prev + Γs·(y − y_prev)/dt.
        let g_u = SVector::<f64, N>::from_fn(|i, _| phi[(i, input)]);
        let g_s = SVector::<f64, N>::from_fn(|i, _| phi[(i, slope)] / dt_s);
        let (b_prev, b_now) = (g_u - g_s, g_s);
        if !ad
            .iter()
            .chain(b_prev.iter())
            .chain(b_now.iter())
            .all(|v| v.is_finite())
        {
            return Err(DesignError::InvalidParameter {
                name: "epsilon_s",
                value: eps,
                why: "observer too fast for the sample time (discretisation overflowed)",
            });
        }
        Ok(Self {
            ad,
            b_prev,
            b_now,
            state: SVector::zeros(),
            y_prev: 0.0,
            lpf_order: m,
            tuning,
            dt_s,
        })
    }

    /// Sets the estimator to rest at a constant signal `y0` (no start-up transient).
    pub fn reset(&mut self, y0: f64) {
        self.state = SVector::zeros();
        for i in 0..=self.lpf_order {
            self.state[i] = y0;
        }
        self.y_prev = y0;
    }

    /// Takes the sample `y` (taken at t_k) and advances one sample time; the estimates then
    /// refer to t_k (plus the filter's delay).
    pub fn update(&mut self, y: f64) {
        self.state = self.ad * self.state + self.b_prev * self.y_prev + self.b_now * y;
        self.y_prev = y;
    }

    /// The `j`-th derivative estimate of the filtered signal, j < K (j = 0: the value).
    pub fn derivative(&self, j: usize) -> f64 {
        self.state[self.lpf_order + j]
    }

    /// All `K` estimates.
    pub fn estimates(&self) -> [f64; K] {
        std::array::from_fn(|j| self.derivative(j))
    }

    /// The low-frequency delay of every estimate, s: m/ωc from the filter (the observer adds
    /// none for polynomial signals of degree < K).
    pub fn delay_s(&self) -> f64 {
        self.lpf_order as f64 / self.tuning.cutoff_rad_s
    }

    /// The tuning.
    pub fn tuning(&self) -> EstimatorTuning {
        self.tuning
    }

    /// The sample time, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Stationary standard deviation of each estimate for white measurement noise of unit
    /// standard deviation per sample (multiply by the noise σ).
    pub fn noise_gain(&self) -> [f64; K] {
        // State driven by white samples wₖ through x⁺ = Φx + b_prev·wₖ₋₁ + b_now·wₖ: augment
        // with the previous sample and solve P = A·P·Aᵀ + Q by doubling.
        let n1 = N + 1;
        let mut a = DMatrix::<f64>::zeros(n1, n1);
        for i in 0..N {
            for j in 0..N {
                a[(i, j)] = self.ad[(i, j)];
            }
            a[(i, N)] = self.b_prev[i];
        }
        let mut b = DMatrix::<f64>::zeros(n1, 1);
        for i in 0..N {
            b[(i, 0)] = self.b_now[i];
        }
        b[(N, 0)] = 1.0;
        let mut p = &b * b.transpose();
        for _ in 0..60 {
            p += &a * &p * a.transpose();
            a = &a * &a;
            if a.amax() < 1e-300 {
                break;
            }
        }
        std::array::from_fn(|j| {
            let i = self.lpf_order + j;
            p[(i, i)].max(0.0).sqrt()
        })
    }
}

fn binomial(n: usize, k: usize) -> f64 {
    (1..=k).fold(1.0, |acc, i| acc * (n + 1 - i) as f64 / i as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observer_alone_recovers_polynomial_derivatives() {
        // K = 3, no filter: tracks a quadratic's value, slope and curvature.
        let dt = 0.01;
        let mut est = DerivativeEstimator::<3, 3>::new(
            EstimatorTuning {
                cutoff_rad_s: 1.0,
                epsilon_s: 0.05,
            },
            dt,
        )
        .expect("design");
        let f = |t: f64| 0.2 + 0.3 * t - 0.05 * t * t;
        est.reset(f(0.0));
        let mut t = 0.0;
        for _ in 0..2000 {
            est.update(f(t));
            t += dt;
        }
        // The estimates refer to the last sample's time; straight lines between the samples of a
        // parabola are off by at most |f''|·dt²/8.
        let tc = t - dt;
        let slope = 0.3 - 0.1 * tc;
        assert!(
            (est.derivative(0) - f(tc)).abs() < 0.1 * dt * dt / 8.0 + 1e-9,
            "{} vs {}",
            est.derivative(0),
            f(tc)
        );
        assert!(
            (est.derivative(1) - slope).abs() < 1e-3,
            "{}",
            est.derivative(1)
        );
        assert!(
            (est.derivative(2) + 0.1).abs() < 1e-3,
            "{}",
            est.derivative(2)
        );
    }

    #[test]
    fn filter_delays_by_m_over_wc_and_derivatives_follow() {
        // Ramp through a 2nd-order filter (ωc = 2): the value lags by 1 s, the slope is exact.
        let dt = 0.001;
        let mut est = DerivativeEstimator::<2, 4>::new(
            EstimatorTuning {
                cutoff_rad_s: 2.0,
                epsilon_s: 0.02,
            },
            dt,
        )
        .expect("design");
        assert!((est.delay_s() - 1.0).abs() < 1e-12);
        est.reset(0.0);
        let mut t = 0.0;
        for _ in 0..20_000 {
            est.update(0.5 * t);
            t += dt;
        }
        let expected = 0.5 * (t - dt - est.delay_s());
        assert!(
            (est.derivative(0) - expected).abs() < 1e-3,
            "{} vs {expected}",
            est.derivative(0)
        );
        assert!((est.derivative(1) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn noise_gain_matches_a_monte_carlo_estimate() {
        let dt = 0.01;
        let mut est = DerivativeEstimator::<2, 3>::new(
            EstimatorTuning {
                cutoff_rad_s: 5.0,
                epsilon_s: 0.05,
            },
            dt,
        )
        .expect("design");
        let gains = est.noise_gain();
        // Deterministic uniform noise with unit variance (a simple LCG; variance 1).
        let mut s: u64 = 12345;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
        };
        est.reset(0.0);
        for _ in 0..1000 {
            est.update(next());
        }
        let n = 200_000;
        let (mut s0, mut s1) = (0.0, 0.0);
        for _ in 0..n {
            est.update(next());
            s0 += est.derivative(0).powi(2);
            s1 += est.derivative(1).powi(2);
        }
        let (m0, m1) = ((s0 / n as f64).sqrt(), (s1 / n as f64).sqrt());
        assert!((m0 / gains[0] - 1.0).abs() < 0.05, "{m0} vs {}", gains[0]);
        assert!((m1 / gains[1] - 1.0).abs() < 0.05, "{m1} vs {}", gains[1]);
    }

    #[test]
    fn bad_tuning_is_an_error() {
        assert!(
            DerivativeEstimator::<2, 3>::new(
                EstimatorTuning {
                    cutoff_rad_s: 0.0,
                    epsilon_s: 0.1
                },
                0.1
            )
            .is_err()
        );
        assert!(
            DerivativeEstimator::<3, 2>::new(
                EstimatorTuning {
                    cutoff_rad_s: 1.0,
                    epsilon_s: 0.1
                },
                0.1
            )
            .is_err()
        );
    }
}
