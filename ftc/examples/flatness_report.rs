//! Candidate flat outputs of the three-tank and the quadrotor: every subset of NU states tested
//! with the numeric flatness test (rank of the jet map's Jacobian at sampled points), then the
//! singular configurations a random sample never hits, tested explicitly.
//!
//! Run with `cargo run --release -p flatbed-ftc --example flatness_report` (add `-- --all` for
//! every quadrotor row).

use flatbed_ftc::analysis::{
    CandidateTable, FlatnessSettings, Outputs, Region, Sample, StateSubset, candidate_table,
    check_points,
};
use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_ftc::models::three_tank::{ThreeTank, ThreeTankParams};
use flatbed_ftc::{AnalysisError, Model};
use std::time::Instant;

fn main() -> Result<(), AnalysisError> {
    let all = std::env::args().any(|a| a == "--all");

    // Three-tank: levels ordered x1 > x3 > x2 > 0 in the whole box (one regime of the roots).
    let tank = ThreeTank(ThreeTankParams::default());
    let region = Region {
        x_min: [0.40, 0.05, 0.25],
        x_max: [0.55, 0.20, 0.38],
        u_min: [1e-5, 1e-5],
        u_max: [1e-4, 1e-4],
        u_rate_max: [1e-6, 1e-6],
    };
    let settings = FlatnessSettings::default();
    let t = Instant::now();
    let table = candidate_table(&tank, &region, &settings, &[])?;
    println!(
        "three-tank, {:?} (x in m, u in m³/s):\n{table}",
        t.elapsed()
    );
    let alpha = StateSubset::<3, 2>::new([0, 2])?;
    let equal = Sample::at_rest([0.4, 0.1, 0.4], [5e-5, 5e-5]);
    let c = check_points(&tank, &alpha, 2, &[equal], settings.rank_tolerance)?;
    println!(
        "(x1, x3) at x1 = x3: {} (the derivative of √|x1 − x3| is unbounded)\n",
        verdict(c.holding)
    );

    // Quadrotor: 495 subsets of 4 of the 12 states.
    let quad = Quadrotor(QuadrotorParams::default());
    let region = Region {
        x_min: [
            -5.0, -5.0, 1.0, -2.0, -2.0, -2.0, -3.0, -0.5, -0.5, -1.0, -1.0, -1.0,
        ],
        x_max: [5.0, 5.0, 10.0, 2.0, 2.0, 2.0, 3.0, 0.5, 0.5, 1.0, 1.0, 1.0],
        u_min: [2.0, -2.0, -2.0, -2.0],
        u_max: [10.0, 2.0, 2.0, 2.0],
        u_rate_max: [1.0; 4],
    };
    let settings = FlatnessSettings {
        max_order: 4,
        samples: 6,
        ..FlatnessSettings::default()
    };
    let t = Instant::now();
    let table = candidate_table(&quad, &region, &settings, &[])?;
    println!(
        "quadrotor, {} candidates in {:?} (orders ≤ {}, {} samples):",
        table.rows.len(),
        t.elapsed(),
        settings.max_order,
        settings.samples
    );
    if all {
        println!("{table}");
    } else {
        let shown = CandidateTable {
            rows: table
                .rows
                .iter()
                .filter(|r| r.is_flat() || r.label == "(x, y, z, theta)")
                .cloned()
                .collect(),
        };
        println!("{shown}");
        let rejected = table.rows.iter().filter(|r| !r.is_flat()).count();
        println!("… and {rejected} subsets not flat in all (--all lists them)");
    }
    let z = StateSubset::<12, 4>::new([idx::X, idx::Y, idx::Z, idx::PSI])?;
    let mut x = [0.0; 12];
    x[idx::Z] = 5.0;
    let free_fall = Sample::at_rest(x, [0.0; 4]);
    let hover = Sample::at_rest(x, [quad.0.mass_kg * quad.0.g_m_s2, 0.0, 0.0, 0.0]);
    for (name, s) in [("hover", hover), ("free fall (u1 = 0)", free_fall)] {
        let c = check_points(&quad, &z, 4, &[s], settings.rank_tolerance)?;
        println!(
            "{} at {name}: {}",
            z.label(&quad.state_names()),
            verdict(c.holding)
        );
    }
    Ok(())
}

fn verdict(holding: usize) -> &'static str {
    if holding == 1 { "regular" } else { "singular" }
}
