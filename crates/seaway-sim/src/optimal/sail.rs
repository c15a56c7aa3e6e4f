//! Sailing a plan: the follower that turns a plan (waypoints and a speed per step) into the
//! environment's actions, and the simulator that sails it step by step with the environment's
//! own motion, fuel charge, grounding and arrival rules. The optimiser costs every candidate
//! with [`sail`]; the `optimal` reference policy drives [`NavEnv`](crate::env::NavEnv) with the
//! same [`Follower`], so the environment repeats the simulator's voyage bit for bit.

use crate::currents::Current;
use crate::env::{
    initial_state, leg_closest_nm, step_fuel_rate, waypoint_passed, Action, World,
    GROUNDING_SAMPLE_NM,
};
use crate::motion::{advance, OwnShipState};
use crate::policy::Planner;
use crate::safety::local_nm;
use crate::scenario::Scenario;
use seaway_core::geo::{angle_diff_deg, LatLon, MS_PER_KN};
use seaway_core::time::UnixMs;

/// A waypoint counts as reached within this distance, or once the ship is past the line through
/// it square to the leg that ends there.
pub const REACHED_NM: f64 = 0.5;

/// Steers along a polyline of waypoints at a commanded speed through water per step, or, made
/// with [`Follower::planner_law`], as the planner policy steers.
#[derive(Debug, Clone, PartialEq)]
pub struct Follower {
    /// Start, turning points, destination.
    pub waypoints: Vec<LatLon>,
    /// Speed through water of step k (the last one repeats past the end).
    pub stw_kn: Vec<f64>,
    next: usize,
    law: Option<Planner>,
}

impl Follower {
    pub fn new(waypoints: Vec<LatLon>, stw_kn: Vec<f64>) -> Follower {
        Follower {
            waypoints,
            stw_kn,
            next: 1,
            law: None,
        }
    }

    /// The planner policy's own voyage along `route`: its waypoint rule, its steering and its
    /// speed for the deadline, step for step as [`Planner`] sails it.
    pub fn planner_law(route: Vec<LatLon>) -> Follower {
        Follower {
            waypoints: route.clone(),
            stw_kn: Vec::new(),
            next: 1,
            law: Some(Planner::on_route(route)),
        }
    }

    /// Whether this follows the planner's law rather than a speed schedule.
    pub fn is_planner_law(&self) -> bool {
        self.law.is_some()
    }

    /// Back to the first leg, for a new episode.
    pub fn restart(&mut self) {
        self.next = 1;
        if let Some(p) = &mut self.law {
            p.restart();
        }
    }

    /// Index of the waypoint being steered for.
    pub fn next_waypoint(&self) -> usize {
        match &self.law {
            Some(p) => p.next_waypoint(),
            None => self.next,
        }
    }

    /// The action of step `k` of scenario `s` from `state`, `cur` being the current the step
    /// will meet (the current at the ship's position and time): the heading whose course over
    /// ground points at the next waypoint, and the step's speed.
    pub fn act(&mut self, s: &Scenario, cur: Current, state: &OwnShipState, k: usize) -> Action {
        if let Some(p) = &mut self.law {
            return p.command(s, state, s.start_ms() + k as i64 * s.step_ms());
        }
        let here = state.pos;
        let w = &self.waypoints;
        while self.next + 1 < w.len()
            && waypoint_passed(w[self.next - 1], w[self.next], here, REACHED_NM)
        {
            self.next += 1;
        }
        let target = w[self.next.min(w.len() - 1)];
        let stw = self
            .stw_kn
            .get(k)
            .or(self.stw_kn.last())
            .copied()
            .unwrap_or(0.0);
        Action {
            dpsi_deg: angle_diff_deg(state.heading_deg, crab_heading_deg(here, target, stw, cur)),
            stw_kn: stw,
        }
    }
}

