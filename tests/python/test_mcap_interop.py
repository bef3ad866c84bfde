"""Our recordings against the official Python `mcap` package (an independent reader and
writer): CRC validation, every JSON message against its schema, and a file written by the
Python writer read and fused by ours. Run by `tests/run` after `cargo test`."""

import json
import math
import os
import subprocess
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))


def run(*args):
    out = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="module")
def fused(tmp_path_factory):
    d = tmp_path_factory.mktemp("interop")
    raw, fused = d / "outage.mcap", d / "outage-fused.mcap"
    run("sim", "--scenario", "taxi", "--seed", "2", "-o", raw)
    run("fuse", raw, "-o", fused)
    return raw, fused


def read_all(path):
    """Every message, read with CRC validation, each JSON body validated against the
    schema carried in the file."""
    counts = {}
    validators = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            if schema.id not in validators:
                validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
            body = json.loads(message.data)
            validators[schema.id].validate(body)
            assert message.log_time == message.publish_time
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts, summary


def test_simulated_recording_passes_the_official_reader(fused):
    raw, _ = fused
    counts, summary = read_all(raw)
    assert counts["/imu/gyro"] == counts["/imu/accel"] > 4000
    assert counts["/gps/attitude"] > 400
    assert counts["/truth/attitude"] > 2000
    assert summary.statistics.message_count == sum(counts.values())


def test_fused_recording_passes_the_official_reader(fused):
    raw, out = fused
    before, _ = read_all(raw)
    after, _ = read_all(out)
    for topic, n in before.items():
        assert after[topic] == n, topic
    assert after["/ahrs/attitude"] == before["/imu/gyro"]
    # Foxglove's pose for the 3-D panel, at 10 Hz.
    assert abs(after["/ahrs/pose"] - before["/imu/gyro"] / 2) <= 1
    with open(out, "rb") as f:
        schemas = {s.name for s in make_reader(f).get_summary().schemas.values()}
    assert "foxglove.PoseInFrame" in schemas


def test_bundled_demo_passes_the_official_reader():
    counts, _ = read_all(ROOT / "recordings" / "demo.mcap")
    assert counts["/imu/gyro"] == 24400
    assert "/ahrs/attitude" not in counts


def test_schemas_reject_what_they_should(fused):
    _, out = fused
    with open(out, "rb") as f:
        reader = make_reader(f)
        schema = next(s for s in reader.get_summary().schemas.values() if s.name == "glass_ahrs.Attitude")
    v = jsonschema.Draft202012Validator(json.loads(schema.data))
    good = {"yaw_deg": 359.9, "pitch_deg": 0.0, "roll_deg": 180.0, "bias_p_dps": 0.0,
            "bias_q_dps": 0.0, "bias_r_dps": 0.0, "mode": "aided", "sigma_deg": [0.1, 0.1, 0.1]}
    v.validate(good)
    for bad in [dict(good, yaw_deg=360.0), dict(good, roll_deg=-180.0), dict(good, mode="fine"),
                dict(good, sigma_deg=[0.1, 0.1])]:
        with pytest.raises(jsonschema.ValidationError):
            v.validate(bad)


def test_a_recording_from_the_official_writer_is_read_and_fused_by_ours(tmp_path):
    path = tmp_path / "python-written.mcap"
    schemas = ROOT / "crates" / "format" / "src" / "schemas"
    yaw_rate_dps = 3.0  # a standard-rate turn, wings level
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="mcap-python test")
        ids = {}
        for topic, name in [("/imu/gyro", "Gyro"), ("/gps/attitude", "GpsAttitude"),
                            ("/truth/attitude", "Truth")]:
            sid = w.register_schema(f"glass_ahrs.{name}", "jsonschema", (schemas / f"{name}.json").read_bytes())
            ids[topic] = w.register_channel(topic, "json", sid)
        # 10 minutes at 20 Hz: with the default (tuned) gains the filter aligns after about
        # 110 s, leaving well over 2000 aided samples at the 10 Hz truth.
        for k in range(1, 20 * 600 + 1):
            t = k * 50_000_000
            yaw = (350.0 + yaw_rate_dps * k / 20) % 360.0
            w.add_message(ids["/imu/gyro"], t, json.dumps(
                {"p_dps": 0.0, "q_dps": 0.0, "r_dps": yaw_rate_dps + 0.02}).encode(), t, k)
            if k % 2 == 0:
                w.add_message(ids["/truth/attitude"], t, json.dumps(
                    {"yaw_deg": yaw, "pitch_deg": 0.0, "roll_deg": 0.0, "bias_p_dps": 0.0,
                     "bias_q_dps": 0.0, "bias_r_dps": 0.02}).encode(), t, k)
            if k % 10 == 0:
                w.add_message(ids["/gps/attitude"], t, json.dumps(
                    {"yaw_deg": yaw, "pitch_deg": 0.0, "roll_deg": 0.0, "valid": True}).encode(), t, k)
        w.finish()
    out = tmp_path / "python-written-fused.mcap"
    fuse = run("fuse", path, "-o", out)
    assert "warning" not in fuse.stderr, fuse.stderr
    report = json.loads(run("eval", out, "--json").stdout)
    # Noise-free input: the filter follows the turn through north and finds the 0.02 °/s bias.
    assert report["aided"]["samples"] > 2000
    assert max(report["aided"]["max_deg"].values()) < 0.05
    assert report["bias_convergence_s"] is not None
    counts, _ = read_all(out)
    assert counts["/ahrs/attitude"] == 12000


