//! The navigation environment in the Gymnasium spirit: `reset(seed, episode)` gives the first
//! observation; `step(action)` gives the reward and whether the episode was terminated
//! (arrival, collision, grounding) or truncated (left the region, ran out of time), kept apart
//! because bootstrapping differs. Observations live in buffers reused from step to step.

use crate::currents::{Current, CurrentField, MonthlyGrid, NoCurrent};
use crate::guide::{turn_diameter_nm, PlanGuide};
use crate::motion::{advance, OwnShipState};
use crate::reward::{step_reward, RewardCase};
use crate::safety::{cpa, encounter, local_nm, risk, safe_distance_nm, Encounter, ShipKinematics};
use crate::scenario::{
    ActionMode, CurrentSource, DestinationSlots, PositionFrame, Scenario, ThreatMotion,
    TrafficSource,
};
use crate::traffic::TrafficFrames;
use seaway_core::geo::{angle_diff_deg, normalize_deg, LatLon, MS_PER_KN};
use seaway_core::land::{Land, LandMask};
use seaway_core::time::UnixMs;
use seaway_fuel::features::FuelInput;
use seaway_fuel::models::FuelModel;
use seaway_fuel::physics::AdmiraltyFuel;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::{Arc, Mutex};

#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error(transparent)]
    Currents(#[from] crate::currents::CurrentsError),
    #[error(transparent)]
    Tracks(#[from] seaway_ais::tracks::TracksError),
    #[error("traffic: {0}")]
    Traffic(String),
    /// A caller broke the interface: an action or observation of the wrong shape.
    #[error("{0}")]
    Interface(String),
    #[error("{0}")]
    Plan(String),
    #[error("loading the fuel model {path}: {source}")]
    FuelModel {
        path: String,
        source: seaway_fuel::models::ModelError,
    },
}

/// What every copy of a scenario's environment shares: land, currents, the fuel model and the
/// traffic of each seed (generated once, then reused by every copy).
pub struct World {
    pub scenario: Scenario,
    pub mask: LandMask,
    pub currents: Box<dyn CurrentField>,
    pub fuel: Box<dyn FuelModel>,
    tracks: Option<Arc<Vec<seaway_core::track::Track>>>,
    /// The diffusion model's tracks, placed in time per realisation.
    generated: Vec<seaway_core::track::Track>,
    traffic: Mutex<HashMap<u64, Arc<TrafficFrames>>>,
    pub max_steps: usize,
    /// The land-avoiding route the `waypoint` destination mode steers along (start, turning
    /// points, destination); just start and destination in the other modes.
    pub route: Vec<LatLon>,
    /// Length of the route from each of its points to the destination, nm.
    pub route_rest_nm: Vec<f64>,
    /// The least-fuel plan an action corrects in the `plan` action mode (none otherwise).
    pub guide: Option<PlanGuide>,
}

impl World {
    pub fn new(scenario: Scenario) -> Result<Arc<World>, EnvError> {
        Self::with_fuel(scenario, Box::new(AdmiraltyFuel))
    }

    /// A world whose fuel rate comes from `fuel` (a trained model, say).
    /// The world of a scenario by name (`case1`…) or TOML path, its fuel from a trained model
    /// file (`seaway fuel train`) when one is given, else the physics formula: what the CLI's
    /// `--scenario` and `--fuel-model` and the Python package load.
    pub fn load(
        scenario: &str,
        fuel_model: Option<&std::path::Path>,
    ) -> Result<Arc<World>, EnvError> {
        World::with_fuel_file(Scenario::load(scenario)?, fuel_model)
    }

    /// The world of `scn`, its fuel from a trained model file when one is given.
    pub fn with_fuel_file(
        scn: Scenario,
        fuel_model: Option<&std::path::Path>,
    ) -> Result<Arc<World>, EnvError> {
        match fuel_model {
            Some(p) => {
                let m = seaway_fuel::models::TrainedModel::load(p).map_err(|source| {
                    EnvError::FuelModel {
                        path: p.display().to_string(),
                        source,
                    }
                })?;
                World::with_fuel(scn, Box::new(m))
            }
            None => World::new(scn),
        }
    }

    pub fn with_fuel(scenario: Scenario, fuel: Box<dyn FuelModel>) -> Result<Arc<World>, EnvError> {
        let currents: Box<dyn CurrentField> = match scenario.currents.source {
            CurrentSource::Embedded => Box::new(MonthlyGrid::embedded().clone()),
            CurrentSource::Csv => Box::new(MonthlyGrid::from_csv(std::path::Path::new(
                scenario.currents.path.as_deref().unwrap_or(""),
            ))?),
            CurrentSource::None => Box::new(NoCurrent),
        };
        Self::with_parts(scenario, currents, fuel)
    }

    /// A world whose currents come from `currents` instead of the scenario's `currents` table
    /// (an analytical field in a test, say).
    pub fn with_parts(
        scenario: Scenario,
        currents: Box<dyn CurrentField>,
        fuel: Box<dyn FuelModel>,
    ) -> Result<Arc<World>, EnvError> {
        let bbox = scenario.region.bbox();
        let mask = Land::embedded().mask(bbox, 0.01);
        let tracks = match scenario.traffic.source {
            TrafficSource::Tracks => {
                let p = scenario.traffic.path.clone().unwrap_or_default();
                Some(Arc::new(
                    seaway_ais::tracks::read_tracks(std::path::Path::new(&p))?.0,
                ))
            }
            _ => None,
        };
        let generated = match (
            &scenario.traffic.generated_path,
            scenario.traffic.generated_vessels,
        ) {
            (Some(p), n) if n > 0 => {
                let t = seaway_ais::tracks::read_tracks(std::path::Path::new(p))?.0;
                if !t.iter().any(|t| t.points.len() >= 2) {
                    return Err(EnvError::Traffic(format!(
                        "{p}: traffic.generated_path has no track of two or more points"
                    )));
                }
                t
            }
            _ => Vec::new(),
        };
        let max_steps =
            ((scenario.time.window_h * (1.0 + scenario.episode.overtime_fraction) * 60.0)
                / scenario.time.step_min)
                .ceil() as usize;
        let route = if scenario.observation.destination == DestinationSlots::Waypoint {
            crate::route::plan_route(&scenario, &mask, 0.05, 1)
                .unwrap_or_else(|| vec![scenario.from(), scenario.to()])
        } else {
            vec![scenario.from(), scenario.to()]
        };
        let route_rest_nm = lengths_to_end_nm(&route);
        let mut world = World {
            scenario,
            mask,
            currents,
            fuel,
            tracks,
            generated,
            traffic: Mutex::new(HashMap::new()),
            route,
            route_rest_nm,
            max_steps,
            guide: None,
        };
        if world.scenario.action.mode == ActionMode::Plan {
            // Planned with the world's own currents and fuel model, before any copy exists.
            world.guide = Some(PlanGuide::plan(&world).map_err(|e| {
                EnvError::Plan(format!(
                    "{}: action.mode = \"plan\" needs the least-fuel plan: {e}",
                    world.scenario.name
                ))
            })?);
        }
        Ok(Arc::new(world))
    }

    /// Heap bytes shared by every copy: the land mask and the traffic built so far.
    pub fn shared_bytes(&self) -> usize {
        self.mask.heap_bytes()
            + self
                .traffic
                .lock()
                .expect("traffic cache")
                .values()
                .map(|t| t.heap_bytes())
                .sum::<usize>()
    }

    /// Which traffic realisation a seed plays: `seed % seed_pool` for embedded or
    /// diffusion-model traffic, the one set of tracks otherwise.
    pub fn traffic_key(&self, seed: u64) -> u64 {
        let s = &self.scenario;
        if s.traffic.source == TrafficSource::Embedded || !self.generated.is_empty() {
            seed % s.traffic.seed_pool
        } else {
            0
        }
    }

    /// Builds the traffic of these seeds in parallel (each realisation once), so that the
    /// first resets of many copies do not generate traffic one after another.
    pub fn prewarm(&self, seeds: impl IntoIterator<Item = u64>) -> Result<(), EnvError> {
        use rayon::prelude::*;
        let mut keys: Vec<u64> = seeds.into_iter().map(|s| self.traffic_key(s)).collect();
        keys.sort_unstable();
        keys.dedup();
        keys.par_iter()
            .try_for_each(|&k| self.traffic(k).map(|_| ()))
    }

    /// The traffic of a seed, built on first use.
    pub fn traffic(&self, seed: u64) -> Result<Arc<TrafficFrames>, EnvError> {
        let s = &self.scenario;
        let key = self.traffic_key(seed);
        if let Some(t) = self.traffic.lock().expect("traffic cache").get(&key) {
            return Ok(t.clone());
        }
        let frames_n = self.max_steps + 2;
        let hours = frames_n as f64 * s.time.step_min / 60.0 + 0.5;
        let mut tracks: Vec<seaway_core::track::Track> = match s.traffic.source {
            TrafficSource::Embedded => {
                let cfg = seaway_ais::synth::SynthConfig {
                    region: "default".into(),
                    start_ms: s.start_ms(),
                    hours,
                    vessels: s.traffic.vessels,
                    seed: key,
                    interval_ms: 10 * 60_000,
                };
                seaway_ais::synth::generate(&cfg)
                    .map_err(|e| EnvError::Traffic(e.to_string()))?
                    .0
            }
            TrafficSource::Tracks => self
                .tracks
                .as_ref()
                .map(|t| t.as_ref().clone())
                .unwrap_or_default(),
            TrafficSource::None => Vec::new(),
        };
        let horizon_ms = frames_n as i64 * s.step_ms();
        tracks.extend(place_generated(
            &self.generated,
            s.traffic.generated_vessels,
            s.start_ms(),
            horizon_ms,
            key,
            tracks.len() as u64,
        ));
        let frames = Arc::new(TrafficFrames::build(
            &tracks,
            s.start_ms(),
            s.step_ms(),
            frames_n,
            s.region.bbox(),
        ));
        self.traffic
            .lock()
            .expect("traffic cache")
            .insert(key, frames.clone());
        Ok(frames)
    }
}

/// About `present` of the `generated` tracks at any time of `[start_ms, start_ms + horizon_ms)`:
/// tracks drawn at random (seeded by `key`), each shifted so that it starts at a uniform time
/// between one track length before the window and its end; ids follow `first_id`.
fn place_generated(
    generated: &[seaway_core::track::Track],
    present: usize,
    start_ms: i64,
    horizon_ms: i64,
    key: u64,
    first_id: u64,
) -> Vec<seaway_core::track::Track> {
    use rand::{Rng, SeedableRng};
    let usable: Vec<&seaway_core::track::Track> =
        generated.iter().filter(|t| t.points.len() >= 2).collect();
    if present == 0 || usable.is_empty() {
        return Vec::new();
    }
    let dur =
        |t: &seaway_core::track::Track| t.points[t.points.len() - 1].time_ms - t.points[0].time_ms;
    let mean_ms = (usable.iter().map(|t| dur(t)).sum::<i64>() / usable.len() as i64).max(1);
    // A track of length L overlaps the window for (horizon + L) of the start times drawn.
    let n = (present as f64 * (horizon_ms + mean_ms) as f64 / mean_ms as f64).ceil() as usize;
    let mut rng = rand::rngs::StdRng::seed_from_u64(key ^ 0x6E4E_5241_5446);
    (0..n)
        .map(|i| {
            let t = usable[rng.random_range(0..usable.len())];
            let d = dur(t);
            let first = start_ms - d + rng.random_range(0..(horizon_ms + d).max(1));
            let shift = first - t.points[0].time_ms;
            let mut out = t.clone();
            out.track_id = first_id + i as u64;
            for p in &mut out.points {
                p.time_ms += shift;
            }
            out
        })
        .collect()
}

/// An action in physical units; `step` clips it to the action space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// Heading change, degrees, in [−ψ̂, ψ̂].
    pub dpsi_deg: f64,
    /// Commanded speed through water, kn, in [v_l, v_u].
    pub stw_kn: f64,
}

