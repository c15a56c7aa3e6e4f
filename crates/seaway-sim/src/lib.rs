//! seaway-sim: the navigation environment (docs/design/spec.md section 5, paper eqs. 7–16).
//!
//! Built so far: [`currents`] (monthly climatologies, bilinear in space and linear in time,
//! the embedded monsoon model, CSV loading), [`safety`] (DCPA/TCPA, the safe distance, the
//! paper's safety term, COLREGs encounter types), [`reward`] (the reward cases and the
//! shrinking-threshold curriculum) and [`motion`] (the own ship's update).

/// The environment's dynamics version: a run trained under another cannot resume or be reused.
/// 1 → 2: the fuel model is fed the distance over its records' interval, not the step's own.
pub const ENV_VERSION: u32 = 2;

pub mod currents;
pub mod env;
pub mod gym;
pub mod motion;
pub mod policy;
pub mod render;
pub mod reward;
pub mod safety;
pub mod scenario;
pub mod traffic;
pub mod vec_env;
