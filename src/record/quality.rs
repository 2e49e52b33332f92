//! How well a run hid its sensor fault: [`QualitySums`] accumulates, tick by tick (no stored
//! series), what happened to the *watched* state — the state of the first faulted sensor — from
//! the fault onset on, split at the first reconfiguration switch; [`ReconfigQuality`] is its
//! serde form in `summary.json` (`reconfiguration_quality`).
//!
//! Definitions (e = x_true − x_ref of the watched state, in its unit; t_on the onset, t_sw the
//! first tick with a reconfiguration in force, dt the control sample time):
//! - peak deviation before the switch: max |e| over t_on ≤ t < t_sw (to the end without one);
//! - control jump at the switch: u_cmd(t_sw) − u_cmd(t_sw − dt) per input, and its largest
//!   |·| as a fraction of the input's range u_max − u_min;
//! - peak control step: max over inputs and ticks of |u_cmd(t) − u_cmd(t − dt)| / range, on
//!   t_on ≤ t < t_sw and on t ≥ t_sw; peak rate after the switch per input, units/s;
//! - substituted signal: |x_used − x_true| of the watched state on t ≥ t_sw, peak and RMS;
//! - IAE after the onset: Σ |e|·dt over t ≥ t_on (unit·s);
//! - settling time: from t_sw until |e| stays within the band, the band being 10 % of the
//!   largest |y − x_true| of the watched sensor on t_on ≤ t ≤ t_sw (the fault as measured);
//!   `None` while still outside at the end;
//! - time in saturation: the fraction of ticks t ≥ t_on where any command is at a limit.
//!
//! `flatbed run` also runs the same scenario's fault-free twin and an oracle that switches at
//! the onset (both forked from the run at the onset, `closed_loop::run_with_references`) and
//! adds their IAE and the run's IAE from the twin's true state.

use super::Tick;
use serde::{Deserialize, Serialize};

/// Share of the measured fault size that makes the settling band.
pub const SETTLING_BAND_OF_FAULT: f64 = 0.1;

/// Running sums of a run's reconfiguration quality for one watched state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QualitySums {
    watched: Option<usize>,
    dt_s: f64,
    prev_u: Vec<f64>,
    ticks_after_onset: u64,
    saturated_ticks: u64,
    peak_deviation_before: f64,
    peak_fault_before: f64,
    peak_step_before: f64,
    iae: f64,
    switch_t_s: Option<f64>,
    band: f64,
    jump: Vec<f64>,
    jump_fraction: f64,
    peak_step_after: f64,
    peak_rate_after: Vec<f64>,
    above_after: f64,
    below_after: f64,
    substitute_peak: f64,
    substitute_sq: f64,
    ticks_after_switch: u64,
    /// Last tick after the switch with |e| outside the band, s.
    last_outside_s: Option<f64>,
    t_last_s: f64,
    /// Σ |x_true − x_true of the fault-free twin|·dt of the watched state, from the onset on.
    iae_from_twin: Option<f64>,
}

impl QualitySums {
    /// Empty sums for a loop sampled every `dt_s` seconds.
    pub fn new(dt_s: f64) -> Self {
        Self {
            dt_s,
            ..Default::default()
        }
    }

    /// Watches state `k` from now on (otherwise the sums watch nothing).
    pub fn watch(&mut self, k: usize) {
        self.watched = Some(k);
    }

    /// The watched state, if any.
    pub fn watched(&self) -> Option<usize> {
        self.watched
    }

