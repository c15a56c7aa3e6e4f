//! The diffusion model's denoiser for sampling: the trained weights copied out of burn into
//! plain row-major arrays, and a forward pass that allocates once per call, fuses bias, step
//! and place embeddings and ReLU into the passes over each activation, and runs each kernel-3
//! temporal convolution as three matrix products over row-shifted views of one buffer (no
//! concatenated copies), a few trajectories per rayon task so the activations stay in cache.
//! Sampling calls it 50–500 times per trajectory; training keeps burn's autodiff forward.
//! [`FrozenDenoiser::forward`] matches [`Denoiser::forward`] to float rounding (a test holds
//! them together).

use crate::diffusion::{step_embedding, Denoiser};
use burn::nn::Linear;
use rayon::prelude::*;
use seaway_kernels::tensor::to_vec;

/// A dense layer `y = x W + b`, `W` row-major `[inputs][outputs]` (burn's layout).
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    outputs: usize,
}

impl Dense {
    fn of(l: &Linear) -> Dense {
        let outputs = l.weight.dims()[1];
        Dense {
            w: to_vec(l.weight.val()),
            b: l.bias
                .as_ref()
                .map(|b| to_vec(b.val()))
                .unwrap_or_else(|| vec![0.0; outputs]),
            outputs,
        }
    }

    /// `y = x W + b` for one row.
    fn row(&self, x: &[f32], y: &mut [f32]) {
        y.copy_from_slice(&self.b);
        for (i, &xi) in x.iter().enumerate() {
            if xi != 0.0 {
                let w = &self.w[i * self.outputs..(i + 1) * self.outputs];
                for (yo, wo) in y.iter_mut().zip(w) {
                    *yo += xi * wo;
                }
            }
        }
    }
}

struct Block {
    /// `[3·C][C]`: the rows for the previous point, the point, the next point.
    conv1: Vec<f32>,
    conv1_b: Vec<f32>,
    conv2: Vec<f32>,
    conv2_b: Vec<f32>,
    emb: Dense,
    dilation: usize,
}

pub struct FrozenDenoiser {
    c: usize,
    input: Dense,
    emb1: Dense,
    emb2: Dense,
    place: Option<(Dense, Dense)>,
    blocks: Vec<Block>,
    output: Dense,
}

/// Trajectories per rayon task: (8 × 72 + 8) rows × 64 channels × 4 bytes ≈ 146 KiB per buffer.
const TASK: usize = 8;

/// `dst[r] (+)= Σ_k lhs[r + (k − 1)·d] · W_k` over rows `p..rows − p` of row-major
/// `[rows][c]` buffers (`p ≥ d` pad rows at each end), `W` the `[3c][c]` kernel: the dilated
/// convolution as three products over shifted views.
fn conv3(dst: &mut [f32], lhs: &[f32], w: &[f32], rows: usize, c: usize, p: usize, d: usize) {
    assert!(d <= p && rows >= 2 * p && dst.len() >= rows * c && lhs.len() >= rows * c);
    let m = rows - 2 * p;
    for k in 0..3 {
        // SAFETY: every view lies inside its buffer (checked above): rows p + (k − 1)·d
        // .. + m of `lhs` and rows p..p + m of `dst`, each `c` wide with row stride `c`; `w`
        // rows k·c..(k + 1)·c of its 3c; `dst` does not alias `lhs` or `w`.
        unsafe {
            seaway_kernels::temporal_conv::kernel::gemm_acc(
                &mut dst[p * c..],
                [m, c, c],
                k > 0,
                lhs.as_ptr().add((p + k * d - d) * c),
                (1, c as isize),
                w.as_ptr().add(k * c * c),
                (1, c as isize),
            );
        }
    }
}

impl FrozenDenoiser {
    pub fn of(d: &Denoiser) -> FrozenDenoiser {
        let conv = |c: &crate::diffusion::Conv1d3| (to_vec(c.weight.val()), to_vec(c.bias.val()));
        FrozenDenoiser {
            c: d.emb2.weight.dims()[1],
            input: Dense::of(&d.input),
            emb1: Dense::of(&d.emb1),
            emb2: Dense::of(&d.emb2),
            place: match (&d.place1, &d.place2) {
                (Some(a), Some(b)) => Some((Dense::of(a), Dense::of(b))),
                _ => None,
            },
            blocks: d
                .blocks
                .iter()
                .map(|b| {
                    let (conv1, conv1_b) = conv(&b.conv1);
                    let (conv2, conv2_b) = conv(&b.conv2);
                    Block {
                        conv1,
                        conv1_b,
                        conv2,
                        conv2_b,
                        emb: Dense::of(&b.emb),
                        dilation: b.dilation,
                    }
                })
                .collect(),
            output: Dense::of(&d.output),
        }
    }

    /// The place embedding of each trajectory, `[b][C]` (empty for a model without place):
    /// fixed over the sampling steps, so computed once.
    pub fn place_embedding(&self, features: &[f32], b: usize) -> Vec<f32> {
        let Some((p1, p2)) = &self.place else {
            return Vec::new();
        };
        let f = features.len() / b.max(1);
        let mut out = vec![0.0; b * self.c];
        let mut mid = vec![0.0; self.c];
        for (x, y) in features.chunks_exact(f).zip(out.chunks_exact_mut(self.c)) {
            p1.row(x, &mut mid);
            mid.iter_mut().for_each(|v| *v = v.max(0.0));
            p2.row(&mid, y);
            y.iter_mut().for_each(|v| *v = v.max(0.0));
        }
        out
    }

