//! seaway-sim: the navigation environment (docs/design/spec.md section 5, paper eqs. 7–16).
//!
//! - [`scenario`]: the scenario file (own ship, voyage, time, traffic, reward, observation),
//!   its validation and the paper's three cases;
//! - [`currents`]: monthly climatologies, bilinear in space and linear in time, the embedded
//!   monsoon model, CSV loading;
//! - [`traffic`]: the other vessels, played back from embedded and generated tracks;
//! - [`motion`]: the own ship's update; [`safety`]: DCPA/TCPA, the safe distance, the paper's
//!   safety term, COLREGs encounter types; [`reward`]: the reward cases and the curriculum;
//! - [`env`](mod@env): `NavEnv`, one voyage, and the `World` (land, currents, traffic, fuel model) that
//!   copies share; [`render`]: the traffic image and scene pictures;
//! - [`gym`]: the Gymnasium-style `Env` trait, spaces and wrappers; [`vec_env`]: the vectorised
//!   environment (copies stepped in parallel, auto-reset, the curriculum's episode counter);
//! - [`guide`]: the `plan` action mode, where an action corrects the least-fuel plan;
//!   [`shield`]: the safety filter that keeps a command clear of the vessels in view;
//! - [`route`]: the shortest sea route around land; [`optimal`]: the least-fuel voyage
//!   (weather routing) the `optimal` reference policy sails; [`policy`]: the `Policy` trait
//!   and the reference policies.

/// The environment's dynamics version: a run trained under another cannot resume or be reused.
/// 1 → 2: the fuel model is fed the distance over its records' interval, not the step's own.
pub const ENV_VERSION: u32 = 2;

pub mod currents;
pub mod env;
pub mod guide;
pub mod gym;
pub mod motion;
pub mod optimal;
pub mod policy;
pub mod render;
pub mod reward;
pub mod route;
pub mod safety;
pub mod scenario;
pub mod shield;
pub mod traffic;
pub mod vec_env;
