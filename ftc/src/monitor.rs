//! The FTC layer's tick: derivative estimation, flat maps, residuals, decision, isolation,
//! fault-size estimation and reconfiguration, in that order, without heap allocation.
//!
//! Tick order (one call of [`FtcLayer::tick`] per control sample):
//! 1. every needed measured state, every flat output z = h(y) of each set (computed from the
//!    measured states y; an output that is a plain state shares that state's estimator) and
//!    every measured input passes through its own [`DerivativeEstimator`] (low-pass + high-gain
//!    observer);
//! 2. each flat-output set's reverse map turns its outputs' jets into flat estimates of all
//!    states and inputs;
//! 3. each residual = filtered measurement − flat estimate (both sides through identical
//!    filters, so their delays match), normalised by its threshold;
//! 4. after the start-up transient, each residual's decision rule ([`crate::decision`]; the
//!    thesis' |r/threshold| > 1 by default) turns it into an evidence e, and a residual with
//!    e > 1 fires; fired residuals are latched; the first firing is the detection (which freezes
//!    adaptive bands);
//! 5. an isolation window after detection, the latched pattern is matched against the signature
//!    table;
//! 6. if a single sensor fault is isolated and a flat-output set that does not read that sensor
//!    exists, the controller is handed a fault-free version of that state (the flat estimate,
//!    or the measurement minus the estimated fault), blended in over `blend_s`; before it, from
//!    the detection on, with [`Protection::Substitute`] every suspect sensor (of a hypothesis
//!    the residuals fired so far are consistent with) that such a set exists for is handed the
//!    same substitute, and the switch takes it over.

use crate::decision::{DecisionParams, DecisionRule, Detector};
use crate::error::DesignError;
use crate::estimator::{DerivativeEstimator, EstimatorTuning};
use crate::flat::{FlatPoint, FlatSet, output_reads, plain_state_outputs};
use crate::jet::Jet;
use crate::residuals::{FaultSite, Measured, ResidualSpec};
use crate::signature::SignatureTable;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How the controller is handed a fault-free signal after an isolated sensor fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ReconfigMethod {
    /// Never reconfigure (the passive baseline).
    Off,
    /// Replace the measurement by its flat estimate (the thesis' switch).
    #[default]
    FlatEstimate,
    /// Replace the measurement by the measurement minus the estimated fault: no added lag in
    /// the loop, only in the fault estimate.
    MeasurementMinusFault,
    /// The best method the design's stability check accepts (see the delay margin in
    /// [`crate::DelayMargin`]); it is resolved to one of the others before a layer is built,
    /// and a layer refuses it.
    Auto,
}

// `Display` writes the scenario key's spelling (`flat-estimate`), from the serde names.
serde_plain::derive_display_from_serialize!(ReconfigMethod);

/// How the fired pattern is matched against the signature table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum IsolationRule {
    /// The thesis' rule: which residuals crossed their fixed threshold, matched against the
    /// table ([`SignatureTable::isolate`]).
    Binary,
    /// Matching on how far each residual went beyond (or stayed inside) its band since the
    /// detection ([`SignatureTable::isolate_graded`]).
    #[default]
    Graded,
    /// Graded, and among the hypotheses it cannot tell apart, the one whose learned evidence
    /// profile is nearest ([`SignatureTable::isolate_profile`], profiles from
    /// [`FtcLayer::set_isolation_profiles`]; without profiles this is `Graded`). For faults whose
    /// rows fire the same residuals but in other proportions (the quadrotor's x and y sensors
    /// at a yaw ≠ 0, where both tilt angles carry either position) or in other directions
    /// (opposite rotors, whose losses tilt the vehicle opposite ways).
    Profile,
    /// The hypothesis whose learned evidence profile is nearest, among all of them
    /// ([`SignatureTable::isolate_nearest_profile`]; without profiles this is `Graded`). For
    /// plants that are not the model, where the loop's reaction to a fault pushes a residual
    /// its row says is quiet just past the band.
    NearestProfile,
}

impl IsolationRule {
    /// Whether the rule uses learned evidence profiles (the design learns them from training
    /// runs of each hypothesis' fault).
    pub fn uses_profiles(self) -> bool {
        matches!(self, Self::Profile | Self::NearestProfile)
    }
}

