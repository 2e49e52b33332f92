//! Analysis of flat systems from f and h alone: a numeric flatness test of candidate outputs,
//! the search over state subsets, a numeric reverse map, and isolability — read from signature
//! tables and from a structural (MSO) analysis.
//!
//! ```
//! use flatbed_ftc::analysis::{
//!     FlatnessSettings, NumericFlatSet, Region, StateSubset, jet_equations, jet_unknowns,
//!     test_flatness,
//! };
//! use flatbed_ftc::models::three_tank::{AlphaSet, ThreeTank, ThreeTankParams};
//! use flatbed_ftc::{FlatOutputSet, Jet};
//!
//! let p = ThreeTankParams::default();
//! let region = Region {
//!     x_min: [0.40, 0.05, 0.25],
//!     x_max: [0.55, 0.20, 0.38],
//!     u_min: [1e-5; 2],
//!     u_max: [1e-4; 2],
//!     u_rate_max: [1e-6; 2],
//! };
//! // z_α = (x1, x3) is flat; x2 needs ż3 and the pump flows need z̈: order 2, jets of K = 3.
//! let alpha = StateSubset::<3, 2>::new([0, 2])?;
//! let report = test_flatness(&ThreeTank(p), &alpha, &region, &FlatnessSettings::default())?;
//! assert_eq!(report.order, Some(2));
//!
//! // Its reverse map from f and h alone, against the hand-written one.
//! const NW: usize = jet_unknowns(3, 2, 3);
//! const NJ: usize = jet_equations(2, 3);
//! let numeric = NumericFlatSet::<_, _, 3, 2, 3, NW, NJ>::new(
//!     ThreeTank(p),
//!     alpha,
//!     "alpha",
//!     ["m", "m"],
//!     p.steady_state_alpha(0.5, 0.4).expect("feasible"),
//! )?
//! .with_scale([0.5; 3], [1e-4; 2])?;
//! let jet = Jet::<2, 3>::from_row_slice(&[0.45, 1e-4, 0.0, 0.35, 2e-4, 1e-6]);
//! let n = numeric.reverse(&jet).expect("converges");
//! let h = AlphaSet(p).reverse(&jet).expect("feasible");
//! assert!((n.x - h.x).amax() < 1e-12 && (n.u - h.u).amax() < 1e-15);
//! # Ok::<(), flatbed_ftc::AnalysisError>(())
//! ```
//!
//! # The jet map
//!
//! For ẋ = f(x, u) and candidate outputs z = h(x) (m = NU of them) the jet map of order r is
//!
//! ```text
//! F: w = (x, u, u̇, …, u⁽ʳ⁻¹⁾)  ↦  Z = (z, ż, …, z⁽ʳ⁾),    z⁽ᵏ⁺¹⁾ = ∂z⁽ᵏ⁾/∂w · (f, u̇, …, u⁽ʳ⁾)
//! ```
//!
//! the time derivatives of z along the trajectories, with the input derivatives as free
//! variables. It is computed exactly by nested dual numbers (one level per Lie derivative), its
//! Jacobian dF by one more level (forward mode, one pass per unknown).
//!
//! # The flatness test ([`test_flatness`])
//!
//! z is a flat output when x and u are functions of finitely many derivatives of z. Locally, by
//! the implicit function theorem, that holds near a point where the differentials dx and du are
//! combinations of dz, dż, …, dz⁽ʳ⁾: the rows of P, the selection of (x, u) among the unknowns,
//! lie in the row span of dF,
//!
//! ```text
//! rank [dF; P] = rank dF
//! ```
//!
//! tested with SVD ranks (relative tolerance [`DEFAULT_RANK_TOLERANCE`] after equilibrating
//! rows and columns, see [`span_check`]) at sampled points of a region of x, u and the input
//! derivatives, for r = 1, 2, … up to a maximum. Reported: flat or not, the smallest r, the
//! fraction of points where it holds, the failing points, and the conditioning (smallest
//! retained singular value over the largest, and the gap to the first dropped one). With m = NU
//! outputs that determine x and u, the outputs are also differentially independent (the
//! trajectories have NU free functions), so the condition is that of flatness; other output
//! counts are rejected ([`AnalysisError::OutputCount`](crate::AnalysisError::OutputCount)).
//!
//! What a sampled rank test can and cannot show:
//!
//! - It is a generic-rank test. For an analytic model the condition holds on an open dense set
//!   or nowhere; a clear majority of the samples decides between the two. Where it holds, x and
//!   u are locally smooth functions of the jet — not necessarily globally (branches such as
//!   θ and θ + π, or the sign of the thrust, are not seen).
//! - Singular sets (a car at zero speed, a quadrotor at zero thrust) have measure zero: random
//!   samples essentially never hit them. Test such configurations explicitly with
//!   [`check_points`]. Note that the points live in jet space: a car at v = 0 with v̇ ≠ 0 is
//!   regular at a higher order.
//! - "Not flat up to r_max" does not exclude flatness at a higher order, nor flatness with
//!   outputs that also read u and its derivatives; only state outputs z = h(x) are tested.
//! - Near a singular set the decision depends on the tolerance: the reported conditioning and
//!   gap say how clear it was.
//! - Models that are only piecewise analytic (the three-tank's sgn and √) can be flat in one
//!   regime and not in another; the region should stay in one regime (levels ordered).
//!
//! # The numeric reverse map ([`NumericFlatSet`])
//!
//! Solves F(w) = Z for w by Newton's method with minimum-norm least-squares steps, so a user's
//! system needs only f and h; allocation-free, warm-started from the last tick.
//!
//! # Isolability ([`IsolabilityReport`], [`StructuralModel`])
//!
//! Detectable, isolable and ambiguous faults of a signature table (with a precise reading of
//! `Either` cells), the difference between two tables, and — independently of any flat-output
//! set — the MSO sets of the structural model of f with its sensors and measured inputs.
//!
//! # Sensitivities ([`sensitivities`])
//!
//! How far each residual moves in steady state per unit of a constant fault, at operating
//! points: with the thresholds, the smallest fault a fixed-threshold test detects.
//!
//! # Disturbances ([`DisturbanceProblem`])
//!
//! Which faults the residuals tell apart from which declared disturbance (unknown input),
//! structurally and numerically at operating points, and which candidate sensor would change
//! that.

mod disturbance;
mod flatness;
mod isolability;
mod jet_map;
mod numeric_set;
mod outputs;
mod region;
mod sensitivity;
mod span;
mod structural;

pub use disturbance::{
    CandidateSensor, DisturbanceChannel, DisturbancePair, DisturbanceProblem, DisturbanceReport,
    NumericVerdict, PairVerdict, SensorVerdict, UnknownInputs,
};
pub use flatness::{
    Candidate, CandidateTable, FlatnessReport, FlatnessSettings, OrderCheck, PointCheck,
    candidate_table, check_points, test_flatness,
};
pub use isolability::{IsolabilityDiff, IsolabilityReport};
pub use jet_map::MAX_ORDER;
pub use numeric_set::{
    FixedSvd, NewtonSettings, NumericFlatSet, NumericSolution, Sizes, SvdParts, jet_equations,
    jet_unknowns,
};
pub use outputs::{Outputs, SetOutputs, StateSubset};
pub use region::{Region, Sample};
pub use sensitivity::{Sensitivities, sensitivities};
pub use span::{DEFAULT_RANK_TOLERANCE, ROUNDING_FLOOR, SpanCheck, span_check};
pub use structural::{Equation, EquationKind, MAX_STRUCTURE, StructuralAnalysis, StructuralModel};
