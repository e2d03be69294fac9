//! MAVLink 2 framing for one UDP datagram at a time: encode (optionally signed) and decode.
//!
//! A datagram is parsed on its own, so a truncated or corrupt datagram can never swallow
//! the next one (a byte-stream parser over UDP can hold a valid frame hostage behind a
//! half frame, which would stall a lockstep loop). Framing follows
//! <https://mavlink.io/en/guide/serialization.html>; CRCs, message (de)serialisation and
//! signatures are the `mavlink` crate's own.
use mavlink::dialects::common::MavMessage;
use mavlink::error::ParserError;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message, SigningData};

/// Longest MAVLink 2 frame (280 bytes with signature).
pub const MAX_FRAME: usize = mavlink::consts::MAX_FRAME_SIZE;
const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const HEADER_V2: usize = 10; // STX + 9 header bytes
const IFLAG_SIGNED: u8 = 0x01;
const SIGNATURE: usize = 13;

/// One encoded frame, fixed-size so the hot path does not allocate.
#[derive(Clone, Copy)]
pub struct FrameBuf {
    /// Frame bytes; only `..len` are meaningful.
    pub bytes: [u8; MAX_FRAME],
    /// Frame length in bytes.
    pub len: usize,
}

impl FrameBuf {
    /// The frame's bytes.
    pub fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

impl std::fmt::Debug for FrameBuf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FrameBuf({} bytes)", self.len)
    }
}

/// Encodes `msg` as a MAVLink 2 frame, signed when `signing` is given.
pub fn encode(header: MavHeader, msg: &MavMessage, signing: Option<&SigningData>) -> FrameBuf {
    let mut payload = [0u8; 255];
    let n = msg.ser(MavlinkVersion::V2, &mut payload);
    let id = msg.message_id();
    encode_payload(header, id, MavMessage::extra_crc(id), &payload[..n], signing)
}

/// Encodes an already serialised payload (used for replies the dialect's enums cannot
/// express, e.g. a COMMAND_ACK for a command id the dialect does not know).
pub fn encode_payload(
    header: MavHeader,
    msg_id: u32,
    extra_crc: u8,
    payload: &[u8],
    signing: Option<&SigningData>,
) -> FrameBuf {
    // MAVLink 2 trims trailing zero bytes of the payload (but keeps at least one).
    let mut n = payload.len().min(255);
    while n > 1 && payload[n - 1] == 0 {
        n -= 1;
    }
    let mut raw = [0u8; MAX_FRAME];
    let id = msg_id.to_le_bytes();
    raw[..HEADER_V2].copy_from_slice(&[
        STX_V2,
        n as u8,
        if signing.is_some() { IFLAG_SIGNED } else { 0 },
        0,
        header.sequence,
        header.system_id as u8,
        header.component_id,
        id[0],
        id[1],
        id[2],
    ]);
    raw[HEADER_V2..HEADER_V2 + n].copy_from_slice(&payload[..n]);
    let crc = mavlink::calculate_crc(&raw[1..HEADER_V2 + n], extra_crc);
    raw[HEADER_V2 + n..HEADER_V2 + n + 2].copy_from_slice(&crc.to_le_bytes());
    let mut len = HEADER_V2 + n + 2;
    if let Some(sd) = signing {
        let mut m = MAVLinkV2MessageRaw::from_bytes_unparsed(raw);
        sd.sign_message(&mut m);
        raw = m.into_inner();
        len += SIGNATURE;
    }
    FrameBuf { bytes: raw, len }
}

/// How a received frame stands with respect to signing
/// (<https://mavlink.io/en/guide/message_signing.html>).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signature {
    /// No signature attached.
    Unsigned,
    /// Signed with the key, and its timestamp is newer than the last one accepted from the same
    /// stream (link id, system, component) on this link.
    Valid,
    /// Signed, but with another key, or its timestamp is not newer than the last one accepted
    /// from its stream (a replay), or a new stream starts more than a minute in the past.
    Invalid,
    /// Signed, but decoded without a key, so nothing was checked (never taken for `Valid`).
    Unchecked,
}

/// A frame that passed the CRC check.
#[derive(Debug)]
pub struct Frame<'a> {
    /// Sender and sequence.
    pub header: MavHeader,
    /// Message id.
    pub msg_id: u32,
    /// The message, or why the payload could not be decoded (e.g. an enum value the dialect
    /// lacks, such as an unknown MAV_CMD).
    pub msg: Result<MavMessage, ParserError>,
    /// The raw payload (for decoding what the dialect cannot).
    pub payload: &'a [u8],
    /// The raw frame as received (for the .tlog and forwarding).
    pub raw: &'a [u8],
    /// Signature status.
    pub signature: Signature,
}

