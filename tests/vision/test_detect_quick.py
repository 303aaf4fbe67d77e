"""The time-bounded search: ``update_quick`` (cheap passes only), ``search_deep`` (the rest,
on another thread) and ``adopt`` (a slow find handed to the track)."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from vision.camera import CameraModel
from vision.detect import DetectorConfig, PadDetector
from vision.marker import helipad_layout
from vision.synth import Appearance, downward_pose, render_pad

LAYOUT = helipad_layout(0.8)
VGA = CameraModel.from_diagonal_fov(640, 480, 64.0, "vga64")
LOOK = Appearance(texture=40.0, noise_std=2.0, blur_sigma_px=0.5, gain=0.85)


def _frame(height_m: float, miss: tuple[float, float] = (0.5, -0.3), seed: int = 0) -> np.ndarray:
    pose = downward_pose(height_m, miss, yaw_deg=30.0)
    return render_pad(LAYOUT, VGA, pose, LOOK, np.random.default_rng(seed))[0]


def _only_deep_finds() -> np.ndarray:
    """A frame whose pad is too small for the half-resolution pass, found at full."""
    for height in np.arange(15.0, 26.0, 0.5):
        frame = _frame(float(height))
        found, deferred = PadDetector(LAYOUT, VGA).update_quick(frame)
        if found is None and deferred and PadDetector(LAYOUT, VGA).search_deep(frame):
            return frame
    pytest.fail("no height between 15 and 26 m needs the full-resolution pass")


def test_a_pad_the_cheap_passes_see_is_found_without_deferring() -> None:
    found, deferred = PadDetector(LAYOUT, VGA).update_quick(_frame(4.0))
    assert found is not None and "top" in found.faces
    assert not deferred


def test_a_blank_frame_defers_and_the_deep_search_finds_nothing() -> None:
    blank = np.full((480, 640, 3), 128, np.uint8)
    detector = PadDetector(LAYOUT, VGA)
    assert detector.update_quick(blank) == (None, True)
    assert detector.search_deep(blank) is None


def test_quick_then_deep_finds_what_update_finds() -> None:
    frame = _only_deep_finds()
    full = PadDetector(LAYOUT, VGA).update(frame)
    deep = PadDetector(LAYOUT, VGA).search_deep(frame)
    assert full is not None and deep is not None
    assert math.dist(full.center_px, deep.center_px) < 1e-6


def test_an_adopted_slow_find_is_tracked_in_the_next_frame() -> None:
    frame = _only_deep_finds()
    detector = PadDetector(LAYOUT, VGA)
    assert detector.update_quick(frame)[0] is None
    found = detector.search_deep(frame)
    assert found is not None
    assert detector.update_quick(frame)[0] is None  # a frame passed meanwhile
    assert detector.adopt(found, frames_ago=1)
    tracked, deferred = detector.update_quick(frame)  # the tracker's region now has it
    assert tracked is not None and not deferred
    assert math.dist(tracked.center_px, found.center_px) < 1.0


def test_adopt_refuses_when_the_track_already_has_the_pad_or_the_find_is_old() -> None:
    near = _frame(4.0)
    detector = PadDetector(LAYOUT, VGA)
    current = detector.update_quick(near)[0]
    assert current is not None
    assert not detector.adopt(current, frames_ago=0)  # found in this very frame already
    stale = PadDetector(LAYOUT, VGA)
    limit = DetectorConfig().max_lost_frames
    assert not stale.adopt(current, frames_ago=limit + 1)
    assert stale.adopt(current, frames_ago=limit)


def test_adopt_refuses_a_find_that_contradicts_a_live_track() -> None:
    detector = PadDetector(LAYOUT, VGA)
    assert detector.update_quick(_frame(6.0, (0.0, 0.0)))[0] is not None
    assert detector.update_quick(np.full((480, 640, 3), 128, np.uint8))[0] is None  # lost 1
    elsewhere = PadDetector(LAYOUT, VGA).detect(_frame(6.0, (-1.4, 0.9)))  # ~180 px away
    assert elsewhere is not None
    assert not detector.adopt(elsewhere, frames_ago=0)
    nearby = PadDetector(LAYOUT, VGA).detect(_frame(6.0, (0.1, 0.0)))
    assert nearby is not None
    assert detector.adopt(nearby, frames_ago=0)


def test_the_deep_search_runs_beside_the_tracker() -> None:
    """search_deep on a worker thread while update_quick tracks: both give their results."""
    slow, near = _only_deep_finds(), _frame(4.0)
    detector = PadDetector(LAYOUT, VGA)
    results: list[object] = []
    worker = threading.Thread(
        target=lambda: results.extend(detector.search_deep(slow) for _ in range(3))
    )
    worker.start()
    tracked = [detector.update_quick(near)[0] for _ in range(20)]
    worker.join()
    assert all(t is not None for t in tracked)
    assert len(results) == 3 and all(r is not None for r in results)


def test_quick_budget_is_validated() -> None:
    with pytest.raises(ValueError, match="quick_max_px"):
        DetectorConfig(quick_max_px=-1)


def test_while_the_track_lives_the_slow_passes_search_only_where_the_gate_accepts() -> None:
    detector = PadDetector(LAYOUT, VGA)
    tracked = detector.update(_frame(6.0, (0.0, 0.0)))
    assert tracked is not None
    calls: list[tuple[tuple[int, int, int, int], float, bool]] = []
    find = detector._search.find

    def spy(frame: np.ndarray, rect: tuple[int, int, int, int], scale: float, **kw: object):  # type: ignore[no-untyped-def]
        calls.append((rect, scale, bool(kw.get("sized"))))
        return find(frame, rect, scale, **kw)  # type: ignore[arg-type]

    detector._search.find = spy  # type: ignore[method-assign,assignment]
    assert detector.update(np.full((480, 640, 3), 128, np.uint8)) is None  # the pad vanished
    whole = [rect for rect, scale, sized in calls if not sized and rect == (0, 0, 640, 480)]
    near = [rect for rect, scale, sized in calls if not sized and rect != (0, 0, 640, 480)]
    assert len(whole) == 1  # the cheap half-resolution pass
    assert len(near) >= 3  # full resolution, sharpened, relit, ... around the prediction
    cx, cy = tracked.center_px
    for x0, y0, x1, y1 in near:
        assert x0 < cx < x1 and y0 < cy < y1
        assert (x1 - x0) * (y1 - y0) <= 0.6 * 640 * 480
    calls.clear()
    detector.reset()  # no track: every pass searches the whole frame
    detector.update(np.full((480, 640, 3), 128, np.uint8))
    assert calls and all(rect == (0, 0, 640, 480) for rect, _, _ in calls)
