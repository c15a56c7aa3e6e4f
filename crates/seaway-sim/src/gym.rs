//! An environment interface in the Gymnasium spirit, its wrappers and a checker.
//!
//! `reset(seed, options)` starts an episode; `step(action)` returns the reward and whether the
//! episode was *terminated* (a terminal state: do not bootstrap) or *truncated* (cut off: do).
//! Observations are read in place through [`Env::observation`] (a 1-D state and an optional
//! C×H×W image), so vectorised callers copy straight into their own batch buffers.
//! Actions are in the environment's physical units, within [`Env::action_space`].

use crate::env::{Action, EnvError, EpisodeMetrics, NavEnv, Outcome};
use serde::Serialize;

/// A box of `low..=high` per element.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxSpace {
    pub low: Vec<f32>,
    pub high: Vec<f32>,
}

impl BoxSpace {
    pub fn dim(&self) -> usize {
        self.low.len()
    }
    pub fn contains(&self, x: &[f32]) -> bool {
        x.len() == self.low.len()
            && x.iter()
                .zip(self.low.iter().zip(&self.high))
                .all(|(v, (l, h))| v.is_finite() && *v >= *l && *v <= *h)
    }
    /// Maps `u` in [−1, 1] per element onto the box (how agents with tanh-squashed outputs act).
    pub fn from_unit(&self, u: &[f32], out: &mut [f32]) {
        for ((o, &u), (l, h)) in out.iter_mut().zip(u).zip(self.low.iter().zip(&self.high)) {
            *o = l + (u.clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l);
        }
    }
}

/// The observation space: a state vector and, when `image_shape` is set, a C×H×W image.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObservationSpace {
    pub state: BoxSpace,
    pub image_shape: Option<[usize; 3]>,
    /// Every image element lies in `image_low..=image_high`.
    pub image_low: f32,
    pub image_high: f32,
}

impl ObservationSpace {
    pub fn image_len(&self) -> usize {
        self.image_shape.map_or(0, |[c, h, w]| c * h * w)
    }
}

/// An observation, borrowed from the environment's own buffers.
#[derive(Debug, Clone, Copy)]
pub struct ObsRef<'a> {
    pub state: &'a [f32],
    pub image: &'a [f32],
}

/// What `reset` may be told besides the seed.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ResetOptions {
    /// The curriculum's episode index e, for the arrival threshold ω(e).
    pub episode: u64,
}

/// Return and length of a finished episode (set by [`EpisodeStats`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpisodeStat {
    pub episode_return: f64,
    pub length: usize,
}

/// The state and image that ended an episode (set by [`AutoReset`], whose returned
/// observation is already the next episode's first).
#[derive(Debug, Clone, PartialEq)]
pub struct FinalObservation {
    pub state: Vec<f32>,
    pub image: Vec<f32>,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Info {
    /// How the navigation episode stands (None for environments without outcomes).
    pub outcome: Option<Outcome>,
    pub episode: Option<EpisodeStat>,
    pub final_observation: Option<Box<FinalObservation>>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

impl Transition {
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// An environment: reset with a seed, step with an action.
pub trait Env: Send {
    fn observation_space(&self) -> ObservationSpace;
    fn action_space(&self) -> BoxSpace;
    fn reset(&mut self, seed: u64, options: ResetOptions) -> Result<(), EnvError>;
    /// One step; `action` has `action_space().dim()` elements and is clipped to the space.
    fn step(&mut self, action: &[f32]) -> Result<Transition, EnvError>;
    fn observation(&self) -> ObsRef<'_>;
    /// The navigation metrics of the episode so far (AR, AFC, ASS, arrival, …), for
    /// environments that keep them.
    fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        None
    }
}

impl<E: Env + ?Sized> Env for Box<E> {
    fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        (**self).episode_metrics()
    }
    fn observation_space(&self) -> ObservationSpace {
        (**self).observation_space()
    }
    fn action_space(&self) -> BoxSpace {
        (**self).action_space()
    }
    fn reset(&mut self, seed: u64, options: ResetOptions) -> Result<(), EnvError> {
        (**self).reset(seed, options)
    }
    fn step(&mut self, action: &[f32]) -> Result<Transition, EnvError> {
        (**self).step(action)
    }
    fn observation(&self) -> ObsRef<'_> {
        (**self).observation()
    }
}

