//! Expanding a campaign file into its runs, in a stable order, with seeds that depend only on the
//! campaign seed and the run index (so a shard anywhere computes the same numbers).
//!
//! Order (last axis fastest): plant block → fidelity → mismatch point (keys in alphabetical
//! order, each key's values in file order) → fault case (fault-free first, then each fault entry
//! in file order × onset × amplitude) → noise replicate.

use super::spec::{Builtin, CampaignFile, NoiseSeeds};
use crate::scenario::{FaultSection, PlantKind, QUADROTOR_TOML, Scenario, THREE_TANK_TOML};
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
}

/// The fault truth of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultTruth {
    /// Faulty signal (`"x1"`, `"u2"`).
    pub target: String,
    /// The thesis' label of the fault (`"Fx1"`): what a correct isolation names.
    pub label: String,
    /// `additive` or `multiplicative`.
    pub kind: flatbed_physics::FaultKind,
    /// Size (signal units, or fraction for multiplicative faults).
    pub amplitude: f64,
    /// Onset, s.
    pub onset_s: f64,
    /// Ramp, s.
    pub ramp_s: f64,
}

/// One run of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Position in the campaign (0-based, stable).
    pub index: usize,
    /// Plant block index.
    pub block: usize,
    /// Fidelity.
    pub fidelity: crate::scenario::Fidelity,
    /// Mismatch values (key, relative deviation), keys sorted.
    pub mismatch: Vec<(String, f64)>,
    /// The injected fault, if any.
    pub fault: Option<FaultSection>,
    /// Noise replicate number within the grid point.
    pub replicate: usize,
    /// Noise seed of the run's scenario.
    pub seed: u64,
}

/// SplitMix64's finaliser of one 64-bit word.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The noise seed of run `index` of a campaign with seed `campaign_seed`.
pub fn run_seed(campaign_seed: u64, index: u64) -> u64 {
    splitmix64(campaign_seed ^ splitmix64(index))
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

/// The mismatch parameters a plant supports (keys of a `mismatch` map).
pub fn mismatch_keys(plant: PlantKind) -> &'static [&'static str] {
    match plant {
        PlantKind::ThreeTank => &["az1", "az2", "az3"],
        PlantKind::Quadrotor => &["mass"],
    }
}

/// Sets one mismatch parameter of a scenario.
pub fn apply_mismatch(sc: &mut Scenario, key: &str, value: f64) -> Result<()> {
    match sc.plant {
        PlantKind::ThreeTank => {
            let tt = sc
                .three_tank
                .as_mut()
                .ok_or_else(|| anyhow!("scenario `{}` has no [three_tank] section", sc.name))?;
            let m = &mut tt.plant_mismatch;
            match key {
                "az1" => m.az1 = value,
                "az2" => m.az2 = value,
                "az3" => m.az3 = value,
                _ => bail!("three-tank has no mismatch parameter `{key}`"),
            }
        }
        PlantKind::Quadrotor => {
            let q = sc
                .quadrotor
                .as_mut()
                .ok_or_else(|| anyhow!("scenario `{}` has no [quadrotor] section", sc.name))?;
            match key {
                "mass" => q.mass_mismatch = value,
                _ => bail!("quadrotor has no mismatch parameter `{key}`"),
            }
        }
    }
    Ok(())
}

