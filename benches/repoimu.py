#!/usr/bin/env python3
"""`python3 benches/repoimu.py DIR [--trials GLOB] [--profile P ...] [--fuse-arg ARG ...]
[--seeds N] [--consistency] [--floor] [--response] [--trim-from-others]`: RepoIMU's T-stick trials
(Szczęsna et al., "Reference data set for accuracy evaluation of orientation estimation
algorithms for inertial motion capture systems", ICCVG 2016; an Xsens-class IMU at 100 Hz
waved by hand through every orientation, Vicon truth) through `fuse` and `eval`. DIR is a
checkout of github.com/agnieszkaszczesna/RepoIMU (its `TStick/` folder). The data states no
licence, so it is not shipped here: the script reads it where it lies. Prints Markdown for
docs/fusion.md's table of real logs.

Each trial becomes a recording (the official Python `mcap` writer, our schemas):
`/imu/gyro` and `/imu/accel` at 100 Hz; `/truth/attitude` from the Vicon quaternion every
sample; `/gps/attitude` at 2 Hz made from it plus the simulator's GPS noise (0.2 / 0.1 /
0.15° 1σ, seeded), as benches/broad.py does for BROAD. `--seeds N` fuses each trial N
times, each with its own draw of that noise (the first the trial's own seed), and counts
the runs that meet every target the issue "today's gyros" sets (real_log.meets, rms ≤
0.35°). Frames: the IMU reads +g on its z axis at rest (z up), so the body is the IMU
turned 180° about x (F = diag(1, −1, −1)); the Vicon frame is z up as well and is turned
the same way into a north-east-down one (its heading is arbitrary, which a GPS attitude
made from it shares). `--consistency` checks those frames, no filter: the gyro integrated
over 0.5 s from the truth against the truth there, with the quaternion as given and
conjugated. `--floor`, no filter either: from the truth at each fix's instant the gyro
integrated for 0.1–0.4 s against the truth then, per axis and band of the rate (yaw / pitch
/ roll rms, °, and the count): what the fixes, made from the same truth, cannot tell a
filter. `--response`, no filter: the truth's body rate (from consecutive Vicon samples)
against the gyro's, per body axis and band of frequency (real_log.rate_response): the
gain of the truth over the gyro, the lag its phase makes, and the rms angle the gain
alone puts between the two; then each trial fused once (`mems`, its own seed) and its roll
error set against `k·ω̇ₓ`, the angle that x's gain, fitted as 1 + a·f², makes (k = a/4π²). `--trim-from-others` calibrates the installation as a builder would: each trial
fused with `--mounting-states` prints the `[gyro] trim_deg` it learnt, and each trial is
then fused with the profile alone and an aircraft file (`fuse --aircraft`) holding the mean
trim its Test's other trials learnt (never its own).

Needs the Python `mcap` package (pip) and a release build.
"""

import argparse
import csv
import json
import math
import random
import sys
import tempfile
from pathlib import Path

from real_log import (HEADER, RESPONSE_BANDS_HZ, RULE, euler_deg, figures, format_row, fuse,
                      fused_messages, log_batch, meets, print_response, rate_response, row,
                      run, start)

GPS_SIGMA_DEG = (0.2, 0.1, 0.15)
RATE_HZ = 100.0
# The rotation rms target for RepoIMU, °.
RMS_TARGET_DEG = 0.35
# `--seeds`: the k-th seed of a trial is its own (from its name) plus k times this.
SEED_STRIDE = 1000


def read(path):
    """Time (s), the Vicon quaternion (w, x, y, z), accelerometer (m/s²) and gyro (rad/s)
    per row; rows with a field that is not a number are left out."""
    rows = []
    with open(path, newline="") as f:
        r = csv.reader(f, delimiter=";")
        next(r)
        next(r)
        for line in r:
            try:
                v = [float(x) for x in line[:11]]
            except ValueError:
                continue
            if len(v) == 11 and all(math.isfinite(x) for x in v):
                rows.append(v)
    return rows


def matrix(q, conjugate):
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    if conjugate:
        x, y, z = -x, -y, -z
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def ned_from_body(q, conjugate=False):
    """diag(1, −1, −1) · R(q) · diag(1, −1, −1): both z-up frames turned to z down."""
    m = matrix(q, conjugate)
    s = (1.0, -1.0, -1.0)
    return [[s[i] * m[i][j] * s[j] for j in range(3)] for i in range(3)]


def body_rate(g):
    return (g[0], -g[1], -g[2])


