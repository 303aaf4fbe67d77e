"""Config validation: bad values are refused with a message that says how to fix them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    MILD_BARREL,
    Camera,
    CameraConfig,
    CameraMount,
    DistortionConfig,
    DistractorConfig,
    ExposureConfig,
    FloorConfig,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    ReflectionConfig,
    RenderConfigError,
    TimingConfig,
    WorldConfig,
)
from sim.vehicle import GroundConfig, LandingBoxConfig
from vision.camera import ARDRONE2_FRONT, SITL_FORWARD


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: FloorConfig(period_px=1000), "power of two"),
        (lambda: FloorConfig(tiles_per_period=7), "divide period_px"),
        (lambda: FloorConfig(texel_m=0.0), "texel_m must be a positive"),
        (lambda: FloorConfig(variation=1.5), r"variation must be in \[0, 1\]"),
        (lambda: FloorConfig(base_bgr=(300, 0, 0)), "three ints"),
        (lambda: WorldConfig(pad_size_m=0.8), "must fit on the box top"),
        (lambda: WorldConfig(box_yaw_rad=math.nan), "box_yaw_rad must be finite"),
        (lambda: WorldConfig(light_ned_m=(0.0, 0.0, 1.0)), "above the floor"),
        (lambda: DistractorConfig(kind="cat"), "kind must be one of"),
        (
            lambda: CameraMount(SITL_FORWARD, (0.0, 0.0, 0.0), 120.0, "x"),
            r"tilt_down_deg must be in \[-90, 90\]",
        ),
        (lambda: CameraMount(SITL_FORWARD, (0.0, 0.0, 0.0), 0.0, ""), "name must not be empty"),
        (lambda: MotionBlurConfig(max_taps=1), "max_taps"),
        (lambda: NoiseConfig(std_grey=-1.0), "std_grey must be a positive"),
        (lambda: ExposureConfig(gamma_amplitude=0.9), "gamma_amplitude"),
        (lambda: ReflectionConfig(peak_grey=400.0), "peak_grey"),
        (lambda: DistortionConfig(dist_coeffs=(0.1, 0.2)), "4, 5, 8, 12 or 14"),
        (lambda: TimingConfig(late_delay_s=(0.2, 0.1)), "low <= high"),
        (lambda: TimingConfig(drop_probability=2.0), r"drop_probability must be in \[0, 1\]"),
        (lambda: RealismConfig(noise=MotionBlurConfig()), "noise must be a NoiseConfig"),  # type: ignore[arg-type]
    ],
)
def test_bad_values_are_refused_with_a_hint(make: object, match: str) -> None:
    assert callable(make)
    with pytest.raises(RenderConfigError, match=match):
        make()


def test_the_defaults_are_the_ar_drone_cameras_and_the_issue_box() -> None:
    assert WorldConfig().box == LandingBoxConfig()
    box = WorldConfig().box
    assert box is not None and (box.size_north_m, box.size_east_m, box.height_m) == (0.5, 0.5, 0.3)
    assert FORWARD_MOUNT.model.diagonal_fov_deg == pytest.approx(92.0)
    assert (FORWARD_MOUNT.model.width_px, FORWARD_MOUNT.model.height_px) == (640, 360)
    assert 0.0 < FORWARD_MOUNT.tilt_down_deg <= 10.0
    assert DOWNWARD_MOUNT.model.diagonal_fov_deg == pytest.approx(64.0)
    assert DOWNWARD_MOUNT.tilt_down_deg == 90.0


def test_the_delivered_camera_model_has_distortion_exactly_when_frames_do() -> None:
    rng = np.random.default_rng(0)
    assert not Camera(CameraConfig(), rng).model.has_distortion
    ar = CameraMount(ARDRONE2_FRONT, (0.17, 0.0, -0.05), 5.0, "front")
    assert not Camera(CameraConfig(ar), rng).model.has_distortion  # realism off: ideal frames
    own = Camera(CameraConfig(ar, RealismConfig(distortion=DistortionConfig())), rng)
    assert own.model.dist_coeffs == ARDRONE2_FRONT.dist_coeffs
    mild = Camera(CameraConfig(FORWARD_MOUNT, RealismConfig(distortion=DistortionConfig())), rng)
    assert mild.model.dist_coeffs == MILD_BARREL
    assert mild.canvas_size_px[0] > 640  # barrel: the ideal view is wider than the image


def test_randomness_is_an_argument() -> None:
    assert Camera(CameraConfig()).model == Camera(CameraConfig(), np.random.default_rng(1)).model
    with pytest.raises(RenderConfigError, match="rng"):
        Camera(CameraConfig(realism=RealismConfig(noise=NoiseConfig())))


def test_ground_config_matches_the_rendered_box() -> None:
    box = LandingBoxConfig(center_north_m=1.0, size_north_m=0.6, size_east_m=0.4)
    assert WorldConfig(box=box).ground_config() == GroundConfig(box=box)
    turned = WorldConfig(box=box, box_yaw_rad=math.pi / 2).ground_config().box
    assert turned is not None and (turned.size_north_m, turned.size_east_m) == (0.4, 0.6)
    assert WorldConfig(box=None).ground_config() == GroundConfig()
    with pytest.raises(RenderConfigError, match="multiple of pi/2"):
        WorldConfig(box=box, box_yaw_rad=0.3).ground_config()
