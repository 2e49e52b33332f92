//! The nominal controller: LQR state feedback on the error to the flat reference, integral action
//! on selected states, flat feedforward, saturation with anti-windup.
//!
//! ```text
//! u = u_ref − Kx·(x − x_ref) − Ki·ξ,   ξ⁺ = ξ + dt·(x_sel − x_ref,sel)
//! ```
//! The gains come from a discrete LQR on the model linearised at an operating point and augmented
//! with the integrators. The controller never knows about faults: reconfiguration changes the
//! `x` it is given, nothing else.

mod margin;

pub use margin::DelayMargin;

use crate::error::DesignError;
use crate::flat::Model;
use crate::lqr::{discretise, dlqr, linearise};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// LQR weights: diagonal Q for the states and then the integrators, diagonal R for the inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqrWeights {
    /// Diagonal of Q for the model's states (1/unit²).
    pub q_state: Vec<f64>,
    /// Diagonal of Q for the integrators, one per integrated state (1/(unit·s)²).
    pub q_integral: Vec<f64>,
    /// Diagonal of R for the inputs (1/input unit²).
    pub r_input: Vec<f64>,
}

/// How the controller takes the switch of a reconfiguration (the step of the state it is
/// given, where a sensor's measurement is replaced).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Transfer {
    /// Nothing is done: the command steps by −Kx·Δx (the thesis' switch).
    #[default]
    Hard,
    /// Conditioning: in the switch's tick the integrators are re-initialised so that the
    /// command stays what it would have been without the switch
    /// ([`LqrController::condition_to`]).
    Conditioned,
}

impl Transfer {
    /// Whether this is the default (the thesis' hard switch).
    pub fn is_hard(&self) -> bool {
        *self == Self::Hard
    }
}

/// State feedback with integral action on `NI` states, for a model with `NX` states and `NU`
/// inputs. Allocation-free per step.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrController<const NX: usize, const NU: usize, const NI: usize> {
    /// Feedback gain on the state error, Kx.
    pub k_x: SMatrix<f64, NU, NX>,
    /// Feedback gain on the integrators, Ki.
    pub k_i: SMatrix<f64, NU, NI>,
    integrated: [usize; NI],
    xi: SVector<f64, NI>,
    u_min: SVector<f64, NU>,
    u_max: SVector<f64, NU>,
    dt_s: f64,
    /// The Riccati solution of the augmented design, kept for checks.
    pub riccati: DMatrix<f64>,
}

