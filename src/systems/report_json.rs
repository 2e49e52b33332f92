//! The analysis reports as JSON trees: the output of `flatbed flatness --json` and `flatbed
//! isolability --json`, and the dicts of the Python package's `flatness` and `isolability`.

use super::{FlatnessTable, IsolabilityStudy};
use flatbed_ftc::{IsolabilityReport, SignatureTable};
use serde_json::{Value, json};

impl FlatnessTable {
    /// The search of system `system` as data: one object per candidate (`candidate`, `flat`,
    /// `order`, `fraction`, `singular_samples`, `samples`) and the printed table (`text`).
    pub fn to_json(&self, system: &str) -> Value {
        let rows: Vec<Value> = self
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
        json!({ "system": system, "candidates": rows, "text": self.text })
    }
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

impl IsolabilityStudy {
    /// The study of system `system` as data: per combination of sets its structural table
    /// (cells `"0"`, `"1"`, `"·"` for either), its report (fault labels in place of row
    /// indices) and its faults against the system's disturbances (`null` when it declares
    /// none); then the MSO analysis.
    pub fn to_json(&self, system: &str) -> Value {
        let cases: Vec<Value> = self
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
                "msos": self.mso.msos,
                "table": table_json(&self.mso.table),
                "report": report_json(&self.mso.report),
                "isolable_from": self.mso.isolable_from,
            },
        })
    }
}
