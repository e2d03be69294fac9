//! ccdrl: cc-DRL flight control for a morphing quadrotor.
pub mod cli;
pub mod weights;
pub use ccdrl_sitl as sitl;
