//! placeholder
#[cfg(feature = "mavlink")]
pub mod mav;
