//! The diffusion model's kernel-3 dilated temporal convolution as one burn operation with its
//! own backward, on burn's backend-extension API.
//!
//! Why: built from burn tensor operations (three shifted copies concatenated on channels, then
//! one product with the `[3·C, O]` kernel) a training step spent most of its time copying: the
//! same step with a plain `[C, O]` product in place of each convolution ran 2.8× faster. Here
//! the forward and both gradients are three GEMM calls per task of eight trajectories over
//! row-shifted views of one zero-padded copy of the input (as `dm_infer` samples), the tasks in
//! parallel.
//!
//! On the CPU (`flex`) backend the kernels below run; with the `cuda` feature [`conv1d3`] keeps
//! the composition of tensor operations.

use burn::tensor::Tensor;

/// `y[b, i] = bias + shift[b] + Σ_k a[b, i + (k − 1)·d] · W_k` on `x: [B, T, C]`, where
/// `a = relu(x)` with `relu_in` and `a = x` without (zero beyond the ends); `w: [3·C, O]` (rows
/// `k·C..(k + 1)·C` are tap k), `bias: [O]`, `shift: [B, O]` (the residual block's step
/// embedding); the output is `[B, T, O]`. The ReLU and the shift cost nothing here: the one
/// is applied while the input is laid out for the products, the other while the output rows
/// are initialised.
pub fn conv1d3(
    x: Tensor<3>,
    w: Tensor<2>,
    bias: Tensor<1>,
    shift: Tensor<2>,
    relu_in: bool,
    d: usize,
) -> Tensor<3> {
    #[cfg(not(feature = "cuda"))]
    {
        use burn::backend::Dispatch;
        use ext::TemporalConvOps;
        Tensor::from_dispatch(<Dispatch as TemporalConvOps>::conv1d3(
            x.into_dispatch(),
            w.into_dispatch(),
            bias.into_dispatch(),
            shift.into_dispatch(),
            relu_in,
            d,
        ))
    }
    #[cfg(feature = "cuda")]
    {
        composed(x, w, bias, shift, relu_in, d)
    }
}

/// The same convolution from burn tensor operations: the tested reference and the GPU path.
pub fn composed(
    x: Tensor<3>,
    w: Tensor<2>,
    bias: Tensor<1>,
    shift: Tensor<2>,
    relu_in: bool,
    d: usize,
) -> Tensor<3> {
    let x = if relu_in {
        burn::tensor::activation::relu(x)
    } else {
        x
    };
    let [b, t, c] = x.dims();
    let dev = x.device();
    // prev[i] = x[i − d], next[i] = x[i + d], zero beyond the ends.
    let (prev, next) = if d >= t {
        (
            Tensor::<3>::zeros([b, t, c], &dev),
            Tensor::<3>::zeros([b, t, c], &dev),
        )
    } else {
        let z = || Tensor::<3>::zeros([b, d, c], &dev);
        (
            Tensor::cat(vec![z(), x.clone().slice([0..b, 0..t - d, 0..c])], 1),
            Tensor::cat(vec![x.clone().slice([0..b, d..t, 0..c]), z()], 1),
        )
    };
    let cat = Tensor::cat(vec![prev, x, next], 2).reshape([b * t, 3 * c]);
    let o = w.dims()[1];
    (cat.matmul(w) + bias.unsqueeze_dim(0)).reshape([b, t, o]) + shift.unsqueeze_dim(1)
}

/// The kernels on plain row-major slices.
pub mod kernel {
    use rayon::prelude::*;

    /// Trajectories per rayon task.
    const TASK: usize = 8;

