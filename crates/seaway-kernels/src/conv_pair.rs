//! The image branch's two depthwise-separable convolutions (depthwise 3×3 stride 2, pointwise
//! with its bias and ReLU, twice) as one burn operation with its own backward, image by image.
//!
//! Why: run layer by layer over a minibatch ([`crate::depthwise`], [`crate::pointwise`]), every
//! activation of the branch — 256 images of up to 32×32×16 values, 16 MB per layer — went out
//! to memory and back, forward and again backward, and the kernels waited on memory
//! (`examples/update_parts.rs`: the convolutions were 64 of a critic's 70 ms at batch 256).
//! One image's activations (at most 64 KB) stay in the core's cache, so here each task runs
//! the whole stack one image after another in its own scratch buffers. The backward recomputes
//! an image's forward before it differentiates it (half a megaflop, cheaper than keeping a
//! minibatch of activations for it) and needs only the stack's input, weights and output.
//!
//! The weights' gradients are summed per task of [`IMAGES`] images and the tasks' sums added
//! in order, so the result does not depend on the thread count. With the `cuda` feature
//! [`conv_pair`] is the composition of tensor operations.

use burn::tensor::Tensor;

/// Images per task.
pub const IMAGES: usize = 8;

/// `relu(pw2(dw2(relu(pw1(dw1(x))))))` on channels-last `x: [B, H, W, C0]` (H and W divisible
/// by 4); `layers` are the (weight, bias) pairs of depthwise 1 (`[9, C0]`, `[C0]`), pointwise 1
/// (`[C0, C1]`, `[C1]`), depthwise 2 (`[9, C1]`, `[C1]`) and pointwise 2 (`[C1, C2]`, `[C2]`).
/// The output is `[B, H/4, W/4, C2]`.
pub fn conv_pair(x: Tensor<4>, layers: [(Tensor<2>, Tensor<1>); 4]) -> Tensor<4> {
    #[cfg(not(feature = "cuda"))]
    {
        use burn::backend::Dispatch;
        use ext::ConvPairOps;
        let [(w1, b1), (w2, b2), (w3, b3), (w4, b4)] = layers;
        Tensor::from_dispatch(<Dispatch as ConvPairOps>::conv_pair(
            x.into_dispatch(),
            w1.into_dispatch(),
            b1.into_dispatch(),
            w2.into_dispatch(),
            b2.into_dispatch(),
            w3.into_dispatch(),
            b3.into_dispatch(),
            w4.into_dispatch(),
            b4.into_dispatch(),
        ))
    }
    #[cfg(feature = "cuda")]
    {
        composed(x, layers)
    }
}

/// The same from the layer operations (each its own burn operation): the tested reference and
/// the GPU path.
pub fn composed(x: Tensor<4>, layers: [(Tensor<2>, Tensor<1>); 4]) -> Tensor<4> {
    let [(w1, b1), (w2, b2), (w3, b3), (w4, b4)] = layers;
    let pointwise = |x: Tensor<4>, w: Tensor<2>, b: Tensor<1>| {
        let [n, h, wd, c] = x.dims();
        let o = w.dims()[1];
        crate::pointwise::composed(x.reshape([n * h * wd, c]), w, b).reshape([n, h, wd, o])
    };
    let x = pointwise(crate::depthwise::composed(x, w1, b1), w2, b2);
    pointwise(crate::depthwise::composed(x, w3, b3), w4, b4)
}

/// The kernels on row-major slices.
pub mod kernel {
    use super::IMAGES;
    use crate::depthwise::kernel as dw;
    use crate::pointwise::kernel as pw;
    use rayon::prelude::*;