/// The observation: the 9-value state (10 with `observation.time_to_deadline`) and the
/// 3 × P × P traffic image (channel-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub state: Vec<f32>,
    pub image: Vec<f32>,
    pub pixels: usize,
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Running,
    Arrival,
    Collision,
    Grounding,
    LeftRegion,
    TimeLimit,
}

/// What one step returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub outcome: Outcome,
    pub case: Option<RewardCase>,
    /// The step's fuel rate (t/h) and safety term.
    pub fcr_mt_per_h: f64,
    pub safety: f64,
}

/// An episode's metrics (docs/design/spec.md section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    pub seed: u64,
    /// Accumulated reward.
    pub ar: f64,
    /// Accumulated fuel consumption, t.
    pub afc: f64,
    /// Accumulated safety score (higher: riskier).
    pub ass: f64,
    pub arrived: bool,
    pub outcome: Outcome,
    /// Arrival time minus the deadline, minutes (negative: early); `None` without arrival.
    pub arrival_vs_deadline_min: Option<f64>,
    pub co2_t: f64,
    /// Closest range to any traffic vessel, nm (`None` when none came within the window).
    pub min_cpa_nm: Option<f64>,
    /// Close-quarters situations (DCPA under the safe distance within t_max) by COLREGs type.
    pub close_quarters: BTreeMap<Encounter, u32>,
    pub steps: usize,
    pub distance_nm: f64,
    /// The own ship's positions, [lat, lon], one per step from the start.
    pub track: Vec<[f64; 2]>,
    /// `Σ γ^t r_t`, the return the agents maximise, when the episode was played with a
    /// discount γ ([`NavEnv::set_discount`], `seaway eval --gamma`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub discounted_ar: Option<f64>,
    /// Steps whose command the safety filter changed (`action.shield_margin`).
    #[serde(default)]
    pub shield_steps: u32,
}