    /// Adds one tick: `after_onset` whether it is at or after the fault onset, `u_min`,
    /// `u_max` the commands' limits (the inputs' units). A reconfiguration is in force when
    /// the tick says `reconfigured`.
    pub fn add(&mut self, q: &Tick<'_>, after_onset: bool, u_min: &[f64], u_max: &[f64]) {
        let step = |a: &[f64], i: usize| {
            let range = u_max[i] - u_min[i];
            let d = (q.u_cmd[i] - a[i]).abs();
            if range > 0.0 && range.is_finite() {
                d / range
            } else {
                0.0
            }
        };
        let had_prev = self.prev_u.len() == q.u_cmd.len();
        if let (Some(k), true) = (self.watched, after_onset) {
            self.t_last_s = q.t_s;
            self.ticks_after_onset += 1;
            if (0..q.u_cmd.len()).any(|i| q.u_cmd[i] <= u_min[i] || q.u_cmd[i] >= u_max[i]) {
                self.saturated_ticks += 1;
            }
            let e = q.x_true[k] - q.x_ref[k];
            self.iae += e.abs() * self.dt_s;
            let peak_step = if had_prev {
                (0..q.u_cmd.len())
                    .map(|i| step(&self.prev_u, i))
                    .fold(0.0, f64::max)
            } else {
                0.0
            };
            if self.switch_t_s.is_none() && q.reconfigured {
                self.switch_t_s = Some(q.t_s);
                self.peak_fault_before = self.peak_fault_before.max((q.y[k] - q.x_true[k]).abs());
                self.band = SETTLING_BAND_OF_FAULT * self.peak_fault_before;
                self.jump = if had_prev {
                    q.u_cmd
                        .iter()
                        .zip(&self.prev_u)
                        .map(|(u, p)| u - p)
                        .collect()
                } else {
                    vec![0.0; q.u_cmd.len()]
                };
                self.jump_fraction = peak_step;
                self.peak_rate_after = vec![0.0; q.u_cmd.len()];
                self.above_after = e;
                self.below_after = e;
            }
            if self.switch_t_s.is_some() {
                self.peak_step_after = self.peak_step_after.max(peak_step);
                if had_prev {
                    for (i, r) in self.peak_rate_after.iter_mut().enumerate() {
                        *r = r.max((q.u_cmd[i] - self.prev_u[i]).abs() / self.dt_s);
                    }
                }
                self.above_after = self.above_after.max(e);
                self.below_after = self.below_after.min(e);
                let d = (q.x_used[k] - q.x_true[k]).abs();
                self.substitute_peak = self.substitute_peak.max(d);
                self.substitute_sq += d * d;
                self.ticks_after_switch += 1;
                if e.abs() > self.band {
                    self.last_outside_s = Some(q.t_s);
                }
            } else {
                self.peak_deviation_before = self.peak_deviation_before.max(e.abs());
                self.peak_fault_before = self.peak_fault_before.max((q.y[k] - q.x_true[k]).abs());
                self.peak_step_before = self.peak_step_before.max(peak_step);
            }
        }
        self.prev_u.clear();
        self.prev_u.extend_from_slice(q.u_cmd);
    }

    /// Adds the gap |x_true − x_true of the fault-free twin| of the watched state at one tick
    /// after the onset (the twin stepped in lockstep).
    pub fn add_twin_gap(&mut self, gap: f64) {
        *self.iae_from_twin.get_or_insert(0.0) += gap.abs() * self.dt_s;
    }

    /// IAE of the watched state after the onset, unit·s.
    pub fn iae(&self) -> f64 {
        self.iae
    }

    /// Peak |e| of the watched state from the onset to the switch (to the end without one).
    pub fn peak_deviation_before_switch(&self) -> f64 {
        self.peak_deviation_before
    }

    /// Peak |x_true − x_ref| of the watched state from the onset on.
    pub fn peak_deviation_after_onset(&self) -> f64 {
        let after = if self.switch_t_s.is_some() {
            self.above_after.abs().max(self.below_after.abs())
        } else {
            0.0
        };
        self.peak_deviation_before.max(after)
    }

    /// The serde form, for a watched state named `state` (`None`: nothing watched, or no tick
    /// after the onset).
    pub fn quality(&self, state: &str, references: References) -> Option<ReconfigQuality> {
        self.watched?;
        if self.ticks_after_onset == 0 {
            return None;
        }
        let switched = self.switch_t_s.is_some();
        let after = |v: f64| switched.then_some(v);
        let settling_time_s = self.switch_t_s.and_then(|ts| match self.last_outside_s {
            None => Some(0.0),
            Some(t) if t >= self.t_last_s => None,
            Some(t) => Some(t + self.dt_s - ts),
        });
        let n = self.ticks_after_switch.max(1) as f64;
        Some(ReconfigQuality {
            state: state.to_string(),
            switch_t_s: self.switch_t_s,
            peak_deviation_before_switch: self.peak_deviation_before,
            control_jump_at_switch: switched.then(|| self.jump.clone()),
            control_jump_fraction_at_switch: after(self.jump_fraction),
            peak_control_step_fraction_before_switch: self.peak_step_before,
            peak_control_step_fraction_after_switch: after(self.peak_step_after),
            peak_control_rate_after_switch: switched.then(|| self.peak_rate_after.clone()),
            peak_above_reference_after_switch: after(self.above_after),
            peak_below_reference_after_switch: after(self.below_after),
            substitute_deviation_peak: after(self.substitute_peak),
            substitute_deviation_rms: after((self.substitute_sq / n).sqrt()),
            iae_after_onset: self.iae,
            settling_band: after(self.band),
            settling_time_s,
            saturated_fraction_after_onset: self.saturated_ticks as f64
                / self.ticks_after_onset as f64,
            iae_fault_free: references.iae_fault_free,
            iae_from_fault_free: self.iae_from_twin,
            iae_oracle: references.iae_oracle,
            peak_deviation_oracle: references.peak_deviation_oracle,
        })
    }
}