    /// The stack's sizes: input `[h, w, c0]`, pointwise outputs `c1` and `c2`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct Dims {
        pub h: usize,
        pub w: usize,
        pub c0: usize,
        pub c1: usize,
        pub c2: usize,
    }

    impl Dims {
        fn input(&self) -> usize {
            self.h * self.w * self.c0
        }
        fn output(&self) -> usize {
            (self.h / 4) * (self.w / 4) * self.c2
        }
        /// Lengths of the four layers' packed gradients: `[10, c]` for a depthwise layer
        /// (taps, then bias), `[c + 1, o]` for a pointwise one (weights, then bias).
        pub fn grad_blocks(&self) -> [usize; 4] {
            let Dims { c0, c1, c2, .. } = *self;
            [10 * c0, (c0 + 1) * c1, 10 * c1, (c1 + 1) * c2]
        }
    }

    /// The weights and biases in the order of [`super::conv_pair`]'s `layers`, with the
    /// depthwise layers' taps and biases repeated along their output rows as
    /// the depthwise kernel reads them.
    pub struct Weights<'a> {
        d: Dims,
        dw1: (Vec<f32>, Vec<f32>),
        pw1: (&'a [f32], &'a [f32]),
        dw2: (Vec<f32>, Vec<f32>),
        pw2: (&'a [f32], &'a [f32]),
    }

    impl<'a> Weights<'a> {
        /// `p`: the eight weight and bias slices in order.
        pub fn new(d: Dims, p: [&'a [f32]; 8]) -> Self {
            let (w2, w4) = (d.w / 2, d.w / 4);
            Self {
                d,
                dw1: (dw::along_row(p[0], d.c0, w2), dw::along_row(p[1], d.c0, w2)),
                pw1: (p[2], p[3]),
                dw2: (dw::along_row(p[4], d.c1, w4), dw::along_row(p[5], d.c1, w4)),
                pw2: (p[6], p[7]),
            }
        }
    }

    /// One task's buffers, reused image after image.
    struct Scratch {
        /// The input's and the first layer's output's stride-2 phases.
        ph0: Vec<f32>,
        ph1: Vec<f32>,
        /// Depthwise 1's output `[h/2, w/2, c0]`, pointwise 1's `[h/2, w/2, c1]`, depthwise 2's
        /// `[h/4, w/4, c1]`.
        d1: Vec<f32>,
        a1: Vec<f32>,
        d2: Vec<f32>,
        /// Gradients: of depthwise 2's output, of pointwise 1's output (in phases, then in
        /// rows), of depthwise 1's output, of the input's phases; the ReLUs' masked gradient.
        gd2: Vec<f32>,
        gph1: Vec<f32>,
        ga1: Vec<f32>,
        gd1: Vec<f32>,
        gph0: Vec<f32>,
        gz: Vec<f32>,
    }

    impl Scratch {
        fn new(d: Dims) -> Self {
            let (p1, p2) = ((d.h / 2) * (d.w / 2), (d.h / 4) * (d.w / 4));
            Self {
                ph0: vec![0.0; d.input()],
                ph1: vec![0.0; p1 * d.c1],
                d1: vec![0.0; p1 * d.c0],
                a1: vec![0.0; p1 * d.c1],
                d2: vec![0.0; p2 * d.c1],
                gd2: vec![0.0; p2 * d.c1],
                gph1: vec![0.0; p1 * d.c1],
                ga1: vec![0.0; p1 * d.c1],
                gd1: vec![0.0; p1 * d.c0],
                gph0: vec![0.0; d.input()],
                gz: Vec::new(),
            }
        }

        /// One image's forward up to depthwise 2's output; pointwise 2 into `y` if given.
        fn forward(&mut self, x: &[f32], wt: &Weights, y: Option<&mut [f32]>) {
            let d = wt.d;
            let (h2, w2) = (d.h / 2, d.w / 2);
            dw::split(x, [d.h, d.w, d.c0], &mut self.ph0);
            dw::forward_one(
                &self.ph0,
                [d.h, d.w, d.c0],
                &wt.dw1.0,
                &wt.dw1.1,
                &mut self.d1,
            );
            pw::forward_rows(&self.d1, d.c0, wt.pw1.0, wt.pw1.1, &mut self.a1);
            dw::split(&self.a1, [h2, w2, d.c1], &mut self.ph1);
            dw::forward_one(
                &self.ph1,
                [h2, w2, d.c1],
                &wt.dw2.0,
                &wt.dw2.1,
                &mut self.d2,
            );
            if let Some(y) = y {
                pw::forward_rows(&self.d2, d.c1, wt.pw2.0, wt.pw2.1, y);
            }
        }

        /// One image's backward from its output `y` and the output's gradient `g`: the
        /// weights' gradients added to `acc` (the depthwise layers' still spread along their
        /// rows: `[10, w/2 · c0]` and `[10, w/4 · c1]`), the input's gradient into `gx`.
        fn backward(
            &mut self,
            x: &[f32],
            y: &[f32],
            g: &[f32],
            wt: &Weights,
            acc: &mut Acc,
            gx: Option<&mut [f32]>,
        ) {
            let d = wt.d;
            let (h2, w2) = (d.h / 2, d.w / 2);
            self.forward(x, wt, None);
            pw::backward_rows(
                &self.d2,
                d.c1,
                wt.pw2.0,
                y,
                g,
                &mut self.gz,
                &mut self.gd2,
                &mut acc.pw2,
            );
            dw::weight_grad_one(&self.ph1, &self.gd2, [h2, w2, d.c1], &mut acc.dw2);
            dw::input_grad_one(&self.gd2, [h2, w2, d.c1], &wt.dw2.0, &mut self.gph1);
            dw::merge(&self.gph1, [h2, w2, d.c1], &mut self.ga1);
            pw::backward_rows(
                &self.d1,
                d.c0,
                wt.pw1.0,
                &self.a1,
                &self.ga1,
                &mut self.gz,
                &mut self.gd1,
                &mut acc.pw1,
            );
            dw::weight_grad_one(&self.ph0, &self.gd1, [d.h, d.w, d.c0], &mut acc.dw1);
            if let Some(gx) = gx {
                dw::input_grad_one(&self.gd1, [d.h, d.w, d.c0], &wt.dw1.0, &mut self.gph0);
                dw::merge(&self.gph0, [d.h, d.w, d.c0], gx);
            }
        }
    }

    /// One task's weight gradients.
    struct Acc {
        dw1: Vec<f32>,
        pw1: Vec<f32>,
        dw2: Vec<f32>,
        pw2: Vec<f32>,
    }

    impl Acc {
        fn new(d: Dims) -> Self {
            Self {
                dw1: vec![0.0; 10 * (d.w / 2) * d.c0],
                pw1: vec![0.0; (d.c0 + 1) * d.c1],
                dw2: vec![0.0; 10 * (d.w / 4) * d.c1],
                pw2: vec![0.0; (d.c1 + 1) * d.c2],
            }
        }

        /// The packed `[dw1 | pw1 | dw2 | pw2]` gradients, the depthwise rows summed along.
        fn packed(&self, d: Dims) -> Vec<f32> {
            [
                dw::row_sums(&self.dw1, d.c0),
                self.pw1.clone(),
                dw::row_sums(&self.dw2, d.c1),
                self.pw2.clone(),
            ]
            .concat()
        }
    }

    /// The stack's output `[b, h/4, w/4, c2]` for a batch `x: [b, h, w, c0]`.
    pub fn forward(x: &[f32], wt: &Weights) -> Vec<f32> {
        let d = wt.d;
        let (li, lo) = (d.input(), d.output());
        let b = x.len().checked_div(li).unwrap_or(0);
        let mut y = vec![0.0f32; b * lo];
        if y.is_empty() {
            return y;
        }
        y.par_chunks_mut(IMAGES * lo)
            .zip(x.par_chunks(IMAGES * li))
            .for_each_init(
                || Scratch::new(d),
                |s, (yt, xt)| {
                    for (yb, xb) in yt.chunks_exact_mut(lo).zip(xt.chunks_exact(li)) {
                        s.forward(xb, wt, Some(yb));
                    }
                },
            );
        y
    }

    /// From the input `x`, the output `y` and the output's gradient `g`: the packed weight
    /// gradients (`[dw1 | pw1 | dw2 | pw2]`, lengths [`Dims::grad_blocks`]) and, if
    /// `input_grad`, the input's gradient (else empty).
    pub fn backward(
        x: &[f32],
        y: &[f32],
        g: &[f32],
        wt: &Weights,
        input_grad: bool,
    ) -> (Vec<f32>, Vec<f32>) {
        let d = wt.d;
        let (li, lo) = (d.input(), d.output());
        let b = x.len().checked_div(li).unwrap_or(0);
        let mut gx = vec![0.0f32; if input_grad { b * li } else { 0 }];
        let tasks = b.div_ceil(IMAGES);
        let gx_tasks: Vec<Option<&mut [f32]>> = if input_grad {
            gx.chunks_mut(IMAGES * li).map(Some).collect()
        } else {
            (0..tasks).map(|_| None).collect()
        };
        let partial: Vec<Vec<f32>> = gx_tasks
            .into_par_iter()
            .zip(x.par_chunks(IMAGES * li))
            .zip(y.par_chunks(IMAGES * lo).zip(g.par_chunks(IMAGES * lo)))
            .map_init(
                || Scratch::new(d),
                |s, ((mut gxt, xt), (yt, gt))| {
                    let mut acc = Acc::new(d);
                    for (k, xb) in xt.chunks_exact(li).enumerate() {
                        let out = k * lo..(k + 1) * lo;
                        let gxb = gxt.as_deref_mut().map(|t| &mut t[k * li..(k + 1) * li]);
                        s.backward(xb, &yt[out.clone()], &gt[out], wt, &mut acc, gxb);
                    }
                    acc.packed(d)
                },
            )
            .collect();
        (
            gx,
            crate::sum_in_order(&partial, d.grad_blocks().iter().sum()),
        )
    }
}

