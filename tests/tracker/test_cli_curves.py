"""`textop track` command wiring and the training-curve PNG."""

from __future__ import annotations

import json

from PIL import Image

from textop.cli.main import main
from textop.tracker.curves import plot_curves, read_metrics


def test_curves_png(tmp_path):
    rows = [{"it": i, "steps": 100 * (i + 1), "reward": 0.01 * i, "ep_len": 20 + i, "success": 0.1} for i in range(30)]
    rows.append(dict(rows[-1], reward=0.5))  # a resumed run repeats iteration 29: the last row wins
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert len(read_metrics(tmp_path)) == 30 and read_metrics(tmp_path)[-1]["reward"] == 0.5
    out = plot_curves(tmp_path, tmp_path / "c.png", width=600, panel_h=200)
    assert Image.open(out).size == (600, 600)
    other = tmp_path / "other"  # two runs in one figure, with the periodic evaluation as its own panels
    other.mkdir()
    evals = [dict(r, eval_succ=0.1 * i, eval_mpjpe=100.0 - i) if i % 10 == 9 else r for i, r in enumerate(rows)]
    (other / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in evals))
    out = plot_curves([tmp_path, other], tmp_path / "both.png", width=600, panel_h=200, labels=["a", "b"])
    assert Image.open(out).size == (600, 1000)


def test_cli_errors_are_exit_codes(tmp_path):
    assert main(["track", "eval", "--policy", str(tmp_path / "none.onnx"), "--stand", "1", "--out",
                 str(tmp_path / "r.json")]) == 1  # fmt: skip
    assert main(["track", "export", str(tmp_path), "--out", str(tmp_path / "p.onnx")]) == 1
    assert main(["track", "curves", str(tmp_path), "--out", str(tmp_path / "c.png")]) == 1
    assert main(["track", "train", "--motions", str(tmp_path / "nothing"), "--out", str(tmp_path / "run"),
                 "--resume"]) == 1  # fmt: skip
