"""The cockpit page in a real browser: headless Chromium (SwiftShader's WebGL2) loads it from
`glass-ahrs replay recordings/demo.mcap --serve 127.0.0.1:0 --headless` on loopback.

- what the frame means: sky above, ground below, a right bank raises the right side of the
  horizon;
- the page equals the headless frame of the same paused moment (`glass-ahrs render`),
  within a stated tolerance;
- the box killed: ATT FAIL on the page within 300 ms of its last state (plus one frame);
  the box restarted on the same port: the page reconnects and draws again by itself.
"""

import io
import os
import socket
import subprocess
import time
from pathlib import Path

import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("GLASS_AHRS_BIN", ROOT / "target" / "release" / "glass-ahrs"))
DEMO = ROOT / "recordings" / "demo.mcap"
# The flags that give headless Chromium WebGL2 without a GPU (docs/display.md).
CHROMIUM_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--window-size=1280,800",
]
# A paused moment of the demo flight: a standard-rate right turn with the GPS off.
AT_S = 540
# The page's own corners (the headless frame has neither): the link indicator at the
# bottom right, the night button at the bottom left.
INDICATOR = (150, 36)
BUTTON = (90, 64)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_box(addr, *extra):
    box = subprocess.Popen(
        [str(BIN), "replay", str(DEMO), "--serve", addr, "--headless", "--quit-after", "180", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    url = box.stdout.readline().strip()
    assert url.startswith("http://127.0.0.1:"), url
    return box, url


def stop_box(box):
    box.kill()
    box.wait(timeout=10)


@pytest.fixture(scope="module")
def browser():
    os.environ["SE_OFFLINE"] = "true"
    os.environ["SE_AVOID_STATS"] = "true"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.binary_location = "/usr/bin/chromium"
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    yield driver
    driver.quit()


def shot(driver):
    return Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")


def is_sky(p):
    return p[2] > 150 and p[2] > p[0] + 60


def is_ground(p):
    return p[0] > 90 and p[0] > p[2] + 40 and p[1] > 40


def is_red(p):
    return p[0] > 180 and p[1] < 80 and p[2] < 80


def counts(img):
    w, h = img.size
    px = img.load()
    sky = ground = red = 0
    for y in range(h // 8, h, 6):
        for x in range(0, w, 6):
            p = px[x, y]
            sky += is_sky(p)
            ground += is_ground(p)
            red += is_red(p)
    return sky, ground, red


def drawn(img):
    sky, ground, _ = counts(img)
    return sky > 200 and ground > 200


def failed(img):
    sky, ground, red = counts(img)
    return sky == 0 and ground == 0 and red > 20


def wait_for(driver, test, secs):
    until = time.monotonic() + secs
    img = shot(driver)
    while not test(img) and time.monotonic() < until:
        time.sleep(0.2)
        img = shot(driver)
    return img


def horizon_row(img, x):
    """The first row below the tape, going down at column x, that is not sky."""
    w, h = img.size
    px = img.load()
    for y in range(h // 8, h):
        if not is_sky(px[x, y]):
            return y
    return h


def test_the_page_draws_the_box_state_and_equals_the_headless_frame(browser, tmp_path):
    box, url = start_box("127.0.0.1:0", "--paused", "--start", str(AT_S))
    try:
        browser.get(url)
        page = wait_for(browser, drawn, 60)
        assert drawn(page), "the page never drew a horizon"
        time.sleep(1.0)
        page = shot(browser)
    finally:
        stop_box(box)
    w, h = page.size
    page.save(tmp_path / "page.png")
    # What it means: sky above, ground below; the demo banks right here, so the horizon
    # stands higher (a smaller row) on the right than on the left.
    px = page.load()
    assert is_sky(px[w // 2, h // 8 + 30]) or is_sky(px[w // 10, h // 8 + 30])
    assert is_ground(px[w // 2, h - 20]) or is_ground(px[w * 9 // 10, h - 20])
    left, right = horizon_row(page, w // 10), horizon_row(page, w * 9 // 10)
    assert right < left - 20, f"horizon at x=10 %: row {left}, at x=90 %: row {right}"

    # The same moment, headless, at the page's size.
    ref_path = tmp_path / "headless.png"
    subprocess.run(
        [str(BIN), "render", str(DEMO), "--at", str(AT_S), "--size", f"{w}x{h}", "-o", str(ref_path)],
        check=True,
        capture_output=True,
    )
    ref = Image.open(ref_path).convert("RGB")
    assert ref.size == page.size
    a, b = page.load(), ref.load()
    differ = total = 0
    for y in range(0, h, 2):
        for x in range(0, w, 2):
            if x > w - INDICATOR[0] and y > h - INDICATOR[1]:
                continue
            if x < BUTTON[0] and y > h - BUTTON[1]:
                continue
            total += 1
            pa, pb = a[x, y], b[x, y]
            differ += max(abs(pa[i] - pb[i]) for i in range(3)) > 48
    share = differ / total
    print(f"page vs headless: {100 * share:.2f} % of pixels differ by more than 48 levels")
    # Stated tolerance (docs/display.md): at most 1 % of the pixels more than 48 levels
    # apart (measured: 0.12 %). SwiftShader's GL and lavapipe's Vulkan rasterise edges and
    # text a little differently; the picture must be the same picture.
    assert share < 0.01, f"{100 * share:.2f} % of the pixels differ"


def test_a_lost_box_shows_att_fail_and_the_page_recovers_by_itself(browser):
    port = free_port()
    addr = f"127.0.0.1:{port}"
    box, url = start_box(addr)
    try:
        browser.get(url)
        assert drawn(wait_for(browser, drawn, 60)), "the page never drew a horizon"
    finally:
        stop_box(box)
    # No state for 300 ms: ATT FAIL, shown on the next frame (the page draws at 20 Hz).
    time.sleep(0.35)
    assert failed(shot(browser)), "no ATT FAIL 350 ms after the box went away"
    # The box comes back on the same address: the page reconnects on its own (backoff at
    # most 4 s) and draws the horizon again, with no reload.
    box, _ = start_box(addr)
    try:
        img = wait_for(browser, drawn, 20)
        assert drawn(img), "the page did not recover after the box came back"
    finally:
        stop_box(box)


def view(driver):
    return driver.execute_script("return window.glassAhrs && window.glassAhrs.view")


def wait_view(driver, test, secs):
    until = time.monotonic() + secs
    v = view(driver)
    while not (v and test(v)) and time.monotonic() < until:
        time.sleep(0.1)
        v = view(driver)
    return v


def recording_length_s(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        stats = make_reader(f).get_summary().statistics
    return (stats.message_end_time - stats.message_start_time) * 1e-9


def control(driver, command, value=0):
    driver.execute_script("window.glassAhrs.control(arguments[0], arguments[1])", command, value)


# The page's own corner in a replay (LIVE and OPEN, top left): the window has neither.
REPLAY_BUTTONS = (160, 64)


def test_a_recording_opened_in_the_page_replays_there_as_in_the_window(browser, tmp_path):
    box, url = start_box("127.0.0.1:0")
    try:
        browser.get(url)
        assert drawn(wait_for(browser, drawn, 60)), "the page never drew a horizon"
        assert view(browser)["showing"] == "live"
        # The file picker, as a user picking demo.mcap.
        browser.find_element("id", "open-file").send_keys(str(DEMO))
        v = wait_view(browser, lambda v: v["showing"] == "replay", 60)
        assert v["showing"] == "replay", v
        assert v["name"] == "demo.mcap"
        # Its length as the official reader sees it.
        assert abs(v["lengthS"] - recording_length_s(DEMO)) < 1e-3, v
        # It plays, in real time, from the start.
        first = v["positionS"]
        time.sleep(1.5)
        v = view(browser)
        assert v["playing"] and 0.5 < v["positionS"] - first < 3.0, (first, v)

        # Held at the window test's moment: the same screen as the desktop window there.
        control(browser, "pause")
        control(browser, "seek", AT_S)
        v = wait_view(browser, lambda v: not v["playing"] and abs(v["positionS"] - AT_S) < 1e-6, 20)
        assert not v["playing"] and abs(v["positionS"] - AT_S) < 1e-6, v
        time.sleep(0.5)
        page = shot(browser)
    finally:
        stop_box(box)
    w, h = page.size
    page.save(tmp_path / "page-replay.png")
    ref_path = tmp_path / "window.png"
    subprocess.run(
        [str(BIN), "render", str(DEMO), "--at", str(AT_S), "--window", "--size", f"{w}x{h}", "-o", str(ref_path)],
        check=True,
        capture_output=True,
    )
    ref = Image.open(ref_path).convert("RGB")
    assert ref.size == page.size
    a, b = page.load(), ref.load()
    differ = total = 0
    for y in range(0, h, 2):
        for x in range(0, w, 2):
            if x < REPLAY_BUTTONS[0] and y < REPLAY_BUTTONS[1]:
                continue
            total += 1
            pa, pb = a[x, y], b[x, y]
            differ += max(abs(pa[i] - pb[i]) for i in range(3)) > 48
    share = differ / total
    print(f"page replay vs window: {100 * share:.2f} % of pixels differ by more than 48 levels")
    # The same tolerance as the live page against the headless frame (docs/display.md).
    assert share < 0.01, f"{100 * share:.2f} % of the pixels differ"


def test_the_page_replay_coasts_with_the_gps_off_and_refuses_a_bad_file(browser, tmp_path):
    box, url = start_box("127.0.0.1:0")
    try:
        browser.get(url)
        assert drawn(wait_for(browser, drawn, 60)), "the page never drew a horizon"
        # Dropped on the page, as from a file manager: a drop event carrying the file.
        data = DEMO.read_bytes()
        import base64

        browser.execute_script(
            """
            const bytes = Uint8Array.from(atob(arguments[0]), (c) => c.charCodeAt(0));
            const dt = new DataTransfer();
            dt.items.add(new File([bytes], "dropped.mcap"));
            const canvas = document.getElementById("cockpit");
            for (const type of ["dragenter", "dragover", "drop"]) {
              canvas.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
            }
            """,
            base64.b64encode(data).decode(),
        )
        v = wait_view(browser, lambda v: v["showing"] == "replay", 60)
        assert v["showing"] == "replay" and v["name"] == "dropped.mcap", v
        # Aided with the GPS, after the alignment; the GPS switched off, it coasts.
        control(browser, "speed", 16)
        v = wait_view(browser, lambda v: v["mode"] == "aided", 30)
        assert v["mode"] == "aided", v
        control(browser, "gpsOff", 1)
        v = wait_view(browser, lambda v: v["mode"] == "coasting", 20)
        assert v["mode"] == "coasting" and v["gpsOff"], v
        control(browser, "gpsOff", 0)
        v = wait_view(browser, lambda v: v["mode"] == "aided", 20)
        assert v["mode"] == "aided" and not v["gpsOff"], v

        # Not a recording: a sentence on the screen, and the replay goes on.
        bad = tmp_path / "notes.mcap"
        bad.write_text("this is not a recording\n" * 100)
        browser.find_element("id", "open-file").send_keys(str(bad))
        v = wait_view(browser, lambda v: "error" in v, 20)
        assert "notes.mcap" in v.get("error", ""), v
        assert v["showing"] == "replay" and v["name"] == "dropped.mcap", v
        assert drawn(shot(browser)), "the replay stopped drawing after a bad file"
    finally:
        stop_box(box)
