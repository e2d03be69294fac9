#!/usr/bin/env python3
"""A pymavlink ground station (system 255, component 190) against the ccdrl companion service.

Run by tests/mav_pymavlink.rs with the service's ground-station port in server mode:

    gcs_client.py --port PORT --tlog PATH [--mission-timeout S]

It connects over UDP, sees the heartbeats of the SITL vehicle (1/1) and the companion (1/191),
fetches the companion's parameter list and sets a parameter (checking the PARAM_VALUE echo),
starts the mission with MAV_CMD_MISSION_START (expects ACCEPTED), receives the mission's
STATUSTEXTs and telemetry until "mission complete", then reads the service's .tlog back with
pymavlink and checks its message counts. It exits nonzero with a message on any failure; the
last stdout line is a JSON summary.
"""
import argparse
import json
import os
import sys
import time

os.environ["MAVLINK20"] = "1"  # before importing mavutil: rust-mavlink drops MAVLink 1
from pymavlink import mavutil  # noqa: E402

COMPANION = (1, 191)
VEHICLE = (1, 1)


def fail(msg):
    print(f"gcs_client: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


TEXTS = []  # every STATUSTEXT seen, "component: text"
TELEMETRY = {}  # message counts by type


def recv(conn, types, timeout):
    """The next message of one of `types` (None after `timeout` s); records every STATUSTEXT
    and counts every message on the way."""
    types = [types] if isinstance(types, str) else types
    end = time.time() + timeout
    while time.time() < end:
        m = conn.recv_match(blocking=True, timeout=max(0.0, end - time.time()))
        if m is None:
            return None
        t = m.get_type()
        TELEMETRY[t] = TELEMETRY.get(t, 0) + 1
        if t == "STATUSTEXT":
            TEXTS.append(f"{m.get_srcComponent()}: {m.text}")
        if t in types:
            return m
    return None


def heartbeat(conn):
    conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def src(m):
    return (m.get_srcSystem(), m.get_srcComponent())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True, help="the companion's ground-station UDP port")
    ap.add_argument("--tlog", required=True, help="the service's .tlog")
    ap.add_argument("--mission-timeout", type=float, default=60.0)
    a = ap.parse_args()

    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{a.port}", source_system=255, source_component=190, dialect="common"
    )
    heartbeat(conn)  # the service (server mode) learns our address from it

    # 1. Both components' heartbeats.
    seen = {}
    end = time.time() + 10
    while len(seen) < 2 and time.time() < end:
        m = recv(conn, "HEARTBEAT", 1.0)
        if m is None:
            heartbeat(conn)
            continue
        if src(m) in (COMPANION, VEHICLE):
            seen[src(m)] = m
    if VEHICLE not in seen:
        fail("no HEARTBEAT from the SITL vehicle 1/1")
    if COMPANION not in seen:
        fail("no HEARTBEAT from the companion 1/191")
    if seen[VEHICLE].type != mavutil.mavlink.MAV_TYPE_QUADROTOR:
        fail(f"vehicle heartbeat type {seen[VEHICLE].type}, expected MAV_TYPE_QUADROTOR")
    if seen[COMPANION].autopilot != mavutil.mavlink.MAV_AUTOPILOT_INVALID:
        fail("companion heartbeat autopilot is not MAV_AUTOPILOT_INVALID")

    # 2. The companion's parameter list.
    conn.mav.param_request_list_send(*COMPANION)
    params, count = {}, None
    end = time.time() + 10
    while (count is None or len(params) < count) and time.time() < end:
        m = recv(conn, "PARAM_VALUE", 1.0)
        if m is None or src(m) != COMPANION:
            continue
        count = m.param_count
        params[m.param_id] = m.param_value
    if count is None or len(params) != count:
        fail(f"parameter list incomplete: {len(params)} of {count}")
    for p in ("FS_STATE_TMO", "FS_CRASH_DIST", "CC_CTRL"):
        if p not in params:
            fail(f"parameter {p} missing from {sorted(params)}")

    # 3. Set one and check the echo.
    new = round(params["FS_STATE_TMO"] + 0.1, 3)
    conn.mav.param_set_send(*COMPANION, b"FS_STATE_TMO", new, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    echo = None
    end = time.time() + 5
    while echo is None and time.time() < end:
        m = recv(conn, "PARAM_VALUE", 1.0)
        if m is not None and src(m) == COMPANION and m.param_id == "FS_STATE_TMO":
            echo = m.param_value
    if echo is None or abs(echo - new) > 1e-6:
        fail(f"PARAM_SET FS_STATE_TMO={new}: echo {echo}")

    # 4. Start the mission.
    conn.mav.command_long_send(*COMPANION, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = None
    end = time.time() + 5
    while ack is None and time.time() < end:
        m = recv(conn, "COMMAND_ACK", 1.0)
        if m is not None and m.command == mavutil.mavlink.MAV_CMD_MISSION_START:
            ack = m.result
    if ack != mavutil.mavlink.MAV_RESULT_ACCEPTED:
        fail(f"MAV_CMD_MISSION_START: ack {ack}, expected ACCEPTED")

    # 5. STATUSTEXTs and telemetry until the end.
    texts, telemetry = TEXTS, TELEMETRY
    done = any("mission complete" in x for x in texts)
    end = time.time() + a.mission_timeout
    last_hb = time.time()
    while not done and time.time() < end:
        if time.time() - last_hb > 1.0:
            heartbeat(conn)
            last_hb = time.time()
        m = recv(conn, "STATUSTEXT", 1.0)
        if m is not None and src(m) == COMPANION and "mission complete" in m.text:
            done = True
    if not done:
        fail(f"no 'mission complete' within {a.mission_timeout} s; texts: {texts}")
    if not any("mission" in x and "started" in x for x in texts):
        fail(f"no 'mission started' STATUSTEXT: {texts}")
    # The ground-station link's rates (MAVLINK.md "Rates"; 5 s mission): ATTITUDE_QUATERNION
    # 10 Hz, ODOMETRY and ACTUATOR_OUTPUT_STATUS 2 Hz, LOCAL_POSITION_NED 1 Hz.
    for t, least in (("ODOMETRY", 5), ("LOCAL_POSITION_NED", 3), ("ATTITUDE_QUATERNION", 10),
                     ("ACTUATOR_OUTPUT_STATUS", 5)):
        if telemetry.get(t, 0) < least:
            fail(f"too little {t} telemetry: {telemetry}")
    conn.close()

    # 6. The service's .tlog, read back by pymavlink.
    log = mavutil.mavlink_connection(a.tlog, dialect="common")
    counts = {}
    sources = set()
    while True:
        m = log.recv_match(blocking=False)
        if m is None:
            break
        if m.get_type() == "BAD_DATA":
            fail(f"bad data in the tlog: {m}")
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        sources.add(src(m))
    steps = telemetry.get("ODOMETRY", 0)
    for t, least in (("HIL_ACTUATOR_CONTROLS", 10), ("ODOMETRY", steps), ("HEARTBEAT", 2),
                     ("STATUSTEXT", len(texts)), ("PARAM_VALUE", count + 1), ("COMMAND_ACK", 1),
                     ("COMMAND_LONG", 1), ("PARAM_SET", 1)):
        if counts.get(t, 0) < least:
            fail(f"tlog has {counts.get(t, 0)} {t}, expected at least {least}; counts {counts}")
    for s in (COMPANION, VEHICLE, (255, 190)):
        if s not in sources:
            fail(f"no frames from {s} in the tlog")

    print(json.dumps({
        "ok": True,
        "heartbeats": sorted(f"{s[0]}/{s[1]}" for s in seen),
        "param_count": count,
        "param_set": {"FS_STATE_TMO": echo},
        "mission_start": "ACCEPTED",
        "statustexts": texts,
        "telemetry": telemetry,
        "tlog_counts": counts,
    }))


if __name__ == "__main__":
    main()
