"""What benches/broad.py and benches/repoimu.py share: a real log made a recording with the
official Python `mcap` writer and our schemas, `fuse` and `eval` run on it, and the table
row they give."""

import json
import math
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
TOPICS = [("/imu/gyro", "Gyro"), ("/imu/accel", "Accel"), ("/gps/attitude", "GpsAttitude"),
          ("/truth/attitude", "Truth")]


def euler_deg(m):
    """Yaw (0–360), pitch and roll (−180–180], °, of a NED ← body rotation matrix."""
    yaw = math.degrees(math.atan2(m[1][0], m[0][0])) % 360.0
    pitch = math.degrees(-math.asin(max(-1.0, min(1.0, m[2][0]))))
    roll = math.degrees(math.atan2(m[2][1], m[2][2]))
    if yaw >= 360.0:
        yaw = 0.0
    if roll <= -180.0:
        roll = 180.0
    return yaw, pitch, roll


def start(f, library):
    """A ZSTD-compressed writer on `f` with the four topics' channels: (writer, ids)."""
    from mcap.writer import CompressionType, Writer

    schemas = ROOT / "crates" / "format" / "src" / "schemas"
    w = Writer(f, compression=CompressionType.ZSTD)
    w.start(profile="", library=library)
    ids = {}
    for topic, name in TOPICS:
        sid = w.register_schema(f"glass_ahrs.{name}", "jsonschema",
                                (schemas / f"{name}.json").read_bytes())
        ids[topic] = w.register_channel(topic, "json", sid)
    return w, ids


def run(*args):
    out = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{args}: {out.stderr}")
    return out


def fuse(raw, fused, *args):
    """`fuse RAW -o FUSED ARGS…`: the fixes fused, gated out and the resets, from its
    summary line."""
    summary = run("fuse", raw, "-o", fused, *args).stderr.strip().splitlines()[-1]
    gps = summary.split("GPS: ")[1]
    accepted = int(gps.split(" fused")[0])
    gated = int(gps.split(", ")[1].split(" gated")[0])
    resets = int(summary.split(" resets")[0].rsplit("; ", 1)[1])
    return accepted, gated, resets


HEADER = ("| trial | profile | fixes fused | resets | modes (share of samples) | "
          "rotation rms / max ° | inside 1σ (yaw/pitch/roll) |")
RULE = "|---|---|---|---|---|---|---|"


def figures(profile, raw, fused, *args):
    """`fuse` and `eval` on `raw` with `--profile profile` and `args`: the figures a row
    shows, as a dict."""
    accepted, gated, resets = fuse(raw, fused, "--profile", profile, *args)
    rep = json.loads(run("eval", fused, "--json").stdout)
    after = rep["after_first_fix"]
    return {"accepted": accepted, "gated": gated, "resets": resets, "modes": rep["modes"],
            "rms": after["rotation_rms_deg"], "max": after["rotation_max_deg"],
            "inside": rep.get("within_1sigma") or {}}


def meets(fig, rms_limit_deg):
    """Whether a run meets every target "today's gyros" sets a real log: at least 95 % of
    its fixes fused, no reset, `aided` reached, the truth inside the 1σ 55–80 % of the time
    on each axis and the rotation rms within `rms_limit_deg`."""
    fixes = fig["accepted"] + fig["gated"]
    inside = [fig["inside"].get(a) for a in ("yaw", "pitch", "roll")]
    return (fixes > 0 and fig["accepted"] >= 0.95 * fixes and fig["resets"] == 0
            and fig["modes"].get("aided", 0) > 0
            and all(v is not None and 0.55 <= v <= 0.80 for v in inside)
            and fig["rms"] <= rms_limit_deg)


def format_row(name, profile, fig):
    """The table's row (no newline) for `figures`' dict."""
    total = sum(fig["modes"].values()) or 1
    modes = ", ".join(f"{k} {100 * v / total:.0f} %" for k, v in
                      sorted(fig["modes"].items(), key=lambda kv: -kv[1]))
    inside = fig["inside"]
    inside_txt = " / ".join(f"{100 * inside.get(a, float('nan')):.1f}"
                            for a in ("yaw", "pitch", "roll")) if inside else "-"
    accepted = fig["accepted"]
    return (f"| {name} | {profile} | {accepted} of {accepted + fig['gated']} | "
            f"{fig['resets']} | {modes} | {fig['rms']:.2f} / {fig['max']:.2f} | "
            f"{inside_txt} % |")


def row(name, profile, raw, fused, *args):
    """`fuse` and `eval` on `raw` with `--profile profile` and `args`: the table's row (no
    newline)."""
    return format_row(name, profile, figures(profile, raw, fused, *args))


def log_batch(m):
    """Rotation vectors of rotation matrices (N, 3, 3), rad."""
    import numpy as np
    c = np.clip((np.trace(m, axis1=1, axis2=2) - 1) / 2, -1, 1)
    th = np.arccos(c)
    v = np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], 1) / 2
    k = np.where(th > 1e-12, th / np.where(th > 1e-12, np.sin(th), 1.0), 1.0)
    return v * k[:, None]