impl<const NX: usize, const NU: usize, const NI: usize> LqrController<NX, NU, NI> {
    /// Designs the controller at the operating point (x0, u0) for sample time `dt_s` (s, finite
    /// and positive), with integral action on the states `integrated` (indices < NX) and input limits
    /// `[u_min, u_max]` (input units, finite, min ≤ max per input). Weights must be finite, Q's
    /// non-negative and R's positive. Anything else is a [`DesignError`], so that a controller
    /// that exists always saturates into a real interval.
    #[allow(
        clippy::too_many_arguments,
        reason = "a design has this many independent inputs; each is named at the call"
    )]
    pub fn design<M: Model<NX, NU>>(
        model: &M,
        x0: &SVector<f64, NX>,
        u0: &SVector<f64, NU>,
        integrated: [usize; NI],
        weights: &LqrWeights,
        u_min: SVector<f64, NU>,
        u_max: SVector<f64, NU>,
        dt_s: f64,
    ) -> Result<Self, DesignError> {
        if weights.q_state.len() != NX
            || weights.q_integral.len() != NI
            || weights.r_input.len() != NU
        {
            return Err(DesignError::InvalidParameter {
                name: "LQR weight lengths",
                value: (weights.q_state.len() * 100
                    + weights.q_integral.len() * 10
                    + weights.r_input.len()) as f64,
                why: "need one weight per state, per integrator and per input",
            });
        }
        let weight = |name: &'static str, v: &[f64], positive: bool| match v
            .iter()
            .find(|w| !(w.is_finite() && (**w > 0.0 || (!positive && **w == 0.0))))
        {
            Some(&w) => Err(DesignError::InvalidParameter {
                name,
                value: w,
                why: if positive {
                    "must be finite and positive"
                } else {
                    "must be finite and non-negative"
                },
            }),
            None => Ok(()),
        };
        weight("LQR weight q_state", &weights.q_state, false)?;
        weight("LQR weight q_integral", &weights.q_integral, false)?;
        weight("LQR weight r_input", &weights.r_input, true)?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(DesignError::InvalidParameter {
                name: "LQR sample time dt_s",
                value: dt_s,
                why: "must be finite and positive (s)",
            });
        }
        if let Some(&s) = integrated.iter().find(|&&s| s >= NX) {
            return Err(DesignError::InvalidParameter {
                name: "integrated state index",
                value: s as f64,
                why: "must be a state index of the model",
            });
        }
        for i in 0..NU {
            let (min, max) = (u_min[i], u_max[i]);
            if !(min.is_finite() && max.is_finite() && min <= max) {
                return Err(DesignError::InputLimits { input: i, min, max });
            }
        }
        let (a, b) = linearise(model, x0, u0);
        let (ad, bd) = discretise(
            &DMatrix::from_column_slice(NX, NX, a.as_slice()),
            &DMatrix::from_column_slice(NX, NU, b.as_slice()),
            dt_s,
        );
        let n = NX + NI;
        let mut aa = DMatrix::<f64>::identity(n, n);
        aa.view_mut((0, 0), (NX, NX)).copy_from(&ad);
        let mut ba = DMatrix::<f64>::zeros(n, NU);
        ba.view_mut((0, 0), (NX, NU)).copy_from(&bd);
        for (i, &s) in integrated.iter().enumerate() {
            // ξ⁺ = ξ + dt·x_s (on the linearised error).
            for j in 0..NX {
                aa[(NX + i, j)] = dt_s * if j == s { 1.0 } else { 0.0 };
            }
        }
        let q = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            weights.q_state.iter().chain(&weights.q_integral).copied(),
        ));
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(&weights.r_input));
        let (k, p) = dlqr(&aa, &ba, &q, &r)?;
        Ok(Self {
            k_x: SMatrix::from_fn(|i, j| k[(i, j)]),
            k_i: SMatrix::from_fn(|i, j| k[(i, NX + j)]),
            integrated,
            xi: SVector::zeros(),
            u_min,
            u_max,
            dt_s,
            riccati: p,
        })
    }

    /// The augmented closed-loop design matrices are not kept; this returns the gain as one
    /// matrix [Kx Ki] for inspection.
    pub fn gain(&self) -> DMatrix<f64> {
        let mut k = DMatrix::<f64>::zeros(NU, NX + NI);
        k.view_mut((0, 0), (NU, NX)).copy_from(&self.k_x);
        k.view_mut((0, NX), (NU, NI)).copy_from(&self.k_i);
        k
    }

    /// Resets the integrators.
    pub fn reset(&mut self) {
        self.xi = SVector::zeros();
    }

    /// Conditions the controller (re-initialises its integrators) so that its next command for
    /// the state `x`, the reference `x_ref` and feedforward `u_ref` is `u_target` (e.g. the last
    /// command applied, for a switch without a bump; model and input units): ξ becomes the
    /// least-squares solution of Ki·ξ = u_ref − Kx·(x − x_ref) − u_target. Returns what is left,
    /// the unsaturated next command minus `u_target` (zero wherever Ki can reach: every input for
    /// a square, invertible Ki; without integrators nothing changes). Solved by SVD, once per
    /// switch (it allocates).
    pub fn condition_to(
        &mut self,
        x: &SVector<f64, NX>,
        x_ref: &SVector<f64, NX>,
        u_ref: &SVector<f64, NU>,
        u_target: &SVector<f64, NU>,
    ) -> SVector<f64, NU> {
        let free = u_ref - self.k_x * (x - x_ref);
        if NI > 0 {
            let ki = DMatrix::from_column_slice(NU, NI, self.k_i.as_slice());
            let rhs = DVector::from_column_slice((free - u_target).as_slice());
            if let Ok(xi) = ki.svd(true, true).solve(&rhs, 1e-12)
                && xi.iter().all(|v| v.is_finite())
            {
                self.xi = SVector::<f64, NI>::from_column_slice(xi.as_slice());
            }
        }
        free - self.k_i * self.xi - u_target
    }

    /// One control step: the saturated command for the state `x` the controller is given, the
    /// reference state `x_ref` and feedforward `u_ref`.
    pub fn step(
        &mut self,
        x: &SVector<f64, NX>,
        x_ref: &SVector<f64, NX>,
        u_ref: &SVector<f64, NU>,
    ) -> SVector<f64, NU> {
        let e = x - x_ref;
        let u = u_ref - self.k_x * e - self.k_i * self.xi;
        let sat = SVector::<f64, NU>::from_fn(|i, _| saturate(u[i], self.u_min[i], self.u_max[i]));
        // Anti-windup: integrate only while no input is saturated.
        if sat == u {
            for (i, &s) in self.integrated.iter().enumerate() {
                self.xi[i] += self.dt_s * e[s];
            }
        }
        sat
    }
}

