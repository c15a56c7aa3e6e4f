//! seaway-traffic-model: the traffic diffusion model (docs/design/spec.md section 4, paper
//! eqs. 2–6), which learns vessel tracks and samples plausible new ones.
//!
//! - [`diffusion`]: the DDPM over T points × (latitude, longitude, SOG): noise schedule, the
//!   temporal-convolution denoiser, training steps, DDPM and DDIM sampling, place conditioning;
//! - [`infer`]: the trained denoiser frozen into plain arrays for fast batched sampling on CPU;
//! - [`model`]: the model folder (config, split, losses, checkpoints, resume) and training into it;
//! - [`sample`]: tracks generated from a model folder, off the land and near the training lanes.
//!
//! Built on burn like the agents; the temporal convolution is `seaway-kernels`'.

pub mod diffusion;
pub mod infer;
pub mod model;
pub mod sample;
