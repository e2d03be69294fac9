//! The two link tasks: the vehicle link (state to the control task, telemetry forwarded to the
//! ground station at the rates SET_MESSAGE_INTERVAL chose) and the ground-station link
//! (signing gate, then local handling by the ops task or forwarding to the vehicle).
use std::collections::HashMap;
use std::sync::Arc;

use ccdrl_mav::codec::Signature;
use ccdrl_mav::link::{Link, RxFrame, MAX_DATAGRAM};
use ccdrl_mav::messages::{command_ack_id, command_ack_payload, statustext};
use ccdrl_mav::telemetry::StateAssembler;
use mavlink::dialects::common::{MavResult, MavSeverity};
use tokio::sync::{broadcast, mpsc, watch};
use tokio::time::Instant;

use super::commands::Interval;
use super::control::{StateIn, VehicleReport};
use super::router::{route, route_id, Source};
use super::COMPANION;

/// Message rates chosen by SET_MESSAGE_INTERVAL, by message id.
pub type Intervals = HashMap<u32, Interval>;

/// Runs the vehicle link until shutdown.
pub async fn vehicle_rx(
    vehicle: Arc<Link>,
    gcs: Arc<Link>,
    states: mpsc::Sender<StateIn>,
    reports: mpsc::Sender<VehicleReport>,
    intervals: watch::Receiver<Intervals>,
    mut shutdown: broadcast::Receiver<()>,
) {
    let mut over = false;
    let mut buf = Box::new([0u8; MAX_DATAGRAM]);
    let mut frames = Vec::with_capacity(8);
    let mut asm = StateAssembler::default();
    let mut last_fwd: HashMap<u32, Instant> = HashMap::new();
    loop {
        tokio::select! {
            biased;
            _ = shutdown.recv() => break,
            _ = vehicle.recv(&mut buf, &mut frames) => {}
        }
        let at = Instant::now();
        for f in frames.drain(..) {
            if let Ok(mavlink::dialects::common::MavMessage::HEARTBEAT(h)) = &f.msg {
                // The vehicle's flight-over flag (the bundled SITL sets it at touchdown, a crash or
                // the end of its lockstep run): tell the control task once per flight.
                let now_over = f.header.component_id == 1 && h.custom_mode & ccdrl_mav::messages::FLIGHT_OVER != 0;
                if now_over && !over {
                    let _ = reports.try_send(VehicleReport::FlightOver("vehicle heartbeat".into()));
                }
                over = now_over;
            }
            let r = match &f.msg {
                Ok(m) => route(Source::Vehicle, m, COMPANION),
                Err(_) => route_id(Source::Vehicle, f.msg_id, None, COMPANION),
            };
            if r.local {
                if let Ok(m) = &f.msg {
                    if let Some(wire) = asm.feed(m) {
                        if states.send(StateIn { wire, at }).await.is_err() {
                            return;
                        }
                    }
                }
            }
            if r.forward {
                let iv = intervals.borrow().get(&f.msg_id).copied().unwrap_or(Interval::Default);
                let due = match iv {
                    Interval::Default => true,
                    Interval::Off => false,
                    Interval::Every(us) => {
                        last_fwd.get(&f.msg_id).is_none_or(|t| at.duration_since(*t).as_micros() >= us as u128)
                    }
                };
                if due {
                    last_fwd.insert(f.msg_id, at);
                    forward(&gcs, &f).await;
                }
            }
        }
    }
}

/// Forwards a frame, re-signing it with the destination's key when that link signs.
async fn forward(to: &Link, f: &RxFrame) {
    match (&f.msg, to.signing()) {
        (Ok(m), true) => {
            let _ = to.send_as(f.header, m).await;
        }
        _ => {
            let _ = to.send_frame(&f.raw).await;
        }
    }
}

/// Ids accepted unsigned even with signing on (the MAVLink guide's RADIO_STATUS exception).
const UNSIGNED_OK: [u32; 1] = [109];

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
                    Signature::Valid | Signature::Unchecked => {}
                    // Unchecked cannot happen on a signing link (it has the key); refuse it anyway.
                    Signature::Invalid => {
                        gcs.count_refused();
                        continue;
                    }
                    Signature::Unsigned if UNSIGNED_OK.contains(&f.msg_id) => {}
                    Signature::Unsigned => {
                        gcs.count_refused();
                        refused += 1;
                        // The ack goes to the link's peer: only when that is the sender (in server
                        // mode a signed ground station must not get another sender's refusal).
                        if f.msg_id == 76 && gcs.peer() == Some(from) {
                            // Say why, so the operator is not left waiting for a timeout.
                            let p = f.payload();
                            let cmd = if p.len() >= 30 { u16::from_le_bytes([p[28], p[29]]) } else { 0 };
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
                Err(_) => route_id(Source::Gcs, f.msg_id, raw_target(&f), COMPANION),
            };
            if r.forward {
                let _ = vehicle.send_frame(&f.raw).await;
            }
            if r.local && ops.send(f).await.is_err() {
                return;
            }
        }
    }
}

/// The target of an undecodable COMMAND_LONG / COMMAND_INT (bytes 30-31 / 32-33).
pub fn raw_target(f: &RxFrame) -> Option<(u8, u8)> {
    let p = f.payload();
    let at = match f.msg_id {
        76 => 30,
        75 => 32,
        _ => return None,
    };
    let mut full = [0u8; 64];
    let n = p.len().min(64);
    full[..n].copy_from_slice(&p[..n]); // MAVLink 2 trims trailing zeros
    Some((full[at], full[at + 1]))
}
