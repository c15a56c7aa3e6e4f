//! The least-fuel voyage: weather routing in the world the agents sail (land, the month's
//! currents, the environment's fuel model and motion, the deadline), as the yardstick of
//! sustainable navigation.
//!
//! Two stages. [`graph`]: a time-dependent A* over a grid of sea nodes with a choice of speed
//! on every edge finds the track, fuel and time traded at a price λ that is searched until the
//! track arrives by the deadline (a Lagrangian relaxation of the deadline). [`refine`]: pattern
//! search over the track's turning points and a speed schedule, every candidate sailed step by
//! step in the environment's own dynamics and costed with its fuel model ([`sail`]), with the
//! schedule's speed offset solved so that the ship arrives at the deadline (slow steaming: the
//! cubic-ish fuel law makes arriving early a waste). The plan that comes out is what the
//! environment itself charges when the `optimal` reference policy follows it.

pub mod graph;
pub mod refine;
pub mod sail;
pub mod schedule;

use crate::env::World;
use sail::{Follower, Sailed};
use seaway_core::geo::LatLon;
use seaway_core::time::format_utc;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicU64;
use std::time::Instant;

/// What the plan minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Fuel, arriving no later than the deadline.
    #[default]
    Fuel,
    /// Time, at the ship's top speed (Zermelo's problem); the deadline is not a constraint.
    Time,
}

impl Objective {
    pub fn parse(s: &str) -> Option<Objective> {
        match s {
            "fuel" => Some(Objective::Fuel),
            "time" => Some(Objective::Time),
            _ => None,
        }
    }
}

/// How to plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    pub objective: Objective,
    /// The graph's cell, nm.
    pub resolution_nm: f64,
    /// The graph's stencil radius: 2 gives 16 directions, 3 gives 32.
    pub stencil: i64,
    /// Sail this track (start, turning points, destination) and plan only the speeds.
    pub fixed_track: Option<Vec<LatLon>>,
    /// Enter the arrival circle this many seconds before the deadline.
    pub margin_s: f64,
    /// Blocks of the speed schedule over the window (at least one step each).
    pub speed_blocks: usize,
    /// Longest leg between turning points the refinement starts from, nm (0: a twelfth of the
    /// voyage, at least 10 nm).
    pub max_leg_nm: f64,
    /// Open water to keep between a planned leg and land, nm.
    pub clearance_nm: f64,
    /// With a searched track, also plan the speeds along the planner's shortest sea route
    /// ([`crate::route::plan_route`]), sail the planner policy's own voyage, and keep the
    /// cheapest of the three that arrives in time: the yardstick is then never worse than the
    /// planner, which the search alone cannot promise (its grid and a learned fuel model's
    /// folds can lead it to a worse local optimum, and a learned model can charge the
    /// follower's steering more than the planner's).
    pub try_planner_track: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            objective: Objective::Fuel,
            resolution_nm: 3.0,
            stencil: 3,
            fixed_track: None,
            margin_s: 1.0,
            speed_blocks: 16,
            max_leg_nm: 0.0,
            clearance_nm: 1.0,
            try_planner_track: true,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(
        "no sea route from the start to the destination on a {cell_nm} nm grid: the destination \
         (or the start) is enclosed by land within the scenario's region"
    )]
    NoSeaRoute { cell_nm: f64 },
    #[error(
        "the deadline cannot be met: at the ship's top speed ({stw_max_kn} kn) the fastest plan \
         reaches the destination {fastest_h:.2} h after the start, and the deadline is {window_h} h \
         after it"
    )]
    Deadline {
        stw_max_kn: f64,
        fastest_h: f64,
        window_h: f64,
    },
    #[error("{0}")]
    Options(String),
}

/// The score of each voyage the plan chose from, `None` where it was not tried or found
/// nothing that arrives in time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Candidates {
    /// The searched track, refined (or the given track).
    pub searched: Option<f64>,
    /// The planner's route with the speeds planned.
    pub planner_track: Option<f64>,
    /// The planner policy's own voyage.
    pub planner_voyage: Option<f64>,
}

/// Where the plan's track came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackSource {
    /// The graph search and the refinement of its turning points.
    Search,
    /// The planner's shortest sea route, only the speeds planned.
    Planner,
    /// The planner policy's own voyage: its route, steering and deadline speed (the plan
    /// found no cheaper voyage).
    PlannerVoyage,
    /// The track the caller gave.
    Given,
}

