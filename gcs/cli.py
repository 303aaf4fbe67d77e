"""The ``helipad`` command: one entry point, one sub-command per capability.

Libraries log; only this module and the command modules print. A ``UsageError`` (or any
argparse error) prints one line ``helipad: error: …`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from gcs.commands import (
    autonomy_compare,
    autonomy_evaluate,
    autonomy_train,
    config,
    fly,
    gridworld,
    report,
    run,
    sitl,
    vision,
)
from gcs.errors import UsageError

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="helipad",
        description="helipad-gcs: ground-control autonomy for small drones "
        "(grid-world learning study, SITL, vision, autonomy, MAVLink daemon).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    gridworld.register(sub)
    sitl.register(sub)
    vision.register(sub)
    autonomy_train.register(sub)
    autonomy_evaluate.register(sub)
    autonomy_compare.register(sub)
    config.register(sub)
    report.register(sub)
    run.register(sub)
    fly.register(sub)
    fly.register_teleop(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.handler(args)
    except UsageError as exc:
        print(f"helipad: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("helipad: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