/// Time spent in each part of `step`, nanoseconds summed over the steps profiled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepProfile {
    pub steps: u64,
    /// Current lookup and the motion update.
    pub motion_ns: u64,
    /// The fuel model call.
    pub fuel_ns: u64,
    /// Nearby traffic, DCPA/TCPA, d_safe and the safety term.
    pub safety_ns: u64,
    /// Grounding check of the step's leg.
    pub land_ns: u64,
    /// Reward, episode end and metrics.
    pub reward_ns: u64,
    /// Writing the observation (state vector and image).
    pub observation_ns: u64,
}

/// Measures consecutive laps when on; costs nothing when off.
struct Laps(Option<std::time::Instant>);

impl Laps {
    fn lap(&mut self, into: &mut u64) {
        if let Some(t) = self.0.as_mut() {
            let now = std::time::Instant::now();
            *into += (now - *t).as_nanos() as u64;
            *t = now;
        }
    }
}

/// One copy of the environment.
pub struct NavEnv {
    pub world: Arc<World>,
    traffic: Arc<TrafficFrames>,
    pub state: OwnShipState,
    pub k: usize,
    pub time_ms: UnixMs,
    pub episode: u64,
    omega_nm: f64,
    obs: Observation,
    pub metrics: EpisodeMetrics,
    near: Vec<u32>,
    in_situation: HashSet<u32>,
    now_in: HashSet<u32>,
    done: bool,
    profile: Option<StepProfile>,
    /// Index into `world.route` of the waypoint the state points at (`waypoint` mode).
    waypoint: usize,
    /// γ for `metrics.discounted_ar`, and γ^k for the current step.
    discount: Option<(f64, f64)>,
    /// This copy's follower of the world's plan (`plan` action mode), and its command for the
    /// coming step, which the action corrects.
    guide: Option<PlanGuide>,
    command: Action,
}

/// Sea states of the own ship at the start: heading along the route's first leg (towards the
/// destination unless the `waypoint` route turns), mid speed.
pub fn initial_state(s: &Scenario, route: &[LatLon]) -> OwnShipState {
    let h = s
        .from()
        .bearing_deg(route.get(1).copied().unwrap_or(s.to()));
    let v = (s.own_ship.stw_min_kn + s.own_ship.stw_max_kn) / 2.0;
    OwnShipState {
        pos: s.from(),
        heading_deg: h,
        stw_kn: v,
        sog_kn: v,
        cog_deg: h,
    }
}

impl NavEnv {
    pub fn new(world: Arc<World>) -> Result<NavEnv, EnvError> {
        let traffic = world.traffic(0)?;
        let p = world.scenario.observation.pixels;
        let s = initial_state(&world.scenario, &world.route);
        Ok(NavEnv {
            traffic,
            state: s,
            k: 0,
            time_ms: world.scenario.start_ms(),
            episode: 0,
            omega_nm: world.scenario.curriculum.omega_nm(0),
            obs: Observation {
                state: vec![0.0; world.scenario.state_dim()],
                image: vec![0.0; 3 * p * p],
                pixels: p,
            },
            metrics: empty_metrics(0),
            near: Vec::new(),
            in_situation: HashSet::new(),
            now_in: HashSet::new(),
            done: false,
            profile: None,
            waypoint: 1,
            discount: None,
            guide: world.guide.clone(),
            command: Action {
                dpsi_deg: 0.0,
                stw_kn: 0.0,
            },
            world,
        })
    }

    /// Starts an episode: `seed` picks the traffic; `episode` sets the curriculum threshold ω(e).
    pub fn reset(&mut self, seed: u64, episode: u64) -> Result<&Observation, EnvError> {
        self.traffic = self.world.traffic(seed)?;
        let s = &self.world.scenario;
        self.state = initial_state(s, &self.world.route);
        self.k = 0;
        self.time_ms = s.start_ms();
        self.episode = episode;
        self.omega_nm = s.curriculum.omega_nm(episode);
        self.metrics = empty_metrics(seed);
        self.metrics
            .track
            .push([self.state.pos.lat_deg, self.state.pos.lon_deg]);
        self.in_situation.clear();
        self.done = false;
        self.waypoint = 1;
        if let Some((_, gk)) = &mut self.discount {
            *gk = 1.0;
            self.metrics.discounted_ar = Some(0.0);
        }
        self.advance_waypoint();
        if let Some(g) = &mut self.guide {
            g.restart();
        }
        self.observe();
        Ok(&self.obs)
    }

    /// Also accumulate `Σ γ^t r_t` into `metrics.discounted_ar` from the next reset on
    /// (`None`: stop). Nothing else about the episode changes.
    pub fn set_discount(&mut self, gamma: Option<f64>) {
        self.discount = gamma.map(|g| (g, 1.0));
    }

    /// Bytes this copy holds of its own (not the shared world): its observation buffers, the
    /// episode's metrics and track, and scratch space.
    pub fn own_bytes(&self) -> usize {
        std::mem::size_of::<NavEnv>()
            + self.obs.image.capacity() * 4
            + self.metrics.track.capacity() * 16
            + self.near.capacity() * 4
            + (self.in_situation.capacity() + self.now_in.capacity()) * 8
    }

    /// Starts (or stops) timing the parts of each step.
    pub fn set_profiling(&mut self, on: bool) {
        self.profile = on.then(StepProfile::default);
    }

    /// The parts' times so far, when profiling.
    pub fn profile(&self) -> Option<StepProfile> {
        self.profile
    }

    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    pub fn omega_nm(&self) -> f64 {
        self.omega_nm
    }

    pub fn traffic(&self) -> &TrafficFrames {
        &self.traffic
    }

    fn own_kin(&self) -> ShipKinematics {
        let o = &self.world.scenario.own_ship;
        ShipKinematics {
            pos: self.state.pos,
            sog_kn: self.state.sog_kn,
            cog_deg: self.state.cog_deg,
            loa_m: o.loa_m,
            beam_m: o.beam_m,
        }
    }

