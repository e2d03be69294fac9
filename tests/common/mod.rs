//! Shared pieces of the MAVLink integration tests: a minimal ground station on an ephemeral
//! port, and starting the SITL and the service as in-process tasks on loopback.
#![allow(dead_code)]
pub mod both_ways;
mod gate;
pub use gate::Gate;
use std::net::SocketAddr;
use std::time::Duration;

use ccdrl::mav::codec::{self, Signature};
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::*;
use ccdrl::mav::vehicle::{run_sitl, SitlConfig, SitlReport};
use ccdrl::service::{run_service, ServicePlan, ServiceReport};
use ccdrl::sitl::mission::Mission;
use ccdrl::sitl::VehicleParams;
use mavlink::{MavHeader, SigningData};
use tokio::net::UdpSocket;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// A ground station: system 255, component 190.
pub struct Gcs {
    pub sock: UdpSocket,
    pub peer: Option<SocketAddr>,
    seq: u8,
    pub signing: Option<SigningData>,
    /// The STATUSTEXTs an `until` read past without taking them, oldest first: a text that
    /// arrives while a test waits for something else (a COMMAND_ACK) is still there for
    /// [`Gcs::statustext`] (a fast abort can beat the MISSION_START's ack).
    backlog: Vec<String>,
}

/// A received frame.
#[derive(Debug, Clone)]
pub struct Got {
    pub header: MavHeader,
    pub msg: MavMessage,
    pub signature: Signature,
}

impl Gcs {
    /// A ground-station socket on an ephemeral loopback port. Its receive buffer is raised to
    /// 4 MiB (the kernel caps it at `net.core.rmem_max`): in lockstep the vehicle's telemetry
    /// arrives about 1000x faster than real time, and with the default ~200 KiB a test task that
    /// is not scheduled for a few ms under parallel tests loses datagrams (a lost
    /// "mission complete" STATUSTEXT failed a CI run).
    pub async fn bind() -> Gcs {
        use socket2::{Domain, Protocol, Socket, Type};
        let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP)).unwrap();
        let _ = s.set_recv_buffer_size(4 << 20);
        s.set_nonblocking(true).unwrap();
        s.bind(&SocketAddr::from(([127, 0, 0, 1], 0)).into()).unwrap();
        let sock = UdpSocket::from_std(s.into()).unwrap();
        Gcs { sock, peer: None, seq: 0, signing: None, backlog: Vec::new() }
    }

    pub fn addr(&self) -> SocketAddr {
        self.sock.local_addr().unwrap()
    }

    pub async fn send(&mut self, msg: &MavMessage) {
        let f = self.encode(msg);
        self.sock.send_to(f.as_slice(), self.peer.expect("peer known")).await.unwrap();
    }

    /// The next frame this ground station would send (signed with its key, if any), unsent.
    pub fn encode(&mut self, msg: &MavMessage) -> codec::FrameBuf {
        let h = MavHeader { system_id: 255, component_id: 190, sequence: self.seq };
        self.seq = self.seq.wrapping_add(1);
        codec::encode(h, msg, self.signing.as_ref())
    }

    pub async fn send_raw(&self, bytes: &[u8]) {
        let _ = self.sock.send_to(bytes, self.peer.expect("peer known")).await;
    }

    /// Receives frames until `f` returns Some or `timeout` passes. With a key (`signing`), each
    /// frame's signature is checked against it ([`Got::signature`] is `Valid` only then).
    pub async fn until<T>(&mut self, timeout: Duration, mut f: impl FnMut(&Got) -> Option<T>) -> Option<T> {
        let end = tokio::time::Instant::now() + timeout;
        let mut buf = [0u8; 2048];
        loop {
            let r = tokio::time::timeout_at(end, self.sock.recv_from(&mut buf)).await.ok()?;
            let Ok((n, from)) = r else { continue };
            self.peer.get_or_insert(from);
            let mut out = None;
            codec::decode_datagram(&buf[..n], self.signing.as_ref(), |fr| {
                if out.is_some() {
                    return;
                }
                if let Ok(msg) = fr.msg {
                    out = f(&Got { header: fr.header, msg: msg.clone(), signature: fr.signature });
                    if let (None, MavMessage::STATUSTEXT(t)) = (&out, &msg) {
                        self.backlog.push(ccdrl::mav::messages::text_of(t));
                    }
                }
            });
            if out.is_some() {
                return out;
            }
        }
    }

    /// Waits for a STATUSTEXT containing `needle`.
    pub async fn statustext(&mut self, needle: &str, timeout: Duration) -> Option<String> {
        // One read past already (the backlog, oldest first), else the next to arrive; either way
        // the backlog up to the match is spent.
        if let Some(i) = self.backlog.iter().position(|t| t.contains(needle)) {
            return self.backlog.drain(..=i).next_back();
        }
        self.backlog.clear();
        self.until(timeout, |g| match &g.msg {
            MavMessage::STATUSTEXT(s) => {
                let t = ccdrl::mav::messages::text_of(s);
                t.contains(needle).then_some(t)
            }
            _ => None,
        })
        .await
    }

    /// Turns the companion's forwarded telemetry off (SET_MESSAGE_INTERVAL -1 for every stream
    /// but HEARTBEAT): at the lockstep's speed it would overflow this ground station's socket
    /// while a busy or loaded test is not reading it, and the STATUSTEXTs a test waits for would
    /// be lost with it.
    pub async fn quiet(&mut self) {
        for id in ccdrl::service::commands::STREAMS.into_iter().filter(|&i| i != 1) {
            let r = self.command(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, p7(id as f32, -1.0)).await;
            assert_eq!(r, Some(MavResult::MAV_RESULT_ACCEPTED), "stream {id}");
        }
    }

    /// Sends COMMAND_LONG to the companion and waits for its ack.
    pub async fn command(&mut self, cmd: MavCmd, p: [f32; 7]) -> Option<MavResult> {
        self.command_to(cmd, p, 191).await
    }

    pub async fn command_to(&mut self, cmd: MavCmd, p: [f32; 7], comp: u8) -> Option<MavResult> {
        self.send(&ccdrl::mav::messages::command_long(cmd, (1, comp), p)).await;
        self.until(Duration::from_secs(5), |g| match &g.msg {
            MavMessage::COMMAND_ACK(a) if a.command == cmd => Some(a.result),
            _ => None,
        })
        .await
    }
}

