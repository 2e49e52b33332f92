//! What a design can and cannot do, per fault hypothesis (`design.json` key `capabilities`):
//! detect it, isolate it (or the hypotheses it is confused with), estimate its size,
//! reconfigure around it (and with which method), and the smallest size it detects; and the
//! warnings a scenario's requested faults get from it before a run ([`FaultWarning`]).
//!
//! - *detectable*, *isolable* and the *ambiguity class* are read from the design's signature
//!   table ([`IsolabilityReport`]): the structural table's `Fires` cells are the residuals whose
//!   flat estimate or measurement depends on the faulty signal; a learned table's are those
//!   that fired in every training run of the hypothesis' training fault.
//! - *estimable*: the FTC layer estimates a fault's size only after it isolates it alone, for a
//!   sensor from a set that does not read that sensor, for an actuator from any set (the flat
//!   estimate of the input against the command), never for a plant fault.
//! - *reconfigurable*: a single isolated sensor fault with a set that does not read the sensor
//!   (its substitute) and a method the design's stability check accepts for that loop.
//! - *smallest detectable*: the size of a constant additive fault at which, in steady state,
//!   some residual reaches its threshold, at every operating point of the design (the reference
//!   at its probe times and at the fault onset): at each point the least over the residuals of
//!   threshold / |sensitivity| ([`flatbed_ftc::analysis::sensitivities`]), then the largest
//!   over the points. A step's transient through the derivative estimators can cross a
//!   threshold at smaller sizes; the noise is in the thresholds. Given for the thesis' fixed
//!   decision rule only (a statistical rule accumulates evidence over time).

use crate::scenario::Scenario;
use crate::system_info::SystemInfo;
use flatbed_ftc::analysis::Sensitivities;
use flatbed_ftc::{FaultSite, IsolabilityReport, ReconfigMethod, SignatureTable, ThresholdSet};
use flatbed_physics::FaultKind;
use serde::{Deserialize, Serialize};

use super::stability::ReconfigurationCheck;
pub use crate::record::summary::{FaultWarning, WarningKind};

/// The capability table of a design (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Capabilities {
    /// The times on the reference of the operating points the smallest sizes are taken at, s.
    pub operating_points_t_s: Vec<f64>,
    /// One entry per fault hypothesis, in the signature table's row order.
    pub faults: Vec<FaultCapability>,
}

/// What the design can do about one fault hypothesis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultCapability {
    /// The hypothesis' label (`Fx1`).
    pub label: String,
    /// The faulty signal: a state (its sensor), an input (its actuator) or a plant target.
    pub target: String,
    /// The signal's unit, the unit of `smallest_detectable` (empty for a plant target).
    pub unit: String,
    /// Some residual is expected to fire for it.
    pub detectable: bool,
    /// Detectable, and told apart from every other hypothesis.
    pub isolable: bool,
    /// The labels isolation cannot tell it from, itself included (itself alone when isolable).
    pub ambiguity_class: Vec<String>,
    /// A size estimate exists once it is isolated.
    pub estimable: bool,
    /// The loop can be handed a substitute for its sensor once it is isolated.
    pub reconfigurable: bool,
    /// The set that supplies the substitute (the first set not reading the sensor).
    pub substitute_set: Option<String>,
    /// The reconfiguration methods the stability check accepts for it.
    pub methods: Vec<ReconfigMethod>,
    /// The method the design's scenario runs with, when it is one of `methods` (not `off`).
    pub method: Option<ReconfigMethod>,
    /// The smallest constant additive fault detected in steady state at every operating point,
    /// in `unit` (`None`: not detectable, a plant fault, or a decision rule other than `fixed`).
    pub smallest_detectable: Option<f64>,
    /// The same for a multiplicative fault, as a fraction of the signal (`None` also when the
    /// signal is 0 at an operating point).
    pub smallest_detectable_relative: Option<f64>,
    /// The residual that detects a fault of that size at the operating point that sets it.
    pub smallest_detectable_by: Option<String>,
    /// The time on the reference of that operating point, s.
    pub smallest_detectable_at_t_s: Option<f64>,
    /// Why any of the above is false, for people (`None` when everything holds).
    pub why_not: Option<String>,
}

/// What [`Capabilities::of`] reads.
pub struct CapabilityInputs<'a> {
    /// The system.
    pub info: &'a SystemInfo,
    /// The design's sets, in order.
    pub sets: &'a [String],
    /// The design's signature table.
    pub table: &'a SignatureTable,
    /// The design's thresholds.
    pub thresholds: &'a ThresholdSet,
    /// Whether the decision rule is the fixed threshold (the smallest sizes need it).
    pub fixed_rule: bool,
    /// The residuals' sensitivities at the operating points, rows as the table's.
    pub sensitivities: &'a Sensitivities,
    /// The operating points' times on the reference, s.
    pub operating_points_t_s: &'a [f64],
    /// The design's stability check of reconfiguration.
    pub check: &'a ReconfigurationCheck,
}

