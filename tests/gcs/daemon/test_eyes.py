"""The daemon's eyes: a frame costs at most the cheap passes; the slow ones run on a worker
and their find reaches the track a frame or two later."""

from __future__ import annotations

import time

import numpy as np
import pytest

from control.signals import CameraName
from gcs.daemon.eyes import Eyes
from vision.camera import CameraModel
from vision.detect import PadDetector
from vision.marker import helipad_layout
from vision.synth import Appearance, downward_pose, render_pad

LAYOUT = helipad_layout(0.8)
VGA = CameraModel.from_diagonal_fov(640, 480, 64.0, "vga64")
LOOK = Appearance(texture=40.0, noise_std=2.0, blur_sigma_px=0.5, gain=0.85)


def _small_pad_frame() -> np.ndarray:
    """A frame where only the full-resolution pass finds the (small) pad."""
    for height in np.arange(15.0, 26.0, 0.5):
        pose = downward_pose(float(height), (0.5, -0.3), yaw_deg=30.0)
        frame = render_pad(LAYOUT, VGA, pose, LOOK, np.random.default_rng(0))[0]
        quick = PadDetector(LAYOUT, VGA).update_quick(frame)[0]
        if quick is None and PadDetector(LAYOUT, VGA).update(frame) is not None:
            return frame
    pytest.fail("no height needs the full-resolution pass")


def _eyes(background: bool = True) -> Eyes:
    return Eyes(
        models={CameraName.FORWARD: VGA, CameraName.DOWN: VGA}, layout=LAYOUT, background=background
    )


def test_a_slow_find_reaches_the_track_a_few_frames_later() -> None:
    frame, eyes = _small_pad_frame(), _eyes()
    try:
        first = eyes.look(CameraName.DOWN, frame, 0.0)
        assert first.detection is None and first.observation is None
        assert eyes.deep_runs == 1
        sights, t = [], 0.0
        deadline = time.monotonic() + 10.0
        while eyes.deep_adopted == 0 and time.monotonic() < deadline:
            time.sleep(0.01)  # frames keep coming at 100 Hz while the slow search runs
            t += 0.01
            sights.append(eyes.look(CameraName.DOWN, frame, t))
        assert eyes.deep_adopted == 1
        after = eyes.look(CameraName.DOWN, frame, t + 0.01)
        assert after.detection is not None and after.observation is not None
        assert eyes.deep_runs == 1  # one slow search at a time, none once tracking
    finally:
        eyes.close()


def test_inline_eyes_find_the_pad_in_the_first_frame() -> None:
    eyes = _eyes(background=False)
    sight = eyes.look(CameraName.DOWN, _small_pad_frame(), 0.0)
    assert sight.detection is not None and eyes.deep_runs == 0


def test_a_stale_slow_find_is_dropped() -> None:
    frame, eyes = _small_pad_frame(), _eyes()
    try:
        eyes.look(CameraName.DOWN, frame, 0.0)
        deadline = time.monotonic() + 10.0
        slot = next(iter(eyes._cameras.values()))
        while slot.pending is not None and not slot.pending.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        blank = np.full_like(frame, 128)
        sight = eyes.look(CameraName.DOWN, blank, 5.0)  # seconds later: the find is too old
        assert sight.detection is None and eyes.deep_adopted == 0
    finally:
        eyes.close()
