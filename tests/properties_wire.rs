//! Property tests (proptest) of what reads bytes from outside: the datagram decoder (both links,
//! signed and unsigned), the state assembler, the parameter and command handlers, the mission
//! and fence protocol and every TOML loader. Any bytes give an error or a value, never a panic
//! (the entry points are the fuzz targets' own, `fuzz/src/lib.rs`, which also assert their
//! invariants: actuator controls in range, parameters in range, what is decoded re-encodes);
//! and encode-then-decode is the identity, for frames (with and without signing) and for the
//! mission protocol's items.
//!
//! The tampered-payload property was seen to fail once by breaking the code: with the decoder
//! taking every signed frame whose CRC passes as `Valid` (mav/src/codec.rs).
#[allow(dead_code)]
#[path = "../fuzz/src/lib.rs"]
mod entries;

use ccdrl_mav::codec::{self, Signature};
use ccdrl_mav::mission_wire::{Item, Proto};
use mavlink::dialects::common::{MavMessage, ODOMETRY_DATA};
use mavlink::{MavHeader, Message};
use proptest::prelude::*;

fn header(seq: u8) -> MavHeader {
    MavHeader { system_id: 1, component_id: 1, sequence: seq }
}

/// The X.25 CRC of MAVLink (CRC-16/MCRF4XX), written here so the test does not use the codec's.
fn x25(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xffff;
    for &b in bytes {
        let mut t = b ^ (crc & 0xff) as u8;
        t ^= t << 4;
        crc = (crc >> 8) ^ ((t as u16) << 8) ^ ((t as u16) << 3) ^ ((t as u16) >> 4);
    }
    crc
}

fn odometry(v: &[f32; 9], t: u64) -> MavMessage {
    MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec: t,
        x: v[0],
        y: v[1],
        z: v[2],
        vx: v[3],
        vy: v[4],
        vz: v[5],
        rollspeed: v[6],
        pitchspeed: v[7],
        yawspeed: v[8],
        q: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    })
}

