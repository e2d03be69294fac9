//! ccdrl: cc-DRL flight control for a morphing quadrotor.
pub mod cli;
pub mod policy;
pub mod ppo;
pub use ccdrl_sitl as sitl;
