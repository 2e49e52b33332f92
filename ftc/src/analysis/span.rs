//! The rank test: do the rows of a selection matrix P lie in the row span of a Jacobian?

use nalgebra::DMatrix;
use serde::Serialize;

/// Default relative tolerance of the numerical rank: a singular value counts when it exceeds
/// this fraction of the largest one (after equilibration, see [`span_check`]).
pub const DEFAULT_RANK_TOLERANCE: f64 = 1e-10;

/// Outcome of the test rank([dF; P]) = rank(dF) at one point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpanCheck {
    /// Numerical rank of dF.
    pub rank: usize,
    /// Numerical rank of [dF; P].
    pub rank_with_selection: usize,
    /// Conditioning of dF: smallest retained singular value / largest (1 is perfect; near the
    /// tolerance the decision is fragile).
    pub condition: f64,
    /// Gap to the first dropped singular value of dF: σ_{rank+1}/σ_rank (0 when none is
    /// dropped, i.e. dF has full row rank; a clear rank decision has a gap far below 1).
    pub gap: f64,
    /// How clearly P lies in (or out of) the row span: the singular value of [dF; P] just after
    /// rank(dF), relative to the one before. Near 0 (rounding) when the condition holds; of order
    /// one when it clearly fails; in between, the decision depends on the tolerance.
    pub selection_gap: f64,
}

impl SpanCheck {
    /// Whether the selected directions lie in the row span: rank([dF; P]) = rank(dF).
    pub fn holds(&self) -> bool {
        self.rank == self.rank_with_selection
    }
}

/// Entries of a Jacobian row below this fraction of the row's largest entry are taken as the
/// rounding residue of an exact cancellation and set to zero before the columns are scaled.
/// (The ducted fan's flat output is defined by such a cancellation: its z̈ does not read F₁, up to
/// one ulp; a column of such residues would otherwise be scaled up to unit size.)
pub const ROUNDING_FLOOR: f64 = 1e-12;

/// Zeroes entries below [`ROUNDING_FLOOR`] of their row's largest, then scales the non-zero
/// columns and then the non-zero rows to unit norm.
pub(super) fn equilibrate(m: &DMatrix<f64>) -> DMatrix<f64> {
    let mut a = m.clone();
    for mut row in a.row_iter_mut() {
        let floor = ROUNDING_FLOOR * row.amax();
        row.apply(|v| {
            if v.abs() <= floor {
                *v = 0.0;
            }
        });
    }
    for mut col in a.column_iter_mut() {
        let n = col.norm();
        if n > 0.0 {
            col.unscale_mut(n);
        }
    }
    for mut row in a.row_iter_mut() {
        let n = row.norm();
        if n > 0.0 {
            row.unscale_mut(n);
        }
    }
    a
}

/// Tests whether the unit rows e₀ … e_{selected−1} lie in the row span of `df` (rows:
/// equations, columns: unknowns). Before the SVD, entries below [`ROUNDING_FLOOR`] of their row's
/// largest are zeroed, then every non-zero column of `df` is scaled to unit norm and then every
/// non-zero row: neither scaling changes whether eᵢ lies in the row span (column scaling maps eᵢ
/// to a multiple of itself), but both make the relative tolerance `rtol` meaningful when
/// unknowns and equations have very different units. Returns `None` when `df` has a non-finite
/// entry.
pub fn span_check(df: &DMatrix<f64>, selected: usize, rtol: f64) -> Option<SpanCheck> {
    if df.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (rows, cols) = df.shape();
    let a = equilibrate(df);
    let stacked = DMatrix::from_fn(rows + selected, cols, |i, j| {
        if i < rows {
            a[(i, j)]
        } else {
            f64::from(j == i - rows)
        }
    });
    let sigma = sorted_singular_values(&a);
    let sigma_s = sorted_singular_values(&stacked);
    let rank = numerical_rank(&sigma, rtol);
    let rank_with_selection = numerical_rank(&sigma_s, rtol);
    // σ_{r+1}/σ_r of a list (0 without a σ_{r+1}); for r = 0, σ₁ itself.
    let after = |s: &[f64], r: usize| match r {
        0 => s.first().copied().unwrap_or(0.0),
        r => s.get(r).map_or(0.0, |v| v / s[r - 1]),
    };
    Some(SpanCheck {
        rank,
        rank_with_selection,
        condition: if rank == 0 {
            0.0
        } else {
            sigma[rank - 1] / sigma[0]
        },
        gap: if rank == 0 { 0.0 } else { after(&sigma, rank) },
        selection_gap: after(&sigma_s, rank),
    })
}

/// Singular values, largest first.
fn sorted_singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    let mut s: Vec<f64> = m.singular_values_unordered().iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// Singular values above `rtol` times the largest.
fn numerical_rank(sigma: &[f64], rtol: f64) -> usize {
    let top = sigma.first().copied().unwrap_or(0.0);
    if top <= 0.0 {
        return 0;
    }
    sigma.iter().filter(|&&s| s > rtol * top).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_direction_in_the_span_passes_and_one_outside_fails() {
        // Rows (1, 1, 0) and (0, 1, 0): e₀ and e₁ lie in the span, e₂ does not.
        let df = DMatrix::from_row_slice(2, 3, &[1.0, 1.0, 0.0, 0.0, 1.0, 0.0]);
        let two = span_check(&df, 2, DEFAULT_RANK_TOLERANCE).expect("finite");
        assert!(two.holds(), "{two:?}");
        assert_eq!(two.rank, 2);
        assert_eq!(two.gap, 0.0);
        assert!(two.selection_gap < 1e-15, "{two:?}");
        let three = span_check(&df, 3, DEFAULT_RANK_TOLERANCE).expect("finite");
        assert!(!three.holds());
        assert_eq!(three.rank_with_selection, 3);
        assert!(three.selection_gap > 0.1, "{three:?}");
    }

    #[test]
    fn badly_scaled_units_do_not_change_the_answer() {
        // Unknown 1 in units 1e11 times smaller than unknown 0: σ₂/σ₁ of the raw matrix is
        // about 1e-11, below the tolerance, but e₀ and e₁ do lie in the span.
        let df = DMatrix::from_row_slice(2, 3, &[1.0, 1e-11, 0.0, 0.0, 1e-11, 0.0]);
        let c = span_check(&df, 2, DEFAULT_RANK_TOLERANCE).expect("finite");
        assert!(c.holds() && c.rank == 2, "{c:?}");
        // A rank drop (second row a multiple of the first) is seen with a clear gap.
        let df = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.0, 2.0, 4.0, 0.0]);
        let c = span_check(&df, 1, DEFAULT_RANK_TOLERANCE).expect("finite");
        assert_eq!(c.rank, 1);
        assert!(!c.holds() && c.gap < 1e-12, "{c:?}");
    }

    #[test]
    fn rounding_residue_is_not_scaled_up_into_a_direction() {
        // Column 2 should be zero (an exact cancellation, left as one ulp): column scaling alone
        // would make it a unit column and hide that e₁ is in the span.
        let df = DMatrix::from_row_slice(2, 3, &[1.0, 1.0, 0.0, 0.0, 1.0, 1e-17]);
        assert!(
            span_check(&df, 2, DEFAULT_RANK_TOLERANCE)
                .expect("finite")
                .holds()
        );
    }

    #[test]
    fn non_finite_jacobians_give_no_verdict() {
        let df = DMatrix::from_row_slice(1, 2, &[f64::NAN, 1.0]);
        assert!(span_check(&df, 1, DEFAULT_RANK_TOLERANCE).is_none());
    }
}
