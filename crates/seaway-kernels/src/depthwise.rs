//! The depthwise 3×3 convolution (stride 2, padding 1, channels-last) of the paper's image
//! branch as one burn operation with its own backward, on burn's backend-extension API.
//!
//! Why: built from burn tensor operations (nine shifted views of the input's stride-2 phases,
//! each scaled per channel and summed) the layer allocated a full activation per tap in the
//! forward and again in the backward, and the two depthwise layers took about half of a
//! critic's forward+backward (`examples/update_parts.rs`). Here the forward, the input gradient
//! and the weight gradient are each one pass over the data, parallel over the batch.
//!
//! On the CPU (`flex`) backend the kernels below run; with the `cuda` feature [`depthwise3x3s2`]
//! keeps the composition of tensor operations (the GPU has its own convolution kernels).

use burn::tensor::Tensor;

/// `y[b, i, j, c] = bias[c] + Σ_{dy, dx} w[3·dy + dx, c] · x[b, 2i + dy − 1, 2j + dx − 1, c]`
/// on channels-last `x: [B, H, W, C]` (H, W even; zero padding), `w: [9, C]`, `bias: [C]`;
/// the output is `[B, H/2, W/2, C]`.
pub fn depthwise3x3s2(x: Tensor<4>, w: Tensor<2>, bias: Tensor<1>) -> Tensor<4> {
    #[cfg(not(feature = "cuda"))]
    {
        use burn::backend::Dispatch;
        use ext::DepthwiseOps;
        Tensor::from_dispatch(<Dispatch as DepthwiseOps>::depthwise3x3s2(
            x.into_dispatch(),
            w.into_dispatch(),
            bias.into_dispatch(),
        ))
    }
    #[cfg(feature = "cuda")]
    {
        composed(x, w, bias)
    }
}

/// The same convolution from burn tensor operations (nine shifted views of the four stride-2
/// phases): the reference the kernels are tested against, and the GPU path.
pub fn composed(x: Tensor<4>, wv: Tensor<2>, bias: Tensor<1>) -> Tensor<4> {
    let [b, h, w, c] = x.dims();
    let (h2, w2) = (h / 2, w / 2);
    let xs: Tensor<6> = x.reshape([b, h2, 2, w2, 2, c]);
    // phase(py, px)[i, j] = x[2i + py, 2j + px]
    let phase = |py: usize, px: usize| -> Tensor<4> {
        xs.clone()
            .slice([0..b, 0..h2, py..py + 1, 0..w2, px..px + 1, 0..c])
            .reshape([b, h2, w2, c])
    };
    let dev = wv.device();
    // Shift down one row (or right one column), filling with the zero padding.
    let down = |t: Tensor<4>| {
        let z = Tensor::zeros([b, 1, w2, c], &dev);
        Tensor::cat(vec![z, t.slice([0..b, 0..h2 - 1, 0..w2, 0..c])], 1)
    };
    let right = |t: Tensor<4>| {
        let z = Tensor::zeros([b, h2, 1, c], &dev);
        Tensor::cat(vec![z, t.slice([0..b, 0..h2, 0..w2 - 1, 0..c])], 2)
    };
    let (p00, p01, p10, p11) = (phase(0, 0), phase(0, 1), phase(1, 0), phase(1, 1));
    // Tap (dy, dx) reads x[2i + dy − 1, 2j + dx − 1].
    let taps = [
        (0, down(right(p11.clone()))),
        (1, down(p10.clone())),
        (2, down(p11.clone())),
        (3, right(p01.clone())),
        (4, p00),
        (5, p01),
        (6, right(p11.clone())),
        (7, p10),
        (8, p11),
    ];
    let mut out: Option<Tensor<4>> = None;
    for (k, t) in taps {
        let wk: Tensor<4> = wv.clone().slice([k..k + 1, 0..c]).reshape([1, 1, 1, c]);
        let term = t * wk;
        out = Some(match out {
            Some(o) => o + term,
            None => term,
        });
    }
    out.expect("nine taps") + bias.reshape([1, 1, 1, c])
}

