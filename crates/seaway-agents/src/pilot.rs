//! `pilot`, seaway's recommended navigator (beyond the paper): PPO whose action corrects the
//! least-fuel plan (`action.mode = "plan"`, [`seaway_sim::guide`]).
//!
//! Why this shape (docs/notes/agents.md has the measurements): the paper's agents learn the
//! whole voyage from the reward and burn half as much again as the plan, arriving hours early;
//! the plan is blind to the traffic. Here the plan does what a plan does well (track, speeds,
//! the deadline) and the agent learns only what it cannot: when and how far to give way.
//! Trained with
//! - potential-based progress (`reward.progress_discount` = γ), so that haste does not pay;
//! - the time left to the deadline in the state, and the plan's command;
//! - a safety term [`SAFETY_WEIGHT`] times the paper's, and [`CLOSE_QUARTERS_PENALTY`] for each
//!   close-quarters situation it enters, so that giving way is worth its fuel;
//! - a narrow first exploration ([`LOG_STD_INIT`]): the plan is already a good voyage.
//!
//! It is judged, like every method, by the paper's reward.

use crate::train::AgentConfig;
use seaway_sim::scenario::{ActionMode, Scenario};

/// The safety term's weight in training (the paper's: 1).
pub const SAFETY_WEIGHT: f64 = 10.0;

/// Charged for each close-quarters situation as it begins.
pub const CLOSE_QUARTERS_PENALTY: f64 = 1.0;

/// log σ of the first policy, in the action space's unit scale (σ ≈ 0.22: about 7° of
/// heading and 0.4 kn of speed correction).
pub const LOG_STD_INIT: f32 = -1.5;

/// `scenario` as `pilot` trains in it, with the agent's discount `gamma`.
pub fn scenario(mut s: Scenario, gamma: f64) -> Scenario {
    s.action.mode = ActionMode::Plan;
    s.observation.time_to_deadline = true;
    s.reward.progress_discount = Some(gamma);
    s.reward.safety_weight = SAFETY_WEIGHT;
    s.reward.close_quarters_penalty = CLOSE_QUARTERS_PENALTY;
    s
}

/// PPO's navigation settings as `pilot` trains (`agent` must be PPO's; other algorithms are
/// left as they are and `false` returned).
pub fn agent(agent: &mut AgentConfig) -> bool {
    match agent {
        AgentConfig::Ppo(c) => {
            c.log_std_init = LOG_STD_INIT;
            true
        }
        _ => false,
    }
}