fn decode_one(bytes: &[u8], signing: Option<&mavlink::SigningData>) -> Vec<(MavMessage, Signature)> {
    let mut got = Vec::new();
    let rej = codec::decode_datagram(bytes, signing, |f| {
        if let Ok(m) = f.msg {
            got.push((m, f.signature));
        }
    });
    assert!(rej.is_clean() || got.is_empty(), "{rej:?}");
    got
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn any_datagram_decodes_to_frames_or_rejects_never_a_panic(data in prop::collection::vec(any::<u8>(), 0..700)) {
        entries::datagram(&data);
    }

    /// Real state traffic (ODOMETRY and ACTUATOR_OUTPUT_STATUS frames with any values, NaN and
    /// infinities included), some bytes flipped and the datagram cut anywhere: it reaches the
    /// state assembler and the autopilot, not only the framer.
    #[test]
    fn real_state_frames_with_any_values_flips_and_cuts_never_panic(
        frames in prop::collection::vec((prop::array::uniform9(any::<f32>()), any::<u64>(), prop::array::uniform4(any::<f32>())), 1..30),
        flips in prop::collection::vec((any::<usize>(), any::<u8>()), 0..4),
        cut in any::<usize>(),
    ) {
        let mut data = Vec::new();
        for (i, (v, t, rotors)) in frames.iter().enumerate() {
            data.extend_from_slice(codec::encode(header(i as u8), &odometry(v, *t), None).as_slice());
            let mut actuator = [0.0f32; 32];
            actuator[..4].copy_from_slice(rotors);
            let a = mavlink::dialects::common::ACTUATOR_OUTPUT_STATUS_DATA { time_usec: *t, active: 8, actuator };
            let m = MavMessage::ACTUATOR_OUTPUT_STATUS(a);
            data.extend_from_slice(codec::encode(header(i as u8), &m, None).as_slice());
        }
        for (at, x) in flips {
            let n = data.len();
            data[at % n] ^= x;
        }
        data.truncate(cut % (data.len() + 1));
        entries::datagram(&data);
        entries::state_assembler(&data);
    }

    #[test]
    fn any_state_traffic_leaves_the_autopilot_commanding_in_range(data in prop::collection::vec(any::<u8>(), 0..700)) {
        entries::state_assembler(&data);
    }

    #[test]
    fn any_parameter_or_command_traffic_keeps_every_parameter_in_range(data in prop::collection::vec(any::<u8>(), 0..700)) {
        entries::params_commands(&data);
    }

    #[test]
    fn any_mission_or_fence_traffic_is_answered_without_a_panic(data in prop::collection::vec(any::<u8>(), 0..700)) {
        entries::mission_fence(&data);
    }

    #[test]
    fn any_text_as_any_config_file_is_a_value_or_an_error(text in "[ -~\n]{0,400}") {
        entries::toml_configs(text.as_bytes());
    }

    /// A TOML-shaped text (sections and keys the loaders know, values of any type) reaches the
    /// loaders' validation, not only the TOML parser.
    #[test]
    fn any_toml_shaped_config_is_a_value_or_an_error(
        section in prop::sample::select(vec!["", "[plant]\n", "[sensor]\n", "[wind]\n", "[controller]\n", "[failsafe]\n", "[log]\n"]),
        key in prop::sample::select(vec!["mass", "latency", "sigma_p", "kind", "max_tilt_deg", "crash_dist", "steps", "seed", "gust_sigma", "policies"]),
        value in prop::sample::select(vec!["-1", "0", "1e308", "nan", "inf", "\"x\"", "[1, 2]", "true", "0.5", "3"]),
    ) {
        entries::toml_configs(format!("{section}{key} = {value}\n").as_bytes());
    }

    #[test]
    fn an_encoded_frame_decodes_to_the_same_message_unsigned_and_signed(
        v in prop::array::uniform9(-1.0e6f32..1.0e6), t in any::<u64>(), seq in any::<u8>()
    ) {
        let msg = odometry(&v, t);
        let plain = codec::encode(header(seq), &msg, None);
        let got = decode_one(plain.as_slice(), None);
        prop_assert_eq!(got.len(), 1);
        prop_assert_eq!(&got[0].0, &msg);
        prop_assert_eq!(got[0].1, Signature::Unsigned);
        let tx = ccdrl::service::signing::signing_data([9u8; 32], 3);
        let rx = ccdrl::service::signing::signing_data([9u8; 32], 3);
        let signed = codec::encode(header(seq), &msg, Some(&tx));
        let got = decode_one(signed.as_slice(), Some(&rx));
        prop_assert_eq!(got.len(), 1);
        prop_assert_eq!(&got[0].0, &msg);
        prop_assert_eq!(got[0].1, Signature::Valid);
    }

    /// A signed frame whose payload was changed on the way, its CRC made good again (so only
    /// the signature can tell), is refused: `Invalid`, never `Valid`.
    #[test]
    fn a_tampered_payload_with_a_good_crc_is_refused_by_the_signature(
        v in prop::array::uniform9(1.0f32..1.0e6), at in 0usize..36, flip in 1u8..=255
    ) {
        let msg = odometry(&v, 1_000_000);
        let tx = ccdrl::service::signing::signing_data([5u8; 32], 1);
        let rx = ccdrl::service::signing::signing_data([5u8; 32], 1);
        let mut f = codec::encode(header(0), &msg, Some(&tx)).as_slice().to_vec();
        let len = f[1] as usize;
        let at = at % len;
        f[10 + at] ^= flip;
        let mut crc_in = f[1..10 + len].to_vec();
        crc_in.push(MavMessage::extra_crc(msg.message_id()));
        let crc = x25(&crc_in).to_le_bytes();
        f[10 + len] = crc[0];
        f[11 + len] = crc[1];
        let mut sigs = Vec::new();
        let rej = codec::decode_datagram(&f, Some(&rx), |fr| sigs.push(fr.signature));
        prop_assert!(rej.bad_frames == 0, "the CRC was made good: {:?}", rej);
        prop_assert_eq!(sigs, vec![Signature::Invalid]);
    }

    #[test]
    fn a_mission_item_encodes_and_parses_to_itself(
        seq in any::<u16>(), command in any::<u16>(), current in 0u8..2, auto in 0u8..2,
        param in prop::array::uniform4(-1.0e6f32..1.0e6), x in any::<i32>(), y in any::<i32>(),
        z in -1.0e4f32..1.0e4, mission_type in prop::sample::select(vec![0u8, 1, 2]),
        frame in prop::sample::select(vec![0u8, 3, 5, 6, 10, 11]),
    ) {
        let item = Item { seq, frame, command, current, autocontinue: auto, param, x, y, z, mission_type };
        let p = Proto::ItemInt(item);
        let (id, _, payload) = p.encode((1, 191));
        let (back, target) = Proto::parse(id, &payload).expect("parses");
        prop_assert_eq!(back, p);
        prop_assert_eq!(target, (1, 191));
        for q in [
            Proto::Count { count: seq, mission_type },
            Proto::RequestInt { seq, mission_type },
            Proto::Ack { result: current, mission_type },
            Proto::ClearAll { mission_type },
            Proto::RequestList { mission_type },
        ] {
            let (id, _, payload) = q.encode((1, 191));
            prop_assert_eq!(Proto::parse(id, &payload).map(|(p, _)| p), Some(q));
        }
    }
}