/// The kernels on plain slices, channels-last. `x: [b, h, w, c]`, `g` and `y`: `[b, h/2, w/2, c]`.
///
/// Each batch element's input is first split into its four stride-2 phases
/// (`phase(py, px)[i, j] = x[2i + py, 2j + px]`, each `[h/2, w/2, c]`): tap `(dy, dx)` of output
/// row `i` then reads one whole row of one phase, shifted by at most one pixel, so every tap
/// is one contiguous multiply-add over `w/2 · c` values (with the weights repeated along the
/// row) instead of nine short loops over `c` per output pixel — which, with the first layer's
/// three channels, left the vector units idle.
pub mod kernel {
    use crate::simd::{mul_add, wide};
    use rayon::prelude::*;

    /// Where tap `d` (0, 1, 2) of output row (or column) `i` reads, in phase coordinates: the
    /// phase (0 even, 1 odd) and the offset from `i` (−1 only for `d = 0`: input `2i − 1`).
    const TAP: [(usize, bool); 3] = [(1, true), (0, false), (1, false)];

    /// The row of phase `(py, px)` that tap `dy` of output row `i` reads, if inside the image.
    #[inline(always)]
    fn phase_row(i: usize, dy: usize) -> Option<usize> {
        let (_, back) = TAP[dy];
        if back {
            i.checked_sub(1)
        } else {
            Some(i)
        }
    }

    /// The four phases of one batch element `xb: [h, w, c]` into `ph` (`4 · h/2 · w/2 · c`).
    /// Pixel by pixel in plain loops, unrolled for the network's channel counts:
    /// `copy_from_slice` of `c` values became a call to `memcpy` per pixel, which took more
    /// time than the convolution with three channels.
    pub(crate) fn split(xb: &[f32], [h, w, c]: [usize; 3], ph: &mut [f32]) {
        match c {
            3 => split_with::<3>(xb, [h, w, c], ph),
            16 => split_with::<16>(xb, [h, w, c], ph),
            _ => split_with::<0>(xb, [h, w, c], ph),
        }
    }

    /// [`split`] with the channel count `C` known at compile time (0: `c`, at run time), so
    /// that the copy of each pixel's channels unrolls.
    fn split_with<const C: usize>(xb: &[f32], [h, w, c]: [usize; 3], ph: &mut [f32]) {
        let c = if C == 0 { c } else { C };
        let (l, plane) = ((w / 2) * c, (h / 2) * (w / 2) * c);
        for (r, row) in xb.chunks_exact(w * c).enumerate() {
            let at = 2 * (r % 2) * plane + (r / 2) * l;
            let (even, odd) = ph.split_at_mut(at + plane);
            let (even, odd) = (&mut even[at..at + l], &mut odd[..l]);
            for ((pair, e), o) in row
                .chunks_exact(2 * c)
                .zip(even.chunks_exact_mut(c))
                .zip(odd.chunks_exact_mut(c))
            {
                if C == 0 {
                    e.copy_from_slice(&pair[..c]);
                    o.copy_from_slice(&pair[c..]);
                } else {
                    e.copy_from_slice(&pair[..C]);
                    o.copy_from_slice(&pair[C..]);
                }
            }
        }
    }

    /// The inverse of [`split`]: the input's layout from its phases.
    pub(crate) fn merge(ph: &[f32], [h, w, c]: [usize; 3], xb: &mut [f32]) {
        let (l, plane) = ((w / 2) * c, (h / 2) * (w / 2) * c);
        for (r, row) in xb.chunks_exact_mut(w * c).enumerate() {
            let at = 2 * (r % 2) * plane + (r / 2) * l;
            let (even, odd) = (&ph[at..at + l], &ph[at + plane..at + plane + l]);
            for ((pair, e), o) in row
                .chunks_exact_mut(2 * c)
                .zip(even.chunks_exact(c))
                .zip(odd.chunks_exact(c))
            {
                pair[..c].copy_from_slice(e);
                pair[c..].copy_from_slice(o);
            }
        }
    }

