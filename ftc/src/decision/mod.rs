//! Decision rules: when a residual r (measured − flat estimate, both through identical filters)
//! says "fault". Each rule is a small per-residual state machine, allocation-free per sample,
//! with a normalised evidence e ≥ 0, e > 1 ⇔ alarm:
//!
//! | rule | statistic | evidence e |
//! |---|---|---|
//! | `fixed` (thesis 2.5.4) | \|r\| | \|r/T\| |
//! | `cusum` | max(g⁺, g⁻) on s = (r − μ₀)/σ₀ | max(g⁺, g⁻)/h |
//! | `glr` | max over the window of (Σ s)²/(2·length) | statistic/h |
//! | `adaptive` | \|r − m\|/scale, m a frozen-at-alarm moving average | statistic/c |
//!
//! The FTC layer feeds a rule only from `decision_start_s` on; the rule's state starts at its
//! first sample. Graded isolation ([`crate::SignatureTable::isolate_graded`]) works on peaks of
//! e since the detection, whatever the rule.
//!
//! Two things break textbook tuning here:
//! - **Mismatch bias.** The flat estimate uses the nominal model, so a plant with other
//!   parameters gives each residual a slowly varying offset. `cusum` and `glr` standardise with
//!   μ₀, σ₀ pooled over every sample of every calibration run, so the runs' different offsets
//!   are part of σ₀ (μ₀ ≈ the box's average offset); an offset outside the calibrated box is a
//!   change in mean to them and will alarm. `adaptive` follows the offset instead and only
//!   needs the box to contain the offset's *rate of change*.
//! - **Autocorrelation.** Residuals are low-pass filtered (the three-tank's estimator delay is
//!   ~20 s at dt = 0.1 s), so samples are far from independent and the iid formulas for a
//!   CUSUM's or GLR's false-alarm rate do not apply. Every alarm level is therefore set from the
//!   per-run peaks of the statistic over fault-free Monte Carlo runs ([`tune`]), and checked on
//!   held-out runs ([`evaluate`]).
//!
//! ```
//! use flatbed_ftc::decision::{CusumDesign, DecisionRule, FalseAlarmTarget, evaluate, tune};
//!
//! // Three fault-free runs of one residual (per run: per residual: samples after
//! // decision_start_s), each with its own small bias.
//! let runs: Vec<Vec<Vec<f64>>> = (0..3)
//!     .map(|run| vec![(0..200).map(|k| 0.1 * run as f64 + 0.05 * (k as f64 * 0.7).sin()).collect()])
//!     .collect();
//! let rule = DecisionRule::Cusum(CusumDesign::default());
//! let target = FalseAlarmTarget { per_run: 0.01, margin: 1.25 };
//! let params = tune(&rule, &runs, target, 0.1).unwrap();
//! // Fewer runs than 1/p: the alarm level is the margin times the worst run, so none alarms.
//! assert_eq!(evaluate(&params, &runs, 0.1).unwrap().alarmed_runs(), 0);
//! ```

mod adaptive;
mod cusum;
mod glr;
mod tuning;

pub use adaptive::{AdaptiveDesign, AdaptiveParams};
pub use cusum::{CusumDesign, CusumParams};
pub use glr::{GlrDesign, GlrParams};
pub use tuning::{FalseAlarmTarget, FalseAlarms, clopper_pearson_upper, evaluate, tune};

use crate::error::DesignError;
use serde::{Deserialize, Serialize};

/// The decision rule of a scenario, with its design choices (what is not tuned from data).
/// TOML: `decision = { rule = "fixed" }` (the default), `{ rule = "cusum", drift_sigma = 0.5 }`,
/// `{ rule = "glr", window_s = 60.0 }`, `{ rule = "adaptive", tau_s = 100.0 }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "rule", rename_all = "snake_case", from = "StrictRule")]
pub enum DecisionRule {
    /// The thesis' fixed threshold: alarm when |r/T| > 1, T from [`crate::ThresholdSet`] or
    /// [`tune`].
    #[default]
    Fixed,
    /// Two-sided CUSUM on the standardised residual.
    Cusum(CusumDesign),
    /// Window-limited GLR on the standardised residual.
    Glr(GlrDesign),
    /// A band around a moving average of the residual, frozen at the alarm.
    Adaptive(AdaptiveDesign),
}

