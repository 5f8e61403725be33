"""`textop eval report` end to end on tiny inputs: every table, plot and file, and its bad-input errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers import synthetic_motion

from textop.motion.motion import save_motion


@pytest.fixture(scope="module")
def labelled_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("labelled")
    for s in range(20):
        m = synthetic_motion(700, seed=s)
        m.labels = [(0, 300, "walk"), (300, 700, "stand" if s % 2 else "run")]
        m.source = f"clip{s}"
        save_motion(m, d / f"clip{s}.npz")
    return d


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory, labelled_dir):
    from textop.tracker.config import preset
    from textop.tracker.export import export_onnx
    from textop.tracker.train import train

    cfg = preset("cpu")
    cfg.env.num_envs, cfg.env.sim.nthread, cfg.ppo.steps_per_env = 4, 1, 2
    cfg.ppo.actor_hidden = cfg.ppo.critic_hidden = (16,)
    run = tmp_path_factory.mktemp("run") / "r"
    train(labelled_dir, run, cfg, iterations=1, progress=False)
    out = run / "policy.onnx"
    export_onnx(run, out)
    return out


def test_report_writes_every_table_plot_and_file(tmp_path, labelled_dir, tiny_policy, caplog):
    import logging

    from textop.eval.report import ReportConfig, run_report

    caplog.set_level(logging.INFO, logger="textop.eval.report")
    torch.manual_seed(0)
    vocabulary = tmp_path / "vocabulary.tsv"
    vocabulary.write_text("# two phrasings\nstill\tstand still\nleft_hand_up\traise your left hand\n")
    cfg = ReportConfig(
        out=str(tmp_path / "rep"),
        data=str(labelled_dir),
        policy=str(tiny_policy),
        vocabulary=str(vocabulary),
        ablation=[],
        replications=2,
        max_segments=6,
        max_windows=3,
        window_s=4.0,
        streams=1,
        stream_s=4.0,
        threads=1,
    )
    page = run_report(cfg, argv=["eval", "report", "--out", cfg.out])
    out = page.parent
    stages = [r.getMessage() for r in caplog.records if r.getMessage().startswith("stage ")]
    assert stages[0] == "stage 1/5: generation" and stages[-1].startswith("stage 5/5 (writing the report) took")
    for f in (
        "report.html",
        "report.md",
        "results.json",
        "generation_bars.png",
        "generation_feet.png",
        "transition_jerk.png",
        "tracking_error.png",
    ):
        assert (out / f).stat().st_size > 0, f
    res = json.loads((out / "results.json").read_text())
    assert res["command"] == f"textop eval report --out {cfg.out}"
    seg = res["generation"]["methods"]["Ours"]["segment"]
    assert {"FID", "Diversity", "MM-Dist", "swing clr.", "skate", "float %"} <= set(seg)
    assert all(np.isfinite(v[0]) for k, v in seg.items() if not k.startswith("swing"))
    for sec in ("tracking_dataset", "tracking_generated"):
        assert set(res[sec]["controllers"]) == {"tracker", "hybrid"}  # a row per controller, same clips
        for res_c in res[sec]["controllers"].values():
            for key in ("dr_off", "dr_on"):
                o = res_c[key]["overall"]
                assert 0.0 <= o["succ"][0] <= 1.0 and o["g_mpjpe"][0] > 0
    assert res["tracking_dataset"]["windows"] == 3
    assert set(res["tracking_dataset"]["controllers"]["hybrid"]["dr_on"]["feet"]) >= {"swing clr.", "skate"}
    assert set(res["tracking_dataset"]["controllers"]["tracker"]["dr_off"]["categories"]) <= {"walk", "run", "stand"}
    executed = res["executed"]["controllers"]
    assert set(executed) == {"tracker", "hybrid"} and executed["hybrid"]["table"]["all"]["n"] == 4  # 2 x 2 seeds
    assert set(executed["hybrid"]["table"]) == {"still", "left_hand_up", "all"}
    md = (out / "report.md").read_text()
    for title in (
        "Generation and representation ablation",
        "Tracking on dataset motions",
        "Tracking on generated motions",
        "paper: TextOp",
        "paper: TextOp-M+G",
        "hybrid: all (DR on)",
        "Executed commands",
        "hybrid: left_hand_up",
        "feet swing clr.",
    ):
        assert title in md
    html = page.read_text()
    assert "<img src='tracking_error.png'" in html and "class='paper'" in html


def test_report_without_a_policy_still_reports_generation(tmp_path, labelled_dir):
    from textop.eval.report import ReportConfig, run_report

    cfg = ReportConfig(
        out=str(tmp_path / "rep"),
        data=str(labelled_dir),
        policy=str(tmp_path / "none.onnx"),
        controllers=("tracker",),
        ablation=[],
        replications=1,
        max_segments=4,
        threads=1,
    )
    page = run_report(cfg, argv=[])
    res = json.loads((page.parent / "results.json").read_text())
    assert "tracking_dataset" not in res and "none.onnx" in " ".join(res["tracking_note"])
    assert "Tracking rows skipped" in page.read_text()


def test_stream_sampling_follows_label_spans():
    from textop.eval.report import sample_stream

    m = synthetic_motion(600)
    m.labels = [(0, 100, "walk"), (100, 600, "run")]
    rng = np.random.default_rng(0)
    for _ in range(5):
        stream = sample_stream([m], 20.0, rng)
        assert abs(sum(d for _, d in stream) - 20.0) < 1e-9
        assert all(a[0] != b[0] for a, b in zip(stream, stream[1:], strict=False))  # no text twice in a row
    one = synthetic_motion(300)
    one.labels = [(0, 300, "walk")]
    assert {t for t, _ in sample_stream([one], 20.0, rng)} == {"walk"}  # a single text may repeat
    with pytest.raises(ValueError, match="label spans"):
        sample_stream([synthetic_motion(60)], 20.0, rng)


def test_report_cli_errors(tmp_path, labelled_dir):
    from textop.cli.main import main

    assert main(["eval", "report", "--out", str(tmp_path / "r"), "--data", str(tmp_path / "missing")]) == 1
    assert (
        main(
            [
                "eval",
                "report",
                "--out",
                str(tmp_path / "r"),
                "--data",
                str(labelled_dir),
                "--ablation",
                "no-equals-sign",
            ]
        )
        == 1
    )
    assert main(["eval", "report", "--out", str(tmp_path / "r"), "--replications", "0"]) == 2


def test_bundled_ablation_models_cover_the_representations():
    """A clean checkout's report has the ablation rows: ours at equal budget and three alternatives."""
    from textop.eval.report import bundled_ablations
    from textop.generator.model import MotionGenerator

    specs = dict(s.split("=", 1) for s in bundled_ablations())
    assert len(specs) >= 3
    reps = {name: MotionGenerator.load(path).config.data.representation for name, path in specs.items()}
    assert reps["Ours (equal budget)"] == "ours" and len(set(reps.values())) >= 3, reps
