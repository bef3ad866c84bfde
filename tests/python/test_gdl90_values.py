"""GDL90 whose own values need escapes, and invalid fields once the gyro is gone.

A recording written here with the official `mcap` writer holds the box still at a roll of
12.6°, a pitch of 12.5° and a heading of 12.6° (0x7E, 0x7D and 0x7E tenths), at a position
whose latitude and longitude hold 0x7E and 0x7D bytes and a geometric altitude of 630 ft
(126 five-foot steps, 0x7E), pulling 1.3 g. `glass-ahrs replay --headless --gdl90` sends it over loopback
UDP, and the independent decoder of gdl90_decode.py (written from the ICD) reads every frame:
the values come back exactly, the frames on the wire carry the escapes, and once the
recording's gyro and accelerometer stop (at 30 s, while the GPS goes on) every AHRS field goes out invalid
(0x7FFF, heading 0xFFFF) and never the last good value, while the ownship keeps coming."""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from mcap.writer import Writer

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gdl90_decode as gdl  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
SCHEMAS = ROOT / "crates" / "format" / "src" / "schemas"

ROLL, PITCH, HEADING = 12.6, 12.5, 12.6
LSB = 180.0 / (1 << 23)
# 0x0F7E7D and 0x7D7E7D in the ICD's 24-bit fractions of 180° (half an LSB above, as the
# encoding cuts toward zero).
LAT, LON = 0x0F7E7D * LSB + LSB / 2, 0x7D7E7D * LSB + LSB / 2
ALT_M = 630 * 0.3048
LOAD_G = 1.3
GYRO_STOPS_S = 30.0
LENGTH_S = 40.0
START_S = 27.0


