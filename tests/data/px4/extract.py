#!/usr/bin/env python3
"""Makes `sample.txt.gz` from PX4's sample flight log (`test/sample.ulg` of
github.com/PX4/pyulog, BSD-3-Clause; see README.md): the gyro of `sensor_combined` and the
on-board estimator's `vehicle_attitude`, as text.

    python3 extract.py sample.ulg    # needs pyulog (pip)

Lines, in time order (µs since the autopilot's boot; PX4's axes are ours: body
forward-right-down, earth north-east-down):
  `G t_us p q r`     the gyro, rad/s, every sample;
  `A t_us w x y z`   the estimator's body-to-NED quaternion, every second message (~47 Hz).
"""
import gzip
import sys

from pyulog import ULog


def main():
    log = ULog(sys.argv[1], ["sensor_combined", "vehicle_attitude"])
    gyro = log.get_dataset("sensor_combined").data
    att = log.get_dataset("vehicle_attitude").data
    rows = []
    for k in range(len(gyro["timestamp"])):
        rows.append((int(gyro["timestamp"][k]), "G", [gyro[f"gyro_rad[{i}]"][k] for i in range(3)]))
    for k in range(0, len(att["timestamp"]), 2):
        rows.append((int(att["timestamp"][k]), "A", [att[f"q[{i}]"][k] for i in range(4)]))
    rows.sort(key=lambda r: (r[0], r[1] != "G"))
    text = "".join(f"{tag} {t} " + " ".join(f"{v:.7g}" for v in vals) + "\n" for t, tag, vals in rows)
    # mtime 0: the same log makes the same bytes.
    with open("sample.txt.gz", "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=9, mtime=0) as f:
        f.write(text.encode())


if __name__ == "__main__":
    main()
