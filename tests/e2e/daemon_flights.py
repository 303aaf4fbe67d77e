"""Shared helpers of the daemon's end-to-end tests: the policy, the CLI, the flight logs.

Flights run at ``SPEED`` (simulated seconds per wall second): 2 keeps them reliable on a
loaded 2-core machine (3 has starved the camera stream under load).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

__all__ = [
    "REPO",
    "SPEED",
    "firmware_or_skip",
    "flight_dir",
    "policy_args",
    "read_jsonl",
    "read_tlog",
    "wait_for_line",
]

REPO = Path(__file__).resolve().parents[2]
SPEED = 2.0
_SHIPPED = REPO / "control" / "policies" / "default.policy"


def policy_args(tmp: Path) -> list[str]:
    """``[]`` when the shipped default policy exists (what the user flies), else a quick
    policy trained for the test (``--policy FILE``): the faults do not need a good one."""
    if _SHIPPED.exists():
        return []
    out = tmp / "quick.policy"
    if not out.exists():
        subprocess.run(
            [sys.executable, "-m", "gcs.cli", "train", "--episodes", "3", "--out", str(out)],
            check=True, capture_output=True, timeout=120, cwd=REPO,
        )  # fmt: skip
    return ["--policy", str(out)]


def firmware_or_skip(autopilot: str) -> None:
    """Skip without the ``--autopilot`` firmware (``arducopter``, ``px4-sih``); under
    ``CI=true`` that is a failure."""
    import pytest

    from gcs.commands.autopilot import find_autopilot_firmware
    from gcs.errors import UsageError

    try:
        find_autopilot_firmware(autopilot, None)
    except UsageError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and no firmware: {exc}")
        pytest.skip(str(exc))


def check_firmware_flight(summary: dict[str, Any], flight: Path, autopilot: str) -> None:
    """What every ``helipad fly --autopilot`` flight's summary (stdout's or the flight
    folder's) and scene truth must say: the firmware flown, its wind, a landing the scene
    saw, 10 Hz of the firmware's state."""
    s = summary
    assert s["autopilot"] == autopilot, s
    assert s["wind"], s
    assert s["landed"] is True, s
    assert s["touchdown_error_m"] is not None, s  # the scene saw the firmware come down
    truth = read_jsonl(flight / "scene-truth.jsonl")
    assert truth[0]["kind"] == "world" and any(r["kind"] == "touchdown" for r in truth)
    assert sum(r["kind"] == "pose" for r in truth) > 100


def flight_dir(log_root: Path) -> Path:
    """The one flight folder under ``log_root``."""
    flights = [p for p in log_root.iterdir() if p.is_dir()]
    assert len(flights) == 1, flights
    return flights[0]


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Every line parses (the log was closed cleanly: no torn last line)."""
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def read_tlog(path: Path) -> list[Any]:
    """Every message of a ``.tlog``, read back with pymavlink as MAVExplorer would."""
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    messages = []
    try:
        while (msg := conn.recv_match(blocking=False)) is not None:
            if msg.get_type() != "BAD_DATA":
                messages.append(msg)
    finally:
        conn.close()
    return messages


def wait_for_line(proc: subprocess.Popen[str], text: str, timeout_s: float) -> list[str]:
    """stderr lines until one contains ``text`` (the progress lines of ``helipad fly`` and
    ``helipad run``); a reader thread keeps draining stderr afterwards."""
    seen: list[str] = []
    found = threading.Event()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            seen.append(line)
            if text in line:
                found.set()
        found.set()

    threading.Thread(target=read, daemon=True).start()
    assert found.wait(timeout_s) and any(text in line for line in seen), "".join(seen[-20:])
    return seen
