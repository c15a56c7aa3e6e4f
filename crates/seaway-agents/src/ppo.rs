//! PPO (the paper's CRL when the curriculum is on): clipped surrogate objective, GAE,
//! value loss, entropy bonus, Adam with gradient clipping, advantage normalisation,
//! minibatches over several epochs. Defaults follow Stable-Baselines3's PPO so that the two
//! can be compared at the same settings.

use crate::nets::{
    append_channels_last, batch_tensors, tensors_hwc, Actor, ActorCritic, Critic, NetConfig,
};
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use seaway_kernels::tensor::to_vec;
use seaway_sim::vec_env::Envs;
use serde::{Deserialize, Serialize};

/// The optimiser of an on-policy update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Optimizer {
    Adam,
    Rmsprop,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Environment copies stepped together.
    pub n_envs: usize,
    /// Steps per copy between updates (a rollout holds n_envs · n_steps samples).
    pub n_steps: usize,
    pub batch_size: usize,
    pub epochs: usize,
    pub learning_rate: f64,
    pub gamma: f64,
    pub gae_lambda: f64,
    pub clip_range: f64,
    pub ent_coef: f64,
    pub vf_coef: f64,
    /// Gradient clipping by norm (per parameter tensor, as burn's optimiser clips).
    pub max_grad_norm: f32,
    /// Initial log standard deviation of the Gaussian policy, in the unit action box.
    pub log_std_init: f32,
    /// Normalise advantages per minibatch (PPO yes, A2C no).
    pub normalize_advantage: bool,
    /// Adam (PPO) or RMSprop (A2C, as SB3 and the A2C paper use).
    pub optimizer: Optimizer,
    /// Divide rewards by the running standard deviation of the discounted return (SB3's
    /// `VecNormalize(norm_reward=True)`), clipped to ±10: the navigation reward spans
    /// −20 … +30 per step, which a value function learns poorly unscaled.
    pub normalize_reward: bool,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            n_envs: 1,
            n_steps: 2048,
            batch_size: 64,
            epochs: 10,
            learning_rate: 3e-4,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            log_std_init: 0.0,
            normalize_advantage: true,
            optimizer: Optimizer::Adam,
            normalize_reward: false,
        }
    }
}

impl PpoConfig {
    /// A2C (synchronous advantage actor-critic) as the same code runs it: one gradient step per
    /// short rollout on the whole batch, no advantage normalisation, GAE with λ = 1 (plain
    /// n-step returns), RMSprop — SB3's A2C defaults. With one epoch on the full batch the
    /// clipped ratio is exactly 1, so the surrogate's gradient is A2C's policy gradient.
    pub fn a2c(n_envs: usize) -> Self {
        Self {
            n_envs,
            n_steps: 5,
            batch_size: 5 * n_envs,
            epochs: 1,
            learning_rate: 7e-4,
            gae_lambda: 1.0,
            normalize_advantage: false,
            optimizer: Optimizer::Rmsprop,
            ..Self::default()
        }
    }
}

/// Generalised advantage estimation over a rollout laid out `[t][copy]`.
///
/// `dones[t·n + i]` says copy i's episode ended at step t (the next observation starts a new
/// one); rewards of truncated steps should already include γ·V(final observation).
/// `last_values` are V of the observations after the last step. Returns (advantages, returns).
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    n: usize,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let t_len = rewards.len() / n.max(1);
    let mut adv = vec![0f32; rewards.len()];
    let mut last = vec![0f32; n];
    for t in (0..t_len).rev() {
        for i in 0..n {
            let k = t * n + i;
            let next_value = if t + 1 == t_len {
                last_values[i]
            } else {
                values[k + n]
            };
            let live = if dones[k] { 0.0 } else { 1.0 };
            let delta = rewards[k] + gamma * next_value * live - values[k];
            last[i] = delta + gamma * lambda * live * last[i];
            adv[k] = last[i];
        }
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// Running mean and variance (Chan et al.'s parallel update), as SB3's `RunningMeanStd`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunningStat {
    pub mean: f64,
    pub var: f64,
    pub count: f64,
}

