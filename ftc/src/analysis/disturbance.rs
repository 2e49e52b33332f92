//! Disturbances as unknown inputs: which faults the flat residuals can tell apart from which
//! disturbance, and which added sensor would change that.
//!
//! A system declares its disturbance channels ([`UnknownInputs`]): signals d_j(t) that act on
//! the plant as ẋ = f(x, u) + Δẋ(x, u, d), with Δẋ = 0 at d = 0 (a wind force, a leak), and
//! sensors it could add (an accelerometer, a flow meter) with what they read, y = c(x, ẋ, u)
//! (a function of the state, its derivative and the plant's input: kinematics, no model of the
//! disturbance). The flat residuals are designed without the disturbances: residual q of set s
//! is `measured q − q̂_s(Z)`, Z the jet of the set's outputs as the sensors give it, q̂_s the
//! reverse map of the undisturbed model; an added sensor's residual is `y − c(x_m, f(x̂_s, û_s),
//! u_c)`, its reading against the same function of the measured states x_m, the flat estimate's
//! state derivative and the command u_c.
//!
//! At each operating point (a state and input of the reference, with the input's derivatives
//! taken as zero) the residuals' sensitivities to each fault and disturbance, and to their
//! time derivatives, are found by central differences of the residuals with the perturbation
//! put where it acts: a sensor fault on the sensor's reading and on the outputs' jet (through
//! [`perturbed_jet`]), an actuator fault between the command and the plant, a disturbance in
//! ẋ. Then, for a fault f and a disturbance d:
//!
//! ```text
//! structural  some residual reached by f (at any point, through any derivative) is never
//!             reached by d: that residual decouples d and still sees f. If d's pattern
//!             equals or contains f's, no residual of the set can tell them apart. Reached:
//!             the residual's change, relative to its quantity, is above 1e-6 of the largest
//!             relative change the perturbation makes there (independent of its size).
//! dynamic     at an operating point, the residual directions of f and its derivatives are
//!             not all in the span of d's and its derivatives' (a rank test on the
//!             equilibrated sensitivities, |sin| of the angle > 1e-6): some linear
//!             combination of the residuals is blind to any d(t) and sees f(t).
//! steady      the same for a constant f against a constant d (one direction each).
//! ```
//!
//! A pair is told apart when it is structurally distinguishable and dynamically at every
//! operating point; each candidate sensor is tried in turn, and the sensors that make an
//! ambiguous pair told apart are named. Sensitivities are equilibrated (columns, then rows,
//! to unit norm, after zeroing entries below
//! [`ROUNDING_FLOOR`](super::span::ROUNDING_FLOOR) of their row's largest, as in
//! [`span_check`](super::span_check)), so the angles do not depend on units; they do depend on
//! that weighting, and a small angle says that the two are told apart only through a weak
//! component.

use super::span::equilibrate;
use crate::error::AnalysisError;
use crate::flat::{FlatSet, Model};
use crate::forward::{JetPerturbation, TimeSeries, perturbed_jet, series_value, time_series};
use crate::jet::Jet;
use crate::residuals::{FaultHypothesis, FaultSite, Measured, ResidualSpec};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::fmt;

/// One disturbance channel: an unknown input d_j(t) acting on the plant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisturbanceChannel {
    /// Name (`force_x`).
    pub name: String,
    /// Unit of d_j (SI: `N`, `N·m`, `m^3/s`).
    pub unit: String,
    /// The frame its components are in (`world`, `body`), empty for a scalar.
    pub frame: String,
    /// What it is, for people.
    pub about: String,
    /// A typical magnitude, in its unit: the numerical step is 1e-6 of it.
    pub scale: f64,
}

/// A sensor the system does not have, which the analysis tries adding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateSensor {
    /// Name (`accelerometer`).
    pub name: String,
    /// Its outputs' names (`ax`, `ay`, `az`), one residual each per set.
    pub outputs: Vec<String>,
    /// Their units.
    pub units: Vec<String>,
    /// What it measures, for people.
    pub about: String,
}

