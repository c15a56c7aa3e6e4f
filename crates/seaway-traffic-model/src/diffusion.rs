//! The traffic diffusion model (docs/design/spec.md section 4, paper eqs. 2–6): a DDPM over trajectories of
//! T points × (latitude, longitude, SOG), normalised per feature over the region.
//!
//! - Forward process `q(x_t | x_0) = N(√ᾱ_t x_0, (1 − ᾱ_t) I)`, N steps, linear β (or cosine).
//! - Denoiser ε_θ(x_t, t): a 1-D temporal convolutional residual network with a sinusoidal step
//!   embedding, channels-last `[B, T, C]`, each kernel-3 convolution one matrix product over the
//!   three shifted copies of its input.
//! - Sampling: the ancestral update with σ_t² = β_t, or DDIM (deterministic, K steps).
//!
//! Denoiser layout: input projection 3 → C, then `blocks` residual blocks
//! `h += conv(relu(conv(relu(h)) + W_b·e(t)))` with kernel-3 temporal convolutions, then
//! relu and a projection C → 3; e(t) is the 64-wide sinusoidal embedding through two dense
//! layers with ReLU.

use crate::infer::FrozenDenoiser;
use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use seaway_core::geo::LatLon;
use seaway_core::track::{Track, TrackPoint, VesselStatic};
use seaway_kernels::tensor::to_vec;
use serde::{Deserialize, Serialize};

/// The variance schedule β_t of the forward process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BetaSchedule {
    /// β linear from `beta_start` to `beta_end` (the DDPM paper's).
    Linear,
    /// Nichol and Dhariwal's cosine schedule of ᾱ.
    Cosine,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DmConfig {
    /// Points per trajectory.
    pub len: usize,
    /// Diffusion steps N.
    pub diffusion_steps: usize,
    pub beta_start: f64,
    pub beta_end: f64,
    pub schedule: BetaSchedule,
    pub channels: usize,
    pub blocks: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Windows are cut every `stride` points along each track.
    pub stride: usize,
    /// `velocity` (displacements between consecutive points, placed at a drawn centroid),
    /// `local` (positions relative to each trajectory's centroid; see [`Norm`]) or `region`
    /// (the paper's normalisation over the region).
    #[serde(default = "default_frame")]
    pub frame: String,
    /// The denoiser also sees where the window lies (its centroid, as Fourier features of the
    /// region coordinates), so the motion it generates is the motion of that place: lanes run
    /// the way the lanes there run. Sampling draws the place first. Velocity and local frames
    /// only; model folders written before it read as `false`.
    #[serde(default)]
    pub condition_on_place: bool,
    /// The residual blocks' convolutions look 1, 2, 4, 8 (then again) points apart, so the
    /// denoiser sees about 60 points of a window instead of 17 and keeps a long window on
    /// course. Model folders written before it read as `false`.
    #[serde(default)]
    pub dilated: bool,
    /// Decay of an exponential moving average of the weights, kept beside them and used for
    /// sampling (the DDPM papers' EMA); 0 keeps none. Model folders written before it read as 0.
    #[serde(default)]
    pub ema_decay: f64,
}

impl DmConfig {
    /// Whether the denoiser sees the window's place (see `condition_on_place`).
    pub fn conditioned(&self) -> bool {
        self.condition_on_place && self.frame != "region"
    }
    /// Values per training window: `len × 3`, plus the encoded place when conditioned.
    pub fn window_width(&self) -> usize {
        self.len * 3 + if self.conditioned() { 2 } else { 0 }
    }
}

fn default_frame() -> String {
    "velocity".into()
}

impl Default for DmConfig {
    fn default() -> Self {
        Self {
            len: 64,
            diffusion_steps: 500,
            beta_start: 1e-4,
            beta_end: 0.02,
            schedule: BetaSchedule::Linear,
            channels: 64,
            blocks: 4,
            batch_size: 128,
            learning_rate: 2e-4,
            stride: 8,
            frame: default_frame(),
            // Measured on the synthetic and North Sea sets: place conditioning made SOG (and on
            // the North Sea, step lengths) worse; see docs/notes/traffic-model.md.
            condition_on_place: false,
            dilated: true,
            ema_decay: 0.0,
        }
    }
}

/// β_t, α_t = 1 − β_t and ᾱ_t = Π α_s.
#[derive(Debug, Clone)]
pub struct Schedule {
    pub betas: Vec<f64>,
    pub alpha_bar: Vec<f64>,
}

impl Schedule {
    pub fn new(cfg: &DmConfig) -> Schedule {
        let n = cfg.diffusion_steps.max(1);
        let betas: Vec<f64> = if cfg.schedule == BetaSchedule::Cosine {
            // Nichol & Dhariwal: ᾱ(t) = cos²((t/N + s)/(1 + s) · π/2), β clipped at 0.999.
            let s = 0.008;
            let f = |t: f64| {
                ((t / n as f64 + s) / (1.0 + s) * std::f64::consts::FRAC_PI_2)
                    .cos()
                    .powi(2)
            };
            (0..n)
                .map(|t| (1.0 - f(t as f64 + 1.0) / f(t as f64)).min(0.999))
                .collect()
        } else if n == 1 {
            vec![cfg.beta_start]
        } else {
            (0..n)
                .map(|t| {
                    cfg.beta_start + (cfg.beta_end - cfg.beta_start) * t as f64 / (n - 1) as f64
                })
                .collect()
        };
        let mut alpha_bar = Vec::with_capacity(n);
        let mut p = 1.0;
        for b in &betas {
            p *= 1.0 - b;
            alpha_bar.push(p);
        }
        Schedule { betas, alpha_bar }
    }

    pub fn len(&self) -> usize {
        self.betas.len()
    }
    pub fn is_empty(&self) -> bool {
        self.betas.is_empty()
    }

