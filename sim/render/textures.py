"""Pre-rendered textures: mipmap chains, the procedural floor, and distractor decals.

A :data:`MipChain` is a tuple of BGR images, finest first, each half the size of the one
before (area-averaged), so a face drawn small samples a texture about as fine as the pixels
it covers. Texel ``(u, v)`` of any level covers the same patch of the face at every level:
its centre lies ``(u + 0.5, v + 0.5)`` texels from the face's top-left corner.

The floor texture is greyscale (tinted to its colour once the floor is drawn) and
periodic (its noise is shaped in the Fourier domain, its tiles divide the period), so it
repeats seamlessly. :class:`TiledFloor` stores each level repeated to
:data:`FLOOR_BUFFER_PX` texels square, so a patch of up to that size minus one period can
be sampled from a suitable period's origin without OpenCV's (three to five times slower)
wrap-around border.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DECAL_KINDS",
    "FLOOR_BUFFER_PX",
    "MipChain",
    "TiledFloor",
    "decal_texture",
    "floor_texture",
    "mip_chain",
    "periodic_noise",
    "shade",
    "tiled_floor",
]

MipChain = tuple[NDArray[np.uint8], ...]
DECAL_KINDS = ("square", "frame", "checker", "letter_h", "marker")
FLOOR_BUFFER_PX = 2048
_COARSEST_PERIOD_PX = 8
_MIN_LEVEL_PX = 16


def mip_chain(base: NDArray[np.uint8], min_side_px: int = _MIN_LEVEL_PX) -> MipChain:
    """``base`` and its successive halvings while both sides stay >= ``min_side_px``."""
    levels = [np.ascontiguousarray(base)]
    while min(levels[-1].shape[:2]) // 2 >= min_side_px:
        h, w = levels[-1].shape[:2]
        half = cv2.resize(
            levels[-1], (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA
        )
        levels.append(np.ascontiguousarray(half, dtype=np.uint8))
    for level in levels:
        level.flags.writeable = False
    return tuple(levels)


def shade(grey: NDArray[np.uint8], tint_bgr: tuple[float, float, float]) -> NDArray[np.uint8]:
    """A greyscale image as BGR, each channel scaled by ``tint_bgr`` / 255 (then clipped)."""
    scale = np.asarray(tint_bgr, dtype=np.float32) / 255.0
    bgr = grey.astype(np.float32)[..., None] * scale[None, None, :]
    return np.clip(np.rint(bgr), 0, 255).astype(np.uint8)


def periodic_noise(
    size_px: int, rng: np.random.Generator, slope: float = 1.6
) -> NDArray[np.float32]:
    """Seamlessly tiling noise in [-1, 1] with a ``1/f**slope`` spectrum."""
    white = rng.standard_normal((size_px, size_px))
    fy = np.fft.fftfreq(size_px)[:, None]
    fx = np.fft.rfftfreq(size_px)[None, :]
    radius = np.sqrt(fx * fx + fy * fy)
    radius[0, 0] = 1.0
    spectrum = np.fft.rfft2(white) / radius**slope
    spectrum[0, 0] = 0.0
    field = np.fft.irfft2(spectrum, s=(size_px, size_px))
    field /= max(float(np.abs(field).max()), 1e-12)
    return field.astype(np.float32)


def floor_texture(
    period_px: int,
    tiles_per_period: int,
    grout_px: int,
    mean_grey: float,
    variation: float,
    rng: np.random.Generator,
) -> NDArray[np.uint8]:
    """One period of the floor (grey): tiles of varied brightness, noise, darker grout."""
    tile_px = period_px // tiles_per_period
    tiles = 1.0 + variation * rng.uniform(-1.0, 1.0, (tiles_per_period, tiles_per_period))
    grey = np.kron(tiles, np.ones((tile_px, tile_px))).astype(np.float32)
    grey *= 1.0 + 0.6 * variation * periodic_noise(period_px, rng)
    grey *= 1.0 + 0.25 * variation * periodic_noise(period_px, rng, slope=0.6)
    if grout_px > 0:
        lines = (np.arange(period_px) % tile_px) < grout_px
        grey[lines, :] *= 0.55
        grey[:, lines] *= 0.55
    out: NDArray[np.uint8] = np.clip(np.rint(grey * mean_grey), 0, 255).astype(np.uint8)
    return out


@dataclass(frozen=True, eq=False)
class TiledFloor:
    """The floor's grey mip levels, each tiled to :data:`FLOOR_BUFFER_PX` square."""

    levels: MipChain
    period_px: tuple[int, ...]  # period of each level, in its texels
    texel_m: tuple[float, ...]  # texel size of each level
    mean_grey: int
    tint_luts: tuple[NDArray[np.uint8], ...] | None  # grey -> B, G, R; None when neutral

    @functools.cached_property
    def grey_tint_lut(self) -> NDArray[np.uint8] | None:
        """grey -> the tinted colour's grey level (``COLOR_BGR2GRAY``); None when neutral."""
        if self.tint_luts is None:
            return None
        bgr = np.ascontiguousarray(np.stack(self.tint_luts, axis=-1)[None])  # 1 x 256 x 3
        return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)[0])

    def level_for(self, metres_per_px: float) -> int:
        """The coarsest level whose texels are no larger than ``metres_per_px``."""
        level = 0
        while level + 1 < len(self.levels) and self.texel_m[level + 1] <= metres_per_px:
            level += 1
        return level


