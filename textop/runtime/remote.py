"""Two-machine mode: the generator served over ZeroMQ (REQ/REP) to the machine that runs the tracker.

Messages are JSON: ``{"op": "reset", "token", "initial": {root_pos, root_quat, dof_pos}, "seed"}`` and
``{"op": "step", "token", "text"}`` -> ``{"ok": true, "root_pos", "root_quat", "dof_pos", "ms"}`` or
``{"ok": false, "error"}``. The client turns timeouts into ConnectionError after rebuilding its socket
(REQ sockets cannot recover from a lost reply), so the next call reconnects by itself.
"""

from __future__ import annotations

import hmac
import json
import logging
import time
from types import SimpleNamespace

import numpy as np

from textop.motion.motion import Motion

log = logging.getLogger(__name__)


def _motion_to_msg(m: Motion) -> dict:
    return {"root_pos": m.root_pos.tolist(), "root_quat": m.root_quat.tolist(), "dof_pos": m.dof_pos.tolist()}


def _msg_to_motion(msg: dict, text: str = "") -> Motion:
    return Motion(fps=50.0, root_pos=np.array(msg["root_pos"]), root_quat=np.array(msg["root_quat"]),
                  dof_pos=np.array(msg["dof_pos"]), source="remote generator",
                  labels=[(0, len(msg["root_pos"]), text)] if text.strip() else [])  # fmt: skip


def parse_endpoint(address: str) -> str:
    """'HOST:PORT' or 'tcp://HOST:PORT' -> a ZeroMQ endpoint."""
    addr = address if "://" in address else f"tcp://{address}"
    host_port = addr.split("://", 1)[1]
    if ":" not in host_port:
        raise ValueError(f"expected HOST:PORT, got {address!r}")
    return addr


class GeneratorServer:
    """Answers reset/step requests with a local StreamingGenerator."""

    def __init__(self, generator, bind: str, token: str | None = None):
        import zmq

        from textop.runtime.api import check_token_policy

        endpoint = parse_endpoint(bind)
        check_token_policy(endpoint.split("://", 1)[1].rsplit(":", 1)[0], token)
        self.generator, self.token = generator, token
        self.ctx = zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.REP)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.bind(endpoint)
        self.endpoint = self.sock.getsockopt_string(zmq.LAST_ENDPOINT)
        self.requests = 0
        self._running = True

    def handle(self, raw: bytes) -> dict:
        try:
            req = json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError):
            return {"ok": False, "error": "request is not JSON"}
        if self.token and not hmac.compare_digest(str(req.get("token", "")).encode(), self.token.encode()):
            log.warning("refused a %r request: bad token", req.get("op"))
            return {"ok": False, "error": "bad token"}
        op = req.get("op")
        try:
            if op == "reset":
                init = req.get("initial")
                self.generator.reset(_msg_to_motion(init) if init else None, seed=req.get("seed"))
                return {"ok": True}
            if op == "step":
                from textop.runtime.commands import validate_text

                text = validate_text(req.get("text"))
                t0 = time.perf_counter()
                prim = self.generator.step(text)
                return {"ok": True, **_motion_to_msg(prim.motion), "ms": (time.perf_counter() - t0) * 1e3}
            if op == "ping":
                return {"ok": True}
        except Exception as e:  # report, keep serving
            return {"ok": False, "error": f"{type(e).__name__}: {e}"}
        return {"ok": False, "error": f"unknown op {op!r}"}

    def serve_forever(self, poll_ms: int = 200) -> None:
        import zmq

        log.info("generator serving on %s", self.endpoint)
        while self._running:
            if self.sock.poll(poll_ms, zmq.POLLIN):
                reply = self.handle(self.sock.recv())
                self.sock.send(json.dumps(reply).encode())
                self.requests += 1

    def stop(self) -> None:
        self._running = False

    def close(self) -> None:
        self.sock.close()


class RemoteGenerator:
    """Client with the StreamingGenerator interface (reset/step), for the tracker machine."""

    def __init__(self, address: str, token: str | None = None, timeout_s: float = 0.5):
        import zmq

        self.endpoint = parse_endpoint(address)
        self.token, self.timeout_ms = token, int(timeout_s * 1000)
        self.ctx = zmq.Context.instance()
        self.sock = None
        self._connect()

    def _connect(self) -> None:
        import zmq

        if self.sock is not None:
            self.sock.close(linger=0)
        self.sock = self.ctx.socket(zmq.REQ)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.connect(self.endpoint)

    def _call(self, req: dict) -> dict:
        import zmq

        req = {**req, "token": self.token or ""}
        self.sock.send(json.dumps(req).encode())
        if not self.sock.poll(self.timeout_ms, zmq.POLLIN):
            self._connect()
            raise ConnectionError(f"generator at {self.endpoint} did not answer within {self.timeout_ms} ms")
        reply = json.loads(self.sock.recv())
        if not reply.get("ok"):
            err = reply.get("error", "unknown error")
            if err == "bad token":
                raise PermissionError(f"generator at {self.endpoint} refused the token")
            raise RuntimeError(f"generator at {self.endpoint}: {err}")
        return reply

    def reset(self, initial: Motion | None = None, seed: int | None = None) -> None:
        self._call({"op": "reset", "initial": _motion_to_msg(initial) if initial is not None else None,
                    "seed": seed})  # fmt: skip

    def step(self, text: str):
        reply = self._call({"op": "step", "text": text})
        return SimpleNamespace(motion=_msg_to_motion(reply, text), ms=reply["ms"])

    def close(self) -> None:
        self.sock.close(linger=0)
