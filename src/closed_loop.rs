//! The closed loop, for any system and plant: one place, one tick order.
//!
//! Tick order at t_k = k·dt (k = 0, 1, …):
//! 1. sensors read the plant's sensed state (noise, then sensor faults) → y_k;
//! 2. the measured inputs u_m are the last commands (plus flow-meter noise);
//! 3. the FTC layer ticks on (y_k, u_m) and returns the state the controller may use;
//! 4. the reference is evaluated at t_k (flat feedforward x_ref, u_ref);
//! 5. the controller computes u_k from the state it was given (with `ftc.transfer =
//!    "conditioned"`, in the tick of a switch its integrators are first conditioned for the
//!    step from the measurement to the replacement, so that u_k is continuous);
//! 6. actuators saturate u_k and apply actuator faults;
//! 7. one [`Tick`] goes to the recorder; peaks and tracking errors are accumulated;
//! 8. the plant advances by dt and its validity is checked.
//!
//! An agent stepping the loop from outside ([`crate::stepper`]) may replace step 5's commands
//! or offset the reference it tracks; a run never does.
//!
//! A campaign comparing runs with and without reconfiguration runs both at once
//! ([`run_and_without_reconfiguration`]): the run is copied whole (plant, chains, controller,
//! FTC layer, sums) in the tick of its first switch (or, with `ftc.protection`, of the first
//! protection of a suspect: `FtcLayer::substituted`), after step 3, and the copy goes on with
//! the measurement in place of the reconfigured signal, as the run without would have.
//!
//! A campaign's faulty runs of one mismatch point and noise seed differ only in their faults,
//! which act from their onsets: they are forked from the fault-free run in the tick their fault
//! may first act, before step 1 ([`run_forked_at_onsets`]), and each copy takes its faults and
//! goes on as that run (and forks its own twin at its switch).

use crate::record::quality::QualitySums;
use crate::record::summary::{ExitStatus, TrackingSums};
use crate::record::{NoRecorder, Recorder, RunHeader, TargetSite, Tick};
use anyhow::Result;
use flatbed_ftc::{FlatError, FlatPoint, FtcLayer, LqrController, Transfer};
use flatbed_physics::{ActuatorChain, FaultProfile, Plant, PlantFailure, PlantReport, SensorChain};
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
    /// How the controller takes a reconfiguration's switch.
    pub transfer: Transfer,
}

/// What a run produced, before it is summarised.
#[derive(Clone)]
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
    /// How the run hid the fault of its first faulted sensor, accumulated per tick.
    pub quality: QualitySums,
}

/// Runs the closed loop, handing the header and every tick to `recorder` (whose `finish` the
/// caller calls with the summary).
pub fn run<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>(
    p: LoopParts<NX, NU, K, N, NI>,
    header: &RunHeader,
    recorder: &mut dyn Recorder,
) -> Result<LoopOutcome<NX, NU, K, N>> {
    Ok(run_forking(p, header, recorder, false)?.0)
}

/// Runs the closed loop as [`run`] does and, beside it, the same run with reconfiguration off
/// (not recorded): forked in the tick of the first switch (or protection, see the module's
/// doc), so the two share everything before it. The second outcome is `None` when the run
/// never switched or protected: it is then also the run without reconfiguration, tick for tick.
pub fn run_and_without_reconfiguration<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>(
    p: LoopParts<NX, NU, K, N, NI>,
    header: &RunHeader,
    recorder: &mut dyn Recorder,
) -> Result<(LoopOutcome<NX, NU, K, N>, Option<LoopOutcome<NX, NU, K, N>>)> {
    run_forking(p, header, recorder, true)
}

impl<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    LoopParts<NX, NU, K, N, NI>
{
    /// The parts as what every branch of the run shares and the first branch (at t = 0, not
    /// yet begun: see `Branch::begin`).
    pub(crate) fn split(self) -> (SharedParts<NX, NU>, Branch<NX, NU, K, N, NI>) {
        let fixed = SharedParts {
            reference: self.reference,
            check: self.check,
            dt_s: self.dt_s,
            steps: (self.duration_s / self.dt_s).round() as usize,
            decision_start_s: self.ftc.settings().decision_start_s,
            position_states: self.position_states,
            transfer: self.transfer,
        };
        let nres = self.ftc.specs().len();
        let branch = Branch::new(
            self.plant,
            self.sensors,
            self.input_meter,
            self.actuators,
            self.controller,
            self.ftc,
            self.fault_onset_s,
            nres,
            self.dt_s,
        );
        (fixed, branch)
    }
}

