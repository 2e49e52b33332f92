//! `flatbed._flatbed`: the Rust half of the `flatbed` Python package (the Python half,
//! `python/flatbed/`, wraps it in `Run`, `Campaign` and the Gymnasium environment).
//!
//! Every function releases the GIL while flatbed works, returns plain Python data (dicts,
//! lists, 1-D float64 numpy arrays made from one `Vec<f64>` per column, without a copy per
//! element) and raises `flatbed.FlatbedError` with flatbed's own message (which names the file,
//! the key and the line of bad input); nothing panics across the FFI.

use anyhow::{Context, Result, bail};
use flatbed::design::{DesignOptions, FtcDesign};
use flatbed::record::{Recorder, Records, RunHeader, Tee, Tick};
use flatbed::scenario::Scenario;
use flatbed::summary::RunSummary;
use flatbed::toml_path::KeyPath;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::{Path, PathBuf};

mod convert;
mod set_maps;
mod stepping;

pyo3::create_exception!(
    flatbed,
    FlatbedError,
    pyo3::exceptions::PyException,
    "An error of flatbed (bad input, a failed run, a file that cannot be written); its message \
     names the file, the key and the line where flatbed knows them."
);

/// The error as a `FlatbedError`: its causes, outermost first, joined as the CLI prints them.
fn py_err(e: &anyhow::Error) -> PyErr {
    FlatbedError::new_err(flatbed::error_text::error_text(e))
}

/// Runs `f` without the GIL and turns its error into a `FlatbedError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T> + Send) -> PyResult<T> {
    py.detach(f).map_err(|e| py_err(&e))
}

/// A scenario given as a path or as TOML text, with values replaced at key paths before it is
/// validated (so errors name the replaced key). Returns the scenario and its file, if any.
fn load_scenario(
    scenario: &str,
    overrides: &[(String, toml::Value)],
) -> Result<(Scenario, Option<PathBuf>)> {
    let path = Path::new(scenario);
    let (text, origin, file) = if path.is_file() {
        let text = flatbed::limits::read_text(path, flatbed::limits::MAX_INPUT_BYTES)?;
        (text, path.display().to_string(), Some(path.to_path_buf()))
    } else if scenario.contains('\n') || scenario.contains('=') {
        (scenario.to_string(), "<TOML string>".to_string(), None)
    } else {
        bail!("`{scenario}`: no such scenario file (nor TOML text: it has no `=`)");
    };
    if overrides.is_empty() {
        return Ok((
            Scenario::from_toml(&text, &origin, flatbed::systems::Registry::builtin_ref())?,
            file,
        ));
    }
    let mut table: toml::Table = match toml::from_str(&text) {
        Ok(t) => t,
        // The parser's error with its line, as flatbed reports it.
        Err(_) => {
            return Err(Scenario::from_toml(
                &text,
                &origin,
                flatbed::systems::Registry::builtin_ref(),
            )
            .err()
            .map_or_else(
                || anyhow::anyhow!("{origin}: not a TOML table"),
                anyhow::Error::from,
            ));
        }
    };
    for (key, value) in overrides {
        let kp = KeyPath::parse(key).with_context(|| {
            format!("overrides: `{key}` is not a key path (like `faults[0].amplitude`)")
        })?;
        kp.set(&mut table, value.clone())
            .map_err(|m| anyhow::anyhow!("{origin}: overrides: {m}"))?;
    }
    Ok((
        Scenario::from_table(
            table,
            &origin,
            Some(&text),
            flatbed::systems::Registry::builtin_ref(),
        )?,
        file,
    ))
}

/// Reads the `overrides` dict (key path → number, bool, string or list of them).
fn overrides_of(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, toml::Value)>> {
    let Some(d) = overrides else {
        return Ok(Vec::new());
    };
    d.iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| {
                FlatbedError::new_err(format!("overrides: key {k} is not a string"))
            })?;
            let value = convert::py_to_toml(&v)
                .map_err(|m| FlatbedError::new_err(format!("overrides: `{key}`: {m}")))?;
            Ok((key, value))
        })
        .collect()
}

