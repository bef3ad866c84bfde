#!/usr/bin/env python3
"""The fault soak of the live box (issue "Nothing lost", docs/robustness.md).

`glass-ahrs live --headless --record --serve` reads two real pseudo-terminals: an IMU
(1 kHz `$GYRO` lines with the sensor's own µs clock) and a GPS attitude receiver (2 Hz
`$PASHR` from pynmea2). A generator feeds them a smooth turn and plays a schedule of
faults, over and over; after each, the box must be back to `aided` within the stated
time, and its state stream (the page's WebSocket) must have said what happened. The host's
wall clock is stepped under the box with libfaketime. Resident memory and CPU are read
from /proc every second. At the end the official `mcap` reader checks that the recording
holds what happened.

    soak.py [--minutes M] [--out DIR] [--chart PNG] [--bin PATH]

M minutes of faults follow the first `aided` (about 110 s after the start with the
default profile).
Prints a Markdown report (counts, recoveries, memory and CPU); exits 1 when a check
failed. A failed check says what the states showed; one that failed while the generator's
own thread stood still (the host paused under both) is reported and not counted. `tests/python/test_soak.py` runs it for 3 minutes; the 2-hour run is
`python3 tests/python/soak.py --minutes 120 --chart docs/soak.png`.
"""

import argparse
import errno
import json
import math
import os
import pty
import random
import select
import signal
import statistics
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import pynmea2
from pynmea2.types.proprietary import ash

ROOT = Path(__file__).resolve().parents[2]
FAKETIME_LIB = "/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1"

# The gyro's range given to the box (--gyro-range-dps) and the stuck value at its limit.
RANGE_DPS = 250.0
BIAS_DPS = (0.02, -0.01, 0.03)
# Back to `aided` within this many seconds of a fault's end (docs/robustness.md).
RECOVERY_SECS = {
    "pull-gyro": 3.0,
    "pull-gps": 3.0,
    "garbage": 3.0,
    "gps-jump": 8.0,
    "saturation": 3.0,
    "stalls": 3.0,
    "gps-50hz": 3.0,
    "clock-back": 3.0,
    "suspend": 5.0,
}
# A pause of the generator's thread this long (s) is the host's: the box's ATT FAIL for
# stale data (STALE_SECS, 0.3 s, in crates/display/src/ui/mod.rs) can follow it.
HOST_PAUSE_SECS = 0.2


def fmt_s(secs):
    """Seconds for the report: two decimals, or "never"."""
    return "never" if secs is None else f"{secs:.2f} s"


def checksum_line(body):
    return ("$%s*%02X\r\n" % (body, pynmea2.NMEASentence.checksum(body))).encode()


class Port:
    """A pty whose slave is reachable at `link`; writes never block (a full buffer drops
    bytes, as a UART overruns)."""

    def __init__(self, link):
        self.link = link
        self.master = None
        self.dropped = 0
        self.plug()

    def plug(self):
        self.master, slave = pty.openpty()
        tty.setraw(slave)
        os.set_blocking(self.master, False)
        self.slave = slave
        tmp = self.link + ".tmp"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(os.ttyname(slave), tmp)
        os.replace(tmp, self.link)

    def pull(self):
        if self.master is None:
            return
        os.unlink(self.link)
        os.close(self.master)
        os.close(self.slave)
        self.master = None

    def write(self, data):
        if self.master is None:
            return
        try:
            n = os.write(self.master, data)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EIO):
                n = 0
            else:
                raise
        self.dropped += len(data) - n

    def write_waiting(self, data, stall_s=5.0):
        """Writes all of `data`, waiting while the pty is full, as a UART with hardware
        flow control does: the sensor pauses, no byte is lost. (A test's own thread,
        starved by a loaded host, writes what fell due meanwhile in one burst, which
        `write` would overrun though the box had read everything it was given.) Bytes for
        which no room came in `stall_s` (the box no longer reading) count as dropped.
        Returns the seconds spent waiting for room."""
        view = memoryview(data)
        waited = 0.0
        while view and self.master is not None:
            try:
                n = os.write(self.master, view)
            except OSError as e:
                if e.errno != errno.EAGAIN:
                    raise
                n = 0
            view = view[n:]
            if view:
                t = time.monotonic()
                _, room, _ = select.select([], [self.master], [], stall_s)
                waited += time.monotonic() - t
                if not room:
                    self.dropped += len(view)
                    break
        return waited


