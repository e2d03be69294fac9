//! A closable UDP relay between the service and the SITL (a paused simulator).
use super::*;

/// A UDP relay between the service and the SITL that can be closed: while closed, nothing
/// passes either way, which is what the service sees of a paused simulator.
pub struct Gate {
    /// Where the service sends (its vehicle peer).
    pub addr: SocketAddr,
    open: std::sync::Arc<std::sync::atomic::AtomicBool>,
    close_at: std::sync::Arc<std::sync::atomic::AtomicU64>,
    task: JoinHandle<()>,
}

impl Gate {
    pub async fn start(sitl: SocketAddr) -> Gate {
        use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
        let front = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let back = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let addr = front.local_addr().unwrap();
        let open = std::sync::Arc::new(AtomicBool::new(true));
        let close_at = std::sync::Arc::new(AtomicU64::new(u64::MAX));
        let (o, c) = (open.clone(), close_at.clone());
        let task = tokio::spawn(async move {
            let (mut a, mut b) = ([0u8; 2048], [0u8; 2048]);
            let mut svc = None;
            loop {
                tokio::select! {
                    Ok((n, from)) = front.recv_from(&mut a) => {
                        svc = Some(from);
                        if o.load(Ordering::Relaxed) {
                            let _ = back.send_to(&a[..n], sitl).await;
                        }
                    }
                    Ok((n, _)) = back.recv_from(&mut b) => {
                        let at = c.load(Ordering::Relaxed);
                        codec::decode_datagram(&b[..n], None, |f| {
                            if let Ok(MavMessage::ODOMETRY(od)) = &f.msg {
                                if od.time_usec >= at {
                                    o.store(false, Ordering::Relaxed);
                                    c.store(u64::MAX, Ordering::Relaxed);
                                }
                            }
                        });
                        if let (true, Some(s)) = (o.load(Ordering::Relaxed), svc) {
                            let _ = front.send_to(&b[..n], s).await;
                        }
                    }
                }
            }
        });
        Gate { addr, open, close_at, task }
    }

    pub fn set_open(&self, open: bool) {
        self.open.store(open, std::sync::atomic::Ordering::Relaxed);
    }

    /// Closes the gate when the SITL's state reaches vehicle time `t` s (that state is held
    /// back): a pause at an exact point of a lockstep flight, however fast it runs.
    pub fn close_at(&self, t: f64) {
        self.close_at.store((t * 1e6).round() as u64, std::sync::atomic::Ordering::Relaxed);
    }
}

impl Drop for Gate {
    fn drop(&mut self) {
        self.task.abort();
    }
}