    /// x_t = √ᾱ_t x_0 + √(1 − ᾱ_t) ε, the closed form of the forward process.
    pub fn q_sample(&self, x0: &[f32], t: usize, eps: &[f32]) -> Vec<f32> {
        let (a, b) = (
            self.alpha_bar[t].sqrt() as f32,
            (1.0 - self.alpha_bar[t]).sqrt() as f32,
        );
        x0.iter().zip(eps).map(|(x, e)| a * x + b * e).collect()
    }
}

/// Per-feature normalisation onto [−1, 1] over the region (and SOG over 0..sog_max).
///
/// With `local_half_deg` set (the `local` frame), positions are instead taken relative to the
/// trajectory's centroid and divided by that half-width: a window of an hour covers a few
/// hundredths of the region, and in the region frame the last denoising steps cannot place
/// consecutive points to within a step length. The centroids themselves are then drawn from
/// the training windows' centroids (see [`Centroids`]).
///
/// With `step_scale_nm` set (the `velocity` frame), channels 0 and 1 are each point's
/// displacement from the one before (north, east, nm) over that scale, and positions are their
/// running sum placed at a drawn centroid: step lengths and turns are then what the network
/// outputs directly, not differences of two nearly equal positions, so the denoiser's last
/// small errors no longer become jitter between consecutive points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Norm {
    pub lat_min: f64,
    pub lat_max: f64,
    pub lon_min: f64,
    pub lon_max: f64,
    pub sog_max_kn: f64,
    #[serde(default)]
    pub local_half_deg: Option<f64>,
    #[serde(default)]
    pub step_scale_nm: Option<f64>,
}

/// The training windows' centroids (lat, lon) and the jitter added when one is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Centroids {
    pub points: Vec<[f64; 2]>,
    /// Gaussian kernel bandwidth, degrees of latitude (see [`centroids`]).
    pub bandwidth_deg: f64,
}

impl Centroids {
    /// A centroid drawn from the kernel density: a training centroid plus Gaussian jitter of
    /// `bandwidth_deg` of latitude on both axes (the same distance east as north).
    pub fn draw(&self, rng: &mut impl Rng) -> [f64; 2] {
        if self.points.is_empty() {
            return [0.0, 0.0];
        }
        let c = self.points[rng.random_range(0..self.points.len())];
        let (a, b): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        let cos = c[0].to_radians().cos().max(1e-6);
        [
            c[0] + a * self.bandwidth_deg,
            c[1] + b * self.bandwidth_deg / cos,
        ]
    }
}

impl Norm {
    pub fn fit(tracks: &[Track]) -> Norm {
        let mut n = Norm {
            lat_min: f64::INFINITY,
            lat_max: f64::NEG_INFINITY,
            lon_min: f64::INFINITY,
            lon_max: f64::NEG_INFINITY,
            sog_max_kn: 1.0,
            local_half_deg: None,
            step_scale_nm: None,
        };
        for p in tracks.iter().flat_map(|t| &t.points) {
            n.lat_min = n.lat_min.min(p.lat_deg);
            n.lat_max = n.lat_max.max(p.lat_deg);
            n.lon_min = n.lon_min.min(p.lon_deg);
            n.lon_max = n.lon_max.max(p.lon_deg);
            n.sog_max_kn = n.sog_max_kn.max(p.sog_kn);
        }
        // Never a zero span.
        n.lat_max = n.lat_max.max(n.lat_min + 1e-3);
        n.lon_max = n.lon_max.max(n.lon_min + 1e-3);
        n
    }
    fn enc(v: f64, lo: f64, hi: f64) -> f32 {
        (2.0 * (v - lo) / (hi - lo) - 1.0) as f32
    }
    fn dec(v: f32, lo: f64, hi: f64) -> f64 {
        lo + (v as f64 + 1.0) / 2.0 * (hi - lo)
    }
    /// Encodes a point of a window whose centroid is `c` (used in the local frame only).
    pub fn encode(&self, p: &TrackPoint, c: [f64; 2]) -> [f32; 3] {
        let sog = Self::enc(p.sog_kn, 0.0, self.sog_max_kn);
        match self.local_half_deg {
            Some(h) => [
                ((p.lat_deg - c[0]) / h) as f32,
                ((p.lon_deg - c[1]) / h) as f32,
                sog,
            ],
            None => [
                Self::enc(p.lat_deg, self.lat_min, self.lat_max),
                Self::enc(p.lon_deg, self.lon_min, self.lon_max),
                sog,
            ],
        }
    }
    /// A place (lat, lon) in the region's coordinates, ±1 at the training tracks' extremes.
    pub fn encode_place(&self, c: [f64; 2]) -> [f32; 2] {
        [
            Self::enc(c[0], self.lat_min, self.lat_max),
            Self::enc(c[1], self.lon_min, self.lon_max),
        ]
    }
    pub fn decode(&self, x: [f32; 3], c: [f64; 2]) -> (f64, f64, f64) {
        let sog = Self::dec(x[2], 0.0, self.sog_max_kn).max(0.0);
        match self.local_half_deg {
            Some(h) => (c[0] + x[0] as f64 * h, c[1] + x[1] as f64 * h, sog),
            None => (
                Self::dec(x[0], self.lat_min, self.lat_max),
                Self::dec(x[1], self.lon_min, self.lon_max),
                sog,
            ),
        }
    }

    /// Encodes one window, `[len][3]` flattened: point by point in the region and local frames,
    /// displacements from the previous point in the velocity frame (the first point repeats
    /// the second's, so every point has three values).
    pub fn encode_window(&self, w: &[TrackPoint]) -> Vec<f32> {
        let c = centroid(w);
        let Some(s) = self.step_scale_nm else {
            return w.iter().flat_map(|p| self.encode(p, c)).collect();
        };
        let cos = c[0].to_radians().cos();
        (0..w.len())
            .flat_map(|k| {
                let j = k.max(1).min(w.len() - 1);
                let (dn, de) = if w.len() < 2 {
                    (0.0, 0.0)
                } else {
                    (
                        (w[j].lat_deg - w[j - 1].lat_deg) * 60.0,
                        (w[j].lon_deg - w[j - 1].lon_deg) * 60.0 * cos,
                    )
                };
                [
                    (dn / s) as f32,
                    (de / s) as f32,
                    Self::enc(w[k].sog_kn, 0.0, self.sog_max_kn),
                ]
            })
            .collect()
    }

