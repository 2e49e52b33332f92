//! The typed system description ([`FlatSystem`], sized by const generics like the FTC layer) and
//! the generic machinery every system shares ([`Typed`]): scenario validation, the FTC design
//! (residuals, structural or learned signature table, the threshold protocol), the closed loop
//! with its records, and the run summary.

use super::flat_maps::{self, FlatMaps};
use super::plans::{MotionPlan, ThesisPlan};
use super::{
    FidelityInfo, FlatnessRow, FlatnessTable, IsolabilityCase, IsolabilityStudy, MismatchKey,
    PlantTarget, SetInfo, System, SystemInfo, Variation, derive_hypotheses, derive_residuals,
    hypothesis_target, scenario_hypotheses,
};
use crate::closed_loop::{self, LoopOutcome, LoopParts, Reference, StateCheck};
use crate::design::calibration::{self, DecisionDesign, FaultFreeRun, ResidualColumns};
use crate::design::stability::ReconfigurationCheck;
use crate::design::{DesignOptions, FtcDesign, IsolationProfiles, TableKind};
use crate::record::quality::References;
use crate::record::summary::RunSummary;
use crate::record::{InjectedFault, NoRecorder, Recorder, RunHeader, Signal, TargetSite};
use crate::scenario::{
    FaultSection, FieldError, KeyRange, Scenario, SystemCheck, section_key, typed,
};
use crate::scene::SceneSpec;
use crate::toml_path::KeyPath;
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::analysis::{
    Candidate, DisturbanceProblem, FlatnessSettings, IsolabilityReport, Region, StructuralModel,
    UnknownInputs, candidate_table,
};
use flatbed_ftc::decision::DecisionParams;
use flatbed_ftc::{
    FaultSite, FlatPoint, FlatSet, FtcLayer, Jet, LqrController, Measured, Model, Polynomial,
    ReconfigMethod, ResidualSpec, SignatureTable, StrategyBand, ThresholdSet, signed_log_evidence,
};
use flatbed_physics::{ActuatorChain, Plant, SensorChain};
use nalgebra::SVector;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Everything that differs between systems, for a system with `NX` states, `NU` inputs, jets of
/// `K` entries per flat output, derivative estimators with `N` states (`N − K` low-pass sections)
/// and `NI` integrators in the controller. Written once per system, in one file.
pub trait FlatSystem<
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>: Send + Sync + 'static
{
    /// The system's section of a scenario file (`[three_tank]`), typed.
    type Config: Serialize + DeserializeOwned + Clone + Send + Sync;
    /// The analytical model (names, units and f(x, u)).
    type Model: Model<NX, NU> + Send + Sync + 'static;

    /// Id used as `plant = "…"` in scenario files.
    fn id(&self) -> &'static str;
    /// Title, for people.
    fn title(&self) -> &'static str;
    /// The built-in scenario (TOML text).
    fn builtin_scenario(&self) -> &'static str;
    /// The design model with the configuration's (nominal) parameters.
    fn model(&self, cfg: &Self::Config) -> Self::Model;
    /// Checks values the types cannot (ranges, consistency); key paths relative to the section.
    fn check(&self, cfg: &Self::Config, sc: &Scenario) -> Result<(), FieldError>;
    /// Every flat-output set, in order; the first one plans the reference.
    fn flat_sets(&self, cfg: &Self::Config) -> Vec<Box<dyn FlatSet<NX, NU, K>>>;
    /// The reference: one polynomial per flat output of the first set. Implement this or
    /// [`reference_jets`](Self::reference_jets); the default says the system plans jets.
    fn reference_polynomials(&self, _cfg: &Self::Config) -> Result<[Polynomial; NU]> {
        bail!(
            "system `{}` plans its reference as jets, not one polynomial per output",
            self.id()
        )
    }
    /// The reference as planned jets of the first set's outputs over time (value and K − 1
    /// derivatives at t, s), for planners that are not one polynomial per output (the car's
    /// circle–quintic–circle path). Default: the jets of
    /// [`reference_polynomials`](Self::reference_polynomials).
    fn reference_jets(&self, cfg: &Self::Config) -> Result<PlannedJets<NU, K>> {
        let polys = self.reference_polynomials(cfg)?;
        Ok(Box::new(move |t| polynomial_jet(&polys, t)))
    }
    /// Times (s) along the reference where the structural signature table is probed.
    fn probe_times(&self, cfg: &Self::Config) -> Vec<f64>;
    /// Probe jets of every set at the probe times: the reference's jets for the first set, and
    /// for the others jets of their outputs along the reference states, by central differences
    /// in time ([`jets_along_reference`]). Override for exact jets.
    fn probe_jets(&self, cfg: &Self::Config) -> Result<Vec<Vec<Jet<NU, K>>>> {
        let sets = self.flat_sets(cfg);
        let planned = self.reference_jets(cfg)?;
        let times = self.probe_times(cfg);
        let mut jets = vec![times.iter().map(|&t| planned(t)).collect()];
        let reference = reference_fn::<NX, NU, K>(self.flat_sets(cfg), planned);
        for set in sets.iter().skip(1) {
            jets.push(jets_along_reference(
                set.as_ref(),
                &reference,
                &times,
                1e-2,
            )?);
        }
        Ok(jets)
    }
    /// The nominal controller (LQR with integral action), sampled at `dt_s`.
    fn controller(&self, cfg: &Self::Config, dt_s: f64) -> Result<LqrController<NX, NU, NI>>;
    /// Actuator limits (min, max) in input units.
    fn input_limits(&self, cfg: &Self::Config) -> ([f64; NU], [f64; NU]);
    /// White noise σ of each state's sensor, in state units.
    fn sensor_noise(&self, cfg: &Self::Config) -> [f64; NX];
    /// White noise σ of each measured input, in input units.
    fn input_noise(&self, cfg: &Self::Config) -> [f64; NU];
    /// The fidelities, the analytical model first.
    fn fidelities(&self) -> Vec<FidelityInfo>;
    /// The fidelity `reproduce all --fidelity <not analytical>` uses.
    fn high_fidelity(&self) -> Option<&'static str> {
        None
    }
    /// The plant at `fidelity`, starting at the reference's first point, with the configuration's
    /// plant mismatch and the plant-level faults (`(target index, fault)`).
    fn plant(
        &self,
        cfg: &Self::Config,
        fidelity: &str,
        start: &FlatPoint<NX, NU>,
        plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<NX, NU>>>;
    /// Validity check of the true state (levels in their tanks, no crash, …).
    fn state_check(&self, cfg: &Self::Config) -> StateCheck<NX>;
    /// States whose sensors are monitored (fault hypotheses `Fx1…`), in label order.
    fn monitored_states(&self) -> Vec<usize>;
    /// Inputs whose actuators are monitored (`Fu…`).
    fn monitored_inputs(&self) -> Vec<usize>;
    /// Fault targets inside higher-fidelity plants.
    fn plant_targets(&self) -> Vec<PlantTarget> {
        Vec::new()
    }
    /// Mismatch parameters by short name.
    fn mismatch(&self) -> Vec<MismatchKey>;
    /// The calibration protocol's parameter variations.
    fn calibration(&self) -> Vec<Variation>;
    /// How the signature table is obtained. Default: structural.
    fn table_kind(&self) -> TableKind {
        TableKind::Structural
    }
    /// Strategy bands of sensor faults (thesis Table 3.2). Default: none.
    fn strategy_bands(&self, _cfg: &Self::Config) -> Vec<StrategyBand> {
        Vec::new()
    }
    /// The positions states (for the position error RMS), if any.
    fn position_states(&self) -> Vec<usize> {
        Vec::new()
    }
    /// How the system is drawn.
    fn scene(&self, cfg: &Self::Config) -> SceneSpec;
    /// The fault the thesis injects on `target` at `onset_s` (training runs, experiments).
    fn thesis_fault(
        &self,
        cfg: &Self::Config,
        sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection>;
    /// The faults a training run of the learned signature table injects for the hypothesis of
    /// `target` at `onset_s`. Default: the thesis' fault ([`thesis_fault`](Self::thesis_fault)).
    /// A system overrides it for a plant target the design model has no signal for, with the
    /// target's equivalent effect on the model's signals (e.g. a rotor's loss as steps on the
    /// thrust and the angular accelerations).
    fn training_faults(
        &self,
        cfg: &Self::Config,
        sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<Vec<FaultSection>> {
        Ok(vec![self.thesis_fault(cfg, sc, target, onset_s)?])
    }
    /// Fault onset of training runs when the scenario has no fault, s.
    fn training_onset_s(&self) -> f64 {
        50.0
    }
    /// The thesis' experiments. Default: none.
    fn thesis(&self, _cfg: &Self::Config, _base: &Scenario) -> Result<Option<ThesisPlan>> {
        Ok(None)
    }
    /// The planned motion `reproduce` shows (thesis Figs. 1.3/1.4 for the car): a description
    /// and the sample times, s, at which the reference's states and inputs are tabulated.
    /// Default: none.
    fn motion_plan_times(&self, _cfg: &Self::Config) -> Option<(String, Vec<f64>)> {
        None
    }
    /// Where the flatness test samples states, inputs and input derivatives. Default: the box
    /// around the reference's states and inputs ([`region_around_reference`]).
    fn operating_region(&self, cfg: &Self::Config) -> Result<Region<NX, NU>> {
        region_around_reference(self, cfg)
    }
    /// Candidate flat outputs the flatness search tries after every subset of NU states (the
    /// system's own sets whose outputs are not plain states). Default: none.
    fn candidates(&self, _cfg: &Self::Config) -> Vec<Box<dyn Candidate<Self::Model, NX, NU>>> {
        Vec::new()
    }
    /// The plant's disturbance channels (unknown inputs: how each enters ẋ) and the sensors the
    /// system could add, for `flatbed isolability`. Default: none declared.
    fn unknown_inputs(&self, _cfg: &Self::Config) -> Option<Box<dyn UnknownInputs<NX, NU>>> {
        None
    }
    /// The flat-output sets with reverse maps solved numerically from f and h (Newton, warm
    /// started; `ftc.reverse_map = "numeric"`), named like [`flat_sets`](Self::flat_sets).
    /// Default: not available.
    fn numeric_sets(&self, _cfg: &Self::Config) -> Result<Vec<Box<dyn FlatSet<NX, NU, K>>>> {
        bail!("system `{}` has no numeric reverse maps", self.id())
    }
}

/// The default operating region of a system: the box around the reference's states and inputs
/// from just before to just after its probe times, widened by 10 % of each range (at least 1e-3
/// in the quantity's unit), with input derivatives bounded by twice the reference's largest
/// input rate (at least 1e-3).
pub fn region_around_reference<
    S,
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>(
    sys: &S,
    cfg: &S::Config,
) -> Result<Region<NX, NU>>
where
    S: FlatSystem<NX, NU, K, N, NI> + ?Sized,
{
    let times = sys.probe_times(cfg);
    let (t0, t1) = times
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if !(t0.is_finite() && t1.is_finite()) {
        bail!("system `{}` gives no probe times", sys.id());
    }
    let reference = reference_fn(sys.flat_sets(cfg), sys.reference_jets(cfg)?);
    let n = 200;
    let step = (t1 - t0) / f64::from(n);
    let mut x_min = [f64::INFINITY; NX];
    let mut x_max = [f64::NEG_INFINITY; NX];
    let mut u_min = [f64::INFINITY; NU];
    let mut u_max = [f64::NEG_INFINITY; NU];
    let mut rate = [0.0f64; NU];
    let mut last: Option<SVector<f64, NU>> = None;
    for i in 0..=n {
        let t = t0 + step * f64::from(i);
        let p = reference(t).map_err(|e| anyhow!("reference infeasible at t = {t} s: {e}"))?;
        for k in 0..NX {
            x_min[k] = x_min[k].min(p.x[k]);
            x_max[k] = x_max[k].max(p.x[k]);
        }
        for l in 0..NU {
            u_min[l] = u_min[l].min(p.u[l]);
            u_max[l] = u_max[l].max(p.u[l]);
            if let Some(prev) = last
                && step > 0.0
            {
                rate[l] = rate[l].max(((p.u[l] - prev[l]) / step).abs());
            }
        }
        last = Some(p.u);
    }
    let widen = |lo: &mut f64, hi: &mut f64| {
        let m = (0.1 * (*hi - *lo)).max(1e-3);
        *lo -= m;
        *hi += m;
    };
    for k in 0..NX {
        widen(&mut x_min[k], &mut x_max[k]);
    }
    for l in 0..NU {
        widen(&mut u_min[l], &mut u_max[l]);
    }
    Ok(Region {
        x_min,
        x_max,
        u_min,
        u_max,
        u_rate_max: rate.map(|r| (2.0 * r).max(1e-3)),
    })
}

/// A boxed, type-erased system.
pub type SystemBox = Box<dyn System>;

/// Planned jets of a set's outputs as a function of time t (s): column c holds the c-th time
/// derivative.
pub type PlannedJets<const NU: usize, const K: usize> =
    Box<dyn Fn(f64) -> Jet<NU, K> + Send + Sync>;

/// The jet of the outputs planned by `polys` at time `t` (s): column c holds the c-th derivative.
pub fn polynomial_jet<const NU: usize, const K: usize>(
    polys: &[Polynomial; NU],
    t: f64,
) -> Jet<NU, K> {
    Jet::<NU, K>::from_fn(|r, c| polys[r].eval(t, c))
}

/// The reference as a function of time: the first set's reverse map along the planned jets.
pub fn reference_fn<const NX: usize, const NU: usize, const K: usize>(
    sets: Vec<Box<dyn FlatSet<NX, NU, K>>>,
    planned: PlannedJets<NU, K>,
) -> Reference<NX, NU> {
    let mut sets = sets;
    let first = sets.swap_remove(0);
    Box::new(move |t| first.reverse(&planned(t)))
}

/// Jets of `set`'s outputs along the reference at `times`: value h(x_ref(t)) and time
/// derivatives up to order K − 1 (at most 4) by central differences with step `h` (s).
pub fn jets_along_reference<const NX: usize, const NU: usize, const K: usize>(
    set: &dyn FlatSet<NX, NU, K>,
    reference: &Reference<NX, NU>,
    times: &[f64],
    h: f64,
) -> Result<Vec<Jet<NU, K>>> {
    if K > 5 {
        bail!(
            "jets along the reference need derivatives up to order 4, asked for {}",
            K - 1
        );
    }
    let z = |t: f64| -> Result<SVector<f64, NU>> {
        let p = reference(t).map_err(|e| anyhow!("reference infeasible at t = {t} s: {e}"))?;
        Ok(set.output(&p.x))
    };
    times
        .iter()
        .map(|&t| {
            let s: Vec<SVector<f64, NU>> = (-2..=2)
                .map(|i| z(t + f64::from(i) * h))
                .collect::<Result<_>>()?;
            let d = [
                s[2],
                (s[3] - s[1]) / (2.0 * h),
                (s[3] - s[2] * 2.0 + s[1]) / (h * h),
                (s[4] - s[3] * 2.0 + s[1] * 2.0 - s[0]) / (2.0 * h.powi(3)),
                (s[4] - s[3] * 4.0 + s[2] * 6.0 - s[1] * 4.0 + s[0]) / h.powi(4),
            ];
            Ok(Jet::<NU, K>::from_fn(|r, c| d[c][r]))
        })
        .collect()
}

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
    /// Wraps a system; its description is read once, with its built-in scenario's parameters.
    pub fn new(sys: S) -> Result<Self> {
        let text = sys.builtin_scenario();
        let table: toml::Table = toml::from_str(text)
            .with_context(|| format!("the built-in scenario of `{}`", sys.id()))?;
        let section = table
            .get(&section_key(sys.id()))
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
            mismatch: sys.mismatch(),
            calibration: sys.calibration(),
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
            .map_err(|e| anyhow!("{}: {e}", sc.name))?;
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
            .map_err(|e| anyhow!("{}: {e}", sc.name))?;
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
            let path = KeyPath::parse(m.path)
                .ok_or_else(|| anyhow!("mismatch key `{}` has a bad path", m.name))?;
            if path.get(&s.to_table()).is_some() {
                s = s.with_value(self, &path, toml::Value::Float(0.0))?;
            }
        }
        Ok(s)
    }

    /// The structural signature table of a scenario's sets, probed along its reference.
    fn structural_table(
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
    fn disturbance_report(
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
        let all = self.sys.flat_sets(cfg);
        let planned = self.sys.reference_jets(cfg)?;
        let first: Vec<Jet<NU, K>> = times.iter().map(|&t| planned(t)).collect();
        let reference = reference_fn::<NX, NU, K>(self.sys.flat_sets(cfg), planned);
        let mut sets: Vec<&dyn FlatSet<NX, NU, K>> = Vec::new();
        let mut jets = Vec::new();
        for (i, set) in all.iter().enumerate() {
            if !names.iter().any(|n| n == set.name()) {
                continue;
            }
            sets.push(set.as_ref());
            jets.push(if i == 0 {
                first.clone()
            } else {
                jets_along_reference(set.as_ref(), &reference, &times, 1e-2)?
            });
        }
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
            .map_err(|e| anyhow!("{}: {e}", sc.name))?;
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
            isolated: out.ftc.table().label(out.ftc.isolated()),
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
            header,
        }
    }
}

