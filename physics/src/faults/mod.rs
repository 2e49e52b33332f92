//! Injected faults: what the world does to a sensor reading or an actuator value.
//!
//! A fault acts on one signal s (a sensor's reading after its noise, or an actuator's value after
//! saturation). Before its onset it does nothing. From the onset it follows a time profile:
//!
//! | `profile` | from the onset, the signal becomes |
//! |---|---|
//! | `"step"` | s ⊕ a: the full amplitude a at once |
//! | `"ramp"` | s ⊕ a·(t − t₀)/T_r during the ramp, then s ⊕ a |
//! | `"drift"` | s ⊕ ρ·(t − t₀), a ramp that does not stop, optionally capped at a |
//! | `"stuck-at"` | the last value the signal had before the onset, held for ever |
//! | `"intermittent"` | s ⊕ a while on, s while off, in a seeded random on/off pattern |
//!
//! where t₀ = `onset_s`, ⊕ is the fault's `kind` (additive: s + f, multiplicative: (1 + f)·s),
//! T_r = `ramp_s` and ρ = `rate_per_s`. [`FaultProfile`] lists the keys of each profile.
//!
//! In a scenario file a fault is one inline table (the scenario adds the `target` it acts on):
//!
//! ```
//! use flatbed_physics::{FaultKind, FaultProfile, FaultShape};
//! #[derive(serde::Deserialize)]
//! struct File {
//!     faults: Vec<FaultProfile>,
//! }
//! let file: File = toml::from_str(
//!     r#"
//! faults = [
//!   ## step, written as before profiles existed: no `profile`, no `ramp_s`
//!   { kind = "additive", amplitude = 0.08, onset_s = 250 },
//!   ## ramp, old form (ramp_s > 0 without `profile`) and explicit form
//!   { kind = "multiplicative", amplitude = -0.2, onset_s = 250, ramp_s = 50 },
//!   { kind = "multiplicative", amplitude = -0.2, onset_s = 250, profile = "ramp", ramp_s = 50 },
//!   ## drift of 1e-4 m/s, capped at 0.08 m (drop `amplitude` for an unbounded drift)
//!   { kind = "additive", amplitude = 0.08, onset_s = 250, profile = "drift", rate_per_s = 1e-4 },
//!   ## the reading freezes at its last value before t = 250 s
//!   { onset_s = 250, profile = "stuck-at" },
//!   ## +0.08 m for 5 s out of every 20 s, at a random place in each period
//!   { kind = "additive", amplitude = 0.08, onset_s = 250, profile = "intermittent",
//!     period_s = 20, duty = 0.25, pattern_seed = 7 },
//! ]
//! "#,
//! )?;
//! assert_eq!(file.faults.len(), 6);
//! assert_eq!(file.faults[1], file.faults[2]);
//! assert_eq!(
//!     file.faults[3].shape,
//!     FaultShape::Drift { kind: FaultKind::Additive, rate_per_s: 1e-4, cap: Some(0.08) }
//! );
//! // 300 s is 50 s into the drift: 1e-4 m/s · 50 s = 5 mm.
//! assert!((file.faults[3].value_at(300.0).effect(0.4, 0.4) - 5e-3).abs() < 1e-15);
//! # Ok::<(), toml::de::Error>(())
//! ```
//!
//! Keys a profile does not use are rejected (`ramp_s` on a drift, `amplitude` on a stuck-at),
//! as are unknown keys; values are checked by [`FaultProfile::validate`] while parsing.
//!
//! The per-tick "fault truth" is [`FaultProfile::value_at`] (pure, from the profile alone) and,
//! for the deviation the fault actually caused including a stuck-at's held value, the chains'
//! `fault_effect()` (see [`crate::SensorChain::fault_effect`]).

mod file_form;
mod intermittent;

use crate::invalid_param::{InvalidParam, positive};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// How a fault changes a signal s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// s + f, with f in the signal's units.
    Additive,
    /// (1 + f)·s, f dimensionless (−0.2: a 20 % loss); f ≥ −1, so the gain 1 + f is never
    /// negative.
    Multiplicative,
}