    /// One step of Δt. Stepping a finished episode is a no-op that returns its outcome again.
    pub fn step(&mut self, a: Action) -> Step {
        let w = self.world.clone();
        let s = &w.scenario;
        let mut prof = self.profile.unwrap_or_default();
        let mut laps = Laps(self.profile.map(|_| std::time::Instant::now()));
        if self.done {
            return Step {
                reward: 0.0,
                terminated: true,
                truncated: false,
                outcome: self.metrics.outcome,
                case: None,
                fcr_mt_per_h: 0.0,
                safety: 0.0,
            };
        }
        let dpsi = a
            .dpsi_deg
            .clamp(-s.own_ship.max_turn_deg, s.own_ship.max_turn_deg);
        let stw = a.stw_kn.clamp(s.own_ship.stw_min_kn, s.own_ship.stw_max_kn);
        let dt_s = s.time.step_min * 60.0;
        let cur = w.currents.current(self.state.pos, self.time_ms);
        let (dpsi, stw) = if s.action.shield_margin > 0.0 {
            self.shielded(&w, dpsi, stw, cur)
        } else {
            (dpsi, stw)
        };
        let turn_off_plan = self.turn_off_plan(dpsi);
        let dest = s.to();
        // Distance to go: along the route (straight to the destination unless the `waypoint`
        // route turns), so that in case 2 the way round the island is progress.
        let d_pre = self.to_go_nm();
        let prev = self.state.pos;
        self.state = advance(&self.state, dpsi, stw, cur, dt_s);
        self.k += 1;
        self.time_ms += s.step_ms();
        self.advance_waypoint();
        let d_cur = self.to_go_nm();
        let dist = prev.distance_nm(self.state.pos);
        self.metrics.distance_nm += dist;
        self.metrics.steps += 1;
        self.metrics
            .track
            .push([self.state.pos.lat_deg, self.state.pos.lon_deg]);

        laps.lap(&mut prof.motion_ns);

        let (fcr, fuel_term) = self.charge_fuel(&w, dist, stw, cur);
        laps.lap(&mut prof.fuel_ns);
        let (safety, risk_sum, collision, new_situations, near_miss) =
            self.assess_traffic(&w, prev);
        laps.lap(&mut prof.safety_ns);

        // Reward and episode end.
        let late = self.time_ms > s.deadline_ms();
        let grounded = w
            .mask
            .leg_touches_land(prev, self.state.pos, GROUNDING_SAMPLE_NM);
        laps.lap(&mut prof.land_ns);
        let d_arrive = if s.episode.arrival_on_leg {
            leg_closest_nm(prev, self.state.pos, dest)
        } else {
            d_cur
        };
        let (reward, case) = step_reward(
            &s.reward,
            d_pre,
            d_cur,
            d_arrive,
            s.reward.shaping.fuel_weight * fuel_term,
            s.reward.shaping.safety_weight * safety
                + s.reward.shaping.risk_sum_weight * risk_sum
                + s.reward.shaping.close_quarters_penalty * f64::from(new_situations)
                + s.reward.shaping.near_miss_weight * near_miss
                + s.reward.shaping.turn_weight * turn_off_plan,
            late,
            self.omega_nm,
        );
        let reward = if late {
            reward - s.reward.shaping.late_step_penalty
        } else {
            reward
        };
        let (outcome, reward, case) =
            self.outcome_of(&w, reward, case, grounded || collision, grounded);
        let terminated = matches!(
            outcome,
            Outcome::Arrival | Outcome::Collision | Outcome::Grounding
        );
        let truncated = matches!(outcome, Outcome::LeftRegion | Outcome::TimeLimit);
        self.metrics.ar += reward;
        if let (Some((g, gk)), Some(d)) = (&mut self.discount, &mut self.metrics.discounted_ar) {
            *d += *gk * reward;
            *gk *= *g;
        }
        self.metrics.co2_t = self.metrics.afc * seaway_fuel::ship::CO2_PER_T_HFO;
        if terminated || truncated {
            self.metrics.outcome = outcome;
            self.done = true;
        }
        laps.lap(&mut prof.reward_ns);
        self.observe();
        laps.lap(&mut prof.observation_ns);
        if self.profile.is_some() {
            prof.steps += 1;
            self.profile = Some(prof);
        }
        Step {
            reward,
            terminated,
            truncated,
            outcome,
            case,
            fcr_mt_per_h: fcr,
            safety,
        }
    }

    /// The command the safety filter sails for `(dpsi, stw)` ([`crate::shield`]): the vessels
    /// of the step's first frame in view, each carried on its reported motion, over the step
    /// also on its reported course turned [`shield::COURSE_WANDER_DEG`] either way, and where
    /// the frame before has it on its last displacement (all must keep clear); a command is
    /// not sailed where its leg (tested as grounding is judged), that leg run on
    /// [`RUN_ON_LEGS`] beyond its end, or (plan mode) the first [`LAND_LOOKAHEAD_NM`] of the
    /// straight way from its end back to the guide's waypoint touch land, the asked one
    /// included; nor one other than the asked that leaves the deadline out of reach, the turn
    /// back included ([`NavEnv::reach_h`]). Counts the steps it changed.
    fn shielded(&mut self, w: &World, dpsi: f64, stw: f64, cur: Current) -> (f64, f64) {
        use crate::shield;
        let s = &w.scenario;
        let dt_s = s.time.step_min * 60.0;
        let (step_h, t_max_h) = (dt_s / 3600.0, s.safety.t_max_min / 60.0);
        let own = self.own_kin();
        let half = s.observation.window_nm / 2.0;
        let before = self.k.checked_sub(1).map(|k| self.traffic.frame(k));
        let mut near = std::mem::take(&mut self.near);
        let mut seen: Vec<shield::Seen> = Vec::new();
        for (track, offset_nm, tk) in in_view(&self.traffic, self.k, own.pos, half, &mut near) {
            let d_safe_nm = safe_distance_nm(&own, &tk, s.safety.tau, s.safety.d_safe_floor_nm);
            let reported = tk.velocity_kn();
            seen.push(shield::Seen {
                offset_nm,
                velocity_kn: reported,
                d_safe_nm,
                step_only: false,
            });
            // A report's course can wander far off the vessel's motion (the embedded lanes'
            // by 37°, docs/notes/agents.md): over the step it is carried turned either way
            // too, and its displacement over the last step is the other witness.
            for turn_deg in [shield::COURSE_WANDER_DEG, -shield::COURSE_WANDER_DEG] {
                seen.push(shield::Seen {
                    offset_nm,
                    velocity_kn: shield::turned(reported, turn_deg),
                    d_safe_nm,
                    step_only: true,
                });
            }
            if let Some(was) = before.and_then(|f| f.pos_of(track)) {
                let (x, y) = local_nm(was, tk.pos);
                seen.push(shield::Seen {
                    offset_nm,
                    velocity_kn: (x / step_h, y / step_h),
                    d_safe_nm,
                    step_only: false,
                });
            }
        }
        self.near = near;
        let o = &s.own_ship;
        let dest = s.to();
        let candidate = |(d, v): (f64, f64)| {
            let next = advance(&self.state, d, v, cur, dt_s);
            let c = next.cog_deg.to_radians();
            let cand = shield::Candidate {
                dpsi_deg: d,
                stw_kn: v,
                end_nm: local_nm(own.pos, next.pos),
                velocity_kn: (next.sog_kn * c.sin(), next.sog_kn * c.cos()),
                arrives: leg_closest_nm(own.pos, next.pos, dest) < self.omega_nm,
            };
            (cand, next)
        };
        // Clear of land: the leg itself as the step's grounding test samples it (a sliver of
        // coast between another test's samples grounds the ship all the same), the leg run on
        // beyond its end, and in plan mode the way back, for the guide steers straight for its
        // waypoint. A leg that arrives ends the voyage: nothing after it counts.
        let back_to = self.guide.as_ref().map(|g| g.target());
        let clear = |c: &shield::Candidate, next: &OwnShipState| {
            if w.mask
                .leg_touches_land(own.pos, next.pos, GROUNDING_SAMPLE_NM)
            {
                return false;
            }
            if c.arrives {
                return true;
            }
            let run_on = next
                .pos
                .rhumb_destination(next.cog_deg, RUN_ON_LEGS * own.pos.distance_nm(next.pos));
            !w.mask
                .leg_touches_land(next.pos, run_on, GROUNDING_SAMPLE_NM)
                && back_to.is_none_or(|t| !way_touches_land(&w.mask, next.pos, t))
        };
        // Most steps: the asked command is clear, and nothing else need be sailed out.
        let (asked, asked_end) = candidate((dpsi, stw));
        let margin = s.action.shield_margin;
        let asked_clear = clear(&asked, &asked_end);
        if asked_clear && shield::shortfall_nm(&asked, &seen, step_h, t_max_h, margin) == 0.0 {
            return (dpsi, stw);
        }
        let leg_nm = stw * dt_s / 3600.0;
        let turns = own.pos.distance_nm(dest) > turn_diameter_nm(leg_nm, o.max_turn_deg);
        let commands = shield::candidate_commands(
            dpsi,
            stw,
            o.max_turn_deg,
            (o.stw_min_kn, o.stw_max_kn),
            turns,
        );
        let (candidates, ends): (Vec<_>, Vec<_>) = commands.iter().map(|&c| candidate(c)).unzip();
        // A command other than the asked one must leave the deadline within reach at top
        // speed, the turn back included: giving way is worth the time only while there is
        // time (near a crowded port a filter that slowed to let vessels pass arrived late; with
        // the plan timed to the deadline, one that turned 80° away eight steps from the end).
        let left_h = (s.deadline_ms() - self.time_ms - s.step_ms()) as f64 / 3.6e6;
        let reach_kn = o.stw_max_kn - cur.speed_kn();
        let in_time = |c: &shield::Candidate, next: &OwnShipState| {
            c.arrives || self.reach_h(next, reach_kn, o.max_turn_deg, step_h) <= left_h
        };
        // The asked command (index 0) was tested for land above.
        let i = shield::choose(
            &candidates,
            |i| {
                if i == 0 {
                    asked_clear
                } else {
                    in_time(&candidates[i], &ends[i]) && clear(&candidates[i], &ends[i])
                }
            },
            &seen,
            step_h,
            t_max_h,
            margin,
            o.max_turn_deg,
        );
        if i > 0 {
            self.metrics.shield_steps += 1;
        }
        commands[i]
    }

