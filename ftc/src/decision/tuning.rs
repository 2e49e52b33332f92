//! Alarm levels from fault-free Monte Carlo runs, for a target per-run false-alarm probability,
//! and the false-alarm rate of tuned rules on held-out runs.
//!
//! Runs are given as `runs[run][residual][sample]`: every residual's samples from
//! `decision_start_s` to the end of the run, as the FTC layer computed them (`residuals()`),
//! one sample per control tick.
//!
//! What the numbers can show: with n runs, a rate is known to within about 1/n; zero alarms in
//! n runs bounds the true rate below 1 − (1 − γ)^(1/n) ≈ 3/n at γ = 95 % (the "rule of
//! three"), never at zero ([`clopper_pearson_upper`]). A target below 1/n is met on the
//! training runs by taking the worst run (the thesis' rule), which says nothing more about the
//! rate than that. The guarantee "rate ≤ p" holds on the training runs by construction; on new
//! runs only in as far as they come from the same distribution (same parameter box, noise,
//! trajectory and run length — a CUSUM's peak grows with the run length when a bias exceeds its
//! drift).

use super::{DecisionParams, DecisionRule, Detector};
use crate::error::DesignError;
use serde::{Deserialize, Serialize};

/// What the tuning aims at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FalseAlarmTarget {
    /// Probability p that a fault-free run raises an alarm on any residual (the layer's
    /// per-run false-alarm probability), 0 ≤ p < 1.
    pub per_run: f64,
    /// Factor (≥ 1) on the empirical quantile: alarm level = margin × quantile.
    pub margin: f64,
}

