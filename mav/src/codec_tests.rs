//! Tests of the datagram codec (`codec.rs`).
use super::*;
use mavlink::dialects::common::*;
use mavlink::SigningConfig;

fn hb() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 7,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn hdr() -> MavHeader {
    MavHeader { system_id: 1, component_id: 1, sequence: 9 }
}

#[test]
fn an_encoded_frame_decodes_to_the_same_message() {
    let f = encode(hdr(), &hb(), None);
    let mut got = vec![];
    let rej = decode_datagram(f.as_slice(), None, |fr| got.push((fr.header, fr.msg.unwrap())));
    assert!(rej.is_clean());
    assert_eq!(got, vec![(hdr(), hb())]);
}

#[test]
fn the_crate_reader_accepts_our_frames() {
    let f = encode(hdr(), &hb(), None);
    let mut r = mavlink::MavlinkReader::new(f.as_slice());
    let (h, m): (MavHeader, MavMessage) = r.read_message(MavlinkVersion::V2).unwrap();
    assert_eq!((h, m), (hdr(), hb()));
}

#[test]
fn two_frames_in_one_datagram_both_decode() {
    let a = encode(hdr(), &hb(), None);
    let mut d = a.as_slice().to_vec();
    d.extend_from_slice(a.as_slice());
    let mut n = 0;
    assert!(decode_datagram(&d, None, |_| n += 1).is_clean());
    assert_eq!(n, 2);
}

#[test]
fn a_truncated_frame_is_counted_and_does_not_hide_the_next() {
    let a = encode(hdr(), &hb(), None);
    let mut d = a.as_slice()[..a.len - 3].to_vec();
    d.extend_from_slice(a.as_slice());
    let mut n = 0;
    let rej = decode_datagram(&d, None, |_| n += 1);
    assert_eq!(n, 1);
    // Exactly the cut-off frame's bytes are junk; the whole frame after it is not.
    assert_eq!(rej.junk_bytes, a.len - 3, "{rej:?}");
    assert!(rej.bad_frames + rej.truncated > 0, "{rej:?}");
}

/// Every byte of a datagram is either in an accepted frame, in a counted MAVLink 1 frame, or
/// counted as junk.
fn accounted(d: &[u8]) -> (Rejects, usize, usize) {
    let mut frames = 0;
    let mut frame_bytes = 0;
    let rej = decode_datagram(d, None, |f| {
        frames += 1;
        frame_bytes += f.raw.len();
    });
    let mut v1_bytes = 0;
    let mut i = 0;
    // Recount the MAVLink 1 frames the decoder skipped (they are whole, CRC-valid frames).
    while rej.mavlink1 > 0 && i < d.len() {
        if d[i] == STX_V1 && v1_frame_at(&d[i..]) {
            v1_bytes += 8 + d[i + 1] as usize;
            i += 8 + d[i + 1] as usize;
        } else {
            i += 1;
        }
    }
    assert_eq!(rej.junk_bytes + frame_bytes + v1_bytes, d.len(), "{rej:?} {frames} frames in {d:?}");
    (rej, frames, frame_bytes)
}

#[test]
fn random_bytes_never_panic_and_every_byte_is_accounted_for() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (mut junk, mut total, mut accepted) = (0, 0, 0);
    for _ in 0..20_000 {
        let n = rng.gen_range(0..300);
        let mut d: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
        if n > 0 && rng.gen_bool(0.5) {
            d[0] = STX_V2;
        }
        let (rej, frames, _) = accounted(&d);
        junk += rej.junk_bytes;
        total += n;
        accepted += frames;
        if n > 0 && frames == 0 {
            assert!(!rej.is_clean(), "{n} random bytes rejected without a count");
        }
    }
    // Random bytes almost never pass a CRC with a known message id and length.
    assert!(accepted <= 2, "{accepted} random frames accepted");
    assert!(junk * 10 >= total * 9, "junk {junk} of {total} bytes");
    // A valid frame with any one bit flipped after the start byte is never accepted, and
    // its bytes are all junk.
    let f = encode(hdr(), &hb(), None);
    for i in 1..f.len {
        for bit in 0..8 {
            let mut d = f.as_slice().to_vec();
            d[i] ^= 1 << bit;
            let (rej, frames, _) = accounted(&d);
            assert_eq!((frames, rej.junk_bytes), (0, d.len()), "byte {i} bit {bit}: {rej:?}");
        }
    }
}

