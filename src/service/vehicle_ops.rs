//! The ops task's side toward the vehicle (see [`super::ops`]): commands the vehicle hands the
//! companion (MISSION_START, NAV_LAND a ground station sent it), and the vehicle's geofence kept
//! in step ([`FenceSync`]: downloaded at start and after every accepted upload, its channels
//! handed to the autopilot, which re-plans the arms for the next MISSION_START; a MISSION_START
//! that arrives meanwhile waits for it).
use ccdrl_mav::fence::SyncOut;
use ccdrl_mav::gcs_telemetry::origin_of_home;
use ccdrl_mav::link::RxFrame;
use ccdrl_mav::messages::{statustext, VehicleSensors};
use ccdrl_mav::mission_protocol::Proto;
use ccdrl_mav::ops_machine::COMMAND_LONG_ID;
use ccdrl_mav::streams::id;
use ccdrl_sitl::world::Channel;
use mavlink::dialects::common::{MavCmd, MavMessage, MavSeverity};
use tokio::sync::oneshot;

use super::control::VehicleReport;
use super::ops::{Ops, OpsReport, SysTimer};
use super::COMPANION;

impl Ops {
    /// A frame from the vehicle (see `links::for_ops`).
    pub(super) async fn on_vehicle(&mut self, f: RxFrame, now: f64, rep: &mut OpsReport, sys: &mut SysTimer) {
        let outs = match (f.msg_id, &f.msg) {
            (id::HOME_POSITION, Ok(MavMessage::HOME_POSITION(h))) if f.header.component_id == 1 => {
                self.fence.on_home(origin_of_home(h), now)
            }
            (id::SYS_STATUS, Ok(MavMessage::SYS_STATUS(v))) if f.header.component_id == 1 => {
                self.vehicle_sensors = Some(VehicleSensors {
                    present: v.onboard_control_sensors_present,
                    enabled: v.onboard_control_sensors_enabled,
                    health: v.onboard_control_sensors_health,
                });
                return;
            }
            (id::HEARTBEAT, _) if f.header.component_id == 1 => self.fence.on_heard(now),
            (COMMAND_LONG_ID, _) => return self.on_frame(f, true, rep, sys).await,
            (mid, _) if ccdrl_mav::mission_protocol::IDS.contains(&mid) => match Proto::parse(mid, f.payload()) {
                Some((p, to)) => self.fence.on_proto(&p, to == COMPANION, now, &self.channels),
                None => return,
            },
            _ => return,
        };
        self.fence_outs(outs, rep, sys).await;
    }

    pub(super) async fn fence_outs(&mut self, outs: Vec<SyncOut>, rep: &mut OpsReport, sys: &mut SysTimer) {
        if outs.is_empty() {
            return;
        }
        for o in outs {
            match o {
                SyncOut::Send(p) => {
                    let (id, crc, payload) = p.encode((1, 1));
                    self.vehicle.send_payload(id, crc, &payload).await;
                }
                SyncOut::RequestHome => {
                    let p = [id::HOME_POSITION as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                    let req = ccdrl_mav::messages::command_long(MavCmd::MAV_CMD_REQUEST_MESSAGE, (1, 1), p);
                    self.vehicle.send(&req).await;
                }
                SyncOut::Fence(Ok(channels)) => self.adopt(channels).await,
                SyncOut::Fence(Err(e)) => {
                    self.say(MavSeverity::MAV_SEVERITY_WARNING, &format!("vehicle fence: {}", e.why)).await;
                }
                SyncOut::Failed(why) => {
                    self.say(MavSeverity::MAV_SEVERITY_WARNING, &format!("fence download failed: {why}")).await;
                }
            }
        }
        if !self.fence.busy() {
            for (f, v) in std::mem::take(&mut self.deferred) {
                Box::pin(self.on_frame(f, v, rep, sys)).await;
            }
        }
    }

    /// The vehicle's fence's channels, handed to the autopilot if they differ from the current.
    async fn adopt(&mut self, channels: Vec<Channel>) {
        if channels == self.channels {
            return;
        }
        let (tx, rx) = oneshot::channel();
        let n = channels.len();
        if self.reports.send(VehicleReport::Channels(channels.clone(), tx)).await.is_err() {
            return;
        }
        match rx.await.unwrap_or_else(|_| Err("control task stopped".into())) {
            Ok(()) => {
                self.channels = channels;
                self.say(MavSeverity::MAV_SEVERITY_INFO, &format!("fence: {n} channels, arms re-planned")).await;
            }
            Err(why) => {
                self.say(MavSeverity::MAV_SEVERITY_WARNING, &format!("fence not plannable, kept: {why}")).await;
            }
        }
    }

    async fn say(&self, sev: MavSeverity, text: &str) {
        tracing::info!(target: "service", "{text}");
        self.gcs.send(&statustext(sev, text)).await;
    }
}
