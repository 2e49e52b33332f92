//! The closed loop, for any plant: one place, one tick order.
//!
//! Tick order at t_k = k·dt (k = 0, 1, …):
//! 1. sensors read the true state (noise, then sensor faults) → y_k;
//! 2. the measured inputs u_m are the last commands (plus flow-meter noise);
//! 3. the FTC layer ticks on (y_k, u_m) and returns the state the controller may use;
//! 4. the reference is evaluated at t_k (flat feedforward x_ref, u_ref);
//! 5. the controller computes u_k from the state it was given;
//! 6. actuators saturate u_k and apply actuator faults; the plant advances by dt;
//! 7. one record per tick goes to the time series; the plant's validity is checked.

use crate::scenario::{FaultSection, Fidelity, PlantKind};
use flatbed_ftc::FaultSite;
use flatbed_ftc::{FlatError, FlatPoint, FtcLayer, LqrController};
use flatbed_physics::{ActuatorChain, FaultProfile, Plant, PlantFailure, PlantReport, SensorChain};
use nalgebra::SVector;
use serde::Serialize;

/// The flat reference: feedforward state and input at time t.
pub type Reference<const NX: usize, const NU: usize> =
    Box<dyn Fn(f64) -> Result<FlatPoint<NX, NU>, FlatError> + Send>;

/// Extra validity check of the true state (e.g. tank levels within their vessels).
pub type StateCheck<const NX: usize> =
    Box<dyn Fn(&SVector<f64, NX>, f64) -> Result<(), PlantFailure> + Send>;

/// Everything a closed-loop run needs.
pub struct LoopParts<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
> {
    /// The simulated plant.
    pub plant: Box<dyn Plant<NX, NU>>,
    /// Sensors of the states.
    pub sensors: SensorChain<NX>,
    /// Measurement noise of the inputs the FTC layer knows (commanded flows, …).
    pub input_meter: SensorChain<NU>,
    /// Actuators (limits and faults).
    pub actuators: ActuatorChain<NU>,
    /// The flat reference.
    pub reference: Reference<NX, NU>,
    /// The nominal controller.
    pub controller: LqrController<NX, NU, NI>,
    /// The FTC layer.
    pub ftc: FtcLayer<NX, NU, K, N>,
    /// Extra validity check of the true state.
    pub check: StateCheck<NX>,
    /// Control sample time, s.
    pub dt_s: f64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Fault onset (the earliest), s, if any: splits peaks into before/after.
    pub fault_onset_s: Option<f64>,
    /// Plant fidelity, for the summary.
    pub fidelity: Fidelity,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum ExitStatus {
    /// The run reached its duration.
    Completed,
    /// The plant failed (diverged, crashed, flipped, level out of range).
    PlantFailed {
        /// What happened.
        failure: PlantFailure,
    },
    /// The reference could not be evaluated (infeasible manoeuvre).
    ReferenceFailed {
        /// Time, s.
        t_s: f64,
        /// Why.
        reason: String,
    },
}

/// Columns recorded per tick, as a row-major table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    /// Column names with units where they have them.
    pub columns: Vec<String>,
    /// Row-major values.
    pub data: Vec<f64>,
}

impl TimeSeries {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        if self.columns.is_empty() {
            0
        } else {
            self.data.len() / self.columns.len()
        }
    }
    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
    /// One column's values.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        let n = self.columns.len();
        Some(self.data.chunks_exact(n).map(|r| r[i]).collect())
    }
    /// The table as CSV.
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for row in self.data.chunks_exact(self.columns.len().max(1)) {
            let line: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
            s.push_str(&line.join(","));
            s.push('\n');
        }
        s
    }
}

/// What a run produced, before it is written anywhere.
pub struct LoopOutcome<const NX: usize, const NU: usize, const K: usize, const N: usize> {
    /// How it ended.
    pub exit: ExitStatus,
    /// The FTC layer at the end (detection, isolation, reconfiguration, fault estimate).
    pub ftc: FtcLayer<NX, NU, K, N>,
    /// Per-tick records.
    pub series: TimeSeries,
    /// Largest |normalised residual| after the start-up transient and before the fault onset.
    pub peak_before_onset: Vec<f64>,
    /// Largest |normalised residual| after the fault onset.
    pub peak_after_onset: Vec<f64>,
    /// Largest |raw residual| after the start-up transient (for threshold calibration).
    pub peak_raw: Vec<f64>,
    /// Residuals that fired after the onset (bit mask).
    pub fired_after_onset: u64,
    /// Residuals that fired before the onset (false alarms; bit mask).
    pub fired_before_onset: u64,
    /// Time reached, s.
    pub t_end_s: f64,
    /// Fidelity the run used.
    pub fidelity: Fidelity,
    /// What the plant reports about itself at the end (e.g. overflowed volume).
    pub plant_report: PlantReport,
}

/// Puts a scenario's faults into the sensor and actuator chains.
pub fn inject_faults<const NX: usize, const NU: usize>(
    faults: &[FaultSection],
    plant: PlantKind,
    sensors: &mut SensorChain<NX>,
    actuators: &mut ActuatorChain<NU>,
) -> anyhow::Result<()> {
    for (i, f) in faults
        .iter()
        .enumerate()
        .filter(|(_, f)| f.target.rotor().is_none())
    {
        let prof = FaultProfile::step_or_ramp(f.kind, f.amplitude, f.onset_s, f.ramp_s);
        match f.target.site(plant) {
            Some(FaultSite::Sensor(k)) if k < NX => sensors.faults[k] = Some(prof),
            Some(FaultSite::Actuator(l)) if l < NU => actuators.faults[l] = Some(prof),
            _ => anyhow::bail!(
                "faults[{i}].target {:?} is not a signal of plant {plant:?}",
                f.target
            ),
        }
    }
    Ok(())
}

