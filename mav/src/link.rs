//! A MAVLink 2 UDP endpoint: one socket, one peer, our own header, optional signing,
//! counters for rejected input and an optional tap that copies every frame to a .tlog.
//!
//! `send` takes `&self` (tokio's `UdpSocket::send_to` does), so one `Arc<Link>` serves a
//! receive task and any number of senders; the peer address is a `std` mutex, never held across
//! an await. A signing link also orders its sends (an async mutex from signing to the socket):
//! the receiver refuses a signature timestamp that is not newer than the last one of its
//! stream, so two tasks' frames must not overtake each other between signing and sending.
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, SigningData};
use tokio::net::UdpSocket;
use tokio::sync::mpsc;

use crate::codec::{self, FrameBuf, Signature};

/// Largest UDP datagram we read (bigger ones are truncated by the OS and then counted).
pub const MAX_DATAGRAM: usize = 2048;

/// Largest datagram [`Link::send_frames`] packs (under every path MTU on loopback and LAN).
pub const BATCH_BYTES: usize = 1200;

/// One frame copied to the traffic log, with the wall-clock time it was seen.
#[derive(Clone, Copy, Debug)]
pub struct TapFrame {
    /// Microseconds since the Unix epoch (the .tlog timestamp).
    pub t_us: u64,
    /// The frame.
    pub frame: FrameBuf,
}

/// Counters of one link (all monotonic).
#[derive(Debug, Default)]
pub struct LinkStats {
    /// Datagrams received.
    pub datagrams: AtomicU64,
    /// Frames accepted (CRC-valid MAVLink 2).
    pub frames_in: AtomicU64,
    /// Frames sent.
    pub frames_out: AtomicU64,
    /// Datagrams that held anything that was not a valid frame.
    pub bad_datagrams: AtomicU64,
    /// Bytes that were not part of any accepted frame.
    pub junk_bytes: AtomicU64,
    /// Frames refused for their signature (missing when required, or wrong).
    pub refused_unsigned: AtomicU64,
    /// Frames whose payload the dialect could not decode.
    pub undecodable: AtomicU64,
    /// Send errors.
    pub send_errors: AtomicU64,
}

/// A snapshot of [`LinkStats`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StatsSnapshot {
    /// See [`LinkStats::datagrams`].
    pub datagrams: u64,
    /// See [`LinkStats::frames_in`].
    pub frames_in: u64,
    /// See [`LinkStats::frames_out`].
    pub frames_out: u64,
    /// See [`LinkStats::bad_datagrams`].
    pub bad_datagrams: u64,
    /// See [`LinkStats::junk_bytes`].
    pub junk_bytes: u64,
    /// See [`LinkStats::refused_unsigned`].
    pub refused_unsigned: u64,
    /// See [`LinkStats::undecodable`].
    pub undecodable: u64,
    /// See [`LinkStats::send_errors`].
    pub send_errors: u64,
}

impl LinkStats {
    /// Reads every counter.
    pub fn snapshot(&self) -> StatsSnapshot {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        StatsSnapshot {
            datagrams: g(&self.datagrams),
            frames_in: g(&self.frames_in),
            frames_out: g(&self.frames_out),
            bad_datagrams: g(&self.bad_datagrams),
            junk_bytes: g(&self.junk_bytes),
            refused_unsigned: g(&self.refused_unsigned),
            undecodable: g(&self.undecodable),
            send_errors: g(&self.send_errors),
        }
    }
}

/// How the peer address is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeerMode {
    /// Send to a fixed address (mavlink-router's "udp client", `udpout:`).
    Fixed(SocketAddr),
    /// Reply to whoever sent the last valid frame (`udpin:`); silent until then.
    Learn,
}

/// A received frame, owned (so the datagram buffer can be reused).
#[derive(Debug)]
pub struct RxFrame {
    /// Sender and sequence.
    pub header: MavHeader,
    /// Message id.
    pub msg_id: u32,
    /// The message, or why the dialect could not decode its payload.
    pub msg: Result<MavMessage, String>,
    /// The raw frame.
    pub raw: FrameBuf,
    /// Signature status.
    pub signature: Signature,
}

impl RxFrame {
    /// The raw payload bytes.
    pub fn payload(&self) -> &[u8] {
        let n = self.raw.bytes[1] as usize;
        &self.raw.bytes[10..10 + n]
    }
}