/// [`DecisionRule`] as read: a unit variant of an internally tagged enum would ignore unknown
/// keys (`{ rule = "fixed", threshold = 1.0 }`), an empty struct variant rejects them.
#[derive(Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
enum StrictRule {
    Fixed {},
    Cusum(CusumDesign),
    Glr(GlrDesign),
    Adaptive(AdaptiveDesign),
}

impl DecisionRule {
    /// Whether this is the thesis' fixed threshold.
    pub fn is_fixed(&self) -> bool {
        matches!(self, Self::Fixed)
    }
}

impl From<StrictRule> for DecisionRule {
    fn from(r: StrictRule) -> Self {
        match r {
            StrictRule::Fixed {} => Self::Fixed,
            StrictRule::Cusum(d) => Self::Cusum(d),
            StrictRule::Glr(d) => Self::Glr(d),
            StrictRule::Adaptive(d) => Self::Adaptive(d),
        }
    }
}

/// The tuned parameters of one residual's rule (self-contained: they carry the design they
/// were tuned for, which must equal the scenario's [`DecisionRule`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum DecisionParams {
    /// Fixed threshold T, residual units. In the FTC layer this is the layer's threshold (the T
    /// of [`crate::FtcLayer::normalised`]).
    Fixed {
        /// Threshold T, residual units.
        threshold: f64,
    },
    /// CUSUM parameters.
    Cusum(CusumParams),
    /// GLR parameters.
    Glr(GlrParams),
    /// Adaptive-band parameters.
    Adaptive(AdaptiveParams),
}

impl DecisionParams {
    /// The design these parameters were tuned for.
    pub fn rule(&self) -> DecisionRule {
        match *self {
            Self::Fixed { .. } => DecisionRule::Fixed,
            Self::Cusum(p) => DecisionRule::Cusum(CusumDesign {
                drift_sigma: p.drift_sigma,
            }),
            Self::Glr(p) => DecisionRule::Glr(GlrDesign {
                window_s: p.window_s,
            }),
            Self::Adaptive(p) => DecisionRule::Adaptive(AdaptiveDesign { tau_s: p.tau_s }),
        }
    }

    /// Parameters of `rule` before tuning: nothing alarms (T, h, c = ∞; μ₀ = 0, σ₀ = scale = 1).
    pub fn untuned(rule: &DecisionRule) -> Self {
        let h = f64::INFINITY;
        match *rule {
            DecisionRule::Fixed => Self::Fixed { threshold: h },
            DecisionRule::Cusum(d) => Self::Cusum(CusumParams {
                mean: 0.0,
                sigma: 1.0,
                drift_sigma: d.drift_sigma,
                h,
            }),
            DecisionRule::Glr(d) => Self::Glr(GlrParams {
                mean: 0.0,
                sigma: 1.0,
                window_s: d.window_s,
                h,
            }),
            DecisionRule::Adaptive(d) => Self::Adaptive(AdaptiveParams {
                tau_s: d.tau_s,
                scale: 1.0,
                c: h,
            }),
        }
    }

    /// The alarm level (T, h or c): evidence = statistic / level.
    fn level(&self) -> f64 {
        match *self {
            Self::Fixed { threshold } => threshold,
            Self::Cusum(p) => p.h,
            Self::Glr(p) => p.h,
            Self::Adaptive(p) => p.c,
        }
    }

    /// The same parameters with the alarm level replaced.
    fn with_level(self, level: f64) -> Self {
        match self {
            Self::Fixed { .. } => Self::Fixed { threshold: level },
            Self::Cusum(p) => Self::Cusum(CusumParams { h: level, ..p }),
            Self::Glr(p) => Self::Glr(GlrParams { h: level, ..p }),
            Self::Adaptive(p) => Self::Adaptive(AdaptiveParams { c: level, ..p }),
        }
    }
}

