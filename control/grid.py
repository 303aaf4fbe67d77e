"""The image-grid state and the helipad deviation measure.

The camera image (normalised coordinates, ``u`` right and ``v`` down, edges at -1 and +1,
see :mod:`control.signals`) is cut into an N×N grid; cells are numbered 1..N² row-major
from the top-left, ``cell = N * row + col + 1`` with 0-based ``row``/``col``.

The **goal region** of a camera is a square of half-width ``goal_half_width`` (0.2 by
default) around its goal point: the image centre (0, 0) for the downward camera and the
lower-middle point (0, 0.8) for the forward camera. Its cells are those whose centres lie
inside it. On the 5×5 grid that is exactly one cell, 13 (down) and 23 (forward), as in the
thesis. On the 10×10 grid it is the 2×2 block covering the same part of the image:
cells 45, 46, 55, 56 (down) and 85, 86, 95, 96 (forward), so "on the goal" means the same
thing on both grids and their deviation graphs compare.

Zones: 0 goal, 1 safe (interior cells), 2 danger (the outer ring of cells, goal cells
excluded), 3 lost (no detection).

:class:`DeviationLog` records the sequence of states the marker visits (a new entry each
time the cell changes, or the marker is lost or found again) and summarises it: transitions
to first reach the goal, times reached, times lost, share of transitions per zone and the
flat ridges (maximal runs of at least two consecutive entries in the same zone: the marker
moved cell but not zone).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import IntEnum

from control.signals import CameraName

__all__ = [
    "DeviationLog",
    "DeviationSummary",
    "GridConfig",
    "Zone",
    "cell_centre",
    "cell_of",
    "goal_cells",
    "summarise_zones",
    "zone_of",
]


class Zone(IntEnum):
    GOAL = 0
    SAFE = 1
    DANGER = 2
    LOST = 3


@dataclass(frozen=True)
class GridConfig:
    """The image grid: N cells per side and each camera's goal point."""

    n: int = 5
    goal_half_width: float = 0.2
    down_goal_uv: tuple[float, float] = (0.0, 0.0)
    forward_goal_uv: tuple[float, float] = (0.0, 0.8)

    def __post_init__(self) -> None:
        if not isinstance(self.n, int) or not 3 <= self.n <= 32:
            raise ValueError(f"GridConfig.n must be an int in 3..32 (5 or 10), got {self.n!r}")
        if not (math.isfinite(self.goal_half_width) and 0.0 < self.goal_half_width < 1.0):
            raise ValueError(
                f"GridConfig.goal_half_width must be in (0, 1), got {self.goal_half_width!r}"
            )
        for name in ("down_goal_uv", "forward_goal_uv"):
            uv = getattr(self, name)
            if len(uv) != 2 or not all(math.isfinite(c) and -1.0 < c < 1.0 for c in uv):
                raise ValueError(f"GridConfig.{name} must be two numbers in (-1, 1), got {uv!r}")
        for camera in CameraName:
            if not goal_cells(self, camera):
                raise ValueError(
                    f"GridConfig: the {camera} goal region holds no cell centre; "
                    "widen goal_half_width or move the goal point"
                )

    @property
    def n_cells(self) -> int:
        return self.n * self.n

    def goal_uv(self, camera: CameraName) -> tuple[float, float]:
        return self.down_goal_uv if camera == CameraName.DOWN else self.forward_goal_uv


def _index(x: float, n: int) -> int:
    return min(max(int((x + 1.0) * 0.5 * n), 0), n - 1)


def cell_of(config: GridConfig, u: float, v: float) -> int | None:
    """The 1-based cell holding image point (u, v); None for a non-finite point.

    Points outside [-1, 1] fall into the nearest border cell.
    """
    if not (math.isfinite(u) and math.isfinite(v)):
        return None
    return config.n * _index(v, config.n) + _index(u, config.n) + 1


