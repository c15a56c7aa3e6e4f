//! Reference policies that users expect and the report shows: steer straight for the
//! destination, or follow the shortest sea route around land ([`crate::route`]), each at the
//! speed that just meets the deadline; or sail the least-fuel plan ([`crate::optimal`]).

use crate::env::{Action, EpisodeMetrics, NavEnv, World};
use crate::motion::OwnShipState;
use crate::optimal::sail::Follower;
use crate::optimal::{plan_voyage, PlanError, PlanOptions, VoyagePlan};
use crate::route::plan_route;
use crate::scenario::Scenario;
use seaway_core::geo::{angle_diff_deg, LatLon};
use seaway_core::time::UnixMs;

/// Something that acts in the environment.
pub trait Policy {
    /// Called after `reset`, before the first action.
    fn start(&mut self, _env: &NavEnv) {}
    fn act(&mut self, env: &NavEnv) -> Action;
}

/// The speed that covers `remaining_nm` two steps before the deadline (so that arrival, which
/// is judged at step boundaries, lands before it), within the ship's range.
fn deadline_speed(s: &Scenario, time_ms: UnixMs, remaining_nm: f64) -> f64 {
    let left_h = (s.deadline_ms() - time_ms) as f64 / 3.6e6 - 2.0 * s.time.step_min / 60.0;
    let v = if left_h > 0.05 {
        1.05 * remaining_nm / left_h
    } else {
        s.own_ship.stw_max_kn
    };
    v.clamp(s.own_ship.stw_min_kn, s.own_ship.stw_max_kn)
}

fn steer_to(state: &OwnShipState, target: LatLon) -> f64 {
    // Aim the course over ground, not the heading, at the target: allow for the current's set.
    let want = state.pos.bearing_deg(target);
    let drift = angle_diff_deg(state.heading_deg, state.cog_deg);
    angle_diff_deg(state.heading_deg, want - drift)
}

/// The reference policies by name: what `seaway eval --policy` and the report's reference rows
/// sail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reference {
    /// [`Straight`].
    Straight,
    /// [`Planner`].
    Planner,
    /// [`Optimal`].
    Optimal,
}

impl Reference {
    pub const ALL: [Reference; 3] = [Reference::Straight, Reference::Planner, Reference::Optimal];

    /// The name in flags, tables and `metrics.json`.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Straight => "straight",
            Reference::Planner => "planner",
            Reference::Optimal => "optimal",
        }
    }

    pub fn parse(s: &str) -> Option<Reference> {
        Reference::ALL.into_iter().find(|r| r.name() == s)
    }

    /// A policy of this kind for `world` (the optimal one plans its voyage here).
    pub fn policy(self, world: &World) -> Result<Box<dyn Policy>, PlanError> {
        Ok(match self {
            Reference::Straight => Box::new(Straight),
            Reference::Planner => Box::new(Planner::default()),
            Reference::Optimal => Box::new(Optimal::plan(world, &PlanOptions::default())?),
        })
    }
}

/// The least-fuel plan of [`crate::optimal`], followed step by step: its track (steering for
/// the current's set) and its speed schedule, with no traffic avoidance. Without traffic
/// casualties, the environment charges exactly the plan's fuel.
pub struct Optimal {
    pub plan: VoyagePlan,
    follower: Follower,
}

impl Optimal {
    pub fn plan(world: &World, opts: &PlanOptions) -> Result<Optimal, PlanError> {
        Ok(Optimal::from_plan(plan_voyage(world, opts)?))
    }

    pub fn from_plan(plan: VoyagePlan) -> Optimal {
        let follower = plan.follower();
        Optimal { plan, follower }
    }
}

impl Policy for Optimal {
    fn start(&mut self, _env: &NavEnv) {
        self.follower.restart();
    }

    fn act(&mut self, env: &NavEnv) -> Action {
        let cur = env.world.currents.current(env.state.pos, env.time_ms);
        self.follower
            .act(&env.world.scenario, cur, &env.state, env.k)
    }
}

/// Straight for the destination.
pub struct Straight;

impl Policy for Straight {
    fn act(&mut self, env: &NavEnv) -> Action {
        let s = &env.world.scenario;
        let dest = s.to();
        Action {
            dpsi_deg: steer_to(&env.state, dest),
            stw_kn: deadline_speed(s, env.time_ms, env.state.pos.distance_nm(dest)),
        }
    }
}

/// The shortest sea route around land, planned at the start of each episode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Planner {
    pub route: Vec<LatLon>,
    next: usize,
}

impl Planner {
    /// The planner on a route already planned (as [`Policy::start`] plans it).
    pub fn on_route(route: Vec<LatLon>) -> Planner {
        Planner { route, next: 1 }
    }

    /// Back to the first leg.
    pub fn restart(&mut self) {
        self.next = 1;
    }

    /// Index of the waypoint being steered for.
    pub fn next_waypoint(&self) -> usize {
        self.next
    }

    /// The planner's action from `state` at `time_ms`: steer the course over ground at the next
    /// waypoint, at the speed that covers the route left just before the deadline. The
    /// optimiser's follower sails the planner's own voyage with this too.
    pub fn command(&mut self, s: &Scenario, state: &OwnShipState, time_ms: UnixMs) -> Action {
        let here = state.pos;
        // Advance to the next waypoint once within 2 nm of the current one.
        while self.next + 1 < self.route.len() && here.distance_nm(self.route[self.next]) < 2.0 {
            self.next += 1;
        }
        let target = self.route[self.next.min(self.route.len() - 1)];
        let remaining: f64 = here.distance_nm(target)
            + self.route[self.next.min(self.route.len() - 1)..]
                .windows(2)
                .map(|w| w[0].distance_nm(w[1]))
                .sum::<f64>();
        Action {
            dpsi_deg: steer_to(state, target),
            stw_kn: deadline_speed(s, time_ms, remaining),
        }
    }
}

impl Policy for Planner {
    fn start(&mut self, env: &NavEnv) {
        let s = &env.world.scenario;
        self.route =
            plan_route(s, &env.world.mask, 0.05, 1).unwrap_or_else(|| vec![s.from(), s.to()]);
        self.next = 1;
    }

    fn act(&mut self, env: &NavEnv) -> Action {
        self.command(&env.world.scenario, &env.state, env.time_ms)
    }
}

/// Runs one episode with a policy and returns its metrics.
pub fn run_episode(
    env: &mut NavEnv,
    policy: &mut dyn Policy,
    seed: u64,
    episode: u64,
) -> Result<EpisodeMetrics, crate::env::EnvError> {
    env.reset(seed, episode)?;
    policy.start(env);
    loop {
        let a = policy.act(env);
        let st = env.step(a);
        if st.terminated || st.truncated {
            return Ok(env.metrics.clone());
        }
    }
}

/// Sails from the scenario's start at a constant speed through water without turning, for
/// `steps` steps or until the episode ends, and returns the metrics so far: the environment's
/// fuel per hour at that speed is their `afc` over `steps × step_min`.
pub fn sail_steady(
    env: &mut NavEnv,
    stw_kn: f64,
    seed: u64,
    episode: u64,
    steps: usize,
) -> Result<EpisodeMetrics, crate::env::EnvError> {
    env.reset(seed, episode)?;
    for _ in 0..steps {
        let st = env.step(Action {
            dpsi_deg: 0.0,
            stw_kn,
        });
        if st.terminated || st.truncated {
            break;
        }
    }
    Ok(env.metrics.clone())
}
