"""The detector's harder cases: an H without the nested code, reflections, heavy blur."""

from __future__ import annotations

import math

import cv2
import numpy as np

from vision.camera import SITL_DOWNWARD
from vision.cells import MIN_NESTED_DARKNESS, nested_darkness
from vision.detect import PadDetector
from vision.fiducials import FiducialSearch
from vision.marker import helipad_layout
from vision.synth import Appearance, downward_pose, project_points, render_pad

LAYOUT = helipad_layout()
FULL = (0, 0, SITL_DOWNWARD.width_px, SITL_DOWNWARD.height_px)


def _grey(frame: np.ndarray) -> np.ndarray:
    return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), np.uint8)


def test_an_h_without_the_nested_code_is_not_the_pad() -> None:
    pose = downward_pose(2.5, (0.1, -0.05), yaw_deg=20.0)
    frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, Appearance())
    big = truth.fiducials_px[269]
    real = nested_darkness(_grey(frame), big, LAYOUT, 269)
    assert real is not None and real > 0.4
    assert PadDetector(LAYOUT, SITL_DOWNWARD).detect(frame) is not None
    # paint the nested codes' square (with its quiet zone) white: an H on a square remains
    small = LAYOUT.corners_3d[45]
    quiet = small.mean(axis=0) + (8.0 / 6.0) * (small - small.mean(axis=0))
    painted = frame.copy()
    pts = np.round(project_points(SITL_DOWNWARD, pose, quiet) * 16).astype(np.int32)
    cv2.fillConvexPoly(painted, pts, (255, 255, 255), cv2.LINE_AA, 4)
    fake = nested_darkness(_grey(painted), big, LAYOUT, 269)
    assert fake is not None and fake < MIN_NESTED_DARKNESS
    assert PadDetector(LAYOUT, SITL_DOWNWARD).detect(painted) is None


def test_a_reflection_across_the_big_code_is_taken_out() -> None:
    pose = downward_pose(3.5, (0.2, 0.1), yaw_deg=25.0, tilt_deg=5.0)
    look = Appearance(gain=0.7, noise_std=1.0)
    frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, look, np.random.default_rng(1))
    assert truth.centre_px is not None
    cx, cy = truth.centre_px
    ys, xs = np.mgrid[0 : frame.shape[0], 0 : frame.shape[1]]
    glare = 180.0 * np.exp(-(((xs - cx - 10) / 18.0) ** 2 + ((ys - cy) / 18.0) ** 2))
    shiny = np.clip(frame + glare[..., None], 0, 255).astype(np.uint8)
    search = FiducialSearch(LAYOUT)
    assert search.find(shiny, FULL, 1.0) == []  # OpenCV's own thresholds fail here
    det = PadDetector(LAYOUT, SITL_DOWNWARD).detect(shiny)
    assert det is not None and 269 in det.ids
    assert math.dist(det.center_px, truth.centre_px) <= 0.5


def test_a_heavily_blurred_small_pad_is_found_sharpened() -> None:
    pose = downward_pose(7.0, (0.3, 0.1), yaw_deg=45.0, tilt_deg=5.0)
    look = Appearance(gain=0.8, noise_std=1.5, blur_sigma_px=2.0)
    frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, look, np.random.default_rng(1))
    assert truth.centre_px is not None and truth.pad_px_across < 40
    assert FiducialSearch(LAYOUT).find(frame, FULL, 1.0) == []
    det = PadDetector(LAYOUT, SITL_DOWNWARD).detect(frame)
    assert det is not None and det.ids == (269,)
    assert math.dist(det.center_px, truth.centre_px) <= 1.0


def test_a_small_code_in_heavy_blur_is_found_enlarged_and_sharpened() -> None:
    # 1.2 m up, the big code cut by the frame's top edge: only the 8 cm code is whole, at
    # about 20 px, under a 1.9 px blur
    pose = downward_pose(1.2, (0.0, -0.28), yaw_deg=15.0)
    look = Appearance(noise_std=2.0, blur_sigma_px=1.9, gain=0.8, offset=10.0)
    frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, look, np.random.default_rng(3))
    assert 269 not in truth.visible_ids and 45 in truth.visible_ids
    search = FiducialSearch(LAYOUT)
    for kwargs in ({}, {"sharpen": True}, {"relight": True}):
        assert search.find(frame, FULL, 1.0, **kwargs) == []  # the earlier searches miss it
    det = PadDetector(LAYOUT, SITL_DOWNWARD).detect(frame)
    assert det is not None and det.ids == (45,)
    assert truth.centre_px is not None
    assert math.dist(det.center_px, truth.centre_px) <= 3.0