def fused_messages(fused):
    """A fused recording's truth, gyro and estimate: three dicts of the decoded messages by
    log time."""
    from mcap.reader import make_reader
    got = {"/truth/attitude": {}, "/imu/gyro": {}, "/ahrs/attitude": {}}
    with open(fused, "rb") as f:
        for _, c, m in make_reader(f).iter_messages(topics=list(got)):
            got[c.topic][m.log_time] = json.loads(m.data)
    return got["/truth/attitude"], got["/imu/gyro"], got["/ahrs/attitude"]


RESPONSE_BANDS_HZ = ((0.1, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 5.0), (5.0, 8.0), (8.0, 12.0),
                     (12.0, 20.0), (20.0, 40.0))


# The least squared coherence of a frequency bin that `rate_response`'s angle counts.
COHERENT = 0.8


def rate_response(gyro, truth, rate_hz, seg, usable=None):
    """The truth's body rate over the gyro's, per body axis (both (N, 3), rad/s, each
    sample the mean rate over the interval before it): their cross-spectrum over the
    gyro's own (Hann windows of `seg` samples, half overlapping; a window with a sample
    not `usable` is left out), so the truth's own noise does not bias it. Returns, per
    axis, [(gain, lag ms)] per `RESPONSE_BANDS_HZ` band below Nyquist, the lag the band's
    phase makes (the truth's behind the gyro's: negative where the gyro lags); the one lag that fits 1–12 Hz best (ms); and the rms angle, °, the gain
    alone (that lag taken out) puts between the two from 1 Hz up, where the two are
    coherent (`COHERENT`; elsewhere the gyro's own noise biases the gain low): the gain's
    error times the gyro's spectrum, integrated."""
    import numpy as np

    f = np.fft.rfftfreq(seg, 1.0 / rate_hz)
    win = np.hanning(seg)
    out = []
    for axis in range(3):
        sxy, sxx, syy, n = 0.0, 0.0, 0.0, 0
        for s0 in range(0, len(truth) - seg, seg // 2):
            if usable is not None and not usable[s0:s0 + seg].all():
                continue
            x = np.fft.rfft(gyro[s0:s0 + seg, axis] * win)
            y = np.fft.rfft(truth[s0:s0 + seg, axis] * win)
            sxy, sxx, n = sxy + np.conj(x) * y, sxx + np.abs(x) ** 2, n + 1
            syy = syy + np.abs(y) ** 2
        bands = []
        for low, high in RESPONSE_BANDS_HZ:
            sel = (f >= low) & (f < high)
            if high > rate_hz / 2 or not sel.any():
                continue
            h = sxy[sel].sum() / sxx[sel].sum()
            bands.append((abs(h), -np.angle(h) / (2 * math.pi * f[sel].mean()) * 1e3))
        # Per bin, smoothed over five bins; the lag that leaves the least phase 1–12 Hz.
        k = np.ones(5) / 5
        smooth = [np.convolve(a, k, "same") for a in (sxy, sxx, syy)]
        h = smooth[0] / smooth[1]
        coherent = np.abs(smooth[0]) ** 2 >= COHERENT * smooth[1] * smooth[2]
        fit = (f >= 1.0) & (f < 12.0)
        lags = np.arange(-10.0, 10.01, 0.1)
        lag = min(lags, key=lambda d: np.sum(
            sxx[fit] * np.abs(h[fit] * np.exp(-2j * math.pi * f[fit] * d * 1e-3) - np.abs(h[fit])) ** 2))
        h = h * np.exp(-2j * math.pi * f * lag * 1e-3)
        # Mean square of the gyro's rate per bin (Parseval over the windowed segments).
        power = sxx / n / (win ** 2).sum()
        power[1:-1] *= 2
        up = (f >= 1.0) & coherent
        angle = np.sqrt(np.sum(np.abs(h[up] - 1) ** 2 * power[up] / (2 * math.pi * f[up]) ** 2) / seg)
        out.append((bands, -lag, math.degrees(angle)))
    return out


def print_response(rows):
    """`--response`'s table: rows of (trial, rate_response's result)."""
    bands = max((len(axes[0][0]) for _, axes in rows), default=0)
    heads = " | ".join(f"{lo:g}–{hi:g} Hz" for lo, hi in RESPONSE_BANDS_HZ[:bands])
    print(f"| trial | body axis | truth over gyro, gain (the truth's lag, ms): {heads} | lag that fits 1–12 Hz | rms ° the gain alone makes, from 1 Hz where coherent |")
    print("|---|---|" + "---|" * bands + "---|---|")
    for trial, axes in rows:
        for name, (got, lag, angle) in zip("xyz", axes):
            cells = " | ".join(f"{g:.3f} ({d:+.1f})" for g, d in got)
            cells += " |" * (bands - len(got))
            print(f"| {trial} | {name} | {cells} | {lag:+.1f} ms | {angle:.3f} |")
