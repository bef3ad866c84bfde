"""GDL90 from `glass-ahrs replay --headless --gdl90` over loopback UDP, decoded by the
independent decoder in gdl90_decode.py (written from the FAA ICD): every frame's FCS, the
rates, datagrams under 1500 bytes, the ownship and geometric altitude against the
recording's /gps/fix, the AHRS against the fused /ahrs/attitude within 0.1°, the load factor
against the recording's /imu/accel."""

import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gdl90_decode as gdl  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
LISTEN_S = 3.0


def read(path, topics):
    out = {t: [] for t in topics}
    with open(path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(topics=topics):
            out[ch.topic].append((m.log_time, json.loads(m.data)))
    return out


def test_replay_sends_ownship_geo_altitude_and_ahrs_that_an_independent_decoder_reads(tmp_path):
    flight = tmp_path / "flight.mcap"
    subprocess.run([str(BIN), "sim", "--scenario", "flight", "--seed", "2", "-o", str(flight)], check=True)
    fused = tmp_path / "fused.mcap"
    subprocess.run([str(BIN), "fuse", str(flight), "-o", str(fused)], check=True)
    rec = read(fused, ["/gps/fix", "/ahrs/attitude", "/imu/accel"])
    t0 = min(t for t, _ in rec["/ahrs/attitude"])
    # Start in the flight's steadiest turn (the heading's 6-s change largest between 300
    # and 1000 s), so the turn rate sent is not near zero.
    heading = {round((t - t0) / 1e9): m["yaw_deg"] for t, m in rec["/ahrs/attitude"]}
    turn = lambda s: abs((heading[s + 6] - heading[s] + 180) % 360 - 180)
    start_s = float(max(range(300, 1000), key=turn))
    assert turn(int(start_s)) / 6 > 2.0, "a turn of more than 2°/s"

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    port = sock.getsockname()[1]
    box = subprocess.Popen(
        [str(BIN), "replay", str(flight), "--headless", "--start", str(start_s),
         "--gdl90", "127.0.0.1:%d" % port, "--quit-after", str(LISTEN_S + 3)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    got = []
    first = None
    try:
        while True:
            try:
                data, addr = sock.recvfrom(65535)
            except socket.timeout:
                if first is not None:
                    break
                continue
            now = time.monotonic()
            first = first or now
            if now - first > LISTEN_S:
                break
            assert addr[0] == "127.0.0.1"
            got.append((now - first, data))
    finally:
        box.terminate()
        box.wait(timeout=10)
        sock.close()
    assert got, box.stderr.read()

    kinds = {}
    for at, data in got:
        assert len(data) < 1500
        for msg in gdl.frames(data):  # every FCS checks, or this raises
            kind, fields = gdl.decode(msg)
            kinds.setdefault(kind, []).append((at, fields))
    secs = got[-1][0] - got[0][0]
    rate = lambda k: len(kinds.get(k, [])) / secs
    assert 17 <= rate("stratux_ahrs") <= 22, rate("stratux_ahrs")
    for k in ("foreflight_ahrs", "ownship", "geo_altitude"):
        assert 4 <= rate(k) <= 6, (k, rate(k))
    assert 0.5 <= rate("heartbeat") <= 1.5
    # GPS valid once the replay has given its first fix (the first tick may come before).
    assert all(f["gps_valid"] for at, f in kinds["heartbeat"] if at >= 0.5)
    assert all(f["altitude_msl"] and f["name"] == "glass" for _, f in kinds["foreflight_id"])

    # The ownship: the recording's fixes near the playhead, to the ICD's resolution.
    fixes = [(t, f) for t, f in rec["/gps/fix"] if f["fix"] != "none"]
    lsb = 180.0 / (1 << 23)
    for at, o in kinds["ownship"]:
        assert o["address"] == 0xF00000 and o["pressure_alt_ft"] is None
        assert o["call_sign"] == "GLASS   " and o["emitter"] == 1
        playhead = t0 + (start_s + at) * 1e9
        near = [f for t, f in fixes if abs(t - playhead) < 1.0e9]
        best = min(near, key=lambda f: abs(f["lat_deg"] - o["lat_deg"]) + abs(f["lon_deg"] - o["lon_deg"]))
        assert abs(best["lat_deg"] - o["lat_deg"]) <= lsb and abs(best["lon_deg"] - o["lon_deg"]) <= lsb, (o, best)
        kt = best["ground_speed_mps"] * 3600 / 1852
        assert abs(o["ground_speed_kt"] - kt) <= 0.5
        assert o["airborne"] == (kt >= 40)
        assert abs((o["track_deg"] - best["track_deg"] + 180) % 360 - 180) <= 360 / 256
        assert abs(o["vertical_fpm"] - best["vertical_speed_mps"] / 0.3048 * 60) <= 32
        # 1.5 m 1σ: a 95 % error of 3 m, NACp 10 (< 10 m) and NIC 11 (< 7.5 m).
        assert (o["nic"], o["nacp"]) == (11, 10)
    for at, g in kinds["geo_altitude"]:
        playhead = t0 + (start_s + at) * 1e9
        alts = [f["alt_msl_m"] / 0.3048 for t, f in fixes if abs(t - playhead) < 1.0e9]
        assert min(abs(a - g["alt_ft"]) for a in alts) <= 2.5
        assert g["vfom_m"] == 5

    # The AHRS: the fused attitude at the playhead within 0.1° (the messages' tenths).
    att = rec["/ahrs/attitude"]
    rates = []
    for at, a in kinds["stratux_ahrs"][::5]:
        playhead = t0 + (start_s + at) * 1e9
        near = [m for t, m in att if abs(t - playhead) < 0.5e9]
        err = min(
            max(abs(m["roll_deg"] - a["roll_deg"]), abs(m["pitch_deg"] - a["pitch_deg"]),
                abs((m["yaw_deg"] - a["heading_deg"] + 180) % 360 - 180))
            for m in near
        )
        assert err <= 0.1, (at, a, err)
        # The turn rate: the heading's, as the fused heading changes over that second.
        before = [m for t, m in att if playhead - 0.5e9 <= t <= playhead - 0.45e9]
        after = [m for t, m in att if playhead + 0.45e9 <= t <= playhead + 0.5e9]
        if before and after:
            rate = ((after[0]["yaw_deg"] - before[0]["yaw_deg"] + 180) % 360 - 180) / 0.95
            rates.append((a["turn_rate_dps"], rate))
    assert len(rates) >= 8

    # The load factor: the accelerometer's (−z over g) at the playhead, to its tenth.
    accel = [(t, -m["z_mps2"] / 9.80665) for t, m in rec["/imu/accel"]]
    for at, a in kinds["stratux_ahrs"][::5]:
        playhead = t0 + (start_s + at) * 1e9
        near = [g for t, g in accel if abs(t - playhead) < 0.3e9]
        assert a["load_g"] is not None and min(near) - 0.05 <= a["load_g"] <= max(near) + 0.05, (at, a, min(near), max(near))
    assert all(sent is not None and abs(sent - seen) <= 1.5 for sent, seen in rates), rates
