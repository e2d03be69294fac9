//! `ccdrl serve --config config/service.toml`: runs the MAVLink companion service until
//! SIGINT/SIGTERM, then flushes the .tlog and writes the companion-side CSV.
use crate::service::{bind, run_service, ServiceConfig, ServicePlan};
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Service configuration.
    #[arg(long, default_value = "config/service.toml")]
    pub config: PathBuf,
}

/// Resolves on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// Locks every current and future page in RAM (`mlockall`); the error if not permitted. Only
/// as root or with an unlimited RLIMIT_MEMLOCK: under a finite limit, MCL_FUTURE would make a
/// later allocation past the limit fail.
#[cfg(unix)]
fn lock_memory() -> std::io::Result<()> {
    let mut lim = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit writes the struct it is given; geteuid has no preconditions.
    let (ok, root) = unsafe { (libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) == 0, libc::geteuid() == 0) };
    let unlimited = ok && lim.rlim_cur == libc::RLIM_INFINITY;
    if !(root || unlimited) {
        return Err(std::io::Error::other(format!("RLIMIT_MEMLOCK is {} kB, not unlimited", lim.rlim_cur / 1024)));
    }
    // SAFETY: mlockall takes flags only and changes no Rust-visible state.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(unix))]
fn lock_memory() -> std::io::Result<()> {
    Err(std::io::Error::other("not supported on this platform"))
}

/// One malloc arena for the whole service (glibc). A mission start builds a controller (the 16
/// policies, about 0.8 MB) on whichever tokio worker handles it, when its configuration or
/// files changed; with an arena per thread, a second worker's arena grew by a copy of it, a
/// one-time step of about 1 MB in the soak's RSS (docs/reliability.md). The service allocates
/// little per tick, so one shared arena costs nothing measurable. Must run before any thread
/// starts.
fn one_malloc_arena() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; called before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
    }
}

/// Heap touched at start and kept for the service's whole run, bytes ([`reserve_heap`]).
pub const HEAP_RESERVE: usize = 4 << 20;

/// The real-time Linux practice for a locked process (glibc): no trimming of the heap's top, no
/// mmap for large blocks, and a reserve of [`HEAP_RESERVE`] grown and touched once at start, so
/// the service's later allocations come from resident pages. Without it the heap's top grew
/// at each new high-water mark of the transient allocations around a mission start (a
/// blocking-pool thread, a flight folder, the report's strings), in steps of 44-120 kB at
/// random missions of the idle soaks (docs/reliability.md), each step page faults in whichever
/// thread allocated. After [`lock_memory`], so the reserve's pages are locked too.
fn reserve_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; the block is written only within its
    // length and freed once.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, -1);
        libc::mallopt(libc::M_MMAP_MAX, 0);
        let p = libc::malloc(HEAP_RESERVE).cast::<u8>();
        if !p.is_null() {
            // Volatile: the writes (one per page) must not be optimised away with the block.
            for off in (0..HEAP_RESERVE).step_by(4096) {
                std::ptr::write_volatile(p.add(off), 1);
            }
            libc::free(p.cast());
        }
    }
}

pub fn run(a: Args) -> Result<()> {
    one_malloc_arena();
    let cfg = ServiceConfig::load(&a.config)?;
    let plan = ServicePlan::from_config(&cfg, &a.config)?;
    if cfg.lock_memory {
        match lock_memory() {
            Ok(()) => eprintln!("ccdrl serve: memory locked (mlockall)"),
            Err(e) => eprintln!("ccdrl serve: memory not locked ({e}); page faults may delay ticks"),
        }
    }
    reserve_heap();
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let report = rt.block_on(async {
        let (v, g) = bind(&cfg).await?;
        eprintln!(
            "ccdrl serve: vehicle link {} -> {}, ground station {} -> {}{}",
            v.local_addr()?,
            cfg.sim.address,
            g.local_addr()?,
            cfg.gcs.address,
            if plan.signing.is_some() { " (signed)" } else { "" }
        );
        let start = if plan.flight.autostart {
            "autostart: the mission starts as soon as the vehicle's state arrives".to_string()
        } else {
            format!(
                "waiting for MAV_CMD_MISSION_START (to 1/191, or to the vehicle 1/1) from the ground station at {}",
                cfg.gcs.address
            )
        };
        eprintln!(
            "ccdrl serve: mission {} ({:.0} s, {} channels) with {}; {start}",
            plan.flight.mission.name,
            plan.flight.mission.duration,
            plan.flight.mission.channels.len(),
            plan.controller.kind
        );
        let r = run_service(plan, v, g, shutdown_signal()).await.context("running the service")?;
        anyhow::Ok(r)
    })?;
    eprintln!(
        "ccdrl serve: stopped; {} commands sent, {} flight-log frames, {} tlog frames, {} bad datagrams (vehicle) / {} (gcs), {} refused unsigned",
        report.control.commands, report.flight_frames, report.tlog_frames, report.vehicle.bad_datagrams, report.gcs.bad_datagrams, report.gcs.refused_unsigned
    );
    Ok(())
}
