//! Campaign throughput (runs/s) on 1 and 2 threads: a slice of the default campaign (every 13th
//! run: fault-free and faulty runs, the faulty ones executed twice, with and without
//! reconfiguration). Parallel efficiency = throughput(2) / (2 × throughput(1)).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use flatbed::campaign::{self, Campaign, RunSpec};
use std::path::Path;

fn throughput(c: &mut Criterion) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/campaigns/thresholds-under-mismatch.toml");
    let camp =
        Campaign::load(&file, &flatbed::systems::Registry::builtin()).expect("default campaign");
    let ths = campaign::thresholds(&camp).expect("thresholds");
    let runs: Vec<RunSpec> = camp.runs.iter().step_by(13).cloned().collect();
    let mut g = c.benchmark_group("campaign");
    g.sample_size(10);
    g.throughput(Throughput::Elements(runs.len() as u64));
    for jobs in [1, 2] {
        g.bench_function(format!("{}_runs_{jobs}_threads", runs.len()), |b| {
            b.iter(|| {
                campaign::execute(&camp, &ths, &runs, Some(jobs), &|row| {
                    std::hint::black_box(row);
                })
                .expect("execute")
            });
        });
    }
    g.finish();
}

criterion_group!(benches, throughput);
criterion_main!(benches);