impl Default for RunningStat {
    fn default() -> Self {
        Self {
            mean: 0.0,
            var: 1.0,
            count: 1e-4,
        }
    }
}

impl RunningStat {
    pub fn update(&mut self, xs: &[f64]) {
        if xs.is_empty() {
            return;
        }
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
        let delta = m - self.mean;
        let tot = self.count + n;
        self.mean += delta * n / tot;
        self.var = (self.var * self.count + v * n + delta * delta * self.count * n / tot) / tot;
        self.count = tot;
    }
}

/// What one rollout held, laid out `[step][copy]`.
#[derive(Debug, Clone, Default)]
pub struct Rollout {
    pub states: Vec<f32>,
    /// Channels-last (`[H][W][C]` per sample), as the image branch reads them.
    pub images: Vec<f32>,
    /// Unclipped Gaussian samples in the unit box.
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    pub rewards: Vec<f32>,
    pub dones: Vec<bool>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
}

impl Rollout {
    /// Empties every buffer, keeping its memory.
    fn clear(&mut self) {
        for v in [
            &mut self.states,
            &mut self.images,
            &mut self.actions,
            &mut self.log_probs,
            &mut self.values,
            &mut self.rewards,
            &mut self.advantages,
            &mut self.returns,
        ] {
            v.clear();
        }
        self.dones.clear();
    }
}

/// Losses and diagnostics of one update.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct UpdateStats {
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
    pub approx_kl: f32,
    pub clip_fraction: f32,
    pub samples: usize,
}

const LN_2PI: f32 = 1.837_877_1;

pub struct Ppo {
    pub cfg: PpoConfig,
    pub net: NetConfig,
    pub action_dim: usize,
    pub model: ActorCritic,
    pub optim: ModuleOptimizer,
    pub device: Device,
    spare: Option<ActorCritic>,
    /// The last rollout's buffers, for the next to reuse.
    recycled: Rollout,
    /// Statistics of the discounted return, for reward normalisation (checkpointed).
    pub return_stat: RunningStat,
    discounted: Vec<f64>,
}

impl Ppo {
    pub fn new(cfg: PpoConfig, net: NetConfig, action_dim: usize, seed: u64) -> Ppo {
        let device = seaway_kernels::device().autodiff();
        device.seed(seed);
        let model = ActorCritic {
            actor: Actor::new(&net, action_dim, cfg.log_std_init, &device),
            critic: Critic::new(&net, &device),
        };
        let spare = Some(tiny_model(&device));
        Ppo {
            return_stat: RunningStat::default(),
            discounted: Vec::new(),
            spare,
            recycled: Rollout::default(),
            optim: optimiser(&cfg),
            cfg,
            net,
            action_dim,
            model,
            device,
        }
    }

    /// Means (unit box), log std and values for a batch, without gradients.
    pub fn infer(&self, states: &[f32], images: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let mut hwc = Vec::new();
        append_channels_last(&self.net, images, &mut hwc);
        self.infer_hwc(&self.model.valid(), states, &hwc)
    }

    /// [`Ppo::infer`] with a gradient-free snapshot taken once by the caller (a rollout's
    /// weights do not change, so it need not be taken at every step), on images already
    /// channels-last.
    fn infer_hwc(
        &self,
        m: &ActorCritic,
        states: &[f32],
        images_hwc: &[f32],
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let dev = self.device.clone().inner();
        let (s, i) = tensors_hwc(&self.net, states.to_vec(), images_hwc.to_vec(), &dev);
        let mean = to_vec(m.actor.forward(s.clone(), i.clone()));
        let log_std = to_vec(m.actor.log_std.val());
        let v = to_vec(m.critic.forward(s, i));
        (mean, log_std, v)
    }

    /// Values only.
    pub fn values(&self, states: &[f32], images: &[f32]) -> Vec<f32> {
        self.values_with(&self.model.valid(), states, images)
    }

