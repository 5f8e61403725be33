"""`textop demo` driven from headless Chromium as a person would: type commands into the page, screenshot
after each, then print what the simulated robot did per command (travel, wrist heights; from the recording).

Run: .venv/bin/python bench/demo_browser.py OUT_DIR [--commands "walk forward" "turn left" "wave left hand"]
         [--wait 6] [-- extra textop demo flags]
Needs Debian's chromium + chromium-driver (scripts/setup --dev installs them). With software WebGL each page
interaction can take tens of seconds on a 2-core machine: the run lasts several minutes.
"""

from __future__ import annotations

import argparse
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

# The command box, found by its pre-filled value (React keeps the attribute); not viser's own server-address box
# (ws://...), which comes first on the page.
COMMAND_BOX = "//input[@type='text' and @value and not(starts-with(@value, 'ws'))]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--commands", nargs="+", default=["walk forward", "turn left", "wave left hand"])
    ap.add_argument("--wait", type=float, default=6.0, help="seconds between a command and its screenshot")
    args, extra = ap.parse_known_args()
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    from textop.runtime.replay import command_table

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    demo = subprocess.Popen([str(Path(sys.executable).parent / "textop"), "demo", "--no-browser", "--port", str(port),
                             "--record", str(out / "run"), *[a for a in extra if a != "--"]],
                            stdout=open(out / "demo.log", "w"), stderr=subprocess.STDOUT)  # fmt: skip
    try:
        opts = Options()
        opts.binary_location = shutil.which("chromium")
        for a in "--headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage --window-size=1100,750".split():
            opts.add_argument(a)
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)
        for _ in range(120):
            try:
                driver.get(f"http://127.0.0.1:{port}")
                break
            except Exception:  # the demo is still starting
                time.sleep(1)
        box = None
        for _ in range(300):
            found = driver.find_elements(By.XPATH, COMMAND_BOX)
            if found:
                box = found[0]
                break
            time.sleep(1)
        if box is None:
            raise SystemExit("no command box on the page")
        for text in args.commands:
            box.send_keys(Keys.CONTROL, "a")
            box.send_keys(text)
            box.send_keys(Keys.TAB)
            driver.find_elements(By.XPATH, "//button[normalize-space()='Send']")[0].click()
            time.sleep(args.wait)
            shot = out / f"{text.replace(' ', '_')}.png"
            driver.save_screenshot(str(shot))
            print(f"sent {text!r}; screenshot {shot}", flush=True)
        driver.quit()
    finally:
        demo.terminate()
        demo.wait(30)
    for r in command_table(out / "run"):
        print(f"{r['start_s']:7.1f} s {r['text'][:20]:20s} {r['seconds']:5.0f} s  "
              f"travel ref {r['ref_travel_m']:.2f} -> robot {r['robot_travel_m']:.2f} m  "
              f"wrists L/R ref {r['ref_wrist_z']} -> robot {r['robot_wrist_z']}")  # fmt: skip
    trips = [line for line in (out / "demo.log").read_text().splitlines() if "SAFETY TRIP" in line]
    print(f"safety trips: {len(trips)}" + "".join(f"\n  {t}" for t in trips))


if __name__ == "__main__":
    main()