impl<S, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    SystemCheck for Typed<S, NX, NU, K, N, NI>
where
    S: FlatSystem<NX, NU, K, N, NI>,
{
    fn knows(&self, id: &str) -> Result<(), String> {
        if id == self.info.id {
            Ok(())
        } else {
            Err(format!(
                "this scenario is for `{id}`, expected `{}`",
                self.info.id
            ))
        }
    }

    /// The section typed and checked by the system (its ranges and cross-field rules), the
    /// fidelity, the fault targets and the sets; then what the run would build first, so that
    /// its failures name a key before anything runs: the reference (`<section>.trajectory`),
    /// the controller (`<section>.controller`), the derivative estimator (`ftc.estimator`) and
    /// the decision rule (`ftc.decision`).
    fn validate(&self, sc: &Scenario) -> Result<(), FieldError> {
        let section = section_key(self.info.id);
        let cfg: S::Config =
            typed(toml::Value::Table(sc.system.clone())).map_err(|e| e.under(&section))?;
        crate::scenario::with_range_prefix(&section, || self.sys.check(&cfg, sc))
            .map_err(|e| e.under(&section))?;
        if !self.info.has_fidelity(sc.fidelity.as_str()) {
            let names: Vec<&str> = self.info.fidelities.iter().map(|f| f.name).collect();
            return Err(FieldError::new(
                "fidelity",
                format!(
                    "`{}` is not a plant of system `{}`; it has {}",
                    sc.fidelity,
                    self.info.id,
                    names.join(", ")
                ),
            ));
        }
        for (i, f) in sc.faults.iter().enumerate() {
            let (site, _) = self
                .info
                .target(&f.target, sc.fidelity.as_str())
                .map_err(|m| FieldError::new(&format!("faults[{i}].target"), m))?;
            if let TargetSite::Plant(p) = site {
                let t = &self.info.plant_targets[p];
                let (lo, hi) = t.amplitude;
                let step = matches!(f.profile.shape, flatbed_physics::FaultShape::Step { .. });
                let amplitude = f.amplitude().unwrap_or(f64::NAN);
                if !step || f.kind() != Some(t.kind) || !(lo..=hi).contains(&amplitude) {
                    return Err(FieldError::new(
                        &format!("faults[{i}]"),
                        format!(
                            "`{}` takes {} steps with amplitude in [{lo}, {hi}] ({}); got a {} \
                             {} fault of amplitude {amplitude}",
                            t.name,
                            t.kind,
                            t.about,
                            f.profile_name(),
                            f.kind()
                                .map_or_else(|| "stuck-at".to_string(), |k| k.to_string())
                        ),
                    ));
                }
            }
        }
        sc.ftc.set_names(&self.info.set_names())?;
        scenario_hypotheses(&self.info, &sc.ftc.extra_hypotheses)
            .map_err(|m| FieldError::new("ftc.extra_hypotheses", m))?;
        let at = |key: &str, e: String| FieldError::new(&format!("{section}.{key}"), e);
        let planned = self
            .sys
            .reference_jets(&cfg)
            .map_err(|e| at("trajectory", format!("{e:#}")))?;
        reference_fn::<NX, NU, K>(self.sys.flat_sets(&cfg), planned)(0.0).map_err(|e| {
            at(
                "trajectory",
                format!("the reference's initial point is infeasible: {e}"),
            )
        })?;
        self.sys
            .controller(&cfg, sc.dt_s)
            .map_err(|e| at("controller", format!("designing the LQR: {e:#}")))?;
        flatbed_ftc::DerivativeEstimator::<K, N>::new(sc.ftc.estimator, sc.dt_s)
            .map_err(|e| FieldError::new("ftc.estimator", e.to_string()))?;
        flatbed_ftc::Detector::new(
            &flatbed_ftc::DecisionParams::untuned(&sc.ftc.decision),
            sc.dt_s,
        )
        .map_err(|e| FieldError::new("ftc.decision", e.to_string()))?;
        Ok(())
    }
}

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
            let _ = super::scenario_of(self);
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
        let summary = Self::summarize(&out, header);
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
        let summary = Self::summarize_against(&out.run, header, references);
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
        let off = off.map(|o| Self::summarize(&o, header.clone()));
        Ok((Self::summarize(&with, header), off))
    }

    fn run_forked_at_onsets(
        &self,
        fault_free: &Scenario,
        keep_fault_free: bool,
        faulty: &[(Scenario, bool)],
        design: &FtcDesign,
    ) -> Result<super::ForkedSummaries> {
        if !fault_free.faults.is_empty() {
            bail!("{}: the run to fork from has faults", fault_free.name);
        }
        let (trunk, trunk_header) = self.designed_loop(fault_free, design)?;
        let mut forks = Vec::new();
        let mut headers = Vec::new();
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
                let summary =
                    |o: &LoopOutcome<NX, NU, K, N>| Self::summarize(o, headers[j].clone());
                Some((summary(with), off.as_ref().map(summary)))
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
                    .map_err(|e| anyhow!("the planned motion is infeasible at t = {t} s: {e}"))?;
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

impl<S, const NX: usize, const NU: usize, const K: usize, const N: usize, const NI: usize>
    Typed<S, NX, NU, K, N, NI>
where
    S: FlatSystem<NX, NU, K, N, NI>,
{
    /// [`System::design`], before its error is located.
    fn make_design(&self, sc: &Scenario, options: &DesignOptions) -> Result<FtcDesign> {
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

    fn finish_design(
        &self,
        sc: &Scenario,
        nominal: &Scenario,
        specs: Vec<ResidualSpec>,
        structural: SignatureTable,
        // The decision stage: thresholds, and a statistical rule's tuned parameters.
        (thresholds, decision): (ThresholdSet, Option<DecisionDesign>),
        options: &DesignOptions,
    ) -> Result<FtcDesign> {
        let learn = || {
            let onset = sc
                .first_fault_onset_s()
                .unwrap_or_else(|| self.sys.training_onset_s());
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
        Ok(FtcDesign {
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
            reconfiguration_check: Some(check),
        })
    }
}