/// Runs the closed loop. `names` gives the state and input names used as column names.
pub fn run<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>(
    mut p: LoopParts<NX, NU, K, N, NI>,
    state_names: [&str; NX],
    input_names: [&str; NU],
    record: bool,
) -> LoopOutcome<NX, NU, K, N> {
    let nres = p.ftc.specs().len();
    let mut columns = vec!["t_s".to_string()];
    for prefix in ["true_", "meas_", "used_", "ref_"] {
        columns.extend(state_names.iter().map(|n| format!("{prefix}{n}")));
    }
    for prefix in ["cmd_", "applied_", "ff_"] {
        columns.extend(input_names.iter().map(|n| format!("{prefix}{n}")));
    }
    for spec in p.ftc.specs() {
        columns.push(spec.name.clone());
        columns.push(format!("{}_norm", spec.name));
        columns.push(format!("{}_threshold", spec.name));
    }
    columns.extend(["fired_mask", "isolated_mask", "reconfigured"].map(String::from));
    let steps = (p.duration_s / p.dt_s).round() as usize;
    let mut series = TimeSeries {
        data: Vec::with_capacity(if record {
            columns.len() * (steps + 1)
        } else {
            0
        }),
        columns,
    };
    let mut peak_before = vec![0.0; nres];
    let mut peak_after = vec![0.0; nres];
    let mut peak_raw = vec![0.0; nres];
    let (mut fired_after, mut fired_before) = (0u64, 0u64);
    let decision_start = p.ftc.settings().decision_start_s;

    let mut exit = ExitStatus::Completed;
    let mut u_cmd = match (p.reference)(0.0) {
        Ok(r) => r.u,
        Err(e) => {
            return LoopOutcome {
                exit: ExitStatus::ReferenceFailed {
                    t_s: 0.0,
                    reason: e.to_string(),
                },
                ftc: p.ftc,
                series,
                peak_before_onset: peak_before,
                peak_after_onset: peak_after,
                peak_raw,
                fired_after_onset: 0,
                fired_before_onset: 0,
                t_end_s: 0.0,
                fidelity: p.fidelity,
                plant_report: p.plant.report(),
            };
        }
    };
    let y0 = p.sensors.measure(&p.plant.sensed_state(), 0.0);
    p.ftc.reset(&y0, &u_cmd);
    let mut t = 0.0;
    for k in 0..=steps {
        t = k as f64 * p.dt_s;
        let x_true = p.plant.state();
        let y = p.sensors.measure(&p.plant.sensed_state(), t);
        let u_m = p.input_meter.measure(&u_cmd, t);
        let x_used = p.ftc.tick(t, &y, &u_m);
        let reference = match (p.reference)(t) {
            Ok(r) => r,
            Err(e) => {
                exit = ExitStatus::ReferenceFailed {
                    t_s: t,
                    reason: e.to_string(),
                };
                break;
            }
        };
        u_cmd = p.controller.step(&x_used, &reference.x, &reference.u);
        let u_applied = p.actuators.apply(&u_cmd, t);

        let after = p.fault_onset_s.is_some_and(|on| t >= on);
        if t >= decision_start {
            for (i, r) in p.ftc.normalised().iter().enumerate() {
                let target = if after {
                    &mut peak_after[i]
                } else {
                    &mut peak_before[i]
                };
                *target = f64::max(*target, r.abs());
            }
            for (i, r) in p.ftc.residuals().iter().enumerate() {
                peak_raw[i] = f64::max(peak_raw[i], r.abs());
            }
            if after {
                fired_after |= p.ftc.fired_now();
            } else {
                fired_before |= p.ftc.fired_now();
            }
        }
        if record {
            let d = &mut series.data;
            d.push(t);
            for v in [&x_true, &y, &x_used, &reference.x] {
                d.extend(v.iter());
            }
            for v in [&u_cmd, &u_applied, &reference.u] {
                d.extend(v.iter());
            }
            for i in 0..nres {
                d.extend([
                    p.ftc.residuals()[i],
                    p.ftc.normalised()[i],
                    p.ftc.thresholds()[i],
                ]);
            }
            d.extend([
                p.ftc.fired_now() as f64,
                p.ftc.isolated() as f64,
                if p.ftc.reconfiguration().is_some() {
                    1.0
                } else {
                    0.0
                },
            ]);
        }
        if k == steps {
            break;
        }
        if let Err(failure) = p
            .plant
            .step(&u_applied, p.dt_s)
            .and_then(|()| (p.check)(&p.plant.state(), t + p.dt_s))
        {
            exit = ExitStatus::PlantFailed { failure };
            t += p.dt_s;
            break;
        }
    }
    LoopOutcome {
        exit,
        ftc: p.ftc,
        series,
        peak_before_onset: peak_before,
        peak_after_onset: peak_after,
        peak_raw,
        fired_after_onset: fired_after,
        fired_before_onset: fired_before,
        t_end_s: t,
        fidelity: p.fidelity,
        plant_report: p.plant.report(),
    }
}
