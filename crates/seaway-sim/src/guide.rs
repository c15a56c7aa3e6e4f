//! The `plan` action mode (`action.mode = "plan"`, beyond the paper): an agent's action
//! corrects the least-fuel plan instead of steering from scratch.
//!
//! An open-loop plan is the cheapest way to make the voyage and sails blind through the
//! traffic; a policy that learns everything from the paper's reward burns 50 % more than it
//! (docs/results.md). Here the plan is the base: each step the [`PlanGuide`] gives the heading
//! change and speed through water that keep the ship on the plan's track and time, and the
//! agent adds its correction. A zero action sails the plan; a turn to give way is undone by
//! the guide steering back for the plan's next waypoint, and the time lost is made up by
//! [`PlanGuide::command`]'s pace, which spreads it evenly over the rest of the voyage (the
//! cheapest way to catch up when fuel rises faster than speed).

use crate::currents::Current;
use crate::env::{lengths_to_end_nm, way_touches_land, Action, World, GROUNDING_SAMPLE_NM};
use crate::motion::OwnShipState;
use crate::optimal::sail::{crab_heading_deg, sail, Follower};
use crate::optimal::{plan_voyage, PlanError, PlanOptions, VoyagePlan};
use crate::scenario::Scenario;
use seaway_core::geo::{angle_diff_deg, LatLon};
use seaway_core::land::LandMask;

/// The pace's bounds: the schedule's speed is scaled by at most this much either way.
const PACE_MIN: f64 = 0.8;
const PACE_MAX: f64 = 1.3;

/// Below this distance left in the plan's voyage, the schedule's speed is kept as it is: the
/// ratio of two small distances says nothing.
const PACE_FLOOR_NM: f64 = 1.0;

/// Follows a voyage plan with a pace: the plan's follower, and how far the plan had still to
/// sail at the start of each of its steps.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanGuide {
    follower: Follower,
    /// Distance along the track still to sail at the start of each step of the plan's own
    /// voyage, nm, measured as [`PlanGuide::command`] measures the ship's.
    pace_nm: Vec<f64>,
    /// The track's length from each of its waypoints to the destination, nm.
    rest_nm: Vec<f64>,
    /// The plan's own voyage in the world without traffic: its fuel (t) and steps.
    pub fuel_t: f64,
    pub steps: usize,
}

impl PlanGuide {
    /// Plans the least-fuel voyage of `world` that reaches the destination itself
    /// `action.plan_margin_min` before the deadline, and sails it once to learn its pace.
    ///
    /// The optimiser's margin is to the arrival circle (ω_f around the destination), where
    /// the environment's arrival begins; a plan timed to the circle ends its last step on it,
    /// ω_f short of the destination, and the paper's reward pays progress to the destination.
    /// So the time to sail ω_f at the last speed of a plan with the bare margin is added to it.
    /// Two plans are made with that, and the cheaper kept: a fresh search, and the speeds alone
    /// planned again along the least-fuel plan's own track (the optimiser's refinement is a
    /// local search: on case 2 the fresh search with a 10-min margin burned 2.5 % more than
    /// the least-fuel plan, its own track re-timed 0.9 %: 51.26 t against 50.78).
    pub fn plan(world: &World) -> Result<PlanGuide, PlanError> {
        let s = &world.scenario;
        let margin_s = s.action.plan_margin_min * 60.0;
        let (first, best) = rayon::join(
            || {
                plan_voyage(
                    world,
                    &PlanOptions {
                        margin_s,
                        ..PlanOptions::default()
                    },
                )
            },
            || plan_voyage(world, &PlanOptions::default()),
        );
        let (first, best) = (first?, best?);
        let last_kn = first
            .stw_schedule_kn
            .last()
            .copied()
            .unwrap_or(s.own_ship.stw_max_kn);
        let circle_s = s.curriculum.omega_final_nm / last_kn.max(s.own_ship.stw_min_kn) * 3600.0;
        let timed = PlanOptions {
            margin_s: margin_s + circle_s,
            ..PlanOptions::default()
        };
        let track: Vec<LatLon> = best
            .waypoints
            .iter()
            .map(|w| LatLon::new(w.lat_deg, w.lon_deg))
            .collect();
        let (fresh, retimed) = rayon::join(
            || plan_voyage(world, &timed),
            || {
                plan_voyage(
                    world,
                    &PlanOptions {
                        fixed_track: Some(track),
                        ..timed.clone()
                    },
                )
            },
        );
        let plan = match (fresh, retimed) {
            (Ok(a), Ok(b)) => {
                if b.fuel_t < a.fuel_t {
                    b
                } else {
                    a
                }
            }
            (Ok(a), Err(_)) | (Err(_), Ok(a)) => a,
            (Err(e), Err(_)) => return Err(e),
        };
        Ok(PlanGuide::new(world, &plan))
    }

