//! The service's tasks, wired and spawned by [`super::run_service`]: the logging (the links'
//! tap, the log thread, the flight logger's notices) and the control, ops and link tasks with
//! the channels between them.
use std::sync::Arc;

use ccdrl_mav::link::{Link, TapFrame};
use tokio::sync::{broadcast, mpsc, watch};

use super::control::{Control, ControlInputs, ControlReport, ControlStatus};
use super::ops::{Ops, OpsReport};
use super::{links, param_table, ServicePlan};
use crate::flightlog::writer::{Event as LogEvent, FlightLogger};

/// The logging a plan asks for, started: the tap the links copy their frames to, the log
/// thread's input for the control task's rows (`[log] flight_csv`), and what to wait for at
/// the end.
pub(super) struct Logging {
    pub(super) tap: Option<mpsc::Sender<TapFrame>>,
    pub(super) rows: Option<std::sync::mpsc::Sender<LogEvent>>,
    writer: Option<std::thread::JoinHandle<(u64, u64)>>,
    bridge: Option<tokio::task::JoinHandle<()>>,
}

impl Logging {
    /// Creates the session .tlog and the flight logger the plan configures and, when there is
    /// either, starts the log thread and the tap's bridge to it. Also returns the flight
    /// logger's notices (closed at once when there is none).
    pub(super) fn start(plan: &ServicePlan) -> std::io::Result<(Self, mpsc::UnboundedReceiver<String>)> {
        let session = match &plan.tlog {
            Some(p) => Some(crate::tlog::TlogWriter::create(p)?),
            None => None,
        };
        let (notice_tx, notices) = mpsc::unbounded_channel::<String>();
        let flights = match &plan.flights {
            Some(c) => Some(FlightLogger::new(
                c.clone(),
                Box::new(move |t| {
                    let _ = notice_tx.send(t);
                }),
            )?),
            None => None,
        };
        let rows_wanted = plan.flights.as_ref().is_some_and(|c| c.csv);
        if session.is_none() && flights.is_none() {
            return Ok((Logging { tap: None, rows: None, writer: None, bridge: None }, notices));
        }
        let (events, h) = crate::flightlog::writer::spawn(session, flights)?;
        let (tap, tap_rx) = mpsc::channel::<TapFrame>(crate::tlog::TAP_CAPACITY);
        let bridge = tokio::spawn(log_bridge(tap_rx, events.clone()));
        let rows = rows_wanted.then_some(events);
        Ok((Logging { tap: Some(tap), rows, writer: Some(h), bridge: Some(bridge) }, notices))
    }

    /// Waits, once the links are dropped, for the bridge and the log thread: the frames
    /// written to the session .tlog and to the flights' .tlogs.
    pub(super) async fn finish(self) -> (u64, u64) {
        if let Some(b) = self.bridge {
            let _ = b.await;
        }
        match self.writer {
            Some(h) => tokio::task::spawn_blocking(move || h.join().unwrap_or((0, 0))).await.unwrap_or((0, 0)),
            None => (0, 0),
        }
    }
}

/// The service's tasks, running: control, ops, the two links' receivers and the notices.
pub(super) struct Tasks {
    control: tokio::task::JoinHandle<ControlReport>,
    ops: tokio::task::JoinHandle<OpsReport>,
    others: [tokio::task::JoinHandle<()>; 3],
}

