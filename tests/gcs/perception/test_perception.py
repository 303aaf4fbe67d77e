"""The one perception path: every frame is searched, a frame costs at most the cheap passes,
deep searches run on a worker (daemon) or inline (simulation) and their find reaches the
track with a later frame, a camera switch starts cold, errors are counted or raised."""

from __future__ import annotations

import time
from unittest import mock

import numpy as np
import pytest

from control.signals import CameraName
from gcs.perception import DEEP_MAX_AGE_S, InlineExecutor, Perception, observation_of
from vision.camera import CameraModel
from vision.detect import PadDetector
from vision.marker import helipad_layout
from vision.synth import Appearance, downward_pose, render_pad

LAYOUT = helipad_layout(0.8)
VGA = CameraModel.from_diagonal_fov(640, 480, 64.0, "vga64")
LOOK = Appearance(texture=40.0, noise_std=2.0, blur_sigma_px=0.5, gain=0.85)
MODELS = {CameraName.FORWARD: VGA, CameraName.DOWN: VGA}


def _small_pad_frame() -> np.ndarray:
    """A frame where only the full-resolution pass finds the (small) pad."""
    for height in np.arange(15.0, 26.0, 0.5):
        pose = downward_pose(float(height), (0.5, -0.3), yaw_deg=30.0)
        frame = render_pad(LAYOUT, VGA, pose, LOOK, np.random.default_rng(0))[0]
        quick = PadDetector(LAYOUT, VGA).update_quick(frame)[0]
        if quick is None and PadDetector(LAYOUT, VGA).update(frame) is not None:
            return frame
    pytest.fail("no height needs the full-resolution pass")


def _near_pad_frame() -> np.ndarray:
    pose = downward_pose(3.0, (0.2, -0.1), yaw_deg=10.0)
    return render_pad(LAYOUT, VGA, pose, LOOK, np.random.default_rng(0))[0]


def _inline(**kw: object) -> Perception:
    return Perception(models=MODELS, layout=LAYOUT, executor=InlineExecutor(), **kw)  # type: ignore[arg-type]


def test_a_deep_find_on_a_worker_reaches_the_track_a_few_frames_later() -> None:
    frame, perception = _small_pad_frame(), Perception(models=MODELS, layout=LAYOUT)
    try:
        first = perception.look(CameraName.DOWN, frame, 0.0)
        assert first.detection is None and first.observation is None
        assert perception.deep_runs == 1
        t = 0.0
        deadline = time.monotonic() + 10.0
        while perception.deep_adopted == 0 and time.monotonic() < deadline:
            time.sleep(0.01)  # frames keep coming at 100 Hz while the deep search runs
            t += 0.01
            perception.look(CameraName.DOWN, frame, t)
        assert perception.deep_adopted == 1
        after = perception.look(CameraName.DOWN, frame, t + 0.01)
        assert after.detection is not None and after.observation is not None
        assert perception.deep_runs == 1  # one deep search at a time, none once tracking
    finally:
        perception.close()


def test_inline_the_deep_find_arrives_with_the_next_frame() -> None:
    frame, perception = _small_pad_frame(), _inline()
    first = perception.look(CameraName.DOWN, frame, 0.0)
    assert first.detection is None and perception.deep_runs == 1
    second = perception.look(CameraName.DOWN, frame, 1 / 30)
    assert second.detection is not None and perception.deep_adopted == 1
    assert second.observation is not None and second.observation.stamp_s == pytest.approx(1 / 30)
    assert perception.frames == 2


def test_a_stale_deep_find_is_dropped() -> None:
    frame, perception = _small_pad_frame(), _inline()
    perception.look(CameraName.DOWN, frame, 0.0)
    blank = np.full_like(frame, 128)
    late = perception.look(CameraName.DOWN, blank, DEEP_MAX_AGE_S + 0.1)
    assert late.detection is None and perception.deep_adopted == 0


