"""The quick tier: ``pytest -m quick`` runs the pure and unit tests (under a minute on two
cores); the plain ``pytest`` runs everything, the quick tier included.

Two things only for the suite's time on a few cores: the files that take longest run
first (each file stays on one worker: the short ones fill the gaps at the end instead of
one long file running alone), and the grid-world learners' compiled code is built once,
in the background, as the run starts (numba's cache is empty in a fresh clone: every
process that needed it first compiled it, about 20 s of CPU each).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# no wall-clock deadline per example: a loaded CI machine is slow, not wrong
settings.register_profile("helipad", deadline=None)
settings.load_profile("helipad")

_HERE = Path(__file__).resolve().parent
# folders (relative to tests/) whose tests are pure or unit tests on in-process parts
QUICK = (
    "control",
    "gcs/config",
    "gcs/daemon",
    "gcs/flightlog",
    "gcs/perception",
    "gcs/pilot",
    "gcs/web",
    "gcs/test_retry.py",
    "sim/closedloop/test_closedloop_perception.py",
    "sim/closedloop/test_closedloop_pilot.py",
    "sim/test_faults.py",
    "sim/sitl/test_sitl_scene.py",
    "sim/sitl/test_firmware_wind.py",
    "sim/gridworld/test_world.py",
    "sim/gridworld/test_front.py",
    "sim/gridworld/test_mo_env.py",
    "sim/gridworld/test_mo_learn.py",
    "sim/gridworld/test_front_learn.py",
    "sim/vehicle",
    "vision/test_boundaries.py",
    "vision/test_camera.py",
    "vision/test_corners.py",
    "vision/test_marker.py",
    "vision/test_marker_windows.py",
    "test_architecture.py",
)


# long files without the slow mark, run first as those are (not the grid-world learners':
# theirs is mostly the compile, which the warm-up below does for them while the first run)
FIRST = (
    "vision/test_evalset.py",
    "gcs/test_cli_autonomy.py",
    "gcs/test_cli_run_connecting.py",
)
# building the learners' compiled loop (any learner builds all of them) fills numba's cache
_WARM = (
    "import numpy as np\n"
    "from sim.gridworld.learn import LearnerSpec, run_single\n"
    "from sim.gridworld.world import build_table, windy_hill\n"
    "run_single(build_table(windy_hill(0.1)), np.ones(3), LearnerSpec('q'), 2,"
    " np.random.default_rng(0))\n"
)
_warming: list[subprocess.Popen[bytes]] = []


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    first: set[Path] = set()
    for item in items:
        rel = Path(str(item.path)).resolve().relative_to(_HERE).as_posix()
        if item.get_closest_marker("slow") is None and any(
            rel == q or rel.startswith(q + "/") for q in QUICK
        ):
            item.add_marker(pytest.mark.quick)
        if item.get_closest_marker("slow") is not None or rel in FIRST:
            first.add(item.path)
    items.sort(key=lambda item: item.path not in first)  # stable: each file's order kept


def pytest_configure(config: pytest.Config) -> None:
    """On the run's controller (not in its workers), warm numba's cache beside the tests."""
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    from gcs.process import die_with_parent

    def child() -> None:
        die_with_parent()
        os.nice(5)  # the tests' own processes first

    _warming.append(subprocess.Popen(
        [sys.executable, "-c", _WARM], cwd=_HERE.parent, stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=child,
    ))  # fmt: skip


def pytest_unconfigure(config: pytest.Config) -> None:
    for proc in _warming:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
