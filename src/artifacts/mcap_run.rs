//! `run.mcap`: a finished run's recorded series, events and metadata as a Foxglove-readable
//! MCAP file. Log time = simulation time (ns since the run start); no wall clock.
//!
//! Topics (flat JSON records unless noted; one message per tick where marked *):
//!
//! | topic | schema | fields |
//! |---|---|---|
//! | `/state/true` * | `flatbed.TrueState` | one f64 per state (`x1` …, or `x`, `y`, `z`, `psi` …) |
//! | `/measurements` * | `flatbed.Measurements` | the sensor readings, same names |
//! | `/state/used` * | `flatbed.UsedState` | the state the controller was given (after reconfiguration) |
//! | `/reference` * | `flatbed.Reference` | flat feedforward state |
//! | `/inputs` * | `flatbed.Inputs` | `cmd_<u>`, `applied_<u>`, `ff_<u>` |
//! | `/residuals` * | `flatbed.Residuals` | `<r>` = r/threshold, `<r>_threshold` = 1 (same scale), `<r>_raw` = r |
//! | `/decision` * | `flatbed.Decision` | `fired_mask`, `isolated_mask` (bit i = residual i / fault i), `<r>_fired` |
//! | `/reconfiguration` * | `flatbed.Reconfiguration` | `active` |
//! | `/fault_truth` * | `flatbed.FaultTruth` | per injected fault `<target>_target`, `<target>_active`, `<target>_size` |
//! | `/tf` | `foxglove.FrameTransform` | quadrotor only: `world` → `base_link`, ≤ 100 Hz |
//! | `/scene` | `foxglove.SceneUpdate` | tanks: vessels, water columns, reference rings; quadrotor: reference and actual paths, vehicle, event spheres; 4 Hz |
//! | `/log` | `foxglove.Log` | fault injected, detected, isolated, reconfigured, run end |
//! | `/exit_status` | `flatbed.ExitStatus` | the last message |
//!
//! Metadata records: `run` (seed, flatbed_version, scenario name, plant, ticks, …),
//! `scenario` (`toml`: the scenario serialised back to TOML), `thresholds`
//! (residual name → threshold in the residual's units), `summary` (`json`: summary.json).

use super::{PlantView, RunData};
use crate::mcap_log::foxglove::{
    Color, CubePrimitive, CylinderPrimitive, Duration, KeyValuePair, LinePrimitive, LineType,
    Point3, Pose, Quaternion, SceneEntity, SceneEntityDeletion, SceneEntityDeletionType,
    SceneUpdate, SpherePrimitive, TextPrimitive, Vector3,
};
use crate::mcap_log::foxglove::{FrameTransform, Time};
use crate::mcap_log::{ChannelId, ExitStatus, FlatField, LogLevel, McapLogger, seconds_to_nanos};
use crate::scenario::Scenario;
use crate::summary::ExitStatus as LoopExit;
use anyhow::{Context, Result};
use flatbed_ftc::ThresholdSet;
use flatbed_physics::FaultProfile;
use flatbed_render::glam::DQuat;
use flatbed_render::{TankGeometry, TankId};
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
/// Topic of the world → body transforms (quadrotor).
pub const TOPIC_TF: &str = "/tf";
/// Topic of the 3D scene.
pub const TOPIC_SCENE: &str = "/scene";
/// Metadata record holding summary.json.
pub const META_SUMMARY: &str = "summary";
/// Metadata record holding the run header (JSON): system, names, units, residuals, hypotheses.
pub const META_HEADER: &str = "header";
/// Metadata record holding the thresholds.
pub const META_THRESHOLDS: &str = "thresholds";
/// Scene updates per simulated second.
const SCENE_RATE_HZ: f64 = 4.0;
/// Highest rate of `/tf`, Hz.
const TF_RATE_HZ: f64 = 100.0;
/// Highest rate of the path points in the quadrotor scene, Hz.
const PATH_RATE_HZ: f64 = 20.0;

