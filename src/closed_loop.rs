//! The closed loop, for any system and plant: one place, one tick order.
//!
//! Tick order at t_k = k·dt (k = 0, 1, …):
//! 1. sensors read the plant's sensed state (noise, then sensor faults) → y_k;
//! 2. the measured inputs u_m are the last commands (plus flow-meter noise);
//! 3. the FTC layer ticks on (y_k, u_m) and returns the state the controller may use;
//! 4. the reference is evaluated at t_k (flat feedforward x_ref, u_ref);
//! 5. the controller computes u_k from the state it was given;
//! 6. actuators saturate u_k and apply actuator faults;
//! 7. one [`Tick`] goes to the recorder; peaks and tracking errors are accumulated;
//! 8. the plant advances by dt and its validity is checked.

use crate::record::{Recorder, RunHeader, Tick};
use crate::summary::{ExitStatus, TrackingSums};
use anyhow::Result;
use flatbed_ftc::{FlatError, FlatPoint, FtcLayer, LqrController};
use flatbed_physics::{ActuatorChain, Plant, PlantFailure, PlantReport, SensorChain};
use nalgebra::SVector;

/// The flat reference: feedforward state and input at time t (s).
pub type Reference<const NX: usize, const NU: usize> =
    Box<dyn Fn(f64) -> Result<FlatPoint<NX, NU>, FlatError> + Send + Sync>;

/// Extra validity check of the true state at time t (e.g. tank levels within their vessels).
pub type StateCheck<const NX: usize> =
    Box<dyn Fn(&SVector<f64, NX>, f64) -> Result<(), PlantFailure> + Send + Sync>;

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
    /// Indices of the position states (for the position error RMS), if the system has them.
    pub position_states: Vec<usize>,
}

/// What a run produced, before it is summarised.
pub struct LoopOutcome<const NX: usize, const NU: usize, const K: usize, const N: usize> {
    /// How it ended.
    pub exit: ExitStatus,
    /// The FTC layer at the end (detection, isolation, reconfiguration, fault estimate).
    pub ftc: FtcLayer<NX, NU, K, N>,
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
    /// Tracking errors of every state, accumulated per tick.
    pub tracking: TrackingSums,
    /// What the plant reports about itself at the end (e.g. overflowed volume).
    pub plant_report: PlantReport,
}

/// Runs the closed loop, handing the header and every tick to `recorder` (whose `finish` the
/// caller calls with the summary).
pub fn run<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>(
    mut p: LoopParts<NX, NU, K, N, NI>,
    header: &RunHeader,
    recorder: &mut dyn Recorder,
) -> Result<LoopOutcome<NX, NU, K, N>> {
    recorder.start(header)?;
    let nres = p.ftc.specs().len();
    let steps = (p.duration_s / p.dt_s).round() as usize;
    let mut out = LoopOutcome {
        exit: ExitStatus::Completed,
        peak_before_onset: vec![0.0; nres],
        peak_after_onset: vec![0.0; nres],
        peak_raw: vec![0.0; nres],
        fired_after_onset: 0,
        fired_before_onset: 0,
        t_end_s: 0.0,
        tracking: TrackingSums::new(NX),
        plant_report: PlantReport::default(),
        ftc: p.ftc,
    };
    let decision_start = out.ftc.settings().decision_start_s;
    let mut u_cmd = match (p.reference)(0.0) {
        Ok(r) => r.u,
        Err(error) => {
            out.exit = ExitStatus::ReferenceFailed { t_s: 0.0, error };
            out.plant_report = p.plant.report();
            return Ok(out);
        }
    };
    let y0 = p.sensors.measure(&p.plant.sensed_state(), 0.0);
    out.ftc.reset(&y0, &u_cmd);
    let mut t = 0.0;
    for k in 0..=steps {
        t = k as f64 * p.dt_s;
        let x_true = p.plant.state();
        let y = p.sensors.measure(&p.plant.sensed_state(), t);
        let u_m = p.input_meter.measure(&u_cmd, t);
        let x_used = out.ftc.tick(t, &y, &u_m);
        let reference = match (p.reference)(t) {
            Ok(r) => r,
            Err(error) => {
                out.exit = ExitStatus::ReferenceFailed { t_s: t, error };
                break;
            }
        };
        u_cmd = p.controller.step(&x_used, &reference.x, &reference.u);
        let u_applied = p.actuators.apply(&u_cmd, t);

        let after = p.fault_onset_s.is_some_and(|on| t >= on);
        let ftc = &out.ftc;
        if t >= decision_start {
            let peaks = if after {
                &mut out.peak_after_onset
            } else {
                &mut out.peak_before_onset
            };
            for (peak, r) in peaks.iter_mut().zip(ftc.normalised()) {
                *peak = f64::max(*peak, r.abs());
            }
            for (peak, r) in out.peak_raw.iter_mut().zip(ftc.residuals()) {
                *peak = f64::max(*peak, r.abs());
            }
            if after {
                out.fired_after_onset |= ftc.fired_now();
            } else {
                out.fired_before_onset |= ftc.fired_now();
            }
        }
        out.tracking.add(
            x_true.iter().zip(reference.x.iter()).map(|(a, b)| a - b),
            after,
            &p.position_states,
        );
        recorder.tick(&Tick {
            t_s: t,
            x_true: x_true.as_slice(),
            y: y.as_slice(),
            x_used: x_used.as_slice(),
            x_ref: reference.x.as_slice(),
            u_cmd: u_cmd.as_slice(),
            u_applied: u_applied.as_slice(),
            u_ff: reference.u.as_slice(),
            residuals: ftc.residuals(),
            normalised: ftc.normalised(),
            thresholds: ftc.thresholds(),
            fired: ftc.fired_now(),
            isolated: ftc.isolated(),
            reconfigured: ftc.reconfiguration().is_some(),
        })?;
        if k == steps {
            break;
        }
        if let Err(failure) = p
            .plant
            .step(&u_applied, p.dt_s)
            .and_then(|()| (p.check)(&p.plant.state(), t + p.dt_s))
        {
            out.exit = ExitStatus::PlantFailed(failure);
            t += p.dt_s;
            break;
        }
    }
    out.t_end_s = t;
    out.plant_report = p.plant.report();
    Ok(out)
}