/// What the controller is handed for the suspected sensors between the detection and the
/// isolation (the interval the thesis leaves unprotected: the controller follows a faulty
/// sensor until the isolation window ends).
///
/// The suspects, from the detection on until the isolation decides: the sensors of the
/// hypotheses the residuals fired so far are consistent with
/// ([`SignatureTable::consistent`]); after an isolation that names one sensor fault whose
/// strategy is still passive and may yet rise (while the amplitude estimate settles), that
/// sensor. When the isolation names a fault the layer reconfigures for, the reconfiguration
/// takes over (its blend, if any, continues from the protection's start); when it names none,
/// an ambiguity, another kind of fault or a settled passive strategy, trust returns: the
/// controller is handed the measurements again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Protection {
    /// No protection: the controller is handed the measurements until the switch (the
    /// thesis).
    #[default]
    Off,
    /// Every suspect that a flat-output set not reading its sensor can stand in for is handed
    /// the reconfiguration method's substitute from that set (the flat estimate, or the
    /// measurement minus the estimated fault: the method the design's stability check
    /// accepted), blended in over `blend_s`; a suspect no set can stand in for is trusted.
    /// Nothing without a reconfiguration method.
    Substitute,
}

impl Protection {
    /// Whether this is the default (no protection).
    pub fn is_off(&self) -> bool {
        *self == Self::Off
    }
}

/// Settings of the FTC layer's decision and reconfiguration stages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtcSettings {
    /// Derivative estimator tuning, shared by every signal.
    pub estimator: EstimatorTuning,
    /// Residuals take decisions only after this time (start-up transient), s.
    pub decision_start_s: f64,
    /// Time between the first firing and the isolation decision, s.
    pub isolation_window_s: f64,
    /// Reconfiguration method.
    pub reconfiguration: ReconfigMethod,
    /// Duration of the blend from the measurement to its replacement, s (0: a hard switch).
    pub blend_s: f64,
    /// Isolation rule. Default graded.
    #[serde(default)]
    pub isolation_rule: IsolationRule,
    /// Decision rule. Default `fixed` (the thesis' threshold); the others need parameters
    /// ([`FtcLayer::set_decision_params`]) and fire nothing until they have them.
    #[serde(default)]
    pub decision: DecisionRule,
    /// Protection of the interval between detection and isolation. Default off (the thesis).
    #[serde(default)]
    pub protection: Protection,
}

/// What to do about an isolated sensor fault, chosen from its estimated amplitude (thesis Table
/// 3.2, with the amplitude estimated instead of assumed known).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Small fault: the nominal controller rejects it; nothing is switched.
    Passive,
    /// Medium fault: hand the controller a fault-free signal.
    Reconfigure,
    /// Large fault: the loop must be restructured (out of scope: reported, not done).
    Restructure,
}

/// Amplitude bands of the strategy for faults on one sensor: |f̂| below `passive_below` →
/// passive, above `restructure_above` → restructure, in between → reconfigure (signal units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StrategyBand {
    /// The sensor (state index).
    pub state: usize,
    /// Upper amplitude of the passive band.
    pub passive_below: f64,
    /// Lower amplitude of the restructuring band.
    pub restructure_above: f64,
}

/// How long after the isolation the strategy may still be revised, in estimator delays.
const STRATEGY_SETTLING_DELAYS: f64 = 3.0;

/// A reconfiguration in force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reconfiguration {
    /// The state whose measurement is replaced.
    pub state: usize,
    /// The flat-output set that supplies the replacement.
    pub set: usize,
    /// Switch time, s.
    pub t_s: f64,
    /// Method used.
    pub method: ReconfigMethod,
}

/// The estimated size of an isolated fault.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FaultEstimate {
    /// The fault site.
    pub site: FaultSite,
    /// Additive size estimate, in the signal's units (faulty − fault-free).
    pub additive: f64,
    /// Multiplicative size estimate, (faulty − fault-free)/fault-free.
    pub relative: f64,
}

