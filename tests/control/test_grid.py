"""Tests for control.grid: cells, goal regions, zones and the deviation log."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.grid import (
    DeviationLog,
    GridConfig,
    Zone,
    cell_centre,
    cell_of,
    goal_cells,
    summarise_zones,
    zone_of,
)
from control.signals import CameraName

G5, G10 = GridConfig(5), GridConfig(10)


def test_thesis_goal_cells_on_5x5() -> None:
    assert goal_cells(G5, CameraName.DOWN) == {13}
    assert goal_cells(G5, CameraName.FORWARD) == {23}


def test_10x10_goal_blocks_cover_the_same_image_region() -> None:
    assert goal_cells(G10, CameraName.DOWN) == {45, 46, 55, 56}
    assert goal_cells(G10, CameraName.FORWARD) == {85, 86, 95, 96}


def test_cells_are_row_major_from_top_left() -> None:
    assert cell_of(G5, -0.99, -0.99) == 1
    assert cell_of(G5, 0.99, -0.99) == 5
    assert cell_of(G5, -0.99, 0.99) == 21
    assert cell_of(G5, 0.0, 0.0) == 13
    assert cell_of(G5, 0.0, 0.8) == 23
    assert cell_of(G10, 0.05, 0.05) == 56
    assert cell_of(G5, 5.0, -7.0) == 5  # outside: the nearest border cell
    assert cell_of(G5, math.nan, 0.0) is None
    assert cell_of(G5, math.inf, 0.0) is None


@given(st.integers(1, 25))
def test_cell_centre_round_trips(cell: int) -> None:
    assert cell_of(G5, *cell_centre(G5, cell)) == cell


def test_zones() -> None:
    assert zone_of(G5, CameraName.DOWN, 13) == Zone.GOAL
    assert zone_of(G5, CameraName.DOWN, 7) == Zone.SAFE
    assert zone_of(G5, CameraName.DOWN, 1) == Zone.DANGER
    assert zone_of(G5, CameraName.DOWN, 23) == Zone.DANGER
    assert zone_of(G5, CameraName.FORWARD, 23) == Zone.GOAL  # goal excluded from danger
    assert zone_of(G5, CameraName.FORWARD, 13) == Zone.SAFE
    assert zone_of(G5, CameraName.DOWN, None) == Zone.LOST
    danger = [c for c in range(1, 101) if zone_of(G10, CameraName.DOWN, c) == Zone.DANGER]
    assert len(danger) == 36


def test_config_validation_says_how_to_fix() -> None:
    with pytest.raises(ValueError, match="5 or 10"):
        GridConfig(2)
    with pytest.raises(ValueError, match="goal_half_width"):
        GridConfig(5, goal_half_width=1.5)
    with pytest.raises(ValueError, match="holds no cell centre"):
        GridConfig(10, goal_half_width=0.05)


def test_deviation_log_counts_the_thesis_measures() -> None:
    log = DeviationLog()
    seq = [(7, Zone.SAFE), (7, Zone.SAFE), (8, Zone.SAFE), (3, Zone.DANGER), (None, Zone.LOST),
           (8, Zone.SAFE), (13, Zone.GOAL), (12, Zone.SAFE), (13, Zone.GOAL), (2, Zone.DANGER),
           (1, Zone.DANGER), (6, Zone.DANGER)]  # fmt: skip
    appended = [log.record(c, z) for c, z in seq]
    assert appended[1] is False  # same cell, same zone: no transition
    s = log.summary()
    assert s.transitions == 11
    assert s.first_reach == 6
    assert s.reached == 2
    assert s.lost == 1
    assert s.flat_ridges == 2  # 7->8 (safe) and 2->1->6 (danger)
    assert s.flat_transitions == 3
    assert s.zone_share == pytest.approx((2 / 11, 4 / 11, 4 / 11, 1 / 11))


def test_deviation_log_rejects_inconsistent_entries() -> None:
    with pytest.raises(ValueError, match="lost means no cell"):
        DeviationLog().record(None, Zone.SAFE)


def test_empty_summary() -> None:
    s = summarise_zones([])
    assert (s.transitions, s.first_reach, s.reached, s.lost, s.flat_ridges) == (0, None, 0, 0, 0)


@given(st.lists(st.sampled_from(list(Zone)), max_size=60))
def test_summary_invariants(zones: list[Zone]) -> None:
    s = summarise_zones(zones)
    assert s.transitions == len(zones)
    assert s.reached <= zones.count(Zone.GOAL)
    assert (s.first_reach is None) == (Zone.GOAL not in zones)
    if zones:
        assert sum(s.zone_share) == pytest.approx(1.0)
    assert s.flat_transitions >= s.flat_ridges
    assert s.flat_transitions + (s.transitions - s.flat_transitions) == len(zones)