/// The columns of `timeseries.csv` as they are recorded: one growing `Vec<f64>` per column.
#[derive(Default)]
struct Columns {
    names: Vec<String>,
    data: Vec<Vec<f64>>,
}

impl Recorder for Columns {
    fn start(&mut self, header: &RunHeader) -> Result<()> {
        self.names = Records::new(header.clone()).columns();
        let ticks = (header.duration_s / header.dt_s).ceil();
        let capacity = if ticks.is_finite() && ticks >= 0.0 {
            (ticks as usize)
                .saturating_add(2)
                .min(flatbed::limits::TICKS.default as usize + 2)
        } else {
            0
        };
        self.data = self
            .names
            .iter()
            .map(|_| Vec::with_capacity(capacity))
            .collect();
        Ok(())
    }

    fn tick(&mut self, k: &Tick<'_>) -> Result<()> {
        let mut cols = self.data.iter_mut();
        let mut push = |v: f64| {
            if let Some(c) = cols.next() {
                c.push(v);
            }
        };
        push(k.t_s);
        for group in k.vectors() {
            for &x in group {
                push(x);
            }
        }
        for i in 0..k.residuals.len() {
            push(k.residuals[i]);
            push(k.normalised[i]);
            push(k.thresholds[i]);
        }
        push(k.fired as f64);
        push(k.isolated as f64);
        push(if k.reconfigured { 1.0 } else { 0.0 });
        Ok(())
    }

    fn finish(&mut self, _: &RunSummary) -> Result<()> {
        Ok(())
    }
}

/// An FTC design (thresholds, signature table, tuned decision rule, calibration report), made
/// once on the nominal analytical model and reusable by `run(..., design=d)`.
#[pyclass(module = "flatbed", frozen)]
struct Design {
    inner: FtcDesign,
}

#[pymethods]
impl Design {
    /// The design as `design.json` holds it (a dict).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, &self.inner)
    }

    /// The system id the design is for.
    #[getter]
    fn system(&self) -> String {
        self.inner.system.clone()
    }

    /// The thresholds and how they were calibrated (a dict: `residuals`, `values`, …).
    #[getter]
    fn thresholds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, &self.inner.thresholds)
    }

    /// The signature table (a dict: `faults`, `residuals`, `cells`).
    #[getter]
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, &self.inner.table)
    }

    /// Writes the design as a JSON file a scenario can use with `ftc.thresholds = "FILE"`.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        detached(py, || self.inner.save(&path))
    }

    /// Reads a design file written by `save` or `flatbed thresholds`.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = detached(py, || {
            let text = flatbed::limits::read_text(&path, flatbed::limits::MAX_INPUT_BYTES)?;
            serde_json::from_str::<FtcDesign>(&text)
                .with_context(|| format!("{}: not a flatbed design file", path.display()))
        })?;
        Ok(Self { inner })
    }

    fn __repr__(&self) -> String {
        format!(
            "Design(system={:?}, sets={:?}, residuals={:?})",
            self.inner.system, self.inner.sets, self.inner.thresholds.residuals
        )
    }
}

/// Makes the FTC design of a scenario (path or TOML text), after `overrides`, with `seeds`
/// noise realisations per calibration variation.
#[pyfunction]
#[pyo3(signature = (scenario, overrides=None, seeds=2))]
fn design(
    py: Python<'_>,
    scenario: &str,
    overrides: Option<&Bound<'_, PyDict>>,
    seeds: u64,
) -> PyResult<Design> {
    let overrides = overrides_of(overrides)?;
    if !(1..=1000).contains(&seeds) {
        return Err(FlatbedError::new_err(format!(
            "seeds: {seeds} is not in 1..=1000"
        )));
    }
    let inner = detached(py, || {
        let (sc, _) = load_scenario(scenario, &overrides)?;
        let options = DesignOptions {
            calibration_seeds: seeds,
            ..DesignOptions::default()
        };
        flatbed::systems::builtin_of(&sc)?.design(&sc, &options)
    })?;
    Ok(Design { inner })
}