    /// Per-channel values repeated along an output row: `[k][j · c + ch] = v[k · c + ch]`.
    pub(crate) fn along_row(v: &[f32], c: usize, w2: usize) -> Vec<f32> {
        v.chunks_exact(c)
            .flat_map(|k| std::iter::repeat_n(k, w2).flatten().copied())
            .collect()
    }

    /// For every tap `k = 3 dy + dx` that output row `i` has inside the image: `k`, the start
    /// of the phase row it reads in a batch element's phases, and the shift `off` (`c` when the
    /// tap reads one pixel to the left: output `j` takes input `j − 1`, so the row's first
    /// `c` values are padding).
    #[inline(always)]
    fn taps(i: usize, [h, w, c]: [usize; 3]) -> impl Iterator<Item = (usize, usize, usize)> {
        let (w2, plane) = (w / 2, (h / 2) * (w / 2) * c);
        (0..9).filter_map(move |k| {
            let (dy, dx) = (k / 3, k % 3);
            let r = phase_row(i, dy)?;
            let (py, (px, left)) = (TAP[dy].0, TAP[dx]);
            let start = (2 * py + px) * plane + r * w2 * c;
            Some((k, start, if left { c } else { 0 }))
        })
    }

    wide! {
        /// One batch element's output `yb` from its phases.
        pub(crate) fn forward_one(ph: &[f32], hwc: [usize; 3], wrow: &[f32], brow: &[f32], yb: &mut [f32]) {
            let l = (hwc[1] / 2) * hwc[2];
            for (i, out) in yb.chunks_exact_mut(l).enumerate() {
                out.copy_from_slice(brow);
                for (k, start, off) in taps(i, hwc) {
                    let (inp, wr) = (&ph[start..start + l], &wrow[k * l..(k + 1) * l]);
                    mul_add(&mut out[off..], &wr[off..], &inp[..l - off]);
                }
            }
        }
    }

    wide! {
        /// One batch element's input gradient, in phase layout, from its output gradient.
        pub(crate) fn input_grad_one(gb: &[f32], hwc: [usize; 3], wrow: &[f32], gph: &mut [f32]) {
            let l = (hwc[1] / 2) * hwc[2];
            gph.fill(0.0);
            for (i, go) in gb.chunks_exact(l).enumerate() {
                for (k, start, off) in taps(i, hwc) {
                    let wr = &wrow[k * l..(k + 1) * l];
                    mul_add(&mut gph[start..start + l - off], &go[off..], &wr[off..]);
                }
            }
        }
    }

    wide! {
        /// One batch element's weight and bias gradients, still spread along the row:
        /// `acc[k][j · c + ch]` for taps `k` 0–8 and the bias (`k` = 9).
        pub(crate) fn weight_grad_one(ph: &[f32], gb: &[f32], hwc: [usize; 3], acc: &mut [f32]) {
            let l = (hwc[1] / 2) * hwc[2];
            for (i, go) in gb.chunks_exact(l).enumerate() {
                for (k, start, off) in taps(i, hwc) {
                    let inp = &ph[start..start + l];
                    mul_add(&mut acc[k * l + off..(k + 1) * l], &go[off..], &inp[..l - off]);
                }
                for (a, &g) in acc[9 * l..].iter_mut().zip(go) {
                    *a += g;
                }
            }
        }
    }

    pub fn forward(x: &[f32], [b, h, w, c]: [usize; 4], wt: &[f32], bias: &[f32]) -> Vec<f32> {
        let (h2, w2) = (h / 2, w / 2);
        let mut y = vec![0.0f32; b * h2 * w2 * c];
        if y.is_empty() {
            return y;
        }
        let (wrow, brow) = (along_row(wt, c, w2), along_row(bias, c, w2));
        y.par_chunks_mut(h2 * w2 * c)
            .zip(x.par_chunks(h * w * c))
            .for_each_init(
                || vec![0.0f32; h * w * c],
                |ph, (yb, xb)| {
                    split(xb, [h, w, c], ph);
                    forward_one(ph, [h, w, c], &wrow, &brow, yb);
                },
            );
        y
    }