/// A model's unknown inputs (disturbance channels) and the sensors it could add.
pub trait UnknownInputs<const NX: usize, const NU: usize>: Send + Sync {
    /// The channels, in the order of `d`.
    fn channels(&self) -> Vec<DisturbanceChannel>;
    /// What the channels add to ẋ at x, u with values `d` (one per channel, in its unit), as
    /// functions of time; zero at d = 0.
    fn rate(
        &self,
        x: &[TimeSeries; NX],
        u: &[TimeSeries; NU],
        d: &[TimeSeries],
    ) -> [TimeSeries; NX];
    /// Sensors the analysis tries adding. Default: none.
    fn candidate_sensors(&self) -> Vec<CandidateSensor> {
        Vec::new()
    }
    /// The reading of candidate sensor `sensor` (one value per output) at state `x`, state
    /// derivative `x_dot` and plant input `u`. Default: none.
    fn measure(
        &self,
        _sensor: usize,
        _x: &[f64; NX],
        _x_dot: &[f64; NX],
        _u: &[f64; NU],
    ) -> Vec<f64> {
        Vec::new()
    }
}

/// A numerical verdict over the operating points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NumericVerdict {
    /// Told apart at every operating point.
    pub distinguishable: bool,
    /// Operating points where they are told apart.
    pub distinguishable_points: usize,
    /// Operating points tested.
    pub points: usize,
    /// The smallest angle (degrees) between the fault's directions and the disturbance's span
    /// over the points where the fault moves the residuals at all (`None`: it never does).
    pub min_angle_deg: Option<f64>,
}

/// Whether a fault can be told apart from a disturbance with one set of residuals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairVerdict {
    /// Some residual reached by the fault is never reached by the disturbance.
    pub structural: bool,
    /// Fault and disturbance as signals (with their time derivatives).
    pub dynamic: NumericVerdict,
    /// Constant fault against constant disturbance.
    pub steady: NumericVerdict,
}

impl PairVerdict {
    /// Structurally distinguishable and dynamically at every operating point.
    pub fn told_apart(&self) -> bool {
        self.structural && self.dynamic.distinguishable
    }
}

/// A candidate sensor's effect on one pair.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorVerdict {
    /// The candidate sensor.
    pub sensor: String,
    /// The pair's verdict with its residuals added.
    pub verdict: PairVerdict,
}

/// One fault against one disturbance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisturbancePair {
    /// Fault label (`Fx5`).
    pub fault: String,
    /// Disturbance channel (`force_x`).
    pub disturbance: String,
    /// With the residuals of the chosen sets.
    pub verdict: PairVerdict,
    /// With each candidate sensor's residuals added, in the candidates' order.
    pub with_sensor: Vec<SensorVerdict>,
    /// The candidates that make a pair not told apart today told apart.
    pub resolved_by: Vec<String>,
}

/// Faults against disturbances for one combination of sets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisturbanceReport {
    /// The channels.
    pub disturbances: Vec<DisturbanceChannel>,
    /// The candidate sensors.
    pub candidate_sensors: Vec<CandidateSensor>,
    /// Fault labels.
    pub faults: Vec<String>,
    /// Residual names: the sets' residuals, then each candidate sensor's (`r_ax`, …).
    pub residuals: Vec<String>,
    /// The candidate sensor each residual belongs to (`None`: the sets' own).
    pub residual_sensor: Vec<Option<usize>>,
    /// `reach[d][r]`: disturbance d moves residual r at some point.
    pub reach: Vec<Vec<bool>>,
    /// `fault_reach[f][r]`: fault f moves residual r at some point.
    pub fault_reach: Vec<Vec<bool>>,
    /// Operating points tested.
    pub points: usize,
    /// Every fault against every disturbance, faults outer.
    pub pairs: Vec<DisturbancePair>,
}

impl DisturbanceReport {
    /// The pair of a fault label and a channel name.
    pub fn pair(&self, fault: &str, disturbance: &str) -> Option<&DisturbancePair> {
        self.pairs
            .iter()
            .find(|p| p.fault == fault && p.disturbance == disturbance)
    }

