//! The typed system description [`FlatSystem`], sized by const generics like the FTC layer, with
//! the defaults for the common case.

use super::plans::ThesisPlan;
use super::reference::{
    PlannedJets, polynomial_jet, polynomial_window, probe_times_over, reference_fn,
    region_around_reference,
};
use super::{FidelityInfo, MismatchKey, PlantTarget, Variation, jets_along_reference};
use crate::closed_loop::StateCheck;
use crate::design::TableKind;
use crate::scenario::{FaultSection, FieldError, KeyRange, Scenario};
use crate::scene::SceneSpec;
use anyhow::{Context, Result, anyhow, bail};
use flatbed_ftc::analysis::{Candidate, Region, UnknownInputs};
use flatbed_ftc::{
    FlatPoint, FlatSet, Jet, LqrController, LqrWeights, Model, Polynomial, StrategyBand,
};
use flatbed_physics::{AnalyticalPlant, FaultKind, Plant, PlantFailure};
use nalgebra::SVector;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Everything that differs between systems, written once per system, in one file.
///
/// The sizes, as const generics (the FTC layer's own):
/// - `NX`: states x, `NU`: inputs u (a flat system has `NU` flat outputs per set);
/// - `K`: entries of a flat output's jet, its value and `K − 1` derivatives (the highest
///   derivative the reverse maps read, plus one: 3 when u needs z̈);
/// - `N`: states of each derivative estimator, `K` integrators and `N − K` low-pass sections
///   (`N = K + 2`: a 2nd-order filter, as every built-in system has);
/// - `NI`: integrators of the LQR controller (states with integral action).
///
/// Only the system's identity, scenario, model, sets, reference, limits and sensor noise must be
/// written; everything else has a default for the common case (one analytical plant from the
/// model, every sensor and input monitored, probe times over the reference's window, calibration
/// at ±10 % of each mismatch parameter, faults sized by [`fault_sizes`](Self::fault_sizes),
/// the LQR from [`lqr_weights`](Self::lqr_weights) at the reference's final point). Key paths
/// (ranges, mismatch keys, calibration variations, errors) are relative to the system's section
/// (`[mass_spring]` for id `mass-spring`).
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
    type Model: Model<NX, NU> + Clone + Send + Sync + 'static;

    /// Id used as `plant = "…"` in scenario files.
    fn id(&self) -> &'static str;
    /// Title, for people. Default: the id.
    fn title(&self) -> &'static str {
        self.id()
    }
    /// The built-in scenario (TOML text).
    fn builtin_scenario(&self) -> &'static str;
    /// The design model with the configuration's (nominal) parameters.
    fn model(&self, cfg: &Self::Config) -> Self::Model;
    /// The documented ranges of the section's numeric keys (relative to the section), checked
    /// before [`check`](Self::check) and listed by `flatbed systems`. Default: none.
    fn value_ranges(&self) -> Vec<KeyRange> {
        Vec::new()
    }
    /// Checks what the types and [`value_ranges`](Self::value_ranges) cannot (bounds that
    /// depend on other values, consistency); key paths relative to the section. Default: nothing
    /// more.
    fn check(&self, _cfg: &Self::Config, _sc: &Scenario) -> Result<(), FieldError> {
        Ok(())
    }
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
    /// Times (s) along the reference where the structural signature table is probed. Default:
    /// 11 times spread over the middle 90 % of the reference polynomials' window
    /// ([`polynomial_window`]); none when the system plans jets (then override it).
    fn probe_times(&self, cfg: &Self::Config) -> Vec<f64> {
        self.reference_polynomials(cfg)
            .map_or_else(|_| Vec::new(), |p| probe_times_over(polynomial_window(&p)))
    }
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
    /// The weights of the default [`controller`](Self::controller), in the section at
    /// `controller`; the scenario's validation checks their sizes (`NX` state, `NI` integrator
    /// and `NU` input weights) and ranges. Default: none.
    fn lqr_weights<'a>(&self, _cfg: &'a Self::Config) -> Option<&'a LqrWeights> {
        None
    }
    /// The states the default [`controller`](Self::controller) integrates. Default: the states
    /// the first set's outputs read, in state order (there must be `NI` of them).
    fn integrated_states(&self, cfg: &Self::Config) -> Result<[usize; NI]> {
        let sets = self.flat_sets(cfg);
        let read = flatbed_ftc::flat::output_reads(sets[0].as_ref(), &[]);
        let states: Vec<usize> = (0..NX).filter(|&k| read.iter().any(|r| r[k])).collect();
        states.try_into().map_err(|s: Vec<usize>| {
            anyhow!(
                "the first set reads states {s:?}, the controller has {NI} integrators: give \
                 `integrated_states`"
            )
        })
    }
    /// The nominal controller (LQR with integral action), sampled at `dt_s`. Default: the LQR
    /// with [`lqr_weights`](Self::lqr_weights) and [`integrated_states`](Self::integrated_states)
    /// about the reference's point at the end of its window (the manoeuvre's final rest).
    fn controller(&self, cfg: &Self::Config, dt_s: f64) -> Result<LqrController<NX, NU, NI>> {
        let Some(weights) = self.lqr_weights(cfg) else {
            bail!(
                "system `{}` gives neither `lqr_weights` nor its own `controller`",
                self.id()
            );
        };
        let (_, t_end) = polynomial_window(&self.reference_polynomials(cfg)?);
        let end = reference_fn(self.flat_sets(cfg), self.reference_jets(cfg)?)(t_end)
            .with_context(|| format!("the reference's final point (t = {t_end} s)"))?;
        let (u_min, u_max) = self.input_limits(cfg);
        Ok(LqrController::design(
            &self.model(cfg),
            &end.x,
            &end.u,
            self.integrated_states(cfg)?,
            weights,
            SVector::from(u_min),
            SVector::from(u_max),
            dt_s,
        )?)
    }
    /// Actuator limits (min, max) in input units.
    fn input_limits(&self, cfg: &Self::Config) -> ([f64; NU], [f64; NU]);
    /// White noise σ of each state's sensor, in state units.
    fn sensor_noise(&self, cfg: &Self::Config) -> [f64; NX];
    /// White noise σ of each measured input, in input units. Default: none.
    fn input_noise(&self, _cfg: &Self::Config) -> [f64; NU] {
        [0.0; NU]
    }
    /// The fidelities, the analytical model first. Default: the analytical one alone.
    fn fidelities(&self) -> Vec<FidelityInfo> {
        vec![FidelityInfo::ANALYTICAL]
    }
    /// The fidelity `reproduce all --fidelity <not analytical>` uses.
    fn high_fidelity(&self) -> Option<&'static str> {
        None
    }
    /// The model the analytical plant simulates: the design model with the configuration's
    /// plant mismatch applied. Default: the design model itself.
    fn plant_model(&self, cfg: &Self::Config) -> Self::Model {
        self.model(cfg)
    }
    /// The largest internal RK4 step of the analytical plant, s. Default: 1 ms.
    fn plant_step_s(&self, _cfg: &Self::Config) -> f64 {
        1e-3
    }
    /// The plant at `fidelity`, starting at the reference's first point, with the configuration's
    /// plant mismatch and the plant-level faults (`(target index, fault)`). Default: the
    /// analytical plant, [`plant_model`](Self::plant_model) integrated by RK4 in steps of at most
    /// [`plant_step_s`](Self::plant_step_s).
    fn plant(
        &self,
        cfg: &Self::Config,
        fidelity: &str,
        start: &FlatPoint<NX, NU>,
        _plant_faults: &[(usize, FaultSection)],
    ) -> Result<Box<dyn Plant<NX, NU>>> {
        if fidelity != FidelityInfo::ANALYTICAL.name {
            bail!("system `{}` has no `{fidelity}` plant", self.id());
        }
        Ok(Box::new(AnalyticalPlant::new(
            self.plant_model(cfg),
            start.x,
            self.plant_step_s(cfg),
        )))
    }
    /// Validity check of the true state (levels in their tanks, no crash, …). Default: every
    /// state finite (else [`PlantFailure::Diverged`] naming it).
    fn state_check(&self, cfg: &Self::Config) -> StateCheck<NX> {
        let names = self.model(cfg).state_names();
        Box::new(move |x: &SVector<f64, NX>, t_s: f64| {
            match x.iter().position(|v| !v.is_finite()) {
                Some(k) => Err(PlantFailure::Diverged {
                    signal: names[k].to_string(),
                    value: x[k],
                    t_s,
                }),
                None => Ok(()),
            }
        })
    }
    /// States whose sensors are monitored (fault hypotheses `Fx1…`), in label order. Default:
    /// every state.
    fn monitored_states(&self) -> Vec<usize> {
        (0..NX).collect()
    }
    /// Inputs whose actuators are monitored (`Fu…`). Default: every input.
    fn monitored_inputs(&self) -> Vec<usize> {
        (0..NU).collect()
    }
    /// Fault targets inside higher-fidelity plants.
    fn plant_targets(&self) -> Vec<PlantTarget> {
        Vec::new()
    }
    /// Mismatch parameters by short name (paths relative to the section). Default: none.
    fn mismatch(&self) -> Vec<MismatchKey> {
        Vec::new()
    }
    /// The calibration protocol's parameter variations (paths relative to the section).
    /// Default: the thesis' protocol (section 2.5.4) on [`mismatch`](Self::mismatch), see
    /// [`Variation::thesis_protocol`].
    fn calibration(&self) -> Vec<Variation> {
        Variation::thesis_protocol(&self.mismatch())
    }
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
    /// How the system is drawn. Default: [`SceneSpec::Columns`], each monitored state as a
    /// column against its reference.
    fn scene(&self, _cfg: &Self::Config) -> SceneSpec {
        SceneSpec::Columns
    }
    /// The one table of fault sizes: the additive step on each state's sensor (state units) and
    /// each input's actuator (input units) that [`thesis_fault`](Self::thesis_fault) injects by
    /// default. Default: none.
    fn fault_sizes(&self, _cfg: &Self::Config) -> Option<([f64; NX], [f64; NU])> {
        None
    }
    /// The fault the thesis injects on `target` at `onset_s` (training runs, experiments).
    /// Default: an additive step of the target's [`fault_sizes`](Self::fault_sizes) entry.
    fn thesis_fault(
        &self,
        cfg: &Self::Config,
        _sc: &Scenario,
        target: &str,
        onset_s: f64,
    ) -> Result<FaultSection> {
        let Some((sensors, actuators)) = self.fault_sizes(cfg) else {
            bail!(
                "system `{}` gives no `fault_sizes` (nor its own `thesis_fault`)",
                self.id()
            );
        };
        let model = self.model(cfg);
        let size = model
            .state_names()
            .iter()
            .zip(sensors)
            .chain(model.input_names().iter().zip(actuators))
            .find_map(|(name, size)| (*name == target).then_some(size))
            .ok_or_else(|| anyhow!("system `{}` has no fault size for `{target}`", self.id()))?;
        Ok(FaultSection::step(
            target,
            FaultKind::Additive,
            size,
            onset_s,
        ))
    }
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