/// `u` limited to `[min, max]`, like `f64::clamp` but never panicking: a NaN command stays NaN
/// (the plant then reports the divergence instead of the controller hiding it), and bounds that
/// are not an interval (impossible after [`LqrController::design`]) give `min` or `max`, not a
/// panic.
pub fn saturate(u: f64, min: f64, max: f64) -> f64 {
    if u < min {
        min
    } else if u > max {
        max
    } else {
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::three_tank::{ThreeTank, ThreeTankParams};

    fn weights() -> LqrWeights {
        LqrWeights {
            q_state: vec![1e4, 1e4, 1e3],
            q_integral: vec![4.0, 4.0],
            r_input: vec![2.5e9, 2.5e9],
        }
    }

    fn design(
        w: &LqrWeights,
        u_max: f64,
        dt_s: f64,
    ) -> Result<LqrController<3, 2, 2>, DesignError> {
        let p = ThreeTankParams::default();
        let ss = p
            .steady_state_alpha(0.45, 0.40)
            .expect("feasible steady state");
        LqrController::<3, 2, 2>::design(
            &ThreeTank(p),
            &ss.x,
            &ss.u,
            [0, 1],
            w,
            SVector::zeros(),
            SVector::from([u_max; 2]),
            dt_s,
        )
    }

    #[test]
    fn limits_that_are_not_an_interval_are_a_design_error_not_a_panic() {
        // A negative or NaN pump maximum once reached `f64::clamp` and panicked mid-run.
        for bad in [-1e-4, f64::NAN, f64::INFINITY] {
            match design(&weights(), bad, 0.1) {
                Err(DesignError::InputLimits { input: 0, min, max }) => {
                    assert_eq!(min, 0.0);
                    assert!(max.is_nan() || max == bad, "{max}");
                }
                other => panic!("u_max = {bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn weights_and_sample_time_outside_their_ranges_are_design_errors() {
        let mut w = weights();
        w.r_input[1] = 0.0;
        assert!(matches!(
            design(&w, 1e-4, 0.1),
            Err(DesignError::InvalidParameter {
                name: "LQR weight r_input",
                ..
            })
        ));
        let mut w = weights();
        w.q_state[2] = f64::NAN;
        assert!(matches!(
            design(&w, 1e-4, 0.1),
            Err(DesignError::InvalidParameter {
                name: "LQR weight q_state",
                ..
            })
        ));
        for dt in [0.0, -0.1, f64::NAN] {
            assert!(matches!(
                design(&weights(), 1e-4, dt),
                Err(DesignError::InvalidParameter {
                    name: "LQR sample time dt_s",
                    ..
                })
            ));
        }
    }

    #[test]
    fn saturation_keeps_commands_in_the_limits_and_passes_nan_through() {
        let mut c = design(&weights(), 1e-4, 0.1).expect("valid design");
        let x = SVector::<f64, 3>::new(0.45, 0.3, 0.4);
        let far = SVector::<f64, 3>::new(0.0, 0.0, 0.0);
        let u = c.step(&x, &far, &SVector::zeros());
        assert!(u.iter().all(|v| (0.0..=1e-4).contains(v)), "{u}");
        let nan = SVector::<f64, 3>::from_element(f64::NAN);
        let u = c.step(&nan, &far, &SVector::zeros());
        assert!(
            u.iter().all(|v| v.is_nan()),
            "a NaN state gives a NaN command: {u}"
        );
        // Reversed bounds give one of them, no panic: above both, the upper one.
        assert_eq!(saturate(2.0, 1.0, 0.0), 0.0);
        assert_eq!(saturate(-1.0, 1.0, 0.0), 1.0);
        assert!(saturate(f64::NAN, 0.0, 1.0).is_nan());
    }

    #[test]
    fn conditioning_keeps_the_command_across_a_step_of_the_state() {
        let mut c = design(&weights(), 1e-4, 1.0).expect("design");
        let p = ThreeTankParams::default();
        let ss = p.steady_state_alpha(0.45, 0.40).expect("steady state");
        let x = ss.x + SVector::from([0.01, -0.004, 0.002]);
        for _ in 0..20 {
            c.step(&x, &ss.x, &ss.u);
        }
        let dx = SVector::from([0.03, 0.0, 0.0]);
        let (mut hard, mut before) = (c.clone(), c.clone());
        let u_unstepped = before.step(&x, &ss.x, &ss.u);
        let u_hard = hard.step(&(x + dx), &ss.x, &ss.u);
        let left = c.condition_to(&(x + dx), &ss.x, &ss.u, &u_unstepped);
        let u_conditioned = c.step(&(x + dx), &ss.x, &ss.u);
        assert!(
            (u_hard - u_unstepped).norm() > 1e-6,
            "the step moves the hard command"
        );
        assert!(
            left.norm() < 1e-9 * u_unstepped.norm(),
            "Ki is square: {left}"
        );
        assert!(
            (u_conditioned - u_unstepped).norm() < 1e-9 * u_unstepped.norm(),
            "{u_conditioned} against {u_unstepped}"
        );
    }
}