    /// How far the step's heading change `dpsi` (within the ship's turn limit) is off the
    /// plan's command, in units of the turn limit (`reward.shaping.turn_weight`); 0 outside
    /// the `plan` mode or with the charge off. The command is held to the limit too, so
    /// sailing it costs nothing.
    fn turn_off_plan(&self, dpsi: f64) -> f64 {
        let s = &self.world.scenario;
        if self.guide.is_none() || s.reward.shaping.turn_weight == 0.0 {
            return 0.0;
        }
        let max = s.own_ship.max_turn_deg;
        (dpsi - self.command.dpsi_deg.clamp(-max, max)).abs() / max
    }

    /// The fuel of the step just sailed (`dist` nm at `stw` kn through water in current `cur`):
    /// the rate the fuel model predicts (t/h) and the reward's fuel term; AFC grows by it.
    fn charge_fuel(&mut self, w: &World, dist: f64, stw: f64, cur: Current) -> (f64, f64) {
        let s = &w.scenario;
        let dt_s = s.time.step_min * 60.0;
        let fcr = step_fuel_rate(w, &self.state, stw, cur, dist, self.time_ms);
        let fuel_term = s.reward.fuel_alpha * fcr / s.own_ship.gt;
        self.metrics.afc += fcr * dt_s / 3600.0;
        (fcr, fuel_term)
    }

    /// The traffic within the observation window after the step: the paper's safety term (the
    /// mean risk over those vessels) and whether one is hit; updates the closest approach,
    /// ASS and the close-quarters count (each situation counted once, when it begins). Returns
    /// the safety term, the risks' sum, whether a vessel is hit, the situations begun and the
    /// near-miss sum (`reward.shaping.near_miss_*`; 0 when it is off). `prev` is where the
    /// own ship began the step.
    fn assess_traffic(&mut self, w: &World, prev: LatLon) -> (f64, f64, bool, u32, f64) {
        let s = &w.scenario;
        let own = self.own_kin();
        let half = s.observation.window_nm / 2.0;
        let mut near = std::mem::take(&mut self.near);
        let (mut sum, mut n) = (0.0, 0usize);
        let mut collision = false;
        let mut begun = 0;
        let miss_nm = s.reward.shaping.near_miss_nm;
        let charge_misses = s.reward.shaping.near_miss_weight > 0.0;
        let mut near_miss = 0.0;
        let before = self.traffic.frame(self.k.saturating_sub(1));
        let mut now_in = std::mem::take(&mut self.now_in);
        now_in.clear();
        for (track, _, tk) in in_view(&self.traffic, self.k, own.pos, half, &mut near) {
            let c = cpa(&own, &tk);
            let d_safe = safe_distance_nm(&own, &tk, s.safety.tau, s.safety.d_safe_floor_nm);
            sum += risk(&c, d_safe, s.safety.t_max_min);
            n += 1;
            self.metrics.min_cpa_nm = Some(
                self.metrics
                    .min_cpa_nm
                    .map_or(c.range_nm, |m: f64| m.min(c.range_nm)),
            );
            if c.range_nm < (own.loa_m + tk.loa_m) / 2.0 / 1852.0 {
                collision = true;
            }
            if charge_misses {
                let was = before.pos_of(track).unwrap_or(tk.pos);
                let d = step_closest_nm(prev, own.pos, was, tk.pos);
                if d < miss_nm {
                    near_miss += (1.0 - d / miss_nm).powi(2);
                }
            }
            if c.dcpa_nm < d_safe && (0.0..=s.safety.t_max_min).contains(&c.tcpa_min) {
                now_in.insert(track);
                if !self.in_situation.contains(&track) {
                    begun += 1;
                    *self
                        .metrics
                        .close_quarters
                        .entry(encounter(&own, &tk))
                        .or_default() += 1;
                }
            }
        }
        self.near = near;
        self.now_in = std::mem::replace(&mut self.in_situation, now_in);
        let safety = if n > 0 { sum / n as f64 } else { 0.0 };
        self.metrics.ass += safety;
        (safety, sum, collision, begun, near_miss)
    }

