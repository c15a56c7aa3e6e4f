//! The off-policy baselines: DDPG (deterministic actor, Q critic, replay, target networks,
//! Gaussian exploration noise) and CL-ABDDQN (action-branching double DQN with a dueling
//! head: one advantage branch per action dimension over discretised heading and speed).
//!
//! Replay stores images sparsely (index and value of each non-zero pixel): the traffic image is
//! mostly empty sea, so a 100,000-transition buffer fits in memory where dense 48 KiB images
//! would not.

use crate::envs::{Envs, Finished};
use crate::nets::{batch_tensors, to_vec, NetConfig, Trunk};
use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// An image as its non-zero pixels.
#[derive(Debug, Clone, Default)]
struct SparseImage {
    idx: Vec<u32>,
    val: Vec<f32>,
}

impl SparseImage {
    fn from_dense(d: &[f32]) -> Self {
        let mut s = SparseImage::default();
        for (i, &v) in d.iter().enumerate() {
            if v != 0.0 {
                s.idx.push(i as u32);
                s.val.push(v);
            }
        }
        s
    }
    fn write_into(&self, out: &mut [f32]) {
        for (&i, &v) in self.idx.iter().zip(&self.val) {
            out[i as usize] = v;
        }
    }
}

/// A ring buffer of transitions.
pub struct Replay {
    cap: usize,
    sd: usize,
    il: usize,
    ad: usize,
    states: Vec<f32>,
    next_states: Vec<f32>,
    images: Vec<SparseImage>,
    next_images: Vec<SparseImage>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    terminal: Vec<bool>,
    len: usize,
    pos: usize,
}

/// A sampled minibatch, dense.
pub struct Batch {
    pub states: Vec<f32>,
    pub images: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    /// 1 where the episode terminated at this transition (no bootstrap).
    pub terminal: Vec<f32>,
    pub next_states: Vec<f32>,
    pub next_images: Vec<f32>,
}

impl Replay {
    pub fn new(cap: usize, sd: usize, il: usize, ad: usize) -> Self {
        Replay {
            cap,
            sd,
            il,
            ad,
            states: vec![0.0; cap * sd],
            next_states: vec![0.0; cap * sd],
            images: vec![SparseImage::default(); cap],
            next_images: vec![SparseImage::default(); cap],
            actions: vec![0.0; cap * ad],
            rewards: vec![0.0; cap],
            terminal: vec![false; cap],
            len: 0,
            pos: 0,
        }
    }
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        s: &[f32],
        im: &[f32],
        a: &[f32],
        r: f32,
        terminal: bool,
        ns: &[f32],
        nim: &[f32],
    ) {
        let p = self.pos;
        self.states[p * self.sd..(p + 1) * self.sd].copy_from_slice(s);
        self.next_states[p * self.sd..(p + 1) * self.sd].copy_from_slice(ns);
        self.actions[p * self.ad..(p + 1) * self.ad].copy_from_slice(a);
        self.images[p] = SparseImage::from_dense(im);
        self.next_images[p] = SparseImage::from_dense(nim);
        self.rewards[p] = r;
        self.terminal[p] = terminal;
        self.pos = (p + 1) % self.cap;
        self.len = (self.len + 1).min(self.cap);
    }

    /// Stores the transitions of the step `envs` just took from `(states, images)` with `actions`.
    fn push_step(&mut self, states: &[f32], images: &[f32], actions: &[f32], envs: &Envs) {
        let (sd, il, ad) = (self.sd, self.il, self.ad);
        for i in 0..envs.len() {
            // After a truncation the buffers hold the next episode; bootstrap from the end.
            let (ns, nim): (&[f32], &[f32]) = match &envs.final_obs[i] {
                Some((fs, fi)) => (fs, fi),
                None => (
                    &envs.states[i * sd..(i + 1) * sd],
                    &envs.images[i * il..(i + 1) * il],
                ),
            };
            self.push(
                &states[i * sd..(i + 1) * sd],
                &images[i * il..(i + 1) * il],
                &actions[i * ad..(i + 1) * ad],
                envs.rewards[i],
                envs.terminated[i],
                ns,
                nim,
            );
        }
    }

    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Batch {
        let (sd, il, ad) = (self.sd, self.il, self.ad);
        let mut b = Batch {
            states: Vec::with_capacity(n * sd),
            images: vec![0.0; n * il],
            actions: Vec::with_capacity(n * ad),
            rewards: Vec::with_capacity(n),
            terminal: Vec::with_capacity(n),
            next_states: Vec::with_capacity(n * sd),
            next_images: vec![0.0; n * il],
        };
        for j in 0..n {
            let k = rng.random_range(0..self.len);
            b.states
                .extend_from_slice(&self.states[k * sd..(k + 1) * sd]);
            b.next_states
                .extend_from_slice(&self.next_states[k * sd..(k + 1) * sd]);
            b.actions
                .extend_from_slice(&self.actions[k * ad..(k + 1) * ad]);
            b.rewards.push(self.rewards[k]);
            b.terminal.push(if self.terminal[k] { 1.0 } else { 0.0 });
            self.images[k].write_into(&mut b.images[j * il..(j + 1) * il]);
            self.next_images[k].write_into(&mut b.next_images[j * il..(j + 1) * il]);
        }
        b
    }
}