#[cfg(not(feature = "cuda"))]
mod ext {
    use super::kernel::{self, Dims, Weights};
    use crate::depthwise::{f32s, flex, register_rows};
    use burn::backend::autodiff::checkpoint::base::Checkpointer;
    use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
    use burn::backend::autodiff::grads::Gradients;
    use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
    use burn::backend::tensor::FloatTensor;
    use burn::backend::{backend_extension, Autodiff, Backend, Flex, TensorMetadata};
    use burn_flex::FlexTensor;

    /// The stack and its backward.
    #[backend_extension(Flex, Autodiff)]
    pub trait ConvPairOps: Backend {
        #[allow(clippy::too_many_arguments)]
        fn conv_pair(
            x: FloatTensor<Self>,
            w1: FloatTensor<Self>,
            b1: FloatTensor<Self>,
            w2: FloatTensor<Self>,
            b2: FloatTensor<Self>,
            w3: FloatTensor<Self>,
            b3: FloatTensor<Self>,
            w4: FloatTensor<Self>,
            b4: FloatTensor<Self>,
        ) -> FloatTensor<Self>;
        /// The input's gradient (`[B, H, W, C0]`, or `[0]` unless `input_grad`) and the
        /// layers' packed weight gradients (`[n, 1]`, see [`kernel::backward`]), from the
        /// input, the eight weights, the output and the output's gradient.
        #[allow(clippy::too_many_arguments)]
        fn conv_pair_backward(
            x: FloatTensor<Self>,
            w1: FloatTensor<Self>,
            b1: FloatTensor<Self>,
            w2: FloatTensor<Self>,
            b2: FloatTensor<Self>,
            w3: FloatTensor<Self>,
            b3: FloatTensor<Self>,
            w4: FloatTensor<Self>,
            b4: FloatTensor<Self>,
            y: FloatTensor<Self>,
            grad: FloatTensor<Self>,
            input_grad: bool,
        ) -> (FloatTensor<Self>, FloatTensor<Self>);
    }