/// Flatness-based FTC for a model with `NX` states and `NU` inputs, jets of `K` entries and
/// estimators with `N` states (`N − K` low-pass sections). A clone goes on exactly as the
/// original (its flat sets, which hold no state, are shared).
#[derive(Clone)]
pub struct FtcLayer<const NX: usize, const NU: usize, const K: usize, const N: usize> {
    sets: Arc<[Box<dyn FlatSet<NX, NU, K>>]>,
    /// Per set and output: the state the output is identically equal to, if any.
    plain_outputs: Vec<[Option<usize>; NU]>,
    /// Per set: which states its outputs read.
    set_reads: Vec<[bool; NX]>,
    /// Per set and output: the estimator of an output that is not a plain state.
    output_est: Vec<[DerivativeEstimator<K, N>; NU]>,
    specs: Vec<ResidualSpec>,
    table: SignatureTable,
    thresholds: Vec<f64>,
    settings: FtcSettings,
    state_est: [DerivativeEstimator<K, N>; NX],
    input_est: [DerivativeEstimator<K, N>; NU],
    needed_state: [bool; NX],
    flat: Vec<FlatPoint<NX, NU>>,
    flat_valid: Vec<bool>,
    residuals: Vec<f64>,
    normalised: Vec<f64>,
    fired_now: u64,
    fired_latched: u64,
    peaks_since_detection: Vec<f64>,
    /// Per residual: the peak's evidence with the sign of its change (see
    /// [`Detector::signed_evidence`]).
    signed_peaks_since_detection: Vec<f64>,
    /// Per residual: the decision rule in operation, and its latest evidence.
    detectors: Vec<Detector>,
    evidence: Vec<f64>,
    /// Learned ln-evidence profiles, `[hypothesis × residual]` row-major (empty: none).
    profiles: Vec<f64>,
    /// The same learned at the other sign of each training fault (empty: mirror images).
    opposite_profiles: Vec<f64>,
    dt_s: f64,
    detection_t_s: Option<f64>,
    isolation_t_s: Option<f64>,
    isolated: u64,
    reconfig: Option<Reconfiguration>,
    strategy: Option<Strategy>,
    bands: Vec<StrategyBand>,
    fault_estimate: Option<FaultEstimate>,
    map_failures: u64,
    x_used: SVector<f64, NX>,
    /// Per state: since when (s) its sensor is a protected suspect ([`Protection`]), if it is.
    protected_since: [Option<f64>; NX],
    /// Whether a suspect has been protected at any tick so far.
    protected_once: bool,
    /// Where the reconfiguration's blend starts, s: its switch, or the start of the protection
    /// of its state that it took over from.
    blend_start_s: f64,
}

impl<const NX: usize, const NU: usize, const K: usize, const N: usize> FtcLayer<NX, NU, K, N> {
    /// Builds the layer. `thresholds[i]` belongs to `specs[i]` (use `f64::INFINITY` before
    /// calibration: nothing fires); `dt_s` is the control sample time.
    pub fn new(
        sets: Vec<Box<dyn FlatSet<NX, NU, K>>>,
        specs: Vec<ResidualSpec>,
        table: SignatureTable,
        thresholds: Vec<f64>,
        settings: FtcSettings,
        dt_s: f64,
    ) -> Result<Self, DesignError> {
        if specs.len() > 64 || table.faults.len() > 64 {
            return Err(DesignError::InvalidParameter {
                name: "number of residuals or faults",
                value: specs.len().max(table.faults.len()) as f64,
                why: "at most 64",
            });
        }
        if thresholds.len() != specs.len() || thresholds.iter().any(|t| t.is_nan() || *t <= 0.0) {
            return Err(DesignError::InvalidParameter {
                name: "thresholds",
                value: thresholds.len() as f64,
                why: "need one positive threshold per residual",
            });
        }
        if let Some(bad) = specs.iter().find(|s| s.set >= sets.len()) {
            return Err(DesignError::InvalidParameter {
                name: "residual set index",
                value: bad.set as f64,
                why: "no such flat-output set",
            });
        }
        if settings.reconfiguration == ReconfigMethod::Auto {
            return Err(DesignError::InvalidParameter {
                name: "reconfiguration method `auto`",
                value: f64::NAN,
                why: "is resolved by the design's stability check before the layer is built",
            });
        }
        let est = DerivativeEstimator::<K, N>::new(settings.estimator, dt_s)?;
        let detectors = match settings.decision {
            DecisionRule::Fixed => thresholds.iter().map(|&t| Detector::fixed(t)).collect(),
            rule => {
                let untuned = Detector::new(&DecisionParams::untuned(&rule), dt_s)?;
                vec![untuned; specs.len()]
            }
        };
        let plain_outputs: Vec<[Option<usize>; NU]> = sets
            .iter()
            .map(|s| plain_state_outputs(s.as_ref()))
            .collect();
        let set_reads: Vec<[bool; NX]> = sets
            .iter()
            .map(|s| {
                let reads = output_reads(s.as_ref(), &[]);
                std::array::from_fn(|k| reads.iter().any(|row| row[k]))
            })
            .collect();
        let mut needed_state = [false; NX];
        for k in plain_outputs.iter().flatten().flatten() {
            needed_state[*k] = true;
        }
        for spec in &specs {
            if let Measured::State(k) = spec.measured {
                needed_state[k] = true;
            }
        }
        for hyp in &table.faults {
            if let FaultSite::Sensor(k) = hyp.site
                && k < NX
            {
                needed_state[k] = true;
            }
        }
        let n_sets = sets.len();
        let n_res = specs.len();
        Ok(Self {
            output_est: sets
                .iter()
                .map(|_| std::array::from_fn(|_| est.clone()))
                .collect(),
            sets: sets.into(),
            plain_outputs,
            set_reads,
            specs,
            table,
            thresholds,
            settings,
            state_est: std::array::from_fn(|_| est.clone()),
            input_est: std::array::from_fn(|_| est.clone()),
            needed_state,
            flat: vec![
                FlatPoint {
                    x: SVector::zeros(),
                    u: SVector::zeros()
                };
                n_sets
            ],
            flat_valid: vec![false; n_sets],
            residuals: vec![0.0; n_res],
            normalised: vec![0.0; n_res],
            fired_now: 0,
            fired_latched: 0,
            peaks_since_detection: vec![0.0; n_res],
            signed_peaks_since_detection: vec![0.0; n_res],
            detectors,
            evidence: vec![0.0; n_res],
            profiles: Vec::new(),
            opposite_profiles: Vec::new(),
            dt_s,
            detection_t_s: None,
            isolation_t_s: None,
            isolated: 0,
            reconfig: None,
            strategy: None,
            bands: Vec::new(),
            fault_estimate: None,
            map_failures: 0,
            x_used: SVector::zeros(),
            protected_since: [None; NX],
            protected_once: false,
            blend_start_s: 0.0,
        })
    }

