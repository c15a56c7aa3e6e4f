//! Many copies of an environment stepped in parallel (rayon) into preallocated buffers, with
//! auto-reset: a finished copy starts its next episode (next seed) at once, and its final
//! metrics are kept for the caller.

use crate::env::{Action, EnvError, EpisodeMetrics, NavEnv, World};
use rayon::prelude::*;
use std::sync::Arc;

pub struct VecEnv {
    pub envs: Vec<NavEnv>,
    /// `[n][9]` states and `[n][3·P·P]` images of the latest observations.
    pub states: Vec<f32>,
    pub images: Vec<f32>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// Metrics of episodes that ended during the last `step`.
    pub finished: Vec<EpisodeMetrics>,
    seeds: Vec<u64>,
    episodes: Vec<u64>,
    stride: u64,
}

impl VecEnv {
    /// `n` copies sharing one world; copy i starts with seed `seed0 + i`.
    pub fn new(world: Arc<World>, n: usize, seed0: u64) -> Result<VecEnv, EnvError> {
        let p = world.scenario.observation.pixels;
        let img = 3 * p * p;
        world.prewarm((0..n as u64).map(|i| seed0 + i))?;
        let mut envs = Vec::with_capacity(n);
        for i in 0..n {
            let mut e = NavEnv::new(world.clone())?;
            e.reset(seed0 + i as u64, 0)?;
            envs.push(e);
        }
        let mut v = VecEnv {
            envs,
            states: vec![0.0; n * 9],
            images: vec![0.0; n * img],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            finished: Vec::new(),
            seeds: (0..n as u64).map(|i| seed0 + i).collect(),
            episodes: vec![0; n],
            stride: n as u64,
        };
        v.copy_obs();
        Ok(v)
    }

    fn copy_obs(&mut self) {
        let img = self.images.len() / self.envs.len().max(1);
        self.states
            .par_chunks_mut(9)
            .zip(self.images.par_chunks_mut(img))
            .zip(self.envs.par_iter())
            .for_each(|((s, im), e)| {
                let o = e.observation();
                s.copy_from_slice(&o.state);
                im.copy_from_slice(&o.image);
            });
    }

    /// Steps every copy with its action; finished copies reset with their next seed.
    pub fn step(&mut self, actions: &[Action]) -> Result<(), EnvError> {
        assert_eq!(actions.len(), self.envs.len(), "one action per copy");
        let img = self.images.len() / self.envs.len().max(1);
        let stride = self.stride;
        let results: Vec<Result<Option<EpisodeMetrics>, EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(actions.par_iter())
            .zip(self.rewards.par_iter_mut())
            .zip(
                self.terminated
                    .par_iter_mut()
                    .zip(self.truncated.par_iter_mut()),
            )
            .zip(
                self.states
                    .par_chunks_mut(9)
                    .zip(self.images.par_chunks_mut(img)),
            )
            .zip(self.seeds.par_iter_mut().zip(self.episodes.par_iter_mut()))
            .map(|(((((e, a), r), (te, tr)), (s, im)), (seed, ep))| {
                let st = e.step(*a);
                *r = st.reward;
                *te = st.terminated;
                *tr = st.truncated;
                let mut done = None;
                if st.terminated || st.truncated {
                    done = Some(e.metrics.clone());
                    *seed += stride;
                    *ep += 1;
                    e.reset(*seed, *ep)?;
                }
                let o = e.observation();
                s.copy_from_slice(&o.state);
                im.copy_from_slice(&o.image);
                Ok(done)
            })
            .collect();
        self.finished.clear();
        for r in results {
            if let Some(m) = r? {
                self.finished.push(m);
            }
        }
        Ok(())
    }
}
