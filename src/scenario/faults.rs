//! The `[[faults]]` of a scenario: one injected fault each.

use flatbed_physics::{FaultKind, FaultProfile, FaultShape};
use serde::{Deserialize, Serialize};

/// One injected fault: the signal it acts on and its time profile (step, ramp, drift, stuck-at,
/// intermittent; keys as in [`FaultProfile`]):
///
/// ```toml
/// [[faults]]
/// target = "x2"          # a state (sensor), an input (actuator) or a plant target (`rotor1`)
/// kind = "additive"      # or "multiplicative" (not for stuck-at)
/// amplitude = 0.08       # signal units, or a fraction (−0.2: a 20 % loss)
/// onset_s = 250.0
/// ramp_s = 0.0           # optional: a ramp; or `profile = "drift" | "stuck-at" | "intermittent"`
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSection {
    /// The faulty signal: a state name (its sensor, e.g. `"x2"`), an input name (its actuator,
    /// `"u1"`), or a plant-level target of a higher-fidelity plant (`"rotor1"`).
    pub target: String,
    /// Onset and time profile.
    #[serde(flatten)]
    pub profile: FaultProfile,
}

impl FaultSection {
    /// A step of `amplitude` (signal units, or a fraction if multiplicative) on `target` at
    /// `onset_s` (s).
    pub fn step(target: &str, kind: FaultKind, amplitude: f64, onset_s: f64) -> Self {
        Self {
            target: target.to_string(),
            profile: FaultProfile::step_or_ramp(kind, amplitude, onset_s, 0.0),
        }
    }

    /// The same fault at the other sign (see [`FaultProfile::opposite`]).
    pub fn opposite(&self) -> Self {
        Self {
            target: self.target.clone(),
            profile: self.profile.opposite(),
        }
    }

    /// Onset, s.
    pub fn onset_s(&self) -> f64 {
        self.profile.onset_s
    }

    /// Additive or multiplicative (`None` for stuck-at).
    pub fn kind(&self) -> Option<FaultKind> {
        self.profile.kind()
    }

    /// The size the fault reaches: a step's, ramp's or intermittent fault's amplitude, a
    /// drift's cap; `None` for an uncapped drift or stuck-at.
    pub fn amplitude(&self) -> Option<f64> {
        match self.profile.shape {
            FaultShape::Step { amplitude, .. }
            | FaultShape::Ramp { amplitude, .. }
            | FaultShape::Intermittent { amplitude, .. } => Some(amplitude),
            FaultShape::Drift { cap, .. } => cap,
            FaultShape::StuckAt => None,
        }
    }

    /// The profile's name as written in files (`step`, `ramp`, `drift`, `stuck-at`,
    /// `intermittent`).
    pub fn profile_name(&self) -> &'static str {
        match self.profile.shape {
            FaultShape::Step { .. } => "step",
            FaultShape::Ramp { .. } => "ramp",
            FaultShape::Drift { .. } => "drift",
            FaultShape::StuckAt => "stuck-at",
            FaultShape::Intermittent { .. } => "intermittent",
        }
    }
}
