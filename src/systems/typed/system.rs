//! A [`Typed`] system as the object-safe [`System`]: designs, runs, forks, steppers, thesis
//! plans and the flatness and isolability analyses.

use super::super::flat_maps::{self, FlatMaps};
use super::super::plans::{MotionPlan, ThesisPlan};
use super::super::reference::reference_fn;
use super::super::{
    FlatSystem, FlatnessRow, FlatnessTable, IsolabilityCase, IsolabilityStudy, System, SystemInfo,
    derive_hypotheses,
};
use super::Typed;
use crate::closed_loop::{self, LoopOutcome};
use crate::design::stability::ReconfigurationCheck;
use crate::design::{DesignOptions, FtcDesign};
use crate::record::quality::References;
use crate::record::summary::RunSummary;
use crate::record::{NoRecorder, Recorder, RunHeader, TargetSite};
use crate::scenario::{FaultSection, KeyRange, Scenario};
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::analysis::{
    Candidate, FlatnessSettings, IsolabilityReport, StructuralModel, candidate_table,
};
use flatbed_ftc::{FaultSite, ResidualSpec, ThresholdSet};

impl<S, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize> System
    for Typed<S, NX, NU, K, N, NI>
where
    S: FlatSystem<NX, NU, K, N, NI>,
{
    fn info(&self) -> &SystemInfo {
        &self.info
    }

    fn builtin_scenario(&self) -> &'static str {
        self.sys.builtin_scenario()
    }

    fn ranges(&self) -> Vec<(String, KeyRange)> {
        crate::scenario::documented_ranges(|| {
            // The built-in scenario is valid (a test loads it), so every check runs.
            let _ = super::super::scenario_of(self);
        })
    }

    fn residual_specs(&self, sc: &Scenario) -> Result<Vec<ResidualSpec>> {
        self.specs(sc)
    }

    fn design(&self, sc: &Scenario, options: &DesignOptions) -> Result<FtcDesign> {
        self.make_design(sc, options)
            .with_context(|| format!("{}: making the FTC design", sc.name))
    }

    fn reconfiguration_check(&self, sc: &Scenario) -> Result<ReconfigurationCheck> {
        let nominal = self.nominal(sc)?;
        let cfg = self.config(&nominal)?;
        let specs = self.specs(&nominal)?;
        let table = self.structural_table(&cfg, &nominal, &specs)?;
        let (parts, _) = self.loop_parts(&nominal, None, None, &table, None)?;
        let mut times = self.sys.probe_times(&cfg);
        times.extend([0.0, nominal.duration_s]);
        crate::design::stability::check(
            &self.info,
            &self.sys.model(&cfg),
            &parts.controller,
            &parts.ftc,
            &parts.reference,
            &times,
            sc.ftc.reconfiguration,
        )
        .with_context(|| format!("{}: the stability check of reconfiguration", sc.name))
    }

    fn design_with_thresholds(
        &self,
        sc: &Scenario,
        thresholds: ThresholdSet,
        options: &DesignOptions,
    ) -> Result<FtcDesign> {
        let nominal = self.nominal(sc)?;
        let cfg = self.config(&nominal)?;
        let specs = self.specs(&nominal)?;
        let names: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
        let have: Vec<&str> = thresholds.residuals.iter().map(String::as_str).collect();
        if names != have || thresholds.values.len() != names.len() {
            bail!(
                "the thresholds are for residuals {have:?}; system `{}` with these sets needs \
                 {names:?}",
                self.info.id
            );
        }
        crate::design::check_threshold_values(&thresholds)?;
        if !sc.ftc.decision.is_fixed() {
            bail!(
                "a thresholds-only file has no parameters for the decision rule {:?}: make the \
                 whole design (`flatbed thresholds`)",
                sc.ftc.decision
            );
        }
        let structural = self.structural_table(&cfg, &nominal, &specs)?;
        self.finish_design(sc, &nominal, specs, structural, (thresholds, None), options)
    }

    fn run(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
        recorder: &mut dyn Recorder,
    ) -> Result<RunSummary> {
        let (parts, header) = self.designed_loop(sc, design)?;
        let out = closed_loop::run(parts, &header, recorder)?;
        let mut summary = Self::summarize(&out, header);
        summary.warnings = design.fault_warnings(&self.info, sc);
        recorder.finish(&summary)?;
        Ok(summary)
    }

    fn run_with_references(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
        recorder: &mut dyn Recorder,
    ) -> Result<RunSummary> {
        let (parts, header) = self.designed_loop(sc, design)?;
        let out = closed_loop::run_with_references(parts, &header, recorder)?;
        let references = References {
            iae_fault_free: out.fault_free.as_ref().map(|o| o.quality.iae()),
            iae_oracle: out.oracle.as_ref().map(|o| o.quality.iae()),
            peak_deviation_oracle: out
                .oracle
                .as_ref()
                .map(|o| o.quality.peak_deviation_after_onset()),
        };
        let mut summary = Self::summarize_against(&out.run, header, references);
        summary.warnings = design.fault_warnings(&self.info, sc);
        recorder.finish(&summary)?;
        Ok(summary)
    }

    fn run_and_without_reconfiguration(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
    ) -> Result<(RunSummary, Option<RunSummary>)> {
        let (parts, header) = self.designed_loop(sc, design)?;
        let (with, off) =
            closed_loop::run_and_without_reconfiguration(parts, &header, &mut NoRecorder)?;
        let warned = |o: &LoopOutcome<NX, NU, K, N>, h: RunHeader, warnings| RunSummary {
            warnings,
            ..Self::summarize(o, h)
        };
        let off = off.map(|o| warned(&o, header.clone(), twin_warnings(design, &self.info, sc)));
        Ok((
            warned(&with, header, design.fault_warnings(&self.info, sc)),
            off,
        ))
    }

    fn run_forked_at_onsets(
        &self,
        fault_free: &Scenario,
        keep_fault_free: bool,
        faulty: &[(Scenario, bool)],
        design: &FtcDesign,
    ) -> Result<super::super::ForkedSummaries> {
        if !fault_free.faults.is_empty() {
            bail!("{}: the run to fork from has faults", fault_free.name);
        }
        let (trunk, trunk_header) = self.designed_loop(fault_free, design)?;
        let mut forks = Vec::new();
        let mut headers = Vec::new();
        let mut warnings = Vec::new();
        let mut slots = Vec::new();
        for (sc, without) in faulty {
            let mut same = sc.clone();
            same.faults.clear();
            same.name.clone_from(&fault_free.name);
            if same != *fault_free {
                bail!(
                    "{}: differs from {} in more than its faults",
                    sc.name,
                    fault_free.name
                );
            }
            let (parts, header) = self.designed_loop(sc, design)?;
            let plant_fault = header
                .faults
                .iter()
                .any(|f| matches!(f.site, TargetSite::Plant(_)));
            match parts.fault_onset_s.filter(|_| !plant_fault) {
                Some(onset_s) => {
                    slots.push(Some(forks.len()));
                    forks.push(closed_loop::OnsetFork {
                        sensor_faults: parts.sensors.faults,
                        actuator_faults: parts.actuators.faults,
                        onset_s,
                        without_reconfiguration: *without,
                    });
                    headers.push(header);
                    warnings.push((
                        design.fault_warnings(&self.info, sc),
                        twin_warnings(design, &self.info, sc),
                    ));
                }
                None => slots.push(None),
            }
        }
        let (free, outs) = closed_loop::run_forked_at_onsets(trunk, &forks, keep_fault_free)?;
        let rows = slots
            .iter()
            .map(|slot| {
                let j = (*slot)?;
                let (with, off) = outs[j].as_ref()?;
                let summary = |o: &LoopOutcome<NX, NU, K, N>, warnings: &Vec<_>| RunSummary {
                    warnings: warnings.clone(),
                    ..Self::summarize(o, headers[j].clone())
                };
                let (w, twin) = &warnings[j];
                Some((summary(with, w), off.as_ref().map(|o| summary(o, twin))))
            })
            .collect();
        Ok((free.map(|o| Self::summarize(&o, trunk_header)), rows))
    }

    fn stepper(
        &self,
        sc: &Scenario,
        design: &FtcDesign,
    ) -> Result<Box<dyn crate::stepper::Stepper>> {
        let (parts, header) = self.designed_loop(sc, design)?;
        Ok(Box::new(crate::stepper::Stepped::new(parts, header)?))
    }

    fn thesis(&self, base: &Scenario) -> Result<Option<ThesisPlan>> {
        let cfg = self.config(base)?;
        self.sys.thesis(&cfg, base)
    }

    fn motion_plan(&self, base: &Scenario) -> Result<Option<MotionPlan>> {
        let cfg = self.config(base)?;
        let Some((about, times)) = self.sys.motion_plan_times(&cfg) else {
            return Ok(None);
        };
        let reference = reference_fn(self.sys.flat_sets(&cfg), self.sys.reference_jets(&cfg)?);
        let values = times
            .iter()
            .map(|&t| {
                let p = reference(t)
                    .with_context(|| format!("the planned motion is infeasible at t = {t} s"))?;
                Ok(p.x.iter().chain(p.u.iter()).copied().collect())
            })
            .collect::<Result<Vec<Vec<f64>>>>()?;
        let info = self.info();
        Ok(Some(MotionPlan {
            id: format!("{}/motion-plan", info.id),
            about,
            names: info
                .states
                .iter()
                .chain(&info.inputs)
                .map(|q| q.name.clone())
                .collect(),
            units: info
                .states
                .iter()
                .chain(&info.inputs)
                .map(|q| q.unit.clone())
                .collect(),
            time_s: times,
            values,
        }))
    }

    fn thesis_fault(&self, sc: &Scenario, target: &str, onset_s: f64) -> Result<FaultSection> {
        let cfg = self.config(sc)?;
        self.sys.thesis_fault(&cfg, sc, target, onset_s)
    }

    fn flatness(&self, sc: &Scenario, settings: &FlatnessSettings) -> Result<FlatnessTable> {
        let cfg = self.config(sc)?;
        let model = self.sys.model(&cfg);
        let region = self.sys.operating_region(&cfg)?;
        let extra = self.sys.candidates(&cfg);
        let refs: Vec<&dyn Candidate<S::Model, NX, NU>> = extra.iter().map(AsRef::as_ref).collect();
        let table = candidate_table(&model, &region, settings, &refs)?;
        let rows = table
            .rows
            .iter()
            .map(|r| {
                let d = r.decisive();
                FlatnessRow {
                    label: r.label.clone(),
                    flat: r.is_flat(),
                    order: r.order,
                    fraction: r.fraction(),
                    singular_samples: d.map_or(0, |d| d.failing.len()),
                    samples: d.map_or(0, |d| d.holding + d.failing.len()),
                }
            })
            .collect();
        Ok(FlatnessTable {
            rows,
            text: table.to_string(),
        })
    }

    fn flat_maps(&self, sc: &Scenario) -> Result<Vec<Box<dyn FlatMaps>>> {
        let cfg = self.config(sc)?;
        Ok(flat_maps::of_sets(
            || self.sys.model(&cfg),
            self.sys.flat_sets(&cfg),
        ))
    }

    fn isolability(&self, sc: &Scenario, combinations: &[Vec<String>]) -> Result<IsolabilityStudy> {
        let cfg = self.config(sc)?;
        let mut cases = Vec::new();
        for sets in combinations {
            let mut s = sc.clone();
            s.ftc.case = None;
            s.ftc.sets = Some(sets.clone());
            let specs = self.specs(&s)?;
            let table = self.structural_table(&cfg, &s, &specs)?;
            let names = s
                .ftc
                .set_names(&self.info.set_names())
                .map_err(|e| anyhow!("{}", e.message))?;
            let disturbances = self.disturbance_report(&cfg, &names, &specs)?;
            cases.push(IsolabilityCase {
                sets: names,
                report: IsolabilityReport::of(&table),
                table,
                disturbances,
            });
        }
        let region = self.sys.operating_region(&cfg)?;
        let hyps = derive_hypotheses(&self.info);
        let sensors: Vec<usize> = hyps
            .iter()
            .filter_map(|h| match h.site {
                FaultSite::Sensor(k) => Some(k),
                FaultSite::Actuator(_) | FaultSite::Plant(_) => None,
            })
            .collect();
        let inputs: Vec<usize> = hyps
            .iter()
            .filter_map(|h| match h.site {
                FaultSite::Actuator(l) => Some(l),
                FaultSite::Sensor(_) | FaultSite::Plant(_) => None,
            })
            .collect();
        let mso =
            StructuralModel::from_model(&self.sys.model(&cfg), &region, 8, 1, &sensors, &inputs)?
                .analyse();
        Ok(IsolabilityStudy { cases, mso })
    }
}

/// The warnings of `sc`'s faults for its twin without reconfiguration (the run with
/// `ftc.reconfiguration = "off"`, which nothing is asked to hide).
fn twin_warnings(
    design: &FtcDesign,
    info: &SystemInfo,
    sc: &Scenario,
) -> Vec<crate::design::capability::FaultWarning> {
    let mut off = sc.clone();
    off.ftc.reconfiguration = flatbed_ftc::ReconfigMethod::Off;
    design.fault_warnings(info, &off)
}