    /// Predicted noise `[b][T][3]` for `x` `[b][T][3]` at step `t`, `place` from
    /// [`Self::place_embedding`].
    pub fn forward(&self, x: &[f32], b: usize, t: usize, place: &[f32]) -> Vec<f32> {
        let c = self.c;
        let len = x.len() / (3 * b.max(1));
        let mut e = vec![0.0; c];
        let mut mid = vec![0.0; c];
        self.emb1.row(&step_embedding(&[t]), &mut mid);
        mid.iter_mut().for_each(|v| *v = v.max(0.0));
        self.emb2.row(&mid, &mut e);
        e.iter_mut().for_each(|v| *v = v.max(0.0));
        let mut out = vec![0.0f32; x.len()];
        out.par_chunks_mut(TASK * len * 3)
            .zip(x.par_chunks(TASK * len * 3))
            .enumerate()
            .for_each(|(task, (out, x))| {
                let nb = x.len() / (len * 3);
                self.forward_task(x, out, nb, len, &e, place, task * TASK);
            });
        out
    }

    /// `nb` trajectories laid out with `p` (the largest dilation) zero rows before, between and
    /// after them, so the convolutions' shifted views read zeros beyond each trajectory's ends.
    #[allow(clippy::too_many_arguments)]
    fn forward_task(
        &self,
        x: &[f32],
        out: &mut [f32],
        nb: usize,
        len: usize,
        e_t: &[f32],
        place: &[f32],
        first: usize,
    ) {
        let c = self.c;
        let p = self.blocks.iter().map(|b| b.dilation).max().unwrap_or(1);
        let rows = nb * (len + p) + p;
        let row = |s: usize, k: usize| p + s * (len + p) + k;
        let mut h = vec![0.0f32; rows * c];
        let mut a = vec![0.0f32; rows * c];
        let mut y = vec![0.0f32; rows * c];
        for s in 0..nb {
            for k in 0..len {
                let i = s * len + k;
                let r = row(s, k);
                self.input
                    .row(&x[3 * i..3 * i + 3], &mut h[r * c..(r + 1) * c]);
            }
        }
        // Each trajectory's embedding: the step's, plus its place's.
        let mut e = vec![0.0f32; nb * c];
        for s in 0..nb {
            let es = &mut e[s * c..(s + 1) * c];
            es.copy_from_slice(e_t);
            if !place.is_empty() {
                for (v, p) in es
                    .iter_mut()
                    .zip(&place[(first + s) * c..(first + s + 1) * c])
                {
                    *v += p;
                }
            }
        }
        let mut eb = vec![0.0f32; c];
        for blk in &self.blocks {
            // a = relu(h); pad rows of h are zero, so are a's.
            for (av, hv) in a.iter_mut().zip(&h) {
                *av = hv.max(0.0);
            }
            conv3(&mut y, &a, &blk.conv1, rows, c, p, blk.dilation);
            for s in 0..nb {
                blk.emb.row(&e[s * c..(s + 1) * c], &mut eb);
                for k in 0..len {
                    let r = row(s, k);
                    for ((v, b1), ebv) in
                        y[r * c..(r + 1) * c].iter_mut().zip(&blk.conv1_b).zip(&eb)
                    {
                        *v = (*v + b1 + ebv).max(0.0);
                    }
                }
            }
            // The pad rows of y hold what the shifted views wrote there: zero them.
            for s in 0..=nb {
                let r = s * (len + p);
                y[r * c..(r + p) * c].fill(0.0);
            }
            conv3(&mut a, &y, &blk.conv2, rows, c, p, blk.dilation);
            for s in 0..nb {
                for k in 0..len {
                    let r = row(s, k);
                    for ((hv, av), b2) in h[r * c..(r + 1) * c]
                        .iter_mut()
                        .zip(&a[r * c..(r + 1) * c])
                        .zip(&blk.conv2_b)
                    {
                        *hv += av + b2;
                    }
                }
            }
        }
        let mut hr = vec![0.0f32; c];
        for s in 0..nb {
            for k in 0..len {
                let r = row(s, k);
                for (o, v) in hr.iter_mut().zip(&h[r * c..(r + 1) * c]) {
                    *o = v.max(0.0);
                }
                let i = s * len + k;
                self.output.row(&hr, &mut out[3 * i..3 * i + 3]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::{place_features, DmConfig};
    use burn::tensor::{Tensor, TensorData};
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_frozen_denoiser_matches_burns_forward() {
        for place in [true, false] {
            let cfg = DmConfig {
                len: 13,
                channels: 16,
                blocks: 4,
                condition_on_place: place,
                dilated: place,
                ..DmConfig::default()
            };
            let dev = seaway_kernels::device();
            dev.seed(5);
            let d = Denoiser::new(&cfg, &dev);
            let mut rng = rand::rngs::StdRng::seed_from_u64(2);
            // 11 trajectories: one task of 8 and a short one of 3.
            let b = 11;
            let x: Vec<f32> = (0..b * cfg.len * 3)
                .map(|_| rng.random_range(-1.5..1.5))
                .collect();
            let places: Vec<f32> = (0..2 * b).map(|_| rng.random_range(-1.0..1.0)).collect();
            let t = 137;
            let want = to_vec(d.forward(
                Tensor::<3>::from_data(TensorData::new(x.clone(), [b, cfg.len, 3]), &dev),
                &vec![t; b],
                &places,
            ));
            let f = FrozenDenoiser::of(&d);
            let pe = f.place_embedding(&place_features(&places), b);
            assert_eq!(pe.is_empty(), !place);
            let got = f.forward(&x, b, t, &pe);
            let worst = want
                .iter()
                .zip(&got)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            let scale = want.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
            assert!(scale > 0.05, "a forward with signal ({scale})");
            assert!(
                worst < 1e-4 * scale.max(1.0),
                "place {place}: max diff {worst}"
            );
        }
    }
}