    fn values_with(&self, m: &ActorCritic, states: &[f32], images: &[f32]) -> Vec<f32> {
        let mut hwc = Vec::new();
        append_channels_last(&self.net, images, &mut hwc);
        self.values_hwc(m, states, &hwc)
    }

    fn values_hwc(&self, m: &ActorCritic, states: &[f32], images_hwc: &[f32]) -> Vec<f32> {
        let dev = self.device.clone().inner();
        let (s, i) = tensors_hwc(&self.net, states.to_vec(), images_hwc.to_vec(), &dev);
        to_vec(m.critic.forward(s, i))
    }

    /// Hands a rollout's buffers back for the next [`Ppo::collect`] to fill.
    pub fn recycle(&mut self, r: Rollout) {
        self.recycled = r;
    }

    /// Greedy actions (the policy's means, clipped to the unit box).
    pub fn greedy(&self, states: &[f32], images: &[f32]) -> Vec<f32> {
        let m = self.model.valid();
        let dev = self.device.clone().inner();
        let (s, i) = batch_tensors(&self.net, states.to_vec(), images.to_vec(), &dev);
        to_vec(m.actor.forward(s, i))
            .into_iter()
            .map(|x| x.clamp(-1.0, 1.0))
            .collect()
    }

    /// Runs `n_steps` steps of every copy with the current policy: one actor and one critic
    /// forward per step for all copies together. The rollout's buffers are those of the
    /// rollout last handed back through [`Ppo::recycle`], if any, so a training run allocates
    /// them once.
    pub fn collect(
        &mut self,
        envs: &mut Envs,
        rng: &mut rand::rngs::StdRng,
        mut on_finished: impl FnMut(&seaway_sim::vec_env::Finished),
    ) -> Result<Rollout, seaway_sim::env::EnvError> {
        let (n, a) = (envs.len(), self.action_dim);
        let gamma = self.cfg.gamma as f32;
        let mut r = std::mem::take(&mut self.recycled);
        r.clear();
        let samples = self.cfg.n_steps * n;
        r.states.reserve(samples * envs.state_dim);
        r.images.reserve(samples * envs.image_len);
        let mut unit = vec![0f32; n * a];
        let mut clipped = vec![0f32; n * a];
        let mut hwc = Vec::with_capacity(envs.images.len());
        let m = self.model.valid();
        for _ in 0..self.cfg.n_steps {
            hwc.clear();
            append_channels_last(&self.net, &envs.images, &mut hwc);
            let (mean, log_std, values) = self.infer_hwc(&m, &envs.states, &hwc);
            r.states.extend_from_slice(&envs.states);
            r.images.extend_from_slice(&hwc);
            for i in 0..n {
                let mut lp = 0f32;
                for j in 0..a {
                    let eps: f32 = rng.sample(StandardNormal);
                    let u = mean[i * a + j] + log_std[j].exp() * eps;
                    unit[i * a + j] = u;
                    clipped[i * a + j] = u.clamp(-1.0, 1.0);
                    lp += -0.5 * eps * eps - log_std[j] - 0.5 * LN_2PI;
                }
                r.log_probs.push(lp);
            }
            r.actions.extend_from_slice(&unit);
            r.values.extend_from_slice(&values);
            envs.step_unit(&clipped)?;
            let mut rewards = envs.rewards.clone();
            if self.cfg.normalize_reward {
                self.discounted.resize(n, 0.0);
                for (d, &rw) in self.discounted.iter_mut().zip(&rewards) {
                    *d = *d * self.cfg.gamma + rw as f64;
                }
                self.return_stat.update(&self.discounted);
                let scale = 1.0 / (self.return_stat.var + 1e-8).sqrt();
                for (i, rw) in rewards.iter_mut().enumerate() {
                    *rw = ((*rw as f64) * scale).clamp(-10.0, 10.0) as f32;
                    if envs.terminated[i] || envs.truncated[i] {
                        self.discounted[i] = 0.0;
                    }
                }
            }
            // Bootstrap truncated episodes from the value of the observation that ended them.
            let trunc: Vec<usize> = (0..n).filter(|&i| envs.final_obs[i].is_some()).collect();
            if !trunc.is_empty() {
                let (mut s, mut im) = (Vec::new(), Vec::new());
                for &i in &trunc {
                    let (fs, fi) = envs.final_obs[i].as_ref().expect("checked");
                    s.extend_from_slice(fs);
                    im.extend_from_slice(fi);
                }
                for (k, v) in trunc.iter().zip(self.values_with(&m, &s, &im)) {
                    rewards[*k] += gamma * v;
                }
            }
            r.rewards.extend_from_slice(&rewards);
            for i in 0..n {
                r.dones.push(envs.terminated[i] || envs.truncated[i]);
            }
            for f in &envs.finished {
                on_finished(f);
            }
        }
        hwc.clear();
        append_channels_last(&self.net, &envs.images, &mut hwc);
        let last = self.values_hwc(&m, &envs.states, &hwc);
        let (adv, ret) = gae(
            &r.rewards,
            &r.values,
            &r.dones,
            &last,
            n,
            gamma,
            self.cfg.gae_lambda as f32,
        );
        r.advantages = adv;
        r.returns = ret;
        Ok(r)
    }