// `Display` writes the name as written in files (`additive`, `multiplicative`): the serde name.
serde_plain::derive_display_from_serialize!(FaultKind);

impl FaultKind {
    /// The fault value of size `f` of this kind.
    fn value(self, f: f64) -> FaultValue {
        match self {
            FaultKind::Additive => FaultValue::Additive(f),
            FaultKind::Multiplicative => FaultValue::Multiplicative(f),
        }
    }
}

/// What a fault does to its signal s at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultValue {
    /// s + f, f in the signal's units (`Additive(0.0)`: no change, as before the onset).
    Additive(f64),
    /// (1 + f)·s, f dimensionless.
    Multiplicative(f64),
    /// s is replaced by the value held since the onset (a stuck-at fault).
    Stuck,
}

impl FaultValue {
    /// The faulty signal, from the fault-free value `s` and the value `held` a stuck signal
    /// keeps (both in the signal's units; `held` matters only for [`FaultValue::Stuck`]).
    pub fn apply(self, s: f64, held: f64) -> f64 {
        match self {
            FaultValue::Additive(f) => s + f,
            FaultValue::Multiplicative(f) => (1.0 + f) * s,
            FaultValue::Stuck => held,
        }
    }

    /// The deviation the fault causes, faulty − fault-free, in the signal's units: f, f·s or
    /// held − s.
    pub fn effect(self, s: f64, held: f64) -> f64 {
        match self {
            FaultValue::Additive(f) => f,
            FaultValue::Multiplicative(f) => f * s,
            FaultValue::Stuck => held - s,
        }
    }

    /// The fault size f (signal units if additive, fraction if multiplicative); `None` for a
    /// stuck signal, whose size is its [`effect`](FaultValue::effect).
    pub fn size(self) -> Option<f64> {
        match self {
            FaultValue::Additive(f) | FaultValue::Multiplicative(f) => Some(f),
            FaultValue::Stuck => None,
        }
    }
}

/// One injected fault: its onset and its time profile.
///
/// The scenario-file form is a flat table; `onset_s` is always required, the other keys depend
/// on `profile`:
///
/// | key | used by | meaning |
/// |---|---|---|
/// | `profile` | — | `"step"`, `"ramp"`, `"drift"`, `"stuck-at"` or `"intermittent"`. Default: `"ramp"` if `ramp_s` is given and ≠ 0, else `"step"` (the form before profiles existed) |
/// | `onset_s` | all | onset time t₀, s; the fault does nothing before it |
/// | `kind` | all but stuck-at | `"additive"` (s + f) or `"multiplicative"` ((1 + f)·s) |
/// | `amplitude` | step, ramp, intermittent (required); drift (optional cap) | size f: signal units (additive) or fraction (multiplicative, ≥ −1; −0.2 = 20 % loss) |
/// | `ramp_s` | ramp | ramp duration, s, > 0 (without `profile`, 0 means a step) |
/// | `rate_per_s` | drift | df/dt: signal units per second (additive) or fraction per second (multiplicative) |
/// | `period_s` | intermittent | period T of the on/off pattern, s, > 0 |
/// | `duty` | intermittent | fraction d of each period the fault is on, in (0, 1]; 1: always on |
/// | `pattern_seed` | intermittent | seed of the on/off pattern, 0 ≤ seed < 2⁶³ in TOML; default 0 |
///
/// Parsing checks the values ([`FaultProfile::validate`]) and rejects keys that the profile does
/// not use. Serialising writes `profile` explicitly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "file_form::FaultProfileFile",
    into = "file_form::FaultProfileFile"
)]
pub struct FaultProfile {
    /// Onset time t₀, s: before it the signal is fault-free.
    pub onset_s: f64,
    /// The time profile from the onset.
    pub shape: FaultShape,
}