    /// Starts every estimator at rest at the first measurements.
    pub fn reset(&mut self, y0: &SVector<f64, NX>, u0: &SVector<f64, NU>) {
        for (i, e) in self.state_est.iter_mut().enumerate() {
            e.reset(y0[i]);
        }
        for (i, e) in self.input_est.iter_mut().enumerate() {
            e.reset(u0[i]);
        }
        for (s, set) in self.sets.iter().enumerate() {
            let z0 = set.output(y0);
            for (r, e) in self.output_est[s].iter_mut().enumerate() {
                e.reset(z0[r]);
            }
        }
        self.x_used = *y0;
    }

    /// Sets the amplitude bands that choose the strategy for sensor faults (sensors without a
    /// band are always reconfigured when they can be).
    pub fn set_strategy_bands(&mut self, bands: Vec<StrategyBand>) {
        self.bands = bands;
    }

    /// Replaces the thresholds (e.g. after calibration). With the `fixed` rule they are also
    /// the decision's thresholds; with the others they only scale [`FtcLayer::normalised`].
    pub fn set_thresholds(&mut self, thresholds: &[f64]) {
        self.thresholds.copy_from_slice(thresholds);
        if self.settings.decision == DecisionRule::Fixed {
            for (d, &t) in self.detectors.iter_mut().zip(thresholds) {
                *d = Detector::fixed(t);
            }
        }
    }

    /// Installs tuned decision parameters, one per residual (e.g. from
    /// [`crate::decision::tune`]); each must be for the settings' rule and design. For `fixed`
    /// the parameters' thresholds become the layer's thresholds. Restarts every rule's state.
    pub fn set_decision_params(&mut self, params: &[DecisionParams]) -> Result<(), DesignError> {
        if params.len() != self.specs.len() {
            return Err(DesignError::InvalidParameter {
                name: "decision parameters",
                value: params.len() as f64,
                why: "need one per residual",
            });
        }
        if let Some(i) = params
            .iter()
            .position(|p| p.rule() != self.settings.decision)
        {
            return Err(DesignError::InvalidParameter {
                name: "decision parameters of residual",
                value: i as f64,
                why: "tuned for another rule or design than the settings' decision",
            });
        }
        self.detectors = params
            .iter()
            .map(|p| Detector::new(p, self.dt_s))
            .collect::<Result<_, _>>()?;
        for (t, p) in self.thresholds.iter_mut().zip(params) {
            if let DecisionParams::Fixed { threshold } = p {
                *t = *threshold;
            }
        }
        Ok(())
    }

