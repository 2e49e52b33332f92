//! The nominal controller: LQR state feedback on the error to the flat reference, integral action
//! on selected states, flat feedforward, saturation with anti-windup.
//!
//! ```text
//! u = u_ref − Kx·(x − x_ref) − Ki·ξ,   ξ⁺ = ξ + dt·(x_sel − x_ref,sel)
//! ```
//! The gains come from a discrete LQR on the model linearised at an operating point and augmented
//! with the integrators. The controller never knows about faults: reconfiguration changes the
//! `x` it is given, nothing else.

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
    /// Designs the controller at the operating point (x0, u0) for sample time `dt_s`, with
    /// integral action on the states `integrated` and input limits `[u_min, u_max]`.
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
        let sat = SVector::<f64, NU>::from_fn(|i, _| u[i].clamp(self.u_min[i], self.u_max[i]));
        // Anti-windup: integrate only while no input is saturated.
        if sat == u {
            for (i, &s) in self.integrated.iter().enumerate() {
                self.xi[i] += self.dt_s * e[s];
            }
        }
        sat
    }
}
