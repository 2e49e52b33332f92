//! `flatbed._flatbed.FlatMaps`: one flat-output set's forward and reverse maps over numpy
//! arrays (wrapped by `flatbed.FlatMaps`, which hands them to python-control).

use crate::{detached, py_err};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// A state and an input as two 1-D arrays.
type StateAndInput<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The forward and reverse maps of one set of a system, with the scenario's nominal
/// parameters. Flags are (NU, K) arrays: row i is flat output i and its K − 1 time derivatives.
#[pyclass(module = "flatbed", frozen)]
pub struct FlatMaps {
    maps: Box<dyn flatbed::systems::FlatMaps>,
    system: String,
    states: Vec<String>,
    inputs: Vec<String>,
}

impl FlatMaps {
    /// The maps of every set of `system` on scenario `sc`.
    pub fn of_system(
        system: &dyn flatbed::systems::System,
        sc: &flatbed::scenario::Scenario,
    ) -> anyhow::Result<Vec<Self>> {
        let info = system.info();
        let names = |s: &[flatbed::record::Signal]| s.iter().map(|s| s.name.clone()).collect();
        Ok(system
            .flat_maps(sc)?
            .into_iter()
            .map(|maps| Self {
                maps,
                system: info.id.to_string(),
                states: names(&info.states),
                inputs: names(&info.inputs),
            })
            .collect())
    }

    /// The set's name.
    pub fn set_name(&self) -> &'static str {
        self.maps.set()
    }
}

#[pymethods]
impl FlatMaps {
    /// The flag (NU, K) at state `x` (NX) and input `u` (NU), with input derivatives
    /// (rows u̇, ü, …, at most K − 2; none: the input at rest).
    #[pyo3(signature = (x, u, input_derivatives=None))]
    fn forward<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'py, f64>,
        u: PyReadonlyArray1<'py, f64>,
        input_derivatives: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = x.as_slice()?.to_vec();
        let u = u.as_slice()?.to_vec();
        let du: Vec<Vec<f64>> = input_derivatives.map_or_else(Vec::new, |d| {
            d.as_array()
                .rows()
                .into_iter()
                .map(|r| r.to_vec())
                .collect()
        });
        let flag = detached(py, || self.maps.forward(&x, &u, &du))?;
        PyArray2::from_vec2(py, &flag).map_err(|e| py_err(&anyhow::anyhow!("{e}")))
    }

    /// The state (NX) and input (NU) of a flag (NU, K).
    fn reverse<'py>(
        &self,
        py: Python<'py>,
        flag: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<StateAndInput<'py>> {
        let rows: Vec<Vec<f64>> = flag
            .as_array()
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect();
        let (x, u) = detached(py, || self.maps.reverse(&rows))?;
        Ok((PyArray1::from_vec(py, x), PyArray1::from_vec(py, u)))
    }

    /// The system's id.
    #[getter]
    fn system(&self) -> &str {
        &self.system
    }
    /// The set's name.
    #[getter]
    fn set(&self) -> &'static str {
        self.maps.set()
    }
    /// The flat outputs written out (e.g. `"(x1, x3)"`; empty when the set does not say).
    #[getter]
    fn outputs(&self) -> &'static str {
        self.maps.outputs()
    }
    /// The flat outputs' units.
    #[getter]
    fn output_units(&self) -> Vec<&'static str> {
        self.maps.output_units()
    }
    /// State names, in order.
    #[getter]
    fn states(&self) -> Vec<String> {
        self.states.clone()
    }
    /// Input names, in order.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.inputs.clone()
    }
    /// Entries per row of a flag, K.
    #[getter]
    fn flag_len(&self) -> usize {
        self.maps.flag_len()
    }
}