    /// Installs learned evidence profiles for [`IsolationRule::Profile`] and
    /// [`IsolationRule::NearestProfile`]: `profiles[f][r]` is the typical signed log evidence
    /// ±ln(max(peak evidence, 1)) of residual r between detection and isolation under
    /// hypothesis f, the sign that of the peak's change
    /// ([`signed_log_evidence`](crate::signed_log_evidence) of
    /// [`FtcLayer::signed_peaks_since_detection`]; e.g. the mean over training runs), and
    /// `opposite[f][r]` the same at the other sign of the training fault (`None`: the mirror
    /// image stands in for sensors and actuators; see [`SignatureTable::isolate_profile`]).
    /// One row per table row, one value per residual, all finite.
    pub fn set_isolation_profiles(
        &mut self,
        profiles: &[Vec<f64>],
        opposite: Option<&[Vec<f64>]>,
    ) -> Result<(), DesignError> {
        let n_res = self.specs.len();
        let fits = |rows: &[Vec<f64>]| {
            rows.len() == self.table.faults.len()
                && rows
                    .iter()
                    .all(|row| row.len() == n_res && row.iter().all(|v| v.is_finite()))
        };
        if !fits(profiles) || opposite.is_some_and(|o| !fits(o)) {
            return Err(DesignError::InvalidParameter {
                name: "isolation profiles",
                value: profiles.len() as f64,
                why: "need one row of finite values per hypothesis, one value per residual",
            });
        }
        self.profiles = profiles.iter().flatten().copied().collect();
        self.opposite_profiles = opposite
            .unwrap_or_default()
            .iter()
            .flatten()
            .copied()
            .collect();
        Ok(())
    }