/// A value of a flat record.
#[derive(Debug, Clone, PartialEq)]
enum Flat {
    F(f64),
    I(i64),
    B(bool),
    S(String),
}

/// A flat record: field names fixed per channel, values refilled per tick (no allocation
/// once warmed up, except strings).
struct FlatMsg {
    keys: Vec<String>,
    vals: Vec<Flat>,
}

impl FlatMsg {
    fn new(fields: &[FlatField]) -> Self {
        Self {
            keys: fields.iter().map(|f| f.name.clone()).collect(),
            vals: Vec::with_capacity(fields.len()),
        }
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

/// A flat channel fed from columns of the series.
struct ColumnChannel {
    id: ChannelId,
    msg: FlatMsg,
    cols: Vec<usize>,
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

fn col(data: &RunData, name: &str) -> Result<usize> {
    data.series
        .column_index(name)
        .with_context(|| format!("the recorded series has no column `{name}`"))
}

/// Writes `run.mcap` at `path` (through `<path>.tmp` and a rename) from a finished run.
/// Returns the final path.
pub fn write_run_mcap(
    path: &Path,
    data: &RunData,
    sc: &Scenario,
    thresholds: &ThresholdSet,
    exit: &ExitStatus,
) -> Result<PathBuf> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating directory {}", dir.display()))?;
    }
    let plant = data.plant()?;
    let mut log = McapLogger::create(path)?;
    let states = data.states();
    let inputs = data.inputs();
    let residuals = data.residuals();

    // ---- per-tick flat channels ------------------------------------------------------
    let mut channels: Vec<ColumnChannel> = Vec::new();
    for (topic, schema, prefix, what) in [
        (TOPIC_STATE_TRUE, "flatbed.TrueState", "true_", "true"),
        (
            TOPIC_MEASUREMENTS,
            "flatbed.Measurements",
            "meas_",
            "measured",
        ),
        (
            TOPIC_STATE_USED,
            "flatbed.UsedState",
            "used_",
            "used by the controller (after reconfiguration)",
        ),
        (TOPIC_REFERENCE, "flatbed.Reference", "ref_", "reference"),
    ] {
        let fields: Vec<FlatField> = states
            .iter()
            .map(|s| FlatField::f64(s, format!("{what} {s}, {}", data.state_unit(s))))
            .collect();
        let cols = states
            .iter()
            .map(|s| col(data, &format!("{prefix}{s}")))
            .collect::<Result<_>>()?;
        channels.push(ColumnChannel {
            id: log.add_flat_record_channel(topic, schema, &fields)?,
            msg: FlatMsg::new(&fields),
            cols,
        });
    }
    {
        let mut fields = Vec::new();
        let mut cols = Vec::new();
        for (prefix, what) in [
            ("cmd_", "commanded"),
            (
                "applied_",
                "applied by the actuator (after limits and faults)",
            ),
            ("ff_", "flat feedforward"),
        ] {
            for u in &inputs {
                let name = format!("{prefix}{u}");
                cols.push(col(data, &name)?);
                fields.push(FlatField::f64(
                    &name,
                    format!("{what} {u}, {}", input_unit(data, u)),
                ));
            }
        }
        channels.push(ColumnChannel {
            id: log.add_flat_record_channel(TOPIC_INPUTS, "flatbed.Inputs", &fields)?,
            msg: FlatMsg::new(&fields),
            cols,
        });
    }
    let mut res_fields = FlatField::residual_pairs(residuals.iter().map(String::as_str));
    res_fields.extend(residuals.iter().map(|r| {
        FlatField::f64(
            format!("{r}_raw"),
            format!("residual {r}, raw (residual units)"),
        )
    }));
    let residual_ch =
        log.add_flat_record_channel(TOPIC_RESIDUALS, "flatbed.Residuals", &res_fields)?;
    let mut residual_msg = FlatMsg::new(&res_fields);
    let norm_cols: Vec<usize> = residuals
        .iter()
        .map(|r| col(data, &format!("{r}_norm")))
        .collect::<Result<_>>()?;
    let raw_cols: Vec<usize> = residuals
        .iter()
        .map(|r| col(data, r))
        .collect::<Result<_>>()?;

    let mut dec_fields = vec![
        FlatField::i64(
            "fired_mask",
            "residuals above threshold now (bit i: residual i)",
        ),
        FlatField::i64(
            "isolated_mask",
            "isolated fault hypotheses (bit i: fault i)",
        ),
    ];
    dec_fields.extend(
        residuals
            .iter()
            .map(|r| FlatField::bool(format!("{r}_fired"), format!("|{r}| > threshold now"))),
    );
    let decision_ch =
        log.add_flat_record_channel(TOPIC_DECISION, "flatbed.Decision", &dec_fields)?;
    let mut decision_msg = FlatMsg::new(&dec_fields);
    let reconf_fields = [FlatField::bool(
        "active",
        "the controller uses the reconfigured (fault-free) state",
    )];
    let reconf_ch = log.add_flat_record_channel(
        TOPIC_RECONFIGURATION,
        "flatbed.Reconfiguration",
        &reconf_fields,
    )?;
    let mut reconf_msg = FlatMsg::new(&reconf_fields);

    // ---- fault truth -----------------------------------------------------------------
    let mut fault_fields = Vec::new();
    let mut faults: Vec<(String, FaultProfile)> = Vec::new();
    let mut used_keys: Vec<String> = Vec::new();
    for (i, f) in sc.faults.iter().enumerate() {
        let target = f.target.clone();
        let mut key = target.clone();
        if used_keys.contains(&key) {
            key = format!("{target}_{i}");
        }
        used_keys.push(key.clone());
        let kind = f
            .kind()
            .map_or_else(|| "stuck-at".to_string(), |k| json_name(&k));
        fault_fields.extend([
            FlatField::string(format!("{key}_target"), "faulty signal (state or input)"),
            FlatField::bool(format!("{key}_active"), "fault present (t ≥ onset)"),
            FlatField::f64(
                format!("{key}_size"),
                format!(
                    "{kind} fault size at t (signal units if additive, fraction if multiplicative)"
                ),
            ),
        ]);
        faults.push((target, f.profile));
    }
    let truth_ch =
        log.add_flat_record_channel(TOPIC_FAULT_TRUTH, "flatbed.FaultTruth", &fault_fields)?;
    let mut truth_msg = FlatMsg::new(&fault_fields);

    // ---- 3D ----------------------------------------------------------------------------
    // A scene this builder cannot draw yet: no /scene and /tf messages, everything else written.
    let mut scene = SceneBuilder::new(plant, data)
        .inspect_err(|e| {
            eprintln!(
                "note: {}: skipping {TOPIC_SCENE} and {TOPIC_TF}: {e}",
                path.display()
            )
        })
        .ok();
    let tf_ch = match (plant, &scene) {
        (PlantView::Quadrotor, Some(_)) => Some(log.add_frame_transform_channel(TOPIC_TF)?),
        _ => None,
    };
    let scene_ch = match scene {
        Some(_) => Some(log.add_scene_update_channel(TOPIC_SCENE)?),
        None => None,
    };

    // ---- metadata ----------------------------------------------------------------------
    let ticks = data.series.rows();
    log.add_metadata(
        "run",
        BTreeMap::from([
            ("scenario".to_string(), sc.name.clone()),
            ("seed".to_string(), sc.seed.to_string()),
            (
                "flatbed_version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            ("plant".to_string(), data.header.system.clone()),
            ("duration_s".to_string(), sc.duration_s.to_string()),
            ("dt_s".to_string(), sc.dt_s.to_string()),
            ("ticks".to_string(), ticks.to_string()),
            ("exit".to_string(), exit.status.clone()),
        ]),
    )?;
    log.add_metadata(
        "scenario",
        BTreeMap::from([("toml".to_string(), sc.to_toml())]),
    )?;
    log.add_metadata(
        META_HEADER,
        BTreeMap::from([(
            "json".to_string(),
            serde_json::to_string(&data.header).context("serialising the run header")?,
        )]),
    )?;
    log.add_metadata(
        META_THRESHOLDS,
        thresholds
            .residuals
            .iter()
            .zip(&thresholds.values)
            .map(|(n, v)| (n.clone(), v.to_string()))
            .collect(),
    )?;
    log.add_metadata(
        META_SUMMARY,
        BTreeMap::from([("json".to_string(), data.summary_json.to_string())]),
    )?;

    // ---- per tick --------------------------------------------------------------------
    let ncol = data.series.columns.len();
    let (fired_c, iso_c, reconf_c) = (
        col(data, "fired_mask")?,
        col(data, "isolated_mask")?,
        col(data, "reconfigured")?,
    );
    let dt = sample_time(data);
    let tf_stride = stride(dt, TF_RATE_HZ);
    let scene_stride = stride(dt, SCENE_RATE_HZ);
    let mut onset_logged = vec![false; faults.len()];
    let (mut detected, mut prev_iso, mut prev_reconf) = (false, 0u64, false);
    let summary = &data.summary;
    for (k, row) in data.series.data.chunks_exact(ncol.max(1)).enumerate() {
        let t = row[0];
        let t_ns = seconds_to_nanos(t);
        for ch in &mut channels {
            ch.msg.vals.clear();
            ch.msg.vals.extend(ch.cols.iter().map(|&c| Flat::F(row[c])));
            log.log(ch.id, t_ns, &ch.msg)?;
        }
        residual_msg.vals.clear();
        for &c in &norm_cols {
            residual_msg.vals.extend([Flat::F(row[c]), Flat::F(1.0)]);
        }
        residual_msg
            .vals
            .extend(raw_cols.iter().map(|&c| Flat::F(row[c])));
        log.log(residual_ch, t_ns, &residual_msg)?;

        let fired = row[fired_c] as u64;
        let iso = row[iso_c] as u64;
        let reconf = row[reconf_c] != 0.0;
        decision_msg.vals.clear();
        decision_msg
            .vals
            .extend([Flat::I(fired as i64), Flat::I(iso as i64)]);
        decision_msg
            .vals
            .extend((0..residuals.len()).map(|i| Flat::B(fired & (1 << i) != 0)));
        log.log(decision_ch, t_ns, &decision_msg)?;
        reconf_msg.vals.clear();
        reconf_msg.vals.push(Flat::B(reconf));
        log.log(reconf_ch, t_ns, &reconf_msg)?;
        truth_msg.vals.clear();
        for (target, p) in &faults {
            truth_msg.vals.extend([
                Flat::S(target.clone()),
                Flat::B(p.active_at(t)),
                Flat::F(p.value_at(t).size().unwrap_or(f64::NAN)),
            ]);
        }
        log.log(truth_ch, t_ns, &truth_msg)?;

        // Events, in time order.
        for (i, (target, p)) in faults.iter().enumerate() {
            if !onset_logged[i] && t >= p.onset_s {
                onset_logged[i] = true;
                let f = &sc.faults[i];
                let label = data.header.faults.get(i).map_or("", |h| h.label.as_str());
                log.log_text(
                    seconds_to_nanos(p.onset_s),
                    LogLevel::Warning,
                    &format!(
                        "fault injected: {} {} ({label}) fault on {target}{}",
                        f.profile_name(),
                        f.kind().map_or_else(String::new, |k| json_name(&k)),
                        f.amplitude()
                            .map_or_else(String::new, |a| format!(", amplitude {a}")),
                    ),
                )?;
            }
        }
        if !detected && fired != 0 {
            detected = true;
            let names: Vec<&str> = residuals
                .iter()
                .enumerate()
                .filter(|(i, _)| fired & (1 << i) != 0)
                .map(|(_, n)| n.as_str())
                .collect();
            log.log_text(
                t_ns,
                LogLevel::Warning,
                &format!(
                    "fault detected at t = {t:.3} s: {} above threshold",
                    names.join(", ")
                ),
            )?;
        }
        if iso != prev_iso {
            let text = if iso == 0 {
                format!("isolation cleared at t = {t:.3} s")
            } else {
                format!(
                    "fault isolated at t = {t:.3} s: {}",
                    isolated_label(data, iso)
                )
            };
            log.log_text(t_ns, LogLevel::Warning, &text)?;
            prev_iso = iso;
        }
        if reconf != prev_reconf {
            let text = if reconf {
                let method = summary
                    .reconfiguration
                    .as_ref()
                    .and_then(|r| r.get("method"))
                    .and_then(|m| m.as_str())
                    .unwrap_or("reconfiguration");
                format!("reconfigured at t = {t:.3} s ({method})")
            } else {
                format!("reconfiguration ended at t = {t:.3} s")
            };
            log.log_text(t_ns, LogLevel::Info, &text)?;
            prev_reconf = reconf;
        }

        if let (Some(tf), Some(scene)) = (tf_ch, &scene)
            && k % tf_stride == 0
        {
            log.log(tf, t_ns, &scene.transform(row, t_ns))?;
        }
        if let (Some(ch), Some(scene)) = (scene_ch, &mut scene)
            && (k % scene_stride == 0 || k + 1 == data.series.rows())
        {
            let update = scene.update(k, row, t, t_ns, iso != 0)?;
            log.log(ch, t_ns, &update)?;
        }
    }
    if exit.success {
        let t_ns = seconds_to_nanos(exit.t).max(log.last_log_time_ns());
        log.log_text(
            t_ns,
            LogLevel::Info,
            &format!("run completed at t = {:.3} s", exit.t),
        )?;
    }
    Ok(log.finish_with_status(exit)?)
}

fn input_unit(data: &RunData, name: &str) -> String {
    data.header
        .inputs
        .iter()
        .find(|s| s.name == name)
        .map(|s| s.unit.clone())
        .unwrap_or_default()
}

/// The label of an isolated mask: the summary's label for the final decision, else the bits.
fn isolated_label(data: &RunData, mask: u64) -> String {
    let final_mask = data
        .series
        .column("isolated_mask")
        .and_then(|c| c.last().copied())
        .map(|v| v as u64);
    if final_mask == Some(mask) && !data.summary.isolated.is_empty() {
        data.summary.isolated.clone()
    } else {
        format!("hypotheses mask {mask:#b}")
    }
}

/// The name a serde enum serialises to (`"x1"`, `"additive"`).
fn json_name<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".into(),
    }
}