/// A MAVLink 2 UDP endpoint.
pub struct Link {
    name: &'static str,
    sock: UdpSocket,
    mode: PeerMode,
    peer: Mutex<Option<SocketAddr>>,
    sys: u8,
    comp: u8,
    seq: AtomicU8,
    signing: Option<SigningData>,
    /// Held from signing a frame until it is on the socket (signing links only).
    sign_order: tokio::sync::Mutex<()>,
    tap: Option<mpsc::Sender<TapFrame>>,
    /// Counters.
    pub stats: LinkStats,
}

/// Microseconds since the Unix epoch.
pub fn unix_us() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_micros() as u64).unwrap_or(0)
}

impl Link {
    /// Wraps a bound socket. `signing` signs every outgoing frame and checks incoming
    /// signatures; `tap` receives a copy of every frame in and out.
    pub fn new(
        name: &'static str,
        sock: UdpSocket,
        mode: PeerMode,
        (sys, comp): (u8, u8),
        signing: Option<SigningData>,
        tap: Option<mpsc::Sender<TapFrame>>,
    ) -> Arc<Self> {
        let peer = match mode {
            PeerMode::Fixed(a) => Some(a),
            PeerMode::Learn => None,
        };
        Arc::new(Link {
            name,
            sock,
            mode,
            peer: Mutex::new(peer),
            sys,
            comp,
            seq: AtomicU8::new(0),
            signing,
            sign_order: tokio::sync::Mutex::new(()),
            tap,
            stats: LinkStats::default(),
        })
    }

    /// The socket's local address (useful after binding port 0).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    /// The current peer, if known.
    pub fn peer(&self) -> Option<SocketAddr> {
        *self.peer.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// True when outgoing frames are signed.
    pub fn signing(&self) -> bool {
        self.signing.is_some()
    }

    /// Encodes and sends `msg` with our header. Returns false when there is no peer yet
    /// or the send failed (counted); a link never fails its caller.
    pub async fn send(&self, msg: &MavMessage) -> bool {
        let _order = self.order().await;
        let header = MavHeader {
            system_id: self.sys as u32,
            component_id: self.comp,
            sequence: self.seq.fetch_add(1, Ordering::Relaxed),
        };
        let f = codec::encode(header, msg, self.signing.as_ref());
        self.send_frame(&f).await
    }

    /// Sends `msg` under another component's `header` (forwarding with re-signing).
    pub async fn send_as(&self, header: MavHeader, msg: &MavMessage) -> bool {
        let _order = self.order().await;
        let f = codec::encode(header, msg, self.signing.as_ref());
        self.send_frame(&f).await
    }

    /// Sends an already encoded payload with our header (see [`codec::encode_payload`]).
    pub async fn send_payload(&self, msg_id: u32, extra_crc: u8, payload: &[u8]) -> bool {
        let _order = self.order().await;
        let header = MavHeader {
            system_id: self.sys as u32,
            component_id: self.comp,
            sequence: self.seq.fetch_add(1, Ordering::Relaxed),
        };
        let f = codec::encode_payload(header, msg_id, extra_crc, payload, self.signing.as_ref());
        self.send_frame(&f).await
    }

    /// On a signing link, the guard that keeps signing order = sending order.
    async fn order(&self) -> Option<tokio::sync::MutexGuard<'_, ()>> {
        match self.signing {
            Some(_) => Some(self.sign_order.lock().await),
            None => None,
        }
    }

    /// Sends `frames` (forwarding: each under its sender's header) packed several to a datagram
    /// of at most [`BATCH_BYTES`], as PX4 and mavlink-router do, so a burst of telemetry takes
    /// few datagrams of a receiver's socket buffer. Each frame goes to the tap on its own. On a
    /// signing link each is re-signed from its raw payload (extension fields kept). Returns the
    /// frames sent.
    pub async fn send_frames(&self, frames: &[FrameBuf]) -> usize {
        let Some(peer) = self.peer() else { return 0 };
        let _order = self.order().await;
        let mut out: Vec<FrameBuf> = Vec::with_capacity(frames.len());
        for f in frames {
            match &self.signing {
                None => out.push(*f),
                Some(sd) => {
                    let b = &f.bytes[..f.len];
                    if f.len < 12 || b[0] != 0xFD {
                        continue;
                    }
                    let n = b[1] as usize;
                    let header = MavHeader { sequence: b[4], system_id: b[5] as u32, component_id: b[6] };
                    let id = u32::from_le_bytes([b[7], b[8], b[9], 0]);
                    let crc = <MavMessage as mavlink::Message>::extra_crc(id);
                    out.push(codec::encode_payload(header, id, crc, &b[10..10 + n], Some(sd)));
                }
            }
        }
        let mut sent = 0;
        let mut buf = Vec::with_capacity(BATCH_BYTES);
        let mut start = 0;
        for (i, f) in out.iter().enumerate() {
            if !buf.is_empty() && buf.len() + f.len > BATCH_BYTES {
                sent += self.send_datagram(&buf, &out[start..i], peer).await;
                buf.clear();
                start = i;
            }
            buf.extend_from_slice(f.as_slice());
        }
        if !buf.is_empty() {
            sent += self.send_datagram(&buf, &out[start..], peer).await;
        }
        sent
    }