    /// Epochs of minibatch updates on a rollout.
    pub fn update(&mut self, r: &Rollout, rng: &mut rand::rngs::StdRng) -> UpdateStats {
        let total = r.log_probs.len();
        let bs = self.cfg.batch_size.clamp(1, total.max(1));
        let mut idx: Vec<usize> = (0..total).collect();
        let mut st = UpdateStats::default();
        let mut batches = 0usize;
        let mut mb = Minibatch::default();
        for _ in 0..self.cfg.epochs {
            idx.shuffle(rng);
            for chunk in idx.chunks(bs) {
                mb.gather(r, chunk, self.dims());
                // Advantages normalised per minibatch, as SB3 does.
                if self.cfg.normalize_advantage {
                    mb.normalise_advantages();
                }
                self.minibatch_step(&mut mb, &mut st);
                batches += 1;
                st.samples += chunk.len();
            }
        }
        let k = batches.max(1) as f32;
        st.policy_loss /= k;
        st.value_loss /= k;
        st.entropy /= k;
        st.approx_kl /= k;
        st.clip_fraction /= k;
        st
    }

    /// (state values, image values, action values) per sample.
    fn dims(&self) -> [usize; 3] {
        [
            self.net.state_dim,
            self.net.image.map_or(0, |[c, h, w]| c * h * w),
            self.action_dim,
        ]
    }

