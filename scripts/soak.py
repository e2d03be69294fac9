#!/usr/bin/env python3
"""The soak's ground station and sampler (scripts/soak.sh starts it).

A pymavlink ground station on udpin:127.0.0.1:PORT (where `ccdrl serve` sends, client mode)
starts a mission every --period seconds (MAV_CMD_MISSION_START to 1/191) and watches the
STATUSTEXTs. Every --sample seconds it records, into soak.csv:

  t_s, svc_rss_kb, sitl_rss_kb, svc_cpu_pct, sitl_cpu_pct, rejected_frames (the companion's
  SYS_STATUS errors_comm), missions_started, missions_completed, flights (closed flight
  folders), log_bytes (all flight folders), p99_us and max_us (state-in -> actuator-out of the
  last closed flight, from its .tlog: the ODOMETRY received -> the HIL_ACTUATOR_CONTROLS
  answering it), missed_ticks (states during a mission without an answer, all closed flights),
  machine_busy_pct and steal_pct (the whole machine, /proc/stat: what else ran, and the time the
  hypervisor took from this VM's CPUs, which no priority inside the VM wins back).

At the end: soak.png (matplotlib), summary.json, and the exit status: 1 when the service's RSS
grew by --max-rss-growth-kb or more after the warm-up, a mission was missed (a start not
accepted, or a mission that did not complete), a flight's p99 exceeded --p99-max-us, a tick
was missed, or the flights' sizes differ from each other by more than 10 %.
"""
import argparse
import json
import os
import struct
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

ODOMETRY, HIL_ACTUATOR_CONTROLS, STATUSTEXT = 331, 93, 253


def rss_kb(pid, field="VmRSS:"):
    """VmRSS (all resident pages) or RssAnon (heap, stacks: what a leak grows) of pid, kB."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(field):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def cpu_ticks(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except (OSError, IndexError):
        return 0


def machine_ticks():
    """(busy, steal, total) jiffies of all CPUs since boot (/proc/stat)."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0, 0
    idle = v[3] + (v[4] if len(v) > 4 else 0)
    steal = v[7] if len(v) > 7 else 0
    total = sum(v[:8])
    return total - idle - steal, steal, total


def tlog_records(path):
    """(timestamp µs, sys, comp, msgid, payload) of every whole record."""
    with open(path, "rb") as f:
        data = f.read()
    i, out = 0, []
    while i + 8 + 12 <= len(data):
        (t,) = struct.unpack(">Q", data[i:i + 8])
        fr = data[i + 8:]
        if fr[0] != 0xFD:
            break
        n = 12 + fr[1] + (13 if fr[2] & 1 else 0)
        if len(fr) < n:
            break
        msgid = fr[7] | fr[8] << 8 | fr[9] << 16
        out.append((t, fr[5], fr[6], msgid, fr[10:10 + fr[1]]))
        i += 8 + n
    return out


def u64(payload):
    return struct.unpack("<Q", (payload[:8] + bytes(8))[:8])[0]


def flight_latency(folder):
    """(latencies µs, missed ticks) of one flight folder."""
    recs = []
    for name in sorted(os.listdir(folder)):
        if name.endswith(".tlog"):
            recs += tlog_records(os.path.join(folder, name))
    state_at, answered = {}, {}
    in_mission, mission_states = False, set()
    for t, sysid, comp, msgid, payload in recs:
        if msgid == ODOMETRY and comp == 1:
            tu = u64(payload)
            state_at.setdefault(tu, t)  # first sight: received (the forwarded copy is later)
            if in_mission:
                mission_states.add(tu)
        elif msgid == HIL_ACTUATOR_CONTROLS and comp == 191:
            answered.setdefault(u64(payload), t)
        elif msgid == STATUSTEXT and comp == 191:
            text = payload[1:51].split(b"\0")[0].decode("utf-8", "replace")
            if " started:" in text and text.startswith("mission "):
                in_mission = True
            elif text.startswith("mission complete") or text.startswith("abort"):
                in_mission = False
    lat = [answered[tu] - t for tu, t in state_at.items() if tu in answered and answered[tu] >= t]
    # The state that ends the mission gets no command (the companion holds from it on).
    missed = max(0, len([tu for tu in mission_states if tu not in answered]) - 1)
    return lat, missed


def pct(xs, q):
    if not xs:
        return float("nan")
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def dir_bytes(d):
    total = 0
    for root, _, files in os.walk(d):
        for f in files:
            try:
                total += os.path.getsize(os.path.join(root, f))
            except OSError:
                pass
    return total


