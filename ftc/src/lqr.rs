//! Linear-quadratic regulator design: linearisation by automatic differentiation, exact
//! discretisation, and the discrete algebraic Riccati equation solved by the structured doubling
//! algorithm.

use crate::error::DesignError;
use crate::flat::Model;
use nalgebra::{DMatrix, SMatrix, SVector};
use num_dual::Dual64;

/// The Jacobians A = ∂f/∂x and B = ∂f/∂u at (x0, u0), exact to rounding (forward-mode AD).
pub fn linearise<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    x0: &SVector<f64, NX>,
    u0: &SVector<f64, NU>,
) -> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>) {
    let mut a = SMatrix::<f64, NX, NX>::zeros();
    let mut b = SMatrix::<f64, NX, NU>::zeros();
    for j in 0..NX + NU {
        let x: [Dual64; NX] =
            std::array::from_fn(|i| Dual64::new(x0[i], if i == j { 1.0 } else { 0.0 }));
        let u: [Dual64; NU] =
            std::array::from_fn(|i| Dual64::new(u0[i], if NX + i == j { 1.0 } else { 0.0 }));
        let dx = model.f(&x, &u);
        for (i, d) in dx.iter().enumerate() {
            if j < NX {
                a[(i, j)] = d.eps;
            } else {
                b[(i, j - NX)] = d.eps;
            }
        }
    }
    (a, b)
}

/// Zero-order-hold discretisation of ẋ = A·x + B·u with sample time `dt_s`: (Φ, Γ).
pub fn discretise(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let phi = (aug * dt_s).exp();
    (
        phi.view((0, 0), (n, n)).into_owned(),
        phi.view((0, n), (n, m)).into_owned(),
    )
}

/// The stabilising solution P of the discrete algebraic Riccati equation
/// P = Aᵀ·P·A − Aᵀ·P·B·(R + Bᵀ·P·B)⁻¹·Bᵀ·P·A + Q, by the structured doubling algorithm
/// (quadratic convergence).
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let r_inv = r.clone().try_inverse().ok_or(DesignError::Singular {
        context: "LQR input weight R",
    })?;
    let mut ak = a.clone();
    let mut gk = b * r_inv * b.transpose();
    let mut hk = q.clone();
    let id = DMatrix::<f64>::identity(n, n);
    let max_iter = 100;
    for it in 0..max_iter {
        let w = (&id + &gk * &hk)
            .try_inverse()
            .ok_or(DesignError::Singular {
                context: "Riccati doubling step (I + G·H)",
            })?;
        let a_w = &ak * &w;
        let g_next = &gk + &a_w * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        let a_next = &a_w * &ak;
        let change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if !change.is_finite() {
            return Err(DesignError::RiccatiDiverged {
                iterations: it + 1,
                change,
            });
        }
        if change < 1e-14 {
            return Ok((&hk + hk.transpose()) * 0.5);
        }
    }
    Err(DesignError::RiccatiDiverged {
        iterations: max_iter,
        change: f64::NAN,
    })
}

/// The optimal gain K = (R + Bᵀ·P·B)⁻¹·Bᵀ·P·A for u = −K·x, and P.
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), DesignError> {
    let p = solve_dare(a, b, q, r)?;
    let s = r + b.transpose() * &p * b;
    let k = s
        .lu()
        .solve(&(b.transpose() * &p * a))
        .ok_or(DesignError::Singular {
            context: "LQR gain (R + Bᵀ·P·B)",
        })?;
    Ok((k, p))
}

/// Relative residual of the Riccati equation at P: ‖Aᵀ·P·A − Aᵀ·P·B·(R + Bᵀ·P·B)⁻¹·Bᵀ·P·A + Q − P‖ / ‖P‖.
pub fn riccati_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let s = r + b.transpose() * p * b;
    let Some(s_inv) = s.try_inverse() else {
        return f64::INFINITY;
    };
    let rhs = a.transpose() * p * a - a.transpose() * p * b * s_inv * b.transpose() * p * a + q;
    (rhs - p).norm() / p.norm()
}

/// Spectral radius of a square matrix (largest eigenvalue modulus); NaN when an entry is not
/// finite or the Schur iteration does not converge (a mutated or diverged model must end in a
/// verdict, not in an endless loop). nalgebra's QR iteration has no exceptional shifts and
/// stalls on sampled loops with poles clustered near 1 (the quadrotor's LQR loop at 0.30,
/// 0.40, 0.55, 0.60, 0.70 kg did, at ε and 1000 sweeps per row): so the matrix is balanced
/// first (`balance`, as LAPACK does), and a stalled iteration is retried with the deflation
/// tolerance 4, 16, 64, 256·ε (each still moves an eigenvalue by about tolerance·‖M‖; the
/// radii found agree to 1e-11 where several converge).
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    if m.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let sweeps = 1000 * m.nrows().max(1);
    let balanced = balance(m);
    [1.0, 4.0, 16.0, 64.0, 256.0]
        .into_iter()
        .find_map(|tol| {
            nalgebra::linalg::Schur::try_new(balanced.clone(), tol * f64::EPSILON, sweeps)
        })
        .map_or(f64::NAN, |schur| {
            schur
                .complex_eigenvalues()
                .iter()
                .map(|c| c.norm())
                .fold(0.0, f64::max)
        })
}

