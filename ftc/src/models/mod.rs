//! The analytical models the FTC layer is designed on, with their flat-output sets. The
//! higher-fidelity plants in `flatbed-physics` use the same parameter structs, so there is one
//! source of truth for f(x, u) and its parameters.

pub mod car;
pub mod ducted_fan;
pub mod quadrotor;
pub mod quadrotor_flat;
pub mod quadrotor_full;
pub mod three_tank;
