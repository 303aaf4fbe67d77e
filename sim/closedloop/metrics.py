"""Measures of flights: image-grid transitions (the thesis's deviation graph) and summaries.

A *transition* is a tick at which the pad's image-grid cell changes (not seen counts as one
more state, "lost"); its deviation is the zone entered: 0 goal, 1 safe, 2 danger, 3 lost.
Reaching the pad is a run of entries in 0, losing it a run in 3; a *flat ridge* is a
maximal run of at least two entries in one zone (``control.grid``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from control.grid import DeviationSummary, Zone, summarise_zones

__all__ = ["FlightLike", "Transitions", "evaluate_summary", "outcome_counts", "transitions_of"]


@dataclass(frozen=True)
class Transitions:
    """The deviation graph of one flight: the zone of every state the pad visited.

    ``zones[0]`` is where the flight began; each later entry is a transition (a change of
    cell, or lost/found). Measures are :func:`control.grid.summarise_zones`'s, so they
    agree with the autonomy's own deviation log.
    """

    zones: tuple[int, ...]
    tick_index: tuple[int, ...]  # the tick of each entry

    @functools.cached_property
    def summary(self) -> DeviationSummary:
        return summarise_zones([Zone(z) for z in self.zones])

    @property
    def count(self) -> int:
        return max(0, len(self.zones) - 1)

    @property
    def reached(self) -> int:
        return self.summary.reached

    @property
    def lost(self) -> int:
        """Times the pad was lost after having been seen (a lost start is not counted)."""
        lost = self.summary.lost
        return lost - 1 if self.zones and self.zones[0] == Zone.LOST else lost

    @property
    def first_reach(self) -> int | None:
        return self.summary.first_reach

    @property
    def flat_ridges(self) -> int:
        return self.summary.flat_ridges

    def zone_counts(self) -> tuple[int, int, int, int]:
        counts = [0, 0, 0, 0]
        for z in self.zones:
            counts[min(max(z, 0), 3)] += 1
        return counts[0], counts[1], counts[2], counts[3]

    def truncated(self, n_entries: int) -> Transitions:
        return Transitions(self.zones[:n_entries], self.tick_index[:n_entries])


def transitions_of(cells: np.ndarray, deviations: np.ndarray) -> Transitions:
    """The entries of per-tick cell (-1 = not seen) and deviation series."""
    cells = np.asarray(cells)
    if len(cells) == 0:
        return Transitions((), ())
    changed = np.concatenate(([0], np.flatnonzero(cells[1:] != cells[:-1]) + 1))
    devs = np.asarray(deviations)
    return Transitions(tuple(int(devs[i]) for i in changed), tuple(int(i) for i in changed))


class FlightLike(Protocol):
    @property
    def on_pad(self) -> bool: ...
    @property
    def landed(self) -> bool: ...
    @property
    def touchdown_error_m(self) -> float: ...
    @property
    def time_to_land_s(self) -> float: ...
    @property
    def geofence_breach(self) -> bool: ...
    @property
    def transitions(self) -> Transitions: ...


def _quantile(values: Sequence[float], q: float) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.quantile(finite, q)) if finite else None


class _Outcome(Protocol):
    @property
    def seed(self) -> int: ...
    @property
    def outcome(self) -> str: ...
    @property
    def on_pad(self) -> bool: ...


def outcome_counts(flights: Sequence[_Outcome]) -> dict[str, Any]:
    """``helipad evaluate``'s ``outcomes`` (flights per outcome) and ``not_on_pad_seeds``."""
    return {
        "outcomes": {
            o: sum(f.outcome == o for f in flights) for o in sorted({f.outcome for f in flights})
        },
        "not_on_pad_seeds": [f.seed for f in flights if not f.on_pad],
    }


def evaluate_summary(flights: Sequence[FlightLike]) -> dict[str, Any]:
    """The issue's landing metrics over flights (errors and times over landed flights)."""
    n = len(flights)
    landed = [f for f in flights if f.landed]
    errors = [f.touchdown_error_m for f in landed]
    zones = np.zeros(4)
    for f in flights:
        zones += f.transitions.zone_counts()
    total = float(zones.sum())
    return {
        "flights": n,
        "landed_fraction": sum(f.on_pad for f in flights) / n if n else 0.0,
        "landed_anywhere_fraction": len(landed) / n if n else 0.0,
        "touchdown_error_median_m": _quantile(errors, 0.5),
        "touchdown_error_p95_m": _quantile(errors, 0.95),
        "touchdown_error_max_m": max(errors) if errors else None,
        "time_to_land_median_s": _quantile([f.time_to_land_s for f in landed], 0.5),
        "lost_mean": float(np.mean([f.transitions.lost for f in flights])) if n else 0.0,
        "transitions_mean": float(np.mean([f.transitions.count for f in flights])) if n else 0.0,
        "zone_share": {
            name: (float(zones[i]) / total if total else 0.0)
            for i, name in enumerate(("goal", "safe", "danger", "lost"))
        },
        "flat_ridges_mean": (
            float(np.mean([f.transitions.flat_ridges for f in flights])) if n else 0.0
        ),
        "geofence_breaches": sum(f.geofence_breach for f in flights),
    }
