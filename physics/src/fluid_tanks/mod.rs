//! A higher-fidelity three-tank process: water columns with inertia in the pipes, vessels as
//! parry3d shapes, tank heights with overflow and running dry, lagged pumps, leaks and clogs.
//!
//! # Equations
//! Volumes V_i with levels h_i = h(V_i) from the vessel's level ↔ volume table ([`Vessel`]):
//!
//! ```text
//! V̇1 = qp1 − Q13 − ql1,   V̇2 = qp2 + Q32 − Q20 − ql2,   V̇3 = Q13 − Q32 − ql3
//! (L/(g·A))·Q̇ = Δh − k·Q·|Q|,   k = 1/(2g·(c·a·Sn)²)        (each pipe: unsteady Bernoulli)
//! Δh13 = h1 − h3,  Δh32 = h3 − h2,  Δh20 = h2
//! q̇p = (sat(u) − qp)/τp,   ql_i = a_leak,i·√(2g·h_i)
//! ```
//! At steady state Q = c·a·Sn·sgn(Δh)·√(2g|Δh|), exactly `ThreeTankParams::orifice_flow` (c: clog
//! factor, 1 when clean). With `pipe_inertia: false` or L = 0 a pipe's flow is that algebraic
//! value; with `pump_lag: false` qp = sat(u). Tank 2's outlet cannot flow backwards (Q20 ≥ 0).
//!
//! # Limits
//! Each internal RK4 step ends by checking the volumes. By default
//! ([`AtLimits::Fail`]) a volume above the vessel's capacity ends the run with
//! `PlantFailure::Overflowed`, a negative one (an outflow larger than what the tank held) with
//! `PlantFailure::RanDry`, like the analytical plant's level check. With [`AtLimits::Clip`] the
//! water spills instead (counted as overflow) and a negative volume is set to 0 (the missing
//! volume is counted, and the time with an empty tank). Non-finite values end the run with
//! `PlantFailure::Diverged`.
//!
//! ```
//! use flatbed_physics::fluid_tanks::Pipe;
//! use flatbed_physics::{FluidColumnTanks, FluidTanksParams, Plant};
//!
//! let p = FluidTanksParams::default();
//! let ss = p.tank.steady_state_alpha(0.5, 0.4).unwrap();
//! let mut tanks = FluidColumnTanks::new(p, &ss.x, &ss.u).unwrap();
//! tanks.step(&ss.u, 10.0).unwrap();
//! assert!((tanks.state() - ss.x).amax() < 1e-9);
//! tanks.set_clog_factor(Pipe::P13, 0.5); // the pipe 1 → 3 half blocked
//! tanks.set_leak_area_m2(2, 1e-6); // a small hole in tank 3
//! ```

mod params;
mod plant;
mod vessel;

pub use params::{AtLimits, FluidTanksParams, PipeParams, VesselShape};
pub use plant::{FluidColumnTanks, Pipe};
pub use vessel::Vessel;
