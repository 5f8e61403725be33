"""What a run reports: its summary (summary.json in the run folder, and the text a person reads at the end)
and the live real-time factor."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def summary_text(summary: dict) -> str:
    """The end-of-run summary a person reads (the JSON is summary.json in the run folder)."""
    falls = [t for t in summary["safety_trips"] if t["reason"] == "fall"]
    trips = ", ".join(f"{t['reason']} at {t['time']:.1f} s" for t in summary["safety_trips"]) or "none"
    onsets = summary.get("onset_s") or []
    buf = summary["buffer"]
    lines = [
        f"run summary ({summary.get('controller')} controller): {summary['ticks'] / 50.0:.1f} s of robot time"
        + (f" in {summary['wall_s']:.1f} s of wall time ({summary['realtime_factor']:.2f}x real time)"
           if summary.get("realtime_factor") else "") + f", {len(falls)} fall(s); safety trips: {trips}",
        f"  robot travelled {summary.get('robot_travel_m', 0.0):.2f} m; "
        f"lowest pelvis {summary['min_pelvis_height_m']} m",
        "  command -> motion onset: " + (f"mean {np.mean(onsets):.2f} s, max {np.max(onsets):.2f} s over "
                                           f"{len(onsets)} command(s)" if onsets else "none measured"),
        f"  buffer: {buf['underruns']} underrun(s), {buf['synthetic_frames']} synthetic frame(s); late ticks "
        f"{summary['overruns']}",
        f"  generator {summary['generator_ms_mean']:.1f} ms/primitive (p99 {summary['generator_ms_p99']:.1f}); "
        f"controller {summary['tracker_ms_mean']:.2f} ms/tick (p99 {summary['tracker_ms_p99']:.2f})",
    ]  # fmt: skip
    return "\n".join(lines)


class RunReport:
    """The Session's reporting part (a mixin: it reads the session's loop, worker, buffer, robot and events)."""

    def realtime_factor(self) -> float:
        """Robot seconds per wall second over the last ~2 s (1 = real time; < 1: the machine is too busy)."""
        if len(self._clock) < 2:
            return float("nan")
        (w0, t0), (w1, t1) = self._clock[0], self._clock[-1]
        return (t1 - t0) / max(w1 - w0, 1e-9)

    def summary(self, stats) -> dict:
        ms = self.worker.step_ms
        wall = getattr(self, "wall_s", float("nan"))
        out = {
            "controller": self.controller_name,
            "max_speed": self.max_speed,
            "speed_limited_s": self.worker.governor.limited_frames / self.loop.config.fps
            if self.worker.governor is not None
            else 0.0,
            "wall_s": round(wall, 2),  # wall clock; every other time here is robot (simulation) time
            "realtime_factor": round(stats.ticks / self.loop.config.fps / max(wall, 1e-9), 3)
            if self.opts.realtime
            else None,
            **stats.summary(),
            "generator_ms_mean": float(np.mean(ms)) if ms else float("nan"),
            "generator_ms_p99": float(np.percentile(ms, 99)) if ms else float("nan"),
            "buffer": self.buffer.stats(),
            "min_pelvis_height_m": None if not np.isfinite(self.min_pelvis) else round(self.min_pelvis, 3),
            "robot_travel_m": round(self.travel_m, 3),
            "safety_trips": [vars(t) for t in self.robot.stats.trips],
            "commands": [e for e in self.events if e["kind"] == "command"],
        }
        if self.opts.record:
            from textop.runtime.recorder import write_json

            write_json(Path(self.opts.record) / "summary.json", out)
        return out
