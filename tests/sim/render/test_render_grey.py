"""Grey cameras: the grey of the colour frame, drawn grey throughout, from the same draws."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    CameraMount,
    ExposureConfig,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    ReflectionConfig,
    RenderConfigError,
    VehiclePose,
    World,
    WorldConfig,
    build_world,
    render,
)
from sim.render.world_config import FloorConfig
from vision.detect import PadDetector

SEED = 2718
POSES = {  # (mount, pose): straight down over the pad, and the forward approach
    "down": (DOWNWARD_MOUNT, VehiclePose(0.1, -0.05, -1.4, yaw_rad=0.4)),
    "down-low": (DOWNWARD_MOUNT, VehiclePose(0.02, 0.01, -0.75, yaw_rad=-0.2)),
    "forward": (FORWARD_MOUNT, VehiclePose(-3.0, 0.4, -1.2, yaw_rad=0.1)),
}
EVERY_EFFECT = RealismConfig(
    motion_blur=MotionBlurConfig(),
    noise=NoiseConfig(),
    exposure=ExposureConfig(),
    reflections=ReflectionConfig(),
)
MOVING = dict(v_north_m_s=1.2, v_east_m_s=-0.5, yaw_rate_rad_s=0.4)


@pytest.fixture(scope="module")
def world() -> World:
    return build_world(WorldConfig(), np.random.default_rng(SEED))


def _pair(
    world: World, mount: CameraMount, pose: VehiclePose, realism: RealismConfig
) -> tuple[np.ndarray, np.ndarray]:
    """The grey of a colour frame and the grey camera's frame, same seeds throughout."""
    images = []
    for grey in (False, True):
        rng = np.random.default_rng(SEED)
        camera = Camera(CameraConfig(mount, realism, grey), rng)
        images.append(render(camera, pose, world, 1.25, rng).image)
    colour, grey_frame = images
    assert colour.shape == (*grey_frame.shape, 3)
    return cv2.cvtColor(colour, cv2.COLOR_BGR2GRAY), grey_frame


@pytest.mark.parametrize("name", sorted(POSES))
def test_without_effects_it_is_the_colour_frame_in_grey_bit_for_bit(
    world: World, name: str
) -> None:
    mount, pose = POSES[name]
    expected, got = _pair(world, mount, pose, RealismConfig())
    assert got.dtype == np.uint8 and got.ndim == 2
    np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("name", sorted(POSES))
def test_with_every_effect_it_matches_the_colour_frame_in_grey(world: World, name: str) -> None:
    mount, pose = POSES[name]
    expected, got = _pair(world, mount, pose._replace(**MOVING), EVERY_EFFECT)
    diff = got.astype(np.float64) - expected
    # rounding of the mixed noise, per-channel saturation of the coloured sky under gain
    assert abs(float(diff.mean())) < 1.5, f"{name}: mean difference {diff.mean():.2f}"
    assert float(np.median(np.abs(diff))) <= 1.0, f"{name}: typical difference too large"
    # the grey noise keeps the colour noise's strength once mixed (not 3 grey levels)
    from_colour, drawn_grey = _pair(world, mount, pose, RealismConfig(noise=NoiseConfig()))
    noiseless = _pair(world, mount, pose, RealismConfig())[1].astype(np.float64)
    for image in (from_colour, drawn_grey):
        spread = float(np.std(image.astype(np.float64) - noiseless))
        assert 1.5 < spread < 2.6, f"{name}: noise spread {spread:.2f} (3 x 0.67 expected)"


def test_a_tinted_floor_is_tinted_in_grey_too() -> None:
    config = WorldConfig(floor=FloorConfig(base_bgr=(90, 140, 170)))
    world = build_world(config, np.random.default_rng(SEED))
    expected, got = _pair(world, *POSES["down"], RealismConfig())
    diff = np.abs(got.astype(np.int16) - expected)
    # equal but where a face's anti-aliased edge blends into the floor: rounded per channel
    assert int(diff.max()) <= 1 and float(np.mean(diff > 0)) < 0.01


def test_the_detector_finds_the_pad_in_grey_frames_as_in_colour(world: World) -> None:
    mount, pose = POSES["down"]
    rng = np.random.default_rng(SEED)
    colour = Camera(CameraConfig(mount, EVERY_EFFECT), rng)
    grey = Camera(CameraConfig(mount, EVERY_EFFECT, grey=True), np.random.default_rng(SEED))
    a = PadDetector(world.layout, colour.model).detect(
        render(colour, pose, world, 0.0, np.random.default_rng(1)).image
    )
    b = PadDetector(world.layout, grey.model).detect(
        render(grey, pose, world, 0.0, np.random.default_rng(1)).image
    )
    assert a is not None and b is not None
    assert a.ids == b.ids
    assert np.hypot(*np.subtract(a.center_px, b.center_px)) < 0.5


def test_grey_must_be_a_bool() -> None:
    with pytest.raises(RenderConfigError, match="grey"):
        CameraConfig(DOWNWARD_MOUNT, RealismConfig(), grey=1)  # type: ignore[arg-type]
