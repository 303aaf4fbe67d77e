"""The real ``helipad sitl`` in a subprocess: its TOML config file, flags that override it,
the wind and frame-timing flags, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from sim.sitl.config import SitlConfig
from sim.sitl.settings import KEYS, load_settings, parse_lane, sitl_config


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def helipad_sitl(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", "sitl", *args],
        capture_output=True, text=True, timeout=120, cwd=cwd,
    )  # fmt: skip


def world_record(truth: Path) -> dict[str, Any]:
    records = [json.loads(line) for line in truth.read_text().splitlines() if line]
    world = [r for r in records if r["kind"] == "world"]
    assert len(world) == 1
    assert any(r["kind"] == "pose" for r in records)
    return world[0]  # type: ignore[no-any-return]


CONFIG = """
personality = "ardupilot"
seed = 7
speed = 20
duration = 0.5
video = false
truth = "truth.jsonl"
wind = 1.25
wind_from = 180
gusts = 0.4
gust_model = "dryden"
gust_correlation = 0.8
drop_frames = 0.1
late_frames = 0.2
late_delay = [0.05, 0.06]

[[lane]]
north_min = -1.0
north_max = 1.0
push_east = 1.5
on = 0.3
mean_on = 2.0
random_sign = false
"""


def test_the_config_file_sets_every_kind_of_value_and_flags_override_it(tmp_path: Path) -> None:
    (tmp_path / "sitl.toml").write_text(CONFIG)
    port = _free_udp_port()
    done = helipad_sitl("--config", str(tmp_path / "sitl.toml"), "--seed", "9",
                        "--mavlink", f"udpout:127.0.0.1:{port}", "--gusts-down", "0.1")  # fmt: skip
    assert done.returncode == 0, done.stderr
    world = world_record(tmp_path / "truth.jsonl")  # relative to the file's folder
    assert world["personality"] == "ardupilot"  # from the file
    assert world["seed"] == 9  # the flag wins
    s = world["settings"]
    assert s["speed"] == 20 and s["sysid"] == 1  # file, default
    wind = s["wind"]
    # from the south, so blowing north
    assert wind["north_m_s"] == pytest.approx(1.25) and wind["east_m_s"] == pytest.approx(0.0)
    assert wind["gust_model"] == "dryden"
    assert wind["gust_sigma_m_s"] == 0.4 and wind["gust_sigma_down_m_s"] == 0.1
    assert wind["gust_correlation_s"] == 0.8
    assert wind["lanes"] == [{"north_min_m": -1.0, "north_max_m": 1.0, "east_min_m": None,
                              "east_max_m": None, "push_north_m_s": 0.0, "push_east_m_s": 1.5,
                              "on_probability": 0.3, "mean_on_s": 2.0,
                              "random_sign": False}]  # fmt: skip
    assert s["frames"] == {"drop_probability": 0.1, "late_probability": 0.2,
                           "late_delay_s": [0.05, 0.06], "latency_s": 0.0}  # fmt: skip
    assert f"udpout:127.0.0.1:{port}" in done.stdout  # the file had no links: the flag's


def test_flags_alone_set_lanes_gusts_and_frame_timing(tmp_path: Path) -> None:
    truth = tmp_path / "t.jsonl"
    done = helipad_sitl(
        "--mavlink", f"udpout:127.0.0.1:{_free_udp_port()}", "--no-video", "--speed", "20",
        "--duration", "0.3", "--truth", str(truth), "--gust-model", "gauss_markov",
        "--gusts", "0.3", "--lane", "east_min=-2,east_max=2,push_north=0.7,on=0.5",
        "--lane", "push_east=1", "--realism", "--late-frames", "0", "--frame-latency", "0.01",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    s = world_record(truth)["settings"]
    assert [lane["push_north_m_s"] for lane in s["wind"]["lanes"]] == [0.7, 0.0]
    assert s["wind"]["lanes"][0]["east_min_m"] == -2.0
    assert s["wind"]["gust_model"] == "gauss_markov" and s["realism"] is True
    # --realism drops 2 % and delays 5 %; the explicit --late-frames 0 wins over the latter
    assert s["frames"]["drop_probability"] == 0.02 and s["frames"]["late_probability"] == 0.0
    assert s["frames"]["latency_s"] == 0.01


def test_a_flag_turns_off_what_the_file_turned_on(tmp_path: Path) -> None:
    (tmp_path / "c.toml").write_text("realism = true\nvideo = false\n")
    cfg = sitl_config({**load_settings(tmp_path / "c.toml"), "realism": False})
    assert cfg.realism is False and cfg.video is False
    assert cfg.realism_config().noise is None and cfg.timing_config() is None


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("bogus = 1\n", "unknown key 'bogus'; known keys: personality"),
        ('speed = "fast"\n', "speed must be a number, got 'fast'"),
        ("seed = 1.5\n", "seed must be a whole number"),
        ('personality = "betaflight"\n', "personality must be one of px4, ardupilot"),
        ("video = 1\n", "video must be true or false"),
        ("mavlink = 5\n", "mavlink must be a list of URLs"),
        ("late_delay = [0.1]\n", "late_delay must be [LOW, HIGH] seconds"),
        ("[[lane]]\nwidth = 3\n", "unknown lane key 'width'"),
        ("[[lane]]\non = 1.5\n", "lane on must be in [0, 1]"),
        ("[[lane]]\nnorth_min = 2.0\nnorth_max = 1.0\n", "lane region is empty: set north_min"),
        ("drop_frames = 2.0\n", "--drop-frames must be between 0 and 1, got 2.0"),
        ('gust_model = "karman"\n', "gust_model must be one of gauss_markov, dryden"),
        ("gust_correlation = 0\n", "--gust-correlation must be a positive number"),
        ("speed = 5000\n", "--speed must be between 0.01 and 1000"),
        ("late_delay = [0.2, 0.1]\n", "--late-delay LOW,HIGH needs LOW <= HIGH"),
        ("speed = \n", "is not valid TOML"),
    ],
)
def test_bad_config_files_are_one_line_errors_with_exit_2(
    tmp_path: Path, toml: str, message: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    done = helipad_sitl("--config", str(path), "--no-video", "--duration", "0.1")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("helipad sitl: error: ")
    assert message in done.stderr, done.stderr
    assert done.stdout == ""  # nothing started


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--config", "/nonexistent/sitl.toml"], "config file /nonexistent/sitl.toml does not"),
        (["--lane", "push_east"], "argument --lane: 'push_east' is not KEY=VALUE"),
        (["--lane", "on=x"], "argument --lane: on must be a number"),
        (["--late-delay", "0.1"], "argument --late-delay: must be LOW,HIGH in seconds"),
        (["--late-frames", "-0.5"], "--late-frames must be between 0 and 1"),
        (["--gusts", "-1"], "--gusts must be a finite number >= 0"),
        (["--camera-hz", "500"], "--camera-hz must be above 0 and at most the 90 Hz tick"),
        (["--gust-model", "karman"], "argument --gust-model: invalid choice"),
    ],
)
def test_bad_flags_are_one_line_errors_with_exit_2(args: list[str], message: str) -> None:
    done = helipad_sitl(*args, "--no-video", "--duration", "0.1")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "error: " in done.stderr
    assert message in done.stderr, done.stderr


def test_help_documents_every_config_key() -> None:
    done = helipad_sitl("--help")
    assert done.returncode == 0
    epilog = done.stdout.split("config-file keys", 1)[1]
    for key in KEYS:
        assert f"\n  {key.name} " in epilog, key.name
        assert key.flag in done.stdout
    docs = (Path(__file__).resolve().parents[2] / "docs" / "sitl.md").read_text()
    for key in KEYS:
        assert f"`{key.name}`" in docs, f"docs/sitl.md does not document {key.name}"


def test_every_key_sets_a_config_field() -> None:
    fields = set(SitlConfig.__dataclass_fields__)
    # wind and wind_from become the steady wind's north and east components
    derived = {"wind_m_s", "wind_from_deg"}
    assert all(key.field in fields or key.field in derived for key in KEYS)
    assert {key.field for key in KEYS} >= derived
    lane = parse_lane("north_min=-1, north_max=1, push_east=2.5, random_sign=false")
    assert (lane.north_min_m, lane.push_east_m_s, lane.random_sign) == (-1.0, 2.5, False)
    assert math.isinf(lane.east_max_m)
