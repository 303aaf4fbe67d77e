"""The scene's configuration: the floor, the landing box, decals, sky and lamp.

Frozen and validated on construction; lengths in metres, angles in radians, colours as
(B, G, R) ints. :func:`sim.render.world.build_world` turns a :class:`WorldConfig` into
textures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim.render.art import marker_ids
from sim.render.errors import RenderConfigError, require_positive, require_unit_interval
from sim.render.textures import DECAL_KINDS
from sim.vehicle.ground import GroundConfig, LandingBoxConfig

__all__ = ["BGR", "DistractorConfig", "FloorConfig", "WorldConfig", "random_distractors"]

BGR = tuple[int, int, int]


@dataclass(frozen=True)
class FloorConfig:
    """The floor's procedural texture: tiles with grout and noise, repeating seamlessly."""

    texel_m: float = 0.004  # finest texel; the pattern repeats every period_px * texel_m
    period_px: int = 1024  # a power of two
    tiles_per_period: int = 8  # 0.51 m tiles by default
    grout_width_m: float = 0.012
    base_bgr: BGR = (134, 134, 134)  # grey concrete; a tinted floor costs a lookup per frame
    variation: float = 0.12  # relative brightness variation of tiles and noise
    haze_distance_m: float = 60.0  # beyond this the floor is its mean colour

    def __post_init__(self) -> None:
        require_positive(self, "texel_m", "haze_distance_m")
        p = self.period_px
        if not (isinstance(p, int) and p >= 64 and p & (p - 1) == 0):
            raise RenderConfigError(f"FloorConfig.period_px must be a power of two >= 64, got {p}")
        if not (1 <= self.tiles_per_period <= p // 8 and p % self.tiles_per_period == 0):
            raise RenderConfigError(
                f"FloorConfig.tiles_per_period must divide period_px ({p}) into tiles of at "
                f"least 8 texels, got {self.tiles_per_period}"
            )
        if not 0.0 <= self.grout_width_m < self.period_m / self.tiles_per_period:
            raise RenderConfigError("FloorConfig.grout_width_m must be >= 0 and under a tile")
        require_unit_interval(self, "variation")
        _check_bgr(self, "base_bgr")

    @property
    def period_m(self) -> float:
        return self.period_px * self.texel_m


@dataclass(frozen=True)
class DistractorConfig:
    """A flat decal on the floor: a black square or frame, a checkerboard, a plain "H",
    or a foreign ArUco marker (an id of the pad's dictionary the pad does not use)."""

    kind: str = "square"
    north_m: float = 1.5
    east_m: float = 1.0
    size_m: float = 0.4
    yaw_rad: float = 0.0
    marker_id: int = 17

    def __post_init__(self) -> None:
        if self.kind not in DECAL_KINDS:
            raise RenderConfigError(f"DistractorConfig.kind must be one of {DECAL_KINDS}")
        require_positive(self, "size_m")
        if not 0 <= self.marker_id < 1000:
            raise RenderConfigError(
                "DistractorConfig.marker_id must be an id of DICT_4X4_1000 (0..999), "
                f"got {self.marker_id}"
            )
        if not all(math.isfinite(v) for v in (self.north_m, self.east_m, self.yaw_rad)):
            raise RenderConfigError("DistractorConfig position and yaw must be finite")


@dataclass(frozen=True)
class WorldConfig:
    """The scene. ``box=None`` leaves the landing box out; ``pad_size_m=None`` makes the
    pad as wide as the box top's shorter side."""

    box: LandingBoxConfig | None = field(default_factory=LandingBoxConfig)
    box_yaw_rad: float = 0.0
    pad_size_m: float | None = None
    box_bgr: BGR = (236, 236, 236)  # the box's paint where the art leaves it bare
    floor: FloorConfig = field(default_factory=FloorConfig)
    distractors: tuple[DistractorConfig, ...] = ()
    sky_bgr: BGR = (235, 206, 170)
    light_ned_m: tuple[float, float, float] = (1.5, -1.0, -3.5)  # the lamp the floor mirrors

    def __post_init__(self) -> None:
        if self.box is not None and not isinstance(self.box, LandingBoxConfig):
            raise RenderConfigError("WorldConfig.box must be a LandingBoxConfig or None")
        if not math.isfinite(self.box_yaw_rad):
            raise RenderConfigError(
                f"WorldConfig.box_yaw_rad must be finite, got {self.box_yaw_rad}"
            )
        if self.pad_size_m is not None:
            require_positive(self, "pad_size_m")
            top = self.box_top_m
            if top is not None and self.pad_size_m > min(top) + 1e-9:
                raise RenderConfigError(
                    f"WorldConfig.pad_size_m ({self.pad_size_m} m) must fit on the box top "
                    f"({top[0]} x {top[1]} m): shrink the pad or grow the box"
                )
        if not all(isinstance(d, DistractorConfig) for d in self.distractors):
            raise RenderConfigError("WorldConfig.distractors must hold DistractorConfig values")
        if len(self.light_ned_m) != 3 or not self.light_ned_m[2] < 0.0:
            raise RenderConfigError("WorldConfig.light_ned_m must be a NED point above the floor")
        _check_bgr(self, "box_bgr")
        _check_bgr(self, "sky_bgr")

    @property
    def box_top_m(self) -> tuple[float, float] | None:
        """The box top's (east-west, north-south) extent in its own frame."""
        return None if self.box is None else (self.box.size_east_m, self.box.size_north_m)

    @property
    def pad_side_m(self) -> float:
        if self.pad_size_m is not None:
            return self.pad_size_m
        top = self.box_top_m
        return 0.5 if top is None else min(top)

    def ground_config(self) -> GroundConfig:
        """The vehicle model's ground with this box (its footprint turned by quarter turns;
        the vehicle model's box is axis-aligned, so other yaws raise)."""
        if self.box is None:
            return GroundConfig()
        quarter = self.box_yaw_rad / (math.pi / 2)
        if abs(quarter - round(quarter)) > 1e-9:
            raise RenderConfigError(
                "the vehicle model's landing box is axis-aligned: use a box_yaw_rad that is a "
                f"multiple of pi/2 for a world that flies, got {self.box_yaw_rad}"
            )
        b = self.box
        if round(quarter) % 2:
            b = LandingBoxConfig(
                b.center_north_m, b.center_east_m, b.size_east_m, b.size_north_m, b.height_m
            )
        return GroundConfig(box=b)


def random_distractors(
    rng: np.random.Generator,
    count: int,
    radius_m: float = 4.0,
    keep_clear_m: float = 0.8,
    kinds: tuple[str, ...] = DECAL_KINDS,
) -> tuple[DistractorConfig, ...]:
    """``count`` decals scattered within ``radius_m`` of the origin, none within
    ``keep_clear_m`` of it (where the box stands by default). Foreign markers never use
    an id of the pad's art."""
    out: list[DistractorConfig] = []
    taken = marker_ids()
    while len(out) < count:
        north, east = rng.uniform(-radius_m, radius_m, 2)
        if math.hypot(north, east) < keep_clear_m or math.hypot(north, east) > radius_m:
            continue
        kind = str(kinds[int(rng.integers(len(kinds)))])
        size, yaw = float(rng.uniform(0.2, 0.6)), float(rng.uniform(-math.pi, math.pi))
        marker = int(rng.integers(300, 1000))
        if marker in taken:
            continue
        out.append(DistractorConfig(kind, float(north), float(east), size, yaw, marker))
    return tuple(out)


def _check_bgr(config: object, name: str) -> None:
    value = getattr(config, name)
    if len(value) != 3 or not all(isinstance(c, int) and 0 <= c <= 255 for c in value):
        raise RenderConfigError(
            f"{type(config).__name__}.{name} must be three ints in [0, 255] (B, G, R), got {value}"
        )
