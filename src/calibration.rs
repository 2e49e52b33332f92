//! The threshold protocol of thesis 2.5.4, shared by every system: fault-free runs with named
//! parameter variations, several noise seeds each (seeds `base + 1000 + i`, apart from the
//! experiments' seeds); threshold = margin × worst peak after the start-up transient.

use crate::closed_loop::ExitStatus;
use crate::scenario::Scenario;
use anyhow::{Result, anyhow};
use flatbed_ftc::ThresholdSet;

/// One parameter variation: its name and how it changes the plant of a scenario.
pub type Variation<'a> = (&'a str, &'a dyn Fn(&mut Scenario) -> Result<()>);

/// Runs the protocol. `run` simulates one fault-free scenario and returns how it ended and the
/// largest |raw residual| of each residual (in `residuals` order).
pub fn thresholds(
    sc: &Scenario,
    seeds: u64,
    variations: &[Variation<'_>],
    residuals: Vec<String>,
    run: impl Fn(&Scenario) -> Result<(ExitStatus, Vec<f64>)>,
) -> Result<ThresholdSet> {
    let mut runs = Vec::new();
    let mut peaks = Vec::new();
    for (name, vary) in variations {
        for i in 0..seeds {
            let mut s = sc.clone();
            s.faults.clear();
            s.seed = sc.seed + 1000 + i;
            vary(&mut s)?;
            let (exit, peak) = run(&s)?;
            if exit != ExitStatus::Completed {
                return Err(anyhow!(
                    "calibration run {name} (seed {}) did not complete: {exit:?}",
                    s.seed
                ));
            }
            runs.push(format!("{name} seed {}", s.seed));
            peaks.push(peak);
        }
    }
    Ok(ThresholdSet::from_peaks(
        residuals,
        runs,
        &peaks,
        sc.ftc.margin,
    ))
}