/// The sample time of the series, s (0.1 if it has fewer than two rows).
fn sample_time(data: &RunData) -> f64 {
    let n = data.series.columns.len();
    if data.series.rows() >= 2 {
        let dt = data.series.data[n] - data.series.data[0];
        if dt > 0.0 {
            return dt;
        }
    }
    0.1
}

/// Every how many ticks to publish at most `rate_hz`.
fn stride(dt: f64, rate_hz: f64) -> usize {
    ((1.0 / (rate_hz * dt)).round() as usize).max(1)
}

/// `world_from_body` of the quadrotor: Rz(ψ)·Rx(−φ)·Ry(−θ).
pub(crate) fn world_from_body(psi: f64, theta: f64, phi: f64) -> DQuat {
    DQuat::from_rotation_z(psi) * DQuat::from_rotation_x(-phi) * DQuat::from_rotation_y(-theta)
}

fn quat(q: DQuat) -> Quaternion {
    Quaternion {
        x: q.x,
        y: q.y,
        z: q.z,
        w: q.w,
    }
}

fn pose(x: f64, y: f64, z: f64) -> Pose {
    Pose {
        position: Vector3 { x, y, z },
        orientation: Quaternion::IDENTITY,
    }
}

const GREY: Color = Color {
    r: 0.55,
    g: 0.57,
    b: 0.6,
    a: 0.25,
};
const WATER: Color = Color::rgb(0.15, 0.46, 0.86);
const AMBER: Color = Color::rgb(1.0, 0.7, 0.1);
const RED: Color = Color::rgb(0.86, 0.12, 0.16);
const ORANGE: Color = Color::rgb(1.0, 0.59, 0.08);
const BLUE: Color = Color::rgb(0.12, 0.47, 0.71);
const DARK: Color = Color::rgb(0.16, 0.16, 0.19);