/// Alarm levels for `rule` such that at most ⌊p·n⌋ of the n training runs alarm on any
/// residual, before the margin (so at most that many after it). `dt_s` is the control sample
/// time, s.
///
/// Per residual i the statistic's peak over each run is taken (with the alarm disabled, so an
/// adaptive band is not frozen); sorted, P_i(1) ≤ … ≤ P_i(n). The level is
/// margin × P_i(n − a) for every residual with the same rank a: the largest a for which the
/// runs with any P_i(run) > P_i(n − a) number at most ⌊p·n⌋. With ⌊p·n⌋ = 0 that is the worst
/// run, and for `fixed` margin × max |r| — the thesis' threshold ([`crate::ThresholdSet`]).
/// Sharing the rank instead of splitting p between residuals (Bonferroni) uses the fact that
/// residuals peak in the same runs (the same parameter corners).
///
/// `cusum` and `glr` standardise with μ₀, σ₀ pooled over every sample of every run (so σ₀
/// contains the between-run spread of the mismatch bias); `adaptive` takes as scale the root
/// mean square of r − m over every sample of every run.
pub fn tune(
    rule: &DecisionRule,
    runs: &[Vec<Vec<f64>>],
    target: FalseAlarmTarget,
    dt_s: f64,
) -> Result<Vec<DecisionParams>, DesignError> {
    let n_res = check_runs(runs)?;
    let p = target.per_run;
    if !(0.0..1.0).contains(&p) {
        return Err(invalid(
            "per-run false-alarm target",
            p,
            "must be in [0, 1)",
        ));
    }
    if !(target.margin.is_finite() && target.margin >= 1.0) {
        return Err(invalid("margin", target.margin, "must be at least 1"));
    }
    let base = (0..n_res)
        .map(|i| standardised(rule, runs, i, dt_s))
        .collect::<Result<Vec<_>, _>>()?;
    // peaks[i][run]: the statistic's peak over the run, with the alarm disabled (level ∞).
    let peaks = base
        .iter()
        .enumerate()
        .map(|(i, params)| {
            runs.iter()
                .map(|run| {
                    let mut d = Detector::new(params, dt_s)?;
                    Ok(run[i].iter().fold(0.0, |peak: f64, &r| {
                        d.update(r);
                        peak.max(d.statistic())
                    }))
                })
                .collect::<Result<Vec<f64>, DesignError>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let n = runs.len();
    // Conservative: ⌊p·n⌋ rounded down, so the training rate never exceeds p.
    let allowed = (p * n as f64).floor() as usize;
    let mut sorted = peaks.clone();
    for s in &mut sorted {
        s.sort_by(f64::total_cmp);
    }
    let level_at = |a: usize| -> Vec<f64> { sorted.iter().map(|s| s[n - 1 - a]).collect() };
    let alarmed_at = |a: usize| -> usize {
        let q = level_at(a);
        (0..n)
            .filter(|&run| (0..n_res).any(|i| peaks[i][run] > q[i]))
            .count()
    };
    // alarmed_at(0) = 0 and alarmed_at is non-decreasing in a: bisect for the largest a that
    // keeps within the allowance.
    let (mut ok, mut too_many) = (0, n);
    while too_many - ok > 1 {
        let mid = (ok + too_many) / 2;
        if alarmed_at(mid) <= allowed {
            ok = mid;
        } else {
            too_many = mid;
        }
    }
    base.iter()
        .zip(level_at(ok))
        .map(|(params, q)| {
            let level = target.margin * q;
            if level > 0.0 && level.is_finite() {
                Ok(params.with_level(level))
            } else {
                Err(invalid(
                    "tuned alarm level",
                    level,
                    "the residual's fault-free statistic is zero or not finite",
                ))
            }
        })
        .collect()
}

/// Which residuals alarmed in each run of an evaluation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FalseAlarms {
    /// Per run, bit i set when residual i's rule alarmed at some sample (each rule run on its
    /// own: in the FTC layer an adaptive band freezes at the layer's first alarm, which can
    /// change later alarms of other residuals but not whether the run alarmed).
    pub by_run: Vec<u64>,
}

impl FalseAlarms {
    /// Number of runs evaluated.
    pub fn runs(&self) -> usize {
        self.by_run.len()
    }

    /// Runs in which any residual alarmed (a false alarm of the layer).
    pub fn alarmed_runs(&self) -> usize {
        self.by_run.iter().filter(|m| **m != 0).count()
    }

    /// Runs in which residual `i` alarmed.
    pub fn alarmed_by_residual(&self, i: usize) -> usize {
        self.by_run.iter().filter(|m| **m & (1 << i) != 0).count()
    }

    /// The layer's per-run false-alarm rate, alarmed runs / runs (0 when there are no runs).
    pub fn rate(&self) -> f64 {
        if self.by_run.is_empty() {
            0.0
        } else {
            self.alarmed_runs() as f64 / self.runs() as f64
        }
    }

    /// One-sided Clopper–Pearson upper bound on the layer's per-run false-alarm probability at
    /// `confidence` ([`clopper_pearson_upper`]).
    pub fn upper_bound(&self, confidence: f64) -> Result<f64, DesignError> {
        clopper_pearson_upper(self.alarmed_runs(), self.runs(), confidence)
    }
}

/// Runs every residual's rule (`params[i]` for residual i) over every run and records which
/// alarmed (evidence > 1 at some sample). `dt_s` is the control sample time, s.
pub fn evaluate(
    params: &[DecisionParams],
    runs: &[Vec<Vec<f64>>],
    dt_s: f64,
) -> Result<FalseAlarms, DesignError> {
    let n_res = check_runs(runs)?;
    if params.len() != n_res {
        return Err(invalid(
            "decision parameters",
            params.len() as f64,
            "need one per residual of the runs",
        ));
    }
    let by_run = runs
        .iter()
        .map(|run| {
            let mut mask = 0u64;
            for (i, (p, samples)) in params.iter().zip(run).enumerate() {
                let mut d = Detector::new(p, dt_s)?;
                if samples.iter().any(|&r| d.update(r) > 1.0) {
                    mask |= 1 << i;
                }
            }
            Ok(mask)
        })
        .collect::<Result<_, DesignError>>()?;
    Ok(FalseAlarms { by_run })
}

/// One-sided Clopper–Pearson upper confidence bound on a probability from `alarmed` successes
/// in `runs` trials: the p_u with P(X ≤ alarmed | runs, p_u) = 1 − `confidence`, X binomial
/// (1 when alarmed = runs or runs = 0). For alarmed = 0 it is 1 − (1 − confidence)^(1/runs).
/// `confidence` must lie in (0, 1).
pub fn clopper_pearson_upper(
    alarmed: usize,
    runs: usize,
    confidence: f64,
) -> Result<f64, DesignError> {
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(invalid("confidence", confidence, "must be in (0, 1)"));
    }
    if alarmed > runs {
        return Err(invalid(
            "alarmed runs",
            alarmed as f64,
            "more than the runs",
        ));
    }
    if alarmed == runs {
        return Ok(1.0);
    }
    let alpha = 1.0 - confidence;
    // P(X ≤ k) falls from 1 at p = 0 to 0 at p = 1: bisect.
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if binomial_cdf(alarmed, runs, mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(hi)
}

/// P(X ≤ k) for X ~ Binomial(n, p), 0 < p < 1, summed in log space (no underflow for large n).
fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    let log_odds = p.ln() - (-p).ln_1p();
    let mut log_term = n as f64 * (-p).ln_1p();
    // Running log-sum-exp: sum · e^max.
    let (mut max, mut sum) = (log_term, 1.0);
    for j in 0..k {
        log_term += ((n - j) as f64 / (j + 1) as f64).ln() + log_odds;
        if log_term > max {
            sum = sum * (max - log_term).exp() + 1.0;
            max = log_term;
        } else {
            sum += (log_term - max).exp();
        }
    }
    (max.exp() * sum).min(1.0)
}

