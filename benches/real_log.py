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
