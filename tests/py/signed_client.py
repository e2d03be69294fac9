#!/usr/bin/env python3
"""A pymavlink ground station (255/190) that signs, against a ccdrl companion service with signing on.

Run by tests/signing_pymavlink.rs with the service's ground-station port in server mode:

    signed_client.py --port PORT --passphrase TEXT [--mission-timeout S]

The key is SHA-256(passphrase), as MAVProxy's `signing setup` derives it. The client sends
MAV_CMD_MISSION_START three times: unsigned (expects COMMAND_ACK DENIED and a "signing required"
STATUSTEXT), signed with a wrong key (expects no answer), and signed with the right key through
`conn.setup_signing(key, sign_outgoing=True)` (expects ACCEPTED in a frame whose signature
pymavlink checked), then waits for the mission to start and end. It exits nonzero on any failure; the last
stdout line is a JSON summary.
"""
import argparse
import hashlib
import json
import os
import sys
import time

os.environ["MAVLINK20"] = "1"  # before importing mavutil: rust-mavlink drops MAVLink 1
from pymavlink import mavutil  # noqa: E402

COMPANION = (1, 191)
TEXTS = []


def fail(msg):
    print(f"signed_client: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def src(m):
    return (m.get_srcSystem(), m.get_srcComponent())


def heartbeat(conn):
    conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def recv(conn, types, timeout):
    """The next message of one of `types` (None after `timeout` s); records every STATUSTEXT."""
    end = time.time() + timeout
    while time.time() < end:
        m = conn.recv_match(blocking=True, timeout=max(0.0, end - time.time()))
        if m is None:
            return None
        if m.get_type() == "STATUSTEXT":
            TEXTS.append(m.text)
        if m.get_type() in types:
            return m
    return None


def mission_start(conn, timeout):
    """Sends MISSION_START to the companion; the ack (None if none within `timeout` s)."""
    conn.mav.command_long_send(*COMPANION, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    end = time.time() + timeout
    while time.time() < end:
        m = recv(conn, ["COMMAND_ACK"], max(0.0, end - time.time()))
        if m is not None and src(m) == COMPANION and m.command == mavutil.mavlink.MAV_CMD_MISSION_START:
            return m
    return None


def result_name(ack):
    if ack is None:
        return None
    return mavutil.mavlink.enums["MAV_RESULT"][ack.result].name.replace("MAV_RESULT_", "")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--passphrase", required=True)
    ap.add_argument("--mission-timeout", type=float, default=30.0)
    a = ap.parse_args()

    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{a.port}", source_system=255, source_component=190, dialect="common"
    )
    # Unsigned first: the service learns our address from it (it knows no peer yet).
    heartbeat(conn)
    hb = None
    end = time.time() + 10
    while hb is None and time.time() < end:
        m = recv(conn, ["HEARTBEAT"], 1.0)
        if m is None:
            heartbeat(conn)
        elif src(m) == COMPANION:
            hb = m
    if hb is None:
        fail("no HEARTBEAT from the companion 1/191")

    # 1. Unsigned: DENIED, and the reason.
    unsigned = mission_start(conn, 5.0)
    if result_name(unsigned) != "DENIED":
        fail(f"unsigned MISSION_START: ack {result_name(unsigned)}, expected DENIED")
    end = time.time() + 3
    while not any("signing required" in t for t in TEXTS) and time.time() < end:
        recv(conn, ["STATUSTEXT"], 0.5)
    if not any("signing required" in t for t in TEXTS):
        fail(f"no 'signing required' STATUSTEXT: {TEXTS}")

    # 2. A wrong key: no answer at all. (The client still reads everything the service sends,
    # though those signatures do not check out with this key, so that silence means silence.)
    conn.setup_signing(
        hashlib.sha256(b"not the passphrase").digest(), sign_outgoing=True, allow_unsigned_callback=lambda mav, msg_id: True
    )
    heard_before = conn.mav.signing.unsigned_count
    wrong = mission_start(conn, 2.0)
    if wrong is not None:
        fail(f"MISSION_START signed with a wrong key was answered: {wrong}")
    if conn.mav.signing.unsigned_count <= heard_before:
        fail("heard nothing from the service while signing with the wrong key")

    # 3. The right key: ACCEPTED, in a signed frame that pymavlink verified with the key.
    conn.setup_signing(hashlib.sha256(a.passphrase.encode()).digest(), sign_outgoing=True)
    good_before = conn.mav.signing.goodsig_count
    signed = mission_start(conn, 5.0)
    if result_name(signed) != "ACCEPTED":
        fail(f"signed MISSION_START: ack {result_name(signed)}, expected ACCEPTED")
    if not getattr(signed, "_signed", False):
        fail("the ACCEPTED ack was not signed")
    if conn.mav.signing.goodsig_count <= good_before:
        fail("pymavlink checked no good signature")

    # 4. The mission starts and flies to its end (the companion's "mission complete", or the
    # vehicle's end-of-flight report, whichever comes first in real time).
    ended = None
    end = time.time() + a.mission_timeout
    last_hb = 0.0
    while ended is None and time.time() < end:
        if time.time() - last_hb > 1.0:
            heartbeat(conn)
            last_hb = time.time()
        recv(conn, ["STATUSTEXT"], 1.0)
        ended = next((t for t in TEXTS if "mission complete" in t or "flight over" in t), None)
    if not any("mission" in t and "started" in t for t in TEXTS):
        fail(f"no 'mission ... started' STATUSTEXT: {TEXTS}")
    if ended is None:
        fail(f"the mission did not end within {a.mission_timeout} s; texts {TEXTS}")

    print(json.dumps({
        "ok": True,
        "unsigned": result_name(unsigned),
        "wrong_key": result_name(wrong),
        "signed": result_name(signed),
        "signed_ack_link_id": getattr(signed, "_link_id", None),
        "good_signatures": conn.mav.signing.goodsig_count,
        "bad_signatures": conn.mav.signing.badsig_count,
        "ended": ended,
        "statustexts": TEXTS,
    }))


if __name__ == "__main__":
    main()
