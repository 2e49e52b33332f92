//! The FTC design of a [`Typed`] system: the structural signature table probed along the
//! reference, the learned (empirical) table from training runs, and the design assembled from
//! them and the calibrated thresholds.

use super::super::reference::{jets_along_reference, reference_fn};
use super::super::{FlatSystem, System, derive_hypotheses, hypothesis_target, scenario_hypotheses};
use super::Typed;
use crate::design::calibration::{self, DecisionDesign, FaultFreeRun, ResidualColumns};
use crate::design::capability::{Capabilities, CapabilityInputs};
use crate::design::stability::ReconfigurationCheck;
use crate::design::{DesignOptions, FtcDesign, TableKind};
use crate::record::NoRecorder;
use crate::scenario::{FaultSection, Scenario};
use anyhow::{Result, anyhow};
use flatbed_ftc::analysis::DisturbanceProblem;
use flatbed_ftc::decision::DecisionParams;
use flatbed_ftc::{
    FaultSite, FlatSet, Jet, ReconfigMethod, ResidualSpec, SignatureTable, ThresholdSet,
    signed_log_evidence,
};

/// Evidence profiles learned from training runs: per hypothesis and residual, at the sign of
/// the training fault and, for a rule that reads profiles, at the other sign (see
/// `Typed::empirical_table`).
#[derive(Debug)]
struct LearnedProfiles {
    profiles: Vec<Vec<f64>>,
    opposite: Option<Vec<Vec<f64>>>,
}

/// What every training run of a design shares (see `Typed::empirical_table`).
struct Training<'a> {
    nominal: &'a Scenario,
    thresholds: &'a ThresholdSet,
    decision: Option<&'a [DecisionParams]>,
    structural: &'a SignatureTable,
    seeds: u64,
}