/// The similarity D⁻¹·M·D, D diagonal with powers of two (exact in floating point), that
/// brings each row's and column's off-diagonal 1-norms within a factor of two of each other
/// (Parlett–Reinsch balancing): the same eigenvalues, a smaller norm for the QR iteration.
fn balance(m: &DMatrix<f64>) -> DMatrix<f64> {
    let mut b = m.clone();
    let n = b.nrows();
    let mut changed = true;
    while changed {
        changed = false;
        for i in 0..n {
            let off = |v: nalgebra::DVectorView<f64>| -> f64 {
                v.iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, x)| x.abs())
                    .sum()
            };
            let (c, r) = (
                off(b.column(i).as_view()),
                off(b.row(i).transpose().as_view()),
            );
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let (mut cs, mut rs, mut f) = (c, r, 1.0);
            while cs < rs / 2.0 {
                (cs, rs, f) = (cs * 2.0, rs / 2.0, f * 2.0);
            }
            while cs >= rs * 2.0 {
                (cs, rs, f) = (cs / 2.0, rs * 2.0, f / 2.0);
            }
            if cs + rs < 0.95 * (c + r) {
                changed = true;
                b.row_mut(i).unscale_mut(f);
                b.column_mut(i).scale_mut(f);
            }
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::three_tank::{ThreeTank, ThreeTankParams};

    #[test]
    fn dare_solution_satisfies_the_riccati_equation_and_stabilises() {
        let p = ThreeTankParams::default();
        let ss = p.steady_state_alpha(0.5, 0.4).expect("steady state");
        let (a, b) = linearise(&ThreeTank(p), &ss.x, &ss.u);
        let (ad, bd) = discretise(
            &DMatrix::from_column_slice(3, 3, a.as_slice()),
            &DMatrix::from_column_slice(3, 2, b.as_slice()),
            0.1,
        );
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e4, 1e4, 1e3]));
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e10, 1e10]));
        let (k, pm) = dlqr(&ad, &bd, &q, &r).expect("dlqr");
        let res = riccati_residual(&ad, &bd, &q, &r, &pm);
        assert!(res < 1e-10, "Riccati residual {res:e}");
        let rho = spectral_radius(&(&ad - &bd * &k));
        assert!(rho < 1.0, "closed loop spectral radius {rho}");
        // P is symmetric positive definite.
        assert!(pm.clone().cholesky().is_some());
    }

    #[test]
    fn balancing_keeps_the_eigenvalues_and_evens_the_norms() {
        // M = D·S·Λ·S⁻¹·D⁻¹: eigenvalues 0.5, 0.9, 0.999, states scaled over eight decades.
        let s = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0]);
        let lambda = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.5, 0.9, 0.999]));
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 1e4, 1e8]));
        let d_inv = d.clone().try_inverse().expect("diagonal");
        let s_inv = s.clone().try_inverse().expect("invertible");
        let m = &d * &s * &lambda * &s_inv * &d_inv;
        let b = balance(&m);
        assert!((b.trace() - 2.399).abs() < 1e-12, "trace {}", b.trace());
        for i in 0..3 {
            let c: f64 = (0..3).filter(|&j| j != i).map(|j| b[(j, i)].abs()).sum();
            let r: f64 = (0..3).filter(|&j| j != i).map(|j| b[(i, j)].abs()).sum();
            assert!(c / r < 4.0 && r / c < 4.0, "row/column {i}: {r:e} vs {c:e}");
        }
        assert!(b.norm() < 1e-3 * m.norm(), "{} vs {}", b.norm(), m.norm());
        let rho = spectral_radius(&m);
        assert!((rho - 0.999).abs() < 1e-9, "spectral radius {rho}");
    }

    #[test]
    fn linearisation_matches_finite_differences() {
        let p = ThreeTankParams::default();
        let m = ThreeTank(p);
        let x0 = SVector::<f64, 3>::new(0.5, 0.3, 0.4);
        let u0 = SVector::<f64, 2>::new(5e-5, 2e-5);
        let (a, _) = linearise(&m, &x0, &u0);
        let h = 1e-7;
        for j in 0..3 {
            let mut xp = x0;
            let mut xm = x0;
            xp[j] += h;
            xm[j] -= h;
            let fp: [f64; 3] = m.f(&xp.into(), &u0.into());
            let fm: [f64; 3] = m.f(&xm.into(), &u0.into());
            for i in 0..3 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (fd - a[(i, j)]).abs() < 1e-6 * a.amax(),
                    "A[{i},{j}] {} vs {fd}",
                    a[(i, j)]
                );
            }
        }
    }
}
