"""``helipad report``: a synthetic flight written through the FlightLog API, reported
through the API and through the real CLI in a subprocess; bad logs exit 2 in one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from gcs.commands.report import write_report
from tests.gcs.flight_script import write_flight as _write_flight


def _helipad(*args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("HELIPAD_")}
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def test_report_numbers_and_plots(tmp_path: Path) -> None:
    flight = _write_flight(tmp_path)
    result = write_report(flight)
    s = result.stats
    # entries (the ticks before the first sighting are none, as the autonomy counts them in
    # flight): 17 18 (safe) | 22 (danger) | 23 (goal) | 24 (danger) | 23 (goal) | lost |
    #          7 12 (safe) | 13 (goal) | 8 (safe) | 13 (goal)
    assert s.transitions == 12  # entries, as control.grid counts them
    assert (s.reached, s.lost, s.flat_ridges, s.first_reach) == (4, 1, 2, 4)
    assert s.landed and s.landed_on_pad and s.touchdown_error_m == 0.08
    assert s.failsafes == ("no_frame_zero",) and s.final_phase == "landed"
    assert (s.pad_north_m, s.pad_east_m) == (0.0, 0.0)
    assert abs(s.flight_s - 47 * 0.2) < 1e-9 and s.ticks == 48
    assert s.max_altitude_m is not None and 1.4 < s.max_altitude_m <= 1.56
    assert result.out_dir == flight / "report"
    names = sorted(p.name for p in result.out_dir.iterdir())
    assert names == [
        "altitude_velocity.png",
        "deviation.png",
        "phases.png",
        "report.json",
        "report.txt",
        "top_view.png",
    ]
    import cv2

    for name in names:
        if name.endswith(".png"):
            image = cv2.imread(str(result.out_dir / name))
            assert image is not None and image.shape[0] > 200
            assert float(np.std(image)) > 10.0, f"{name} looks blank"
    data = json.loads((result.out_dir / "report.json").read_text())
    assert data["schema"] == "helipad.report/1" and data["reached"] == 4


def test_report_through_the_cli(tmp_path: Path) -> None:
    flight = _write_flight(tmp_path / "flights")
    out = tmp_path / "out"
    done = _helipad("report", str(flight), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "reached 4, lost 1, flat ridges 2" in done.stdout
    assert "touchdown error  0.080 m" in done.stdout and "no_frame_zero" in done.stdout
    assert (out / "top_view.png").exists()
    as_json = _helipad("report", str(flight), "--json", "--out", str(out))
    assert as_json.returncode == 0, as_json.stderr
    data = json.loads(as_json.stdout)
    assert data["landed_on_pad"] is True and data["report_dir"] == str(out)


def test_a_crashed_flight_still_reports(tmp_path: Path) -> None:
    flight = _write_flight(tmp_path)
    (flight / "summary.json").write_text(
        json.dumps({"schema": "helipad.flight/1", "complete": False})
    )
    with (flight / "decisions.jsonl").open("ab") as f:
        f.write(b'{"schema": "helipad.decision/1", "t_s": 9')  # torn by the crash
    done = _helipad("report", str(flight))
    assert done.returncode == 0, done.stderr
    assert "not closed" in done.stdout and "torn" in done.stdout
    assert "landed           yes" in done.stdout  # from the final phase


def test_bad_logs_are_one_line_errors(tmp_path: Path) -> None:
    missing = _helipad("report", str(tmp_path / "nope"))
    assert missing.returncode == 2
    assert missing.stderr.strip().splitlines() == [
        f"helipad report: error: {tmp_path / 'nope'} is not a folder (give a flight folder, "
        "e.g. FLIGHTS/2025…Z-ab12cd)"
    ]
    flight = _write_flight(tmp_path)
    lines = (flight / "decisions.jsonl").read_bytes().splitlines(keepends=True)
    lines[3] = b"garbage\n"
    (flight / "decisions.jsonl").write_bytes(b"".join(lines))
    corrupt = _helipad("report", str(flight))
    assert corrupt.returncode == 2
    assert len(corrupt.stderr.strip().splitlines()) == 1
    assert "decisions.jsonl:4: corrupt record" in corrupt.stderr
    assert not (flight / "report").exists()