impl Capabilities {
    /// The capability table of a design (see the [module documentation](self)).
    pub fn of(c: &CapabilityInputs<'_>) -> Self {
        let report = IsolabilityReport::of(c.table);
        let info = c.info;
        let faults = c
            .table
            .faults
            .iter()
            .enumerate()
            .map(|(f, hyp)| {
                let class = report
                    .classes
                    .iter()
                    .find(|members| members.contains(&f))
                    .map_or_else(Vec::new, |m| {
                        m.iter().map(|&g| c.table.faults[g].label.clone()).collect()
                    });
                let (target, unit) = match hyp.site {
                    FaultSite::Sensor(k) => {
                        (info.states[k].name.clone(), info.states[k].unit.clone())
                    }
                    FaultSite::Actuator(l) => {
                        (info.inputs[l].name.clone(), info.inputs[l].unit.clone())
                    }
                    FaultSite::Plant(i) => (info.plant_targets[i].name.to_string(), String::new()),
                };
                let substitute_set = match hyp.site {
                    FaultSite::Sensor(k) => c
                        .sets
                        .iter()
                        .find(|n| info.sets.iter().any(|s| &s.name == *n && !s.reads[k]))
                        .cloned(),
                    FaultSite::Actuator(_) | FaultSite::Plant(_) => None,
                };
                let methods = match hyp.site {
                    FaultSite::Sensor(_) => c
                        .check
                        .sensors
                        .iter()
                        .find(|s| s.state == target)
                        .map_or_else(Vec::new, |s| s.accepted.clone()),
                    FaultSite::Actuator(_) | FaultSite::Plant(_) => Vec::new(),
                };
                let (detectable, isolable) = (report.detectable[f], report.isolable[f]);
                let estimable = isolable
                    && match hyp.site {
                        FaultSite::Sensor(_) => substitute_set.is_some(),
                        FaultSite::Actuator(_) => true,
                        FaultSite::Plant(_) => false,
                    };
                let reconfigurable = isolable && substitute_set.is_some() && !methods.is_empty();
                let method = Some(c.check.method)
                    .filter(|m| *m != ReconfigMethod::Off && methods.contains(m));
                let smallest = if detectable && c.fixed_rule {
                    smallest_detectable(c, f)
                } else {
                    None
                };
                let mut cap = FaultCapability {
                    label: hyp.label.clone(),
                    target,
                    unit,
                    detectable,
                    isolable,
                    ambiguity_class: class,
                    estimable,
                    reconfigurable,
                    substitute_set,
                    methods,
                    method,
                    smallest_detectable: smallest.as_ref().map(|s| s.size),
                    smallest_detectable_relative: smallest.as_ref().and_then(|s| s.relative),
                    smallest_detectable_by: smallest
                        .as_ref()
                        .map(|s| c.thresholds.residuals[s.residual].clone()),
                    smallest_detectable_at_t_s: smallest.as_ref().map(|s| s.at_t_s),
                    why_not: None,
                };
                let steady_blind = detectable
                    && c.fixed_rule
                    && smallest.is_none()
                    && !matches!(hyp.site, FaultSite::Plant(_));
                cap.why_not = why_not(&cap, hyp.site, c.sets, steady_blind);
                cap
            })
            .collect();
        Self {
            operating_points_t_s: c.operating_points_t_s.to_vec(),
            faults,
        }
    }

    /// The capability of the hypothesis `label`.
    pub fn get(&self, label: &str) -> Option<&FaultCapability> {
        self.faults.iter().find(|c| c.label == label)
    }

    /// The warnings for a scenario's requested faults (`[[faults]]`) that are named by a
    /// hypothesis of the table: one that is not detectable, or whose size (a step's, ramp's
    /// or intermittent fault's amplitude, a drift's cap) is below the smallest detectable, and
    /// one that cannot be reconfigured for while `method` (the scenario's reconfiguration, as
    /// the design resolves it) is not `off`. A fault without a hypothesis is not judged.
    pub fn warnings(
        &self,
        info: &SystemInfo,
        sc: &Scenario,
        method: ReconfigMethod,
    ) -> Vec<FaultWarning> {
        let mut out = Vec::new();
        for fault in &sc.faults {
            let Ok((_, label)) = info.target(&fault.target, sc.fidelity.as_str()) else {
                continue;
            };
            let Some(cap) = self.get(&label) else {
                continue;
            };
            let warn = |kind, message: String| FaultWarning {
                target: fault.target.clone(),
                label: label.clone(),
                kind,
                message: format!("fault on `{}` ({label}): {message}", fault.target),
            };
            if !cap.detectable {
                out.push(warn(
                    WarningKind::Undetectable,
                    cap.why_not
                        .clone()
                        .unwrap_or_else(|| "no residual fires for it".to_string()),
                ));
            } else if let Some(a) = fault.amplitude() {
                let below = match fault.kind() {
                    Some(FaultKind::Additive) => cap
                        .smallest_detectable
                        .filter(|s| a.abs() < *s)
                        .map(|s| (format!("{a} {}", cap.unit), format!("{s:.3e} {}", cap.unit))),
                    Some(FaultKind::Multiplicative) => cap
                        .smallest_detectable_relative
                        .filter(|s| a.abs() < *s)
                        .map(|s| (format!("{a} (relative)"), format!("{s:.3e} (relative)"))),
                    None => None,
                };
                if let Some((size, smallest)) = below {
                    out.push(warn(
                        WarningKind::BelowSmallestDetectable,
                        format!(
                            "{size} is below the smallest size the thresholds detect in steady \
                             state, {smallest} (residual `{}`): it may go undetected",
                            cap.smallest_detectable_by.as_deref().unwrap_or("?")
                        ),
                    ));
                }
            }
            if method != ReconfigMethod::Off && !cap.reconfigurable {
                out.push(warn(
                    WarningKind::NotReconfigurable,
                    format!(
                        "reconfiguration `{}` is asked for, but no set can hide it: {}",
                        method,
                        cap.why_not.as_deref().unwrap_or("no substitute")
                    ),
                ));
            }
        }
        out
    }

