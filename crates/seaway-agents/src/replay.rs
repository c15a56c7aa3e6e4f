//! What the off-policy agents (DDPG and the branching DQN) share: the replay buffer, which
//! stores images sparsely (index and value of each non-zero pixel: the traffic image is mostly
//! empty sea, so a 100,000-transition buffer fits in memory where dense 48 KiB images would
//! not), indexed channels-last as the image branch reads them (transposed once, when stored,
//! not at every sample), the bookkeeping of one vectorised step, the optimiser step in place,
//! and seeded RNGs.

use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use rand::{Rng, SeedableRng};
use seaway_sim::vec_env::{Envs, Finished};

/// An image as its non-zero pixels.
#[derive(Debug, Clone, Default)]
struct SparseImage {
    idx: Vec<u32>,
    val: Vec<f32>,
}

impl SparseImage {
    /// The non-zero pixels of a channel-major image (`[C][H][W]`, the environment's layout),
    /// indexed channels-last (`[H][W][C]`).
    fn channels_last(d: &[f32], channels: usize) -> Self {
        let plane = d.len() / channels.max(1);
        let mut s = SparseImage::default();
        for (i, &v) in d.iter().enumerate() {
            if v != 0.0 {
                let (k, p) = (i / plane, i % plane);
                s.idx.push((p * channels + k) as u32);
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
    channels: usize,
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

/// A sampled minibatch, dense; its images channels-last (`[B][H][W][C]`, for
/// [`crate::nets::tensors_hwc`]).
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
    /// `cap` transitions of `sd` state values, an image of `image` (`[C, H, W]`) if any, and
    /// `ad` action values.
    pub fn new(cap: usize, sd: usize, image: Option<[usize; 3]>, ad: usize) -> Self {
        let (il, channels) = image.map_or((0, 1), |[c, h, w]| (c * h * w, c));
        Replay {
            cap,
            sd,
            il,
            channels,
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
    pub(crate) fn push(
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
        self.images[p] = SparseImage::channels_last(im, self.channels);
        self.next_images[p] = SparseImage::channels_last(nim, self.channels);
        self.rewards[p] = r;
        self.terminal[p] = terminal;
        self.pos = (p + 1) % self.cap;
        self.len = (self.len + 1).min(self.cap);
    }

    /// Stores the transitions of the step `envs` just took from `(states, images)` with `actions`.
    pub(crate) fn push_step(
        &mut self,
        states: &[f32],
        images: &[f32],
        actions: &[f32],
        envs: &Envs,
    ) {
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
/// Steps the optimiser on `slot` without keeping a second reference to its weights.
pub(crate) fn step_in_place<M: Module>(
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
pub(crate) fn record_step(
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

/// A seeded RNG for iteration `k`.
pub fn iter_rng(seed: u64, k: u64) -> rand::rngs::StdRng {
    rand::rngs::StdRng::seed_from_u64(
        seed.wrapping_add(0xD1B5_4A32_D192_ED03) ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Images come back dense and channels-last, as `append_channels_last` lays them out.
    #[test]
    fn sparse_replay_round_trips_images() {
        // Two channels of a 1×3 image, channel-major.
        let mut r = Replay::new(4, 2, Some([2, 1, 3]), 1);
        let im = [0.0, 1.0, 0.0, 0.5, 0.0, 0.25];
        r.push(&[1.0, 2.0], &im, &[0.3], 1.5, true, &[3.0, 4.0], &[0.0; 6]);
        let b = r.sample(2, &mut iter_rng(0, 0));
        let mut hwc = Vec::new();
        let net = crate::nets::NetConfig::new(2, Some([2, 1, 3]));
        crate::nets::append_channels_last(&net, &im, &mut hwc);
        assert_eq!(hwc, [0.0, 0.5, 1.0, 0.0, 0.0, 0.25]);
        assert_eq!(b.images, [hwc.clone(), hwc].concat());
        assert_eq!(b.next_images, vec![0.0; 12]);
        assert_eq!(b.next_states, vec![3.0, 4.0, 3.0, 4.0]);
        assert_eq!(b.terminal, vec![1.0, 1.0]);
        assert_eq!(r.images[0].idx, vec![2, 1, 5]);
    }
}