pub fn p7(a: f32, b: f32) -> [f32; 7] {
    [a, b, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// The 20 s figure-8 mission shipped in config/.
pub fn figure8(p: &VehicleParams) -> Mission {
    ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/figure8.toml"), p).unwrap()
}

/// The in-process flight of `mission` with the controller named `name` and its own arm plan.
pub fn fly_in_process(
    p: &VehicleParams,
    m: &Mission,
    name: &str,
    opts: &ccdrl::flight::FlyOptions,
) -> ccdrl::flight::FlightResult {
    let c = ccdrl::catalog::build(name, p, &Default::default()).unwrap();
    ccdrl::flight::fly(m, p, &m.arms, c, opts)
}

/// The SITL config for `mission` in the nominal world, by the one start rule.
pub fn sitl_config(p: &VehicleParams, mission: &Mission) -> SitlConfig {
    SitlConfig::new(mission, p, &ccdrl::sitl::scenario::Scenario::default())
}

/// A flight as a ground station sees it: the SITL flying `mission` in real time (no lockstep,
/// no recording), started, and a real-time service plan for it with the ground station at `gcs`.
pub async fn real_time(p: VehicleParams, mission: &Mission, gcs: PeerMode) -> (SitlTask, ServicePlan) {
    let mut cfg = sitl_config(&p, mission);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut plan = ServicePlan::new(p, mission.clone(), sitl.addr, gcs);
    plan.flight.lockstep = false;
    (sitl, plan)
}

/// A running SITL task.
pub struct SitlTask {
    pub addr: SocketAddr,
    stop: oneshot::Sender<()>,
    handle: JoinHandle<SitlReport>,
}

impl SitlTask {
    pub async fn start(cfg: SitlConfig) -> SitlTask {
        let sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let addr = sock.local_addr().unwrap();
        let (stop, rx) = oneshot::channel();
        let handle = tokio::spawn(run_sitl(cfg, sock, async {
            let _ = rx.await;
        }));
        SitlTask { addr, stop, handle }
    }

    pub async fn stop(self) -> SitlReport {
        let _ = self.stop.send(());
        self.handle.await.unwrap()
    }
}

/// A running service task.
pub struct ServiceTask {
    pub vehicle_addr: SocketAddr,
    pub gcs_addr: SocketAddr,
    stop: oneshot::Sender<()>,
    handle: JoinHandle<std::io::Result<ServiceReport>>,
}

impl ServiceTask {
    pub async fn start(plan: ServicePlan) -> ServiceTask {
        let v = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let g = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let (vehicle_addr, gcs_addr) = (v.local_addr().unwrap(), g.local_addr().unwrap());
        let (stop, rx) = oneshot::channel();
        let handle = tokio::spawn(run_service(plan, v, g, async {
            let _ = rx.await;
        }));
        ServiceTask { vehicle_addr, gcs_addr, stop, handle }
    }

    pub async fn stop(self) -> ServiceReport {
        let _ = self.stop.send(());
        self.handle.await.unwrap().unwrap()
    }
}

/// SITL + service + ground station on loopback, lockstep, the PID flying `mission`.
pub async fn rig(p: &VehicleParams, mission: &Mission) -> (SitlTask, ServiceTask, Gcs) {
    rig_with(p, mission, "pid").await
}

/// As [`rig`], with the controller named `controller` (shipped policies in config/policies).
/// `mission`'s arm plan must not need scheduling.
pub async fn rig_with(p: &VehicleParams, mission: &Mission, controller: &str) -> (SitlTask, ServiceTask, Gcs) {
    rig_in(p, mission, controller, &ccdrl::sitl::scenario::Scenario::default()).await
}

/// As [`rig_with`], the SITL flying in `scenario` (wind, sensor, initial condition, ...).
pub async fn rig_in(
    p: &VehicleParams,
    mission: &Mission,
    controller: &str,
    scenario: &ccdrl::sitl::scenario::Scenario,
) -> (SitlTask, ServiceTask, Gcs) {
    let sitl = SitlTask::start(SitlConfig::new(mission, p, scenario)).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(*p, mission.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = controller.into();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    (sitl, svc, gcs)
}

impl SitlTask {
    /// Starts a SITL on a given address (e.g. the one a killed SITL had).
    pub async fn start_at(cfg: SitlConfig, addr: SocketAddr) -> SitlTask {
        let sock = UdpSocket::bind(addr).await.unwrap();
        let (stop, rx) = oneshot::channel();
        let handle = tokio::spawn(run_sitl(cfg, sock, async {
            let _ = rx.await;
        }));
        SitlTask { addr, stop, handle }
    }
}

/// Like [`rig`], with a [`Gate`] between the service and the SITL and the service's .tlog at
/// `tlog` (if given).
pub async fn rig_gated(
    p: &VehicleParams,
    mission: &Mission,
    tlog: Option<std::path::PathBuf>,
) -> (SitlTask, Gate, ServiceTask, Gcs) {
    rig_gated_with(p, mission, tlog, "pid").await
}

/// As [`rig_gated`], with the controller named `controller`.
pub async fn rig_gated_with(
    p: &VehicleParams,
    mission: &Mission,
    tlog: Option<std::path::PathBuf>,
    controller: &str,
) -> (SitlTask, Gate, ServiceTask, Gcs) {
    let sitl = SitlTask::start(sitl_config(p, mission)).await;
    let gate = Gate::start(sitl.addr).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(*p, mission.clone(), gate.addr, PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = controller.into();
    plan.tlog = tlog;
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    (sitl, gate, svc, gcs)
}

/// The controllers the fault tests fly: the PID baseline and the deployed cc-DRL (default
/// blend, the shipped policies in config/policies).
pub const CONTROLLERS: [&str; 2] = ["pid", "ccdrl"];

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ccdrl-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Waits for telemetry from the vehicle with time >= `t` s (forwarded ODOMETRY).
pub async fn until_vehicle_time(gcs: &mut Gcs, t: f64, timeout: Duration) -> Option<f64> {
    gcs.until(timeout, |g| match &g.msg {
        MavMessage::ODOMETRY(o) if o.time_usec as f64 * 1e-6 >= t => Some(o.time_usec as f64 * 1e-6),
        _ => None,
    })
    .await
}

/// Receives raw frames (id, header, payload) until `f` returns Some or `timeout` passes (for
/// replies the dialect cannot decode, e.g. an ack of an unknown command).
pub async fn until_raw<T>(
    sock: &UdpSocket,
    timeout: Duration,
    mut f: impl FnMut(u32, &MavHeader, &[u8]) -> Option<T>,
) -> Option<T> {
    let end = tokio::time::Instant::now() + timeout;
    let mut buf = [0u8; 2048];
    loop {
        let Ok((n, _)) = tokio::time::timeout_at(end, sock.recv_from(&mut buf)).await.ok()? else { continue };
        let mut out = None;
        codec::decode_datagram(&buf[..n], None, |fr| {
            if out.is_none() {
                out = f(fr.msg_id, &fr.header, fr.payload);
            }
        });
        if out.is_some() {
            return out;
        }
    }
}

/// Runs the async test body `$name(controller: &str)` once per controller of [`CONTROLLERS`]:
/// tests `$name::pid` and `$name::ccdrl`.
#[macro_export]
macro_rules! per_controller {
    ($($name:ident),+ $(,)?) => {$(
        mod $name {
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn pid() {
                super::$name("pid").await
            }
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn ccdrl() {
                super::$name("ccdrl").await
            }
        }
    )+};
}