def tiled_floor(
    period: NDArray[np.uint8], texel_m: float, base_bgr: tuple[int, int, int]
) -> TiledFloor:
    """Build the tiled mip levels of one grey floor period, tinted towards ``base_bgr``."""
    chain = [lv for lv in mip_chain(period, 4) if lv.shape[0] >= _COARSEST_PERIOD_PX]
    levels, periods, texels = [], [], []
    for k, level in enumerate(chain):
        p = level.shape[0]
        side = max(FLOOR_BUFFER_PX, 2 * p)
        tiled = np.ascontiguousarray(np.tile(level, (side // p, side // p)))
        tiled.flags.writeable = False
        levels.append(tiled)
        periods.append(p)
        texels.append(texel_m * 2**k)
    mean = round(float(np.mean(period)))
    return TiledFloor(tuple(levels), tuple(periods), tuple(texels), mean, _tint_lut(base_bgr))


def _tint_lut(base_bgr: tuple[int, int, int]) -> tuple[NDArray[np.uint8], ...] | None:
    luma = float(np.mean(base_bgr))
    if max(base_bgr) - min(base_bgr) <= 1 or luma <= 0.0:
        return None
    grey = np.arange(256, dtype=np.float64)
    return tuple(np.clip(np.rint(grey * c / luma), 0, 255).astype(np.uint8) for c in base_bgr)


def decal_texture(kind: str, marker_id: int = 17, side_px: int = 240) -> NDArray[np.uint8]:
    """Greyscale art of a distractor lying on the floor (see :data:`DECAL_KINDS`)."""
    art = np.full((side_px, side_px), 255, dtype=np.uint8)
    s = side_px
    if kind == "square":
        art[:] = 20
    elif kind == "frame":
        art[:] = 20
        art[s // 5 : s - s // 5, s // 5 : s - s // 5] = 235
    elif kind == "checker":
        cells = (np.arange(s) * 6 // s)[:, None] + (np.arange(s) * 6 // s)[None, :]
        art[cells % 2 == 1] = 25
    elif kind == "letter_h":
        bar = s // 5
        art[s // 8 : s - s // 8, s // 6 : s // 6 + bar] = 20
        art[s // 8 : s - s // 8, s - s // 6 - bar : s - s // 6] = 20
        art[s // 2 - bar // 2 : s // 2 + bar // 2, s // 6 : s - s // 6] = 20
    elif kind == "marker":
        dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_1000)
        code = cv2.aruco.generateImageMarker(dictionary, marker_id, 6)
        inner = cv2.resize(code, (s * 6 // 8, s * 6 // 8), interpolation=cv2.INTER_NEAREST)
        art[s // 8 : s // 8 + inner.shape[0], s // 8 : s // 8 + inner.shape[1]] = inner
    else:
        raise ValueError(f"unknown decal kind {kind!r}; kinds are {DECAL_KINDS}")
    return art
