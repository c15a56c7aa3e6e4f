//! The whole image branch — both depthwise-separable convolutions and the dense layer with its
//! ReLU — as one burn operation that computes only where the sea is not empty.
//!
//! Why: a traffic image is almost all zeros. A vessel is one pixel, and in case-1 training
//! seven rollout images in ten hold no vessel and no land at all, a quarter one to four pixels,
//! a few percent a coastline (docs/benchmarks.md). On a zero pixel every layer computes the same
//! thing as on the empty image, so the branch's activations on an image equal those on the
//! empty image — the *background*, computed once per call — except at the pixels whose
//! receptive field holds a nonzero input pixel: at most 2×2 per vessel in each layer. The
//! forward is the background's output plus those pixels' differences times their rows of the
//! dense weight; the dense network spent 8192 × 64 multiply-adds per image on that layer alone.
//!
//! The backward splits the same way and is exact (every sum of the dense backward, reordered):
//! the dense weight's gradient is the background's features times the summed output gradient
//! plus each image's differences; the convolutions' gradients are each image's backward from
//! its own non-background pixels plus one backward of the empty image, whose gradient at each
//! feature pixel is the output gradient summed over the images for which that pixel is
//! background. What changes is only the order of the floating-point sums.
//!
//! The image is data: no gradient flows to it. The weights' gradients are summed per task of
//! [`IMAGES`] images, tasks in order, so the result does not depend on the thread count. With
//! the `cuda` feature [`image_branch`] is the composition of tensor operations.

use burn::tensor::Tensor;

/// Images per task.
pub const IMAGES: usize = 8;

/// `relu(flatten(conv_pair(x)) · wd + bd)` on channels-last `x: [B, H, W, C0]` (H and W
/// divisible by 4): `convs` as [`crate::conv_pair::conv_pair`]'s layers, `dense` the weight
/// `[H/4 · W/4 · C2, O]` (rows in channels-last order) and bias `[O]`. The output is `[B, O]`.
pub fn image_branch(
    x: Tensor<4>,
    convs: [(Tensor<2>, Tensor<1>); 4],
    dense: (Tensor<2>, Tensor<1>),
) -> Tensor<2> {
    #[cfg(not(feature = "cuda"))]
    {
        use burn::backend::Dispatch;
        use ext::ImageBranchOps;
        let [(w1, b1), (w2, b2), (w3, b3), (w4, b4)] = convs;
        Tensor::from_dispatch(<Dispatch as ImageBranchOps>::image_branch(
            x.into_dispatch(),
            w1.into_dispatch(),
            b1.into_dispatch(),
            w2.into_dispatch(),
            b2.into_dispatch(),
            w3.into_dispatch(),
            b3.into_dispatch(),
            w4.into_dispatch(),
            b4.into_dispatch(),
            dense.0.into_dispatch(),
            dense.1.into_dispatch(),
        ))
    }
    #[cfg(feature = "cuda")]
    {
        composed(x, convs, dense)
    }
}

/// The same from the layer operations: the tested reference and the GPU path.
pub fn composed(
    x: Tensor<4>,
    convs: [(Tensor<2>, Tensor<1>); 4],
    dense: (Tensor<2>, Tensor<1>),
) -> Tensor<2> {
    let f: Tensor<2> = crate::conv_pair::composed(x, convs).flatten(1, 3);
    crate::pointwise::composed(f, dense.0, dense.1)
}

/// The kernels on row-major slices.
pub mod kernel {
    use super::IMAGES;
    use rayon::prelude::*;

