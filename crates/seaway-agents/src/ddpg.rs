//! DDPG: a deterministic actor, a Q critic, replay, target networks moved by Polyak
//! averaging, and Gaussian exploration noise in the unit action box.

use crate::nets::{batch_tensors, tensors_hwc, NetConfig, Trunk};
use crate::replay::{record_step, step_in_place, Replay};
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_distr::StandardNormal;
use seaway_kernels::tensor::{soft_update, to_vec};
use seaway_sim::vec_env::{Envs, Finished};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    pub n_envs: usize,
    pub buffer_size: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    pub gamma: f64,
    pub tau: f64,
    /// Standard deviation of the Gaussian exploration noise in the unit action box.
    pub noise_std: f32,
    /// Transitions collected with random actions before learning starts.
    pub learning_starts: usize,
    /// Environment steps (of all copies together) per gradient step.
    pub steps_per_update: usize,
    /// Vectorised steps per training iteration (one checkpoint unit).
    pub iteration_steps: usize,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        Self {
            n_envs: 4,
            buffer_size: 100_000,
            batch_size: 128,
            learning_rate: 1e-3,
            gamma: 0.99,
            tau: 0.005,
            noise_std: 0.1,
            learning_starts: 1000,
            steps_per_update: 4,
            iteration_steps: 64,
        }
    }
}

#[derive(Module, Debug)]
pub struct DetActor {
    pub trunk: Trunk,
    pub out: Linear,
}

impl DetActor {
    pub fn new(c: &NetConfig, ad: usize, device: &Device) -> Self {
        Self {
            trunk: Trunk::new(c, device),
            out: LinearConfig::new(c.hidden, ad).init(device),
        }
    }
    /// Actions in the unit box.
    pub fn forward(&self, s: Tensor<2>, im: Option<Tensor<4>>) -> Tensor<2> {
        self.out.forward(self.trunk.forward(s, im)).tanh()
    }
}

/// Q(s, a): the action joins the state branch.
#[derive(Module, Debug)]
pub struct QCritic {
    pub trunk: Trunk,
    pub out: Linear,
}

impl QCritic {
    pub fn new(c: &NetConfig, ad: usize, device: &Device) -> Self {
        let with_action = NetConfig {
            state_dim: c.state_dim + ad,
            ..*c
        };
        Self {
            trunk: Trunk::new(&with_action, device),
            out: LinearConfig::new(c.hidden, 1).init(device),
        }
    }
    pub fn forward(&self, s: Tensor<2>, a: Tensor<2>, im: Option<Tensor<4>>) -> Tensor<1> {
        let sa = Tensor::cat(vec![s, a], 1);
        self.out.forward(self.trunk.forward(sa, im)).flatten(0, 1)
    }
}

pub struct Ddpg {
    pub cfg: DdpgConfig,
    pub net: NetConfig,
    pub ad: usize,
    pub actor: DetActor,
    pub critic: QCritic,
    actor_t: DetActor,
    critic_t: QCritic,
    pub opt_actor: ModuleOptimizer,
    pub opt_critic: ModuleOptimizer,
    spare_a: Option<DetActor>,
    spare_c: Option<QCritic>,
    pub replay: Replay,
    pub device: Device,
    steps: u64,
}

impl Ddpg {
    pub fn new(cfg: DdpgConfig, net: NetConfig, ad: usize, seed: u64) -> Ddpg {
        let device = seaway_kernels::device().autodiff();
        device.seed(seed);
        let actor = DetActor::new(&net, ad, &device);
        let critic = QCritic::new(&net, ad, &device);
        let t = NetConfig::tiny();
        Ddpg {
            actor_t: actor.clone(),
            critic_t: critic.clone(),
            spare_a: Some(DetActor::new(&t, 1, &device)),
            spare_c: Some(QCritic::new(&t, 1, &device)),
            opt_actor: AdamConfig::new().init(),
            opt_critic: AdamConfig::new().init(),
            replay: Replay::new(cfg.buffer_size, net.state_dim, net.image, ad),
            actor,
            critic,
            net,
            ad,
            cfg,
            device,
            steps: 0,
        }
    }

