//! The image branch's pointwise (1×1) convolution with its bias and ReLU as one burn operation
//! with its own backward, on burn's backend-extension API (as [`crate::depthwise`]).
//!
//! Why: as a burn matrix product, a bias add and a ReLU, each of the three operations wrote
//! and re-read the first pointwise layer's output (3 → 16 channels on 32×32 maps, the branch's
//! largest activation), forward and backward. Here the forward is one pass over the rows (bias,
//! products and ReLU in registers) and the backward one more (the ReLU's mask, the input's, the
//! weights' and the bias's gradients together), in fixed chunks of rows whose partial sums are
//! added in order.
//!
//! The image branch's dense 8192 → 64 layer with its ReLU runs here too (a 1×1 convolution of
//! one pixel with 8,192 channels), with its own split of the work (`kernel::backward_wide`).
//!
//! With the `cuda` feature [`pointwise_relu`] is the composition of tensor operations.

use burn::tensor::Tensor;

/// `y = relu(x · w + bias)` on `x: [N, C]`, `w: [C, O]`, `bias: [O]`: `[N, O]`.
pub fn pointwise_relu(x: Tensor<2>, w: Tensor<2>, bias: Tensor<1>) -> Tensor<2> {
    #[cfg(not(feature = "cuda"))]
    {
        use burn::backend::Dispatch;
        use ext::PointwiseOps;
        Tensor::from_dispatch(<Dispatch as PointwiseOps>::pointwise_relu(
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

/// The same from burn tensor operations: the tested reference and the GPU path.
pub fn composed(x: Tensor<2>, w: Tensor<2>, bias: Tensor<1>) -> Tensor<2> {
    burn::tensor::activation::relu(x.matmul(w) + bias.unsqueeze_dim(0))
}

/// The kernels on row-major slices.
pub mod kernel {
    use crate::temporal_conv::kernel::gemm_acc;
    use rayon::prelude::*;

    /// Rows per task: a fixed split, so the gradients' sums do not depend on the thread count.
    const ROWS: usize = 1024;

    /// One task's rows of the forward: the product by one matrix multiplication, then the
    /// bias and the ReLU in one pass.
    pub(crate) fn forward_rows(xc: &[f32], c: usize, w: &[f32], bias: &[f32], yc: &mut [f32]) {
        if fixed::forward(xc, c, w, bias, yc) {
            return;
        }
        let o = bias.len();
        let r = xc.len() / c;
        // SAFETY: x is [r, c] and w is [c, o], both row-major, and yc ([r, o]) is neither.
        unsafe {
            gemm_acc(
                yc,
                [r, o, c],
                false,
                xc.as_ptr(),
                (1, c as isize),
                w.as_ptr(),
                (1, o as isize),
            );
        }
        for yr in yc.chunks_exact_mut(o) {
            for (a, &b) in yr.iter_mut().zip(bias) {
                *a = (*a + b).max(0.0);
            }
        }
    }

    /// The paper network's two pointwise layers (3 → 16 and 16 → 32 channels) with their
    /// sizes known at compile time: per row, the outputs (or the gradients) held in registers
    /// across the products, bias, ReLU and mask in the same pass. `gemm` packs its operands
    /// for every call, which on these narrow matrices (three columns, or sixteen) cost more
    /// than the arithmetic. Multiplies and adds stay separate, and the one sum across lanes
    /// (the 3-channel input gradient) runs in a fixed order of eight lanes, so SSE2 and AVX2
    /// give the same bits.
    mod fixed {
        use crate::simd::wide;

        /// Rows of a row-major `[C, O]` slice as arrays.
        #[inline(always)]
        fn rows<const C: usize, const O: usize>(w: &[f32]) -> [[f32; O]; C] {
            std::array::from_fn(|c| std::array::from_fn(|o| w[c * O + o]))
        }

        #[inline(always)]
        fn fwd<const C: usize, const O: usize>(x: &[f32], w: &[f32], bias: &[f32], y: &mut [f32]) {
            let wr = rows::<C, O>(w);
            let b: [f32; O] = std::array::from_fn(|o| bias[o]);
            for (xp, yp) in x.chunks_exact(C).zip(y.chunks_exact_mut(O)) {
                let mut acc = b;
                for c in 0..C {
                    let v = xp[c];
                    for o in 0..O {
                        acc[o] += v * wr[c][o];
                    }
                }
                for o in 0..O {
                    yp[o] = acc[o].max(0.0);
                }
            }
        }

        /// The input gradient into `gx`; the weights' and bias's gradients (summed over
        /// these rows first) added into `acc` (`[C + 1, O]`).
        #[inline(always)]
        fn bwd<const C: usize, const O: usize>(
            x: &[f32],
            w: &[f32],
            y: &[f32],
            g: &[f32],
            gx: &mut [f32],
            acc: &mut [f32],
        ) {
            let wr = rows::<C, O>(w);
            let wt: [[f32; C]; O] = std::array::from_fn(|o| std::array::from_fn(|c| wr[c][o]));
            let mut aw = [[0.0f32; O]; C];
            let mut ab = [0.0f32; O];
            for (((xp, yp), gp), gxp) in x
                .chunks_exact(C)
                .zip(y.chunks_exact(O))
                .zip(g.chunks_exact(O))
                .zip(gx.chunks_exact_mut(C))
            {
                let mut gz = [0.0f32; O];
                for o in 0..O {
                    gz[o] = if yp[o] > 0.0 { gp[o] } else { 0.0 };
                    ab[o] += gz[o];
                }
                for c in 0..C {
                    let v = xp[c];
                    for o in 0..O {
                        aw[c][o] += v * gz[o];
                    }
                }
                if C.is_multiple_of(8) {
                    // Along the channels, a whole vector at a time.
                    let mut s = [0.0f32; C];
                    for o in 0..O {
                        let z = gz[o];
                        for c in 0..C {
                            s[c] += z * wt[o][c];
                        }
                    }
                    gxp.copy_from_slice(&s);
                } else {
                    // Three channels: a dot product each, in eight lanes, then across them
                    // (the order of [`bwd_3_16_avx2`]'s horizontal adds).
                    for c in 0..C {
                        let mut l: [f32; 8] = std::array::from_fn(|j| gz[j] * wr[c][j]);
                        for k in 1..O / 8 {
                            for j in 0..8 {
                                l[j] += gz[8 * k + j] * wr[c][8 * k + j];
                            }
                        }
                        gxp[c] = ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
                    }
                }
            }
            for (a, v) in acc.iter_mut().zip(aw.iter().flatten().chain(&ab)) {
                *a += v;
            }
        }

        wide! {
            fn fwd_3_16(x: &[f32], w: &[f32], b: &[f32], y: &mut [f32]) {
                fwd::<3, 16>(x, w, b, y)
            }
        }
        wide! {
            fn fwd_16_32(x: &[f32], w: &[f32], b: &[f32], y: &mut [f32]) {
                fwd::<16, 32>(x, w, b, y)
            }
        }
        /// [`bwd`] for 3 → 16, with AVX2 where the CPU has it.
        fn bwd_3_16(x: &[f32], w: &[f32], y: &[f32], g: &[f32], gx: &mut [f32], acc: &mut [f32]) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2.
                return unsafe { bwd_3_16_avx2(x, w, y, g, gx, acc) };
            }
            bwd::<3, 16>(x, w, y, g, gx, acc)
        }

        /// The 3 → 16 backward in AVX2 registers: the generic loop's three dot products per
        /// row left the compiler scalar sums and spilled accumulators, the most expensive
        /// kernel of a training run. The same multiplies and adds in the same order as
        /// [`bwd`] (the sums across lanes by pairs, as `hadd` takes them).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn bwd_3_16_avx2(
            x: &[f32],
            w: &[f32],
            y: &[f32],
            g: &[f32],
            gx: &mut [f32],
            acc: &mut [f32],
        ) {
            use std::arch::x86_64::*;
            let n = x.len() / 3;
            assert!(
                w.len() >= 48 && y.len() >= 16 * n && g.len() >= 16 * n && gx.len() >= 3 * n,
                "pointwise 3 → 16 backward: operand sizes"
            );
            assert!(
                acc.len() >= 64,
                "pointwise 3 → 16 backward: accumulator size"
            );
            // SAFETY (every load and store below): the sizes were checked above; unaligned
            // loads and stores throughout.
            unsafe {
                let ld = |p: *const f32| _mm256_loadu_ps(p);
                let wp = w.as_ptr();
                let wv: [__m256; 6] = std::array::from_fn(|k| ld(wp.add(8 * k)));
                let zero = _mm256_setzero_ps();
                let mut aw = [zero; 6];
                let mut ab = [zero; 2];
                let mut out = [0.0f32; 4];
                for p in 0..n {
                    let (yp, gp) = (y.as_ptr().add(16 * p), g.as_ptr().add(16 * p));
                    let mask = |k: usize| {
                        let keep = _mm256_cmp_ps::<_CMP_GT_OQ>(ld(yp.add(8 * k)), zero);
                        _mm256_and_ps(keep, ld(gp.add(8 * k)))
                    };
                    let gz = [mask(0), mask(1)];
                    ab[0] = _mm256_add_ps(ab[0], gz[0]);
                    ab[1] = _mm256_add_ps(ab[1], gz[1]);
                    let mut s = [zero; 3];
                    for c in 0..3 {
                        let xv = _mm256_set1_ps(*x.get_unchecked(3 * p + c));
                        aw[2 * c] = _mm256_add_ps(aw[2 * c], _mm256_mul_ps(xv, gz[0]));
                        aw[2 * c + 1] = _mm256_add_ps(aw[2 * c + 1], _mm256_mul_ps(xv, gz[1]));
                        s[c] = _mm256_add_ps(
                            _mm256_mul_ps(gz[0], wv[2 * c]),
                            _mm256_mul_ps(gz[1], wv[2 * c + 1]),
                        );
                    }
                    // Lane pairs, then pairs of pairs, within each half; then the halves.
                    let h01 = _mm256_hadd_ps(s[0], s[1]);
                    let h22 = _mm256_hadd_ps(s[2], s[2]);
                    let h = _mm256_hadd_ps(h01, h22);
                    let r = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps::<1>(h));
                    _mm_storeu_ps(out.as_mut_ptr(), r);
                    gx.get_unchecked_mut(3 * p..3 * p + 3)
                        .copy_from_slice(&out[..3]);
                }
                let mut sums = [0.0f32; 64];
                for (k, v) in aw.iter().chain(&ab).enumerate() {
                    _mm256_storeu_ps(sums.as_mut_ptr().add(8 * k), *v);
                }
                for (a, v) in acc.iter_mut().zip(sums) {
                    *a += v;
                }
            }
        }
        wide! {
            fn bwd_16_32(x: &[f32], w: &[f32], y: &[f32], g: &[f32], gx: &mut [f32], acc: &mut [f32]) {
                bwd::<16, 32>(x, w, y, g, gx, acc)
            }
        }

        /// [`super::forward_rows`] for the two shapes; false (nothing done) for any other.
        pub(super) fn forward(x: &[f32], c: usize, w: &[f32], b: &[f32], y: &mut [f32]) -> bool {
            match (c, b.len()) {
                (3, 16) => fwd_3_16(x, w, b, y),
                (16, 32) => fwd_16_32(x, w, b, y),
                _ => return false,
            }
            true
        }

        /// [`super::backward_rows`] for the two shapes; false for any other.
        pub(super) fn backward(
            x: &[f32],
            c: usize,
            w: &[f32],
            y: &[f32],
            g: &[f32],
            gx: &mut [f32],
            acc: &mut [f32],
        ) -> bool {
            match (c, w.len() / c.max(1)) {
                (3, 16) => bwd_3_16(x, w, y, g, gx, acc),
                (16, 32) => bwd_16_32(x, w, y, g, gx, acc),
                _ => return false,
            }
            true
        }

        #[cfg(test)]
        mod tests {
            /// The AVX2 kernel gives the generic loop's bits (where the CPU has AVX2).
            #[test]
            fn the_avx2_backward_gives_the_generic_bits() {
                let n = 300;
                let v = |k: usize, s: usize| crate::testing::values(k, s);
                let (x, w, y, g) = (v(3 * n, 1), v(48, 2), v(16 * n, 3), v(16 * n, 4));
                assert!(y.iter().any(|&t| t <= 0.0) && y.iter().any(|&t| t > 0.0));
                let run = |f: &dyn Fn(&mut [f32], &mut [f32])| {
                    let (mut gx, mut acc) = (vec![0.0; 3 * n], vec![0.5; 64]);
                    f(&mut gx, &mut acc);
                    (gx, acc)
                };
                let generic = run(&|gx, acc| super::bwd::<3, 16>(&x, &w, &y, &g, gx, acc));
                let fast = run(&|gx, acc| super::bwd_3_16(&x, &w, &y, &g, gx, acc));
                let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&generic.0), bits(&fast.0), "input gradient");
                assert_eq!(bits(&generic.1), bits(&fast.1), "weight and bias gradients");
            }
        }
    }

    /// `y = relu(x · w + bias)`, `x: [n, c]`, `w: [c, o]`.
    pub fn forward(x: &[f32], c: usize, w: &[f32], bias: &[f32]) -> Vec<f32> {
        let o = bias.len();
        let n = x.len() / c.max(1);
        let mut y = vec![0.0f32; n * o];
        if y.is_empty() {
            return y;
        }
        let rows = if c >= WIDE { WIDE_ROWS } else { ROWS };
        y.par_chunks_mut(rows * o)
            .zip(x.par_chunks(rows * c))
            .for_each(|(yc, xc)| forward_rows(xc, c, w, bias, yc));
        y
    }

    /// Inputs this wide (the dense 8192 → 64 layer after the image branch's convolutions) are
    /// split finer: a minibatch of 256 rows would be one task of [`ROWS`], one core.
    const WIDE: usize = 1024;
    /// Rows per task of a wide layer's forward and input gradient.
    const WIDE_ROWS: usize = 64;
    /// Input columns per task of a wide layer's weight gradient.
    const WIDE_COLS: usize = 512;

    /// [`backward`] of a wide layer: the input gradient `gz · wᵀ` in tasks of rows, the weight
    /// gradient `xᵀ · gz` in tasks of input columns (each a whole sum over the rows, so nothing
    /// is reduced across tasks), the bias gradient in one pass.
    fn backward_wide(
        x: &[f32],
        [n, c, o]: [usize; 3],
        w: &[f32],
        y: &[f32],
        g: &[f32],
    ) -> (Vec<f32>, Vec<f32>) {
        let mut gz = Vec::new();
        relu_mask(y, g, &mut gz);
        let mut gx = vec![0.0f32; n * c];
        gx.par_chunks_mut(WIDE_ROWS * c)
            .zip(gz.par_chunks(WIDE_ROWS * o))
            .for_each(|(gxc, gzc)| input_grad(gzc, w, c, gxc));
        let mut gw = vec![0.0f32; (c + 1) * o];
        let (gwc, gb) = gw.split_at_mut(c * o);
        gwc.par_chunks_mut(WIDE_COLS * o)
            .enumerate()
            .for_each(|(t, dst)| weight_grad(x, c, t * WIDE_COLS, &gz, false, dst));
        bias_grad(&gz, gb);
        (gx, gw)
    }

    /// `gz = g` where `y > 0`, else 0: the gradient through the ReLU, from its output.
    fn relu_mask(y: &[f32], g: &[f32], gz: &mut Vec<f32>) {
        gz.clear();
        gz.extend(
            y.iter()
                .zip(g)
                .map(|(&yv, &gv)| if yv > 0.0 { gv } else { 0.0 }),
        );
    }

    /// `gx = gz · wᵀ` for `gz: [r, o]`, `w: [c, o]`: `gx: [r, c]`, overwritten.
    fn input_grad(gz: &[f32], w: &[f32], c: usize, gx: &mut [f32]) {
        let o = w.len() / c.max(1);
        let r = gz.len() / o.max(1);
        assert!(
            gx.len() >= r * c && w.len() == c * o,
            "pointwise input gradient sizes"
        );
        // SAFETY: gz is [r, o] and w is [c, o] (read as wᵀ, [o, c]), row-major, inside their
        // buffers (checked); gx ([r, c]) aliases neither.
        unsafe {
            gemm_acc(
                gx,
                [r, c, o],
                false,
                gz.as_ptr(),
                (1, o as isize),
                w.as_ptr(),
                (o as isize, 1),
            );
        }
    }

    /// `dst (+)= x[:, c0..c0 + m]ᵀ · gz` for `x: [r, c]`, `gz: [r, o]`, `dst: [m, o]`: the
    /// weight gradient of input columns `c0..c0 + m` (all of them from `c0 = 0`, `m = c`).
    fn weight_grad(x: &[f32], c: usize, c0: usize, gz: &[f32], accumulate: bool, dst: &mut [f32]) {
        let r = x.len() / c.max(1);
        let o = gz.len() / r.max(1);
        let m = dst.len() / o.max(1);
        assert!(
            c0 + m <= c && gz.len() == r * o,
            "pointwise weight gradient sizes"
        );
        // SAFETY: columns c0..c0 + m of x ([r, c], read as xᵀ) and gz ([r, o]) lie inside their
        // buffers (checked); dst ([m, o]) aliases neither.
        unsafe {
            gemm_acc(
                dst,
                [m, o, r],
                accumulate,
                x.as_ptr().add(c0),
                (c as isize, 1),
                gz.as_ptr(),
                (1, o as isize),
            );
        }
    }

    /// `gb += Σ_rows gz`, in row order.
    fn bias_grad(gz: &[f32], gb: &mut [f32]) {
        for zr in gz.chunks_exact(gb.len().max(1)) {
            for (a, &z) in gb.iter_mut().zip(zr) {
                *a += z;
            }
        }
    }

    /// One task's rows of the backward: their input gradient into `gxc` and their weight and
    /// bias gradients added into `acc` (`[c + 1, o]`). The ReLU's mask is applied once, into
    /// `gz` (a scratch buffer the caller keeps); the two products are then matrix
    /// multiplications (`gz · wᵀ` and `xᵀ · gz`). The input gradient overwrites `gxc`; the
    /// weight and bias gradients add to `acc`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn backward_rows(
        xc: &[f32],
        c: usize,
        w: &[f32],
        yc: &[f32],
        gc: &[f32],
        gz: &mut Vec<f32>,
        gxc: &mut [f32],
        acc: &mut [f32],
    ) {
        if fixed::backward(xc, c, w, yc, gc, gxc, acc) {
            return;
        }
        relu_mask(yc, gc, gz);
        input_grad(gz, w, c, gxc);
        let (aw, ab) = acc.split_at_mut(w.len());
        weight_grad(xc, c, 0, gz, true, aw);
        bias_grad(gz, ab);
    }

    /// From the input `x`, the output `y` (its positive entries are the ReLU's mask) and the
    /// output's gradient `g`: the input's gradient `[n, c]` and the weights' (rows `0..c`) and
    /// bias's (row `c`) gradients `[c + 1, o]`.
    pub fn backward(x: &[f32], c: usize, w: &[f32], y: &[f32], g: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let o = w.len() / c.max(1);
        let n = x.len() / c.max(1);
        if n == 0 || o == 0 {
            return (vec![0.0; n * c], vec![0.0; (c + 1) * o]);
        }
        if c >= WIDE {
            return backward_wide(x, [n, c, o], w, y, g);
        }
        let mut gx = vec![0.0f32; n * c];
        let partial: Vec<Vec<f32>> = gx
            .par_chunks_mut(ROWS * c)
            .zip(x.par_chunks(ROWS * c))
            .zip(y.par_chunks(ROWS * o).zip(g.par_chunks(ROWS * o)))
            .map(|((gxc, xc), (yc, gc))| {
                let mut acc = vec![0.0f32; (c + 1) * o];
                backward_rows(xc, c, w, yc, gc, &mut Vec::new(), gxc, &mut acc);
                acc
            })
            .collect();
        (gx, crate::sum_in_order(&partial, (c + 1) * o))
    }
}