/// What every branch of a run shares, owned: the reference, the checks and the clock (dt, s;
/// the run's number of ticks; the decision start, s).
pub(crate) struct SharedParts<const NX: usize, const NU: usize> {
    pub(crate) reference: Reference<NX, NU>,
    pub(crate) check: StateCheck<NX>,
    pub(crate) dt_s: f64,
    pub(crate) steps: usize,
    pub(crate) decision_start_s: f64,
    pub(crate) position_states: Vec<usize>,
    pub(crate) transfer: Transfer,
}

impl<const NX: usize, const NU: usize> SharedParts<NX, NU> {
    /// The view the ticks read.
    pub(crate) fn shared(&self) -> Shared<'_, NX, NU> {
        Shared {
            reference: &self.reference,
            check: &self.check,
            dt_s: self.dt_s,
            steps: self.steps,
            decision_start_s: self.decision_start_s,
            position_states: &self.position_states,
            transfer: self.transfer,
        }
    }
}

/// What every branch of a run shares: the reference, the checks and the clock.
pub(crate) struct Shared<'a, const NX: usize, const NU: usize> {
    pub(crate) reference: &'a Reference<NX, NU>,
    pub(crate) check: &'a StateCheck<NX>,
    pub(crate) dt_s: f64,
    pub(crate) steps: usize,
    pub(crate) decision_start_s: f64,
    pub(crate) position_states: &'a [usize],
    pub(crate) transfer: Transfer,
}

/// What a branch of a run owns: the plant, the chains, the controller and what it has
/// accumulated. A clone goes on exactly as the original.
#[derive(Clone)]
pub(crate) struct Branch<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
> {
    pub(crate) plant: Box<dyn Plant<NX, NU>>,
    pub(crate) sensors: SensorChain<NX>,
    pub(crate) input_meter: SensorChain<NU>,
    pub(crate) actuators: ActuatorChain<NU>,
    pub(crate) controller: LqrController<NX, NU, NI>,
    /// Fault onset (the earliest), s, if any: splits peaks into before/after.
    pub(crate) fault_onset_s: Option<f64>,
    pub(crate) out: LoopOutcome<NX, NU, K, N>,
    /// The last commands (what the input meters read in the next tick).
    pub(crate) u_cmd: SVector<f64, NU>,
    /// What an outside agent changes in step 5 (nothing in a run: see `crate::stepper`).
    pub(crate) command: Command<NX, NU>,
}

/// What an outside agent changes in step 5 of a tick: nothing (the controller's commands),
/// the commands themselves, or the reference the controller tracks (offsets per state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Command<const NX: usize, const NU: usize> {
    /// The controller's commands.
    Controller,
    /// These commands instead, in the inputs' units.
    Inputs(SVector<f64, NU>),
    /// The controller tracks the reference plus these offsets, in the states' units.
    ReferenceOffset(SVector<f64, NX>),
}

/// Steps 1–3 of a tick: what the FTC layer was given and handed on.
#[derive(Clone, Copy)]
pub(crate) struct Sensed<const NX: usize> {
    pub(crate) x_true: SVector<f64, NX>,
    pub(crate) y: SVector<f64, NX>,
    pub(crate) x_used: SVector<f64, NX>,
}

/// How a tick left the run.
pub(crate) enum Next {
    Continue,
    /// The run ended at this time, s.
    Ended(f64),
}

fn run_forking<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>(
    p: LoopParts<NX, NU, K, N, NI>,
    header: &RunHeader,
    recorder: &mut dyn Recorder,
    fork: bool,
) -> Result<(LoopOutcome<NX, NU, K, N>, Option<LoopOutcome<NX, NU, K, N>>)> {
    recorder.start(header)?;
    let (fixed, mut main) = p.split();
    let shared = fixed.shared();
    if !main.begin(&shared) {
        return Ok((main.out, None));
    }
    main.run_with_twin(&shared, 0, recorder, fork)
}

