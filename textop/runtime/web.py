"""The web page of the demo (viser): the G1 in 3D with its reference as a ghost, a command box,
quick-command buttons, the command timeline, live latency/buffer figures, e-stop and stop buttons.

viser serves its client from the wheel (no CDN) and has no authentication: it binds 127.0.0.1 unless
told otherwise; expose it beyond loopback only through a tunnel you trust.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from textop.runtime.commands import CommandBoard, CommandError

log = logging.getLogger(__name__)

# What the bundled generator and the default (hybrid) controller do: no run (the prior tops out near 0.55 m/s),
# no dance, kick or jump (the hybrid's legs are the walking policy's).
QUICK_COMMANDS = ("stand", "walk forward", "walk backward", "turn left", "turn right", "wave left hand",
                  "wave right hand", "wave both hands", "raise both hands")  # fmt: skip


class WebUI:
    def __init__(self, board: CommandBoard, host: str = "127.0.0.1", port: int = 8080,
                 quick_commands: Sequence[str] = QUICK_COMMANDS, on_estop: Callable[[str], None] | None = None,
                 on_stop: Callable[[], None] | None = None, fps: float = 20.0,
                 on_release: Callable[[], None] | None = None):  # fmt: skip
        import mujoco
        import viser
        from mjviser import ViserMujocoScene

        from textop.motion.render import scene_spec

        if host not in ("127.0.0.1", "localhost", "::1"):
            log.warning("web UI bound to %s: viser has no authentication, anyone who reaches it can command", host)
        self.board = board
        self.on_estop = on_estop or (lambda reason: None)
        self.on_stop = on_stop or (lambda: None)
        self.on_release = on_release
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        self.model = scene_spec(ghost=True).compile()
        self.data = mujoco.MjData(self.model)
        self.scene = ViserMujocoScene(self.server, self.model, num_envs=1)
        self._latest: tuple | None = None
        self._stats: dict = {}
        self._lock = threading.Lock()
        self._running = True
        self._period = 1.0 / fps
        self._build_gui(quick_commands)

        @self.server.on_client_connect
        def _(client) -> None:  # a view of the robot from its front-left, at a comfortable distance
            client.camera.position = (2.2, 2.2, 1.4)
            client.camera.look_at = (0.0, 0.0, 0.7)

        self._thread = threading.Thread(target=self._loop, name="web-ui", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    # ------------------------------------------------------------------ GUI
    def _build_gui(self, quick: Sequence[str]) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=True)
        with gui.add_folder("Command"):
            self.text_box = gui.add_text("Text", initial_value="walk forward")
            self.send_button = gui.add_button("Send", icon=None)
            self.message = gui.add_markdown("Type a command and press **Send**.")
        self.send_button.on_click(lambda _: self.submit(self.text_box.value, "web"))
        with gui.add_folder("Quick commands"):
            for text in quick:
                button = gui.add_button(text)
                button.on_click(lambda _, t=text: self.submit(t, "web-quick"))
        with gui.add_folder("Safety"):
            self.safety_md = gui.add_markdown("Robot **running**.")
            self.estop_button = gui.add_button("E-STOP (damping)", color="red")
            self.release_button = gui.add_button("Release (stand up again)", color="green")
            self.stop_button = gui.add_button("Stop run")
        self.estop_button.on_click(lambda _: self.on_estop("web e-stop"))
        self.release_button.on_click(lambda _: self.release())
        self.stop_button.on_click(lambda _: self.on_stop())
        with gui.add_folder("Status"):
            gui.add_markdown("**Robot**: grey (simulated G1) · **Reference**: translucent blue ghost (what the "
                             "generator asked for)")  # fmt: skip
            self.status_md = gui.add_markdown("starting...")
        with gui.add_folder("Timeline"):
            self.timeline_md = gui.add_markdown("")

    def release(self) -> None:
        try:
            if self.on_release is None:
                raise CommandError("this run cannot release a stop from the page")
            self.on_release()
            self.message.content = "Releasing: the robot stands up at the start."
        except CommandError as e:
            self.message.content = f"**Not released:** {e}"

    def submit(self, text: str, source: str) -> None:
        try:
            cmd = self.board.submit(text, source=source)
        except CommandError as e:
            self.message.content = f"**Refused:** {e}"
            log.error("web command refused: %s", e)
            return
        said = f" — understood as **{cmd.understood_as}** ({cmd.similarity:.2f})" if (
            cmd.understood_as and cmd.understood_as != cmd.text) else ""  # fmt: skip
        self.message.content = f"Sent **{cmd.text}** (#{cmd.seq}){said}"

    # ------------------------------------------------------------------ updates
    def hook(self, info: dict) -> None:
        """ControlLoop tick hook: keep the latest robot/reference pose and figures (cheap)."""
        state, ref = info["state"], info["ref"]
        root = state.root_pos if state.root_pos is not None else np.array([0.0, 0.0, 0.76])
        robot_q = np.concatenate([root, state.base_quat, state.dof_pos])
        ref_q = np.concatenate([ref.root_pos[0], ref.root_quat[0], ref.dof_pos[0]])
        with self._lock:
            self._latest = (robot_q, ref_q)

    def set_stats(self, stats: dict) -> None:
        with self._lock:
            self._stats = dict(stats)

    def _loop(self) -> None:
        import mujoco

        while self._running:
            t0 = time.perf_counter()
            with self._lock:
                latest, stats = self._latest, self._stats
            if latest is not None:
                self.data.qpos[:36], self.data.qpos[36:72] = latest
                mujoco.mj_kinematics(self.model, self.data)
                self.scene.update_from_mjdata(self.data)
            self.status_md.content = _status_markdown(stats)
            stopped = stats.get("stopped")
            self.safety_md.content = (f"## STOPPED\n{stopped}" if stopped else "Robot **running**. E-STOP puts it in "
                                      "damping mode; Release stands it up again (simulation).")  # fmt: skip
            self.timeline_md.content = _timeline_markdown(self.board)
            time.sleep(max(0.0, self._period - (time.perf_counter() - t0)))

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2)
        self.server.stop()


def _status_markdown(s: dict) -> str:
    if not s:
        return "waiting for the first tick..."
    rows = [
        ("time", f"{s.get('time', 0):.1f} s"),
        ("tracker step", f"{s.get('tracker_ms', float('nan')):.2f} ms"),
        ("generator step", f"{s.get('generator_ms', float('nan')):.1f} ms"),
        ("buffer ahead", f"{s.get('ahead', 0)} frames"),
        ("underruns", str(s.get("underruns", 0))),
        ("last onset", f"{s.get('onset_s', float('nan')):.2f} s"),
        ("safety", s.get("safety", "ok")),
    ]
    rtf = s.get("realtime_factor", float("nan"))
    if rtf == rtf:  # not NaN
        slow = rtf < 0.95 and s.get("realtime", True)
        rows.insert(1, ("speed", f"**running at {rtf:.2f}x real time** (busy machine: the run slows, the physics "
                                 "stays exact)" if slow else f"{rtf:.2f}x real time"))  # fmt: skip
    return "\n".join(["| | |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows])


def _timeline_markdown(board: CommandBoard, n: int = 8) -> str:
    hist = board.history[-n:]
    t0 = board.history[0].submitted
    return "\n".join(f"- `{c.submitted - t0:6.1f} s` **{c.text}** ({c.source})" for c in reversed(hist))
