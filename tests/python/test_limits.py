"""Limits, stated and tested (docs/robustness.md): `fuse` and `replay` handle a 25-hour
recording (ten times the 2.5-hour flight the benchmarks use) in the memory of the 2.5-hour
one (peak resident memory: the kernel's high-water mark of each process); `live` reads 64
ports at once to the last byte and refuses a 65th; a 32 kHz gyro is fused and recorded
sample for sample."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def hwm_mib(pid):
    """The process's peak resident memory so far (VmHWM), MiB; None once it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


def peak_rss_mib(args, secs=None):
    """Runs the binary with `args` (for `secs`, then SIGTERM, if given); its exit status and
    its peak resident memory, MiB: the kernel's high-water mark (VmHWM) read every 10 ms
    while it runs (a rusage figure would count the test's own Python from before the exec)."""
    child = subprocess.Popen([str(BIN), *map(str, args)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    peak = 0.0
    started = time.monotonic()
    while child.poll() is None:
        peak = max(peak, hwm_mib(child.pid) or 0.0)
        if secs is not None and time.monotonic() - started >= secs:
            child.terminate()
            break
        time.sleep(0.01)
    err = child.communicate()[1].decode(errors="replace")
    return child.returncode, peak, err


def test_ten_times_the_longest_flight_fuses_and_replays_in_flat_memory(tmp_path):
    peaks = {}
    for hours in (2.5, 25):
        rec = tmp_path / f"flight-{hours}h.mcap"
        code, _, err = peak_rss_mib(["sim", "--scenario", "outage", "--seed", "3",
                                     "--duration", int(hours * 3600), "-o", rec])
        assert code == 0, err
        code, fuse_mib, err = peak_rss_mib(["fuse", rec, "-o", tmp_path / f"fused-{hours}h.mcap"])
        assert code == 0, err
        # Replay: opening fuses it once for the seek checkpoints, then plays (served, no
        # window) until stopped.
        code, replay_mib, err = peak_rss_mib(
            ["replay", rec, "--serve", "127.0.0.1:0", "--headless", "--start", int(hours * 3600 - 60)],
            secs=4)
        assert code in (0, -15, 143), err
        peaks[hours] = (fuse_mib, replay_mib)
        (tmp_path / f"fused-{hours}h.mcap").unlink()
        rec.unlink()
    print(f"peak RSS, MiB: fuse {peaks[2.5][0]:.1f} → {peaks[25][0]:.1f}, "
          f"replay {peaks[2.5][1]:.1f} → {peaks[25][1]:.1f} (2.5 h → 25 h)")
    # Both flat, by the bound `fuse` has been held to: ten times the flight costs under
    # 8 MiB more (replay keeps at most 64 seek checkpoints, and the reader reuses its
    # buffers; docs/robustness.md). Measured: fuse +0.3 to +4.0 MiB (its compressor's queue
    # is deeper on a loaded machine), replay +2.4 to +2.8 MiB; replay grew 9.8 MiB before.
    for k, what in ((0, "fuse"), (1, "replay")):
        small, big = peaks[2.5][k], peaks[25][k]
        assert big < small + 8, f"{what}: {small:.1f} MiB for 2.5 h, {big:.1f} MiB for 25 h"


def record_live(tmp_path, n_ports, secs, write):
    """`live --headless --record` over `n_ports` real ptys (soak.Port, each written with
    `Port.write_waiting`); `write(t)` gives what is due at `t` s, per port. Returns the
    ports, every byte each was sent, the recording and the seconds the writer waited for room
    in a full pty (the box behind its sensors, or the writer's own burst after the host
    paused it)."""
    from soak import Port

    links = [str(tmp_path / f"p{k:02d}") for k in range(n_ports)]
    ports = [Port(link) for link in links]
    rec = tmp_path / "limit.mcap"
    args = [str(BIN), "live", "--headless", "--record", str(rec)]
    for link in links:
        args += ["--port", link]
    box = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(1.5)  # every port opened
    sent = [bytearray() for _ in ports]
    waited = 0.0
    t0 = time.monotonic()
    while (t := time.monotonic() - t0) < secs:
        for k, data in write(t).items():
            waited += ports[k].write_waiting(data)
            sent[k] += data
        time.sleep(0.0005)
    time.sleep(1.0)  # read to the end
    box.send_signal(signal.SIGINT)
    assert box.wait(30) == 0, box.stderr.read().decode(errors="replace")
    for p in ports:
        p.pull()
    return ports, sent, rec, waited


def gyro_lines(hz):
    """A writer of `hz` `$GYRO` lines a second (the sensor's own µs clock), and its count."""
    from soak import checksum_line

    n = [0]

    def due(t):
        chunk = bytearray()
        while n[0] < int(t * hz):
            n[0] += 1
            chunk += checksum_line("GYRO,%d,0.0100,-0.0200,0.0300" % (1_000_000 + n[0] * 1_000_000 // hz))
        return bytes(chunk)
    return due, n


def test_the_most_ports_at_once_are_each_read_to_the_last_byte(tmp_path):
    """64 ports (the most `live` takes): one gyro at 1 kHz and 63 GPS attitude sources at
    10 Hz. Every byte each was sent is in its `/raw/` topic, in order; one more port is
    refused with a sentence."""
    import base64
    import json

    from mcap.reader import make_reader
    from pynmea2.types.proprietary import ash

    gyro, n_gyro = gyro_lines(1000)
    fixes = [0]

    def write(t):
        out = {0: gyro(t)}
        if fixes[0] < int(t * 10):
            fixes[0] += 1
            for k in range(1, 64):
                out[k] = (str(ash.ASHRATT("ASH", ["R", "085335.000", "%.2f" % (k * 5.0), "T", "+00.00",
                                                  "+00.00", "+00.00", "0.100", "0.100", "0.100", "1", "1"]))
                          + "\r\n").encode()
        return out
    ports, sent, rec, _ = record_live(tmp_path, 64, 4.0, write)
    got = {}
    gyro_msgs = 0
    with open(rec, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic.startswith("/raw/"):
                got.setdefault(channel.topic, bytearray()).extend(
                    base64.b64decode(json.loads(message.data)["data_base64"]))
            elif channel.topic == "/imu/gyro":
                gyro_msgs += 1
    assert sum(p.dropped for p in ports) == 0
    whole = [k for k in range(64) if bytes(got.get(f"/raw/p{k:02d}", b"")) == bytes(sent[k])]
    assert len(whole) == 64, f"ports with every byte recorded: {len(whole)} of 64"
    assert gyro_msgs == n_gyro[0] and fixes[0] >= 35, (gyro_msgs, n_gyro[0], fixes[0])
    refused = subprocess.run([str(BIN), "live", "--headless",
                              *[a for k in range(65) for a in ("--port", f"/dev/null{k}")]],
                             capture_output=True, text=True, timeout=30)
    assert refused.returncode != 0 and "at most 64 ports at once (65 --port given)" in refused.stderr, \
        refused.stderr


def test_the_fastest_gyro_is_fused_and_recorded_sample_for_sample(tmp_path):
    """32 kHz of `$GYRO` lines (the fastest output data rate of today's MEMS gyros, the
    ICM-42688-P's; 1.4 MB/s) on one pty for 4 s: every sample fused and recorded, no byte
    dropped (the writer waits for room, as a UART with flow control does: see
    `soak.Port.write_waiting`). A 921 600-baud UART carries about 2 kHz of these lines:
    there, the port is the limit."""
    from mcap.reader import make_reader

    gyro, n = gyro_lines(32_000)
    ports, _, rec, waited = record_live(tmp_path, 1, 4.0, lambda t: {0: gyro(t)})
    with open(rec, "rb") as f:
        got = sum(1 for _ in make_reader(f).iter_messages(topics=["/imu/gyro"]))
    # Not asserted: a timing, which a loaded host moves (on this 2-core machine, alone:
    # 0.000 s; beside three busy loops: 0.001-0.005 s; docs/robustness.md).
    print(f"32 kHz for 4 s: the writer waited {waited:.3f} s for room in the pty")
    assert ports[0].dropped == 0
    assert n[0] > 100_000 and got == n[0], f"{got} of {n[0]} samples recorded"
