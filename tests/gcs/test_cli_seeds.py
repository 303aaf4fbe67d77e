"""A seed is a whole number >= 0: any other is one line and exit status 2, from every
command that takes one (it used to be numpy's traceback, exit 1)."""

from __future__ import annotations

import subprocess
import sys

import pytest

COMMANDS = [
    ("fly",),
    ("sitl", "--duration", "1"),
    ("train",),
    ("gridworld", "train"),
    ("gridworld", "compare"),
    ("gridworld", "sweep"),
    ("vision", "eval"),
]


@pytest.mark.parametrize("command", COMMANDS, ids=[" ".join(c[:2]) for c in COMMANDS])
def test_a_negative_seed_is_one_line_and_exit_2(command: tuple[str, ...]) -> None:
    done = subprocess.run([sys.executable, "-m", "gcs.cli", *command, "--seed", "-1"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "seed" in lines[0] and "-1" in lines[0] and "Traceback" not in done.stderr
