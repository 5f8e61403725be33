"""Run recording: commands, reference, robot states, latencies and events, crash-safe.

Layout of a run folder: ``config.json``; ``events.jsonl`` (one JSON object per line, flushed and
fsynced as it happens); ``chunks/NNNNNN.npz`` (per-tick arrays, each chunk written atomically every
``chunk_ticks``); ``recording.npz`` (all chunks merged, written on close). A crash loses at most the
ticks since the last chunk; ``load_recording`` reads the chunks when the merge never happened.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from textop.motion.motion import atomic_write


def _write_npz(path: Path, arrays: dict) -> None:
    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    atomic_write(path, write)


def write_json(path: Path, data) -> None:
    text = json.dumps(data, indent=2, default=str)
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


class Recorder:
    def __init__(self, run_dir, config: dict | None = None, chunk_ticks: int = 250):
        self.dir = Path(run_dir)
        (self.dir / "chunks").mkdir(parents=True, exist_ok=True)
        self.chunk_ticks = chunk_ticks
        self._rows: dict[str, list] = {}
        self._chunk = 0
        self._events = open(self.dir / "events.jsonl", "a", encoding="utf-8")
        self._t0 = time.monotonic()
        self.closed = False
        write_json(self.dir / "config.json", config or {})

    def event(self, kind: str, robot_s: float | None = None, **data) -> None:
        """One line of events.jsonl; ``wall_s``: wall clock since the recording started, ``robot_s``: robot
        (simulation) time, which runs slower than the wall clock on a busy machine."""
        rec = {"wall_s": round(time.monotonic() - self._t0, 4), "robot_s": robot_s, "kind": kind, **data}
        self._events.write(json.dumps(rec, default=str) + "\n")
        self._events.flush()
        os.fsync(self._events.fileno())

    def tick(self, **values) -> None:
        """One control tick: scalars or arrays, the same keys every tick."""
        if self._rows and values.keys() != self._rows.keys():
            missing = set(self._rows) ^ set(values)
            raise ValueError(f"recorder keys changed: {sorted(missing)}")
        for k, v in values.items():
            self._rows.setdefault(k, []).append(np.asarray(v))
        if len(next(iter(self._rows.values()))) >= self.chunk_ticks:
            self.flush()

    def flush(self) -> None:
        if not self._rows or not len(next(iter(self._rows.values()))):
            return
        arrays = {k: np.stack(v) for k, v in self._rows.items()}
        _write_npz(self.dir / "chunks" / f"{self._chunk:06d}.npz", arrays)
        self._chunk += 1
        self._rows = {k: [] for k in self._rows}

    def close(self) -> None:
        if self.closed:
            return
        self.flush()
        data = _merge_chunks(self.dir)
        if data:
            _write_npz(self.dir / "recording.npz", data)
        self._events.close()
        self.closed = True


def _merge_chunks(run_dir: Path) -> dict:
    chunks = sorted((run_dir / "chunks").glob("*.npz"))
    parts = []
    for c in chunks:
        with np.load(c) as z:
            parts.append({k: z[k] for k in z.files})
    if not parts:
        return {}
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def load_recording(run_dir) -> tuple[dict, list[dict], dict]:
    """(per-tick arrays, events, config) of a run folder, merged or (after a crash) from chunks."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"no run folder at {run_dir}")
    merged = run_dir / "recording.npz"
    if merged.exists():
        with np.load(merged) as z:
            data = {k: z[k] for k in z.files}
    else:
        data = _merge_chunks(run_dir)
    if not data:
        raise FileNotFoundError(f"{run_dir} holds no recorded ticks")
    events = []
    ev = run_dir / "events.jsonl"
    if ev.exists():
        for line in ev.read_text(encoding="utf-8").splitlines():
            try:
                events.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a crash
                break
    cfg_path = run_dir / "config.json"
    config = json.loads(cfg_path.read_text()) if cfg_path.exists() else {}
    return data, events, config