/// Builds `/tf` and `/scene` messages from rows of the series.
struct SceneBuilder {
    plant: PlantView,
    /// Column indices: tanks `true_x1..3`, `ref_x1..3`; quadrotor `true_x,y,z,psi,theta,phi`.
    truth: Vec<usize>,
    reference: Vec<usize>,
    /// Quadrotor paths, decimated to ≤ PATH_RATE_HZ (tick index, point).
    ref_path: Vec<Point3>,
    run_path: Vec<(usize, Point3)>,
    onset: Option<(f64, Option<Point3>)>,
    isolation: Option<(f64, Option<Point3>)>,
    highlight: Vec<TankId>,
}

impl SceneBuilder {
    fn new(plant: PlantView, data: &RunData) -> Result<Self> {
        let states = scene_states(&data.header)?;
        let names: Vec<&str> = states
            .iter()
            .map(|&k| data.header.states[k].name.as_str())
            .collect();
        let truth = names
            .iter()
            .map(|s| col(data, &format!("true_{s}")))
            .collect::<Result<Vec<_>>>()?;
        let reference = names
            .iter()
            .map(|s| col(data, &format!("ref_{s}")))
            .collect::<Result<Vec<_>>>()?;
        let mut b = Self {
            plant,
            truth,
            reference,
            ref_path: Vec::new(),
            run_path: Vec::new(),
            onset: data.summary.fault_onset_s.map(|t| (t, None)),
            isolation: data.summary.isolation_t_s.map(|t| (t, None)),
            highlight: highlight_tanks(&data.header, final_isolated(data)),
        };
        if plant == PlantView::Quadrotor {
            let n = data.series.columns.len();
            let step = stride(sample_time(data), PATH_RATE_HZ);
            let rows = data.series.rows();
            for (k, row) in data.series.data.chunks_exact(n).enumerate() {
                if k % step == 0 || k + 1 == rows {
                    b.ref_path.push(b.point(row, &b.reference));
                    b.run_path.push((k, b.point(row, &b.truth)));
                }
            }
        }
        Ok(b)
    }

