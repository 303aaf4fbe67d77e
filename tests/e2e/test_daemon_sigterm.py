"""SIGTERM to ``helipad fly`` mid-flight: the configured safe action (land, by
default) is commanded and confirmed within ``failsafe.signal_deadline_s``, the logs are
closed cleanly (summary complete, every JSON line whole) and the exit status is the
designed one: 1, the drone did not land on the pad."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.e2e.daemon_flights import (
    REPO,
    SPEED,
    flight_dir,
    policy_args,
    read_jsonl,
    read_tlog,
    wait_for_line,
)

pytestmark = pytest.mark.slow

SIGNAL_DEADLINE_S = 5.0  # the default failsafe.signal_deadline_s
PX4_AUTO_LAND = (4 << 16) | (6 << 24)  # custom_mode: main AUTO (4), sub LAND (6)


def test_sigterm_in_flight_lands_closes_the_logs_and_exits_1(tmp_path: Path) -> None:
    logs = tmp_path / "flights"
    cmd = [sys.executable, "-m", "gcs.cli", "fly", "--speed", f"{SPEED:g}", "--json",
           "--log-dir", str(logs), *policy_args(tmp_path)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=REPO, env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
    try:
        wait_for_line(proc, "velocity control: streaming setpoints", 90.0)
        time.sleep(2.0 / SPEED)  # well into the flight
        sent = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)  # stderr is drained by the reader thread
        took = time.monotonic() - sent
        assert proc.stdout is not None
        out = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, (proc.returncode, out)
    summary_line = json.loads(out.strip().splitlines()[-1])
    assert summary_line["landed_on_pad"] is False
    assert summary_line["stopped_by"] == "SIGTERM", summary_line
    assert took < SIGNAL_DEADLINE_S + 15.0, took  # the action's bound, then report and exit
    flight = flight_dir(logs)
    summary = json.loads((flight / "summary.json").read_text())
    assert summary["complete"] is True and summary["stopped_by_signal"] is True, summary
    assert summary["stopped_by"] == "SIGTERM", summary
    decisions = read_jsonl(flight / "decisions.jsonl")  # every line whole
    assert len(decisions) == summary["decisions"]
    events = read_jsonl(flight / "events.jsonl")
    signals = [e for e in events if e["kind"] == "signal"]
    assert [e["message"] for e in signals] == ["stop requested: land", "land accepted"], signals
    assert signals[1]["t_s"] - signals[0]["t_s"] <= SIGNAL_DEADLINE_S * SPEED
    # on the wire: the autopilot confirmed AUTO.LAND, and it was still airborne when asked
    messages = read_tlog(flight / "mavlink.tlog")
    beats = [m for m in messages if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert beats[-1].custom_mode == PX4_AUTO_LAND, beats[-1]
    assert beats[-1].base_mode & 128, "disarmed already: the signal came after the flight"
    assert (flight / "report" / "top_view.png").exists()
    # the report says it was stopped, by what, and where it ended (still in the air, the
    # landing under way: no touchdown yet)
    text = (flight / "report" / "report.txt").read_text()
    assert "stopped          by SIGTERM" in text, text
    assert "landed           no\n" in text and "(no touchdown)" in text, text
    ended = next(line for line in text.splitlines() if line.startswith("ended"))
    assert " m up, " in ended and "m from the pad centre" in ended, ended
