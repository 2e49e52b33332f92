//! `run.mcap`, written as the run goes: a [`Recorder`] that turns the header and every tick
//! into Foxglove-readable MCAP messages. Log time = simulation time (ns since the run start);
//! no wall clock, so the same run gives the same bytes.
//!
//! Topics (flat JSON records unless noted; one message per tick where marked *):
//!
//! | topic | schema | fields |
//! |---|---|---|
//! | `/state/true` * | `flatbed.TrueState` | one f64 per state, named as in the header |
//! | `/measurements` * | `flatbed.Measurements` | the sensor readings, same names |
//! | `/state/used` * | `flatbed.UsedState` | the state the controller was given (after reconfiguration) |
//! | `/reference` * | `flatbed.Reference` | flat feedforward state |
//! | `/inputs` * | `flatbed.Inputs` | `cmd_<u>`, `applied_<u>`, `ff_<u>` |
//! | `/residuals` * | `flatbed.Residuals` | `<r>` = r/threshold, `<r>_threshold` = 1 (same scale), `<r>_raw` = r, `<r>_threshold_raw` = threshold (residual units) |
//! | `/decision` * | `flatbed.Decision` | `fired_mask`, `isolated_mask` (bit i = residual i / fault i), `<r>_fired` |
//! | `/reconfiguration` * | `flatbed.Reconfiguration` | `active` |
//! | `/fault_truth` * | `flatbed.FaultTruth` | per injected fault `<target>_target`, `<target>_active`, `<target>_size` |
//! | `/tf` | `foxglove.FrameTransform` (protobuf) | vehicles: `world` → `base_link`, ≤ 100 Hz |
//! | `/scene` | `foxglove.SceneUpdate` (protobuf) | every run: vessels (tanks) or the generic view's columns (one per monitored state, filled to its place in the range seen so far), water columns, reference rings; vehicles (quadrotor, car, ducted fan): reference and actual paths so far, body, event spheres; ≤ 4 Hz and the last tick |
//! | `/log` | `foxglove.Log` (protobuf) | fault injected, detected, isolated, reconfigured, run end |
//! | `/exit_status` | `flatbed.ExitStatus` | the last message |
//!
//! The well-known Foxglove types and their schemas are the Foxglove SDK's (`foxglove` crate).
//!
//! Metadata records: at the start `header` (`json`: the [`RunHeader`], from which
//! `flatbed render` rebuilds the typed records), `scenario` (`toml`: the scenario serialised
//! back to TOML) and `thresholds` (residual name → threshold in the residual's units); at the
//! end `run` (seed, flatbed_version, scenario name, plant, ticks, exit) and `summary` (`json`:
//! summary.json).
//!
//! The file is written as `run.mcap.tmp` and renamed when [`Recorder::finish`] has written
//! the exit status; a recorder dropped before (an error mid-run) removes its temporary file.

use super::mcap_scene::SceneBuilder;
use super::{Recorder, RunHeader, Tick};
use crate::mcap_log::{
    ChannelId, ExitStatus, FlatField, LogLevel, McapLogger, seconds_to_nanos, temp_path_for,
};
use crate::record::summary::{ExitStatus as LoopExit, RunSummary};
use crate::scenario::Scenario;
use anyhow::{Context, Result};
use flatbed_ftc::ReconfigMethod;
use flatbed_physics::FaultProfile;
use foxglove::messages::{FrameTransform, SceneUpdate};
use serde::ser::{Serialize, SerializeMap, Serializer};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Topic of the true state.
pub const TOPIC_STATE_TRUE: &str = "/state/true";
/// Topic of the sensor readings.
pub const TOPIC_MEASUREMENTS: &str = "/measurements";
/// Topic of the state the controller used.
pub const TOPIC_STATE_USED: &str = "/state/used";
/// Topic of the flat reference.
pub const TOPIC_REFERENCE: &str = "/reference";
/// Topic of the inputs (commanded, applied, feedforward).
pub const TOPIC_INPUTS: &str = "/inputs";
/// Topic of the normalised residuals and thresholds.
pub const TOPIC_RESIDUALS: &str = "/residuals";
/// Topic of the detection and isolation decisions.
pub const TOPIC_DECISION: &str = "/decision";
/// Topic of the reconfiguration flag.
pub const TOPIC_RECONFIGURATION: &str = "/reconfiguration";
/// Topic of the injected faults (ground truth).
pub const TOPIC_FAULT_TRUTH: &str = "/fault_truth";
/// Topic of the world → body transforms (vehicles).
pub const TOPIC_TF: &str = "/tf";
/// Topic of the 3D scene.
pub const TOPIC_SCENE: &str = "/scene";
/// Metadata record holding summary.json.
pub const META_SUMMARY: &str = "summary";
/// Metadata record holding the run header (JSON): system, names, units, residuals, hypotheses.
pub const META_HEADER: &str = "header";
/// Metadata record holding the thresholds.
pub const META_THRESHOLDS: &str = "thresholds";
/// Metadata record of the run's facts (seed, version, ticks, exit).
pub const META_RUN: &str = "run";
/// Scene updates per simulated second.
const SCENE_RATE_HZ: f64 = 4.0;
/// Highest rate of `/tf`, Hz.
const TF_RATE_HZ: f64 = 100.0;
/// Highest rate of the path points in a vehicle scene, Hz.
const PATH_RATE_HZ: f64 = 20.0;