/// Float parameters of a module by id, flattened.
struct Collect(HashMap<ParamId, Tensor<1>>);
impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
        self.0.insert(p.id, p.val().detach().flatten(0, D - 1));
    }
}

/// target ← τ·online + (1 − τ)·target, parameter by parameter (clones share ids).
struct Polyak {
    online: HashMap<ParamId, Tensor<1>>,
    tau: f32,
}
impl ModuleMapper for Polyak {
    fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(o) = self.online.get(&p.id).cloned() else {
            return p;
        };
        let tau = self.tau;
        p.map(|t| {
            let shape = t.shape();
            (t.detach().mul_scalar(1.0 - tau) + o.reshape(shape).mul_scalar(tau)).detach()
        })
    }
}

/// Soft (τ < 1) or hard (τ = 1) update of a target network.
pub fn soft_update<M: Module>(target: M, online: &M, tau: f32) -> M {
    let mut c = Collect(HashMap::new());
    online.visit(&mut c);
    target.map(&mut Polyak { online: c.0, tau })
}

/// Steps the optimiser on `slot` without keeping a second reference to its weights.
fn step_in_place<M: Module>(
    slot: &mut M,
    spare: &mut Option<M>,
    optim: &mut ModuleOptimizer,
    lr: f64,
    grads: GradientsParams,
) {
    let s = spare.take().expect("spare present between steps");
    let m = std::mem::replace(slot, s);
    let m = optim.step(lr, m, grads);
    *spare = Some(std::mem::replace(slot, m));
}

/// After a vectorised step taken from `(states, images)` with `actions`: stores its transitions,
/// reports finished episodes, advances the step counter, and returns how many gradient steps
/// are now due (one per `steps_per_update` environment steps, once the buffer holds
/// `max(learning_starts, batch_size)` transitions).
fn record_step(
    replay: &mut Replay,
    (states, images, actions): (&[f32], &[f32], &[f32]),
    envs: &Envs,
    on_finished: &mut dyn FnMut(&Finished),
    steps: &mut u64,
    (learning_starts, batch_size, steps_per_update): (usize, usize, usize),
) -> u64 {
    replay.push_step(states, images, actions, envs);
    for f in &envs.finished {
        on_finished(f);
    }
    let before = *steps;
    *steps += envs.len() as u64;
    if replay.len() < learning_starts.max(batch_size) {
        return 0;
    }
    let per = steps_per_update.max(1) as u64;
    *steps / per - before / per
}

// ---------------------------------------------------------------------------------------------
// DDPG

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
        let device = crate::device().autodiff();
        device.seed(seed);
        let actor = DetActor::new(&net, ad, &device);
        let critic = QCritic::new(&net, ad, &device);
        let il = net.image.map_or(0, |[c, h, w]| c * h * w);
        let t = NetConfig::tiny();
        Ddpg {
            actor_t: actor.clone(),
            critic_t: critic.clone(),
            spare_a: Some(DetActor::new(&t, 1, &device)),
            spare_c: Some(QCritic::new(&t, 1, &device)),
            opt_actor: AdamConfig::new().init(),
            opt_critic: AdamConfig::new().init(),
            replay: Replay::new(cfg.buffer_size, net.state_dim, il, ad),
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
            let (ns, ni) = batch_tensors(&self.net, b.next_states, b.next_images, &inner);
            let at = self.actor_t.valid();
            let ct = self.critic_t.valid();
            let q = to_vec(ct.forward(ns.clone(), at.forward(ns, ni.clone()), ni));
            let g = self.cfg.gamma as f32;
            (0..n)
                .map(|k| b.rewards[k] + g * (1.0 - b.terminal[k]) * q[k])
                .collect::<Vec<f32>>()
        };
        let (s, im) = batch_tensors(&self.net, b.states, b.images, &dev);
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
        // Actor: maximise Q(s, μ(s)); only the actor's parameters step.
        let actor_loss = self
            .critic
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

