"""The realism effects, each a cheap operation on a rendered image (see ``realism``).

Order in a frame (``sim.render.render``): reflections and motion blur on the scene, then lens
distortion, then exposure and gamma, then sensor noise, as light meets lens then sensor.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.realism import NoiseConfig, ReflectionConfig
from vision.camera import CameraModel

__all__ = [
    "DistortionRemap",
    "NoiseBank",
    "add_blob",
    "add_noise",
    "blob_sprite",
    "distortion_remap",
    "exposure_lut",
    "grey_of",
    "motion_blur",
    "noise_bank",
]

Image = NDArray[np.uint8]
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-9)
GREY_WEIGHTS_BGR = (0.114, 0.587, 0.299)  # OpenCV's COLOR_BGR2GRAY


@functools.lru_cache(maxsize=64)
def grey_of(bgr: tuple[float, float, float]) -> int:
    """The grey level OpenCV's ``COLOR_BGR2GRAY`` gives a colour (0-255 each)."""
    pixel = np.array([[bgr]], dtype=np.float64).clip(0, 255).round().astype(np.uint8)
    return int(cv2.cvtColor(pixel, cv2.COLOR_BGR2GRAY)[0, 0])


@dataclass(frozen=True)
class NoiseBank:
    """Pre-generated noise split into its positive and negative parts (saturating adds)."""

    positive: Image
    negative: Image


def noise_bank(
    height_px: int,
    width_px: int,
    config: NoiseConfig,
    rng: np.random.Generator,
    grey: bool = False,
) -> NoiseBank:
    """A bank ``bank_scale`` frames wide and tall of rounded Gaussian noise. ``grey``: one
    channel, each pixel the colour bank's three channels mixed as ``COLOR_BGR2GRAY`` mixes
    them (the same draws from ``rng``)."""
    shape = (height_px * config.bank_scale, width_px * config.bank_scale, 3)
    noise = np.rint(rng.normal(0.0, config.std_grey, shape))
    if grey:
        noise = np.rint(noise @ np.array(GREY_WEIGHTS_BGR))
    pos = np.clip(noise, 0, 255).astype(np.uint8)
    neg = np.clip(-noise, 0, 255).astype(np.uint8)
    return NoiseBank(pos, neg)


def add_noise(
    image: Image,
    bank: NoiseBank,
    rng: np.random.Generator,
    rect: tuple[int, int, int, int] | None = None,
) -> None:
    """Add a window of the bank at a random offset to ``image`` (in place, saturating);
    ``rect`` (x0, y0, x1, y1): only to that part of it, with the same noise there (the
    same draws from ``rng``)."""
    h, w = image.shape[:2]
    bh, bw = bank.positive.shape[:2]
    y, x = int(rng.integers(0, bh - h + 1)), int(rng.integers(0, bw - w + 1))
    x0, y0, x1, y1 = (0, 0, w, h) if rect is None else rect
    part = image[y0:y1, x0:x1]
    cv2.add(part, bank.positive[y + y0 : y + y1, x + x0 : x + x1], dst=part)
    cv2.subtract(part, bank.negative[y + y0 : y + y1, x + x0 : x + x1], dst=part)


def blob_sprite(config: ReflectionConfig, grey: bool = False) -> NDArray[np.float32]:
    """A unit-peak Gaussian highlight, slightly warm (B, G, R), as float32 (``grey``: the
    warm tint's grey level, one channel)."""
    r = config.radius_px
    half = math.ceil(2.5 * r)
    ax = np.arange(-half, half + 1, dtype=np.float32)
    g = np.exp(-(ax[None, :] ** 2 + ax[:, None] ** 2) / (2.0 * (r / 2.0) ** 2))
    warm = np.array([0.85, 0.95, 1.0], dtype=np.float32)
    if grey:
        return np.ascontiguousarray(g * np.float32(warm @ np.array(GREY_WEIGHTS_BGR)))
    return np.ascontiguousarray(g[..., None] * warm[None, None, :])