    /// One tick at time `t_s` with measured states `y` and the measured (commanded) inputs `u_m`
    /// of the last interval. Returns the state the controller should use.
    pub fn tick(
        &mut self,
        t_s: f64,
        y: &SVector<f64, NX>,
        u_m: &SVector<f64, NU>,
    ) -> SVector<f64, NX> {
        // 1. Derivative estimates.
        for i in 0..NX {
            if self.needed_state[i] {
                self.state_est[i].update(y[i]);
            }
        }
        for (i, e) in self.input_est.iter_mut().enumerate() {
            e.update(u_m[i]);
        }
        for (s, set) in self.sets.iter().enumerate() {
            if self.plain_outputs[s].iter().all(Option::is_some) {
                continue;
            }
            let z = set.output(y);
            for (r, e) in self.output_est[s].iter_mut().enumerate() {
                if self.plain_outputs[s][r].is_none() {
                    e.update(z[r]);
                }
            }
        }
        // 2. Flat maps.
        for (s, set) in self.sets.iter().enumerate() {
            let jet = Jet::<NU, K>::from_fn(|r, c| match self.plain_outputs[s][r] {
                Some(k) => self.state_est[k].derivative(c),
                None => self.output_est[s][r].derivative(c),
            });
            let result = if self.flat_valid[s] {
                set.reverse_near(&jet, &self.flat[s])
            } else {
                set.reverse(&jet)
            };
            match result {
                Ok(p) => {
                    self.flat[s] = p;
                    self.flat_valid[s] = true;
                }
                Err(_) => {
                    // Keep the last valid estimate; a failure is counted, never NaN.
                    self.map_failures += 1;
                }
            }
        }
        // 3.–4. Residuals and decision.
        self.fired_now = 0;
        let deciding = t_s >= self.settings.decision_start_s;
        for (i, spec) in self.specs.iter().enumerate() {
            if !self.flat_valid[spec.set] {
                continue;
            }
            let p = &self.flat[spec.set];
            let r = match spec.measured {
                Measured::State(k) => self.state_est[k].derivative(0) - p.x[k],
                Measured::Input(l) => self.input_est[l].derivative(0) - p.u[l],
            };
            self.residuals[i] = r;
            self.normalised[i] = r / self.thresholds[i];
            if deciding {
                self.evidence[i] = self.detectors[i].update(r);
                if self.evidence[i] > 1.0 {
                    self.fired_now |= 1 << i;
                }
            }
        }
        self.fired_latched |= self.fired_now;
        if self.detection_t_s.is_none() && self.fired_now != 0 {
            self.detection_t_s = Some(t_s);
            self.detectors.iter_mut().for_each(Detector::freeze);
        }
        // 5. Isolation.
        if let (Some(td), None) = (self.detection_t_s, self.isolation_t_s) {
            for ((p, sp), d) in self
                .peaks_since_detection
                .iter_mut()
                .zip(&mut self.signed_peaks_since_detection)
                .zip(&self.detectors)
            {
                if d.evidence() > *p {
                    *p = d.evidence();
                    *sp = d.signed_evidence();
                }
            }
            if t_s >= td + self.settings.isolation_window_s {
                self.isolation_t_s = Some(t_s);
                self.isolated = match self.settings.isolation_rule {
                    IsolationRule::Binary => self.table.isolate(self.fired_latched),
                    IsolationRule::Graded => self.table.isolate_graded(&self.peaks_since_detection),
                    IsolationRule::Profile => self.table.isolate_profile(
                        &self.peaks_since_detection,
                        &self.signed_peaks_since_detection,
                        &self.profiles,
                        &self.opposite_profiles,
                    ),
                    IsolationRule::NearestProfile => self.table.isolate_nearest_profile(
                        &self.peaks_since_detection,
                        &self.signed_peaks_since_detection,
                        &self.profiles,
                        &self.opposite_profiles,
                    ),
                };
            }
        }
        self.update_fault_estimate();
        // The strategy follows the amplitude estimate while it settles (it rises through the
        // filters' delay after the onset): passive → reconfigure → restructure, never back.
        let settling_s = self.strategy_settling_s();
        if self.isolation_t_s.is_some_and(|ti| t_s <= ti + settling_s) {
            self.revise_strategy(t_s);
        }
        // 6. Reconfiguration, or the protection of the suspects before it.
        self.x_used = *y;
        if let Some(rc) = self.reconfig {
            self.protected_since = [None; NX];
            let replacement = self.substitute(rc.state, rc.set, rc.method, y);
            let w = self.blend_weight(t_s, self.blend_start_s);
            self.x_used[rc.state] = (1.0 - w) * y[rc.state] + w * replacement;
        } else {
            let suspects = self.suspects(t_s);
            for k in 0..NX {
                let set = self.replacement_set(k).filter(|_| suspects & (1 << k) != 0);
                let Some(set) = set else {
                    self.protected_since[k] = None;
                    continue;
                };
                let since = *self.protected_since[k].get_or_insert(t_s);
                self.protected_once = true;
                let replacement = self.substitute(k, set, self.settings.reconfiguration, y);
                let w = self.blend_weight(t_s, since);
                self.x_used[k] = (1.0 - w) * y[k] + w * replacement;
            }
        }
        self.x_used
    }

    /// The fault-free stand-in for state `k`'s measurement `y[k]` that `method` makes from set
    /// `set` (which does not read that sensor).
    fn substitute(
        &self,
        k: usize,
        set: usize,
        method: ReconfigMethod,
        y: &SVector<f64, NX>,
    ) -> f64 {
        match method {
            ReconfigMethod::FlatEstimate => self.flat[set].x[k],
            ReconfigMethod::MeasurementMinusFault => {
                y[k] - (self.state_est[k].derivative(0) - self.flat[set].x[k])
            }
            ReconfigMethod::Off | ReconfigMethod::Auto => y[k],
        }
    }

