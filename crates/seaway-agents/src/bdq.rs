//! CL-ABDDQN's learner: an action-branching double DQN with a dueling head, one advantage
//! branch per action dimension over discretised heading change and speed.

use crate::nets::{batch_tensors, tensors_hwc, NetConfig, Trunk};
use crate::replay::{record_step, step_in_place, Replay};
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::Rng;
use seaway_kernels::tensor::{soft_update, to_vec};
use seaway_sim::vec_env::{Envs, Finished};
use serde::{Deserialize, Serialize};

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
        let device = seaway_kernels::device().autodiff();
        device.seed(seed);
        let q = BranchingQ::new(&net, &cfg.bins, &device);
        Bdq {
            q_t: q.clone(),
            spare: Some(BranchingQ::new(&NetConfig::tiny(), &[1], &device)),
            optim: AdamConfig::new().init(),
            replay: Replay::new(cfg.buffer_size, net.state_dim, net.image, cfg.bins.len()),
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
        // The replay's images are channels-last already; one tensor serves both networks.
        let (ns, ni) = tensors_hwc(&self.net, b.next_states, b.next_images, &inner);
        let q_next = |m: &BranchingQ| -> Vec<Vec<f32>> {
            m.forward(ns.clone(), ni.clone())
                .into_iter()
                .map(to_vec)
                .collect()
        };
        let q_next_online = q_next(&self.q.valid());
        let q_next_target = q_next(&self.q_t.valid());
        let y = bdq_targets(
            &b.rewards,
            &b.terminal,
            &q_next_online,
            &q_next_target,
            &bins,
            self.cfg.gamma as f32,
        );
        let dev = self.device.clone();
        let (s, im) = tensors_hwc(&self.net, b.states, b.images, &dev);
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
        let device = seaway_kernels::device();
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
}
