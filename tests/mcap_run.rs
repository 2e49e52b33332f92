//! `run.mcap` is written as the run goes and is a complete record of it: for every built-in
//! system, the typed records rebuilt from the log alone (`replay::read_mcap`, from its `header`
//! metadata and per-tick topics) equal the run's in-memory records bit for bit, every per-tick
//! topic has one message per tick, and every system has `/scene` (and, for vehicles —
//! quadrotor, car, ducted fan — `/tf`).

use anyhow::{Context, Result, ensure};
use flatbed::artifacts::replay;
use flatbed::mcap_log::inspect;
use flatbed::record::mcap::{TOPIC_SCENE, TOPIC_STATE_TRUE, TOPIC_TF};
use flatbed::record::{McapRecorder, Records, Tee};
use flatbed::scene::SceneSpec;
mod common;
use common::{PER_TICK_TOPICS, TestDir, same_records};

#[test]
fn every_systems_live_log_rebuilds_its_records_and_vehicles_have_a_scene_and_tf() -> Result<()> {
    let tmp = TestDir::new("systems")?;
    for system in flatbed::systems::Registry::builtin_ref().iter() {
        let id = system.info().id;
        let mut sc = flatbed::systems::scenario_of(system)?;
        sc.duration_s = sc.duration_s.min(40.0);
        let design = flatbed::runner::design_for(
            flatbed::systems::builtin_of(&sc).expect("built-in system"),
            &sc,
            None,
        )?;
        let path = tmp.path().join(format!("{id}.mcap"));
        let mut records = Records::default();
        let mut mcap = McapRecorder::new(&path, &sc);
        flatbed::systems::builtin_of(&sc)
            .expect("built-in system")
            .run(&sc, &design, &mut Tee(vec![&mut records, &mut mcap]))
            .with_context(|| format!("running {id}"))?;
        ensure!(records.rows() > 0, "{id}: no ticks");

        let back = replay::read_mcap(&path)?;
        same_records(&records, &back).with_context(|| format!("{id}: log vs memory"))?;

        let report = inspect(&path)?;
        for t in PER_TICK_TOPICS {
            let n = report.topic(t).map_or(0, |i| i.message_count);
            ensure!(n == records.rows() as u64, "{id}: {t} has {n} messages");
        }
        let count = |t: &str| report.topic(t).map_or(0, |i| i.message_count);
        match records.header.scene {
            SceneSpec::Vehicle { body, .. } => {
                ensure!(count(TOPIC_SCENE) > 0, "{id} ({body:?}): no {TOPIC_SCENE}");
                ensure!(count(TOPIC_TF) > 0, "{id} ({body:?}): no {TOPIC_TF}");
                let tf = report.topic(TOPIC_TF).context("tf")?;
                ensure!(tf.schema_name == "foxglove.FrameTransform");
                ensure!(tf.message_encoding == "protobuf");
            }
            SceneSpec::Tanks(_) | SceneSpec::Columns => {
                ensure!(count(TOPIC_SCENE) > 0, "{id}: no {TOPIC_SCENE}");
                ensure!(
                    count(TOPIC_TF) == 0,
                    "{id}: vessels and columns do not move"
                );
            }
        }
        // The last scene is the last tick's.
        let last_scene = report.topic(TOPIC_SCENE).and_then(|t| t.last_log_time_ns);
        let last_tick = report
            .topic(TOPIC_STATE_TRUE)
            .and_then(|t| t.last_log_time_ns);
        if count(TOPIC_SCENE) > 0 {
            ensure!(last_scene == last_tick, "{id}: the last tick has no scene");
        }
        for name in ["header", "scenario", "thresholds", "run", "summary"] {
            ensure!(
                report.metadata.iter().any(|m| m.name == name),
                "{id}: no `{name}` metadata"
            );
        }
        ensure!(!flatbed::mcap_log::temp_path_for(&path).exists());
    }
    Ok(())
}

#[test]
fn a_run_that_errors_mid_way_leaves_no_half_log() -> Result<()> {
    /// Fails on the tenth tick, as a full disk would.
    struct FailAt(usize);
    impl flatbed::record::Recorder for FailAt {
        fn start(&mut self, _: &flatbed::record::RunHeader) -> Result<()> {
            Ok(())
        }
        fn tick(&mut self, _: &flatbed::record::Tick<'_>) -> Result<()> {
            self.0 = self.0.saturating_sub(1);
            ensure!(self.0 > 0, "no space left");
            Ok(())
        }
        fn finish(&mut self, _: &flatbed::summary::RunSummary) -> Result<()> {
            Ok(())
        }
    }
    let tmp = TestDir::new("error")?;
    let system = flatbed::systems::builtin("three-tank").context("built in")?;
    let sc = flatbed::systems::scenario_of(system)?;
    let design = flatbed::runner::design_for(
        flatbed::systems::builtin_of(&sc).expect("built-in system"),
        &sc,
        None,
    )?;
    let path = tmp.path().join("run.mcap");
    let result = {
        let mut mcap = McapRecorder::new(&path, &sc);
        let mut fail = FailAt(10);
        flatbed::systems::builtin_of(&sc)
            .expect("built-in system")
            .run(&sc, &design, &mut Tee(vec![&mut mcap, &mut fail]))
    };
    ensure!(result.is_err(), "the recorder's error ends the run");
    ensure!(!path.exists(), "no run.mcap for a run that did not end");
    ensure!(
        !flatbed::mcap_log::temp_path_for(&path).exists(),
        "and no temporary file"
    );
    Ok(())
}