/// A fault's time profile from its onset t₀; f(t) is the size applied by `kind`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultShape {
    /// f = `amplitude` from t₀ on.
    Step {
        /// Additive or multiplicative.
        kind: FaultKind,
        /// Size f: signal units (additive) or fraction (multiplicative, ≥ −1).
        amplitude: f64,
    },
    /// f = `amplitude`·(t − t₀)/`ramp_s` until t₀ + `ramp_s`, then `amplitude`.
    Ramp {
        /// Additive or multiplicative.
        kind: FaultKind,
        /// Final size f: signal units (additive) or fraction (multiplicative, ≥ −1).
        amplitude: f64,
        /// Ramp duration, s, > 0.
        ramp_s: f64,
    },
    /// f = `rate_per_s`·(t − t₀), held at `cap` once it gets there (if a cap is given).
    Drift {
        /// Additive or multiplicative.
        kind: FaultKind,
        /// df/dt: signal units per second (additive) or fraction per second (multiplicative).
        rate_per_s: f64,
        /// Largest |f|, same sign as `rate_per_s` (file key `amplitude`); `None`: unbounded. A
        /// multiplicative drift with a negative rate needs a cap ≥ −1.
        cap: Option<f64>,
    },
    /// From t₀ the signal holds the last value it had before t₀.
    ///
    /// A sensor holds its last *output* (true value plus that sample's noise), since a frozen
    /// sensor repeats its last reading, noise included, and that reading is what the monitor saw
    /// last; an actuator holds the last value it *applied* (after saturation). If the chain had
    /// no output before t₀ (the fault is stuck from the first tick), it holds the first value it
    /// would have output. The noise generator keeps drawing while a sensor is stuck, so the noise
    /// on the other channels and in later runs is the same as without the fault.
    StuckAt,
    /// f = `amplitude` while the seeded on/off pattern is on, 0 while off.
    ///
    /// Time from t₀ is cut into periods of `period_s`; in period k the fault is on for exactly
    /// `duty`·`period_s`, over one interval starting u_k·(1 − `duty`)·`period_s` into the period,
    /// with u_k uniform in [0, 1) drawn from `pattern_seed` (SplitMix64, see below). The duty over
    /// whole periods is exactly `duty`; gaps between pulses range from 0 to
    /// 2·(1 − `duty`)·`period_s`. The pattern is a pure function of the profile and t: it uses no
    /// state and never draws from the chain's noise generator, so adding or removing an
    /// intermittent fault changes no noise sample, and recording the fault truth from a copy of
    /// the profile gives exactly the pattern the chain applied.
    ///
    /// u_k is the (k + 1)-th output of SplitMix64 (Steele, Lea & Flood 2014) started at
    /// `pattern_seed`, its top 53 bits scaled to [0, 1).
    Intermittent {
        /// Additive or multiplicative.
        kind: FaultKind,
        /// Size f while on: signal units (additive) or fraction (multiplicative, ≥ −1).
        amplitude: f64,
        /// Period of the pattern, s, > 0.
        period_s: f64,
        /// Fraction of each period the fault is on, in (0, 1].
        duty: f64,
        /// Seed of the on/off pattern: equal seeds give equal patterns.
        pattern_seed: u64,
    },
}

/// Why a fault profile is not valid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FaultProfileError {
    /// A value outside its range (non-finite, negative duration, duty outside (0, 1], a
    /// multiplicative size below −1, …).
    #[error(transparent)]
    Value(#[from] InvalidParam),
    /// The profile needs a key that is missing.
    #[error("profile \"{profile}\" needs key `{key}`")]
    MissingKey {
        /// The profile's file name (`"drift"`, …).
        profile: &'static str,
        /// The missing key.
        key: &'static str,
    },
    /// A key the profile does not use.
    #[error("key `{key}` does not apply to profile \"{profile}\"")]
    KeyNotApplicable {
        /// The profile's file name.
        profile: &'static str,
        /// The key given.
        key: &'static str,
    },
    /// A multiplicative drift towards loss with no cap: its gain 1 + f would turn negative.
    #[error(
        "a multiplicative drift with rate_per_s = {rate_per_s} < 0 needs `amplitude` ≥ -1 as its \
         cap: without one, the gain 1 + f turns negative"
    )]
    UncappedLoss {
        /// The drift rate, 1/s.
        rate_per_s: f64,
    },
}

