//! The two link tasks: the vehicle link (state to the control task, telemetry forwarded to the
//! ground station at the ground-station link's own rates) and the ground-station link (signing
//! gate, then local handling by the ops task or forwarding to the vehicle).
//!
//! The ground-station link's rates (MAVLINK.md "Rates"): the vehicle streams its ground-station
//! set itself (ATTITUDE, GLOBAL_POSITION_INT, ... at PX4 Normal rates); its state messages come
//! every control step for the controller and are thinned here to [`FORWARDED_STATE_SET`] (or what
//! SET_MESSAGE_INTERVAL chose), counted on a [`LinkClock`]: simulated time in lockstep, so a
//! lockstep flight does not flood the ground station. Forwarded telemetry is packed several
//! frames to a datagram ([`Link::send_frames`]); anything else goes out alone, in order.
use std::sync::Arc;
use std::time::Duration;

use ccdrl_mav::codec::{FrameBuf, Signature};
use ccdrl_mav::link::{Link, RxFrame, BATCH_BYTES, MAX_DATAGRAM};
use ccdrl_mav::messages::{command_ack_id, command_ack_payload, statustext};
use ccdrl_mav::mission_protocol;
use ccdrl_mav::ops_machine::{frame_target, Command};
use ccdrl_mav::streams::{LinkClock, StreamSet, FORWARDED_STATE_SET, VEHICLE_GCS_SET};
use ccdrl_mav::telemetry::StateAssembler;
use ccdrl_sitl::timesync::{ClockMap, Sample, VehicleClock};
use mavlink::dialects::common::{
    MavMessage, MavResult, MavSeverity, COMMAND_ACK_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA,
    MISSION_ACK_DATA, RADIO_STATUS_DATA, SYS_STATUS_DATA, TIMESYNC_DATA,
};
use mavlink::MessageData;
use tokio::sync::{broadcast, mpsc, watch};
use tokio::time::Instant;

use super::control::{StateIn, VehicleReport};
use super::router::{route, route_id, Source};
use super::COMPANION;

pub use super::commands::Intervals;

/// A copy of a received frame (for a second consumer).
pub fn copy(f: &RxFrame) -> RxFrame {
    RxFrame { header: f.header, msg_id: f.msg_id, msg: f.msg.clone(), raw: f.raw, signature: f.signature }
}

/// Frames of the vehicle the ops task wants: commands, acks and the mission protocol addressed
/// to the companion, and (copies) HOME_POSITION, the vehicle's HEARTBEAT and its MISSION_ACKs
/// to others (a fence upload finished: download it).
fn for_ops(f: &RxFrame, local: bool) -> bool {
    let from_vehicle = f.header.component_id == 1;
    match f.msg_id {
        COMMAND_LONG_DATA::ID | COMMAND_ACK_DATA::ID => local,
        HEARTBEAT_DATA::ID | SYS_STATUS_DATA::ID | HOME_POSITION_DATA::ID | MISSION_ACK_DATA::ID => from_vehicle,
        id => local && mission_protocol::IDS.contains(&id),
    }
}

/// The state time stamp of a vehicle state message, µs.
fn state_time(m: &MavMessage) -> Option<u64> {
    match m {
        MavMessage::ODOMETRY(o) => Some(o.time_usec),
        MavMessage::ACTUATOR_OUTPUT_STATUS(a) => Some(a.time_usec),
        MavMessage::LOCAL_POSITION_NED(p) => Some(p.time_boot_ms as u64 * 1000),
        MavMessage::ATTITUDE_QUATERNION(a) => Some(a.time_boot_ms as u64 * 1000),
        _ => None,
    }
}

/// How long forwarded telemetry may wait to share a datagram.
const BATCH_WAIT: Duration = Duration::from_millis(20);

/// The vehicle link task's channels.
pub struct VehicleRx {
    /// The vehicle link.
    pub vehicle: Arc<Link>,
    /// The ground-station link.
    pub gcs: Arc<Link>,
    /// States to the control task.
    pub states: mpsc::Sender<StateIn>,
    /// Vehicle reports to the control task.
    pub reports: mpsc::Sender<VehicleReport>,
    /// Ground-station rates from the ops task.
    pub intervals: watch::Receiver<Intervals>,
    /// Frames for the ops task.
    pub ops: mpsc::Sender<RxFrame>,
    /// Lockstep: no TIMESYNC of our own (the clocks are simulated time; MAVLINK.md "Time").
    pub lockstep: bool,
    /// The companion's clock (the control task's epoch): TIMESYNC's local time is time since it.
    pub epoch: Instant,
    /// The converged TIMESYNC map to the control task.
    pub clock: watch::Sender<Option<ClockMap>>,
}

/// How often the companion sends its TIMESYNC request in real time (PX4 and MAVROS: 10 Hz).
pub const TIMESYNC_PERIOD: Duration = Duration::from_millis(100);