impl<S, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    Typed<S, NX, NU, K, N, NI>
where
    S: FlatSystem<NX, NU, K, N, NI>,
{
    /// The structural signature table of a scenario's sets, probed along its reference.
    pub(super) fn structural_table(
        &self,
        cfg: &S::Config,
        sc: &Scenario,
        specs: &[ResidualSpec],
    ) -> Result<SignatureTable> {
        let all = self.sys.flat_sets(cfg);
        let names = sc
            .ftc
            .set_names(&self.info.set_names())
            .map_err(|e| anyhow!("{}: {e}", sc.name))?;
        let jets_all = self.sys.probe_jets(cfg)?;
        let mut sets: Vec<&dyn FlatSet<NX, NU, K>> = Vec::new();
        let mut jets = Vec::new();
        for (s, j) in all.iter().zip(jets_all) {
            if names.iter().any(|n| n == s.name()) {
                sets.push(s.as_ref());
                jets.push(j);
            }
        }
        let hyps = scenario_hypotheses(&self.info, &sc.ftc.extra_hypotheses)
            .map_err(|m| anyhow!("{}: key `ftc.extra_hypotheses`: {m}", sc.name))?;
        SignatureTable::structural(&sets, specs, &hyps, &jets)
            .map_err(|e| anyhow!("probing the flat maps along the reference: {e}"))
    }

    /// Each monitored fault against each declared disturbance with the sets `names` and their
    /// residuals `specs`, at the operating points: the reference at the probe times and at the
    /// training fault onset ([`FlatSystem::training_onset_s`], where the thesis' faults start).
    pub(super) fn disturbance_report(
        &self,
        cfg: &S::Config,
        names: &[String],
        specs: &[ResidualSpec],
    ) -> Result<Option<flatbed_ftc::DisturbanceReport>> {
        let Some(inputs) = self.sys.unknown_inputs(cfg) else {
            return Ok(None);
        };
        let mut times = self.sys.probe_times(cfg);
        times.push(self.sys.training_onset_s());
        let (all, jets) = self.jets_at(cfg, names, &times)?;
        let sets: Vec<&dyn FlatSet<NX, NU, K>> = all.iter().map(AsRef::as_ref).collect();
        let suffixes: Vec<String> = names
            .iter()
            .map(|n| {
                if self.info.sets.len() > 1 {
                    format!("_{n}")
                } else {
                    String::new()
                }
            })
            .collect();
        let model = self.sys.model(cfg);
        let faults = derive_hypotheses(&self.info);
        let problem = DisturbanceProblem {
            model: &model,
            sets: &sets,
            residuals: specs,
            faults: &faults,
            inputs: inputs.as_ref(),
            jets: &jets,
            suffixes: &suffixes,
        };
        Ok(Some(problem.analyse().map_err(|e| {
            anyhow!("the disturbance analysis along the reference: {e}")
        })?))
    }

    /// The sets `names`, in the system's order, and their jets at `times` (s) along the
    /// reference: the reference's own for the first set of the system, by central differences
    /// in time along the reference states for the others.
    #[allow(clippy::type_complexity)]
    fn jets_at(
        &self,
        cfg: &S::Config,
        names: &[String],
        times: &[f64],
    ) -> Result<(Vec<Box<dyn FlatSet<NX, NU, K>>>, Vec<Vec<Jet<NU, K>>>)> {
        let planned = self.sys.reference_jets(cfg)?;
        let first: Vec<Jet<NU, K>> = times.iter().map(|&t| planned(t)).collect();
        let reference = reference_fn::<NX, NU, K>(self.sys.flat_sets(cfg), planned);
        let mut sets = Vec::new();
        let mut jets = Vec::new();
        for (i, set) in self.sys.flat_sets(cfg).into_iter().enumerate() {
            if !names.iter().any(|n| n == set.name()) {
                continue;
            }
            jets.push(if i == 0 {
                first.clone()
            } else {
                jets_along_reference(set.as_ref(), &reference, times, 1e-2)?
            });
            sets.push(set);
        }
        Ok((sets, jets))
    }

    /// The design's capability table ([`Capabilities`]): the table's hypotheses against the
    /// residuals' sensitivities at the probe times and at `onset_s` (s), the thresholds and the
    /// stability check.
    fn capabilities(
        &self,
        nominal: &Scenario,
        onset_s: f64,
        d: &FtcDesign,
        check: &ReconfigurationCheck,
    ) -> Result<Capabilities> {
        let cfg = self.config(nominal)?;
        let mut times = self.sys.probe_times(&cfg);
        times.push(onset_s);
        let (all, jets) = self.jets_at(&cfg, &d.sets, &times)?;
        let sets: Vec<&dyn FlatSet<NX, NU, K>> = all.iter().map(AsRef::as_ref).collect();
        let sensitivities =
            flatbed_ftc::analysis::sensitivities(&sets, &d.residual_specs, &d.table.faults, &jets)
                .map_err(|e| anyhow!("the residuals' sensitivities along the reference: {e}"))?;
        Ok(Capabilities::of(&CapabilityInputs {
            info: &self.info,
            sets: &d.sets,
            table: &d.table,
            thresholds: &d.thresholds,
            fixed_rule: nominal.ftc.decision.is_fixed(),
            sensitivities: &sensitivities,
            operating_points_t_s: &times,
            check,
        }))
    }

    /// The empirical table: each hypothesis' training fault ([`FlatSystem::training_faults`];
    /// the thesis' fault of a sensor or actuator) injected in training runs (seeds
    /// `base + 2000 + i`) with reconfiguration off and the design's decision rule in force
    /// (`decision`: tuned parameters of a statistical rule; `None`: the thresholds); a cell is
    /// `1`/`0` when the residual fired in all/none of the runs, `·` otherwise. Beside it the
    /// evidence profiles of those runs and, when the scenario's isolation rule reads profiles,
    /// for sensor and actuator hypotheses of runs with the training fault at the other sign
    /// (same seeds; a plant fault's opposite row is its own profile).
    fn empirical_table(
        &self,
        nominal: &Scenario,
        onset_s: f64,
        thresholds: &ThresholdSet,
        decision: Option<&[DecisionParams]>,
        structural: &SignatureTable,
        seeds: u64,
    ) -> Result<(SignatureTable, LearnedProfiles)> {
        let cfg = self.config(nominal)?;
        let hyps = structural.faults.clone();
        let mut fired = Vec::new();
        // The runs at the other sign only serve the rules that read profiles.
        let mut learned = LearnedProfiles {
            profiles: Vec::new(),
            opposite: nominal.ftc.isolation_rule.uses_profiles().then(Vec::new),
        };
        let training = Training {
            nominal,
            thresholds,
            decision,
            structural,
            seeds,
        };
        for h in &hyps {
            let target = hypothesis_target(&self.info, h);
            let faults = self.sys.training_faults(&cfg, nominal, &target, onset_s)?;
            let (row, profile) = self.training_runs(&training, &faults)?;
            if let Some(opposite) = &mut learned.opposite {
                opposite.push(match h.site {
                    FaultSite::Plant(_) => profile.clone(),
                    FaultSite::Sensor(_) | FaultSite::Actuator(_) => {
                        let other: Vec<FaultSection> =
                            faults.iter().map(FaultSection::opposite).collect();
                        self.training_runs(&training, &other)?.1
                    }
                });
            }
            fired.push(row);
            learned.profiles.push(profile);
        }
        let table = SignatureTable::empirical(hyps, thresholds.residuals.clone(), &fired, 0.0);
        Ok((table, learned))
    }

    /// The training runs of `faults` (see [`empirical_table`](Self::empirical_table)): per
    /// residual, the fraction of runs in which it fired after the onset, and the mean signed
    /// ln-evidence between detection and isolation.
    fn training_runs(
        &self,
        t: &Training<'_>,
        faults: &[FaultSection],
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let n = t.thresholds.values.len();
        let (mut row, mut profile) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..t.seeds {
            let mut s = t.nominal.clone();
            s.seed = t.nominal.seed.wrapping_add(2000 + i);
            s.ftc.reconfiguration = ReconfigMethod::Off;
            s.faults = faults.to_vec();
            let out = self
                .simulate(
                    &s,
                    Some(&t.thresholds.values),
                    t.decision,
                    t.structural,
                    None,
                    &mut NoRecorder,
                )?
                .0;
            for (v, p) in profile
                .iter_mut()
                .zip(out.ftc.signed_peaks_since_detection())
            {
                *v += signed_log_evidence(*p) / t.seeds as f64;
            }
            for (r, v) in row.iter_mut().enumerate() {
                if out.fired_after_onset & (1 << r) != 0 {
                    *v += 1.0 / t.seeds as f64;
                }
            }
        }
        Ok((row, profile))
    }
}

