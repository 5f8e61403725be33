"""Claiming the web page's and the API's ports before any server starts: a taken port is one clear error."""

from __future__ import annotations

from textop.errors import TextopError


class PortError(TextopError, OSError):
    pass


def claim_port(host: str, port: int, flag: str) -> int:
    """``port`` if it can be bound on ``host`` (0: any free one, returned); PortError naming the flag if not."""
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as e:
            raise PortError(f"{flag} {port}: cannot listen on {host}:{port} ({e.strerror or e}); another program "
                            f"(an earlier demo?) holds it: stop it, or pass {flag} N, or {flag} 0 for any free "
                            "port") from None  # fmt: skip
        return s.getsockname()[1]