    /// `[B, T, C]` laid out as `B` blocks of `d` zero rows then the `T` rows, and `d` zero rows
    /// at the end: row `b·(T + d) + d + i` is `x[b, i]` (through a ReLU with `relu`), and the
    /// rows `d` before or after it are its neighbours or zeros.
    pub fn padded(x: &[f32], [b, t, c]: [usize; 3], d: usize, relu: bool) -> Vec<f32> {
        let mut p = vec![0.0f32; (b * (t + d) + d) * c];
        for (bi, xb) in x.chunks_exact(t * c).enumerate() {
            let at = (bi * (t + d) + d) * c;
            let dst = &mut p[at..at + t * c];
            if relu {
                for (o, &v) in dst.iter_mut().zip(xb) {
                    *o = v.max(0.0);
                }
            } else {
                dst.copy_from_slice(xb);
            }
        }
        p
    }

    /// `dst (+)= lhs · rhs` for an `m × k` left and `k × n` right operand given by
    /// pointers and (column, row) strides; `dst` is row-major `m × n`.
    ///
    /// # Safety
    /// Every view must lie inside its buffer and `dst` must not alias the operands.
    /// (`dm_infer`'s sampler runs its convolutions through this too.)
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn gemm_acc(
        dst: &mut [f32],
        [m, n, k]: [usize; 3],
        accumulate: bool,
        lhs: *const f32,
        (lhs_cs, lhs_rs): (isize, isize),
        rhs: *const f32,
        (rhs_cs, rhs_rs): (isize, isize),
    ) {
        debug_assert!(dst.len() >= m * n);
        // SAFETY: the caller's contract.
        unsafe {
            gemm::gemm(
                m,
                n,
                k,
                dst.as_mut_ptr(),
                1,
                n as isize,
                accumulate,
                lhs,
                lhs_cs,
                lhs_rs,
                rhs,
                rhs_cs,
                rhs_rs,
                1.0f32,
                1.0f32,
                false,
                false,
                false,
                gemm::Parallelism::None,
            );
        }
    }

    /// The rows of one task's products in the padded layout: its `n` trajectories from
    /// trajectory `b0`, the gaps between them included (their rows are computed and dropped,
    /// which keeps every operand one strided view): first row and count.
    fn task_rows(b0: usize, n: usize, t: usize, d: usize) -> (usize, usize) {
        (b0 * (t + d) + d, n * (t + d) - d)
    }

    /// `dst` (`m × cols`, padded-layout rows of one task) gets the rows of its `n` trajectories
    /// copied into `out` (`n` blocks of `t × cols`), each value kept only where `mask` (the
    /// task's rows of a padded ReLU output) is positive, if given.
    fn unpad(dst: &[f32], out: &mut [f32], t: usize, d: usize, cols: usize, mask: Option<&[f32]>) {
        for (j, ob) in out.chunks_exact_mut(t * cols).enumerate() {
            let at = j * (t + d) * cols;
            let src = &dst[at..at + t * cols];
            match mask {
                Some(m) => {
                    for ((o, &v), &a) in ob.iter_mut().zip(src).zip(&m[at..at + t * cols]) {
                        *o = if a > 0.0 { v } else { 0.0 };
                    }
                }
                None => ob.copy_from_slice(src),
            }
        }
    }

    /// Rows of the padded layout of `b` trajectories of `t` points.
    pub fn padded_rows(b: usize, t: usize, d: usize) -> usize {
        b * (t + d) + d
    }