    /// Decodes one window (`[len][3]` flattened) placed at centroid `c`: (lat, lon, SOG) per
    /// point.
    pub fn decode_window(&self, x: &[f32], c: [f64; 2]) -> Vec<(f64, f64, f64)> {
        let Some(s) = self.step_scale_nm else {
            return x
                .chunks_exact(3)
                .map(|p| self.decode([p[0], p[1], p[2]], c))
                .collect();
        };
        let mut ne = Vec::with_capacity(x.len() / 3);
        let (mut n, mut e) = (0.0f64, 0.0f64);
        for (k, p) in x.chunks_exact(3).enumerate() {
            if k > 0 {
                n += p[0] as f64 * s;
                e += p[1] as f64 * s;
            }
            ne.push((n, e, Self::dec(p[2], 0.0, self.sog_max_kn).max(0.0)));
        }
        let m = ne.len().max(1) as f64;
        let (mn, me) = (
            ne.iter().map(|q| q.0).sum::<f64>() / m,
            ne.iter().map(|q| q.1).sum::<f64>() / m,
        );
        let cos = c[0].to_radians().cos().max(1e-6);
        ne.into_iter()
            .map(|(n, e, sog)| (c[0] + (n - mn) / 60.0, c[1] + (e - me) / (60.0 * cos), sog))
            .collect()
    }

    /// Switches to the velocity frame, scaled so that 99 % of the training windows'
    /// displacement components lie within ±1.
    pub fn velocitise(&mut self, tracks: &[Track], len: usize, stride: usize) {
        let mut d = Vec::new();
        for w in window_slices(tracks, len, stride) {
            let cos = centroid(w)[0].to_radians().cos();
            for k in 1..w.len() {
                d.push(((w[k].lat_deg - w[k - 1].lat_deg) * 60.0).abs());
                d.push(((w[k].lon_deg - w[k - 1].lon_deg) * 60.0 * cos).abs());
            }
        }
        d.sort_by(f64::total_cmp);
        let q = d.get(d.len() * 99 / 100).copied().unwrap_or(0.01);
        self.step_scale_nm = Some(q.max(1e-4));
    }

    /// Switches to the local frame, sized so that 99 % of the training windows' points lie
    /// within ±1 of their centroid.
    pub fn localise(&mut self, tracks: &[Track], len: usize, stride: usize) {
        let mut dev = Vec::new();
        for w in window_slices(tracks, len, stride) {
            let c = centroid(w);
            for p in w {
                dev.push((p.lat_deg - c[0]).abs().max((p.lon_deg - c[1]).abs()));
            }
        }
        dev.sort_by(f64::total_cmp);
        let q = dev.get(dev.len() * 99 / 100).copied().unwrap_or(0.01);
        self.local_half_deg = Some(q.max(1e-4));
    }
}

fn window_slices(tracks: &[Track], len: usize, stride: usize) -> Vec<&[TrackPoint]> {
    let mut out = Vec::new();
    for t in tracks {
        let mut s = 0;
        while s + len <= t.points.len() {
            out.push(&t.points[s..s + len]);
            s += stride.max(1);
        }
    }
    out
}

fn centroid(w: &[TrackPoint]) -> [f64; 2] {
    let n = w.len().max(1) as f64;
    [
        w.iter().map(|p| p.lat_deg).sum::<f64>() / n,
        w.iter().map(|p| p.lon_deg).sum::<f64>() / n,
    ]
}

/// The centroids of the training windows, for drawing where generated windows lie: a Gaussian
/// kernel density over them, isotropic in nautical miles. The bandwidth makes a drawn window
/// as new as a vessel outside the training set: a training window moved by the kernel lies, on
/// average, as far from the nearest training window as each vessel's windows lie from the
/// other vessels' (the leave-one-vessel-out nearest-neighbour distance, the measure
/// `traffic eval` reports), so generated tracks are not copies.
pub fn centroids(tracks: &[Track], len: usize, stride: usize) -> Centroids {
    let wins = window_slices(tracks, len, stride);
    let mut owner: Vec<u32> = Vec::new();
    for t in tracks {
        let mut s = 0;
        while s + len <= t.points.len() {
            owner.push(t.mmsi);
            s += stride.max(1);
        }
    }
    let pts: Vec<[f64; 2]> = wins.iter().map(|w| centroid(w)).collect();
    Centroids {
        bandwidth_deg: novelty_bandwidth_nm(&wins, &owner) / 60.0,
        points: pts,
    }
}

/// Mean point-by-point distance (nm) between two windows, the second shifted by (dn, de) nm.
fn window_dist_nm(a: &[TrackPoint], b: &[TrackPoint], dn: f64, de: f64) -> f64 {
    let c = a[0].lat_deg.to_radians().cos();
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let y = (p.lat_deg - q.lat_deg) * 60.0 - dn;
            let x = (p.lon_deg - q.lon_deg) * 60.0 * c - de;
            x.hypot(y)
        })
        .sum::<f64>()
        / a.len().max(1) as f64
}