impl Campaign {
    /// Reads and expands a campaign file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading campaign {}", path.display()))?;
        Self::from_toml(&text, &path.display().to_string(), Some(path))
    }

    /// Parses and expands campaign text; `origin` names it in errors, `path` anchors relative
    /// scenario paths (the current directory without it).
    pub fn from_toml(text: &str, origin: &str, path: Option<&Path>) -> Result<Self> {
        let file = CampaignFile::from_toml(text, origin)?;
        let dir = path
            .and_then(Path::parent)
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let mut bases = Vec::new();
        let mut hashed: Vec<Vec<u8>> = vec![text.as_bytes().to_vec()];
        for (i, p) in file.plant.iter().enumerate() {
            let (sc, scenario_text) = match (&p.builtin, &p.scenario) {
                (Some(Builtin::ThreeTank), _) => (
                    Scenario::from_toml(THREE_TANK_TOML, "built-in three-tank scenario")?,
                    THREE_TANK_TOML.to_string(),
                ),
                (Some(Builtin::Quadrotor), _) => (
                    Scenario::from_toml(QUADROTOR_TOML, "built-in quadrotor scenario")?,
                    QUADROTOR_TOML.to_string(),
                ),
                (None, Some(rel)) => {
                    let sp = dir.join(rel);
                    let t = std::fs::read_to_string(&sp).with_context(|| {
                        format!(
                            "{origin}: key `plant[{i}].scenario`: reading {}",
                            sp.display()
                        )
                    })?;
                    (Scenario::from_toml(&t, &sp.display().to_string())?, t)
                }
                (None, None) => unreachable!("validated: a plant block names its base"),
            };
            let supported = mismatch_keys(sc.plant);
            for k in p.mismatch.keys() {
                if !supported.contains(&k.get_ref().as_str()) {
                    let (line, col) = super::spec::line_col(text, k.span().start);
                    bail!(
                        "{origin}: line {line}, column {col}: key `plant[{i}].mismatch.{}`: \
                         plant `{}` has no mismatch parameter `{}` (supported: {})",
                        k.get_ref(),
                        serde_json::to_value(sc.plant)
                            .ok()
                            .and_then(|v| v.as_str().map(str::to_string))
                            .unwrap_or_default(),
                        k.get_ref(),
                        supported.join(", ")
                    );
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
        };
        c.runs = c.expand();
        Ok(c)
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
        let axes: Vec<(&String, &Vec<f64>)> = self.file.plant[block]
            .mismatch
            .iter()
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
    pub fn fidelities(&self, block: usize) -> Vec<crate::scenario::Fidelity> {
        let f = &self.file.plant[block].fidelity;
        if f.is_empty() {
            vec![self.bases[block].fidelity]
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
                    for &amplitude in &f.amplitude.0 {
                        cases.push(Some(FaultSection {
                            target: f.target,
                            kind: f.kind,
                            amplitude,
                            onset_s,
                            ramp_s: f.ramp_s,
                        }));
                    }
                }
            }
            for fidelity in self.fidelities(b) {
                for point in self.mismatch_points(b) {
                    for case in &cases {
                        for replicate in 0..p.noise_seeds.len() {
                            let index = runs.len();
                            let seed = match &p.noise_seeds {
                                NoiseSeeds::Count(_) => run_seed(self.file.seed, index as u64),
                                NoiseSeeds::List(v) => v[replicate],
                            };
                            runs.push(RunSpec {
                                index,
                                block: b,
                                fidelity,
                                mismatch: point.clone(),
                                fault: *case,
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

    /// The scenario of one run: the block's base with the run's fidelity, mismatch, fault and
    /// seed.
    pub fn scenario(&self, run: &RunSpec) -> Result<Scenario> {
        let mut sc = self.bases[run.block].clone();
        sc.fidelity = run.fidelity;
        sc.seed = run.seed;
        for (k, v) in &run.mismatch {
            apply_mismatch(&mut sc, k, *v)?;
        }
        sc.faults = run.fault.into_iter().collect();
        sc.name = format!("{}#{}", self.name, run.index);
        Ok(sc)
    }
}

impl FaultTruth {
    /// The truth record of an injected fault.
    pub fn of(f: &FaultSection) -> Self {
        Self {
            target: f.target.label()[1..].to_string(),
            label: f.target.label().to_string(),
            kind: f.kind,
            amplitude: f.amplitude,
            onset_s: f.onset_s,
            ramp_s: f.ramp_s,
        }
    }
}
