//! The design's stability check of reconfiguration: for every sensor a flat-output set can
//! stand in for, the delay margin of the loop through that sensor (the plant linearised at
//! operating points along the reference, the LQR with its integrators:
//! [`LqrController::delay_margin`]) against the lag each method's substitute brings, and the
//! closed loop with the flat estimate modelled as the measurement through the estimators'
//! low-pass filter (its spectral radius: the filter attenuates as it delays, so a lag beyond
//! the margin need not destabilise). A method the loop would not survive is refused by the
//! design with the numbers, and `ftc.reconfiguration = "auto"` picks the accepted method with
//! the most margin left.
//!
//! The lags: the flat estimate comes through the derivative estimators, whose low-pass
//! sections delay it by m/ωc (their group delay at low frequency, the largest: the phase lag
//! m·atan(ω/ωc) is at most m·ω/ωc); the measurement minus the estimated fault,
//! y − (ŷ − x̂), passes the signal's own dynamics unfiltered (the filtered measurement ŷ and the
//! flat estimate x̂ carry the same filters, so their difference is the fault seen through them):
//! no lag in the loop, only in the fault estimate. A blend weighs the measurement's lag (none)
//! and the replacement's: its lag is at most the method's.

use crate::closed_loop::Reference;
use crate::system_info::SystemInfo;
use anyhow::{Context, Result, bail};
use flatbed_ftc::{DelayMargin, FaultSite, FtcLayer, LqrController, Model, ReconfigMethod};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// The methods the check weighs, in the order `auto` prefers them at equal margins.
const METHODS: [ReconfigMethod; 2] = [
    ReconfigMethod::MeasurementMinusFault,
    ReconfigMethod::FlatEstimate,
];

/// The lag a method's substitute brings into the loop, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodLag {
    /// The method.
    pub method: ReconfigMethod,
    /// Its lag, s.
    pub lag_s: f64,
}

/// The loop through one sensor that a set can stand in for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorMargin {
    /// The state whose sensor is replaced (its name).
    pub state: String,
    /// The flat-output set that supplies the replacement.
    pub set: String,
    /// The least delay margin over the operating points, s (`null`: the loop tolerates any
    /// lag; 0: unstable without lag).
    pub delay_margin_s: Option<f64>,
    /// The gain crossover that sets it, rad/s.
    pub crossover_rad_s: Option<f64>,
    /// The time on the reference of the operating point where it is least, s.
    pub at_t_s: f64,
    /// The largest spectral radius over the operating points of the sampled closed loop with
    /// the flat estimate modelled as the measurement through the estimators' low-pass filter
    /// (below 1: stable; [`LqrController::spectral_radius_through_filter`]).
    pub spectral_radius_flat_estimate: f64,
    /// The methods the loop survives: the measurement minus the estimated fault when the loop
    /// is stable without lag, the flat estimate when it is stable through the filter.
    pub accepted: Vec<ReconfigMethod>,
}

/// The stability check of a design's reconfigurations (`design.json` key
/// `reconfiguration_check`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReconfigurationCheck {
    /// The lag of each method's substitute.
    pub lags: Vec<MethodLag>,
    /// The times on the reference of the operating points, s.
    pub operating_points_t_s: Vec<f64>,
    /// Per sensor a set can stand in for.
    pub sensors: Vec<SensorMargin>,
    /// The method the design's scenario runs with (its own, or what `auto` picked).
    pub method: ReconfigMethod,
}

/// The check of the loop `controller` closes around `model`, linearised on `reference` at the
/// times `times_s` (s), for every sensor hypothesis of `ftc`'s table with a replacement set.
/// `method` is the scenario's: the check's [`resolve`](ReconfigurationCheck::resolve) of it
/// is recorded, and an error when it is refused.
pub fn check<M, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>(
    info: &SystemInfo,
    model: &M,
    controller: &LqrController<NX, NU, NI>,
    ftc: &FtcLayer<NX, NU, K, N>,
    reference: &Reference<NX, NU>,
    times_s: &[f64],
    method: ReconfigMethod,
) -> Result<ReconfigurationCheck>
where
    M: Model<NX, NU>,
{
    let lags = vec![
        MethodLag {
            method: ReconfigMethod::MeasurementMinusFault,
            lag_s: 0.0,
        },
        MethodLag {
            method: ReconfigMethod::FlatEstimate,
            lag_s: ftc.estimator_delay_s(),
        },
    ];
    let points = times_s
        .iter()
        .map(|&t| {
            reference(t)
                .map(|p| (t, p))
                .with_context(|| format!("the reference at t = {t} s"))
        })
        .collect::<Result<Vec<_>>>()?;
    let names = ftc.set_names();
    let mut sensors = Vec::new();
    for hyp in &ftc.table().faults {
        let FaultSite::Sensor(k) = hyp.site else {
            continue;
        };
        let Some(set) = ftc.replacement_set(k) else {
            continue;
        };
        let least = points
            .iter()
            .map(|(t, p)| (*t, controller.delay_margin(model, &p.x, &p.u, k)))
            .min_by(|a, b| margin_order(&a.1).total_cmp(&margin_order(&b.1)));
        let Some((at_t_s, m)) = least else {
            bail!(
                "no operating point to check the loop through `{}`",
                hyp.label
            );
        };
        let tuning = ftc.settings().estimator;
        let sections = (ftc.estimator_delay_s() * tuning.cutoff_rad_s).round() as usize;
        let radius = points
            .iter()
            .map(|(_, p)| {
                controller.spectral_radius_through_filter(
                    model,
                    &p.x,
                    &p.u,
                    k,
                    tuning.cutoff_rad_s,
                    sections,
                )
            })
            .fold(0.0_f64, f64::max);
        let mut accepted = Vec::new();
        if m.tolerates(0.0) {
            accepted.push(ReconfigMethod::MeasurementMinusFault);
        }
        if radius < 1.0 {
            accepted.push(ReconfigMethod::FlatEstimate);
        }
        sensors.push(SensorMargin {
            state: info.states[k].name.clone(),
            set: names[set].to_string(),
            delay_margin_s: m.margin_s,
            crossover_rad_s: m.crossover_rad_s,
            at_t_s,
            spectral_radius_flat_estimate: radius,
            accepted,
        });
    }
    let mut c = ReconfigurationCheck {
        lags,
        operating_points_t_s: times_s.to_vec(),
        sensors,
        method: ReconfigMethod::Off,
    };
    c.method = c.resolve(method)?;
    Ok(c)
}

