"""Render one camera frame: ``render(camera, vehicle_pose, world, time_s, rng) -> RenderedFrame``.

Pure apart from the camera's scratch buffers: the same camera, pose, world, time and
generator state give the same frame, bit for bit. ``rng`` is drawn in a fixed order
(delivery, then exposure jitter and the noise offset when those effects are on), so what
one frame draws does not depend on what it shows.

Steps: where the camera is (vehicle pose, mount), the scene into the ideal pinhole canvas
(:mod:`sim.render.raster`), reflections and motion blur on it, lens distortion to the
delivered image, exposure and gamma, sensor noise; then the ground truth through the
delivered camera model, when first asked for.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple, Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.camera import Camera
from sim.render.effects import add_blob, add_noise, exposure_lut, motion_blur
from sim.render.frames import camera_from_ned
from sim.render.optics import highlights_px, image_motion_px_s
from sim.render.raster import draw_scene
from sim.render.realism import ExposureConfig
from sim.render.timing import plan_delivery
from sim.render.truth import GroundTruth, ground_truth
from sim.render.warp import Roi, View
from sim.render.world import World
from vision.camera import CameraModel

__all__ = ["PoseLike", "RenderedFrame", "VehiclePose", "camera_view", "render"]


class PoseLike(Protocol):
    """Anything with a vehicle's pose and motion, such as ``sim.vehicle.VehicleState``."""

    @property
    def north_m(self) -> float: ...
    @property
    def east_m(self) -> float: ...
    @property
    def down_m(self) -> float: ...
    @property
    def roll_rad(self) -> float: ...
    @property
    def pitch_rad(self) -> float: ...
    @property
    def yaw_rad(self) -> float: ...
    @property
    def v_north_m_s(self) -> float: ...
    @property
    def v_east_m_s(self) -> float: ...
    @property
    def v_down_m_s(self) -> float: ...
    @property
    def roll_rate_rad_s(self) -> float: ...
    @property
    def pitch_rate_rad_s(self) -> float: ...
    @property
    def yaw_rate_rad_s(self) -> float: ...


class VehiclePose(NamedTuple):
    """The vehicle's true pose (foot point, NED; Z-Y-X attitude) and motion."""

    north_m: float
    east_m: float
    down_m: float
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    v_north_m_s: float = 0.0
    v_east_m_s: float = 0.0
    v_down_m_s: float = 0.0
    roll_rate_rad_s: float = 0.0
    pitch_rate_rad_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    @classmethod
    def of(cls, pose: PoseLike) -> VehiclePose:
        """A plain copy of any pose-like value (a ``VehicleState``, say)."""
        if isinstance(pose, VehiclePose):
            return pose
        return cls(*(float(getattr(pose, name)) for name in cls._fields))


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """One rendered frame: the image (BGR, HxWx3; HxW grey from a grey camera), when it was
    taken, and the truth behind it.

    ``time_s`` is the simulated capture time; ``delivery_time_s`` when a reader gets it
    (later for a late frame); a ``dropped`` frame should never reach a reader.
    ``camera_model`` is the delivered camera (with lens distortion iff the image has it);
    ``view`` where the camera was. :attr:`truth` is worked out on first use.
    """

    image: NDArray[np.uint8]
    time_s: float
    delivery_time_s: float
    dropped: bool
    late: bool
    camera_name: str
    camera_model: CameraModel
    pose: VehiclePose
    view: View = field(repr=False)
    world: World = field(repr=False)
    window: Roi | None = None  # rendered only here (x0, y0, x1, y1); black elsewhere

    @functools.cached_property
    def truth(self) -> GroundTruth:
        """Where the pad and the fiducials really are in this image."""
        return ground_truth(self.camera_model, self.view, self.world)

    @property
    def pad_corners_px(self) -> NDArray[np.float64] | None:
        """The pad's true corners (art TL, TR, BR, BL) in this image, if in front."""
        return self.truth.pad_corners_px


def camera_view(camera: Camera, pose: PoseLike) -> View:
    """Where ``camera`` is and how it is turned when the vehicle is at ``pose``."""
    mount = camera.config.mount
    r, t, eye = camera_from_ned(
        (pose.north_m, pose.east_m, pose.down_m),
        (pose.roll_rad, pose.pitch_rad, pose.yaw_rad),
        mount.position_body_m,
        camera.r_body_from_camera,
    )
    return View(r, t, eye, camera)


