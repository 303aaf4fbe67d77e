"""``helipad run`` and ``helipad config`` with a real drone's calibration files and marker
size: the real CLI in a subprocess (and, for ``--check``, the real SITL)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from vision.camera import CameraModel, write_calibration


def _helipad(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args], capture_output=True, text=True, timeout=120,
        env={**os.environ, **(env or {})},
    )  # fmt: skip


def _one_error_line(done: subprocess.CompletedProcess[str]) -> str:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("helipad run: error: ")
    return lines[0]


def test_run_check_with_a_corrupt_calibration_is_one_line_and_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "front.yaml"
    bad.write_text("%YAML:1.0\n---\nimage_width: [oops\n")
    before = bad.read_bytes()
    logs = tmp_path / "flights"
    # the link would wait 10 s for an autopilot: the calibration is read before anything opens
    started = time.monotonic()
    line = _one_error_line(
        _helipad(
            "run",
            "--check",
            "--calibration",
            str(bad),
            "--log-dir",
            str(logs),
            "--connect",
            "udpin:127.0.0.1:9",
        )
    )
    assert time.monotonic() - started < 8.0
    assert f"[video] forward_calibration: {bad}" in line and "helipad calibrate" in line
    assert bad.read_bytes() == before and not logs.exists()  # nothing lost, nothing made


def test_run_with_a_missing_calibration_from_the_environment_is_exit_2(tmp_path: Path) -> None:
    gone = tmp_path / "bottom.json"
    logs = tmp_path / "flights"
    done = _helipad("run", "--start", "--once", "--log-dir", str(logs),
                    env={"HELIPAD_VIDEO_DOWN_CALIBRATION": str(gone)})  # fmt: skip
    line = _one_error_line(done)
    assert f"[video] down_calibration: {gone}: no such calibration file" in line
    assert not logs.exists()


def test_run_check_rejects_a_bad_marker_size_flag() -> None:
    line = _one_error_line(_helipad("run", "--check", "--pad-size", "0.02"))
    assert line == (
        "helipad run: error: --pad-size: [marker] pad_size_m = 0.02 is out of range: use 0.05..10 m"
    )
    line = _one_error_line(_helipad("run", "--check", "--calibration", "front.png"))
    assert "forward_calibration = 'front.png': give a calibration file ending in .yaml" in line


def test_config_init_and_show_carry_the_keys(tmp_path: Path) -> None:
    out = tmp_path / "helipad.toml"
    assert _helipad("config", "init", "--out", str(out)).returncode == 0
    text = out.read_text()
    assert "# side of the printed pad art, m (helipad marker --size-m)\npad_size_m = 0.5" in text
    assert 'forward_calibration = ""' in text and 'down_calibration = ""' in text
    cal = write_calibration(tmp_path / "bottom.yaml", CameraModel.from_diagonal_fov(640, 480, 70))
    out.write_text(text.replace('down_calibration = ""', f'down_calibration = "{cal}"'))
    env = {"HELIPAD_MARKER_PAD_SIZE_M": "0.8", "HELIPAD_MARKER_WALL_HEIGHT_M": "0.28"}
    shown = _helipad("config", "show", "--config", str(out), env=env)
    assert shown.returncode == 0, shown.stderr
    lines = shown.stdout.splitlines()
    assert f'down_calibration = "{cal}"  # from file {out}' in lines
    assert "pad_size_m = 0.8  # from env HELIPAD_MARKER_PAD_SIZE_M" in lines
    assert f'forward_calibration = ""  # from file {out}' in lines
    assert tomllib.loads(shown.stdout)["marker"] == {"pad_size_m": 0.8, "wall_height_m": 0.28}


def test_run_check_compares_each_stream_with_its_calibration(
    tmp_path: Path, sitl: tuple[int, dict[str, str]]
) -> None:
    port, urls = sitl
    # down: calibrated at twice the SITL's 320x240 (rescaled: fine); forward: a 4:3
    # calibration for the SITL's 16:9 stream (no pose possible: the check says so)
    down = write_calibration(tmp_path / "down.yaml", CameraModel.from_diagonal_fov(640, 480, 64))
    front = write_calibration(tmp_path / "front.xml", CameraModel.from_diagonal_fov(640, 480, 92))
    done = _helipad(
        "run", "--check", "--json", "--connect", f"udpin:127.0.0.1:{port}",
        "--video", urls["forward"], "--video-down", urls["downward"],
        "--calibration", str(front), "--calibration-down", str(down), "--pad-size", "0.5",
        "--log-dir", str(tmp_path / "flights"),
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    result = json.loads(done.stdout)
    assert result["ok"] is False and result["link"].startswith("ok: px4")
    assert result["camera.down"].startswith(f"ok: {down}, 640x480")
    assert result["video.down"] == "ok: 320x240"
    assert result["video.forward"].startswith(
        "FAIL: 640x360: camera front is calibrated at 640x480"
    )
    assert "recalibrate or resize the frames" in result["video.forward"]
    assert result["marker"] == "ok: pad 0.5 m, walls 0.3 m"
