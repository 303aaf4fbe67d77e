"""The real ``helipad gridworld`` CLI in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.commands.gridworld import ALGORITHMS

REQUIRED = {
    "converged_fraction",
    "median_episodes_to_converge",
    "final_steps_mean",
    "final_return_vector",
    "boundary_hits_mean",
    "wall_s",
}


def helipad(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


def test_help_lists_every_command() -> None:
    top = helipad("--help")
    assert top.returncode == 0 and "gridworld" in top.stdout
    sub = helipad("gridworld", "--help")
    for name in ("solve", "compare", "study", "bench", "train", "evaluate"):
        assert name in sub.stdout
    assert helipad("gridworld", "compare", "--help").returncode == 0


@pytest.mark.parametrize(
    ("args", "value", "path"),
    [
        (["--world", "random-walk"], 0.7351, None),
        (["--wind", "0", "--weights", "1,1,1"], 0.6634, [12, 13, 14, 15, 16, 17, 27, 37, 47, 46]),
        (["--wind", "0.1", "--weights", "1,1,1"], 0.5158, None),
        (["--wind", "0.2", "--weights", "1,1,1"], 0.3970, None),
        (["--wind", "0", "--weights", "1,1,0.1"], 0.7265, None),
    ],
)
def test_solve_prints_the_issue_numbers(
    args: list[str], value: float, path: list[int] | None
) -> None:
    out = helipad("gridworld", "solve", *args, "--json")
    assert out.returncode == 0, out.stderr
    record = json.loads(out.stdout)
    assert round(record["value"], 4) == value
    assert record["moves"] == len(record["path"]) - 1
    if path is not None:
        assert record["path"] == path
    if "1,1,0.1" in args:
        assert record["moves"] == 7 and 43 in record["path"]
    if "random-walk" in args:
        assert record["moves"] == 7
    text = helipad("gridworld", "solve", *args)
    assert f"{value:.4f}" in text.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["solve", "--world", "lava"],
        ["solve", "--weights", "1,x,1"],
        ["solve", "--weights", "1,-1,1"],
        ["solve", "--weights", "1,1"],
        ["solve", "--weights", "1,nan,1"],
        ["solve", "--wind", "1.5"],
        ["solve", "--wind", "-0.1"],
        ["compare", "--runs", "0"],
        ["compare", "--episodes", "-3"],
        ["compare", "--runs", "two"],
        ["study", "--episodes", "0"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str], tmp_path: Path) -> None:
    out = (
        helipad("gridworld", *args, "--out", str(tmp_path / "o"))
        if args[0] != "solve"
        else helipad("gridworld", *args)
    )
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "error" in out.stderr
    assert not (tmp_path / "o").exists()


def test_unusable_output_folder(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    for out_dir in (blocker, blocker / "sub"):
        out = helipad(
            "gridworld", "compare", "--runs", "1", "--episodes", "1", "--out", str(out_dir)
        )
        assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_compare_writes_json_table_and_plots(tmp_path: Path) -> None:
    out_dir = tmp_path / "cmp"
    out = helipad(
        "gridworld",
        "compare",
        "--wind",
        "0.1",
        "--runs",
        "3",
        "--episodes",
        "40",
        "--seed",
        "7",
        "--out",
        str(out_dir),
        "--json",
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert set(summary["algorithms"]) == set(ALGORITHMS)  # the thesis's five and the Dyna three
    for record in summary["algorithms"].values():
        assert record.keys() >= REQUIRED
        assert 0.0 <= record["converged_fraction"] <= 1.0
    full = json.loads((out_dir / "compare.json").read_text())
    assert len(full["algorithms"]["gpfmorl"]["curves"]["steps"]["mean"]) == 40
    assert full["algorithms"]["moq"]["curves"] == full["algorithms"]["q"]["curves"] | {
        "objective_returns": full["algorithms"]["moq"]["curves"]["objective_returns"]
    }
    for name in (
        "table.md",
        "curves_steps.png",
        "curves_return.png",
        "curves_objectives.png",
        "curves_greedy_value.png",
        "greedy_paths.png",
    ):
        assert (out_dir / name).stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp"]  # no staging folder left
    again = helipad(
        "gridworld",
        "compare",
        "--wind",
        "0.1",
        "--runs",
        "3",
        "--episodes",
        "40",
        "--seed",
        "7",
        "--engine",
        "loop",
        "--json",
        "--out",
        str(tmp_path / "b"),
    )
    looped = json.loads(again.stdout)["algorithms"]
    for name, record in summary["algorithms"].items():
        assert looped[name]["converged_fraction"] == record["converged_fraction"]
        assert looped[name]["final_steps_mean"] == record["final_steps_mean"]


def test_compare_runs_only_the_learners_asked_for_and_names_a_wrong_one() -> None:
    out = helipad("gridworld", "compare", "--runs", "2", "--episodes", "20",
                  "--learners", "gpfmorl,gpfmorl-dyna", "--no-plots", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert list(summary["algorithms"]) == ["gpfmorl", "gpfmorl-dyna"]
    assert summary["algorithms"]["gpfmorl-dyna"]["hyperparameters"]["planning"] is True
    bad = helipad("gridworld", "compare", "--learners", "gpfmorl,dyna", "--json")
    assert bad.returncode == 2 and "unknown learner(s) dyna" in bad.stderr


def test_compare_and_sweep_take_the_lambda_learners() -> None:
    out = helipad("gridworld", "compare", "--runs", "2", "--episodes", "20",
                  "--learners", "q,q-lambda,sarsa-lambda", "--no-plots", "--json",
                  "--set", "sarsa-lambda.traces=accumulating",
                  "--set", "q-lambda.trace_decay=0.5")  # fmt: skip
    assert out.returncode == 0, out.stderr
    algorithms = json.loads(out.stdout)["algorithms"]
    assert list(algorithms) == ["q", "q-lambda", "sarsa-lambda"]
    assert algorithms["q"]["hyperparameters"]["trace_decay"] == 0.0
    assert algorithms["q-lambda"]["hyperparameters"]["trace_decay"] == 0.5
    assert algorithms["sarsa-lambda"]["hyperparameters"]["traces"] == "accumulating"
    sweep = helipad("gridworld", "sweep", "--algorithm", "sarsa-lambda", "--grid",
                    "trace_decay=0.5,0.9", "--runs", "2", "--episodes", "20", "--json")  # fmt: skip
    assert sweep.returncode == 0, sweep.stderr
    points = json.loads(sweep.stdout)["points"]
    assert sorted(p["hyperparameters"]["trace_decay"] for p in points) == [0.5, 0.9]
    bad = helipad("gridworld", "compare", "--set", "moq.trace_decay=0.5")
    assert bad.returncode == 2 and "trace_decay is for q and sarsa" in bad.stderr
    bad = helipad("gridworld", "compare", "--set", "q-lambda.traces=dutch")
    assert bad.returncode == 2 and "traces must be one of" in bad.stderr


def test_reproduce_runs_the_theses_learners_as_published() -> None:
    out = helipad("gridworld", "compare", "--runs", "2", "--episodes", "20", "--reproduce",
                  "--no-plots", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    algorithms = json.loads(out.stdout)["algorithms"]
    assert list(algorithms) == ["gpfmorl", "moq", "mosarsa", "q", "sarsa"]
    assert algorithms["gpfmorl"]["hyperparameters"]["loss_aversion"] == 2.25  # published
    bad = helipad("gridworld", "compare", "--reproduce", "--set", "gpfmorl.actor_rate=0.2")
    assert bad.returncode == 2 and "--reproduce runs the thesis's learners" in bad.stderr


def test_bench_json_has_both_rates() -> None:
    out = helipad("gridworld", "bench", "--runs", "2", "--batch", "8", "--episodes", "20", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert set(result) == set(ALGORITHMS)
    for rec in result.values():
        assert rec["steps_per_s"] > 0 and rec["threaded_steps_per_s"] > 0


def test_train_save_and_evaluate_round_trip(tmp_path: Path) -> None:
    agent = tmp_path / "agent.hpol"
    out = helipad(
        "gridworld",
        "train",
        "--algorithm",
        "gpfmorl",
        "--wind",
        "0.1",
        "--episodes",
        "50",
        "--seed",
        "3",
        "--out",
        str(agent),
        "--json",
    )
    assert out.returncode == 0, out.stderr
    trained = json.loads(out.stdout)
    loaded = json.loads(helipad("gridworld", "evaluate", str(agent), "--json").stdout)
    assert loaded["value"] == trained["value"] and loaded["path"] == trained["path"]
    assert loaded["training"]["seed"] == 3 and loaded["algorithm"] == "gpfmorl"
    agent.write_bytes(agent.read_bytes()[:-10])
    bad = helipad("gridworld", "evaluate", str(agent))
    assert bad.returncode == 2 and "agent.hpol" in bad.stderr and bad.stderr.count("\n") == 1


def test_ci_runs_the_readme_test_command() -> None:
    root = Path(__file__).resolve().parents[2]
    readme = (root / "README.md").read_text()
    ci = (root / ".ci" / "run").read_text()
    command = next(line.strip() for line in ci.splitlines() if "pytest" in line)
    assert command in readme


def test_sweep_scores_every_grid_point(tmp_path: Path) -> None:
    out = helipad(
        "gridworld",
        "sweep",
        "--algorithm",
        "gpfmorl",
        "--grid",
        "actor_rate=0.05,0.2",
        "--grid",
        "critic_init=0,1",
        "--runs",
        "2",
        "--episodes",
        "20",
        "--json",
        "--out",
        str(tmp_path / "s"),
    )
    assert out.returncode == 0, out.stderr
    record = json.loads(out.stdout)
    assert len(record["points"]) == 4 and record["seed"] == 2000
    means = [p["mean"] for p in record["points"]]
    assert means == sorted(means, reverse=True)
    for p in record["points"]:
        assert len(p["converged"]) == 4
        assert p["hyperparameters"]["actor_rate"] in (0.05, 0.2)
    assert json.loads((tmp_path / "s" / "sweep.json").read_text()) == record
    bad = helipad("gridworld", "sweep", "--algorithm", "q", "--grid", "alpha=0.1,x")
    assert bad.returncode == 2 and "alpha" in bad.stderr