/// The number of residuals, checked equal in every run (at least one run and one residual, at
/// most 64 residuals).
fn check_runs(runs: &[Vec<Vec<f64>>]) -> Result<usize, DesignError> {
    let n_res = runs.first().map_or(0, Vec::len);
    if n_res == 0 || n_res > 64 {
        return Err(invalid(
            "residuals per run",
            n_res as f64,
            "need at least one run with 1 to 64 residuals",
        ));
    }
    if let Some(bad) = runs.iter().find(|r| r.len() != n_res) {
        return Err(invalid(
            "residuals per run",
            bad.len() as f64,
            "every run needs the same residuals",
        ));
    }
    Ok(n_res)
}

/// The parameters of `rule` for residual `i`, standardised on the runs, alarm level ∞.
fn standardised(
    rule: &DecisionRule,
    runs: &[Vec<Vec<f64>>],
    i: usize,
    dt_s: f64,
) -> Result<DecisionParams, DesignError> {
    let untuned = DecisionParams::untuned(rule);
    let samples = || runs.iter().flat_map(|run| run[i].iter().copied());
    let count = samples().count();
    if count == 0 {
        return Err(invalid("samples of a residual", 0.0, "need at least one"));
    }
    let n = count as f64;
    let mean_std = || {
        let mean = samples().sum::<f64>() / n;
        let var = samples().map(|r| (r - mean) * (r - mean)).sum::<f64>() / n;
        (mean, var.sqrt())
    };
    Ok(match untuned {
        DecisionParams::Fixed { .. } => untuned,
        DecisionParams::Cusum(p) => {
            let (mean, sigma) = mean_std();
            DecisionParams::Cusum(super::CusumParams { mean, sigma, ..p })
        }
        DecisionParams::Glr(p) => {
            let (mean, sigma) = mean_std();
            DecisionParams::Glr(super::GlrParams { mean, sigma, ..p })
        }
        DecisionParams::Adaptive(p) => {
            // With scale 1 and c = ∞ the statistic is |r − m| and the band never freezes.
            let mut sum_sq = 0.0;
            for run in runs {
                let mut d = Detector::new(&untuned, dt_s)?;
                for &r in &run[i] {
                    d.update(r);
                    sum_sq += d.statistic() * d.statistic();
                }
            }
            DecisionParams::Adaptive(super::AdaptiveParams {
                scale: (sum_sq / n).sqrt(),
                ..p
            })
        }
    })
}

fn invalid(name: &'static str, value: f64, why: &'static str) -> DesignError {
    DesignError::InvalidParameter { name, value, why }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clopper_pearson_with_no_alarms_is_the_closed_form() {
        for n in [1usize, 10, 100, 3000] {
            let bound = clopper_pearson_upper(0, n, 0.95).expect("valid");
            let closed = 1.0 - 0.05f64.powf(1.0 / n as f64);
            assert!(
                (bound - closed).abs() < 1e-12 * closed.max(1e-3),
                "{n}: {bound} {closed}"
            );
        }
    }

    #[test]
    fn clopper_pearson_puts_the_tail_probability_at_one_minus_the_confidence() {
        // Direct binomial sums (small n, no logs) at the bound.
        let direct = |k: usize, n: usize, p: f64| -> f64 {
            let mut c = 1.0;
            let mut total = 0.0;
            for j in 0..=k {
                if j > 0 {
                    c *= (n - j + 1) as f64 / j as f64;
                }
                total += c * p.powi(j as i32) * (1.0 - p).powi((n - j) as i32);
            }
            total
        };
        for (k, n) in [(1usize, 10usize), (3, 20), (7, 40)] {
            let pu = clopper_pearson_upper(k, n, 0.9).expect("valid");
            assert!(pu > k as f64 / n as f64);
            assert!((direct(k, n, pu) - 0.1).abs() < 1e-9, "{k}/{n}: {pu}");
        }
        assert_eq!(clopper_pearson_upper(5, 5, 0.95), Ok(1.0));
        assert!(clopper_pearson_upper(6, 5, 0.95).is_err());
        assert!(clopper_pearson_upper(0, 5, 1.0).is_err());
    }

    #[test]
    fn the_log_space_cdf_survives_large_runs() {
        // n ln(1 − p) = −1054: the first term alone underflows; the CDF at the mean is ≈ ½.
        let c = binomial_cdf(1000, 10_000, 0.1);
        assert!((0.45..0.56).contains(&c), "{c}");
    }
}
