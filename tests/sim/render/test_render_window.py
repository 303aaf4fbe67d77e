"""Windowed rendering: only a rectangle of the frame, with the whole frame's pixels there."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    CameraMount,
    DistortionConfig,
    ExposureConfig,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    RenderConfigError,
    VehiclePose,
    World,
    WorldConfig,
    build_world,
    camera_view,
    render,
)
from sim.render.effects import noise_bank
from sim.render.render import _blur_shift
from sim.render.warp import bbox, polygon_covers

EFFECTS = RealismConfig(
    motion_blur=MotionBlurConfig(), noise=NoiseConfig(), exposure=ExposureConfig()
)
FAST = (1.5, -0.8, 0.1, 0.5, 0.4, 0.3)  # velocity (m/s) and attitude rates (rad/s)
FAST = (1.5, -0.8, 0.1, 0.5, 0.4, 0.3)  # velocity (m/s) and attitude rates (rad/s)
MOVING = {  # fast enough for a streak of several pixels
    "down": (DOWNWARD_MOUNT, VehiclePose(0.2, -0.1, -1.3, 0.05, -0.04, 0.3, *FAST)),
    "forward": (FORWARD_MOUNT, VehiclePose(-3.5, 0.4, -1.2, 0.02, 0.08, 0.1, *FAST)),
}
WINDOWS = ((40, 30, 200, 150), (0, 0, 90, 60), (100, 100, 320, 240), (250, 180, 900, 900))


@pytest.fixture(scope="module")
def world() -> World:
    return build_world(WorldConfig(), np.random.default_rng(0))


def _pair(
    mount: CameraMount, pose: VehiclePose, world: World, window: tuple[int, int, int, int],
    realism: RealismConfig = EFFECTS, grey: bool = True,
) -> tuple[np.ndarray, object, np.random.Generator, np.random.Generator]:  # fmt: skip
    camera = Camera(CameraConfig(mount, realism, grey), np.random.default_rng(1))
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    whole = render(camera, pose, world, 2.0, a).image
    part = render(camera, pose, world, 2.0, b, window=window)
    return whole, part, a, b


@pytest.mark.parametrize("name", sorted(MOVING))
@pytest.mark.parametrize("window", WINDOWS)
def test_the_window_holds_the_whole_frames_pixels_and_black_elsewhere(
    world: World, name: str, window: tuple[int, int, int, int]
) -> None:
    mount, pose = MOVING[name]
    whole, part, a, b = _pair(mount, pose, world, window)
    assert part.window is not None  # type: ignore[attr-defined]
    x0, y0, x1, y1 = part.window  # type: ignore[attr-defined]
    h, w = whole.shape[:2]
    assert (x0, y0) == window[:2] and (x1, y1) == (min(window[2], w), min(window[3], h))
    image = part.image  # type: ignore[attr-defined]
    diff = np.abs(whole[y0:y1, x0:x1].astype(int) - image[y0:y1, x0:x1].astype(int))
    assert (diff > 0).mean() <= 1e-3 and diff.max() <= 8  # warps agree up to rounding
    outside = image.copy()
    outside[y0:y1, x0:x1] = 0
    assert not outside.any()
    assert a.bit_generator.state == b.bit_generator.state  # the same draws


def test_a_colour_window_too(world: World) -> None:
    mount, pose = MOVING["forward"]
    whole, part, _, _ = _pair(mount, pose, world, (200, 100, 420, 260), grey=False)
    got = part.image[100:260, 200:420].astype(int)  # type: ignore[attr-defined]
    diff = np.abs(whole[100:260, 200:420].astype(int) - got)
    assert (diff > 0).mean() <= 1e-3


def test_with_lens_distortion_the_whole_frame_is_rendered(world: World) -> None:
    mount, pose = MOVING["down"]
    realism = RealismConfig(distortion=DistortionConfig())
    whole, part, _, _ = _pair(mount, pose, world, (40, 30, 200, 150), realism)
    assert part.window is None  # type: ignore[attr-defined]
    assert np.array_equal(part.image, whole)  # type: ignore[attr-defined]


def test_a_shared_noise_bank_must_fit_the_camera() -> None:
    model = DOWNWARD_MOUNT.model
    config = CameraConfig(DOWNWARD_MOUNT, EFFECTS, True)
    rng = np.random.default_rng(0)
    bank = noise_bank(model.height_px, model.width_px, NoiseConfig(), rng, True)
    assert Camera(config, np.random.default_rng(1), bank).noise is bank
    with pytest.raises(RenderConfigError, match="noise bank"):
        Camera(CameraConfig(FORWARD_MOUNT, EFFECTS, True), np.random.default_rng(1), bank)
    with pytest.raises(RenderConfigError, match="noise bank"):
        Camera(CameraConfig(DOWNWARD_MOUNT, EFFECTS, False), np.random.default_rng(1), bank)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.integers(-200, 1600), st.integers(-200, 1200)), min_size=3, max_size=6),
    st.tuples(st.integers(0, 150), st.integers(0, 100), st.integers(1, 200), st.integers(1, 150)),
)
def test_bbox_and_cover_within_a_rectangle(
    points: list[tuple[int, int]], corner: tuple[int, int, int, int]
) -> None:
    x0, y0, dw, dh = corner
    rect = (x0, y0, x0 + dw, y0 + dh)
    px = np.array(points, dtype=np.float64) / 4.0  # quarter pixels: moving them is exact
    box = bbox(px, rect)
    if box is not None:
        assert rect[0] <= box[0] < box[2] <= rect[2] and rect[1] <= box[1] < box[3] <= rect[3]
    # a rectangle anywhere is covered as the same rectangle at the origin, moved with it
    assert polygon_covers(px, rect) == polygon_covers(px - (x0, y0), (0, 0, dw, dh))


def test_cover_of_a_rectangle_by_a_square() -> None:
    rect = (40, 30, 200, 150)  # pixel centres 40..199, 30..149: edges at -0.5
    grown = np.array([[39.0, 29.0], [200.0, 29.0], [200.0, 150.0], [39.0, 150.0]])
    assert polygon_covers(grown, rect)
    assert not polygon_covers(grown + np.array([2.0, 0.0]), rect)
    assert bbox(grown, rect) == rect


@pytest.mark.parametrize("name", sorted(MOVING))
def test_the_moving_poses_blur_by_more_than_a_pixel(name: str) -> None:
    mount, pose = MOVING[name]
    camera = Camera(CameraConfig(mount, EFFECTS, True), np.random.default_rng(1))
    shift = _blur_shift(camera, camera_view(camera, pose), pose)
    assert shift is not None and max(abs(shift[0]), abs(shift[1])) >= 1.5
