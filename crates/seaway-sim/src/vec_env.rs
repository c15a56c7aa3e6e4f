//! The vectorised environment: many copies of any [`Env`] stepped in parallel (rayon) into
//! flat batch buffers, with auto-reset and the curriculum's episode counter. Training steps its
//! copies through it, and `seaway env bench` measures it as training uses it.
//!
//! The curriculum index e of an episode is the number of episodes *finished* when it starts, so
//! an episode abandoned at a checkpoint (resume restarts every copy) consumes no index: no
//! episode is counted twice or lost. Resets are assigned in copy order after the parallel
//! step, so results do not depend on the thread count.

use crate::env::{EnvError, EpisodeMetrics};
use crate::gym::{BoxSpace, Env, ResetOptions};
use rayon::prelude::*;

/// A finished episode.
#[derive(Debug, Clone)]
pub struct Finished {
    pub copy: usize,
    pub seed: u64,
    /// Its curriculum index e.
    pub episode_index: u64,
    pub episode_return: f64,
    pub length: usize,
    pub terminated: bool,
    pub metrics: Option<EpisodeMetrics>,
}

/// Copies of one environment type; `Box<dyn Env>` (the default) takes any.
pub struct Envs<E: Env = Box<dyn Env>> {
    envs: Vec<E>,
    pub state_dim: usize,
    pub image_len: usize,
    pub action_space: BoxSpace,
    /// `[n][state_dim]` and `[n][image_len]`: the latest observations.
    pub states: Vec<f32>,
    pub images: Vec<f32>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// For copies truncated at the last step: the observation that ended the episode (the
    /// buffers above already hold the next episode's first), to bootstrap from.
    pub final_obs: Vec<Option<(Vec<f32>, Vec<f32>)>>,
    pub finished: Vec<Finished>,
    /// Episodes finished so far (the curriculum's e for the next reset).
    pub episodes_finished: u64,
    /// Episodes started so far (traffic seeds are `seed_base + started`).
    pub episodes_started: u64,
    seed_base: u64,
    current: Vec<(u64, u64)>,
    returns: Vec<f64>,
    lengths: Vec<usize>,
    scratch: Vec<f32>,
}

impl<E: Env> Envs<E> {
    /// Copies made by `make`, reset with seeds `seed_base + started`, counting from the given
    /// episode counters (zero for a fresh run; the checkpoint's on resume).
    pub fn new(
        n: usize,
        make: impl Fn() -> Result<E, EnvError>,
        seed_base: u64,
        episodes_finished: u64,
        episodes_started: u64,
    ) -> Result<Envs<E>, EnvError> {
        let envs: Vec<E> = (0..n).map(|_| make()).collect::<Result<_, _>>()?;
        let os = envs[0].observation_space();
        let mut v = Envs {
            state_dim: os.state.dim(),
            image_len: os.image_len(),
            action_space: envs[0].action_space(),
            states: vec![0.0; n * os.state.dim()],
            images: vec![0.0; n * os.image_len()],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            final_obs: vec![None; n],
            finished: Vec::new(),
            episodes_finished,
            episodes_started,
            seed_base,
            current: vec![(0, 0); n],
            returns: vec![0.0; n],
            lengths: vec![0; n],
            scratch: Vec::new(),
            envs,
        };
        let all: Vec<usize> = (0..n).collect();
        v.reset_copies(&all)?;
        Ok(v)
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The copies, in order.
    pub fn copies(&self) -> &[E] {
        &self.envs
    }

    /// The copies, to change their settings (not their episodes: step them through [`Envs::step`]).
    pub fn copies_mut(&mut self) -> &mut [E] {
        &mut self.envs
    }

    fn reset_copies(&mut self, which: &[usize]) -> Result<(), EnvError> {
        for &i in which {
            self.current[i] = (
                self.seed_base + self.episodes_started,
                self.episodes_finished,
            );
            self.episodes_started += 1;
        }
        let (sd, il) = (self.state_dim, self.image_len);
        let current = &self.current;
        let mut todo: Vec<(usize, &mut E)> = self
            .envs
            .iter_mut()
            .enumerate()
            .filter(|(i, _)| which.contains(i))
            .collect();
        todo.par_iter_mut().try_for_each(|(i, e)| {
            let (seed, ep) = current[*i];
            e.reset(seed, ResetOptions { episode: ep })
        })?;
        for &i in which {
            let o = self.envs[i].observation();
            self.states[i * sd..(i + 1) * sd].copy_from_slice(o.state);
            self.images[i * il..(i + 1) * il].copy_from_slice(o.image);
            self.returns[i] = 0.0;
            self.lengths[i] = 0;
        }
        Ok(())
    }

    /// Steps copy i with `unit_actions[i·A..(i+1)·A]` in [−1, 1], mapped onto the action space.
    pub fn step_unit(&mut self, unit_actions: &[f32]) -> Result<(), EnvError> {
        let a = self.action_space.dim();
        self.scratch.resize(unit_actions.len(), 0.0);
        for (u, o) in unit_actions.chunks(a).zip(self.scratch.chunks_mut(a)) {
            self.action_space.from_unit(u, o);
        }
        let acts = std::mem::take(&mut self.scratch);
        let r = self.step(&acts);
        self.scratch = acts;
        r
    }

    /// Steps copy i with `actions[i·A..(i+1)·A]` in the environment's units.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), EnvError> {
        let a = self.action_space.dim();
        let (sd, il) = (self.state_dim, self.image_len);
        // Every copy owns its slice of the batch buffers; environments without an image get
        // empty slices (chunking an empty buffer would yield no chunks and skip every copy).
        let mut image_slices: Vec<&mut [f32]> = if il > 0 {
            self.images.chunks_mut(il).collect()
        } else {
            (0..self.envs.len())
                .map(|_| <&mut [f32]>::default())
                .collect()
        };
        let results: Vec<Result<(f64, bool, bool), EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(actions.par_chunks(a))
            .zip(self.states.par_chunks_mut(sd))
            .zip(image_slices.par_iter_mut())
            .map(|(((e, act), s), im)| {
                let t = e.step(act)?;
                let o = e.observation();
                s.copy_from_slice(o.state);
                im.copy_from_slice(o.image);
                Ok((t.reward, t.terminated, t.truncated))
            })
            .collect();
        drop(image_slices);
        self.finished.clear();
        let mut ended = Vec::new();
        for (i, r) in results.into_iter().enumerate() {
            let (rew, te, tr) = r?;
            self.rewards[i] = rew as f32;
            self.terminated[i] = te;
            self.truncated[i] = tr;
            self.final_obs[i] = None;
            self.returns[i] += rew;
            self.lengths[i] += 1;
            if te || tr {
                if tr {
                    self.final_obs[i] = Some((
                        self.states[i * sd..(i + 1) * sd].to_vec(),
                        self.images[i * il..(i + 1) * il].to_vec(),
                    ));
                }
                self.finished.push(Finished {
                    copy: i,
                    seed: self.current[i].0,
                    episode_index: self.current[i].1,
                    episode_return: self.returns[i],
                    length: self.lengths[i],
                    terminated: te,
                    metrics: self.envs[i].episode_metrics(),
                });
                ended.push(i);
            }
        }
        self.episodes_finished += ended.len() as u64;
        if !ended.is_empty() {
            self.reset_copies(&ended)?;
        }
        Ok(())
    }
}
