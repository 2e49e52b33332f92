//! The [`Registry`]: the systems a program knows, as a value handed down to the commands,
//! campaigns, experiments and analyses (never a global list). [`Registry::builtin`] holds the
//! four built-in systems; a user's crate adds its own with [`Registry::with`] and hands the
//! result to [`cli::main_with`](crate::cli::main_with) or the library's drivers.

use super::{DEFAULT_SYSTEM, System, car, ducted_fan, quadrotor, three_tank};
use crate::scenario::{FieldError, Scenario, ScenarioError, SystemCheck};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// The systems a program knows, in the order `flatbed systems` lists them. Cheap to clone
/// (the systems are shared).
#[derive(Clone)]
pub struct Registry {
    systems: Vec<Arc<dyn System>>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.ids()).finish()
    }
}

impl Registry {
    /// The built-in systems: three-tank, quadrotor, car, ducted fan (made once per process).
    pub fn builtin() -> Self {
        Self::builtin_ref().clone()
    }

    /// The built-in registry itself, shared for the process (what [`builtin`](Self::builtin)
    /// clones).
    pub fn builtin_ref() -> &'static Registry {
        static BUILTIN: OnceLock<Registry> = OnceLock::new();
        BUILTIN.get_or_init(|| Self {
            systems: vec![
                Arc::from(three_tank::system()),
                Arc::from(quadrotor::system()),
                Arc::from(car::system()),
                Arc::from(ducted_fan::system()),
            ],
        })
    }

    /// A registry of no system (add some with [`with`](Self::with)).
    pub fn empty() -> Self {
        Self {
            systems: Vec::new(),
        }
    }

    /// This registry with `system` added; a system of the same id is replaced in its place.
    #[must_use]
    pub fn with(mut self, system: impl System + 'static) -> Self {
        let system: Arc<dyn System> = Arc::new(system);
        match self
            .systems
            .iter()
            .position(|s| s.info().id == system.info().id)
        {
            Some(i) => self.systems[i] = system,
            None => self.systems.push(system),
        }
        self
    }

    /// This registry with the typed system `sys` added (as [`with`](Self::with) does), its
    /// description read by [`Typed::new`](super::Typed::new); an error when its built-in scenario
    /// does not load.
    pub fn with_flat<
        S,
        const NX: usize,
        const NU: usize,
        const K: usize,
        const N: usize,
        const NI: usize,
    >(
        self,
        sys: S,
    ) -> anyhow::Result<Self>
    where
        S: super::FlatSystem<NX, NU, K, N, NI>,
    {
        Ok(self.with(super::Typed::new(sys)?))
    }

    /// The system of an id.
    pub fn find(&self, id: &str) -> Option<&dyn System> {
        self.systems
            .iter()
            .find(|s| s.info().id == id)
            .map(AsRef::as_ref)
    }

    /// Every system, in order.
    pub fn iter(&self) -> impl Iterator<Item = &dyn System> {
        self.systems.iter().map(AsRef::as_ref)
    }

    /// The ids, in order.
    pub fn ids(&self) -> Vec<&str> {
        self.systems.iter().map(|s| s.info().id).collect()
    }

    /// The system of an id, or an error naming the known ones.
    pub fn get(&self, id: &str) -> anyhow::Result<&dyn System> {
        self.find(id)
            .ok_or_else(|| anyhow::anyhow!(self.unknown(id)))
    }

    /// The system a scenario is for.
    pub fn system_of(&self, sc: &Scenario) -> Result<&dyn System, ScenarioError> {
        self.find(&sc.plant).ok_or_else(|| ScenarioError {
            file: sc.name.clone(),
            key: Some("plant".into()),
            line: None,
            message: self.unknown(&sc.plant),
        })
    }

    /// Reads, parses and validates a scenario file of one of these systems.
    pub fn load(&self, path: &Path) -> anyhow::Result<Scenario> {
        Scenario::load(path, self)
    }

    /// Parses and validates a scenario of one of these systems from TOML text; `origin` names
    /// the file in errors.
    pub fn parse(&self, text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(text, origin, self)
    }

    /// The scenario `flatbed run` runs without a file: the built-in default system's
    /// (quadrotor) if this registry has it, else the first system's built-in scenario.
    pub fn default_scenario(&self) -> Result<Scenario, ScenarioError> {
        let system = self
            .find(DEFAULT_SYSTEM)
            .or_else(|| self.systems.first().map(AsRef::as_ref))
            .ok_or_else(|| ScenarioError {
                file: "built-in".into(),
                key: None,
                line: None,
                message: "the registry has no system".into(),
            })?;
        super::scenario_of(system)
    }

    fn unknown(&self, id: &str) -> String {
        format!("no system `{id}`; known systems: {}", self.ids().join(", "))
    }
}

impl SystemCheck for Registry {
    fn knows(&self, id: &str) -> Result<(), String> {
        self.find(id).map(|_| ()).ok_or_else(|| self.unknown(id))
    }

    fn validate(&self, sc: &Scenario) -> Result<(), FieldError> {
        match self.find(&sc.plant) {
            Some(s) => s.validate(sc),
            None => Err(FieldError::new("plant", self.unknown(&sc.plant))),
        }
    }
}
