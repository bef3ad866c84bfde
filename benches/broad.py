#!/usr/bin/env python3
"""`python3 benches/broad.py [--outage] [--adaptive] [--fuse-arg ARG ...] [--consistency]
[--seeds N] [--reference-noise] [--response]`: the two BROAD trials in shared/data/broad (real MEMS
IMU, optical truth; Laidig et al., Data 6(7):72, 2021, CC BY 4.0) through `fuse` and `eval`,
with every gyro profile. Prints Markdown for docs/fusion.md's table of real logs.

Each trial becomes a recording (the official Python `mcap` writer, our schemas):
`/imu/gyro` and `/imu/accel` at the IMU's 285.7 Hz; `/truth/attitude` from the optical reference (rows where
the cameras lost the markers left out); `/gps/attitude` at 2 Hz made from that reference
plus the simulator's GPS noise (0.2 / 0.1 / 0.15° 1σ, seeded), as tests/real_data.rs does
for the Xsens log. `--adaptive` fuses with `--adaptive-noise`; each `--fuse-arg` is passed
to `fuse` too (`--fuse-arg=--scale-states`). Frames (shared/data/broad/README.md): the body turned 180° about x
(F = diag(1, −1, −1)), ENU to NED. `--outage` leaves the fixes out from 60 s to 90 s and
adds a column: how long after the fixes return the filter is `aided` again. `--seeds N`
fuses each trial with the `mems` profile alone, N times, each with its own draw of the GPS
noise (the first the tables' own), and counts the runs that meet every target the issue
"today's gyros" sets (real_log.meets, rms ≤ 0.3°). `--reference-noise` measures the
optical reference's own noise where the IMU lies still (its turn over 20–500 ms less the
gyro's), then fuses each draw (`--seeds`) with `mems` and gives the 1σ coverage at rest and
moving, as measured and as a filter exactly as sure as it says would see it against a
reference that noisy.
`--consistency` instead says how well the gyro and the optical truth agree with each other,
no filter: from each truth sample, the gyro integrated (shifted by the delay that fits
best) over a span, against the truth at its end, per span and rate. `--response`, no
filter either: the optical reference's body rate against the gyro's per axis and band of
frequency (real_log.rate_response: the gain, the lag, and the rms angle the gain alone
makes).

Needs h5py (pip) and a release build.
"""

import argparse
import json
import math
import random
import sys
import tempfile
from pathlib import Path

from real_log import (HEADER, RULE, ROOT, euler_deg, figures, format_row, fuse,
                      fused_messages, log_batch, meets, print_response, rate_response, start)

DATA = ROOT.parent / "shared" / "data" / "broad"
TRIALS = ["05_undisturbed_slow_rotation_with_breaks_B", "07_undisturbed_fast_rotation_B"]
GPS_SIGMA_DEG = (0.2, 0.1, 0.15)
# The rotation rms target for BROAD, °.
RMS_TARGET_DEG = 0.3


def convert(trial, out, outage, seed=1):
    import h5py

    rng = random.Random(seed)
    with h5py.File(DATA / f"{trial}.hdf5", "r") as h:
        gyr = h["imu_gyr"][:]
        acc = h["imu_acc"][:]
        quat = h["opt_quat"][:]
        rate = float(h.attrs["sampling_rate"])
    rot = rotations(quat)
    with open(out, "wb") as f:
        w, ids = start(f, "glass-ahrs benches/broad.py")
        next_gps = 0.5
        seq = 0
        for k in range(len(gyr)):
            t_s = k / rate
            t = int(round(t_s * 1e9)) + 1_000_000_000
            seq += 1
            p, q, r = (math.degrees(v) for v in (gyr[k][0], -gyr[k][1], -gyr[k][2]))
            w.add_message(ids["/imu/gyro"], t, json.dumps({"p_dps": p, "q_dps": q, "r_dps": r}).encode(), t, seq)
            if all(math.isfinite(v) for v in acc[k]):
                # The same turn of the axes as the gyro's: level at rest reads -9.81 on z.
                fx, fy, fz = acc[k][0], -acc[k][1], -acc[k][2]
                w.add_message(ids["/imu/accel"], t, json.dumps(
                    {"x_mps2": float(fx), "y_mps2": float(fy), "z_mps2": float(fz)}).encode(), t, seq)
            good = all(math.isfinite(v) for v in quat[k])
            if good and k % 3 == 0:
                yaw, pitch, roll = euler_deg(rot[k])
                w.add_message(ids["/truth/attitude"], t, json.dumps(
                    {"yaw_deg": yaw, "pitch_deg": pitch, "roll_deg": roll}).encode(), t, seq)
            if t_s >= next_gps:
                next_gps += 0.5
                in_outage = outage and 60.0 <= t_s < OUTAGE_END_S
                if good and not in_outage:
                    yaw, pitch, roll = euler_deg(rot[k])
                    n = [rng.gauss(0.0, s) for s in GPS_SIGMA_DEG]
                    pitch = max(-90.0, min(90.0, pitch + n[1]))
                    body = {"yaw_deg": (yaw + n[0]) % 360.0, "pitch_deg": pitch,
                            "roll_deg": ((roll + n[2] + 180.0) % 360.0) - 180.0, "valid": True}
                    if body["roll_deg"] == -180.0:
                        body["roll_deg"] = 180.0
                    w.add_message(ids["/gps/attitude"], t, json.dumps(body).encode(), t, seq)
        w.finish()
    return len(gyr) / rate


