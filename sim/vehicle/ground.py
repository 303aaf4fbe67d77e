"""What the vehicle can stand on: the floor (``down_m == 0``) and an optional landing box.

The box is axis-aligned in NED: a footprint ``size_north_m × size_east_m`` centred at
(``center_north_m``, ``center_east_m``), its top ``height_m`` above the floor. The vehicle
is a point here (its foot point, see :mod:`sim.vehicle.frames`): above the footprint it
stands on the box top, elsewhere on the floor. Flying into a side of the box below its top
stops the horizontal motion at the wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

from sim.vehicle.errors import VehicleModelConfigError

__all__ = ["Ground", "GroundConfig", "LandingBoxConfig", "Surface", "Touchdown"]

Surface = Literal["floor", "box"]


@dataclass(frozen=True)
class LandingBoxConfig:
    """The landing box; its top carries the helipad."""

    center_north_m: float = 0.0
    center_east_m: float = 0.0
    size_north_m: float = 0.5
    size_east_m: float = 0.5
    height_m: float = 0.3

    def __post_init__(self) -> None:
        for name in ("center_north_m", "center_east_m"):
            if not math.isfinite(getattr(self, name)):
                raise VehicleModelConfigError(
                    f"box {name} must be finite, got {getattr(self, name)}"
                )
        for name in ("size_north_m", "size_east_m", "height_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise VehicleModelConfigError(
                    f"box {name} must be a positive length in metres, got {value} "
                    "(leave the box out with GroundConfig(box=None))"
                )


@dataclass(frozen=True)
class GroundConfig:
    """The floor and, optionally, one landing box (none by default)."""

    box: LandingBoxConfig | None = None

    def __post_init__(self) -> None:
        if self.box is not None and not isinstance(self.box, LandingBoxConfig):
            raise VehicleModelConfigError("box must be a LandingBoxConfig or None")


class Touchdown(NamedTuple):
    """Where and how hard the vehicle last came down (speeds just before contact)."""

    time_s: float
    north_m: float
    east_m: float
    down_m: float
    speed_m_s: float
    vertical_speed_m_s: float
    surface: Surface


class Ground:
    """Surface queries for a :class:`GroundConfig`."""

    def __init__(self, config: GroundConfig) -> None:
        self.config = config
        box = config.box
        if box is None:
            self._box = (math.inf, -math.inf, math.inf, -math.inf, 0.0)
        else:
            hn, he = 0.5 * box.size_north_m, 0.5 * box.size_east_m
            self._box = (
                box.center_north_m - hn,
                box.center_north_m + hn,
                box.center_east_m - he,
                box.center_east_m + he,
                -box.height_m,
            )

    def over_box(self, north_m: float, east_m: float) -> bool:
        """Whether a point is over the box footprint (edges included)."""
        n0, n1, e0, e1, _ = self._box
        return n0 <= north_m <= n1 and e0 <= east_m <= e1

    def surface_down_m(self, north_m: float, east_m: float) -> float:
        """NED down coordinate of the surface below a point (0 floor, -height box top)."""
        n0, n1, e0, e1, top = self._box
        return top if (n0 <= north_m <= n1 and e0 <= east_m <= e1) else 0.0

    def surface_name(self, north_m: float, east_m: float) -> Surface:
        return "box" if self.over_box(north_m, east_m) else "floor"

    def hits_wall(
        self, north0_m: float, east0_m: float, north1_m: float, east1_m: float, down1_m: float
    ) -> bool:
        """Whether moving from outside the footprint to (north1, east1, down1) enters a side."""
        return (
            self.over_box(north1_m, east1_m)
            and down1_m > self._box[4]
            and not self.over_box(north0_m, east0_m)
        )
