//! The SITL's MAVLink endpoint (feature `mavlink`): datagram framing, UDP links, the
//! parameter protocol and the simulated vehicle node (MAVLINK.md).
//!
//! - [`codec`]: MAVLink 2 encode/decode of one datagram, signing.
//! - [`link`]: a UDP endpoint with counters and a .tlog tap.
//! - [`params`]: a typed parameter table and the parameter protocol.
pub mod codec;
pub mod link;
pub mod params;

pub use mavlink::dialects::common as msgs;