def test_a_live_recording_from_serial_ports_passes_the_official_reader(tmp_path):
    """`glass-ahrs live --record` on a real pty fed by the sensor peer (pynmea2, pyubx2):
    every message, the raw bytes and the sensor events included, passes CRC validation and
    its schema; the raw topic holds exactly the bytes sent."""
    import base64
    import sys
    import time

    out = tmp_path / "live.mcap"
    live = subprocess.Popen(
        [str(BIN), "live", "--port", str(tmp_path / "gps"), "--headless",
         "--exit-when-idle", "2", "--record", str(out)],
        stderr=subprocess.PIPE, text=True,
    )
    time.sleep(0.3)
    peer = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "python" / "sensor_peer.py"), "script",
         "--link", str(tmp_path / "gps"), "--out", str(tmp_path)],
        capture_output=True, text=True,
    )
    assert peer.returncode == 0, peer.stderr
    _, err = live.communicate(timeout=60)
    assert live.returncode == 0, err
    counts, summary = read_all(out)
    for topic in ["/imu/gyro", "/gps/attitude", "/gps/baseline", "/ahrs/attitude",
                  "/raw/gps", "/sensor/event", "/gps/fix", "/gps/location"]:
        assert counts.get(topic, 0) > 0, (topic, counts)
    assert summary.statistics.message_count == sum(counts.values())
    raw = b""
    with open(out, "rb") as f:
        for _, channel, message in make_reader(f, validate_crcs=True).iter_messages(topics=["/raw/gps"]):
            raw += base64.b64decode(json.loads(message.data)["data_base64"])
    sent = (tmp_path / "sent-0.bin").read_bytes() + (tmp_path / "sent-1.bin").read_bytes()
    assert raw == sent


def test_carrier_phase_recordings_pass_the_official_reader(tmp_path):
    raw, solved = tmp_path / "cp.mcap", tmp_path / "cp-solved.mcap"
    run("sim", "--scenario", "taxi", "--gps", "carrier-phase", "-o", raw)
    counts, _ = read_all(raw)
    assert counts["/gnss/phase"] == counts["/gps/attitude"] > 400
    # A wrong line bias (0 here) makes epochs invalid; the output must still hold every
    # message, valid against its schema.
    run("gnss", "solve", raw, "--line-bias-mm=0,0", "-o", solved)
    after, _ = read_all(solved)
    assert after == counts


def test_phases_from_the_official_writer_are_solved_by_ours(tmp_path):
    """A receiver log converted to /gnss/phase by another program (here the official
    writer and this file's own geometry) is solved by `gnss solve`."""
    path = tmp_path / "receiver.mcap"
    schema = (ROOT / "crates" / "format" / "src" / "schemas" / "GnssPhase.json").read_bytes()
    lam = 0.190293672798365
    baselines = [[0.5, 0.0, 0.0], [0.0, 0.36, 0.0]]
    bias = [0.012, -0.034]
    heading = math.radians(30.0)
    sats = [(1, 10.0, 60.0), (4, 80.0, 35.0), (7, 150.0, 20.0), (9, 200.0, 45.0),
            (12, 260.0, 25.0), (15, 320.0, 70.0), (18, 40.0, 15.0)]
    ints = {sid: (3 * sid - 20, 17 - 2 * sid) for sid, _, _ in sats}
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="python mcap")
        sid = w.register_schema("glass_ahrs.GnssPhase", "jsonschema", schema)
        ch = w.register_channel("/gnss/phase", "json", sid)
        for k in range(200):
            t = k * 500_000_000
            out = []
            for prn, az, el in sats:
                az = math.radians(az + 0.002 * k)
                el = math.radians(el)
                e = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el))
                phases = []
                for i, b in enumerate(baselines):
                    # Level, heading 30°: nav = Rz(heading) b.
                    n = (math.cos(heading) * b[0] - math.sin(heading) * b[1],
                         math.sin(heading) * b[0] + math.cos(heading) * b[1], 0.0)
                    m = sum(a * c for a, c in zip(e, n)) + bias[i]
                    phases.append(m / lam + ints[prn][i] + 0.0005 * math.sin(k + prn + i))
                out.append({"id": prn, "azimuth_deg": math.degrees(az) % 360.0,
                            "elevation_deg": math.degrees(el), "phase_cycles": phases})
            body = {"baselines_m": baselines, "satellites": out}
            w.add_message(ch, log_time=t, publish_time=t, data=json.dumps(body).encode())
        w.finish()
    solved = tmp_path / "receiver-solved.mcap"
    out = run("gnss", "solve", path, "--line-bias-mm=12,-34", "--json", "-o", solved)
    summary = json.loads(out.stdout)
    assert summary["epochs"] == summary["valid"] == 200
    with open(solved, "rb") as f:
        fixes = [json.loads(m.data) for _, c, m in make_reader(f, validate_crcs=True).iter_messages()
                 if c.topic == "/gps/attitude"]
    assert len(fixes) == 200
    for fix in fixes:
        assert fix["valid"]
        assert abs(fix["yaw_deg"] - 30.0) < 0.1 and abs(fix["pitch_deg"]) < 0.1 and abs(fix["roll_deg"]) < 0.1
        assert all(s > 0 for s in fix["sigma_deg"])
