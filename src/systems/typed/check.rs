//! A [`Typed`] system's check of its part of a scenario.

use super::super::check_weights;
use super::super::reference::reference_fn;
use super::super::{FlatSystem, scenario_hypotheses};
use super::Typed;
use crate::record::TargetSite;
use crate::scenario::check_ranges;
use crate::scenario::{FieldError, Scenario, SystemCheck, section_key, typed};
use anyhow::Result;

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
        crate::scenario::with_range_prefix(&section, || {
            check_ranges(&self.sys.value_ranges(), &cfg)?;
            if let Some(w) = self.sys.lqr_weights(&cfg) {
                check_weights(w, [NX, NI, NU])?;
            }
            self.sys.check(&cfg, sc)
        })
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