def convert(rows, out, seed):
    rng = random.Random(seed)
    with open(out, "wb") as f:
        w, ids = start(f, "glass-ahrs benches/repoimu.py")
        t0 = rows[0][0]
        next_gps = 0.5
        for seq, row in enumerate(rows, 1):
            t_s = row[0] - t0
            t = int(round(t_s * 1e9)) + 1_000_000_000
            p, q, r = (math.degrees(v) for v in body_rate(row[8:11]))
            w.add_message(ids["/imu/gyro"], t, json.dumps(
                {"p_dps": p, "q_dps": q, "r_dps": r}).encode(), t, seq)
            a = row[5:8]
            w.add_message(ids["/imu/accel"], t, json.dumps(
                {"x_mps2": a[0], "y_mps2": -a[1], "z_mps2": -a[2]}).encode(), t, seq)
            yaw, pitch, roll = euler_deg(ned_from_body(row[1:5]))
            w.add_message(ids["/truth/attitude"], t, json.dumps(
                {"yaw_deg": yaw, "pitch_deg": pitch, "roll_deg": roll}).encode(), t, seq)
            if t_s >= next_gps - 1e-6:
                next_gps += 0.5
                n = [rng.gauss(0.0, s) for s in GPS_SIGMA_DEG]
                body = {"yaw_deg": (yaw + n[0]) % 360.0,
                        "pitch_deg": max(-90.0, min(90.0, pitch + n[1])),
                        "roll_deg": ((roll + n[2] + 180.0) % 360.0) - 180.0, "valid": True}
                if body["roll_deg"] == -180.0:
                    body["roll_deg"] = 180.0
                w.add_message(ids["/gps/attitude"], t, json.dumps(body).encode(), t, seq)
        w.finish()
    return rows[-1][0] - t0


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def expm(v):
    th = math.sqrt(sum(x * x for x in v))
    if th < 1e-15:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    k = [x / th for x in v]
    kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]]
    kk = mul(kx, kx)
    s, c = math.sin(th), 1.0 - math.cos(th)
    return [[(1.0 if i == j else 0.0) + s * kx[i][j] + c * kk[i][j] for j in range(3)]
            for i in range(3)]


def angle_between(a, b):
    tr = sum(a[k][i] * b[k][i] for i in range(3) for k in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1.0) / 2.0))))


def consistency(rows, conjugate, span=50, step=25):
    """rms and worst, °, of the gyro integrated over `span` samples from the truth against
    the truth at the end, every `step` samples."""
    errs = []
    for s in range(0, len(rows) - span - 1, step):
        r = ned_from_body(rows[s][1:5], conjugate)
        for k in range(s + 1, s + span + 1):
            dt = rows[k][0] - rows[k - 1][0]
            r = mul(r, expm([x * dt for x in body_rate(rows[k][8:11])]))
        errs.append(angle_between(r, ned_from_body(rows[s + span][1:5], conjugate)))
    return math.sqrt(sum(e * e for e in errs) / len(errs)), max(errs)


RATE_EDGES_DPS = (0.0, 20.0, 50.0, 100.0)


def floor_by_rate(rows, every=50, span=40, step=10):
    """`--floor`: the gyro integrated from the truth every `every` samples (each fix's
    instant at 100 Hz), against the truth `step`, 2·`step`, … `span` samples later:
    {(band of the rate there, `RATE_EDGES_DPS` °/s; samples later): (count, yaw, pitch
    and roll rms °)}."""
    sums = {}
    for s in range(0, len(rows) - span - 1, every):
        r = ned_from_body(rows[s][1:5])
        for k in range(s + 1, s + span + 1):
            dt = rows[k][0] - rows[k - 1][0]
            r = mul(r, expm([x * dt for x in body_rate(rows[k][8:11])]))
            if (k - s) % step:
                continue
            got, want = euler_deg(r), euler_deg(ned_from_body(rows[k][1:5]))
            rate = math.degrees(math.sqrt(sum(x * x for x in rows[k][8:11])))
            band = sum(rate >= e for e in RATE_EDGES_DPS) - 1
            acc = sums.setdefault((band, k - s), [0, 0.0, 0.0, 0.0])
            acc[0] += 1
            for i in range(3):
                d = (got[i] - want[i] + 180.0) % 360.0 - 180.0
                acc[1 + i] += d * d
    return {key: (n, *(math.sqrt(v / n) for v in sq)) for key, (n, *sq) in sums.items()}


def response(rows):
    """`--response`: real_log.rate_response of the truth's body rate (from each pair of
    Vicon samples) against the gyro's."""
    import numpy as np

    t = np.array([r[0] for r in rows])
    m = np.array([ned_from_body(r[1:5]) for r in rows])
    gyro = np.array([body_rate(r[8:11]) for r in rows])[1:]
    turn = log_batch(np.einsum("kji,kjl->kil", m[:-1], m[1:]))  # R_kᵀ R_k+1
    return rate_response(gyro, turn / np.diff(t)[:, None], RATE_HZ, 256)


