//! Writing `run.mcap` of the default quadrotor and three-tank runs with the live recorder
//! (`McapRecorder`: flat JSON records, the Foxglove SDK's protobuf types for `/scene`, `/tf`,
//! `/log`), fed the recorded ticks. Prints the file sizes once; criterion reports the times.
//!
//! ARCHITECTURE.md records these numbers beside the hand-written JSON writer they replaced.

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed::record::{McapRecorder, Recorder, Records};

fn mcap_writer(c: &mut Criterion) {
    let mut g = c.benchmark_group("run_mcap");
    g.sample_size(10);
    let dir = std::env::temp_dir().join(format!("flatbed-bench-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for id in ["quadrotor", "three-tank"] {
        let system = flatbed::systems::builtin(id).expect("built-in system");
        let sc = flatbed::systems::scenario_of(system).expect("scenario");
        let design = flatbed::runner::design_for(
            flatbed::systems::builtin_of(&sc).expect("built-in system"),
            &sc,
            None,
        )
        .expect("design");
        let mut records = Records::default();
        let summary = flatbed::systems::builtin_of(&sc)
            .expect("built-in system")
            .run(&sc, &design, &mut records)
            .expect("run");
        let path = dir.join(format!("{id}.mcap"));
        let write = || {
            let mut r = McapRecorder::new(&path, &sc);
            records.replay_into(&mut r).expect("ticks");
            r.finish(&summary).expect("finish");
        };
        write();
        let kb = std::fs::metadata(&path).map_or(0, |m| m.len()) as f64 / 1e3;
        eprintln!("{id}: {} ticks; run.mcap {kb:.1} kB", records.rows());
        g.bench_function(id.replace('-', "_"), |b| b.iter(write));
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, mcap_writer);
criterion_main!(benches);
