"""The ``helipad`` command: one entry point, one sub-command per capability.

Libraries log; only this module and the command modules print. A ``UsageError`` (or any
argparse error) prints one line ``helipad COMMAND: error: …`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from gcs.commands import COMMANDS
from gcs.errors import UsageError

__all__ = ["build_parser", "command_paths", "main", "plain"]


# The command modules' docstrings are their help; the markup they carry for the API docs
# (``literal``, :role:`target`) is not for a terminal.
_MARKUP = re.compile(r"``(.+?)``|:[a-z]+:`~?(.+?)`", re.S)


def plain(text: str) -> str:
    """``text`` without reStructuredText literals and roles (their contents stay)."""
    return _MARKUP.sub(lambda m: m.group(1) or m.group(2), text)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single line and exit status 2, and whose help
    is plain text."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")

    def format_help(self) -> str:
        return plain(super().format_help())


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with ``argv``, only the chosen command's module is imported (the others
    are listed by name and help), so ``helipad config init`` does not load the simulator.
    Without ``argv``, every command is complete."""
    parser = _Parser(
        prog="helipad",
        description="helipad-gcs: ground-control autonomy for small drones "
        "(grid-world learning study, SITL, vision, autonomy, MAVLink daemon).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    chosen = list(COMMANDS) if argv is None else [n for n in [_chosen(argv)] if n]
    for name in chosen:
        if name not in sub.choices:  # one module may add several commands
            command = COMMANDS[name]
            getattr(importlib.import_module(command.module), command.register)(sub)
    for name, command in COMMANDS.items():
        if name not in sub.choices:  # listed by name and help, not loaded
            sub.add_parser(name, help=command.help, add_help=False)
    for each in _walk(parser, ()):  # errors name the command they are about, as argparse's do
        each[1].set_defaults(helipad_prog=each[1].prog)
    return parser


def command_paths() -> list[tuple[str, ...]]:
    """The words of every command and action that has a parser of its own, in the order
    ``--help`` lists them: () is ``helipad`` itself, ("gridworld", "solve") an action."""
    return [words for words, _ in _walk(build_parser(), ())]


def _walk(
    parser: argparse.ArgumentParser, words: tuple[str, ...]
) -> list[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    found = [(words, parser)]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                found.extend(_walk(child, (*words, name)))
    return found


def _chosen(argv: Sequence[str]) -> str | None:
    """The command named on the command line (its first word that is not an option)."""
    for arg in argv:
        if not arg.startswith("-"):
            return arg if arg in COMMANDS else None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    _log_to_stderr()
    parser = build_parser(words)
    if words and all(w.startswith("-") for w in words) and not {"-h", "--help"} & set(words):
        parser.error(  # argparse would only say that a COMMAND is required
            f"unrecognized arguments: {' '.join(words)} (a COMMAND comes first; "
            "helipad --help lists them)"
        )
    args, extra = parser.parse_known_args(words)
    if extra:  # said by the command they were given to, as its own errors are
        owner = {each.prog: each for _, each in _walk(parser, ())}
        owner.get(args.helipad_prog, parser).error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        code: int = args.handler(args)
    except UsageError as exc:
        print(f"{getattr(args, 'helipad_prog', 'helipad')}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("helipad: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # ``helipad … | head``: the reader has all it wanted
        _quiet_stdout()
        return 141  # 128 + SIGPIPE, as a shell reports a command stopped by the pipe
    try:
        sys.stdout.flush()  # a pipe closed after the last write breaks here
    except BrokenPipeError:
        _quiet_stdout()
        return 141
    return code


class _Prefixed(logging.Handler):
    """Library warnings on stderr as one ``helipad: warning: …`` line each (the default
    last-resort handler would print them bare, as if they were a command's output)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = record.getMessage().replace("\n", " ")
            print(f"helipad: {record.levelname.lower()}: {text}", file=sys.stderr, flush=True)
        except Exception:  # a logging error must not end the command
            self.handleError(record)


def _log_to_stderr() -> None:
    root = logging.getLogger()
    if not any(isinstance(h, _Prefixed) for h in root.handlers):
        root.addHandler(_Prefixed(logging.WARNING))


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush stays silent."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