/// A value of a flat record.
#[derive(Debug, Clone, PartialEq)]
enum Flat {
    F(f64),
    I(i64),
    B(bool),
    S(String),
}

/// A flat record: field names fixed per channel, values refilled per tick.
struct FlatMsg {
    id: ChannelId,
    keys: Vec<String>,
    vals: Vec<Flat>,
}

impl FlatMsg {
    fn new(log: &mut McapLogger, topic: &str, schema: &str, fields: &[FlatField]) -> Result<Self> {
        Ok(Self {
            id: log.add_flat_record_channel(topic, schema, fields)?,
            keys: fields.iter().map(|f| f.name.clone()).collect(),
            vals: Vec::with_capacity(fields.len()),
        })
    }

    /// Writes the values pushed since the last call.
    fn write(&mut self, log: &mut McapLogger, t_ns: u64) -> Result<()> {
        log.log(self.id, t_ns, &*self)?;
        self.vals.clear();
        Ok(())
    }

    fn floats(&mut self, v: &[f64]) {
        self.vals.extend(v.iter().map(|&x| Flat::F(x)));
    }
}

impl Serialize for FlatMsg {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.keys.len()))?;
        for (k, v) in self.keys.iter().zip(&self.vals) {
            match v {
                Flat::F(x) => m.serialize_entry(k, x)?,
                Flat::I(x) => m.serialize_entry(k, x)?,
                Flat::B(x) => m.serialize_entry(k, x)?,
                Flat::S(x) => m.serialize_entry(k, x)?,
            }
        }
        m.end()
    }
}

/// The `/exit_status` record of a run's exit.
pub fn exit_status_record(exit: &LoopExit, t_end_s: f64) -> ExitStatus {
    ExitStatus {
        status: exit.name().into(),
        success: exit.is_completed(),
        t: exit.t_s().unwrap_or(t_end_s),
        detail: if exit.is_completed() {
            String::new()
        } else {
            exit.to_string()
        },
    }
}

/// Writes `run.mcap` as the run goes (see the module doc).
pub struct McapRecorder {
    path: PathBuf,
    scenario_toml: String,
    reconfiguration: ReconfigMethod,
    live: Option<Live>,
}

/// The open log of a running run.
struct Live {
    log: McapLogger,
    header: RunHeader,
    states: [FlatMsg; 4],
    inputs: FlatMsg,
    residuals: FlatMsg,
    decision: FlatMsg,
    reconfiguration: FlatMsg,
    truth: FlatMsg,
    /// Per injected fault: target and profile.
    faults: Vec<(String, FaultProfile)>,
    onset_logged: Vec<bool>,
    detected: bool,
    prev_isolated: u64,
    prev_reconfigured: bool,
    ticks: usize,
    tf_stride: usize,
    scene_stride: usize,
    /// The scene with its `/scene` and (vehicles) `/tf` channels.
    scene: (SceneBuilder, ChannelId, Option<ChannelId>),
    /// Log time of the last tick, ns, and whether its scene was written.
    last_t_ns: u64,
    last_scene_written: bool,
}

/// Every how many ticks of `dt_s` to publish at most `rate_hz`.
fn stride(dt_s: f64, rate_hz: f64) -> usize {
    let n = (1.0 / (rate_hz * dt_s)).round();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// The name a serde enum serialises to (`"x1"`, `"additive"`, `"flat-estimate"`).
fn json_name<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".into(),
    }
}