/// A correction `x` clipped to ±`range`, with the dead band: none within `band · range` of
/// zero, and from zero at the band's edge to `range` at the range's.
fn correction(x: f64, range: f64, band: f64) -> f64 {
    let x = x.clamp(-range, range);
    let edge = band * range;
    if x.abs() <= edge {
        0.0
    } else {
        x.signum() * (x.abs() - edge) / (1.0 - band)
    }
}

fn bad_action(n: usize, want: usize) -> EnvError {
    EnvError::Interface(format!("action has {n} values, the action space {want}"))
}

impl Env for NavEnv {
    fn observation_space(&self) -> ObservationSpace {
        let p = self.world.scenario.observation.pixels;
        let (la, lo) = crate::env::position_bounds(&self.world.scenario);
        let (dl, dh) = if self.world.scenario.observation.destination
            != crate::scenario::DestinationSlots::Absolute
        {
            ([-1.0, -1.0], [1.0, 1.0])
        } else {
            ([la[0], lo[0]], [la[1], lo[1]])
        };
        let mut low = vec![la[0], lo[0], dl[0], dl[1], -1.0, -1.0, -1.0, -1.0, 0.0];
        let mut high = vec![la[1], lo[1], dh[0], dh[1], 1.0, 1.0, 1.0, 1.0, 1.0];
        if self.world.scenario.observation.time_to_deadline {
            low.push(-1.0);
            high.push(1.0);
        }
        for _ in 0..self.world.scenario.observation.threats {
            low.extend([-1.0, -1.0, 0.0, -1.0, -1.0]);
            high.extend([1.0; 5]);
        }
        if self.plan_command().is_some() {
            // The plan's heading change (of the largest turn) and speed (of the top speed).
            low.extend([-1.0, 0.0]);
            high.extend([1.0, 1.0]);
        }
        ObservationSpace {
            state: BoxSpace { low, high },
            image_shape: Some([3, p, p]),
            image_low: 0.0,
            image_high: 1.0,
        }
    }
    /// The heading change (deg) and speed through water (kn); in the `plan` action mode the
    /// corrections to the plan's, ±`max_turn_deg` and ±`speed_range_kn`.
    fn action_space(&self) -> BoxSpace {
        let s = &self.world.scenario;
        let o = &s.own_ship;
        if self.plan_command().is_some() {
            let dv = s.action.speed_range_kn as f32;
            return BoxSpace {
                low: vec![-o.max_turn_deg as f32, -dv],
                high: vec![o.max_turn_deg as f32, dv],
            };
        }
        BoxSpace {
            low: vec![-o.max_turn_deg as f32, o.stw_min_kn as f32],
            high: vec![o.max_turn_deg as f32, o.stw_max_kn as f32],
        }
    }
    fn reset(&mut self, seed: u64, options: ResetOptions) -> Result<(), EnvError> {
        NavEnv::reset(self, seed, options.episode).map(|_| ())
    }
    fn step(&mut self, action: &[f32]) -> Result<Transition, EnvError> {
        if action.len() != 2 {
            return Err(bad_action(action.len(), 2));
        }
        if let Some(v) = action.iter().find(|v| !v.is_finite()) {
            return Err(EnvError::Interface(format!(
                "action {action:?} holds {v}: the heading change and speed must be finite"
            )));
        }
        let mut a = Action {
            dpsi_deg: action[0] as f64,
            stw_kn: action[1] as f64,
        };
        if let Some(plan) = self.plan_command() {
            // The correction, clipped to its own range, on the plan's command; `step` clips
            // the sum to the ship's.
            let s = &self.world.scenario;
            let band = s.action.deadband;
            a.dpsi_deg = plan.dpsi_deg + correction(a.dpsi_deg, s.own_ship.max_turn_deg, band);
            a.stw_kn = plan.stw_kn + correction(a.stw_kn, s.action.speed_range_kn, band);
        }
        let st = NavEnv::step(self, a);
        Ok(Transition {
            reward: st.reward,
            terminated: st.terminated,
            truncated: st.truncated,
            info: Info {
                outcome: Some(st.outcome),
                ..Info::default()
            },
        })
    }
    fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        Some(self.metrics.clone())
    }
    fn observation(&self) -> ObsRef<'_> {
        let o = NavEnv::observation(self);
        ObsRef {
            state: &o.state,
            image: &o.image,
        }
    }
}