    /// Forward from the [`padded`] input, each trajectory's rows starting from `bias` plus its
    /// row of `shift` (`[B, O]`): `[B, T, O]`.
    pub fn forward(
        xp: &[f32],
        dims: [usize; 3],
        w: &[f32],
        bias: &[f32],
        shift: &[f32],
        d: usize,
    ) -> Vec<f32> {
        let [b, t, c] = dims;
        let o = bias.len();
        assert!(xp.len() == padded_rows(b, t, d) * c && w.len() == 3 * c * o);
        assert!(shift.len() == b * o);
        let mut y = vec![0.0f32; b * t * o];
        y.par_chunks_mut(TASK * t * o)
            .enumerate()
            .for_each(|(task, yc)| {
                let n = yc.len() / (t * o).max(1);
                let (r, m) = task_rows(task * TASK, n, t, d);
                let mut dst = vec![0.0f32; m * o];
                for (j, blk) in dst.chunks_mut((t + d) * o).enumerate() {
                    let sh = &shift[(task * TASK + j) * o..][..o];
                    for row in blk.chunks_exact_mut(o) {
                        for ((v, &bv), &sv) in row.iter_mut().zip(bias).zip(sh) {
                            *v = bv + sv;
                        }
                    }
                }
                for k in 0..3 {
                    let r0 = r + k * d - d;
                    assert!((r0 + m) * c <= xp.len());
                    // SAFETY: rows r0..r0 + m of `xp` (checked) and tap k's rows of `w`
                    // (k < 3, `w` is 3·c × o); `dst` is m × o and its own buffer.
                    unsafe {
                        gemm_acc(
                            &mut dst,
                            [m, o, c],
                            true,
                            xp.as_ptr().add(r0 * c),
                            (1, c as isize),
                            w.as_ptr().add(k * c * o),
                            (1, o as isize),
                        );
                    }
                }
                unpad(&dst, yc, t, d, o, None);
            });
        y
    }

    /// The input's gradient `[B, T, C]` from the output's, [`padded`] (`gp`):
    /// `gx[i] = Σ_k g[i − (k − 1)·d] · W_kᵀ`, times the ReLU's derivative where the padded input
    /// `relu_of` went through one.
    pub fn input_grad(
        gp: &[f32],
        [b, t, c]: [usize; 3],
        w: &[f32],
        d: usize,
        relu_of: Option<&[f32]>,
    ) -> Vec<f32> {
        let o = w.len() / (3 * c).max(1);
        assert!(gp.len() == padded_rows(b, t, d) * o);
        let mut gx = vec![0.0f32; b * t * c];
        gx.par_chunks_mut(TASK * t * c)
            .enumerate()
            .for_each(|(task, gc)| {
                let n = gc.len() / (t * c).max(1);
                let (r, m) = task_rows(task * TASK, n, t, d);
                let mut dst = vec![0.0f32; m * c];
                for k in 0..3 {
                    let r0 = r + d - k * d;
                    assert!((r0 + m) * o <= gp.len());
                    // SAFETY: rows r0..r0 + m of `gp` (checked); W_kᵀ read through
                    // transposed strides inside tap k's c × o block; `dst` is m × c.
                    unsafe {
                        gemm_acc(
                            &mut dst,
                            [m, c, o],
                            k > 0,
                            gp.as_ptr().add(r0 * o),
                            (1, o as isize),
                            w.as_ptr().add(k * c * o),
                            (o as isize, 1),
                        );
                    }
                }
                let mask = relu_of.map(|xp| &xp[r * c..(r + m) * c]);
                unpad(&dst, gc, t, d, c, mask);
            });
        gx
    }

