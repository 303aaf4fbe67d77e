"""The certainty-equivalence bound: what the study's criterion can reach from n samples."""

from __future__ import annotations

import numpy as np
import pytest

from sim.gridworld.bound import certainty_equivalence, sampled_table
from sim.gridworld.world import build_table, windy_hill


def test_a_sampled_world_keeps_the_outcomes_and_estimates_their_odds() -> None:
    table = build_table(windy_hill(0.2))
    est = sampled_table(table, 4000, np.random.default_rng(0))
    np.testing.assert_array_equal(est.next_state, table.next_state)
    np.testing.assert_allclose(est.prob.sum(axis=2), 1.0)
    np.testing.assert_allclose(est.prob, table.prob, atol=0.03)
    assert np.all(est.prob[table.prob == 0.0] == 0.0)


def test_without_wind_one_sample_is_the_truth_and_with_wind_it_is_not() -> None:
    w = np.ones(3)
    assert certainty_equivalence(build_table(windy_hill(0.0)), w, 1, 5, 0) == 1.0
    windy = build_table(windy_hill(0.2))
    few = certainty_equivalence(windy, w, 3, 30, 0)
    many = certainty_equivalence(windy, w, 5000, 30, 0)
    assert few < 0.5 and many >= 0.9
    with pytest.raises(ValueError, match="positive"):
        certainty_equivalence(windy, w, 0, 5, 0)
