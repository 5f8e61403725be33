"""The controllers that turn (robot state, reference window) into joint commands at 50 Hz, and the one
switch between them (``--controller auto|tracker|hybrid|wbt``).

- ``tracker``: the paper's universal tracking policy (textop.control.tracker_policy), one ONNX file.
- ``hybrid``: legs + waist from a pretrained G1 walking policy, arms on the reference (textop.control.hybrid).
- ``wbt``: a pretrained whole-body tracking policy fed the reference (textop.control.wbt).
- ``handover``: the hybrid while the reference walks, stands or moves its arms, the whole-body policy (wbt, or a
  ``--policy`` fine-tuned from it) while it squats, bows, kicks or jumps (textop.control.handover).
- ``auto``: whichever of the installed ones scored best on the tracking benchmark
  (``textop/assets/controllers/ranking.json``, written by ``textop track eval --controller tracker,hybrid --rank``).

Only numpy and onnxruntime are imported here: this is the deploy path.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import numpy as np

from textop.bundled import ASSETS, bundled_policy_path
from textop.onnx_io import file_format
from textop.robot.state import JointCommand, ReferenceWindow, RobotState

log = logging.getLogger(__name__)

CONTROLLERS = ("tracker", "hybrid", "wbt", "handover")
RANKING = ASSETS / "controllers" / "ranking.json"


class TrackerController:
    """The tracker at run time. A real robot does not measure its base position and linear velocity: the
    base is then taken to be where the reference says (zero position error), with zero linear velocity."""

    name = "tracker"
    max_speed = None  # it follows the reference's own speed

    def __init__(self, policy: str | Path | None = None, threads: int = 1):
        from textop.control.tracker_policy import TrackerPolicy

        path = Path(policy) if policy else bundled_policy_path()
        if not path.exists():
            raise FileNotFoundError(f"no tracker policy at {path}; train one with `textop track train` and export it")
        self.policy = TrackerPolicy(path, threads=threads)
        self.window = self.policy.future_steps

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        self.policy.reset()

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        if state.root_pos is None:
            state = dataclasses.replace(state, root_pos=ref.root_pos[0], root_lin_vel=np.zeros(3))
        elif state.root_lin_vel is None:
            state = dataclasses.replace(state, root_lin_vel=np.zeros(3))
        q = self.policy.step(ref, state)
        return JointCommand(q=q, kp=self.policy.stiffness.copy(), kd=self.policy.damping.copy())


def available_controllers(policy: str | Path | None = None) -> list[str]:
    """Controllers whose files are installed (the tracker's ONNX; the loco prior's and the WBT policy's wheel)."""
    from textop.control.wbt import wbt_available
    from textop.runtime.loco import prior_available

    out = []
    if policy or bundled_policy_path().exists():
        out.append("tracker")
    if prior_available():
        out.append("hybrid")
    if wbt_available():
        out.append("wbt")
    if prior_available() and (wbt_available() or (policy and file_format(policy) == "textop-wbt-1")):
        out.append("handover")
    return out


def ranking() -> dict:
    """{controller: score} from the bundled benchmark ranking (empty when there is none): the tracking score of
    ``textop track eval --rank`` (Succ, ties to the lower MPJPE) plus, where ``bench/robot.py --rank`` measured it,
    the share of typed commands the robot executed (0-1 each, so both count alike)."""
    if not RANKING.is_file():
        return {}
    doc = json.loads(RANKING.read_text())
    executed = (doc.get("executed") or {}).get("controllers", {})
    names = set(doc.get("controllers", {})) | set(executed)
    return {k: float(doc.get("controllers", {}).get(k, {}).get("score", 0.0)) + float(executed.get(k, {}).get(
        "robot", 0.0)) for k in names}  # fmt: skip


def resolve_controller(name: str, policy: str | Path | None = None) -> str:
    """The concrete controller for ``name`` (auto: the tracker when a ``policy`` is given, else the best-ranked
    installed one); clear errors otherwise."""
    if name not in ("auto", *CONTROLLERS):
        raise ValueError(f"--controller must be auto, {', '.join(CONTROLLERS)}; got {name!r}")
    have = available_controllers(policy)
    if name == "auto":
        if not have:
            raise FileNotFoundError("no controller is installed: neither a tracker policy nor the locomotion prior "
                                    "(run scripts/setup)")  # fmt: skip
        if policy:  # a file named on the command line is what the user wants run
            return {"textop-hybrid-1": "hybrid", "textop-wbt-1": "wbt"}.get(file_format(policy), "tracker")
        scores = ranking()
        return max(have, key=lambda c: (scores.get(c, -np.inf), c == "tracker"))
    if name not in have:
        from textop.runtime.loco import PACKAGE

        why = (f"{'the whole-body tracking policy' if name == 'wbt' else 'the locomotion prior'} ({PACKAGE}) is "
               "not installed; run scripts/setup" if name in ("hybrid", "wbt", "handover") else
               f"no tracker policy at {policy or bundled_policy_path()}")  # fmt: skip
        raise FileNotFoundError(f"controller {name!r} is not available: {why}")
    return name


def make_controller(name: str, policy: str | Path | None = None, threads: int = 1, loco_prior: str = "ppo"):
    """A Controller instance: ``tracker`` (``policy`` = its ONNX, default bundled; a residual tracker's export
    runs with its hybrid inside) or ``hybrid`` (``loco_prior``: its walking policy; ``policy`` may name a
    ``textop track export --controller hybrid`` file) or ``wbt`` (``policy`` may name a ``textop track export
    --controller wbt`` file)."""
    if name == "tracker":
        path = Path(policy) if policy else bundled_policy_path()
        if path.is_file() and file_format(path) == "textop-residual-1":
            from textop.runtime.hybrid import ExportedResidualController

            return ExportedResidualController(path, threads=threads)
        return TrackerController(policy, threads=threads)
    if name == "hybrid":
        from textop.runtime.hybrid import ExportedHybridController, HybridConfig, HybridController

        if policy:
            return ExportedHybridController(policy, threads=threads)
        return HybridController(HybridConfig(prior=loco_prior), threads=threads)
    if name == "wbt":
        from textop.control.wbt import ExportedWbtController, WbtController

        return ExportedWbtController(policy, threads=threads) if policy else WbtController(threads=threads)
    if name == "handover":
        from textop.control.handover import HandoverController
        from textop.control.standable import StandableController

        return HandoverController(make_controller("hybrid", threads=threads, loco_prior=loco_prior),
                                  StandableController(make_controller("wbt", policy, threads=threads)))  # fmt: skip
    raise ValueError(f"unknown controller {name!r}; choose from {CONTROLLERS}")


def _commit() -> str:
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, check=False).stdout.strip()  # fmt: skip
    except OSError:
        return ""