#[cfg(not(feature = "cuda"))]
mod ext {
    use super::kernel;
    use crate::depthwise::{f32s, flex, register_rows};
    use burn::backend::autodiff::checkpoint::base::Checkpointer;
    use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
    use burn::backend::autodiff::grads::Gradients;
    use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
    use burn::backend::tensor::FloatTensor;
    use burn::backend::{backend_extension, Autodiff, Backend, Flex, TensorMetadata};
    use burn_flex::FlexTensor;

    /// The fused layer and its backward.
    #[backend_extension(Flex, Autodiff)]
    pub trait PointwiseOps: Backend {
        fn pointwise_relu(
            x: FloatTensor<Self>,
            w: FloatTensor<Self>,
            bias: FloatTensor<Self>,
        ) -> FloatTensor<Self>;
        /// The input's gradient `[N, C]` and the weights' (rows `0..C`) and bias's (row `C`)
        /// gradients, from the input, the output and the output's gradient.
        fn pointwise_relu_backward(
            x: FloatTensor<Self>,
            w: FloatTensor<Self>,
            y: FloatTensor<Self>,
            grad: FloatTensor<Self>,
        ) -> (FloatTensor<Self>, FloatTensor<Self>);
    }

    impl PointwiseOps for Flex {
        fn pointwise_relu(x: FlexTensor, w: FlexTensor, bias: FlexTensor) -> FlexTensor {
            let (n, c, o) = (x.shape()[0], x.shape()[1], w.shape()[1]);
            let y = kernel::forward(&f32s(&x), c, &f32s(&w), &f32s(&bias));
            flex(y, vec![n, o])
        }
        fn pointwise_relu_backward(
            x: FlexTensor,
            w: FlexTensor,
            y: FlexTensor,
            g: FlexTensor,
        ) -> (FlexTensor, FlexTensor) {
            let (n, c, o) = (x.shape()[0], x.shape()[1], w.shape()[1]);
            let (gx, gw) = kernel::backward(&f32s(&x), c, &f32s(&w), &f32s(&y), &f32s(&g));
            (flex(gx, vec![n, c]), flex(gw, vec![c + 1, o]))
        }
    }

