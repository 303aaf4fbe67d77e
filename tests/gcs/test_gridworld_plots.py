"""The grid-world study figures: real PNGs from synthetic study records.

The records follow ``helipad.gridworld.compare/1``; curves come from a seeded generator
(seed printed by each test that draws it).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from gcs.plots.gridworld import (
    SCHEMA,
    StudyResultError,
    plot_greedy_paths,
    plot_learning_curves,
    write_all,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXPECTED = {
    "curves_steps.png",
    "curves_return.png",
    "curves_objectives.png",
    "curves_greedy_value.png",
    "greedy_paths.png",
}
SEED = 20240611


def _band(rng: np.random.Generator, episodes: int, start: float, end: float) -> dict[str, Any]:
    t = np.linspace(0.0, 1.0, episodes)
    rate = rng.uniform(2.0, 12.0)  # each algorithm learns at its own pace
    mean = start + (end - start) * (1 - np.exp(-rate * t))
    mean += rng.normal(0, 0.003, episodes) * abs(end - start)
    spread = np.abs(rng.normal(0.1, 0.03, episodes)) * abs(end - start) * np.exp(-rate * t / 2)
    return {"mean": mean.tolist(), "lo": (mean - spread).tolist(), "hi": (mean + spread).tolist()}


def _record(
    rng: np.random.Generator, episodes: int, objectives: list[str], paths: list[dict[str, Any]]
) -> dict[str, Any]:
    steps = _band(rng, episodes, 300.0, 10.0)
    steps["mean"] = np.clip(steps["mean"], 1.0, None).tolist()
    steps["lo"] = np.clip(steps["lo"], 1.0, None).tolist()
    return {
        "converged_fraction": float(rng.uniform(0.5, 1.0)),
        "median_episodes_to_converge": float(rng.integers(5, episodes)),
        "final_steps_mean": 11.2,
        "final_return_vector": [0.0] * len(objectives),
        "boundary_hits_mean": 3.0,
        "wall_s": 0.1,
        "curves": {
            "steps": steps,
            "scalarised_return": _band(rng, episodes, -20.0, 0.5),
            "greedy_value": _band(rng, episodes, -5.0, 0.39),
            "objective_returns": {o: _band(rng, episodes, -1.0, 0.5) for o in objectives},
        },
        "greedy_paths": paths,
    }


def windy_hill_result(seed: int = SEED, episodes: int = 20) -> dict[str, Any]:
    """10×10 Windy Hill World, three algorithms, NaN/None holes, one without paths."""
    rng = np.random.default_rng(seed)
    objectives = ["helipad", "boundary", "hills"]
    blue = [12, 22, 32, 33, 43, 44, 45, 46]  # 7 moves over the small hill at 43
    green = [12, 13, 14, 15, 16, 17, 27, 37, 47, 46]  # 9 moves round the hills
    algorithms = {
        "q": _record(rng, episodes, objectives, [{"path": blue, "runs": 12}]),
        "gpfmorl": _record(
            rng, episodes, objectives, [{"path": green, "runs": 57}, {"path": blue, "runs": 43}]
        ),
        "moq": _record(rng, episodes, objectives, []),
    }
    curves = algorithms["q"]["curves"]
    curves["steps"]["mean"][3] = None
    curves["greedy_value"]["mean"][5] = float("nan")
    curves["scalarised_return"]["lo"][2:6] = [None] * 4
    return {
        "schema": SCHEMA,
        "world": {
            "name": "windy-hill",
            "size": 10,
            "start": 12,
            "goal": 46,
            "hills": [[43, -0.1], [53, -0.2], [34, -0.4], [35, -0.6], [36, -0.8]],
            "wind_mode": "cross",
            "wind_prob": 0.2,
        },
        "weights": [1.0, 1.0, 1.0],
        "objectives": objectives,
        "runs": 100,
        "episodes": episodes,
        "seed": 0,
        "tolerance": 0.02,
        "optimal": {"value": 0.397, "path": green, "moves": 9},
        "algorithms": algorithms,
    }


def small_world_result(seed: int = SEED, episodes: int = 20) -> dict[str, Any]:
    """5×5 world without hills (two objectives), a looping path and an unknown algorithm."""
    rng = np.random.default_rng(seed)
    objectives = ["helipad", "boundary"]
    straight = [7, 8, 13]
    looping = [7, 2, 2]  # walks into the boundary and bumps the outer wall
    return {
        "schema": SCHEMA,
        "world": {"name": "small", "size": 5, "start": 7, "goal": 13, "hills": []},
        "weights": [1.0, 0.5],
        "objectives": objectives,
        "runs": 10,
        "episodes": episodes,
        "seed": 1,
        "optimal": {"value": 0.95, "path": straight, "moves": 2},
        "algorithms": {
            "sarsa": _record(rng, episodes, objectives, [{"path": straight, "runs": 9}]),
            "mosarsa": _record(rng, episodes, objectives, [{"path": looping, "runs": 6}]),
            "custom": _record(rng, episodes, objectives, [{"path": straight, "runs": 10}]),
        },
    }


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    image = imread(path)
    assert image.shape[0] > 200 and image.shape[1] > 200, (path, image.shape)
    assert float(np.std(image)) > 0.0, f"{path} is blank"


@pytest.mark.parametrize("build", [windy_hill_result, small_world_result])
def test_write_all_writes_every_figure(build: Any, tmp_path: Path) -> None:
    print(f"seed {SEED}")
    out_dir = tmp_path / "figures"  # not created yet: write_all makes it
    paths = write_all(build(), out_dir)
    assert {p.name for p in paths} == EXPECTED
    assert all(p.parent == out_dir for p in paths)
    for path in paths:
        assert_png(path)


def test_curves_that_are_all_missing_are_skipped(tmp_path: Path) -> None:
    print(f"seed {SEED}")
    result = windy_hill_result()
    curves = result["algorithms"]["moq"]["curves"]
    n = result["episodes"]
    curves["steps"] = {"mean": [None] * n, "lo": [None] * n, "hi": [None] * n}
    curves["greedy_value"] = {"mean": [float("nan")] * n, "lo": [], "hi": []}
    result["optimal"]["value"] = None
    for path in plot_learning_curves(result, tmp_path):
        assert_png(path)


def test_larger_world_without_optimal_path(tmp_path: Path) -> None:
    print(f"seed {SEED}")
    result = small_world_result()
    result["world"].update(size=40, start=42, goal=800)
    result["optimal"]["path"] = []
    result["algorithms"] = {"sarsa": result["algorithms"]["sarsa"]}
    result["algorithms"]["sarsa"]["greedy_paths"] = [{"path": [42, 43, 83], "runs": 3}]
    assert_png(plot_greedy_paths(result, tmp_path))


@pytest.mark.parametrize(
    ("key", "function"),
    [
        ("world.size", write_all),
        ("world", plot_greedy_paths),
        ("optimal.path", plot_greedy_paths),
        ("algorithms", plot_learning_curves),
        ("algorithms.q.curves", plot_learning_curves),
        ("algorithms.q.curves.greedy_value", plot_learning_curves),
        ("algorithms.gpfmorl.curves.objective_returns.hills", plot_learning_curves),
        ("algorithms.moq.greedy_paths", plot_greedy_paths),
    ],
)
def test_missing_key_is_named(key: str, function: Any, tmp_path: Path) -> None:
    result = windy_hill_result()
    *parents, last = key.split(".")
    node = result
    for part in parents:
        node = node[part]
    del node[last]
    with pytest.raises(KeyError, match=rf"missing required key '{key}'"):
        function(result, tmp_path)
    with pytest.raises(ValueError, match="helipad gridworld compare --json"):
        function(copy.deepcopy(result), tmp_path)


def test_bad_values_are_rejected(tmp_path: Path) -> None:
    result = windy_hill_result()
    result["schema"] = "helipad.gridworld.compare/2"
    with pytest.raises(ValueError, match="schema"):
        write_all(result, tmp_path)
    result = windy_hill_result()
    result["algorithms"]["q"]["greedy_paths"][0]["path"] = [12, 101]
    with pytest.raises(ValueError, match=r"outside 1\.\.100: \[101\]"):
        plot_greedy_paths(result, tmp_path)
    with pytest.raises(StudyResultError, match="must be a mapping"):
        plot_learning_curves([], tmp_path)  # type: ignore[arg-type]
