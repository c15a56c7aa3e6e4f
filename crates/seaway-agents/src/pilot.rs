//! `pilot`, seaway's recommended navigator (beyond the paper): PPO whose action corrects the
//! least-fuel plan (`action.mode = "plan"`, [`seaway_sim::guide`]).
//!
//! Why this shape (docs/notes/agents.md has the measurements): the paper's agents learn the
//! whole voyage from the reward and burn half as much again as the plan, arriving hours early;
//! the plan is blind to the traffic. Here the plan does what a plan does well (track, speeds,
//! the deadline) and the agent learns only what it cannot: when and how far to give way.
//! It trains with
//! - the plan timed to reach the destination at the deadline ([`PLAN_MARGIN_MIN`]), corrections of up to the
//!   ship's turn and [`SPEED_RANGE_KN`], and a dead band ([`DEADBAND`]) so that "no correction"
//!   is an action a Gaussian policy can take;
//! - the time left to the deadline and the [`THREATS`] riskiest vessels (bearing, range, DCPA,
//!   TCPA) in the state, beside the paper's nine values, the plan's command and the image;
//! - potential-based progress (haste does not pay) and a discount [`GAMMA`] that sees the
//!   whole voyage;
//! - shaping terms ([`shaping`]): fuel weighed [`FUEL_WEIGHT`] times, the risks summed over the
//!   vessels in view, a charge per close-quarters situation, per near miss within
//!   [`NEAR_MISS_NM`] during a step, per late step and per casualty, and one per step for
//!   the turn off the plan ([`TURN_WEIGHT`]);
//! - a narrow first exploration ([`LOG_STD_INIT`]): the plan is already a good voyage;
//! - the safety filter on its command ([`SHIELD_MARGIN`]), which the policy learns beside.
//!
//! It is judged, like every method, by the paper's reward.

use crate::train::AgentConfig;
use seaway_sim::reward::Shaping;
use seaway_sim::scenario::{ActionMode, Scenario};

/// The plan reaches the destination this many minutes before the deadline: none. Time lost
/// giving way is made up by the guide's pace, and the safety filter gives way only where the
/// deadline stays within reach, the turn back included; the arrival circle (ω_f = 1 nm, some
/// 5 min) is the last step's slack. With 10 min the plan alone burned 21.85 t in case 1 (21.70
/// timed to the deadline, the least-fuel plan 21.59) and the trained pilot about the planner's
/// 22.25 (22.19–22.29 t on four trainings); timed to the deadline, six trainings burned 22.10 t
/// on 60 held-out realisations each, none late (docs/notes/agents.md).
pub const PLAN_MARGIN_MIN: f64 = 0.0;

/// The largest speed correction, kn. Slowing down or speeding up costs fuel as speed cubed;
/// a turn costs only the distance, so the speed range is narrow. With ±1 kn one seed of the
/// 46-h voyage learned to idle early and let the pace hurry it late (54.2 t against its
/// siblings' 51.6–52.0) and one of case 1 met 6.2 close-quarters situations to its siblings'
/// 1.4 and 3.4; ±0.5 kn met 17 of the full plan's 21 claims against ±1 kn's 16
/// (docs/notes/agents.md).
pub const SPEED_RANGE_KN: f64 = 0.5;

/// Corrections within this fraction of their range are none.
pub const DEADBAND: f64 = 0.1;

/// Vessels described in the state (`observation.threats`).
pub const THREATS: usize = 3;

/// The discount per 10-minute step: a 21-h voyage is 126 steps, a 46-h one 276. With the
/// paper's 0.99 the last hour's fuel counts a third of the first's, and the policy learned to
/// idle early and hurry late, which burns more (docs/notes/agents.md).
pub const GAMMA: f64 = 0.999;

/// The fuel term's weight: without it, giving way wide of every vessel costs less reward than
/// the risk it removes, and the fuel rises above the planner's.
pub const FUEL_WEIGHT: f64 = 6.0;