    #[derive(Debug)]
    struct PointwiseBackward;

    impl<B: Backend + PointwiseOps> Backward<B, 3> for PointwiseBackward {
        /// The input, the weights and the output.
        type State = (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>);

        fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
            let [node_x, node_w, node_b] = ops.parents;
            let grad = grads.consume::<B>(&ops.node);
            let (x, w, y) = ops.state;
            let (c, o) = (x.shape()[1], w.shape()[1]);
            let (gx, gwb) = B::pointwise_relu_backward(x, w, y, grad);
            register_rows::<B>(grads, node_w.map(|n| n.id), &gwb, 0..c, &[c, o]);
            register_rows::<B>(grads, node_b.map(|n| n.id), &gwb, c..c + 1, &[o]);
            if let Some(n) = node_x {
                grads.register::<B>(n.id, gx);
            }
        }
    }

    impl<B: Backend + PointwiseOps, C: CheckpointStrategy> PointwiseOps for Autodiff<B, C> {
        fn pointwise_relu(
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
            match PointwiseBackward
                .prepare::<C>(nodes)
                .compute_bound()
                .stateful()
            {
                OpsKind::Tracked(prep) => {
                    let y = B::pointwise_relu(xp.clone(), wp.clone(), bp);
                    prep.finish((xp, wp, y.clone()), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(B::pointwise_relu(xp, wp, bp)),
            }
        }
        fn pointwise_relu_backward(
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
        ) -> (FloatTensor<Self>, FloatTensor<Self>) {
            unreachable!("the backward calls the inner backend's kernels")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{assert_close, values};
    use burn::tensor::TensorData;

    /// The kernels' output and all three gradients agree with burn's autodiff through the
    /// composed product, bias and ReLU, over more rows than one task and with some outputs
    /// below zero (the ReLU's mask matters).
    #[test]
    fn kernels_match_autodiff_of_the_composed_layer() {
        let dev = crate::device().autodiff();
        // The general path, the network's two shapes with their own kernels, and a wide one
        // (the dense layer's path: tasks of rows and of columns).
        for (n, c, o) in [
            (2_500usize, 3usize, 5usize),
            (2_100, 3, 16),
            (1_100, 16, 32),
            (150, 1_300, 7),
        ] {
            check_shape(&dev, n, c, o);
        }
    }

    fn check_shape(dev: &burn::tensor::Device, n: usize, c: usize, o: usize) {
        let dev = dev.clone();
        let (xv, wv, bv, r) = (
            values(n * c, 1),
            values(c * o, 2),
            values(o, 3),
            values(n * o, 4),
        );
        let run = |f: fn(Tensor<2>, Tensor<2>, Tensor<1>) -> Tensor<2>| {
            let x =
                Tensor::<2>::from_data(TensorData::new(xv.clone(), [n, c]), &dev).require_grad();
            let w =
                Tensor::<2>::from_data(TensorData::new(wv.clone(), [c, o]), &dev).require_grad();
            let b = Tensor::<1>::from_data(TensorData::new(bv.clone(), [o]), &dev).require_grad();
            let rt = Tensor::<2>::from_data(TensorData::new(r.clone(), [n, o]), &dev);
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
        let (fast, slow) = (run(pointwise_relu), run(composed));
        assert!(fast.0.contains(&0.0) && fast.0.iter().any(|&v| v > 0.0));
        assert_close(
            "pointwise",
            &[
                ("output", &fast.0, &slow.0),
                ("input grad", &fast.1, &slow.1),
                ("weight grad", &fast.2, &slow.2),
                ("bias grad", &fast.3, &slow.3),
            ],
            1e-3,
        );
    }
}
