"""A real browser (Debian's headless Chromium via selenium) drives the demo page: a command typed into
the text box reaches the running runtime and shows up in the page's timeline."""

import os
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="needs Debian's chromium + chromium-driver")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage --disable-background-networking "
                "--disable-component-update --disable-sync --no-first-run --window-size=900,650").split():  # fmt: skip
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(DRIVER), options=opts)


def _wait(fn, timeout=90.0):  # generous: CI machines are shared
    t0 = time.time()
    while time.time() - t0 < timeout:
        out = fn()
        if out:
            return out
        time.sleep(0.25)
    raise TimeoutError("condition not met in time")


def test_typed_command_reaches_runtime_and_timeline(tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    from textop.runtime.app import RunOptions, Session

    session = Session(RunOptions(web=True, port=_free_port(), physics="off", duration=None, headless=True, ui_fps=2.0,
                                 record=str(tmp_path / "run")))  # fmt: skip
    errors = []

    def run():
        try:
            session.run()
        except BaseException as e:  # surfaced below
            errors.append(e)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    driver = _browser()
    try:
        _wait(lambda: session.ui is not None)
        driver.get(session.ui.url)
        # XPath lookups run in the browser; per-element attribute reads are very slow with software WebGL
        box = _wait(lambda: driver.find_elements(By.XPATH, "//input[@value='walk forward']"))[0]
        box.send_keys(Keys.CONTROL, "a")
        box.send_keys("wave left hand")
        box.send_keys(Keys.TAB)
        send = _wait(lambda: driver.find_elements(By.XPATH, "//button[normalize-space()='Send']"))[0]
        send.click()
        _wait(lambda: session.board.current().text == "wave left hand")
        _wait(lambda: "wave left hand (web)" in driver.find_element(By.TAG_NAME, "body").text)
        # the runtime now plays frames generated under the new command
        _wait(lambda: session.buffer.window(1).texts[0] == "wave left hand", timeout=10)
        shot = Path(os.environ.get("TEXTOP_SCREENSHOT", tmp_path / "demo_page.png"))
        driver.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
    except TimeoutError:
        driver.save_screenshot(str(tmp_path / "failure.png"))
        raise AssertionError(f"run alive {thread.is_alive()}, errors {errors!r}; screenshot in {tmp_path}") from None
    finally:
        driver.quit()
        session.loop.stop()
        thread.join(10)
    events = [e for e in session.events if e["kind"] == "command"]
    assert [e["text"] for e in events][-1] == "wave left hand" and events[-1]["source"] == "web"