    /// The guide of `plan` in `world`.
    pub fn new(world: &World, plan: &VoyagePlan) -> PlanGuide {
        let mut follower = plan.follower();
        let rest_nm = lengths_to_end_nm(&follower.waypoints);
        let sailed = sail(world, &mut follower, true);
        follower.restart();
        let mut from = crate::env::initial_state(&world.scenario, &world.route).pos;
        let mut pace_nm = Vec::with_capacity(sailed.steps.len());
        for st in &sailed.steps {
            pace_nm.push(rest_of(&follower.waypoints, &rest_nm, st.waypoint, from));
            from = st.state.pos;
        }
        PlanGuide {
            follower,
            pace_nm,
            rest_nm,
            fuel_t: sailed.fuel_t,
            steps: sailed.steps.len(),
        }
    }

    /// The waypoint the follower steers for now.
    pub fn target(&self) -> LatLon {
        let w = &self.follower.waypoints;
        w[self.follower.next_waypoint().min(w.len() - 1)]
    }

    /// Back to the plan's first leg, for a new episode.
    pub fn restart(&mut self) {
        self.follower.restart();
    }

    /// The plan's command for step `k` from `state` (`cur` the current there and then): the
    /// follower's heading change, and its scheduled speed scaled by how far the ship has left
    /// to sail against how far the plan had at this step (clamped to [0.8, 1.3]; at the ship's
    /// top speed once the plan's own voyage is over). On the plan's own voyage the scale is
    /// exactly 1, and the command is the follower's to the bit.
    ///
    /// The follower steers straight for its waypoint; after a turn to give way that line can
    /// cross land (a dodge inside a cape, with the waypoint beyond it). Where it touches
    /// `mask` within [`LAND_LOOKAHEAD_NM`](crate::env::LAND_LOOKAHEAD_NM), the guide steers
    /// instead for the furthest point of the plan's track, back from the waypoint, that a
    /// straight line from the ship reaches clear of land.
    pub fn command(
        &mut self,
        s: &Scenario,
        mask: &LandMask,
        cur: Current,
        state: &OwnShipState,
        k: usize,
    ) -> Action {
        let mut a = self.follower.act(s, cur, state, k);
        if self.follower.is_planner_law() {
            // The planner's own law already sails for the deadline from wherever it is.
            return a;
        }
        let next = self.follower.next_waypoint();
        if let Some(p) = self.rejoin(mask, state.pos) {
            a.dpsi_deg = angle_diff_deg(
                state.heading_deg,
                crab_heading_deg(state.pos, p, a.stw_kn, cur),
            );
        }
        let left = rest_of(&self.follower.waypoints, &self.rest_nm, next, state.pos);
        a.stw_kn = match self.pace_nm.get(k) {
            Some(&p) if p > PACE_FLOOR_NM => a.stw_kn * (left / p).clamp(PACE_MIN, PACE_MAX),
            Some(_) => a.stw_kn,
            None => s.own_ship.stw_max_kn,
        };
        // Only the destination can be missed (a waypoint counts as passed once the ship is past
        // the line square to its leg), and only then is the ship past the plan's voyage, at
        // top speed, with its widest turn.
        let w = &self.follower.waypoints;
        if next + 1 < w.len() || k < self.pace_nm.len() {
            return a;
        }
        let dest = w[w.len() - 1];
        let o = &s.own_ship;
        let leg_h = s.time.step_min / 60.0;
        let side = a.dpsi_deg.signum();
        let r_at = |stw_kn: f64| turn_diameter_nm(stw_kn * leg_h, o.max_turn_deg) / 2.0;
        if a.dpsi_deg.abs() > o.max_turn_deg
            && inside_turn(state, dest, side, r_at(a.stw_kn), o.max_turn_deg)
        {
            // A turn for it at this speed would circle it for ever. Turn round slowly, so that
            // the circle is small; where it lies inside even that circle, the other way round,
            // the circle on the far side.
            a.stw_kn = o.stw_min_kn;
            if inside_turn(state, dest, side, r_at(a.stw_kn), o.max_turn_deg) {
                a.dpsi_deg = -side * o.max_turn_deg;
            }
        }
        a
    }
}

