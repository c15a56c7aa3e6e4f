//! Reference policies that users expect and the report shows: steer straight for the
//! destination, or follow the shortest sea route around land (A* on a grid over the land
//! raster, then string-pulled), each at the speed that just meets the deadline.

use crate::env::{Action, EpisodeMetrics, NavEnv};
use crate::scenario::Scenario;
use seaway_core::geo::{angle_diff_deg, LatLon};
use seaway_core::land::LandMask;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Something that acts in the environment.
pub trait Policy {
    /// Called after `reset`, before the first action.
    fn start(&mut self, _env: &NavEnv) {}
    fn act(&mut self, env: &NavEnv) -> Action;
}

/// The speed that covers `remaining_nm` two steps before the deadline (so that arrival, which
/// is judged at step boundaries, lands before it), within the ship's range.
fn deadline_speed(env: &NavEnv, remaining_nm: f64) -> f64 {
    let s = &env.world.scenario;
    let left_h = (s.deadline_ms() - env.time_ms) as f64 / 3.6e6 - 2.0 * s.time.step_min / 60.0;
    let v = if left_h > 0.05 {
        1.05 * remaining_nm / left_h
    } else {
        s.own_ship.stw_max_kn
    };
    v.clamp(s.own_ship.stw_min_kn, s.own_ship.stw_max_kn)
}

fn steer_to(env: &NavEnv, target: LatLon) -> f64 {
    // Aim the course over ground, not the heading, at the target: allow for the current's set.
    let want = env.state.pos.bearing_deg(target);
    let drift = angle_diff_deg(env.state.heading_deg, env.state.cog_deg);
    angle_diff_deg(env.state.heading_deg, want - drift)
}

/// Straight for the destination.
pub struct Straight;

impl Policy for Straight {
    fn act(&mut self, env: &NavEnv) -> Action {
        let dest = env.world.scenario.to();
        Action {
            dpsi_deg: steer_to(env, dest),
            stw_kn: deadline_speed(env, env.state.pos.distance_nm(dest)),
        }
    }
}

/// The shortest sea route around land, planned at the start of each episode.
#[derive(Default)]
pub struct Planner {
    pub route: Vec<LatLon>,
    next: usize,
}

#[derive(PartialEq)]
struct Node(f64, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0)
    }
}

