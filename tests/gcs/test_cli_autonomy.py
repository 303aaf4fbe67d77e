"""``helipad train``, ``evaluate`` and ``compare-modes`` through the real CLI in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from control.drone_policy import DronePolicy
from control.policies import default_policy_path


def _helipad(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def test_train_writes_a_policy_that_records_its_training_and_a_curve(tmp_path: Path) -> None:
    out = tmp_path / "tiny.policy"
    run = _helipad(
        "train",
        "--episodes",
        "4",
        "--grid",
        "10",
        "--actions",
        "8",
        "--seed",
        "3",
        "--baseline-seeds",
        "1",
        "--out",
        str(out),
        "--json",
    )
    assert run.returncode == 0, run.stderr
    record = json.loads(run.stdout)
    assert record["episodes"] == 4 and record["grid"] == 10 and record["actions"] == 8
    policy, meta = DronePolicy.load(out, grid=10, actions=8)
    training = meta["training"]
    assert isinstance(training, dict)
    assert training["seed"] == 3 and training["episodes"] == 4
    assert "--episodes 4" in training["command"] and training["learner"]["exploration"] == "sample"
    assert set(training["evaluation"]) >= {"random", "hand-written", "trained (greedy)"}
    assert policy.w.shape == (101, 8)
    assert Path(record["plot"]).stat().st_size > 1000


def test_the_shipped_default_policy_loads_and_records_how_it_was_trained() -> None:
    policy, meta = DronePolicy.load(default_policy_path(), grid=5, actions=4)
    training = meta["training"]
    assert isinstance(training, dict)
    assert training["episodes"] >= 500 and "seed" in training and "learner" in training
    assert str(training["command"]).startswith("helipad train")
    evaluation = training["evaluation"]
    # the trained policy is at least as good as the hand-written one, far above random
    assert evaluation["trained (greedy)"]["lost"] <= evaluation["hand-written"]["lost"] + 0.05
    assert evaluation["trained (greedy)"]["reached"] > 3 * evaluation["random"]["reached"]
    assert policy.w.shape == (26, 4)


def test_evaluate_two_seeds_json_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "eval"
    # two short flights (seeds 3 and 7 land in 34 and 29 simulated seconds)
    run = _helipad("evaluate", "--only", "3,7", "--json", "--out", str(out))
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""  # no progress bar off a terminal
    s = json.loads(run.stdout)
    for key in (
        "landed_fraction",
        "touchdown_error_median_m",
        "touchdown_error_p95_m",
        "time_to_land_median_s",
        "lost_mean",
        "geofence_breaches",
    ):
        assert key in s, key
    assert s["flights"] == 2 and s["geofence_breaches"] == 0
    assert s["landed_fraction"] >= 0.5  # seeds 3 and 7 land on the pad (measured: both)
    assert s["perception"] == "rendered" and s["false_detections"] == 0
    assert s["touchdown"] == "camera"  # the default, auto
    assert s["frame_latency_s"] == [0.06, 0.12] and s["autonomy_errors"] == 0
    assert s["touchdown_error_median_m"] is not None and s["touchdown_error_median_m"] < 0.25
    assert abs(sum(s["zone_share"].values()) - 1.0) < 1e-9
    assert json.loads((out / "summary.json").read_text())["flights"] == 2
    assert (out / "trajectories.png").stat().st_size > 1000
    assert len(list((out / "deviation").glob("seed_*.png"))) == 2


def test_evaluate_with_the_autopilots_land() -> None:
    """``--touchdown autopilot``: the autonomy hands the last of the descent to the closed
    loop's autopilot's LAND (the default, ``auto``, flies it under the camera on PX4)."""
    run = _helipad("evaluate", "--only", "7", "--touchdown", "autopilot", "--json")
    assert run.returncode == 0, run.stderr
    s = json.loads(run.stdout)
    assert s["touchdown"] == "autopilot"
    assert s["landed_fraction"] == 1.0, s["not_on_pad"]
    assert s["touchdown_error_median_m"] < 0.25


def test_compare_modes_small(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    run = _helipad(
        "compare-modes", "--seeds", "1", "--transitions", "4", "--reaction-s", "0.2", "--json",
        "--out", str(out),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    s = json.loads(run.stdout)
    assert set(s["modes"]) == {"teleoperation", "assistive", "gpfmorl"}
    for mode in s["modes"].values():
        for key in ("first_reach_median", "reached_median", "lost_median", "flat_ridges_median"):
            assert key in mode
        assert mode["flights"] == 1 and mode["transitions_median"] <= 4
    assert s["pilot_reaction_s"] == 0.2 and s["perception"] == "rendered"
    assert (out / "deviation.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "args",
    [
        ["train", "--out", "/nonexistent-folder/p.policy"],
        ["train", "--episodes", "0"],
        ["train", "--grid", "7"],
        ["evaluate", "--seeds", "0"],
        ["evaluate", "--wind", "fast"],
        ["evaluate", "--wind", "1,0.4"],
        ["evaluate", "--gusts", "-1"],
        ["evaluate", "--policy", "/nonexistent.policy"],
        ["evaluate", "--autopilot", "px4-sih", "--firmware", "/nonexistent"],
        ["evaluate", "--autopilot", "kitten"],
        ["evaluate", "--speed", "2"],
        ["evaluate", "--backend", "mavsdk"],
        ["evaluate", "--firmware", "/nonexistent"],
        ["evaluate", "--max-flight", "60"],
        ["evaluate", "--touchdown", "parachute"],
        ["compare-modes", "--transitions", "-3"],
        ["compare-modes", "--policy", "/etc/hostname"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str]) -> None:
    run = _helipad(*args, timeout=60)
    assert run.returncode == 2, (args, run.stderr)
    assert len(run.stderr.strip().splitlines()) == 1 and "error" in run.stderr


def _broken_arducopter(tmp: Path) -> Path:
    """A firmware folder whose ``arducopter`` says one line and exits 1 (never boots)."""
    folder = tmp / "firmware" / "ardupilot"
    folder.mkdir(parents=True)
    binary = folder / "arducopter"
    binary.write_text("#!/bin/sh\necho 'no physics here' >&2\nexit 1\n")
    binary.chmod(0o755)
    (folder / "copter.parm").write_text("")
    return folder


@pytest.mark.parametrize(
    "args",
    [
        ["--workers", "3"],
        ["--no-policy"],
        ["--gusts", "0.5", "--autopilot", "px4-sih"],
    ],
)
def test_evaluate_on_firmware_refuses_what_only_the_closed_loop_has(
    args: list[str], tmp_path: Path
) -> None:
    firmware = _broken_arducopter(tmp_path).parent  # holds ardupilot/ (and no px4/)
    (firmware / "px4" / "bin").mkdir(parents=True)
    (firmware / "px4" / "bin" / "px4").symlink_to("/bin/true")
    (firmware / "px4" / "etc").mkdir()
    autopilot = [] if "--autopilot" in args else ["--autopilot", "arducopter"]
    run = _helipad("evaluate", *autopilot, "--firmware", str(firmware), *args, timeout=60)
    assert run.returncode == 2, (args, run.stderr)
    assert len(run.stderr.strip().splitlines()) == 1 and "error" in run.stderr, run.stderr


def test_evaluate_on_firmware_that_does_not_boot_counts_failed_flights(tmp_path: Path) -> None:
    """Each seed's flight fails as its firmware exits at once: two failed flights, each with
    the firmware's words in its record, and the summary still comes (exit 0)."""
    firmware = _broken_arducopter(tmp_path)
    run = _helipad("evaluate", "--autopilot", "arducopter", "--firmware", str(firmware),
                   "--only", "0,1", "--json", timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    s = json.loads(run.stdout)
    assert s["flights"] == 2 and s["landed_fraction"] == 0.0 and s["errors"] == 2
    assert s["outcomes"] == {"error": 2} and s["not_on_pad_seeds"] == [0, 1]
    assert [r["seed"] for r in s["per_seed"]] == [0, 1]
    for record in s["per_seed"]:
        assert record["outcome"] == "error" and record["landed"] is False
        assert "exited with 1" in record["error"] and "no physics here" in record["error"]
    assert s["autopilot"] == "arducopter" and s["firmware"] == str(firmware / "arducopter")
    assert s["backend"] == "pymavlink" and s["speed"] == 1.5 and s["perception"] == "rendered"
    assert s["touchdown_error_median_m"] is None and s["false_detections"] is None


def test_evaluate_on_a_terminal_shows_progress_with_an_eta() -> None:
    """On a terminal (a pseudo-terminal here) stderr gets rich's bar: flights done of all,
    elapsed, an ETA and the last flight's outcome; stdout still gets the summary."""
    import os
    import pty
    import threading

    parent, child = pty.openpty()
    seen: list[bytes] = []

    def drain() -> None:  # read as it is written: a full terminal buffer would block it
        while True:
            try:
                chunk = os.read(parent, 65536)
            except OSError:  # the writer has gone
                return
            if not chunk:
                return
            seen.append(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        run = subprocess.run(
            [sys.executable, "-m", "gcs.cli", "evaluate", "--only", "7", "--workers", "1"],
            stdout=subprocess.PIPE, stderr=child, stdin=subprocess.DEVNULL, text=True,
            timeout=240, check=False,
        )  # fmt: skip
    finally:
        os.close(child)
        reader.join(10.0)
        os.close(parent)
    assert run.returncode == 0
    text = b"".join(seen).decode(errors="replace")
    assert "flights" in text and "1/1" in text and "eta" in text, text[-500:]
    assert "seed 7: landed on pad" in text
    assert run.stdout.startswith("1 flight: landed on the pad")
