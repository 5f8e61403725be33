"""`textop` command: one parser, subcommands registered by one small module per area."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

# Each module defines register(subparsers); its commands set `func(args) -> int`.
AREAS = (
    "textop.cli.motion",
    "textop.cli.retarget",
    "textop.cli.data",
    "textop.cli.gen",
    "textop.cli.track",
    "textop.cli.run",
    "textop.cli.eval",
)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("textop")
    except PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="textop", description="Real-time text-driven control of the Unitree G1.")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--version", action="version", version=f"textop {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in AREAS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from textop.motion.render import default_gl

    default_gl()  # before anything imports mujoco
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )
    logging.getLogger("OpenGL").setLevel(logging.WARNING)
    from textop.errors import TextopError

    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        logging.getLogger("textop").warning("interrupted")
        return 130
    except (TextopError, OSError, ValueError) as e:  # the one place errors meet the user: a line, no traceback
        log = logging.getLogger(f"textop.{args.command}")
        log.error("%s", e, exc_info=args.verbose)
        return getattr(e, "exit_code", 1)


if __name__ == "__main__":
    sys.exit(main())