def add_blob(
    image: Image, sprite: NDArray[np.float32], centre_px: tuple[float, float], peak: float
) -> None:
    """Add ``peak * sprite`` centred at ``centre_px`` (clipped to the image, saturating)."""
    h, w = image.shape[:2]
    half = sprite.shape[0] // 2
    cx, cy = round(centre_px[0]), round(centre_px[1])
    x0, y0, x1, y1 = (
        max(0, cx - half),
        max(0, cy - half),
        min(w, cx + half + 1),
        min(h, cy + half + 1),
    )
    if x1 <= x0 or y1 <= y0:
        return
    patch = sprite[y0 - cy + half : y1 - cy + half, x0 - cx + half : x1 - cx + half]
    roi = image[y0:y1, x0:x1]
    lifted = cv2.convertScaleAbs(patch, alpha=peak)
    cv2.add(roi, lifted, dst=roi)


def motion_blur(
    image: Image, accumulator: NDArray[np.uint16], shift_px: tuple[float, float], max_taps: int
) -> None:
    """Average ``image`` over a streak ``shift_px`` long, centred on each pixel (in place)."""
    dx, dy = shift_px
    length = math.hypot(dx, dy)
    taps = max(2, min(max_taps, math.ceil(length) + 1))
    pad = math.ceil(max(abs(dx), abs(dy)) / 2.0) + 1
    padded = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    h, w = image.shape[:2]
    accumulator[:] = 0
    for k in range(taps):
        s = k / (taps - 1) - 0.5
        ox, oy = pad + round(s * dx), pad + round(s * dy)
        np.add(accumulator, padded[oy : oy + h, ox : ox + w], out=accumulator)
    cv2.convertScaleAbs(accumulator, dst=image, alpha=1.0 / taps)


def exposure_lut(gain: float, gamma: float) -> Image:
    """256-entry table: ``255 * clip(gain * x / 255, 0, 1) ** (1 / gamma)``."""
    x = np.minimum(np.maximum(_LEVELS * (gain / 255.0), 0.0), 1.0)
    return np.rint(255.0 * x ** (1.0 / gamma)).astype(np.uint8)


_LEVELS = np.arange(256, dtype=np.float64)
_LEVELS.flags.writeable = False


@dataclass(frozen=True)
class DistortionRemap:
    """How to turn an ideal pinhole canvas into the distorted image.

    The canvas is the ideal image extended by ``offset_px`` (x, y) on the top-left side, to
    ``canvas_size_px`` (width, height); ``map1, map2`` are OpenCV's fixed-point maps.
    """

    map1: NDArray[np.int16]
    map2: NDArray[np.uint16]
    offset_px: tuple[int, int]
    canvas_size_px: tuple[int, int]


def distortion_remap(lens: CameraModel, max_canvas_scale: float) -> DistortionRemap:
    """Precompute the remap from ``lens`` (with distortion) to its ideal pinhole."""
    w, h = lens.width_px, lens.height_px
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(
        pts, lens.matrix, lens.distortion, R=None, P=lens.matrix, criteria=_UNDISTORT_CRITERIA
    )
    ideal = np.asarray(ideal, dtype=np.float64).reshape(h, w, 2)
    grow = (max_canvas_scale - 1.0) / 2.0
    lo_x = max(-grow * w, float(np.floor(ideal[..., 0].min())) - 1.0)
    lo_y = max(-grow * h, float(np.floor(ideal[..., 1].min())) - 1.0)
    hi_x = min((1.0 + grow) * w, float(np.ceil(ideal[..., 0].max())) + 2.0)
    hi_y = min((1.0 + grow) * h, float(np.ceil(ideal[..., 1].max())) + 2.0)
    ox, oy = int(-min(0.0, lo_x)), int(-min(0.0, lo_y))
    size = (int(max(hi_x, w)) + ox, int(max(hi_y, h)) + oy)
    mapx = (ideal[..., 0] + ox).astype(np.float32)
    mapy = (ideal[..., 1] + oy).astype(np.float32)
    map1, map2 = cv2.convertMaps(mapx, mapy, cv2.CV_16SC2)
    return DistortionRemap(np.asarray(map1), np.asarray(map2), (ox, oy), size)
