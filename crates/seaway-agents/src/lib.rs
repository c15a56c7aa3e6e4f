//! seaway-agents: the agents (docs/design/spec.md section 6) and the networks they train, on burn.
//!
//! - [`nets`]: the paper's actor and critic (depthwise-separable convolutions over the traffic
//!   image, dense layers over the state), and the trunk the off-policy agents share;
//! - [`ppo`]: PPO with GAE, the paper's CRL when the curriculum is on, and A2C as its
//!   one-epoch, full-batch special case;
//! - [`ddpg`]: DDPG (deterministic actor, Q critic, target networks, Gaussian exploration);
//! - [`bdq`]: the action-branching dueling double DQN of CL-ABDDQN;
//! - [`pilot`]: seaway's navigator, PPO correcting the least-fuel plan;
//! - [`replay`]: the off-policy replay buffer (sparse images) and step bookkeeping;
//! - [`train`]: one [`train::Agent`] over the four algorithms, run folders with checkpoints
//!   and resume, greedy evaluation.
//!
//! One framework for all learning code: burn, with its pure-Rust `flex` CPU backend by default
//! and its CUDA backend behind the `cuda` feature; the convolutions are `seaway-kernels`'.

pub mod bdq;
pub mod ddpg;
pub mod nets;
pub mod pilot;
pub mod ppo;
pub mod replay;
pub mod train;