class Generator(threading.Thread):
    """The aircraft: yaw 90° ± 20° over a minute, level; the sensors see it."""

    def __init__(self, gyro_link, gps_link, seed):
        super().__init__(daemon=True)
        self.rng = random.Random(seed)
        self.gyro = Port(gyro_link)
        self.gps = Port(gps_link)
        self.lock = threading.Lock()
        self.stop = False
        # The faults' switches.
        self.stuck = False
        self.gps_offset_deg = 0.0
        self.gps_hz = 2.0
        self.stall_until = 0.0
        self.stalls = False
        self.half_line = False
        self.gyro_sent = 0
        self.gps_sent = 0
        self.t0 = time.monotonic()
        # The generator's own pauses longer than HOST_PAUSE_SECS (monotonic start, length):
        # when the thread that writes the sensors did not run, the host stalled, not the box.
        self.pauses = []

    @staticmethod
    def yaw_deg(t):
        return 90.0 + 20.0 * math.sin(2 * math.pi * t / 60.0)

    @staticmethod
    def yaw_rate_dps(t):
        return 20.0 * (2 * math.pi / 60.0) * math.cos(2 * math.pi * t / 60.0)

    def gyro_line(self, t):
        p = BIAS_DPS[0] + self.rng.gauss(0, 0.05)
        q = BIAS_DPS[1] + self.rng.gauss(0, 0.05)
        r = BIAS_DPS[2] + self.yaw_rate_dps(t) + self.rng.gauss(0, 0.05)
        if self.stuck:
            r = RANGE_DPS
        return checksum_line("GYRO,%d,%.4f,%.4f,%.4f" % (int(t * 1e6) + 1_000_000, p, q, r))

    def gps_line(self, t):
        yaw = (self.yaw_deg(t) + self.gps_offset_deg + self.rng.gauss(0, 0.05)) % 360.0
        fields = ["R", time.strftime("%H%M%S.000", time.gmtime()), "%.2f" % yaw, "T",
                  "%+06.2f" % self.rng.gauss(0, 0.05), "%+06.2f" % self.rng.gauss(0, 0.05),
                  "+00.00", "0.100", "0.100", "0.100", "1", "1"]
        return (str(ash.ASHRATT("ASH", fields)) + "\r\n").encode()

    def paused_during(self, t0, t1):
        """The longest of the generator's pauses that overlap [t0, t1], s (0 if none)."""
        with self.lock:
            return max((d for (s, d) in self.pauses if s < t1 and s + d > t0), default=0.0)

    def run(self):
        n_gyro = 0
        next_gps = 0.0
        last = time.monotonic()
        while not self.stop:
            now = time.monotonic()
            if now - last > HOST_PAUSE_SECS:
                with self.lock:
                    self.pauses.append((last, now - last))
                    del self.pauses[:-1000]
            last = now
            t = now - self.t0
            with self.lock:
                if self.half_line:
                    # What a reconnect leaves: the tail of a line cut off mid-write.
                    self.gyro.write(b"RO,123456,0.01,0.0")
                    self.gps.write(b"R,085335.000,12")
                    self.half_line = False
                stalled = self.stalls and (t % 0.25) < 0.05
                if not stalled:
                    chunk = bytearray()
                    while n_gyro < int(t * 1000):
                        n_gyro += 1
                        chunk += self.gyro_line(n_gyro / 1000.0)
                        self.gyro_sent += 1
                    self.gyro.write(bytes(chunk))
                if t >= next_gps:
                    self.gps.write(self.gps_line(t))
                    self.gps_sent += 1
                    next_gps = t + 1.0 / self.gps_hz
            time.sleep(0.001)


class StateClient(threading.Thread):
    """The page's state stream, kept with the time each state came."""

    def __init__(self, url):
        super().__init__(daemon=True)
        import websocket  # websocket-client, installed with selenium

        self.ws = websocket.create_connection(url.replace("http://", "ws://") + "state", timeout=5)
        # (monotonic s, mode, failed, counters, warnings, sources down, attitude, the
        # estimate's age at the box in ms or None)
        self.states = []
        self.stop = False

    def run(self):
        while not self.stop:
            try:
                s = json.loads(self.ws.recv())
            except Exception:  # noqa: BLE001 - the box went away: the run is over
                return
            down = tuple(x["name"] for x in s.get("sources", []) if x.get("down"))
            self.states.append((time.monotonic(), s["mode"], s["failed"], s.get("counters") or {},
                                tuple(s.get("warnings", [])), down,
                                (s["yaw_deg"], s["pitch_deg"], s["roll_deg"]), s.get("estimate_age_ms")))
            # Keep memory flat on long runs: the checks need the last few minutes only.
            if len(self.states) > 20 * 600:
                del self.states[: 20 * 60]

    def since(self, t):
        return [s for s in self.states if s[0] >= t]

    def latest(self):
        return self.states[-1] if self.states else None