    /// How the step ends the episode, if it does: a casualty (grounding or collision) overrides
    /// the reward, an arrival records its time against the deadline, leaving the region or the
    /// step limit truncates.
    fn outcome_of(
        &mut self,
        w: &World,
        reward: f64,
        case: RewardCase,
        casualty: bool,
        grounded: bool,
    ) -> (Outcome, f64, Option<RewardCase>) {
        let s = &w.scenario;
        let mut reward = reward;
        let mut outcome = Outcome::Running;
        let mut case = Some(case);
        if casualty {
            reward = s.reward.casualty_penalty - s.reward.shaping.casualty_extra;
            outcome = if grounded {
                Outcome::Grounding
            } else {
                Outcome::Collision
            };
            case = None;
        } else if case == Some(RewardCase::Arrival) {
            outcome = Outcome::Arrival;
            self.metrics.arrived = true;
            self.metrics.arrival_vs_deadline_min =
                Some((self.time_ms - s.deadline_ms()) as f64 / 60_000.0);
        } else if !s.region.bbox().contains(self.state.pos) {
            outcome = Outcome::LeftRegion;
        } else if self.k >= w.max_steps {
            outcome = Outcome::TimeLimit;
        }
        (outcome, reward, case)
    }

    /// The route's waypoint the ship is heading for: a waypoint counts as passed within 3 nm
    /// or once the ship is beyond the line through it square to the leg that ends there, so a
    /// cut corner does not call the ship back.
    fn advance_waypoint(&mut self) {
        let r = &self.world.route;
        let here = self.state.pos;
        while self.waypoint + 1 < r.len()
            && waypoint_passed(r[self.waypoint - 1], r[self.waypoint], here, 3.0)
        {
            self.waypoint += 1;
        }
    }

    /// Where the ship is heading: the current waypoint (the destination when the route has no
    /// turning points, as in the `relative` and `absolute` modes).
    fn target(&self) -> (LatLon, usize) {
        let r = &self.world.route;
        let i = self.waypoint.min(r.len() - 1);
        (r[i], i)
    }

    /// The plan's command for the coming step in the `plan` action mode, which an agent's
    /// action corrects (`None` in the paper's mode).
    pub fn plan_command(&self) -> Option<Action> {
        self.guide.as_ref().map(|_| self.command)
    }

    /// The distance to go, nm: to the next waypoint, then along the remaining legs (with no
    /// turning points, the distance to the destination).
    pub fn to_go_nm(&self) -> f64 {
        self.to_go_from_nm(self.state.pos)
    }

    /// Hours a ship at `from` needs to sail the distance to go at `speed_kn` over ground, having
    /// first turned for its waypoint by at most `max_turn_deg` a step of `step_h` hours (the
    /// steps of the turn sailed at that speed too): the safety filter's test that a command
    /// leaves the deadline within reach.
    fn reach_h(&self, from: &OwnShipState, speed_kn: f64, max_turn_deg: f64, step_h: f64) -> f64 {
        let speed_kn = speed_kn.max(1e-3);
        let (target, _) = self.target();
        let (mut pos, mut course, mut h) = (from.pos, from.cog_deg, 0.0);
        // A turn of 180° at most; each step turns its most until the target is within a turn.
        for _ in 0..=(180.0 / max_turn_deg.max(1.0)).ceil() as usize {
            let off = angle_diff_deg(course, pos.bearing_deg(target));
            if off.abs() <= max_turn_deg {
                break;
            }
            course += max_turn_deg * off.signum();
            pos = pos.rhumb_destination(course, speed_kn * step_h);
            h += step_h;
        }
        h + self.to_go_from_nm(pos) / speed_kn
    }

    /// The distance to go from `pos` towards the waypoint the ship is heading for, then along
    /// the remaining legs, nm.
    fn to_go_from_nm(&self, pos: LatLon) -> f64 {
        let (t, i) = self.target();
        pos.distance_nm(t) + self.world.route_rest_nm[i]
    }

    /// Writes the observation of the current state into the reused buffers.
    fn observe(&mut self) {
        let dest = self.target().0;
        let w = &self.world;
        let s = &w.scenario;
        let (lat0, lon0, slat, slon) = position_frame(s);
        let nx = |lat: f64| ((lat - lat0) / slat) as f32;
        let ny = |lon: f64| ((lon - lon0) / slon) as f32;
        let cur = w.currents.current(self.state.pos, self.time_ms);
        let cdir = cur.dir_to_deg().to_radians();
        let h = self.state.heading_deg.to_radians();
        let (d_lat, d_lon) = if s.observation.destination != DestinationSlots::Absolute {
            let (east, north) = crate::safety::local_nm(self.state.pos, dest);
            let d = east.hypot(north);
            let scale = if d > 0.0 {
                (d / s.observation.destination_scale_nm).tanh() / d
            } else {
                0.0
            };
            ((north * scale) as f32, (east * scale) as f32)
        } else {
            (nx(dest.lat_deg), ny(dest.lon_deg))
        };
        self.obs.state.clear();
        self.obs.state.extend([
            nx(self.state.pos.lat_deg),
            ny(self.state.pos.lon_deg),
            d_lat,
            d_lon,
            h.sin() as f32,
            h.cos() as f32,
            cdir.sin() as f32,
            cdir.cos() as f32,
            (self.state.stw_kn / s.own_ship.stw_max_kn) as f32,
        ]);
        if s.observation.time_to_deadline {
            let left_ms = (s.deadline_ms() - self.time_ms) as f64;
            let window_ms = (s.deadline_ms() - s.start_ms()) as f64;
            self.obs
                .state
                .push((left_ms / window_ms).clamp(-1.0, 1.0) as f32);
        }
        if s.observation.threats > 0 {
            let own = self.own_kin();
            threat_features(
                &mut self.obs.state,
                s,
                &self.traffic,
                self.k,
                &own,
                self.state.heading_deg,
                &mut self.near,
            );
        }
        if let Some(g) = &mut self.guide {
            self.command = g.command(s, &self.world.mask, cur, &self.state, self.k);
            let o = &s.own_ship;
            self.obs.state.extend([
                (self.command.dpsi_deg / o.max_turn_deg).clamp(-1.0, 1.0) as f32,
                (self.command.stw_kn / o.stw_max_kn).clamp(0.0, 1.0) as f32,
            ]);
        }
        render_image(
            &mut self.obs.image,
            s,
            &w.mask,
            &self.traffic,
            self.k,
            &self.state,
            &mut self.near,
        );
    }
}

/// The vessels of frame `k` inside the square window of half-side `half_nm` around `pos`, as
/// (track, east and north offsets in nm, kinematics); `near` is the grid query's scratch.
fn in_view<'a>(
    traffic: &'a TrafficFrames,
    k: usize,
    pos: LatLon,
    half_nm: f64,
    near: &'a mut Vec<u32>,
) -> impl Iterator<Item = (u32, (f64, f64), ShipKinematics)> + 'a {
    traffic.near(k, pos, half_nm, near);
    let frame = traffic.frame(k);
    let near: &'a [u32] = near;
    near.iter().filter_map(move |&i| {
        let t = &frame.ships[i as usize];
        let (x, y) = local_nm(pos, t.pos);
        (x.abs() <= half_nm && y.abs() <= half_nm).then(|| {
            let tk = ShipKinematics {
                pos: t.pos,
                sog_kn: t.sog_kn,
                cog_deg: t.cog_deg,
                loa_m: t.loa_m,
                beam_m: t.beam_m,
            };
            (t.track, (x, y), tk)
        })
    })
}

