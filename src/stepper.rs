//! The closed loop stepped from outside, one control tick per call: for agents (the Python
//! package's Gymnasium environment) that read the measured state, the residuals and the FTC
//! layer's decision after every tick, and may command the inputs or offset the reference.
//!
//! Each call runs the tick of [`closed_loop`](crate::closed_loop) (the same steps, in its
//! order, through the same code): steps 4–8 of tick k with the agent's [`Action`], then steps
//! 1–3 of tick k + 1, whose measurement and FTC state the agent reads next. With
//! [`Action::Controller`] at every call, a stepped run is the run `System::run` makes.

use crate::closed_loop::{Branch, Command, LoopParts, Next, Sensed, SharedParts};
use crate::record::summary::ExitStatus;
use crate::record::{NoRecorder, RunHeader};
use anyhow::{Result, bail};
use nalgebra::SVector;

/// What the agent does in step 5 of a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action<'a> {
    /// The on-board controller's commands.
    Controller,
    /// These commands instead (one per input, in the inputs' units; actuators still saturate
    /// them and apply their faults).
    Inputs(&'a [f64]),
    /// The controller tracks the reference plus these offsets (one per state, in the states'
    /// units).
    ReferenceOffset(&'a [f64]),
}

/// What the agent reads after a tick (all slices in the header's order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View<'a> {
    /// Time of the tick the values belong to, s.
    pub t_s: f64,
    /// True state (the simulator's; not for the agent's policy, for rewards and checks).
    pub x_true: &'a [f64],
    /// Measured state (noise and sensor faults), the states' units.
    pub y: &'a [f64],
    /// The reference state at `t_s`, the states' units (without the agent's offsets).
    pub x_ref: &'a [f64],
    /// Residuals divided by their thresholds (> 1 in magnitude: past the band).
    pub normalised: &'a [f64],
    /// Residuals firing now (bit mask over the header's residuals).
    pub fired: u64,
    /// The isolation result (bit mask over the header's hypotheses; 0: none yet).
    pub isolated: u64,
    /// Whether a reconfiguration is in force.
    pub reconfigured: bool,
    /// ‖position − reference position‖ over the system's position states (true state), m;
    /// 0 for systems without position states.
    pub position_error_m: f64,
}

/// A closed loop stepped from outside (object-safe over the system's sizes).
pub trait Stepper: Send {
    /// What the run is.
    fn header(&self) -> &RunHeader;
    /// The actuators' limits (min, max), per input.
    fn input_limits(&self) -> (Vec<f64>, Vec<f64>);
    /// The current tick's values.
    fn view(&self) -> View<'_>;
    /// Runs the current tick with `action` and senses the next one; `None` while the run
    /// goes on, else how it ended (the last tick reached, a plant failure, a reference that
    /// could not be evaluated). Errors on a wrong action length or a call after the end.
    fn step(&mut self, action: Action<'_>) -> Result<Option<ExitStatus>>;
}

/// [`Stepper`] for a system's sizes.
pub(crate) struct Stepped<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
> {
    header: RunHeader,
    fixed: SharedParts<NX, NU>,
    branch: Branch<NX, NU, K, N, NI>,
    k: usize,
    sensed: Sensed<NX>,
    x_ref: SVector<f64, NX>,
    ended: Option<ExitStatus>,
}

impl<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    Stepped<NX, NU, K, N, NI>
{
    /// The loop of `p` at tick 0, sensed (steps 1–3 done).
    pub(crate) fn new(p: LoopParts<NX, NU, K, N, NI>, header: RunHeader) -> Result<Self> {
        let (fixed, mut branch) = p.split();
        let shared = fixed.shared();
        if !branch.begin(&shared) {
            bail!(
                "{}: the run ended at t = 0: {}",
                header.scenario,
                branch.out.exit
            );
        }
        let sensed = branch.sense(&shared, 0);
        let x_ref = (fixed.reference)(0.0).map_or_else(|_| SVector::zeros(), |r| r.x);
        Ok(Self {
            header,
            fixed,
            branch,
            k: 0,
            sensed,
            x_ref,
            ended: None,
        })
    }
}

impl<const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize> Stepper
    for Stepped<NX, NU, K, N, NI>
{
    fn header(&self) -> &RunHeader {
        &self.header
    }

    fn input_limits(&self) -> (Vec<f64>, Vec<f64>) {
        let a = &self.branch.actuators;
        (a.min.to_vec(), a.max.to_vec())
    }

    fn view(&self) -> View<'_> {
        let ftc = &self.branch.out.ftc;
        View {
            t_s: self.k as f64 * self.fixed.dt_s,
            x_true: self.sensed.x_true.as_slice(),
            y: self.sensed.y.as_slice(),
            x_ref: self.x_ref.as_slice(),
            normalised: ftc.normalised(),
            fired: ftc.fired_now(),
            isolated: ftc.isolated(),
            reconfigured: ftc.reconfiguration().is_some(),
            position_error_m: self
                .fixed
                .position_states
                .iter()
                .map(|&i| (self.sensed.x_true[i] - self.x_ref[i]).powi(2))
                .sum::<f64>()
                .sqrt(),
        }
    }

    fn step(&mut self, action: Action<'_>) -> Result<Option<ExitStatus>> {
        if let Some(exit) = &self.ended {
            bail!("the run has ended ({exit}); reset it");
        }
        let take = |v: &[f64], n: usize, what: &str| -> Result<()> {
            if v.len() != n {
                bail!("{what}: {} values given, the system has {n}", v.len());
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                bail!("{what}: {x} is not a finite number");
            }
            Ok(())
        };
        self.branch.command = match action {
            Action::Controller => Command::Controller,
            Action::Inputs(u) => {
                take(u, NU, "inputs")?;
                Command::Inputs(SVector::from_column_slice(u))
            }
            Action::ReferenceOffset(dx) => {
                take(dx, NX, "reference offsets")?;
                Command::ReferenceOffset(SVector::from_column_slice(dx))
            }
        };
        let shared = self.fixed.shared();
        if let Next::Ended(_) = self
            .branch
            .act(&shared, self.k, &self.sensed, &mut NoRecorder)?
        {
            let exit = self.branch.out.exit.clone();
            self.ended = Some(exit.clone());
            return Ok(Some(exit));
        }
        self.k += 1;
        self.sensed = self.branch.sense(&shared, self.k);
        if let Ok(r) = (self.fixed.reference)(self.k as f64 * self.fixed.dt_s) {
            self.x_ref = r.x;
        }
        Ok(None)
    }
}
