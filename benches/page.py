#!/usr/bin/env python3
"""`python3 benches/page.py`: the cockpit page in headless Chromium (SwiftShader WebGL2,
1280x800 window) fed by `glass-ahrs replay recordings/demo.mcap --serve 127.0.0.1:0
--headless` on loopback, for 30 s. Prints Markdown for docs/display.md: the page's frame
CPU time (eframe's own figure per frame) and the latency from each state's estimate to the
frame that draws it (`window.glassAhrs`, see crates/web/src/page.rs), p50 and p99.

Needs what tests/run installs (chromium, chromium-driver, selenium) and a release build.
"""

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
SECS = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0


def pct(values, p):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(p / 100 * (len(values) - 1))))]


def main():
    os.environ["SE_OFFLINE"] = "true"
    os.environ["SE_AVOID_STATS"] = "true"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    box = subprocess.Popen(
        [str(BIN), "replay", str(ROOT / "recordings" / "demo.mcap"), "--serve", "127.0.0.1:0",
         "--headless", "--quit-after", str(SECS + 60)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    url = box.stdout.readline().strip()
    options = webdriver.ChromeOptions()
    for flag in ["--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--window-size=1280,800"]:
        options.add_argument(flag)
    options.binary_location = "/usr/bin/chromium"
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    try:
        driver.get(url)
        time.sleep(5)  # load, compile, first frames
        driver.execute_script("window.glassAhrs.latencyMs.length = 0; window.glassAhrs.frameMs.length = 0;")
        time.sleep(SECS)
        lat = [float(x) for x in driver.execute_script("return window.glassAhrs.latencyMs")]
        frame = [float(x) for x in driver.execute_script("return window.glassAhrs.frameMs")]
        size = driver.execute_script("return [innerWidth, innerHeight]")
    finally:
        driver.quit()
        box.kill()
    print(f"## The page in headless Chromium ({size[0]}x{size[1]} viewport, {SECS:.0f} s)\n")
    print("| figure | p50 | p99 | samples |")
    print("|---|---|---|---|")
    print(f"| frame CPU time, ms | {statistics.median(frame):.1f} | {pct(frame, 99):.1f} | {len(frame)} |")
    print(f"| estimate → frame latency, ms | {statistics.median(lat):.1f} | {pct(lat, 99):.1f} | {len(lat)} |")


if __name__ == "__main__":
    main()
