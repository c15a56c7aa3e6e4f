//! The paper's actor and critic networks (docs/design/spec.md section 6): the traffic image through two
//! depthwise-separable convolutions, the state through two dense layers, concatenated, one tanh
//! layer, then the head. Sizes are the defaults: depthwise 3×3 stride 2 → pointwise 16,
//! ReLU, depthwise 3×3 stride 2 → pointwise 32, ReLU, flatten (32×16×16 for a 64-pixel image)
//! → 64; state → 64 → 64; concat → 64 tanh. Environments without an image use the state branch
//! alone. The image branch runs channels-last with its own depthwise and pointwise layers
//! (see [`Depthwise`] and [`Pointwise`] for why), and in training as one operation that skips
//! the empty sea ([`ImageBranch::forward`]).

use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Tensor};

/// Layer sizes of the trunk.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NetConfig {
    pub state_dim: usize,
    /// `[channels, height, width]` of the image, if the observation has one.
    pub image: Option<[usize; 3]>,
    pub conv1_channels: usize,
    pub conv2_channels: usize,
    pub hidden: usize,
}

impl NetConfig {
    /// One unit everywhere: the stand-in module that holds an optimiser's slot while the real
    /// one is being stepped.
    pub fn tiny() -> Self {
        Self {
            state_dim: 1,
            image: None,
            conv1_channels: 1,
            conv2_channels: 1,
            hidden: 1,
        }
    }

    pub fn new(state_dim: usize, image: Option<[usize; 3]>) -> Self {
        Self {
            state_dim,
            image,
            conv1_channels: 16,
            conv2_channels: 32,
            hidden: 64,
        }
    }
}

/// A 1×1 convolution on channels-last `[B, H, W, C]` data: one matrix product
/// `[B·H·W, C] · [C, O]`. burn's general convolution (im2col through conv3d plus layout copies)
/// spent most of the update on these.
#[derive(Module, Debug)]
pub struct Pointwise {
    /// `[C, O]`.
    pub weight: Param<Tensor<2>>,
    pub bias: Param<Tensor<1>>,
}

impl Pointwise {
    fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        // Conv2d's default: uniform in ±1/√fan_in for weights and bias.
        let bound = 1.0 / (c_in as f64).sqrt();
        let dist = burn::tensor::Distribution::Uniform(-bound, bound);
        Self {
            weight: Param::from_tensor(Tensor::random([c_in, c_out], dist, device)),
            bias: Param::from_tensor(Tensor::random([c_out], dist, device)),
        }
    }
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let [b, h, w, c] = x.dims();
        let o = self.weight.dims()[1];
        let y = x.reshape([b * h * w, c]).matmul(self.weight.val());
        (y + self.bias.val().unsqueeze_dim(0)).reshape([b, h, w, o])
    }

    /// `relu(forward(x))` as one operation with its own backward ([`seaway_kernels::pointwise`]).
    pub fn forward_relu(&self, x: Tensor<4>) -> Tensor<4> {
        let [b, h, w, c] = x.dims();
        let o = self.weight.dims()[1];
        let y = seaway_kernels::pointwise::pointwise_relu(
            x.reshape([b * h * w, c]),
            self.weight.val(),
            self.bias.val(),
        );
        y.reshape([b, h, w, o])
    }
}

/// A depthwise 3×3 convolution with stride 2 and padding 1 on channels-last `[B, H, W, C]`
/// data (H and W even): one burn operation with its own backward ([`seaway_kernels::depthwise`]), the
/// channel axis innermost for the arithmetic.
#[derive(Module, Debug)]
pub struct Depthwise {
    /// `[9, C]`: tap `3·dy + dx`.
    pub weight: Param<Tensor<2>>,
    pub bias: Param<Tensor<1>>,
}

impl Depthwise {
    fn new(c: usize, device: &Device) -> Self {
        // Conv2d's default for a depthwise 3×3: fan_in = 9.
        let dist = burn::tensor::Distribution::Uniform(-1.0 / 3.0, 1.0 / 3.0);
        Self {
            weight: Param::from_tensor(Tensor::random([9, c], dist, device)),
            bias: Param::from_tensor(Tensor::random([c], dist, device)),
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        seaway_kernels::depthwise::depthwise3x3s2(x, self.weight.val(), self.bias.val())
    }
}

/// Depthwise 3×3 (stride 2, padding 1) then pointwise 1×1, channels-last.
#[derive(Module, Debug)]
pub struct SeparableConv {
    pub depthwise: Depthwise,
    pub pointwise: Pointwise,
}

impl SeparableConv {
    fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        Self {
            depthwise: Depthwise::new(c_in, device),
            pointwise: Pointwise::new(c_in, c_out, device),
        }
    }
    /// The layer on its own (the trunk runs both as one, [`ImageBranch::convs`]).
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        self.pointwise.forward_relu(self.depthwise.forward(x))
    }
}

#[derive(Module, Debug)]
pub struct ImageBranch {
    pub conv1: SeparableConv,
    pub conv2: SeparableConv,
    pub dense: Linear,
}