impl FaultProfile {
    /// The same profile with the fault's size negated (the fault of the other sign): the
    /// amplitude of a step, ramp or intermittent fault, a drift's rate and cap; a stuck-at
    /// fault has no size and is returned as it is.
    pub fn opposite(&self) -> Self {
        let shape = match self.shape {
            FaultShape::Step { kind, amplitude } => FaultShape::Step {
                kind,
                amplitude: -amplitude,
            },
            FaultShape::Ramp {
                kind,
                amplitude,
                ramp_s,
            } => FaultShape::Ramp {
                kind,
                amplitude: -amplitude,
                ramp_s,
            },
            FaultShape::Drift {
                kind,
                rate_per_s,
                cap,
            } => FaultShape::Drift {
                kind,
                rate_per_s: -rate_per_s,
                cap: cap.map(|c| -c),
            },
            FaultShape::StuckAt => FaultShape::StuckAt,
            FaultShape::Intermittent {
                kind,
                amplitude,
                period_s,
                duty,
                pattern_seed,
            } => FaultShape::Intermittent {
                kind,
                amplitude: -amplitude,
                period_s,
                duty,
                pattern_seed,
            },
        };
        Self {
            onset_s: self.onset_s,
            shape,
        }
    }

    /// The profile of the form before profiles existed: a step if `ramp_s` is 0, else a linear
    /// ramp to `amplitude` over `ramp_s` seconds. Sizes and times as in [`FaultShape`]; check
    /// with [`validate`](FaultProfile::validate).
    pub fn step_or_ramp(kind: FaultKind, amplitude: f64, onset_s: f64, ramp_s: f64) -> Self {
        let shape = if ramp_s == 0.0 {
            FaultShape::Step { kind, amplitude }
        } else {
            FaultShape::Ramp {
                kind,
                amplitude,
                ramp_s,
            }
        };
        Self { onset_s, shape }
    }

    /// Additive or multiplicative; `None` for a stuck-at fault, which replaces the signal.
    pub fn kind(&self) -> Option<FaultKind> {
        match self.shape {
            FaultShape::Step { kind, .. }
            | FaultShape::Ramp { kind, .. }
            | FaultShape::Drift { kind, .. }
            | FaultShape::Intermittent { kind, .. } => Some(kind),
            FaultShape::StuckAt => None,
        }
    }

    /// What the fault does at time `t_s` (s). A pure function of the profile and `t_s`: the
    /// chains apply it, and a logger can call it on a copy of the profile for the fault truth.
    pub fn value_at(&self, t_s: f64) -> FaultValue {
        let t0 = self.onset_s;
        match self.shape {
            FaultShape::Step { kind, amplitude } => {
                kind.value(if t_s < t0 { 0.0 } else { amplitude })
            }
            FaultShape::Ramp {
                kind,
                amplitude,
                ramp_s,
            } => kind.value(if t_s < t0 {
                0.0
            } else if t_s < t0 + ramp_s {
                amplitude * (t_s - t0) / ramp_s
            } else {
                amplitude
            }),
            FaultShape::Drift {
                kind,
                rate_per_s,
                cap,
            } => {
                let f = if t_s < t0 {
                    0.0
                } else {
                    rate_per_s * (t_s - t0)
                };
                kind.value(match cap {
                    Some(c) if c >= 0.0 => f.min(c),
                    Some(c) => f.max(c),
                    None => f,
                })
            }
            FaultShape::StuckAt => {
                if t_s < t0 {
                    FaultValue::Additive(0.0)
                } else {
                    FaultValue::Stuck
                }
            }
            FaultShape::Intermittent {
                kind, amplitude, ..
            } => kind.value(if self.active_at(t_s) { amplitude } else { 0.0 }),
        }
    }

    /// Whether the fault is present at `t_s` (s): from the onset on, and for an intermittent
    /// fault only while its pattern is on.
    pub fn active_at(&self, t_s: f64) -> bool {
        match self.shape {
            FaultShape::Intermittent {
                period_s,
                duty,
                pattern_seed,
                ..
            } => intermittent::is_on(t_s - self.onset_s, period_s, duty, pattern_seed),
            _ => t_s >= self.onset_s,
        }
    }

