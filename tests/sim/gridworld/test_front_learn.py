"""The front a weight loop learns, measured against the exact front."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from control.tabular import TabularConfig
from sim.gridworld.front_learn import FrontStudy, family, learn_front, weight_lattice
from sim.gridworld.learn import LearnerSpec
from sim.gridworld.solver import solve
from sim.gridworld.world import THESIS_HILLS, build_table, windy_hill


@pytest.mark.parametrize(("k", "divisions"), [(2, 1), (2, 5), (3, 3), (3, 4), (4, 2)])
def test_weight_lattice_covers_the_simplex_once(k: int, divisions: int) -> None:
    w = weight_lattice(k, divisions)
    assert w.shape == (math.comb(divisions + k - 1, k - 1), k)
    assert np.allclose(w.max(axis=1), 1.0) and np.all(w >= 0)
    directions = np.round(w / w.sum(axis=1, keepdims=True), 12)
    assert len(np.unique(directions, axis=0)) == len(w)  # no weight twice, up to scale
    steps = np.abs(np.diff(w / w.sum(axis=1, keepdims=True) * divisions, axis=0)).sum(axis=1)
    assert np.median(steps) <= 2 + 1e-9  # neighbours mostly follow each other


def test_the_study_weights_are_the_centre_of_the_three_division_lattice() -> None:
    assert [1.0, 1.0, 1.0] in weight_lattice(3, 3).tolist()
    with pytest.raises(ValueError, match="division"):
        weight_lattice(3, 0)


def test_families_by_the_hills_crossed() -> None:
    assert family([12, 13, 23, 33, 43, 44, 45, 46], THESIS_HILLS, 46) == "over 43"
    assert family([12, 13, 14, 15, 16, 26, 36, 46], THESIS_HILLS, 46) == "over 36"
    assert family([12, 13, 14, 15, 16, 17, 27, 37, 47, 46], THESIS_HILLS, 46) == "around the hills"
    assert family([12, 2, 2], THESIS_HILLS, 46) == "never arrives"
    assert family([12, 13, 23], (), 23) == "reaches the helipad"


@pytest.fixture(scope="module")
def windless() -> dict[str, dict[str, object]]:
    table = build_table(windy_hill(0.0))
    spec = LearnerSpec("moq", tabular=TabularConfig(alpha=0.2, epsilon=0.2))
    return {
        warm: learn_front(table, FrontStudy(spec, divisions=2, runs=3, episodes=150, warm=warm))
        for warm in ("critic", "full", "cold")
    }


def test_learned_front_is_measured_against_the_exact_one(
    windless: dict[str, dict[str, object]],
) -> None:
    record = windless["cold"]
    json.dumps(record)  # a JSON record
    table = build_table(windy_hill(0.0))
    assert [p["family"] for p in record["exact"]["points"]] == ["over 43", "around the hills"]
    per_weight = record["per_weight"]
    assert len(per_weight) == 6
    for entry in per_weight:
        w = np.array(entry["weights"])
        assert entry["optimum"] == pytest.approx(solve(table, w).value_at_start, abs=1e-9)
        assert entry["regret_mean"] >= -1e-9  # no policy beats the exact front
        assert 0.0 <= entry["solved_fraction"] <= 1.0
        assert sum(p["runs"] for p in entry["paths"]) == 3
        got = np.array(entry["value_mean"]) @ w
        assert entry["regret_mean"] == pytest.approx(entry["optimum"] - got, abs=1e-9)
    summary = record["summary"]
    assert summary["weights"] == 6 and summary["exact_points"] == 2
    assert 0 <= summary["exact_points_recovered"] <= 2


def test_warm_starts_for_a_tabular_learner(windless: dict[str, dict[str, object]]) -> None:
    # MOQ has no actor: "critic" and "full" carry the same tables over, "cold" none.
    assert windless["critic"]["per_weight"] == windless["full"]["per_weight"]
    assert windless["full"]["per_weight"] != windless["cold"]["per_weight"]


def test_bad_settings() -> None:
    with pytest.raises(ValueError, match="warm"):
        FrontStudy(LearnerSpec("q"), warm="tepid")
    with pytest.raises(ValueError, match="runs"):
        FrontStudy(LearnerSpec("q"), runs=0)