    /// Names of the residuals reached by disturbance `d` among the sets' own.
    pub fn reached_by(&self, d: usize) -> Vec<&str> {
        self.residuals
            .iter()
            .zip(&self.reach[d])
            .zip(&self.residual_sensor)
            .filter(|((_, on), s)| **on && s.is_none())
            .map(|((r, _), _)| r.as_str())
            .collect()
    }
}

/// Smallest |sin| of an angle that counts as a direction out of a span (central differences
/// are good to about 1e-10 relative).
const SIN_TOLERANCE: f64 = 1e-6;

/// Relative step of the central differences, times a perturbation's scale.
const STEP: f64 = 1e-6;

/// A residual is reached by a perturbation when its change, relative to the residual's
/// quantity (its largest magnitude over the points), exceeds this fraction of the largest such
/// relative change the perturbation makes at that point: a test that does not depend on the
/// perturbation's scale, so that a fault and a disturbance acting through the same jet entry
/// reach the same residuals.
const REACH: f64 = 1e-6;

/// Relative changes below this fraction of a residual's quantity are rounding (the step of
/// [`STEP`] makes genuine first-order changes many orders larger).
const ROUNDING: f64 = 1e-13;

/// One perturbation probed: its kind and the derivative order of its signal.
#[derive(Debug, Clone, Copy)]
enum Probe {
    /// Bias on the sensor of state k.
    Sensor(usize, usize),
    /// Bias between the command and the plant on input l.
    Actuator(usize),
    /// Disturbance channel j.
    Disturbance(usize, usize),
}

/// What the analysis reads: the model, the chosen sets, their residuals, the faults, the
/// unknown inputs and the operating points.
pub struct DisturbanceProblem<'a, M, const NX: usize, const NU: usize, const K: usize> {
    /// The design model.
    pub model: &'a M,
    /// The chosen flat-output sets, in residual `set` order.
    pub sets: &'a [&'a dyn FlatSet<NX, NU, K>],
    /// Their residuals.
    pub residuals: &'a [ResidualSpec],
    /// Sensor and actuator faults (plant faults are left out: no flat map reads them).
    pub faults: &'a [FaultHypothesis],
    /// The unknown inputs and candidate sensors.
    pub inputs: &'a dyn UnknownInputs<NX, NU>,
    /// `jets[s][p]`: set s's jet at operating point p (the first set's gives the state and
    /// input there).
    pub jets: &'a [Vec<Jet<NU, K>>],
    /// Suffix of a candidate sensor's residual names per set (`_alpha`, or empty).
    pub suffixes: &'a [String],
}