def shake_gain(bands):
    """`a` of the gain fitted as 1 + a·f² (least squares over the bands from 2 to 12 Hz, at
    each band's middle): rate_response's bands of one axis."""
    pairs = [((lo + hi) / 2, g) for (lo, hi), (g, _) in zip(RESPONSE_BANDS_HZ, bands)
             if lo >= 2.0 and hi <= 12.0]
    return sum((g - 1) * f * f for f, g in pairs) / sum(f ** 4 for f, _ in pairs)


def roll_against_shake(fused, k):
    """The fused run's roll error against `k·ω̇ₓ`, the angle a gain of 1 + a·f² on the
    truth's x rate (k = a/4π²) puts between the truth and the gyro, where the filter is not
    `aligning` and the truth's pitch within 60°: for every such sample and for those at
    ≥ 100 °/s about x, (roll error rms, k·ω̇ₓ rms, their correlation, the factor on k·ω̇ₓ
    that fits the error best, the error's rms less that fit), °; None for fewer than two
    such samples."""
    import numpy as np
    tru, gyr, est = fused_messages(fused)
    ts = [t for t in sorted(gyr) if t in tru and t in est]
    p = np.array([gyr[t]["p_dps"] for t in ts])
    wdot = np.gradient(p, np.array(ts) * 1e-9)
    err = np.array([(est[t]["roll_deg"] - tru[t]["roll_deg"] + 180.0) % 360.0 - 180.0 for t in ts])
    use = np.array([est[t]["mode"] != "aligning" and abs(tru[t]["pitch_deg"]) < 60.0 for t in ts])
    out = []
    for sel in (use, use & (np.abs(p) >= 100.0)):
        if sel.sum() < 2:
            out.append(None)
            continue
        e, x = err[sel], k * wdot[sel]
        b = float(np.dot(e, x) / np.dot(x, x))
        rms = lambda v: float(np.sqrt(np.mean(v ** 2)))
        out.append((rms(e), rms(x), float(np.corrcoef(e, x)[0, 1]), b, rms(e - b * x)))
    return out


def learnt_trim(raw, fused, profile, extra):
    """`fuse --mounting-states`' trim for the aircraft file, yaw / pitch / roll °."""
    said = run("fuse", raw, "-o", fused, "--profile", profile, "--mounting-states",
               *extra).stderr
    text = said.split("[gyro] trim_deg, yaw / pitch / roll: ")[1].split(")")[0]
    return [float(x) for x in text.split(" / ")]


