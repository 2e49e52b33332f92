//! A flat-output set whose reverse map is solved numerically from f and h alone.

use crate::analysis::jet_map::{JetMap, MAX_ORDER};
use crate::analysis::outputs::Outputs;
use crate::error::{AnalysisError, FlatError};
use crate::flat::{FlatOutputSet, FlatPoint, Model, Scalar};
use crate::jet::Jet;
use nalgebra::allocator::Allocator;
use nalgebra::{
    Cholesky, Const, DefaultAllocator, DimDiff, DimMin, DimSub, SMatrix, SVD, SVector, U1,
};

/// Number of unknowns of the jet equations of a set with jets of `k` entries:
/// NX + NU·(K − 1) (states, inputs and the input derivatives up to u⁽ᴷ⁻²⁾).
pub const fn jet_unknowns(nx: usize, nu: usize, k: usize) -> usize {
    nx + nu * (k - 1)
}

/// Number of jet equations of a set with `nu` outputs and jets of `k` entries: NU·K.
pub const fn jet_equations(nu: usize, k: usize) -> usize {
    nu * k
}

/// Settings of the Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when a step changes no unknown w_j by more than `tolerance`·(|w_j| + scale_j).
    /// Default 1e-10.
    pub tolerance: f64,
    /// Iterations (Jacobian evaluations) before giving up. Default 50.
    pub max_iterations: usize,
    /// Singular values of the scaled Jacobian below this fraction of the largest are treated as
    /// zero in the least-squares step. Default 1e-12.
    pub rank_tolerance: f64,
    /// A state or input counts as determined when its (scaled) direction is at most this far
    /// from the row span of the Jacobian (distance of a unit vector, 0..1). Default 1e-6.
    pub determined_tolerance: f64,
    /// Step halvings tried when a full step does not reduce the scaled residual. Default 20.
    pub max_halvings: usize,
    /// A step no larger than this (same scaled measure as `tolerance`) may be followed by a chord
    /// step with the same Jacobian instead of a new one; the singularity check then uses a
    /// Jacobian evaluated this close to the answer. Default 1e-6.
    pub jacobian_reuse: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 50,
            rank_tolerance: 1e-12,
            determined_tolerance: 1e-6,
            max_halvings: 20,
            jacobian_reuse: 1e-6,
        }
    }
}

/// A converged solution of the jet equations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericSolution<const NW: usize> {
    /// The unknowns w = (x, u, u̇, …, u⁽ᴷ⁻²⁾), in the units of x, u and u per s^k.
    pub w: SVector<f64, NW>,
    /// Newton iterations (Jacobian evaluations) it took.
    pub iterations: usize,
}

/// U (R × R), the singular values σ (R, unordered) and Vᵀ (R × C) of an R × C matrix.
pub type SvdParts<const R: usize, const C: usize> =
    (SMatrix<f64, R, R>, SVector<f64, R>, SMatrix<f64, R, C>);

/// Sizes R × C (R ≤ C) at which nalgebra's stack-allocated SVD is available: implemented for
/// every such pair within nalgebra's typenum range (both ≤ 127).
pub trait FixedSvd<const R: usize, const C: usize> {
    /// U, the singular values (unordered) and Vᵀ of a finite `m`, or `None` when the iteration
    /// does not converge.
    fn svd(m: SMatrix<f64, R, C>) -> Option<SvdParts<R, C>>;
}

/// The marker type that carries [`FixedSvd`] for R × C.
#[derive(Debug, Clone, Copy)]
pub struct Sizes<const R: usize, const C: usize>;

impl<const R: usize, const C: usize> FixedSvd<R, C> for Sizes<R, C>
where
    Const<R>: DimMin<Const<C>, Output = Const<R>> + DimSub<U1>,
    DefaultAllocator: Allocator<DimDiff<Const<R>, U1>>,
{
    fn svd(m: SMatrix<f64, R, C>) -> Option<SvdParts<R, C>> {
        let s =
            SVD::<f64, Const<R>, Const<C>>::try_new_unordered(m, true, true, f64::EPSILON, 10_000)?;
        Some((s.u?, s.singular_values, s.v_t?))
    }
}