impl ImageBranch {
    fn conv_layers(&self) -> [(Tensor<2>, Tensor<1>); 4] {
        let layer = |d: &Depthwise, p: &Pointwise| {
            [
                (d.weight.val(), d.bias.val()),
                (p.weight.val(), p.bias.val()),
            ]
        };
        let [l1, l2] = layer(&self.conv1.depthwise, &self.conv1.pointwise);
        let [l3, l4] = layer(&self.conv2.depthwise, &self.conv2.pointwise);
        [l1, l2, l3, l4]
    }

    /// Both separable convolutions, with their ReLUs, as one operation
    /// ([`seaway_kernels::conv_pair`]: image by image, in cache).
    pub fn convs(&self, img: Tensor<4>) -> Tensor<4> {
        seaway_kernels::conv_pair::conv_pair(img, self.conv_layers())
    }

    /// The branch's `[B, hidden]` feature: the convolutions, flattened, then the dense layer
    /// and its ReLU, as one operation that computes only where the image is not empty sea
    /// ([`seaway_kernels::image_branch`]; the image takes no gradient).
    pub fn forward(&self, img: Tensor<4>) -> Tensor<2> {
        match &self.dense.bias {
            Some(bias) => seaway_kernels::image_branch::image_branch(
                img,
                self.conv_layers(),
                (self.dense.weight.val(), bias.val()),
            ),
            None => {
                let x: Tensor<2> = self.convs(img).flatten(1, 3);
                burn::tensor::activation::relu(self.dense.forward(x))
            }
        }
    }
}

/// State and image in, a `hidden`-wide feature out.
#[derive(Module, Debug)]
pub struct Trunk {
    pub image: Option<ImageBranch>,
    pub state1: Linear,
    pub state2: Linear,
    pub joint: Linear,
}

impl Trunk {
    pub fn new(c: &NetConfig, device: &Device) -> Self {
        let h = c.hidden;
        let image = c.image.map(|[ch, hh, ww]| {
            assert!(
                hh % 4 == 0 && ww % 4 == 0,
                "the image branch needs sides divisible by 4 (two stride-2 layers), got {hh}×{ww}"
            );
            let (oh, ow) = (hh / 4, ww / 4);
            ImageBranch {
                conv1: SeparableConv::new(ch, c.conv1_channels, device),
                conv2: SeparableConv::new(c.conv1_channels, c.conv2_channels, device),
                dense: LinearConfig::new(c.conv2_channels * oh * ow, h).init(device),
            }
        });
        let joint_in = if image.is_some() { 2 * h } else { h };
        Self {
            image,
            state1: LinearConfig::new(c.state_dim, h).init(device),
            state2: LinearConfig::new(h, h).init(device),
            joint: LinearConfig::new(joint_in, h).init(device),
        }
    }

    /// `state` is `[B, state_dim]`; `image` is `[B, H, W, C]` (from [`batch_tensors`]) when the
    /// net has an image branch.
    pub fn forward(&self, state: Tensor<2>, image: Option<Tensor<4>>) -> Tensor<2> {
        use burn::tensor::activation::{relu, tanh};
        let s = relu(self.state2.forward(relu(self.state1.forward(state))));
        let z = match (&self.image, image) {
            (Some(b), Some(img)) => Tensor::cat(vec![s, b.forward(img)], 1),
            _ => s,
        };
        tanh(self.joint.forward(z))
    }
}

/// The Gaussian policy: a mean per action dimension (in the unit box, before clipping) and a
/// learned, state-independent log standard deviation.
#[derive(Module, Debug)]
pub struct Actor {
    pub trunk: Trunk,
    pub mean: Linear,
    pub log_std: Param<Tensor<1>>,
}

impl Actor {
    pub fn new(c: &NetConfig, action_dim: usize, log_std0: f32, device: &Device) -> Self {
        Self {
            trunk: Trunk::new(c, device),
            mean: LinearConfig::new(c.hidden, action_dim).init(device),
            log_std: Param::from_tensor(Tensor::full([action_dim], log_std0, device)),
        }
    }
    pub fn forward(&self, state: Tensor<2>, image: Option<Tensor<4>>) -> Tensor<2> {
        self.mean.forward(self.trunk.forward(state, image))
    }
}

/// The value function.
#[derive(Module, Debug)]
pub struct Critic {
    pub trunk: Trunk,
    pub value: Linear,
}

impl Critic {
    pub fn new(c: &NetConfig, device: &Device) -> Self {
        Self {
            trunk: Trunk::new(c, device),
            value: LinearConfig::new(c.hidden, 1).init(device),
        }
    }
    /// `[B]` values.
    pub fn forward(&self, state: Tensor<2>, image: Option<Tensor<4>>) -> Tensor<1> {
        self.value
            .forward(self.trunk.forward(state, image))
            .flatten(0, 1)
    }
}

/// Actor and critic, each with its own trunk, trained by one optimizer.
#[derive(Module, Debug)]
pub struct ActorCritic {
    pub actor: Actor,
    pub critic: Critic,
}

