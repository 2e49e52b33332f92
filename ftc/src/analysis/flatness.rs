//! The numeric flatness test of candidate outputs, and the search over state subsets.

use crate::analysis::jet_map::{JetMap, MAX_ORDER};
use crate::analysis::outputs::{Outputs, StateSubset};
use crate::analysis::region::{Region, Sample};
use crate::analysis::span::{DEFAULT_RANK_TOLERANCE, SpanCheck, span_check};
use crate::error::AnalysisError;
use crate::flat::Model;
use nalgebra::DMatrix;
use std::fmt;

/// Capacity of the stack buffers of the offline jet map: unknowns NX + NU·r and jet entries
/// NZ·(r + 1) must not exceed it.
const OFFLINE_CAPACITY: usize = 64;

/// How the flatness test samples and decides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatnessSettings {
    /// Highest jet order r tried (z up to z⁽ʳ⁾), 1..=[`MAX_ORDER`]. Default 5.
    pub max_order: usize,
    /// Sample points per order. Default 12.
    pub samples: usize,
    /// Seed of the sample generator. Default 1.
    pub seed: u64,
    /// Relative tolerance of the numerical rank (see [`span_check`]). Default
    /// [`DEFAULT_RANK_TOLERANCE`] = 1e-10.
    pub rank_tolerance: f64,
    /// Fraction of the samples at which the rank condition must hold for the candidate to count
    /// as flat at that order. Default 0.5: for an analytic model the condition holds either on
    /// an open dense set or nowhere, so any clear majority separates the two.
    pub min_fraction: f64,
    /// Stop sampling an order once `min_fraction` can no longer be reached. Default true.
    pub early_exit: bool,
}

impl Default for FlatnessSettings {
    fn default() -> Self {
        Self {
            max_order: 5,
            samples: 12,
            seed: 1,
            rank_tolerance: DEFAULT_RANK_TOLERANCE,
            min_fraction: 0.5,
            early_exit: true,
        }
    }
}

impl FlatnessSettings {
    fn validate(&self) -> Result<(), AnalysisError> {
        if self.max_order == 0 || self.max_order > MAX_ORDER {
            return Err(AnalysisError::Order {
                order: self.max_order,
                max: MAX_ORDER,
            });
        }
        let bad = |name, value, why| Err(AnalysisError::BadSetting { name, value, why });
        if self.samples == 0 {
            return bad("samples", 0.0, "at least one sample");
        }
        if !(self.rank_tolerance > 0.0 && self.rank_tolerance < 1.0) {
            return bad("rank tolerance", self.rank_tolerance, "in (0, 1)");
        }
        if !(self.min_fraction > 0.0 && self.min_fraction <= 1.0) {
            return bad("minimum fraction", self.min_fraction, "in (0, 1]");
        }
        Ok(())
    }
}

/// The rank test at one point of jet space.
#[derive(Debug, Clone, PartialEq)]
pub struct PointCheck<const NX: usize, const NU: usize> {
    /// The point.
    pub sample: Sample<NX, NU>,
    /// The test, or `None` when the jet map's Jacobian is not finite there (e.g. the derivative
    /// of a square root at zero).
    pub check: Option<SpanCheck>,
}

impl<const NX: usize, const NU: usize> PointCheck<NX, NU> {
    /// Whether states and inputs are determined by the jet at this point.
    pub fn holds(&self) -> bool {
        self.check.is_some_and(|c| c.holds())
    }
}

/// The test at one order r over the sampled points.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderCheck<const NX: usize, const NU: usize> {
    /// The order r (jets z … z⁽ʳ⁾).
    pub order: usize,
    /// Points evaluated (fewer than the samples after an early exit).
    pub evaluated: usize,
    /// Points where the condition holds.
    pub holding: usize,
    /// The points where it does not hold.
    pub failing: Vec<PointCheck<NX, NU>>,
    /// Worst conditioning (smallest σ_rank/σ_max) among the points where it holds.
    pub worst_condition: f64,
    /// Largest [`selection_gap`](SpanCheck::selection_gap) among the points where it holds
    /// (near 0: a clear decision).
    pub worst_selection_gap: f64,
}