    /// The table for people: one line per hypothesis.
    pub fn report(&self) -> String {
        use std::fmt::Write as _;
        let mut s =
            String::from("capabilities (smallest detectable: steady state, fixed thresholds)\n");
        let yes = |b: bool| if b { "yes" } else { "no" };
        for c in &self.faults {
            let smallest = match (c.smallest_detectable, &c.smallest_detectable_by) {
                (Some(v), Some(r)) => format!("{v:.3e} {} (by {r})", c.unit),
                _ => "-".to_string(),
            };
            let _ = writeln!(
                s,
                "  {} ({}): detectable {}, isolable {} [{}], estimable {}, reconfigurable {}{}; \
                 smallest detectable {smallest}",
                c.label,
                c.target,
                yes(c.detectable),
                yes(c.isolable),
                c.ambiguity_class.join("|"),
                yes(c.estimable),
                yes(c.reconfigurable),
                c.method
                    .map(|m| format!(
                        " ({}, from {})",
                        m,
                        c.substitute_set.as_deref().unwrap_or("?")
                    ))
                    .unwrap_or_default(),
            );
            if let Some(w) = &c.why_not {
                let _ = writeln!(s, "    why not: {w}");
            }
        }
        s
    }
}

/// The smallest detectable size of hypothesis `f` and where it is set.
struct Smallest {
    size: f64,
    relative: Option<f64>,
    residual: usize,
    at_t_s: f64,
}

fn smallest_detectable(c: &CapabilityInputs<'_>, f: usize) -> Option<Smallest> {
    let mut worst: Option<Smallest> = None;
    let mut relative = Some(0.0_f64);
    for (p, rows) in c.sensitivities.additive.iter().enumerate() {
        let (residual, size) = rows[f]
            .iter()
            .zip(&c.thresholds.values)
            .enumerate()
            .map(|(r, (s, t))| (r, s.map_or(f64::INFINITY, |s| t / s.abs())))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        if !size.is_finite() {
            return None;
        }
        relative = match (relative, c.sensitivities.signal[p][f]) {
            (Some(r), Some(v)) if v != 0.0 => Some(r.max(size / v.abs())),
            _ => None,
        };
        if worst.as_ref().is_none_or(|w| size > w.size) {
            worst = Some(Smallest {
                size,
                relative: None,
                residual,
                at_t_s: c.operating_points_t_s[p],
            });
        }
    }
    worst.map(|w| Smallest { relative, ..w })
}

/// The reasons, joined, for the capabilities that are false.
/// `steady_blind`: detectable, but a constant fault moves no residual in steady state at some
/// operating point.
fn why_not(
    c: &FaultCapability,
    site: FaultSite,
    sets: &[String],
    steady_blind: bool,
) -> Option<String> {
    let mut why = Vec::new();
    let sets = sets.join(", ");
    if !c.detectable {
        why.push(format!(
            "no residual of the sets {sets} fires for it: not detectable"
        ));
    }
    if steady_blind {
        why.push(
            "a constant fault moves no residual in steady state (the sets' estimates use only \
             its derivatives): only the transient of its onset can fire, so no smallest \
             detectable size"
                .to_string(),
        );
    }
    if c.detectable && !c.isolable {
        why.push(format!(
            "its signature is also that of {}: isolation names {}, so no size estimate and no \
             reconfiguration",
            c.ambiguity_class
                .iter()
                .filter(|l| **l != c.label)
                .cloned()
                .collect::<Vec<_>>()
                .join(", "),
            c.ambiguity_class.join("|")
        ));
    }
    match site {
        FaultSite::Sensor(_) if c.substitute_set.is_none() => why.push(format!(
            "no set without {} exists among {sets}: it cannot be estimated or reconfigured",
            c.target
        )),
        FaultSite::Sensor(_) if c.isolable && c.methods.is_empty() => why.push(format!(
            "the stability check accepts no reconfiguration method for the loop through {}",
            c.target
        )),
        FaultSite::Sensor(_) => {}
        FaultSite::Actuator(_) => {
            why.push("an actuator fault: reconfiguration hides sensor faults only".to_string());
        }
        FaultSite::Plant(_) => why.push(
            "a plant fault: no model signal carries it, so no size estimate and no \
             reconfiguration"
                .to_string(),
        ),
    }
    (!why.is_empty()).then(|| why.join("; "))
}