    fn dims(x: &FlexTensor, w2: &FlexTensor, w4: &FlexTensor) -> Dims {
        let s = x.shape();
        assert_eq!(s.num_dims(), 4, "conv_pair input must be [B, H, W, C]");
        assert!(
            s[1].is_multiple_of(4) && s[2].is_multiple_of(4),
            "conv_pair needs sides divisible by 4"
        );
        Dims {
            h: s[1],
            w: s[2],
            c0: s[3],
            c1: w2.shape()[1],
            c2: w4.shape()[1],
        }
    }

    impl ConvPairOps for Flex {
        fn conv_pair(
            x: FlexTensor,
            w1: FlexTensor,
            b1: FlexTensor,
            w2: FlexTensor,
            b2: FlexTensor,
            w3: FlexTensor,
            b3: FlexTensor,
            w4: FlexTensor,
            b4: FlexTensor,
        ) -> FlexTensor {
            let d = dims(&x, &w2, &w4);
            let p = [&w1, &b1, &w2, &b2, &w3, &b3, &w4, &b4].map(f32s);
            let wt = Weights::new(d, std::array::from_fn(|i| &*p[i]));
            let y = kernel::forward(&f32s(&x), &wt);
            flex(y, vec![x.shape()[0], d.h / 4, d.w / 4, d.c2])
        }
        fn conv_pair_backward(
            x: FlexTensor,
            w1: FlexTensor,
            b1: FlexTensor,
            w2: FlexTensor,
            b2: FlexTensor,
            w3: FlexTensor,
            b3: FlexTensor,
            w4: FlexTensor,
            b4: FlexTensor,
            y: FlexTensor,
            grad: FlexTensor,
            input_grad: bool,
        ) -> (FlexTensor, FlexTensor) {
            let d = dims(&x, &w2, &w4);
            let p = [&w1, &b1, &w2, &b2, &w3, &b3, &w4, &b4].map(f32s);
            let wt = Weights::new(d, std::array::from_fn(|i| &*p[i]));
            let (gx, gw) = kernel::backward(&f32s(&x), &f32s(&y), &f32s(&grad), &wt, input_grad);
            let gx_shape = if input_grad {
                x.shape().to_vec()
            } else {
                vec![0]
            };
            let n = gw.len();
            (flex(gx, gx_shape), flex(gw, vec![n, 1]))
        }
    }

