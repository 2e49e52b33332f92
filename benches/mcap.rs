//! Writing `run.mcap` of the default quadrotor and three-tank runs: the live recorder with the
//! Foxglove SDK's protobuf types (`McapRecorder`, fed the recorded ticks) beside the
//! hand-written JSON writer that rebuilt the file after the run (`write_run_mcap`). Prints
//! the file sizes once; criterion reports the medians.

use criterion::{Criterion, criterion_group, criterion_main};
use flatbed::artifacts::{RunData, exit_status_record, write_run_mcap};
use flatbed::record::{McapRecorder, Recorder, Records};
use flatbed::scenario;
use flatbed::systems;

fn mcap_writers(c: &mut Criterion) {
    let mut g = c.benchmark_group("run_mcap");
    g.sample_size(10);
    let dir = std::env::temp_dir().join(format!("flatbed-bench-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for id in ["quadrotor", "three-tank"] {
        let system = systems::find(id).expect("built-in system");
        let sc = scenario::builtin(system).expect("scenario");
        let design = flatbed::runner::design_for(&sc, None).expect("design");
        let mut records = Records::default();
        let summary = flatbed::runner::run(&sc, &design, &mut records).expect("run");
        let data = RunData::of_run(&summary, &records).expect("data");
        let exit = exit_status_record(&summary.exit, summary.t_end_s);
        let (sdk, hand) = (dir.join(format!("{id}-sdk.mcap")), dir.join(format!("{id}-json.mcap")));
        let write_sdk = || {
            let mut r = McapRecorder::new(&sdk, &sc);
            records.replay_into(&mut r).expect("ticks");
            r.finish(&summary).expect("finish");
        };
        let write_hand = || {
            write_run_mcap(&hand, &data, &sc, &design.thresholds, &exit).expect("write");
        };
        write_sdk();
        write_hand();
        let kb = |p: &std::path::Path| std::fs::metadata(p).map_or(0, |m| m.len()) as f64 / 1e3;
        eprintln!(
            "{id}: {} ticks; run.mcap {:.1} kB (SDK, protobuf) vs {:.1} kB (hand-written JSON)",
            records.rows(),
            kb(&sdk),
            kb(&hand)
        );
        let name = id.replace('-', "_");
        g.bench_function(format!("{name}_sdk_live"), |b| b.iter(write_sdk));
        g.bench_function(format!("{name}_json_after"), |b| b.iter(write_hand));
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, mcap_writers);
criterion_main!(benches);
