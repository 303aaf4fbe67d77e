"""Realism switches: each changes the frame, none breaks detection, all are seeded."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    Camera,
    CameraConfig,
    Delivery,
    ExposureConfig,
    FrameQueue,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    ReflectionConfig,
    RenderedFrame,
    TimingConfig,
    VehiclePose,
    World,
    WorldConfig,
    build_world,
    plan_delivery,
    render,
)
from vision.detect import PadDetector

SEED = 314
HOVER = VehiclePose(0.1, -0.05, -1.6, yaw_rad=0.4)
MOVING = HOVER._replace(v_north_m_s=1.5, v_east_m_s=0.4, yaw_rate_rad_s=0.3)


@pytest.fixture(scope="module")
def world() -> World:
    print(f"seed {SEED}")
    return build_world(WorldConfig(), np.random.default_rng(SEED))


def _frame(
    world: World,
    realism: RealismConfig,
    pose: VehiclePose = HOVER,
    t: float = 1.0,
    seed: int = SEED,
) -> RenderedFrame:
    camera = Camera(CameraConfig(DOWNWARD_MOUNT, realism), np.random.default_rng(seed))
    return render(camera, pose, world, t, np.random.default_rng(seed + 1))


def test_the_same_seed_gives_the_same_frames_bit_for_bit(world: World) -> None:
    def run(seed: int) -> list[np.ndarray]:
        camera = Camera(
            CameraConfig(DOWNWARD_MOUNT, RealismConfig.everything()), np.random.default_rng(seed)
        )
        rng = np.random.default_rng(seed + 1)
        return [
            render(camera, MOVING._replace(north_m=0.02 * i), world, i / 30, rng).image
            for i in range(6)
        ]

    a, b, c = run(SEED), run(SEED), run(SEED + 7)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not any(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


@pytest.mark.parametrize(
    ("name", "realism", "pose"),
    [
        ("noise", RealismConfig(noise=NoiseConfig(std_grey=4.0)), HOVER),
        ("motion blur", RealismConfig(motion_blur=MotionBlurConfig()), MOVING),
        ("exposure", RealismConfig(exposure=ExposureConfig()), HOVER),
        ("reflections", RealismConfig(reflections=ReflectionConfig()), HOVER),
        ("all but timing", RealismConfig.everything(), MOVING),
    ],
)
def test_each_effect_changes_the_frame_but_keeps_detection(
    world: World, name: str, realism: RealismConfig, pose: VehiclePose
) -> None:
    plain = _frame(world, RealismConfig(), pose)
    frame = _frame(world, realism, pose)
    diff = np.abs(frame.image.astype(np.int16) - plain.image.astype(np.int16))
    assert diff.mean() > 0.5, name
    det = PadDetector(world.layout, frame.camera_model).detect(frame.image)
    assert det is not None and frame.pad_corners_px is not None, name
    error = np.linalg.norm(det.corners - frame.pad_corners_px, axis=1).max()
    assert error <= (2.0 if name != "all but timing" else 4.0), name


def test_noise_has_its_configured_spread(world: World) -> None:
    plain = _frame(world, RealismConfig()).image.astype(np.float64)
    noisy = _frame(world, RealismConfig(noise=NoiseConfig(std_grey=5.0))).image.astype(np.float64)
    unclipped = (plain > 30) & (plain < 225)
    assert (noisy - plain)[unclipped].std() == pytest.approx(5.0, rel=0.1)


def test_motion_blur_smears_along_the_motion(world: World) -> None:
    """Flying north, the downward camera's image streams down: vertical detail is lost."""
    pose = HOVER._replace(yaw_rad=0.0, v_north_m_s=3.0)
    plain = cv2.cvtColor(_frame(world, RealismConfig(), pose).image, cv2.COLOR_BGR2GRAY).astype(
        np.float64
    )
    blurred = cv2.cvtColor(
        _frame(world, RealismConfig(motion_blur=MotionBlurConfig(exposure_s=0.02)), pose).image,
        cv2.COLOR_BGR2GRAY,
    ).astype(np.float64)

    def energy(img: np.ndarray, axis: int) -> float:
        return float(np.abs(np.diff(img, axis=axis)).mean())

    assert energy(blurred, 0) < 0.7 * energy(plain, 0)  # along y: smeared
    assert energy(blurred, 1) > 0.85 * energy(plain, 1)  # across: kept


def test_exposure_drifts_with_time(world: World) -> None:
    realism = RealismConfig(exposure=ExposureConfig(gain_amplitude=0.3, jitter=0.0))
    means = [_frame(world, realism, t=t).image.mean() for t in np.linspace(0.0, 9.0, 7)]
    assert max(means) - min(means) > 20.0


def test_a_highlight_shows_where_the_lamp_is_mirrored(world: World) -> None:
    """Above the lamp's mirror image in the floor, a bright blob appears on the floor."""
    lamp = WorldConfig().light_ned_m
    pose = VehiclePose(lamp[0], lamp[1], -2.0)  # the mirror image lies straight below
    plain = _frame(world, RealismConfig(), pose).image.astype(np.int16)
    lit = _frame(world, RealismConfig(reflections=ReflectionConfig(peak_grey=100.0)), pose).image
    cx, cy = round(DOWNWARD_MOUNT.model.cx_px), round(DOWNWARD_MOUNT.model.cy_px)
    assert (lit[cy, cx].astype(np.int16) - plain[cy, cx]).min() > 60
    assert np.array_equal(lit[:5, :5], plain[:5, :5].astype(np.uint8))  # far from it: unchanged


def test_frame_delivery_drops_and_delays_as_configured() -> None:
    config = TimingConfig(
        latency_s=0.01, drop_probability=0.1, late_probability=0.2, late_delay_s=(0.05, 0.1)
    )
    rng = np.random.default_rng(SEED)
    plans = [plan_delivery(config, i / 30, rng) for i in range(3000)]
    assert np.mean([p.dropped for p in plans]) == pytest.approx(0.1, abs=0.02)
    assert np.mean([p.late for p in plans]) == pytest.approx(0.2, abs=0.03)
    for i, p in enumerate(plans):
        delay = p.delivery_time_s - i / 30
        assert (0.06 - 1e-9 <= delay <= 0.11 + 1e-9) if p.late else delay == pytest.approx(0.01)
    assert plan_delivery(None, 2.0, rng) == Delivery(2.0, False, False)


def test_a_late_frame_keeps_its_timestamp_and_the_queue_delivers_in_order(world: World) -> None:
    camera = Camera(
        CameraConfig(
            DOWNWARD_MOUNT,
            RealismConfig(timing=TimingConfig(late_probability=0.5, drop_probability=0.2)),
        ),
        np.random.default_rng(SEED),
    )
    rng = np.random.default_rng(SEED)
    queue: FrameQueue[RenderedFrame] = FrameQueue()
    frames = [render(camera, HOVER, world, i / 30, rng) for i in range(40)]
    for f in frames:
        queue.push(f)
    assert len(queue) == sum(not f.dropped for f in frames)
    assert any(f.late for f in frames) and any(f.dropped for f in frames)
    late = next(f for f in frames if f.late)
    assert late.delivery_time_s > late.time_s and late.time_s == pytest.approx(
        frames.index(late) / 30
    )
    delivered = []
    for k in range(60):
        delivered += queue.pop_due(k / 30)
    assert len(queue) == 0 and len(delivered) == sum(not f.dropped for f in frames)
    times = [f.delivery_time_s for f in delivered]
    assert times == sorted(times)
    assert not math.isnan(times[0])