    /// The gradient of the input: each output's gradient scattered back to the nine inputs it
    /// read, per batch element (so no two threads write the same place).
    pub fn input_grad(g: &[f32], [b, h, w, c]: [usize; 4], wt: &[f32]) -> Vec<f32> {
        let (h2, w2) = (h / 2, w / 2);
        let mut gx = vec![0.0f32; b * h * w * c];
        if gx.is_empty() {
            return gx;
        }
        let wrow = along_row(wt, c, w2);
        gx.par_chunks_mut(h * w * c)
            .zip(g.par_chunks(h2 * w2 * c))
            .for_each_init(
                || vec![0.0f32; h * w * c],
                |gph, (gxb, gb)| {
                    input_grad_one(gb, [h, w, c], &wrow, gph);
                    merge(gph, [h, w, c], gxb);
                },
            );
        gx
    }

    /// The gradients of the weights (`[9, c]`) and of the bias (`[c]`), as one `[10, c]` block:
    /// per-batch-element partial sums reduced in a fixed order, so the result does not depend
    /// on the thread count.
    pub fn weight_grad(x: &[f32], g: &[f32], [b, h, w, c]: [usize; 4]) -> Vec<f32> {
        let (h2, w2) = (h / 2, w / 2);
        if b == 0 || h2 * w2 * c == 0 {
            return vec![0.0; 10 * c];
        }
        let l = w2 * c;
        let partial: Vec<Vec<f32>> = x
            .par_chunks(h * w * c)
            .zip(g.par_chunks(h2 * w2 * c))
            .map_init(
                || vec![0.0f32; h * w * c],
                |ph, (xb, gb)| {
                    split(xb, [h, w, c], ph);
                    let mut acc = vec![0.0f32; 10 * l];
                    weight_grad_one(ph, gb, [h, w, c], &mut acc);
                    row_sums(&acc, c)
                },
            )
            .collect();
        crate::sum_in_order(&partial, 10 * c)
    }

    /// The inverse of [`along_row`] for gradients: each row of `acc` (`[k][j · c + ch]`, as
    /// [`weight_grad_one`] spreads them) summed along, in order: `[k][ch]`.
    pub(crate) fn row_sums(acc: &[f32], c: usize) -> Vec<f32> {
        let l = (acc.len() / 10).max(1);
        let mut out = vec![0.0f32; 10 * c];
        for (o, a) in out.chunks_exact_mut(c).zip(acc.chunks_exact(l)) {
            for px in a.chunks_exact(c) {
                for (v, &p) in o.iter_mut().zip(px) {
                    *v += p;
                }
            }
        }
        out
    }
}

/// A flex tensor's values as f32 (copied only when it is not contiguous).
#[cfg(not(feature = "cuda"))]
pub(crate) fn f32s(t: &burn_flex::FlexTensor) -> std::borrow::Cow<'_, [f32]> {
    assert_eq!(
        t.dtype(),
        burn::tensor::DType::F32,
        "the kernels run in f32"
    );
    match t.as_slice::<f32>() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(
            t.to_contiguous()
                .as_slice::<f32>()
                .expect("contiguous")
                .to_vec(),
        ),
    }
}

/// Registers rows `rows` of a backward's packed `[R, cols]` gradient block (the weights' and
/// the bias's gradients computed in one pass), reshaped to `shape`, as the gradient of `node`,
/// if that input is tracked.
#[cfg(not(feature = "cuda"))]
pub(crate) fn register_rows<B: burn::backend::Backend>(
    grads: &mut burn::backend::autodiff::grads::Gradients,
    node: Option<burn::backend::autodiff::NodeId>,
    block: &burn::backend::tensor::FloatTensor<B>,
    rows: std::ops::Range<usize>,
    shape: &[usize],
) {
    use burn::backend::TensorMetadata;
    if let Some(id) = node {
        let cols = block.shape()[1];
        let g = B::float_slice(block.clone(), &[rows.into(), (0..cols).into()]);
        grads.register::<B>(id, B::float_reshape(g, shape.to_vec().into()));
    }
}