/// Adds each finished episode's return and length to the step's info.
pub struct EpisodeStats<E> {
    pub inner: E,
    ret: f64,
    len: usize,
}

impl<E: Env> EpisodeStats<E> {
    pub fn new(inner: E) -> Self {
        Self {
            inner,
            ret: 0.0,
            len: 0,
        }
    }
}

impl<E: Env> Env for EpisodeStats<E> {
    fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        self.inner.episode_metrics()
    }
    fn observation_space(&self) -> ObservationSpace {
        self.inner.observation_space()
    }
    fn action_space(&self) -> BoxSpace {
        self.inner.action_space()
    }
    fn reset(&mut self, seed: u64, options: ResetOptions) -> Result<(), EnvError> {
        self.ret = 0.0;
        self.len = 0;
        self.inner.reset(seed, options)
    }
    fn step(&mut self, action: &[f32]) -> Result<Transition, EnvError> {
        let mut t = self.inner.step(action)?;
        self.ret += t.reward;
        self.len += 1;
        if t.done() {
            t.info.episode = Some(EpisodeStat {
                episode_return: self.ret,
                length: self.len,
            });
            self.ret = 0.0;
            self.len = 0;
        }
        Ok(t)
    }
    fn observation(&self) -> ObsRef<'_> {
        self.inner.observation()
    }
}

/// Starts the next episode as soon as one ends (seed + `seed_stride`, curriculum episode + 1),
/// keeping the ending observation in the info.
pub struct AutoReset<E> {
    pub inner: E,
    seed: u64,
    seed_stride: u64,
    options: ResetOptions,
}

impl<E: Env> AutoReset<E> {
    pub fn new(inner: E, seed_stride: u64) -> Self {
        Self {
            inner,
            seed: 0,
            seed_stride: seed_stride.max(1),
            options: ResetOptions::default(),
        }
    }
    /// The seed and options of the episode now running.
    pub fn current(&self) -> (u64, ResetOptions) {
        (self.seed, self.options)
    }
}

impl<E: Env> Env for AutoReset<E> {
    fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        self.inner.episode_metrics()
    }
    fn observation_space(&self) -> ObservationSpace {
        self.inner.observation_space()
    }
    fn action_space(&self) -> BoxSpace {
        self.inner.action_space()
    }
    fn reset(&mut self, seed: u64, options: ResetOptions) -> Result<(), EnvError> {
        self.seed = seed;
        self.options = options;
        self.inner.reset(seed, options)
    }
    fn step(&mut self, action: &[f32]) -> Result<Transition, EnvError> {
        let mut t = self.inner.step(action)?;
        if t.done() {
            let o = self.inner.observation();
            t.info.final_observation = Some(Box::new(FinalObservation {
                state: o.state.to_vec(),
                image: o.image.to_vec(),
            }));
            self.seed += self.seed_stride;
            self.options.episode += 1;
            self.inner.reset(self.seed, self.options)?;
        }
        Ok(t)
    }
    fn observation(&self) -> ObsRef<'_> {
        self.inner.observation()
    }
}

/// A point mass on a plane that must reach the origin: the tiny continuous task the agents'
/// tests learn within seconds. State: position x, y in [−1, 1]; action: velocity (vx, vy) in
/// [−1, 1], moved by 0.1 · action per step; reward: the decrease of the distance to the goal,
/// plus 1 on reaching it (within 0.1); truncated after 50 steps.
pub struct PointMass {
    pos: [f32; 2],
    steps: usize,
    rng: u64,
}

impl Default for PointMass {
    fn default() -> Self {
        Self {
            pos: [0.0; 2],
            steps: 0,
            rng: 1,
        }
    }
}

impl PointMass {
    pub const MAX_STEPS: usize = 50;

