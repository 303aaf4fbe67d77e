"""A few cases of the fault campaign (``bench/fault_campaign.py``) flown in CI: the real
SITL process, the daemon, and the campaign's own relays between them (``sim.faults``).

- a 1.5 s blackout, between PX4's 1 s offboard timeout and the old 3 s link-loss
  threshold: the daemon sees the outage first, PX4 answers with its hold, the daemon takes
  it back and lands on the pad;
- an ArduPilot restart mid-flight: reported as a restart, not as a landing.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from gcs.simflight.campaign import CaseResult, fly_case

pytestmark = pytest.mark.slow


def _fly(case: str, personality: str, tmp: Path, seed: int = 1) -> CaseResult:
    result = asyncio.run(fly_case(case, personality, seed, tmp / case, speed=2.0))
    print(result.as_dict())
    assert result.crashed is None and result.readable, result
    assert result.fights == 0 and result.resumed == 0, result
    return result


def test_a_short_blackout_is_resumed_and_ends_on_the_pad(tmp_path: Path) -> None:
    r = _fly("blackout-1.5", "px4", tmp_path)
    assert r.link_lost >= 1, r
    modes = r.mode_changes
    flying = modes.index("OFFBOARD")
    assert "AUTO.LOITER" in modes[flying:], modes  # PX4 held: the daemon took it back
    assert r.outcome == "pad", r


def test_an_autopilot_restart_is_not_a_landing(tmp_path: Path) -> None:
    r = _fly("autopilot-restart", "ardupilot", tmp_path)
    assert r.outcome == "restart" and r.supervisor == "done", r
    assert "restarted" in r.supervisor_reason, r