/// A flex tensor of `shape` holding `v`.
#[cfg(not(feature = "cuda"))]
pub(crate) fn flex(v: Vec<f32>, shape: Vec<usize>) -> burn_flex::FlexTensor {
    burn_flex::FlexTensor::from_data(burn::tensor::TensorData::new(v, shape))
}

#[cfg(not(feature = "cuda"))]
mod ext {
    use super::{f32s, flex, kernel, register_rows};
    use burn::backend::autodiff::checkpoint::base::Checkpointer;
    use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
    use burn::backend::autodiff::grads::Gradients;
    use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
    use burn::backend::tensor::FloatTensor;
    use burn::backend::{backend_extension, Autodiff, Backend, Flex, TensorMetadata};
    use burn_flex::FlexTensor;

    /// The convolution and the two halves of its backward.
    #[backend_extension(Flex, Autodiff)]
    pub trait DepthwiseOps: Backend {
        fn depthwise3x3s2(
            x: FloatTensor<Self>,
            w: FloatTensor<Self>,
            bias: FloatTensor<Self>,
        ) -> FloatTensor<Self>;
        /// The input's gradient, `[B, H, W, C]` from the output's `[B, H/2, W/2, C]`.
        fn depthwise3x3s2_input_grad(
            grad: FloatTensor<Self>,
            w: FloatTensor<Self>,
            x_shape: [usize; 4],
        ) -> FloatTensor<Self>;
        /// The weights' (rows 0–8) and the bias's (row 9) gradients, `[10, C]`.
        fn depthwise3x3s2_weight_grad(
            x: FloatTensor<Self>,
            grad: FloatTensor<Self>,
        ) -> FloatTensor<Self>;
    }

    fn dims4(t: &FlexTensor) -> [usize; 4] {
        let s = t.shape();
        assert_eq!(s.num_dims(), 4, "depthwise input must be [B, H, W, C]");
        [s[0], s[1], s[2], s[3]]
    }

    impl DepthwiseOps for Flex {
        fn depthwise3x3s2(x: FlexTensor, w: FlexTensor, bias: FlexTensor) -> FlexTensor {
            let d = dims4(&x);
            let y = kernel::forward(&f32s(&x), d, &f32s(&w), &f32s(&bias));
            flex(y, vec![d[0], d[1] / 2, d[2] / 2, d[3]])
        }
        fn depthwise3x3s2_input_grad(grad: FlexTensor, w: FlexTensor, d: [usize; 4]) -> FlexTensor {
            flex(kernel::input_grad(&f32s(&grad), d, &f32s(&w)), d.to_vec())
        }
        fn depthwise3x3s2_weight_grad(x: FlexTensor, grad: FlexTensor) -> FlexTensor {
            let d = dims4(&x);
            flex(
                kernel::weight_grad(&f32s(&x), &f32s(&grad), d),
                vec![10, d[3]],
            )
        }
    }

    #[derive(Debug)]
    struct DepthwiseBackward;

    impl<B: Backend + DepthwiseOps> Backward<B, 3> for DepthwiseBackward {
        /// The input and the weights, kept for the gradients.
        type State = (FloatTensor<B>, FloatTensor<B>);

        fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
            let [node_x, node_w, node_b] = ops.parents;
            let grad = grads.consume::<B>(&ops.node);
            let (x, w) = ops.state;
            let s = x.shape();
            let c = s[3];
            if node_w.is_some() || node_b.is_some() {
                let gwb = B::depthwise3x3s2_weight_grad(x.clone(), grad.clone());
                register_rows::<B>(grads, node_w.map(|n| n.id), &gwb, 0..9, &[9, c]);
                register_rows::<B>(grads, node_b.map(|n| n.id), &gwb, 9..10, &[c]);
            }
            if let Some(n) = node_x {
                grads.register::<B>(
                    n.id,
                    B::depthwise3x3s2_input_grad(grad, w, [s[0], s[1], s[2], s[3]]),
                );
            }
        }
    }

    impl<B: Backend + DepthwiseOps, C: CheckpointStrategy> DepthwiseOps for Autodiff<B, C> {
        fn depthwise3x3s2(
            x: FloatTensor<Self>,
            w: FloatTensor<Self>,
            bias: FloatTensor<Self>,
        ) -> FloatTensor<Self> {
            let nodes = [x.node(), w.node(), bias.node()];
            let (xp, wp, bp) = (
                x.into_primitive(),
                w.into_primitive(),
                bias.into_primitive(),
            );
            match DepthwiseBackward
                .prepare::<C>(nodes)
                .compute_bound()
                .stateful()
            {
                OpsKind::Tracked(prep) => {
                    let y = B::depthwise3x3s2(xp.clone(), wp.clone(), bp);
                    prep.finish((xp, wp), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(B::depthwise3x3s2(xp, wp, bp)),
            }
        }
        fn depthwise3x3s2_input_grad(
            _grad: FloatTensor<Self>,
            _w: FloatTensor<Self>,
            _x_shape: [usize; 4],
        ) -> FloatTensor<Self> {
            unreachable!("the backward calls the inner backend's kernels")
        }
        fn depthwise3x3s2_weight_grad(
            _x: FloatTensor<Self>,
            _grad: FloatTensor<Self>,
        ) -> FloatTensor<Self> {
            unreachable!("the backward calls the inner backend's kernels")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{assert_close, values};
    use burn::tensor::TensorData;

    /// The kernels' forward and all three gradients agree with burn's autodiff through the
    /// composed tensor operations, on a batch of non-square images, for the network's channel
    /// counts (3 and 16, which have their own phase split) and an odd one.
    #[test]
    fn kernels_match_autodiff_of_the_composed_layer() {
        let dev = crate::device().autodiff();
        for c in [3usize, 5, 16] {
            let dims = [3usize, 8, 6, c];
            let n: usize = dims.iter().product();
            let (xv, wv, bv) = (values(n, 1), values(9 * c, 2), values(c, 3));
            let r = values(3 * 4 * 3 * c, 4);
            let run = |f: fn(Tensor<4>, Tensor<2>, Tensor<1>) -> Tensor<4>| {
                let x =
                    Tensor::<4>::from_data(TensorData::new(xv.clone(), dims), &dev).require_grad();
                let w = Tensor::<2>::from_data(TensorData::new(wv.clone(), [9, c]), &dev)
                    .require_grad();
                let b =
                    Tensor::<1>::from_data(TensorData::new(bv.clone(), [c]), &dev).require_grad();
                let rt = Tensor::<4>::from_data(TensorData::new(r.clone(), [3, 4, 3, c]), &dev);
                let y = f(x.clone(), w.clone(), b.clone());
                let yv = crate::tensor::to_vec(y.clone());
                let grads = (y * rt).sum().backward();
                (
                    yv,
                    crate::tensor::to_vec(x.grad(&grads).expect("x grad")),
                    crate::tensor::to_vec(w.grad(&grads).expect("w grad")),
                    crate::tensor::to_vec(b.grad(&grads).expect("b grad")),
                )
            };
            let fast = run(depthwise3x3s2);
            let slow = run(composed);
            assert_close(
                &format!("depthwise, {c} channels"),
                &[
                    ("output", &fast.0, &slow.0),
                    ("input grad", &fast.1, &slow.1),
                    ("weight grad", &fast.2, &slow.2),
                    ("bias grad", &fast.3, &slow.3),
                ],
                1e-4,
            );
        }
    }
}