    /// Checks every value: finite numbers, durations and periods > 0, `duty` in (0, 1],
    /// multiplicative sizes ≥ −1, a drift's cap of the rate's sign.
    pub fn validate(&self) -> Result<(), FaultProfileError> {
        finite("onset_s", self.onset_s)?;
        match self.shape {
            FaultShape::Step { kind, amplitude } => size(kind, "amplitude", amplitude)?,
            FaultShape::Ramp {
                kind,
                amplitude,
                ramp_s,
            } => {
                size(kind, "amplitude", amplitude)?;
                positive("ramp_s", ramp_s)?;
            }
            FaultShape::Drift {
                kind,
                rate_per_s,
                cap,
            } => {
                finite("rate_per_s", rate_per_s)?;
                match cap {
                    Some(c) => {
                        size(kind, "amplitude", c)?;
                        if c * rate_per_s < 0.0 {
                            return Err(InvalidParam {
                                name: "amplitude",
                                value: c,
                                requirement: "of the sign of rate_per_s (the cap of a drift)",
                            }
                            .into());
                        }
                    }
                    None if kind == FaultKind::Multiplicative && rate_per_s < 0.0 => {
                        return Err(FaultProfileError::UncappedLoss { rate_per_s });
                    }
                    None => {}
                }
            }
            FaultShape::StuckAt => {}
            FaultShape::Intermittent {
                kind,
                amplitude,
                period_s,
                duty,
                ..
            } => {
                size(kind, "amplitude", amplitude)?;
                positive("period_s", period_s)?;
                if !(duty > 0.0 && duty <= 1.0) {
                    return Err(InvalidParam {
                        name: "duty",
                        value: duty,
                        requirement: "in (0, 1]",
                    }
                    .into());
                }
            }
        }
        Ok(())
    }
}

/// Checks that `value` is finite.
fn finite(name: &'static str, value: f64) -> Result<(), InvalidParam> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidParam {
            name,
            value,
            requirement: "finite",
        })
    }
}