/// A [`FlatOutputSet`] of model `M` and outputs `H` whose reverse map solves the jet equations
/// numerically: a user's system needs only f and h.
///
/// Sizes: `NX` states, `NU` inputs and outputs, jets of `K` entries (z … z⁽ᴷ⁻¹⁾), `NW` =
/// [`jet_unknowns`]`(NX, NU, K)` unknowns and `NJ` = [`jet_equations`]`(NU, K)` equations
/// (stable Rust cannot compute them from the others in a type; [`new`](Self::new) checks them).
///
/// The jet equations F(w) = Z (see [the analysis module](crate::analysis)) are solved for the
/// unknowns w = (x, u, u̇, …, u⁽ᴷ⁻²⁾) by Newton's method with the Jacobian from automatic
/// differentiation. There are NX + NU·(K − 1) unknowns for NU·K equations, so some input
/// derivatives are not determined (for state outputs, e.g. u̇2 for z_α of the three-tank): each
/// step is the minimum-norm least-squares solution (in scaled unknowns), which leaves the
/// undetermined components where they were. After convergence the map checks that every state
/// and input is determined (its direction lies in the row span of the Jacobian); where it is
/// not — a singular point such as zero thrust — it returns [`FlatError::Singular`] instead of an
/// arbitrary minimum-norm answer.
///
/// Convergence: a step below the tolerance; a small step (below `jacobian_reuse`) may be
/// followed by one chord step with the same factorisation instead of a new Jacobian. Warm-started
/// from the last tick's answer (input derivatives set to zero) it takes two iterations on the
/// three-tank and quadrotor references, three or fewer from a nominal point.
///
/// Cost per iteration: NX + NU·(K − 1) forward passes of the jet map with nested duals, one or
/// two primal evaluations and one factorisation of the NU·K × (NX + NU·(K − 1)) Jacobian
/// (Cholesky of A·Aᵀ when it is well-conditioned, SVD otherwise), all on the stack: no heap
/// allocation, so the map can run in the FTC tick. Measured (benches/numeric_flat.rs, warm):
/// about 5 µs for the three-tank, about 200 µs for the quadrotor — about a hundred resp. a
/// thousand times the hand-written maps; the jet map's nested duals cost about 3ʳ per operation of f.
#[derive(Debug, Clone)]
pub struct NumericFlatSet<
    M,
    H,
    const NX: usize,
    const NU: usize,
    const K: usize,
    const NW: usize,
    const NJ: usize,
