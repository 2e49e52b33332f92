//! How a simulation ends when the world, not the controller, makes it stop.

use serde::Serialize;
use thiserror::Error;

/// A plant that can no longer be simulated meaningfully. Carries the numbers that explain it.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantFailure {
    /// A state became non-finite or left its physical range by orders of magnitude.
    #[error("diverged: {signal} = {value} at t = {t_s:.3} s")]
    Diverged {
        /// Name of the offending signal.
        signal: String,
        /// Its value (may be NaN).
        value: f64,
        /// Simulation time, s.
        t_s: f64,
    },
    /// The vehicle hit the ground faster than it can land.
    #[error("crashed at t = {t_s:.3} s, vertical speed {speed_m_s:.2} m/s")]
    Crashed {
        /// Simulation time, s.
        t_s: f64,
        /// Impact speed, m/s.
        speed_m_s: f64,
    },
    /// The vehicle turned over (tilt beyond the limit).
    #[error("flipped at t = {t_s:.3} s, tilt {tilt_rad:.2} rad")]
    Flipped {
        /// Simulation time, s.
        t_s: f64,
        /// Tilt of the body z axis from the world z axis, rad.
        tilt_rad: f64,
    },
    /// A tank level left [0, height].
    #[error("tank {tank} level {level_m:.4} m out of range at t = {t_s:.3} s")]
    LevelOutOfRange {
        /// Tank number, 1-based.
        tank: usize,
        /// The level, m.
        level_m: f64,
        /// Simulation time, s.
        t_s: f64,
    },
    /// A tank of the fluid-column plant overflowed: its water rose above the rim (any amount
    /// counts; see [`AtLimits`](crate::fluid_tanks::AtLimits)).
    #[error(
        "tank {tank} overflowed at t = {t_s:.3} s: {volume_m3:.4e} m³ in a tank that holds \
         {capacity_m3:.4e} m³"
    )]
    Overflowed {
        /// Tank number, 1-based.
        tank: usize,
        /// The volume the tank would hold without the spill, m³.
        volume_m3: f64,
        /// The tank's capacity (up to its rim), m³.
        capacity_m3: f64,
        /// Simulation time, s.
        t_s: f64,
    },
    /// A tank of the fluid-column plant ran dry: its outflow asked for more water than it held.
    #[error("tank {tank} ran dry at t = {t_s:.3} s: outflow short by {deficit_m3:.4e} m³")]
    RanDry {
        /// Tank number, 1-based.
        tank: usize,
        /// The water the outflow lacked (the negative volume it would have reached), m³.
        deficit_m3: f64,
        /// Simulation time, s.
        t_s: f64,
    },
}

impl PlantFailure {
    /// The failure's kind as written in files (`diverged`, `crashed`, `flipped`,
    /// `level_out_of_range`, `overflowed`, `ran_dry`): the `kind` tag of its serde form.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Diverged { .. } => "diverged",
            Self::Crashed { .. } => "crashed",
            Self::Flipped { .. } => "flipped",
            Self::LevelOutOfRange { .. } => "level_out_of_range",
            Self::Overflowed { .. } => "overflowed",
            Self::RanDry { .. } => "ran_dry",
        }
    }

    /// When it happened, s.
    pub fn t_s(&self) -> f64 {
        match self {
            Self::Diverged { t_s, .. }
            | Self::Crashed { t_s, .. }
            | Self::Flipped { t_s, .. }
            | Self::LevelOutOfRange { t_s, .. }
            | Self::Overflowed { t_s, .. }
            | Self::RanDry { t_s, .. } => *t_s,
        }
    }
}

/// Checks a state vector for non-finite entries, naming the first one.
pub fn check_finite(names: &[&str], values: &[f64], t_s: f64) -> Result<(), PlantFailure> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(PlantFailure::Diverged {
            signal: names
                .get(i)
                .map_or_else(|| format!("state[{i}]"), |n| (*n).to_string()),
            value: values[i],
            t_s,
        }),
    }
}