/// What the reference runs beside a run gave (all `None` without them).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct References {
    /// IAE of the fault-free twin's watched state from its reference after the onset, unit·s.
    pub iae_fault_free: Option<f64>,
    /// IAE of the oracle run (switched at the onset), unit·s.
    pub iae_oracle: Option<f64>,
    /// Peak |e| of the oracle run after the onset.
    pub peak_deviation_oracle: Option<f64>,
}

/// How a run hid its sensor fault (`summary.json`'s `reconfiguration_quality`; see the module
/// doc for the definitions). Values are in the watched state's unit unless named otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconfigQuality {
    /// The watched state (of the first faulted sensor).
    pub state: String,
    /// First tick with a reconfiguration in force, s.
    pub switch_t_s: Option<f64>,
    /// Peak |x_true − x_ref| from the onset to the switch (to the end without one).
    pub peak_deviation_before_switch: f64,
    /// u_cmd(t_sw) − u_cmd(t_sw − dt) per input, in the inputs' units.
    pub control_jump_at_switch: Option<Vec<f64>>,
    /// The largest |control jump| at the switch as a fraction of its input's range.
    pub control_jump_fraction_at_switch: Option<f64>,
    /// Largest one-tick command change from the onset to the switch, fraction of the range.
    pub peak_control_step_fraction_before_switch: f64,
    /// Largest one-tick command change from the switch on, fraction of the range.
    pub peak_control_step_fraction_after_switch: Option<f64>,
    /// Largest |du/dt| per input from the switch on, input units/s.
    pub peak_control_rate_after_switch: Option<Vec<f64>>,
    /// max (x_true − x_ref) from the switch on (overshoot above the reference).
    pub peak_above_reference_after_switch: Option<f64>,
    /// min (x_true − x_ref) from the switch on (undershoot, ≤ the above).
    pub peak_below_reference_after_switch: Option<f64>,
    /// Peak |x_used − x_true| from the switch on (the substituted signal's error).
    pub substitute_deviation_peak: Option<f64>,
    /// RMS |x_used − x_true| from the switch on.
    pub substitute_deviation_rms: Option<f64>,
    /// Σ |x_true − x_ref|·dt from the onset on, unit·s.
    pub iae_after_onset: f64,
    /// The settling band: 10 % of the largest |y − x_true| up to the switch.
    pub settling_band: Option<f64>,
    /// Time from the switch until |x_true − x_ref| stays within the band, s (`None`: outside at
    /// the end, or no switch).
    pub settling_time_s: Option<f64>,
    /// Fraction of ticks from the onset on with a command at a limit.
    pub saturated_fraction_after_onset: f64,
    /// IAE of the fault-free twin from the onset on, unit·s (`flatbed run` only).
    pub iae_fault_free: Option<f64>,
    /// Σ |x_true − x_true of the fault-free twin|·dt from the onset on, unit·s.
    pub iae_from_fault_free: Option<f64>,
    /// IAE of the oracle that switches at the onset, unit·s.
    pub iae_oracle: Option<f64>,
    /// Peak |x_true − x_ref| of the oracle from the onset on.
    pub peak_deviation_oracle: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds one tick of a one-state, one-input loop (limits 0..10) at time `t` (dt = 0.5 s).
    fn tick(s: &mut QualitySums, t: f64, after: bool, switched: bool, e: f64, meas: f64, u: f64) {
        let tick = Tick {
            t_s: t,
            x_true: &[1.0 + e],
            y: &[1.0 + e + meas],
            x_used: &[1.0 + e + meas / 2.0],
            x_ref: &[1.0],
            u_cmd: &[u],
            u_applied: &[u],
            u_ff: &[0.0],
            residuals: &[],
            normalised: &[],
            thresholds: &[],
            fired: 0,
            isolated: 0,
            reconfigured: switched,
        };
        s.add(&tick, after, &[0.0], &[10.0]);
    }

    #[test]
    fn a_hand_made_switch_gives_its_peaks_jump_iae_settling_and_saturation() {
        let mut s = QualitySums::new(0.5);
        s.watch(0);
        // Before the onset nothing counts, but the last command is kept for the first step.
        tick(&mut s, 0.0, false, false, 9.0, 0.0, 2.0);
        // Onset: the fault (0.4 measured) drives e down to −0.3, the command rises 2 → 3 → 4.
        tick(&mut s, 0.5, true, false, -0.1, 0.4, 3.0);
        tick(&mut s, 1.0, true, false, -0.3, 0.4, 4.0);
        // Switch: the command jumps to its limit 10, e overshoots +0.2, then settles to 0.02.
        tick(&mut s, 1.5, true, true, 0.2, 0.4, 10.0);
        tick(&mut s, 2.0, true, true, -0.05, 0.4, 9.0);
        tick(&mut s, 2.5, true, true, 0.02, 0.4, 9.0);
        let q = s
            .quality("x", References::default())
            .expect("watched, after the onset");
        assert_eq!(q.switch_t_s, Some(1.5));
        assert!((q.peak_deviation_before_switch - 0.3).abs() < 1e-12);
        assert_eq!(q.control_jump_at_switch, Some(vec![6.0]));
        assert_eq!(q.control_jump_fraction_at_switch, Some(0.6));
        assert!((q.peak_control_step_fraction_before_switch - 0.1).abs() < 1e-12);
        assert_eq!(q.peak_control_step_fraction_after_switch, Some(0.6));
        assert_eq!(q.peak_control_rate_after_switch, Some(vec![12.0]));
        assert_eq!(
            q.peak_above_reference_after_switch
                .map(|v| (v * 1e9).round()),
            Some(2e8)
        );
        assert_eq!(
            q.peak_below_reference_after_switch
                .map(|v| (v * 1e9).round()),
            Some(-5e7)
        );
        // x_used − x_true = half the measured fault from the switch on.
        assert!((q.substitute_deviation_peak.expect("switched") - 0.2).abs() < 1e-12);
        assert!((q.substitute_deviation_rms.expect("switched") - 0.2).abs() < 1e-12);
        // Σ |e|·dt over the five ticks after the onset.
        let iae = (0.1 + 0.3 + 0.2 + 0.05 + 0.02) * 0.5;
        assert!((q.iae_after_onset - iae).abs() < 1e-12);
        // Band 10 % of 0.4; last outside at 2.0 s, so settled at 2.5 s, 1 s after the switch.
        assert!((q.settling_band.expect("switched") - 0.04).abs() < 1e-12);
        assert!((q.settling_time_s.expect("settled") - 1.0).abs() < 1e-12);
        // At the limit 10 in one of five ticks.
        assert!((q.saturated_fraction_after_onset - 0.2).abs() < 1e-12);
        assert_eq!(q.iae_fault_free, None);
        assert!((s.peak_deviation_after_onset() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn no_switch_no_watch_and_still_outside_are_reported_as_absent() {
        let mut s = QualitySums::new(1.0);
        tick(&mut s, 0.0, true, false, 0.5, 0.4, 1.0);
        assert_eq!(
            s.quality("x", References::default()),
            None,
            "nothing watched"
        );
        s.watch(0);
        let q = s.quality("x", References::default());
        assert_eq!(q, None, "no tick after the onset yet");
        tick(&mut s, 1.0, true, false, 0.5, 0.4, 1.0);
        let q = s.quality("x", References::default()).expect("one tick");
        assert_eq!(
            (q.switch_t_s, q.settling_time_s, q.control_jump_at_switch),
            (None, None, None)
        );
        tick(&mut s, 2.0, true, true, 0.5, 0.4, 1.0);
        let q = s.quality("x", References::default()).expect("switched");
        assert_eq!(q.settling_time_s, None, "outside the band at the end");
        s.add_twin_gap(-0.25);
        let q = s.quality("x", References::default()).expect("switched");
        assert_eq!(q.iae_from_fault_free, Some(0.25));
    }
}