class Sampler(threading.Thread):
    """Resident memory (MiB) and CPU (% of one core) of `pid`, every second."""

    def __init__(self, pid):
        super().__init__(daemon=True)
        self.pid = pid
        self.samples = []  # (s since start, rss MiB, cpu %)
        self.stop = False

    def read(self):
        with open(f"/proc/{self.pid}/status") as f:
            rss = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:")) / 1024
        with open(f"/proc/{self.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        ticks = int(fields[11]) + int(fields[12])
        return rss, ticks / os.sysconf("SC_CLK_TCK")

    def run(self):
        t0 = time.monotonic()
        try:
            _, cpu0 = self.read()
        except (OSError, StopIteration):
            return
        prev = (t0, cpu0)
        while not self.stop:
            time.sleep(1.0)
            try:
                rss, cpu = self.read()
            except (OSError, StopIteration):
                return
            now = time.monotonic()
            self.samples.append((now - t0, rss, 100.0 * (cpu - prev[1]) / (now - prev[0])))
            prev = (now, cpu)


class Soak:
    def __init__(self, args, work):
        self.args = args
        self.work = work
        self.clock_file = work / "faketime"
        self.clock_file.write_text("+0\n")
        self.clock_offset = 0.0
        self.gen = Generator(str(work / "imu"), str(work / "gps"), seed=7)
        # (fault, ok (None: the host paused, not counted), recovered_s or None, what the
        # state said)
        self.results = []
        self.failures = []
        self.host_paused = []

    def start_box(self):
        env = dict(os.environ)
        env.update({
            "LD_PRELOAD": FAKETIME_LIB,
            "FAKETIME_TIMESTAMP_FILE": str(self.clock_file),
            "FAKETIME_DONT_FAKE_MONOTONIC": "1",
            "FAKETIME_CACHE_DURATION": "1",
        })
        self.recording = self.work / "soak.mcap"
        self.box = subprocess.Popen(
            [str(self.args.bin), "live", "--port", str(self.work / "imu"), "--port", str(self.work / "gps"),
             "--headless", "--record", str(self.recording), "--serve", "127.0.0.1:0",
             "--gyro-range-dps", str(RANGE_DPS)],
            stdout=subprocess.PIPE, stderr=open(self.work / "box.log", "w"), text=True, env=env)
        url = self.box.stdout.readline().strip()
        if not url.startswith("http://"):
            raise SystemExit(f"the box did not print its URL: {url!r}; see {self.work / 'box.log'}")
        self.state = StateClient(url)
        self.state.start()
        self.sampler = Sampler(self.box.pid)
        self.sampler.start()

    def step_clock(self, secs):
        self.clock_offset += secs
        self.clock_file.write_text("%+.3f\n" % self.clock_offset)

    def right(self, s):
        """The state's attitude within 1° of the generator's on every axis."""
        yaw = Generator.yaw_deg(s[0] - self.gen.t0)
        dy = (s[6][0] - yaw + 180.0) % 360.0 - 180.0
        return abs(dy) < 1.0 and abs(s[6][1]) < 1.0 and abs(s[6][2]) < 1.0

    def wait_aided(self, secs):
        """Seconds until the state says `aided` with the right attitude (None if it does not
        within `secs`)."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < secs:
            s = self.state.latest()
            if s and s[1] == "aided" and not s[2] and s[0] >= t0 and self.right(s):
                return time.monotonic() - t0
            time.sleep(0.05)
        return None

    def counter(self, name):
        s = self.state.latest()
        return (s[3] if s else {}).get(name, 0)

    def fault(self, name, secs, start, end, said):
        """Runs one fault: `start()`, `secs` of it, `end()`; then checks that the states
        during it satisfy `said` and that the box is aided again in time."""
        before = {k: self.counter(k) for k in ("gyro_saturated", "gps_gated", "gps_too_frequent", "resets",
                                               "gyro_samples", "gyro_gaps")}
        latest = self.state.latest()
        self.warnings_before = latest[4] if latest else ()
        t0 = time.monotonic()
        start()
        time.sleep(secs)
        end()
        recovered = self.wait_aided(RECOVERY_SECS[name])
        # The box looks at its wall clock once a second (and libfaketime reads its file once
        # a second): what it says may come a little after it is back.
        deadline = time.monotonic() + 3.0
        while True:
            seen = self.state.since(t0)
            after = {k: self.counter(k) for k in before}
            verdict = said(seen, {k: after[k] - before[k] for k in before})
            if verdict is True or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        ok = verdict is True and recovered is not None
        what = verdict if verdict is not True else "said"
        paused = self.gen.paused_during(t0, time.monotonic())
        if not ok and paused > HOST_PAUSE_SECS:
            # The sensors' own writer stood still: the host stalled under the box and the
            # test alike. Reported, not counted; `report` fails a fault that no run checked.
            self.results.append((name, None, recovered, what))
            self.host_paused.append(f"{name}: {what}; recovered: {fmt_s(recovered)}; {self.diagnosis(seen, before, t0)}")
            return
        self.results.append((name, ok, recovered, what))
        if not ok:
            self.failures.append(f"{name}: {what}; recovered: {fmt_s(recovered)}; {self.diagnosis(seen, before, t0)}")
        if recovered is None:
            # Give it time so that one failure does not cascade into the next fault.
            self.wait_aided(60)

    def diagnosis(self, seen, before, t0):
        """What the states during a fault say of an ATT FAIL: how old the box's estimate was
        (stale above 300 ms: no gyro data reached the filter), the counters that moved, the
        sources shown down, and the generator's longest pause."""
        failed = [s for s in seen if s[2]]
        ages = [s[7] for s in failed if s[7] is not None]
        moved = {k: self.counter(k) - v for k, v in before.items() if self.counter(k) != v}
        down = sorted({d for s in seen for d in s[5]})
        return (f"{len(failed)} of {len(seen)} states ATT FAIL"
                + (f" (estimate {min(ages):.0f}–{max(ages):.0f} ms old)" if ages else "")
                + f", modes {sorted({s[1] for s in seen})}, counters moved {moved}, down {down}, "
                f"generator's longest pause {self.gen.paused_during(t0, time.monotonic()) * 1e3:.0f} ms")

    def cycle(self):
        g = self.gen
        modes = lambda seen: {s[1] for s in seen}  # noqa: E731
        failed = lambda seen: any(s[2] for s in seen)  # noqa: E731
        down = lambda seen, port: any(any(d.endswith("/" + port) for d in s[5]) for s in seen)  # noqa: E731
        def warned_now(seen, text):
            """A warning with `text` that came during the fault (the list keeps the newest
            16, so one said in an earlier cycle does not count)."""
            old = sum(1 for w in self.warnings_before if text in w)
            return any(sum(1 for w in s[4] if text in w) > old
                       or (s[4] != self.warnings_before and s[4] and text in s[4][-1]) for s in seen)

        def pull(port):
            def start():
                with g.lock:
                    port.pull()

            def end():
                with g.lock:
                    port.plug()
                    g.half_line = True
            return start, end

        s, e = pull(g.gyro)
        self.fault("pull-gyro", 2.0, s, e,
                   lambda seen, d: True if failed(seen) and down(seen, "imu") else
                   f"ATT FAIL {failed(seen)}, imu shown down {down(seen, 'imu')}")
        s, e = pull(g.gps)
        self.fault("pull-gps", 3.0, s, e,
                   lambda seen, d: True if "coasting" in modes(seen) and down(seen, "gps") and not failed(seen)
                   else f"modes {modes(seen)}, gps shown down {down(seen, 'gps')}, ATT FAIL {failed(seen)}")

        def garbage():
            with g.lock:
                for port in (g.gyro, g.gps):
                    port.write(bytes(g.rng.randrange(256) for _ in range(2048)))
        self.fault("garbage", 1.0, garbage, lambda: None,
                   lambda seen, d: True if not failed(seen) else "ATT FAIL on garbage")

        def setting(name, value):
            return lambda: setattr(g, name, value)

        self.fault("gps-jump", 5.0, setting("gps_offset_deg", 10.0), setting("gps_offset_deg", 0.0),
                   lambda seen, d: True if d["gps_gated"] >= 3 and not failed(seen)
                   else f"gated {d['gps_gated']}, resets {d['resets']}, ATT FAIL {failed(seen)}")

        self.fault("saturation", 1.0, setting("stuck", True), setting("stuck", False),
                   lambda seen, d: True if failed(seen) and d["gyro_saturated"] > 0 and warned_now(seen, "range limit")
                   else f"ATT FAIL {failed(seen)}, saturated {d['gyro_saturated']}")

        self.fault("stalls", 5.0, setting("stalls", True), setting("stalls", False),
                   lambda seen, d: True if not failed(seen) and d["gyro_gaps"] == 0 and d["gyro_samples"] > 4500
                   else f"ATT FAIL {failed(seen)}, gaps {d['gyro_gaps']}, samples {d['gyro_samples']}")

        self.fault("gps-50hz", 5.0, setting("gps_hz", 50.0), setting("gps_hz", 2.0),
                   lambda seen, d: True if d["gps_too_frequent"] > 150 and not failed(seen)
                   and warned_now(seen, "faster than the filter fuses")
                   else f"too frequent {d['gps_too_frequent']}, ATT FAIL {failed(seen)}")
        self.fault("clock-back", 2.0, lambda: self.step_clock(-2.0), lambda: None,
                   lambda seen, d: True if warned_now(seen, "stepped back by 2.0 s") and not failed(seen)
                   else "no clock-step warning, or ATT FAIL")

        def suspend():
            os.kill(self.box.pid, signal.SIGSTOP)
            self.step_clock(30.0)
            time.sleep(3.0)
            os.kill(self.box.pid, signal.SIGCONT)
        self.fault("suspend", 0.0, suspend, lambda: None,
                   lambda seen, d: True if warned_now(seen, "stepped forward by 30.0 s") and failed(seen)
                   else f"forward-step warning {warned_now(seen, 'stepped forward by 30.0 s')}, "
                        f"ATT FAIL {failed(seen)}")

    def check_recording(self):
        from mcap.reader import make_reader

        events, box_events, modes = [], [], set()
        with open(self.recording, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages(
                    topics=["/sensor/event", "/box/event", "/ahrs/attitude"]):
                body = json.loads(message.data)
                if channel.topic == "/sensor/event":
                    events.append(body)
                elif channel.topic == "/box/event":
                    box_events.append(body)
                else:
                    modes.add(body["mode"])
        cycles = sum(1 for r in self.results if r[0] == "suspend")
        lost = sum(1 for e in events if e["event"] == "lost")
        steps = [e["step_s"] for e in box_events if e["event"] == "clock-step"]
        problems = []
        # Each cycle pulls two ports (a suspend may add none: the pty stays).
        if lost < 2 * cycles:
            problems.append(f"{lost} ports lost in the recording for {cycles} cycles")
        if sum(1 for s in steps if s < 0) < cycles or sum(1 for s in steps if s > 20) < cycles:
            problems.append(f"clock steps in the recording: {steps}")
        for text, what in [("range limit", "saturation"), ("faster than the filter fuses", "50 Hz GPS")]:
            if not any(text in e.get("text", "") for e in events):
                problems.append(f"no {what} warning in the recording")
        if not {"failed", "coasting", "aided"} <= modes:
            problems.append(f"modes in the recording: {sorted(modes)}")
        self.failures += problems
        return {"lost": lost, "clock_steps": len(steps), "modes": sorted(modes), "events": len(events)}

    def run(self):
        self.gen.start()
        self.start_box()
        first = self.wait_aided(180)
        if first is None:
            self.failures.append("never aided in the first 180 s")
            return None
        self.aligned_s = first
        # The minutes of faults, from the first `aided` on.
        t_start = time.monotonic()
        while time.monotonic() - t_start < self.args.minutes * 60:
            self.cycle()
        self.sampler.stop = True
        self.box.send_signal(signal.SIGINT)
        try:
            code = self.box.wait(60)
        except subprocess.TimeoutExpired:
            self.box.kill()
            code = "killed after 60 s"
        self.gen.stop = True
        if code != 0:
            self.failures.append(f"the box exited with {code}; see {self.work / 'box.log'}")
        return self.check_recording()

    def growth(self):
        """RSS and CPU of the first and last thirds after the first minute."""
        s = [x for x in self.sampler.samples if x[0] >= 60]
        if len(s) < 30:
            return None
        third = len(s) // 3
        head, tail = s[:third], s[-third:]
        return {
            "rss_mib": (statistics.median(x[1] for x in head), statistics.median(x[1] for x in tail),
                        max(x[1] for x in s)),
            "cpu_pct": (statistics.mean(x[2] for x in head), statistics.mean(x[2] for x in tail)),
        }


def chart(samples, path):
    """Memory and CPU against time, as a PNG (Pillow)."""
    from PIL import Image, ImageDraw

    w, h, pad = 1000, 560, 60
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    t_max = max(x[0] for x in samples) or 1
    panels = [("resident memory, MiB", 1, (0, 90, 200), (0, h // 2 - 10)),
              ("CPU, % of one core", 2, (200, 60, 0), (h // 2 + 10, h))]
    for title, k, color, (top, bottom) in panels:
        vals = [x[k] for x in samples]
        v_max = max(max(vals) * 1.2, 1e-9)
        y0, y1 = bottom - 30, top + 30
        d.rectangle([pad, y1, w - 20, y0], outline="black")
        d.text((pad, top + 8), f"{title} (0 to {v_max:.1f})", fill="black")
        pts = [(pad + (w - 20 - pad) * x[0] / t_max, y0 - (y0 - y1) * x[k] / v_max) for x in samples]
        d.line(pts, fill=color, width=1)
        for frac in (0, 0.5, 1):
            x = pad + (w - 20 - pad) * frac
            d.text((x - (40 if frac == 1 else 10), y0 + 4), f"{t_max * frac / 60:.0f} min", fill="black")
    img.save(path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--chart", type=Path, default=None)
    ap.add_argument("--bin", type=Path, default=Path(os.environ.get(
        "GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs")))
    args = ap.parse_args()
    import tempfile

    work = args.out or Path(tempfile.mkdtemp(prefix="glass-soak-"))
    work.mkdir(parents=True, exist_ok=True)
    soak = Soak(args, work)
    try:
        rec = soak.run()
    finally:
        if soak.box.poll() is None:
            soak.box.kill()
        soak.gen.stop = True
    growth = soak.growth()
    print(f"## Fault soak, {args.minutes:g} min ({time.strftime('%Y-%m-%d')})\n")
    print(f"First `aided` {getattr(soak, 'aligned_s', float('nan')):.1f} s after the start; "
          f"{soak.gen.gyro_sent} gyro lines and {soak.gen.gps_sent} GPS lines sent, "
          f"{soak.gen.gyro.dropped + soak.gen.gps.dropped} bytes dropped by full ptys.\n")
    print("| fault | runs | said what happened | back to aided, s (median / worst) | limit, s "
          "| host paused, not counted |")
    print("|---|---|---|---|---|---|")
    for name, limit in RECOVERY_SECS.items():
        every = [r for r in soak.results if r[0] == name]
        runs = [r for r in every if r[1] is not None]
        if not every:
            continue
        if not runs:
            soak.failures.append(f"{name}: the host paused in each of its {len(every)} runs; none was checked")
        rec_s = [r[2] for r in runs if r[2] is not None]
        worst = "never" if len(rec_s) < len(runs) else f"{max(rec_s):.2f}" if rec_s else "-"
        med = f"{statistics.median(rec_s):.2f}" if rec_s else "-"
        print(f"| {name} | {len(runs)} | {sum(1 for r in runs if r[3] == 'said')} | {med} / {worst} | {limit:g} "
              f"| {len(every) - len(runs)} |")
    for h in soak.host_paused:
        print(f"\nNot counted (the host paused): {h}")
    if rec:
        print(f"\nThe recording: {rec['events']} sensor events ({rec['lost']} ports lost), "
              f"{rec['clock_steps']} clock steps, modes {', '.join(rec['modes'])}.")
    if growth:
        r, c = growth["rss_mib"], growth["cpu_pct"]
        print(f"\nResident memory, median of the first and last thirds after the first minute: "
              f"{r[0]:.1f} and {r[1]:.1f} MiB (peak {r[2]:.1f}). CPU: {c[0]:.1f} and {c[1]:.1f} % of one core.")
        if r[1] > r[0] * 1.1 + 2.0:
            soak.failures.append(f"resident memory grew: {r[0]:.1f} → {r[1]:.1f} MiB")
        if c[1] > c[0] * 1.5 + 2.0:
            soak.failures.append(f"CPU grew: {c[0]:.1f} → {c[1]:.1f} %")
    if args.chart and soak.sampler.samples:
        chart(soak.sampler.samples, args.chart)
        (work / "samples.json").write_text(json.dumps(soak.sampler.samples))
    for f in soak.failures:
        print(f"\nFAILED: {f}")
    sys.exit(1 if soak.failures else 0)


if __name__ == "__main__":
    main()