/// A waypoint of the plan with the voyage's state as the ship passes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanWaypoint {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// When the ship passes it (the arrival for the destination), ISO 8601 UTC.
    pub time: String,
    pub eta_h: f64,
    /// Mean speed through water on the leg that starts here, kn (0 at the destination).
    pub stw_kn: f64,
    /// From the start, over ground.
    pub distance_nm: f64,
    /// Fuel burnt from the start, t.
    pub fuel_t: f64,
}

/// A step of the plan as sailed in the environment's dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStep {
    pub step: usize,
    /// The step's end, ISO 8601 UTC.
    pub time: String,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub heading_deg: f64,
    pub stw_kn: f64,
    pub sog_kn: f64,
    pub cog_deg: f64,
    pub fuel_t_per_h: f64,
    /// Fuel burnt from the start, t.
    pub fuel_t: f64,
}

/// The graph stage's size and work.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraphStats {
    pub resolution_nm: f64,
    pub directions: usize,
    /// Sea nodes.
    pub nodes: usize,
    /// Directed edges between sea nodes.
    pub edges: usize,
    /// Searches run while the time price λ was sought.
    pub searches: usize,
    pub expanded: u64,
    pub edges_costed: u64,
    /// The price of an hour the chosen track was found at, t/h.
    pub lambda_t_per_h: f64,
    /// The graph's own estimate of the track's fuel (rates of still water), t.
    pub fuel_t: f64,
    pub arrival_h: f64,
    pub solve_s: f64,
}

/// The least-fuel (or least-time) plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VoyagePlan {
    pub scenario: String,
    pub objective: Objective,
    /// Where the track came from (with `try_planner_track`, the cheaper of the two).
    pub track: TrackSource,
    /// The score of each voyage tried (the plan is the least): fuel, t, for the fuel
    /// objective, hours to the arrival circle for the time objective.
    pub candidates: Candidates,
    /// Fuel the environment charges for the plan, t.
    pub fuel_t: f64,
    pub co2_t: f64,
    pub distance_nm: f64,
    pub start: String,
    pub deadline: String,
    /// The end of the step in which the ship enters the arrival circle (the environment's
    /// arrival), ISO 8601 UTC.
    pub arrival: String,
    pub arrival_h: f64,
    pub arrival_vs_deadline_min: f64,
    /// When the ship's track enters the arrival circle, hours from the start.
    pub reach_h: f64,
    pub mean_stw_kn: f64,
    pub waypoints: Vec<PlanWaypoint>,
    /// Speed through water of every step, kn: with `waypoints`, all a follower needs.
    pub stw_schedule_kn: Vec<f64>,
    /// The graph stage (absent when the track was given).
    pub graph: Option<GraphStats>,
    pub refine: refine::SearchStats,
    pub refine_s: f64,
    /// The whole solve, seconds.
    pub solve_s: f64,
    #[serde(skip)]
    pub steps: Vec<PlanStep>,
}

impl VoyagePlan {
    /// The follower that sails this plan.
    pub fn follower(&self) -> Follower {
        let f = Follower::new(
            self.waypoints
                .iter()
                .map(|w| LatLon::new(w.lat_deg, w.lon_deg))
                .collect(),
            self.stw_schedule_kn.clone(),
        );
        if self.track == TrackSource::PlannerVoyage {
            Follower::planner_law(f.waypoints)
        } else {
            f
        }
    }
}