    fn next_unit(&mut self) -> f32 {
        // SplitMix64: small, seedable, and the same on every platform.
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
}

impl Env for PointMass {
    fn observation_space(&self) -> ObservationSpace {
        ObservationSpace {
            state: BoxSpace {
                low: vec![-1.0; 2],
                high: vec![1.0; 2],
            },
            image_shape: None,
            image_low: 0.0,
            image_high: 0.0,
        }
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace {
            low: vec![-1.0; 2],
            high: vec![1.0; 2],
        }
    }
    fn reset(&mut self, seed: u64, _options: ResetOptions) -> Result<(), EnvError> {
        self.rng = seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5DEE_CE66;
        // Start at least 0.5 from the goal.
        loop {
            self.pos = [self.next_unit(), self.next_unit()];
            if self.pos[0].hypot(self.pos[1]) >= 0.5 {
                break;
            }
        }
        self.steps = 0;
        Ok(())
    }
    fn step(&mut self, action: &[f32]) -> Result<Transition, EnvError> {
        if action.len() != 2 {
            return Err(bad_action(action.len(), 2));
        }
        let d0 = self.pos[0].hypot(self.pos[1]);
        for (p, a) in self.pos.iter_mut().zip(action) {
            *p = (*p + 0.1 * a.clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        }
        self.steps += 1;
        let d1 = self.pos[0].hypot(self.pos[1]);
        let arrived = d1 < 0.1;
        Ok(Transition {
            reward: (d0 - d1) as f64 + if arrived { 1.0 } else { 0.0 },
            terminated: arrived,
            truncated: !arrived && self.steps >= Self::MAX_STEPS,
            info: Info::default(),
        })
    }
    fn observation(&self) -> ObsRef<'_> {
        ObsRef {
            state: &self.pos,
            image: &[],
        }
    }
}

/// What [`check_env`] saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    pub steps: usize,
    pub episodes_ended: usize,
}

