"""Fixtures of the autopilot tests; the harness is ``autopilot_harness`` beside this file."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from sim.autopilot.firmware import Personality

sys.path.insert(0, str(Path(__file__).parent))  # tests import autopilot_harness


@pytest.fixture(params=["px4", "ardupilot"])
def personality(request: pytest.FixtureRequest) -> Personality:
    value: Personality = request.param
    return value