/// The companion's clock at `at`, ns since `epoch` (never 0: tc1 = 0 marks a request).
fn local_ns(epoch: Instant, at: Instant) -> i64 {
    (at.saturating_duration_since(epoch).as_nanos() as i64).max(1)
}

/// The companion's TIMESYNC (MAVLINK.md "Time"): the vehicle's answer to one of our requests
/// feeds the clock estimate, and the control task gets the map when it changes.
fn on_timesync(t: &TIMESYNC_DATA, at: Instant, io: (&mut VehicleClock, Instant, &watch::Sender<Option<ClockMap>>)) {
    let (vc, epoch, tx) = io;
    if t.tc1 == 0 {
        return; // the vehicle's own request: the state assembler's
    }
    let s = vc.on_answer(t.tc1, t.ts1, local_ns(epoch, at));
    if matches!(s, Sample::Reset) {
        tracing::info!(target: "service", "timesync: the vehicle clock moved; estimate restarted");
    }
    let map = vc.map();
    if map != *tx.borrow() {
        if map.is_some() != tx.borrow().is_some() {
            tracing::info!(target: "service", ?map, "timesync: converged = {}", map.is_some());
        }
        let _ = tx.send(map);
    }
}

/// Forwarded telemetry waiting to share a datagram.
struct Batch {
    frames: Vec<FrameBuf>,
    bytes: usize,
    since: Instant,
}

impl Batch {
    async fn flush(&mut self, gcs: &Link) {
        if !self.frames.is_empty() {
            gcs.send_frames(&self.frames).await;
            self.frames.clear();
            self.bytes = 0;
        }
    }
}

/// The vehicle link's forwarding to the ground station: the vehicle's state messages thinned to
/// the ground-station link's rates on a [`LinkClock`], telemetry packed into datagrams.
struct Forwarder {
    clock: LinkClock,
    rates: StreamSet,
    batch: Batch,
}

impl Forwarder {
    /// Forwards one frame received at `at` (`wall` s since the task started): a state message
    /// when its stream is due, telemetry into the batch, anything else alone after the batch.
    async fn forward(&mut self, f: RxFrame, at: Instant, wall: f64, gcs: &Link) {
        let t = f.msg.as_ref().ok().and_then(state_time);
        if let Some(t) = t {
            self.clock.on_sim(t, wall);
        }
        if t.is_some() && !self.rates.pass(f.msg_id, self.clock.now(wall)) {
            return;
        }
        let batch = &mut self.batch;
        if t.is_some() || VEHICLE_GCS_SET.iter().any(|(id, _)| *id == f.msg_id) {
            if batch.frames.is_empty() {
                batch.since = at;
            }
            if batch.bytes + f.raw.len > BATCH_BYTES {
                batch.flush(gcs).await;
                batch.since = at;
            }
            batch.bytes += f.raw.len;
            batch.frames.push(f.raw);
        } else {
            batch.flush(gcs).await;
            gcs.send_frames(&[f.raw]).await;
        }
    }
}

/// Whether `f` is the vehicle's HEARTBEAT newly showing its flight-over flag (the bundled SITL
/// sets it at touchdown, a crash or the end of its lockstep run); `over` keeps the last flag,
/// so the control task hears it once per flight.
fn flight_over(f: &RxFrame, over: &mut bool) -> bool {
    let Ok(MavMessage::HEARTBEAT(h)) = &f.msg else {
        return false;
    };
    let now_over = f.header.component_id == 1 && h.custom_mode & ccdrl_mav::messages::FLIGHT_OVER != 0;
    let new = now_over && !*over;
    *over = now_over;
    new
}

