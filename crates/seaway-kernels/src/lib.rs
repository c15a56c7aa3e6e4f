//! seaway-kernels: the operations of seaway's own that its models run on burn.
//!
//! - [`depthwise`]: the 3×3 stride-2 depthwise convolution on channels-last images (the
//!   agents' image branch), forward and both gradients;
//! - [`pointwise`]: the 1×1 convolution with its bias and ReLU as one matrix product;
//! - [`conv_pair`]: both depthwise-separable convolutions of the image branch as one operation,
//!   image by image in cache;
//! - [`image_branch`]: the whole image branch (both convolutions and the dense layer) as one
//!   operation that computes only off empty sea;
//! - [`temporal_conv`]: the diffusion model's dilated temporal convolution;
//! - [`tensor`]: a tensor's values, and one module's parameters averaged into another's.
//!
//! Each operation is a burn backend extension with CPU kernels (chosen at run time for the
//! machine's SIMD width) and is tested against burn's autodiff of the same layer built from
//! tensor operations, which stay the path on the GPU backend (`cuda` feature).

pub mod conv_pair;
pub mod depthwise;
pub mod image_branch;
pub mod pointwise;
mod simd;
pub mod temporal_conv;
pub mod tensor;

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

/// Per-task partial sums (of `len` values each) added in task order: the kernels' fixed
/// reduction, so that a gradient does not depend on the thread count.
pub(crate) fn sum_in_order(partial: &[Vec<f32>], len: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; len];
    for p in partial {
        for (o, v) in out.iter_mut().zip(p) {
            *o += v;
        }
    }
    out
}

/// Helpers of the kernels' tests against burn's autodiff, for the model crates' tests too.
#[doc(hidden)]
pub mod testing {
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