// ---------------------------------------------------------------------------------------------
// Action-branching dueling double DQN

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BdqConfig {
    pub n_envs: usize,
    /// Bins of each action dimension (heading change, speed), spread evenly over its range.
    pub bins: Vec<usize>,
    pub buffer_size: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    pub gamma: f64,
    /// Hard target update every this many gradient steps.
    pub target_every: usize,
    pub eps_start: f64,
    pub eps_end: f64,
    /// Environment steps over which ε decays linearly.
    pub eps_decay_steps: u64,
    pub learning_starts: usize,
    pub steps_per_update: usize,
    pub iteration_steps: usize,
}

impl Default for BdqConfig {
    fn default() -> Self {
        Self {
            n_envs: 4,
            bins: vec![9, 5],
            buffer_size: 100_000,
            batch_size: 128,
            learning_rate: 5e-4,
            gamma: 0.99,
            target_every: 250,
            eps_start: 1.0,
            eps_end: 0.05,
            eps_decay_steps: 20_000,
            learning_starts: 1000,
            steps_per_update: 4,
            iteration_steps: 64,
        }
    }
}

/// Shared trunk, a state value and one advantage head per action dimension:
/// Q_d(s, a_d) = V(s) + A_d(s, a_d) − mean over a of A_d(s, a).
#[derive(Module, Debug)]
pub struct BranchingQ {
    pub trunk: Trunk,
    pub value: Linear,
    pub advantages: Vec<Linear>,
}

impl BranchingQ {
    pub fn new(c: &NetConfig, bins: &[usize], device: &Device) -> Self {
        Self {
            trunk: Trunk::new(c, device),
            value: LinearConfig::new(c.hidden, 1).init(device),
            advantages: bins
                .iter()
                .map(|&k| LinearConfig::new(c.hidden, k).init(device))
                .collect(),
        }
    }
    /// Q of every bin of every branch: one `[B, bins_d]` tensor per branch.
    pub fn forward(&self, s: Tensor<2>, im: Option<Tensor<4>>) -> Vec<Tensor<2>> {
        let z = self.trunk.forward(s, im);
        let v = self.value.forward(z.clone());
        self.advantages
            .iter()
            .map(|h| {
                let a = h.forward(z.clone());
                let m = a.clone().mean_dim(1);
                v.clone() + a - m
            })
            .collect()
    }
}

/// The double-DQN target shared by all branches (Tavakoli et al.'s mean operator):
/// y = r + γ (1 − terminal) · mean_d Q⁻_d(s', argmax_a Q_d(s', a)).
/// `q_online[d]` and `q_target[d]` are `[B][bins_d]` row-major.
pub fn bdq_targets(
    rewards: &[f32],
    terminal: &[f32],
    q_online: &[Vec<f32>],
    q_target: &[Vec<f32>],
    bins: &[usize],
    gamma: f32,
) -> Vec<f32> {
    let n = rewards.len();
    (0..n)
        .map(|k| {
            let mut sum = 0.0;
            for (d, &nb) in bins.iter().enumerate() {
                let row = &q_online[d][k * nb..(k + 1) * nb];
                let best = (0..nb)
                    .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                    .unwrap_or(0);
                sum += q_target[d][k * nb + best];
            }
            rewards[k] + gamma * (1.0 - terminal[k]) * sum / bins.len() as f32
        })
        .collect()
}

/// The unit-box value of bin `k` of `nb`.
pub fn bin_to_unit(k: usize, nb: usize) -> f32 {
    if nb <= 1 {
        0.0
    } else {
        -1.0 + 2.0 * k as f32 / (nb - 1) as f32
    }
}

fn unit_to_bin(u: f32, nb: usize) -> usize {
    (((u.clamp(-1.0, 1.0) + 1.0) / 2.0 * (nb - 1) as f32).round() as usize).min(nb - 1)
}

pub struct Bdq {
    pub cfg: BdqConfig,
    pub net: NetConfig,
    pub q: BranchingQ,
    q_t: BranchingQ,
    pub optim: ModuleOptimizer,
    spare: Option<BranchingQ>,
    pub replay: Replay,
    pub device: Device,
    pub steps: u64,
    grad_steps: u64,
}

