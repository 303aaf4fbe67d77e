"""The flight time limit of a SITL flight (``helipad fly --max-flight``, every seed of
``helipad evaluate --autopilot``): at the limit the daemon lands, and when the autopilot
has reported no landing ``limit_grace_s`` later the flight ends there, not landed, the
vehicle left to its autopilot, instead of waiting for ever (PX4 SIH, its estimator gone
after a sensor failure, said "in air" on the ground for 14 minutes). Flown against the
bundled SITL process with a grace too short for any landing, the daemon in-process."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from gcs.commands.config import effective_config
from gcs.daemon.service import ServiceOptions
from gcs.simflight.fly import FlyOptions, fly
from tests.e2e.daemon_flights import read_jsonl

pytestmark = pytest.mark.slow

LIMIT_S = 4.0
GRACE_S = 0.5


def test_no_landing_reported_after_the_time_limit_ends_the_flight(tmp_path: Path) -> None:
    cfg = effective_config(None, {"logging.root": str(tmp_path / "flights")})
    opts = FlyOptions(seed=0, speed=3.0, max_flight_s=LIMIT_S)
    summary, result = asyncio.run(fly(cfg, opts, ServiceOptions(limit_grace_s=GRACE_S), tmp_path))
    assert not summary.landed and not summary.landed_on_pad
    said = (
        f"no landing reported {GRACE_S:g} s after the flight time limit ({LIMIT_S:g} s): "
        "the vehicle is left to its autopilot ("
    )
    assert summary.error is not None and summary.error.startswith(said), summary.error
    events = read_jsonl(result.flight_dir / "events.jsonl")
    times = {e["message"].split(":")[0]: e["t_s"] for e in events if e["kind"] == "flight"}
    limit = times[f"flight time limit {LIMIT_S} s"]
    ended = times[f"no landing reported {GRACE_S:g} s after the flight time limit ({LIMIT_S:g} s)"]
    # both are the first tick past their moment (idle ticks 0.1 s apart, slower when loaded)
    assert GRACE_S - 0.25 <= ended - limit < GRACE_S + 1.0, (limit, ended)
    asked = [e["t_s"] for e in events if "landing requested" in e["message"]]
    assert asked and limit <= asked[0] <= ended  # the limit's landing was asked first
