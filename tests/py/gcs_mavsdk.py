#!/usr/bin/env python3
"""A MAVSDK ground station (the `mavsdk` package's asyncio API) against the ccdrl companion.
Run by tests/gcs_mavsdk.rs:

    gcs_mavsdk.py --port PORT [--seconds S]

Listens on udpin://127.0.0.1:PORT (the companion's ground-station link sends there), waits for
the autopilot (1/1), subscribes, prints SUBSCRIBED two seconds later (the test then starts the
mission), and for S seconds in all records what MAVSDK's telemetry
plugin reports: position (GLOBAL_POSITION_INT), attitude (ATTITUDE_QUATERNION and ATTITUDE),
armed (component 1's HEARTBEAT), health (SYS_STATUS bits, HOME_POSITION), home, landed state
and every STATUSTEXT. The last stdout line is a JSON summary.
"""
import argparse
import asyncio
import json
import sys

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


def fail(msg):
    print(f"gcs_mavsdk: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


async def collect(gen, out, key, conv, stop):
    async for v in gen:
        out.setdefault(key, []).append(conv(v))
        if stop.is_set():
            break


async def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=6.0)
    a = ap.parse_args()
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await mavsdk.add_any_connection(f"udpin://127.0.0.1:{a.port}")
    system = await mavsdk.first_autopilot(timeout_s=15)
    if system is None:
        fail("no autopilot within 15 s")
    tel = TelemetryAsync(system)
    out, stop = {}, asyncio.Event()
    tasks = [
        collect(tel.subscribe_position(), out, "position",
                lambda p: [p.latitude_deg, p.longitude_deg, p.relative_altitude_m], stop),
        collect(tel.subscribe_attitude_quaternion(), out, "attitude_quaternion", lambda q: [q.w, q.x, q.y, q.z], stop),
        collect(tel.subscribe_attitude_euler(), out, "attitude_euler",
                lambda e: [e.roll_deg, e.pitch_deg, e.yaw_deg], stop),
        collect(tel.subscribe_armed(), out, "armed", bool, stop),
        collect(tel.subscribe_health(), out, "health", lambda h: {
            "gyro": h.is_gyrometer_calibration_ok, "accel": h.is_accelerometer_calibration_ok,
            "mag": h.is_magnetometer_calibration_ok, "global": h.is_global_position_ok,
            "local": h.is_local_position_ok, "home": h.is_home_position_ok, "armable": h.is_armable}, stop),
        collect(tel.subscribe_home(), out, "home", lambda p: [p.latitude_deg, p.longitude_deg], stop),
        collect(tel.subscribe_landed_state(), out, "landed_state", lambda s: str(s), stop),
        collect(tel.subscribe_status_text(), out, "status_text", lambda t: t.text, stop),
    ]
    running = [asyncio.ensure_future(t) for t in tasks]
    await asyncio.sleep(2.0)
    print("SUBSCRIBED", flush=True)
    await asyncio.sleep(max(0.0, a.seconds - 2.0))
    stop.set()
    for t in running:
        t.cancel()
    await asyncio.gather(*running, return_exceptions=True)
    summary = {k: (v if k == "status_text" else [v[0], v[-1]]) for k, v in out.items()}
    summary["counts"] = {k: len(v) for k, v in out.items()}
    summary["armed_seen"] = sorted(set(out.get("armed", [])))
    # MAVSDK reads SYS_STATUS of every component of the system as the system's (the vehicle's
    # and the companion's, which merges the vehicle's bits into its own): once all good, health
    # must stay all good on a nominal flight.
    oks = [all(h.values()) for h in out.get("health", [])]
    summary["health_all_ok_seen"] = any(oks)
    summary["health_lost_after_ok"] = sum(1 for a, b in zip(oks, oks[1:]) if a and not b)
    summary["ok"] = True
    print(json.dumps(summary))
    mavsdk.destroy()


if __name__ == "__main__":
    asyncio.run(main())
