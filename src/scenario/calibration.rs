//! The `ftc.calibration` key: which calibration protocol the design runs (`thesis` or `box`)
//! and its numbers, checked here; the protocol itself runs in the design layer
//! (`calibration::calibrate`).

use super::{FieldError, check_range};
use serde::{Deserialize, Serialize};

/// Largest number of calibration runs (training and held-out together) one design may ask for.
pub const MAX_CALIBRATION_RUNS: usize = 100_000;

/// The calibration protocol of a scenario (`ftc.calibration`). TOML:
/// `{ protocol = "thesis" }` (the default) or `{ protocol = "box", range = 0.2, … }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "protocol", rename_all = "snake_case", from = "StrictProtocol")]
pub enum CalibrationProtocol {
    /// Thesis 2.5.4: the system's named parameter variations.
    #[default]
    Thesis,
    /// Corners and a Latin hypercube of the whole mismatch box, plus held-out points.
    Box(BoxProtocol),
}

/// [`CalibrationProtocol`] as read (unknown keys of `thesis` are errors, as for decision rules).
#[derive(Deserialize)]
#[serde(tag = "protocol", rename_all = "snake_case", deny_unknown_fields)]
enum StrictProtocol {
    Thesis {},
    Box(BoxProtocol),
}

impl From<StrictProtocol> for CalibrationProtocol {
    fn from(p: StrictProtocol) -> Self {
        match p {
            StrictProtocol::Thesis {} => Self::Thesis,
            StrictProtocol::Box(b) => Self::Box(b),
        }
    }
}

impl CalibrationProtocol {
    /// Whether this is the thesis protocol.
    pub fn is_thesis(&self) -> bool {
        matches!(self, Self::Thesis)
    }
}

/// The box protocol's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxProtocol {
    /// Half-width of the box: every mismatch key in [−range, range] (relative; 0.2 = ±20 %).
    /// Default 0.2.
    pub range: f64,
    /// Include the box's 2^k corners. Default true.
    pub corners: bool,
    /// Latin-hypercube points inside the box used for tuning. Default 24.
    pub samples: usize,
    /// Latin-hypercube points (another stream) and noise seeds used only to check the tuned
    /// design. Default 24.
    pub held_out: usize,
    /// Noise seeds per point (training and held-out). Default 1.
    pub seeds: u64,
}

impl Default for BoxProtocol {
    fn default() -> Self {
        Self {
            range: 0.2,
            corners: true,
            samples: 24,
            held_out: 24,
            seeds: 1,
        }
    }
}

/// Checks a protocol's numbers (key paths relative to `ftc.calibration`).
pub fn check_protocol(p: &CalibrationProtocol) -> Result<(), FieldError> {
    let CalibrationProtocol::Box(b) = p else {
        return Ok(());
    };
    check_range("range", b.range, 1e-6..=0.99, "(relative)")?;
    let max = MAX_CALIBRATION_RUNS;
    if b.samples > max || b.held_out > max {
        return Err(FieldError::new(
            if b.samples > max {
                "samples"
            } else {
                "held_out"
            },
            format!("at most {max} points"),
        ));
    }
    if !b.corners && b.samples == 0 {
        return Err(FieldError::new(
            "samples",
            "with `corners = false` at least one point is needed to tune on",
        ));
    }
    if b.seeds == 0 || b.seeds > crate::limits::MAX_SEEDS {
        return Err(FieldError::new(
            "seeds",
            format!("must be 1 to {}, got {}", crate::limits::MAX_SEEDS, b.seeds),
        ));
    }
    Ok(())
}