def closed_flights(d):
    out = []
    if not os.path.isdir(d):
        return out
    for name in sorted(os.listdir(d)):
        rp = os.path.join(d, name, "report.json")
        try:
            with open(rp) as f:
                r = json.load(f)
        except (OSError, ValueError):
            continue
        if r.get("complete") and r.get("kind") == "flight":
            out.append(name)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--svc-pid", type=int, required=True)
    ap.add_argument("--sitl-pid", type=int, required=True)
    ap.add_argument("--flights", required=True, help="the service's flight-log folder")
    ap.add_argument("--out", required=True)
    ap.add_argument("--minutes", type=float, required=True)
    ap.add_argument("--period", type=float, default=25.0)
    ap.add_argument("--sample", type=float, default=5.0)
    ap.add_argument("--warmup", type=float, default=30.0, help="s before the RSS baseline")
    ap.add_argument("--max-rss-growth-kb", type=float, default=1024.0)
    ap.add_argument("--p99-max-us", type=float, default=1000.0)
    a = ap.parse_args()

    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{a.port}", source_system=255, source_component=190,
                                     dialect="common")
    t0 = time.monotonic()
    end = t0 + a.minutes * 60.0
    hz = os.sysconf("SC_CLK_TCK")
    prev = {p: (cpu_ticks(p), t0) for p in (a.svc_pid, a.sitl_pid)}
    prev_machine = machine_ticks()
    started = completed = refused = 0
    starts_sent = 0
    texts = []
    rejected = 0
    next_start = t0 + 3.0
    next_sample = t0 + a.sample
    rows = []
    flight_stats = {}
    acked = {}
    csv = open(os.path.join(a.out, "soak.csv"), "w")
    cols = ["t_s", "svc_rss_kb", "svc_anon_kb", "sitl_rss_kb", "svc_cpu_pct", "sitl_cpu_pct", "rejected_frames",
            "missions_started", "missions_completed", "flights", "log_bytes", "p99_us", "max_us", "missed_ticks",
            "machine_busy_pct", "steal_pct"]
    csv.write(",".join(cols) + "\n")
    while True:
        now = time.monotonic()
        if now >= end:
            break
        if now >= next_start and now < end - 1.0:
            gcs.mav.command_long_send(1, 191, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
            starts_sent += 1
            acked[starts_sent] = None
            next_start += a.period
        m = gcs.recv_match(blocking=True, timeout=0.1)
        if m is not None:
            t = m.get_type()
            src = (m.get_srcSystem(), m.get_srcComponent())
            if t == "STATUSTEXT" and src == (1, 191):
                text = m.text
                texts.append(round(time.monotonic() - t0, 2))
                texts.append(text)
                if text.startswith("mission ") and " started:" in text:
                    started += 1
                elif text.startswith("mission complete"):
                    completed += 1
            elif t == "COMMAND_ACK" and m.command == mavutil.mavlink.MAV_CMD_MISSION_START and src == (1, 191):
                k = max((k for k, v in acked.items() if v is None), default=None)
                if k is not None:
                    acked[k] = m.result
                if m.result != mavutil.mavlink.MAV_RESULT_ACCEPTED:
                    refused += 1
            elif t == "SYS_STATUS" and src == (1, 191):
                rejected = m.errors_comm
        if now >= next_sample:
            next_sample += a.sample
            row = {"t_s": round(now - t0, 1)}
            for key, pid in (("svc", a.svc_pid), ("sitl", a.sitl_pid)):
                c = cpu_ticks(pid)
                c0, w0 = prev[pid]
                row[f"{key}_cpu_pct"] = round(100.0 * (c - c0) / hz / max(1e-6, now - w0), 2)
                prev[pid] = (c, now)
                row[f"{key}_rss_kb"] = rss_kb(pid)
            row["svc_anon_kb"] = rss_kb(a.svc_pid, "RssAnon:")
            mach = machine_ticks()
            d = [x - y for x, y in zip(mach, prev_machine)]
            prev_machine = mach
            row["machine_busy_pct"] = round(100.0 * d[0] / max(1, d[2]), 1)
            row["steal_pct"] = round(100.0 * d[1] / max(1, d[2]), 2)
            flights = closed_flights(a.flights)
            for name in flights:
                if name not in flight_stats:
                    lat, missed = flight_latency(os.path.join(a.flights, name))
                    flight_stats[name] = {
                        "p99_us": pct(lat, 0.99), "max_us": max(lat) if lat else float("nan"),
                        "p50_us": pct(lat, 0.5), "samples": len(lat), "missed": missed,
                        "bytes": dir_bytes(os.path.join(a.flights, name)),
                    }
            last = flight_stats[flights[-1]] if flights else {}
            row.update({
                "rejected_frames": rejected, "missions_started": started, "missions_completed": completed,
                "flights": len(flights), "log_bytes": dir_bytes(a.flights),
                "p99_us": last.get("p99_us", ""), "max_us": last.get("max_us", ""),
                "missed_ticks": sum(s["missed"] for s in flight_stats.values()),
            })
            rows.append(row)
            csv.write(",".join(str(row[c]) for c in cols) + "\n")
            csv.flush()
            print(json.dumps(row), flush=True)
    csv.close()

    # A mission started within the last period may still be flying: it is not missed.
    in_flight = 1 if started > completed else 0
    missed_missions = (starts_sent - started) + (started - completed - in_flight) + refused
    warm = [r for r in rows if r["t_s"] >= a.warmup]
    base = warm[0]["svc_rss_kb"] if warm else (rows[0]["svc_rss_kb"] if rows else 0)
    growth = (max(r["svc_rss_kb"] for r in warm) - base) if warm else 0
    sitl_growth = (max(r["sitl_rss_kb"] for r in warm) - warm[0]["sitl_rss_kb"]) if warm else 0
    sizes = [s["bytes"] for s in flight_stats.values()]
    med = sorted(sizes)[len(sizes) // 2] if sizes else 0
    size_ok = all(abs(b - med) <= 0.10 * med for b in sizes) if sizes else True
    p99s = [s["p99_us"] for s in flight_stats.values() if s["samples"]]
    worst_p99 = max(p99s) if p99s else float("nan")
    missed_ticks = sum(s["missed"] for s in flight_stats.values())
    log_bytes = dir_bytes(a.flights)
    fails = []
    if growth >= a.max_rss_growth_kb:
        fails.append(f"service RSS grew {growth} kB after warm-up (limit {a.max_rss_growth_kb:.0f})")
    if missed_missions > 0 or started == 0:
        fails.append(f"missions: {starts_sent} starts sent, {started} started, {completed} completed, "
                     f"{refused} refused")
    if p99s and worst_p99 > a.p99_max_us:
        fails.append(f"p99 latency {worst_p99} us > {a.p99_max_us:.0f} us")
    if missed_ticks:
        fails.append(f"{missed_ticks} missed ticks")
    if not size_ok:
        fails.append(f"flight sizes differ by more than 10 %: {sizes}")
    summary = {
        "minutes": a.minutes, "starts_sent": starts_sent, "missions_started": started,
        "missions_completed": completed, "refused": refused, "missed_missions": missed_missions,
        "svc_rss_kb_first": rows[0]["svc_rss_kb"] if rows else None,
        "svc_rss_kb_warm": base, "svc_rss_growth_kb": growth, "sitl_rss_growth_kb": sitl_growth,
        "svc_rss_kb_last": rows[-1]["svc_rss_kb"] if rows else None,
        "sitl_rss_kb_last": rows[-1]["sitl_rss_kb"] if rows else None,
        "svc_cpu_pct_mean": round(sum(r["svc_cpu_pct"] for r in rows) / max(1, len(rows)), 2),
        "sitl_cpu_pct_mean": round(sum(r["sitl_cpu_pct"] for r in rows) / max(1, len(rows)), 2),
        "rejected_frames": rejected, "flights_closed": len(flight_stats),
        "flight_bytes_median": med, "flight_bytes": sizes, "log_bytes": log_bytes,
        "p99_us_worst": worst_p99, "p99_us_per_flight": p99s,
        "p50_us_median": pct([s["p50_us"] for s in flight_stats.values() if s["samples"]], 0.5),
        "latency_samples": sum(s["samples"] for s in flight_stats.values()),
        "missed_ticks": missed_ticks,
        "machine_busy_pct_mean": round(sum(r["machine_busy_pct"] for r in rows) / max(1, len(rows)), 1),
        "steal_pct_max": max((r["steal_pct"] for r in rows), default=0.0),
        "fails": fails,
    }
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    with open(os.path.join(a.out, "statustext.json"), "w") as f:
        json.dump(texts, f)
    plot(rows, flight_stats, os.path.join(a.out, "soak.png"))
    print(json.dumps(summary), flush=True)
    return 1 if fails else 0


def plot(rows, flight_stats, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plot", file=sys.stderr)
        return
    if not rows:
        return
    t = [r["t_s"] / 60.0 for r in rows]
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax[0].plot(t, [r["svc_rss_kb"] / 1024 for r in rows], label="ccdrl serve")
    ax[0].plot(t, [r["sitl_rss_kb"] / 1024 for r in rows], label="ccdrl-sitl")
    ax[0].set_ylabel("RSS (MB)")
    ax[0].legend()
    ax[1].plot(t, [r["svc_cpu_pct"] for r in rows], label="ccdrl serve")
    ax[1].plot(t, [r["sitl_cpu_pct"] for r in rows], label="ccdrl-sitl")
    ax[1].set_ylabel("CPU (%)")
    ax[1].legend()
    p = [(r["t_s"] / 60.0, r["p99_us"]) for r in rows if r["p99_us"] != ""]
    if p:
        ax[2].plot([x for x, _ in p], [y for _, y in p], marker=".", label="p99, last flight")
    ax[2].axhline(1000, color="r", lw=0.8, ls="--", label="1 ms")
    ax[2].set_ylabel("state-in -> actuator-out (us)")
    ax[2].legend()
    ax[3].plot(t, [r["log_bytes"] / 1048576 for r in rows], label="flight logs (MB)")
    ax3 = ax[3].twinx()
    ax3.step(t, [r["missions_completed"] for r in rows], color="g", where="post", label="missions completed")
    ax3.step(t, [r["rejected_frames"] for r in rows], color="m", where="post", label="rejected frames")
    ax3.set_ylabel("count")
    ax[3].set_ylabel("log size (MB)")
    ax[3].set_xlabel("minutes")
    ax[3].legend(loc="upper left")
    ax3.legend(loc="lower right")
    fig.suptitle("ccdrl soak: ccdrl-sitl --realtime + ccdrl serve, a mission every 25 s")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.exit(main())
