"""Power loss: `glass-ahrs live --headless --record` over a real pty fed 1 kHz gyro and
10 Hz NAV-ATT by the sensor peer, killed with SIGKILL at 20 random moments and restarted
each time (a box switched off without warning, again and again).

- after each kill the official Python `mcap` reader reads the file the box left (every
  complete chunk, CRCs checked), and it holds the samples of that run;
- against what the generator sent: the samples in no recording come in at most one gap
  per kill, each at most 1 s long.
"""

import base64
import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
KILLS = 20
GYRO = re.compile(rb"\$GYRO,(\d+),")


def recorded_times(path):
    """The $GYRO time stamps in the file's /raw/gps bytes, read by the official reader up to
    where the kill cut it; and whether it was closed properly."""
    raw = bytearray()
    channels = {}
    closed = False
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message) and channels.get(record.channel_id) == "/raw/gps":
                    raw += base64.b64decode(json.loads(record.data)["data_base64"])
            closed = True
        except (EndOfFile, McapError):
            # Cut off by the kill: everything before the cut was read.
            pass
    return [int(m.group(1)) for m in GYRO.finditer(bytes(raw))], closed


def test_killed_at_twenty_random_moments_the_recordings_lose_at_most_a_second_each(tmp_path):
    link = tmp_path / "gps"
    rng = random.Random(20)
    runs = [rng.uniform(1.5, 3.0) for _ in range(KILLS)]
    peer = subprocess.Popen(
        [sys.executable, str(ROOT / "tests" / "python" / "sensor_peer.py"), "rate",
         "--link", str(link), "--out", str(tmp_path / "peer"),
         "--secs", str(sum(runs) + KILLS * 0.3 + 3), "--settle", "0.2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        until = time.monotonic() + 10
        while not link.exists() and time.monotonic() < until:
            time.sleep(0.02)
        recorded = set()
        for i, secs in enumerate(runs):
            out = tmp_path / f"run-{i:02}.mcap"
            box = subprocess.Popen(
                [str(BIN), "live", "--port", f"{link}:921600", "--headless", "--record", str(out)],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
            time.sleep(secs)
            box.send_signal(signal.SIGKILL)
            box.wait(timeout=10)
            times, closed = recorded_times(out)
            assert not closed, f"run {i}: a killed box cannot have closed its file"
            assert len(times) > 300, f"run {i}: only {len(times)} samples read back from {out.name}"
            recorded.update(times)
        # The last box ends with the stream, properly: the generator is never left blocked.
        last = tmp_path / "last.mcap"
        box = subprocess.run(
            [str(BIN), "live", "--port", f"{link}:921600", "--headless", "--exit-when-idle", "2",
             "--record", str(last)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120,
        )
        assert box.returncode == 0
        times, closed = recorded_times(last)
        assert closed
        recorded.update(times)
        assert peer.wait(timeout=60) == 0
    finally:
        if peer.poll() is None:
            peer.kill()
    sent_info = json.loads((tmp_path / "peer" / "timeline.json").read_text())
    first, dt, n = sent_info["first_t_us"], sent_info["dt_us"], sent_info["gyro"]
    sent = [first + k * dt for k in range(n)]
    missing = [t for t in sent if t not in recorded]
    gaps = []
    for t in missing:
        if gaps and t - gaps[-1][1] == dt:
            gaps[-1][1] = t
        else:
            gaps.append([t, t])
    lengths = [(b - a + dt) / 1e6 for a, b in gaps]
    print(f"{n} samples sent, {len(missing)} in no recording, in {len(gaps)} gaps; "
          f"longest {max(lengths, default=0):.3f} s")
    assert len(gaps) <= KILLS, f"{len(gaps)} gaps for {KILLS} kills: {lengths}"
    assert max(lengths, default=0) <= 1.0, f"gaps of {sorted(lengths)[-5:]} s"
