"""Calibration from rendered chessboard and ChArUco views with known intrinsics."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from vision.boards import render_board_views
from vision.calibrate import BoardSpec, calibrate_views, find_board
from vision.camera import CalibrationError, CameraModel

CAMERA = CameraModel(640, 480, 520.0, 522.0, 319.5, 241.0, name="rendered")
SIZE = (640, 480)


def render_views(board: BoardSpec, n: int, seed: int) -> list[NDArray[np.uint8]]:
    return render_board_views(board, CAMERA, n, np.random.default_rng(seed))


@pytest.mark.parametrize(
    "board", [BoardSpec("chessboard", 7, 10, 0.025), BoardSpec("charuco", 5, 7, 0.04)]
)
def test_calibration_recovers_the_intrinsics(board: BoardSpec) -> None:
    seed = 5
    views = [find_board(img, board, f"v{i}") for i, img in enumerate(render_views(board, 8, seed))]
    found = [v for v in views if v is not None]
    assert len(found) >= 7, f"seed {seed}"
    result = calibrate_views(found, SIZE, min_views=5)
    cam = result.camera
    assert result.rms_px < 0.3
    assert cam.fx_px == pytest.approx(520.0, rel=0.01) and cam.fy_px == pytest.approx(
        522.0, rel=0.01
    )
    assert cam.cx_px == pytest.approx(319.5, abs=5) and cam.cy_px == pytest.approx(241.0, abs=5)


def test_no_board_and_too_few_views_are_errors() -> None:
    board = BoardSpec()
    assert find_board(np.full((480, 640), 128, np.uint8), board) is None
    views = [v for v in (find_board(i, board) for i in render_views(board, 2, 1)) if v is not None]
    with pytest.raises(CalibrationError, match="at least 5"):
        calibrate_views(views, SIZE)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": "dots"}, "board must be"),
        ({"rows": 2}, "count the squares"),
        ({"rows": 7, "cols": 7}, "quarter"),
        ({"square_m": -1.0}, "square_m"),
        ({"kind": "charuco", "marker_m": 0.05}, "marker_m"),
        ({"dictionary": "DICT_NOPE"}, "dictionary"),
    ],
)
def test_board_validation_says_how_to_fix(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        BoardSpec(**kwargs)  # type: ignore[arg-type]