/// The heading at `stw_kn` through water that makes the course over ground in current `cur`
/// point from `from` at `to` (the current's cross-track component cancelled); where the current
/// is stronger than the ship, the heading square to the track, into it.
pub fn crab_heading_deg(from: LatLon, to: LatLon, stw_kn: f64, cur: Current) -> f64 {
    let b = from.bearing_deg(to);
    let br = b.to_radians();
    let (u, v) = (cur.u_ms / MS_PER_KN, cur.v_ms / MS_PER_KN);
    // The current's component to the right of the track.
    let cross = u * br.cos() - v * br.sin();
    let s = if stw_kn > 1e-9 {
        (cross / stw_kn).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    b - s.asin().to_degrees()
}

/// One step of a sailed plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SailedStep {
    /// Position, heading, speeds and course at the step's end.
    pub state: OwnShipState,
    /// The step's end, Unix ms.
    pub time_ms: UnixMs,
    /// The fuel rate the environment charged for the step, t/h.
    pub fuel_t_per_h: f64,
    /// The waypoint being steered for during the step.
    pub waypoint: usize,
}

/// How a plan sailed.
#[derive(Debug, Clone, PartialEq)]
pub struct Sailed {
    /// Fuel charged over the steps sailed, t (the environment's AFC).
    pub fuel_t: f64,
    /// Distance over ground, nm.
    pub distance_nm: f64,
    /// The step the arrival circle was reached in (1-based, as the environment counts), if any.
    pub arrival_step: Option<usize>,
    /// Hours from the start to the moment the ship's leg enters the arrival circle (within the
    /// arrival step); without arrival, the end of the last step plus the distance still to go
    /// at the last speed, so that it keeps falling as the plan speeds up.
    pub reach_h: f64,
    pub grounded: bool,
    /// Every step, when asked for.
    pub steps: Vec<SailedStep>,
}

/// Sails `f` from the scenario's start in `world` as [`NavEnv`](crate::env::NavEnv) would with
/// no traffic: the same initial state, motion, fuel charge, grounding check and arrival rule
/// (the arrival circle ω_f, judged on the step's leg when the scenario says so). Stops at
/// arrival, grounding, leaving the region or the episode's step limit. With
/// `episode.arrival_on_leg = false` and the `waypoint` destination mode the environment judges
/// arrival by the distance to go along its route, this by the distance to the destination.
pub fn sail(world: &World, f: &mut Follower, record: bool) -> Sailed {
    sail_costed(world, f, record, true)
}

/// [`sail`], charging fuel only when `costed`: the motion and the arrival never depend on the
/// fuel model, so a search for the arrival time needs none of its (dear) calls, and its
/// `fuel_t` is then 0.
pub fn sail_costed(world: &World, f: &mut Follower, record: bool, costed: bool) -> Sailed {
    let s = &world.scenario;
    let dest = s.to();
    let omega = s.curriculum.omega_final_nm;
    let dt_s = s.time.step_min * 60.0;
    let dt_h = dt_s / 3600.0;
    let bbox = s.region.bbox();
    let mut state = initial_state(s, &world.route);
    let mut time_ms = s.start_ms();
    f.restart();
    let mut out = Sailed {
        fuel_t: 0.0,
        distance_nm: 0.0,
        arrival_step: None,
        reach_h: f64::INFINITY,
        grounded: false,
        steps: Vec::new(),
    };
    let mut stw = 0.0;
    let mut sailed = 0;
    for k in 0..world.max_steps {
        sailed = k + 1;
        let cur = world.currents.current(state.pos, time_ms);
        let a = f.act(s, cur, &state, k);
        let dpsi = a
            .dpsi_deg
            .clamp(-s.own_ship.max_turn_deg, s.own_ship.max_turn_deg);
        stw = a.stw_kn.clamp(s.own_ship.stw_min_kn, s.own_ship.stw_max_kn);
        let prev = state.pos;
        state = advance(&state, dpsi, stw, cur, dt_s);
        time_ms += s.step_ms();
        let dist = prev.distance_nm(state.pos);
        out.distance_nm += dist;
        let fcr = if costed {
            step_fuel_rate(world, &state, stw, cur, dist, time_ms)
        } else {
            0.0
        };
        // As the environment charges it (the same rounding: AFC is compared to the bit).
        out.fuel_t += fcr * dt_s / 3600.0;
        if record {
            out.steps.push(SailedStep {
                state,
                time_ms,
                fuel_t_per_h: fcr,
                waypoint: f.next_waypoint(),
            });
        }
        if world
            .mask
            .leg_touches_land(prev, state.pos, GROUNDING_SAMPLE_NM)
        {
            out.grounded = true;
            return out;
        }
        let d_arrive = if s.episode.arrival_on_leg {
            leg_closest_nm(prev, state.pos, dest)
        } else {
            state.pos.distance_nm(dest)
        };
        if d_arrive < omega {
            out.arrival_step = Some(k + 1);
            out.reach_h = (k as f64 + entry_fraction(prev, state.pos, dest, omega)) * dt_h;
            return out;
        }
        if !bbox.contains(state.pos) {
            break;
        }
    }
    let left_nm = state.pos.distance_nm(dest) - omega;
    out.reach_h = sailed as f64 * dt_h + left_nm.max(0.0) / stw.max(0.1);
    out
}

