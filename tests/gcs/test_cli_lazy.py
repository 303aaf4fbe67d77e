"""The CLI loads only the chosen command: ``helipad --help``, every ``helipad COMMAND
[ACTION] --help`` and ``helipad config …`` do not wait for OpenCV, matplotlib, numba, the
vehicle and MQTT links, the joystick or the simulator."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.cli import build_parser, command_paths
from gcs.commands import COMMANDS

HEAVY = (
    "cv2",
    "matplotlib",
    "numba",
    "gymnasium",
    "mo_gymnasium",
    "scipy",
    "pymavlink",
    "mavsdk",
    "aiomqtt",
    "pygame",
    "numpy",
)
STDLIB = set(sys.stdlib_module_names) | {"__future__"}


def _imported(*args: str) -> set[str]:
    """The modules a ``helipad`` run imported (``python -X importtime``)."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "gcs.cli", *args],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return {
        line.rsplit("|", 1)[1].strip()
        for line in done.stderr.splitlines()
        if line.startswith("import time:") and "|" in line
    }


def _standard_library_only(module: str) -> bool:
    """Does the module's source import nothing but the standard library?"""
    spec = importlib.util.find_spec(module)
    assert spec is not None and spec.origin is not None, module
    tree = ast.parse(Path(spec.origin).read_text(), filename=spec.origin)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""] if node.level == 0 else ["."]
        else:
            continue
        if any(name.split(".")[0] not in STDLIB for name in names):
            return False
    return True


def _heavy(modules: set[str]) -> list[str]:
    """The heavy libraries among ``modules``, and any module of the simulator beyond the
    few that import only the standard library (such as ``sim.sitl.keys``)."""
    tops = {m.split(".")[0] for m in modules}
    sim = {m for m in modules if m.split(".")[0] == "sim" and not _standard_library_only(m)}
    return sorted((tops & set(HEAVY)) | sim)


PATHS = command_paths()  # every parser of build_parser(): a new command is covered


def test_the_paths_cover_every_command_and_action() -> None:
    assert {p[0] for p in PATHS if p} == set(COMMANDS)
    assert {("gridworld", "solve"), ("config", "init"), ("vision", "eval")} <= set(PATHS)


@pytest.mark.parametrize("words", PATHS, ids=lambda w: " ".join(w) or "helipad")
def test_help_imports_no_heavy_library(words: tuple[str, ...]) -> None:
    heavy = _heavy(_imported(*words, "--help"))
    assert not heavy, f"helipad {' '.join((*words, '--help'))} imported {heavy}"


def test_config_show_imports_no_heavy_library() -> None:
    heavy = _heavy(_imported("config", "show"))
    assert not heavy, f"helipad config show imported {heavy}"


def test_the_command_that_needs_them_still_loads_them(tmp_path: Path) -> None:
    out = tmp_path / "m.png"
    modules = _imported("marker", "--size-m", "0.2", "--dpi", "20", "--out", str(out))
    assert out.is_file()
    assert "cv2" in _heavy(modules)  # the checks above can fail


def test_the_defaults_copied_for_the_parsers_are_the_simulators() -> None:
    from gcs.commands.autonomy_compare import REACTION_DELAY_S
    from gcs.commands.gridworld import ALGORITHMS
    from sim.closedloop.pilot import PilotConfig
    from sim.gridworld.learn import ALGORITHMS as LEARNERS

    assert ALGORITHMS == LEARNERS
    assert PilotConfig().reaction_delay_s == REACTION_DELAY_S
    from gcs.commands.autopilot import AUTOPILOTS
    from gcs.simflight.firmware import AUTOPILOTS as FLOWN

    assert AUTOPILOTS == FLOWN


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