impl Tasks {
    /// Wires the channels between the tasks and spawns them; `rows` receives the control
    /// task's log rows when the flight logs want them.
    ///
    /// # Errors
    /// The plan's tunables do not fit the parameter table.
    pub(super) fn spawn(
        plan: &ServicePlan,
        vehicle: &Arc<Link>,
        gcs: &Arc<Link>,
        rows: Option<std::sync::mpsc::Sender<LogEvent>>,
        notices: mpsc::UnboundedReceiver<String>,
        stop: &broadcast::Sender<()>,
    ) -> std::io::Result<Self> {
        let (state_tx, state_rx) = mpsc::channel(64);
        let (report_tx, report_rx) = mpsc::channel(8);
        let (mode_tx, mode_rx) = mpsc::channel(8);
        let (ops_tx, ops_rx) = mpsc::channel(256);
        let (vops_tx, vops_rx) = mpsc::channel(256);
        let (tun_tx, tun_rx) = watch::channel(plan.tunables);
        let (iv_tx, iv_rx) = watch::channel(links::Intervals::new());
        let (status_tx, status_rx) = watch::channel(ControlStatus {
            mode: crate::autopilot::FlightMode::Idle,
            fault: false,
            t: 0.0,
            commands: 0,
        });
        let table =
            param_table(&plan.tunables).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        let (clock_tx, clock_rx) = watch::channel(None);
        let mut control =
            Control::new(plan.flight.clone(), plan.controller.clone(), vehicle.clone(), gcs.clone(), tun_rx, status_tx)
                .with_clock(clock_rx);
        let epoch = control.epoch();
        if let Some(ev) = rows {
            control = control.with_rows(Box::new(move |r| {
                let _ = ev.send(LogEvent::Row(*r));
            }));
        }
        let notices = tokio::spawn(notify_gcs(gcs.clone(), notices, stop.subscribe()));
        let inputs = ControlInputs { states: state_rx, reports: report_rx, modes: mode_rx, shutdown: stop.subscribe() };
        let control = tokio::spawn(control.run(inputs));
        let ops = Ops {
            params: table,
            gcs: gcs.clone(),
            vehicle: vehicle.clone(),
            tunables: tun_tx,
            intervals: iv_tx,
            status: status_rx,
            modes: mode_tx,
            reports: report_tx.clone(),
            channels: plan.flight.mission.channels.clone(),
            fence: Default::default(),
            deferred: Vec::new(),
            sys: Default::default(),
            vehicle_sensors: None,
        };
        let ops = tokio::spawn(ops.run(ops_rx, vops_rx, stop.subscribe()));
        let vio = links::VehicleRx {
            vehicle: vehicle.clone(),
            gcs: gcs.clone(),
            states: state_tx,
            reports: report_tx,
            intervals: iv_rx,
            ops: vops_tx,
            lockstep: plan.flight.lockstep,
            epoch,
            clock: clock_tx,
        };
        let vrx = tokio::spawn(links::vehicle_rx(vio, stop.subscribe()));
        let grx = tokio::spawn(links::gcs_rx(gcs.clone(), vehicle.clone(), ops_tx, stop.subscribe()));
        Ok(Tasks { control, ops, others: [vrx, grx, notices] })
    }

    /// Waits for every task to end (after the stop broadcast): the control and ops reports.
    pub(super) async fn join(self) -> (ControlReport, OpsReport) {
        let control = self.control.await.unwrap_or_default();
        let ops = self.ops.await.unwrap_or_default();
        for t in self.others {
            let _ = t.await;
        }
        (control, ops)
    }
}

/// Copies the links' tap to the log thread, with a wall-clock tick every 0.5 s (a flight's tail
/// ends even when no frame comes). Ends when the last link is dropped.
async fn log_bridge(mut tap: mpsc::Receiver<TapFrame>, events: std::sync::mpsc::Sender<LogEvent>) {
    let mut tick = tokio::time::interval(std::time::Duration::from_millis(500));
    loop {
        tokio::select! {
            f = tap.recv() => match f {
                Some(f) => {
                    let _ = events.send(LogEvent::Frame(f));
                }
                None => break,
            },
            _ = tick.tick() => {
                let _ = events.send(LogEvent::Tick(ccdrl_mav::link::unix_us()));
            }
        }
    }
}

/// Sends the flight logger's notices (a removed flight) to the ground station as STATUSTEXT.
async fn notify_gcs(gcs: Arc<Link>, mut notices: mpsc::UnboundedReceiver<String>, mut stop: broadcast::Receiver<()>) {
    loop {
        tokio::select! {
            _ = stop.recv() => break,
            Some(t) = notices.recv() => {
                let msg = ccdrl_mav::messages::statustext(mavlink::dialects::common::MavSeverity::MAV_SEVERITY_WARNING, &t);
                gcs.send(&msg).await;
            }
        }
    }
}