/// A margin as a number to order by (any lag: +∞).
fn margin_order(m: &DelayMargin) -> f64 {
    m.margin_s.unwrap_or(f64::INFINITY)
}

impl ReconfigurationCheck {
    /// The lag of `method`'s substitute, s (none for `off`).
    pub fn lag_s(&self, method: ReconfigMethod) -> f64 {
        self.lags
            .iter()
            .find(|l| l.method == method)
            .map_or(0.0, |l| l.lag_s)
    }

    /// The method to run for the scenario's `method`: `off` and an accepted method as they
    /// are, `auto` the method accepted for every sensor with the most margin left (least over
    /// the sensors of margin − lag; `off` when none is), and an error with the numbers for a
    /// method some sensor's loop would not survive.
    pub fn resolve(&self, method: ReconfigMethod) -> Result<ReconfigMethod> {
        match method {
            ReconfigMethod::Off => Ok(method),
            ReconfigMethod::Auto => {
                let left = |m: ReconfigMethod| {
                    self.sensors
                        .iter()
                        .map(|s| s.delay_margin_s.unwrap_or(f64::INFINITY) - self.lag_s(m))
                        .fold(f64::INFINITY, f64::min)
                };
                Ok(METHODS
                    .into_iter()
                    .filter(|m| self.sensors.iter().all(|s| s.accepted.contains(m)))
                    .fold(None, |best: Option<ReconfigMethod>, m| match best {
                        Some(b) if left(b) >= left(m) => Some(b),
                        _ => Some(m),
                    })
                    .unwrap_or(ReconfigMethod::Off))
            }
            m => {
                let refused: Vec<&SensorMargin> = self
                    .sensors
                    .iter()
                    .filter(|s| !s.accepted.contains(&m))
                    .collect();
                if refused.is_empty() {
                    return Ok(m);
                }
                let mut why = String::new();
                for s in refused {
                    let _ = write!(
                        why,
                        "; sensor `{}`: the substitute lags {:.3} s, the loop's delay margin is \
                         {} (t = {:.1} s on the reference), the closed loop's spectral radius \
                         through the estimators' filter {:.4}",
                        s.state,
                        self.lag_s(m),
                        margin_text(s),
                        s.at_t_s,
                        s.spectral_radius_flat_estimate
                    );
                }
                bail!(
                    "key `ftc.reconfiguration`: `{}` would make the loop unstable{why}; use a \
                     method the check accepts, or `auto` (picks `{}`)",
                    m,
                    self.resolve(ReconfigMethod::Auto)?
                )
            }
        }
    }

    /// The check for people: one line per sensor.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let lags: Vec<String> = self
            .lags
            .iter()
            .map(|l| format!("{} {:.3} s", l.method, l.lag_s))
            .collect();
        let _ = writeln!(
            s,
            "reconfiguration check (substitute lags: {}); runs with `{}`",
            lags.join(", "),
            self.method
        );
        for m in &self.sensors {
            let accepted: Vec<String> = m.accepted.iter().map(|a| a.to_string()).collect();
            let _ = writeln!(
                s,
                "  {} (from set {}): delay margin {} at t = {:.1} s; spectral radius through \
                 the filter {:.4}; accepted: {}",
                m.state,
                m.set,
                margin_text(m),
                m.at_t_s,
                m.spectral_radius_flat_estimate,
                if accepted.is_empty() {
                    "none".to_string()
                } else {
                    accepted.join(", ")
                }
            );
        }
        s
    }
}

fn margin_text(m: &SensorMargin) -> String {
    match (m.delay_margin_s, m.crossover_rad_s) {
        (None, _) => "unbounded (no gain crossover)".to_string(),
        (Some(d), Some(w)) => format!("{d:.3} s (crossover {w:.3} rad/s)"),
        (Some(d), None) => format!("{d:.3} s (unstable without lag)"),
    }
}
