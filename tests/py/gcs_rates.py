#!/usr/bin/env python3
"""A pymavlink ground station that measures what the vehicle (1/1) streams to it, through the
ccdrl companion. Run by tests/gcs_rates.rs, in one of two modes:

    gcs_rates.py listen --port PORT [--timeout S]
        Lockstep (the `ccdrl demo` flight): binds udpin:127.0.0.1:PORT with the default socket
        buffer, prints READY, and records everything until the companion's "mission complete"
        (plus 0.5 s). Rates count in the messages' own time stamps (simulated time): the
        vehicle's boot clock (time_boot_ms of ATTITUDE, GLOBAL_POSITION_INT, GPS_RAW_INT) for
        the messages it streams for ground stations, the state's time for the forwarded state
        messages; a message without a time stamp takes the latest boot-clock stamp before it.

    gcs_rates.py realtime --port PORT
        Real time: connects udpout to the companion's ground-station port (server mode), starts
        the mission with MAV_CMD_MISSION_START sent to the vehicle (1/1, which hands it to the
        companion and relays the ack), measures the rates for 8 s of flight, then sets ATTITUDE
        to 5 Hz and ATTITUDE_QUATERNION to 2 Hz with SET_MESSAGE_INTERVAL to the vehicle and
        measures 4 s more. The rates count in the messages' own time stamps, as in `listen`
        (a loaded machine that schedules this reader late bunches the arrivals, not the
        stamps); that the vehicle's clock keeps to the wall clock is measured once, as the
        ratio of ATTITUDE's stamp span to its arrival span over the 8 s (`clock_ratio`). Also
        checks AUTOPILOT_VERSION's capabilities, the FTP NAK, the 3D fix, HOME_POSITION and the
        SYS_STATUS bits.

The last stdout line is a JSON summary; failures exit nonzero with a message.
"""
import argparse
import json
import os
import socket
import struct
import sys
import time

os.environ["MAVLINK20"] = "1"  # before importing mavutil: rust-mavlink drops MAVLink 1
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink
BOOT_STAMPED = ("ATTITUDE", "GLOBAL_POSITION_INT")
STATE_STAMPED = {"ATTITUDE_QUATERNION": "time_boot_ms", "LOCAL_POSITION_NED": "time_boot_ms",
                 "ODOMETRY": "time_usec", "ACTUATOR_OUTPUT_STATUS": "time_usec"}
MEASURED = ("ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "VFR_HUD", "SYS_STATUS",
            "EXTENDED_SYS_STATE", "LOCAL_POSITION_NED", "HOME_POSITION", "GPS_RAW_INT",
            "ODOMETRY", "ACTUATOR_OUTPUT_STATUS")


