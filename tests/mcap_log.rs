//! MCAP log invariants: what is written is what the reader gets back, every
//! payload validates against the schema stored with its channel (flat records
//! against their JSON schema; Foxglove SDK messages decode as the protobuf type
//! the stored descriptor names and re-encode to the same bytes), the same data
//! gives the same bytes, and a log is only visible under its final name once
//! finished — also after a run that ended badly.

use anyhow::{Context, Result, anyhow, bail, ensure};
use flatbed::mcap_log::{
    ChunkCompression, EXIT_STATUS_TOPIC, ExitStatus, FlatField, LOG_TOPIC, LogError, LogLevel,
    LoggerOptions, McapLogger, inspect, temp_path_for, timestamp,
};
use foxglove::Encode;
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform,
    KeyValuePair, LinePrimitive, Log, ModelPrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive, TriangleListPrimitive,
    Vector3, line_primitive, scene_entity_deletion,
};
use prost::Message as _;
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;
use common::TestDir;

/// A flat record as the closed loop would log it.
#[derive(Serialize)]
struct QuadState {
    t: f64,
    x: f64,
    y: f64,
    z: f64,
    qx: f64,
    qy: f64,
    qz: f64,
    qw: f64,
}

fn quad_state_fields() -> Vec<FlatField> {
    vec![
        FlatField::f64("t", "simulation time, s"),
        FlatField::f64("x", "position x, m, world frame"),
        FlatField::f64("y", "position y, m, world frame"),
        FlatField::f64("z", "position z, m, world frame (z up)"),
        FlatField::f64("qx", "attitude quaternion x, world_from_body"),
        FlatField::f64("qy", "attitude quaternion y, world_from_body"),
        FlatField::f64("qz", "attitude quaternion z, world_from_body"),
        FlatField::f64("qw", "attitude quaternion w, world_from_body"),
    ]
}

#[derive(Serialize)]
struct Decision {
    fault_detected: bool,
    isolated: String,
    mode: i64,
}

const DT_NS: u64 = 10_000_000; // 100 Hz
const TICKS: u64 = 50;

fn v3(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

fn identity() -> Option<Quaternion> {
    Some(Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    })
}

/// A scene with one of every primitive.
fn full_scene(t_ns: u64, k: u64) -> SceneUpdate {
    let pose = Some(Pose {
        position: v3(0.0, 0.0, 1.0),
        orientation: identity(),
    });
    let red_color = Color {
        r: 1.0,
        g: 0.0,
        b: 0.0,
        a: 1.0,
    };
    let red = Some(red_color);
    let points: Vec<Point3> = (0..=k)
        .map(|i| Point3 {
            x: i as f64 * 0.1,
            y: 0.0,
            z: 1.0,
        })
        .collect();
    SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: Some(timestamp(t_ns)),
            r#type: scene_entity_deletion::Type::MatchingId as i32,
            id: "old".into(),
        }],
        entities: vec![SceneEntity {
            timestamp: Some(timestamp(t_ns)),
            frame_id: "world".into(),
            id: "quad".into(),
            lifetime: Some(Duration::new(0, 0)),
            frame_locked: false,
            metadata: vec![KeyValuePair {
                key: "kind".into(),
                value: "quadrotor".into(),
            }],
            arrows: vec![ArrowPrimitive {
                pose,
                shaft_length: 0.3,
                shaft_diameter: 0.02,
                head_length: 0.1,
                head_diameter: 0.05,
                color: red,
            }],
            cubes: vec![CubePrimitive {
                pose,
                size: v3(0.2, 0.2, 0.05),
                color: red,
            }],
            spheres: vec![SpherePrimitive {
                pose,
                size: v3(0.1, 0.1, 0.1),
                color: red,
            }],
            cylinders: vec![CylinderPrimitive {
                pose,
                size: v3(0.1, 0.1, 0.02),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: red,
            }],
            lines: vec![LinePrimitive {
                r#type: line_primitive::Type::LineStrip as i32,
                pose: Some(Pose::default()),
                thickness: 2.0,
                scale_invariant: true,
                colors: vec![red_color; points.len()],
                indices: (0..points.len() as u32).collect(),
                points,
                color: red,
            }],
            triangles: vec![TriangleListPrimitive {
                pose,
                points: vec![Point3::default(); 3],
                color: red,
                colors: vec![],
                indices: vec![],
            }],
            texts: vec![TextPrimitive {
                pose,
                billboard: true,
                font_size: 12.0,
                scale_invariant: true,
                color: red,
                text: format!("t = {:.2} s", t_ns as f64 * 1e-9),
            }],
            models: vec![ModelPrimitive {
                pose,
                scale: v3(1.0, 1.0, 1.0),
                color: red,
                override_color: false,
                url: "package://flatbed/quad.glb".into(),
                media_type: String::new(),
                data: Vec::new().into(),
            }],
        }],
    }
}