    #[derive(Debug)]
    struct ConvPairBackward;

    impl<B: Backend + ConvPairOps> Backward<B, 9> for ConvPairBackward {
        /// The input, the eight weights and the output.
        type State = (FloatTensor<B>, Vec<FloatTensor<B>>, FloatTensor<B>);

        fn backward(self, ops: Ops<Self::State, 9>, grads: &mut Gradients, _: &mut Checkpointer) {
            let grad = grads.consume::<B>(&ops.node);
            let (x, p, y) = ops.state;
            let [w1, b1, w2, b2, w3, b3, w4, b4]: [FloatTensor<B>; 8] =
                p.try_into().expect("eight weights");
            let (c0, c1, c2) = (x.shape()[3], w2.shape()[1], w4.shape()[1]);
            let [node_x, params @ ..] = ops.parents;
            let (gx, gw) =
                B::conv_pair_backward(x, w1, b1, w2, b2, w3, b3, w4, b4, y, grad, node_x.is_some());
            // Where each weight's gradient lies in the packed block, and its shape.
            let blocks: [(usize, Vec<usize>); 8] = [
                (9 * c0, vec![9, c0]),
                (c0, vec![c0]),
                (c0 * c1, vec![c0, c1]),
                (c1, vec![c1]),
                (9 * c1, vec![9, c1]),
                (c1, vec![c1]),
                (c1 * c2, vec![c1, c2]),
                (c2, vec![c2]),
            ];
            let mut at = 0;
            for (node, (len, shape)) in params.into_iter().zip(blocks) {
                register_rows::<B>(grads, node.map(|n| n.id), &gw, at..at + len, &shape);
                at += len;
            }
            if let Some(n) = node_x {
                grads.register::<B>(n.id, gx);
            }
        }
    }

