//! A higher-fidelity quadrotor: one Rapier rigid body driven by four rotors.
//!
//! # Frames and conventions
//! - World frame: z up, gravity (0, 0, −g); the ground is a fixed cuboid whose top face is z = 0.
//! - Body frame: origin at the centre of mass, z along the rotor axes (thrust direction).
//! - Angles as in the analytical model (`flatbed_ftc::models::quadrotor`):
//!   world_from_body = Rz(ψ)·Rx(−φ)·Ry(−θ); at ψ = 0 the thrust direction is
//!   (−sin θ, cos θ·sin φ, cos θ·cos φ). Body rates Ω = Wη·η̇ (see [`euler`]).
//! - Rotors (thesis eq. 3.13–3.14): rotor 1 at (0, l, 0), rotor 2 at (l, 0, 0), rotor 3 at
//!   (0, −l, 0), rotor 4 at (−l, 0, 0) in the body frame, so that τ_θ = (f2 − f4)·l and
//!   τ_φ = (f3 − f1)·l drive +θ̈ and +φ̈; rotors 1 and 3 spin counter-clockwise seen from above,
//!   2 and 4 clockwise, so τ_ψ = d·(−ω1² + ω2² − ω3² + ω4²).
//! - Numbers: f64 throughout (`rapier3d-f64`). In f32 a position of a few metres has a
//!   resolution of 0.24–0.48 µm, as large as one solver substep's displacement at hover
//!   (v·h/n ≈ 1 mm/s · 0.25 ms), so the integration rounded the slow drifts away: trajectories
//!   differed by ≈ 2 mm between any two substep counts (also 8 against 16), ten times the
//!   position sensor's σ/10, and did not converge.
//!
//! # One physics step (length `physics_dt_s`, default 1 ms)
//! 1. The [`Mixer`] turns the held inputs (u1, ψ̈, θ̈, φ̈) and the current angles and rates into
//!    saturated rotor speed commands.
//! 2. Motors: ω ← ω + (ω_cmd − ω)·(1 − e^(−h/τ_m)) (exact for the first-order lag), or ω = ω_cmd.
//! 3. Wind gusts advance (exact Gauss–Markov update).
//! 4. Forces are reset, then each rotor's thrust e_i·k·ω_i² along body z is applied at the
//!    rotor's world position, the reaction torques ±e_i·d·ω_i² about body z and the drag force
//!    at the centre of mass (e_i: rotor effectiveness).
//! 5. Rapier steps; then non-finite states, a hard landing and a flip end the run.
//!
//! ```
//! use flatbed_physics::{Plant, RapierQuadParams, RapierQuadrotor};
//! use nalgebra::SVector;
//!
//! let p = RapierQuadParams::default();
//! let hover = SVector::<f64, 4>::new(p.hover_thrust_n(), 0.0, 0.0, 0.0);
//! let mut quad = RapierQuadrotor::hovering(p, 1.0).unwrap();
//! quad.step(&hover, 0.01).unwrap(); // 10 Rapier steps of 1 ms
//! assert!((quad.state()[2] - 1.0).abs() < 1e-4);
//! assert!((quad.range_to_ground_m().unwrap() - 1.0).abs() < 1e-3);
//! quad.set_rotor_effectiveness(0, 0.7); // rotor 1 loses 30 % of its thrust
//! ```

pub mod euler;
mod mixer;
mod params;
mod plant;

pub use mixer::{Mixer, REACTION_SIGN, rotor_positions_body};
pub use params::{DragParams, RapierQuadParams, WindParams};
pub use plant::{RapierQuadrotor, RotorLoss};