OUTAGE_END_S = 90.0


def aided_again_s(fused):
    """Seconds from the fixes' return after the outage to the first `aided` sample (None:
    never)."""
    from mcap.reader import make_reader
    with open(fused, "rb") as f:
        for _, _, m in make_reader(f).iter_messages(topics=["/ahrs/attitude"]):
            t_s = (m.log_time - 1_000_000_000) * 1e-9
            if t_s >= OUTAGE_END_S and json.loads(m.data)["mode"] == "aided":
                return t_s - OUTAGE_END_S
    return None


def rotations(quats):
    """NED ← FRD rotation matrices of BROAD's body-to-ENU quaternions (w, x, y, z), (N, 3, 3)
    (rows with a NaN stay NaN): NED from ENU is N = y, E = x, D = -z, and the body's
    F = diag(1, -1, -1) on the right."""
    import numpy as np
    w, x, y, z = (quats[:, i] for i in range(4))
    r = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
    ned = np.stack([r[:, 1], r[:, 0], -r[:, 2]], -2)
    return ned * np.array([1.0, -1.0, -1.0])


def expm_batch(v):
    """Rodrigues: the rotation matrices of rotation vectors (N, 3)."""
    import numpy as np
    th = np.linalg.norm(v, axis=1)
    k = v / np.where(th > 1e-15, th, 1.0)[:, None]
    kx = np.zeros((len(v), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx = kx - kx.transpose(0, 2, 1)
    s, c = np.sin(th)[:, None, None], (1 - np.cos(th))[:, None, None]
    return np.eye(3) + s * kx + c * (kx @ kx)


def discrepancy(gyr, rot, rate, shift_s, span, starts):
    """From each start index: the truth turned by the gyro (its rate at t + shift_s, each
    sample's rate over the interval before it) for `span` samples, against the truth
    there: the angle, °, and the mean rate over the span, °/s."""
    import numpy as np
    t = np.arange(len(gyr)) / rate
    g = np.stack([np.interp(t + shift_s, t, gyr[:, a]) for a in range(3)], 1)
    r = rot[starts]
    for k in range(1, span + 1):
        r = r @ expm_batch(g[starts + k] / rate)
    e = np.einsum("nji,njk->nik", rot[starts + span], r)
    angle = np.degrees(np.arccos(np.clip((np.trace(e, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    speed = np.degrees(np.mean([np.linalg.norm(g[starts + k], axis=1) for k in range(span + 1)], 0))
    return angle, speed


def gyro_and_reference(trial):
    """A trial's gyro in the body's axes (rad/s, (N, 3)), its optical reference as NED ←
    body rotation matrices ((N, 3, 3), NaN where the cameras lost the markers) and the
    sampling rate, Hz."""
    import h5py
    import numpy as np
    with h5py.File(DATA / f"{trial}.hdf5", "r") as h:
        g = h["imu_gyr"][:]
        quat = h["opt_quat"][:]
        rate = float(h.attrs["sampling_rate"])
    return np.stack([g[:, 0], -g[:, 1], -g[:, 2]], 1), rotations(quat), rate


def consistency():
    import numpy as np
    print("| trial | gyro shift that fits best | span | gyro against the truth, rms ° (all / above 300 °/s / below 50 °/s) |")
    print("|---|---|---|---|")
    for trial in TRIALS:
        gyr, rot, rate = gyro_and_reference(trial)
        good = np.isfinite(rot).all(axis=(1, 2))
        # From 12 s on (after the filter's start), every 7th sample.
        def starts(span):
            s = np.arange(int(12 * rate), len(gyr) - span - 1, 7)
            return s[good[s] & good[s + span]]
        spans = [3, 15, 30, 60, 143]
        scan = [round(0.1 * k, 1) for k in range(0, 51)]
        fit = {d: np.sqrt(np.mean(discrepancy(gyr, rot, rate, d * 1e-3, 15, starts(15))[0] ** 2))
               for d in scan}
        best = min(fit, key=fit.get)
        for span in spans:
            angle, speed = discrepancy(gyr, rot, rate, best * 1e-3, span, starts(span))
            rms = lambda m: np.sqrt(np.mean(angle[m] ** 2)) if m.any() else float("nan")
            print(f"| {trial[:2]} | {best:.1f} ms | {1000 * span / rate:.0f} ms | "
                  f"{rms(speed >= 0):.3f} / {rms(speed > 300):.3f} / {rms(speed < 50):.3f} |")


def response(trial):
    """`--response`: real_log.rate_response of the optical reference's body rate (from each
    pair of samples; windows across a lost marker left out) against the gyro's."""
    import numpy as np
    gyr, rot, rate = gyro_and_reference(trial)
    good = np.isfinite(rot).all(axis=(1, 2))
    turn = np.einsum("kji,kjl->kil", rot[:-1], rot[1:])
    usable = good[:-1] & good[1:]
    return rate_response(gyr[1:], log_batch(np.nan_to_num(turn)) * rate, rate, 512, usable)


REST_DPS = 1.0
REFERENCE_SPANS_S = (0.02, 0.1, 0.5)


def reference_noise(trial):
    """The optical reference's own noise where the IMU lies still (the gyro below REST_DPS
    over the whole span, its median there taken as the bias): per span of
    REFERENCE_SPANS_S, the reference's turn over it less the gyro's, per body axis x / y / z,
    rms / √2 (°): the noise of one reference sample if it is white at that span."""
    import numpy as np
    gyr, rot, rate = gyro_and_reference(trial)
    good = np.isfinite(rot).all(axis=(1, 2)) & np.isfinite(gyr).all(axis=1)
    speed = np.degrees(np.linalg.norm(np.where(good[:, None], gyr, np.inf), axis=1))
    bias = np.median(gyr[speed < REST_DPS], axis=0)
    turned = np.concatenate([np.zeros((1, 3)), np.cumsum((gyr - bias) / rate, axis=0)])
    got = {}
    for span_s in REFERENCE_SPANS_S:
        n = int(round(span_s * rate))
        # The largest speed over each span [i, i + n], by a running maximum of n + 1.
        most = speed[: len(speed) - n].copy()
        for k in range(1, n + 1):
            most = np.maximum(most, speed[k: len(speed) - n + k])
        starts = np.nonzero(most < REST_DPS)[0]
        rel = np.einsum("nji,njk->nik", rot[starts], rot[starts + n])
        d = log_batch(rel) - (turned[starts + n + 1] - turned[starts + 1])
        got[span_s] = (len(starts), np.degrees(np.sqrt(np.mean(d ** 2, axis=0) / 2)))
    return got


def coverage_against(fused, noise_xyz_deg):
    """Inside 1σ (yaw / pitch / roll, %) where the truth's pitch is within 30°, at rest and
    moving (the bias-corrected gyro below or above REST_DPS): as measured, and as a filter
    exactly as sure as it says would see it against a reference with `noise_xyz_deg` (per
    body axis, turned into the Euler angles' at each sample's attitude)."""
    import numpy as np
    tru, gyr, est = fused_messages(fused)
    ts = [t for t in sorted(est) if t in tru and t in gyr and est[t]["mode"] != "aligning"]
    wrap = lambda a: (a + 180.0) % 360.0 - 180.0
    err = np.array([[wrap(est[t]["yaw_deg"] - tru[t]["yaw_deg"]),
                     est[t]["pitch_deg"] - tru[t]["pitch_deg"],
                     wrap(est[t]["roll_deg"] - tru[t]["roll_deg"])] for t in ts])
    sig = np.array([est[t]["sigma_deg"] for t in ts])
    w = np.array([[gyr[t][k] - est[t][b] for k, b in
                   (("p_dps", "bias_p_dps"), ("q_dps", "bias_q_dps"), ("r_dps", "bias_r_dps"))]
                  for t in ts])
    th = np.radians([tru[t]["pitch_deg"] for t in ts])
    ph = np.radians([tru[t]["roll_deg"] for t in ts])
    # Euler errors from body-axis ones: the rows of the Euler-rate map, squared.
    sx, sy, sz = (np.asarray(noise_xyz_deg) ** 2)
    ref_var = np.stack([
        (np.sin(ph) ** 2 * sy + np.cos(ph) ** 2 * sz) / np.cos(th) ** 2,
        np.cos(ph) ** 2 * sy + np.sin(ph) ** 2 * sz,
        sx + np.tan(th) ** 2 * (np.sin(ph) ** 2 * sy + np.cos(ph) ** 2 * sz)], 1)
    erf = np.vectorize(math.erf)
    level = np.abs(np.degrees(th)) < 30.0
    rest = np.linalg.norm(w, axis=1) < REST_DPS
    rows = {}
    for name, m in (("at rest", level & rest), ("moving", level & ~rest)):
        inside = 100 * (np.abs(err[m]) <= sig[m]).mean(0)
        expect = 100 * erf(sig[m] / np.sqrt(2 * (sig[m] ** 2 + ref_var[m]))).mean(0)
        rows[name] = (int(m.sum()), inside, expect, np.sqrt((sig[m] ** 2).mean(0)),
                      np.sqrt((err[m] ** 2).mean(0)))
    return rows


def reference(seeds, extra):
    """`--reference-noise`: the optical reference's noise at rest, then each draw's 1σ
    coverage at rest and moving against what an exactly honest filter would show."""
    work = Path(tempfile.mkdtemp(prefix="glass-broad-"))
    print("| trial | span | spans at rest | reference less gyro, rms / √2, ° (body x / y / z) |")
    print("|---|---|---|---|")
    noise = {}
    for trial in TRIALS:
        got = reference_noise(trial)
        # The shortest span's: the least of the gyro's own error in it.
        noise[trial] = got[REFERENCE_SPANS_S[0]][1]
        for span_s, (n, v) in got.items():
            print(f"| {trial[:2]} | {1000 * span_s:.0f} ms | {n} | "
                  + " / ".join(f"{x:.3f}" for x in v) + " |")
    print()
    print("| trial | draw | where | samples | inside 1σ, % (yaw / pitch / roll) | an exactly honest filter, % | 1σ rms ° | error rms ° |")
    print("|---|---|---|---|---|---|---|---|")
    fmt = lambda v, d: " / ".join(f"{x:.{d}f}" for x in v)
    for trial in TRIALS:
        for k in range(seeds):
            raw, fused = work / f"{trial}.mcap", work / f"{trial}-mems.mcap"
            convert(trial, raw, False, seed=k + 1)
            fuse(raw, fused, "--profile", "mems", *extra)
            for name, (n, inside, expect, sig, err) in coverage_against(fused, noise[trial]).items():
                print(f"| {trial[:2]} | {k + 1} | {name} | {n} | {fmt(inside, 1)} | "
                      f"{fmt(expect, 1)} | {fmt(sig, 3)} | {fmt(err, 3)} |", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--outage", action="store_true")
    ap.add_argument("--adaptive", action="store_true", help="fuse with --adaptive-noise")
    ap.add_argument("--fuse-arg", action="append", default=[], help="one more argument for fuse")
    ap.add_argument("--consistency", action="store_true",
                    help="the gyro against the truth, no filter (see the module's text)")
    ap.add_argument("--seeds", type=int, default=1,
                    help="the mems profile alone, this many draws of the GPS noise each")
    ap.add_argument("--response", action="store_true",
                    help="the optical reference's body rate over the gyro's, per axis and "
                         "frequency band (see the module's text)")
    ap.add_argument("--reference-noise", action="store_true",
                    help="the optical reference's own noise at rest, and what it does to the "
                         "1σ coverage (see the module's text)")
    args = ap.parse_args()
    if args.response:
        return print_response([(trial[:2], response(trial)) for trial in TRIALS])
    if args.reference_noise:
        return reference(args.seeds, args.fuse_arg)
    if args.consistency:
        consistency()
        return
    if args.seeds < 1:
        raise SystemExit("--seeds: at least 1")
    work = Path(tempfile.mkdtemp(prefix="glass-broad-"))
    again = " aided again after the outage |" if args.outage else ""
    print(HEADER + again)
    print(RULE + ("---|" if args.outage else ""))
    met = {}
    for trial in TRIALS:
        for k in range(args.seeds):
            raw = work / f"{trial}.mcap"
            # Seed 1 is the tables' draw of the GPS noise; `--seeds` adds 2, 3, …
            secs = convert(trial, raw, args.outage, seed=k + 1)
            for profile in ["horizon", "fog", "mems"] if args.seeds == 1 else ["mems"]:
                fused = work / f"{trial}-{profile}.mcap"
                extra = (["--adaptive-noise"] if args.adaptive else []) + args.fuse_arg
                fig = figures(profile, raw, fused, *extra)
                name = f"{trial[:2]} ({secs:.0f} s)"
                if args.seeds > 1:
                    name += f", GPS noise {k + 1}"
                    met.setdefault(trial[:2], []).append(meets(fig, RMS_TARGET_DEG))
                print(format_row(name, profile, fig), end="")
                if args.outage:
                    s = aided_again_s(fused)
                    print(" never |" if s is None else f" {s:.1f} s |", end="")
                print()
    if not args.outage:
        for trial, got in met.items():
            print(f"\n{trial}, mems: every target met on {sum(got)} of {len(got)} GPS noise seeds")


if __name__ == "__main__":
    sys.exit(main())
