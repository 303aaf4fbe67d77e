"""``helipad evaluate --autopilot arducopter`` as a user runs it: the real CLI in a
subprocess flies one seed against the real ArduCopter SITL (the firmware, the scene
rendering its cameras, the daemon over real MAVLink and MJPEG), and its summary says what
the flight's own summary and log say.

Skipped without the firmware, failed without it under ``CI=true``.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.e2e.daemon_flights import REPO, check_firmware_flight, firmware_or_skip, policy_args

pytestmark = pytest.mark.slow


def test_one_arducopter_seed_is_measured_as_it_flew(tmp_path: Path) -> None:
    firmware_or_skip("arducopter")
    out = tmp_path / "eval"
    cmd = [sys.executable, "-m", "gcs.cli", "evaluate", "--autopilot", "arducopter",
           "--only", "0", "--json", "--out", str(out), *policy_args(tmp_path)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    said = proc.stderr.splitlines()  # no daemon progress lines (and no bar off a terminal)
    assert not [line for line in said if line.startswith("helipad: ")], proc.stderr[-3000:]
    s = json.loads(proc.stdout)
    assert s == json.loads((out / "summary.json").read_text()) | {"out": str(out)}
    assert s["autopilot"] == "arducopter" and s["backend"] == "pymavlink"
    assert s["speed"] == 1.5 and s["perception"] == "rendered" and s["workers"] == 1
    assert "SIM_WIND" in s["wind"] and s["false_detections"] is None
    [seed] = s["per_seed"]
    flight = Path(seed["flight_dir"])
    assert flight.parent == out / "flights" and (flight / "report").is_dir()
    own = json.loads((flight / "summary.json").read_text())  # the daemon's, with the truth's
    check_firmware_flight(own, flight, "arducopter")  # as helipad fly --autopilot says it
    # the scenario's gusts reached the firmware: set every 0.2 s and echoed by ArduCopter
    truth = [json.loads(line) for line in (flight / "scene-truth.jsonl").read_text().splitlines()]
    speeds = [r["SIM_WIND_SPD"] for r in truth if r["kind"] == "wind"]
    assert len(speeds) > 50 and max(speeds) - min(speeds) > 0.3, speeds[:20]
    updates = re.search(r"(\d+) wind updates \((\d+) echoed\)", seed["scene"])
    assert updates is not None and int(updates[2]) > 0.5 * int(updates[1]) > 0, seed["scene"]
    assert seed["landed"] is own["landed"] and seed["landed_on_pad"] is own["landed_on_pad"]
    assert seed["touchdown_error_m"] == own["touchdown_error_m"]
    assert s["flights"] == 1 and s["landed_fraction"] == float(own["landed_on_pad"])
    assert s["landed_anywhere_fraction"] == float(own["landed"])
    assert s["lost_mean"] == seed["lost"] and s["time_to_land_median_s"] == seed["flight_s"]
    assert s["touchdown_error_median_m"] == s["touchdown_error_p95_m"] == own["touchdown_error_m"]
    assert s["outcomes"] == {"landed_on_pad": 1}, s["not_on_pad"]  # as helipad fly lands it
    assert s["touchdown_error_median_m"] < 0.5
    assert (out / "trajectories.png").is_file() and (out / "deviation" / "seed_0000.png").is_file()