#[test]
fn a_signed_frame_verifies_with_the_key_and_fails_with_another() {
    let key = SigningData::from_config(SigningConfig::new([7; 32], 0, true, true));
    let other = SigningData::from_config(SigningConfig::new([8; 32], 0, true, true));
    let f = encode(hdr(), &hb(), Some(&key));
    let check = SigningData::from_config(SigningConfig::new([7; 32], 0, true, true));
    let mut s = vec![];
    decode_datagram(f.as_slice(), Some(&check), |fr| s.push(fr.signature));
    decode_datagram(f.as_slice(), Some(&other), |fr| s.push(fr.signature));
    assert_eq!(s, vec![Signature::Valid, Signature::Invalid]);
}

#[test]
fn a_signed_frame_decoded_without_a_key_is_unchecked_not_valid() {
    let key = SigningData::from_config(SigningConfig::new([7; 32], 0, true, true));
    let mut s = vec![];
    decode_datagram(encode(hdr(), &hb(), Some(&key)).as_slice(), None, |fr| s.push(fr.signature));
    decode_datagram(encode(hdr(), &hb(), None).as_slice(), Some(&key), |fr| s.push(fr.signature));
    assert_eq!(s, vec![Signature::Unchecked, Signature::Unsigned]);
}

#[test]
fn a_replayed_frame_or_an_older_timestamp_of_the_same_stream_is_invalid() {
    let tx = SigningData::from_config(SigningConfig::new([7; 32], 3, true, false));
    let other_link = SigningData::from_config(SigningConfig::new([7; 32], 4, true, false));
    // Signing timestamps increase from frame to frame of one sender.
    let old = encode(hdr(), &hb(), Some(&tx));
    let other = encode(hdr(), &hb(), Some(&other_link));
    let new = encode(hdr(), &hb(), Some(&tx));
    let ts = |f: &FrameBuf| {
        let mut b = [0u8; 8];
        b[..6].copy_from_slice(&f.bytes[f.len - 12..f.len - 6]);
        u64::from_le_bytes(b)
    };
    assert!(ts(&new) > ts(&old), "{} {}", ts(&new), ts(&old));
    let rx = SigningData::from_config(SigningConfig::new([7; 32], 1, true, false));
    let check = |f: &FrameBuf| {
        let mut s = None;
        decode_datagram(f.as_slice(), Some(&rx), |fr| s = Some(fr.signature));
        s.expect("the frame decodes")
    };
    assert_eq!(check(&new), Signature::Valid);
    assert_eq!(check(&new), Signature::Invalid, "the same frame again (a replay)");
    assert_eq!(check(&old), Signature::Invalid, "an older timestamp of the same stream");
    assert_eq!(check(&other), Signature::Valid, "another link id is another stream");
    assert_eq!(check(&encode(hdr(), &hb(), Some(&tx))), Signature::Valid, "a newer timestamp");
}

#[test]
fn an_unknown_command_id_still_yields_a_frame_with_its_payload() {
    let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_NAV_LAND,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    let mut f = encode(hdr(), &cmd, None);
    // Patch the command id (payload bytes 28..30) to 31999 and fix the CRC.
    let plen = f.bytes[1] as usize;
    f.bytes[HEADER_V2 + 28..HEADER_V2 + 30].copy_from_slice(&31999u16.to_le_bytes());
    let crc = mavlink::calculate_crc(&f.bytes[1..HEADER_V2 + plen], MavMessage::extra_crc(76));
    f.bytes[HEADER_V2 + plen..HEADER_V2 + plen + 2].copy_from_slice(&crc.to_le_bytes());
    let mut seen = None;
    decode_datagram(f.as_slice(), None, |fr| seen = Some((fr.msg_id, fr.msg.is_err(), fr.payload.len())));
    assert_eq!(seen, Some((76, true, plen)));
}