    /// The kernel's (rows `0..3·C`), the bias's (row `3·C`) and the shift's (rows `3·C + 1 + b`)
    /// gradients, `[3·C + 1 + B, O]`, from the
    /// [`padded`] input and output gradient: `gW_k = Σ_{b, i} x[b, i + (k − 1)·d]ᵀ g[b, i]`, summed per task of trajectories and the
    /// tasks' sums added in order, so the result does not depend on the thread count. The
    /// gradient's gap rows are zeros, so the products may run over them.
    pub fn weight_grad(
        xp: &[f32],
        gp: &[f32],
        [b, t, c]: [usize; 3],
        o: usize,
        d: usize,
    ) -> Vec<f32> {
        let rows = padded_rows(b, t, d);
        assert!(xp.len() == rows * c && gp.len() == rows * o);
        let tasks: Vec<usize> = (0..b.div_ceil(TASK)).collect();
        let partial: Vec<(Vec<f32>, Vec<f32>)> = tasks
            .par_iter()
            .map(|&task| {
                let n = TASK.min(b - task * TASK);
                let (r, m) = task_rows(task * TASK, n, t, d);
                let mut acc = vec![0.0f32; 3 * c * o];
                for k in 0..3 {
                    let r0 = r + k * d - d;
                    assert!((r0 + m) * c <= xp.len() && (r + m) * o <= gp.len());
                    // SAFETY: rows r0..r0 + m of `xp` read transposed (c × m) and rows
                    // r..r + m of `gp` (m × o), both checked; tap k's c × o block of `acc`.
                    unsafe {
                        gemm_acc(
                            &mut acc[k * c * o..(k + 1) * c * o],
                            [c, o, m],
                            false,
                            xp.as_ptr().add(r0 * c),
                            (c as isize, 1),
                            gp.as_ptr().add(r * o),
                            (1, o as isize),
                        );
                    }
                }
                // Each trajectory's output gradient summed over time: its shift's gradient;
                // their sum the bias's.
                let mut shifts = vec![0.0f32; n * o];
                for (j, sh) in shifts.chunks_exact_mut(o).enumerate() {
                    let at = (r + j * (t + d)) * o;
                    for row in gp[at..at + t * o].chunks_exact(o) {
                        for (a, v) in sh.iter_mut().zip(row) {
                            *a += v;
                        }
                    }
                }
                (acc, shifts)
            })
            .collect();
        let mut out = vec![0.0f32; (3 * c + 1 + b) * o];
        for (p, shifts) in &partial {
            for (a, v) in out.iter_mut().zip(p) {
                *a += v;
            }
            for sh in shifts.chunks_exact(o) {
                for (a, v) in out[3 * c * o..(3 * c + 1) * o].iter_mut().zip(sh) {
                    *a += v;
                }
            }
        }
        let shift_rows: Vec<f32> = partial.into_iter().flat_map(|(_, sh)| sh).collect();
        out[(3 * c + 1) * o..].copy_from_slice(&shift_rows);
        out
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

    /// The convolution, its input laid out for the products (kept for the backward), the
    /// forward from that layout, and the backward.
    #[backend_extension(Flex, Autodiff)]
    pub trait TemporalConvOps: Backend {
        fn conv1d3(
            x: FloatTensor<Self>,
            w: FloatTensor<Self>,
            bias: FloatTensor<Self>,
            shift: FloatTensor<Self>,
            relu_in: bool,
            d: usize,
        ) -> FloatTensor<Self>;
        /// `[B, T, C]` (through a ReLU with `relu`) in the zero-padded layout of
        /// [`kernel::padded`], `[B·(T + d) + d, C]`.
        fn conv1d3_pad(x: FloatTensor<Self>, relu: bool, d: usize) -> FloatTensor<Self>;
        /// The forward from the padded input of trajectories of `t` points.
        fn conv1d3_padded(
            xp: FloatTensor<Self>,
            w: FloatTensor<Self>,
            bias: FloatTensor<Self>,
            shift: FloatTensor<Self>,
            d: usize,
            t: usize,
        ) -> FloatTensor<Self>;
        /// The input's gradient `[B, T, C]` and the kernel's (rows `0..3·C`), the bias's (row
        /// `3·C`) and the shift's (rows `3·C + 1..`) gradients from the output's `[B, T, O]`.
        fn conv1d3_backward(
            xp: FloatTensor<Self>,
            w: FloatTensor<Self>,
            grad: FloatTensor<Self>,
            relu_in: bool,
            d: usize,
        ) -> (FloatTensor<Self>, FloatTensor<Self>);
    }

    fn dims3(t: &FlexTensor) -> [usize; 3] {
        let s = t.shape();
        assert_eq!(
            s.num_dims(),
            3,
            "temporal convolution input must be [B, T, C]"
        );
        [s[0], s[1], s[2]]
    }

    /// `[B, T, C]` of a padded input of trajectories of `t` points.
    fn padded_dims(xp: &FlexTensor, d: usize, t: usize) -> [usize; 3] {
        let s = xp.shape();
        [(s[0] - d) / (t + d), t, s[1]]
    }

    impl TemporalConvOps for Flex {
        fn conv1d3(
            x: FlexTensor,
            w: FlexTensor,
            bias: FlexTensor,
            shift: FlexTensor,
            relu_in: bool,
            d: usize,
        ) -> FlexTensor {
            let t = dims3(&x)[1];
            Self::conv1d3_padded(Self::conv1d3_pad(x, relu_in, d), w, bias, shift, d, t)
        }
        fn conv1d3_pad(x: FlexTensor, relu: bool, d: usize) -> FlexTensor {
            let [b, t, c] = dims3(&x);
            let xp = kernel::padded(&f32s(&x), [b, t, c], d, relu);
            flex(xp, vec![kernel::padded_rows(b, t, d), c])
        }
        fn conv1d3_padded(
            xp: FlexTensor,
            w: FlexTensor,
            bias: FlexTensor,
            shift: FlexTensor,
            d: usize,
            t: usize,
        ) -> FlexTensor {
            let dims = padded_dims(&xp, d, t);
            let o = bias.shape()[0];
            let y = kernel::forward(&f32s(&xp), dims, &f32s(&w), &f32s(&bias), &f32s(&shift), d);
            flex(y, vec![dims[0], t, o])
        }
        fn conv1d3_backward(
            xp: FlexTensor,
            w: FlexTensor,
            g: FlexTensor,
            relu_in: bool,
            d: usize,
        ) -> (FlexTensor, FlexTensor) {
            let [b, t, o] = dims3(&g);
            let dims = padded_dims(&xp, d, t);
            let gp = kernel::padded(&f32s(&g), [b, t, o], d, false);
            let (xs, ws) = (f32s(&xp), f32s(&w));
            let (gx, gw) = rayon::join(
                || kernel::input_grad(&gp, dims, &ws, d, relu_in.then_some(&*xs)),
                || kernel::weight_grad(&xs, &gp, dims, o, d),
            );
            (
                flex(gx, dims.to_vec()),
                flex(gw, vec![3 * dims[2] + 1 + b, o]),
            )
        }
    }

    #[derive(Debug)]
    struct Conv1d3Backward;

    impl<B: Backend + TemporalConvOps> Backward<B, 4> for Conv1d3Backward {
        /// The padded input, the kernel, whether the input went through a ReLU, the dilation.
        type State = (FloatTensor<B>, FloatTensor<B>, bool, usize);

        fn backward(self, ops: Ops<Self::State, 4>, grads: &mut Gradients, _: &mut Checkpointer) {
            let [node_x, node_w, node_b, node_s] = ops.parents;
            let grad = grads.consume::<B>(&ops.node);
            let (xp, w, relu_in, d) = ops.state;
            let (c, o, b) = (xp.shape()[1], w.shape()[1], grad.shape()[0]);
            let (gx, gwb) = B::conv1d3_backward(xp, w, grad, relu_in, d);
            register_rows::<B>(grads, node_w.map(|n| n.id), &gwb, 0..3 * c, &[3 * c, o]);
            register_rows::<B>(grads, node_b.map(|n| n.id), &gwb, 3 * c..3 * c + 1, &[o]);
            let at = 3 * c + 1;
            register_rows::<B>(grads, node_s.map(|n| n.id), &gwb, at..at + b, &[b, o]);
            if let Some(n) = node_x {
                grads.register::<B>(n.id, gx);
            }
        }
    }

    impl<B: Backend + TemporalConvOps, C: CheckpointStrategy> TemporalConvOps for Autodiff<B, C> {
        fn conv1d3(
            x: FloatTensor<Self>,
            w: FloatTensor<Self>,
            bias: FloatTensor<Self>,
            shift: FloatTensor<Self>,
            relu_in: bool,
            d: usize,
        ) -> FloatTensor<Self> {
            let t = x.shape()[1];
            let nodes = [x.node(), w.node(), bias.node(), shift.node()];
            let (xp, wp, bp, sp) = (
                x.into_primitive(),
                w.into_primitive(),
                bias.into_primitive(),
                shift.into_primitive(),
            );
            match Conv1d3Backward
                .prepare::<C>(nodes)
                .compute_bound()
                .stateful()
            {
                OpsKind::Tracked(prep) => {
                    let padded = B::conv1d3_pad(xp, relu_in, d);
                    let y = B::conv1d3_padded(padded.clone(), wp.clone(), bp, sp, d, t);
                    prep.finish((padded, wp, relu_in, d), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(B::conv1d3(xp, wp, bp, sp, relu_in, d)),
            }
        }
        fn conv1d3_pad(_: FloatTensor<Self>, _: bool, _: usize) -> FloatTensor<Self> {
            unreachable!("the autodiff forward calls the inner backend's kernels")
        }
        fn conv1d3_padded(
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: usize,
            _: usize,
        ) -> FloatTensor<Self> {
            unreachable!("the autodiff forward calls the inner backend's kernels")
        }
        fn conv1d3_backward(
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: bool,
            _: usize,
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

    /// The kernels' forward and all four gradients agree with burn's autodiff through the
    /// composed tensor operations, with and without the input ReLU, for dilations inside and
    /// beyond the window and a batch that is not a multiple of the task size.
    #[test]
    fn kernels_match_autodiff_of_the_composed_layer() {
        let dev = crate::device().autodiff();
        let (b, t, c, o) = (11usize, 10usize, 5usize, 4usize);
        for (d, relu_in) in [(1usize, false), (2, true), (4, false), (12, true)] {
            let (xv, wv, bv) = (values(b * t * c, 1), values(3 * c * o, 2), values(o, 3));
            let (sv, r) = (values(b * o, 5), values(b * t * o, 4));
            type Conv = fn(Tensor<3>, Tensor<2>, Tensor<1>, Tensor<2>, bool, usize) -> Tensor<3>;
            let run = |f: Conv| {
                let x = Tensor::<3>::from_data(TensorData::new(xv.clone(), [b, t, c]), &dev)
                    .require_grad();
                let w = Tensor::<2>::from_data(TensorData::new(wv.clone(), [3 * c, o]), &dev)
                    .require_grad();
                let bias =
                    Tensor::<1>::from_data(TensorData::new(bv.clone(), [o]), &dev).require_grad();
                let shift = Tensor::<2>::from_data(TensorData::new(sv.clone(), [b, o]), &dev)
                    .require_grad();
                let rt = Tensor::<3>::from_data(TensorData::new(r.clone(), [b, t, o]), &dev);
                let y = f(
                    x.clone(),
                    w.clone(),
                    bias.clone(),
                    shift.clone(),
                    relu_in,
                    d,
                );
                let yv = crate::tensor::to_vec(y.clone());
                let grads = (y * rt).sum().backward();
                (
                    yv,
                    crate::tensor::to_vec(x.grad(&grads).expect("x grad")),
                    crate::tensor::to_vec(w.grad(&grads).expect("w grad")),
                    crate::tensor::to_vec(bias.grad(&grads).expect("bias grad")),
                    crate::tensor::to_vec(shift.grad(&grads).expect("shift grad")),
                )
            };
            let (fast, slow) = (run(conv1d3), run(composed));
            assert_close(
                &format!("d = {d}, relu {relu_in}"),
                &[
                    ("output", &fast.0, &slow.0),
                    ("input grad", &fast.1, &slow.1),
                    ("weight grad", &fast.2, &slow.2),
                    ("bias grad", &fast.3, &slow.3),
                    ("shift grad", &fast.4, &slow.4),
                ],
                1e-3,
            );
        }
    }
}
