//! The SITL's MAVLink endpoint (feature `mavlink`): datagram framing, UDP links, the
//! parameter protocol and the simulated vehicle node (MAVLINK.md).
//!
//! - [`codec`]: MAVLink 2 encode/decode of one datagram, signing.
//! - [`link`]: a UDP endpoint with counters and a .tlog tap.
//! - [`params`]: a typed parameter table and the parameter protocol.
//! - [`messages`], [`telemetry`]: message builders; state messages <-> [`crate::wire`].
//! - [`node`]: the simulated vehicle task (`run_sitl`), lockstep or real time.
pub mod codec;
pub mod link;
pub mod messages;
pub mod node;
pub mod params;
pub mod telemetry;

pub use mavlink::dialects::common as msgs;