/// A run and the two runs its reconfiguration is measured against (see
/// [`run_with_references`]).
pub struct WithReferences<const NX: usize, const NU: usize, const K: usize, const N: usize> {
    /// The run.
    pub run: LoopOutcome<NX, NU, K, N>,
    /// Its fault-free twin, up to the run's end.
    pub fault_free: Option<LoopOutcome<NX, NU, K, N>>,
    /// The oracle: the run switched at the onset, up to the run's end.
    pub oracle: Option<LoopOutcome<NX, NU, K, N>>,
}

/// Runs the closed loop as [`run`] does and, from the tick its fault may first act (before
/// step 1), two copies in lockstep (unrecorded), for [`crate::record::quality`]: the fault-free
/// twin (its sensor and actuator faults taken away) and the oracle (the run's reconfiguration
/// forced at the onset on the first faulted sensor, `FtcLayer::reconfigure_at`). The run is the
/// run [`run`] makes, bit for bit; each tick it adds the gap between its watched true state and
/// the twin's. Both copies stop when the run ends (their sums cover the same window). No copies
/// when the run has no sensor fault, a plant fault, or an onset at t ≤ 0; no oracle when its
/// method is `off` or every set reads the sensor.
pub fn run_with_references<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>(
    p: LoopParts<NX, NU, K, N, NI>,
    header: &RunHeader,
    recorder: &mut dyn Recorder,
) -> Result<WithReferences<NX, NU, K, N>> {
    recorder.start(header)?;
    let plant_fault = header
        .faults
        .iter()
        .any(|f| matches!(f.site, TargetSite::Plant(_)));
    let (fixed, mut main) = p.split();
    let shared = fixed.shared();
    if !main.begin(&shared) {
        return Ok(WithReferences {
            run: main.out,
            fault_free: None,
            oracle: None,
        });
    }
    let watched = main.sensors.faults.iter().position(Option::is_some);
    let fork_tick = main
        .fault_onset_s
        .map(|on| onset_tick(on, shared.dt_s))
        .filter(|&k0| k0 > 0 && !plant_fault);
    // Each copy with the time it ended, once it has.
    let mut twin: Option<(Branch<NX, NU, K, N, NI>, Option<f64>)> = None;
    let mut oracle: Option<(Branch<NX, NU, K, N, NI>, Option<f64>)> = None;
    let mut k = 0;
    let t_end = loop {
        if let (Some(kw), true) = (watched, fork_tick == Some(k)) {
            let mut free = main.clone();
            free.sensors.faults = [None; NX];
            free.actuators.faults = [None; NU];
            free.out.quality.watch(kw);
            twin = Some((free, None));
            let mut o = main.clone();
            if o.out.ftc.reconfigure_at(kw, k as f64 * shared.dt_s) {
                oracle = Some((o, None));
            }
        }
        let sensed = main.sense(&shared, k);
        if let (Some(kw), Some((b, None))) = (watched, twin.as_mut()) {
            let s = b.sense(&shared, k);
            main.out
                .quality
                .add_twin_gap(sensed.x_true[kw] - s.x_true[kw]);
            if let Next::Ended(t) = b.act(&shared, k, &s, &mut NoRecorder)? {
                twin.as_mut().expect("stepped above").1 = Some(t);
            }
        }
        if let Some((b, None)) = oracle.as_mut() {
            let s = b.sense(&shared, k);
            if let Next::Ended(t) = b.act(&shared, k, &s, &mut NoRecorder)? {
                oracle.as_mut().expect("stepped above").1 = Some(t);
            }
        }
        if let Next::Ended(t) = main.act(&shared, k, &sensed, recorder)? {
            break t;
        }
        k += 1;
    };
    let end = |copy: Option<(Branch<NX, NU, K, N, NI>, Option<f64>)>| {
        copy.map(|(b, ended)| b.finish(ended.unwrap_or(t_end)))
    };
    Ok(WithReferences {
        fault_free: end(twin),
        oracle: end(oracle),
        run: main.finish(t_end),
    })
}