/// One operating point: the true state and input, and each set's jet and unperturbed forward
/// jet.
struct Point<const NX: usize, const NU: usize, const K: usize> {
    x: [f64; NX],
    u: [f64; NU],
    jets: Vec<Jet<NU, K>>,
    forward: Vec<Jet<NU, K>>,
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize, const K: usize>
    DisturbanceProblem<'_, M, NX, NU, K>
{
    /// Probes every fault and disturbance at every point and reads the verdicts.
    pub fn analyse(&self) -> Result<DisturbanceReport, AnalysisError> {
        let channels = self.inputs.channels();
        let sensors = self.inputs.candidate_sensors();
        let n_points = self.jets.first().map_or(0, Vec::len);
        let mut points = Vec::with_capacity(n_points);
        for p in 0..n_points {
            let at = |source| AnalysisError::FlatAt { point: p, source };
            let truth = self.sets[0].reverse(&self.jets[0][p]).map_err(at)?;
            let (x, u) = (truth.x.data.0[0], truth.u.data.0[0]);
            let forward = self
                .sets
                .iter()
                .map(|set| {
                    perturbed_jet(self.model, *set, &x, &u, &[], &JetPerturbation::default())
                })
                .collect::<Result<Vec<_>, _>>()
                .map_err(|source| AnalysisError::ForwardAt { point: p, source })?;
            points.push(Point {
                x,
                u,
                jets: self.sets.iter().map(|_| Jet::zeros()).collect(),
                forward,
            });
            for (s, jets) in self.jets.iter().enumerate() {
                points[p].jets[s] = jets[p];
            }
        }
        // Residual rows: the sets' own, then each candidate's outputs per set.
        let mut names: Vec<String> = self.residuals.iter().map(|r| r.name.clone()).collect();
        let mut owner: Vec<Option<usize>> = vec![None; names.len()];
        for (c, sensor) in sensors.iter().enumerate() {
            for sfx in self.suffixes {
                for out in &sensor.outputs {
                    names.push(format!("r_{out}{sfx}"));
                    owner.push(Some(c));
                }
            }
        }
        // Scales: of each state and input over the points, for the faults' steps; of each
        // residual's quantity, for the reach test.
        let quantity = |m: Measured, p: &Point<NX, NU, K>| match m {
            Measured::State(k) => p.x[k],
            Measured::Input(l) => p.u[l],
        };
        let largest = |f: &dyn Fn(&Point<NX, NU, K>) -> f64| {
            points.iter().map(|p| f(p).abs()).fold(0.0, f64::max)
        };
        let mut reference: Vec<f64> = self
            .residuals
            .iter()
            .map(|r| largest(&|p| quantity(r.measured, p)))
            .collect();
        for (c, sensor) in sensors.iter().enumerate() {
            // One scale per sensor: its largest reading over outputs and points.
            let scale = largest(&|p| {
                let x_dot = self.model.f(&p.x, &p.u);
                self.inputs
                    .measure(c, &p.x, &x_dot, &p.u)
                    .iter()
                    .fold(0.0, |m, v| m.max(v.abs()))
            });
            reference.extend(std::iter::repeat_n(
                scale,
                self.suffixes.len() * sensor.outputs.len(),
            ));
        }
        let reference: Vec<f64> = reference.iter().map(|r| r.max(1e-12)).collect();
        // Columns: each fault's probes, then each disturbance's.
        let fault_probes: Vec<Vec<(Probe, f64)>> = self
            .faults
            .iter()
            .map(|h| match h.site {
                FaultSite::Sensor(k) => {
                    let scale = largest(&|p| p.x[k]).max(1e-3);
                    (0..K).map(|o| (Probe::Sensor(k, o), scale)).collect()
                }
                FaultSite::Actuator(l) => {
                    vec![(Probe::Actuator(l), largest(&|p| p.u[l]).max(1e-12))]
                }
                FaultSite::Plant(_) => Vec::new(),
            })
            .collect();
        let dist_probes: Vec<Vec<(Probe, f64)>> = channels
            .iter()
            .enumerate()
            .map(|(j, c)| {
                (0..K.saturating_sub(1))
                    .map(|o| (Probe::Disturbance(j, o), c.scale))
                    .collect()
            })
            .collect();
        // Sensitivities per point (rows × columns) and reach over the points.
        let columns: Vec<(Probe, f64)> = fault_probes
            .iter()
            .chain(&dist_probes)
            .flatten()
            .copied()
            .collect();
        let mut reach_col = vec![vec![false; names.len()]; columns.len()];
        let mut sens = Vec::with_capacity(points.len());
        for (p, point) in points.iter().enumerate() {
            let mut m = DMatrix::zeros(names.len(), columns.len());
            for (c, &(probe, scale)) in columns.iter().enumerate() {
                let h = STEP * scale;
                let plus = self.residual_vector(point, p, probe, h, &sensors, &channels)?;
                let minus = self.residual_vector(point, p, probe, -h, &sensors, &channels)?;
                let change = (plus - minus) / 2.0;
                let relative: Vec<f64> = (0..names.len())
                    .map(|r| change[r].abs() / reference[r])
                    .collect();
                let strongest = relative.iter().copied().fold(0.0, f64::max);
                for r in 0..names.len() {
                    if relative[r] > ROUNDING && relative[r] > REACH * strongest {
                        reach_col[c][r] = true;
                    }
                    m[(r, c)] = change[r] / h;
                }
            }
            sens.push(m);
        }
        // Group the columns by fault and disturbance.
        let mut groups = Vec::new();
        let mut start = 0;
        for probes in fault_probes.iter().chain(&dist_probes) {
            groups.push(start..start + probes.len());
            start += probes.len();
        }
        let (fault_groups, dist_groups) = groups.split_at(self.faults.len());
        let reach_of = |g: &std::ops::Range<usize>| -> Vec<bool> {
            (0..names.len())
                .map(|r| g.clone().any(|c| reach_col[c][r]))
                .collect()
        };
        let fault_reach: Vec<Vec<bool>> = fault_groups.iter().map(reach_of).collect();
        let reach: Vec<Vec<bool>> = dist_groups.iter().map(reach_of).collect();
        // Row subsets: today's residuals, and with each candidate added.
        let today: Vec<usize> = (0..names.len()).filter(|&r| owner[r].is_none()).collect();
        let with: Vec<Vec<usize>> = (0..sensors.len())
            .map(|c| {
                (0..names.len())
                    .filter(|&r| owner[r].is_none() || owner[r] == Some(c))
                    .collect()
            })
            .collect();
        let mut subsets = vec![today];
        subsets.extend(with);
        let equilibrated: Vec<Vec<DMatrix<f64>>> = subsets
            .iter()
            .map(|rows| {
                sens.iter()
                    .map(|m| equilibrate(&m.select_rows(rows)))
                    .collect()
            })
            .collect();
        let mut pairs = Vec::new();
        for (f, fg) in fault_groups.iter().enumerate() {
            for (d, dg) in dist_groups.iter().enumerate() {
                let verdict_on = |k: usize| -> PairVerdict {
                    let rows = &subsets[k];
                    let structural = rows.iter().any(|&r| fault_reach[f][r] && !reach[d][r]);
                    let mats = &equilibrated[k];
                    let steady_f = fg.start..(fg.start + 1).min(fg.end);
                    let steady_d = dg.start..(dg.start + 1).min(dg.end);
                    PairVerdict {
                        structural,
                        dynamic: numeric(mats, fg, dg),
                        steady: numeric(mats, &steady_f, &steady_d),
                    }
                };
                let verdict = verdict_on(0);
                let with_sensor: Vec<SensorVerdict> = sensors
                    .iter()
                    .enumerate()
                    .map(|(c, s)| SensorVerdict {
                        sensor: s.name.clone(),
                        verdict: verdict_on(c + 1),
                    })
                    .collect();
                let resolved_by = if verdict.told_apart() {
                    Vec::new()
                } else {
                    with_sensor
                        .iter()
                        .filter(|s| s.verdict.told_apart())
                        .map(|s| s.sensor.clone())
                        .collect()
                };
                pairs.push(DisturbancePair {
                    fault: self.faults[f].label.clone(),
                    disturbance: channels[d].name.clone(),
                    verdict,
                    with_sensor,
                    resolved_by,
                });
            }
        }
        Ok(DisturbanceReport {
            disturbances: channels,
            candidate_sensors: sensors,
            faults: self.faults.iter().map(|h| h.label.clone()).collect(),
            residuals: names,
            residual_sensor: owner,
            reach,
            fault_reach,
            points: points.len(),
            pairs,
        })
    }

    /// Every residual (the sets' own, then the candidates') at point `point` with `probe`
    /// of size `h` in the given derivative order.
    fn residual_vector(
        &self,
        point: &Point<NX, NU, K>,
        p: usize,
        probe: Probe,
        h: f64,
        sensors: &[CandidateSensor],
        channels: &[DisturbanceChannel],
    ) -> Result<DVector<f64>, AnalysisError> {
        let fwd = |source| AnalysisError::ForwardAt { point: p, source };
        let mut d_now = vec![0.0; channels.len()];
        let mut estimates = Vec::with_capacity(self.sets.len());
        for (s, set) in self.sets.iter().enumerate() {
            let mut series = vec![0.0; K];
            let (perturbation, rate);
            let delta = match probe {
                Probe::Actuator(_) => None,
                Probe::Sensor(k, order) => {
                    series[order] = h;
                    perturbation = JetPerturbation {
                        rate: None,
                        offset: Some((k, &series[..])),
                    };
                    Some(perturbed_jet(
                        self.model,
                        *set,
                        &point.x,
                        &point.u,
                        &[],
                        &perturbation,
                    ))
                }
                Probe::Disturbance(j, order) => {
                    series[order] = h;
                    let d: Vec<TimeSeries> = (0..channels.len())
                        .map(|i| time_series(if i == j { &series } else { &[] }))
                        .collect();
                    rate = move |x: &[TimeSeries; NX], u: &[TimeSeries; NU]| {
                        self.inputs.rate(x, u, &d)
                    };
                    perturbation = JetPerturbation {
                        rate: Some(&rate),
                        offset: None,
                    };
                    Some(perturbed_jet(
                        self.model,
                        *set,
                        &point.x,
                        &point.u,
                        &[],
                        &perturbation,
                    ))
                }
            };
            let jet = match delta {
                None => point.jets[s],
                Some(j) => point.jets[s] + (j.map_err(fwd)? - point.forward[s]),
            };
            let est = set
                .reverse(&jet)
                .map_err(|source| AnalysisError::FlatAt { point: p, source })?;
            estimates.push(est);
        }
        if let Probe::Disturbance(j, 0) = probe {
            d_now[j] = h;
        }
        let mut r = Vec::with_capacity(self.residuals.len());
        for spec in self.residuals {
            let est = &estimates[spec.set];
            r.push(match spec.measured {
                Measured::State(k) => {
                    let bias = match probe {
                        Probe::Sensor(q, 0) if q == k => h,
                        _ => 0.0,
                    };
                    point.x[k] + bias - est.x[k]
                }
                Measured::Input(l) => {
                    // The plant gets command + fault: the command is the plant's input − h.
                    let bias = match probe {
                        Probe::Actuator(q) if q == l => -h,
                        _ => 0.0,
                    };
                    point.u[l] + bias - est.u[l]
                }
            });
        }
        if !sensors.is_empty() {
            // The plant: its state derivative with the disturbance; the FTC layer: the measured
            // states and the command.
            let d: Vec<TimeSeries> = d_now.iter().map(|v| time_series(&[*v])).collect();
            let xs: [TimeSeries; NX] = std::array::from_fn(|i| time_series(&[point.x[i]]));
            let us: [TimeSeries; NU] = std::array::from_fn(|i| time_series(&[point.u[i]]));
            let added = self.inputs.rate(&xs, &us, &d);
            let mut x_dot = self.model.f(&point.x, &point.u);
            for (v, a) in x_dot.iter_mut().zip(&added) {
                *v += series_value(a);
            }
            let mut x_m = point.x;
            let mut u_c = point.u;
            match probe {
                Probe::Sensor(k, 0) => x_m[k] += h,
                Probe::Actuator(l) => u_c[l] -= h,
                Probe::Sensor(..) | Probe::Disturbance(..) => {}
            }
            for c in 0..sensors.len() {
                let reading = self.inputs.measure(c, &point.x, &x_dot, &point.u);
                for est in &estimates {
                    let est_dot = self.model.f(&est.x.data.0[0], &est.u.data.0[0]);
                    let predicted = self.inputs.measure(c, &x_m, &est_dot, &u_c);
                    r.extend(reading.iter().zip(&predicted).map(|(y, c)| y - c));
                }
            }
        }
        Ok(DVector::from_vec(r))
    }
}

/// The largest |sin| of the angle between a column of `faults` and the span of `span`
/// (`None` when every fault column is zero).
fn largest_sine(faults: &DMatrix<f64>, span: &DMatrix<f64>) -> Option<f64> {
    let svd = span.clone().svd(true, false);
    let top = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let basis: Vec<DVector<f64>> = svd
        .u
        .as_ref()
        .map(|u| {
            (0..svd.singular_values.len())
                .filter(|&i| top > 0.0 && svd.singular_values[i] > 1e-9 * top)
                .map(|i| u.column(i).into_owned())
                .collect()
        })
        .unwrap_or_default();
    faults
        .column_iter()
        .filter(|v| v.norm() > 0.0)
        .map(|v| {
            let v = v.into_owned();
            let projected = basis
                .iter()
                .fold(DVector::zeros(v.len()), |acc, b| acc + b * b.dot(&v));
            ((v.clone() - projected).norm() / v.norm()).min(1.0)
        })
        .reduce(f64::max)
}

/// The verdict over the points for the fault columns `f` against the disturbance columns `d`.
fn numeric(
    mats: &[DMatrix<f64>],
    f: &std::ops::Range<usize>,
    d: &std::ops::Range<usize>,
) -> NumericVerdict {
    let mut told = 0;
    let mut min_angle: Option<f64> = None;
    for m in mats {
        let faults = m.columns(f.start, f.len()).into_owned();
        let span = m.columns(d.start, d.len()).into_owned();
        if let Some(sine) = largest_sine(&faults, &span) {
            if sine > SIN_TOLERANCE {
                told += 1;
            }
            let deg = sine.asin().to_degrees();
            min_angle = Some(min_angle.map_or(deg, |a| a.min(deg)));
        }
    }
    NumericVerdict {
        distinguishable: !mats.is_empty() && told == mats.len(),
        distinguishable_points: told,
        points: mats.len(),
        min_angle_deg: min_angle,
    }
}

fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

impl fmt::Display for NumericVerdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let angle = self
            .min_angle_deg
            .map_or("-".to_string(), |a| format!("{a:.3}°"));
        write!(
            f,
            "{}/{} ({angle})",
            self.distinguishable_points, self.points
        )
    }
}