/// One run: `(summary dict, timeseries dict of column → ndarray, Design)`; with `out`, the
/// files `flatbed run` writes (pictures only with `pictures`).
#[pyfunction]
#[pyo3(signature = (scenario, out=None, overrides=None, design=None, pictures=true))]
fn run<'py>(
    py: Python<'py>,
    scenario: &str,
    out: Option<PathBuf>,
    overrides: Option<&Bound<'py, PyDict>>,
    design: Option<PyRef<'py, Design>>,
    pictures: bool,
) -> PyResult<Bound<'py, PyTuple>> {
    let overrides = overrides_of(overrides)?;
    let given = design.map(|d| d.inner.clone());
    let (summary, columns, used) = detached(py, || {
        let (sc, file) = load_scenario(scenario, &overrides)?;
        let system = flatbed::systems::builtin_of(&sc)?;
        let make_design = || -> Result<FtcDesign> {
            match given {
                Some(d) => {
                    d.check(system.info(), &system.residual_specs(&sc)?)
                        .context("the design given to run()")?;
                    Ok(d)
                }
                None => flatbed::runner::design_for(system, &sc, file.as_deref()),
            }
        };
        let mut columns = Columns::default();
        let (summary, used) = match &out {
            Some(dir) => {
                let args = flatbed::artifacts::PictureArgs::default();
                let done = flatbed::runner::run_into_dir(
                    system,
                    &sc,
                    dir,
                    make_design,
                    pictures.then_some(&args),
                    &mut columns,
                )?;
                (done.summary, done.design)
            }
            None => {
                let d = make_design()?;
                let s = system.run_with_references(&sc, &d, &mut Tee(vec![&mut columns]))?;
                (s, d)
            }
        };
        Ok((summary, columns, used))
    })?;
    let series = PyDict::new(py);
    for (name, data) in columns.names.into_iter().zip(columns.data) {
        series.set_item(name, PyArray1::from_vec(py, data))?;
    }
    let summary = convert::to_py(py, &summary)?;
    let design = Bound::new(py, Design { inner: used })?;
    PyTuple::new(py, [summary, series.into_any(), design.into_any()])
}

/// Runs (a shard of) a campaign into `out`; returns what was done as a dict.
#[pyfunction]
#[pyo3(signature = (path, out, jobs=None, shard=None))]
fn campaign<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    jobs: Option<usize>,
    shard: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    if let Some(j) = jobs
        && !(1..=flatbed::limits::MAX_JOBS).contains(&j)
    {
        return Err(FlatbedError::new_err(format!(
            "jobs: {j} is not a number of worker threads in 1..={}",
            flatbed::limits::MAX_JOBS
        )));
    }
    let shard = match shard {
        Some(s) => s
            .parse::<flatbed::campaign::Shard>()
            .map_err(|m| FlatbedError::new_err(format!("shard: {m}")))?,
        None => flatbed::campaign::Shard::default(),
    };
    let report = detached(py, || {
        let c =
            flatbed::campaign::Campaign::load(&path, flatbed::systems::Registry::builtin_ref())?;
        let opts = flatbed::campaign::ExecOptions {
            out: out.clone(),
            jobs,
            shard,
            progress: false,
            source: path.display().to_string(),
        };
        let r = flatbed::campaign::run(&c, &opts)?;
        Ok(serde_json::json!({
            "name": c.name,
            "hash": c.hash,
            "total": r.total,
            "in_shard": r.in_shard,
            "skipped": r.skipped,
            "executed": r.executed,
            "failed": r.failed,
            "rows": r.rows,
            "shard": [shard.index, shard.count],
            "throughput": r.throughput,
        }))
    })?;
    convert::to_py(py, &report)
}

/// The built-in systems as dicts (see `flatbed.systems`).
#[pyfunction]
fn systems<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
    let list = detached(py, || {
        flatbed::systems::Registry::builtin_ref()
            .iter()
            .map(convert::system_info)
            .collect::<Result<Vec<_>>>()
    })?;
    convert::to_py(py, &list)
}

