#!/usr/bin/env python3
"""Seed corpora for the fuzz targets (fuzz/seeds/<target>/), from a real .tlog of the service
(8-byte big-endian µs + raw MAVLink 2 frame per record) and the project's TOML files, plus a
few frames pymavlink builds (signed frames, every parameter, every handled command).

    .venv-test/bin/python fuzz/make_seeds.py TLOG [TLOG ...]
"""
import glob
import hashlib
import os
import struct
import sys

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mav  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MISSION_IDS = {39, 40, 43, 44, 45, 47, 51, 73}
STATE_IDS = {331, 375, 32, 31}


def frames(path):
    data = open(path, "rb").read()
    i, out = 0, []
    while i + 20 <= len(data):
        fr = data[i + 8:]
        if fr[0] != 0xFD:
            break
        n = 12 + fr[1] + (13 if fr[2] & 1 else 0)
        if len(fr) < n:
            break
        out.append(bytes(fr[:n]))
        i += 8 + n
    return out


def put(target, blob):
    d = os.path.join(HERE, "seeds", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, hashlib.sha1(blob).hexdigest()[:16]), "wb") as f:
        f.write(blob)


class Buf:
    def __init__(self):
        self.data = b""

    def write(self, b):
        self.data += b


def link(signed=False):
    m = mav.MAVLink(Buf(), srcSystem=255, srcComponent=190)
    if signed:
        m.signing.secret_key = bytes([7] * 32)
        m.signing.link_id = 1
        m.signing.sign_outgoing = True
        m.signing.timestamp = 1
    return m


def pack(m, msg):
    return msg.pack(m)


def main():
    fr = []
    for p in sys.argv[1:]:
        fr += frames(p)
    print(f"{len(fr)} frames from {sys.argv[1:]}")
    # datagram: 1 to 5 consecutive frames, sampled across the log.
    step = max(1, len(fr) // 300)
    for k, i in enumerate(range(0, len(fr), step)):
        put("datagram", b"".join(fr[i:i + 1 + k % 5]))
    u, s = link(), link(True)
    msgs = [
        mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
        mav.MAVLink_command_long_message(1, 191, 300, 0, 0, 0, 0, 0, 0, 0, 0),
        mav.MAVLink_param_request_list_message(1, 191),
        mav.MAVLink_param_set_message(1, 191, b"FS_MAX_RATE", 3.0, 9),
        mav.MAVLink_mission_request_list_message(1, 1, 1),
    ]
    for msg in msgs:
        put("datagram", pack(u, msg))
        put("datagram", pack(s, msg))
        put("params_commands", pack(u, msg))
    put("datagram", b"".join(pack(s, msg) for msg in msgs))
    # state_assembler: windows of the vehicle's state messages.
    st = [f for f in fr if f[6] == 1 and (f[7] | f[8] << 8 | f[9] << 16) in STATE_IDS]
    for i in range(0, len(st), max(1, len(st) // 60)):
        put("state_assembler", b"".join(st[i:i + 24]))
    # params_commands: every parameter in range and out, reads, and every handled command.
    ids = [b"CC_CTRL", b"CC_BLEND", b"CC_ARM_RATE", b"FS_STATE_TMO", b"FS_TJUMP", b"FS_CRASH_DIST",
           b"FS_MAX_TILT", b"FS_MAX_RATE", b"TEL_SYS_HZ"]
    for pid in ids:
        for v in (0.0, 1.0, 2.5, -1.0, 1e9, float("nan")):
            put("params_commands", pack(u, mav.MAVLink_param_set_message(1, 191, pid, v, 9)))
        put("params_commands", pack(u, mav.MAVLink_param_request_read_message(1, 191, pid, -1)))
    put("params_commands", pack(u, mav.MAVLink_param_request_read_message(1, 191, b"", 3)))
    for cmd, p in [(21, [0] * 7), (176, [1, 1, 0, 0, 0, 0, 0]), (176, [1, 2, 0, 0, 0, 0, 0]), (300, [0] * 7),
                   (510, [32, 0, 0, 0, 0, 0, 0]), (511, [32, 100000, 0, 0, 0, 0, 0]), (511, [1, -1, 0, 0, 0, 0, 0]),
                   (512, [148, 0, 0, 0, 0, 0, 0]), (512, [244, 32, 0, 0, 0, 0, 0]), (520, [1, 0, 0, 0, 0, 0, 0]),
                   (400, [1, 0, 0, 0, 0, 0, 0])]:
        put("params_commands", pack(u, mav.MAVLink_command_long_message(1, 191, cmd, 0, *p)))
        put("params_commands", pack(u, mav.MAVLink_command_int_message(1, 191, 0, cmd, 0, 0, *p[:4], int(p[4]), int(p[5]), p[6])))
    cmds = [f for f in fr if (f[7] | f[8] << 8 | f[9] << 16) in (20, 21, 22, 23, 76, 75)]
    for f in cmds[:40]:
        put("params_commands", f)
    # mission_fence: the real exchanges (download, upload of the fence) and pieces of them.
    mf = [f for f in fr if (f[7] | f[8] << 8 | f[9] << 16) in MISSION_IDS]
    print(f"{len(mf)} mission-protocol frames")
    if mf:
        put("mission_fence", b"".join(mf))
        for i in range(0, len(mf), 3):
            put("mission_fence", b"".join(mf[i:i + 6]))
    put("mission_fence", pack(u, mav.MAVLink_mission_clear_all_message(1, 1, 1)))
    put("mission_fence", pack(u, mav.MAVLink_mission_count_message(1, 1, 4, 1)))
    # toml_configs: every TOML the project ships, and the tests' inline ones are close to these.
    for p in glob.glob(os.path.join(ROOT, "config", "**", "*.toml"), recursive=True):
        put("toml_configs", open(p, "rb").read())
    for t, n in sorted((t, len(os.listdir(os.path.join(HERE, "seeds", t)))) for t in os.listdir(os.path.join(HERE, "seeds"))):
        print(f"seeds/{t}: {n}")


if __name__ == "__main__":
    main()