/// Plans the voyage of `world`'s scenario.
pub fn plan_voyage(world: &World, opts: &PlanOptions) -> Result<VoyagePlan, PlanError> {
    let t0 = Instant::now();
    check(opts)?;
    let s = &world.scenario;
    let (speeds, rates) = match opts.objective {
        Objective::Time => (vec![s.own_ship.stw_max_kn], vec![0.0]),
        Objective::Fuel => {
            let v = speed_grid(world);
            let r = graph::speed_rates(world, &v);
            (v, r)
        }
    };
    let (base, graph_stats, source) = match &opts.fixed_track {
        Some(t) => (t.clone(), None, TrackSource::Given),
        None => {
            let (track, stats) = graph_stage(world, opts, &speeds, &rates)?;
            let d: f64 = track.windows(2).map(|w| w[0].distance_nm(w[1])).sum();
            let max_leg = if opts.max_leg_nm > 0.0 {
                opts.max_leg_nm
            } else {
                (d / 12.0).max(10.0)
            };
            let wps = refine::simplify(
                world,
                &track,
                opts.resolution_nm / 2.0,
                opts.clearance_nm,
                max_leg,
            );
            (wps, Some(stats), TrackSource::Search)
        }
    };
    let t_refine = Instant::now();
    let planner_track = match source {
        TrackSource::Search if opts.try_planner_track => {
            crate::route::plan_route(s, &world.mask, 0.05, 1)
        }
        _ => None,
    };
    // Side by side: each search leaves a core idle part of the time (its speed solves are
    // sequential), which the other fills.
    let (searched, along_planner) = rayon::join(
        || {
            refine_along(
                world,
                opts,
                &base,
                source != TrackSource::Search,
                &speeds,
                &rates,
            )
        },
        || {
            planner_track
                .as_deref()
                .and_then(|t| refine_along(world, opts, t, true, &speeds, &rates))
        },
    );
    let voyage = planner_track.and_then(|t| planner_voyage(world, opts, t));
    let score = |r: &Option<Refined>| r.as_ref().map(|r| r.best.score);
    let candidates = Candidates {
        searched: score(&searched),
        planner_track: score(&along_planner),
        planner_voyage: score(&voyage),
    };
    // The least score; ties go to the earlier (the searched track, then the planner's).
    let (chosen, source) = [
        (searched, source),
        (along_planner, TrackSource::Planner),
        (voyage, TrackSource::PlannerVoyage),
    ]
    .into_iter()
    .filter_map(|(r, src)| r.map(|r| (r, src)))
    .reduce(|a, b| {
        if b.0.best.score < a.0.best.score {
            b
        } else {
            a
        }
    })
    .ok_or_else(|| infeasible(world, &base))?;
    let refine_s = t_refine.elapsed().as_secs_f64();
    let mut plan = assemble(
        world,
        opts.objective,
        &chosen.wps,
        chosen.schedule,
        &chosen.sailed,
        graph_stats,
        chosen.stats,
        refine_s,
        t0.elapsed().as_secs_f64(),
    );
    plan.track = source;
    plan.candidates = candidates;
    Ok(plan)
}

/// The planner policy's own voyage along `route`, if it arrives in time without grounding.
fn planner_voyage(world: &World, opts: &PlanOptions, route: Vec<LatLon>) -> Option<Refined> {
    let s = &world.scenario;
    let mut f = Follower::planner_law(route.clone());
    let sailed = sail::sail(world, &mut f, true);
    let in_time = sailed.reach_h <= s.time.window_h - opts.margin_s / 3600.0;
    if sailed.grounded || sailed.arrival_step.is_none() || !in_time {
        return None;
    }
    let score = match opts.objective {
        Objective::Fuel => sailed.fuel_t,
        Objective::Time => sailed.reach_h,
    };
    Some(Refined {
        wps: route,
        schedule: sailed.steps.iter().map(|st| st.state.stw_kn).collect(),
        best: refine::Scored {
            score,
            fuel_t: sailed.fuel_t,
            reach_h: sailed.reach_h,
            delta_kn: 0.0,
            applied_kn: 0.0,
        },
        sailed,
        stats: refine::SearchStats {
            evaluations: 1,
            voyages: 1,
            sweeps: 0,
        },
    })
}

/// A refined candidate: its waypoints, per-step speeds, score and sailing.
struct Refined {
    wps: Vec<LatLon>,
    schedule: Vec<f64>,
    best: refine::Scored,
    sailed: Sailed,
    stats: refine::SearchStats,
}

