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
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="glass-gyro-errors-"))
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
                fused = work / "fused.mcap"
                accepted, gated, resets = fuse(rec, fused, "--profile", "mems", *opts, *args.fuse_arg)
                rep = json.loads(run("eval", fused, "--json").stdout)
                rms = rep["after_first_fix"]["rms_deg"]
                inside = rep["within_1sigma"]
                aligned = rep["aligned_at_s"]
                axes = ("yaw", "pitch", "roll")
                print(f"| {scenario} | {gyro} | {name} | {accepted} of {accepted + gated} | {resets} | "
                      f"{'never' if aligned is None else f'{aligned:.0f}'} | "
                      f"{' / '.join(f'{rms[a]:.3f}' for a in axes)} | "
                      f"{' / '.join(f'{100 * inside[a]:.0f}' for a in axes)} % |")


if __name__ == "__main__":
    main()
