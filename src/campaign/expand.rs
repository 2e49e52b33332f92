//! Expanding a campaign file into its runs, in a stable order, with seeds that depend only on the
//! campaign seed, the plant block, the grid point and the replicate (so a shard anywhere
//! computes the same numbers). The fault case and the fidelity do not enter: the runs of one
//! point and replicate share their noise (common random numbers), so faults, fidelities, rules
//! and methods are compared on the same noise, and faulty runs can be forked from the
//! fault-free one at their onsets. (Before this, the seed came from the run index: rows of
//! earlier versions differ in their noise draws.)
//!
//! Order (last axis fastest): plant block → fidelity → mismatch point (keys in alphabetical
//! order, each key's values in file order) → fault case (fault-free first, then each fault entry
//! in file order × onset × amplitude) → noise replicate.

use super::spec::{CampaignFile, NoiseSeeds};
use crate::scenario::{FaultSection, Fidelity, Scenario};
use crate::systems::{Registry, System};
use crate::toml_path::KeyPath;
use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A loaded campaign: the file, its base scenarios and its identity.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The parsed file.
    pub file: CampaignFile,
    /// Campaign name (the file's `name`, else its stem).
    pub name: String,
    /// Where the file was read from (for relative paths; `None` for in-memory text).
    pub path: Option<PathBuf>,
    /// One base scenario per plant block.
    pub bases: Vec<Scenario>,
    /// FNV-1a 64 hash (hex) of the campaign text and every base scenario's text: journals and
    /// shards of different campaigns never mix.
    pub hash: String,
    /// Every run, by index.
    pub runs: Vec<RunSpec>,
    /// The systems the campaign was read with (its blocks' systems are among them).
    pub registry: Registry,
}

/// The fault truth of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultTruth {
    /// Faulty signal (`"x1"`, `"u2"`, `"rotor1"`).
    pub target: String,
    /// The thesis' label of the fault (`"Fx1"`): what a correct isolation names.
    pub label: String,
    /// Time profile (`step`, `ramp`, `drift`, `stuck-at`, `intermittent`).
    #[serde(default = "step_name")]
    pub profile: String,
    /// `additive` or `multiplicative` (none for stuck-at).
    pub kind: Option<flatbed_physics::FaultKind>,
    /// Size (signal units, or fraction for multiplicative faults; a drift's cap).
    pub amplitude: Option<f64>,
    /// Onset, s.
    pub onset_s: f64,
    /// Ramp, s.
    pub ramp_s: f64,
}

fn step_name() -> String {
    "step".into()
}

/// One run of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Position in the campaign (0-based, stable).
    pub index: usize,
    /// Plant block index.
    pub block: usize,
    /// Fidelity.
    pub fidelity: Fidelity,
    /// Grid values: mismatch parameters by short name (relative deviations) and swept key
    /// paths (values), in axis order (mismatch keys sorted, then sweep keys sorted).
    pub mismatch: Vec<(String, f64)>,
    /// The injected fault, if any.
    pub fault: Option<FaultSection>,
    /// Noise replicate number within the grid point.
    pub replicate: usize,
    /// Noise seed of the run's scenario.
    pub seed: u64,
}

pub use crate::seeds::splitmix64;

/// The noise seed of the runs of replicate `replicate` at grid point `point` (its position in
/// [`Campaign::mismatch_points`]) of plant block `block`, in a campaign with seed
/// `campaign_seed`: the same for every fault case and fidelity of that point.
pub fn noise_seed(campaign_seed: u64, block: u64, point: u64, replicate: u64) -> u64 {
    splitmix64(campaign_seed ^ splitmix64(block ^ splitmix64(point ^ splitmix64(replicate))))
}

