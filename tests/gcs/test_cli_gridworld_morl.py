"""``helipad gridworld mo-gym`` and ``front`` in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


def gridworld(action: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", "gridworld", action, *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def helipad(*args: str) -> subprocess.CompletedProcess[str]:
    return gridworld("mo-gym", *args)


def front(*args: str) -> subprocess.CompletedProcess[str]:
    return gridworld("front", *args)


def test_gpfmorl_on_deep_sea_treasure_reports_against_the_front() -> None:
    tuned = ["--set", "gpfmorl.actor_rate=0.2", "--set", "gpfmorl.critic_rate=0.05",
             "--set", "gpfmorl.loss_aversion=1", "--set", "gpfmorl.critic_init=1"]  # fmt: skip
    out = helipad("--env", "deep-sea-treasure-v0", "--weights", "0.5,0.5", "--episodes",
                  "400", "--eval-episodes", "2", *tuned, "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    record = json.loads(out.stdout)
    assert record["gamma"] == 0.99 and record["hyperparameters"]["actor_rate"] == 0.2
    assert record["on_front"] is True and record["greedy_value_stderr"] == [0.0, 0.0]
    assert record["regret"] == pytest.approx(
        record["front_best_scalarised"] - record["greedy_scalarised"]
    )
    assert record["regret"] >= -1e-9  # nothing beats the front
    human = helipad("--env", "deep-sea-treasure-v0", "--episodes", "20")
    assert human.returncode == 0 and "best on the front" in human.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env", "no-such-env-v0"], "doesn't exist"),
        (["--weights", "1,2,3"], "needs 2 values"),
        (["--env", "CartPole-v1"], "not a multi-objective"),
        (["--set", "gpfmorl.actor_rate=7"], "actor_rate"),
        (["--set", "gpfmorl.td_target=model"], "compiled grid-world loop only"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str], message: str) -> None:
    out = helipad(*args)
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if "error" in line]
    assert len(lines) == 1 and message in lines[0], out.stderr


def test_front_exact_and_learned(tmp_path: Path) -> None:
    exact = front("--wind", "0", "--exact", "--json")
    assert exact.returncode == 0, exact.stderr
    points = json.loads(exact.stdout)["points"]
    assert [p["family"] for p in points] == ["over 43", "around the hills"]
    assert "convex coverage set" in front("--wind", "0", "--exact").stdout
    out = tmp_path / "front"
    learned = front("--world", "random-walk", "--wind", "0.1", "--algorithm", "mosarsa",
                    "--divisions", "2", "--runs", "2", "--episodes", "40", "--out", str(out),
                    "--json")  # fmt: skip
    assert learned.returncode == 0, learned.stderr
    summary = json.loads(learned.stdout)
    assert summary["weights"] == 3 and summary["exact_points"] == 4
    assert set(summary["exact_families"]) == {"reaches the helipad"}
    record = json.loads((out / "front.json").read_text())
    assert record["schema"] == "helipad.gridworld.front/1" and record["warm"] == "critic"
    for name in ("front.png", "front_paths.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--gamma", "1"], "--gamma"), (["--warm", "tepid"], "--warm"), (["--runs", "0"], "--runs")],
)
def test_front_bad_input(args: list[str], message: str) -> None:
    out = front(*args)
    assert out.returncode == 2 and message in out.stderr
