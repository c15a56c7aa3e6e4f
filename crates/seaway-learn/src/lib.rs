//! seaway-learn: the agents (docs/design/spec.md section 6) and the networks they train, on burn.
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
pub mod pointwise;
pub mod ppo;
mod simd;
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

/// Helpers of the kernels' tests against burn's autodiff.
#[cfg(test)]
pub(crate) mod testing {
    /// `n` deterministic values in [−1, 1).
    pub fn values(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|i| (((i * 37 + seed * 11) % 101) as f32 / 50.0) - 1.0)
            .collect()
    }

    /// Each named pair of value lists has equal lengths and agrees to `tol`.
    pub fn assert_close(what: &str, pairs: &[(&str, &Vec<f32>, &Vec<f32>)], tol: f32) {
        for (name, p, q) in pairs {
            assert_eq!(p.len(), q.len(), "{name} ({what})");
            for (u, v) in p.iter().zip(q.iter()) {
                assert!((u - v).abs() < tol, "{name} ({what}): {u} vs {v}");
            }
        }
    }
}