/// A system by id, or an error listing the ids.
fn system_by_id(id: &str) -> Result<&'static dyn flatbed::systems::System> {
    flatbed::systems::Registry::builtin_ref().get(id)
}

/// A built-in system's scenario (TOML text; `assets/scenarios/<id>.toml` in the repository).
#[pyfunction]
fn builtin_scenario(system: &str) -> PyResult<&'static str> {
    system_by_id(system)
        .map(|s| s.builtin_scenario())
        .map_err(|e| py_err(&e))
}

/// The flatness search of a system (see `flatbed.flatness`).
#[pyfunction]
#[pyo3(signature = (system, samples=12, max_order=5))]
fn flatness<'py>(
    py: Python<'py>,
    system: &str,
    samples: usize,
    max_order: usize,
) -> PyResult<Bound<'py, PyAny>> {
    if !(1..=10_000).contains(&samples) || !(1..=6).contains(&max_order) {
        return Err(FlatbedError::new_err(format!(
            "samples must be in 1..=10000 and max_order in 1..=6, got {samples} and {max_order}"
        )));
    }
    let report = detached(py, || {
        let s = system_by_id(system)?;
        let sc = flatbed::systems::scenario_of(s)?;
        let settings = flatbed_ftc::FlatnessSettings {
            samples,
            max_order,
            ..Default::default()
        };
        let table = s.flatness(&sc, &settings)?;
        Ok(convert::flatness(system, &table))
    })?;
    convert::to_py(py, &report)
}

/// The isolability study of a system (see `flatbed.isolability`).
#[pyfunction]
#[pyo3(signature = (system, sets=None))]
fn isolability<'py>(
    py: Python<'py>,
    system: &str,
    sets: Option<Vec<Vec<String>>>,
) -> PyResult<Bound<'py, PyAny>> {
    let report = detached(py, || {
        let s = system_by_id(system)?;
        let sc = flatbed::systems::scenario_of(s)?;
        let combos = sets.unwrap_or_else(|| {
            let names = s.info().set_names();
            let mut c: Vec<Vec<String>> = names.iter().map(|n| vec![n.clone()]).collect();
            if names.len() > 1 {
                c.push(names);
            }
            c
        });
        let study = s.isolability(&sc, &combos)?;
        Ok(convert::isolability(system, &study))
    })?;
    convert::to_py(py, &report)
}

/// The forward and reverse maps of one flat-output set of a system (see `flatbed.flat_maps`),
/// with the parameters of `scenario` (a path or TOML text; default: the system's built-in
/// scenario) after `overrides`.
#[pyfunction]
#[pyo3(signature = (system, set=None, scenario=None, overrides=None))]
fn flat_maps(
    py: Python<'_>,
    system: &str,
    set: Option<String>,
    scenario: Option<String>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<set_maps::FlatMaps> {
    let overrides = overrides_of(overrides)?;
    detached(py, || {
        let s = system_by_id(system)?;
        let text = scenario.as_deref().unwrap_or(s.builtin_scenario());
        let (sc, _) = load_scenario(text, &overrides)?;
        if sc.plant != system {
            bail!("the scenario is for system `{}`, not `{system}`", sc.plant);
        }
        let mut all = set_maps::FlatMaps::of_system(s, &sc)?;
        let Some(set) = set else {
            return Ok(all.swap_remove(0));
        };
        match all.iter().position(|m| m.set_name() == set) {
            Some(i) => Ok(all.swap_remove(i)),
            None => bail!(
                "system `{system}` has no set `{set}`; its sets: {}",
                s.info().set_names().join(", ")
            ),
        }
    })
}

/// The module `flatbed._flatbed`.
#[pymodule]
fn _flatbed(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FlatbedError", m.py().get_type::<FlatbedError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Design>()?;
    m.add_class::<stepping::Loop>()?;
    m.add_class::<set_maps::FlatMaps>()?;
    m.add_function(wrap_pyfunction!(systems, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(campaign, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(flatness, m)?)?;
    m.add_function(wrap_pyfunction!(isolability, m)?)?;
    m.add_function(wrap_pyfunction!(flat_maps, m)?)?;
    Ok(())
}
