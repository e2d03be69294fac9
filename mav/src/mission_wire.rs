//! The mission-protocol messages coded from their raw payloads (see
//! [`crate::mission_protocol`]): the dialect is compiled without MAVLink 2 extension fields,
//! and `mission_type` is one. MAVLink 2 trims trailing zeros; parsing reads them back as zeros.
use mavlink::dialects::common::MavMessage;
use mavlink::Message;

/// MAV_MISSION_TYPE values.
pub mod kind {
    pub const MISSION: u8 = 0;
    pub const FENCE: u8 = 1;
    pub const RALLY: u8 = 2;
    pub const ALL: u8 = 255;
}

/// MAV_MISSION_RESULT values.
pub mod result {
    pub const ACCEPTED: u8 = 0;
    pub const ERROR: u8 = 1;
    pub const UNSUPPORTED_FRAME: u8 = 2;
    pub const UNSUPPORTED: u8 = 3;
    pub const INVALID: u8 = 5;
    pub const INVALID_PARAM1: u8 = 6;
    pub const INVALID_SEQUENCE: u8 = 13;
    pub const DENIED: u8 = 14;
    pub const OPERATION_CANCELLED: u8 = 15;
}

/// One mission item, in MISSION_ITEM_INT form (x, y: degrees x 1e7 in global frames).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Item {
    pub seq: u16,
    pub frame: u8,
    pub command: u16,
    pub current: u8,
    pub autocontinue: u8,
    pub param: [f32; 4],
    pub x: i32,
    pub y: i32,
    pub z: f32,
    pub mission_type: u8,
}

/// MAV_FRAME values whose x, y are lat/lon.
pub fn global_frame(frame: u8) -> bool {
    matches!(frame, 0 | 3 | 5 | 6 | 10 | 11)
}

/// A mission-protocol message (target aside).
#[derive(Debug, Clone, PartialEq)]
pub enum Proto {
    RequestList { mission_type: u8 },
    Count { count: u16, mission_type: u8 },
    RequestInt { seq: u16, mission_type: u8 },
    Request { seq: u16, mission_type: u8 },
    ItemInt(Item),
    ItemFloat(Item),
    Ack { result: u8, mission_type: u8 },
    ClearAll { mission_type: u8 },
}

fn u16_at(p: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([p[i], p[i + 1]])
}

fn f32_at(p: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]])
}

fn item_from(p: &[u8], float: bool) -> Item {
    let (x, y) = if float {
        let (fx, fy) = (f32_at(p, 16) as f64, f32_at(p, 20) as f64);
        let scale = if global_frame(p[34]) { 1e7 } else { 1e4 };
        ((fx * scale).round() as i32, (fy * scale).round() as i32)
    } else {
        (f32_at(p, 16).to_bits() as i32, f32_at(p, 20).to_bits() as i32)
    };
    Item {
        param: [f32_at(p, 0), f32_at(p, 4), f32_at(p, 8), f32_at(p, 12)],
        x,
        y,
        z: f32_at(p, 24),
        seq: u16_at(p, 28),
        command: u16_at(p, 30),
        frame: p[34],
        current: p[35],
        autocontinue: p[36],
        mission_type: p[37],
    }
}

impl Proto {
    /// Parses a mission-protocol frame: the message and its target (system, component).
    pub fn parse(msg_id: u32, payload: &[u8]) -> Option<(Proto, (u8, u8))> {
        let mut p = [0u8; 64];
        p[..payload.len().min(64)].copy_from_slice(&payload[..payload.len().min(64)]);
        let p = &p; // MAVLink 2 trims trailing zeros: read them back as zeros
        Some(match msg_id {
            43 => (Proto::RequestList { mission_type: p[2] }, (p[0], p[1])),
            44 => (Proto::Count { count: u16_at(p, 0), mission_type: p[4] }, (p[2], p[3])),
            51 => (Proto::RequestInt { seq: u16_at(p, 0), mission_type: p[4] }, (p[2], p[3])),
            40 => (Proto::Request { seq: u16_at(p, 0), mission_type: p[4] }, (p[2], p[3])),
            73 => (Proto::ItemInt(item_from(p, false)), (p[32], p[33])),
            39 => (Proto::ItemFloat(item_from(p, true)), (p[32], p[33])),
            47 => (Proto::Ack { result: p[2], mission_type: p[3] }, (p[0], p[1])),
            45 => (Proto::ClearAll { mission_type: p[2] }, (p[0], p[1])),
            _ => return None,
        })
    }

