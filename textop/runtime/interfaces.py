"""How commands reach a run besides its script: the web page, the HTTP API and the stdin prompt."""

from __future__ import annotations

import logging
import sys
import threading

from textop.runtime.ports import PortError, claim_port

log = logging.getLogger("textop.runtime.app")


class Interfaces:
    """The Session's interface part (a mixin: the servers submit to the session's board and call its e-stop,
    release and status)."""

    def start_interfaces(self) -> None:
        opts = self.opts
        # Both ports checked before either server starts: a taken port is a one-line error, nothing half up.
        if opts.web:
            opts.port = claim_port(opts.host, opts.port, "--port")
        if opts.api_port is not None:
            opts.api_port = claim_port(opts.host, opts.api_port, "--api-port")
            if opts.web and opts.api_port == opts.port:
                raise PortError(f"--api-port {opts.api_port} is the web page's --port; choose another")
        if opts.web:
            from textop.runtime.web import QUICK_COMMANDS, WebUI

            self.ui = WebUI(self.board, host=opts.host, port=opts.port,
                            quick_commands=opts.quick_commands or QUICK_COMMANDS,
                            on_estop=self.robot.estop, on_stop=self.loop.stop, fps=opts.ui_fps,
                            on_release=self.release)  # fmt: skip
            self.loop.hooks.append(self.ui.hook)
            log.info("web page: %s", self.ui.url)
        if opts.api_port is not None:
            from textop.runtime.api import ApiServer

            self.api = ApiServer(self.board, host=opts.host, port=opts.api_port, token=opts.token,
                                 status=self.status, estop=self.robot.estop, release=self.release).start()  # fmt: skip
        if not opts.headless and sys.stdin is not None and sys.stdin.isatty():
            threading.Thread(target=self._prompt, name="stdin", daemon=True).start()

    def status(self) -> dict:
        return {"buffer": self.buffer.stats(), "loop": self.loop.stats.summary(),
                "command": self.board.current().text,
                "safety": self.robot.tripped.reason if self.robot.tripped else "ok"}  # fmt: skip

    def _prompt(self) -> None:
        """Interactive stdin: each line is a command; 'q' stops, 'e' is an e-stop."""
        print("type a command and Enter (e = e-stop, q = quit)", flush=True)
        for line in sys.stdin:
            line = line.strip()
            if line in ("q", "quit", "exit"):
                self.loop.stop()
                return
            if line in ("e", "estop"):
                self.robot.estop("keyboard")
                continue
            if line:
                self.submit(line, "stdin")