/// Checks a fault size of `kind`: finite, and ≥ −1 if multiplicative.
fn size(kind: FaultKind, name: &'static str, value: f64) -> Result<(), InvalidParam> {
    finite(name, value)?;
    if kind == FaultKind::Multiplicative && value < -1.0 {
        return Err(InvalidParam {
            name,
            value,
            requirement: ">= -1 for a multiplicative fault (the gain 1 + f cannot be negative)",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn additive(amplitude: f64) -> FaultShape {
        FaultShape::Step {
            kind: FaultKind::Additive,
            amplitude,
        }
    }

    #[test]
    fn step_and_ramp_reach_their_amplitude() {
        let step = FaultProfile {
            onset_s: 250.0,
            shape: additive(0.08),
        };
        assert_eq!(step.value_at(249.9).apply(0.3, 0.0), 0.3);
        assert!((step.value_at(250.0).apply(0.3, 0.0) - 0.38).abs() < 1e-15);
        let ramp = FaultProfile::step_or_ramp(FaultKind::Multiplicative, -0.2, 10.0, 10.0);
        assert!((ramp.value_at(15.0).apply(1.0, 0.0) - 0.9).abs() < 1e-15);
        assert!((ramp.value_at(30.0).apply(1.0, 0.0) - 0.8).abs() < 1e-15);
        assert_eq!(
            FaultProfile::step_or_ramp(FaultKind::Additive, 0.08, 250.0, 0.0),
            step
        );
    }

    #[test]
    fn drift_grows_at_its_rate_until_its_cap() {
        let rate = -2e-3;
        let capped = FaultProfile {
            onset_s: 100.0,
            shape: FaultShape::Drift {
                kind: FaultKind::Multiplicative,
                rate_per_s: rate,
                cap: Some(-0.5),
            },
        };
        capped.validate().expect("valid");
        let f = |t| capped.value_at(t).size().expect("a size");
        assert_eq!(f(99.0), 0.0);
        assert_eq!(f(100.0), 0.0);
        // Slope over any window before the cap (reached at 100 + 0.5/2e-3 = 350 s).
        for (a, b) in [(100.0, 101.0), (120.0, 300.0), (200.0, 349.0)] {
            assert!(((f(b) - f(a)) / (b - a) - rate).abs() < 1e-15);
        }
        for t in [350.0, 351.0, 1e4] {
            assert_eq!(f(t), -0.5);
        }
        let unbounded = FaultProfile {
            onset_s: 100.0,
            shape: FaultShape::Drift {
                kind: FaultKind::Additive,
                rate_per_s: 1e-4,
                cap: None,
            },
        };
        assert!(
            (unbounded.value_at(1e6).size().expect("a size") - 1e-4 * (1e6 - 100.0)).abs() < 1e-12
        );
    }

    #[test]
    fn stuck_at_has_no_kind_and_reports_the_held_value() {
        let p = FaultProfile {
            onset_s: 5.0,
            shape: FaultShape::StuckAt,
        };
        assert_eq!(p.kind(), None);
        assert_eq!(p.value_at(4.0), FaultValue::Additive(0.0));
        assert!(!p.active_at(4.0) && p.active_at(5.0));
        let v = p.value_at(5.0);
        assert_eq!(v.size(), None);
        assert_eq!(v.apply(0.7, 0.25), 0.25);
        assert_eq!(v.effect(0.7, 0.25), 0.25 - 0.7);
    }

    #[test]
    fn validation_names_the_field_and_value() {
        let bad = |onset_s, shape| FaultProfile { onset_s, shape }.validate();
        bad(0.0, FaultShape::StuckAt).expect("a stuck-at needs only a finite onset");
        let param = |name: &'static str, value: f64| (name, value);
        let cases = [
            (
                bad(f64::NAN, FaultShape::StuckAt),
                param("onset_s", f64::NAN),
            ),
            (
                bad(0.0, additive(f64::INFINITY)),
                param("amplitude", f64::INFINITY),
            ),
            (
                bad(
                    0.0,
                    FaultShape::Step {
                        kind: FaultKind::Multiplicative,
                        amplitude: -1.5,
                    },
                ),
                param("amplitude", -1.5),
            ),
            (
                bad(
                    0.0,
                    FaultShape::Ramp {
                        kind: FaultKind::Additive,
                        amplitude: 1.0,
                        ramp_s: -3.0,
                    },
                ),
                param("ramp_s", -3.0),
            ),
            (
                bad(
                    0.0,
                    FaultShape::Drift {
                        kind: FaultKind::Additive,
                        rate_per_s: 1e-3,
                        cap: Some(-0.1),
                    },
                ),
                param("amplitude", -0.1),
            ),
            (
                bad(
                    0.0,
                    FaultShape::Intermittent {
                        kind: FaultKind::Additive,
                        amplitude: 1.0,
                        period_s: 0.0,
                        duty: 0.5,
                        pattern_seed: 0,
                    },
                ),
                param("period_s", 0.0),
            ),
        ];
        for (result, (name, value)) in cases {
            match result {
                Err(FaultProfileError::Value(e)) => {
                    assert_eq!(e.name, name);
                    assert!(e.value.total_cmp(&value).is_eq(), "{e}");
                }
                other => panic!("{name} = {value}: expected a value error, got {other:?}"),
            }
        }
        for duty in [0.0, -0.1, 1.0 + 1e-12, f64::NAN] {
            let r = bad(
                0.0,
                FaultShape::Intermittent {
                    kind: FaultKind::Additive,
                    amplitude: 1.0,
                    period_s: 1.0,
                    duty,
                    pattern_seed: 0,
                },
            );
            assert!(
                matches!(
                    r,
                    Err(FaultProfileError::Value(InvalidParam { name: "duty", .. }))
                ),
                "duty {duty}: {r:?}"
            );
        }
        assert_eq!(
            bad(
                0.0,
                FaultShape::Drift {
                    kind: FaultKind::Multiplicative,
                    rate_per_s: -1e-3,
                    cap: None
                }
            ),
            Err(FaultProfileError::UncappedLoss { rate_per_s: -1e-3 })
        );
        // A loss may go down to zero gain; an upward multiplicative drift may be unbounded.
        for (rate_per_s, cap) in [(-1e-3, Some(-1.0)), (1e-3, None)] {
            bad(
                0.0,
                FaultShape::Drift {
                    kind: FaultKind::Multiplicative,
                    rate_per_s,
                    cap,
                },
            )
            .expect("valid drift");
        }
    }
}
