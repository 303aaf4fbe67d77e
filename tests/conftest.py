"""The quick tier: ``pytest -m quick`` runs the pure and unit tests (under a minute on two
cores); the plain ``pytest`` runs everything, the quick tier included."""

from __future__ import annotations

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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        rel = Path(str(item.path)).resolve().relative_to(_HERE).as_posix()
        if item.get_closest_marker("slow") is None and any(
            rel == q or rel.startswith(q + "/") for q in QUICK
        ):
            item.add_marker(pytest.mark.quick)
