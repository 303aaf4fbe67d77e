"""The tracked region: its fallbacks (sharpened, any size at full resolution) and the
windowed update (``tracked_window`` / ``update_within``) a renderer drawing only that
region relies on."""

from __future__ import annotations

import numpy as np
import pytest

from vision.camera import CameraModel
from vision.detect import NeedsWholeFrame, PadDetector
from vision.fiducials import FiducialSearch, OutsideWindow
from vision.marker import helipad_layout
from vision.synth import Appearance, downward_pose, render_pad

LAYOUT = helipad_layout(0.8)
VGA = CameraModel.from_diagonal_fov(640, 480, 64.0, "vga64")


def _frame(height_m: float, blur_px: float = 0.5, seed: int = 0) -> np.ndarray:
    look = Appearance(texture=40.0, noise_std=2.0, blur_sigma_px=blur_px, gain=0.85)
    pose = downward_pose(height_m, (0.5, -0.3), yaw_deg=30.0)
    return render_pad(LAYOUT, VGA, pose, look, np.random.default_rng(seed))[0]


def _tracking(height_m: float) -> PadDetector:
    detector = PadDetector(LAYOUT, VGA)
    assert detector.update(_frame(height_m)) is not None
    return detector


def _no_whole_frame_search(detector: PadDetector, monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError("a whole-frame search ran")

    monkeypatch.setattr(detector, "_cold", fail)


def test_a_blurred_tracked_pad_is_found_again_in_its_region_sharpened(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    detector = _tracking(8.0)
    blurred = _frame(8.0, blur_px=5.0, seed=1)
    rect, scale = detector._predict_roi(detector._track.last, 640, 480)  # type: ignore[arg-type]
    plain = detector._search.find(blurred, rect, scale, sized=True)
    assert detector._estimate(blurred, plain) is None  # the sized search alone loses it
    _no_whole_frame_search(detector, monkeypatch)
    found = detector.update(blurred)
    assert found is not None and "top" in found.faces


def test_no_window_without_a_live_track() -> None:
    detector = PadDetector(LAYOUT, VGA)
    assert detector.tracked_window(640, 480) is None
    with pytest.raises(NeedsWholeFrame):
        detector.update_within(_frame(5.0), (0, 0, 640, 480))


def test_a_frame_right_only_in_the_window_tracks_as_the_whole_frame() -> None:
    whole, windowed = _tracking(5.0), _tracking(5.0)
    frame = _frame(5.2, seed=3)
    window = windowed.tracked_window(640, 480)
    assert window is not None
    x0, y0, x1, y1 = window
    assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480 and (x1 - x0) * (y1 - y0) < 640 * 480 / 2
    garbage = np.random.default_rng(9).integers(0, 256, frame.shape, dtype=np.uint8)
    garbage[y0:y1, x0:x1] = frame[y0:y1, x0:x1]
    expected = whole.update(frame)
    got = windowed.update_within(garbage, window)
    assert expected is not None
    assert got.ids == expected.ids and got.corners_px == expected.corners_px
    # the track moved on identically: the next windows agree
    assert windowed.tracked_window(640, 480) == whole.tracked_window(640, 480)


def test_a_window_without_the_pad_leaves_the_track_untouched() -> None:
    detector = _tracking(5.0)
    window = detector.tracked_window(640, 480)
    assert window is not None
    blank = np.full((480, 640, 3), 128, np.uint8)
    with pytest.raises(NeedsWholeFrame):
        detector.update_within(blank, window)
    assert detector.tracked_window(640, 480) == window  # not counted as a lost frame
    assert detector.update(_frame(5.0, seed=4)) is not None


def test_a_search_reading_outside_the_window_refuses() -> None:
    search = FiducialSearch(LAYOUT)
    frame = _frame(5.0)
    with pytest.raises(OutsideWindow):
        search.find(frame, (0, 0, 640, 480), 0.5, within=(100, 100, 400, 300))
    assert search.find(frame, (100, 100, 400, 300), 1.0, within=(100, 100, 400, 300)) == (
        search.find(frame, (100, 100, 400, 300), 1.0)
    )