/// The closest two vessels came during a step, each sailing straight from its start (`a0`,
/// `b0`) to its end (`a1`, `b1`) at constant speed, nm.
pub fn step_closest_nm(a0: LatLon, a1: LatLon, b0: LatLon, b1: LatLon) -> f64 {
    // Relative position of b from a at the start and the end, in a's end-of-step frame.
    let (sx, sy) = {
        let (ax, ay) = local_nm(a1, a0);
        let (bx, by) = local_nm(a1, b0);
        (bx - ax, by - ay)
    };
    let (ex, ey) = local_nm(a1, b1);
    // The relative leg from s to e, nearest the origin: the origin from s, off the leg s→e.
    let (x, y) = off_leg((ex - sx, ey - sy), (-sx, -sy));
    x.hypot(y)
}

/// The spacing of the samples a leg is tested for land at, nm: a step grounds the ship where
/// one of them is land (the plan's simulator tests its legs alike).
pub const GROUNDING_SAMPLE_NM: f64 = 0.25;

/// How far along a way back to the plan (the safety filter's, the guide's) is tested for land,
/// nm: about three legs. Land further on is met by a later step's test, and the whole way to
/// a waypoint tens of miles off, sampled every step near a coast, cost more than the rest of
/// the step.
pub const LAND_LOOKAHEAD_NM: f64 = 6.0;

/// Whether the first [`LAND_LOOKAHEAD_NM`] of the way from `from` to `to` touch land.
pub fn way_touches_land(mask: &LandMask, from: LatLon, to: LatLon) -> bool {
    let d = from.distance_nm(to);
    let end = if d > LAND_LOOKAHEAD_NM {
        from.interpolate(to, LAND_LOOKAHEAD_NM / d)
    } else {
        to
    };
    mask.leg_touches_land(from, end, GROUNDING_SAMPLE_NM)
}

/// How far the safety filter runs a command's leg on beyond its end, in legs, to test it for
/// land: a ship heading for a coast needs about its turning radius (two legs at 12 kn) to
/// turn away, and with one leg a dodge south of Dondra Head came back for the plan's
/// waypoint there heading into the coast (docs/notes/agents.md).
const RUN_ON_LEGS: f64 = 2.0;

/// How far ahead the threat slots look, in multiples of the safety term's t_max: a situation
/// begins when a vessel's DCPA falls under the safe distance within t_max, so a policy that
/// saw only that far would learn of each one as it began.
const THREAT_HORIZON: f64 = 4.0;

/// Appends `observation.threats` × 5 values to `out`: the vessels in view of `own` that threaten
/// most (the safety term's risk with twice the safe distance and four times t_max), then the
/// nearest, each as the sine and cosine of its bearing relative to the own `heading_deg`, range
/// over half the window (or over `observation.threat_range_nm`, the circle it then considers),
/// signed DCPA over twice the safe distance, and TCPA over four times t_max; empty slots read
/// 0, 0, 1, 1, 1. Each vessel's motion is its reported one or, with
/// `observation.threat_motion = "displaced"`, its displacement from frame `k − 1`.
pub fn threat_features(
    out: &mut Vec<f32>,
    s: &Scenario,
    traffic: &TrafficFrames,
    k: usize,
    own: &ShipKinematics,
    heading_deg: f64,
    near: &mut Vec<u32>,
) {
    // The square window, or the circle of `threat_range_nm`.
    let circle = s.observation.threat_range_nm;
    let reach = if circle > 0.0 {
        circle
    } else {
        s.observation.window_nm / 2.0
    };
    let horizon_min = THREAT_HORIZON * s.safety.t_max_min;
    let before = (s.observation.threat_motion == ThreatMotion::Displaced && k > 0)
        .then(|| traffic.frame(k - 1));
    let step_h = traffic.step_ms as f64 / 3_600_000.0;
    // (threat, range, features) of each vessel in view.
    let mut seen: Vec<(f64, f64, [f32; 5])> = Vec::new();
    for (track, (x, y), mut tk) in in_view(traffic, k, own.pos, reach, near) {
        if circle > 0.0 && x.hypot(y) > circle {
            continue;
        }
        if let Some(was) = before.and_then(|f| f.pos_of(track)) {
            tk.sog_kn = was.distance_nm(tk.pos) / step_h;
            tk.cog_deg = was.bearing_deg(tk.pos);
        }
        let c = cpa(own, &tk);
        let d_safe = safe_distance_nm(own, &tk, s.safety.tau, s.safety.d_safe_floor_nm);
        // The sense of the relative motion: r × v_rel (east, north), positive clockwise.
        let (ov, tv) = (own.velocity_kn(), tk.velocity_kn());
        let (vx, vy) = (tv.0 - ov.0, tv.1 - ov.1);
        let sense = if x * vy - y * vx > 0.0 { -1.0 } else { 1.0 };
        let rel = (own.pos.bearing_deg(tk.pos) - heading_deg).to_radians();
        seen.push((
            risk(&c, 2.0 * d_safe, horizon_min),
            c.range_nm,
            [
                rel.sin() as f32,
                rel.cos() as f32,
                (c.range_nm / reach).min(1.0) as f32,
                (sense * c.dcpa_nm / (2.0 * d_safe)).clamp(-1.0, 1.0) as f32,
                (c.tcpa_min / horizon_min).clamp(-1.0, 1.0) as f32,
            ],
        ));
    }
    seen.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.total_cmp(&b.1)));
    for slot in 0..s.observation.threats {
        match seen.get(slot) {
            Some(v) => out.extend(v.2),
            None => out.extend([0.0, 0.0, 1.0, 1.0, 1.0]),
        }
    }
}

/// The length of the polyline `points` from each of its points to its end, nm.
pub fn lengths_to_end_nm(points: &[LatLon]) -> Vec<f64> {
    let mut rest = vec![0.0; points.len()];
    for i in (0..points.len().saturating_sub(1)).rev() {
        rest[i] = rest[i + 1] + points[i].distance_nm(points[i + 1]);
    }
    rest
}

/// Has a ship at `here` passed waypoint `w` of the leg from `a`: within `within_nm` of it, or
/// beyond the line through it square to the leg (so a cut corner does not call the ship back)?
pub fn waypoint_passed(a: LatLon, w: LatLon, here: LatLon, within_nm: f64) -> bool {
    let (lx, ly) = crate::safety::local_nm(a, w);
    let (px, py) = crate::safety::local_nm(w, here);
    here.distance_nm(w) < within_nm || px * lx + py * ly > 0.0
}