/// A faulty run to fork from the fault-free run at its onset: the run's faults (every fault
/// profile is inert before its onset, so the faulty run is the fault-free one until then, bit
/// for bit) and whether its run without reconfiguration is wanted too.
#[derive(Debug, Clone)]
pub struct OnsetFork<const NX: usize, const NU: usize> {
    /// The run's sensor faults.
    pub sensor_faults: [Option<FaultProfile>; NX],
    /// The run's actuator faults.
    pub actuator_faults: [Option<FaultProfile>; NU],
    /// The run's earliest fault onset, s (its [`LoopParts::fault_onset_s`]).
    pub onset_s: f64,
    /// Whether to fork the run without reconfiguration from it at its first switch, as
    /// [`run_and_without_reconfiguration`] does.
    pub without_reconfiguration: bool,
}

/// A forked run's outcome and, when asked for and the run switched, its twin without
/// reconfiguration (see [`run_and_without_reconfiguration`]).
pub type ForkedOutcome<const NX: usize, const NU: usize, const K: usize, const N: usize> =
    (LoopOutcome<NX, NU, K, N>, Option<LoopOutcome<NX, NU, K, N>>);

/// What [`run_forked_at_onsets`] gives: the fault-free run's outcome (when asked for), and per
/// fork its outcome, or `None` where the fork cannot be taken and the run must be made on its
/// own.
pub type OnsetOutcomes<const NX: usize, const NU: usize, const K: usize, const N: usize> = (
    Option<LoopOutcome<NX, NU, K, N>>,
    Vec<Option<ForkedOutcome<NX, NU, K, N>>>,
);

/// The tick at which a fault with onset `onset_s` may first act: the first k with k·dt ≥ onset
/// (the loop's own time, computed as the loop computes it).
fn onset_tick(onset_s: f64, dt_s: f64) -> usize {
    if onset_s.is_nan() || onset_s <= 0.0 {
        return 0;
    }
    let mut k = (onset_s / dt_s).ceil().min(u32::MAX as f64) as usize;
    while k > 0 && ((k - 1) as f64 * dt_s) >= onset_s {
        k -= 1;
    }
    while (k as f64 * dt_s) < onset_s {
        k += 1;
    }
    k
}

/// Runs the fault-free loop `p` (unrecorded) and forks each faulty run of `forks` from it in
/// the tick its fault may first act, before step 1: the copy (plant, chains, controller, FTC
/// layer, sums) takes the run's faults and onset and goes on as that run, and with
/// `without_reconfiguration` forks its own twin at its first switch. The runs of one mismatch
/// point and noise seed thus share everything before their onsets, and each equals the run made
/// from t = 0 bit for bit (`tests/forked_runs.rs`).
///
/// The fault-free run goes on to its end when `fault_free_too` (its outcome is then the first
/// value), else only as far as the last fork. A fork is `None` — to be run on its own — when its
/// onset is at t ≤ 0 (the fault acts in the first measurement), or when it wants its twin
/// without reconfiguration but the fault-free run switched before its onset (a false alarm: its
/// twin would part before the onset). A run whose onset the fault-free run never reached (it
/// ended before) is the fault-free run.
pub fn run_forked_at_onsets<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>(
    p: LoopParts<NX, NU, K, N, NI>,
    forks: &[OnsetFork<NX, NU>],
    fault_free_too: bool,
) -> Result<OnsetOutcomes<NX, NU, K, N>> {
    let (fixed, mut main) = p.split();
    let shared = fixed.shared();
    let mut results: Vec<Option<ForkedOutcome<NX, NU, K, N>>> = vec![None; forks.len()];
    let ticks: Vec<usize> = forks
        .iter()
        .map(|f| onset_tick(f.onset_s, shared.dt_s))
        .collect();
    let mut order: Vec<usize> = (0..forks.len()).filter(|&i| ticks[i] > 0).collect();
    order.sort_by_key(|&i| ticks[i]);
    if !main.begin(&shared) {
        // Every run fails alike, before any tick.
        for &i in &order {
            results[i] = Some((main.out.clone(), None));
        }
        return Ok((fault_free_too.then_some(main.out), results));
    }
    let mut next = 0;
    let mut k = 0;
    let t_end = loop {
        while let Some(&i) = order.get(next).filter(|&&i| ticks[i] == k) {
            next += 1;
            let f = &forks[i];
            if f.without_reconfiguration && main.out.ftc.substituted() {
                continue;
            }
            let mut run = main.clone();
            run.sensors.faults = f.sensor_faults;
            run.actuators.faults = f.actuator_faults;
            run.fault_onset_s = Some(f.onset_s);
            results[i] =
                Some(run.run_with_twin(&shared, k, &mut NoRecorder, f.without_reconfiguration)?);
        }
        if next == order.len() && !fault_free_too {
            return Ok((None, results));
        }
        let sensed = main.sense(&shared, k);
        if let Next::Ended(t) = main.act(&shared, k, &sensed, &mut NoRecorder)? {
            break t;
        }
        k += 1;
    };
    let switched = main.out.ftc.substituted();
    let out = main.finish(t_end);
    for &i in &order[next..] {
        if !(forks[i].without_reconfiguration && switched) {
            results[i] = Some((out.clone(), None));
        }
    }
    Ok((fault_free_too.then_some(out), results))
}

