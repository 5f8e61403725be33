"""Stopping and standing up again: a safety trip blocks commands; Release (page, API) or a respawn after a fall
(``--respawn-s``, simulation only) puts robot, reference and controller back at the standing start."""

from __future__ import annotations

import logging

from textop.motion.default_pose import default_pose_motion
from textop.runtime.commands import CommandError

log = logging.getLogger("textop.runtime.app")


class Recovery:
    """The Session's e-stop/release/respawn part (a mixin: it drives the session's sim, buffer, robot, board and
    controller between two ticks of the loop thread)."""

    def _block_commands(self, trip) -> None:
        how = ("press Release on the page or POST /release to stand it up again" if self.sim is not None else
               "restart the run to re-arm the robot (it stands up through the start ramp)")  # fmt: skip
        self.board.blocked = f"the robot is stopped ({trip.reason}: {trip.detail}); {how}"

    def release(self) -> None:
        """Release an e-stop (or any trip): in simulation the robot is stood up at the start and commands are
        accepted again (between two ticks); a real robot is re-armed only by restarting the run."""
        if self.robot.tripped is None:
            raise CommandError("the robot is not stopped; nothing to release")
        if self.sim is None:
            raise CommandError("a real robot is re-armed by restarting the run (it stands up through the start ramp)")
        self._release_requested = True

    def _maybe_release(self, info: dict) -> None:
        if self._release_requested:
            self._release_requested = False
            self._stand_up_again(info, "release")

    def _fell(self, trip) -> None:
        if trip.reason == "fall":
            self._respawn_at = self.loop.stats.ticks / self.loop.config.fps + self.opts.respawn_s

    def _maybe_respawn(self, info: dict) -> None:
        """Between two ticks of the loop thread: robot, reference and tracker back to the standing start."""
        if self._respawn_at is None or info["time"] < self._respawn_at:
            return
        self._respawn_at = None
        self._stand_up_again(info, "respawn")
        log.warning("respawned the simulated robot standing at the start (%.1f s after the fall)", self.opts.respawn_s)

    def _stand_up_again(self, info: dict, why: str) -> None:
        """Sim only, between two ticks: robot, reference and controller back to the standing start, "stand"."""
        self.sim.reset()
        self.buffer.reset(default_pose_motion(3), text="stand")
        self.robot.rearm()
        self.board.blocked = None
        state = self.robot.read_state()
        if self.loop.anchor is not None:
            self.loop.anchor.reset()
        self.controller.reset(state, self.loop.reference(state))
        self.submit("stand", why)
        self.event(why, time=info["time"])
