"""The one perception path: frame -> detection -> observation (see :mod:`.perception`).

A leaf of ``gcs``: it imports ``control`` and ``vision`` only, so the daemon and the
simulator (``sim.closedloop``) share it without either importing the other.
"""

from gcs.perception.perception import (
    DEEP_INTERVAL_S,
    DEEP_MAX_AGE_S,
    DEEP_MAX_INTERVAL_S,
    SITL_CAMERAS,
    InlineExecutor,
    Perception,
    Sighting,
    observation_of,
)

__all__ = [
    "DEEP_INTERVAL_S",
    "DEEP_MAX_AGE_S",
    "DEEP_MAX_INTERVAL_S",
    "SITL_CAMERAS",
    "InlineExecutor",
    "Perception",
    "Sighting",
    "observation_of",
]
