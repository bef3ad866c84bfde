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
# bottom right, the NIGHT, OPEN and BOX buttons (64 px each, 8 px apart) at the bottom left.
INDICATOR = (150, 36)
BUTTON = (230, 64)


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


def share_differing(page, render_args, ref_path, masked):
    """`glass-ahrs render DEMO *render_args` at the page's size, to `ref_path`, against the
    page's screenshot: the share of pixels (every other row and column, outside `masked`,
    the page's own corners) that differ by more than 48 levels in some channel."""
    w, h = page.size
    subprocess.run(
        [str(BIN), "render", str(DEMO), *render_args, "--size", f"{w}x{h}", "-o", str(ref_path)],
        check=True,
        capture_output=True,
    )
    ref = Image.open(ref_path).convert("RGB")
    assert ref.size == page.size
    a, b = page.load(), ref.load()
    differ = total = 0
    for y in range(0, h, 2):
        for x in range(0, w, 2):
            if masked(x, y):
                continue
            total += 1
            pa, pb = a[x, y], b[x, y]
            differ += max(abs(pa[i] - pb[i]) for i in range(3)) > 48
    return differ / total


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
    share = share_differing(page, ["--at", str(AT_S)], tmp_path / "headless.png",
                            lambda x, y: (x > w - INDICATOR[0] and y > h - INDICATOR[1])
                            or (x < BUTTON[0] and y > h - BUTTON[1]))
    print(f"page vs headless: {100 * share:.2f} % of pixels differ by more than 48 levels")
    # Stated tolerance (docs/display.md): at most 1 % of the pixels more than 48 levels
    # apart (measured: 0.16 %). SwiftShader's GL and lavapipe's Vulkan rasterise edges and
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
    share = share_differing(page, ["--at", str(AT_S), "--window"], tmp_path / "window.png",
                            lambda x, y: x < REPLAY_BUTTONS[0] and y < REPLAY_BUTTONS[1])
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


def click(driver, name):
    """Clicks the page's own button `name` where the page drew it (window.glassAhrs.buttons)."""
    from selenium.webdriver.common.action_chains import ActionChains

    xy = driver.execute_script("return window.glassAhrs.buttons[arguments[0]]", name)
    assert xy, f"no {name} button on the page"
    actions = ActionChains(driver)
    actions.w3c_actions.pointer_action.move_to_location(int(xy[0]), int(xy[1]))
    actions.w3c_actions.pointer_action.click()
    actions.perform()


def wait_button(driver, name, secs):
    until = time.monotonic() + secs
    while time.monotonic() < until:
        if driver.execute_script("return !!(window.glassAhrs.buttons || {})[arguments[0]]", name):
            return True
        time.sleep(0.1)
    return False


def type_code(driver, code):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    ActionChains(driver).send_keys(code + Keys.ENTER).perform()


def test_the_box_panel_pairs_with_the_code_and_records_and_levels_the_live_box(browser, tmp_path):
    """`live --serve` on a real pty fed by the sensor peer at rest: the page's BOX panel is
    read-only until the code the box printed is typed; a wrong code is refused; then
    RECORD / STOP REC make a closed recording the official reader reads, and LEVEL starts
    a level measurement on the box."""
    import sys

    from mcap.reader import make_reader

    link = tmp_path / "gps"
    records = tmp_path / "records"
    records.mkdir()
    # A new aircraft file: the mount's defaults.
    (tmp_path / "aircraft.toml").write_text("")
    peer = subprocess.Popen(
        [sys.executable, str(ROOT / "tests" / "python" / "sensor_peer.py"), "level",
         "--link", str(link), "--out", str(tmp_path / "peer"), "--secs", "60", "--settle", "0.2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    until = time.monotonic() + 10
    while not link.exists() and time.monotonic() < until:
        time.sleep(0.05)
    box = subprocess.Popen(
        [str(BIN), "live", "--port", str(link), "--serve", "127.0.0.1:0", "--headless",
         "--record-dir", str(records), "--aircraft", str(tmp_path / "aircraft.toml"),
         "--quit-after", "90"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    try:
        url = box.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), url
        line = box.stdout.readline().strip()
        assert line.startswith("pairing code: "), line
        code = line.split(": ")[1]
        assert len(code) == 6 and code.isdigit(), code

        browser.get(url)
        browser.execute_script("localStorage.clear()")
        browser.get(url)
        assert drawn(wait_for(browser, drawn, 60)), "the page never drew the live horizon"
        click(browser, "box")
        assert wait_button(browser, "pair", 5), "the box panel did not open"
        assert not view(browser)["paired"]
        # No control without the code: the panel offers only the code field.
        assert not wait_button(browser, "recordStart", 0.5)

        wrong = str((int(code[0]) + 1) % 10) + code[1:]
        type_code(browser, wrong)
        v = wait_view(browser, lambda v: "boxNote" in v, 10)
        assert "wrong pairing code" in v.get("boxNote", ""), v
        assert not v["paired"] and not wait_button(browser, "recordStart", 0.3)

        type_code(browser, code)
        v = wait_view(browser, lambda v: v["paired"], 10)
        assert v["paired"], v
        assert wait_button(browser, "recordStart", 5)

        click(browser, "recordStart")
        # The box says it records (its state stream): the button turns into STOP REC.
        assert wait_button(browser, "recordStop", 10), view(browser)
        time.sleep(2.0)
        click(browser, "recordStop")
        assert wait_button(browser, "recordStart", 10), view(browser)
        made = sorted(records.glob("*.mcap"))
        assert len(made) == 1, made
        with open(made[0], "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            assert summary is not None, "the recording was not closed"
            topics = {c.topic for c in summary.channels.values()}
            n = sum(1 for _ in reader.iter_messages(topics=["/imu/gyro"]))
        assert "/imu/gyro" in topics and n > 100, (topics, n)

        click(browser, "level")
        v = wait_view(browser, lambda v: "levelling" in v.get("boxNote", ""), 10)
        assert "levelling" in v.get("boxNote", ""), v
    finally:
        box.kill()
        box.wait(timeout=10)
        peer.kill()
        peer.wait(timeout=10)