def fail(msg):
    print(f"gcs_rates: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def rates(times):
    """Messages per second from each type's time stamps: (n - 1) / (last - first)."""
    out = {}
    for t, ts in times.items():
        if len(ts) >= 3 and ts[-1] > ts[0]:
            out[t] = (len(ts) - 1) / (ts[-1] - ts[0])
    return out


def listen(a):
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{a.port}", source_system=255, dialect="common")
    rcvbuf = conn.port.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    print("READY", flush=True)
    texts, times, counts, bad = [], {}, {}, 0
    boot = None
    end = time.time() + a.timeout
    done_at = None
    t_start = t_done = None
    while time.time() < end and (done_at is None or time.time() < done_at):
        m = conn.recv_match(blocking=True, timeout=0.2)
        if m is None:
            continue
        t = m.get_type()
        if t == "BAD_DATA":
            bad += 1
            continue
        counts[t] = counts.get(t, 0) + 1
        comp = m.get_srcComponent()
        if t == "STATUSTEXT":
            texts.append([comp, m.text])
            if comp == 191 and "started" in m.text:
                t_start = time.time()
            if comp == 191 and "mission complete" in m.text:
                t_done = time.time()
                done_at = time.time() + 0.5
            continue
        if comp != 1 or t not in MEASURED:
            continue
        if t in BOOT_STAMPED:
            boot = m.time_boot_ms * 1e-3
            stamp = boot
        elif t == "GPS_RAW_INT":
            boot = m.time_usec * 1e-6
            stamp = boot
        elif t in STATE_STAMPED:
            stamp = getattr(m, STATE_STAMPED[t]) * (1e-3 if STATE_STAMPED[t] == "time_boot_ms" else 1e-6)
            if stamp <= 0.0:
                continue  # on the stand: the state's time stands at 0
        else:
            if boot is None:
                continue
            stamp = boot
        times.setdefault(t, []).append(stamp)
    if t_done is None:
        fail(f"no 'mission complete' within {a.timeout} s; texts {texts}")
    span = {t: [ts[0], ts[-1]] for t, ts in times.items()}
    print(json.dumps({"ok": True, "rcvbuf": rcvbuf, "texts": texts, "rates": rates(times), "span": span,
                      "counts": counts, "bad_data": bad,
                      "wall_flight": (t_done - t_start) if t_start else None}))


def recv(conn, want, timeout, seen):
    """The next message of type `want` (a string or a predicate); counts every message."""
    end = time.time() + timeout
    while time.time() < end:
        m = conn.recv_match(blocking=True, timeout=max(0.0, end - time.time()))
        if m is None:
            return None
        seen.append((time.time(), m))
        if (callable(want) and want(m)) or m.get_type() == want:
            return m
    return None


def stamp_of(m, boot):
    """(the message's own time stamp in s or None, the boot clock after it), as `listen` counts."""
    t = m.get_type()
    if t in BOOT_STAMPED:
        boot = m.time_boot_ms * 1e-3
        return boot, boot
    if t == "GPS_RAW_INT":
        boot = m.time_usec * 1e-6
        return boot, boot
    if t in STATE_STAMPED:
        stamp = getattr(m, STATE_STAMPED[t]) * (1e-3 if STATE_STAMPED[t] == "time_boot_ms" else 1e-6)
        return (stamp if stamp > 0.0 else None), boot
    return boot, boot


def stamped_rates(seen, t0, t1):
    """The rates of the vehicle's messages that arrived in [t0, t1], on their own stamps."""
    times, boot = {}, None
    for at, m in seen:
        if m.get_srcComponent() != 1 or m.get_type() not in MEASURED:
            continue
        stamp, boot = stamp_of(m, boot)
        if t0 <= at <= t1 and stamp is not None:
            times.setdefault(m.get_type(), []).append(stamp)
    return rates(times)


def clock_ratio(seen, t0, t1):
    """ATTITUDE's stamp span over its arrival span in [t0, t1]: the vehicle clock's speed."""
    att = [(at, m.time_boot_ms * 1e-3) for at, m in seen
           if t0 <= at <= t1 and m.get_srcComponent() == 1 and m.get_type() == "ATTITUDE"]
    if len(att) < 2 or att[-1][0] <= att[0][0]:
        return None
    return (att[-1][1] - att[0][1]) / (att[-1][0] - att[0][0])


def realtime(a):
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{a.port}", source_system=255,
                                      source_component=190, dialect="common")
    seen = []
    hb = lambda: conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)  # noqa: E731
    hb()
    if recv(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 10, seen) is None:
        fail("no heartbeat from the vehicle")
    checks = {}
    # AUTOPILOT_VERSION, as QGroundControl asks for it.
    conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    av = recv(conn, lambda m: m.get_type() == "AUTOPILOT_VERSION" and m.get_srcComponent() == 1, 3, seen)
    if av is None:
        fail("no AUTOPILOT_VERSION from 1/1")
    checks["capabilities"] = av.capabilities
    # MAVLink FTP as MAVProxy tries it first: OpenFileRO @PARAM/param.pck.
    name = b"@PARAM/param.pck"
    payload = struct.pack("<HBBBBBBI", 7, 0, 4, len(name), 0, 0, 0, 0) + name
    conn.mav.file_transfer_protocol_send(0, 1, 1, list(payload.ljust(251, b"\0")))
    nak = recv(conn, lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL" and m.get_srcComponent() == 1, 2, seen)
    if nak is None:
        fail("no answer to MAVLink FTP")
    seq, _, opcode, size, req = struct.unpack("<HBBBB", bytes(nak.payload[:6]))
    checks["ftp"] = {"seq": seq, "opcode": opcode, "req_opcode": req, "error": nak.payload[12]}
    # Start the mission through the vehicle.
    conn.mav.command_long_send(1, 1, M.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = recv(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_MISSION_START, 5, seen)
    if ack is None or ack.get_srcComponent() != 1:
        fail(f"no MISSION_START ack from the vehicle: {ack}")
    checks["mission_start"] = ack.result
    t0 = time.time() + 1.0
    while time.time() < t0 + 8.0:
        hb()
        recv(conn, lambda m: False, 1.0, seen)
    t1 = time.time()
    normal = stamped_rates(seen, t0, t1)
    ratio = clock_ratio(seen, t0, t1)
    acks = {}
    for mid, us in ((30, 200000), (31, 500000)):
        conn.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid, us, 0, 0, 0, 0, 0)
        r = recv(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_SET_MESSAGE_INTERVAL, 3, seen)
        acks[mid] = None if r is None else [r.get_srcComponent(), r.result]
    t2 = time.time() + 0.5
    while time.time() < t2 + 4.0:
        hb()
        recv(conn, lambda m: False, 1.0, seen)
    changed = stamped_rates(seen, t2, time.time())
    last = {}
    for _, m in seen:
        if m.get_srcComponent() == 1:
            last[m.get_type()] = m
    for t in ("GPS_RAW_INT", "GLOBAL_POSITION_INT", "HOME_POSITION", "SYS_STATUS", "EXTENDED_SYS_STATE"):
        if t not in last:
            fail(f"no {t} from the vehicle")
    g, h, s = last["GLOBAL_POSITION_INT"], last["HOME_POSITION"], last["SYS_STATUS"]
    checks.update({
        "fix_type": last["GPS_RAW_INT"].fix_type,
        "global": [g.lat, g.lon, g.relative_alt],
        "home": [h.latitude, h.longitude, h.altitude],
        "sensors": [s.onboard_control_sensors_present, s.onboard_control_sensors_enabled,
                    s.onboard_control_sensors_health],
        "landed_state": last["EXTENDED_SYS_STATE"].landed_state,
    })
    print(json.dumps({"ok": True, "rates": normal, "rates_after_set": changed, "set_acks": acks,
                      "clock_ratio": ratio, "checks": checks}))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["listen", "realtime"])
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    listen(a) if a.mode == "listen" else realtime(a)


if __name__ == "__main__":
    main()