/// A* over a grid of `cell_deg` cells, avoiding cells within `clearance_cells` of land, then
/// string-pulled so legs run straight wherever the sea allows. `None` when no sea route exists.
pub fn plan_route(
    s: &Scenario,
    mask: &LandMask,
    cell_deg: f64,
    clearance_cells: i64,
) -> Option<Vec<LatLon>> {
    let b = s.region.bbox();
    let n_lat = ((b.lat_max_deg - b.lat_min_deg) / cell_deg).ceil() as i64;
    let n_lon = ((b.lon_max_deg - b.lon_min_deg) / cell_deg).ceil() as i64;
    let center = |i: i64, j: i64| {
        LatLon::new(
            b.lat_min_deg + (i as f64 + 0.5) * cell_deg,
            b.lon_min_deg + (j as f64 + 0.5) * cell_deg,
        )
    };
    // Land cells: any of nine sample points on land.
    let mut land = vec![false; (n_lat * n_lon) as usize];
    for i in 0..n_lat {
        for j in 0..n_lon {
            let c = center(i, j);
            land[(i * n_lon + j) as usize] = (-1..=1).any(|a| {
                (-1..=1).any(|bb| {
                    mask.is_land(LatLon::new(
                        c.lat_deg + a as f64 * cell_deg / 2.0,
                        c.lon_deg + bb as f64 * cell_deg / 2.0,
                    ))
                })
            });
        }
    }
    let mut blocked = land.clone();
    for i in 0..n_lat {
        for j in 0..n_lon {
            if land[(i * n_lon + j) as usize] {
                for a in -clearance_cells..=clearance_cells {
                    for bb in -clearance_cells..=clearance_cells {
                        let (ii, jj) = (i + a, j + bb);
                        if ii >= 0 && jj >= 0 && ii < n_lat && jj < n_lon {
                            blocked[(ii * n_lon + jj) as usize] = true;
                        }
                    }
                }
            }
        }
    }
    let cell_of = |p: LatLon| {
        (((p.lat_deg - b.lat_min_deg) / cell_deg).floor() as i64).clamp(0, n_lat - 1) * n_lon
            + (((p.lon_deg - b.lon_min_deg) / cell_deg).floor() as i64).clamp(0, n_lon - 1)
    };
    let (start, goal) = (cell_of(s.from()) as usize, cell_of(s.to()) as usize);
    // Start and goal are at sea (the scenario says so) even if the clearance covers them.
    blocked[start] = false;
    blocked[goal] = false;
    let pos = |c: usize| center(c as i64 / n_lon, c as i64 % n_lon);
    let goal_p = pos(goal);
    let mut g = vec![f64::INFINITY; blocked.len()];
    let mut prev = vec![usize::MAX; blocked.len()];
    let mut heap = BinaryHeap::new();
    g[start] = 0.0;
    heap.push(Node(pos(start).distance_nm(goal_p), start));
    while let Some(Node(_, c)) = heap.pop() {
        if c == goal {
            break;
        }
        let (i, j) = (c as i64 / n_lon, c as i64 % n_lon);
        for (di, dj) in [
            (-1, -1),
            (-1, 0),
            (-1, 1),
            (0, -1),
            (0, 1),
            (1, -1),
            (1, 0),
            (1, 1),
        ] {
            let (ii, jj) = (i + di, j + dj);
            if ii < 0 || jj < 0 || ii >= n_lat || jj >= n_lon {
                continue;
            }
            let nc = (ii * n_lon + jj) as usize;
            if blocked[nc] {
                continue;
            }
            let cost = g[c] + pos(c).distance_nm(pos(nc));
            if cost < g[nc] {
                g[nc] = cost;
                prev[nc] = c;
                heap.push(Node(cost + pos(nc).distance_nm(goal_p), nc));
            }
        }
    }
    if !g[goal].is_finite() {
        return None;
    }
    let mut cells = vec![goal];
    while let Some(&c) = cells.last() {
        if c == start {
            break;
        }
        cells.push(prev[c]);
    }
    cells.reverse();
    let mut pts: Vec<LatLon> = vec![s.from()];
    pts.extend(
        cells[1..cells.len().saturating_sub(1)]
            .iter()
            .map(|&c| pos(c)),
    );
    pts.push(s.to());
    // String pulling: from each kept point, jump to the furthest point whose leg stays clear.
    let clear = |a: LatLon, b: LatLon| {
        !mask.leg_touches_land(a, b, 0.25) && !leg_near_land(mask, a, b, cell_deg * 60.0 * 0.6)
    };
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 && !clear(pts[i], pts[j]) {
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    Some(out)
}

/// Does a leg pass within `margin_nm` of land (checked on both sides at a few offsets)?
fn leg_near_land(mask: &LandMask, a: LatLon, b: LatLon, margin_nm: f64) -> bool {
    let brg = a.bearing_deg(b);
    [-margin_nm, margin_nm].iter().any(|off| {
        let a2 = a.destination(brg + 90.0, *off);
        let b2 = b.destination(brg + 90.0, *off);
        mask.leg_touches_land(a2, b2, 0.5)
    })
}

impl Policy for Planner {
    fn start(&mut self, env: &NavEnv) {
        let s = &env.world.scenario;
        self.route =
            plan_route(s, &env.world.mask, 0.05, 1).unwrap_or_else(|| vec![s.from(), s.to()]);
        self.next = 1;
    }

    fn act(&mut self, env: &NavEnv) -> Action {
        let here = env.state.pos;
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
            dpsi_deg: steer_to(env, target),
            stw_kn: deadline_speed(env, remaining),
        }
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
