"""The vehicle's cameras: where they are mounted, and each one compiled for rendering.

A :class:`CameraMount` places a :class:`vision.camera.CameraModel` on the body (position in
FRD from the foot point, tilt below the nose; see :mod:`sim.render.frames`). The defaults
are the AR.Drone 2.0's: :data:`FORWARD_MOUNT`, wide angle (about 92 degrees diagonal,
640x360) looking a few degrees down, and :data:`DOWNWARD_MOUNT` (about 64 degrees,
320x240) looking straight down, the image's top towards the nose.

:class:`Camera` compiles a :class:`CameraConfig`: the render canvas and its view planes, the
distortion remap, the noise bank (drawn from ``rng``) and scratch buffers that every frame
reuses. A ``Camera`` is therefore not shared between threads; frames it returns are
fresh arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from sim.render.clip import Plane, view_planes
from sim.render.effects import (
    DistortionRemap,
    NoiseBank,
    blob_sprite,
    distortion_remap,
    noise_bank,
)
from sim.render.errors import RenderConfigError
from sim.render.frames import rotation_body_from_camera
from sim.render.realism import MILD_BARREL, RealismConfig
from vision.camera import SITL_DOWNWARD, SITL_FORWARD, CameraModel

__all__ = ["DOWNWARD_MOUNT", "FORWARD_MOUNT", "Camera", "CameraConfig", "CameraMount"]


@dataclass(frozen=True)
class CameraMount:
    """A camera on the body: intrinsics, position (FRD from the foot point), tilt."""

    model: CameraModel
    position_body_m: tuple[float, float, float]
    tilt_down_deg: float
    name: str

    def __post_init__(self) -> None:
        if not isinstance(self.model, CameraModel):
            raise RenderConfigError("CameraMount.model must be a vision.camera.CameraModel")
        if len(self.position_body_m) != 3 or not all(
            math.isfinite(v) for v in self.position_body_m
        ):
            raise RenderConfigError("CameraMount.position_body_m must be three finite metres (FRD)")
        if not -90.0 <= self.tilt_down_deg <= 90.0:
            raise RenderConfigError(
                "CameraMount.tilt_down_deg must be in [-90, 90] (0 ahead, 90 down), "
                f"got {self.tilt_down_deg}"
            )
        if not self.name:
            raise RenderConfigError("CameraMount.name must not be empty")


FORWARD_MOUNT = CameraMount(SITL_FORWARD, (0.17, 0.0, -0.05), 5.0, "forward")
DOWNWARD_MOUNT = CameraMount(SITL_DOWNWARD, (0.0, 0.0, -0.03), 90.0, "downward")


@dataclass(frozen=True)
class CameraConfig:
    """One camera: its mount, which realism effects it shows, and its pixel format.

    ``grey``: deliver single-channel (HxW) frames, rendered grey throughout (textures,
    sky, highlights and sensor noise converted as ``COLOR_BGR2GRAY`` converts): what
    ``cv2.cvtColor(colour_frame, COLOR_BGR2GRAY)`` gives, bit for bit without realism
    effects; with them up to rounding, and up to a few grey levels where exposure gain
    saturates one channel of a coloured surface (the sky) before the others. The same draws
    from the generators as a colour camera; about 1.5 times cheaper. For consumers that
    read only grey (the detector).
    """

    mount: CameraMount = DOWNWARD_MOUNT
    realism: RealismConfig = field(default_factory=RealismConfig)
    grey: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.mount, CameraMount):
            raise RenderConfigError("CameraConfig.mount must be a CameraMount")
        if not isinstance(self.realism, RealismConfig):
            raise RenderConfigError("CameraConfig.realism must be a RealismConfig")
        if not isinstance(self.grey, bool):
            raise RenderConfigError(f"CameraConfig.grey must be True or False, got {self.grey!r}")


class Camera:
    """A :class:`CameraConfig` compiled for rendering (buffers, remap, noise bank)."""

    def __init__(
        self,
        config: CameraConfig,
        rng: np.random.Generator | None = None,
        noise: NoiseBank | None = None,
    ) -> None:
        """``rng`` draws the noise bank and the exposure's phases (needed only for those).
        ``noise``: a bank drawn before (:func:`~sim.render.effects.noise_bank` for this
        camera's frame size and noise settings) to use instead of drawing one; each frame
        still takes its window of it at an offset drawn from the frame's generator."""
        self.config = config
        realism = config.realism
        if rng is None and (realism.noise is not None or realism.exposure is not None):
            raise RenderConfigError(
                "sensor noise and exposure drift draw from an rng: "
                "pass Camera(config, np.random.default_rng(seed))"
            )
        self.name = config.mount.name
        self.model = _delivered_model(config)  # what frames are: pass it to the detector
        self.r_body_from_camera = rotation_body_from_camera(
            math.radians(config.mount.tilt_down_deg)
        )
        self.remap: DistortionRemap | None = None
        k = self.model.matrix
        size = (self.model.width_px, self.model.height_px)
        if realism.distortion is not None:
            self.remap = distortion_remap(self.model, realism.distortion.max_canvas_scale)
            k = k.copy()
            k[0, 2] += self.remap.offset_px[0]
            k[1, 2] += self.remap.offset_px[1]
            size = self.remap.canvas_size_px
        self.canvas_k: NDArray[np.float64] = k
        self.canvas_size_px: tuple[int, int] = size
        self.planes: tuple[Plane, ...] = view_planes(k, size[0], size[1])
        self.focal_px = math.sqrt(k[0, 0] * k[1, 1])
        w, h = size
        self.grey = config.grey
        channels = () if config.grey else (3,)
        self.canvas = np.zeros((h, w, *channels), dtype=np.uint8)
        self.scratch = np.zeros((h, w, *channels), dtype=np.uint8)
        self.floor_canvas = np.zeros((h, w), dtype=np.uint8)
        self.floor_scratch = np.zeros((h, w), dtype=np.uint8)
        self.mask = np.zeros((h, w), dtype=np.uint8)
        self.accumulator = np.zeros((h, w, *channels), dtype=np.uint16)
        self.noise: NoiseBank | None = None
        if realism.noise is not None and noise is not None:
            want = (self.model.height_px * realism.noise.bank_scale,
                    self.model.width_px * realism.noise.bank_scale)  # fmt: skip
            if noise.positive.shape[:2] != want or (noise.positive.ndim == 2) != config.grey:
                raise RenderConfigError(
                    f"the noise bank given is {noise.positive.shape}, this camera needs "
                    f"{want} {'grey' if config.grey else 'colour'}"
                )
            self.noise = noise
        elif realism.noise is not None and rng is not None:
            self.noise = noise_bank(
                self.model.height_px, self.model.width_px, realism.noise, rng, config.grey
            )
        self.sprite = (
            blob_sprite(realism.reflections, config.grey)
            if realism.reflections is not None
            else None
        )
        self.exposure_phase_rad = (0.0, 0.0)
        if realism.exposure is not None and rng is not None:
            phase = rng.uniform(0.0, 2.0 * math.pi, 2)
            self.exposure_phase_rad = (float(phase[0]), float(phase[1]))

    def __repr__(self) -> str:
        grey = ", grey" if self.grey else ""
        return f"Camera({self.name!r}, {self.model.width_px}x{self.model.height_px}{grey})"


def _delivered_model(config: CameraConfig) -> CameraModel:
    """The mount's model with the distortion its frames really have (none when it is off)."""
    model, distortion = config.mount.model, config.realism.distortion
    if distortion is None:
        return replace(model, dist_coeffs=())
    coeffs = distortion.dist_coeffs
    if coeffs is None:
        coeffs = model.dist_coeffs if model.has_distortion else MILD_BARREL
    return replace(model, dist_coeffs=tuple(coeffs))