/// Builds `[B, D]` state and `[B, H, W, C]` (channels-last) image tensors from flat batches;
/// the environment's images are channel-major (`[B][C][H][W]`) and are transposed here, on
/// the way in, for the channels-last convolutions.
pub fn batch_tensors(
    c: &NetConfig,
    states: Vec<f32>,
    images: Vec<f32>,
    device: &Device,
) -> (Tensor<2>, Option<Tensor<4>>) {
    let mut hwc = Vec::new();
    append_channels_last(c, &images, &mut hwc);
    tensors_hwc(c, states, hwc, device)
}

/// Appends the environment's channel-major images (`[B][C][H][W]`) to `out` channels-last
/// (`[B][H][W][C]`), as the image branch reads them; nothing for a net without an image.
pub fn append_channels_last(c: &NetConfig, images: &[f32], out: &mut Vec<f32>) {
    let Some([ch, h, w]) = c.image else {
        return;
    };
    let plane = h * w;
    let start = out.len();
    out.resize(start + images.len(), 0.0);
    for (src, dst) in images
        .chunks_exact(ch * plane)
        .zip(out[start..].chunks_exact_mut(ch * plane))
    {
        for (k, chan) in src.chunks_exact(plane).enumerate() {
            for (p, &v) in chan.iter().enumerate() {
                // Most pixels are empty sea.
                if v != 0.0 {
                    dst[p * ch + k] = v;
                }
            }
        }
    }
}

/// [`batch_tensors`] for images already channels-last ([`append_channels_last`]).
pub fn tensors_hwc(
    c: &NetConfig,
    states: Vec<f32>,
    images_hwc: Vec<f32>,
    device: &Device,
) -> (Tensor<2>, Option<Tensor<4>>) {
    let b = states.len() / c.state_dim.max(1);
    let s = Tensor::from_data(
        burn::tensor::TensorData::new(states, [b, c.state_dim]),
        device,
    );
    let i = c.image.map(|[ch, h, w]| {
        Tensor::from_data(
            burn::tensor::TensorData::new(images_hwc, [b, h, w, ch]),
            device,
        )
    });
    (s, i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;
    use seaway_kernels::tensor::to_vec;

    /// Direct loops: y[b,i,j,c] = bias[c] + Σ_{dy,dx} w[3dy+dx, c] · x[b, 2i+dy−1, 2j+dx−1, c].
    fn depthwise_naive(x: &[f32], [b, h, w, c]: [usize; 4], wt: &[f32], bias: &[f32]) -> Vec<f32> {
        let (h2, w2) = (h / 2, w / 2);
        let mut y = vec![0f32; b * h2 * w2 * c];
        for n in 0..b {
            for i in 0..h2 {
                for j in 0..w2 {
                    for ch in 0..c {
                        let mut acc = bias[ch];
                        for dy in 0..3 {
                            for dx in 0..3 {
                                let (r, q) = (2 * i + dy, 2 * j + dx);
                                if r == 0 || q == 0 || r > h || q > w {
                                    continue;
                                }
                                let (r, q) = (r - 1, q - 1);
                                acc +=
                                    wt[(3 * dy + dx) * c + ch] * x[((n * h + r) * w + q) * c + ch];
                            }
                        }
                        y[((n * h2 + i) * w2 + j) * c + ch] = acc;
                    }
                }
            }
        }
        y
    }

    #[test]
    fn depthwise_and_pointwise_match_direct_loops() {
        let dev = seaway_kernels::device();
        let dims = [2usize, 8, 6, 3];
        let x: Vec<f32> = (0..dims.iter().product::<usize>())
            .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
            .collect();
        let dw = Depthwise::new(3, &dev);
        let y = to_vec(dw.forward(Tensor::from_data(TensorData::new(x.clone(), dims), &dev)));
        let want = depthwise_naive(&x, dims, &to_vec(dw.weight.val()), &to_vec(dw.bias.val()));
        assert_eq!(y.len(), want.len());
        for (a, b) in y.iter().zip(&want) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }

        let pw = Pointwise::new(3, 4, &dev);
        let y = to_vec(pw.forward(Tensor::from_data(TensorData::new(x.clone(), dims), &dev)));
        let (wt, bias) = (to_vec(pw.weight.val()), to_vec(pw.bias.val()));
        for p in 0..dims[0] * dims[1] * dims[2] {
            for o in 0..4 {
                let want: f32 = bias[o] + (0..3).map(|c| x[p * 3 + c] * wt[c * 4 + o]).sum::<f32>();
                assert!((y[p * 4 + o] - want).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn batch_images_go_channels_last() {
        let dev = seaway_kernels::device();
        let c = NetConfig::new(1, Some([2, 2, 2]));
        // One sample, channel-major: channel 0 = [1 2; 3 4], channel 1 = [5 6; 7 8].
        let img = vec![1., 2., 3., 4., 5., 6., 7., 8.];
        let (_, i) = batch_tensors(&c, vec![0.0], img, &dev);
        assert_eq!(to_vec(i.unwrap()), vec![1., 5., 2., 6., 3., 7., 4., 8.]);
    }
}