/// The bandwidth (nm, between 0.05 and 200 nm, by bisection on a log scale) at which training
/// windows moved by the kernel lie the leave-one-vessel-out nearest-neighbour distance from the
/// training windows on average; 1 nm with a single vessel.
fn novelty_bandwidth_nm(wins: &[&[TrackPoint]], owner: &[u32]) -> f64 {
    use rayon::prelude::*;
    // Subsample the queries to keep the all-pairs searches small.
    let step = (wins.len() / 600).max(1);
    let idx: Vec<usize> = (0..wins.len()).step_by(step).collect();
    let nearest = |i: usize, dn: f64, de: f64, skip: Option<u32>| -> f64 {
        wins.iter()
            .zip(owner)
            .filter(|(_, o)| Some(**o) != skip)
            .map(|(w, _)| window_dist_nm(w, wins[i], dn, de))
            .fold(f64::INFINITY, f64::min)
    };
    let loo: Vec<f64> = idx
        .par_iter()
        .map(|&i| nearest(i, 0.0, 0.0, Some(owner[i])))
        .filter(|d| d.is_finite())
        .collect();
    if loo.is_empty() {
        return 1.0;
    }
    let target = loo.iter().sum::<f64>() / loo.len() as f64;
    // Fixed normal draws, so the choice is a deterministic function of the windows.
    let mut rng = rand::rngs::StdRng::seed_from_u64(0xCE47);
    let z: Vec<(f64, f64)> = idx
        .iter()
        .map(|_| (rng.sample(StandardNormal), rng.sample(StandardNormal)))
        .collect();
    let mean_nn = |h: f64| -> f64 {
        idx.par_iter()
            .zip(&z)
            .map(|(&i, &(a, b))| nearest(i, a * h, b * h, None))
            .sum::<f64>()
            / idx.len() as f64
    };
    let (mut lo, mut hi) = (0.05f64.ln(), 200f64.ln());
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        if mean_nn(mid.exp()) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi.exp()
}

/// Training windows: every `stride` points, `len` consecutive points, encoded `[len][3]` and,
/// with `place`, followed by the window's encoded centroid (2 values); with the index of their
/// track (for static data).
pub fn windows(
    tracks: &[Track],
    norm: &Norm,
    len: usize,
    stride: usize,
    place: bool,
) -> (Vec<f32>, Vec<usize>) {
    let mut data = Vec::new();
    let mut owner = Vec::new();
    for (ti, t) in tracks.iter().enumerate() {
        if t.points.len() < len {
            continue;
        }
        let mut s = 0;
        while s + len <= t.points.len() {
            let w = &t.points[s..s + len];
            data.extend(norm.encode_window(w));
            if place {
                data.extend(norm.encode_place(centroid(w)));
            }
            owner.push(ti);
            s += stride.max(1);
        }
    }
    (data, owner)
}

/// Octaves of the Fourier features of a place: wavelengths from twice the region down to
/// 1/64 of it.
const PLACE_OCTAVES: usize = 8;
const PLACE_FEATURES: usize = 4 * PLACE_OCTAVES;

/// sin and cos of the encoded latitude and longitude at each octave, `[b][PLACE_FEATURES]`.
pub(crate) fn place_features(places: &[f32]) -> Vec<f32> {
    let mut out = Vec::with_capacity(places.len() / 2 * PLACE_FEATURES);
    for p in places.chunks_exact(2) {
        for &v in p {
            for k in 0..PLACE_OCTAVES {
                let a = std::f32::consts::PI * v * (1u32 << k) as f32 / 2.0;
                out.push(a.sin());
                out.push(a.cos());
            }
        }
    }
    out
}

/// A kernel-3 temporal convolution on `[B, T, C]` with dilation `d` (taps at i − d, i, i + d,
/// zero beyond the ends) and a `[3·C, O]` kernel: one burn operation with its own backward
/// ([`seaway_kernels::temporal_conv`]).
#[derive(Module, Debug)]
pub struct Conv1d3 {
    pub weight: Param<Tensor<2>>,
    pub bias: Param<Tensor<1>>,
}

impl Conv1d3 {
    fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        let bound = 1.0 / ((3 * c_in) as f64).sqrt();
        let d = burn::tensor::Distribution::Uniform(-bound, bound);
        Self {
            weight: Param::from_tensor(Tensor::random([3 * c_in, c_out], d, device)),
            bias: Param::from_tensor(Tensor::random([c_out], d, device)),
        }
    }
    pub fn forward(&self, x: Tensor<3>, d: usize) -> Tensor<3> {
        let [b, _, _] = x.dims();
        let o = self.weight.dims()[1];
        let zero = Tensor::zeros([b, o], &x.device());
        self.forward_fused(x, zero, false, d)
    }

    /// `conv(relu(x)) + shift` (`relu_in`) or `conv(x) + shift`, `shift: [B, O]` added at every
    /// point of each trajectory, in one operation.
    pub fn forward_fused(
        &self,
        x: Tensor<3>,
        shift: Tensor<2>,
        relu_in: bool,
        d: usize,
    ) -> Tensor<3> {
        seaway_kernels::temporal_conv::conv1d3(
            x,
            self.weight.val(),
            self.bias.val(),
            shift,
            relu_in,
            d,
        )
    }
}

#[derive(Module, Debug)]
pub struct ResBlock {
    pub conv1: Conv1d3,
    pub conv2: Conv1d3,
    pub emb: Linear,
    /// Both convolutions' dilation (a constant of the architecture, not a weight).
    pub dilation: usize,
}

/// ε_θ(x_t, t).
#[derive(Module, Debug)]
pub struct Denoiser {
    pub input: Linear,
    pub emb1: Linear,
    pub emb2: Linear,
    /// The place's Fourier features through two dense layers, added to the step embedding
    /// (models conditioned on place only).
    pub place1: Option<Linear>,
    pub place2: Option<Linear>,
    pub blocks: Vec<ResBlock>,
    pub output: Linear,
}

/// Width of the sinusoidal step embedding.
pub(crate) const EMB: usize = 64;

pub(crate) fn step_embedding(ts: &[usize]) -> Vec<f32> {
    let half = EMB / 2;
    let mut out = Vec::with_capacity(ts.len() * EMB);
    for &t in ts {
        for k in 0..half {
            let f = (-(10_000f64.ln()) * k as f64 / half as f64).exp();
            out.push((t as f64 * f).sin() as f32);
        }
        for k in 0..half {
            let f = (-(10_000f64.ln()) * k as f64 / half as f64).exp();
            out.push((t as f64 * f).cos() as f32);
        }
    }
    out
}