impl McapRecorder {
    /// A recorder that will write `path` (through `<path>.tmp`) for a run of `sc`.
    pub fn new(path: &Path, sc: &Scenario) -> Self {
        Self {
            path: path.to_path_buf(),
            scenario_toml: sc.to_toml(),
            reconfiguration: sc.ftc.reconfiguration,
            live: None,
        }
    }

    fn live(&mut self) -> Result<&mut Live> {
        self.live
            .as_mut()
            .with_context(|| format!("{}: written before the run started", self.path.display()))
    }
}

impl Live {
    fn open(path: &Path, scenario_toml: &str, header: &RunHeader) -> Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating directory {}", dir.display()))?;
        }
        let mut log = McapLogger::create(path)?;
        let unit = |s: &super::Signal| s.unit.clone();
        let state_channel = |log: &mut McapLogger, topic, schema, what: &str| {
            let fields: Vec<FlatField> = header
                .states
                .iter()
                .map(|s| FlatField::f64(&s.name, format!("{what} {}, {}", s.name, unit(s))))
                .collect();
            FlatMsg::new(log, topic, schema, &fields)
        };
        let states = [
            state_channel(&mut log, TOPIC_STATE_TRUE, "flatbed.TrueState", "true")?,
            state_channel(
                &mut log,
                TOPIC_MEASUREMENTS,
                "flatbed.Measurements",
                "measured",
            )?,
            state_channel(
                &mut log,
                TOPIC_STATE_USED,
                "flatbed.UsedState",
                "used by the controller (after reconfiguration)",
            )?,
            state_channel(&mut log, TOPIC_REFERENCE, "flatbed.Reference", "reference")?,
        ];
        let mut fields = Vec::new();
        for (prefix, what) in [
            ("cmd_", "commanded"),
            (
                "applied_",
                "applied by the actuator (after limits and faults)",
            ),
            ("ff_", "flat feedforward"),
        ] {
            for u in &header.inputs {
                fields.push(FlatField::f64(
                    format!("{prefix}{}", u.name),
                    format!("{what} {}, {}", u.name, u.unit),
                ));
            }
        }
        let inputs = FlatMsg::new(&mut log, TOPIC_INPUTS, "flatbed.Inputs", &fields)?;

        let names: Vec<&str> = header.residuals.iter().map(|r| r.name.as_str()).collect();
        let mut fields = FlatField::residual_pairs(names.iter().copied());
        for (r, unit) in names.iter().zip(&header.residual_units) {
            fields.push(FlatField::f64(
                format!("{r}_raw"),
                format!("residual {r}, raw, {unit}"),
            ));
        }
        for (r, unit) in names.iter().zip(&header.residual_units) {
            fields.push(FlatField::f64(
                format!("{r}_threshold_raw"),
                format!("detection threshold of {r} in force, {unit}"),
            ));
        }
        let residuals = FlatMsg::new(&mut log, TOPIC_RESIDUALS, "flatbed.Residuals", &fields)?;

        let mut fields = vec![
            FlatField::i64(
                "fired_mask",
                "residuals above threshold now (bit i: residual i)",
            ),
            FlatField::i64(
                "isolated_mask",
                "isolated fault hypotheses (bit i: fault i)",
            ),
        ];
        fields.extend(
            names
                .iter()
                .map(|r| FlatField::bool(format!("{r}_fired"), format!("|{r}| > threshold now"))),
        );
        let decision = FlatMsg::new(&mut log, TOPIC_DECISION, "flatbed.Decision", &fields)?;
        let reconfiguration = FlatMsg::new(
            &mut log,
            TOPIC_RECONFIGURATION,
            "flatbed.Reconfiguration",
            &[FlatField::bool(
                "active",
                "the controller uses the reconfigured (fault-free) state",
            )],
        )?;

        let mut fields = Vec::new();
        let mut faults = Vec::new();
        let mut used_keys: Vec<String> = Vec::new();
        for (i, f) in header.faults.iter().enumerate() {
            let target = f.fault.target.clone();
            let mut key = target.clone();
            if used_keys.contains(&key) {
                key = format!("{target}_{i}");
            }
            used_keys.push(key.clone());
            let kind = f
                .fault
                .kind()
                .map_or_else(|| "stuck-at".to_string(), |k| json_name(&k));
            fields.extend([
                FlatField::string(format!("{key}_target"), "faulty signal (state or input)"),
                FlatField::bool(format!("{key}_active"), "fault present (t ≥ onset)"),
                FlatField::f64(
                    format!("{key}_size"),
                    format!(
                        "{kind} fault size at t (signal units if additive, fraction if \
                         multiplicative)"
                    ),
                ),
            ]);
            faults.push((target, f.fault.profile));
        }
        let truth = FlatMsg::new(&mut log, TOPIC_FAULT_TRUTH, "flatbed.FaultTruth", &fields)?;

        let scene = SceneBuilder::new(header, stride(header.dt_s, PATH_RATE_HZ));
        let tf = if scene.has_body() {
            Some(log.add_encoded_channel::<FrameTransform>(TOPIC_TF)?)
        } else {
            None
        };
        let scene = (
            scene,
            log.add_encoded_channel::<SceneUpdate>(TOPIC_SCENE)?,
            tf,
        );

        log.add_metadata(
            META_HEADER,
            BTreeMap::from([(
                "json".to_string(),
                serde_json::to_string(header).context("serialising the run header")?,
            )]),
        )?;
        log.add_metadata(
            "scenario",
            BTreeMap::from([("toml".to_string(), scenario_toml.to_string())]),
        )?;
        log.add_metadata(
            META_THRESHOLDS,
            header
                .residuals
                .iter()
                .zip(&header.thresholds)
                .map(|(r, v)| (r.name.clone(), v.to_string()))
                .collect(),
        )?;
        Ok(Self {
            log,
            onset_logged: vec![false; faults.len()],
            faults,
            header: header.clone(),
            states,
            inputs,
            residuals,
            decision,
            reconfiguration,
            truth,
            detected: false,
            prev_isolated: 0,
            prev_reconfigured: false,
            ticks: 0,
            tf_stride: stride(header.dt_s, TF_RATE_HZ),
            scene_stride: stride(header.dt_s, SCENE_RATE_HZ),
            scene,
            last_t_ns: 0,
            last_scene_written: false,
        })
    }

    fn tick(&mut self, k: &Tick<'_>, method: ReconfigMethod) -> Result<()> {
        let t = k.t_s;
        let t_ns = seconds_to_nanos(t);
        let log = &mut self.log;
        for (msg, v) in self
            .states
            .iter_mut()
            .zip([k.x_true, k.y, k.x_used, k.x_ref])
        {
            msg.floats(v);
            msg.write(log, t_ns)?;
        }
        for v in [k.u_cmd, k.u_applied, k.u_ff] {
            self.inputs.floats(v);
        }
        self.inputs.write(log, t_ns)?;
        for &n in k.normalised {
            self.residuals.vals.extend([Flat::F(n), Flat::F(1.0)]);
        }
        self.residuals.floats(k.residuals);
        self.residuals.floats(k.thresholds);
        self.residuals.write(log, t_ns)?;
        self.decision
            .vals
            .extend([Flat::I(k.fired as i64), Flat::I(k.isolated as i64)]);
        self.decision
            .vals
            .extend((0..k.residuals.len()).map(|i| Flat::B(k.fired & (1 << i) != 0)));
        self.decision.write(log, t_ns)?;
        self.reconfiguration.vals.push(Flat::B(k.reconfigured));
        self.reconfiguration.write(log, t_ns)?;
        for (target, p) in &self.faults {
            self.truth.vals.extend([
                Flat::S(target.clone()),
                Flat::B(p.active_at(t)),
                Flat::F(p.value_at(t).size().unwrap_or(f64::NAN)),
            ]);
        }
        self.truth.write(log, t_ns)?;

        // Events, in time order.
        for (i, (target, p)) in self.faults.iter().enumerate() {
            if !self.onset_logged[i] && t >= p.onset_s {
                self.onset_logged[i] = true;
                let f = &self.header.faults[i];
                log.log_text(
                    seconds_to_nanos(p.onset_s),
                    LogLevel::Warning,
                    &format!(
                        "fault injected: {} {} ({}) fault on {target}{}",
                        f.fault.profile_name(),
                        f.fault.kind().map_or_else(String::new, |k| json_name(&k)),
                        f.label,
                        f.fault
                            .amplitude()
                            .map_or_else(String::new, |a| format!(", amplitude {a}")),
                    ),
                )?;
            }
        }
        if !self.detected && k.fired != 0 {
            self.detected = true;
            log.log_text(
                t_ns,
                LogLevel::Warning,
                &format!(
                    "fault detected at t = {t:.3} s: {} above threshold",
                    self.header.residual_names(k.fired).join(", ")
                ),
            )?;
        }
        if k.isolated != self.prev_isolated {
            let text = if k.isolated == 0 {
                format!("isolation cleared at t = {t:.3} s")
            } else {
                format!(
                    "fault isolated at t = {t:.3} s: {}",
                    self.header.isolated_label(k.isolated)
                )
            };
            log.log_text(t_ns, LogLevel::Warning, &text)?;
            self.prev_isolated = k.isolated;
        }
        if k.reconfigured != self.prev_reconfigured {
            let text = if k.reconfigured {
                format!("reconfigured at t = {t:.3} s ({})", json_name(&method))
            } else {
                format!("reconfiguration ended at t = {t:.3} s")
            };
            log.log_text(t_ns, LogLevel::Info, &text)?;
            self.prev_reconfigured = k.reconfigured;
        }

        self.last_scene_written = false;
        let (scene, ch, tf) = &mut self.scene;
        scene.observe(k);
        if let (Some(tf), Some(msg)) = (tf, scene.transform(t_ns))
            && self.ticks.is_multiple_of(self.tf_stride)
        {
            log.log_encoded(*tf, t_ns, &msg)?;
        }
        if self.ticks.is_multiple_of(self.scene_stride) {
            log.log_encoded(*ch, t_ns, &scene.update(t_ns))?;
            self.last_scene_written = true;
        }
        self.last_t_ns = t_ns;
        self.ticks += 1;
        Ok(())
    }

    fn finish(mut self, summary: &RunSummary, scenario: &str) -> Result<PathBuf> {
        let log = &mut self.log;
        let (scene, ch, _) = &self.scene;
        if self.ticks > 0 && !self.last_scene_written {
            log.log_encoded(*ch, self.last_t_ns, &scene.update(self.last_t_ns))?;
        }
        let exit = exit_status_record(&summary.exit, summary.t_end_s);
        if exit.success {
            let t_ns = seconds_to_nanos(exit.t).max(log.last_log_time_ns());
            log.log_text(
                t_ns,
                LogLevel::Info,
                &format!("run completed at t = {:.3} s", exit.t),
            )?;
        }
        log.add_metadata(
            META_RUN,
            BTreeMap::from([
                ("scenario".to_string(), scenario.to_string()),
                ("seed".to_string(), self.header.seed.to_string()),
                (
                    "flatbed_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
                ("plant".to_string(), self.header.system.clone()),
                ("duration_s".to_string(), self.header.duration_s.to_string()),
                ("dt_s".to_string(), self.header.dt_s.to_string()),
                ("ticks".to_string(), self.ticks.to_string()),
                ("exit".to_string(), exit.status.clone()),
            ]),
        )?;
        log.add_metadata(
            META_SUMMARY,
            BTreeMap::from([(
                "json".to_string(),
                serde_json::to_string(summary).context("serialising the run summary")?,
            )]),
        )?;
        Ok(self.log.finish_with_status(&exit)?)
    }
}

