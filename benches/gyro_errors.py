#!/usr/bin/env python3
"""`python3 benches/gyro_errors.py`: what the filter's answers to a real MEMS gyro's errors
buy on the simulator. The aerobatic sequence and the 20-minute flight with a 100 Hz MEMS
gyro (seed 1): ideal (noise and bias only), `--scale-error-pct 1` (each axis' scale factor
off by a draw of 1σ 1 %), `--realistic` (scale factor, cross-axis, g-sensitivity,
range, vibration) and that gyro turned against the antennas (`--gyro-mounting-deg
2,-1,1.5`), each fused with `--profile mems` as it is (its motion noise, 1 %), with
`--motion-noise 0`, `--scale-states`, `--mounting-states`, `--misalignment-states` and those with
`--g-sensitivity-states`; each `--fuse-arg ARG`
is passed to every `fuse` too (`--fuse-arg=--adaptive-noise=false`: the profile without
its adaptive noise). Prints Markdown for docs/fusion.md. Needs a release build.

`--asymmetry`: instead, the table of the scale the rate-map states cannot learn: the
aerobatic sequence (the simulator's gyro rate, seeds 1 and 2) with `--scale-error-pct 1
--gyro-asymmetry-pct 2`, fused with the profile, the states and each with
`--motion-noise-own-axis 2`.
"""

import argparse
import json
import tempfile
from pathlib import Path

# The binary, `run` and `fuse` as the real-log benches have them.
from real_log import fuse, run


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fuse-arg", action="append", default=[], help="passed to every fuse")
    ap.add_argument("--asymmetry", action="store_true",
                    help="the asymmetric gyro's table (the residual of the rate-map states)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="glass-gyro-errors-"))
    if args.asymmetry:
        return asymmetry(work, args.fuse_arg)
    print("| scenario | gyro | filter | fixes fused | resets | aligned at, s | rms after the first fix ° (yaw / pitch / roll) | truth inside 1σ (yaw / pitch / roll) |")
    print("|---|---|---|---|---|---|---|---|")
    for scenario in ["aerobatic", "flight"]:
        for gyro, extra in [("ideal", []), ("scale 1 %", ["--scale-error-pct", "1"]),
                            ("realistic", ["--realistic"]),
                            ("realistic, turned 2 / −1 / 1.5°",
                             ["--realistic", "--gyro-mounting-deg", "2,-1,1.5"])]:
            rec = work / f"{scenario}-{len(extra)}.mcap"
            run("sim", "--scenario", scenario, "--gyro", "mems", "--gyro-hz", "100",
                "--seed", "1", *extra, "-o", rec)
            for name, opts in [("no motion noise", ["--motion-noise", "0"]),
                               ("`mems` (motion noise 1 %)", []),
                               ("+ `--scale-states`", ["--scale-states"]),
                               ("+ `--mounting-states`", ["--mounting-states"]),
                               ("+ `--misalignment-states`", ["--misalignment-states"]),
                               ("+ `--misalignment-states --g-sensitivity-states`",
                                ["--misalignment-states", "--g-sensitivity-states"])]:
                (accepted, gated, resets), rep = weighed(rec, work / "fused.mcap",
                                                         [*opts, *args.fuse_arg])
                rms = rep["after_first_fix"]["rms_deg"]
                inside = rep["within_1sigma"]
                aligned = rep["aligned_at_s"]
                axes = ("yaw", "pitch", "roll")
                print(f"| {scenario} | {gyro} | {name} | {accepted} of {accepted + gated} | {resets} | "
                      f"{'never' if aligned is None else f'{aligned:.0f}'} | "
                      f"{' / '.join(f'{rms[a]:.3f}' for a in axes)} | "
                      f"{' / '.join(f'{100 * inside[a]:.0f}' for a in axes)} % |")


def weighed(rec, fused, opts):
    """`fuse --profile mems` with `opts`, then `eval`: (fused, gated, resets) and the report."""
    counts = fuse(rec, fused, "--profile", "mems", *opts)
    return counts, json.loads(run("eval", fused, "--json").stdout)


def asymmetry(work, extra):
    axes = ("yaw", "pitch", "roll")
    recs = {}
    for seed in (1, 2):
        recs[seed] = work / f"asymmetric-{seed}.mcap"
        run("sim", "--scenario", "aerobatic", "--gyro", "mems", "--seed", str(seed),
            "--scale-error-pct", "1", "--gyro-asymmetry-pct", "2", "-o", recs[seed])
    print("| fuse | seed 1: fused, gated, resets | aided rms ° | inside 1σ | seed 2: fused, gated, resets |")
    print("|---|---|---|---|---|")
    for states in ([], ["--scale-states"], ["--misalignment-states"]):
        for residual in ([], ["--motion-noise-own-axis", "2"]):
            opts = [*states, *residual, *extra]
            (c1, rep), (c2, _) = (weighed(recs[s], work / "fused.mcap", opts) for s in (1, 2))
            rms, inside = rep["aided"]["rms_deg"], rep["within_1sigma"]
            name = " ".join(["--profile", "mems"] if not opts else opts)
            print(f"| `{name}` | {', '.join(map(str, c1))} | "
                  f"{' / '.join(f'{rms[a]:.3f}' for a in axes)} | "
                  f"{' / '.join(f'{100 * inside[a]:.0f}' for a in axes)} % | "
                  f"{', '.join(map(str, c2))} |", flush=True)


if __name__ == "__main__":
    main()
