//! ccdrl: cc-DRL flight control for a morphing quadrotor.
pub mod cli;
pub use ccdrl_sitl as sitl;