/// The fraction of the leg `a → b` sailed when it first comes within `omega` nm of `p` (in the
/// local plane at `a`; 1 when it never does, 0 when it starts inside).
fn entry_fraction(a: LatLon, b: LatLon, p: LatLon, omega: f64) -> f64 {
    let (bx, by) = local_nm(a, b);
    let (px, py) = local_nm(a, p);
    // |f·(bx, by) − (px, py)|² = ω²: a f² − 2 c f + (|p|² − ω²) = 0.
    let qa = bx * bx + by * by;
    let qc = bx * px + by * py;
    let q0 = px * px + py * py - omega * omega;
    if q0 <= 0.0 {
        return 0.0;
    }
    if qa <= 0.0 {
        return 1.0;
    }
    let disc = qc * qc - qa * q0;
    if disc < 0.0 {
        return 1.0;
    }
    ((qc - disc.sqrt()) / qa).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crab_heading_cancels_the_cross_current() {
        let from = LatLon::new(0.0, 60.0);
        let to = LatLon::new(0.0, 61.0);
        // 3 kn northward across an eastward track at 10 kn: steer asin(0.3) south of east.
        let north = Current {
            u_ms: 0.0,
            v_ms: 3.0 * MS_PER_KN,
        };
        let h = crab_heading_deg(from, to, 10.0, north);
        let want = 90.0 + 0.3f64.asin().to_degrees();
        assert!((h - want).abs() < 1e-6, "{h} vs {want}");
        let s0 = OwnShipState {
            pos: from,
            heading_deg: h,
            stw_kn: 10.0,
            sog_kn: 10.0,
            cog_deg: h,
        };
        let s1 = advance(&s0, 0.0, 10.0, north, 3600.0);
        assert!((s1.cog_deg - 90.0).abs() < 1e-3, "cog {}", s1.cog_deg);
        assert!((s1.sog_kn - 91f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn the_entry_fraction_finds_the_circle() {
        let a = LatLon::new(0.0, 60.0);
        let b = a.rhumb_destination(90.0, 10.0);
        let p = a.rhumb_destination(90.0, 8.0);
        let f = entry_fraction(a, b, p, 1.0);
        assert!((f - 0.7).abs() < 1e-6, "{f}");
        assert_eq!(entry_fraction(a, b, a, 1.0), 0.0);
        let off = a.rhumb_destination(0.0, 5.0);
        assert_eq!(entry_fraction(a, b, off, 1.0), 1.0);
    }
}
