//! Between flatbed's values and Python's: serde values become dicts, lists, floats, ints,
//! bools, strings and `None` (as their JSON form, so a summary is exactly `summary.json`);
//! overrides become TOML values; systems, flatness and isolability reports become JSON trees.

use anyhow::Result;
use flatbed::systems::{FlatnessTable, IsolabilityStudy, System};
use flatbed_ftc::{FaultSite, IsolabilityReport, SignatureTable};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use serde::Serialize;
use serde_json::{Value, json};

/// Any serialisable value as Python data, in its JSON form.
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(value)
        .map_err(|e| crate::FlatbedError::new_err(format!("converting to Python: {e}")))?;
    json_to_py(py, &v)
}

/// A JSON tree as Python data (objects keep their key order).
fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// An override's value as TOML: bool, int, float, str, or a list or dict of those.
pub fn py_to_toml(v: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    // bool before int: Python's bool is an int.
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| format!("{v} does not fit a 64-bit integer"));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| format!("table key {k} is not a string"))?;
            t.insert(key, py_to_toml(&x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if let Ok(items) = v.try_iter() {
        let mut a = Vec::new();
        for x in items {
            a.push(py_to_toml(&x.map_err(|e| e.to_string())?)?);
        }
        return Ok(toml::Value::Array(a));
    }
    Err(format!(
        "{} is not a number, bool, string, list or dict",
        v.get_type()
            .name()
            .map_or_else(|_| "value".to_string(), |n| n.to_string())
    ))
}

/// A built-in system as `flatbed.systems()` lists it.
pub fn system_info(system: &dyn System) -> Result<Value> {
    let info = system.info();
    let sc = flatbed::systems::scenario_of(system)?;
    let signals = |v: &[flatbed::record::Signal]| -> Vec<Value> {
        v.iter()
            .map(|s| json!({ "name": s.name, "unit": s.unit }))
            .collect()
    };
    let sets: Vec<Value> = info
        .sets
        .iter()
        .map(|set| {
            let reads = set.states_read(&info.states);
            json!({ "name": set.name, "output_units": set.output_units, "reads": reads })
        })
        .collect();
    let residuals: Vec<Value> = system
        .residual_specs(&sc)?
        .iter()
        .map(|r| {
            let (kind, index) = match r.measured {
                flatbed_ftc::Measured::State(k) => ("state", k),
                flatbed_ftc::Measured::Input(l) => ("input", l),
            };
            let signal = match r.measured {
                flatbed_ftc::Measured::State(k) => &info.states[k].name,
                flatbed_ftc::Measured::Input(l) => &info.inputs[l].name,
            };
            json!({
                "name": r.name,
                "set": info.sets.get(r.set).map(|s| s.name.as_str()),
                "measured": kind,
                "index": index,
                "signal": signal,
            })
        })
        .collect();
    let hypotheses: Vec<Value> = flatbed::systems::derive_hypotheses(info)
        .iter()
        .map(|h| {
            json!({
                "label": h.label,
                "site": site_name(h.site),
                "target": flatbed::systems::hypothesis_target(info, h),
            })
        })
        .collect();
    Ok(json!({
        "id": info.id,
        "title": info.title,
        "states": signals(&info.states),
        "inputs": signals(&info.inputs),
        "sets": sets,
        "residuals": residuals,
        "hypotheses": hypotheses,
        "fidelities": info.fidelities.iter()
            .map(|f| json!({ "name": f.name, "about": f.about }))
            .collect::<Vec<_>>(),
        "mismatch": info.mismatch.iter()
            .map(|m| json!({ "name": m.name, "path": m.path, "about": m.about }))
            .collect::<Vec<_>>(),
        "plant_targets": info.plant_targets.iter()
            .map(|p| json!({
                "name": p.name, "label": p.label, "fidelity": p.fidelity,
                "amplitude": [p.amplitude.0, p.amplitude.1], "about": p.about,
            }))
            .collect::<Vec<_>>(),
        "scenario": format!("assets/scenarios/{}.toml", info.id),
    }))
}

/// `sensor`, `actuator` or `plant`.
fn site_name(site: FaultSite) -> &'static str {
    match site {
        FaultSite::Sensor(_) => "sensor",
        FaultSite::Actuator(_) => "actuator",
        FaultSite::Plant(_) => "plant",
    }
}

/// A flatness search as data: one dict per candidate and the printed table.
pub fn flatness(system: &str, table: &FlatnessTable) -> Value {
    let rows: Vec<Value> = table
        .rows
        .iter()
        .map(|r| {
            json!({
                "candidate": r.label,
                "flat": r.flat,
                "order": r.order,
                "fraction": r.fraction,
                "singular_samples": r.singular_samples,
                "samples": r.samples,
            })
        })
        .collect();
    json!({ "system": system, "candidates": rows, "text": table.text })
}

/// A signature table with its cells as `"0"`, `"1"` or `"·"` (either).
fn table_json(t: &SignatureTable) -> Value {
    json!({
        "faults": t.faults.iter().map(|f| f.label.as_str()).collect::<Vec<_>>(),
        "residuals": t.residuals,
        "cells": t.cells.iter()
            .map(|row| row.iter().map(|e| SignatureTable::symbol(*e)).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
    })
}

/// An isolability report with fault labels in place of row indices.
fn report_json(r: &IsolabilityReport) -> Value {
    let label = |i: &usize| r.faults.get(*i).cloned().unwrap_or_default();
    json!({
        "faults": r.faults,
        "detectable": r.detectable,
        "isolable": r.isolable,
        "distinguishable": r.distinguishable,
        "classes": r.classes.iter()
            .map(|c| c.iter().map(label).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
        "text": r.to_string(),
    })
}

/// An isolability study as data: per combination of sets (with its faults against the
/// system's disturbances, `null` when it declares none), and the MSO analysis.
pub fn isolability(system: &str, study: &IsolabilityStudy) -> Value {
    let cases: Vec<Value> = study
        .cases
        .iter()
        .map(|c| {
            json!({
                "sets": c.sets,
                "table": table_json(&c.table),
                "report": report_json(&c.report),
                "disturbances": c.disturbances.as_ref().map(|d| json!({
                    "report": d,
                    "text": d.to_string(),
                })),
            })
        })
        .collect();
    json!({
        "system": system,
        "cases": cases,
        "mso": {
            "msos": study.mso.msos,
            "table": table_json(&study.mso.table),
            "report": report_json(&study.mso.report),
            "isolable_from": study.mso.isolable_from,
        },
    })
}