/// Log times written per topic.
type Written = BTreeMap<String, Vec<u64>>;

/// Writes a run with every kind of channel; returns the final path and
/// the log times written per topic.
fn write_run(
    path: &Path,
    options: &LoggerOptions,
    exit: &ExitStatus,
) -> Result<(PathBuf, Written)> {
    let mut written = Written::new();
    let mut log = McapLogger::create_with(path, options)?;
    let tf = log.add_encoded_channel::<FrameTransform>("/tf")?;
    let scene = log.add_encoded_channel::<SceneUpdate>("/scene")?;
    let state =
        log.add_flat_record_channel("/state/true", "flatbed.QuadState", &quad_state_fields())?;
    let residuals = log.add_flat_record_channel(
        "/residuals",
        "flatbed.Residuals",
        &FlatField::residual_pairs(["r1x_alpha", "r2z"]),
    )?;
    let decision = log.add_flat_record_channel(
        "/decision",
        "flatbed.Decision",
        &[
            FlatField::bool("fault_detected", "a residual exceeds its threshold"),
            FlatField::string("isolated", "isolated fault name, empty if none"),
            FlatField::i64("mode", "controller mode index"),
        ],
    )?;
    log.add_metadata(
        "scenario",
        BTreeMap::from([
            ("text".to_owned(), "[quad]\nmass = 1.0 # kg\n".to_owned()),
            ("seed".to_owned(), "42".to_owned()),
        ]),
    )?;
    log.add_metadata(
        "flatbed",
        BTreeMap::from([("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned())]),
    )?;
    for k in 0..TICKS {
        let t_ns = k * DT_NS;
        let t = t_ns as f64 * 1e-9;
        let z = 1.0 + 0.01 * k as f64;
        log.log(
            state,
            t_ns,
            &QuadState {
                t,
                x: 0.0,
                y: 0.0,
                z,
                qx: 0.0,
                qy: 0.0,
                qz: 0.0,
                qw: 1.0,
            },
        )?;
        written.entry("/state/true".into()).or_default().push(t_ns);
        log.log_encoded(
            tf,
            t_ns,
            &FrameTransform {
                timestamp: Some(timestamp(t_ns)),
                parent_frame_id: "world".into(),
                child_frame_id: "base_link".into(),
                translation: v3(0.0, 0.0, z),
                rotation: identity(),
            },
        )?;
        written.entry("/tf".into()).or_default().push(t_ns);
        // NaN (as after a divergence) must still give a schema-valid record.
        let r = if k == TICKS - 1 {
            f64::NAN
        } else {
            0.01 * k as f64
        };
        let res = BTreeMap::from([
            ("r1x_alpha", r),
            ("r1x_alpha_threshold", 1.0),
            ("r2z", 0.0),
            ("r2z_threshold", 1.0),
        ]);
        log.log(residuals, t_ns, &res)?;
        written.entry("/residuals".into()).or_default().push(t_ns);
        if k % 10 == 0 {
            log.log_encoded(scene, t_ns, &full_scene(t_ns, k))?;
            written.entry("/scene".into()).or_default().push(t_ns);
            let d = Decision {
                fault_detected: k > 20,
                isolated: String::new(),
                mode: 0,
            };
            log.log(decision, t_ns, &d)?;
            written.entry("/decision".into()).or_default().push(t_ns);
        }
    }
    log.log_text(TICKS * DT_NS, LogLevel::Info, "run loop ended")?;
    written
        .entry(LOG_TOPIC.into())
        .or_default()
        .push(TICKS * DT_NS);
    let end_ns = log
        .last_log_time_ns()
        .max(flatbed::mcap_log::seconds_to_nanos(exit.t));
    if !exit.success {
        written.entry(LOG_TOPIC.into()).or_default().push(end_ns);
    }
    written
        .entry(EXIT_STATUS_TOPIC.into())
        .or_default()
        .push(end_ns);
    let out = log.finish_with_status(exit)?;
    Ok((out, written))
}

fn ok_exit() -> ExitStatus {
    ExitStatus {
        status: "completed".into(),
        success: true,
        t: 0.5,
        detail: String::new(),
    }
}

/// One message of a file: (topic, sequence, log time, publish time, payload).
type Row = (String, u32, u64, u64, Vec<u8>);

/// Checks a protobuf payload on `topic`: the stored schema is the SDK's descriptor of the type
/// it names, and the payload decodes as that type and re-encodes to the same bytes.
fn check_protobuf(topic: &str, schema: &mcap::Schema<'_>, payload: &[u8]) -> Result<()> {
    fn same<M: Encode + prost::Message + Default>(
        topic: &str,
        schema: &mcap::Schema<'_>,
        payload: &[u8],
    ) -> Result<()> {
        let sdk = M::get_schema().ok_or_else(|| anyhow!("{topic}: the SDK type has no schema"))?;
        ensure!(
            schema.encoding == "protobuf" && schema.encoding == sdk.encoding,
            "{topic}: schema encoding {}",
            schema.encoding
        );
        ensure!(
            schema.data.as_ref() == sdk.data.as_ref(),
            "{topic}: the stored {} descriptor differs from the SDK's",
            schema.name
        );
        let descriptors = prost_types::FileDescriptorSet::decode(schema.data.as_ref())
            .with_context(|| format!("{topic}: the schema is not a FileDescriptorSet"))?;
        let short = schema.name.rsplit('.').next().unwrap_or_default();
        ensure!(
            descriptors
                .file
                .iter()
                .flat_map(|f| &f.message_type)
                .any(|m| m.name() == short),
            "{topic}: the descriptor set does not define {}",
            schema.name
        );
        let m = M::decode(payload).with_context(|| format!("{topic}: not a {}", schema.name))?;
        ensure!(
            m.encode_to_vec() == payload,
            "{topic}: {} does not re-encode to the same bytes",
            schema.name
        );
        Ok(())
    }
    match schema.name.as_str() {
        "foxglove.FrameTransform" => same::<FrameTransform>(topic, schema, payload),
        "foxglove.SceneUpdate" => same::<SceneUpdate>(topic, schema, payload),
        "foxglove.Log" => same::<Log>(topic, schema, payload),
        other => bail!("{topic}: unexpected protobuf schema {other}"),
    }
}

/// Reads every message, validating each payload against its channel's schema.
fn read_and_validate(path: &Path) -> Result<Vec<Row>> {
    let bytes = std::fs::read(path)?;
    let mut validators: BTreeMap<String, jsonschema::Validator> = BTreeMap::new();
    let mut rows = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        let topic = m.channel.topic.clone();
        let schema = m
            .channel
            .schema
            .as_ref()
            .ok_or_else(|| anyhow!("{topic} has no schema"))?;
        match m.channel.message_encoding.as_str() {
            "protobuf" => check_protobuf(&topic, schema, &m.data)?,
            "json" => {
                ensure!(
                    schema.encoding == "jsonschema",
                    "{topic}: schema encoding {}",
                    schema.encoding
                );
                if !validators.contains_key(&topic) {
                    let schema_json: Value = serde_json::from_slice(&schema.data)?;
                    ensure!(
                        schema_json["title"] == schema.name.as_str(),
                        "{topic}: schema title differs from its name"
                    );
                    let v = jsonschema::validator_for(&schema_json)
                        .map_err(|e| anyhow!("{topic}: bad schema: {e}"))?;
                    validators.insert(topic.clone(), v);
                }
                let payload: Value = serde_json::from_slice(&m.data)
                    .with_context(|| format!("{topic} seq {}: not JSON", m.sequence))?;
                let validator = validators
                    .get(&topic)
                    .ok_or_else(|| anyhow!("no validator for {topic}"))?;
                let errors: Vec<String> = validator
                    .iter_errors(&payload)
                    .map(|e| format!("{e} at {}", e.instance_path()))
                    .collect();
                if !errors.is_empty() {
                    bail!(
                        "{topic} seq {} does not validate against {}: {errors:?}",
                        m.sequence,
                        schema.name
                    );
                }
            }
            other => bail!("{topic}: message encoding {other}"),
        }
        rows.push((
            topic,
            m.sequence,
            m.log_time,
            m.publish_time,
            m.data.into_owned(),
        ));
    }
    Ok(rows)
}

#[test]
fn round_trip_every_message_validates_and_counts_and_times_match() -> Result<()> {
    let dir = TestDir::new("roundtrip")?;
    let (path, written) = write_run(&dir.join("run.mcap"), &LoggerOptions::default(), &ok_exit())?;
    let rows = read_and_validate(&path)?;

    let mut read = Written::new();
    let mut sequences: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for (topic, seq, log_time, publish_time, _) in &rows {
        ensure!(
            log_time == publish_time,
            "{topic}: publish time {publish_time} != log time {log_time}"
        );
        read.entry(topic.clone()).or_default().push(*log_time);
        sequences.entry(topic.clone()).or_default().push(*seq);
    }
    assert_eq!(read, written, "log times per topic, as written");
    for (topic, seqs) in &sequences {
        let expected: Vec<u32> = (0..seqs.len() as u32).collect();
        assert_eq!(
            seqs, &expected,
            "{topic}: sequence counts from 0 per channel"
        );
    }

    let report = inspect(&path)?;
    for (topic, times) in &written {
        let info = report
            .topic(topic)
            .ok_or_else(|| anyhow!("inspect misses {topic}"))?;
        assert_eq!(info.message_count, times.len() as u64, "{topic}");
        assert_eq!(info.first_log_time_ns, times.first().copied());
        assert_eq!(info.last_log_time_ns, times.last().copied());
        let encoding = if topic.starts_with("/tf") || topic == "/scene" || topic == LOG_TOPIC {
            "protobuf"
        } else {
            "jsonschema"
        };
        assert_eq!(info.schema_encoding, encoding, "{topic}");
    }
    assert_eq!(report.topics.len(), written.len());
    assert_eq!(report.start_time_ns, Some(0));
    assert_eq!(report.end_time_ns, Some(TICKS * DT_NS));
    assert_eq!(report.message_count, rows.len() as u64);
    assert_eq!(report.profile, "");
    let names: Vec<&str> = report.schemas.iter().map(|(n, _)| n.as_str()).collect();
    for name in [
        "foxglove.FrameTransform",
        "foxglove.SceneUpdate",
        "foxglove.Log",
        "flatbed.ExitStatus",
    ] {
        assert!(names.contains(&name), "schema {name} in {names:?}");
    }
    let shown = report.to_string();
    println!("{shown}");
    for needle in [
        "/tf",
        "foxglove.SceneUpdate [protobuf]",
        "flatbed.ExitStatus [jsonschema]",
        "scenario:",
        "seed = 42",
        "mass = 1.0 # kg",
        "0.500 s",
    ] {
        assert!(shown.contains(needle), "report shows {needle:?}:\n{shown}");
    }
    Ok(())
}

#[test]
fn non_finite_floats_are_logged_as_null() -> Result<()> {
    let dir = TestDir::new("nan")?;
    let (path, _) = write_run(&dir.join("run.mcap"), &LoggerOptions::default(), &ok_exit())?;
    let rows = read_and_validate(&path)?;
    let last_residual = rows
        .iter()
        .rev()
        .find(|r| r.0 == "/residuals")
        .ok_or_else(|| anyhow!("no residuals"))?;
    let v: Value = serde_json::from_slice(&last_residual.4)?;
    assert_eq!(v["r1x_alpha"], Value::Null);
    assert_eq!(v["r1x_alpha_threshold"], 1.0);
    Ok(())
}

#[test]
fn metadata_round_trips_and_chunks_are_compressed() -> Result<()> {
    let dir = TestDir::new("meta")?;
    let cases = [
        (ChunkCompression::Zstd, "zstd"),
        (ChunkCompression::Lz4, "lz4"),
        (ChunkCompression::None, ""),
    ];
    for (compression, name) in cases {
        let options = LoggerOptions {
            compression,
            ..LoggerOptions::default()
        };
        let (path, _) = write_run(&dir.join(&format!("run-{name}.mcap")), &options, &ok_exit())?;
        let report = inspect(&path)?;
        assert!(report.chunk_count >= 1, "{name}: chunked");
        assert_eq!(
            report.chunk_compressions.iter().collect::<Vec<_>>(),
            [name],
            "chunk compression field"
        );
        let names: Vec<&str> = report.metadata.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["scenario", "flatbed"]);
        assert_eq!(
            report.metadata[0].entries["text"],
            "[quad]\nmass = 1.0 # kg\n"
        );
        assert_eq!(report.metadata[0].entries["seed"], "42");
        assert_eq!(
            report.metadata[1].entries["version"],
            env!("CARGO_PKG_VERSION")
        );
        read_and_validate(&path)?;
    }
    let zstd = std::fs::metadata(dir.join("run-zstd.mcap"))?.len();
    let none = std::fs::metadata(dir.join("run-.mcap"))?.len();
    assert!(
        zstd < none,
        "zstd ({zstd} B) is smaller than uncompressed ({none} B)"
    );
    Ok(())
}

#[test]
fn final_name_appears_only_after_finish() -> Result<()> {
    let dir = TestDir::new("tmpname")?;
    let path = dir.join("run.mcap");
    let tmp = temp_path_for(&path);
    assert_eq!(tmp, dir.join("run.mcap.tmp"));
    let mut log = McapLogger::create(&path)?;
    let ch = log.add_flat_record_channel(
        "/inputs",
        "flatbed.Inputs",
        &[FlatField::f64("thrust", "total thrust, N")],
    )?;
    for k in 0..5u64 {
        log.log(ch, k * DT_NS, &BTreeMap::from([("thrust", 9.81)]))?;
    }
    assert_eq!(log.temp_path(), tmp);
    assert!(tmp.exists(), "temp file exists while writing");
    assert!(!path.exists(), "final file does not exist before finish()");
    let out = log.finish()?;
    assert_eq!(out, path);
    assert!(path.exists(), "final file exists after finish()");
    assert!(!tmp.exists(), "temp file is gone after finish()");
    assert_eq!(read_and_validate(&path)?.len(), 5);
    Ok(())
}

#[test]
fn log_after_failed_run_is_valid_and_ends_with_exit_status() -> Result<()> {
    let dir = TestDir::new("failed")?;
    let exit = ExitStatus {
        status: "diverged".into(),
        success: false,
        t: 0.2, // earlier than the last message: clamped to the latest log time
        detail: "|z| = 1e6 m > 100 m at t = 0.49 s".into(),
    };
    let (path, written) = write_run(&dir.join("run.mcap"), &LoggerOptions::default(), &exit)?;
    let rows = read_and_validate(&path)?;
    let (topic, _, t_last, _, data) = rows.last().ok_or_else(|| anyhow!("empty log"))?;
    assert_eq!(topic, EXIT_STATUS_TOPIC, "last message is the exit status");
    let max_t = rows.iter().map(|r| r.2).max().unwrap_or(0);
    assert_eq!(*t_last, max_t, "exit status is also last in time");
    let status: ExitStatus = serde_json::from_slice(data)?;
    assert_eq!(status, exit);
    let log_lines = rows
        .iter()
        .filter(|r| r.0 == LOG_TOPIC)
        .map(|r| Log::decode(r.4.as_slice()))
        .collect::<Result<Vec<_>, _>>()?;
    let last_log = log_lines.last().ok_or_else(|| anyhow!("no /log message"))?;
    assert_eq!(last_log.level, LogLevel::Error as i32, "ERROR level");
    assert_eq!(
        last_log.message,
        "diverged: |z| = 1e6 m > 100 m at t = 0.49 s"
    );
    assert_eq!(written[LOG_TOPIC].len(), 2);
    Ok(())
}

#[test]
fn same_data_twice_gives_identical_payloads_and_bytes() -> Result<()> {
    let dir = TestDir::new("determinism")?;
    let (a, _) = write_run(&dir.join("a.mcap"), &LoggerOptions::default(), &ok_exit())?;
    let (b, _) = write_run(&dir.join("b.mcap"), &LoggerOptions::default(), &ok_exit())?;
    let (ra, rb) = (read_and_validate(&a)?, read_and_validate(&b)?);
    assert!(!ra.is_empty());
    assert_eq!(
        ra, rb,
        "message records (topic, sequence, times, payload) are identical"
    );
    assert!(
        std::fs::read(&a)? == std::fs::read(&b)?,
        "whole files are byte-identical"
    );
    Ok(())
}

#[test]
fn misuse_is_reported_with_the_topic() -> Result<()> {
    let dir = TestDir::new("errors")?;
    let mut log = McapLogger::create(&dir.join("run.mcap"))?;
    let fields = [FlatField::f64("z_ref", "reference altitude, m")];
    let ch = log.add_flat_record_channel("/reference", "flatbed.Reference", &fields)?;
    match log.add_flat_record_channel("/reference", "flatbed.Reference", &fields) {
        Err(LogError::DuplicateTopic { topic, .. }) => assert_eq!(topic, "/reference"),
        other => bail!("expected DuplicateTopic, got {other:?}"),
    }
    match log.add_json_channel("/bad", "flatbed.Bad", "{not json") {
        Err(LogError::SchemaJson { topic, .. }) => assert_eq!(topic, "/bad"),
        other => bail!("expected SchemaJson, got {other:?}"),
    }
    let dup = [FlatField::f64("a", ""), FlatField::bool("a", "")];
    match log.add_flat_record_channel("/dup", "flatbed.Dup", &dup) {
        Err(LogError::DuplicateFieldName { topic, field, .. }) => {
            assert_eq!((topic.as_str(), field.as_str()), ("/dup", "a"))
        }
        other => bail!("expected DuplicateFieldName, got {other:?}"),
    }
    log.log(ch, 2 * DT_NS, &BTreeMap::from([("z_ref", 1.0)]))?;
    match log.log(ch, DT_NS, &BTreeMap::from([("z_ref", 1.0)])) {
        Err(LogError::TimeWentBackwards {
            topic,
            previous_ns,
            log_time_ns,
        }) => {
            assert_eq!(
                (topic.as_str(), previous_ns, log_time_ns),
                ("/reference", 2 * DT_NS, DT_NS)
            );
        }
        other => bail!("expected TimeWentBackwards, got {other:?}"),
    }
    let mut other_log = McapLogger::create(&dir.join("other.mcap"))?;
    let _ = other_log.add_flat_record_channel("/a", "flatbed.A", &[FlatField::f64("a", "")])?;
    let foreign =
        other_log.add_flat_record_channel("/b", "flatbed.B", &[FlatField::f64("b", "")])?;
    match log.log(foreign, 3 * DT_NS, &BTreeMap::from([("b", 1.0)])) {
        Err(LogError::UnknownChannel {
            channel,
            channel_count,
            ..
        }) => {
            assert_eq!((channel, channel_count), (1, 1))
        }
        other => bail!("expected UnknownChannel, got {other:?}"),
    }
    other_log.finish()?;
    let path = log.finish()?;
    assert_eq!(read_and_validate(&path)?.len(), 1);
    Ok(())
}

#[test]
fn inspect_reports_missing_file_with_its_path() -> Result<()> {
    let path = Path::new("/nonexistent/flatbed/run.mcap");
    match inspect(path) {
        Err(LogError::Read { path: p, .. }) => assert_eq!(p, path),
        other => bail!("expected Read error, got {other:?}"),
    }
    Ok(())
}

#[test]
fn checks_reject_misspelt_flat_fields_and_foreign_or_broken_protobuf() -> Result<()> {
    let fields = quad_state_fields();
    let schema = flatbed::mcap_log::flat_record_schema("flatbed.QuadState", &fields)
        .map_err(|e| anyhow!("{e:?}"))?;
    let flat = jsonschema::validator_for(&schema).map_err(|e| anyhow!("{e}"))?;
    let mut state = serde_json::to_value(QuadState {
        t: 0.0,
        x: 0.0,
        y: 0.0,
        z: 1.0,
        qx: 0.0,
        qy: 0.0,
        qz: 0.0,
        qw: 1.0,
    })?;
    assert!(flat.is_valid(&state), "a flat record validates");
    if let Value::Object(m) = &mut state {
        let z = m.remove("z").unwrap_or_default();
        m.insert("zz".into(), z);
    }
    assert!(!flat.is_valid(&state), "a misspelt field is rejected");

    let scene_schema = SceneUpdate::get_schema().ok_or_else(|| anyhow!("no schema"))?;
    let stored = mcap::Schema {
        id: 1,
        name: scene_schema.name.clone(),
        encoding: scene_schema.encoding.clone(),
        data: scene_schema.data.clone(),
    };
    let good = full_scene(0, 3).encode_to_vec();
    check_protobuf("/scene", &stored, &good)?;
    ensure!(
        check_protobuf("/scene", &stored, &good[..good.len() - 3]).is_err(),
        "a truncated SceneUpdate is rejected"
    );
    let tf_schema = FrameTransform::get_schema().ok_or_else(|| anyhow!("no schema"))?;
    let wrong = mcap::Schema {
        data: tf_schema.data.clone(),
        ..stored
    };
    ensure!(
        check_protobuf("/scene", &wrong, &good).is_err(),
        "a SceneUpdate channel with the FrameTransform descriptor is rejected"
    );
    Ok(())
}