impl Denoiser {
    pub fn new(cfg: &DmConfig, device: &Device) -> Self {
        let c = cfg.channels;
        let place = cfg.conditioned();
        Self {
            input: LinearConfig::new(3, c).init(device),
            emb1: LinearConfig::new(EMB, c).init(device),
            emb2: LinearConfig::new(c, c).init(device),
            place1: place.then(|| LinearConfig::new(PLACE_FEATURES, c).init(device)),
            place2: place.then(|| LinearConfig::new(c, c).init(device)),
            blocks: (0..cfg.blocks)
                .map(|i| ResBlock {
                    conv1: Conv1d3::new(c, c, device),
                    conv2: Conv1d3::new(c, c, device),
                    emb: LinearConfig::new(c, c).init(device),
                    dilation: if cfg.dilated { 1 << (i % 4) } else { 1 },
                })
                .collect(),
            output: LinearConfig::new(c, 3).init(device),
        }
    }

    /// `x` is `[B, T, 3]`, `ts` the step of each sample, `places` (conditioned models) the
    /// encoded place of each, `[B][2]`; returns predicted noise `[B, T, 3]`.
    pub fn forward(&self, x: Tensor<3>, ts: &[usize], places: &[f32]) -> Tensor<3> {
        // ReLU, not SiLU: burn's flex backend evaluates exp element by element in scalar
        // code, which was a fifth of a training step.
        use burn::tensor::activation::relu as silu;
        let [b, t, _] = x.dims();
        let dev = x.device();
        let e = Tensor::<2>::from_data(TensorData::new(step_embedding(ts), [b, EMB]), &dev);
        let mut e = silu(self.emb2.forward(silu(self.emb1.forward(e))));
        if let (Some(p1), Some(p2)) = (&self.place1, &self.place2) {
            let f = Tensor::<2>::from_data(
                TensorData::new(place_features(places), [b, PLACE_FEATURES]),
                &dev,
            );
            e = e + silu(p2.forward(silu(p1.forward(f))));
        }
        let c = self.emb2.weight.dims()[1];
        let mut h = self.input.forward(x.reshape([b * t, 3])).reshape([b, t, c]);
        let zero = Tensor::<2>::zeros([b, c], &dev);
        for blk in &self.blocks {
            // h + conv2(relu(conv1(relu(h)) + emb(e))), the ReLUs and the embedding inside the
            // convolutions.
            let eb = blk.emb.forward(e.clone());
            let z = blk.conv1.forward_fused(h.clone(), eb, true, blk.dilation);
            h = h + blk.conv2.forward_fused(z, zero.clone(), true, blk.dilation);
        }
        self.output
            .forward(silu(h).reshape([b * t, c]))
            .reshape([b, t, 3])
    }
}

/// The model with its schedule, normalisation and optimiser.
pub struct Ddpm {
    pub cfg: DmConfig,
    pub schedule: Schedule,
    pub norm: Norm,
    pub model: Denoiser,
    pub optim: ModuleOptimizer,
    pub device: Device,
    spare: Option<Denoiser>,
    /// The moving average of the weights (`cfg.ema_decay` > 0), and how many updates it has had.
    pub ema: Option<Denoiser>,
    pub ema_updates: u64,
    /// Sample with the last weights even where a moving average is kept.
    pub sample_raw_weights: bool,
}

impl Ddpm {
    pub fn new(cfg: DmConfig, norm: Norm, seed: u64) -> Ddpm {
        let device = seaway_kernels::device().autodiff();
        device.seed(seed);
        let model = Denoiser::new(&cfg, &device);
        let tiny = DmConfig {
            channels: 1,
            blocks: 0,
            ..cfg.clone()
        };
        Ddpm {
            schedule: Schedule::new(&cfg),
            spare: Some(Denoiser::new(&tiny, &device)),
            optim: AdamConfig::new().init(),
            ema: (cfg.ema_decay > 0.0).then(|| model.clone()),
            ema_updates: 0,
            sample_raw_weights: false,
            model,
            norm,
            cfg,
            device,
        }
    }

    /// One gradient step on a random minibatch of `data` (windows as [`windows`] writes them,
    /// [`DmConfig::window_width`] values each); returns the loss.
    pub fn train_step(&mut self, data: &[f32], rng: &mut impl Rng) -> f32 {
        let w = self.cfg.len * 3;
        let stride = self.cfg.window_width();
        let n = data.len() / stride;
        let b = self.cfg.batch_size.min(n).max(1);
        let mut xt = Vec::with_capacity(b * w);
        let mut eps_all = Vec::with_capacity(b * w);
        let mut ts = Vec::with_capacity(b);
        let mut places = Vec::new();
        for _ in 0..b {
            let k = rng.random_range(0..n);
            let t = rng.random_range(0..self.schedule.len());
            let eps: Vec<f32> = (0..w).map(|_| rng.sample(StandardNormal)).collect();
            let win = &data[k * stride..(k + 1) * stride];
            xt.extend(self.schedule.q_sample(&win[..w], t, &eps));
            places.extend_from_slice(&win[w..]);
            eps_all.extend(eps);
            ts.push(t);
        }
        let dev = &self.device;
        let x = Tensor::<3>::from_data(TensorData::new(xt, [b, self.cfg.len, 3]), dev);
        let e = Tensor::<3>::from_data(TensorData::new(eps_all, [b, self.cfg.len, 3]), dev);
        let loss = (self.model.forward(x, &ts, &places) - e).square().mean();
        let lv = to_vec(loss.clone().detach())[0];
        let g = GradientsParams::from_grads(loss.backward(), &self.model);
        let s = self.spare.take().expect("spare between steps");
        let m = std::mem::replace(&mut self.model, s);
        let m = self.optim.step(self.cfg.learning_rate, m, g);
        self.spare = Some(std::mem::replace(&mut self.model, m));
        if let Some(ema) = self.ema.take() {
            // The decay warms up (as TensorFlow's ExponentialMovingAverage with num_updates),
            // so the average is not anchored to the initial weights in a short training.
            self.ema_updates += 1;
            let u = self.ema_updates as f64;
            let decay = self.cfg.ema_decay.min((1.0 + u) / (10.0 + u));
            self.ema = Some(seaway_kernels::tensor::soft_update(
                ema,
                &self.model,
                (1.0 - decay) as f32,
            ));
        }
        lv
    }