/// The refinement along `base`: its speed schedule, and its turning points unless `fixed`.
/// `None` when no candidate is feasible.
fn refine_along(
    world: &World,
    opts: &PlanOptions,
    base: &[LatLon],
    fixed: bool,
    speeds: &[f64],
    rates: &[f64],
) -> Option<Refined> {
    let s = &world.scenario;
    let window_steps = (s.time.window_h * 60.0 / s.time.step_min).round().max(1.0) as usize;
    let n_blocks = opts.speed_blocks.max(1);
    let per_block = window_steps.div_ceil(n_blocks).max(1);
    let block_of: Vec<usize> = (0..world.max_steps)
        .map(|k| (k / per_block).min(n_blocks - 1))
        .collect();
    let ev = refine::Evaluator {
        world,
        objective: opts.objective,
        target_h: s.time.window_h - opts.margin_s / 3600.0,
        block_of,
        clear_nm: opts.clearance_nm,
        sims: AtomicU64::new(0),
    };
    // The schedule's first shape: the dynamic programme's speeds along the track, per block.
    let mut shape = vec![0.0; n_blocks];
    if opts.objective == Objective::Fuel {
        if let Some(dp) = schedule::speed_schedule(world, base, speeds, rates, window_steps) {
            let mut sums = vec![(0.0, 0usize); n_blocks];
            for (k, &b) in ev.block_of.iter().enumerate() {
                sums[b].0 += dp.get(k).or(dp.last()).copied().unwrap_or(0.0);
                sums[b].1 += 1;
            }
            let mean = dp.iter().sum::<f64>() / dp.len().max(1) as f64;
            shape = sums
                .iter()
                .map(|&(t, n)| if n > 0 { t / n as f64 - mean } else { 0.0 })
                .collect();
        }
    }
    let (wps, shape, best, stats) = refine::search(&ev, base, shape, fixed, opts.resolution_nm)?;
    let (best, sailed) =
        ev.sail_best(&wps, &shape, best.applied_kn - best.delta_kn, best.delta_kn)?;
    let mut schedule = ev.speeds(&shape, best.applied_kn);
    schedule.truncate(sailed.steps.len().max(1));
    Some(Refined {
        wps,
        schedule,
        best,
        sailed,
        stats,
    })
}

/// Refuses options out of range (a start or destination on land the scenario's own
/// validation refuses).
fn check(opts: &PlanOptions) -> Result<(), PlanError> {
    if !(opts.resolution_nm > 0.1 && opts.resolution_nm <= 60.0) {
        return Err(PlanError::Options(format!(
            "the graph's resolution must be in (0.1, 60] nm, got {}",
            opts.resolution_nm
        )));
    }
    if !(1..=6).contains(&opts.stencil) {
        return Err(PlanError::Options(format!(
            "the stencil radius must be 1 to 6, got {}",
            opts.stencil
        )));
    }
    if let Some(t) = &opts.fixed_track {
        if t.len() < 2 {
            return Err(PlanError::Options(
                "a fixed track needs at least its start and destination".into(),
            ));
        }
    }
    Ok(())
}

/// Why no feasible candidate was found: the deadline, with the time the track takes at top
/// speed (the track itself is at sea: the graph found it or the caller gave it).
fn infeasible(world: &World, base: &[LatLon]) -> PlanError {
    let s = &world.scenario;
    let mut f = Follower::new(base.to_vec(), vec![s.own_ship.stw_max_kn]);
    let r = sail::sail(world, &mut f, false);
    PlanError::Deadline {
        stw_max_kn: s.own_ship.stw_max_kn,
        fastest_h: r.reach_h,
        window_h: s.time.window_h,
    }
}

/// The grid speeds through water from the slowest to the fastest, every 0.25 kn.
fn speed_grid(world: &World) -> Vec<f64> {
    let o = &world.scenario.own_ship;
    let n = ((o.stw_max_kn - o.stw_min_kn) / 0.25).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| o.stw_min_kn + (o.stw_max_kn - o.stw_min_kn) * i as f64 / n as f64)
        .filter(|&v| v > 0.0)
        .collect()
}

/// The graph stage: the track at the price of time that just meets the deadline.
fn graph_stage(
    world: &World,
    opts: &PlanOptions,
    speeds: &[f64],
    rates: &[f64],
) -> Result<(Vec<LatLon>, GraphStats), PlanError> {
    let t0 = Instant::now();
    let s = &world.scenario;
    let r_max = rates.iter().cloned().fold(0.0, f64::max);
    let mut g = graph::SeaGraph::new(
        world,
        opts.resolution_nm,
        opts.stencil,
        speeds.to_vec(),
        rates.to_vec(),
    );
    let no_route = || PlanError::NoSeaRoute {
        cell_nm: opts.resolution_nm,
    };
    let mut searches = 0;
    let mut run = |g: &mut graph::SeaGraph, lambda: f64| {
        searches += 1;
        g.search(lambda)
    };
    let (track, lambda) = match opts.objective {
        Objective::Time => (run(&mut g, 1.0).ok_or_else(no_route)?, 1.0),
        Objective::Fuel => {
            let target = s.time.window_h - opts.margin_s / 3600.0;
            // The fastest track: time priced far above fuel.
            let hi_l = 1e3 * r_max.max(1e-3);
            let fast = run(&mut g, hi_l).ok_or_else(no_route)?;
            if fast.arrival_h > target {
                (fast, hi_l)
            } else {
                // Bisect λ on a log scale for the cheapest track arriving by the target.
                let (mut lo, mut hi) = (1e-4 * r_max.max(1e-3), hi_l);
                let mut best = (fast, hi_l);
                for _ in 0..12 {
                    let mid = (lo * hi).sqrt();
                    let t = run(&mut g, mid).ok_or_else(no_route)?;
                    if t.arrival_h <= target {
                        hi = mid;
                        best = (t, mid);
                    } else {
                        lo = mid;
                    }
                    if hi / lo < 1.05 {
                        break;
                    }
                }
                best
            }
        }
    };
    let stats = GraphStats {
        resolution_nm: opts.resolution_nm,
        directions: g.directions(),
        nodes: g.nodes(),
        edges: g.edges(),
        searches,
        expanded: g.expanded,
        edges_costed: g.edges_costed,
        lambda_t_per_h: lambda,
        fuel_t: track.fuel_t,
        arrival_h: track.arrival_h,
        solve_s: t0.elapsed().as_secs_f64(),
    };
    Ok((track.points, stats))
}