impl<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    Branch<NX, NU, K, N, NI>
{
    /// A branch at t = 0 with nothing accumulated.
    #[allow(clippy::too_many_arguments)]
    fn new(
        plant: Box<dyn Plant<NX, NU>>,
        sensors: SensorChain<NX>,
        input_meter: SensorChain<NU>,
        actuators: ActuatorChain<NU>,
        controller: LqrController<NX, NU, NI>,
        ftc: FtcLayer<NX, NU, K, N>,
        fault_onset_s: Option<f64>,
        nres: usize,
        dt_s: f64,
    ) -> Self {
        Self {
            plant,
            sensors,
            input_meter,
            actuators,
            controller,
            fault_onset_s,
            out: LoopOutcome {
                exit: ExitStatus::Completed,
                peak_before_onset: vec![0.0; nres],
                peak_after_onset: vec![0.0; nres],
                peak_raw: vec![0.0; nres],
                fired_after_onset: 0,
                fired_before_onset: 0,
                t_end_s: 0.0,
                tracking: TrackingSums::new(NX),
                plant_report: PlantReport::default(),
                quality: QualitySums::new(dt_s),
                ftc,
            },
            u_cmd: SVector::zeros(),
            command: Command::Controller,
        }
    }

    /// Starts the branch at t = 0: the first commands are the reference's inputs, and the FTC
    /// layer is reset on the first measurement. `false` when the reference fails at t = 0: the
    /// outcome then says so (the run ended before any tick).
    pub(crate) fn begin(&mut self, shared: &Shared<NX, NU>) -> bool {
        match (shared.reference)(0.0) {
            Ok(r) => self.u_cmd = r.u,
            Err(error) => {
                self.out.exit = ExitStatus::ReferenceFailed { t_s: 0.0, error };
                self.out.plant_report = self.plant.report();
                return false;
            }
        }
        let y0 = self.sensors.measure(&self.plant.sensed_state(), 0.0);
        self.out.ftc.reset(&y0, &self.u_cmd);
        true
    }

    /// Runs from tick `k` (before its step 1) to the end, recording into `recorder`; with
    /// `fork`, the twin without reconfiguration is copied in the tick of the first switch or
    /// protection, after step 3, and run to its end unrecorded.
    fn run_with_twin(
        mut self,
        shared: &Shared<NX, NU>,
        mut k: usize,
        recorder: &mut dyn Recorder,
        fork: bool,
    ) -> Result<(LoopOutcome<NX, NU, K, N>, Option<LoopOutcome<NX, NU, K, N>>)> {
        let mut twin = None;
        let t_end = loop {
            let sensed = self.sense(shared, k);
            if fork && twin.is_none() && self.out.ftc.substituted() {
                let mut off = self.clone();
                off.out.ftc.turn_reconfiguration_off(&sensed.y);
                let x_used = sensed.y;
                twin = Some((off, k, Sensed { x_used, ..sensed }));
            }
            if let Next::Ended(t) = self.act(shared, k, &sensed, recorder)? {
                break t;
            }
            k += 1;
        };
        let twin = match twin {
            Some((off, k_fork, sensed)) => Some(off.run_from(shared, k_fork, sensed)?),
            None => None,
        };
        Ok((self.finish(t_end), twin))
    }