impl<S, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    Typed<S, NX, NU, K, N, NI>
where
    S: FlatSystem<NX, NU, K, N, NI>,
{
    /// [`System::design`], before its error is located.
    pub(super) fn make_design(&self, sc: &Scenario, options: &DesignOptions) -> Result<FtcDesign> {
        let nominal = self.nominal(sc)?;
        let cfg = self.config(&nominal)?;
        let specs = self.specs(&nominal)?;
        let structural = self.structural_table(&cfg, &nominal, &specs)?;
        let names: Vec<String> = specs.iter().map(|s| s.name.clone()).collect();
        let calibrated = calibration::calibrate(&self.info, self, &nominal, options, names, |s| {
            let mut columns = ResidualColumns::default();
            let out = self
                .simulate(s, None, None, &structural, None, &mut columns)?
                .0;
            Ok(FaultFreeRun {
                exit: out.exit,
                peak_raw: out.peak_raw,
                columns: columns.columns,
            })
        })?;
        let mut d = self.finish_design(
            sc,
            &nominal,
            specs,
            structural,
            (calibrated.thresholds, calibrated.decision),
            options,
        )?;
        d.calibration = Some(calibrated.report);
        Ok(d)
    }

    pub(super) fn finish_design(
        &self,
        sc: &Scenario,
        nominal: &Scenario,
        specs: Vec<ResidualSpec>,
        structural: SignatureTable,
        // The decision stage: thresholds, and a statistical rule's tuned parameters.
        (thresholds, decision): (ThresholdSet, Option<DecisionDesign>),
        options: &DesignOptions,
    ) -> Result<FtcDesign> {
        let onset = sc
            .first_fault_onset_s()
            .unwrap_or_else(|| self.sys.training_onset_s());
        let learn = || {
            let params = decision.as_ref().map(|d| d.params.as_slice());
            self.empirical_table(
                nominal,
                onset,
                &thresholds,
                params,
                &structural,
                options.training_seeds,
            )
        };
        // A structural table keeps its cells; a rule that reads profiles still needs them.
        let (table, learned) = match self.info.table {
            TableKind::Structural if sc.ftc.isolation_rule.uses_profiles() => {
                let (_, learned) = learn()?;
                (structural, Some(learned))
            }
            TableKind::Structural => (structural, None),
            TableKind::Empirical => {
                let (table, learned) = learn()?;
                (table, Some(learned))
            }
        };
        let (profiles, opposite_profiles) =
            learned.map_or((None, None), |l| (Some(l.profiles), l.opposite));
        let check = self.reconfiguration_check(sc)?;
        let mut d = FtcDesign {
            system: self.info.id.to_string(),
            sets: sc
                .ftc
                .set_names(&self.info.set_names())
                .map_err(|e| anyhow!("{}: {e}", sc.name))?,
            residual_specs: specs,
            thresholds,
            table,
            table_kind: self.info.table,
            profiles,
            opposite_profiles,
            decision,
            calibration: None,
            reconfiguration_check: None,
            capabilities: None,
        };
        d.capabilities = Some(self.capabilities(nominal, onset, &d, &check)?);
        d.reconfiguration_check = Some(check);
        Ok(d)
    }
}