/// The plan from the best candidate's voyage.
#[allow(clippy::too_many_arguments)]
fn assemble(
    world: &World,
    objective: Objective,
    wps: &[LatLon],
    schedule: Vec<f64>,
    sailed: &Sailed,
    graph: Option<GraphStats>,
    stats: refine::SearchStats,
    refine_s: f64,
    solve_s: f64,
) -> VoyagePlan {
    let s = &world.scenario;
    let dt_h = s.time.step_min / 60.0;
    let mut steps = Vec::with_capacity(sailed.steps.len());
    let (mut fuel, mut dist) = (0.0, 0.0);
    let mut prev = s.from();
    // Per waypoint: (hours, distance, fuel) when the ship passes it, and the leg's mean STW.
    let mut passed = vec![(0.0, 0.0, 0.0); wps.len()];
    let mut leg_stw = vec![(0.0, 0usize); wps.len()];
    for (k, st) in sailed.steps.iter().enumerate() {
        fuel += st.fuel_t_per_h * (s.time.step_min * 60.0) / 3600.0;
        dist += prev.distance_nm(st.state.pos);
        prev = st.state.pos;
        let w = st.waypoint.min(wps.len() - 1);
        leg_stw[w - 1].0 += st.state.stw_kn;
        leg_stw[w - 1].1 += 1;
        passed[w] = ((k + 1) as f64 * dt_h, dist, fuel);
        steps.push(PlanStep {
            step: k + 1,
            time: format_utc(st.time_ms),
            lat_deg: st.state.pos.lat_deg,
            lon_deg: st.state.pos.lon_deg,
            heading_deg: st.state.heading_deg,
            stw_kn: st.state.stw_kn,
            sog_kn: st.state.sog_kn,
            cog_deg: st.state.cog_deg,
            fuel_t_per_h: st.fuel_t_per_h,
            fuel_t: fuel,
        });
    }
    let waypoints = wps
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (h, d, f) = passed[i];
            let (sum, n) = leg_stw[i];
            PlanWaypoint {
                lat_deg: p.lat_deg,
                lon_deg: p.lon_deg,
                time: format_utc(s.start_ms() + (h * 3.6e6).round() as i64),
                eta_h: h,
                stw_kn: if n > 0 { sum / n as f64 } else { 0.0 },
                distance_nm: d,
                fuel_t: f,
            }
        })
        .collect();
    let arrival_h = sailed.arrival_step.unwrap_or(sailed.steps.len()) as f64 * dt_h;
    let n = sailed.steps.len().max(1) as f64;
    VoyagePlan {
        scenario: s.name.clone(),
        objective,
        track: TrackSource::Given,
        candidates: Candidates::default(),
        fuel_t: sailed.fuel_t,
        co2_t: sailed.fuel_t * seaway_fuel::ship::CO2_PER_T_HFO,
        distance_nm: sailed.distance_nm,
        start: format_utc(s.start_ms()),
        deadline: format_utc(s.deadline_ms()),
        arrival: format_utc(s.start_ms() + (arrival_h * 3.6e6).round() as i64),
        arrival_h,
        arrival_vs_deadline_min: (arrival_h - s.time.window_h) * 60.0,
        reach_h: sailed.reach_h,
        mean_stw_kn: sailed.steps.iter().map(|st| st.state.stw_kn).sum::<f64>() / n,
        waypoints,
        stw_schedule_kn: schedule,
        graph,
        refine: stats,
        refine_s,
        solve_s,
        steps,
    }
}