    /// The weights sampling uses: the moving average where one is kept (unless
    /// `sample_raw_weights`), else the last weights.
    pub fn sampling_model(&self) -> &Denoiser {
        match &self.ema {
            Some(e) if !self.sample_raw_weights => e,
            _ => &self.model,
        }
    }

    /// How far a predicted clean value may lie from 0 in the normalised units: positions and
    /// SOG are scaled onto ±1, displacements so that 99 % of the training ones are (fast ships
    /// reach about twice that).
    fn x0_bound(&self) -> f64 {
        if self.norm.step_scale_nm.is_some() {
            3.0
        } else {
            1.5
        }
    }

    /// `n` normalised trajectories `[n][len][3]`: the ancestral sampler (every step, σ_t² = β_t)
    /// when `ddim_steps` is `None`, else DDIM (η = 0) over that many evenly spaced steps.
    /// A model conditioned on place makes trajectory `i` at `places[i]` (lat, lon; `n` of them);
    /// other models ignore `places`. The denoiser runs as [`FrozenDenoiser`].
    pub fn sample(
        &self,
        n: usize,
        places: &[[f64; 2]],
        ddim_steps: Option<usize>,
        seed: u64,
    ) -> Vec<f32> {
        if n == 0 {
            return Vec::new();
        }
        let cond = self.cfg.conditioned();
        assert!(!cond || places.len() == n, "one place per trajectory");
        let net = FrozenDenoiser::of(&self.sampling_model().valid());
        let pemb = if cond {
            let enc: Vec<f32> = places
                .iter()
                .flat_map(|&c| self.norm.encode_place(c))
                .collect();
            net.place_embedding(&place_features(&enc), n)
        } else {
            Vec::new()
        };
        let w = self.cfg.len * 3;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let big_n = self.schedule.len();
        let mut x: Vec<f32> = (0..n * w).map(|_| rng.sample(StandardNormal)).collect();
        let bound = self.x0_bound();
        match ddim_steps {
            None => {
                for t in (0..big_n).rev() {
                    let e = net.forward(&x, n, t, &pemb);
                    let beta = self.schedule.betas[t];
                    let ab = self.schedule.alpha_bar[t];
                    let ab_prev = if t > 0 {
                        self.schedule.alpha_bar[t - 1]
                    } else {
                        1.0
                    };
                    let sigma = beta.sqrt();
                    for (xi, ei) in x.iter_mut().zip(&e) {
                        let mean = ddpm_mean(*xi as f64, *ei as f64, beta, ab, ab_prev, bound);
                        let z: f64 = if t > 0 {
                            rng.sample(StandardNormal)
                        } else {
                            0.0
                        };
                        *xi = (mean + sigma * z) as f32;
                    }
                }
            }
            Some(k) => {
                let k = k.clamp(1, big_n);
                let taus: Vec<usize> = (0..k).map(|i| i * (big_n - 1) / (k - 1).max(1)).collect();
                for i in (0..taus.len()).rev() {
                    let t = taus[i];
                    let e = net.forward(&x, n, t, &pemb);
                    let ab = self.schedule.alpha_bar[t];
                    let ab_prev = if i > 0 {
                        self.schedule.alpha_bar[taus[i - 1]]
                    } else {
                        1.0
                    };
                    for (xi, ei) in x.iter_mut().zip(&e) {
                        *xi = ddim_step(*xi as f64, *ei as f64, ab, ab_prev, bound) as f32;
                    }
                }
            }
        }
        x
    }