/// `Err(InvalidParameter)` naming `name` and `value` unless `ok`.
fn check(name: &'static str, value: f64, ok: bool) -> Result<(), DesignError> {
    if ok {
        Ok(())
    } else {
        Err(DesignError::InvalidParameter {
            name,
            value,
            why: "out of range for the decision rule",
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
enum State {
    Fixed,
    Cusum(cusum::Cusum),
    Glr(glr::Glr),
    Adaptive(adaptive::Adaptive),
}

/// One residual's decision rule in operation: feed it every residual sample from
/// `decision_start_s` on with [`Detector::update`]. Allocation-free per sample (the GLR's
/// window is allocated by [`Detector::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Detector {
    state: State,
    /// T, h or c.
    level: f64,
    statistic: f64,
    evidence: f64,
    /// +1 or −1: which way the residual moved for the latest evidence.
    direction: f64,
}

impl Detector {
    /// A detector for `params` at control sample time `dt_s` (s).
    pub fn new(params: &DecisionParams, dt_s: f64) -> Result<Self, DesignError> {
        check("dt_s", dt_s, dt_s.is_finite() && dt_s > 0.0)?;
        let state = match params {
            DecisionParams::Fixed { threshold } => {
                check("fixed threshold", *threshold, *threshold > 0.0)?;
                State::Fixed
            }
            DecisionParams::Cusum(p) => {
                p.validate()?;
                State::Cusum(cusum::Cusum::new(p))
            }
            DecisionParams::Glr(p) => {
                p.validate()?;
                State::Glr(glr::Glr::new(p, dt_s))
            }
            DecisionParams::Adaptive(p) => {
                p.validate(dt_s)?;
                State::Adaptive(adaptive::Adaptive::new(p, dt_s))
            }
        };
        Ok(Self {
            state,
            level: params.level(),
            statistic: 0.0,
            evidence: 0.0,
            direction: 1.0,
        })
    }

    /// The thesis' rule with threshold T (residual units; ∞: never alarms). Not validated: the
    /// FTC layer's thresholds are checked when the layer is built.
    pub fn fixed(threshold: f64) -> Self {
        Self {
            state: State::Fixed,
            level: threshold,
            statistic: 0.0,
            evidence: 0.0,
            direction: 1.0,
        }
    }

    /// Takes residual sample `r` (residual units) and returns the evidence e (> 1: alarm).
    /// For `fixed`, e = |r/T| exactly as the thesis' rule computes it.
    pub fn update(&mut self, r: f64) -> f64 {
        match &mut self.state {
            State::Fixed => {
                self.statistic = r.abs();
                self.evidence = (r / self.level).abs();
                self.direction = if r < 0.0 { -1.0 } else { 1.0 };
                return self.evidence;
            }
            State::Cusum(c) => {
                self.statistic = c.update(r);
                self.direction = c.direction();
            }
            State::Glr(g) => {
                self.statistic = g.update(r);
                self.direction = g.direction();
            }
            State::Adaptive(a) => {
                self.statistic = a.update(r, self.level);
                self.direction = a.direction();
            }
        }
        self.evidence = self.statistic / self.level;
        self.evidence
    }

    /// Stops an adaptive band from following the residual (no effect on the other rules).
    pub fn freeze(&mut self) {
        if let State::Adaptive(a) = &mut self.state {
            a.freeze();
        }
    }

    /// The latest statistic: |r| (fixed, residual units), max(g⁺, g⁻) (cusum, σ₀·samples), the
    /// GLR statistic (dimensionless) or |r − m|/scale (adaptive, dimensionless).
    pub fn statistic(&self) -> f64 {
        self.statistic
    }

    /// The latest evidence, statistic / alarm level (0 before the first sample).
    pub fn evidence(&self) -> f64 {
        self.evidence
    }

    /// The latest evidence with the sign of the change behind it: +e when the residual moved up
    /// (fixed: r > 0; cusum: g⁺ leads; glr: the window's mean rose; adaptive: r above the
    /// band's centre), −e when it moved down.
    pub fn signed_evidence(&self) -> f64 {
        self.direction * self.evidence
    }
}