    /// The branch's sizes: input `[h, w, c0]`, pointwise outputs `c1` and `c2`, dense output `o`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct Dims {
        pub h: usize,
        pub w: usize,
        pub c0: usize,
        pub c1: usize,
        pub c2: usize,
        pub o: usize,
    }

    impl Dims {
        fn input(&self) -> usize {
            self.h * self.w * self.c0
        }
        /// The first layer's and the second layer's sides.
        fn side1(&self) -> (usize, usize) {
            (self.h / 2, self.w / 2)
        }
        fn side2(&self) -> (usize, usize) {
            (self.h / 4, self.w / 4)
        }
        fn features(&self) -> usize {
            (self.h / 4) * (self.w / 4) * self.c2
        }
        /// Lengths of the ten parameters' gradients, in [`Weights::new`]'s order.
        pub fn param_lens(&self) -> [usize; 10] {
            let Dims { c0, c1, c2, o, .. } = *self;
            [
                9 * c0,
                c0,
                c0 * c1,
                c1,
                9 * c1,
                c1,
                c1 * c2,
                c2,
                self.features() * o,
                o,
            ]
        }
        /// The nine conv parameters' gradients packed, before the dense layer's.
        fn conv_len(&self) -> usize {
            self.param_lens()[..8].iter().sum()
        }
    }

    /// The ten parameters: depthwise 1 taps `[9, c0]` and bias, pointwise 1 `[c0, c1]` and
    /// bias, depthwise 2 `[9, c1]` and bias, pointwise 2 `[c1, c2]` and bias, dense `[f, o]`
    /// and bias.
    pub struct Weights<'a> {
        pub d: Dims,
        p: [&'a [f32]; 10],
    }

    impl<'a> Weights<'a> {
        pub fn new(d: Dims, p: [&'a [f32]; 10]) -> Self {
            for (k, (v, n)) in p.iter().zip(d.param_lens()).enumerate() {
                assert_eq!(v.len(), n, "image branch parameter {k}");
            }
            Self { d, p }
        }
        fn dw1(&self) -> (&[f32], &[f32]) {
            (self.p[0], self.p[1])
        }
        fn pw1(&self) -> (&[f32], &[f32]) {
            (self.p[2], self.p[3])
        }
        fn dw2(&self) -> (&[f32], &[f32]) {
            (self.p[4], self.p[5])
        }
        fn pw2(&self) -> (&[f32], &[f32]) {
            (self.p[6], self.p[7])
        }
        fn dense(&self) -> (&[f32], &[f32]) {
            (self.p[8], self.p[9])
        }
    }

    /// The output indices `u < n` of a 3×3 stride-2 padding-1 layer whose window holds input
    /// index `i` (rows 2u − 1 ..= 2u + 1).
    fn windows_over(i: usize, n: usize) -> std::ops::RangeInclusive<usize> {
        i / 2..=i.div_ceil(2).min(n - 1)
    }

    /// `a · b` in eight running sums added pairwise at the end: vectorised, the same bits
    /// at any SIMD width.
    #[inline(always)]
    fn dot(a: &[f32], b: &[f32]) -> f32 {
        let n = a.len().min(b.len()) / 8 * 8;
        let mut acc = [0.0f32; 8];
        for (ca, cb) in a[..n].chunks_exact(8).zip(b[..n].chunks_exact(8)) {
            for k in 0..8 {
                acc[k] += ca[k] * cb[k];
            }
        }
        let mut s =
            ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
        for (x, y) in a[n..].iter().zip(&b[n..]) {
            s += x * y;
        }
        s
    }

    /// `out = relu(bias + inp · w)`, `w: [inp.len(), out.len()]`.
    #[inline(always)]
    fn pw_relu(inp: &[f32], w: &[f32], bias: &[f32], out: &mut [f32]) {
        let o = out.len();
        out.copy_from_slice(bias);
        for (&s, wr) in inp.iter().zip(w.chunks_exact(o)) {
            for (a, &b) in out.iter_mut().zip(wr) {
                *a += s * b;
            }
        }
        for a in out.iter_mut() {
            *a = a.max(0.0);
        }
    }

    /// The 3×3 stride-2 depthwise output at `(u, v)` of a channels-last field `[n_r, n_c, c]`
    /// (`None`: all zeros), into `out` (`c` values).
    #[inline(always)]
    fn depthwise_at(
        field: Option<&[f32]>,
        [n_r, n_c]: [usize; 2],
        (taps, bias): (&[f32], &[f32]),
        (u, v): (usize, usize),
        out: &mut [f32],
    ) {
        let c = out.len();
        out.copy_from_slice(bias);
        let Some(field) = field else { return };
        for dy in 0..3 {
            let r = 2 * u + dy;
            if r == 0 || r > n_r {
                continue;
            }
            for dx in 0..3 {
                let q = 2 * v + dx;
                if q == 0 || q > n_c {
                    continue;
                }
                let at = ((r - 1) * n_c + q - 1) * c;
                crate::simd::mul_add(out, &taps[(3 * dy + dx) * c..][..c], &field[at..at + c]);
            }
        }
    }

    /// The branch on the empty image, which every image equals away from its nonzero pixels.
    pub struct Background {
        /// The first layer's output field `[h/2, w/2, c1]` (one value per channel repeated:
        /// zero padding reads as empty sea).
        a1: Vec<f32>,
        /// The second layer's depthwise output `[h/4, w/4, c1]` and pointwise output (the
        /// features) `[h/4, w/4, c2]`: the zero padding makes the top row and left column
        /// differ.
        d2: Vec<f32>,
        a2: Vec<f32>,
        /// The dense layer's pre-activation `[o]`, bias included.
        y: Vec<f32>,
    }

    impl Background {
        pub fn new(wt: &Weights) -> Self {
            background(wt)
        }
    }

    crate::simd::wide! {
        fn background(wt: &Weights) -> Background {
            let d = wt.d;
            let ((h1, w1), (h2, w2)) = (d.side1(), d.side2());
            let mut d1 = vec![0.0; d.c0];
            depthwise_at(None, [d.h, d.w], wt.dw1(), (0, 0), &mut d1);
            let mut a1px = vec![0.0; d.c1];
            pw_relu(&d1, wt.pw1().0, wt.pw1().1, &mut a1px);
            let a1: Vec<f32> = a1px.iter().copied().cycle().take(h1 * w1 * d.c1).collect();
            let mut d2 = vec![0.0; h2 * w2 * d.c1];
            let mut a2 = vec![0.0; h2 * w2 * d.c2];
            for q in 0..h2 * w2 {
                let dq = &mut d2[q * d.c1..(q + 1) * d.c1];
                depthwise_at(Some(&a1), [h1, w1], wt.dw2(), (q / w2, q % w2), dq);
                pw_relu(
                    dq,
                    wt.pw2().0,
                    wt.pw2().1,
                    &mut a2[q * d.c2..(q + 1) * d.c2],
                );
            }
            let (wd, bd) = wt.dense();
            let mut y = bd.to_vec();
            for (&s, wr) in a2.iter().zip(wd.chunks_exact(d.o)) {
                for (a, &b) in y.iter_mut().zip(wr) {
                    *a += s * b;
                }
            }
            Background { a1, d2, a2, y }
        }
    }

    /// One task's buffers, reused image after image.
    struct Scratch {
        /// The first layer's output field: the background except at `nb1`.
        a1: Vec<f32>,
        /// Marks over the first and the second layer's pixels.
        in1: Vec<bool>,
        in2: Vec<bool>,
        /// The image's nonzero input pixels and the two layers' pixels that differ from the
        /// background (those whose window holds one of the layer below).
        nb0: Vec<usize>,
        nb1: Vec<usize>,
        nb2: Vec<usize>,
        /// At `nb2`: depthwise 2's output `[nb2, c1]` and the features `[nb2, c2]`.
        d2: Vec<f32>,
        a2: Vec<f32>,
        /// The backward: the gradient field of the first layer's output, the pixels it touches.
        ga1: Vec<f32>,
        touched: Vec<bool>,
        nt: Vec<usize>,
        /// Per-pixel temporaries.
        t0: Vec<f32>,
        t1: Vec<f32>,
    }

    impl Scratch {
        fn new(d: Dims, bg: &Background) -> Self {
            let ((h1, w1), (h2, w2)) = (d.side1(), d.side2());
            Self {
                a1: bg.a1.clone(),
                in1: vec![false; h1 * w1],
                in2: vec![false; h2 * w2],
                nb0: Vec::new(),
                nb1: Vec::new(),
                nb2: Vec::new(),
                d2: Vec::new(),
                a2: Vec::new(),
                ga1: vec![0.0; h1 * w1 * d.c1],
                touched: vec![false; h1 * w1],
                nt: Vec::new(),
                t0: vec![0.0; d.c0],
                t1: vec![0.0; d.c1],
            }
        }

        /// The image `x`'s pixels that differ from the background and their values; the
        /// dense pre-activation into `y`. Leaves `a1`, the marks and the lists set for the
        /// backward (`backward_task`); [`Scratch::reset`] undoes them.
        #[inline(always)]
        fn forward(&mut self, x: &[f32], wt: &Weights, bg: &Background, y: &mut [f32]) {
            let d = wt.d;
            let ((h1, w1), (h2, w2)) = (d.side1(), d.side2());
            y.copy_from_slice(&bg.y);
            // Blocks of 16 pixels at a time: most are all zeros (−0.0 counts as zero).
            self.nb0.clear();
            let block = 16 * d.c0;
            for (k, xb) in x.chunks(block).enumerate() {
                if xb.iter().fold(0u32, |a, v| a | (v.to_bits() << 1)) == 0 {
                    continue;
                }
                for (p, px) in xb.chunks_exact(d.c0).enumerate() {
                    if px.iter().any(|&v| v != 0.0) {
                        self.nb0.push(k * 16 + p);
                    }
                }
            }
            if self.nb0.is_empty() {
                return;
            }
            for &p in &self.nb0 {
                for u in windows_over(p / d.w, h1) {
                    for v in windows_over(p % d.w, w1) {
                        let r = u * w1 + v;
                        if !self.in1[r] {
                            self.in1[r] = true;
                            self.nb1.push(r);
                        }
                    }
                }
            }
            for &r in &self.nb1 {
                depthwise_at(
                    Some(x),
                    [d.h, d.w],
                    wt.dw1(),
                    (r / w1, r % w1),
                    &mut self.t0,
                );
                let a = &mut self.a1[r * d.c1..(r + 1) * d.c1];
                pw_relu(&self.t0, wt.pw1().0, wt.pw1().1, a);
                for u in windows_over(r / w1, h2) {
                    for v in windows_over(r % w1, w2) {
                        let q = u * w2 + v;
                        if !self.in2[q] {
                            self.in2[q] = true;
                            self.nb2.push(q);
                        }
                    }
                }
            }
            let n2 = self.nb2.len();
            self.d2.resize(n2 * d.c1, 0.0);
            self.a2.resize(n2 * d.c2, 0.0);
            let wd = wt.dense().0;
            for (k, &q) in self.nb2.iter().enumerate() {
                let dq = &mut self.d2[k * d.c1..(k + 1) * d.c1];
                depthwise_at(Some(&self.a1), [h1, w1], wt.dw2(), (q / w2, q % w2), dq);
                let aq = &mut self.a2[k * d.c2..(k + 1) * d.c2];
                pw_relu(dq, wt.pw2().0, wt.pw2().1, aq);
                let rows = &wd[q * d.c2 * d.o..(q + 1) * d.c2 * d.o];
                for ((&a, &b), wr) in aq
                    .iter()
                    .zip(&bg.a2[q * d.c2..(q + 1) * d.c2])
                    .zip(rows.chunks_exact(d.o))
                {
                    let delta = a - b;
                    if delta != 0.0 {
                        for (yo, &w) in y.iter_mut().zip(wr) {
                            *yo += delta * w;
                        }
                    }
                }
            }
        }

        /// Back to the background after an image.
        #[inline(always)]
        fn reset(&mut self, d: Dims, bg: &Background) {
            for &r in &self.nb1 {
                self.a1[r * d.c1..(r + 1) * d.c1].copy_from_slice(&bg.a1[r * d.c1..(r + 1) * d.c1]);
                self.in1[r] = false;
            }
            for &q in &self.nb2 {
                self.in2[q] = false;
            }
            self.nb1.clear();
            self.nb2.clear();
        }

        /// Backward from one second-layer pixel `q` given its features' gradient `g2`
        /// (ReLU-masked) and its depthwise output `d2`, reading the first layer from `a1`:
        /// pointwise 2's and depthwise 2's gradients into `acc`, the first layer's output
        /// gradient into `ga1`.
        #[inline(always)]
        fn back_pixel2(&mut self, wt: &Weights, q: usize, g2: &[f32], d2: &[f32], acc: &mut [f32]) {
            let d = wt.d;
            let ((h1, w1), w2) = (d.side1(), d.side2().1);
            let [dw2_g, db2_g, pw2_g, pb2_g] = conv_blocks(d, acc, [4, 5, 6, 7]);
            let (pw2, _) = wt.pw2();
            for (&s, gr) in d2.iter().zip(pw2_g.chunks_exact_mut(d.c2)) {
                for (a, &g) in gr.iter_mut().zip(g2) {
                    *a += s * g;
                }
            }
            for (a, &g) in pb2_g.iter_mut().zip(g2) {
                *a += g;
            }
            // The depthwise output's gradient.
            let gd2 = &mut self.t1;
            for (a, wr) in gd2.iter_mut().zip(pw2.chunks_exact(d.c2)) {
                *a = dot(wr, g2);
            }
            for (a, &g) in db2_g.iter_mut().zip(gd2.iter()) {
                *a += g;
            }
            let (taps, _) = wt.dw2();
            let (u, v) = (q / w2, q % w2);
            for dy in 0..3 {
                let r = 2 * u + dy;
                if r == 0 || r > h1 {
                    continue;
                }
                for dx in 0..3 {
                    let c = 2 * v + dx;
                    if c == 0 || c > w1 {
                        continue;
                    }
                    let p = (r - 1) * w1 + c - 1;
                    let tap = (3 * dy + dx) * d.c1;
                    let a1 = &self.a1[p * d.c1..(p + 1) * d.c1];
                    let ga = &mut self.ga1[p * d.c1..(p + 1) * d.c1];
                    let tg = &mut dw2_g[tap..tap + d.c1];
                    crate::simd::mul_add(tg, a1, gd2);
                    crate::simd::mul_add(ga, &taps[tap..tap + d.c1], gd2);
                    if !self.touched[p] {
                        self.touched[p] = true;
                        self.nt.push(p);
                    }
                }
            }
        }

        /// Backward through the first layer from the gradient field `ga1` at the touched
        /// pixels (`x`: the image, `None` for the empty one); clears `ga1`.
        #[inline(always)]
        fn back_layer1(&mut self, wt: &Weights, x: Option<&[f32]>, acc: &mut [f32]) {
            let d = wt.d;
            let w1 = d.side1().1;
            let [dw1_g, db1_g, pw1_g, pb1_g] = conv_blocks(d, acc, [0, 1, 2, 3]);
            let (pw1, _) = wt.pw1();
            for &p in &self.nt {
                let (u, v) = (p / w1, p % w1);
                let ga = &mut self.ga1[p * d.c1..(p + 1) * d.c1];
                let a1 = &self.a1[p * d.c1..(p + 1) * d.c1];
                for (g, &a) in ga.iter_mut().zip(a1) {
                    if a <= 0.0 {
                        *g = 0.0;
                    }
                }
                depthwise_at(x, [d.h, d.w], wt.dw1(), (u, v), &mut self.t0);
                for (&s, gr) in self.t0.iter().zip(pw1_g.chunks_exact_mut(d.c1)) {
                    for (a, &g) in gr.iter_mut().zip(ga.iter()) {
                        *a += s * g;
                    }
                }
                for (a, &g) in pb1_g.iter_mut().zip(ga.iter()) {
                    *a += g;
                }
                // The depthwise output's gradient, then its taps' and bias's.
                let gd1 = &mut self.t0;
                for (a, wr) in gd1.iter_mut().zip(pw1.chunks_exact(d.c1)) {
                    *a = dot(wr, ga);
                }
                for (a, &g) in db1_g.iter_mut().zip(gd1.iter()) {
                    *a += g;
                }
                if let Some(x) = x {
                    for dy in 0..3 {
                        let r = 2 * u + dy;
                        if r == 0 || r > d.h {
                            continue;
                        }
                        for dx in 0..3 {
                            let c = 2 * v + dx;
                            if c == 0 || c > d.w {
                                continue;
                            }
                            let at = ((r - 1) * d.w + c - 1) * d.c0;
                            let tap = (3 * dy + dx) * d.c0;
                            for ch in 0..d.c0 {
                                dw1_g[tap + ch] += x[at + ch] * gd1[ch];
                            }
                        }
                    }
                }
                ga.fill(0.0);
                self.touched[p] = false;
            }
            self.nt.clear();
        }
    }

    /// The gradient blocks `ks` (indices into [`Dims::param_lens`], all below 8) of a task's
    /// packed conv gradients.
    fn conv_blocks<'s, const N: usize>(
        d: Dims,
        acc: &'s mut [f32],
        ks: [usize; N],
    ) -> [&'s mut [f32]; N] {
        let lens = d.param_lens();
        let mut rest = acc;
        let mut out: Vec<&'s mut [f32]> = Vec::with_capacity(N);
        for (k, &len) in lens[..8].iter().enumerate() {
            let (head, tail) = rest.split_at_mut(len);
            rest = tail;
            if ks.contains(&k) {
                out.push(head);
            }
        }
        out.try_into()
            .unwrap_or_else(|_| unreachable!("ks are distinct and below 8"))
    }

    /// The branch's output `[b, o]` (after the ReLU) for a batch `x: [b, h, w, c0]`.
    pub fn forward(x: &[f32], wt: &Weights) -> Vec<f32> {
        let d = wt.d;
        let li = d.input();
        let b = x.len().checked_div(li).unwrap_or(0);
        let mut z = vec![0.0f32; b * d.o];
        if z.is_empty() {
            return z;
        }
        let bg = Background::new(wt);
        z.par_chunks_mut(IMAGES * d.o)
            .zip(x.par_chunks(IMAGES * li))
            .for_each_init(
                || Scratch::new(d, &bg),
                |s, (zt, xt)| forward_task(s, xt, zt, wt, &bg),
            );
        z
    }

    crate::simd::wide! {
        fn forward_task(s: &mut Scratch, xt: &[f32], zt: &mut [f32], wt: &Weights, bg: &Background) {
            let d = wt.d;
            for (zb, xb) in zt.chunks_exact_mut(d.o).zip(xt.chunks_exact(d.input())) {
                s.forward(xb, wt, bg, zb);
                s.reset(d, bg);
                for a in zb.iter_mut() {
                    *a = a.max(0.0);
                }
            }
        }
    }

    crate::simd::wide! {
        #[allow(clippy::too_many_arguments)]
        fn backward_task(
            s: &mut Scratch,
            y: &mut [f32],
            g2: &mut [f32],
            t: usize,
            xt: &[f32],
            gt: &[f32],
            wt: &Weights,
            bg: &Background,
        ) -> TaskGrads {
            let d = wt.d;
            let (li, o) = (d.input(), d.o);
            let wd = wt.dense().0;
            let mut tg = TaskGrads {
                conv: vec![0.0; d.conv_len()],
                pixels: Vec::new(),
                deltas: Vec::new(),
            };
            for (k, (xb, gb)) in xt.chunks_exact(li).zip(gt.chunks_exact(o)).enumerate() {
                s.forward(xb, wt, bg, y);
                let nb2 = std::mem::take(&mut s.nb2);
                let (d2, a2) = (std::mem::take(&mut s.d2), std::mem::take(&mut s.a2));
                for (j, &q) in nb2.iter().enumerate() {
                    let aq = &a2[j * d.c2..(j + 1) * d.c2];
                    tg.pixels.push((t * IMAGES + k, q));
                    tg.deltas
                        .extend(aq.iter().zip(&bg.a2[q * d.c2..]).map(|(&a, &b)| a - b));
                    let rows = &wd[q * d.c2 * o..(q + 1) * d.c2 * o];
                    for ((gc, wr), &a) in g2.iter_mut().zip(rows.chunks_exact(o)).zip(aq) {
                        *gc = if a > 0.0 { dot(wr, gb) } else { 0.0 };
                    }
                    s.back_pixel2(wt, q, g2, &d2[j * d.c1..(j + 1) * d.c1], &mut tg.conv);
                }
                s.back_layer1(wt, Some(xb), &mut tg.conv);
                (s.nb2, s.d2, s.a2) = (nb2, d2, a2);
                s.reset(d, bg);
            }
            tg
        }
    }

    crate::simd::wide! {
        /// Feature pixel `q`'s rows of the dense weight's gradient (`gw`) and the empty
        /// image's features' gradient there (`gq`), from the images that differ at `q` (`at`:
        /// image, features' difference).
        #[allow(clippy::too_many_arguments)]
        fn pixel_grads(
            q: usize,
            gw: &mut [f32],
            gq: &mut [f32],
            at: &[(usize, &[f32])],
            g_sum: &[f32],
            gy: &[f32],
            wt: &Weights,
            bg: &Background,
        ) {
            let (d, o) = (wt.d, wt.d.o);
            let wd = wt.dense().0;
            let mut u = g_sum.to_vec();
            for &(img, _) in at {
                for (a, &v) in u.iter_mut().zip(&gy[img * o..(img + 1) * o]) {
                    *a -= v;
                }
            }
            let a2 = &bg.a2[q * d.c2..(q + 1) * d.c2];
            let rows = &wd[q * d.c2 * o..(q + 1) * d.c2 * o];
            for (c, (gr, wr)) in gw.chunks_exact_mut(o).zip(rows.chunks_exact(o)).enumerate() {
                for (a, &v) in gr.iter_mut().zip(g_sum) {
                    *a = a2[c] * v;
                }
                for &(img, delta) in at {
                    if delta[c] != 0.0 {
                        for (a, &v) in gr.iter_mut().zip(&gy[img * o..(img + 1) * o]) {
                            *a += delta[c] * v;
                        }
                    }
                }
                gq[c] = if a2[c] > 0.0 { dot(wr, &u) } else { 0.0 };
            }
        }
    }

    crate::simd::wide! {
        /// The empty image's backward from its features' gradient `g_bg`: the conv
        /// parameters' gradients, packed.
        fn background_backward(wt: &Weights, bg: &Background, g_bg: &[f32]) -> Vec<f32> {
            let d = wt.d;
            let mut conv = vec![0.0f32; d.conv_len()];
            let mut s = Scratch::new(d, bg);
            let (h2, w2) = d.side2();
            for q in 0..h2 * w2 {
                let d2 = &bg.d2[q * d.c1..(q + 1) * d.c1];
                s.back_pixel2(wt, q, &g_bg[q * d.c2..(q + 1) * d.c2], d2, &mut conv);
            }
            s.back_layer1(wt, None, &mut conv);
            conv
        }
    }

    /// One task's share of the backward: its conv gradients, and for every (image, feature
    /// pixel) that differs from the background, the pixel and the features' difference.
    struct TaskGrads {
        conv: Vec<f32>,
        pixels: Vec<(usize, usize)>,
        deltas: Vec<f32>,
    }

    /// From the input `x`, the output `z` and the output's gradient `g`: the ten parameters'
    /// gradients packed in [`Dims::param_lens`]' order.
    pub fn backward(x: &[f32], z: &[f32], g: &[f32], wt: &Weights) -> Vec<f32> {
        let d = wt.d;
        let (li, o) = (d.input(), d.o);
        let (h2, w2) = d.side2();
        let n2 = h2 * w2;
        // The output ReLU's mask.
        let gy: Vec<f32> = g
            .iter()
            .zip(z)
            .map(|(&g, &z)| if z > 0.0 { g } else { 0.0 })
            .collect();
        let bg = Background::new(wt);
        let tasks: Vec<TaskGrads> = x
            .par_chunks(IMAGES * li)
            .zip(gy.par_chunks(IMAGES * o))
            .enumerate()
            .map_init(
                || (Scratch::new(d, &bg), vec![0.0f32; o], vec![0.0f32; d.c2]),
                |(s, y, g2), (t, (xt, gt))| backward_task(s, y, g2, t, xt, gt, wt, &bg),
            )
            .collect();
        // The summed output gradient, and by feature pixel the images that differ there.
        let mut g_sum = vec![0.0f32; o];
        for gb in gy.chunks_exact(o) {
            for (a, &v) in g_sum.iter_mut().zip(gb) {
                *a += v;
            }
        }
        let mut at_pixel: Vec<Vec<(usize, &[f32])>> = vec![Vec::new(); n2];
        for tg in &tasks {
            for (&(img, q), delta) in tg.pixels.iter().zip(tg.deltas.chunks_exact(d.c2)) {
                at_pixel[q].push((img, delta));
            }
        }
        // Per feature pixel: the dense weight's gradient rows, and the empty image's features'
        // gradient from the output gradient summed over the images that are background there.
        let mut g_wd = vec![0.0f32; d.features() * o];
        let mut g_bg = vec![0.0f32; n2 * d.c2];
        g_wd.par_chunks_mut(d.c2 * o)
            .zip(g_bg.par_chunks_mut(d.c2))
            .enumerate()
            .for_each(|(q, (gw, gq))| pixel_grads(q, gw, gq, &at_pixel[q], &g_sum, &gy, wt, &bg));
        // The empty image's backward with those gradients.
        let conv_bg = background_backward(wt, &bg, &g_bg);
        let partial: Vec<Vec<f32>> = tasks.into_iter().map(|t| t.conv).collect();
        let mut conv = crate::sum_in_order(&partial, d.conv_len());
        for (a, &v) in conv.iter_mut().zip(&conv_bg) {
            *a += v;
        }
        [conv, g_wd, g_sum].concat()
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

    /// The branch and its backward; the ten parameters in [`kernel::Weights::new`]'s order.
    #[backend_extension(Flex, Autodiff)]
    pub trait ImageBranchOps: Backend {
        #[allow(clippy::too_many_arguments)]
        fn image_branch(
            x: FloatTensor<Self>,
            w1: FloatTensor<Self>,
            b1: FloatTensor<Self>,
            w2: FloatTensor<Self>,
            b2: FloatTensor<Self>,
            w3: FloatTensor<Self>,
            b3: FloatTensor<Self>,
            w4: FloatTensor<Self>,
            b4: FloatTensor<Self>,
            wd: FloatTensor<Self>,
            bd: FloatTensor<Self>,
        ) -> FloatTensor<Self>;
        /// The parameters' packed gradients (`[n, 1]`, see [`kernel::backward`]) from the
        /// input, the parameters, the output and the output's gradient.
        #[allow(clippy::too_many_arguments)]
        fn image_branch_backward(
            x: FloatTensor<Self>,
            w1: FloatTensor<Self>,
            b1: FloatTensor<Self>,
            w2: FloatTensor<Self>,
            b2: FloatTensor<Self>,
            w3: FloatTensor<Self>,
            b3: FloatTensor<Self>,
            w4: FloatTensor<Self>,
            b4: FloatTensor<Self>,
            wd: FloatTensor<Self>,
            bd: FloatTensor<Self>,
            z: FloatTensor<Self>,
            grad: FloatTensor<Self>,
        ) -> FloatTensor<Self>;
    }

    fn with_weights<R>(x: &FlexTensor, p: [&FlexTensor; 10], f: impl FnOnce(&Weights) -> R) -> R {
        let s = x.shape();
        assert_eq!(s.num_dims(), 4, "image branch input must be [B, H, W, C]");
        assert!(
            s[1].is_multiple_of(4) && s[2].is_multiple_of(4),
            "the image branch needs sides divisible by 4"
        );
        let d = Dims {
            h: s[1],
            w: s[2],
            c0: s[3],
            c1: p[2].shape()[1],
            c2: p[6].shape()[1],
            o: p[8].shape()[1],
        };
        let v = p.map(f32s);
        f(&Weights::new(d, std::array::from_fn(|i| &*v[i])))
    }

    impl ImageBranchOps for Flex {
        fn image_branch(
            x: FlexTensor,
            w1: FlexTensor,
            b1: FlexTensor,
            w2: FlexTensor,
            b2: FlexTensor,
            w3: FlexTensor,
            b3: FlexTensor,
            w4: FlexTensor,
            b4: FlexTensor,
            wd: FlexTensor,
            bd: FlexTensor,
        ) -> FlexTensor {
            let n = x.shape()[0];
            let p = [&w1, &b1, &w2, &b2, &w3, &b3, &w4, &b4, &wd, &bd];
            with_weights(&x, p, |wt| {
                flex(kernel::forward(&f32s(&x), wt), vec![n, wt.d.o])
            })
        }
        fn image_branch_backward(
            x: FlexTensor,
            w1: FlexTensor,
            b1: FlexTensor,
            w2: FlexTensor,
            b2: FlexTensor,
            w3: FlexTensor,
            b3: FlexTensor,
            w4: FlexTensor,
            b4: FlexTensor,
            wd: FlexTensor,
            bd: FlexTensor,
            z: FlexTensor,
            grad: FlexTensor,
        ) -> FlexTensor {
            let p = [&w1, &b1, &w2, &b2, &w3, &b3, &w4, &b4, &wd, &bd];
            let gw = with_weights(&x, p, |wt| {
                kernel::backward(&f32s(&x), &f32s(&z), &f32s(&grad), wt)
            });
            let n = gw.len();
            flex(gw, vec![n, 1])
        }
    }

    #[derive(Debug)]
    struct ImageBranchBackward;

    impl<B: Backend + ImageBranchOps> Backward<B, 11> for ImageBranchBackward {
        /// The input, the ten parameters and the output.
        type State = (FloatTensor<B>, Vec<FloatTensor<B>>, FloatTensor<B>);

        fn backward(self, ops: Ops<Self::State, 11>, grads: &mut Gradients, _: &mut Checkpointer) {
            let grad = grads.consume::<B>(&ops.node);
            let (x, p, z) = ops.state;
            let shapes: Vec<Vec<usize>> = p.iter().map(|t| t.shape().to_vec()).collect();
            let [w1, b1, w2, b2, w3, b3, w4, b4, wd, bd]: [FloatTensor<B>; 10] =
                p.try_into().expect("ten parameters");
            let [node_x, params @ ..] = ops.parents;
            assert!(
                node_x.is_none(),
                "the image branch passes no gradient to its image"
            );
            let gw = B::image_branch_backward(x, w1, b1, w2, b2, w3, b3, w4, b4, wd, bd, z, grad);
            let mut at = 0;
            for (node, shape) in params.into_iter().zip(shapes) {
                let len = shape.iter().product::<usize>();
                register_rows::<B>(grads, node.map(|n| n.id), &gw, at..at + len, &shape);
                at += len;
            }
        }
    }

    impl<B: Backend + ImageBranchOps, C: CheckpointStrategy> ImageBranchOps for Autodiff<B, C> {
        fn image_branch(
            x: FloatTensor<Self>,
            w1: FloatTensor<Self>,
            b1: FloatTensor<Self>,
            w2: FloatTensor<Self>,
            b2: FloatTensor<Self>,
            w3: FloatTensor<Self>,
            b3: FloatTensor<Self>,
            w4: FloatTensor<Self>,
            b4: FloatTensor<Self>,
            wd: FloatTensor<Self>,
            bd: FloatTensor<Self>,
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
                wd.node(),
                bd.node(),
            ];
            let xp = x.into_primitive();
            let p: Vec<FloatTensor<B>> = [w1, b1, w2, b2, w3, b3, w4, b4, wd, bd]
                .into_iter()
                .map(|t| t.into_primitive())
                .collect();
            let run = |xp: FloatTensor<B>, p: &[FloatTensor<B>]| {
                let [w1, b1, w2, b2, w3, b3, w4, b4, wd, bd]: [FloatTensor<B>; 10] =
                    std::array::from_fn(|i| p[i].clone());
                B::image_branch(xp, w1, b1, w2, b2, w3, b3, w4, b4, wd, bd)
            };
            match ImageBranchBackward
                .prepare::<C>(nodes)
                .compute_bound()
                .stateful()
            {
                OpsKind::Tracked(prep) => {
                    let z = run(xp.clone(), &p);
                    prep.finish((xp, p, z.clone()), z)
                }
                OpsKind::UnTracked(prep) => prep.finish(run(xp, &p)),
            }
        }
        fn image_branch_backward(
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
            _: FloatTensor<Self>,
            _: FloatTensor<Self>,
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

    /// An image batch as the environment draws them: empty sea, single vessels (one at each
    /// corner and edge, where the padding matters), a coastline block, and one image dense
    /// with values everywhere.
    fn images(b: usize, h: usize, w: usize, c: usize) -> Vec<f32> {
        let mut x = vec![0.0f32; b * h * w * c];
        let dense = values(h * w * c, 7);
        let put = |x: &mut [f32], n: usize, i: usize, j: usize, v: [f32; 3]| {
            for ch in 0..c {
                x[((n * h + i) * w + j) * c + ch] = v[ch % 3];
            }
        };
        for n in 0..b {
            match n % 6 {
                0 => {}
                1 => put(&mut x, n, 0, 0, [1.0, 0.4, 0.9]),
                2 => {
                    put(&mut x, n, h - 1, w - 1, [1.0, 0.2, 0.1]);
                    put(&mut x, n, 3, 5 % w, [1.0, 0.0, 0.5]);
                    put(&mut x, n, 0, w / 2 + 1, [0.5, 0.7, 0.0]);
                }
                3 => {
                    for i in h / 2..h {
                        for j in 0..(w / 3 + i - h / 2).min(w) {
                            put(&mut x, n, i, j, [1.0, 0.0, 0.0]);
                        }
                    }
                }
                4 => put(&mut x, n, h / 2 + 1, 1, [0.0, 0.0, -0.6]),
                _ => {
                    let img = &mut x[n * h * w * c..(n + 1) * h * w * c];
                    img.copy_from_slice(&dense);
                }
            }
        }
        x
    }

    /// Output and every parameter's gradient agree with burn's autodiff through the composed
    /// layers, over more images than one task, with ReLUs that cut at every layer.
    #[test]
    fn matches_autodiff_of_the_composed_layers() {
        check(3, 4, 5, 6, 8, 12);
        check(3, 16, 32, 64, 16, 16);
    }

    fn check(c0: usize, c1: usize, c2: usize, o: usize, h: usize, w: usize) {
        let dev = crate::device().autodiff();
        let b = 2 * IMAGES + 3;
        let f = (h / 4) * (w / 4) * c2;
        let shapes: [Vec<usize>; 10] = [
            vec![9, c0],
            vec![c0],
            vec![c0, c1],
            vec![c1],
            vec![9, c1],
            vec![c1],
            vec![c1, c2],
            vec![c2],
            vec![f, o],
            vec![o],
        ];
        let xv = images(b, h, w, c0);
        let pv: Vec<Vec<f32>> = shapes
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let scale = if k == 8 { 0.2 } else { 1.0 };
                values(s.iter().product(), 2 + k)
                    .iter()
                    .map(|v| v * scale)
                    .collect()
            })
            .collect();
        let r = values(b * o, 11);
        type Branch =
            fn(Tensor<4>, [(Tensor<2>, Tensor<1>); 4], (Tensor<2>, Tensor<1>)) -> Tensor<2>;
        let run = |f: Branch| {
            let x = Tensor::<4>::from_data(TensorData::new(xv.clone(), [b, h, w, c0]), &dev);
            let p: Vec<Tensor<2>> = (0..10)
                .map(|k| {
                    let s = &shapes[k];
                    let s2 = if s.len() == 2 {
                        s.clone()
                    } else {
                        vec![1, s[0]]
                    };
                    Tensor::<2>::from_data(TensorData::new(pv[k].clone(), s2), &dev).require_grad()
                })
                .collect();
            let bias = |k: usize| p[k].clone().flatten::<1>(0, 1);
            let convs = std::array::from_fn(|l| (p[2 * l].clone(), bias(2 * l + 1)));
            let z = f(x, convs, (p[8].clone(), bias(9)));
            let zv = crate::tensor::to_vec(z.clone());
            let rt = Tensor::<2>::from_data(TensorData::new(r.clone(), [b, o]), &dev);
            let grads = (z * rt).sum().backward();
            let mut out = vec![zv];
            for t in &p {
                out.push(crate::tensor::to_vec(t.grad(&grads).expect("grad")));
            }
            out
        };
        let (fast, slow) = (run(image_branch), run(composed));
        assert!(fast[0].contains(&0.0) && fast[0].iter().any(|&v| v > 0.0));
        let names = [
            "output", "dw1 w", "dw1 b", "pw1 w", "pw1 b", "dw2 w", "dw2 b", "pw2 w", "pw2 b",
            "dense w", "dense b",
        ];
        for (k, s) in slow.iter().enumerate().skip(1) {
            assert!(s.iter().any(|&v| v != 0.0), "{} has a gradient", names[k]);
        }
        let pairs: Vec<(&str, &Vec<f32>, &Vec<f32>)> = names
            .iter()
            .zip(fast.iter().zip(&slow))
            .map(|(n, (f, s))| (*n, f, s))
            .collect();
        assert_close(&format!("image branch {c0}-{c1}-{c2}-{o}"), &pairs, 2e-3);
    }
}
