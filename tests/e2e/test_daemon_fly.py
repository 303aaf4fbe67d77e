"""``helipad fly`` as a user runs it: the real CLI in a
subprocess starts the bundled SITL as its own process and the daemon flies it over real
MAVLink/UDP and the real MJPEG streams, in the default scenario's gusty wind (~1 m/s, gusts
σ 0.4 m/s), for both autopilot personalities; it must land on the pad, say so in ``--json``
and leave a flight folder with its report and a ``.tlog`` pymavlink reads back."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.e2e.daemon_flights import REPO, SPEED, flight_dir, policy_args, read_jsonl, read_tlog

pytestmark = pytest.mark.slow

AUTOPILOT_COMPONENT = 1
OUR_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER, link.compid's default (either backend)
PLOTS = ("altitude_velocity.png", "deviation.png", "phases.png", "top_view.png")


@dataclass
class Flown:
    personality: str
    backend: str
    returncode: int
    summary: dict[str, Any]
    flight: Path
    stderr: str


@pytest.fixture(
    scope="module",
    params=[("px4", "mavsdk"), ("ardupilot", "pymavlink")],
    ids=["px4-mavsdk", "ardupilot-pymavlink"],
)
def flown(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Flown:
    personality, backend = request.param
    tmp = tmp_path_factory.mktemp(f"fly-{personality}")
    logs = tmp / "flights"
    cmd = [sys.executable, "-m", "gcs.cli", "fly", "--personality", personality,
           "--backend", backend, "--json", "--speed", f"{SPEED:g}", "--log-dir", str(logs),
           *policy_args(tmp)]  # fmt: skip
    print(" ".join(cmd))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    lines = proc.stdout.strip().splitlines()
    assert lines, f"no summary on stdout; stderr:\n{proc.stderr[-3000:]}"
    summary = json.loads(lines[-1])
    return Flown(personality, backend, proc.returncode, summary, flight_dir(logs), proc.stderr)


def test_fly_lands_on_the_pad_and_says_so(flown: Flown) -> None:
    s = flown.summary
    assert flown.returncode == 0, (s, flown.stderr[-3000:])
    assert s["landed_on_pad"] is True and s["landed"] is True
    assert s["personality"] == flown.personality and s["backend"] == flown.backend
    error = s["touchdown_error_m"]
    assert isinstance(error, float) and 0.0 <= error < 1.0, error  # the box is 1.2 m across
    assert 10.0 < s["flight_s"] < 180.0, s["flight_s"]
    assert isinstance(s["lost"], int) and isinstance(s["reached"], int)
    assert s["reached"] >= 1 and 0 <= s["lost"] <= 100
    assert Path(s["report_dir"]).is_dir() and Path(s["flight_dir"]) == flown.flight


def test_the_flight_folder_has_its_logs_and_report(flown: Flown) -> None:
    report = Path(flown.summary["report_dir"])
    for plot in PLOTS:
        data = (report / plot).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000, plot
    summary = json.loads((flown.flight / "summary.json").read_text())
    assert summary["complete"] is True and summary["landed_on_pad"] is True
    decisions = read_jsonl(flown.flight / "decisions.jsonl")
    assert len(decisions) == summary["decisions"] > 100
    assert {d["schema"] for d in decisions} == {"helipad.decision/1"}
    phases = [d["phase"] for d in decisions]
    assert "descend" in phases and phases[-1] == "landed", phases[-5:]
    # what the report draws: the pad to scale and the touchdown in the log's north/east,
    # the scenario, and the height above the take-off point beside the rangefinder's
    corners = summary["pad_corners_m"]
    centre = [sum(c[i] for c in corners) / len(corners) for i in (0, 1)]
    pad = [summary["pad"]["north_m"], summary["pad"]["east_m"]]
    assert len(corners) == 4 and math.dist(centre, pad) < 1e-3
    touchdown = [summary["touchdown"]["north_m"], summary["touchdown"]["east_m"]]
    assert abs(math.dist(centre, touchdown) - summary["touchdown_error_m"]) < 1e-3
    assert 0.2 < summary["pad_height_m"] < 0.5 and summary["seed"] == 0
    assert set(summary["wind_m_s"]) == {"north", "east", "gusts"}
    assert sum(d.get("altitude_home_m") is not None for d in decisions) > 0.9 * len(decisions)
    sent = [d["setpoint"] for d in decisions if d["setpoint"] is not None]
    assert any(abs(sp["forward_m_s"]) > 0.05 for sp in sent), "no velocity was ever commanded"
    events = read_jsonl(flown.flight / "events.jsonl")
    connected = f"connected to {flown.personality}"
    assert any(e["kind"] == "link" and connected in e["message"] for e in events)
    assert "velocity control: streaming setpoints" in flown.stderr
    config = tomllib.loads((flown.flight / "config.toml").read_text())
    assert config["link"]["backend"] == flown.backend


def test_the_tlog_reads_back_with_pymavlink(flown: Flown) -> None:
    messages = read_tlog(flown.flight / "mavlink.tlog")
    summary = json.loads((flown.flight / "summary.json").read_text())
    assert len(messages) == summary["mavlink_packets"] > 1000
    stamps = [m._timestamp for m in messages]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] > 10.0 / SPEED

    def sent(kind: str, ours: bool) -> list[Any]:
        return [m for m in messages if m.get_type() == kind
                and (m.get_srcComponent() != AUTOPILOT_COMPONENT) == ours]  # fmt: skip

    autopilot = 12 if flown.personality == "px4" else 3  # MAV_AUTOPILOT_PX4 / ARDUPILOTMEGA
    theirs = sent("HEARTBEAT", ours=False)
    assert theirs and all(m.autopilot == autopilot and m.type == 2 for m in theirs)
    assert sent("HEARTBEAT", ours=True), "our own heartbeat is not in the log"
    ours = {m.get_type() for m in messages if m.get_srcComponent() == OUR_COMPONENT}
    assert {"HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG"} <= ours, ours
    setpoints = sent("SET_POSITION_TARGET_LOCAL_NED", ours=True)
    assert len(setpoints) > 100
    assert all(math.isfinite(m.vx) and abs(m.vx) <= 1.5 for m in setpoints)
    commands = {m.command for m in sent("COMMAND_LONG", ours=True)}
    acks = {m.command for m in sent("COMMAND_ACK", ours=False) if m.result == 0}
    assert {400, 176} <= commands, commands  # arm, set mode
    assert commands & {21, 22}, commands  # land / take-off
    assert {400, 176} <= acks, acks


def test_the_autopilots_own_words_are_said_to_be_its(flown: Flown) -> None:
    """A STATUSTEXT reaches the terminal as the autopilot's, here said to be the bundled
    SITL's imitation of it (not the firmware's, and not the service's own message)."""
    firmware = "PX4" if flown.personality == "px4" else "ArduPilot"
    speaker = f"helipad: vehicle: the bundled SITL (imitating {firmware}) says: "
    texts = [line for line in flown.stderr.splitlines() if " says: " in line]
    assert texts, flown.stderr[-3000:]
    assert all(line.startswith(speaker) for line in texts), texts
    assert "autopilot says" not in flown.stderr


def test_every_line_on_the_terminal_is_the_services(flown: Flown) -> None:
    """No bare library warning (e.g. the link's own setpoint-staleness line) among the
    progress lines: each names the service."""
    bare = [line for line in flown.stderr.splitlines() if line and not line.startswith("helipad")]
    assert not bare, bare[:10]


def test_one_flight_has_one_set_of_numbers(flown: Flown) -> None:
    """What ``fly`` printed is what its report says: the deviation counts are one
    computation (the ticks before the pad was first seen are no loss), the touchdown error
    one rounding (millimetres)."""
    s = flown.summary
    report = json.loads((Path(s["report_dir"]) / "report.json").read_text())
    for key in ("lost", "reached", "first_reach", "flat_ridges"):
        assert report[key] == s[key], (key, report[key], s[key])
    text = (Path(s["report_dir"]) / "report.txt").read_text()
    assert f"touchdown error  {s['touchdown_error_m']:.3f} m" in text, text