impl PlanGuide {
    /// Where to steer from `pos` when the straight way to the follower's waypoint touches
    /// land within [`LAND_LOOKAHEAD_NM`](crate::env::LAND_LOOKAHEAD_NM): the furthest point of
    /// the track before it, in tenths of each leg going back to the start, that a straight line
    /// reaches clear of land; `None` where the way to the waypoint is clear that far, or no
    /// such point is.
    fn rejoin(&self, mask: &LandMask, pos: LatLon) -> Option<LatLon> {
        let w = &self.follower.waypoints;
        let next = self.follower.next_waypoint().min(w.len() - 1);
        if next == 0 || !way_touches_land(mask, pos, w[next]) {
            return None;
        }
        let clear = |p: LatLon| !mask.leg_touches_land(pos, p, GROUNDING_SAMPLE_NM);
        (1..=next).rev().find_map(|i| {
            (0..REJOIN_POINTS)
                .map(|j| w[i - 1].interpolate(w[i], f64::from(j) / f64::from(REJOIN_POINTS)))
                .rev()
                .find(|&p| clear(p))
        })
    }
}

/// Points tried on each leg of the track when the way to the waypoint is blocked by land.
const REJOIN_POINTS: u32 = 10;

/// Whether `target` lies within 1.2 radii of the centre of the circle (radius `r_nm`) the ship
/// sails turning to `side` (+1 starboard, −1 port) by `max_turn_deg` each step: the polygon's
/// centre lies 90° + half a turn off the heading.
fn inside_turn(
    state: &OwnShipState,
    target: LatLon,
    side: f64,
    r_nm: f64,
    max_turn_deg: f64,
) -> bool {
    let c = (state.heading_deg + side * (90.0 + max_turn_deg / 2.0)).to_radians();
    let (x, y) = crate::safety::local_nm(state.pos, target);
    (x - r_nm * c.sin()).hypot(y - r_nm * c.cos()) < 1.2 * r_nm
}

/// The diameter of the circle a ship sails turning by `max_turn_deg` each step of `leg_nm`
/// (the polygon's circumcircle), nm.
pub fn turn_diameter_nm(leg_nm: f64, max_turn_deg: f64) -> f64 {
    leg_nm / (max_turn_deg.to_radians() / 2.0).sin()
}

/// Distance to sail from `pos` along `waypoints`, steering for waypoint `next`.
fn rest_of(waypoints: &[LatLon], rest_nm: &[f64], next: usize, pos: LatLon) -> f64 {
    let i = next.min(waypoints.len() - 1);
    pos.distance_nm(waypoints[i]) + rest_nm[i]
}
