//! The paper's actor and critic networks (SPEC.md section 6): the traffic image through two
//! depthwise-separable convolutions, the state through two dense layers, concatenated, one tanh
//! layer, then the head. Sizes are the defaults: depthwise 3×3 stride 2 → pointwise 16,
//! ReLU, depthwise 3×3 stride 2 → pointwise 32, ReLU, flatten (32×16×16 for a 64-pixel image)
//! → 64; state → 64 → 64; concat → 64 tanh. Environments without an image use the state branch
//! alone.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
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

/// Depthwise 3×3 (stride 2, padding 1) then pointwise 1×1.
#[derive(Module, Debug)]
pub struct SeparableConv {
    pub depthwise: Conv2d,
    pub pointwise: Conv2d,
}

impl SeparableConv {
    fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        Self {
            depthwise: Conv2dConfig::new([c_in, c_in], [3, 3])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .with_groups(c_in)
                .init(device),
            pointwise: Conv2dConfig::new([c_in, c_out], [1, 1]).init(device),
        }
    }
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        burn::tensor::activation::relu(self.pointwise.forward(self.depthwise.forward(x)))
    }
}

#[derive(Module, Debug)]
pub struct ImageBranch {
    pub conv1: SeparableConv,
    pub conv2: SeparableConv,
    pub dense: Linear,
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
            // Two stride-2 convolutions with padding 1 and kernel 3: ⌈n/2⌉ each time.
            let (oh, ow) = (hh.div_ceil(2).div_ceil(2), ww.div_ceil(2).div_ceil(2));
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

    /// `state` is `[B, state_dim]`; `image` is `[B, C, H, W]` when the net has an image branch.
    pub fn forward(&self, state: Tensor<2>, image: Option<Tensor<4>>) -> Tensor<2> {
        use burn::tensor::activation::{relu, tanh};
        let s = relu(self.state2.forward(relu(self.state1.forward(state))));
        let z = match (&self.image, image) {
            (Some(b), Some(img)) => {
                let x = b.conv2.forward(b.conv1.forward(img));
                let x: Tensor<2> = x.flatten(1, 3);
                let x = relu(b.dense.forward(x));
                Tensor::cat(vec![s, x], 1)
            }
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

/// Builds `[B, D]` and `[B, C, H, W]` tensors from flat row-major batches.
pub fn batch_tensors(
    c: &NetConfig,
    states: Vec<f32>,
    images: Vec<f32>,
    device: &Device,
) -> (Tensor<2>, Option<Tensor<4>>) {
    let b = states.len() / c.state_dim.max(1);
    let s = Tensor::from_data(
        burn::tensor::TensorData::new(states, [b, c.state_dim]),
        device,
    );
    let i = c.image.map(|[ch, h, w]| {
        Tensor::from_data(burn::tensor::TensorData::new(images, [b, ch, h, w]), device)
    });
    (s, i)
}

/// A tensor's values as a `Vec<f32>`.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_to_vec::<f32>()
        .expect("f32 tensors hold f32 data")
}