    async fn send_datagram(&self, buf: &[u8], frames: &[FrameBuf], peer: SocketAddr) -> usize {
        match self.sock.send_to(buf, peer).await {
            Ok(_) => {
                self.stats.frames_out.fetch_add(frames.len() as u64, Ordering::Relaxed);
                for f in frames {
                    self.log(f).await;
                }
                frames.len()
            }
            Err(e) => {
                if self.stats.send_errors.fetch_add(1, Ordering::Relaxed).is_multiple_of(1000) {
                    tracing::debug!(link = self.name, error = %e, "send failed");
                }
                0
            }
        }
    }

    /// Sends a frame as is (forwarding: the original sender's header and signature stay).
    pub async fn send_frame(&self, f: &FrameBuf) -> bool {
        let Some(peer) = self.peer() else { return false };
        match self.sock.send_to(f.as_slice(), peer).await {
            Ok(_) => {
                self.stats.frames_out.fetch_add(1, Ordering::Relaxed);
                self.log(f).await;
                true
            }
            Err(e) => {
                if self.stats.send_errors.fetch_add(1, Ordering::Relaxed).is_multiple_of(1000) {
                    tracing::debug!(link = self.name, error = %e, "send failed");
                }
                false
            }
        }
    }

    async fn log(&self, f: &FrameBuf) {
        if let Some(tap) = &self.tap {
            let _ = tap.send(TapFrame { t_us: unix_us(), frame: *f }).await;
        }
    }

    /// Waits for the next datagram, decodes it into `out` (cleared first), copies each
    /// accepted frame to the tap, learns the peer (in [`PeerMode::Learn`]) and counts and
    /// logs (rate-limited) whatever was rejected. `out` may come back empty.
    ///
    /// On a signing link the peer is learned from a validly signed frame; an unsigned or
    /// wrongly signed one sets it only while none is known (so the sender can be told that
    /// signing is required), and never takes the replies away from a known peer.
    pub async fn recv(&self, buf: &mut [u8; MAX_DATAGRAM], out: &mut Vec<RxFrame>) -> SocketAddr {
        out.clear();
        let (n, from) = loop {
            match self.sock.recv_from(buf).await {
                Ok(r) => break r,
                // e.g. ICMP port unreachable after sending to a dead peer (Linux).
                Err(_) => tokio::task::yield_now().await,
            }
        };
        self.stats.datagrams.fetch_add(1, Ordering::Relaxed);
        let rej = codec::decode_datagram(&buf[..n], self.signing.as_ref(), |f| {
            let mut raw = FrameBuf { bytes: [0; codec::MAX_FRAME], len: f.raw.len() };
            raw.bytes[..f.raw.len()].copy_from_slice(f.raw);
            if f.msg.is_err() {
                self.stats.undecodable.fetch_add(1, Ordering::Relaxed);
            }
            out.push(RxFrame {
                header: f.header,
                msg_id: f.msg_id,
                msg: f.msg.map_err(|e| e.to_string()),
                raw,
                signature: f.signature,
            });
        });
        self.stats.frames_in.fetch_add(out.len() as u64, Ordering::Relaxed);
        if !out.is_empty() && self.mode == PeerMode::Learn {
            let trusted = self.signing.is_none() || out.iter().any(|f| f.signature == Signature::Valid);
            let mut peer = self.peer.lock().unwrap_or_else(|e| e.into_inner());
            if trusted || peer.is_none() {
                *peer = Some(from);
            }
        }
        if !rej.is_clean() {
            self.stats.junk_bytes.fetch_add(rej.junk_bytes as u64, Ordering::Relaxed);
            let k = self.stats.bad_datagrams.fetch_add(1, Ordering::Relaxed) + 1;
            if k.is_power_of_two() {
                tracing::warn!(link = self.name, %from, total = k, ?rej, "rejected malformed MAVLink input");
            }
        }
        if self.tap.is_some() {
            for f in out.iter() {
                self.log(&f.raw).await;
            }
        }
        from
    }

    /// Counts a frame refused for its signature.
    pub fn count_refused(&self) {
        self.stats.refused_unsigned.fetch_add(1, Ordering::Relaxed);
    }
}