impl Bdq {
    pub fn new(cfg: BdqConfig, net: NetConfig, seed: u64) -> Bdq {
        let device = crate::device().autodiff();
        device.seed(seed);
        let q = BranchingQ::new(&net, &cfg.bins, &device);
        let il = net.image.map_or(0, |[c, h, w]| c * h * w);
        Bdq {
            q_t: q.clone(),
            spare: Some(BranchingQ::new(&NetConfig::tiny(), &[1], &device)),
            optim: AdamConfig::new().init(),
            replay: Replay::new(cfg.buffer_size, net.state_dim, il, cfg.bins.len()),
            q,
            net,
            cfg,
            device,
            steps: 0,
            grad_steps: 0,
        }
    }

    fn q_values(
        m: &BranchingQ,
        net: &NetConfig,
        s: Vec<f32>,
        im: Vec<f32>,
        dev: &Device,
    ) -> Vec<Vec<f32>> {
        let (s, i) = batch_tensors(net, s, im, dev);
        m.forward(s, i).into_iter().map(to_vec).collect()
    }

    /// Online and target networks.
    pub fn networks(&self) -> (&BranchingQ, &BranchingQ) {
        (&self.q, &self.q_t)
    }
    pub fn set_networks(&mut self, q: BranchingQ, qt: BranchingQ) {
        (self.q, self.q_t) = (q, qt);
    }

    /// Greedy actions in the unit box (the best bin of each branch).
    pub fn greedy(&self, states: &[f32], images: &[f32]) -> Vec<f32> {
        let dev = self.device.clone().inner();
        let q = Self::q_values(
            &self.q.valid(),
            &self.net,
            states.to_vec(),
            images.to_vec(),
            &dev,
        );
        let n = states.len() / self.net.state_dim;
        let mut out = Vec::with_capacity(n * self.cfg.bins.len());
        for k in 0..n {
            for (d, &nb) in self.cfg.bins.iter().enumerate() {
                let row = &q[d][k * nb..(k + 1) * nb];
                let best = (0..nb)
                    .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                    .unwrap_or(0);
                out.push(bin_to_unit(best, nb));
            }
        }
        out
    }

    pub fn epsilon(&self) -> f64 {
        let f = (self.steps as f64 / self.cfg.eps_decay_steps.max(1) as f64).min(1.0);
        self.cfg.eps_start + (self.cfg.eps_end - self.cfg.eps_start) * f
    }

    /// One gradient step; returns the loss.
    pub fn train_step(&mut self, rng: &mut impl Rng) -> f32 {
        let b = self.replay.sample(self.cfg.batch_size, rng);
        let n = b.rewards.len();
        let bins = self.cfg.bins.clone();
        let inner = self.device.clone().inner();
        let q_next_online = Self::q_values(
            &self.q.valid(),
            &self.net,
            b.next_states.clone(),
            b.next_images.clone(),
            &inner,
        );
        let q_next_target = Self::q_values(
            &self.q_t.valid(),
            &self.net,
            b.next_states,
            b.next_images,
            &inner,
        );
        let y = bdq_targets(
            &b.rewards,
            &b.terminal,
            &q_next_online,
            &q_next_target,
            &bins,
            self.cfg.gamma as f32,
        );
        let dev = self.device.clone();
        let (s, im) = batch_tensors(&self.net, b.states, b.images, &dev);
        let y = Tensor::<1>::from_data(TensorData::new(y, [n]), &dev);
        let qs = self.q.forward(s, im);
        let mut loss: Option<Tensor<1>> = None;
        for (d, q) in qs.into_iter().enumerate() {
            let idx: Vec<i64> = (0..n)
                .map(|k| unit_to_bin(b.actions[k * bins.len() + d], bins[d]) as i64)
                .collect();
            let idx = Tensor::<2, Int>::from_data(TensorData::new(idx, [n, 1]), &dev);
            let taken: Tensor<1> = q.gather(1, idx).flatten(0, 1);
            let l = (taken - y.clone()).square().mean();
            loss = Some(match loss {
                Some(t) => t + l,
                None => l,
            });
        }
        let loss = loss
            .expect("at least one branch")
            .div_scalar(bins.len() as f32);
        let lv = to_vec(loss.clone().detach())[0];
        let g = GradientsParams::from_grads(loss.backward(), &self.q);
        step_in_place(
            &mut self.q,
            &mut self.spare,
            &mut self.optim,
            self.cfg.learning_rate,
            g,
        );
        self.grad_steps += 1;
        if self
            .grad_steps
            .is_multiple_of(self.cfg.target_every.max(1) as u64)
        {
            self.q_t = soft_update(self.q_t.clone(), &self.q, 1.0);
        }
        lv
    }

