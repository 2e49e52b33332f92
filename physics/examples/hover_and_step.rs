//! The two fidelities side by side: the analytical quadrotor and the Rapier rigid body hovering
//! at 1 m, then a 10 % thrust step for 2 s — printing height and vertical speed, where the motor
//! lag of the rigid body shows as a delayed climb.
//!
//! Run: `cargo run --release -p flatbed-physics --example hover_and_step`

use flatbed_ftc::models::quadrotor::{Quadrotor, QuadrotorParams, idx};
use flatbed_physics::{AnalyticalPlant, Plant, RapierQuadParams, RapierQuadrotor};
use nalgebra::SVector;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = QuadrotorParams::default();
    let mut x0 = SVector::<f64, 12>::zeros();
    x0[idx::Z] = 1.0;
    let mut analytical = AnalyticalPlant::new(Quadrotor(model), x0, 1e-3);
    let mut rigid = RapierQuadrotor::new(RapierQuadParams::default(), &x0)?;
    let weight = model.mass_kg * model.g_m_s2;
    println!(
        "{:>6} {:>12} {:>12} {:>12} {:>12}",
        "t s", "z analyt. m", "z rapier m", "vz analyt.", "vz rapier"
    );
    for k in 0..=300 {
        let t = k as f64 * 0.01;
        let thrust = if t >= 1.0 { 1.1 * weight } else { weight };
        let u = SVector::<f64, 4>::new(thrust, 0.0, 0.0, 0.0);
        if k % 25 == 0 {
            let (a, r) = (analytical.state(), rigid.state());
            println!(
                "{t:>6.2} {:>12.5} {:>12.5} {:>12.5} {:>12.5}",
                a[idx::Z],
                r[idx::Z],
                a[idx::VZ],
                r[idx::VZ]
            );
        }
        analytical.step(&u, 0.01)?;
        rigid.step(&u, 0.01)?;
    }
    Ok(())
}
