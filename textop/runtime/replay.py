"""Replay a recorded run: the robot and its reference as Motions, a video with the reference as a ghost."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from textop.motion.motion import Motion
from textop.runtime.recorder import load_recording

RECORD_KEYS = ("t", "ref_root_pos", "ref_root_quat", "ref_dof_pos", "robot_root_pos", "robot_root_quat",
               "robot_dof_pos", "robot_dof_vel", "target_q", "tracker_ms", "ahead", "synthetic", "seq")  # fmt: skip


def recording_row(info: dict) -> dict:
    """One recorder row from a ControlLoop tick (see ControlLoop.run)."""
    state, ref, cmd = info["state"], info["ref"], info["command"]
    root = state.root_pos if state.root_pos is not None else np.full(3, np.nan)
    return {
        "t": info["time"], "ref_root_pos": ref.root_pos[0], "ref_root_quat": ref.root_quat[0],
        "ref_dof_pos": ref.dof_pos[0], "robot_root_pos": root, "robot_root_quat": state.base_quat,
        "robot_dof_pos": state.dof_pos, "robot_dof_vel": state.dof_vel, "target_q": cmd.q,
        "tracker_ms": info["tracker_ms"], "ahead": info["buffer"]["ahead"], "synthetic": bool(ref.synthetic[0]),
        "seq": ref.seqs[0],
    }  # fmt: skip


def _labels(data: dict, events: list[dict]) -> list[tuple[int, int, str]]:
    """Frame spans of each command, from the per-tick command sequence numbers."""
    texts = {e["seq"]: e["text"] for e in events if e.get("kind") == "command" and "seq" in e}
    seq = data["seq"]
    labels, start = [], 0
    for i in range(1, len(seq) + 1):
        if i == len(seq) or seq[i] != seq[start]:
            text = texts.get(int(seq[start]), "")
            if text:
                labels.append((start, i, text))
            start = i
    return labels


def recorded_motions(run_dir) -> tuple[Motion, Motion]:
    """(robot, reference) Motions of a recorded simulated run (robot root position must be known)."""
    data, events, _ = load_recording(run_dir)
    if np.isnan(data["robot_root_pos"]).any():
        raise ValueError(f"{run_dir}: the robot's root position was not recorded (real robot): no replay video")
    labels = _labels(data, events)
    robot = Motion(fps=50.0, root_pos=data["robot_root_pos"], root_quat=data["robot_root_quat"],
                   dof_pos=data["robot_dof_pos"], labels=labels, source=f"{run_dir} (robot)")  # fmt: skip
    ref = Motion(fps=50.0, root_pos=data["ref_root_pos"], root_quat=data["ref_root_quat"],
                 dof_pos=data["ref_dof_pos"], labels=labels, source=f"{run_dir} (reference)")  # fmt: skip
    return robot, ref


def command_table(run_dir) -> list[dict]:
    """Per command span of a simulated recording, what the reference asked and what the robot did: wrist
    heights above the pelvis (L, R; mean over the span), root travel, arm joint error, and the share of the
    reference's arm movement (away from the default pose) the robot reproduced."""
    from textop.robot import ARM_JOINTS, DEFAULT_DOF_POS, wrist_heights

    robot, ref = recorded_motions(run_dir)
    arms = np.flatnonzero(ARM_JOINTS)
    zr, zg = (wrist_heights(m.root_pos, m.root_quat, m.dof_pos) for m in (robot, ref))
    rows = []
    for s, e, text in robot.labels:
        qa, qr = robot.dof_pos[s:e, arms], ref.dof_pos[s:e, arms]
        moved = np.abs(qr - DEFAULT_DOF_POS[arms]).mean()
        travel = [float(np.linalg.norm(m.root_pos[e - 1, :2] - m.root_pos[s, :2])) for m in (ref, robot)]
        rows.append({
            "text": text, "start_s": s / 50.0, "seconds": (e - s) / 50.0,
            "ref_wrist_z": np.round(zg[s:e].mean(0), 3).tolist(),
            "robot_wrist_z": np.round(zr[s:e].mean(0), 3).tolist(),
            "ref_travel_m": round(travel[0], 3), "robot_travel_m": round(travel[1], 3),
            "arm_error_rad": round(float(np.abs(qa - qr).mean()), 3),
            "arm_motion_kept": round(float(np.abs(qa - DEFAULT_DOF_POS[arms]).mean() / max(moved, 1e-6)), 2),
        })  # fmt: skip
    return rows


def replay_video(run_dir, out, width: int = 640, height: int = 480, fps: float = 25.0) -> Path:
    from textop.motion.render import render_motion

    robot, ref = recorded_motions(run_dir)
    return render_motion(robot, out, width, height, fps=fps, ghost=ref)


def replay_sheet(run_dir, out, frames: int = 12, cols: int = 4) -> Path:
    """Contact sheet of a recorded run: the robot with its reference as a ghost, each frame stamped with time
    and command."""
    from textop.motion.render import render_sheet
    from textop.runtime.recorder import load_recording

    robot, ref = recorded_motions(run_dir)
    data, events, _ = load_recording(run_dir)
    texts = {e["seq"]: e["text"] for e in events if e["kind"] == "command"}
    captions = [texts.get(int(q), "") for q in data["seq"]]
    return render_sheet(robot, out, frames=frames, cols=cols, ghost=ref, captions=captions)