/// What was thrown away while parsing a datagram.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rejects {
    /// Bytes that were not part of any accepted frame.
    pub junk_bytes: usize,
    /// Candidate frames with a bad CRC, an unknown message id or an unsupported flag.
    pub bad_frames: usize,
    /// Frames cut off by the end of the datagram.
    pub truncated: usize,
    /// MAVLink 1 frames (this project speaks MAVLink 2 only).
    pub mavlink1: usize,
}

impl Rejects {
    /// True when nothing was rejected.
    pub fn is_clean(&self) -> bool {
        *self == Rejects::default()
    }
}

/// Parses every frame in one datagram, calling `on_frame` for each CRC-valid MAVLink 2
/// frame, and returns what was rejected. Never panics, whatever the bytes.
///
/// With `signing`, each signed frame's signature is checked against its key and its timestamp
/// against the last one accepted from the same stream (`signing` records it), so a replayed
/// frame comes out [`Signature::Invalid`]; without, a signed frame is [`Signature::Unchecked`].
pub fn decode_datagram<'a>(
    data: &'a [u8],
    signing: Option<&SigningData>,
    mut on_frame: impl FnMut(Frame<'a>),
) -> Rejects {
    let mut rej = Rejects::default();
    let mut i = 0;
    while i < data.len() {
        let b = data[i];
        if b != STX_V2 {
            if b == STX_V1 && v1_frame_at(&data[i..]) {
                rej.mavlink1 += 1;
                let len = 8 + data[i + 1] as usize;
                i += len;
                continue;
            }
            rej.junk_bytes += 1;
            i += 1;
            continue;
        }
        let rest = &data[i..];
        if rest.len() < HEADER_V2 + 2 {
            rej.truncated += 1;
            rej.junk_bytes += rest.len();
            break;
        }
        let plen = rest[1] as usize;
        let iflags = rest[2];
        let signed = iflags & IFLAG_SIGNED != 0;
        let flen = HEADER_V2 + plen + 2 + if signed { SIGNATURE } else { 0 };
        if iflags & !IFLAG_SIGNED != 0 {
            rej.bad_frames += 1;
            rej.junk_bytes += 1;
            i += 1;
            continue;
        }
        if rest.len() < flen {
            // Either a cut-off frame or a stray 0xFD; look for a later frame either way.
            rej.truncated += 1;
            rej.junk_bytes += 1;
            i += 1;
            continue;
        }
        let msg_id = u32::from_le_bytes([rest[7], rest[8], rest[9], 0]);
        let Some(extra) = extra_crc(msg_id) else {
            rej.bad_frames += 1;
            rej.junk_bytes += 1;
            i += 1;
            continue;
        };
        let crc = u16::from_le_bytes([rest[HEADER_V2 + plen], rest[HEADER_V2 + plen + 1]]);
        if mavlink::calculate_crc(&rest[1..HEADER_V2 + plen], extra) != crc {
            rej.bad_frames += 1;
            rej.junk_bytes += 1;
            i += 1;
            continue;
        }
        let raw = &rest[..flen];
        let payload = &rest[HEADER_V2..HEADER_V2 + plen];
        let signature = match (signed, signing) {
            (false, _) => Signature::Unsigned,
            (true, None) => Signature::Unchecked,
            (true, Some(sd)) => {
                let mut buf = [0u8; MAX_FRAME];
                buf[..flen].copy_from_slice(raw);
                if sd.verify_signature(&MAVLinkV2MessageRaw::from_bytes_unparsed(buf)) {
                    Signature::Valid
                } else {
                    Signature::Invalid
                }
            }
        };
        let header = MavHeader { system_id: rest[5] as u32, component_id: rest[6], sequence: rest[4] };
        let msg = MavMessage::parse(MavlinkVersion::V2, msg_id, payload);
        on_frame(Frame { header, msg_id, msg, payload, raw, signature });
        i += flen;
    }
    rej
}

/// The dialect's CRC_EXTRA for `id`, or None for an id the common dialect lacks.
fn extra_crc(id: u32) -> Option<u8> {
    // `MavMessage::extra_crc` returns 0 for unknown ids; a real message never has a
    // default message of that id, so ask for one to tell them apart.
    MavMessage::default_message_from_id(id).map(|_| MavMessage::extra_crc(id))
}

/// True when a CRC-plausible MAVLink 1 frame starts here (counted, not accepted).
fn v1_frame_at(rest: &[u8]) -> bool {
    if rest.len() < 8 {
        return false;
    }
    let len = 8 + rest[1] as usize;
    if rest.len() < len {
        return false;
    }
    let Some(extra) = extra_crc(rest[5] as u32) else {
        return false;
    };
    let crc = u16::from_le_bytes([rest[len - 2], rest[len - 1]]);
    mavlink::calculate_crc(&rest[1..len - 2], extra) == crc
}

#[cfg(test)]
#[path = "codec_tests.rs"]
mod tests;