    /// One gradient step on a minibatch: the clipped surrogate, the value loss and the entropy
    /// bonus, with the diagnostics added to `st`.
    fn minibatch_step(&mut self, mb: &mut Minibatch, st: &mut UpdateStats) {
        let a = self.action_dim;
        let b = mb.returns.len();
        let dev = &self.device;
        // The minibatch's buffers move into the tensors (the next gather allocates anew,
        // from the memory these free).
        let (ts, ti) = tensors_hwc(
            &self.net,
            std::mem::take(&mut mb.states),
            std::mem::take(&mut mb.images),
            dev,
        );
        let t_act = Tensor::<2>::from_data(TensorData::new(mb.actions.clone(), [b, a]), dev);
        let t_old = Tensor::<1>::from_data(TensorData::new(mb.log_probs.clone(), [b]), dev);
        let t_adv = Tensor::<1>::from_data(TensorData::new(mb.advantages.clone(), [b]), dev);
        let t_ret = Tensor::<1>::from_data(TensorData::new(mb.returns.clone(), [b]), dev);

        // The actor's and the critic's losses touch disjoint weights, so each is differentiated
        // on its own graph, the two side by side: the gradients are those of their sum (the
        // sum passes its gradient on unchanged), and the small operations that leave one core
        // idle in one net's pass overlap the other's.
        let (cfg, actor, critic) = (&self.cfg, &self.model.actor, &self.model.critic);
        let (ts_actor, ti_actor) = (ts.clone(), ti.clone());
        let ((mut grads, diag), (critic_grads, value_loss)) = rayon::join(
            || {
                let mean = actor.forward(ts_actor, ti_actor);
                let log_std = actor.log_std.val();
                let log_std_b: Tensor<2> = log_std.clone().unsqueeze_dim(0);
                let z = (t_act - mean).div(log_std_b.clone().exp());
                let logp: Tensor<1> = (z.square().mul_scalar(-0.5) - log_std_b)
                    .sum_dim(1)
                    .flatten(0, 1)
                    .sub_scalar(0.5 * LN_2PI * a as f32);
                let ratio = (logp.clone() - t_old.clone()).exp();
                let clip = cfg.clip_range as f32;
                let s1 = ratio.clone() * t_adv.clone();
                let s2 = ratio.clamp(1.0 - clip, 1.0 + clip) * t_adv;
                let policy_loss = s1.min_pair(s2).mean().neg();
                let entropy = log_std.add_scalar(0.5 * (1.0 + LN_2PI)).sum();
                let loss = policy_loss.clone() - entropy.clone().mul_scalar(cfg.ent_coef as f32);
                let log_ratio = to_vec(logp.detach() - t_old);
                let diag = (
                    log_ratio,
                    to_vec(policy_loss.detach())[0],
                    to_vec(entropy.detach())[0],
                );
                (GradientsParams::from_grads(loss.backward(), actor), diag)
            },
            || {
                let v = critic.forward(ts, ti);
                let value_loss = (v - t_ret).square().mean();
                let loss = value_loss.clone().mul_scalar(cfg.vf_coef as f32);
                let vl = to_vec(value_loss.detach())[0];
                (GradientsParams::from_grads(loss.backward(), critic), vl)
            },
        );
        critic.visit(&mut MoveGrads {
            from: critic_grads,
            into: &mut grads,
        });

        // Diagnostics.
        let clip = self.cfg.clip_range as f32;
        let (log_ratio, policy_loss, entropy) = diag;
        let n = log_ratio.len() as f32;
        st.approx_kl += log_ratio
            .iter()
            .map(|lr| (lr.exp() - 1.0) - lr)
            .sum::<f32>()
            / n;
        st.clip_fraction += log_ratio
            .iter()
            .filter(|lr| (lr.exp() - 1.0).abs() > clip)
            .count() as f32
            / n;
        st.policy_loss += policy_loss;
        st.value_loss += value_loss;
        st.entropy += entropy;
        // The optimiser takes the model by value; hand it over without a second
        // reference to its weights, so burn can update them in place.
        let spare = self
            .spare
            .take()
            .expect("spare model present between steps");
        let model = std::mem::replace(&mut self.model, spare);
        let model = self.optim.step(self.cfg.learning_rate, model, grads);
        self.spare = Some(std::mem::replace(&mut self.model, model));
    }
}

/// Moves a module's parameters' gradients from one set into another.
struct MoveGrads<'a> {
    from: GradientsParams,
    into: &'a mut GradientsParams,
}

impl burn::module::ModuleVisitor for MoveGrads<'_> {
    fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
        if let Some(g) = self.from.remove::<D>(p.id) {
            self.into.register::<D>(p.id, g);
        }
    }
}

/// The optimiser of the configuration (Adam or RMSprop) with per-tensor gradient-norm
/// clipping.
pub fn optimiser(cfg: &PpoConfig) -> ModuleOptimizer {
    let clip = Some(burn::grad_clipping::GradientClippingConfig::Norm(
        cfg.max_grad_norm,
    ));
    if cfg.optimizer == Optimizer::Rmsprop {
        // SB3's A2C: α = 0.99, ε = 1e-5, no momentum.
        burn::optim::RmsPropConfig::new()
            .with_alpha(0.99)
            .with_momentum(0.0)
            .with_epsilon(1e-5)
            .with_grad_clipping(clip)
            .init()
    } else {
        AdamConfig::new().with_grad_clipping(clip).init()
    }
}

