//! What a user's own system needs, in one import: `use flatbed::prelude::*;` brings the system
//! description ([`FlatSystem`], with its sizes documented there), the model and flat-output set
//! traits of the FTC layer, the scenario checks, the registry and the command line
//! ([`main_with`]), and the crates a model is written with ([`nalgebra`], [`num_dual`] for
//! automatic differentiation beyond [`Scalar`]). `examples/custom_system.rs` is a whole system
//! written against it.
//!
//! [`FlatOutputSet`] and [`FlatSet`] can both be in scope: the object-safe [`FlatSet`] adds only
//! `output` and `output_jacobian`, so `set.reverse(…)` and `set.name()` are never ambiguous.

pub use crate::cli::main_with;
pub use crate::closed_loop::StateCheck;
pub use crate::scenario::{
    FaultSection, FieldError, KeyRange, Scenario, check_positive, check_range,
};
pub use crate::scene::{SceneSpec, Vessels};
pub use crate::systems::{
    FidelityInfo, FlatSystem, MismatchKey, PlantTarget, Registry, Typed, Variation, check_weights,
};
pub use anyhow::{Result, bail};
pub use flatbed_ftc::{
    FlatError, FlatOutputSet, FlatPoint, FlatSet, Jet, LqrController, LqrWeights, Model,
    Polynomial, Scalar,
};
pub use flatbed_physics::{FaultKind, Plant, PlantFailure};
pub use nalgebra::{self, SVector, Vector1, Vector2};
pub use num_dual;
pub use serde::{Deserialize, Serialize};