def _write_ranking_part(update: dict) -> Path:
    """The ranking file with the keys of ``update`` replaced and the rest (the other benchmark's part) kept."""
    from textop.motion.motion import atomic_write

    doc = json.loads(RANKING.read_text()) if RANKING.is_file() else {}
    doc.update(update)
    atomic_write(RANKING, lambda tmp: Path(tmp).write_text(json.dumps(doc, indent=1) + "\n"))
    return RANKING


def write_ranking(reports: dict, args) -> Path:
    """Rank controllers by Succ (then lower MPJPE) from `textop track eval` reports; what ``auto`` reads (with the
    executed commands of ``bench/robot.py --rank``, kept as they are)."""
    import sys

    rows = {}
    for name, rep in reports.items():
        o = rep["overall"]
        rows[name] = {"score": round(float(o["succ"]) - 1e-6 * float(o["mpjpe"]), 6), "succ": o["succ"],
                      "mpjpe": o["mpjpe"], "falls": o["falls"], "clips": o["clips"]}  # fmt: skip
    return _write_ranking_part({"command": "textop " + " ".join(sys.argv[1:]), "commit": _commit(), "dr": args.dr,
                                "window_s": args.window, "controllers": rows})  # fmt: skip


def write_executed_ranking(tables: dict, command: str, vocabulary: str, seeds: int) -> Path:
    """The executed-commands part of the ranking (``bench/robot.py --rank``): per controller the robot's share of
    the typed phrasings, its reference's, and the falls."""
    rows = {name: {"robot": round(t["all"]["robot"], 4), "reference": round(t["all"]["reference"], 4),
                   "falls": t["all"]["falls"]} for name, t in tables.items()}  # fmt: skip
    return _write_ranking_part({"executed": {"command": command, "commit": _commit(), "vocabulary": vocabulary,
                                             "seeds": seeds, "controllers": rows}})  # fmt: skip