    /// `n` trajectories with their places: places drawn from `centroids`, trajectories sampled
    /// (at their places, for a model conditioned on place), and every one with a point that
    /// `off_limits` refuses (land; water outside the lanes) made again: for the first 10 rounds
    /// a new trajectory at the same place, so that the places keep the training distribution;
    /// then a new place too, for 10 more rounds where the trajectory depends on the place (and
    /// is sampled again), or 40 where it does not (the same trajectory placed elsewhere). What
    /// still touches land then stays, and `traffic eval` counts it. A trajectory that is not
    /// finite everywhere is refused too and always sampled again.
    pub fn generate(
        &self,
        n: usize,
        centroids: &Centroids,
        off_limits: Option<&dyn Fn(f64, f64) -> bool>,
        ddim_steps: Option<usize>,
        seed: u64,
    ) -> (Vec<f32>, Vec<[f64; 2]>) {
        if n == 0 {
            return (Vec::new(), Vec::new());
        }
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5EED);
        let placed = self.norm.local_half_deg.is_some() || self.norm.step_scale_nm.is_some();
        let mut places: Vec<[f64; 2]> = (0..n)
            .map(|_| {
                if placed {
                    centroids.draw(&mut rng)
                } else {
                    [0.0, 0.0]
                }
            })
            .collect();
        let mut x = self.sample(n, &places, ddim_steps, seed);
        let w = self.cfg.len * 3;
        // A trajectory that is not finite everywhere (the bounded sampler steps should never
        // make one) is refused like one on land, so no NaN position reaches a track.
        let non_finite = |x: &[f32]| x.iter().any(|v| !v.is_finite());
        let refused = |x: &[f32], c: [f64; 2]| {
            non_finite(x)
                || off_limits
                    .is_some_and(|f| self.norm.decode_window(x, c).iter().any(|p| f(p.0, p.1)))
        };
        let again = self.cfg.conditioned() || !placed;
        let same_place_rounds = 10u64;
        let rounds = same_place_rounds + if again { 10 } else { 40 };
        for round in 1..=rounds {
            let bad: Vec<usize> = (0..n)
                .filter(|&i| refused(&x[i * w..(i + 1) * w], places[i]))
                .collect();
            if bad.is_empty() {
                break;
            }
            let keep_place = round <= same_place_rounds;
            for &i in &bad {
                if placed && !keep_place {
                    places[i] = centroids.draw(&mut rng);
                }
            }
            let redo: Vec<usize> = bad
                .iter()
                .copied()
                .filter(|&i| again || keep_place || non_finite(&x[i * w..(i + 1) * w]))
                .collect();
            if !redo.is_empty() {
                let at: Vec<[f64; 2]> = redo.iter().map(|&i| places[i]).collect();
                let y = self.sample(
                    redo.len(),
                    &at,
                    ddim_steps,
                    seed ^ round.wrapping_mul(0x9E37_79B9_7F4A_7C15),
                );
                for (k, &i) in redo.iter().enumerate() {
                    x[i * w..(i + 1) * w].copy_from_slice(&y[k * w..(k + 1) * w]);
                }
            }
        }
        (x, places)
    }

    /// Decodes normalised trajectories into tracks at `interval_ms` from `t0_ms`, trajectory
    /// `i` placed at `places[i]` (local and velocity frames), each with the static data of a
    /// training track drawn at random.
    pub fn to_tracks(
        &self,
        x: &[f32],
        places: &[[f64; 2]],
        t0_ms: i64,
        interval_ms: i64,
        statics: &[VesselStatic],
        seed: u64,
    ) -> Vec<Track> {
        let w = self.cfg.len * 3;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x57A7);
        x.chunks_exact(w)
            .enumerate()
            .map(|(i, tr)| {
                let pos = self
                    .norm
                    .decode_window(tr, places.get(i).copied().unwrap_or([0.0, 0.0]));
                let points = pos
                    .iter()
                    .enumerate()
                    .map(|(k, &(lat, lon, sog))| {
                        let (a, b) = if k + 1 < pos.len() {
                            (k, k + 1)
                        } else {
                            (k.saturating_sub(1), k)
                        };
                        let cog = LatLon::new(pos[a].0, pos[a].1)
                            .bearing_deg(LatLon::new(pos[b].0, pos[b].1));
                        TrackPoint {
                            time_ms: t0_ms + k as i64 * interval_ms,
                            lat_deg: lat,
                            lon_deg: lon,
                            sog_kn: sog,
                            cog_deg: if cog.is_finite() { cog } else { 0.0 },
                            heading_deg: None,
                        }
                    })
                    .collect();
                let vessel = if statics.is_empty() {
                    VesselStatic::default()
                } else {
                    statics[rng.random_range(0..statics.len())].clone()
                };
                Track {
                    track_id: i as u64,
                    mmsi: 990_000_000 + i as u32,
                    vessel,
                    points,
                }
            })
            .collect()
    }
}

/// One DDIM (η = 0) step from `x` at ᾱ = `ab` to ᾱ = `ab_prev` given the predicted noise
/// `e`: the clean value it implies, held within ±`bound`, and the noise made consistent with
/// that clean value, so a wild prediction cannot carry `x` away over the steps (the
/// coefficient on `x` is below 1).
#[inline]
fn ddim_step(x: f64, e: f64, ab: f64, ab_prev: f64, bound: f64) -> f64 {
    let x0 = clean_value(x, e, ab, bound);
    let e = (x - ab.sqrt() * x0) / (1.0 - ab).sqrt();
    ab_prev.sqrt() * x0 + (1.0 - ab_prev).sqrt() * e
}

/// The clean value x̂_0 = (x − √(1 − ᾱ)·e)/√ᾱ that noise `e` implies at ᾱ = `ab`, within ±`bound`.
#[inline]
fn clean_value(x: f64, e: f64, ab: f64, bound: f64) -> f64 {
    ((x - (1.0 - ab).sqrt() * e) / ab.sqrt()).clamp(-bound, bound)
}