> {
    model: M,
    outputs: H,
    name: &'static str,
    output_units: [&'static str; NU],
    nominal: SVector<f64, NW>,
    scale: SVector<f64, NW>,
    /// Σⱼ |∂Fᵢ/∂wⱼ|·scaleⱼ at the nominal point (0 where that row does not depend on w there).
    row_scale: SVector<f64, NJ>,
    settings: NewtonSettings,
}

impl<M, H, const NX: usize, const NU: usize, const K: usize, const NW: usize, const NJ: usize>
    NumericFlatSet<M, H, NX, NU, K, NW, NJ>
where
    M: Model<NX, NU>,
    H: Outputs<NX, NU>,
    Sizes<NJ, NW>: FixedSvd<NJ, NW>,
{
    /// The set named `name` (used in residual names) with outputs `outputs` of `model`, in
    /// `output_units`. `nominal` is where [`reverse`](FlatOutputSet::reverse) starts Newton when
    /// no guess is given (with zero input derivatives). Unknown scales default to 1 (in each
    /// unknown's SI unit); see [`with_scale`](Self::with_scale).
    pub fn new(
        model: M,
        outputs: H,
        name: &'static str,
        output_units: [&'static str; NU],
        nominal: FlatPoint<NX, NU>,
    ) -> Result<Self, AnalysisError> {
        let dim = |name, expected: usize, got: usize| {
            if expected == got {
                Ok(())
            } else {
                Err(AnalysisError::Dimension {
                    name,
                    expected,
                    got,
                })
            }
        };
        if K < 2 || K - 1 > MAX_ORDER {
            return Err(AnalysisError::Order {
                order: K.saturating_sub(1),
                max: MAX_ORDER,
            });
        }
        dim("NW = NX + NU·(K − 1)", jet_unknowns(NX, NU, K), NW)?;
        dim("NJ = NU·K", jet_equations(NU, K), NJ)?;
        if NJ > NW {
            return Err(AnalysisError::TooLarge {
                what: "jet equations NU·K (at most the unknowns, i.e. NU ≤ NX)",
                size: NJ,
                max: NW,
            });
        }
        if nominal
            .x
            .iter()
            .chain(nominal.u.iter())
            .any(|v| !v.is_finite())
        {
            return Err(AnalysisError::BadSetting {
                name: "nominal point",
                value: f64::NAN,
                why: "finite states and inputs",
            });
        }
        let mut set = Self {
            model,
            outputs,
            name,
            output_units,
            nominal: prolong(&nominal),
            scale: SVector::repeat(1.0),
            row_scale: SVector::zeros(),
            settings: NewtonSettings::default(),
        };
        set.row_scale = set.nominal_row_scale()?;
        Ok(set)
    }

    /// The equations' scales Σⱼ |∂Fᵢ/∂wⱼ|·scaleⱼ at the nominal point. They are fixed, not
    /// recomputed per iteration, so that a row which loses its sensitivity at a singular point
    /// (zero thrust) shows up as a small singular value instead of being scaled back up.
    fn nominal_row_scale(&self) -> Result<SVector<f64, NJ>, AnalysisError> {
        let map = JetMap::<M, H, NX, NU, NU>::validated(&self.model, &self.outputs, K - 1);
        let mut z = SVector::<f64, NJ>::zeros();
        let mut rows = SVector::<f64, NJ>::zeros();
        let mut finite = true;
        map.jacobian::<NW>(self.nominal.as_slice(), z.as_mut_slice(), |r, c, d| {
            finite &= d.is_finite();
            rows[r] += d.abs() * self.scale[c];
        });
        if finite && z.iter().all(|v| v.is_finite()) {
            Ok(rows)
        } else {
            Err(AnalysisError::BadSetting {
                name: "nominal point",
                value: f64::NAN,
                why: "the jet map and its Jacobian must be finite there",
            })
        }
    }

    /// Typical magnitudes of the states and inputs (their units; input derivative k gets the
    /// input's scale per s^k). They weigh the minimum-norm step and set the absolute part of the
    /// convergence test, so give them when unknowns are far from 1 (pump flows of 1e-4 m³/s).
    pub fn with_scale(
        mut self,
        x_scale: [f64; NX],
        u_scale: [f64; NU],
    ) -> Result<Self, AnalysisError> {
        if let Some(&v) = x_scale
            .iter()
            .chain(&u_scale)
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return Err(AnalysisError::BadSetting {
                name: "scale",
                value: v,
                why: "positive and finite",
            });
        }
        for (j, s) in self.scale.iter_mut().enumerate() {
            *s = if j < NX {
                x_scale[j]
            } else {
                u_scale[(j - NX) % NU]
            };
        }
        self.row_scale = self.nominal_row_scale()?;
        Ok(self)
    }

    /// Replaces the Newton settings: tolerances in (0, 1), at least one iteration, a
    /// non-negative Jacobian reuse threshold.
    pub fn with_settings(mut self, settings: NewtonSettings) -> Result<Self, AnalysisError> {
        let unit = [
            ("Newton tolerance", settings.tolerance),
            ("rank tolerance", settings.rank_tolerance),
            ("determined tolerance", settings.determined_tolerance),
        ];
        if let Some(&(name, value)) = unit.iter().find(|(_, v)| !(*v > 0.0 && *v < 1.0)) {
            return Err(AnalysisError::BadSetting {
                name,
                value,
                why: "in (0, 1)",
            });
        }
        if settings.max_iterations == 0 {
            return Err(AnalysisError::BadSetting {
                name: "maximum Newton iterations",
                value: 0.0,
                why: "at least 1",
            });
        }
        if settings.jacobian_reuse.is_nan() || settings.jacobian_reuse < 0.0 {
            return Err(AnalysisError::BadSetting {
                name: "Jacobian reuse threshold",
                value: settings.jacobian_reuse,
                why: "non-negative",
            });
        }
        self.settings = settings;
        Ok(self)
    }

    /// Solves the jet equations for `jet`, starting at `guess` (its states and inputs, zero
    /// input derivatives) or, without a guess, at the nominal point: what
    /// [`reverse_near`](FlatOutputSet::reverse_near) and [`reverse`](FlatOutputSet::reverse)
    /// do, with the iteration count.
    pub fn solve(
        &self,
        jet: &Jet<NU, K>,
        guess: Option<&FlatPoint<NX, NU>>,
    ) -> Result<NumericSolution<NW>, FlatError> {
        match guess {
            Some(g) => self.solve_from(jet, &prolong(g)),
            None => self.solve_from(jet, &self.nominal),
        }
    }

    /// Solves the jet equations for `jet`, starting at the unknowns `start` (e.g. the last
    /// solution's w, input derivatives included).
    pub fn solve_from(
        &self,
        jet: &Jet<NU, K>,
        start: &SVector<f64, NW>,
    ) -> Result<NumericSolution<NW>, FlatError> {
        let st = &self.settings;
        let map = JetMap::<M, H, NX, NU, NU>::validated(&self.model, &self.outputs, K - 1);
        let target = SVector::<f64, NJ>::from_fn(|i, _| jet[(i % NU, i / NU)]);
        if target.iter().any(|v| !v.is_finite()) {
            return Err(FlatError::NonFinite { quantity: "jet" });
        }
        let mut w = *start;
        let mut z = SVector::<f64, NJ>::zeros();
        let mut jac = SMatrix::<f64, NJ, NW>::zeros();
        let mut residual = f64::INFINITY;
        for iteration in 1..=st.max_iterations {
            map.jacobian::<NW>(w.as_slice(), z.as_mut_slice(), |r, c, d| jac[(r, c)] = d);
            if jac.iter().chain(z.iter()).any(|v| !v.is_finite()) {
                return Err(FlatError::NonFinite {
                    quantity: "jet map or its Jacobian",
                });
            }
            // Scaled unknowns (columns × scale) and rows divided by their nominal scale (by
            // this iteration's where the nominal one is zero).
            let mut a = jac;
            for (mut col, s) in a.column_iter_mut().zip(self.scale.iter()) {
                col *= *s;
            }
            let row_scale = SVector::<f64, NJ>::from_fn(|i, _| {
                let s = if self.row_scale[i] > 0.0 {
                    self.row_scale[i]
                } else {
                    a.row(i).abs().sum()
                };
                if s > 0.0 { s } else { 1.0 }
            });
            for (mut row, s) in a.row_iter_mut().zip(row_scale.iter()) {
                row /= *s;
            }
            let scaled = |z: &SVector<f64, NJ>| (target - z).component_div(&row_scale);
            let b = scaled(&z);
            residual = b.amax();
            let factor =
                Factor::<NJ, NW>::new(a, st.rank_tolerance).ok_or(FlatError::NotConverged {
                    iterations: iteration,
                    residual,
                })?;
            let step = |b: &SVector<f64, NJ>| factor.step(b).component_mul(&self.scale);
            let size = |d: &SVector<f64, NW>, w: &SVector<f64, NW>| {
                (0..NW)
                    .map(|j| d[j].abs() / (w[j].abs() + self.scale[j]))
                    .fold(0.0, f64::max)
            };
            let full = step(&b);
            let full_size = size(&full, &w);
            if full_size <= st.tolerance {
                w += full;
                return self.finish(w, iteration, &factor);
            }
            // Backtracking on the scaled residual (row scales of this iteration).
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..=st.max_halvings {
                let trial = w + full * alpha;
                map.eval::<f64, NW>(trial.as_slice(), z.as_mut_slice());
                let r = scaled(&z);
                if r.iter().all(|v| v.is_finite()) && r.amax() < residual {
                    accepted = Some((trial, r));
                    break;
                }
                alpha *= 0.5;
            }
            let Some((trial, r)) = accepted else {
                return Err(FlatError::NotConverged {
                    iterations: iteration,
                    residual,
                });
            };
            w = trial;
            // After a small full step, a chord step with this iteration's SVD: if it is already
            // below the tolerance, take it and stop without another Jacobian.
            if alpha == 1.0 && full_size <= st.jacobian_reuse {
                let chord = step(&r);
                if size(&chord, &w) <= st.tolerance {
                    w += chord;
                    return self.finish(w, iteration, &factor);
                }
            }
        }
        Err(FlatError::NotConverged {
            iterations: st.max_iterations,
            residual,
        })
    }

    /// Checks the converged point: finite, and every state and input determined by the jet
    /// (its scaled direction in the row span of the last Jacobian).
    fn finish(
        &self,
        w: SVector<f64, NW>,
        iterations: usize,
        factor: &Factor<NJ, NW>,
    ) -> Result<NumericSolution<NW>, FlatError> {
        if w.iter().any(|v| !v.is_finite()) {
            return Err(FlatError::NonFinite {
                quantity: "solution of the jet equations",
            });
        }
        let worst = (0..NX + NU)
            .map(|j| factor.distance_from_row_span(j))
            .fold(0.0, f64::max);
        if worst > self.settings.determined_tolerance {
            return Err(FlatError::Singular {
                quantity: "distance of a state or input from the jet Jacobian's row span",
                value: worst,
            });
        }
        Ok(NumericSolution { w, iterations })
    }
}

/// Smallest ratio of the Cholesky factor's diagonal entries (min/max) at which the normal
/// equations are trusted; below it (A far from well-conditioned full row rank) the SVD is used.
const GRAM_MIN_RATIO: f64 = 1e-4;

/// A factorisation of the scaled Jacobian A (NJ × NW) for minimum-norm steps Δ = A⁺·b: the
/// Cholesky factor of A·Aᵀ when A has well-conditioned full row rank (the usual case at regular
/// points, several times cheaper), otherwise the SVD with singular values below `rank_tolerance`
/// of the largest treated as zero.
enum Factor<const NJ: usize, const NW: usize> {
    /// A and the Cholesky factor of A·Aᵀ: Δ = Aᵀ·(A·Aᵀ)⁻¹·b.
    Gram {
        a: SMatrix<f64, NJ, NW>,
        chol: Cholesky<f64, Const<NJ>>,
    },
    /// U, σ, Vᵀ and the threshold below which σ counts as zero.
    Svd { parts: SvdParts<NJ, NW>, eps: f64 },
}

impl<const NJ: usize, const NW: usize> Factor<NJ, NW>
where
    Sizes<NJ, NW>: FixedSvd<NJ, NW>,
{
    fn new(a: SMatrix<f64, NJ, NW>, rank_tolerance: f64) -> Option<Self> {
        if let Some(chol) = Cholesky::new(a * a.transpose()) {
            let d = chol.l_dirty().diagonal();
            if d.min() >= GRAM_MIN_RATIO * d.max() {
                return Some(Self::Gram { a, chol });
            }
        }
        let parts = Sizes::<NJ, NW>::svd(a)?;
        let eps = rank_tolerance * parts.1.max();
        Some(Self::Svd { parts, eps })
    }

    /// The minimum-norm least-squares solution of A·Δ = b.
    fn step(&self, b: &SVector<f64, NJ>) -> SVector<f64, NW> {
        match self {
            Self::Gram { a, chol } => a.transpose() * chol.solve(b),
            Self::Svd {
                parts: (u, sigma, v_t),
                eps,
            } => {
                let ub = u.transpose() * b;
                let t = SVector::<f64, NJ>::from_fn(|k, _| {
                    if sigma[k] > *eps {
                        ub[k] / sigma[k]
                    } else {
                        0.0
                    }
                });
                v_t.transpose() * t
            }
        }
    }

    /// Distance of the unit vector e_j from the row span of A (0 when unknown j is determined).
    fn distance_from_row_span(&self, j: usize) -> f64 {
        let in_span = match self {
            Self::Gram { a, chol } => {
                let col = a.column(j).into_owned();
                col.dot(&chol.solve(&col))
            }
            Self::Svd {
                parts: (_, sigma, v_t),
                eps,
            } => (0..NJ)
                .filter(|&k| sigma[k] > *eps)
                .map(|k| v_t[(k, j)] * v_t[(k, j)])
                .sum(),
        };
        (1.0 - in_span).max(0.0).sqrt()
    }
}

/// w = (x, u, 0, …, 0): a flat point with zero input derivatives.
fn prolong<const NX: usize, const NU: usize, const NW: usize>(
    p: &FlatPoint<NX, NU>,
) -> SVector<f64, NW> {
    SVector::from_fn(|j, _| {
        if j < NX {
            p.x[j]
        } else if j < NX + NU {
            p.u[j - NX]
        } else {
            0.0
        }
    })
}

impl<const NW: usize> NumericSolution<NW> {
    /// The states and inputs, (x, u) = the first NX + NU unknowns.
    pub fn point<const NX: usize, const NU: usize>(&self) -> FlatPoint<NX, NU> {
        FlatPoint {
            x: SVector::from_fn(|i, _| self.w[i]),
            u: SVector::from_fn(|j, _| self.w[NX + j]),
        }
    }
}

impl<M, H, const NX: usize, const NU: usize, const K: usize, const NW: usize, const NJ: usize>
    FlatOutputSet<NX, NU, K> for NumericFlatSet<M, H, NX, NU, K, NW, NJ>
where
    M: Model<NX, NU> + Send + Sync,
    H: Outputs<NX, NU> + Send + Sync,
    Sizes<NJ, NW>: FixedSvd<NJ, NW>,
{
    fn name(&self) -> &'static str {
        self.name
    }
    fn output_units(&self) -> [&'static str; NU] {
        self.output_units
    }
    fn h<T: Scalar>(&self, x: &[T; NX]) -> [T; NU] {
        self.outputs.h(x)
    }
    /// Newton from the nominal point.
    fn reverse(&self, jet: &Jet<NU, K>) -> Result<FlatPoint<NX, NU>, FlatError> {
        self.solve(jet, None).map(|s| s.point())
    }
    /// Newton from the guess (its states and inputs, zero input derivatives).
    fn reverse_near(
        &self,
        jet: &Jet<NU, K>,
        guess: &FlatPoint<NX, NU>,
    ) -> Result<FlatPoint<NX, NU>, FlatError> {
        self.solve(jet, Some(guess)).map(|s| s.point())
    }
}
