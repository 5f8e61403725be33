"""A small HTTP API so other programs can drive the robot: POST /command, POST /estop, GET /status.

Bound to 127.0.0.1 by default. Binding beyond loopback requires a token, sent as
``Authorization: Bearer TOKEN`` (or ``"token"`` in the JSON body); requests without it get 401.
"""

from __future__ import annotations

import hmac
import ipaddress
import json
import logging
import threading
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from textop.runtime.commands import CommandBoard, CommandError

log = logging.getLogger(__name__)
MAX_BODY = 4096


def is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_token_policy(host: str, token: str | None) -> None:
    if not is_loopback(host) and not token:
        raise ValueError(f"binding to {host!r} (beyond loopback) needs a token: pass --token")


class ApiServer:
    def __init__(self, board: CommandBoard, host: str = "127.0.0.1", port: int = 8090, token: str | None = None,
                 status: Callable[[], dict] | None = None, estop: Callable[[str], None] | None = None,
                 release: Callable[[], None] | None = None):  # fmt: skip
        check_token_policy(host, token)
        self.board, self.token = board, token
        self.status = status or (lambda: {})
        self.estop = estop or (lambda reason: None)
        self.release = release
        api = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, fmt, *args):  # route through logging, quietly
                log.debug("%s %s", self.address_string(), fmt % args)

            def _reply(self, code: int, body: dict) -> None:
                data = json.dumps(body, default=str).encode()
                self.send_response(code)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def _authorised(self, body: dict) -> bool:
                if not api.token:
                    return True
                header = self.headers.get("Authorization", "")
                given = header[7:] if header.startswith("Bearer ") else str(body.get("token", ""))
                return hmac.compare_digest(given.encode(), api.token.encode())

            def _body(self) -> dict | None:
                n = int(self.headers.get("Content-Length") or 0)
                if n > MAX_BODY:
                    self._reply(413, {"error": f"request body too large (> {MAX_BODY} bytes)"})
                    return None
                try:
                    body = json.loads(self.rfile.read(n) or b"{}")
                except (json.JSONDecodeError, UnicodeDecodeError):
                    self._reply(400, {"error": 'body must be JSON, e.g. {"text": "walk forward"}'})
                    return None
                if not isinstance(body, dict):
                    self._reply(400, {"error": "body must be a JSON object"})
                    return None
                return body

            def do_GET(self):
                if not self._authorised({}):
                    return self._reply(401, {"error": "missing or wrong token"})
                if self.path.rstrip("/") == "/status":
                    return self._reply(200, api.status())
                self._reply(404, {"error": f"no such endpoint {self.path}; try /status, /command, /estop"})

            def do_POST(self):
                body = self._body()
                if body is None:
                    return
                if not self._authorised(body):
                    log.warning("refused %s %s from %s: bad token", self.command, self.path, self.address_string())
                    return self._reply(401, {"error": "missing or wrong token"})
                path = self.path.rstrip("/")
                if path == "/command":
                    try:
                        if "text" not in body:
                            got = ", ".join(repr(k)[:40] for k in body if k != "token") or "no fields"
                            raise CommandError(f'missing field "text" (got {got}); send {{"text": "walk forward"}}')
                        cmd = api.board.submit(body.get("text"), source="api")
                    except CommandError as e:
                        return self._reply(400, {"error": str(e)})
                    return self._reply(
                        200,
                        {
                            "ok": True,
                            "seq": cmd.seq,
                            "text": cmd.text,
                            "understood_as": cmd.understood_as,
                            "similarity": cmd.similarity,
                        },
                    )
                if path == "/estop":
                    api.estop("api")
                    return self._reply(200, {"ok": True, "stopped": True,
                                             "release": "POST /release (simulation) or restart the run"})  # fmt: skip
                if path == "/release":
                    try:
                        if api.release is None:
                            raise CommandError("this run cannot release a stop over the API")
                        api.release()
                    except CommandError as e:
                        return self._reply(409, {"error": str(e)})
                    return self._reply(200, {"ok": True})
                self._reply(404, {"error": f"no such endpoint {self.path}"})

        self.httpd = ThreadingHTTPServer((host, port), Handler)
        self.httpd.daemon_threads = True
        self.address = self.httpd.server_address
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="api", daemon=True)

    def start(self) -> ApiServer:
        self._thread.start()
        log.info('command API on http://%s:%d (POST /command {"text": ...})', *self.address[:2])
        return self

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
