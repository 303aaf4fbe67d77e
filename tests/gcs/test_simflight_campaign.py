"""Tests for gcs.simflight.campaign's own parts: the SITL clock its faults are timed on."""

from __future__ import annotations

import json
from pathlib import Path

from gcs.simflight.campaign import sitl_clock_s


def _pose(t: float) -> str:
    return json.dumps({"t": t, "kind": "pose", "mode": "GUIDED", "pos_ned_m": [0.0, 0.0, -1.0]})


def test_the_sitl_clock_is_its_last_complete_pose(tmp_path: Path) -> None:
    truth = tmp_path / "truth.jsonl"
    assert sitl_clock_s(truth) is None  # not written yet
    truth.write_text(json.dumps({"t": 0.0, "kind": "world"}) + "\n")
    assert sitl_clock_s(truth) is None  # no pose yet
    lines = [_pose(round(0.1 * i, 4)) for i in range(200)]
    event = json.dumps({"t": 19.95, "kind": "event", "event": "mode", "text": "GUIDED -> LAND"})
    truth.write_text("\n".join([*lines, event, _pose(20.0)]) + "\n" + _pose(20.1)[:25])
    assert sitl_clock_s(truth) == 20.0  # the line being written does not count
    truth.write_text("\n".join([*lines, event]) + "\n")
    assert sitl_clock_s(truth) == 19.9  # the last pose, past a later event


def test_a_tail_cut_mid_line_still_finds_a_pose(tmp_path: Path) -> None:
    truth = tmp_path / "truth.jsonl"
    truth.write_text("\n".join(_pose(round(0.1 * i, 4)) for i in range(100)) + "\n")
    assert sitl_clock_s(truth, tail_bytes=150) == 9.9