impl fmt::Display for DisturbanceReport {
    /// The channels and what they reach, then one line per fault and disturbance: structural
    /// verdict, points told apart with the smallest angle (dynamic, steady), told apart, and
    /// the candidate sensors that would resolve it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (d, c) in self.disturbances.iter().enumerate() {
            let frame = if c.frame.is_empty() {
                String::new()
            } else {
                format!(", {} frame", c.frame)
            };
            let reached = self.reached_by(d);
            writeln!(
                f,
                "disturbance {} [{}{frame}]: {}; reaches {}",
                c.name,
                c.unit,
                c.about,
                if reached.is_empty() {
                    "no residual".to_string()
                } else {
                    reached.join(", ")
                }
            )?;
        }
        for s in &self.candidate_sensors {
            let outs: Vec<String> = s
                .outputs
                .iter()
                .zip(&s.units)
                .map(|(o, u)| format!("{o} [{u}]"))
                .collect();
            writeln!(
                f,
                "candidate sensor {}: {} ({})",
                s.name,
                s.about,
                outs.join(", ")
            )?;
        }
        writeln!(
            f,
            "{:<6} {:<14} {:<10} {:<18} {:<18} {:<11} resolved by",
            "fault",
            "disturbance",
            "structural",
            "dynamic (points)",
            "steady (points)",
            "told apart"
        )?;
        for p in &self.pairs {
            let v = &p.verdict;
            writeln!(
                f,
                "{:<6} {:<14} {:<10} {:<18} {:<18} {:<11} {}",
                p.fault,
                p.disturbance,
                yes_no(v.structural),
                v.dynamic.to_string(),
                v.steady.to_string(),
                yes_no(v.told_apart()),
                if v.told_apart() {
                    "-".to_string()
                } else if p.resolved_by.is_empty() {
                    "no candidate".to_string()
                } else {
                    p.resolved_by.join(", ")
                }
            )?;
        }
        let open: Vec<String> = self
            .pairs
            .iter()
            .filter(|p| !p.verdict.told_apart())
            .map(|p| format!("{}~{}", p.fault, p.disturbance))
            .collect();
        write!(
            f,
            "not told apart from a disturbance: {}",
            if open.is_empty() {
                "none".to_string()
            } else {
                open.join(", ")
            }
        )
    }
}
