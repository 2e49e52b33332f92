//! scratch
use flatbed::record::Records;
use flatbed::scenario;
use flatbed::toml_path::KeyPath;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = &args[1];
    let id = &args[2];
    let system = flatbed::systems::find(id).unwrap();
    let mut sc = scenario::builtin(system).unwrap();
    let mut i = 3;
    while i + 1 < args.len() {
        let k = &args[i];
        let v: f64 = args[i + 1].parse().unwrap();
        if k == "seed" { sc.seed = v as u64; } else if k == "nofault" { sc.faults.clear(); }
        else if k == "onset" { sc.faults[0].profile.onset_s = v; }
        else if k == "amp" { sc.faults[0] = flatbed::scenario::FaultSection::step(&sc.faults[0].target.clone(), flatbed_physics::FaultKind::Additive, v, sc.faults[0].onset_s()); }
        else if k == "duration" { sc.duration_s = v; }
        else if k == "dstart" { sc.ftc.decision_start_s = v; }
        else if k == "win" { sc.ftc.isolation_window_s = v; }
        else {
            sc = sc.with_value(system, &KeyPath::parse(k).unwrap(), toml::Value::Float(v)).unwrap();
        }
        i += 2;
    }
    if mode == "rep" {
        let rep = flatbed::experiments::reproduce(system, &sc, &flatbed::scenario::Fidelity::analytical()).unwrap();
        println!("{}", rep.render_text());
        for e in &rep.experiments { println!("delays {:?}\nest {:?}\nexit {:?}", e.detection_delay_s, e.estimated_size, e.exit); }
        for r in &rep.reconfiguration { println!("{r:?}"); }
        return;
    }
    let design = flatbed::runner::design_for(&sc, None).unwrap();
    println!("thresholds {:?}", design.thresholds.values);
    let mut rec = Records::default();
    let s = flatbed::runner::run(&sc, &design, &mut rec).unwrap();
    println!("exit {} det {:?} iso {} fired {:?} fail {} reconf {:?} est {:?}", s.exit, s.detection_t_s, s.isolated, s.fired_after_onset, s.flat_map_failures, s.reconfiguration, s.fault_estimate);
    println!("peak before {:?}\npeak after {:?}", s.peak_normalized_before_onset, s.peak_normalized_after_onset);
    for t in &s.tracking { println!("  {} rms {:.4} final {:.4}", t.state, t.rms, t.final_abs_error); }
    let every: usize = std::env::var("EVERY").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    if every == 0 { return; }
    let ts = rec.t();
    let nx = rec.header.states.len().min(3);
    let nr = rec.header.residuals.len();
    for row in (0..ts.len()).step_by(every) {
        let x: Vec<String> = (0..nx).map(|k| format!("{:.3}/{:.3}", rec.true_at(row, k), rec.reference_at(row, k))).collect();
        let r: Vec<String> = (0..nr).map(|i| if std::env::var("RAW").is_ok() { format!("{:.3e}", rec.residual_at(row, i)) } else { format!("{:.2}", rec.normalised_at(row, i)) }).collect();
        println!("{:6.2} {} | {}", ts[row], x.join(" "), r.join(" "));
    }
}
