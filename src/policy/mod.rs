//! The Beta policy: networks (Section III-B), the Beta distribution (eq. 8), observation
//! normalisation, policy files (safetensors) and the deterministic flight controller.
//!
//! - [`float`]: the network element type (f32 for training, f64 for gradient checks).
//! - [`batched_mlp`]: the 12 -> 64 -> 64 -> O tanh network with batched forward/backward.
//! - [`beta`]: Beta sampling, log-density, entropy and score-function gradients.
//! - [`obs_norm`]: running mean/variance and the frozen normaliser.
//! - [`actor_net`]: the actor-critic pair and the f64 inference network.
//! - [`file`](mod@file): safetensors policy files and checkpoints.
//! - [`blend`]: [`blend::CcDrl`], the cc-DRL controller (Algorithm 3).
//! - [`single`]: [`single::Policy`], a trained mode policy as a `Controller`.
pub mod actor_net;
pub mod batched_mlp;
pub mod beta;
pub mod blend;
pub mod file;
pub mod float;
pub mod obs_norm;
pub mod single;