    /// Online and target networks: (actor, critic, actor target, critic target).
    pub fn networks(&self) -> (&DetActor, &QCritic, &DetActor, &QCritic) {
        (&self.actor, &self.critic, &self.actor_t, &self.critic_t)
    }
    pub fn set_networks(&mut self, a: DetActor, c: QCritic, at: DetActor, ct: QCritic) {
        (self.actor, self.critic, self.actor_t, self.critic_t) = (a, c, at, ct);
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn set_steps(&mut self, s: u64) {
        self.steps = s;
    }

    /// The actor's actions (unit box), without noise.
    pub fn greedy(&self, states: &[f32], images: &[f32]) -> Vec<f32> {
        let m = self.actor.valid();
        let dev = self.device.clone().inner();
        let (s, i) = batch_tensors(&self.net, states.to_vec(), images.to_vec(), &dev);
        to_vec(m.forward(s, i))
    }

    /// One gradient step of critic and actor on a replay minibatch; soft target updates.
    /// Returns (critic loss, actor loss).
    pub fn train_step(&mut self, rng: &mut impl Rng) -> (f32, f32) {
        let b = self.replay.sample(self.cfg.batch_size, rng);
        let n = b.rewards.len();
        let dev = self.device.clone();
        let ad = self.ad;
        // Target: r + γ (1 − terminal) Q'(s', μ'(s')).
        let y = {
            let inner = dev.clone().inner();
            let (ns, ni) = tensors_hwc(&self.net, b.next_states, b.next_images, &inner);
            let at = self.actor_t.valid();
            let ct = self.critic_t.valid();
            let q = to_vec(ct.forward(ns.clone(), at.forward(ns, ni.clone()), ni));
            let g = self.cfg.gamma as f32;
            (0..n)
                .map(|k| b.rewards[k] + g * (1.0 - b.terminal[k]) * q[k])
                .collect::<Vec<f32>>()
        };
        let (s, im) = tensors_hwc(&self.net, b.states, b.images, &dev);
        let a = Tensor::<2>::from_data(TensorData::new(b.actions, [n, ad]), &dev);
        let y = Tensor::<1>::from_data(TensorData::new(y, [n]), &dev);
        let q = self.critic.forward(s.clone(), a, im.clone());
        let critic_loss = (q - y).square().mean();
        let cl = to_vec(critic_loss.clone().detach())[0];
        let g = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
        step_in_place(
            &mut self.critic,
            &mut self.spare_c,
            &mut self.opt_critic,
            self.cfg.learning_rate,
            g,
        );
        // Actor: maximise Q(s, μ(s)); only the actor's parameters step. The critic's own
        // parameters are not tracked here, so the backward runs only down the path from Q to
        // the action (the state branch): the image branch, which the action does not enter,
        // and every critic weight gradient, which this step would discard, are never computed.
        let actor_loss = self
            .critic
            .clone()
            .no_grad()
            .forward(s.clone(), self.actor.forward(s, im.clone()), im)
            .mean()
            .neg();
        let al = to_vec(actor_loss.clone().detach())[0];
        let g = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        step_in_place(
            &mut self.actor,
            &mut self.spare_a,
            &mut self.opt_actor,
            self.cfg.learning_rate,
            g,
        );
        let tau = self.cfg.tau as f32;
        self.actor_t = soft_update(self.actor_t.clone(), &self.actor, tau);
        self.critic_t = soft_update(self.critic_t.clone(), &self.critic, tau);
        (cl, al)
    }

    /// `steps` vectorised steps with exploration, storing and learning as configured.
    pub fn run(
        &mut self,
        envs: &mut Envs,
        steps: usize,
        rng: &mut rand::rngs::StdRng,
        on_finished: &mut dyn FnMut(&Finished),
    ) -> Result<(f32, f32), seaway_sim::env::EnvError> {
        let (mut cl, mut al, mut k) = (0.0, 0.0, 0usize);
        let n = envs.len();
        for _ in 0..steps {
            let states = envs.states.clone();
            let images = envs.images.clone();
            let acts: Vec<f32> = if self.replay.len() < self.cfg.learning_starts {
                (0..n * self.ad)
                    .map(|_| rng.random_range(-1.0..=1.0))
                    .collect()
            } else {
                self.greedy(&states, &images)
                    .into_iter()
                    .map(|a| {
                        let e: f32 = rng.sample(StandardNormal);
                        (a + self.cfg.noise_std * e).clamp(-1.0, 1.0)
                    })
                    .collect()
            };
            envs.step_unit(&acts)?;
            let due = record_step(
                &mut self.replay,
                (&states, &images, &acts),
                envs,
                on_finished,
                &mut self.steps,
                (
                    self.cfg.learning_starts,
                    self.cfg.batch_size,
                    self.cfg.steps_per_update,
                ),
            );
            for _ in 0..due {
                let (c, a) = self.train_step(rng);
                cl += c;
                al += a;
                k += 1;
            }
        }
        let k = k.max(1) as f32;
        Ok((cl / k, al / k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::{ModuleMapper, Param};

    #[test]
    fn soft_update_moves_the_target_by_tau() {
        let device = seaway_kernels::device().autodiff();
        let net = NetConfig::new(2, None);
        let a = DetActor::new(&net, 1, &device);
        // The target: a's parameters (same ids) plus one.
        struct PlusOne;
        impl ModuleMapper for PlusOne {
            fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
                p.map(|t| t.add_scalar(1.0))
            }
        }
        let b = a.clone().map(&mut PlusOne);
        let t = soft_update(b, &a, 0.25);
        let (wa, wt) = (to_vec(a.out.weight.val()), to_vec(t.out.weight.val()));
        for k in 0..wa.len() {
            assert!(
                (wt[k] - (wa[k] + 0.75)).abs() < 1e-6,
                "{} vs {}",
                wt[k],
                wa[k]
            );
        }
    }
}
