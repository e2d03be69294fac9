#!/usr/bin/env python3
"""A pymavlink ground station editing the channels as a geofence (mission_type 1), as
QGroundControl's fence editor does. Run by tests/gcs_fence.rs:

    gcs_fence.py --port PORT --width W

Connects udpout to the companion's ground-station port (server mode), downloads the vehicle's
fence (MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT -> MISSION_ITEM_INT ->
MISSION_ACK), moves the inner edges of each channel's two wall polygons so that the slot is W
metres wide, uploads it (MISSION_COUNT -> MISSION_REQUEST_INT -> MISSION_ITEM_INT ->
MISSION_ACK), downloads it again, then starts the mission with MAV_CMD_MISSION_START to the
vehicle and waits for the flight to end. The last stdout line is a JSON summary: the upload's
MISSION_ACK result, the fence before and after (items as [lat, lon]), every STATUSTEXT.
"""
import argparse
import json
import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"  # before importing mavutil: rust-mavlink drops MAVLink 1
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink
FENCE = M.MAV_MISSION_TYPE_FENCE
TEXTS = []


def fail(msg):
    print(f"gcs_fence: FAIL: {msg}\ntexts: {TEXTS}", file=sys.stderr)
    sys.exit(1)


def recv(conn, pred, timeout):
    end = time.time() + timeout
    while time.time() < end:
        m = conn.recv_match(blocking=True, timeout=max(0.0, end - time.time()))
        if m is None:
            return None
        if m.get_type() == "STATUSTEXT":
            TEXTS.append([m.get_srcComponent(), m.text])
        if pred(m):
            return m
    return None


def is_(t, comp=1):
    return lambda m: m.get_type() == t and m.get_srcComponent() == comp


def download(conn):
    conn.mav.mission_request_list_send(1, 1, mission_type=FENCE)
    c = recv(conn, lambda m: m.get_type() == "MISSION_COUNT" and m.mission_type == FENCE, 3)
    if c is None:
        fail("no MISSION_COUNT for the fence")
    items = []
    for seq in range(c.count):
        conn.mav.mission_request_int_send(1, 1, seq, mission_type=FENCE)
        it = recv(conn, lambda m: m.get_type() == "MISSION_ITEM_INT" and m.seq == seq, 3)
        if it is None:
            fail(f"no fence item {seq}")
        items.append(it)
    conn.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, mission_type=FENCE)
    return items


def with_width(items, width):
    """The fence with every channel's slot `width` metres wide (its centre kept)."""
    dlat = math.degrees(1.0 / 6371000.0)  # degrees per metre north
    polys = [items[i:i + int(items[i].param1)] for i in range(0, len(items), int(items[0].param1))]
    out = []
    for south, north in zip(polys[0::2], polys[1::2]):
        s_in = max(v.x for v in south)
        n_in = min(v.x for v in north)
        mid = (s_in + n_in) / 2.0
        half = width / 2.0 * dlat * 1e7
        for poly, edge, new in ((south, s_in, mid - half), (north, n_in, mid + half)):
            for v in poly:
                out.append((v, round(new) if abs(v.x - edge) <= 1 else v.x))
    return out


def upload(conn, new):
    conn.mav.mission_count_send(1, 1, len(new), mission_type=FENCE)
    while True:
        m = recv(conn, lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK") and m.get_srcComponent() == 1, 5)
        if m is None:
            fail("the vehicle stopped asking for fence items")
        if m.get_type() == "MISSION_ACK":
            return m.type
        v, lat = new[m.seq]
        conn.mav.mission_item_int_send(1, 1, m.seq, v.frame, v.command, 0, 1, v.param1, v.param2, v.param3,
                                       v.param4, lat, v.y, v.z, mission_type=FENCE)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--width", type=float, required=True)
    a = ap.parse_args()
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{a.port}", source_system=255, source_component=190,
                                      dialect="common")
    conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    if recv(conn, is_("HEARTBEAT"), 10) is None:
        fail("no heartbeat from the vehicle")
    before = download(conn)
    if len(before) == 0 or any(v.command != M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION for v in before):
        fail(f"the fence is not exclusion polygons: {before}")
    result = upload(conn, with_width(before, a.width))
    if result == M.MAV_MISSION_ACCEPTED:
        # The companion reads the accepted fence back from the vehicle and says what it made of
        # it; wait for that instead of sleeping (a fixed sleep raced the read-back).
        said = recv(conn, lambda m: m.get_type() == "STATUSTEXT" and m.get_srcComponent() == 191
                    and m.text.startswith("fence"), 10)
        if said is None:
            fail("the companion did not say what it made of the accepted fence")
    after = download(conn)
    conn.mav.command_long_send(1, 1, M.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = recv(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_MISSION_START, 5)
    if ack is None:
        fail("no MISSION_START ack")
    done = recv(conn, lambda m: m.get_type() == "STATUSTEXT" and m.get_srcComponent() == 191
                and "mission complete" in m.text, 30)
    if done is None:
        fail("no 'mission complete'")
    print(json.dumps({
        "ok": True,
        "upload_result": result,
        "mission_start": [ack.get_srcComponent(), ack.result],
        "before": [[v.x, v.y] for v in before],
        "after": [[v.x, v.y] for v in after],
        "texts": TEXTS,
    }))


if __name__ == "__main__":
    main()
