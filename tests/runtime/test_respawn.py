"""Simulation respawn after a fall (the demo's default; scripted runs keep the robot damped)."""

import numpy as np
import pytest
import torch
from torch import nn

from textop.runtime.app import RunOptions, Session


class LimpPolicy(nn.Module):
    """Joint targets far from standing (actions of -3 x scale): the robot collapses within a second."""

    def forward(self, obs):
        return torch.full((obs.shape[0], 29), -3.0) + 0.0 * obs[:, :29]


@pytest.fixture(scope="module")
def limp_policy(tmp_path_factory):
    from textop.tracker.config import preset
    from textop.tracker.env import obs_layout
    from textop.tracker.export import export_module, policy_metadata

    cfg = preset("cpu")
    dim = obs_layout(cfg.env.obs.future_steps).actor_dim
    return export_module(LimpPolicy(), dim, tmp_path_factory.mktemp("policy") / "limp.onnx", policy_metadata(cfg))


@pytest.mark.parametrize("respawn_s", [0.0, 0.5])
def test_fall_then_respawn_or_stay_damped(limp_policy, tmp_path, respawn_s):
    opts = RunOptions(script="wave right hand:5", realtime=False, headless=True, physics="on", policy=str(limp_policy),
                      respawn_s=respawn_s, record=str(tmp_path / "run"))  # fmt: skip
    session = Session(opts)
    heights = []
    session.loop.hooks.append(lambda info: heights.append(float(info["state"].root_pos[2])))
    summary = session.run()
    kinds = [e["kind"] for e in session.events]
    assert summary["safety_trips"] and summary["safety_trips"][0]["reason"] == "fall"
    if respawn_s == 0:
        assert "respawn" not in kinds and heights[-1] < 0.4  # damped on the floor to the end
        return
    assert "respawn" in kinds
    respawn = next(e for e in session.events if e["kind"] == "respawn")
    fall_t = summary["safety_trips"][0]["time"]
    assert respawn["time"] == pytest.approx(fall_t + respawn_s, abs=0.05)
    after = int(round(respawn["time"] * 50)) + 1
    assert heights[after] > 0.7  # standing again at the start, and "stand" commanded
    assert session.board.current().text == "stand" and session.board.current().source == "respawn"
    assert np.isfinite(heights).all()


def test_command_table_of_a_kinematic_run_matches_its_reference(tmp_path):
    from textop.runtime.replay import command_table

    opts = RunOptions(script="stand:1, wave right hand:2", realtime=False, headless=True, physics="off",
                      record=str(tmp_path / "run"))  # fmt: skip
    Session(opts).run()
    rows = command_table(tmp_path / "run")
    assert [r["text"] for r in rows] == ["stand", "wave right hand"]
    assert sum(r["seconds"] for r in rows) == pytest.approx(3.0, abs=0.05)
    for r in rows:  # the kinematic preview follows its reference up to one frame of lag
        assert r["arm_error_rad"] < 0.05 and abs(r["arm_motion_kept"] - 1.0) < 0.1
        assert np.allclose(r["ref_wrist_z"], r["robot_wrist_z"], atol=0.03)
    assert rows[1]["ref_wrist_z"][1] > rows[0]["ref_wrist_z"][1] + 0.1  # the right hand goes up to wave