def render(
    camera: Camera,
    vehicle_pose: PoseLike,
    world: World,
    time_s: float,
    rng: np.random.Generator,
    window: Roi | None = None,
) -> RenderedFrame:
    """The frame ``camera`` takes at simulated ``time_s`` from ``vehicle_pose`` in ``world``.

    ``window`` (x0, y0, x1, y1 in image pixels, exclusive): render only that part of the
    image (the rest is black), for a reader that looks only there. Its pixels are those of
    the whole frame up to rounding (the same draws from ``rng``: the whole frame may be
    rendered again from the generator's earlier state). Not with lens distortion, whose
    remap mixes the whole canvas: then the whole frame is rendered.
    """
    pose = VehiclePose.of(vehicle_pose)
    delivery = plan_delivery(camera.config.realism.timing, time_s, rng)
    view = camera_view(camera, pose)
    shift = _blur_shift(camera, view, pose)
    if window is None or camera.remap is not None:
        window = None
    else:
        x0, y0, x1, y1 = window = _clamp(window, camera.canvas_size_px)
        # draw as far round the window as the blur streak reaches into it
        reach = 0 if shift is None else math.ceil(max(abs(shift[0]), abs(shift[1])) / 2.0) + 1
        area = (x0 - reach, y0 - reach, x1 + reach, y1 + reach)
        view = replace(view, area=_clamp(area, camera.canvas_size_px))
    draw_scene(world, view)
    image = _finish(camera, view, shift, world, time_s, rng, window)
    return RenderedFrame(
        image, time_s, delivery.delivery_time_s, delivery.dropped, delivery.late,
        camera.name, camera.model, pose, view, world, window,
    )  # fmt: skip


def _clamp(rect: Roi, size: tuple[int, int]) -> Roi:
    x0, y0 = min(max(0, rect[0]), size[0]), min(max(0, rect[1]), size[1])
    return (x0, y0, min(max(x0, rect[2]), size[0]), min(max(y0, rect[3]), size[1]))


def _blur_shift(camera: Camera, view: View, pose: VehiclePose) -> tuple[float, float] | None:
    """The motion-blur streak of this frame (px), None when it is off or too short."""
    blur = camera.config.realism.motion_blur
    if blur is None:
        return None
    vx, vy = image_motion_px_s(
        view,
        (pose.v_north_m_s, pose.v_east_m_s, pose.v_down_m_s),
        (pose.roll_rate_rad_s, pose.pitch_rate_rad_s, pose.yaw_rate_rad_s),
    )
    shift = (vx * blur.exposure_s, vy * blur.exposure_s)
    return shift if math.hypot(*shift) >= blur.min_length_px else None


def _finish(
    camera: Camera,
    view: View,
    shift: tuple[float, float] | None,
    world: World,
    time_s: float,
    rng: np.random.Generator,
    window: Roi | None,
) -> NDArray[np.uint8]:
    """Reflections, blur, distortion, exposure and noise; returns a fresh image (black
    outside ``window``, when given)."""
    realism, canvas = camera.config.realism, camera.canvas
    if realism.reflections is not None and camera.sprite is not None:
        for centre, on_pad in highlights_px(view, world):
            gloss = realism.reflections.pad_gloss if on_pad else 1.0
            add_blob(canvas, camera.sprite, centre, realism.reflections.peak_grey * gloss)
    if shift is not None and realism.motion_blur is not None:
        ax0, ay0, ax1, ay1 = view.rect
        motion_blur(
            canvas[ay0:ay1, ax0:ax1],
            camera.accumulator[: ay1 - ay0, : ax1 - ax0],
            shift,
            realism.motion_blur.max_taps,
        )
    lut = None
    if realism.exposure is not None:
        gain, gamma = _exposure(realism.exposure, camera.exposure_phase_rad, time_s, rng)
        lut = exposure_lut(gain, gamma)
    if camera.remap is not None:
        image = np.asarray(
            cv2.remap(canvas, camera.remap.map1, camera.remap.map2, cv2.INTER_LINEAR), np.uint8
        )
        if lut is not None:
            cv2.LUT(image, lut, dst=image)
    elif window is None:  # the exposure's lookup makes the fresh image (no copy first)
        image = canvas.copy() if lut is None else np.asarray(cv2.LUT(canvas, lut), np.uint8)
    else:
        x0, y0, x1, y1 = window
        image = np.zeros_like(canvas)
        if lut is None:
            image[y0:y1, x0:x1] = canvas[y0:y1, x0:x1]
        else:
            cv2.LUT(canvas[y0:y1, x0:x1], lut, dst=image[y0:y1, x0:x1])
    if camera.noise is not None:
        add_noise(image, camera.noise, rng, window)
    return image


def _exposure(
    config: ExposureConfig, phase_rad: tuple[float, float], time_s: float, rng: np.random.Generator
) -> tuple[float, float]:
    """Gain and gamma at ``time_s``: slow swings plus a little per-frame gain jitter."""
    w = 2.0 * math.pi / config.period_s
    jitter = 1.0 + config.jitter * float(rng.standard_normal())
    gain = (1.0 + config.gain_amplitude * math.sin(w * time_s + phase_rad[0])) * jitter
    gamma = 1.0 + config.gamma_amplitude * math.sin(0.61 * w * time_s + phase_rad[1])
    return max(gain, 0.05), gamma
