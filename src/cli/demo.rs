//! `ccdrl demo [mission] [--out DIR]`: starts the bundled SITL and the companion service on
//! loopback, starts the mission over MAVLink as a ground station would (MAV_CMD_MISSION_START),
//! prints the mission's STATUSTEXTs and the flight metrics, and leaves the CSV logs, the .tlog
//! and SVG plots in the output folder.
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use ccdrl_sitl::frames::euler_zyx;
use ccdrl_sitl::mav::codec;
use ccdrl_sitl::mav::link::PeerMode;
use ccdrl_sitl::mav::messages::text_of;
use ccdrl_sitl::mav::msgs::*;
use ccdrl_sitl::mav::node::{run_sitl, SitlConfig, SitlReport};
use ccdrl_sitl::mission::Mission;
use mavlink::MavHeader;
use tokio::net::UdpSocket;

use super::common::VehicleArgs;
use crate::flight::{run::start_vehicle, write_csv, LogRow, Pilot};
use crate::plot::{line_chart, Series};
use crate::service::{run_service, ServicePlan};

/// The paper's narrow-channel mission, the demo's default.
pub const DEFAULT_MISSION: &str = "config/missions/paper_asym.toml";

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mission file.
    #[arg(default_value = DEFAULT_MISSION)]
    pub mission: PathBuf,
    /// Output folder for CSV, .tlog and plots.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    #[command(flatten)]
    pub ctl: super::common::ControllerArgs,
    /// Run the simulator in real time instead of lockstep (takes the mission's duration).
    #[arg(long)]
    pub realtime: bool,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

pub fn run(a: Args) -> Result<()> {
    let params = a.vehicle.load()?;
    let mission = crate::missions::load_mission(&a.mission, &params)?;
    let plan = crate::missions::plan_arms(&mission, &params)?;
    let controller = a.ctl.build(&params)?;
    let name = controller.name();
    let pilot = Pilot::new(params, mission.reference, plan.clone(), controller);
    let vehicle = start_vehicle(&mission, &pilot, &params);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;

    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let (sim, svc, wall) = rt.block_on(async {
        let sitl_sock = UdpSocket::bind("127.0.0.1:0").await?;
        let sitl_addr = sitl_sock.local_addr()?;
        let gcs = UdpSocket::bind("127.0.0.1:0").await?;
        let v = UdpSocket::bind("127.0.0.1:0").await?;
        let g = UdpSocket::bind("127.0.0.1:0").await?;
        let svc_gcs = g.local_addr()?;

        let mut sc = SitlConfig::new(mission.clone(), vehicle);
        sc.lockstep = !a.realtime;
        let (stop_sim, sim_rx) = tokio::sync::oneshot::channel::<()>();
        let sim = tokio::spawn(run_sitl(sc, sitl_sock, async {
            let _ = sim_rx.await;
        }));

        let mut sp = ServicePlan::new(params, mission.clone(), sitl_addr, PeerMode::Fixed(gcs.local_addr()?));
        sp.plan = plan.clone();
        sp.controller = a.ctl.controller.clone();
        sp.controller_opts = a.ctl.opts();
        sp.lockstep = !a.realtime;
        sp.tlog = Some(a.out.join("service.tlog"));
        sp.csv = Some(a.out.join("service.csv"));
        let (stop_svc, svc_rx) = tokio::sync::oneshot::channel::<()>();
        let svc = tokio::spawn(run_service(sp, v, g, async {
            let _ = svc_rx.await;
        }));

        eprintln!(
            "demo: SITL on {sitl_addr} ({}), companion ground-station port {svc_gcs}",
            if a.realtime { "real time" } else { "lockstep" }
        );
        let t0 = Instant::now();
        let limit = Duration::from_secs_f64(mission.duration + 30.0);
        let done = ground_station(&gcs, svc_gcs, limit).await;
        let wall = t0.elapsed();
        let _ = stop_svc.send(());
        let _ = stop_sim.send(());
        let svc = svc.await?.context("companion service")?;
        let sim = sim.await?;
        if let Err(e) = done {
            bail!("{e}");
        }
        anyhow::Ok((sim, svc, wall))
    })?;

    let rows = truth_rows(&mission, &sim);
    let stem = mission.name.clone();
    let csv = a.out.join(format!("{stem}_mavlink.csv"));
    write_csv(&csv, &rows).with_context(|| format!("writing {}", csv.display()))?;
    std::fs::write(a.out.join(format!("{stem}_metrics.json")), serde_json::to_string_pretty(&sim.report)?)?;
    let plots = write_plots(&a.out, &stem, &mission, &rows)?;
    print!("{}", super::fly::metrics_table(&name, &sim.report));
    println!(
        "mission             {} over MAVLink ({})",
        mission.name,
        if a.realtime { "real time" } else { "lockstep" }
    );
    println!(
        "wall time (s)       {:.3} (real-time factor {:.0})",
        wall.as_secs_f64(),
        sim.report.duration / wall.as_secs_f64().max(1e-9)
    );
    println!("commands sent       {}", svc.control.commands);
    println!("tlog frames         {}", svc.tlog_frames);
    eprintln!(
        "demo: wrote {}, {}, {}, {} plots in {}",
        csv.display(),
        a.out.join("service.csv").display(),
        a.out.join("service.tlog").display(),
        plots,
        a.out.display()
    );
    Ok(())
}