    fn point(&self, row: &[f64], cols: &[usize]) -> Point3 {
        Point3 {
            x: row[cols[0]],
            y: row[cols[1]],
            z: row[cols[2]],
        }
    }

    fn transform(&self, row: &[f64], t_ns: u64) -> FrameTransform {
        let c = &self.truth;
        FrameTransform {
            timestamp: Time::from_nanos(t_ns),
            parent_frame_id: "world".into(),
            child_frame_id: "base_link".into(),
            translation: Vector3 {
                x: row[c[0]],
                y: row[c[1]],
                z: row[c[2]],
            },
            rotation: quat(world_from_body(row[c[3]], row[c[4]], row[c[5]])),
        }
    }

    fn entity(&self, id: &str, frame: &str, t_ns: u64) -> SceneEntity {
        SceneEntity {
            timestamp: Time::from_nanos(t_ns),
            frame_id: frame.into(),
            id: id.into(),
            lifetime: Duration::ZERO,
            frame_locked: frame != "world",
            ..Default::default()
        }
    }

    fn update(
        &mut self,
        k: usize,
        row: &[f64],
        t: f64,
        t_ns: u64,
        isolated: bool,
    ) -> Result<SceneUpdate> {
        let entities = match self.plant {
            PlantView::ThreeTank => self.tanks(row, t_ns, isolated),
            PlantView::Quadrotor => self.quad(k, row, t, t_ns),
        };
        Ok(SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: Time::from_nanos(t_ns),
                kind: SceneEntityDeletionType::All,
                id: String::new(),
            }],
            entities,
        })
    }

    fn tanks(&self, row: &[f64], t_ns: u64, isolated: bool) -> Vec<SceneEntity> {
        let g = TankGeometry::default();
        let d = 2.0 * g.radius();
        TankId::ALL
            .iter()
            .map(|&tank| {
                let i = tank.index();
                let c = g.floor_center(tank);
                let (cx, cy) = (f64::from(c.x), f64::from(c.y));
                let level = row[self.truth[i]].clamp(0.0, g.height);
                let reference = row[self.reference[i]];
                let faulty = isolated && self.highlight.contains(&tank);
                let mut e = self.entity(&format!("tank{}", i + 1), "world", t_ns);
                e.metadata = vec![KeyValuePair {
                    key: "level_m".into(),
                    value: format!("{level:.4}"),
                }];
                e.cylinders = vec![
                    CylinderPrimitive {
                        pose: pose(cx, cy, level / 2.0),
                        size: Vector3 {
                            x: d * 0.98,
                            y: d * 0.98,
                            z: level.max(1e-4),
                        },
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color: WATER,
                    },
                    CylinderPrimitive {
                        pose: pose(cx, cy, g.height / 2.0),
                        size: Vector3 {
                            x: d,
                            y: d,
                            z: g.height,
                        },
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color: if faulty {
                            Color { a: 0.45, ..RED }
                        } else {
                            GREY
                        },
                    },
                ];
                if reference.is_finite() {
                    e.cylinders.push(CylinderPrimitive {
                        pose: pose(cx, cy, reference),
                        size: Vector3 {
                            x: d * 1.15,
                            y: d * 1.15,
                            z: 0.004,
                        },
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color: AMBER,
                    });
                }
                e.texts = vec![TextPrimitive {
                    pose: pose(cx, cy, g.height + 0.06),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: if faulty { RED } else { DARK },
                    text: format!("T{} x{} = {level:.3} m", i + 1, i + 1),
                }];
                e
            })
            .collect()
    }

    fn quad(&mut self, k: usize, row: &[f64], t: f64, t_ns: u64) -> Vec<SceneEntity> {
        let here = self.point(row, &self.truth);
        for ev in [&mut self.onset, &mut self.isolation] {
            if let Some((te, p @ None)) = ev
                && t >= *te
            {
                *p = Some(here);
            }
        }
        let mut actual: Vec<Point3> = self
            .run_path
            .iter()
            .take_while(|(kk, _)| *kk <= k)
            .map(|(_, p)| *p)
            .collect();
        actual.push(here);
        let line = |points: Vec<Point3>, color: Color, thickness: f64| LinePrimitive {
            kind: LineType::LineStrip,
            pose: Pose::default(),
            thickness,
            scale_invariant: true,
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        };
        let mut paths = self.entity("paths", "world", t_ns);
        paths.lines = vec![
            line(self.ref_path.clone(), Color { a: 0.8, ..DARK }, 2.0),
            line(actual, BLUE, 3.0),
        ];
        let mut events = self.entity("events", "world", t_ns);
        for (ev, color) in [(&self.onset, ORANGE), (&self.isolation, RED)] {
            if let Some((_, Some(p))) = ev {
                events.spheres.push(SpherePrimitive {
                    pose: pose(p.x, p.y, p.z),
                    size: Vector3 {
                        x: 0.15,
                        y: 0.15,
                        z: 0.15,
                    },
                    color,
                });
            }
        }
        let mut vehicle = self.entity("vehicle", "base_link", t_ns);
        let arm = |yaw: f64| CubePrimitive {
            pose: Pose {
                position: Vector3::default(),
                orientation: quat(DQuat::from_rotation_z(yaw)),
            },
            size: Vector3 {
                x: 0.45,
                y: 0.03,
                z: 0.02,
            },
            color: DARK,
        };
        vehicle.cubes = vec![
            CubePrimitive {
                pose: Pose::default(),
                size: Vector3 {
                    x: 0.12,
                    y: 0.12,
                    z: 0.05,
                },
                color: BLUE,
            },
            arm(std::f64::consts::FRAC_PI_4),
            arm(-std::f64::consts::FRAC_PI_4),
        ];
        vehicle.arrows = vec![crate::mcap_log::foxglove::ArrowPrimitive {
            pose: Pose::default(),
            shaft_length: 0.2,
            shaft_diameter: 0.015,
            head_length: 0.06,
            head_diameter: 0.04,
            color: ORANGE,
        }];
        vec![paths, events, vehicle]
    }
}

