"""The CLI loads only the chosen command: ``helipad --help`` and ``helipad config …`` do not
wait for OpenCV, matplotlib, numba or the simulator."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gcs.cli import build_parser
from gcs.commands import COMMANDS

HEAVY = ("cv2", "matplotlib", "numba", "sim", "mavsdk", "pymavlink", "gymnasium")


def _imported(*args: str) -> set[str]:
    """The top-level packages a ``helipad`` run imported (``python -X importtime``)."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "gcs.cli", *args],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    names = set()
    for line in done.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    return names


@pytest.mark.parametrize("args", [("--help",), ("config", "show")], ids=["help", "config"])
def test_a_light_command_imports_no_heavy_library(args: tuple[str, ...]) -> None:
    heavy = _imported(*args) & set(HEAVY)
    assert not heavy, f"helipad {' '.join(args)} imported {sorted(heavy)}"


def test_the_command_that_needs_them_still_loads_them() -> None:
    assert "cv2" in _imported("detect", "--help")  # the check above can fail


def test_every_listed_command_is_the_one_its_module_adds() -> None:
    full = build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)  # type: ignore[attr-defined]
    for name, parser in sub.choices.items():  # type: ignore[attr-defined]
        assert parser.add_help, f"{name}: only a placeholder"  # its module added it
    helps = {a.dest: a.help for a in sub._choices_actions}  # type: ignore[attr-defined]
    assert helps == {name: c.help for name, c in COMMANDS.items()}


def test_an_unknown_command_is_one_line_and_exit_2() -> None:
    done = subprocess.run([sys.executable, "-m", "gcs.cli", "fyl"], capture_output=True,
                          text=True, timeout=60)  # fmt: skip
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "invalid choice: 'fyl'" in done.stderr


@pytest.mark.parametrize("args", [("config", "show"), ("gridworld", "solve", "--json")])
def test_output_into_a_closed_pipe_ends_quietly(args: tuple[str, ...]) -> None:
    """``helipad … | head``: the reader went away before the output; no traceback, and the
    status a shell gives a command stopped by its pipe (141)."""
    proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    proc.stdout.close()  # before the command writes anything
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 141 and "Traceback" not in err and "Exception" not in err, err