@pytest.mark.parametrize(("interval_s", "max_s"), [(0.0, 0.0), (0.1, 0.8), (0.5, 0.5)])
def test_deep_searches_back_off_while_they_find_nothing(interval_s: float, max_s: float) -> None:
    blank = np.full((480, 640, 3), 90, np.uint8)
    perception = _inline(deep_interval_s=interval_s, deep_max_interval_s=max_s)
    stamps = [k / 30 for k in range(60)]
    for t in stamps:
        perception.look(CameraName.FORWARD, blank, t)
    assert perception.frames == len(stamps)
    expected, due, misses = 0, 0.0, 0  # the schedule: spacing doubles per miss, capped
    for t in stamps:
        if t >= due - 1e-9:
            expected += 1
            due = t + min(interval_s * 2.0**misses, max_s)
            misses += 1
    assert perception.deep_runs == expected
    if interval_s == 0.0:
        assert expected == len(stamps)  # inline and unspaced: one per frame while lost


def test_a_find_resets_the_deep_search_spacing() -> None:
    small, perception = _small_pad_frame(), _inline(deep_interval_s=0.1, deep_max_interval_s=0.8)
    blank = np.full_like(small, 90)
    for k in range(20):  # a second and a half of nothing: the spacing has grown
        perception.look(CameraName.DOWN, blank, k / 30)
    runs = perception.deep_runs
    t = 20 / 30
    while perception.deep_runs == runs:  # the next deep search, on the pad
        perception.look(CameraName.DOWN, small, t)
        t += 1 / 30
    perception.look(CameraName.DOWN, small, t)  # its find becomes the track
    assert perception.deep_adopted == 1
    for k in range(1, 6):  # lost again: the next deep search comes at the short spacing
        perception.look(CameraName.DOWN, blank, t + k / 30)
    assert perception.deep_runs >= runs + 2


def test_every_frame_is_searched_and_its_capture_time_kept() -> None:
    frame, perception = _near_pad_frame(), _inline()
    stamps = [10.0 + k / 30 for k in range(5)]
    sightings = [perception.look(CameraName.DOWN, frame, t) for t in stamps]
    assert perception.frames == 5
    assert [s.stamp_s for s in sightings] == stamps
    assert all(s.detection is not None for s in sightings)
    obs = sightings[-1].observation
    assert obs == observation_of(sightings[-1].detection, CameraName.DOWN, stamps[-1])  # type: ignore[arg-type]


def test_a_camera_switch_starts_the_other_camera_cold() -> None:
    frame, perception = _near_pad_frame(), _inline()
    perception.look(CameraName.DOWN, frame, 0.0)
    h, w = frame.shape[:2]
    assert perception.tracked_window(CameraName.DOWN, w, h, 0.03) is not None
    perception.look(CameraName.FORWARD, np.full_like(frame, 90), 0.06)
    assert perception.tracked_window(CameraName.DOWN, w, h, 0.1) is None  # not the last camera
    back = perception.look(CameraName.DOWN, frame, 0.1)
    assert back.detection is not None  # found again by a fresh search, not a stale track


def test_a_detector_error_is_no_pad_counted_and_logged(caplog: pytest.LogCaptureFixture) -> None:
    frame, perception = _near_pad_frame(), _inline()
    with mock.patch.object(PadDetector, "update_quick", side_effect=RuntimeError("boom")):
        sighting = perception.look(CameraName.DOWN, frame, 0.0)
    assert sighting.detection is None and sighting.observation is None
    assert perception.errors == 1
    assert "detector failed" in caplog.text and "RuntimeError: boom" in caplog.text


def test_strict_perception_raises_the_detector_error() -> None:
    frame, perception = _near_pad_frame(), _inline(strict=True)
    with (
        mock.patch.object(PadDetector, "update_quick", side_effect=RuntimeError("boom")),
        pytest.raises(RuntimeError, match="boom"),
    ):
        perception.look(CameraName.DOWN, frame, 0.0)


def test_a_deep_spacing_that_cannot_be_is_refused() -> None:
    with pytest.raises(ValueError, match="deep_interval_s"):
        Perception(deep_interval_s=-1.0)
    with pytest.raises(ValueError, match="deep_max_interval_s"):
        Perception(deep_interval_s=0.5, deep_max_interval_s=0.2)