/// A minimal ground station: waits for the companion, starts the mission, prints STATUSTEXTs
/// until "mission complete".
async fn ground_station(sock: &UdpSocket, companion: SocketAddr, limit: Duration) -> Result<()> {
    let end = tokio::time::Instant::now() + limit;
    let mut buf = [0u8; 2048];
    let mut started = false;
    let mut seq = 0u8;
    let mut start_sent = None::<tokio::time::Instant>;
    loop {
        let Ok(r) = tokio::time::timeout_at(end, sock.recv_from(&mut buf)).await else {
            bail!("the mission did not complete within {:.0}s", limit.as_secs_f64());
        };
        let (n, _) = r?;
        let mut texts = Vec::new();
        let mut have_state = false;
        let mut accepted = false;
        codec::decode_datagram(&buf[..n], None, |f| match f.msg {
            Ok(MavMessage::STATUSTEXT(s)) => texts.push((f.header.component_id, text_of(&s))),
            Ok(MavMessage::ODOMETRY(_)) => have_state = true,
            Ok(MavMessage::COMMAND_ACK(a)) if a.command == MavCmd::MAV_CMD_MISSION_START => {
                accepted = a.result == MavResult::MAV_RESULT_ACCEPTED;
            }
            _ => {}
        });
        for (comp, t) in &texts {
            eprintln!("  [{}] {t}", if *comp == 1 { "vehicle" } else { "companion" });
            if t.contains("mission complete") {
                return Ok(());
            }
            if t.contains("crash") && *comp == 191 {
                eprintln!("demo: the companion aborted the mission");
            }
        }
        started |= accepted;
        let retry = start_sent.is_none_or(|t| t.elapsed() > Duration::from_secs(1));
        if have_state && !started && retry {
            let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_MISSION_START,
                target_system: 1,
                target_component: 191,
                ..Default::default()
            });
            let f = codec::encode(MavHeader { system_id: 255, component_id: 190, sequence: seq }, &cmd, None);
            seq = seq.wrapping_add(1);
            sock.send_to(f.as_slice(), companion).await?;
            start_sent = Some(tokio::time::Instant::now());
        }
    }
}

/// The vehicle's true trajectory in the `ccdrl fly` CSV layout.
fn truth_rows(mission: &Mission, sim: &SitlReport) -> Vec<LogRow> {
    sim.trajectory
        .iter()
        .map(|s| {
            let r = mission.reference.sample(s.t);
            LogRow {
                t: s.t,
                p: s.state.p.into(),
                v: s.state.v.into(),
                euler: euler_zyx(&s.state.q),
                w: s.state.w.into(),
                p_ref: r.p.into(),
                v_ref: r.v.into(),
                rotors: s.cmd.rotors,
                arms: s.arms,
                arm_sp: s.cmd.arm_setpoints,
                reward: s.reward,
            }
        })
        .collect()
}

fn write_plots(out: &Path, stem: &str, mission: &Mission, rows: &[LogRow]) -> Result<usize> {
    let xz = |f: &dyn Fn(&LogRow) -> (f64, f64)| rows.iter().map(f).collect::<Vec<_>>();
    let mut path = vec![
        Series { name: "flown", points: xz(&|r| (r.p[0], r.p[2])), dashed: false },
        Series { name: "reference", points: xz(&|r| (r.p_ref[0], r.p_ref[2])), dashed: true },
    ];
    for (i, c) in mission.channels.iter().enumerate() {
        // The slot's box seen from the side (x-z): the walls' extent.
        let (x, z, hl, hh) = (c.center[0], c.center[2], c.length / 2.0, c.height / 2.0);
        let name = if i == 0 { "channel walls" } else { "" };
        path.push(Series {
            name,
            points: vec![(x - hl, z - hh), (x + hl, z - hh), (x + hl, z + hh), (x - hl, z + hh), (x - hl, z - hh)],
            dashed: false,
        });
    }
    let charts = [
        (
            format!("{stem}_xz.svg"),
            line_chart(&format!("{stem}: path in the x-z plane"), "x (m)", "z (m)", &path, true),
        ),
        (
            format!("{stem}_error.svg"),
            line_chart(
                &format!("{stem}: position error"),
                "t (s)",
                "|p - p_ref| (m)",
                &[Series {
                    name: "error",
                    points: xz(&|r| {
                        (
                            r.t,
                            ((r.p[0] - r.p_ref[0]).powi(2)
                                + (r.p[1] - r.p_ref[1]).powi(2)
                                + (r.p[2] - r.p_ref[2]).powi(2))
                            .sqrt(),
                        )
                    }),
                    dashed: false,
                }],
                false,
            ),
        ),
        (
            format!("{stem}_arms.svg"),
            line_chart(
                &format!("{stem}: arm lengths"),
                "t (s)",
                "m",
                &(0..4)
                    .map(|i| Series {
                        name: ["l1", "l2", "l3", "l4"][i],
                        points: xz(&|r| (r.t, r.arms[i])),
                        dashed: false,
                    })
                    .collect::<Vec<_>>(),
                false,
            ),
        ),
        (
            format!("{stem}_rotors.svg"),
            line_chart(
                &format!("{stem}: rotor commands"),
                "t (s)",
                "rad/s",
                &(0..4)
                    .map(|i| Series {
                        name: ["n1", "n2", "n3", "n4"][i],
                        points: xz(&|r| (r.t, r.rotors[i])),
                        dashed: false,
                    })
                    .collect::<Vec<_>>(),
                false,
            ),
        ),
    ];
    for (f, svg) in &charts {
        std::fs::write(out.join(f), svg).with_context(|| format!("writing {}", out.join(f).display()))?;
    }
    Ok(charts.len())
}