/// Charged per near miss (`reward.shaping.near_miss_weight`, times `(1 − d/NEAR_MISS_NM)²`).
/// Collisions are judged at a step's end, once in about seventy training voyages; the charge
/// teaches from the near misses around them: on 20 held-out realisations per run it took
/// cases 1 and 3 from one collision in 60 voyages to none; 30 (with a 5-min margin) had two
/// groundings and two collisions in case 2's 60, against one grounding at 10
/// (docs/notes/agents.md).
pub const NEAR_MISS_WEIGHT: f64 = 10.0;

/// The near-miss radius, nm.
pub const NEAR_MISS_NM: f64 = 1.0;

/// Charged per step for the heading correction sailed (`reward.shaping.turn_weight`, times
/// `|Δψ| / max_turn_deg`). Without it the policy turns off the plan where nothing needs it
/// (on a realisation where it met no close-quarters situation, seed 1 of case 1 sailed 1.2 nm
/// further than seed 2 and burned 0.36 t more); with it case 1 burned 22.10 t over 180
/// held-out voyages against 22.28 t, at the same one collision (docs/notes/agents.md).
pub const TURN_WEIGHT: f64 = 0.5;

/// The safety filter's margin (`action.shield_margin`, [`seaway_sim::shield`]), in safe
/// distances, in training and judging alike: the command is checked against the vessels in
/// view, on their reports (over the step also with the course turned 15° either way) and their
/// last displacement, and against land, and where it falls short the nearest clear command of
/// a small set is sailed. The records of sessions 13 and 14 met no casualty in 540 voyages each
/// on 60 held-out realisations per case (the pilot without it: 1 and 3 collisions in cases 1 and
/// 2); a first version of the filter trained at 1.0 collided in 4 of case 2's 180 voyages (1.25:
/// 2) and burned 0.1 t less in case 1 (docs/notes/agents.md).
pub const SHIELD_MARGIN: f64 = 1.25;

/// log σ of the first policy, in the action space's unit scale (σ ≈ 0.22).
pub const LOG_STD_INIT: f32 = -1.5;

/// The training terms beyond the paper's reward.
pub fn shaping() -> Shaping {
    Shaping {
        fuel_weight: FUEL_WEIGHT,
        // The paper's mean risk stays; the sum does the teaching (the mean rewards company).
        safety_weight: 1.0,
        risk_sum_weight: 10.0,
        close_quarters_penalty: 1.0,
        late_step_penalty: 5.0,
        // The fuel weight makes a tonne cost 9 of reward; the paper's 30 for a collision would
        // then be worth about 3 t. 100 in all.
        casualty_extra: 70.0,
        near_miss_weight: NEAR_MISS_WEIGHT,
        near_miss_nm: NEAR_MISS_NM,
        turn_weight: TURN_WEIGHT,
    }
}

/// `scenario` as `pilot` trains in it, with the agent's discount `gamma`.
pub fn scenario(mut s: Scenario, gamma: f64) -> Scenario {
    s.action.mode = ActionMode::Plan;
    s.action.plan_margin_min = PLAN_MARGIN_MIN;
    s.action.speed_range_kn = SPEED_RANGE_KN;
    s.action.deadband = DEADBAND;
    s.observation.time_to_deadline = true;
    s.observation.threats = THREATS;
    s.reward.progress_discount = Some(gamma);
    s.reward.shaping = shaping();
    s.action.shield_margin = SHIELD_MARGIN;
    s
}

/// PPO's navigation settings as `pilot` trains (`agent` must be PPO's; other algorithms are
/// left as they are and `false` returned).
pub fn agent(agent: &mut AgentConfig) -> bool {
    match agent {
        AgentConfig::Ppo(c) => {
            c.log_std_init = LOG_STD_INIT;
            c.gamma = GAMMA;
            true
        }
        _ => false,
    }
}