def trimmed(files, work, profiles, extra):
    """`--trim-from-others`: a row per trial and profile, fused with the mean trim the
    other trials of its Test learnt."""
    raws, trims = {}, {}
    for path in files:
        raw = work / f"{path.stem}.mcap"
        seed = int("".join(c for c in path.stem if c.isdigit()))
        raws[path] = (raw, convert(read(path), raw, seed))
        for profile in profiles:
            trims[path, profile] = learnt_trim(raw, work / "learn.mcap", profile, extra)
    print("| trial | profile | trim from the other trials, ° (yaw / pitch / roll) | fixes fused | resets | modes (share of samples) | rotation rms / max ° | inside 1σ (yaw/pitch/roll) |")
    print("|---|---|---|---|---|---|---|---|")
    for path in files:
        test = path.stem.split("_Trial")[0]
        raw, secs = raws[path]
        for profile in profiles:
            others = [trims[p, profile] for p in files
                      if p != path and p.stem.split("_Trial")[0] == test]
            if not others:
                print(f"| {path.stem} | {profile} | no other trial of {test} given | | | | | |")
                continue
            trim = [sum(t[i] for t in others) / len(others) for i in range(3)]
            aircraft = work / "aircraft.toml"
            aircraft.write_text("[gyro]\ntrim_deg = [%.3f, %.3f, %.3f]\n" % tuple(trim))
            name = f"{path.stem.replace('TStick_', '')} ({secs:.0f} s)"
            line = row(name, profile, raw, work / "trimmed.mcap", "--aircraft", aircraft, *extra)
            cells = line.split(" | ")
            trim_txt = " / ".join(f"{t:.2f}" for t in trim)
            print(" | ".join(cells[:2] + [trim_txt] + cells[2:]), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", type=Path, help="a checkout of RepoIMU")
    ap.add_argument("--trials", default="TStick_Test*_Trial*.csv")
    ap.add_argument("--profile", action="append", help="gyro profile (default: mems)")
    ap.add_argument("--fuse-arg", action="append", default=[], help="one more argument for fuse")
    ap.add_argument("--consistency", action="store_true")
    ap.add_argument("--floor", action="store_true",
                    help="the gyro from the truth at each fix against the truth, by rate")
    ap.add_argument("--response", action="store_true",
                    help="the truth's body rate over the gyro's, per axis and frequency band")
    ap.add_argument("--seeds", type=int, default=1,
                    help="runs per trial, each with its own draw of the GPS noise")
    ap.add_argument("--trim-from-others", action="store_true",
                    help="the profile with the trim the Test's other trials learnt")
    args = ap.parse_args()
    files = sorted((args.dir / "TStick").glob(args.trials))
    if not files:
        raise SystemExit(f"{args.dir / 'TStick'}: no {args.trials}")
    if args.floor:
        print("| trial | rate at the end, °/s | after 0.1 s | 0.2 s | 0.3 s | 0.4 s |")
        print("|---|---|---|---|---|---|")
        for path in files:
            got = floor_by_rate(read(path))
            for band, low in enumerate(RATE_EDGES_DPS):
                high = RATE_EDGES_DPS[band + 1] if band + 1 < len(RATE_EDGES_DPS) else None
                label = f"{low:.0f}–{high:.0f}" if high else f"≥ {low:.0f}"
                cells = [" / ".join(f"{x:.2f}" for x in got[band, k][1:]) + f" ({got[band, k][0]})"
                         if (band, k) in got else "" for k in (10, 20, 30, 40)]
                print(f"| {path.stem} | {label} | " + " | ".join(cells) + " |")
        return
    if args.response:
        got = [(path.stem, response(read(path))) for path in files]
        print_response(got)
        print()
        print("| trial | x gain fitted as 1 + a·f², a (s²) | k = a/4π² (s²) | roll error rms ° | k·ω̇ₓ rms ° | correlation | fitted factor on k·ω̇ₓ | left rms ° | the same at ≥ 100 °/s: roll error / k·ω̇ₓ / left rms ° |")
        print("|---|---|---|---|---|---|---|---|---|")
        work = Path(tempfile.mkdtemp(prefix="glass-repoimu-"))
        for path, (_, axes) in zip(files, got):
            raw, fused = work / "raw.mcap", work / "fused.mcap"
            convert(read(path), raw, int("".join(c for c in path.stem if c.isdigit())))
            fuse(raw, fused, "--profile", "mems")
            a = shake_gain(axes[0][0])
            k = a / (4 * math.pi ** 2)
            every, fast = roll_against_shake(fused, k)
            at_fast = "—" if fast is None else f"{fast[0]:.3f} / {fast[1]:.3f} / {fast[4]:.3f}"
            print(f"| {path.stem} | {a:.5f} | {k:.2e} | {every[0]:.3f} | {every[1]:.3f} | "
                  f"{every[2]:.2f} | {every[3]:.2f} | {every[4]:.3f} | {at_fast} |")
        return
    if args.consistency:
        print("| trial | gyro over 0.5 s against the truth, rms / worst ° (quaternion as given) | (conjugated) |")
        print("|---|---|---|")
        for path in files:
            rows = read(path)
            a, b = consistency(rows, False), consistency(rows, True)
            print(f"| {path.stem} | {a[0]:.2f} / {a[1]:.2f} | {b[0]:.2f} / {b[1]:.2f} |")
        return
    if args.seeds < 1:
        raise SystemExit("--seeds: at least 1")
    work = Path(tempfile.mkdtemp(prefix="glass-repoimu-"))
    if args.trim_from_others:
        if args.seeds != 1:
            raise SystemExit("--seeds: not with --trim-from-others")
        return trimmed(files, work, args.profile or ["mems"], args.fuse_arg)
    print(HEADER)
    print(RULE)
    met = {}
    for path in files:
        rows = read(path)
        for k in range(args.seeds):
            raw = work / f"{path.stem}.mcap"
            # The GPS noise's seed from the trial's name, whatever else is run; the k-th
            # of `--seeds` that plus k strides.
            seed = int("".join(c for c in path.stem if c.isdigit())) + k * SEED_STRIDE
            secs = convert(rows, raw, seed)
            for profile in args.profile or ["mems"]:
                fused = work / f"{path.stem}-{profile}.mcap"
                name = f"{path.stem.replace('TStick_', '')} ({secs:.0f} s)"
                if args.seeds > 1:
                    name += f", GPS noise {k + 1}"
                fig = figures(profile, raw, fused, *args.fuse_arg)
                met.setdefault(profile, []).append(meets(fig, RMS_TARGET_DEG))
                print(format_row(name, profile, fig), flush=True)
    for profile, got in met.items():
        print(f"\n{profile}: every target met on {sum(got)} of {len(got)} runs "
              f"({len(files)} trials × {args.seeds} GPS noise seeds)")


if __name__ == "__main__":
    sys.exit(main())
