"""What the robot executes: phrasings typed into one scripted run, judged on the simulated robot and, beside it,
on the reference it was given (the same judges as the generator's vocabulary benchmark, textop.eval.behaviour).

One run per seed types every phrasing in the file's order with a ``stand`` between them, as a person would in
one session (lock-step MuJoCo, the runtime's default controller unless told otherwise). A fall counts against the
command in which it happens; the robot is then stood up again at the start and the run goes on. A phrasing the
runtime refuses (not understood) fails for both the robot and the reference.

Used by ``bench/robot.py`` and by ``textop eval report`` ("executed commands").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from textop.eval.behaviour import JUDGES, Span
from textop.motion.motion import Motion

# Behaviours that stay in place: their robot travel is reported (it must not walk off a gap built earlier).
STATIONARY = ("still", "left_hand_up", "right_hand_up", "both_hands_up", "bow", "low")
# Gestures whose held wrist height is compared with the reference's, and which wrists (0 left, 1 right) count.
GESTURE_WRISTS = {"left_hand_up": (0,), "right_hand_up": (1,), "both_hands_up": (0, 1)}
HOLD_AFTER_S = 1.5  # a gesture is "held" from this long after its command started executing
RESPAWN_S = 1.0  # after a fall, the robot lies this long before it is stood up again


@dataclass
class Executed:
    """One phrasing of one seeded run."""

    behaviour: str
    phrase: str
    seed: int
    robot: bool  # the robot's motion passes the behaviour's judge
    reference: bool  # the reference's motion passes it
    fell: bool
    refused: bool
    seconds: float  # executed span judged
    robot_travel_m: float
    reference_travel_m: float
    wrist_error_m: float | None  # gestures: robot minus reference held wrist height (raised wrists' mean)


def schedule(rows: list[tuple[str, str]], seconds: float, gap: float) -> list[tuple[str, float]]:
    """The typed session: a stand, then each phrasing followed by a stand."""
    out = [("stand", gap)]
    for _, phrase in rows:
        out += [(phrase, seconds), ("stand", gap)]
    return out


def run_script(rows: list[tuple[str, str]], seed: int = 0, controller: str = "auto", seconds: float = 5.0,
               gap: float = 3.0, model: str | None = None,
               policy: str | None = None) -> tuple[list[Executed], dict]:  # fmt: skip
    """Type ``rows`` (behaviour, phrase) into one lock-step simulated run -> (one Executed per row, run summary
    with ``falls``: every fall, the stands between the phrasings included)."""
    from textop.runtime.app import RunOptions, Session

    session = Session(RunOptions(realtime=False, headless=True, seed=seed, controller=controller, model=model,
                                 policy=policy, respawn_s=RESPAWN_S))  # fmt: skip
    session.schedule = schedule(rows, seconds, gap)
    ticks: dict[str, list] = {k: [] for k in ("seq", "fallen", "robot_pos", "robot_quat", "robot_dof", "ref_pos",
                                              "ref_quat", "ref_dof")}  # fmt: skip

    falls: list[dict] = []  # every fall of the run, gaps included: (robot time, the command it happened under)

    def record(info: dict) -> None:
        state, ref = info["state"], info["ref"]
        fallen = session.robot.tripped is not None
        if fallen and not (ticks["fallen"] and ticks["fallen"][-1]):
            falls.append({"time": round(info["time"], 2), "text": ref.texts[0] if ref.texts else ""})
        ticks["seq"].append(ref.seqs[0] if ref.seqs else -1)
        ticks["fallen"].append(fallen)
        ticks["robot_pos"].append(state.root_pos)
        ticks["robot_quat"].append(state.base_quat)
        ticks["robot_dof"].append(state.dof_pos)
        ticks["ref_pos"].append(ref.root_pos[0])
        ticks["ref_quat"].append(ref.root_quat[0])
        ticks["ref_dof"].append(ref.dof_pos[0])

    session.loop.hooks.append(record)
    summary = session.run()
    summary["falls"] = falls
    arr = {k: np.asarray(v) for k, v in ticks.items()}
    robot = Motion(fps=50.0, root_pos=arr["robot_pos"], root_quat=arr["robot_quat"], dof_pos=arr["robot_dof"])
    ref = Motion(fps=50.0, root_pos=arr["ref_pos"], root_quat=arr["ref_quat"], dof_pos=arr["ref_dof"])
    # The script's commands in order: accepted ones carry a seq; refused ones an event of their own.
    typed = [e for e in session.events if e.get("source") == "script" and e["kind"] in ("command", "command_refused")]
    typed = typed[1:]  # the opening stand
    out = []
    for i, (behaviour, phrase) in enumerate(rows):
        event = typed[2 * i] if 2 * i < len(typed) else None
        if event is None or event["kind"] == "command_refused":  # not understood, or typed while fallen
            fallen = event is not None and "robot is stopped" in event.get("error", "")
            out.append(Executed(behaviour, phrase, seed, False, False, fallen, not fallen, 0.0, 0.0, 0.0, None))
            continue
        frames = np.flatnonzero(arr["seq"] == event["seq"])
        out.append(judge_span(behaviour, phrase, seed, robot, ref, frames, arr["fallen"]))
    return out, summary


def judge_span(behaviour: str, phrase: str, seed: int, robot: Motion, ref: Motion, frames: np.ndarray,
               fallen: np.ndarray) -> Executed:  # fmt: skip
    """Judge the frames a command executed (its reference frames' seq) on the robot and on the reference."""
    if len(frames) < 2:
        return Executed(behaviour, phrase, seed, False, False, bool(fallen[frames].any()), False, 0.0, 0.0, 0.0, None)
    start, end = int(frames[0]), int(frames[-1]) + 1
    fell = bool(fallen[start:end].any())
    spans = [Span.of(m, start, end) for m in (robot, ref)]
    travel = [float(np.hypot(s.forward, s.left)) for s in spans]
    wrist = None
    if behaviour in GESTURE_WRISTS:
        held = slice(min(int(HOLD_AFTER_S * 50), end - start - 1), None)
        side = list(GESTURE_WRISTS[behaviour])
        wrist = float(spans[0].wrists[held][:, side].mean() - spans[1].wrists[held][:, side].mean())
    return Executed(behaviour, phrase, seed, robot=not fell and bool(JUDGES[behaviour](spans[0])),
                    reference=bool(JUDGES[behaviour](spans[1])), fell=fell, refused=False,
                    seconds=(end - start - 1) / 50.0, robot_travel_m=travel[0], reference_travel_m=travel[1],
                    wrist_error_m=wrist)  # fmt: skip


def table(results: list[Executed]) -> dict[str, dict]:
    """Per behaviour (and "all"): robot %, reference %, falls, stationary travel, gesture wrist error."""
    rows = {}
    groups: dict[str, list[Executed]] = {}
    for r in results:
        groups.setdefault(r.behaviour, []).append(r)
    for name, rs in [*groups.items(), ("all", results)]:
        still = [r.robot_travel_m for r in rs if r.behaviour in STATIONARY and not r.refused]
        wrists = [r.wrist_error_m for r in rs if r.wrist_error_m is not None]
        rows[name] = {
            "n": len(rs), "robot": float(np.mean([r.robot for r in rs])),
            "reference": float(np.mean([r.reference for r in rs])), "falls": int(sum(r.fell for r in rs)),
            "refused": int(sum(r.refused for r in rs)),
            "travel_median_m": float(np.median(still)) if still else None,
            "travel_max_m": float(np.max(still)) if still else None,
            "wrist_error_median_m": float(np.median(wrists)) if wrists else None,
            "wrist_abs_error_median_m": float(np.median(np.abs(wrists))) if wrists else None,
        }  # fmt: skip
    return rows


def format_table(rows: dict[str, dict]) -> str:
    """The table a person reads (bench/robot.py prints it; the report renders the same rows)."""

    def cell(v, fmt):
        return "-" if v is None else format(v, fmt)

    lines = [f"  {'behaviour':14s} {'n':>4} {'robot':>7} {'ref':>7} {'falls':>5} {'refused':>7} "
             f"{'travel med/max m':>17} {'wrist err m':>11}"]  # fmt: skip
    for name, r in rows.items():
        travel = f"{cell(r['travel_median_m'], '.2f')}/{cell(r['travel_max_m'], '.2f')}"
        lines.append(f"  {name:14s} {r['n']:4d} {r['robot']:7.1%} {r['reference']:7.1%} {r['falls']:5d} "
                     f"{r['refused']:7d} {travel:>17} {cell(r['wrist_error_median_m'], '+.3f'):>11}")  # fmt: skip
    return "\n".join(lines)


def as_dicts(results: list[Executed]) -> list[dict]:
    return [asdict(r) for r in results]