/// The fuel rate (t/h, never negative) the environment charges for a step just sailed: `state`
/// after the step (at `time_ms`, its end), `stw` through water, `cur` the step's current and
/// `dist_nm` the distance it made good. The least-fuel optimiser costs its plans with this too,
/// so that a plan's fuel is the environment's.
pub fn step_fuel_rate(
    w: &World,
    state: &OwnShipState,
    stw: f64,
    cur: Current,
    dist_nm: f64,
    time_ms: UnixMs,
) -> f64 {
    let s = &w.scenario;
    let dt_s = s.time.step_min * 60.0;
    let h = state.heading_deg.to_radians();
    let along = (cur.u_ms * h.sin() + cur.v_ms * h.cos()) / MS_PER_KN;
    // The model learned `distance_nm` over its records' interval (an hour for seaway's
    // records, a day for noon reports), not over this step: scale the step's distance to it.
    let fin = FuelInput {
        time_ms,
        distance_nm: dist_nm * w.fuel.record_interval_h() * 3600.0 / dt_s,
        lat_deg: state.pos.lat_deg,
        lon_deg: state.pos.lon_deg,
        sog_kn: state.sog_kn,
        stw_kn: stw,
        current_along_kn: along,
        loa_m: s.own_ship.loa_m,
        beam_m: s.own_ship.beam_m,
        gt: s.own_ship.gt,
        ship_type: s.own_ship.ship_type,
    };
    w.fuel.predict_one(&fin).max(0.0)
}

/// The closest distance (nm) from `p` to the leg `a → b`, in the flat local frame at `a` (legs
/// are a few nautical miles long).
pub fn leg_closest_nm(a: LatLon, b: LatLon, p: LatLon) -> f64 {
    let (x, y) = off_leg(local_nm(a, b), local_nm(a, p));
    (x.powi(2) + y.powi(2)).sqrt()
}

/// The offset of `p` from the nearest point of the leg from the origin to `b` (plane, nm).
pub(crate) fn off_leg((bx, by): (f64, f64), (px, py): (f64, f64)) -> (f64, f64) {
    let len2 = bx * bx + by * by;
    let f = if len2 > 0.0 {
        ((px * bx + py * by) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - f * bx, py - f * by)
}

/// Where the state's positions are normalised: `(lat0, lon0, span_deg)` with
/// `x = (lat − lat0) / span`, the same span on both axes in the route frame.
fn position_frame(s: &Scenario) -> (f64, f64, f64, f64) {
    let r = &s.region;
    if s.observation.position_frame == PositionFrame::Region {
        return (
            r.lat_min,
            r.lon_min,
            r.lat_max - r.lat_min,
            r.lon_max - r.lon_min,
        );
    }
    let (a, b) = (s.from(), s.to());
    let half = (a.lat_deg - b.lat_deg)
        .abs()
        .max((a.lon_deg - b.lon_deg).abs())
        / 2.0
        + 1.0;
    let (clat, clon) = ((a.lat_deg + b.lat_deg) / 2.0, (a.lon_deg + b.lon_deg) / 2.0);
    (clat - half, clon - half, 2.0 * half, 2.0 * half)
}

/// Bounds of the normalised positions over the whole region (a step outside it, which ends
/// the episode, may reach a little beyond).
pub fn position_bounds(s: &Scenario) -> ([f32; 2], [f32; 2]) {
    let (lat0, lon0, slat, slon) = position_frame(s);
    let r = &s.region;
    let m = 0.05;
    (
        [
            ((r.lat_min - lat0) / slat - m) as f32,
            ((r.lat_max - lat0) / slat + m) as f32,
        ],
        [
            ((r.lon_min - lon0) / slon - m) as f32,
            ((r.lon_max - lon0) / slon + m) as f32,
        ],
    )
}

fn empty_metrics(seed: u64) -> EpisodeMetrics {
    EpisodeMetrics {
        seed,
        ar: 0.0,
        afc: 0.0,
        ass: 0.0,
        arrived: false,
        outcome: Outcome::Running,
        arrival_vs_deadline_min: None,
        co2_t: 0.0,
        min_cpa_nm: None,
        close_quarters: BTreeMap::new(),
        shield_steps: 0,
        steps: 0,
        distance_nm: 0.0,
        track: Vec::new(),
        discounted_ar: None,
    }
}

/// The 3 × P × P image centred on the own ship: channel 0 occupancy (traffic, and land when
/// configured), channel 1 SOG / 30 kn, channel 2 COG as (1 − cos COG)/2, so 0° and 360° meet
/// (relative to the heading when heading-up). Row 0 is the top (north, or ahead).
pub fn render_image(
    img: &mut [f32],
    s: &Scenario,
    mask: &LandMask,
    traffic: &TrafficFrames,
    k: usize,
    own: &OwnShipState,
    near: &mut Vec<u32>,
) {
    let p = s.observation.pixels;
    let win = s.observation.window_nm;
    let half = win / 2.0;
    let px = win / p as f64;
    img.fill(0.0);
    let (sin_h, cos_h) = own.heading_deg.to_radians().sin_cos();
    let rotate = |x: f64, y: f64| {
        if s.observation.heading_up {
            (x * cos_h - y * sin_h, x * sin_h + y * cos_h)
        } else {
            (x, y)
        }
    };
    let nm_per_deg = seaway_core::geo::EARTH_RADIUS_NM.to_radians();
    let lat_c = own.pos.lat_deg.to_radians().cos();
    // The window's corners reach half·√2 from the centre in any rotation.
    let reach_lat = half * std::f64::consts::SQRT_2 / nm_per_deg;
    let reach_lon = reach_lat / lat_c.max(0.1);
    let window = seaway_core::geo::BBox {
        lat_min_deg: own.pos.lat_deg - reach_lat,
        lat_max_deg: own.pos.lat_deg + reach_lat,
        lon_min_deg: own.pos.lon_deg - reach_lon,
        lon_max_deg: own.pos.lon_deg + reach_lon,
    };
    if s.observation.land_in_occupancy && mask.may_have_land(&window) {
        for row in 0..p {
            for col in 0..p {
                let (x, y) = (
                    (col as f64 + 0.5) * px - half,
                    half - (row as f64 + 0.5) * px,
                );
                // Back from the (possibly rotated) image frame to east/north.
                let (e, n) = if s.observation.heading_up {
                    (x * cos_h + y * sin_h, -x * sin_h + y * cos_h)
                } else {
                    (x, y)
                };
                let q = LatLon::new(
                    own.pos.lat_deg + n / nm_per_deg,
                    own.pos.lon_deg + e / (nm_per_deg * lat_c),
                );
                if mask.is_land_raster(q) {
                    img[row * p + col] = 1.0;
                }
            }
        }
    }
    traffic.near(k, own.pos, half * std::f64::consts::SQRT_2, near);
    let frame = traffic.frame(k);
    for &i in near.iter() {
        let t = &frame.ships[i as usize];
        let (e, n) = local_nm(own.pos, t.pos);
        let (x, y) = rotate(e, n);
        if x.abs() >= half || y.abs() >= half {
            continue;
        }
        let col = ((x + half) / px) as usize;
        let row = ((half - y) / px) as usize;
        let cog = if s.observation.heading_up {
            normalize_deg(t.cog_deg - own.heading_deg)
        } else {
            t.cog_deg
        };
        let at = row.min(p - 1) * p + col.min(p - 1);
        img[at] = 1.0;
        img[p * p + at] = (t.sog_kn / 30.0).min(1.0) as f32;
        img[2 * p * p + at] = ((1.0 - cog.to_radians().cos()) / 2.0) as f32;
    }
}
