//! [`Typed`]: a [`FlatSystem`] seen as the object-safe [`System`], with the generic machinery
//! every system shares. This file wraps the system (its description read once) and wires one
//! scenario's closed loop and header; `design.rs` makes the FTC design (structural or learned
//! table, the threshold protocol), `check.rs` validates a scenario's part of the system and
//! `system.rs` is the [`System`] implementation (runs, forks, analyses).

mod check;
mod design;
mod system;

use super::reference::reference_fn;
use super::{FlatSystem, MismatchKey, SetInfo, System, SystemInfo, Variation, derive_residuals};
use crate::closed_loop::{self, LoopOutcome, LoopParts};
use crate::design::{FtcDesign, IsolationProfiles};
use crate::record::quality::References;
use crate::record::summary::RunSummary;
use crate::record::{InjectedFault, Recorder, RunHeader, Signal, TargetSite};
use crate::scenario::{Scenario, section_key, typed};
use crate::toml_path::KeyPath;
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::decision::DecisionParams;
use flatbed_ftc::{
    FlatSet, FtcLayer, Measured, Model, ReconfigMethod, ResidualSpec, SignatureTable,
};
use flatbed_physics::{ActuatorChain, SensorChain};

/// A boxed, type-erased system.
pub type SystemBox = Box<dyn System>;

/// A [`FlatSystem`] seen as a [`System`].
pub struct Typed<
    S,
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
> {
    sys: S,
    info: SystemInfo,
}

