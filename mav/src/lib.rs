//! ccdrl-mav: the one MAVLink layer (MAVLINK.md) that the bundled SITL vehicle and the companion
//! service both use, and the SITL vehicle's async shell with its `ccdrl-sitl` binary.
//!
//! - [`codec`]: MAVLink 2 framing of one datagram (the `mavlink` crate's reader over the
//!   datagram's bytes, plus the counters of what it rejected), encoding and signing.
//! - [`link`]: a UDP endpoint with counters and a .tlog tap.
//! - [`param_protocol`]: a typed parameter table and the parameter protocol.
//! - [`ops_machine`]: a command read once ([`ops_machine::Command`]) and the command rules the
//!   vehicle and the companion share, as a pure decision.
//! - [`messages`], [`telemetry`], [`command_msg`]: message builders; the state messages <->
//!   `ccdrl_sitl::wire`, the command's HIL_ACTUATOR_CONTROLS <- `ccdrl_sitl::command_wire`.
//! - [`vehicle`]: the simulated vehicle on MAVLink (`run_sitl`): a thin async shell around the
//!   pure `ccdrl_sitl::node::VehicleNode`; [`vehicle_gcs`]: its ground-station side.
//! - [`streams`]: per-link message rates; [`gcs_telemetry`], [`geo`]: what a ground station
//!   draws the vehicle from, in lat/lon about the mission's home.
//! - [`mission_protocol`], [`fence`]: the mission protocol, and the channels as a geofence;
//!   [`mission_wire`]: its messages coded from raw payloads (extension fields).
#![deny(rustdoc::broken_intra_doc_links)]
pub mod codec;
pub mod command_msg;
pub mod fence;
pub mod gcs_telemetry;
pub mod geo;
pub mod link;
pub mod messages;
pub mod mission_protocol;
pub mod mission_wire;
pub mod ops_machine;
pub mod param_protocol;
pub mod streams;
pub mod telemetry;
pub mod vehicle;
pub mod vehicle_gcs;

pub use mavlink::dialects::common as msgs;
