"""The fault soak of the live box, 3 minutes of faults (tests/python/soak.py has the
schedule, the checks and the 2-hour version)."""

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def test_the_box_recovers_from_every_fault_and_does_not_grow(tmp_path):
    run = subprocess.run([sys.executable, str(HERE / "soak.py"), "--minutes", "3", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=900)
    print(run.stdout)
    assert run.returncode == 0, run.stdout + run.stderr + (tmp_path / "box.log").read_text()
