#!/usr/bin/env python3
"""One cell flown as a user runs it (issue 20): `ccdrl-sitl` and `ccdrl serve` as two
processes, the shipped config/service.toml (only its addresses, paths, lockstep and controller
kind changed, in a temporary copy), and a small pymavlink ground station that starts the mission
with MAV_CMD_MISSION_START and waits for its end.

    .venv-test/bin/python scripts/outside.py MISSION SCENARIO CONTROLLER [--realtime]

SCENARIO is a single-scenario file (config/scenarios/outside/*.toml) or `none`; `--tell-noise`
tells the companion the scenario's sensor sigmas (`[controller] sensor_noise`, as a user of a
noisy sensor does; issue 21's bar); `--serve-bin`
runs another build's `ccdrl serve` against this build's SITL (an older companion). Prints one JSON
line: reward, passes, contacts, crash (from the SITL's report), and the companion's
STATUSTEXTs on the state's age and clock offset.
"""
import argparse
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time

os.environ["MAVLINK20"] = "1"  # before importing mavutil: rust-mavlink drops MAVLink 1
from pymavlink import mavutil  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMPANION = (1, 191)


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def service_toml(sitl, gcs_port, kind, lockstep, logdir):
    """The shipped config/service.toml with this run's addresses, paths, lockstep and controller."""
    cfg = os.path.join(ROOT, "config")
    text = open(os.path.join(cfg, "service.toml")).read()
    subs = [
        (r'^mission = "[^"]*"', f'mission = "{cfg}/missions/paper_asym.toml"'),
        (r'^vehicle = "[^"]*"', f'vehicle = "{cfg}/vehicle.toml"'),
        (r'^lock_memory = \w+', "lock_memory = false"),
        (r'^kind = "[^"]*"', f'kind = "{kind}"'),
        (r'^policies = "[^"]*"', f'policies = "{cfg}/policies"'),
        (r'^address = "127.0.0.1:14560"', f'address = "{sitl}"'),
        (r'^lockstep = \w+', f"lockstep = {'true' if lockstep else 'false'}"),
        (r'^address = "127.0.0.1:14550"', f'address = "127.0.0.1:{gcs_port}"'),
        (r'^bind = "127.0.0.1:14555"', 'bind = "127.0.0.1:0"'),
        (r'^dir = "[^"]*"', f'dir = "{logdir}"'),
    ]
    for pat, rep in subs:
        text, n = re.subn(pat, rep, text, count=1, flags=re.M)
        if n != 1:
            sys.exit(f"outside: config/service.toml has no line matching {pat!r}")
    return text


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mission")
    ap.add_argument("scenario")
    ap.add_argument("controller")
    ap.add_argument("--realtime", action="store_true")
    ap.add_argument("--tell-noise", action="store_true", help="tell the companion the scenario's sensor sigmas")
    ap.add_argument("--clock-offset-ms", type=int, default=0)
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release"))
    ap.add_argument("--serve-bin", help="another `ccdrl` binary for the companion (an older build)")
    a = ap.parse_args()
    if os.path.basename(a.mission) != "paper_asym.toml":
        print("outside: note: the service flies its configured mission (paper_asym)", file=sys.stderr)
    tmp = tempfile.mkdtemp(prefix="ccdrl-outside-")
    sitl_cmd = [os.path.join(a.bin, "ccdrl-sitl"), "--mission", a.mission, "--vehicle",
                os.path.join(ROOT, "config/vehicle.toml"), "--bind", "127.0.0.1:0",
                "--clock-offset-ms", str(a.clock_offset_ms)]
    if a.scenario != "none":
        sitl_cmd += ["--scenario", a.scenario]
    if a.realtime:
        sitl_cmd.append("--realtime")
    sitl = subprocess.Popen(sitl_cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = sitl.stdout.readline()
    if not line.startswith("LISTEN "):
        sys.exit(f"outside: ccdrl-sitl did not start: {line!r}")
    addr = line.split()[1]
    gcs_port = free_port()
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255, source_component=190)
    path = os.path.join(tmp, "service.toml")
    toml = service_toml(addr, gcs_port, a.controller, not a.realtime, os.path.join(tmp, "flights"))
    if a.tell_noise and a.scenario != "none":
        import tomllib
        sensor = tomllib.load(open(a.scenario, "rb")).get("sensor", {})
        sig = {k: float(sensor.get(k, 0.0)) for k in ("sigma_p", "sigma_v", "sigma_att", "sigma_w")}
        line = "sensor_noise = { " + ", ".join(f"{k} = {v}" for k, v in sig.items()) + " }"
        toml, n = re.subn(r"^# sensor_noise = .*$", line, toml, count=1, flags=re.M)
        if n != 1:
            sys.exit("outside: config/service.toml has no `# sensor_noise = ...` line to replace")
    if a.serve_bin:  # an older build does not know FS_STATE_AGE
        toml = re.sub(r"^state_age_ms = .*\n", "", toml, flags=re.M)
    open(path, "w").write(toml)
    serve = subprocess.Popen([a.serve_bin or os.path.join(a.bin, "ccdrl"), "serve", "--config", path],
                             stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp, "serve.log"), "w"))
    texts = []
    try:
        end = time.time() + 20
        while time.time() < end:
            m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if m is not None and (m.get_srcSystem(), m.get_srcComponent()) == COMPANION:
                break
        else:
            sys.exit("outside: no companion heartbeat")
        time.sleep(1.0)  # the companion's TIMESYNC has a second to start
        conn.mav.command_long_send(*COMPANION, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
        end = time.time() + 120
        done = False
        while not done and time.time() < end:
            m = conn.recv_match(type=["STATUSTEXT", "COMMAND_ACK"], blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "COMMAND_ACK":
                if m.command == mavutil.mavlink.MAV_CMD_MISSION_START and m.result != 0:
                    sys.exit(f"outside: MISSION_START refused ({m.result})")
                continue
            texts.append(f"{m.get_srcComponent()}: {m.text}")
            done = any(k in m.text for k in ("mission complete", "flight over", "mission time over", "crash"))
        time.sleep(2.0 if a.realtime else 0.5)
    finally:
        serve.send_signal(2)
        sitl.send_signal(2)
        out, _ = sitl.communicate(timeout=20)
        try:
            serve.wait(timeout=20)
        except subprocess.TimeoutExpired:
            serve.kill()
    summary = json.loads(out.strip().splitlines()[-1])
    r = summary["report"]
    print(json.dumps({
        "reward": round(r["reward"], 2), "passes": r["channel_passes"], "contacts": r["collisions"],
        "crash": r["crashed"], "end": r["end"], "failsafes": summary["failsafes"],
        "timing": [t for t in texts if "state age" in t or "FS_STATE_AGE" in t][:6],
        "tmp": tmp,
    }))


if __name__ == "__main__":
    main()
