"""The SITL's cameras: a textured world and its frames, rendered with homographies.

Pure code: no sockets, clocks or global randomness. Build the scene once with
:func:`build_world` (a :class:`WorldConfig` and an ``rng`` for the floor's pattern), each
camera once with :class:`Camera` (a :class:`CameraConfig`: mount and realism), then call
:func:`render` per frame with the vehicle's pose and the simulated time::

    rng = np.random.default_rng(seed)
    world = build_world(WorldConfig(), rng)
    down = Camera(CameraConfig(DOWNWARD_MOUNT, RealismConfig(noise=NoiseConfig())), rng)
    frame = render(down, vehicle_state, world, vehicle_state.time_s, rng)
    frame.image            # uint8 BGR, 240x320
    frame.pad_corners_px   # ground truth, comparable with vision.detect's corners

RenderedFrame conventions are in :mod:`sim.render.frames`; the marker art is chosen in
:mod:`sim.render.art`.
"""

from sim.render.camera import DOWNWARD_MOUNT, FORWARD_MOUNT, Camera, CameraConfig, CameraMount
from sim.render.errors import RenderConfigError, RenderError
from sim.render.realism import (
    MILD_BARREL,
    DistortionConfig,
    ExposureConfig,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    ReflectionConfig,
    TimingConfig,
)
from sim.render.render import PoseLike, RenderedFrame, VehiclePose, camera_view, render
from sim.render.timing import Delivery, FrameQueue, plan_delivery
from sim.render.truth import GroundTruth
from sim.render.world import TexturedQuad, World, build_world, world_layout
from sim.render.world_config import DistractorConfig, FloorConfig, WorldConfig, random_distractors

__all__ = [
    "DOWNWARD_MOUNT",
    "FORWARD_MOUNT",
    "MILD_BARREL",
    "Camera",
    "CameraConfig",
    "CameraMount",
    "Delivery",
    "DistortionConfig",
    "DistractorConfig",
    "ExposureConfig",
    "FloorConfig",
    "FrameQueue",
    "GroundTruth",
    "MotionBlurConfig",
    "NoiseConfig",
    "PoseLike",
    "RealismConfig",
    "ReflectionConfig",
    "RenderConfigError",
    "RenderError",
    "RenderedFrame",
    "TexturedQuad",
    "TimingConfig",
    "VehiclePose",
    "World",
    "WorldConfig",
    "build_world",
    "camera_view",
    "plan_delivery",
    "random_distractors",
    "render",
    "world_layout",
]