    pub fn run(
        &mut self,
        envs: &mut Envs,
        steps: usize,
        rng: &mut rand::rngs::StdRng,
        on_finished: &mut dyn FnMut(&Finished),
    ) -> Result<f32, seaway_sim::env::EnvError> {
        let n = envs.len();
        let dims = self.cfg.bins.len();
        let (mut lsum, mut k) = (0.0, 0usize);
        for _ in 0..steps {
            let states = envs.states.clone();
            let images = envs.images.clone();
            let eps = self.epsilon();
            let greedy = self.greedy(&states, &images);
            let mut acts = vec![0f32; n * dims];
            for i in 0..n {
                let explore = rng.random_bool(eps);
                for d in 0..dims {
                    acts[i * dims + d] = if explore {
                        bin_to_unit(rng.random_range(0..self.cfg.bins[d]), self.cfg.bins[d])
                    } else {
                        greedy[i * dims + d]
                    };
                }
            }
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
                lsum += self.train_step(rng);
                k += 1;
            }
        }
        Ok(lsum / k.max(1) as f32)
    }
}

/// A seeded RNG for iteration `k`.
pub fn iter_rng(seed: u64, k: u64) -> rand::rngs::StdRng {
    rand::rngs::StdRng::seed_from_u64(
        seed.wrapping_add(0xD1B5_4A32_D192_ED03) ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bdq_targets_by_hand() {
        // Two transitions, branches of 3 and 2 bins, γ = 0.5.
        let bins = [3, 2];
        let online = vec![vec![0.0, 2.0, 1.0, 5.0, 4.0, 3.0], vec![1.0, 0.0, 0.0, 1.0]];
        let target = vec![
            vec![10.0, 20.0, 30.0, 40.0, 50.0, 60.0],
            vec![7.0, 8.0, 9.0, 6.0],
        ];
        // Row 0: argmax online = bin 1 (target 20) and bin 0 (target 7) → mean 13.5.
        // Row 1: argmax online = bin 0 (target 40) and bin 1 (target 6) → mean 23; terminal.
        let y = bdq_targets(&[1.0, 2.0], &[0.0, 1.0], &online, &target, &bins, 0.5);
        assert_eq!(y, vec![1.0 + 0.5 * 13.5, 2.0]);
    }

    #[test]
    fn branching_heads_have_their_bins_and_duel() {
        let device = crate::device();
        let net = NetConfig::new(9, Some([3, 64, 64]));
        let q = BranchingQ::new(&net, &[9, 5], &device);
        let (s, im) = batch_tensors(
            &net,
            (0..27).map(|i| i as f32 / 27.0).collect(),
            vec![0.0; 3 * 3 * 64 * 64],
            &device,
        );
        let out = q.forward(s.clone(), im.clone());
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].dims(), [3, 9]);
        assert_eq!(out[1].dims(), [3, 5]);
        // Dueling: each branch's Q averages to the shared V(s).
        let z = q.trunk.forward(s, im);
        let v = to_vec(q.value.forward(z));
        for o in out {
            let nb = o.dims()[1];
            let vals = to_vec(o);
            for k in 0..3 {
                let m = vals[k * nb..(k + 1) * nb].iter().sum::<f32>() / nb as f32;
                assert!((m - v[k]).abs() < 1e-5, "{m} vs {}", v[k]);
            }
        }
        assert_eq!(bin_to_unit(0, 9), -1.0);
        assert_eq!(bin_to_unit(8, 9), 1.0);
        assert_eq!(unit_to_bin(0.0, 5), 2);
    }

    #[test]
    fn sparse_replay_round_trips_images() {
        let mut r = Replay::new(4, 2, 6, 1);
        let im = [0.0, 1.0, 0.0, 0.5, 0.0, 0.0];
        r.push(&[1.0, 2.0], &im, &[0.3], 1.5, true, &[3.0, 4.0], &[0.0; 6]);
        let b = r.sample(2, &mut iter_rng(0, 0));
        assert_eq!(b.images, [im, im].concat());
        assert_eq!(b.next_states, vec![3.0, 4.0, 3.0, 4.0]);
        assert_eq!(b.terminal, vec![1.0, 1.0]);
        assert_eq!(r.images[0].idx, vec![1, 3]);
    }

    #[test]
    fn soft_update_moves_the_target_by_tau() {
        let device = crate::device().autodiff();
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
