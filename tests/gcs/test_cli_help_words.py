"""Every ``--help`` reads as plain text a newcomer can use: no reStructuredText markup from
the docstrings it is made of, and every option says what it does."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile

import pytest

from gcs.cli import build_parser, command_paths, plain

_MARKUP = re.compile(r"``|:[a-z]+:`")


def _parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    found: list[tuple[str, argparse.ArgumentParser]] = []

    def walk(parser: argparse.ArgumentParser, words: tuple[str, ...]) -> None:
        found.append((" ".join(("helipad", *words)), parser))
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    walk(child, (*words, name))

    walk(build_parser(), ())
    return found


PARSERS = _parsers()
IDS = [name for name, _ in PARSERS]


@pytest.mark.parametrize(("name", "parser"), PARSERS, ids=IDS)
def test_the_help_has_no_markup(name: str, parser: argparse.ArgumentParser) -> None:
    text = parser.format_help()
    assert not _MARKUP.search(text), f"{name} --help: {_MARKUP.findall(text)}"


@pytest.mark.parametrize(("name", "parser"), PARSERS, ids=IDS)
def test_every_option_says_what_it_does(name: str, parser: argparse.ArgumentParser) -> None:
    silent = [
        "/".join(a.option_strings) or a.dest
        for a in parser._actions
        if not isinstance(a, argparse._SubParsersAction) and not a.help
    ]
    assert not silent, f"{name}: options without help: {silent}"


def test_plain_keeps_what_the_markup_held() -> None:
    assert (
        plain("``helipad fly --json`` and :class:`~control.x.Y`")
        == "helipad fly --json and control.x.Y"
    )
    assert plain("a `single` quote stays") == "a `single` quote stays"


def test_a_help_in_a_subprocess_is_plain_too() -> None:
    """The real command, as a user runs it (the parser above is the same object)."""
    words = max(command_paths(), key=len)
    done = subprocess.run([sys.executable, "-m", "gcs.cli", *words, "--help"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert done.returncode == 0 and done.stdout.startswith("usage: helipad"), done.stderr
    assert "``" not in done.stdout


def _stderr(*words: str) -> str:
    """The one-line usage error of ``helipad WORDS``, in a home of its own: ``report``
    without a folder reads the newest flight of the user's log folder, which a flight
    flown by hand on this machine would fill."""
    with tempfile.TemporaryDirectory() as home:
        env = {**os.environ, "HOME": home}
        done = subprocess.run([sys.executable, "-m", "gcs.cli", *words], capture_output=True,
                              text=True, timeout=60, env=env)  # fmt: skip
    assert done.returncode == 2, done
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    return done.stderr


def test_one_prefix_for_every_usage_error_of_a_command() -> None:
    """argparse's errors and the command's own checks both name the command."""
    assert _stderr("report").startswith("helipad report: error: ")  # argparse
    assert _stderr("report", "/nonexistent-flight").startswith("helipad report: error: ")
    assert _stderr("gridworld", "solve", "--world", "x").startswith(
        "helipad gridworld solve: error: "
    )


def test_an_option_without_a_command_says_so() -> None:
    line = _stderr("--bogus")
    assert line.startswith("helipad: error: unrecognized arguments: --bogus")
    assert "COMMAND comes first" in line


def test_teleop_offers_no_flag_it_overrides() -> None:
    """teleop is fly with a joystick in assistive mode: it shows no --pilot or --mode."""
    teleop = dict(PARSERS)["helipad teleop"]
    options = {o for a in teleop._actions for o in a.option_strings}
    assert "--pilot" not in options and "--mode" not in options
    assert "--joystick" in options
    fly = {o for a in dict(PARSERS)["helipad fly"]._actions for o in a.option_strings}
    assert {"--pilot", "--mode"} <= fly
    defaults = teleop.parse_args([])
    assert (defaults.pilot, defaults.mode) == ("joystick", "assistive")