/// FNV-1a 64 of some byte strings (each followed by a separator byte).
pub fn fnv1a64<'a>(parts: impl IntoIterator<Item = &'a [u8]>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325_u64;
    for p in parts {
        for b in p.iter().chain(&[0xff]) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Sets one grid value of a scenario: a mismatch parameter of its system by short name, or a
/// numeric value at a key path (validated again).
pub fn apply_point(system: &dyn System, sc: &Scenario, key: &str, value: f64) -> Result<Scenario> {
    let path = match system.info().mismatch_key(key) {
        Some(m) => m.path.as_str(),
        None => key,
    };
    let kp = KeyPath::parse(path).ok_or_else(|| anyhow!("`{key}` is not a key path"))?;
    let v = match kp.get(&sc.to_table()) {
        Some(toml::Value::Integer(_)) if value.fract() == 0.0 && value.abs() < 9e15 => {
            toml::Value::Integer(value as i64)
        }
        Some(toml::Value::Float(_) | toml::Value::Integer(_)) => toml::Value::Float(value),
        Some(other) => bail!(
            "`{key}` holds a {} in the base scenario, not a number",
            other.type_str()
        ),
        None if system.info().mismatch_key(key).is_some() => toml::Value::Float(value),
        None => bail!(
            "`{key}` is not a value of the base scenario `{}` (give the full key path, e.g. \
             `{}.…`, of a key the scenario writes or that has a default you want to override)",
            sc.name,
            crate::scenario::section_key(&sc.plant)
        ),
    };
    Ok(sc.with_value(system, &kp, v)?)
}

/// The fidelities a block runs (its axis, or its base scenario's).
fn c_fidelities(p: &super::spec::PlantGrid, base: &Scenario) -> Vec<Fidelity> {
    if p.fidelity.is_empty() {
        vec![base.fidelity.clone()]
    } else {
        p.fidelity.clone()
    }
}

impl Campaign {
    /// Reads and expands a campaign file whose blocks' systems are in `registry`.
    pub fn load(path: &Path, registry: &Registry) -> Result<Self> {
        let text = crate::limits::read_text(path, crate::limits::MAX_INPUT_BYTES)
            .with_context(|| format!("reading campaign {}", path.display()))?;
        Self::from_toml(&text, &path.display().to_string(), Some(path), registry)
    }

    /// Parses and expands campaign text; `origin` names it in errors, `path` anchors relative
    /// scenario paths (the current directory without it); the blocks' systems are looked up in
    /// `registry`.
    pub fn from_toml(
        text: &str,
        origin: &str,
        path: Option<&Path>,
        registry: &Registry,
    ) -> Result<Self> {
        let file = CampaignFile::from_toml(text, origin)?;
        let dir = path
            .and_then(Path::parent)
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let mut bases = Vec::new();
        let mut hashed: Vec<Vec<u8>> = vec![text.as_bytes().to_vec()];
        for (i, p) in file.plant.iter().enumerate() {
            let (sc, scenario_text) = match (&p.builtin, &p.scenario) {
                (Some(id), _) => {
                    let system = registry.find(id).ok_or_else(|| {
                        anyhow!(
                            "{origin}: key `plant[{i}].builtin`: no system `{id}`; known: {}",
                            registry.ids().join(", ")
                        )
                    })?;
                    (
                        crate::systems::scenario_of(system)?,
                        system.builtin_scenario().to_string(),
                    )
                }
                (None, Some(rel)) => {
                    let sp = dir.join(rel);
                    let t = crate::limits::read_text(&sp, crate::limits::MAX_INPUT_BYTES)
                        .with_context(|| format!("{origin}: key `plant[{i}].scenario`"))?;
                    (registry.parse(&t, &sp.display().to_string())?, t)
                }
                (None, None) => bail!("{origin}: `plant[{i}]` names no base scenario"),
            };
            let sc = p.apply_set(sc, i, origin, text, registry)?;
            let system = registry.system_of(&sc)?;
            let supported: Vec<&str> = system.info().mismatch.iter().map(|m| m.name).collect();
            for k in p.mismatch.keys() {
                if !supported.contains(&k.get_ref().as_str()) {
                    let (line, col) = super::spec::line_col(text, k.span().start);
                    bail!(
                        "{origin}: line {line}, column {col}: key `plant[{i}].mismatch.{}`: \
                         system `{}` has no mismatch parameter `{}` (supported: {}; sweep any \
                         value by key path under `sweep`)",
                        k.get_ref(),
                        sc.plant,
                        k.get_ref(),
                        supported.join(", ")
                    );
                }
            }
            for k in p.sweep.keys() {
                if let Err(e) = apply_point(system, &sc, k.get_ref(), 0.0).and_then(|_| {
                    KeyPath::parse(k.get_ref())
                        .and_then(|kp| kp.get(&sc.to_table()).cloned())
                        .filter(|v| v.is_float() || v.is_integer())
                        .map(|_| ())
                        .ok_or_else(|| anyhow!("not a number in the base scenario"))
                }) {
                    let (line, col) = super::spec::line_col(text, k.span().start);
                    bail!(
                        "{origin}: line {line}, column {col}: key `plant[{i}].sweep.\"{}\"`: {e:#}",
                        k.get_ref()
                    );
                }
            }
            let at = |key: String| {
                let line = KeyPath::parse(&key)
                    .and_then(|k| crate::toml_path::line_of(text, &k))
                    .map_or_else(String::new, |l| format!("line {l}: "));
                format!("{origin}: {line}key `{key}`")
            };
            for f in &p.fidelity {
                if !system.info().has_fidelity(f.as_str()) {
                    let names: Vec<&str> =
                        system.info().fidelities.iter().map(|f| f.name).collect();
                    bail!(
                        "{}: system `{}` has no `{f}` plant (it has {})",
                        at(format!("plant[{i}].fidelity")),
                        sc.plant,
                        names.join(", ")
                    );
                }
            }
            for (j, f) in p.faults.iter().enumerate() {
                for fid in &c_fidelities(p, &sc) {
                    if let Err(m) = system.info().target(&f.target, fid.as_str()) {
                        bail!("{}: {m}", at(format!("plant[{i}].faults[{j}].target")));
                    }
                }
            }
            hashed.push(scenario_text.into_bytes());
            bases.push(sc);
        }
        let hash = format!("{:016x}", fnv1a64(hashed.iter().map(Vec::as_slice)));
        let name = file.name.clone().unwrap_or_else(|| {
            path.and_then(Path::file_stem)
                .map_or_else(|| "campaign".into(), |s| s.to_string_lossy().into_owned())
        });
        let mut c = Self {
            file,
            name,
            path: path.map(Path::to_path_buf),
            bases,
            hash,
            runs: Vec::new(),
            registry: registry.clone(),
        };
        let total = c.planned_runs();
        crate::limits::within(&crate::limits::RUNS, total as f64, "split the campaign")
            .map_err(|m| anyhow!("{origin}: the grid {m}"))?;
        c.runs = c.expand();
        c.check_runs(text, origin)?;
        Ok(c)
    }

    /// How many runs the grid expands to (saturating), computed without expanding it.
    fn planned_runs(&self) -> u64 {
        let mut total = 0u64;
        for (b, p) in self.file.plant.iter().enumerate() {
            let points = p
                .mismatch
                .values()
                .chain(p.sweep.values())
                .fold(1u64, |n, v| n.saturating_mul(v.len() as u64));
            let cases = p.faults.iter().fold(u64::from(p.fault_free), |n, f| {
                n.saturating_add(
                    (f.onset_s.0.len() as u64).saturating_mul(f.amplitudes().len() as u64),
                )
            });
            total = total.saturating_add(
                (self.fidelities(b).len() as u64)
                    .saturating_mul(points)
                    .saturating_mul(cases)
                    .saturating_mul(p.noise_seeds.len() as u64),
            );
        }
        total
    }

    /// The directory relative paths in the campaign file are resolved against.
    pub fn dir(&self) -> PathBuf {
        self.path
            .as_deref()
            .and_then(Path::parent)
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    }

    /// Every mismatch point of a block: the cartesian product of its axes (sorted keys, last key
    /// fastest); one empty point when the block has no axes.
    pub fn mismatch_points(&self, block: usize) -> Vec<Vec<(String, f64)>> {
        let p = &self.file.plant[block];
        let axes: Vec<(&String, &Vec<f64>)> = p
            .mismatch
            .iter()
            .chain(&p.sweep)
            .map(|(k, v)| (k.get_ref(), v))
            .collect();
        let mut points = vec![Vec::new()];
        for (k, vals) in axes {
            points = points
                .into_iter()
                .flat_map(|p: Vec<(String, f64)>| {
                    vals.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((k.clone(), *v));
                        q
                    })
                })
                .collect();
        }
        points
    }

    /// The fidelity axis of a block (the base scenario's fidelity when the file gives none).
    pub fn fidelities(&self, block: usize) -> Vec<Fidelity> {
        let f = &self.file.plant[block].fidelity;
        if f.is_empty() {
            vec![self.bases[block].fidelity.clone()]
        } else {
            f.clone()
        }
    }

    fn expand(&self) -> Vec<RunSpec> {
        let mut runs = Vec::new();
        for (b, p) in self.file.plant.iter().enumerate() {
            let mut cases: Vec<Option<FaultSection>> = Vec::new();
            if p.fault_free {
                cases.push(None);
            }
            for f in &p.faults {
                for &onset_s in &f.onset_s.0 {
                    for amplitude in f.amplitudes() {
                        // Checked when the file was read: every axis value makes a fault.
                        if let Ok(fault) = f.fault(onset_s, amplitude) {
                            cases.push(Some(fault));
                        }
                    }
                }
            }
            for fidelity in self.fidelities(b) {
                for (j, point) in self.mismatch_points(b).into_iter().enumerate() {
                    for case in &cases {
                        for replicate in 0..p.noise_seeds.len() {
                            let index = runs.len();
                            let seed = match &p.noise_seeds {
                                NoiseSeeds::Count(_) => {
                                    noise_seed(self.file.seed, b as u64, j as u64, replicate as u64)
                                }
                                NoiseSeeds::List(v) => v[replicate],
                            };
                            runs.push(RunSpec {
                                index,
                                block: b,
                                fidelity: fidelity.clone(),
                                mismatch: point.clone(),
                                fault: case.clone(),
                                replicate,
                                seed,
                            });
                        }
                    }
                }
            }
        }
        runs
    }

    /// The scenario of one run: the block's base with the run's fidelity, grid values, fault
    /// and seed, validated.
    pub fn scenario(&self, run: &RunSpec) -> Result<Scenario> {
        let base = &self.bases[run.block];
        let system = self.registry.system_of(base)?;
        let mut sc = base.clone();
        for (k, v) in &run.mismatch {
            sc = apply_point(system, &sc, k, *v)?;
        }
        sc.fidelity = run.fidelity.clone();
        sc.seed = run.seed;
        sc.faults = run.fault.iter().cloned().collect();
        sc.name = format!("{}#{}", self.name, run.index);
        system.validate(&sc).map_err(|e| {
            anyhow!(
                "run {} (`{}`): {}",
                run.index,
                sc.name,
                e.locate(&sc.name, None)
            )
        })?;
        Ok(sc)
    }

    /// Builds every run's scenario once (without running it), so that a grid point or fault
    /// the system does not accept is an error before the first run starts.
    pub fn validate_runs(&self) -> Result<()> {
        self.check_runs("", "the campaign")
    }

    /// [`validate_runs`](Self::validate_runs), naming the campaign file's key (and its line in
    /// `text`) that made a run invalid: a grid value, a fault axis, the fidelity axis, or the
    /// block.
    fn check_runs(&self, text: &str, origin: &str) -> Result<()> {
        let mut seen = std::collections::HashSet::new();
        for run in &self.runs {
            // Runs that differ only in their seed or replicate validate alike.
            let key = format!(
                "{}|{}|{:?}|{:?}",
                run.block, run.fidelity, run.mismatch, run.fault
            );
            if seen.insert(key)
                && let Err(e) = self.scenario(run)
            {
                let (key, span) = self.blame(run);
                let line = match span {
                    Some(span) => Some(super::spec::line_col(text, span.start).0),
                    None => KeyPath::parse(&key).and_then(|k| crate::toml_path::line_of(text, &k)),
                }
                .filter(|_| !text.is_empty())
                .map_or_else(String::new, |l| format!("line {l}: "));
                bail!(
                    "{origin}: {line}key `{key}`: run {} is invalid: {e:#}",
                    run.index
                );
            }
        }
        Ok(())
    }

    /// The campaign key a run's invalid scenario comes from (with the span of a grid key in
    /// the file): the first grid value that cannot be applied to the base alone, else its fault
    /// axis, else its fidelity axis, else its block.
    fn blame(&self, run: &RunSpec) -> (String, Option<std::ops::Range<usize>>) {
        let block = format!("plant[{}]", run.block);
        let p = &self.file.plant[run.block];
        let base = &self.bases[run.block];
        let Ok(system) = self.registry.system_of(base) else {
            return (block, None);
        };
        for (k, v) in &run.mismatch {
            let mut alone = base.clone();
            alone.fidelity = run.fidelity.clone();
            let bad = apply_point(system, &alone, k, *v)
                .and_then(|s| system.validate(&s).map_err(|e| anyhow!("{}", e.message)))
                .is_err();
            if bad {
                let span = |axes: &std::collections::BTreeMap<toml::Spanned<String>, Vec<f64>>| {
                    axes.keys()
                        .find(|s| s.get_ref() == k)
                        .map(toml::Spanned::span)
                };
                return if system.info().mismatch_key(k).is_some() {
                    (format!("{block}.mismatch.{k}"), span(&p.mismatch))
                } else {
                    (format!("{block}.sweep.\"{k}\""), span(&p.sweep))
                };
            }
        }
        if let Some(f) = &run.fault {
            let axis = p.faults.iter().position(|a| {
                a.target == f.target
                    && a.onset_s.0.contains(&f.onset_s())
                    && a.amplitudes().contains(&f.amplitude())
            });
            if let Some(j) = axis {
                return (format!("{block}.faults[{j}]"), None);
            }
        }
        if !p.fidelity.is_empty() {
            return (format!("{block}.fidelity"), None);
        }
        (block, None)
    }
}

impl FaultTruth {
    /// The truth record of a fault injected into a scenario of `system` at `fidelity`.
    pub fn of(system: &dyn System, f: &FaultSection, fidelity: &Fidelity) -> Self {
        let label = system
            .info()
            .target(&f.target, fidelity.as_str())
            .map_or_else(|_| "?".to_string(), |t| t.1);
        Self {
            target: f.target.clone(),
            label,
            profile: f.profile_name().to_string(),
            kind: f.kind(),
            amplitude: f.amplitude(),
            onset_s: f.onset_s(),
            ramp_s: match f.profile.shape {
                flatbed_physics::FaultShape::Ramp { ramp_s, .. } => ramp_s,
                _ => 0.0,
            },
        }
    }
}
