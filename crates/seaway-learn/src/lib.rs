//! seaway-learn: the agents (SPEC.md section 6) and the networks they train, on burn.
//!
//! - [`nets`]: the paper's actor and critic (depthwise-separable convolutions over the traffic
//!   image, dense layers over the state);
//! - [`envs`]: many environment copies stepped in parallel with the curriculum's episode counter;
//! - [`ppo`]: PPO with GAE, the paper's CRL when the curriculum is on.
//!
//! One framework for all learning code: burn, with its pure-Rust `flex` CPU backend by default
//! and its CUDA backend behind the `cuda` feature.

pub mod checkpoint;
pub mod depthwise;
pub mod diffusion;
pub mod dm_infer;
pub mod envs;
pub mod nets;
pub mod offpolicy;
pub mod ppo;
pub mod temporal_conv;
pub mod traffic;
pub mod train;

/// The device learning code runs on: CUDA device 0 with the `cuda` feature, else burn's flex
/// CPU backend.
pub fn device() -> burn::tensor::Device {
    #[cfg(feature = "cuda")]
    {
        burn::tensor::Device::cuda(0)
    }
    #[cfg(not(feature = "cuda"))]
    {
        burn::tensor::Device::flex()
    }
}
