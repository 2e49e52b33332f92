//! `flatbed._flatbed.Loop`: the closed loop stepped one control tick per call (for the
//! Gymnasium environment in `flatbed/gym.py`), its observation built in one buffer per step.

use crate::{Design, FlatbedError, detached, load_scenario, overrides_of, py_err};
use flatbed::stepper::{Action, Stepper};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};

/// A scenario's closed loop at tick 0, stepped by [`Loop::step`].
///
/// Observation layout (float64): measured state (NX, the states' units), normalised
/// residuals (NR), residuals firing now (NR, 0/1), the isolation result one-hot over the
/// hypotheses (NH, 0/1), reconfiguration in force (1, 0/1).
#[pyclass(module = "flatbed")]
pub struct Loop {
    /// Locked by each call (never contended: Python calls one method at a time per object,
    /// but a `pyclass` must be `Sync`).
    inner: Mutex<Box<dyn Stepper>>,
}

/// What [`Loop::step`] returns: the observation, the position error (m), the isolation
/// mask and the exit status once the run has ended.
type StepResult<'py> = (
    Bound<'py, PyArray1<f64>>,
    f64,
    u64,
    Option<Bound<'py, PyAny>>,
);

/// How `step` reads its action.
fn action<'a>(mode: &str, a: Option<&'a [f64]>) -> PyResult<Action<'a>> {
    match (mode, a) {
        (_, None) | ("controller", _) => Ok(Action::Controller),
        ("inputs", Some(a)) => Ok(Action::Inputs(a)),
        ("reference", Some(a)) => Ok(Action::ReferenceOffset(a)),
        (m, _) => Err(FlatbedError::new_err(format!(
            "mode `{m}`: expected `inputs`, `reference` or `controller`"
        ))),
    }
}

impl Loop {
    fn lock(&self) -> MutexGuard<'_, Box<dyn Stepper>> {
        // A panic while stepping cannot leave Rust state half-changed that matters more
        // than the error it raised: go on with the inner value.
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn observation<'py>(py: Python<'py>, inner: &dyn Stepper) -> Bound<'py, PyArray1<f64>> {
        let v = inner.view();
        let nh = inner.header().hypotheses.len();
        let nr = v.normalised.len();
        let mut obs = Vec::with_capacity(v.y.len() + 2 * nr + nh + 1);
        obs.extend_from_slice(v.y);
        obs.extend_from_slice(v.normalised);
        obs.extend((0..nr).map(|i| f64::from(u8::from(v.fired >> i & 1 == 1))));
        obs.extend((0..nh).map(|i| f64::from(u8::from(v.isolated >> i & 1 == 1))));
        obs.push(f64::from(u8::from(v.reconfigured)));
        PyArray1::from_vec(py, obs)
    }
}

#[pymethods]
impl Loop {
    /// The loop of `scenario` (path or TOML text, after `overrides`) run with `design`.
    #[new]
    #[pyo3(signature = (scenario, design, overrides=None))]
    fn new(
        py: Python<'_>,
        scenario: &str,
        design: PyRef<'_, Design>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let overrides = overrides_of(overrides)?;
        let design = design.inner.clone();
        let inner = detached(py, || {
            let (sc, _) = load_scenario(scenario, &overrides)?;
            flatbed::systems::builtin_of(&sc)?.stepper(&sc, &design)
        })?;
        Ok(Self {
            inner: Mutex::new(inner),
        })
    }

    /// The observation of the current tick (see the class doc for its layout).
    fn observe<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::observation(py, self.lock().as_ref())
    }

    /// Runs the current tick with `action` (`mode` `"inputs"`: the commands, one per input;
    /// `"reference"`: offsets of the reference, one per state; `"controller"` or no action:
    /// the on-board controller) and senses the next. Returns `(observation, position error
    /// in m, isolated mask, exit)`, where `exit` is `None` while the run goes on, else the
    /// exit status as `summary.json` writes it (and the observation is the last tick's).
    #[pyo3(signature = (action, mode="inputs"))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: Option<PyReadonlyArray1<'py, f64>>,
        mode: &str,
    ) -> PyResult<StepResult<'py>> {
        let slice = match &action {
            Some(a) => Some(a.as_slice().map_err(|e| {
                FlatbedError::new_err(format!("action: not a contiguous array: {e}"))
            })?),
            None => None,
        };
        let act = self::action(mode, slice)?;
        let mut inner = self.lock();
        let stepper = &mut **inner;
        let exit = py.detach(|| stepper.step(act)).map_err(|e| py_err(&e))?;
        let exit = match exit {
            Some(e) => Some(crate::convert::to_py(py, &e)?),
            None => None,
        };
        let v = inner.view();
        let (err, iso) = (v.position_error_m, v.isolated);
        Ok((Self::observation(py, inner.as_ref()), err, iso, exit))
    }

    /// Time of the current tick, s.
    #[getter]
    fn t_s(&self) -> f64 {
        self.lock().view().t_s
    }

    /// The current true state (the simulator's, for rewards and checks), the states' units.
    #[getter]
    fn x_true<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().view().x_true)
    }

    /// The reference state at the current tick, the states' units.
    #[getter]
    fn x_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().view().x_ref)
    }

    /// The label of an isolation mask (`"Fx5"`, `"Fx1|Fx3"`, `"none"`).
    fn isolated_label(&self, mask: u64) -> String {
        self.lock().header().isolated_label(mask)
    }

    /// The run's header (names, units, residuals, hypotheses, injected faults) as a dict.
    #[getter]
    fn header<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::to_py(py, self.lock().header())
    }

    /// The actuators' limits `(min, max)`, per input, the inputs' units.
    #[getter]
    fn input_limits(&self) -> (Vec<f64>, Vec<f64>) {
        self.lock().input_limits()
    }
}
