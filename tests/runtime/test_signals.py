"""SIGTERM (and Ctrl-C) end a run cleanly: a message, the recording closed, the summary written."""

import json
import signal
import subprocess
import sys
import time


def test_sigterm_closes_the_recording_and_writes_the_summary(tmp_path):
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "textop.cli.main", "run", "--script", "stand:0.2, wave right hand:60", "--headless",
           "--physics", "off", "--record", str(run)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t_end = time.time() + 120
    while time.time() < t_end and proc.poll() is None:  # until the robot has run (the second command is logged)
        if (run / "events.jsonl").is_file() and (run / "events.jsonl").read_text().count('"script"') >= 2:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    assert "SIGTERM: stopping the run" in out and "run summary" in out
    events = [json.loads(line) for line in (run / "events.jsonl").read_text().splitlines()]
    assert any(e["kind"] == "stopped" and e["signal"] == "SIGTERM" for e in events)
    assert json.loads((run / "summary.json").read_text())["ticks"] > 0