def cell_centre(config: GridConfig, cell: int) -> tuple[float, float]:
    """The (u, v) centre of a 1-based cell."""
    if not 1 <= cell <= config.n_cells:
        raise ValueError(f"cell must be in 1..{config.n_cells}, got {cell!r}")
    row, col = divmod(cell - 1, config.n)
    step = 2.0 / config.n
    return -1.0 + (col + 0.5) * step, -1.0 + (row + 0.5) * step


@functools.lru_cache(maxsize=64)
def goal_cells(config: GridConfig, camera: CameraName) -> frozenset[int]:
    """The cells whose centres lie in the camera's goal region (see the module docstring)."""
    gu, gv = config.goal_uv(camera)
    half = config.goal_half_width + 1e-9
    return frozenset(
        c
        for c in range(1, config.n_cells + 1)
        if abs(cell_centre(config, c)[0] - gu) <= half
        and abs(cell_centre(config, c)[1] - gv) <= half
    )


def zone_of(config: GridConfig, camera: CameraName, cell: int | None) -> Zone:
    """Zone of a cell for a camera: goal, safe (interior), danger (outer ring), lost (None)."""
    if cell is None:
        return Zone.LOST
    if cell in goal_cells(config, camera):
        return Zone.GOAL
    row, col = divmod(cell - 1, config.n)
    if row in (0, config.n - 1) or col in (0, config.n - 1):
        return Zone.DANGER
    return Zone.SAFE


@dataclass(frozen=True)
class DeviationSummary:
    """The per-flight measures of the deviation graph (thesis Figure 4.41)."""

    transitions: int
    first_reach: int | None  # 1-based entry index of the first goal entry; None if never
    reached: int  # runs of goal entries
    lost: int  # runs of lost entries
    zone_share: tuple[float, float, float, float]  # share of entries per zone 0..3
    flat_ridges: int  # maximal runs of >= 2 consecutive entries in one zone
    flat_transitions: int  # transitions that changed cell but not zone


class DeviationLog:
    """The sequence of (cell, zone) entries: appended on every change of cell or zone.

    Pure bookkeeping (no clock): ``record`` returns whether it appended an entry.
    """

    def __init__(self) -> None:
        self._cells: list[int | None] = []
        self._zones: list[Zone] = []

    def __len__(self) -> int:
        return len(self._zones)

    @property
    def zones(self) -> tuple[Zone, ...]:
        return tuple(self._zones)

    @property
    def cells(self) -> tuple[int | None, ...]:
        return tuple(self._cells)

    def record(self, cell: int | None, zone: Zone) -> bool:
        """Append (cell, zone) if it differs from the last entry; True when appended."""
        if (cell is None) != (zone == Zone.LOST):
            raise ValueError(f"cell {cell!r} and zone {zone!r} disagree: lost means no cell")
        if self._zones and self._cells[-1] == cell and self._zones[-1] == zone:
            return False
        self._cells.append(cell)
        self._zones.append(zone)
        return True

    def summary(self) -> DeviationSummary:
        return summarise_zones(self._zones)


def _runs(zones: list[Zone]) -> list[tuple[Zone, int]]:
    runs: list[tuple[Zone, int]] = []
    for z in zones:
        if runs and runs[-1][0] == z:
            runs[-1] = (z, runs[-1][1] + 1)
        else:
            runs.append((z, 1))
    return runs


def summarise_zones(zones: list[Zone] | tuple[Zone, ...]) -> DeviationSummary:
    """The deviation measures of a sequence of entry zones (consecutive entries differ in cell)."""
    zs = list(zones)
    runs = _runs(zs)
    total = len(zs)
    first = next((i + 1 for i, z in enumerate(zs) if z == Zone.GOAL), None)
    share = tuple((sum(1 for z in zs if z == k) / total) if total else 0.0 for k in Zone)
    return DeviationSummary(
        transitions=total,
        first_reach=first,
        reached=sum(1 for z, _ in runs if z == Zone.GOAL),
        lost=sum(1 for z, _ in runs if z == Zone.LOST),
        zone_share=(share[0], share[1], share[2], share[3]),
        flat_ridges=sum(1 for _, k in runs if k >= 2),
        flat_transitions=sum(k - 1 for _, k in runs),
    )
