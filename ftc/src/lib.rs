//! # flatbed-ftc
//!
//! What runs on the vehicle's computer in flatbed: flat systems and their flat-output sets,
//! polynomial trajectories, derivative estimation (high-gain observer + low-pass filter), LQR,
//! residuals (parity equations), thresholds and decision rules, isolation against a signature
//! table, fault-size estimation and reconfiguration (fault hiding). It depends on no simulator,
//! renderer or logger.
//!
//! Units are SI throughout: levels in m, flows in m³/s, time in s, angles in rad.
//!
//! ```
//! use flatbed_ftc::models::three_tank::{AlphaSet, ThreeTankParams};
//! use flatbed_ftc::{FlatOutputSet, Jet};
//!
//! // The flat map of z_α = (x1, x3) at rest: x2 and the pump flows that hold the levels.
//! let alpha = AlphaSet(ThreeTankParams::default());
//! let p = alpha.reverse(&Jet::<2, 3>::from_row_slice(&[0.5, 0.0, 0.0, 0.4, 0.0, 0.0])).unwrap();
//! assert!(p.x[1] < 0.4 && p.u[0] > 0.0);
//! ```

pub mod analysis;
pub mod controller;
pub mod decision;
pub mod error;
pub mod estimator;
pub mod flat;
pub mod forward;
pub mod jet;
pub mod lqr;
pub mod models;
pub mod monitor;
pub mod residuals;
pub mod signature;
pub mod thresholds;
pub mod trajectory;

pub use analysis::{
    CandidateSensor, CandidateTable, DisturbanceChannel, DisturbanceReport, FlatnessReport,
    FlatnessSettings, IsolabilityReport, NumericFlatSet, Outputs, Region, StateSubset,
    StructuralModel, UnknownInputs, candidate_table, test_flatness,
};
pub use controller::{DelayMargin, LqrController, LqrWeights, Transfer};
pub use decision::{DecisionParams, DecisionRule, Detector, FalseAlarmTarget, FalseAlarms};
pub use error::{AnalysisError, DesignError, FlatError, ForwardError};
pub use estimator::{DerivativeEstimator, EstimatorTuning};
pub use flat::{FlatOutputSet, FlatPoint, FlatSet, Model, Scalar};
pub use forward::{
    AddedRate, JetPerturbation, TimeSeries, forward_jet, perturbed_jet, series_value, time_series,
};
pub use jet::Jet;
pub use monitor::{
    FaultEstimate, FtcLayer, FtcSettings, IsolationRule, Protection, ReconfigMethod,
    Reconfiguration, Strategy, StrategyBand,
};
pub use residuals::{FaultHypothesis, FaultSite, Measured, ResidualSpec};
pub use signature::{Expect, Isolation, SignatureTable, signed_log_evidence};
pub use thresholds::ThresholdSet;
pub use trajectory::Polynomial;