impl<const NX: usize, const NU: usize> OrderCheck<NX, NU> {
    /// Fraction of the evaluated points where the condition holds.
    pub fn fraction(&self) -> f64 {
        if self.evaluated == 0 {
            0.0
        } else {
            self.holding as f64 / self.evaluated as f64
        }
    }
}

/// The flatness test of one candidate: the orders tried, the smallest at which states and
/// inputs are functions of the outputs' jets.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatnessReport<const NX: usize, const NU: usize> {
    /// The candidate's label (e.g. `"(x1, x3)"`).
    pub label: String,
    /// The smallest order r at which the condition holds at ≥ `min_fraction` of the samples;
    /// `None`: not at any order up to `max_order`.
    pub order: Option<usize>,
    /// Every order tried, lowest first.
    pub orders: Vec<OrderCheck<NX, NU>>,
}

impl<const NX: usize, const NU: usize> FlatnessReport<NX, NU> {
    /// Flat (at some order up to `max_order`, at the sampled points).
    pub fn is_flat(&self) -> bool {
        self.order.is_some()
    }

    /// The deciding order's check: the smallest order that holds, or the highest tried.
    pub fn decisive(&self) -> Option<&OrderCheck<NX, NU>> {
        self.orders.last()
    }

    /// Fraction of the sampled points where the condition holds at the deciding order.
    pub fn fraction(&self) -> f64 {
        self.decisive().map_or(0.0, OrderCheck::fraction)
    }
}

/// Tests whether the states and inputs of `model` are functions of the jets of `outputs`
/// (z, ż, …, z⁽ʳ⁾) for r = 1, 2, … up to `settings.max_order`: at each order, at
/// `settings.samples` points of `region` (x, u and the input derivatives), the Jacobian dF of the
/// jet map is built by automatic differentiation and the rows selecting x and u must lie in its
/// row span (see [`span_check`]). Stops at the first order that holds at ≥ `min_fraction` of
/// the points. Errors: a number of outputs other than NU (a flat output has one component per
/// input), bad settings or region, or sizes beyond the offline buffers (NX + NU·r ≤ 64).
pub fn test_flatness<M, H, const NX: usize, const NU: usize, const NZ: usize>(
    model: &M,
    outputs: &H,
    region: &Region<NX, NU>,
    settings: &FlatnessSettings,
) -> Result<FlatnessReport<NX, NU>, AnalysisError>
where
    M: Model<NX, NU>,
    H: Outputs<NX, NZ>,
{
    if NZ != NU {
        return Err(AnalysisError::OutputCount {
            outputs: NZ,
            inputs: NU,
        });
    }
    settings.validate()?;
    region.validate()?;
    let label = outputs.label(&model.state_names());
    let mut orders = Vec::new();
    for order in 1..=settings.max_order {
        let points = region.samples(settings.samples, order, settings.seed + order as u64);
        let need = (settings.min_fraction * points.len() as f64).ceil() as usize;
        let map = JetMap::new(model, outputs, order, OFFLINE_CAPACITY)?;
        let mut check = OrderCheck {
            order,
            evaluated: 0,
            holding: 0,
            failing: Vec::new(),
            worst_condition: 1.0,
            worst_selection_gap: 0.0,
        };
        for (i, sample) in points.into_iter().enumerate() {
            if settings.early_exit && check.holding + (settings.samples - i) < need {
                break;
            }
            let p = point_check(&map, sample, settings.rank_tolerance);
            record(&mut check, p);
        }
        let holds = check.holding >= need;
        orders.push(check);
        if holds {
            return Ok(FlatnessReport {
                label,
                order: Some(order),
                orders,
            });
        }
    }
    Ok(FlatnessReport {
        label,
        order: None,
        orders,
    })
}