/// The last isolation mask of a run.
fn final_isolated(data: &RunData) -> u64 {
    data.series
        .column("isolated_mask")
        .and_then(|c| c.last().copied())
        .map_or(0, |v| v as u64)
}

/// The states the 3D scene reads: tank levels, or a vehicle's x, y, z, ψ, θ, φ.
pub(crate) fn scene_states(header: &crate::record::RunHeader) -> Result<Vec<usize>> {
    use crate::scene::{Attitude, Coord, SceneSpec};
    match &header.scene {
        SceneSpec::Tanks { levels, .. } => Ok(levels.to_vec()),
        SceneSpec::Vehicle {
            position: [Coord::State(x), Coord::State(y), Coord::State(z)],
            attitude: Attitude::EulerZyx { psi, theta, phi },
            ..
        } => Ok(vec![*x, *y, *z, *psi, *theta, *phi]),
        SceneSpec::Vehicle { body, .. } => anyhow::bail!(
            "3D pictures are not available for `{}` yet: the 3D scene (wgpu and Foxglove) draws \
             vehicles whose x, y, z and Z-Y-X Euler angles are all states, and this {body:?} \
             scene has a fixed coordinate or a single-angle attitude; the charts are written",
            header.system
        ),
        SceneSpec::None => anyhow::bail!("system `{}` has no 3D scene", header.system),
    }
}

