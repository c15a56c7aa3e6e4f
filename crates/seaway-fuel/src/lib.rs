//! seaway-fuel: the fuel consumption module (docs/design/spec.md section 3, paper "Fuel Consumption
//! Prediction").
//!
//! [`synth`] generates realistic hourly operational records from physics, calibrated on EU MRV;
//! [`records`] reads and writes them (and users' own) as CSV; [`features`] is the one encoder of
//! the paper's 86 features (and the physics-consistent variant) that every model and the
//! environment share; [`models`] fits and predicts the main GBDT and the comparison set;
//! [`eval`] splits by vessel and time and computes MAE, RMSE and R²; [`compare`] makes the
//! paper's Table 1: every model on every split.

pub mod compare;
pub mod depth_limited;
pub mod eval;
pub mod features;
pub mod flat_forest;
pub mod models;
pub mod physics;
pub mod records;
pub mod ship;
pub mod synth;

pub use features::{FeatureEncoder, FeatureMode};
pub use models::{FuelModel, ModelKind, TrainedModel};
pub use records::Record;
pub use ship::FuelShipType;