impl<S, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    Typed<S, NX, NU, K, N, NI>
where
    S: FlatSystem<NX, NU, K, N, NI>,
{
    /// Wraps a system; its description is read once, with its built-in scenario's parameters
    /// (mismatch and calibration paths made whole by the section's key).
    pub fn new(sys: S) -> Result<Self> {
        let text = sys.builtin_scenario();
        let table: toml::Table = toml::from_str(text)
            .with_context(|| format!("the built-in scenario of `{}`", sys.id()))?;
        let key = section_key(sys.id());
        let section = table
            .get(&key)
            .cloned()
            .ok_or_else(|| anyhow!("the built-in scenario of `{}` has no section", sys.id()))?;
        let cfg: S::Config = typed(section).map_err(|e| {
            anyhow!(
                "the built-in scenario of `{}`: key `{}`: {}",
                sys.id(),
                e.key,
                e.message
            )
        })?;
        let model = sys.model(&cfg);
        let signals = |names: &[&str], units: &[&str]| -> Vec<Signal> {
            names
                .iter()
                .zip(units)
                .map(|(n, u)| Signal {
                    name: (*n).to_string(),
                    unit: (*u).to_string(),
                })
                .collect()
        };
        let states = signals(&model.state_names(), &model.state_units());
        let sets = sys
            .flat_sets(&cfg)
            .iter()
            .map(|s| {
                let reads = flatbed_ftc::flat::output_reads(s.as_ref(), &[]);
                let mut set = SetInfo {
                    name: s.name().to_string(),
                    output_units: s.output_units().iter().map(|u| (*u).to_string()).collect(),
                    outputs: s.outputs().to_string(),
                    reads: (0..NX).map(|k| reads.iter().any(|row| row[k])).collect(),
                };
                if set.outputs.is_empty() {
                    set.outputs = format!("functions of {}", set.states_read(&states).join(", "));
                }
                set
            })
            .collect();
        let info = SystemInfo {
            id: sys.id(),
            title: sys.title(),
            states,
            inputs: signals(&model.input_names(), &model.input_units()),
            sets,
            fidelities: sys.fidelities(),
            high_fidelity: sys.high_fidelity(),
            monitored_states: sys.monitored_states(),
            monitored_inputs: sys.monitored_inputs(),
            plant_targets: sys.plant_targets(),
            mismatch: sys
                .mismatch()
                .into_iter()
                .map(|m| MismatchKey {
                    path: format!("{key}.{}", m.path),
                    ..m
                })
                .collect(),
            calibration: sys
                .calibration()
                .into_iter()
                .map(|v| Variation {
                    settings: v
                        .settings
                        .into_iter()
                        .map(|(p, x)| (p.under(&key), x))
                        .collect(),
                    ..v
                })
                .collect(),
            table: sys.table_kind(),
            disturbances: Vec::new(),
            candidate_sensors: Vec::new(),
        };
        let mut info = info;
        if let Some(inputs) = sys.unknown_inputs(&cfg) {
            info.disturbances = inputs.channels();
            info.candidate_sensors = inputs.candidate_sensors();
        }
        Ok(Self { sys, info })
    }

    /// Boxes the system for the registry; a built-in description that does not load is a bug of
    /// its file, reported with the reason.
    pub fn boxed(sys: S) -> SystemBox {
        match Self::new(sys) {
            Ok(t) => Box::new(t),
            Err(e) => panic!("built-in system description is broken: {e:#}"),
        }
    }

    /// The typed configuration of a scenario.
    pub fn config(&self, sc: &Scenario) -> Result<S::Config> {
        typed(toml::Value::Table(sc.system.clone())).map_err(|e| {
            let e = e.under(&section_key(self.info.id));
            anyhow!("{}: key `{}`: {}", sc.name, e.key, e.message)
        })
    }

    fn chosen_sets(
        &self,
        cfg: &S::Config,
        sc: &Scenario,
    ) -> Result<Vec<Box<dyn FlatSet<NX, NU, K>>>> {
        let names = sc
            .ftc
            .set_names(&self.info.set_names())
            .with_context(|| sc.name.to_string())?;
        let sets = match sc.ftc.reverse_map {
            crate::scenario::ReverseMap::HandWritten => self.sys.flat_sets(cfg),
            crate::scenario::ReverseMap::Numeric => self.sys.numeric_sets(cfg)?,
        };
        Ok(sets
            .into_iter()
            .filter(|s| names.iter().any(|n| n == s.name()))
            .collect())
    }

    fn specs(&self, sc: &Scenario) -> Result<Vec<ResidualSpec>> {
        let names = sc
            .ftc
            .set_names(&self.info.set_names())
            .with_context(|| sc.name.to_string())?;
        Ok(derive_residuals(&self.info, &names))
    }

    /// The scenario the design is made on: analytical, without plant mismatch or faults.
    fn nominal(&self, sc: &Scenario) -> Result<Scenario> {
        let mut s = sc.clone();
        s.fidelity = crate::scenario::Fidelity::analytical();
        s.faults.clear();
        if s.ftc.reconfiguration == ReconfigMethod::Auto {
            // Resolved by the design's check; its own runs stop at the isolation.
            s.ftc.reconfiguration = ReconfigMethod::Off;
        }
        for m in &self.info.mismatch {
            let path = KeyPath::parse(&m.path)
                .ok_or_else(|| anyhow!("mismatch key `{}` has a bad path", m.name))?;
            if path.get(&s.to_table()).is_some() {
                s = s.with_value(self, &path, toml::Value::Float(0.0))?;
            }
        }
        Ok(s)
    }

    fn header(
        &self,
        sc: &Scenario,
        cfg: &S::Config,
        specs: &[ResidualSpec],
        table: &SignatureTable,
        thresholds: &[f64],
    ) -> Result<RunHeader> {
        let info = &self.info;
        let faults = sc
            .faults
            .iter()
            .map(|f| {
                let (site, label) = info
                    .target(&f.target, sc.fidelity.as_str())
                    .map_err(|m| anyhow!("{}: {m}", sc.name))?;
                Ok(InjectedFault {
                    site,
                    label,
                    fault: f.clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let names = sc
            .ftc
            .set_names(&info.set_names())
            .with_context(|| sc.name.to_string())?;
        Ok(RunHeader {
            system: info.id.to_string(),
            scenario: sc.name.clone(),
            seed: sc.seed,
            fidelity: sc.fidelity.clone(),
            dt_s: sc.dt_s,
            duration_s: sc.duration_s,
            states: info.states.clone(),
            inputs: info.inputs.clone(),
            sets: names,
            residual_units: specs
                .iter()
                .map(|s| match s.measured {
                    Measured::State(k) => info.states[k].unit.clone(),
                    Measured::Input(l) => info.inputs[l].unit.clone(),
                })
                .collect(),
            residuals: specs.to_vec(),
            hypotheses: table.faults.clone(),
            thresholds: thresholds.to_vec(),
            decision_start_s: sc.ftc.decision_start_s,
            faults,
            scene: self.sys.scene(cfg),
        })
    }

    /// Builds and runs one scenario with the given thresholds (`None`: infinite, nothing fires),
    /// tuned decision parameters of a statistical rule (`None`: the rule fires nothing, or for
    /// `fixed` the thresholds decide) and table.
    fn simulate(
        &self,
        sc: &Scenario,
        thresholds: Option<&[f64]>,
        decision: Option<&[DecisionParams]>,
        table: &SignatureTable,
        profiles: Option<IsolationProfiles<'_>>,
        recorder: &mut dyn Recorder,
    ) -> Result<(LoopOutcome<NX, NU, K, N>, RunHeader)> {
        let (parts, header) = self.loop_parts(sc, thresholds, decision, table, profiles)?;
        Ok((closed_loop::run(parts, &header, recorder)?, header))
    }

    /// The closed loop of a scenario with a design (checked against the scenario's system,
    /// residuals and decision rule), and its header.
    fn designed_loop(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
    ) -> Result<(LoopParts<NX, NU, K, N, NI>, RunHeader)> {
        let specs = self.specs(sc)?;
        design.check_for(&self.info, &specs, &sc.ftc.decision)?;
        self.loop_parts(
            &*design.scenario_for_run(sc)?,
            Some(&design.thresholds.values),
            design.decision_params(),
            &design.table,
            design.isolation_profiles(),
        )
    }

    /// The closed loop of one scenario (see [`simulate`](Self::simulate)), and its header.
    fn loop_parts(
        &self,
        sc: &Scenario,
        thresholds: Option<&[f64]>,
        decision: Option<&[DecisionParams]>,
        table: &SignatureTable,
        profiles: Option<IsolationProfiles<'_>>,
    ) -> Result<(LoopParts<NX, NU, K, N, NI>, RunHeader)> {
        let cfg = self.config(sc)?;
        let specs = self.specs(sc)?;
        let n = specs.len();
        let thresholds = thresholds.map_or_else(|| vec![f64::INFINITY; n], <[f64]>::to_vec);
        if thresholds.len() != n {
            bail!("{} thresholds given for {n} residuals", thresholds.len());
        }
        let section = section_key(self.info.id);
        let planned = self
            .sys
            .reference_jets(&cfg)
            .with_context(|| format!("{}: key `{section}.trajectory`", sc.name))?;
        let reference = reference_fn(self.sys.flat_sets(&cfg), planned);
        let start = reference(0.0).map_err(|e| {
            anyhow!(
                "{}: key `{section}.trajectory`: initial point of the reference infeasible: {e}",
                sc.name
            )
        })?;
        let controller = self.sys.controller(&cfg, sc.dt_s).with_context(|| {
            format!("{}: key `{section}.controller`: designing the LQR", sc.name)
        })?;
        let header = self.header(sc, &cfg, &specs, table, &thresholds)?;
        let mut ftc = FtcLayer::<NX, NU, K, N>::new(
            self.chosen_sets(&cfg, sc)?,
            specs,
            table.clone(),
            thresholds,
            sc.ftc.settings(),
            sc.dt_s,
        )
        .with_context(|| format!("{}: key `ftc`: building the FTC layer", sc.name))?;
        if let Some(params) = decision {
            ftc.set_decision_params(params)
                .context("installing the design's decision parameters")?;
        }
        if let Some(p) = profiles {
            ftc.set_isolation_profiles(p.learned, p.opposite)
                .context("installing the design's isolation profiles")?;
        }
        ftc.set_strategy_bands(self.sys.strategy_bands(&cfg));

        let mut sensors = SensorChain::<NX>::new(self.sys.sensor_noise(&cfg), sc.seed, 0);
        let input_meter = SensorChain::<NU>::new(self.sys.input_noise(&cfg), sc.seed, 1);
        let (u_min, u_max) = self.sys.input_limits(&cfg);
        let mut actuators = ActuatorChain::<NU>::new(u_min, u_max);
        let mut plant_faults = Vec::new();
        for f in &header.faults {
            let profile = f.fault.profile;
            match f.site {
                TargetSite::Sensor(k) => sensors.faults[k] = Some(profile),
                TargetSite::Actuator(l) => actuators.faults[l] = Some(profile),
                TargetSite::Plant(i) => plant_faults.push((i, f.fault.clone())),
            }
        }
        let plant = self
            .sys
            .plant(&cfg, sc.fidelity.as_str(), &start, &plant_faults)
            .with_context(|| {
                format!(
                    "{}: key `fidelity`: building the `{}` plant",
                    sc.name, sc.fidelity
                )
            })?;
        let parts = LoopParts {
            plant,
            sensors,
            input_meter,
            actuators,
            reference,
            controller,
            ftc,
            check: self.sys.state_check(&cfg),
            dt_s: sc.dt_s,
            duration_s: sc.duration_s,
            fault_onset_s: sc.first_fault_onset_s(),
            position_states: self.sys.position_states(),
            transfer: sc.ftc.transfer,
        };
        Ok((parts, header))
    }

    fn summarize(out: &LoopOutcome<NX, NU, K, N>, header: RunHeader) -> RunSummary {
        Self::summarize_against(out, header, References::default())
    }

    /// [`summarize`](Self::summarize) with the reference runs' numbers in the quality.
    fn summarize_against(
        out: &LoopOutcome<NX, NU, K, N>,
        header: RunHeader,
        references: References,
    ) -> RunSummary {
        let names: Vec<String> = header.residuals.iter().map(|r| r.name.clone()).collect();
        let onset = header.first_fault_onset_s();
        let detection = out.ftc.detection_t_s();
        let state_names: Vec<String> = header.states.iter().map(|s| s.name.clone()).collect();
        RunSummary {
            scenario: header.scenario.clone(),
            system: header.system.clone(),
            fidelity: header.fidelity.clone(),
            seed: header.seed,
            exit: out.exit.clone(),
            t_end_s: out.t_end_s,
            thresholds: out.ftc.thresholds().to_vec(),
            fault_onset_s: onset,
            detection_t_s: detection,
            detection_delay_s: detection.zip(onset).map(|(d, o)| d - o),
            isolation_t_s: out.ftc.isolation_t_s(),
            isolated: out.ftc.table().isolation(out.ftc.isolated()),
            isolated_mask: out.ftc.isolated(),
            isolation_evidence: out.ftc.signed_peaks_since_detection().to_vec(),
            fired_after_onset: header.residual_names(out.fired_after_onset),
            fired_after_onset_mask: out.fired_after_onset,
            false_alarm_before_onset: out.fired_before_onset != 0,
            peak_normalized_before_onset: out.peak_before_onset.clone(),
            peak_normalized_after_onset: out.peak_after_onset.clone(),
            peak_raw: out.peak_raw.clone(),
            reconfiguration: out.ftc.reconfiguration(),
            fault_estimate: out.ftc.fault_estimate(),
            tracking: out.tracking.tracking(&state_names, onset.is_some()),
            position_rms_after_onset_m: out.tracking.position_rms_after(),
            flat_map_failures: out.ftc.map_failures(),
            strategy: out.ftc.strategy(),
            plant_report: out.plant_report.quantities.clone(),
            reconfiguration_quality: out.quality.watched().and_then(|k| {
                let state = header.states.get(k).map_or("", |s| s.name.as_str());
                out.quality.quality(state, references)
            }),
            residuals: names,
            warnings: Vec::new(),
            header,
        }
    }
}