    /// The weight of a substitute blended in from `start_s` (1 without a blend).
    fn blend_weight(&self, t_s: f64, start_s: f64) -> f64 {
        if self.settings.blend_s > 0.0 {
            ((t_s - start_s) / self.settings.blend_s).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// The states whose sensors the controller should not trust now (bit k: state k), under
    /// the settings' [`Protection`]; called while no reconfiguration is in force.
    fn suspects(&self, t_s: f64) -> u64 {
        let method = self.settings.reconfiguration;
        if self.settings.protection == Protection::Off
            || matches!(method, ReconfigMethod::Off | ReconfigMethod::Auto)
            || self.detection_t_s.is_none()
        {
            return 0;
        }
        let rows = match self.isolation_t_s {
            None => self.table.consistent(self.fired_latched),
            Some(ti)
                if self.isolated.count_ones() == 1
                    && self.strategy == Some(Strategy::Passive)
                    && t_s <= ti + self.strategy_settling_s() =>
            {
                self.isolated
            }
            Some(_) => 0,
        };
        let mut states = 0u64;
        for (f, hyp) in self.table.faults.iter().enumerate() {
            if let FaultSite::Sensor(k) = hyp.site
                && rows & (1 << f) != 0
                && k < NX
            {
                states |= 1 << k;
            }
        }
        states
    }

    /// How long after the isolation the strategy may still be revised, s.
    fn strategy_settling_s(&self) -> f64 {
        STRATEGY_SETTLING_DELAYS
            * self
                .estimator_delay_s()
                .max(self.settings.estimator.epsilon_s)
    }

    /// For a single isolated sensor fault: the strategy from the estimated amplitude (only ever
    /// raised), and the switch to a fault-free signal from a set that does not read that sensor
    /// once the strategy is to reconfigure. A fault that needs restructuring (out of scope) keeps
    /// a reconfiguration already in force as the best available fallback.
    fn revise_strategy(&mut self, t_s: f64) {
        if self.isolated.count_ones() != 1 {
            return;
        }
        let f = self.isolated.trailing_zeros() as usize;
        let FaultSite::Sensor(k) = self.table.faults[f].site else {
            return;
        };
        let amplitude = self.fault_estimate.map_or(0.0, |e| e.additive.abs());
        let strategy = match self.bands.iter().find(|b| b.state == k) {
            Some(b) if amplitude < b.passive_below => Strategy::Passive,
            Some(b) if amplitude > b.restructure_above => Strategy::Restructure,
            _ => Strategy::Reconfigure,
        };
        let rank = |s: Strategy| s as u8;
        if self.strategy.is_some_and(|old| rank(old) >= rank(strategy)) {
            return;
        }
        self.strategy = Some(strategy);
        if strategy != Strategy::Reconfigure
            || self.reconfig.is_some()
            || self.settings.reconfiguration == ReconfigMethod::Off
        {
            return;
        }
        if let Some(set) = self.replacement_set(k) {
            self.reconfig = Some(Reconfiguration {
                state: k,
                set,
                t_s,
                method: self.settings.reconfiguration,
            });
            self.blend_start_s = self.protected_since[k].unwrap_or(t_s);
        }
    }

    fn update_fault_estimate(&mut self) {
        if self.isolated.count_ones() != 1 {
            return;
        }
        let f = self.isolated.trailing_zeros() as usize;
        let site = self.table.faults[f].site;
        let pair = match site {
            FaultSite::Sensor(k) => (0..self.sets.len())
                .find(|&s| !self.set_reads[s][k] && self.flat_valid[s])
                .map(|s| (self.state_est[k].derivative(0), self.flat[s].x[k])),
            FaultSite::Actuator(l) => self
                .flat_valid
                .iter()
                .position(|v| *v)
                .map(|s| (self.flat[s].u[l], self.input_est[l].derivative(0))),
            // No model signal carries a plant fault: there is nothing to compare.
            FaultSite::Plant(_) => None,
        };
        if let Some((faulty, free)) = pair {
            let additive = faulty - free;
            let relative = if free.abs() > f64::MIN_POSITIVE {
                additive / free
            } else {
                0.0
            };
            self.fault_estimate = Some(FaultEstimate {
                site,
                additive,
                relative,
            });
        }
    }

    /// The settings.
    pub fn settings(&self) -> &FtcSettings {
        &self.settings
    }
    /// Residual specifications, in output order.
    pub fn specs(&self) -> &[ResidualSpec] {
        &self.specs
    }
    /// The signature table used for isolation.
    pub fn table(&self) -> &SignatureTable {
        &self.table
    }
    /// The latest raw residuals, in the measured quantity's units.
    pub fn residuals(&self) -> &[f64] {
        &self.residuals
    }
    /// The latest residuals divided by their thresholds (±1 is the threshold).
    pub fn normalised(&self) -> &[f64] {
        &self.normalised
    }
    /// The latest decision evidence of each residual (e > 1: firing; for `fixed`, |r/T|; 0
    /// before `decision_start_s`).
    pub fn evidence(&self) -> &[f64] {
        &self.evidence
    }
    /// Thresholds, one per residual.
    pub fn thresholds(&self) -> &[f64] {
        &self.thresholds
    }
    /// Residuals firing at this tick (bit i: residual i).
    pub fn fired_now(&self) -> u64 {
        self.fired_now
    }
    /// Residuals that fired at any tick so far.
    pub fn fired_latched(&self) -> u64 {
        self.fired_latched
    }
    /// Time of the first firing, s.
    pub fn detection_t_s(&self) -> Option<f64> {
        self.detection_t_s
    }
    /// Time of the isolation decision, s.
    pub fn isolation_t_s(&self) -> Option<f64> {
        self.isolation_t_s
    }
    /// Largest evidence (for `fixed`, |r|/threshold) of each residual between the detection and
    /// the isolation decision.
    pub fn peaks_since_detection(&self) -> &[f64] {
        &self.peaks_since_detection
    }
    /// The evidence of each residual's peak since the detection, signed by the direction of the
    /// change behind it (+: the residual rose); its absolute value is
    /// [`peaks_since_detection`](Self::peaks_since_detection).
    pub fn signed_peaks_since_detection(&self) -> &[f64] {
        &self.signed_peaks_since_detection
    }
    /// Isolation result as a bit mask over the signature table's rows.
    pub fn isolated(&self) -> u64 {
        self.isolated
    }
    /// The reconfiguration in force, if any.
    pub fn reconfiguration(&self) -> Option<Reconfiguration> {
        self.reconfig
    }
    /// Whether the reconfiguration method has acted: a reconfiguration is in force, or a
    /// suspect has been protected ([`Protection`]) at some tick. Before, the layer hands the
    /// controller the measurements, as it would with reconfiguration off.
    pub fn substituted(&self) -> bool {
        self.reconfig.is_some() || self.protected_once
    }
    /// Makes this layer what it would be with reconfiguration off from the start, called in the
    /// tick in which its method first acted ([`substituted`](Self::substituted) became true; its
    /// last [`tick`](Self::tick), on the measurement `y`). The method acts only through the
    /// switch and the protection before it (which needs a method), and before either both
    /// layers are one: this one then differs in having no reconfiguration or protection and,
    /// for this tick, handing `y` itself on to the controller. (A campaign forks a run there:
    /// see `closed_loop`.)
    pub fn turn_reconfiguration_off(&mut self, y: &SVector<f64, NX>) {
        self.settings.reconfiguration = ReconfigMethod::Off;
        self.reconfig = None;
        self.protected_since = [None; NX];
        self.x_used = *y;
    }
    /// Switches now (the oracle a run's reconfiguration is measured against): from this time,
    /// s, the controller is handed the scenario's replacement of state `k`, as if its sensor
    /// fault had been isolated at once. `false` (nothing changed) when the method is `off`, a
    /// reconfiguration is already in force, or every set reads that sensor.
    pub fn reconfigure_at(&mut self, k: usize, t_s: f64) -> bool {
        let method = self.settings.reconfiguration;
        if method == ReconfigMethod::Off || self.reconfig.is_some() || k >= NX {
            return false;
        }
        let Some(set) = self.replacement_set(k) else {
            return false;
        };
        self.reconfig = Some(Reconfiguration {
            state: k,
            set,
            t_s,
            method,
        });
        self.blend_start_s = self.protected_since[k].unwrap_or(t_s);
        true
    }
    /// The flat-output set that would supply a fault-free replacement of state `k` (the
    /// first that does not read its sensor), if any.
    pub fn replacement_set(&self, k: usize) -> Option<usize> {
        self.set_reads.iter().position(|reads| k < NX && !reads[k])
    }
    /// The strategy chosen for an isolated sensor fault.
    pub fn strategy(&self) -> Option<Strategy> {
        self.strategy
    }
    /// The latest estimate of the isolated fault's size.
    pub fn fault_estimate(&self) -> Option<FaultEstimate> {
        self.fault_estimate
    }
    /// The latest flat estimates of set `s`.
    pub fn flat_estimate(&self, s: usize) -> &FlatPoint<NX, NU> {
        &self.flat[s]
    }
    /// Filtered measurement of state `k` (the measured side of the residuals).
    pub fn filtered_state(&self, k: usize) -> f64 {
        self.state_est[k].derivative(0)
    }
    /// How many times a flat map could not be evaluated.
    pub fn map_failures(&self) -> u64 {
        self.map_failures
    }
    /// The delay of every estimate, s.
    pub fn estimator_delay_s(&self) -> f64 {
        self.state_est[0].delay_s()
    }
    /// The names of the flat-output sets.
    pub fn set_names(&self) -> Vec<&'static str> {
        self.sets.iter().map(|s| s.name()).collect()
    }
}