def write_recording(path):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        channels = {}
        for topic, name, schema in [
            ("/imu/gyro", "glass_ahrs.Gyro", "Gyro.json"),
            ("/gps/attitude", "glass_ahrs.GpsAttitude", "GpsAttitude.json"),
            ("/gps/fix", "glass_ahrs.GpsFix", "GpsFix.json"),
            ("/imu/accel", "glass_ahrs.Accel", "Accel.json"),
        ]:
            sid = w.register_schema(name=name, encoding="jsonschema", data=(SCHEMAS / schema).read_bytes())
            channels[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        msgs = []
        for i in range(int(GYRO_STOPS_S * 100)):
            msgs.append((i * 10_000_000, "/imu/gyro", {"p_dps": 0.0, "q_dps": 0.0, "r_dps": 0.0}))
            msgs.append((i * 10_000_000 + 3, "/imu/accel", {"x_mps2": 0.0, "y_mps2": 0.0, "z_mps2": -LOAD_G * 9.80665}))
        for i in range(int(LENGTH_S * 2)):
            msgs.append((i * 500_000_000 + 1, "/gps/attitude",
                         {"yaw_deg": HEADING, "pitch_deg": PITCH, "roll_deg": ROLL, "valid": True}))
        for i in range(int(LENGTH_S * 5)):
            msgs.append((i * 200_000_000 + 2, "/gps/fix", {
                "lat_deg": LAT, "lon_deg": LON, "alt_msl_m": ALT_M, "ground_speed_mps": 0.0,
                "track_deg": 0.0, "vertical_speed_mps": 0.0, "fix": "3d", "num_sv": 12,
                "h_acc_m": 1.5, "v_acc_m": 2.5}))
        for t, topic, body in sorted(msgs, key=lambda m: m[0]):
            w.add_message(channel_id=channels[topic], log_time=t, publish_time=t,
                          data=json.dumps(body).encode())
        w.finish()


def listen(box, sock, secs):
    got = []
    first = None
    while True:
        try:
            data, _ = sock.recvfrom(65535)
        except socket.timeout:
            if first is not None or box.poll() is not None:
                break
            continue
        now = time.monotonic()
        first = first or now
        if now - first > secs:
            break
        got.append((now - first, data))
    return got


def check_rpyl(lines):
    """Every $RPYL: its checksum, seven whole numbers, the held attitude and 1.3 g; about
    10 a second while the attitude is known, and none once it is not (the socket kept
    only what came, so count them against the ~3.5 s of valid attitude)."""
    assert 20 <= len(lines) <= 50, len(lines)
    for raw in lines:
        line = raw.decode("ascii")
        assert line.startswith("$RPYL,") and line.endswith("\r\n"), line
        body, cs = line[1:-2].split("*")
        x = 0
        for c in body.encode():
            x ^= c
        assert "%02X" % x == cs, line
        fields = [int(v) for v in body.split(",")[1:]]
        assert fields == [126, 125, 126, 0, 0, 1300, 0], line


def test_values_that_need_escapes_come_back_and_a_lost_gyro_sends_invalid_fields(tmp_path):
    rec = tmp_path / "still.mcap"
    write_recording(rec)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    # $RPYL (Levil AHRS, for XCSoar-type apps) to a second listener.
    nmea = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    nmea.bind(("127.0.0.1", 0))
    nmea.setblocking(False)
    box = subprocess.Popen(
        [str(BIN), "replay", str(rec), "--headless", "--start", str(START_S),
         "--gdl90", "127.0.0.1:%d" % sock.getsockname()[1],
         "--rpyl", "127.0.0.1:%d" % nmea.getsockname()[1], "--quit-after", "8"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    try:
        got = listen(box, sock, 6.0)
        lines = []
        while True:
            try:
                lines.append(nmea.recv(65535))
            except BlockingIOError:
                break
    finally:
        box.terminate()
        box.wait(timeout=10)
        sock.close()
        nmea.close()
    assert got, box.stderr.read()
    check_rpyl(lines)

    by_kind = {}
    # (frames, frames escaped) of those whose values hold a 0x7D or 0x7E of their own:
    # the AHRS while it sends the held attitude, every ownship and geometric altitude.
    escaped = {"stratux_ahrs": [0, 0], "foreflight_ahrs": [0, 0], "ownship": [0, 0], "geo_altitude": [0, 0]}
    for at, data in got:
        for wire in data.split(bytes([gdl.FLAG]))[1::2]:
            (msg,) = gdl.frames(bytes([gdl.FLAG]) + wire + bytes([gdl.FLAG]))
            kind, fields = gdl.decode(msg)
            by_kind.setdefault(kind, []).append((at, fields))
            if kind in escaped and fields.get("roll_deg", ROLL) == ROLL:
                escaped[kind][0] += 1
                escaped[kind][1] += gdl.ESC in wire
    for kind, (n, esc) in escaped.items():
        assert n > 0 and esc == n, (kind, n, esc)

    # The playhead reaches the gyro's end 3 s in; its last sample is then 0.5 s old at 3.5 s.
    valid_until, invalid_from = GYRO_STOPS_S - START_S - 0.3, GYRO_STOPS_S - START_S + 0.8
    before = [f for at, f in by_kind["stratux_ahrs"] if 0.5 <= at <= valid_until]
    after = [f for at, f in by_kind["stratux_ahrs"] if at >= invalid_from]
    assert len(before) >= 30 and len(after) >= 20, (len(before), len(after))
    for f in before:
        assert (f["roll_deg"], f["pitch_deg"], f["heading_deg"], f["load_g"]) == (ROLL, PITCH, HEADING, LOAD_G), f
    for f in after:
        assert (f["roll_deg"], f["pitch_deg"], f["heading_deg"], f["turn_rate_dps"], f["load_g"]) == (None,) * 5, f
    ff_before = [f for at, f in by_kind["foreflight_ahrs"] if 0.5 <= at <= valid_until]
    ff_after = [f for at, f in by_kind["foreflight_ahrs"] if at >= invalid_from]
    assert ff_before and ff_after
    for f in ff_before:
        assert (f["roll_deg"], f["pitch_deg"], f["heading_deg"], f["heading_magnetic"]) == (ROLL, PITCH, HEADING, False)
    for f in ff_after:
        assert (f["roll_deg"], f["pitch_deg"], f["heading_deg"]) == (None, None, None), f

    # The position does not depend on the attitude: it keeps coming, exact to the LSB.
    own = by_kind["ownship"]
    assert [at for at, _ in own if at >= invalid_from], "the ownship goes on after the gyro"
    for _, o in own:
        assert abs(o["lat_deg"] - LAT) < LSB and abs(o["lon_deg"] - LON) < LSB, o
        assert o["ground_speed_kt"] == 0 and o["vertical_fpm"] == 0 and not o["airborne"]
        assert (o["nic"], o["nacp"]) == (11, 10)
    for _, g in by_kind["geo_altitude"]:
        assert g["alt_ft"] == 630, g