/// The tanks to highlight for an isolation mask: the tank of an isolated level sensor, or the
/// tank an isolated pump feeds.
pub(crate) fn highlight_tanks(header: &crate::record::RunHeader, mask: u64) -> Vec<TankId> {
    use crate::scene::SceneSpec;
    let SceneSpec::Tanks { levels, pumps, .. } = header.scene else {
        return Vec::new();
    };
    let tank = |i: usize| [TankId::T1, TankId::T2, TankId::T3][i];
    header
        .hypotheses
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .filter_map(|(_, h)| match h.site {
            flatbed_ftc::FaultSite::Sensor(k) => levels.iter().position(|&l| l == k).map(tank),
            flatbed_ftc::FaultSite::Actuator(l) => pumps.iter().position(|&p| p == l).map(tank),
            flatbed_ftc::FaultSite::Plant(_) => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_attitude_is_identity_and_yaw_turns_about_world_z() {
        let q = world_from_body(0.0, 0.0, 0.0);
        assert!((q.w - 1.0).abs() < 1e-15);
        let q = world_from_body(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let nose = q * flatbed_render::glam::DVec3::X;
        assert!((nose - flatbed_render::glam::DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn flat_messages_serialise_in_field_order() -> Result<()> {
        let mut m = FlatMsg::new(&[FlatField::f64("b", ""), FlatField::bool("a", "")]);
        m.vals = vec![Flat::F(1.5), Flat::B(true)];
        assert_eq!(serde_json::to_string(&m)?, r#"{"b":1.5,"a":true}"#);
        Ok(())
    }
}