    impl<B: Backend + ConvPairOps, C: CheckpointStrategy> ConvPairOps for Autodiff<B, C> {
        fn conv_pair(
            x: FloatTensor<Self>,
            w1: FloatTensor<Self>,
            b1: FloatTensor<Self>,
            w2: FloatTensor<Self>,
            b2: FloatTensor<Self>,
            w3: FloatTensor<Self>,
            b3: FloatTensor<Self>,
            w4: FloatTensor<Self>,
            b4: FloatTensor<Self>,
        ) -> FloatTensor<Self> {
            let nodes = [
                x.node(),
                w1.node(),
                b1.node(),
                w2.node(),
                b2.node(),
                w3.node(),
                b3.node(),
                w4.node(),
                b4.node(),
            ];
            let xp = x.into_primitive();
            let p: Vec<FloatTensor<B>> = [w1, b1, w2, b2, w3, b3, w4, b4]
                .into_iter()
                .map(|t| t.into_primitive())
                .collect();
            let run = |xp: FloatTensor<B>, p: &[FloatTensor<B>]| {
                B::conv_pair(
                    xp,
                    p[0].clone(),
                    p[1].clone(),
                    p[2].clone(),
                    p[3].clone(),
                    p[4].clone(),
                    p[5].clone(),
                    p[6].clone(),
                    p[7].clone(),
                )
            };
            match ConvPairBackward
                .prepare::<C>(nodes)
                .compute_bound()
                .stateful()
            {
                OpsKind::Tracked(prep) => {
                    let y = run(xp.clone(), &p);
                    prep.finish((xp, p, y.clone()), y)
                }
                OpsKind::UnTracked(prep) => prep.finish(run(xp, &p)),
            }
        }
        fn conv_pair_backward(
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
            _: bool,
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

    /// The fused stack's output and all nine gradients agree with burn's autodiff through the
    /// four layers composed, over more images than one task and with ReLUs that cut.
    #[test]
    fn kernels_match_autodiff_of_the_composed_layers() {
        // Channel counts of the general path, and the network's (their own pointwise kernels).
        check_stack(3, 4, 5);
        check_stack(3, 16, 32);
    }

    fn check_stack(c0: usize, c1: usize, c2: usize) {
        let dev = crate::device().autodiff();
        let (b, h, w) = (IMAGES + 3, 8usize, 12usize);
        let shapes: [(Vec<usize>, Vec<usize>); 4] = [
            (vec![9, c0], vec![c0]),
            (vec![c0, c1], vec![c1]),
            (vec![9, c1], vec![c1]),
            (vec![c1, c2], vec![c2]),
        ];
        let xv = values(b * h * w * c0, 1);
        let pv: Vec<(Vec<f32>, Vec<f32>)> = shapes
            .iter()
            .enumerate()
            .map(|(k, (ws, bs))| {
                (
                    values(ws.iter().product(), 2 + 2 * k),
                    values(bs.iter().product(), 3 + 2 * k),
                )
            })
            .collect();
        let out_shape = [b, h / 4, w / 4, c2];
        let r = values(out_shape.iter().product(), 11);
        type Stack = fn(Tensor<4>, [(Tensor<2>, Tensor<1>); 4]) -> Tensor<4>;
        let run = |f: Stack| {
            let x = Tensor::<4>::from_data(TensorData::new(xv.clone(), [b, h, w, c0]), &dev)
                .require_grad();
            let layers: [(Tensor<2>, Tensor<1>); 4] = std::array::from_fn(|k| {
                let (ws, bs) = &shapes[k];
                (
                    Tensor::<2>::from_data(TensorData::new(pv[k].0.clone(), ws.clone()), &dev)
                        .require_grad(),
                    Tensor::<1>::from_data(TensorData::new(pv[k].1.clone(), bs.clone()), &dev)
                        .require_grad(),
                )
            });
            let y = f(x.clone(), layers.clone());
            let yv = crate::tensor::to_vec(y.clone());
            let rt = Tensor::<4>::from_data(TensorData::new(r.clone(), out_shape), &dev);
            let grads = (y * rt).sum().backward();
            let mut out = vec![yv, crate::tensor::to_vec(x.grad(&grads).expect("x grad"))];
            for (wt, bt) in &layers {
                out.push(crate::tensor::to_vec(wt.grad(&grads).expect("w grad")));
                out.push(crate::tensor::to_vec(bt.grad(&grads).expect("b grad")));
            }
            out
        };
        let (fast, slow) = (run(conv_pair), run(composed));
        assert!(fast[0].contains(&0.0) && fast[0].iter().any(|&v| v > 0.0));
        let names = [
            "output", "input", "dw1 w", "dw1 b", "pw1 w", "pw1 b", "dw2 w", "dw2 b", "pw2 w",
            "pw2 b",
        ];
        let pairs: Vec<(&str, &Vec<f32>, &Vec<f32>)> = names
            .iter()
            .zip(fast.iter().zip(&slow))
            .map(|(n, (f, s))| (*n, f, s))
            .collect();
        assert_close(&format!("conv pair {c0}-{c1}-{c2}"), &pairs, 1e-3);
    }
}