/// The rank test of `outputs` at order `order` at caller-given points, e.g. the singular
/// configurations a random sample never hits (a car at zero speed, a quadrotor at zero thrust).
pub fn check_points<M, H, const NX: usize, const NU: usize, const NZ: usize>(
    model: &M,
    outputs: &H,
    order: usize,
    points: &[Sample<NX, NU>],
    rank_tolerance: f64,
) -> Result<OrderCheck<NX, NU>, AnalysisError>
where
    M: Model<NX, NU>,
    H: Outputs<NX, NZ>,
{
    if NZ != NU {
        return Err(AnalysisError::OutputCount {
            outputs: NZ,
            inputs: NU,
        });
    }
    let map = JetMap::new(model, outputs, order, OFFLINE_CAPACITY)?;
    let mut check = OrderCheck {
        order,
        evaluated: 0,
        holding: 0,
        failing: Vec::new(),
        worst_condition: 1.0,
        worst_selection_gap: 0.0,
    };
    for p in points {
        record(&mut check, point_check(&map, p.clone(), rank_tolerance));
    }
    Ok(check)
}

fn record<const NX: usize, const NU: usize>(check: &mut OrderCheck<NX, NU>, p: PointCheck<NX, NU>) {
    check.evaluated += 1;
    match p.check {
        Some(c) if c.holds() => {
            check.holding += 1;
            check.worst_condition = check.worst_condition.min(c.condition);
            check.worst_selection_gap = check.worst_selection_gap.max(c.selection_gap);
        }
        _ => check.failing.push(p),
    }
}

fn point_check<M, H, const NX: usize, const NU: usize, const NZ: usize>(
    map: &JetMap<'_, M, H, NX, NU, NZ>,
    sample: Sample<NX, NU>,
    rank_tolerance: f64,
) -> PointCheck<NX, NU>
where
    M: Model<NX, NU>,
    H: Outputs<NX, NZ>,
{
    let n = map.unknowns();
    let ne = map.entries();
    let mut w = [0.0; OFFLINE_CAPACITY];
    sample.prolonged(&mut w[..n]);
    let mut values = [0.0; OFFLINE_CAPACITY];
    let mut df = DMatrix::<f64>::zeros(ne, n);
    map.jacobian::<OFFLINE_CAPACITY>(&w[..n], &mut values[..ne], |r, c, d| df[(r, c)] = d);
    let finite = values[..ne].iter().all(|v| v.is_finite());
    PointCheck {
        sample,
        check: if finite {
            span_check(&df, NX + NU, rank_tolerance)
        } else {
            None
        },
    }
}

/// A candidate that the search can test: every [`Outputs`] with one output per input, type-erased
/// so that candidates of different types can share a list.
pub trait Candidate<M, const NX: usize, const NU: usize> {
    /// [`test_flatness`] of this candidate.
    fn test(
        &self,
        model: &M,
        region: &Region<NX, NU>,
        settings: &FlatnessSettings,
    ) -> Result<FlatnessReport<NX, NU>, AnalysisError>;
}

impl<M: Model<NX, NU>, H: Outputs<NX, NU>, const NX: usize, const NU: usize> Candidate<M, NX, NU>
    for H
{
    fn test(
        &self,
        model: &M,
        region: &Region<NX, NU>,
        settings: &FlatnessSettings,
    ) -> Result<FlatnessReport<NX, NU>, AnalysisError> {
        test_flatness(model, self, region, settings)
    }
}

/// The candidate table: one flatness report per candidate, every subset of NU states first (in
/// lexicographic order of the state indices), then the caller's extra candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateTable<const NX: usize, const NU: usize> {
    /// One report per candidate.
    pub rows: Vec<FlatnessReport<NX, NU>>,
}

impl<const NX: usize, const NU: usize> CandidateTable<NX, NU> {
    /// The flat candidates.
    pub fn flat(&self) -> impl Iterator<Item = &FlatnessReport<NX, NU>> {
        self.rows.iter().filter(|r| r.is_flat())
    }