impl Recorder for McapRecorder {
    fn start(&mut self, header: &RunHeader) -> Result<()> {
        self.live = Some(Live::open(&self.path, &self.scenario_toml, header)?);
        Ok(())
    }

    fn tick(&mut self, tick: &Tick<'_>) -> Result<()> {
        let method = self.reconfiguration;
        self.live()?.tick(tick, method)
    }

    fn finish(&mut self, summary: &RunSummary) -> Result<()> {
        let live = self
            .live
            .take()
            .with_context(|| format!("{}: finished before it started", self.path.display()))?;
        live.finish(summary, &summary.scenario)?;
        Ok(())
    }
}

impl Drop for McapRecorder {
    /// A recorder dropped before [`finish`](Recorder::finish) (an error mid-run) removes its
    /// temporary file, so no partial log is left behind.
    fn drop(&mut self) {
        if let Some(live) = self.live.take() {
            drop(live);
            let _ = std::fs::remove_file(temp_path_for(&self.path));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strides_publish_at_most_the_rate_and_never_zero() {
        assert_eq!(stride(0.01, 4.0), 25);
        assert_eq!(stride(0.01, 100.0), 1);
        assert_eq!(
            stride(0.5, 100.0),
            1,
            "slower ticks than the rate: every tick"
        );
        assert_eq!(
            stride(0.0, 4.0),
            1,
            "a zero sample time does not divide by zero"
        );
    }
}