/// Runs the vehicle link until shutdown.
pub async fn vehicle_rx(io: VehicleRx, mut shutdown: broadcast::Receiver<()>) {
    let VehicleRx { vehicle, gcs, states, reports, mut intervals, ops, lockstep, epoch: t0, clock: clock_tx } = io;
    let mut vclock = VehicleClock::new();
    let mut sync = tokio::time::interval(TIMESYNC_PERIOD);
    sync.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut over = false;
    let mut buf = Box::new([0u8; MAX_DATAGRAM]);
    let mut frames = Vec::with_capacity(8);
    let mut asm = StateAssembler::default();
    let epoch = Instant::now();
    let batch = Batch { frames: Vec::with_capacity(32), bytes: 0, since: epoch };
    let mut fwd = Forwarder { clock: LinkClock::new(0.0), rates: StreamSet::new(&FORWARDED_STATE_SET), batch };
    loop {
        let flush_at = fwd.batch.since + BATCH_WAIT;
        tokio::select! {
            biased;
            _ = shutdown.recv() => break,
            _ = vehicle.recv(&mut buf, &mut frames) => {}
            at = sync.tick(), if !lockstep => {
                vehicle.send(&timesync_request_ns(local_ns(t0, at))).await;
                continue;
            }
            _ = tokio::time::sleep_until(flush_at), if !fwd.batch.frames.is_empty() => {
                fwd.batch.flush(&gcs).await;
                continue;
            }
        }
        let at = Instant::now();
        let wall = at.duration_since(epoch).as_secs_f64();
        if intervals.has_changed().unwrap_or(false) {
            for (&id, &iv) in intervals.borrow_and_update().iter() {
                fwd.rates.set(id, iv);
            }
        }
        for f in frames.drain(..) {
            if flight_over(&f, &mut over) {
                let _ = reports.try_send(VehicleReport::FlightOver("vehicle heartbeat".into()));
            }
            let r = match &f.msg {
                // COMMAND_ACK's target is an extension the dialect leaves out: read it raw.
                _ if f.msg_id == COMMAND_ACK_DATA::ID => {
                    route_id(Source::Vehicle, f.msg_id, frame_target(&f), COMPANION)
                }
                Ok(m) => route(Source::Vehicle, m, COMPANION),
                Err(_) => route_id(Source::Vehicle, f.msg_id, None, COMPANION),
            };
            if let (Ok(MavMessage::TIMESYNC(t)), false) = (&f.msg, lockstep) {
                on_timesync(t, at, (&mut vclock, t0, &clock_tx));
            }
            if r.local {
                if let Some(wire) = f.msg.as_ref().ok().and_then(|m| asm.feed(m)) {
                    if states.send(StateIn { wire, at }).await.is_err() {
                        return;
                    }
                }
            }
            if for_ops(&f, r.local) && ops.try_send(copy(&f)).is_err() {
                tracing::debug!(msg_id = f.msg_id, "ops inbox full: vehicle frame dropped");
            }
            if r.forward {
                fwd.forward(f, at, wall, &gcs).await;
            }
        }
    }
    fwd.batch.flush(&gcs).await;
}

/// The companion's TIMESYNC request: tc1 = 0, ts1 = its clock `now_ns`.
fn timesync_request_ns(now_ns: i64) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA { tc1: 0, ts1: now_ns })
}

/// Ids accepted unsigned even with signing on (the MAVLink guide's RADIO_STATUS exception).
const UNSIGNED_OK: [u32; 1] = [RADIO_STATUS_DATA::ID];

/// Runs the ground-station link until shutdown.
pub async fn gcs_rx(
    gcs: Arc<Link>,
    vehicle: Arc<Link>,
    ops: mpsc::Sender<RxFrame>,
    mut shutdown: broadcast::Receiver<()>,
) {
    let mut buf = Box::new([0u8; MAX_DATAGRAM]);
    let mut frames = Vec::with_capacity(8);
    let mut refused = 0u64;
    loop {
        let from = tokio::select! {
            biased;
            _ = shutdown.recv() => break,
            from = gcs.recv(&mut buf, &mut frames) => from,
        };
        for f in frames.drain(..) {
            if gcs.signing() {
                match f.signature {
                    Signature::Valid => {}
                    // Unchecked cannot happen on a signing link (it has the key); refuse it anyway.
                    Signature::Invalid | Signature::Unchecked => {
                        gcs.count_refused();
                        continue;
                    }
                    Signature::Unsigned if UNSIGNED_OK.contains(&f.msg_id) => {}
                    Signature::Unsigned => {
                        gcs.count_refused();
                        refused += 1;
                        // The ack goes to the link's peer: only when that is the sender (in server
                        // mode a signed ground station must not get another sender's refusal).
                        if f.msg_id == COMMAND_LONG_DATA::ID && gcs.peer() == Some(from) {
                            // Say why, so the operator is not left waiting for a timeout.
                            let cmd = Command::of_frame(&f).map_or(0, |c| c.id);
                            let (id, crc) = command_ack_id();
                            gcs.send_payload(id, crc, &command_ack_payload(cmd, MavResult::MAV_RESULT_DENIED)).await;
                        }
                        if refused.is_power_of_two() {
                            let text = format!("refused {refused} unsigned: signing required");
                            tracing::warn!("{text}");
                            gcs.send(&statustext(MavSeverity::MAV_SEVERITY_WARNING, &text)).await;
                        }
                        continue;
                    }
                }
            }
            let r = match &f.msg {
                Ok(m) => route(Source::Gcs, m, COMPANION),
                Err(_) => route_id(Source::Gcs, f.msg_id, frame_target(&f), COMPANION),
            };
            if r.forward {
                let _ = vehicle.send_frame(&f.raw).await;
                // The ground-station link's rates of the forwarded state messages are ours, also
                // when the ground station asks the vehicle (it answers; we apply them).
                if !r.local && f.msg_id == COMMAND_LONG_DATA::ID && ops.send(copy(&f)).await.is_err() {
                    return;
                }
            }
            if r.local && ops.send(f).await.is_err() {
                return;
            }
        }
    }
}