    /// The report of the candidate labelled `label`.
    pub fn row(&self, label: &str) -> Option<&FlatnessReport<NX, NU>> {
        self.rows.iter().find(|r| r.label == label)
    }
}

/// Tests every subset of NU of the NX states as flat outputs (C(NX, NU) candidates, each with
/// [`test_flatness`]; cost ∝ C(NX, NU)·samples·Σ_r (NX + NU·r)·3ʳ), then `extra`.
pub fn candidate_table<M, const NX: usize, const NU: usize>(
    model: &M,
    region: &Region<NX, NU>,
    settings: &FlatnessSettings,
    extra: &[&dyn Candidate<M, NX, NU>],
) -> Result<CandidateTable<NX, NU>, AnalysisError>
where
    M: Model<NX, NU>,
{
    let mut rows = Vec::new();
    if NU <= NX {
        let mut idx: [usize; NU] = std::array::from_fn(|i| i);
        loop {
            let subset = StateSubset::<NX, NU>::new(idx)?;
            rows.push(test_flatness(model, &subset, region, settings)?);
            if !next_combination(&mut idx, NX) {
                break;
            }
        }
    }
    for c in extra {
        rows.push(c.test(model, region, settings)?);
    }
    Ok(CandidateTable { rows })
}

/// Advances `idx` (strictly increasing, below `n`) to the next combination in lexicographic
/// order; false after the last.
fn next_combination(idx: &mut [usize], n: usize) -> bool {
    let m = idx.len();
    let Some(i) = (0..m).rev().find(|&i| idx[i] < n - m + i) else {
        return false;
    };
    idx[i] += 1;
    for j in i + 1..m {
        idx[j] = idx[j - 1] + 1;
    }
    true
}

impl<const NX: usize, const NU: usize> fmt::Display for FlatnessReport<NX, NU> {
    /// One table row: candidate, flat, order, points where it holds / evaluated, worst
    /// conditioning of dF and worst selection gap (where it holds), failing samples. The
    /// formatter's width (`{:40}`) sets the width of the candidate column.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let width = f.width().unwrap_or(self.label.len());
        let Some(d) = self.decisive() else {
            return write!(f, "{:<width$} no order tried", self.label);
        };
        let order = self.order.map_or("-".to_string(), |r| r.to_string());
        let cond = if d.holding > 0 {
            format!("{:.1e} / {:.1e}", d.worst_condition, d.worst_selection_gap)
        } else {
            "-".to_string()
        };
        write!(
            f,
            "{:<width$} {:<5} {:>5} {:>3}/{:<3} {:>19} {:>8}",
            self.label,
            if self.is_flat() { "yes" } else { "no" },
            order,
            d.holding,
            d.evaluated,
            cond,
            d.failing.len()
        )
    }
}

impl<const NX: usize, const NU: usize> fmt::Display for CandidateTable<NX, NU> {
    /// The table, flat candidates first, then the others.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let width = self
            .rows
            .iter()
            .map(|r| r.label.len())
            .max()
            .unwrap_or(0)
            .max(9);
        writeln!(
            f,
            "{:<width$} {:<5} {:>5} {:>7} {:>19} {:>8}",
            "candidate", "flat", "order", "holds", "cond / sel. gap", "singular"
        )?;
        for r in self.rows.iter().filter(|r| r.is_flat()) {
            writeln!(f, "{r:width$}")?;
        }
        for r in self.rows.iter().filter(|r| !r.is_flat()) {
            writeln!(f, "{r:width$}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combinations_are_enumerated_once_each() {
        let mut idx = [0, 1, 2, 3];
        let mut count = 1;
        let mut seen = std::collections::HashSet::new();
        seen.insert(idx);
        while next_combination(&mut idx, 12) {
            assert!(idx.windows(2).all(|w| w[0] < w[1]) && idx[3] < 12);
            assert!(seen.insert(idx));
            count += 1;
        }
        assert_eq!(count, 495);
    }
}
