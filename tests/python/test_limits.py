"""Limits, stated and tested (docs/robustness.md): `fuse` handles a 25-hour recording (ten
times the 2.5-hour flight the benchmarks use) in the same memory as the 2.5-hour one;
`replay` handles it in under 64 MiB (its memory grows with the recording: not flat). Peak
resident memory is the kernel's high-water mark of each process."""

import os
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))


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


def test_ten_times_the_longest_flight_fuses_in_flat_memory_and_replays_in_bounded_memory(tmp_path):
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
    # fuse streams: flat. replay keeps its seek index and grows with the recording (about
    # 1 MiB per 2.5 hours here, docs/robustness.md): bounded, not flat.
    small, big = peaks[2.5][0], peaks[25][0]
    assert big < small + 8, f"fuse: {small:.1f} MiB for 2.5 h, {big:.1f} MiB for 25 h"
    small, big = peaks[2.5][1], peaks[25][1]
    assert big < 64, f"replay: {small:.1f} MiB for 2.5 h, {big:.1f} MiB for 25 h"