    /// Steps 1–3 of tick `k`.
    pub(crate) fn sense(&mut self, shared: &Shared<NX, NU>, k: usize) -> Sensed<NX> {
        let t = k as f64 * shared.dt_s;
        let x_true = self.plant.state();
        let y = self.sensors.measure(&self.plant.sensed_state(), t);
        let u_m = self.input_meter.measure(&self.u_cmd, t);
        let x_used = self.out.ftc.tick(t, &y, &u_m);
        Sensed { x_true, y, x_used }
    }

    /// Steps 4–8 of tick `k` on what steps 1–3 gave.
    pub(crate) fn act(
        &mut self,
        shared: &Shared<NX, NU>,
        k: usize,
        sensed: &Sensed<NX>,
        recorder: &mut dyn Recorder,
    ) -> Result<Next> {
        let t = k as f64 * shared.dt_s;
        let out = &mut self.out;
        let mut reference = match (shared.reference)(t) {
            Ok(r) => r,
            Err(error) => {
                out.exit = ExitStatus::ReferenceFailed { t_s: t, error };
                return Ok(Next::Ended(t));
            }
        };
        if let Command::ReferenceOffset(dx) = &self.command {
            reference.x += dx;
        }
        if shared.transfer == Transfer::Conditioned
            && out.ftc.reconfiguration().is_some_and(|rc| rc.t_s == t)
        {
            // The switch's tick: the integrators re-initialised so that the command for the
            // replacement is the last one applied.
            let last = self.actuators.saturate(&self.u_cmd);
            self.controller
                .condition_to(&sensed.x_used, &reference.x, &reference.u, &last);
        }
        self.u_cmd = self
            .controller
            .step(&sensed.x_used, &reference.x, &reference.u);
        if let Command::Inputs(u) = &self.command {
            self.u_cmd = *u;
        }
        let u_applied = self.actuators.apply(&self.u_cmd, t);

        let after = self.fault_onset_s.is_some_and(|on| t >= on);
        let ftc = &out.ftc;
        if t >= shared.decision_start_s {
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
        if out.quality.watched().is_none()
            && let Some(k) = self.sensors.faults.iter().position(Option::is_some)
        {
            out.quality.watch(k);
        }
        let tick = Tick {
            t_s: t,
            x_true: sensed.x_true.as_slice(),
            y: sensed.y.as_slice(),
            x_used: sensed.x_used.as_slice(),
            x_ref: reference.x.as_slice(),
            u_cmd: self.u_cmd.as_slice(),
            u_applied: u_applied.as_slice(),
            u_ff: reference.u.as_slice(),
            residuals: ftc.residuals(),
            normalised: ftc.normalised(),
            thresholds: ftc.thresholds(),
            fired: ftc.fired_now(),
            isolated: ftc.isolated(),
            reconfigured: ftc.reconfiguration().is_some(),
        };
        out.quality
            .add(&tick, after, &self.actuators.min, &self.actuators.max);
        out.tracking.add(
            sensed
                .x_true
                .iter()
                .zip(reference.x.iter())
                .map(|(a, b)| a - b),
            after,
            shared.position_states,
        );
        recorder.tick(&tick)?;
        if k == shared.steps {
            return Ok(Next::Ended(t));
        }
        if let Err(failure) = self
            .plant
            .step(&u_applied, shared.dt_s)
            .and_then(|()| (shared.check)(&self.plant.state(), t + shared.dt_s))
        {
            out.exit = ExitStatus::PlantFailed(failure);
            return Ok(Next::Ended(t + shared.dt_s));
        }
        Ok(Next::Continue)
    }

    /// Finishes tick `k` from what steps 1–3 gave, then runs the ticks after it (unrecorded).
    fn run_from(
        mut self,
        shared: &Shared<NX, NU>,
        mut k: usize,
        mut sensed: Sensed<NX>,
    ) -> Result<LoopOutcome<NX, NU, K, N>> {
        let t_end = loop {
            if let Next::Ended(t) = self.act(shared, k, &sensed, &mut NoRecorder)? {
                break t;
            }
            k += 1;
            sensed = self.sense(shared, k);
        };
        Ok(self.finish(t_end))
    }

    /// The outcome of a run that ended at `t_end_s`.
    pub(crate) fn finish(mut self, t_end_s: f64) -> LoopOutcome<NX, NU, K, N> {
        self.out.t_end_s = t_end_s;
        self.out.plant_report = self.plant.report();
        self.out
    }
}