/// Checks an environment against the interface's contract: spaces well formed, observations
/// of the declared shapes, finite and within the spaces after reset and every step, rewards
/// finite, never terminated and truncated at once, and reset with the same seed reproducing
/// the same first observation. Steps `steps` times with actions spread over the action space
/// (resetting after an episode ends unless the environment resets itself).
pub fn check_env(env: &mut dyn Env, seed: u64, steps: usize) -> Result<CheckReport, String> {
    let os = env.observation_space();
    let acts = env.action_space();
    if os.state.low.len() != os.state.high.len() || acts.low.len() != acts.high.len() {
        return Err("space bounds of different lengths".into());
    }
    if os.state.low.iter().zip(&os.state.high).any(|(l, h)| l > h)
        || acts.low.iter().zip(&acts.high).any(|(l, h)| l > h)
        || os.image_low > os.image_high
    {
        return Err("a space has low above high".into());
    }
    let check_obs = |env: &dyn Env, when: &str| -> Result<(), String> {
        let o = env.observation();
        if o.state.len() != os.state.dim() {
            return Err(format!(
                "{when}: state has {} values, the space {}",
                o.state.len(),
                os.state.dim()
            ));
        }
        if !os.state.contains(o.state) {
            return Err(format!("{when}: state {:?} outside its space", o.state));
        }
        if o.image.len() != os.image_len() {
            return Err(format!(
                "{when}: image has {} values, the space {}",
                o.image.len(),
                os.image_len()
            ));
        }
        if let Some(v) = o
            .image
            .iter()
            .find(|v| !(v.is_finite() && **v >= os.image_low && **v <= os.image_high))
        {
            return Err(format!("{when}: image value {v} outside its space"));
        }
        Ok(())
    };
    env.reset(seed, ResetOptions::default())
        .map_err(|e| e.to_string())?;
    check_obs(env, "reset")?;
    let first = (
        env.observation().state.to_vec(),
        env.observation().image.to_vec(),
    );
    env.reset(seed, ResetOptions::default())
        .map_err(|e| e.to_string())?;
    if (env.observation().state, env.observation().image) != (&first.0[..], &first.1[..]) {
        return Err("reset with the same seed gave a different observation".into());
    }
    let mut ended = 0;
    let mut a = vec![0f32; acts.dim()];
    for k in 0..steps {
        // A deterministic sweep over the box: each coordinate visits low, high and between.
        for (i, x) in a.iter_mut().enumerate() {
            let f = (((k * 7 + i * 3) % 11) as f32) / 10.0;
            *x = acts.low[i] + f * (acts.high[i] - acts.low[i]);
        }
        let t = env.step(&a).map_err(|e| e.to_string())?;
        if !t.reward.is_finite() {
            return Err(format!("step {k}: reward {}", t.reward));
        }
        if t.terminated && t.truncated {
            return Err(format!("step {k}: terminated and truncated at once"));
        }
        if let Some(f) = &t.info.final_observation {
            if !os.state.contains(&f.state) || f.image.len() != os.image_len() {
                return Err(format!("step {k}: final observation outside its space"));
            }
        }
        check_obs(env, &format!("step {k}"))?;
        if t.done() {
            ended += 1;
            if t.info.final_observation.is_none() {
                env.reset(seed + ended as u64, ResetOptions::default())
                    .map_err(|e| e.to_string())?;
                check_obs(env, &format!("reset after step {k}"))?;
            }
        }
    }
    Ok(CheckReport {
        steps,
        episodes_ended: ended,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_mass_rewards_progress_and_ends_at_the_goal() {
        let mut e = PointMass::default();
        e.reset(3, ResetOptions::default()).unwrap();
        let p = e.observation().state.to_vec();
        let d = p[0].hypot(p[1]);
        // Heading straight for the goal at full speed arrives in about d / 0.1 steps.
        let mut total = 0.0;
        let mut steps = 0;
        loop {
            let s = e.observation().state.to_vec();
            let n = s[0].hypot(s[1]).max(1e-6);
            let t = e.step(&[-s[0] / n, -s[1] / n]).unwrap();
            total += t.reward;
            steps += 1;
            if t.done() {
                assert!(t.terminated);
                break;
            }
        }
        assert_eq!(steps, ((d - 0.1) / 0.1).ceil() as usize);
        assert!((total - (1.0 + d as f64 - 0.1)).abs() < 0.1, "{total}");
    }

    #[test]
    fn wrappers_report_returns_and_reset_themselves() {
        let mut e = AutoReset::new(EpisodeStats::new(PointMass::default()), 1);
        e.reset(0, ResetOptions::default()).unwrap();
        let mut rets = Vec::new();
        let mut sum = 0.0;
        for _ in 0..200 {
            // Standing still: every episode is truncated after MAX_STEPS with return 0.
            let t = e.step(&[0.0, 0.0]).unwrap();
            sum += t.reward;
            if let Some(s) = t.info.episode {
                assert_eq!(s.length, PointMass::MAX_STEPS);
                assert!(t.truncated && t.info.final_observation.is_some());
                rets.push(s.episode_return);
            }
        }
        assert_eq!(rets.len(), 200 / PointMass::MAX_STEPS);
        assert_eq!(sum, 0.0);
        assert_eq!(e.current(), (4, ResetOptions { episode: 4 }));
        check_env(&mut e, 1, 300).unwrap();
        check_env(&mut PointMass::default(), 1, 300).unwrap();
    }

    #[test]
    fn the_checker_catches_a_broken_environment() {
        /// A point mass broken in one of two ways.
        struct Broken(PointMass, bool, u64);
        impl Env for Broken {
            fn observation_space(&self) -> ObservationSpace {
                self.0.observation_space()
            }
            fn action_space(&self) -> BoxSpace {
                self.0.action_space()
            }
            fn reset(&mut self, s: u64, o: ResetOptions) -> Result<(), EnvError> {
                // Mode false: a reset that ignores its seed.
                self.2 += 1;
                self.0.reset(if self.1 { s } else { s + self.2 }, o)
            }
            fn step(&mut self, a: &[f32]) -> Result<Transition, EnvError> {
                let mut t = self.0.step(a)?;
                // Mode true: a NaN reward on the fifth step.
                if self.1 && self.0.steps == 5 {
                    t.reward = f64::NAN;
                }
                Ok(t)
            }
            fn observation(&self) -> ObsRef<'_> {
                self.0.observation()
            }
        }
        let err = check_env(&mut Broken(PointMass::default(), true, 0), 0, 50).unwrap_err();
        assert!(err.contains("step 4: reward NaN"), "{err}");
        let err = check_env(&mut Broken(PointMass::default(), false, 0), 0, 50).unwrap_err();
        assert!(err.contains("same seed"), "{err}");
    }
}