/// The mean of the ancestral step's posterior q(x_{t−1} | x_t, x̂_0) (Ho et al. eq. 7), with the
/// clean value x̂_0 the predicted noise `e` implies held within ±`bound`. Unclipped it equals
/// (x − β/√(1 − ᾱ)·e)/√(1 − β).
#[inline]
fn ddpm_mean(x: f64, e: f64, beta: f64, ab: f64, ab_prev: f64, bound: f64) -> f64 {
    let x0 = clean_value(x, e, ab, bound);
    let c0 = ab_prev.sqrt() * beta / (1.0 - ab);
    let ct = (1.0 - beta).sqrt() * (1.0 - ab_prev) / (1.0 - ab);
    c0 * x0 + ct * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampler_steps_are_the_textbook_ones_and_stay_bounded() {
        let s = Schedule::new(&DmConfig::default());
        for t in [0usize, 1, 50, 250, 499] {
            let (beta, ab) = (s.betas[t], s.alpha_bar[t]);
            let ab_prev = if t > 0 { s.alpha_bar[t - 1] } else { 1.0 };
            for (x, e) in [(0.3, -0.2), (-0.8, 0.9), (0.05, 0.01)] {
                // Where the clean value lies inside the bound, the steps are the usual ones.
                let x0 = (x - (1.0 - ab).sqrt() * e) / ab.sqrt();
                if x0.abs() < 1.5 {
                    let want = (x - beta / (1.0 - ab).sqrt() * e) / (1.0 - beta).sqrt();
                    assert!((ddpm_mean(x, e, beta, ab, ab_prev, 1.5) - want).abs() < 1e-9);
                    let want = ab_prev.sqrt() * x0 + (1.0 - ab_prev).sqrt() * e;
                    assert!((ddim_step(x, e, ab, ab_prev, 1.5) - want).abs() < 1e-9);
                }
            }
        }
        // A denoiser that answers wildly cannot carry a trajectory off to infinity.
        let (mut a, mut b) = (0.5f64, 0.5f64);
        for t in (1..500).rev() {
            let e = if t % 2 == 0 { 1e6 } else { -1e6 };
            a = ddim_step(a, e, s.alpha_bar[t], s.alpha_bar[t - 1], 1.5);
            b = ddpm_mean(b, e, s.betas[t], s.alpha_bar[t], s.alpha_bar[t - 1], 1.5);
            assert!(a.is_finite() && a.abs() <= 1.5 + 1.0, "ddim {t}: {a}");
            assert!(b.is_finite() && b.abs() <= 1.5 + 1.0, "ddpm {t}: {b}");
        }
    }

    #[test]
    fn forward_noising_matches_the_closed_form() {
        // Iterating q(x_t | x_{t−1}) with the same noise budget matches q(x_t | x_0) in
        // distribution: check mean and variance over many draws, and ᾱ against the product.
        let cfg = DmConfig {
            diffusion_steps: 50,
            ..DmConfig::default()
        };
        let s = Schedule::new(&cfg);
        let prod: f64 = s.betas.iter().map(|b| 1.0 - b).product();
        assert!((s.alpha_bar[49] - prod).abs() < 1e-12);
        assert!((s.betas[0] - 1e-4).abs() < 1e-12 && (s.betas[49] - 0.02).abs() < 1e-12);
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let (x0, t, n) = (0.7f64, 30usize, 40_000);
        let (mut m_iter, mut v_iter, mut m_cf, mut v_cf) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let mut x = x0;
            for b in &s.betas[..=t] {
                let z: f64 = rng.sample(StandardNormal);
                x = (1.0 - b).sqrt() * x + b.sqrt() * z;
            }
            m_iter += x;
            v_iter += x * x;
            let e: f32 = rng.sample(StandardNormal);
            let y = s.q_sample(&[x0 as f32], t, &[e])[0] as f64;
            m_cf += y;
            v_cf += y * y;
        }
        let nf = n as f64;
        let (m_iter, m_cf) = (m_iter / nf, m_cf / nf);
        let (v_iter, v_cf) = (v_iter / nf - m_iter * m_iter, v_cf / nf - m_cf * m_cf);
        let want_m = s.alpha_bar[t].sqrt() * x0;
        let want_v = 1.0 - s.alpha_bar[t];
        for (m, v) in [(m_iter, v_iter), (m_cf, v_cf)] {
            assert!((m - want_m).abs() < 0.01, "mean {m} vs {want_m}");
            assert!((v - want_v).abs() < 0.01, "variance {v} vs {want_v}");
        }
        // Cosine schedule: ᾱ decreasing to about zero.
        let c = Schedule::new(&DmConfig {
            schedule: BetaSchedule::Cosine,
            ..DmConfig::default()
        });
        assert!(c.alpha_bar.windows(2).all(|w| w[1] < w[0]));
        assert!(c.alpha_bar[499] < 1e-3);
    }

    #[test]
    fn temporal_conv_matches_direct_loops() {
        let dev = seaway_kernels::device();
        let conv = Conv1d3::new(2, 3, &dev);
        let (b, t) = (2, 5);
        let x: Vec<f32> = (0..b * t * 2).map(|i| (i as f32 * 0.3).sin()).collect();
        for d in [1usize, 2, 8] {
            let y = to_vec(conv.forward(
                Tensor::from_data(TensorData::new(x.clone(), [b, t, 2]), &dev),
                d,
            ));
            let (w, bias) = (to_vec(conv.weight.val()), to_vec(conv.bias.val()));
            let d = d as i64;
            for n in 0..b {
                for i in 0..t {
                    for o in 0..3 {
                        let mut acc = bias[o];
                        for (k, j) in [(0, i as i64 - d), (1, i as i64), (2, i as i64 + d)] {
                            if j < 0 || j >= t as i64 {
                                continue;
                            }
                            for c in 0..2 {
                                acc += w[(k * 2 + c) * 3 + o] * x[(n * t + j as usize) * 2 + c];
                            }
                        }
                        assert!((y[(n * t + i) * 3 + o] - acc).abs() < 1e-5);
                    }
                }
            }
        }
    }

    /// Every frame decodes what it encoded: a curving window at 54° N comes back to within
    /// centimetres when placed at its own centroid, and the velocity frame's scale covers the
    /// steps (a 12 kn ship moves 0.2 nm a minute).
    #[test]
    fn every_frame_round_trips_a_window() {
        let pts: Vec<TrackPoint> = (0..32)
            .map(|k| {
                let a = k as f64 * 0.05;
                TrackPoint {
                    time_ms: k * 60_000,
                    lat_deg: 54.0 + 0.2 / 60.0 * a.sin() * 20.0,
                    lon_deg: 3.0 + 0.2 / 60.0 / 54f64.to_radians().cos() * k as f64,
                    sog_kn: 12.0 + a,
                    cog_deg: 0.0,
                    heading_deg: None,
                }
            })
            .collect();
        let tracks = vec![Track {
            track_id: 0,
            mmsi: 1,
            vessel: Default::default(),
            points: pts.clone(),
        }];
        for frame in ["region", "local", "velocity"] {
            let mut norm = Norm::fit(&tracks);
            match frame {
                "local" => norm.localise(&tracks, 32, 8),
                "velocity" => norm.velocitise(&tracks, 32, 8),
                _ => {}
            }
            if frame == "velocity" {
                let s = norm.step_scale_nm.unwrap();
                assert!((0.15..0.3).contains(&s), "step scale {s}");
            }
            let x = norm.encode_window(&pts);
            assert_eq!(x.len(), 32 * 3);
            assert!(
                x.iter().all(|v| v.abs() <= 1.5),
                "{frame}: encoded beyond the sampler's clamp"
            );
            let back = norm.decode_window(&x, centroid(&pts));
            for (p, q) in pts.iter().zip(&back) {
                let d_nm = ((p.lat_deg - q.0) * 60.0).hypot((p.lon_deg - q.1) * 60.0 * 0.59);
                assert!(d_nm < 1e-4, "{frame}: {d_nm} nm off");
                assert!((p.sog_kn - q.2).abs() < 1e-4, "{frame}: SOG");
            }
        }
    }
}