/// A one-unit model that stands in while the optimiser owns the real one.
fn tiny_model(device: &Device) -> ActorCritic {
    let c = NetConfig::tiny();
    ActorCritic {
        actor: Actor::new(&c, 1, 0.0, device),
        critic: Critic::new(&c, device),
    }
}

/// A seeded RNG for update `k` of a run, so that resuming at an update boundary draws the same
/// numbers as an uninterrupted run would.
pub fn update_rng(seed: u64, k: u64) -> rand::rngs::StdRng {
    rand::rngs::StdRng::seed_from_u64(seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// One minibatch of a rollout, gathered into buffers reused from one minibatch to the next.
#[derive(Default)]
struct Minibatch {
    states: Vec<f32>,
    images: Vec<f32>,
    actions: Vec<f32>,
    log_probs: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
}

impl Minibatch {
    /// The samples `chunk` of `r`; `[sd, il, a]` values of state, image and action each.
    fn gather(&mut self, r: &Rollout, chunk: &[usize], [sd, il, a]: [usize; 3]) {
        self.states.clear();
        self.images.clear();
        self.actions.clear();
        self.log_probs.clear();
        self.advantages.clear();
        self.returns.clear();
        for &k in chunk {
            self.states
                .extend_from_slice(&r.states[k * sd..(k + 1) * sd]);
            self.images
                .extend_from_slice(&r.images[k * il..(k + 1) * il]);
            self.actions
                .extend_from_slice(&r.actions[k * a..(k + 1) * a]);
            self.log_probs.push(r.log_probs[k]);
            self.advantages.push(r.advantages[k]);
            self.returns.push(r.returns[k]);
        }
    }

    /// Advantages to zero mean and unit sample standard deviation (two samples or more).
    fn normalise_advantages(&mut self) {
        let adv = &mut self.advantages;
        if adv.len() > 1 {
            let m = adv.iter().sum::<f32>() / adv.len() as f32;
            let var = adv.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / (adv.len() - 1) as f32;
            let sdv = var.sqrt() + 1e-8;
            adv.iter_mut().for_each(|x| *x = (*x - m) / sdv);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_hand_computed_values() {
        // One copy, three steps, the episode ends at step 1; γ = 0.9, λ = 0.8.
        let rewards = [1.0, 2.0, 3.0];
        let values = [0.5, 1.0, 1.5];
        let dones = [false, true, false];
        let last = [2.0];
        let (adv, ret) = gae(&rewards, &values, &dones, &last, 1, 0.9, 0.8);
        // t = 2: δ = 3 + 0.9·2 − 1.5 = 3.3; A = 3.3.
        // t = 1: done, δ = 2 − 1 = 1; A = 1.
        // t = 0: δ = 1 + 0.9·1 − 0.5 = 1.4; A = 1.4 + 0.72·1 = 2.12.
        let want = [2.12, 1.0, 3.3];
        for (a, w) in adv.iter().zip(want) {
            assert!((a - w).abs() < 1e-5, "{adv:?}");
        }
        for k in 0..3 {
            assert!((ret[k] - (want[k] + values[k])).abs() < 1e-5);
        }
    }

    #[test]
    fn gae_keeps_copies_apart() {
        // Two copies interleaved [t][copy]; copy 1 ends at t = 0, copy 0 never.
        let rewards = [1.0, 5.0, 1.0, 1.0];
        let values = [0.0, 0.0, 0.0, 0.0];
        let dones = [false, true, false, false];
        let (adv, _) = gae(&rewards, &values, &dones, &[0.0, 0.0], 2, 1.0, 1.0);
        assert_eq!(adv, vec![2.0, 5.0, 1.0, 1.0]);
    }
}
