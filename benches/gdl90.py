#!/usr/bin/env python3
"""`python3 benches/gdl90.py [SECS]`: the delay from a gyro sample to the GDL90 AHRS datagram
that shows it, and the CPU of the GDL90 sender, on `glass-ahrs live` over a real pty.

The box runs `live --port PTY --headless --gdl90 127.0.0.1:PORT` (and, for the CPU figure,
15 more targets: 16 EFB apps). This script is its sensor: 100 Hz $GYRO lines and 10 Hz PASHR
attitudes of a box at rest (heading 123°, pitch 1.5°, roll -0.8°). After 8 s of alignment,
every 0.5 s one gyro sample carries a roll rate of ±100 °/s for its 10 ms: a step of 1° of
roll (the gaps drawn from 0.37 to 0.63 s and each step's line written 0 to 10 ms late, so
that the steps fall at every point of the sender's 50 ms tick). The delay of a step is from the moment its line was written to the pty to the arrival
of the first Stratux AHRS datagram whose roll has moved by half a degree towards it (both on
this process's CLOCK_MONOTONIC). It takes in the serial line, the decoder, the fusion, the
sender's 50 ms tick (20 Hz: a step waits up to one tick for the next datagram) and loopback
UDP. The sender's CPU: the `gdl90` thread's utime+stime from /proc over the run.

Prints Markdown for docs/gdl90.md. Needs pynmea2 (tests/run installs it) and a release build.
"""

import os
import random
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
import gdl90_decode as gdl  # noqa: E402
from sensor_peer import Device, nmea_checksum_line  # noqa: E402
from pynmea2.types.proprietary import ash  # noqa: E402

BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
SECS = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
ALIGN_S = 8.0
STEP_DPS = 100.0
TICKS = os.sysconf("SC_CLK_TCK")


def pct(values, p):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(p / 100 * (len(values) - 1))))]


def thread_ticks(pid, name):
    total = 0
    for tid in os.listdir("/proc/%d/task" % pid):
        base = "/proc/%d/task/%s/" % (pid, tid)
        try:
            if open(base + "comm").read().strip() != name:
                continue
            fields = open(base + "stat").read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])
    return total


def process_ticks(pid):
    fields = open("/proc/%d/stat" % pid).read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])


def run(targets):
    link = "/tmp/glass-ahrs-bench-gdl90-%d" % os.getpid()
    dev = Device(link)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    extra = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(targets - 1)]
    args = [str(BIN), "live", "--port", link, "--headless", "--exit-when-idle", "2",
            "--gdl90", "127.0.0.1:%d" % sock.getsockname()[1]]
    for s in extra:
        s.bind(("127.0.0.1", 0))
        args += ["--gdl90", "127.0.0.1:%d" % s.getsockname()[1]]
    box = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    received = []  # (monotonic s, roll ° or None)
    stop = threading.Event()

    def receive():
        while not stop.is_set():
            try:
                data = sock.recv(65535)
            except socket.timeout:
                continue
            now = time.monotonic()
            for msg in gdl.frames(data):
                kind, f = gdl.decode(msg)
                if kind == "stratux_ahrs":
                    received.append((now, f["roll_deg"]))
        sock.close()

    rx = threading.Thread(target=receive)
    rx.start()
    time.sleep(0.8)
    start = time.monotonic()
    t_us, k, sign = 1_000_000, 0, 1.0
    rng = random.Random(targets)
    next_step = None
    steps = []  # (monotonic s when written, sign)
    cpu0 = None
    while time.monotonic() - start < ALIGN_S + SECS:
        t_us += 10_000
        if next_step is None and time.monotonic() - start >= ALIGN_S:
            next_step = k
        step = k == next_step
        p = sign * STEP_DPS if step else 0.0
        if step:
            next_step = k + rng.randint(37, 63)
            time.sleep(rng.uniform(0.0, 0.01))
        dev.write(nmea_checksum_line("GYRO,%d,%.4f,0.0000,0.0000" % (t_us, p)))
        if step:
            steps.append((time.monotonic(), sign))
            sign = -sign
        if k % 10 == 0:
            fields = ["R", "120000.000", "123.00", "T", "-0.80", "+1.50", "+0.00", "0.05", "0.05",
                      "0.10", "1", "1"]
            dev.write((str(ash.ASHRATT("ASH", fields)) + "\r\n").encode())
        if cpu0 is None and time.monotonic() - start >= ALIGN_S:
            cpu0 = (time.monotonic(), thread_ticks(box.pid, "gdl90"), process_ticks(box.pid))
        k += 1
        # Hold 100 Hz on the wall clock.
        time.sleep(max(0.0, start + k * 0.01 - time.monotonic()))
    cpu1 = (time.monotonic(), thread_ticks(box.pid, "gdl90"), process_ticks(box.pid))
    stop.set()
    rx.join()
    dev.pull()
    box.wait(timeout=30)
    for s in extra:
        s.close()

    delays = []
    for at, s in steps:
        before = [r for t, r in received if t < at and r is not None]
        after = [(t, r) for t, r in received if t >= at and r is not None]
        if not before:
            continue
        base = before[-1]
        hit = next((t for t, r in after if (r - base) * s >= 0.5), None)
        if hit is not None and hit - at < 1.0:
            delays.append((hit - at) * 1000.0)
    secs = cpu1[0] - cpu0[0]
    sender = (cpu1[1] - cpu0[1]) / TICKS / secs * 100.0
    whole = (cpu1[2] - cpu0[2]) / TICKS / secs * 100.0
    return steps, delays, sender, whole


def main():
    print("| targets | steps | seen | delay p50 / p99, ms | GDL90 sender CPU, % of a core | whole box CPU, % |")
    print("|---|---|---|---|---|---|")
    for targets in (1, 16):
        steps, delays, sender, whole = run(targets)
        print("| %d | %d | %d | %.1f / %.1f | %.2f | %.1f |" % (
            targets, len(steps), len(delays), pct(delays, 50), pct(delays, 99), sender, whole))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
