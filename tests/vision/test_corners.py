"""Sub-pixel corners: the mean side, the edge lines' fit and where they meet."""

from __future__ import annotations

import math

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vision.corners import _fit_lines, _meet, quad_side, refine_corners

coordinate = st.floats(-500.0, 500.0, allow_nan=False)


@given(st.lists(st.tuples(coordinate, coordinate), min_size=4, max_size=4))
def test_the_mean_side_is_the_mean_of_the_four_sides(corners: list[tuple[float, float]]) -> None:
    quad = np.array(corners, dtype=np.float64)
    d = quad[[1, 2, 3, 0]] - quad
    assert math.isclose(quad_side(quad), float(np.hypot(d[:, 0], d[:, 1]).mean()), abs_tol=1e-9)


def _reference_line(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre)
    return centre, vt[0]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
    st.integers(0, 2**32 - 1),
)
def test_each_edge_line_is_the_total_least_squares_fit_of_its_valid_points(
    angles: list[float], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    n = 12
    pts = np.empty((4, n, 2))
    ok = rng.random((4, n)) < 0.8
    ok[:, :4] = True  # at least four points per edge
    for k, a in enumerate(angles):
        t = rng.uniform(-20, 20, n)
        pts[k] = rng.uniform(-50, 50, 2) + t[:, None] * [math.cos(a), math.sin(a)]
        pts[k] += rng.normal(0, 0.2, (n, 2))
        pts[k][~ok[k]] = rng.uniform(-1e3, 1e3, (int((~ok[k]).sum()), 2))  # ignored outliers
    fitted = _fit_lines(pts, ok)
    assert fitted is not None
    centres, directions = fitted
    for k in range(4):
        centre, direction = _reference_line(pts[k][ok[k]])
        assert np.allclose(centres[k], centre, atol=1e-9)
        assert abs(abs(float(directions[k] @ direction)) - 1.0) < 1e-6


def test_too_few_points_on_an_edge_is_no_fit() -> None:
    ok = np.ones((4, 6), bool)
    ok[2, 3:] = False
    assert _fit_lines(np.zeros((4, 6, 2)), ok) is None


def test_lines_meet_at_their_intersections_and_parallel_ones_nowhere() -> None:
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    centres = (square + square[[1, 2, 3, 0]]) / 2  # mid-edges: edge k from corner k to k+1
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    assert np.allclose(_meet(centres, directions), square)
    directions[1] = directions[0]
    corners = _meet(centres, directions)
    assert np.isnan(corners[1]).all() and np.isfinite(corners[[0, 3]]).all()


def test_a_blurred_square_is_found_to_a_tenth_of_a_pixel() -> None:
    truth = np.array([[40.3, 30.7], [101.6, 34.2], [98.1, 95.4], [37.2, 92.9]])
    k = 8  # drawn 8 times finer, then averaged down: exact area coverage at the edges
    fine = np.full((130 * k, 140 * k), 230, np.uint8)
    corners = np.round(((truth + 0.5) * k - 0.5) * 16).astype(np.int32)  # pixel centres
    cv2.fillConvexPoly(fine, corners, 20, cv2.LINE_8, 4)
    image = cv2.resize(fine, (140, 130), interpolation=cv2.INTER_AREA)
    blurred = np.asarray(cv2.GaussianBlur(image, (0, 0), 1.0), np.uint8)
    rough = truth + np.random.default_rng(0).normal(0, 0.8, truth.shape)
    refined = refine_corners(blurred, rough)
    assert np.abs(refined - truth).max() < 0.1, refined - truth
