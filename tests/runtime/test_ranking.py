"""What --controller auto reads: the tracking benchmark's score plus the share of typed commands executed."""

import json
from types import SimpleNamespace

import textop.runtime.controller as C


def test_the_executed_share_counts_and_each_benchmark_keeps_the_others_part(tmp_path, monkeypatch):
    monkeypatch.setattr(C, "RANKING", tmp_path / "ranking.json")
    monkeypatch.setattr(C, "available_controllers", lambda policy=None: ["tracker", "hybrid", "wbt"])
    track = {"tracker": {"overall": {"succ": 0.05, "mpjpe": 80.0, "falls": 9, "clips": 10}},
             "hybrid": {"overall": {"succ": 0.20, "mpjpe": 100.0, "falls": 8, "clips": 10}}}  # fmt: skip
    C.write_ranking(track, SimpleNamespace(dr="on", window=10.0))
    assert C.resolve_controller("auto") == "hybrid"  # tracking alone
    table = lambda robot: {"all": {"robot": robot, "reference": 0.9, "falls": 0}}  # noqa: E731
    C.write_executed_ranking({"tracker": table(0.9), "hybrid": table(0.6), "wbt": table(0.3)}, "bench", "v.tsv", 3)
    assert C.resolve_controller("auto") == "tracker"  # 0.05 + 0.9 beats 0.2 + 0.6
    C.write_ranking(track, SimpleNamespace(dr="on", window=10.0))  # a new tracking ranking keeps the executed part
    doc = json.loads(C.RANKING.read_text())
    assert doc["executed"]["controllers"]["wbt"]["robot"] == 0.3 and C.resolve_controller("auto") == "tracker"
    assert set(C.ranking()) == {"tracker", "hybrid", "wbt"}
