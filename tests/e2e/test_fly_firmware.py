"""``helipad fly --autopilot px4-sih`` as a user runs it: the real CLI in a subprocess
starts the real firmware SITL (from ``$HELIPAD_FIRMWARE`` or ``../shared/firmware``), the
scene process that renders both cameras from the firmware's own simulated state, and the
daemon, which flies the firmware over its real MAVLink link and the scene's MJPEG streams.
The touchdown is the firmware's (its simulator's state). ArduCopter's ``helipad fly`` is
flown by ``test_evaluate_firmware.py``: each evaluate seed is one such flight.

Skipped without the firmware, failed without it under ``CI=true``. Each flight is sped up
(``SPEED``, evaluate's defaults).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from gcs.commands.autopilot import AUTOPILOT_SPEED
from tests.e2e.daemon_flights import REPO, check_firmware_flight, firmware_or_skip, policy_args

pytestmark = pytest.mark.slow

# simulated seconds per wall second, helipad evaluate's defaults: the firmware, the scene's
# rendering and the daemon's detection share two cores (at 2 the scene drew about half its
# frames beside PX4 SIH)
SPEED = AUTOPILOT_SPEED
# PX4 SIH has not found and kept the pad reliably (docs/sitl.md): the daemon lands it
# after this much of its time, so that the flight stays under a minute
EXTRA = ("--max-flight", "45")


def _fly(autopilot: str, tmp: Path, *extra: str) -> tuple[subprocess.CompletedProcess[str], float]:
    cmd = [sys.executable, "-m", "gcs.cli", "fly", "--autopilot", autopilot, "--json",
           "--speed", f"{SPEED[autopilot]:g}", "--log-dir", str(tmp / "flights"),
           *policy_args(tmp), *extra]  # fmt: skip
    print(" ".join(cmd))
    started = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=REPO)
    return proc, time.monotonic() - started


def _summary(proc: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    lines = proc.stdout.strip().splitlines()
    assert lines, f"no summary on stdout; stderr:\n{proc.stderr[-3000:]}"
    summary: dict[str, Any] = json.loads(lines[-1])
    return summary


def test_fly_px4_sih(tmp_path: Path) -> None:
    """ArduCopter's ``helipad fly`` is flown by ``test_evaluate_firmware`` (each of its seeds
    is one such flight, checked the same way and on the pad)."""
    firmware_or_skip("px4-sih")
    proc, wall_s = _fly("px4-sih", tmp_path, *EXTRA)
    s = _summary(proc)
    print(f"px4-sih: {wall_s:.1f} s wall, touchdown error {s['touchdown_error_m']} m "
          f"({s['touchdown_surface']}), flight {s['flight_s']} s, {s['scene']}")  # fmt: skip
    assert s["personality"] == "px4", (s, proc.stderr[-3000:])
    assert s["firmware"] and Path(s["firmware"]).is_file()
    check_firmware_flight(s, Path(s["flight_dir"]), "px4-sih")  # on the pad: not yet


def test_missing_firmware_is_one_line_and_exit_2(tmp_path: Path) -> None:
    missing = tmp_path / "no-such-firmware"
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli", "fly", "--autopilot", "px4-sih", "--firmware",
         str(missing), "--log-dir", str(tmp_path / "flights")],
        capture_output=True, text=True, timeout=60, cwd=REPO,
    )  # fmt: skip
    assert proc.returncode == 2, proc
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(missing) in lines[0], proc.stderr
    assert not (tmp_path / "flights").exists() or not any((tmp_path / "flights").iterdir())