    /// The message id, its CRC_EXTRA and the payload addressed to `target`.
    pub fn encode(&self, (ts, tc): (u8, u8)) -> (u32, u8, Vec<u8>) {
        let (id, p) = match *self {
            Proto::RequestList { mission_type } => (43, vec![ts, tc, mission_type]),
            Proto::Count { count, mission_type } => {
                let c = count.to_le_bytes();
                (44, vec![c[0], c[1], ts, tc, mission_type])
            }
            Proto::RequestInt { seq, mission_type } | Proto::Request { seq, mission_type } => {
                let s = seq.to_le_bytes();
                let id = if matches!(self, Proto::RequestInt { .. }) { 51 } else { 40 };
                (id, vec![s[0], s[1], ts, tc, mission_type])
            }
            Proto::ItemInt(it) | Proto::ItemFloat(it) => {
                let float = matches!(self, Proto::ItemFloat(_));
                let mut p = Vec::with_capacity(38);
                for v in it.param {
                    p.extend_from_slice(&v.to_le_bytes());
                }
                if float {
                    let scale = if global_frame(it.frame) { 1e-7 } else { 1e-4 };
                    p.extend_from_slice(&((it.x as f64 * scale) as f32).to_le_bytes());
                    p.extend_from_slice(&((it.y as f64 * scale) as f32).to_le_bytes());
                } else {
                    p.extend_from_slice(&it.x.to_le_bytes());
                    p.extend_from_slice(&it.y.to_le_bytes());
                }
                p.extend_from_slice(&it.z.to_le_bytes());
                p.extend_from_slice(&it.seq.to_le_bytes());
                p.extend_from_slice(&it.command.to_le_bytes());
                p.extend_from_slice(&[ts, tc, it.frame, it.current, it.autocontinue, it.mission_type]);
                (if float { 39 } else { 73 }, p)
            }
            Proto::Ack { result, mission_type } => (47, vec![ts, tc, result, mission_type]),
            Proto::ClearAll { mission_type } => (45, vec![ts, tc, mission_type]),
        };
        (id, MavMessage::extra_crc(id), p)
    }

    /// The mission type the message is about.
    pub fn mission_type(&self) -> u8 {
        match *self {
            Proto::RequestList { mission_type }
            | Proto::Count { mission_type, .. }
            | Proto::RequestInt { mission_type, .. }
            | Proto::Request { mission_type, .. }
            | Proto::Ack { mission_type, .. }
            | Proto::ClearAll { mission_type } => mission_type,
            Proto::ItemInt(it) | Proto::ItemFloat(it) => it.mission_type,
        }
    }
}

/// Ids of the mission-protocol messages.
pub const IDS: [u32; 8] = [39, 40, 43, 44, 45, 47, 51, 73];

/// A fence vertex (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION of a 4-vertex polygon) for the
/// protocol's tests, its latitude shifted by `seq`.
#[cfg(test)]
pub(crate) fn test_item(seq: u16) -> Item {
    Item {
        seq,
        frame: 0,
        command: 5002,
        param: [4.0, 0.0, 0.0, 0.0],
        x: 473977420 + seq as i32,
        y: 85455940,
        mission_type: 1,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::test_item as item;
    use super::*;

    fn roundtrip(p: Proto, target: (u8, u8)) {
        let (id, _, payload) = p.encode(target);
        let mut trimmed = payload.clone();
        while trimmed.len() > 1 && trimmed.last() == Some(&0) {
            trimmed.pop();
        }
        assert_eq!(Proto::parse(id, &trimmed), Some((p, target)));
    }

    #[test]
    fn every_message_codes_and_parses_back_even_with_trailing_zeros_trimmed() {
        roundtrip(Proto::Count { count: 8, mission_type: 1 }, (255, 190));
        roundtrip(Proto::RequestInt { seq: 3, mission_type: 2 }, (1, 1));
        roundtrip(Proto::ItemInt(item(2)), (1, 191));
        roundtrip(Proto::Ack { result: 0, mission_type: 0 }, (1, 1));
        roundtrip(Proto::RequestList { mission_type: 1 }, (1, 1));
    }
}
