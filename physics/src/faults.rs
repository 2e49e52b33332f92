//! Injected faults: what the world does to a sensor reading or an actuator value.

use serde::{Deserialize, Serialize};

/// How a fault changes a signal s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// s + f, with f in the signal's units.
    Additive,
    /// (1 + f)·s, f dimensionless (−0.2: a 20 % loss).
    Multiplicative,
}

/// A fault's time profile and size: zero before `onset_s`, then ramps linearly to `amplitude` over
/// `ramp_s` (0: a step) and stays.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultProfile {
    /// Additive or multiplicative.
    pub kind: FaultKind,
    /// Final size f (signal units for additive, fraction for multiplicative).
    pub amplitude: f64,
    /// Onset time, s.
    pub onset_s: f64,
    /// Ramp duration, s (0: a step).
    #[serde(default)]
    pub ramp_s: f64,
}

impl FaultProfile {
    /// The fault size at time `t_s`.
    pub fn size_at(&self, t_s: f64) -> f64 {
        if t_s < self.onset_s {
            0.0
        } else if self.ramp_s > 0.0 && t_s < self.onset_s + self.ramp_s {
            self.amplitude * (t_s - self.onset_s) / self.ramp_s
        } else {
            self.amplitude
        }
    }

    /// Whether the fault is present (nonzero) at `t_s`.
    pub fn active_at(&self, t_s: f64) -> bool {
        t_s >= self.onset_s
    }

    /// Applies the fault to signal value `s` at `t_s`.
    pub fn apply(&self, s: f64, t_s: f64) -> f64 {
        let f = self.size_at(t_s);
        match self.kind {
            FaultKind::Additive => s + f,
            FaultKind::Multiplicative => (1.0 + f) * s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_step_and_ramp() {
        let step = FaultProfile {
            kind: FaultKind::Additive,
            amplitude: 0.08,
            onset_s: 250.0,
            ramp_s: 0.0,
        };
        assert_eq!(step.apply(0.3, 249.9), 0.3);
        assert!((step.apply(0.3, 250.0) - 0.38).abs() < 1e-15);
        let ramp = FaultProfile {
            kind: FaultKind::Multiplicative,
            amplitude: -0.2,
            onset_s: 10.0,
            ramp_s: 10.0,
        };
        assert!((ramp.apply(1.0, 15.0) - 0.9).abs() < 1e-15);
        assert!((ramp.apply(1.0, 30.0) - 0.8).abs() < 1e-15);
    }
}
